//! Diffuse planes: the light a plane reflects from the lights (shared by the path tracer and the fast method's
//! surface term), and the cosine-weighted bounce of a path.

use glam::DVec3;
use msnet_medium::Frame;
use rand::RngExt;
use rand_pcg::Pcg64Mcg;

use crate::geometry::Plane;
use crate::sampling::sample_cosine_hemisphere;
use crate::scene::{RenderScene, Rgb};

/// The side of a plane that a ray travelling along `d` hits: the normal facing back against `d`.
pub(crate) fn facing_normal(plane: &Plane, d: DVec3) -> DVec3 {
    if plane.frame.z.dot(d) < 0.0 {
        plane.frame.z
    } else {
        -plane.frame.z
    }
}

/// Add to `into`, light by light, what the plane reflects at `x` (normal `n`) from every light, times `factor`
/// (the path's throughput up to the plane): `factor · albedo/π · cos θ_light · (light value with transmittance)`.
pub(crate) fn add_direct_reflection(
    into: &mut Rgb,
    scene: &RenderScene,
    plane: &Plane,
    x: DVec3,
    n: DVec3,
    factor: Rgb,
) {
    for (to_light, value) in scene.incident(x + n * scene.ray_offset) {
        let cos = to_light.dot(n);
        if cos > 0.0 {
            let v = factor * plane.albedo / std::f64::consts::PI * cos * value;
            *into += v.finite_or_zero();
        }
    }
}

/// A cosine-weighted direction off the plane on the side of `n`. The estimator's weight is the albedo (the
/// BRDF's albedo/π × cos θ over the pdf cos θ/π), the same for every channel's pdf.
pub(crate) fn cosine_bounce(n: DVec3, rng: &mut Pcg64Mcg) -> DVec3 {
    Frame::from_z(n).to_world(sample_cosine_hemisphere([rng.random(), rng.random()]))
}
