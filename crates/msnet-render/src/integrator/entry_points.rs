//! Camera-driven sampling of the entry points of light into the medium (the BSSRDF importance sampling of King et
//! al. 2013 and pbrt-v3's `SeparableBSSRDF::Sample_Sp`, applied to the order ≥ 3 table): for a receiver x on a
//! camera segment, entry points p on the boundary are drawn with a density that follows the fall-off of J around
//! x, so that every pixel sees the entry points that light it instead of the few light paths that happened to land
//! near it.
//!
//! **Probe rays.** A frame (n, u, v) is built on the normal n of the boundary point nearest to x. One axis a is
//! chosen (n with probability 1/2, u and v with 1/4 each); a radius r and an angle φ give the offset
//! q = x + r(cos φ e₁ + sin φ e₂) in the plane ⟂ a; the line q + s a meets the (convex) boundary twice, and the
//! hit nearer to x is taken with probability 0.8 (the other one is usually the far side of the object). The area
//! density of p on the boundary is then, summing over the three ways the same point could have been drawn (a
//! one-sample MIS over the axes, balance heuristic):
//!
//! ```text
//! pdf_A(p) = Σ_a P(a) · f₂(r_a) · |n_p · a| · P(p | line through p along a),
//! r_a = |(p − x) − ((p − x)·a) a|,
//! ```
//!
//! with f₂ the planar density of the offset; the last factor needs the other hit of each axis's line through p.
//! A line through a convex body meets its boundary exactly twice (once at a tangent, a set of measure zero), so
//! the density is exact for spheres and boxes.
//!
//! **Radial profile.** The planar density f₂ of the offset is a mixture, half of it a dipole-like profile
//! f_s(r) = s / (2π (r² + s²)^{3/2}) with s = h_x + z̄_b (the receiver's distance to the boundary plus the mean
//! extrapolation distance): the image model's field seen from a receiver at depth h falls off as h z_b/r³ beyond
//! r ≈ s, so most of the light comes from within a few s of the point above x. The other half is Gamma(2, 1/κ_i)
//! (planar density κ_i² e^{−κ_i r}/(2π)) over the three channels' similarity-relation decay rates κ_c (the far
//! field of J, `msnet_table::grid::similarity_decay_rate`) and a near-field component κ = σ̄t/3, for receivers
//! lit from far away (the unlit side of an object) and for the infinite model.

use glam::DVec3;
use msnet_medium::Frame;
use rand::RngExt;
use rand_pcg::Pcg64Mcg;

use crate::geometry::{boundary_interval, boundary_normal, bounding_sphere, distance_to_boundary};
use crate::scene::RenderScene;

/// Probability of taking, of a probe line's two hits, the one nearer to the receiver (the far one is usually the
/// other side of the object).
const NEAR_HIT: f64 = 0.8;

/// Probability of each probe axis: the nearest boundary normal, then the two tangents.
const AXIS_PROBABILITY: [f64; 3] = [0.5, 0.25, 0.25];

/// Share of the dipole-like component in the radial mixture.
const DIPOLE_SHARE: f64 = 0.75;

/// The mixture of planar radial profiles (module docs).
#[derive(Debug, Clone, Copy)]
pub(crate) struct RadialProfile {
    kappa: [f64; 4],
    /// The mean extrapolation distance added to the receiver's depth in the dipole component's scale.
    z_b: f64,
}

impl RadialProfile {
    /// The profile for a scene's medium (decay rates per scene unit) and the boundary model's mean z_b.
    pub fn for_scene(scene: &RenderScene, z_b: f64) -> Self {
        let mut kappa = [0.0; 4];
        for (c, k) in kappa.iter_mut().take(3).enumerate() {
            let st = scene.sigma_t[c];
            let albedo = if st > 0.0 { scene.sigma_s[c] / st } else { 0.0 };
            *k = msnet_table::grid::similarity_decay_rate(albedo, scene.phase[c].g()) * st;
        }
        kappa[3] = scene.mean_sigma_t() / 3.0;
        // A channel without absorption has no far-field decay: fall back to the near-field rate scaled down, so
        // the profile still has a finite mean (the shape's size bounds what the probes can reach).
        let floor = kappa[3] * 1e-3;
        kappa.iter_mut().for_each(|k| *k = k.max(floor));
        // Without an image model, the dipole scale is one mean free path.
        let z_b = if z_b > 0.0 {
            z_b
        } else {
            1.0 / scene.mean_sigma_t().max(1e-300)
        };
        Self { kappa, z_b }
    }

    /// The dipole component's scale for a receiver at distance `depth` from the boundary.
    pub fn scale(&self, depth: f64) -> f64 {
        depth + self.z_b
    }

