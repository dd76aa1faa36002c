//! The scene's lights (DESIGN.md §6): point, spot and directional lights, and the area and environment lights
//! (sphere, quad, constant environment), with their validation.

use serde::{Deserialize, Serialize};

use super::{
    FieldProblem, Filled, InvalidField, Scene, V3, emission3, finite3, invalid, positive, unit3,
};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum LightDesc {
    /// Intensity in W/sr per channel.
    Point { position: V3, intensity: V3 },
    /// A point light limited to a cone of half-angle `cutoff_deg` about `direction`.
    Spot {
        position: V3,
        direction: V3,
        cutoff_deg: f64,
        intensity: V3,
    },
    /// Parallel light travelling along `direction`, irradiance per channel on a plane facing it.
    Directional { direction: V3, irradiance: V3 },
    /// A sphere that emits `radiance` (W/(m² sr) per channel) from every point of its surface, outward; it is
    /// opaque and black, so it also blocks light.
    Sphere {
        center: V3,
        radius: f64,
        radiance: V3,
    },
    /// A parallelogram `corner + a edge_u + b edge_v` (a, b ∈ [0, 1]) that emits `radiance` from its front side,
    /// the side of edge_u × edge_v; opaque and black on both sides.
    Quad {
        corner: V3,
        edge_u: V3,
        edge_v: V3,
        radiance: V3,
    },
    /// Constant radiance arriving from every direction at infinity (at most one per scene).
    Environment { radiance: V3 },
}

impl LightDesc {
    /// The light's axis-aligned bounds, for the area lights (sphere, quad).
    pub fn area_bounds(&self) -> Option<(V3, V3)> {
        match *self {
            LightDesc::Sphere { center, radius, .. } => {
                Some((center.map(|c| c - radius), center.map(|c| c + radius)))
            }
            LightDesc::Quad {
                corner,
                edge_u,
                edge_v,
                ..
            } => {
                let corners = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]].map(|[a, b]| {
                    std::array::from_fn(|i| corner[i] + a * edge_u[i] + b * edge_v[i])
                });
                let lo = std::array::from_fn(|i| {
                    corners
                        .iter()
                        .map(|c: &V3| c[i])
                        .fold(f64::INFINITY, f64::min)
                });
                let hi = std::array::from_fn(|i| {
                    corners
                        .iter()
                        .map(|c: &V3| c[i])
                        .fold(f64::NEG_INFINITY, f64::max)
                });
                Some((lo, hi))
            }
            _ => None,
        }
    }
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn length(v: V3) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

impl Scene {
    pub(super) fn validate_lights(&self) -> Result<(), InvalidField> {
        let mut environments = 0;
        for (i, light) in self.lights.iter().enumerate() {
            let field = |name: &str| format!("lights[{i}].{name}");
            match *light {
                LightDesc::Point {
                    position,
                    intensity,
                } => {
                    finite3(&field("position"), position)?;
                    emission3(&field("intensity"), intensity)?;
                }
                LightDesc::Spot {
                    position,
                    direction,
                    cutoff_deg,
                    intensity,
                } => {
                    finite3(&field("position"), position)?;
                    unit3(&field("direction"), direction)?;
                    emission3(&field("intensity"), intensity)?;
                    if !(cutoff_deg > 0.0 && cutoff_deg <= 180.0) {
                        return Err(invalid(
                            field("cutoff_deg"),
                            FieldProblem::OutOfRange {
                                value: cutoff_deg,
                                range: "(0, 180]",
                            },
                        ));
                    }
                }
                LightDesc::Directional {
                    direction,
                    irradiance,
                } => {
                    unit3(&field("direction"), direction)?;
                    emission3(&field("irradiance"), irradiance)?;
                }
                LightDesc::Sphere {
                    center,
                    radius,
                    radiance,
                } => {
                    finite3(&field("center"), center)?;
                    positive(&field("radius"), radius)?;
                    emission3(&field("radiance"), radiance)?;
                }
                LightDesc::Quad {
                    corner,
                    edge_u,
                    edge_v,
                    radiance,
                } => {
                    finite3(&field("corner"), corner)?;
                    unit3(&field("edge_u"), edge_u)?;
                    unit3(&field("edge_v"), edge_v)?;
                    emission3(&field("radiance"), radiance)?;
                    let area = length(cross(edge_u, edge_v));
                    if !(area > 1e-9 * length(edge_u) * length(edge_v)) {
                        return Err(invalid(field("edge_v"), FieldProblem::ParallelEdges));
                    }
                }
                LightDesc::Environment { radiance } => {
                    emission3(&field("radiance"), radiance)?;
                    environments += 1;
                    if environments > 1 {
                        return Err(invalid(field("type"), FieldProblem::SecondEnvironment));
                    }
                }
            }
        }
        Ok(())
    }

    /// Area lights lie outside the medium's bounding box: every estimator takes the light to reach the medium
    /// through its boundary, and a light's surface inside it would have no defined interface.
    pub(super) fn check_area_lights_outside(&self, filled: &Filled) -> Result<(), InvalidField> {
        let (lo, hi) = filled.bounds();
        for (i, light) in self.lights.iter().enumerate() {
            if let Some((a, b)) = light.area_bounds()
                && (0..3).all(|k| a[k] < hi[k] && b[k] > lo[k])
            {
                return Err(invalid(
                    format!("lights[{i}]"),
                    FieldProblem::LightOverlapsMedium { lo, hi },
                ));
            }
        }
        Ok(())
    }
}
