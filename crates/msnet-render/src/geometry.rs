//! Rays, the medium's boundary, planes, and the camera.

use std::sync::Arc;

use glam::DVec3;
use msnet_artifacts::scene::{Boundary, CameraDesc, LoadedScene, SurfaceDesc};
use msnet_medium::{Frame, Rgb};

use crate::mesh::MeshShape;

/// The medium's boundary as the renderer queries it: an analytic sphere or box, or a triangle mesh with its
/// hierarchy ([`MeshShape`]).
#[derive(Debug, Clone)]
pub enum Shape {
    Sphere { center: [f64; 3], radius: f64 },
    Box { min: [f64; 3], max: [f64; 3] },
    Mesh(Arc<MeshShape>),
}

impl Shape {
    pub fn new(loaded: &LoadedScene) -> Self {
        match (&loaded.scene.medium.boundary, &loaded.mesh) {
            (&Boundary::Sphere { center, radius }, _) => Shape::Sphere { center, radius },
            (&Boundary::Box { min, max }, _) => Shape::Box { min, max },
            (Boundary::Mesh { .. }, Some(mesh)) => Shape::Mesh(Arc::new(MeshShape::new(mesh))),
            (Boundary::Mesh { .. }, None) => unreachable!("a loaded mesh scene holds its mesh"),
        }
    }
}

/// The first interval of a ray's parameter inside the medium boundary, clipped to t ≥ 0; `None` when the ray
/// misses it or only grazes it: an interval shorter than 1e-12 of the boundary's size is a miss, so a ray leaving
/// from a point on the boundary (rounded a hair inside) does not see a zero-length medium again and again. A mesh
/// need not be convex: a ray may have more intervals after this one, found by asking again from its end.
pub fn boundary_interval(boundary: &Shape, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
    match *boundary {
        Shape::Mesh(ref mesh) => mesh.first_interval(o, d),
        Shape::Sphere { center, radius } => {
            let oc = o - DVec3::from(center);
            let b = oc.dot(d);
            let c = oc.length_squared() - radius * radius;
            let disc = b * b - c;
            if disc <= 0.0 {
                return None;
            }
            let s = disc.sqrt();
            // Numerically stable roots.
            let (t0, t1) = (-b - s, -b + s);
            let t0 = t0.max(0.0);
            if t1 - t0 <= 1e-12 * radius {
                return None;
            }
            Some((t0, t1))
        }
        Shape::Box { min, max } => {
            let (mut t0, mut t1) = (0.0_f64, f64::INFINITY);
            for i in 0..3 {
                let inv = 1.0 / d[i];
                let (mut a, mut b) = ((min[i] - o[i]) * inv, (max[i] - o[i]) * inv);
                if a > b {
                    std::mem::swap(&mut a, &mut b);
                }
                if a.is_nan() || b.is_nan() {
                    // Parallel to this slab: inside or out.
                    if o[i] < min[i] || o[i] > max[i] {
                        return None;
                    }
                    continue;
                }
                t0 = t0.max(a);
                t1 = t1.min(b);
            }
            let size = (0..3).map(|i| max[i] - min[i]).fold(0.0, f64::max);
            (t1 - t0 > 1e-12 * size).then_some((t0, t1))
        }
    }
}

/// The two points where the whole line through `q` along `a` (unit) meets the boundary, in the order of `a`;
/// `None` when it misses it or only grazes it ([`boundary_interval`]).
#[inline]
pub fn line_hits(boundary: &Shape, q: DVec3, a: DVec3) -> Option<(DVec3, DVec3)> {
    let (center, radius) = bounding_sphere(boundary);
    // Start the line behind the whole boundary so that both hits have t > 0.
    let back = (q - center).dot(a).abs() + 2.0 * radius + 1.0;
    let origin = q - a * back;
    let (t0, t1) = boundary_interval(boundary, origin, a)?;
    Some((origin + a * t0, origin + a * t1))
}

