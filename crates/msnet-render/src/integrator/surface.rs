//! Diffuse planes: the light a plane reflects from the lights (shared by the path tracer and the fast method's
//! surface term), the cosine-weighted bounce of a path, and the fast method's gathering direction with forward
//! lobes for forward-scattering media.

use crate::sampler::Sampler;
use glam::DVec3;
use msnet_medium::Frame;
use rand::RngExt;

use crate::geometry::Plane;
use crate::lights::balance_weight;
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

/// Add to `into`, light by light, what the plane reflects at `x` (normal `n`) from one sample of every light,
/// times `factor` (the path's throughput up to the plane): `factor · albedo/π · cos θ_light · (light value with
/// transmittance)`. With `mis`, an area light's sample is weighted by the balance heuristic against the cosine
/// bounce that will also find it ([`bounce_pdf`]); without, the caller's path ends here and the sample counts
/// whole.
pub(crate) fn add_direct_reflection(
    into: &mut Rgb,
    scene: &RenderScene,
    (plane, x, n): (&Plane, DVec3, DVec3),
    factor: Rgb,
    mis: bool,
    rng: &mut Sampler,
) {
    for inc in scene.incident(x + n * scene.ray_offset, rng) {
        let cos = inc.to_light.dot(n);
        if cos > 0.0 {
            let w = match inc.pdf {
                Some(p) if mis => balance_weight(p, cos * std::f64::consts::FRAC_1_PI),
                _ => 1.0,
            };
            let v = factor * plane.albedo / std::f64::consts::PI * cos * inc.value * w;
            *into += v.finite_or_zero();
        }
    }
}

/// The solid-angle pdf of [`cosine_bounce`] about `n` for the direction `d`, for weighting what the bounce finds
/// on an area light against the light's own sample.
pub(crate) fn bounce_pdf(n: DVec3, d: DVec3) -> f64 {
    d.dot(n).max(0.0) * std::f64::consts::FRAC_1_PI
}

/// A cosine-weighted direction off the plane on the side of `n`. The estimator's weight is the albedo (the
/// BRDF's albedo/π × cos θ over the pdf cos θ/π), the same for every channel's pdf.
pub(crate) fn cosine_bounce(n: DVec3, rng: &mut Sampler) -> DVec3 {
    Frame::from_z(n).to_world(sample_cosine_hemisphere([rng.random(), rng.random()]))
}

/// The largest probability of [`gather_direction`]'s forward lobes: some cosine-weighted directions always
/// remain, so the mixture's pdf covers the whole hemisphere.
pub(crate) const FORWARD_LOBE_MAX: f64 = 0.9;

/// A direction off a diffuse point (normal `n`) for gathering the light of a forward-scattering medium, whose
/// light arrives in narrow lobes: with probability q = min(g, [`FORWARD_LOBE_MAX`]) (g the medium's mean
/// asymmetry) from a Henyey–Greenstein lobe of that g about one of `axes` chosen uniformly, else cosine-weighted.
/// One-sample MIS with the balance heuristic, pdf = q/|axes| Σ p_HG(ω·a) + (1 − q) cos θ/π, so the estimate stays
/// unbiased: returns ω and the factor cos θ/(π pdf) that turns the cosine rule's estimate into this one (1 for
/// the cosine rule), or `None` for a lobe direction below the surface (it carries nothing). For g ≤ 0 or no axes
/// it is [`cosine_bounce`] with the same random numbers.
pub(crate) fn gather_direction(
    scene: &RenderScene,
    n: DVec3,
    axes: &[DVec3],
    rng: &mut Sampler,
) -> Option<(DVec3, f64)> {
    let g = scene.phase.iter().map(|p| p.g()).sum::<f64>() / 3.0;
    let q = g.clamp(0.0, FORWARD_LOBE_MAX);
    if !(q > 0.0) || axes.is_empty() {
        return Some((cosine_bounce(n, rng), 1.0));
    }
    let lobe = msnet_medium::HenyeyGreenstein::new(g).ok()?;
    let w = if rng.random::<f64>() < q {
        let axis = axes[((rng.random::<f64>() * axes.len() as f64) as usize).min(axes.len() - 1)];
        lobe.sample(axis, [rng.random(), rng.random()]).w_out
    } else {
        cosine_bounce(n, rng)
    };
    let cos = w.dot(n);
    if !(cos > 0.0) {
        return None;
    }
    let lobes = axes.iter().map(|a| lobe.eval(w.dot(*a))).sum::<f64>() / axes.len() as f64;
    let pdf = q * lobes + (1.0 - q) * cos * std::f64::consts::FRAC_1_PI;
    Some((w, cos * std::f64::consts::FRAC_1_PI / pdf))
}
