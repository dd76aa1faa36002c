//! The scene's surfaces (DESIGN.md §6): diffuse squares and rectangles, with their validation.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{
    FieldProblem, InvalidField, Scene, V3, finite3, invalid, non_negative3, positive, unit3,
};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum SurfaceDesc {
    /// A square diffuse plane of side `size` centred on `point`.
    Plane {
        point: V3,
        normal: V3,
        size: f64,
        albedo: V3,
    },
    /// A diffuse rectangle `corner + a edge_u + b edge_v` (a, b ∈ [0, 1]; the edges perpendicular), lit and seen
    /// from both sides as a plane is.
    Rectangle {
        corner: V3,
        edge_u: V3,
        edge_v: V3,
        albedo: V3,
    },
}

impl SurfaceDesc {
    /// The surface's albedo.
    pub fn albedo(&self) -> V3 {
        match *self {
            SurfaceDesc::Plane { albedo, .. } | SurfaceDesc::Rectangle { albedo, .. } => albedo,
        }
    }

    /// Its centre and the half edges (along two perpendicular directions in it).
    pub fn center_and_half_edges(&self) -> (V3, V3, V3) {
        match *self {
            SurfaceDesc::Plane {
                point,
                normal,
                size,
                ..
            } => {
                // The frame the renderer gives a plane.
                let frame = msnet_medium::Frame::from_z(DVec3::from(normal).normalize());
                let half = |v: DVec3| (v * size * 0.5).to_array();
                (point, half(frame.x), half(frame.y))
            }
            SurfaceDesc::Rectangle {
                corner,
                edge_u,
                edge_v,
                ..
            } => (
                std::array::from_fn(|k| corner[k] + 0.5 * (edge_u[k] + edge_v[k])),
                edge_u.map(|c| c * 0.5),
                edge_v.map(|c| c * 0.5),
            ),
        }
    }
}

impl Scene {
    pub(super) fn validate_surfaces(&self) -> Result<(), InvalidField> {
        for (i, surface) in self.surfaces.iter().enumerate() {
            let field = |name: &str| format!("surfaces[{i}].{name}");
            match *surface {
                SurfaceDesc::Plane {
                    point,
                    normal,
                    size,
                    ..
                } => {
                    finite3(&field("point"), point)?;
                    unit3(&field("normal"), normal)?;
                    positive(&field("size"), size)?;
                }
                SurfaceDesc::Rectangle {
                    corner,
                    edge_u,
                    edge_v,
                    ..
                } => {
                    finite3(&field("corner"), corner)?;
                    unit3(&field("edge_u"), edge_u)?;
                    unit3(&field("edge_v"), edge_v)?;
                    let (u, v) = (DVec3::from(edge_u), DVec3::from(edge_v));
                    if !(u.dot(v).abs() <= 1e-9 * u.length() * v.length()) {
                        return Err(invalid(field("edge_v"), FieldProblem::NotPerpendicular));
                    }
                }
            }
            let albedo = surface.albedo();
            non_negative3(&field("albedo"), albedo)?;
            if let Some(c) = albedo.iter().position(|&a| a > 1.0) {
                return Err(invalid(
                    format!("surfaces[{i}].albedo[{c}]"),
                    FieldProblem::AboveOne(albedo[c]),
                ));
            }
        }
        Ok(())
    }
}