    /// A radius for the dipole scale `s`.
    pub fn sample(&self, s: f64, u: [f64; 3]) -> f64 {
        if u[0] < DIPOLE_SHARE {
            // F(r) = 1 − s/√(r² + s²).
            let v = 1.0 - u[1];
            return s * (1.0 / (v * v) - 1.0).max(0.0).sqrt();
        }
        let i = (((u[0] - DIPOLE_SHARE) / (1.0 - DIPOLE_SHARE) * 4.0) as usize).min(3);
        -((1.0 - u[1]).ln() + (1.0 - u[2]).ln()) / self.kappa[i]
    }

    /// The planar density f₂ at radius r (per unit area of the plane) for the dipole scale `s`.
    pub fn planar_pdf(&self, s: f64, r: f64) -> f64 {
        let gamma = self
            .kappa
            .iter()
            .map(|k| k * k * (-k * r).exp())
            .sum::<f64>()
            / 4.0;
        let dipole = s / (r * r + s * s).powf(1.5);
        (DIPOLE_SHARE * dipole + (1.0 - DIPOLE_SHARE) * gamma) / (2.0 * std::f64::consts::PI)
    }
}

/// A sampled entry point: position, the boundary's outward normal there, and the area density.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EntrySample {
    pub p: DVec3,
    pub normal: DVec3,
    pub pdf_area: f64,
}

/// Draw an entry point on the boundary around the receiver `x`; `None` when the probe line misses the boundary.
pub(crate) fn sample_entry_point(
    scene: &RenderScene,
    profile: &RadialProfile,
    x: DVec3,
    rng: &mut Pcg64Mcg,
) -> Option<EntrySample> {
    let axes = probe_axes(scene, x);
    let u: f64 = rng.random();
    let a = if u < AXIS_PROBABILITY[0] {
        0
    } else if u < AXIS_PROBABILITY[0] + AXIS_PROBABILITY[1] {
        1
    } else {
        2
    };
    let (e1, e2) = (axes[(a + 1) % 3], axes[(a + 2) % 3]);
    let scale = profile.scale(distance_to_boundary(&scene.boundary, x));
    let r = profile.sample(scale, [rng.random(), rng.random(), rng.random()]);
    let phi = 2.0 * std::f64::consts::PI * rng.random::<f64>();
    let q = x + (e1 * phi.cos() + e2 * phi.sin()) * r;
    let (h0, h1) = line_hits(scene, q, axes[a])?;
    let p = if rng.random::<f64>() < choice_probability(x, h0, h1) {
        h0
    } else {
        h1
    };
    let normal = boundary_normal(&scene.boundary, p);
    let pdf_area = entry_pdf(scene, profile, scale, &axes, x, p, normal);
    (pdf_area > 0.0 && pdf_area.is_finite()).then_some(EntrySample {
        p,
        normal,
        pdf_area,
    })
}

/// The two points where the line through `q` along `a` meets the boundary.
fn line_hits(scene: &RenderScene, q: DVec3, a: DVec3) -> Option<(DVec3, DVec3)> {
    let (center, radius) = bounding_sphere(&scene.boundary);
    // Start the line behind the whole boundary so that both hits have t > 0.
    let back = (q - center).dot(a).abs() + 2.0 * radius + 1.0;
    let origin = q - a * back;
    let (t0, t1) = boundary_interval(&scene.boundary, origin, a)?;
    Some((origin + a * t0, origin + a * t1))
}

/// The probability that a probe along `a` through p picks p: p is one of the line's two hits, and the nearer
/// one to x is picked with probability [`NEAR_HIT`].
fn hit_choice_probability(scene: &RenderScene, x: DVec3, p: DVec3, a: DVec3) -> f64 {
    let Some((h0, h1)) = line_hits(scene, p, a) else {
        return 0.5;
    };
    let other = if (h0 - p).length_squared() > (h1 - p).length_squared() {
        h0
    } else {
        h1
    };
    choice_probability(x, p, other)
}

/// The probability of picking hit `p` rather than `other`: [`NEAR_HIT`] for the nearer one to x, ½ for a tie
/// (a line perpendicular to x's nearest normal through a sphere has its two hits at exactly equal distances, so
/// the rule must not depend on rounding). Symmetric: the two hits' probabilities sum to 1.
fn choice_probability(x: DVec3, p: DVec3, other: DVec3) -> f64 {
    let (dp, dq) = ((p - x).length(), (other - x).length());
    let tie = 1e-6 * (dp + dq);
    if dp < dq - tie {
        NEAR_HIT
    } else if dp > dq + tie {
        1.0 - NEAR_HIT
    } else {
        0.5
    }
}

/// The probe axes for a receiver: the normal of its nearest boundary point and two tangents.
fn probe_axes(scene: &RenderScene, x: DVec3) -> [DVec3; 3] {
    let n = boundary_normal(&scene.boundary, x);
    let f = Frame::from_z(n);
    [n, f.x, f.y]
}