/// Every point where the whole line through `q` along `a` (unit) crosses the boundary, in the order of `a`: two
/// for a sphere or a box ([`line_hits`]), any even number for a mesh (a torus up to four).
pub fn all_line_hits(boundary: &Shape, q: DVec3, a: DVec3) -> Vec<DVec3> {
    let Shape::Mesh(mesh) = boundary else {
        return line_hits(boundary, q, a).map_or_else(Vec::new, |(h0, h1)| vec![h0, h1]);
    };
    let (center, radius) = bounding_sphere(boundary);
    let back = (q - center).dot(a).abs() + 2.0 * radius + 1.0;
    let origin = q - a * back;
    let mut intervals = Vec::new();
    mesh.intervals_from_outside(origin, a, &mut intervals);
    intervals
        .iter()
        .flat_map(|&(t0, t1)| [origin + a * t0, origin + a * t1])
        .collect()
}

/// For a point `p` on the boundary, the line's other hit along ±`a` (unit): on a sphere p − 2((p − c)·a) a, a
/// dot product instead of an intersection (a tangent line gives p again); on a box or a mesh the farther of
/// [`line_hits`]' two points, `None` where that line only grazes it.
#[inline]
pub fn other_line_hit(boundary: &Shape, p: DVec3, a: DVec3) -> Option<DVec3> {
    match *boundary {
        Shape::Sphere { center, .. } => Some(p - a * (2.0 * (p - DVec3::from(center)).dot(a))),
        Shape::Box { .. } | Shape::Mesh(_) => {
            let (h0, h1) = line_hits(boundary, p, a)?;
            Some(if (h0 - p).length_squared() > (h1 - p).length_squared() {
                h0
            } else {
                h1
            })
        }
    }
}

/// Whether a point is inside the boundary (a mesh: whether a ray from it first leaves the medium).
pub fn inside(boundary: &Shape, p: DVec3) -> bool {
    match *boundary {
        Shape::Sphere { center, radius } => {
            (p - DVec3::from(center)).length_squared() < radius * radius
        }
        Shape::Box { min, max } => (0..3).all(|i| p[i] > min[i] && p[i] < max[i]),
        Shape::Mesh(ref mesh) => mesh.inside(p),
    }
}

/// Distance from a point inside the boundary to the nearest boundary point (0 on or outside it): for a box the
/// nearest face, which also measures edges and corners correctly from inside.
pub fn distance_to_boundary(boundary: &Shape, p: DVec3) -> f64 {
    match *boundary {
        Shape::Sphere { center, radius } => (radius - (p - DVec3::from(center)).length()).max(0.0),
        Shape::Mesh(ref mesh) => {
            if mesh.inside(p) {
                mesh.nearest(p).1
            } else {
                0.0
            }
        }
        Shape::Box { min, max } => (0..3)
            .map(|i| (p[i] - min[i]).min(max[i] - p[i]))
            .fold(f64::INFINITY, f64::min)
            .max(0.0),
    }
}

/// The outward unit normal of the boundary at a point on (or near) it: for a box, the normal of the face nearest
/// to the point (at an edge or a corner, the face it is nearest to by rounding: either is a valid choice); for a
/// mesh, the normal of the triangle nearest to the point.
pub fn boundary_normal(boundary: &Shape, p: DVec3) -> DVec3 {
    match *boundary {
        Shape::Sphere { center, .. } => (p - DVec3::from(center)).normalize_or(DVec3::Z),
        Shape::Mesh(ref mesh) => mesh.nearest(p).2,
        Shape::Box { min, max } => {
            let mut best = (f64::INFINITY, DVec3::Z);
            for i in 0..3 {
                let mut axis = DVec3::ZERO;
                for (dist, sign) in [((p[i] - min[i]).abs(), -1.0), ((max[i] - p[i]).abs(), 1.0)] {
                    if dist < best.0 {
                        axis[i] = sign;
                        best = (dist, axis);
                    }
                }
            }
            best.1
        }
    }
}

/// Bounding sphere of the boundary.
pub fn bounding_sphere(boundary: &Shape) -> (DVec3, f64) {
    let around = |a: DVec3, b: DVec3| ((a + b) * 0.5, (b - a).length() * 0.5);
    match *boundary {
        Shape::Sphere { center, radius } => (center.into(), radius),
        Shape::Box { min, max } => around(min.into(), max.into()),
        Shape::Mesh(ref mesh) => around(mesh.min, mesh.max),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a sphere the dot-product formula finds the same other hit as intersecting the line again, and a
    /// tangent line gives the point itself; on a box it is the farther of the line's hits.
    #[test]
    fn the_other_hit_of_a_line_through_a_boundary_point() {
        let sphere = Shape::Sphere {
            center: [0.3, -0.2, 0.1],
            radius: 1.5,
        };
        let c = DVec3::new(0.3, -0.2, 0.1);
        for (n, a) in [
            (DVec3::new(1.0, 2.0, -0.5), DVec3::new(0.2, -1.0, 0.4)),
            (DVec3::new(-0.3, 0.1, 1.0), DVec3::new(1.0, 1.0, 1.0)),
        ] {
            let (p, a) = (c + n.normalize() * 1.5, a.normalize());
            let (h0, h1) = line_hits(&sphere, p, a).unwrap();
            let far = if (h0 - p).length() > (h1 - p).length() {
                h0
            } else {
                h1
            };
            assert!((other_line_hit(&sphere, p, a).unwrap() - far).length() < 1e-12);
        }
        let p = c + DVec3::Z * 1.5;
        assert_eq!(other_line_hit(&sphere, p, DVec3::X), Some(p));
        let b = Shape::Box {
            min: [-1.0, -0.5, -2.0],
            max: [1.0, 0.5, 2.0],
        };
        let p = DVec3::new(0.2, 0.5, 0.3);
        let q = other_line_hit(&b, p, DVec3::Y).unwrap();
        assert!((q - DVec3::new(0.2, -0.5, 0.3)).length() < 1e-12);
    }

    #[test]
    fn the_ray_offset_follows_the_scene_size_and_the_mean_free_path() {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b;
        // Unit-sized scenes of ordinary density (every fixture): the floor.
        assert_eq!(ray_offset(6.0, 0.026), 1e-9);
        // A large scene: proportional to its size.
        assert!(close(ray_offset(1e4, f64::INFINITY), 1e-6));
        // A dense medium: capped at 1e-6 of the mean free path.
        assert!(close(ray_offset(1.0, 1e-4), 1e-10));
        // Large and dense: the offset must still move a point at the scene's far end.
        for size in [1e6, 1e8, 1e12] {
            let e = ray_offset(size, 1e-4);
            assert!(size + e > size, "{size}: {e}");
        }
        // Non-finite input falls back to a unit scene.
        assert_eq!(ray_offset(f64::NAN, f64::INFINITY), 1e-9);
    }

    #[test]
    fn distances_and_normals() {
        let sphere = Shape::Sphere {
            center: [1.0, 0.0, 0.0],
            radius: 2.0,
        };
        assert!((distance_to_boundary(&sphere, DVec3::new(1.5, 0.0, 0.0)) - 1.5).abs() < 1e-15);
        assert_eq!(
            distance_to_boundary(&sphere, DVec3::new(9.0, 0.0, 0.0)),
            0.0
        );
        let n = boundary_normal(&sphere, DVec3::new(1.0, 2.0, 0.0));
        assert!((n - DVec3::Y).length() < 1e-15);
        let b = Shape::Box {
            min: [-1.0, -0.1, -1.0],
            max: [1.0, 0.1, 1.0],
        };
        assert!((distance_to_boundary(&b, DVec3::new(0.9, 0.0, 0.0)) - 0.1).abs() < 1e-12);
        assert!((distance_to_boundary(&b, DVec3::new(0.0, 0.05, 0.0)) - 0.05).abs() < 1e-12);
        assert_eq!(boundary_normal(&b, DVec3::new(0.3, 0.1, 0.2)), DVec3::Y);
        assert_eq!(boundary_normal(&b, DVec3::new(-1.0, 0.0, 0.2)), -DVec3::X);
        assert_eq!(boundary_normal(&b, DVec3::new(0.2, -0.1, 0.5)), -DVec3::Y);
    }
}

/// A diffuse rectangle (a square plane of the scene, or a rectangle): its centre, its frame (z the normal, x and y
/// along its edges) and its half extents along x and y.
#[derive(Debug, Clone, Copy)]
pub struct Plane {
    pub point: DVec3,
    pub frame: Frame,
    pub half: [f64; 2],
    pub albedo: Rgb,
    /// Hits closer than this are ignored: the scene's [`ray_offset`].
    pub min_t: f64,
}

/// The scene's one ray-offset policy: how far a ray that leaves a surface starts off it, and the closest plane hit
/// a ray takes. `scene_size` is the largest coordinate magnitude that matters (camera, medium, planes), `min_mfp`
/// the shortest mean free path of the medium (infinite without one).
///
/// - 10⁻⁹ scene units for scenes up to 10 units across (every fixture scene: their images are unchanged by
///   this policy), growing as 10⁻¹⁰ × the size beyond, about 10⁵ ulps above the coordinates' rounding;
/// - at most 10⁻⁶ of the shortest mean free path, so a ray skips no medium worth a sample (at σt = 10⁴ per
///   unit, DESIGN.md §8's densest, that is 10⁻¹⁰);
/// - never below 64 ulps of the scene's coordinates, so that a ray cannot hit the surface it leaves; where this
///   and the mean-free-path cap collide, geometry wins.
pub fn ray_offset(scene_size: f64, min_mfp: f64) -> f64 {
    let size = if scene_size.is_finite() {
        scene_size.abs()
    } else {
        1.0
    };
    let by_size = (1e-10 * size).max(1e-9);
    let capped = if min_mfp > 0.0 {
        by_size.min(1e-6 * min_mfp)
    } else {
        by_size
    };
    capped.max(64.0 * f64::EPSILON * size)
}

impl Plane {
    /// The scene's surface, ignoring hits closer than `min_t`.
    pub fn new(desc: &SurfaceDesc, min_t: f64) -> Self {
        let (frame, half) = match *desc {
            SurfaceDesc::Plane { normal, size, .. } => (
                Frame::from_z(DVec3::from(normal).normalize()),
                [size * 0.5; 2],
            ),
            SurfaceDesc::Rectangle { edge_u, edge_v, .. } => {
                let (u, v) = (DVec3::from(edge_u), DVec3::from(edge_v));
                let (x, z) = (u.normalize(), u.cross(v).normalize());
                let frame = Frame {
                    x,
                    y: z.cross(x),
                    z,
                };
                (frame, [u.length() * 0.5, v.length() * 0.5])
            }
        };
        Plane {
            point: desc.center_and_half_edges().0.into(),
            frame,
            half,
            albedo: desc.albedo().into(),
            min_t,
        }
    }

    /// Ray parameter of the hit, if within ([`Plane::min_t`], t_max).
    pub fn hit(&self, o: DVec3, d: DVec3, t_max: f64) -> Option<f64> {
        let n = self.frame.z;
        let denom = d.dot(n);
        if denom.abs() < 1e-12 {
            return None;
        }
        let t = (self.point - o).dot(n) / denom;
        if !(t > self.min_t && t < t_max) {
            return None;
        }
        let local = self.frame.to_local(o + d * t - self.point);
        (local.x.abs() <= self.half[0] && local.y.abs() <= self.half[1]).then_some(t)
    }
}

/// Pinhole camera; pixel (0, 0) is the top-left.
#[derive(Debug, Clone, Copy)]
pub struct Camera {
    pub origin: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    tan_half: f64,
    pub width: usize,
    pub height: usize,
}

impl Camera {
    pub fn new(desc: &CameraDesc) -> Self {
        let origin = DVec3::from(desc.origin);
        let forward = (DVec3::from(desc.target) - origin).normalize();
        let right = forward.cross(DVec3::from(desc.up)).normalize();
        let up = right.cross(forward);
        Self {
            origin,
            forward,
            right,
            up,
            tan_half: (desc.fov_y_deg.to_radians() * 0.5).tan(),
            width: desc.width as usize,
            height: desc.height as usize,
        }
    }

    /// Direction through the image point (x, y) in pixels (continuous).
    pub fn direction(&self, x: f64, y: f64) -> DVec3 {
        let aspect = self.width as f64 / self.height as f64;
        let sx = (2.0 * x / self.width as f64 - 1.0) * self.tan_half * aspect;
        let sy = (1.0 - 2.0 * y / self.height as f64) * self.tan_half;
        (self.forward + self.right * sx + self.up * sy).normalize()
    }
}