/// The area density of [`sample_entry_point`] at p (normal `normal`), over all three axes.
fn entry_pdf(
    scene: &RenderScene,
    profile: &RadialProfile,
    scale: f64,
    axes: &[DVec3; 3],
    x: DVec3,
    p: DVec3,
    normal: DVec3,
) -> f64 {
    let rel = p - x;
    let mut pdf = 0.0;
    for (a, prob) in axes.iter().zip(AXIS_PROBABILITY) {
        let r = (rel - *a * rel.dot(*a)).length();
        let cos = normal.dot(*a).abs();
        if cos > 0.0 {
            pdf +=
                prob * profile.planar_pdf(scale, r) * cos * hit_choice_probability(scene, x, p, *a);
        }
    }
    pdf
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ over the boundary of pdf_A dA = P(probe hits): the density integrates to the fraction of probes that
    /// hit, estimated by counting; the integral by uniform area sampling of the boundary. Spheres and boxes,
    /// receivers near the boundary, at the centre and in a corner.
    #[test]
    fn the_area_density_integrates_to_the_hit_fraction() {
        let sphere = r#"{"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}"#;
        let slab = r#"{"shape": "box", "min": [-1.5, -0.1, -1.0], "max": [1.5, 0.1, 1.0]}"#;
        let cases = [
            (sphere, DVec3::new(0.2, 0.5, -0.1)),
            (sphere, DVec3::new(0.0, 0.0, 0.0)),
            (sphere, DVec3::new(0.0, 0.97, 0.1)),
            (slab, DVec3::new(0.3, 0.05, 0.2)),
            (slab, DVec3::new(1.45, -0.08, 0.95)),
        ];
        for (k, (boundary, x)) in cases.into_iter().enumerate() {
            let json = format!(
                r#"{{"camera": {{"origin": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 40, "width": 4, "height": 4}},
                "medium": {{"sigma_s": [2.0, 3.0, 4.0], "sigma_a": [0.5, 0.5, 0.5], "g": 0.0, "boundary": {boundary}, "interface": "index_matched"}},
                "lights": [{{"type": "point", "position": [2, 3, 2], "intensity": [1, 1, 1]}}]}}"#
            );
            let scene = RenderScene::new(&msnet_artifacts::scene::parse_scene(&json).unwrap());
            let profile = RadialProfile::for_scene(&scene, 0.02);
            let mut rng = <Pcg64Mcg as rand::SeedableRng>::seed_from_u64(7 + k as u64);
            let n = 200_000;
            let hits = (0..n)
                .filter(|_| sample_entry_point(&scene, &profile, x, &mut rng).is_some())
                .count();
            let fraction = hits as f64 / n as f64;
            let axes = probe_axes(&scene, x);
            let scale = profile.scale(distance_to_boundary(&scene.boundary, x));
            let (mut sum, mut sq) = (0.0, 0.0);
            for _ in 0..n {
                let (p, normal, area) = uniform_boundary_point(&scene.boundary, &mut rng);
                let v = entry_pdf(&scene, &profile, scale, &axes, x, p, normal) * area;
                sum += v;
                sq += v * v;
            }
            let mean = sum / n as f64;
            let se = ((sq / n as f64 - mean * mean) / n as f64).sqrt();
            let se_frac = (fraction * (1.0 - fraction) / n as f64).sqrt();
            assert!(
                (mean - fraction).abs() < 5.0 * (se * se + se_frac * se_frac).sqrt(),
                "case {k}: ∫ pdf dA = {mean} ± {se}, hit fraction {fraction} ± {se_frac}"
            );
        }
    }

    /// A point uniform on the boundary's area, its outward normal, and the total area.
    fn uniform_boundary_point(
        boundary: &msnet_artifacts::scene::Boundary,
        rng: &mut Pcg64Mcg,
    ) -> (DVec3, DVec3, f64) {
        use msnet_artifacts::scene::Boundary;
        match *boundary {
            Boundary::Sphere { center, radius } => {
                let n = msnet_medium::sample_uniform_sphere([rng.random(), rng.random()]);
                (
                    DVec3::from(center) + n * radius,
                    n,
                    4.0 * std::f64::consts::PI * radius * radius,
                )
            }
            Boundary::Box { min, max } => {
                let (lo, hi) = (DVec3::from(min), DVec3::from(max));
                let e = hi - lo;
                let faces = [
                    e.y * e.z,
                    e.y * e.z,
                    e.x * e.z,
                    e.x * e.z,
                    e.x * e.y,
                    e.x * e.y,
                ];
                let total: f64 = faces.iter().sum();
                let mut u = rng.random::<f64>() * total;
                let mut f = 0;
                while f < 5 && u > faces[f] {
                    u -= faces[f];
                    f += 1;
                }
                let mut p = lo + e * DVec3::new(rng.random(), rng.random(), rng.random());
                let axis = f / 2;
                let mut n = DVec3::ZERO;
                if f % 2 == 0 {
                    p[axis] = lo[axis];
                    n[axis] = -1.0;
                } else {
                    p[axis] = hi[axis];
                    n[axis] = 1.0;
                }
                (p, n, total)
            }
        }
    }
}
