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
//! the density is exact for spheres and boxes. A line through a mesh may cross it 2k times (a torus up to four):
//! every crossing is a candidate, the preferred one by the same rule taken with [`NEAR_HIT`] and the others
//! sharing the rest equally, and the density evaluates that rule on each axis's whole line through p, so it
//! stays exact.
//!
//! **Probes toward the light.** In a forward-scattering medium J is peaked along the beam, so a receiver is lit
//! mostly from the entry point where the straight line toward the light crosses the boundary, which can be the far
//! side of a thin object (under the forward box, g = 0.9, lit from above, a receiver near the bottom face). The
//! caller may give directions toward the lights; each becomes one more probe
//! axis a, taken with probability ḡ/m in all (ḡ the channels' mean g clamped to [0, ½], m the number of such
//! axes; the three boundary axes share the rest in the proportions above), and of its line's two hits the one
//! on the light's side (the larger parameter along a) is taken with probability [`NEAR_HIT`]. The MIS sum above
//! runs over every axis, so the estimate stays unbiased whatever ḡ is; ḡ only moves samples to where a forward
//! lobe puts the light. Around such an axis the light is also narrower than the dipole profile: a receiver at a
//! distance ℓ from the boundary along a sees the forward lobe of the light that entered within about
//! ℓ √(1 − ḡ) of the axis (the spread of a few scatterings of mean cosine ḡ). So half of a light axis's radii
//! come from the dipole-like profile of scale ℓ √(1 − ḡ), the other half from the mixture above. (Without it,
//! under the forward box, a receiver 3 mfp below the entry point drew its entry points over 9 mfp while J's
//! lobe there is under 1 mfp wide: single samples 10³ times the pixel's value.)
//!
//! **Radial profile.** The planar density f₂ of the offset is a mixture, half of it a dipole-like profile
//! f_s(r) = s / (2π (r² + s²)^{3/2}) with s = h_x + z̄_b (the receiver's distance to the boundary plus the mean
//! extrapolation distance): the image model's field seen from a receiver at depth h falls off as h z_b/r³ beyond
//! r ≈ s, so most of the light comes from within a few s of the point above x. The other half is Gamma(2, 1/κ_i)
//! (planar density κ_i² e^{−κ_i r}/(2π)) over the three channels' similarity-relation decay rates κ_c (the far
//! field of J, `msnet_table::grid::similarity_decay_rate`) and a near-field component κ = σ̄t/3, for receivers
//! lit from far away (the unlit side of an object) and for the infinite model.

use crate::sampler::Sampler;
use glam::DVec3;
use msnet_medium::Frame;
use rand::RngExt;

use crate::geometry::{
    Shape, all_line_hits, boundary_interval, boundary_normal, distance_to_boundary, line_hits,
    other_line_hit,
};
use crate::scene::RenderScene;

/// Probability of taking, of a probe line's two hits, the one nearer to the receiver (the far one is usually the
/// other side of the object).
const NEAR_HIT: f64 = 0.8;

/// Probability of each probe axis: the nearest boundary normal, then the two tangents.
const AXIS_PROBABILITY: [f64; 3] = [0.5, 0.25, 0.25];

/// Share of the dipole-like component in the radial mixture.
const DIPOLE_SHARE: f64 = 0.75;

/// Probe axes toward the light at most (more directions than this are ignored).
pub(crate) const MAX_LIGHT_AXES: usize = 4;

/// Largest share of the probes along the axes toward the light.
const LIGHT_AXES_MAX_SHARE: f64 = 0.5;

/// How a probe line's hit is chosen: the one nearer to the receiver, or the one on the light's side.
#[derive(Debug, Clone, Copy, PartialEq)]
enum HitRule {
    Nearer,
    Along(DVec3),
}

/// Share of a light axis's radii drawn from its narrow forward-lobe profile (module docs).
const LOBE_SHARE: f64 = 0.5;

/// The probe axes of one receiver: the boundary's three, then those toward the light, with their probabilities
/// and (light axes) the scale of their narrow profile.
#[derive(Debug, Clone, Copy)]
struct ProbeAxes {
    axis: [DVec3; 3 + MAX_LIGHT_AXES],
    probability: [f64; 3 + MAX_LIGHT_AXES],
    lobe_scale: [f64; 3 + MAX_LIGHT_AXES],
    count: usize,
}

impl ProbeAxes {
    /// The axes for receiver `x`: its nearest boundary normal, two tangents, and each direction of `toward`
    /// (unit vectors; at most [`MAX_LIGHT_AXES`]) with the share ḡ of the module docs.
    fn new(scene: &RenderScene, x: DVec3, toward: &[DVec3]) -> Self {
        let n = boundary_normal(&scene.boundary, x);
        let f = Frame::from_z(n);
        let mut axes = Self {
            axis: [DVec3::ZERO; 3 + MAX_LIGHT_AXES],
            probability: [0.0; 3 + MAX_LIGHT_AXES],
            lobe_scale: [0.0; 3 + MAX_LIGHT_AXES],
            count: 3,
        };
        axes.axis[..3].copy_from_slice(&[n, f.x, f.y]);
        let toward = &toward[..toward.len().min(MAX_LIGHT_AXES)];
        let g = scene.phase.iter().map(|p| p.g()).sum::<f64>() / 3.0;
        let share = if toward.is_empty() {
            0.0
        } else {
            g.clamp(0.0, LIGHT_AXES_MAX_SHARE)
        };
        for (i, p) in AXIS_PROBABILITY.iter().enumerate() {
            axes.probability[i] = p * (1.0 - share);
        }
        // Not below a hundredth of a mean free path, so that the density stays finite at a receiver on the
        // boundary.
        let floor = 1e-2 / scene.mean_sigma_t().max(1e-300);
        for &a in toward {
            axes.axis[axes.count] = a;
            axes.probability[axes.count] = share / toward.len() as f64;
            // Only an axis that can be drawn needs its narrow profile (an isotropic medium has share 0).
            if share > 0.0 {
                let along =
                    boundary_interval(&scene.boundary, x, a).map_or(0.0, |(_, t1)| t1.max(0.0));
                axes.lobe_scale[axes.count] = (along * (1.0 - g).max(0.0).sqrt()).max(floor);
            }
            axes.count += 1;
        }
        axes
    }

    /// A radius for axis `i` (dipole scale `scale` of the mixture): the mixture's, or for a light axis half the
    /// time its narrow profile's.
    fn sample_radius(&self, i: usize, profile: &RadialProfile, scale: f64, u: [f64; 4]) -> f64 {
        if i >= 3 && u[3] < LOBE_SHARE {
            return profile.sample_dipole(self.lobe_scale[i], u[1]);
        }
        profile.sample(scale, [u[0], u[1], u[2]])
    }

    /// The planar density of [`Self::sample_radius`] at r.
    fn planar_pdf(&self, i: usize, profile: &RadialProfile, scale: f64, r: f64) -> f64 {
        let mixture = profile.planar_pdf(scale, r);
        if i < 3 {
            return mixture;
        }
        LOBE_SHARE * dipole_planar_pdf(self.lobe_scale[i], r) + (1.0 - LOBE_SHARE) * mixture
    }

    fn iter(&self) -> impl Iterator<Item = (usize, DVec3, f64, HitRule)> + '_ {
        (0..self.count).map(|i| {
            let rule = if i < 3 {
                HitRule::Nearer
            } else {
                HitRule::Along(self.axis[i])
            };
            (i, self.axis[i], self.probability[i], rule)
        })
    }

    /// An axis index drawn by the probabilities from the uniform `u`.
    fn pick(&self, u: f64) -> usize {
        let mut acc = 0.0;
        for i in 0..self.count {
            acc += self.probability[i];
            if u < acc {
                return i;
            }
        }
        self.count - 1
    }
}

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

    /// A radius of the dipole-like component alone, of scale `s`: F(r) = 1 − s/√(r² + s²).
    fn sample_dipole(&self, s: f64, u: f64) -> f64 {
        let v = 1.0 - u;
        s * (1.0 / (v * v) - 1.0).max(0.0).sqrt()
    }

    /// A radius for the dipole scale `s`.
    pub fn sample(&self, s: f64, u: [f64; 3]) -> f64 {
        if u[0] < DIPOLE_SHARE {
            return self.sample_dipole(s, u[1]);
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
        DIPOLE_SHARE * dipole_planar_pdf(s, r)
            + (1.0 - DIPOLE_SHARE) * gamma / (2.0 * std::f64::consts::PI)
    }
}

/// The planar density of the dipole-like profile of scale s at radius r: s / (2π (r² + s²)^{3/2}).
fn dipole_planar_pdf(s: f64, r: f64) -> f64 {
    let q = r * r + s * s;
    s / (q * q.sqrt() * 2.0 * std::f64::consts::PI)
}

/// A sampled entry point: position, the boundary's outward normal there, and the area density.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EntrySample {
    pub p: DVec3,
    pub normal: DVec3,
    pub pdf_area: f64,
}

/// Draw an entry point on the boundary around the receiver `x`, with extra probe axes `toward` where the light
/// comes from (module docs); `None` when the probe line misses the boundary.
pub(crate) fn sample_entry_point(
    scene: &RenderScene,
    profile: &RadialProfile,
    x: DVec3,
    toward: &[DVec3],
    rng: &mut Sampler,
) -> Option<EntrySample> {
    let axes = ProbeAxes::new(scene, x, toward);
    let a = axes.pick(rng.random());
    let (_, axis, _, rule) = axes.iter().nth(a)?;
    let (e1, e2) = if a < 3 {
        (axes.axis[(a + 1) % 3], axes.axis[(a + 2) % 3])
    } else {
        let f = Frame::from_z(axis);
        (f.x, f.y)
    };
    let scale = profile.scale(distance_to_boundary(&scene.boundary, x));
    let u = [rng.random(), rng.random(), rng.random()];
    // The fourth number only for light axes, so that renders without them keep their random streams.
    let lobe_u = if a >= 3 { rng.random() } else { 1.0 };
    let r = axes.sample_radius(a, profile, scale, [u[0], u[1], u[2], lobe_u]);
    let phi = 2.0 * std::f64::consts::PI * rng.random::<f64>();
    let q = x + (e1 * phi.cos() + e2 * phi.sin()) * r;
    let mut line = Vec::new();
    let p = if let Shape::Mesh(_) = scene.boundary {
        line = all_line_hits(&scene.boundary, q, axis);
        pick_of_many(&line, rule, x, rng.random())?
    } else {
        let (h0, h1) = line_hits(&scene.boundary, q, axis)?;
        if rng.random::<f64>() < choice_probability(rule, x, h0, h1) {
            h0
        } else {
            h1
        }
    };
    let normal = boundary_normal(&scene.boundary, p);
    // The probe's own line is p's line along that axis: its hits need not be found again.
    let pdf_area = entry_pdf(scene, profile, scale, &axes, x, (p, normal), (a, &line));
    (pdf_area > 0.0 && pdf_area.is_finite()).then_some(EntrySample {
        p,
        normal,
        pdf_area,
    })
}

/// The rank of hit `h` under `rule` (smaller is preferred): the distance to x, or for [`HitRule::Along`] minus
/// the parameter along the axis.
fn rank_key(rule: HitRule, x: DVec3, h: DVec3) -> f64 {
    match rule {
        HitRule::Nearer => (h - x).length(),
        HitRule::Along(a) => -(h - x).dot(a),
    }
}

/// The probability of hit `i` of a mesh's line through `hits` (any even number of them): [`NEAR_HIT`] for the
/// preferred one under `rule`, the rest shared equally by the others, 1 for a single hit. Two hits give the
/// convex shapes' rule ([`choice_probability`]) but for exact ties, which have measure zero on a mesh.
fn many_choice_probability(hits: &[DVec3], i: usize, rule: HitRule, x: DVec3) -> f64 {
    if hits.len() < 2 {
        return 1.0;
    }
    let best = (0..hits.len())
        .min_by(|&a, &b| rank_key(rule, x, hits[a]).total_cmp(&rank_key(rule, x, hits[b])))
        .unwrap_or(0);
    if i == best {
        NEAR_HIT
    } else {
        (1.0 - NEAR_HIT) / (hits.len() - 1) as f64
    }
}

/// One of a mesh line's hits drawn by [`many_choice_probability`] from the uniform `u`.
fn pick_of_many(hits: &[DVec3], rule: HitRule, x: DVec3, u: f64) -> Option<DVec3> {
    let mut acc = 0.0;
    for (i, &h) in hits.iter().enumerate() {
        acc += many_choice_probability(hits, i, rule, x);
        if u < acc {
            return Some(h);
        }
    }
    hits.last().copied()
}

/// The probability that a probe along `a` through p picks p: p is one of the line's hits (two on a sphere or a
/// box), chosen by `rule`. A line that only grazes the boundary gives ½. On a mesh `known` are the line's hits
/// where the caller has them (empty: found here).
fn hit_choice_probability(
    scene: &RenderScene,
    (x, p): (DVec3, DVec3),
    a: DVec3,
    rule: HitRule,
    known: &[DVec3],
) -> f64 {
    if let Shape::Mesh(_) = scene.boundary {
        let found;
        let hits = if known.is_empty() {
            found = all_line_hits(&scene.boundary, p, a);
            &found
        } else {
            known
        };
        let Some(i) = (0..hits.len()).min_by(|&i, &j| {
            (hits[i] - p)
                .length_squared()
                .total_cmp(&(hits[j] - p).length_squared())
        }) else {
            return 0.5;
        };
        return many_choice_probability(hits, i, rule, x);
    }
    match other_line_hit(&scene.boundary, p, a) {
        Some(other) => choice_probability(rule, x, p, other),
        None => 0.5,
    }
}

/// The probability of picking hit `p` rather than `other`. [`HitRule::Nearer`]: [`NEAR_HIT`] for the nearer one
/// to x, ½ for a tie (a line perpendicular to x's nearest normal through a sphere has its two hits at exactly
/// equal distances, so the rule must not depend on rounding). [`HitRule::Along`]: [`NEAR_HIT`] for the one
/// farther along the axis. Symmetric: the two hits' probabilities sum to 1.
fn choice_probability(rule: HitRule, x: DVec3, p: DVec3, other: DVec3) -> f64 {
    let (dp, dq) = match rule {
        HitRule::Nearer => ((p - x).length(), (other - x).length()),
        // The hit farther along a is the "nearer" one in the ordering below.
        HitRule::Along(a) => (-(p - x).dot(a), -(other - x).dot(a)),
    };
    let tie = 1e-6 * ((p - x).length() + (other - x).length());
    if dp < dq - tie {
        NEAR_HIT
    } else if dp > dq + tie {
        1.0 - NEAR_HIT
    } else {
        0.5
    }
}

/// The area density of [`sample_entry_point`] at p (normal `normal`), over all axes; `known` is an axis whose
/// line through p has its mesh hits already found (empty where none has).
fn entry_pdf(
    scene: &RenderScene,
    profile: &RadialProfile,
    scale: f64,
    axes: &ProbeAxes,
    x: DVec3,
    (p, normal): (DVec3, DVec3),
    known: (usize, &[DVec3]),
) -> f64 {
    let rel = p - x;
    let mut pdf = 0.0;
    for (i, a, prob, rule) in axes.iter() {
        let r = (rel - a * rel.dot(a)).length();
        let cos = normal.dot(a).abs();
        if cos > 0.0 && prob > 0.0 {
            pdf += prob
                * axes.planar_pdf(i, profile, scale, r)
                * cos
                * hit_choice_probability(
                    scene,
                    (x, p),
                    a,
                    rule,
                    if i == known.0 { known.1 } else { &[] },
                );
        }
    }
    pdf
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Shape;

    /// The density is the sampler's: ∫ over the boundary of pdf_A dA = P(probe hits) (the fraction of probes
    /// that hit, by counting; the integral by uniform area sampling of the boundary), and for a test function f
    /// peaked on one side, E[f(p)/pdf_A(p)] over the sampler = ∫ f dA (which the normalisation alone would not
    /// see if a hit rule were reversed in the density). Spheres and boxes, receivers near the boundary, at the
    /// centre and in a corner; isotropic (no light axes) and forward-scattering with one and two light axes.
    #[test]
    fn the_area_density_is_the_samplers() {
        let sphere = r#"{"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}"#;
        let slab = r#"{"shape": "box", "min": [-1.5, -0.1, -1.0], "max": [1.5, 0.1, 1.0]}"#;
        let cases = [
            (sphere, DVec3::new(0.2, 0.5, -0.1)),
            (sphere, DVec3::new(0.0, 0.0, 0.0)),
            (sphere, DVec3::new(0.0, 0.97, 0.1)),
            (slab, DVec3::new(0.3, 0.05, 0.2)),
            (slab, DVec3::new(1.45, -0.08, 0.95)),
        ];
        let light = DVec3::new(2.0, 3.0, 2.0);
        let mut k = 0;
        for (boundary, x) in cases {
            for (g, axes_toward) in [(0.0, 0), (0.9, 1), (0.3, 2)] {
                k += 1;
                let json = format!(
                    r#"{{"camera": {{"origin": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 40, "width": 4, "height": 4}},
                    "medium": {{"sigma_s": [2.0, 3.0, 4.0], "sigma_a": [0.5, 0.5, 0.5], "g": {g}, "boundary": {boundary}, "interface": "index_matched"}},
                    "lights": [{{"type": "point", "position": [2, 3, 2], "intensity": [1, 1, 1]}}]}}"#
                );
                let scene = RenderScene::new(&msnet_artifacts::scene::parse_scene(&json).unwrap());
                let toward = [
                    (light - x).normalize(),
                    DVec3::new(0.3, -1.0, 0.2).normalize(),
                ];
                let toward = &toward[..axes_toward];
                let profile = RadialProfile::for_scene(&scene, 0.02);
                // f: a bump on the boundary's light side, where the light axes send their probes.
                let bump =
                    |p: DVec3| (-(p - DVec3::new(0.4, 1.0, 0.4)).length_squared() / 0.3).exp();
                let mut rng = <Sampler as rand::SeedableRng>::seed_from_u64(7 + k as u64);
                let n = 200_000;
                let (mut hits, mut is_sum, mut is_sq) = (0, 0.0, 0.0);
                for _ in 0..n {
                    if let Some(e) = sample_entry_point(&scene, &profile, x, toward, &mut rng) {
                        hits += 1;
                        let v = bump(e.p) / e.pdf_area;
                        is_sum += v;
                        is_sq += v * v;
                    }
                }
                let fraction = hits as f64 / n as f64;
                let axes = ProbeAxes::new(&scene, x, toward);
                let scale = profile.scale(distance_to_boundary(&scene.boundary, x));
                let (mut sum, mut sq, mut f_sum, mut f_sq) = (0.0, 0.0, 0.0, 0.0);
                for _ in 0..n {
                    let (p, normal, area) = uniform_boundary_point(&scene.boundary, &mut rng);
                    let v =
                        entry_pdf(&scene, &profile, scale, &axes, x, (p, normal), (0, &[])) * area;
                    sum += v;
                    sq += v * v;
                    let f = bump(p) * area;
                    f_sum += f;
                    f_sq += f * f;
                }
                let stats = |s: f64, q: f64| {
                    let m = s / n as f64;
                    (m, ((q / n as f64 - m * m) / n as f64).sqrt())
                };
                let (mean, se) = stats(sum, sq);
                let se_frac = (fraction * (1.0 - fraction) / n as f64).sqrt();
                assert!(
                    (mean - fraction).abs() < 5.0 * (se * se + se_frac * se_frac).sqrt(),
                    "case {k}: ∫ pdf dA = {mean} ± {se}, hit fraction {fraction} ± {se_frac}"
                );
                let (is_mean, is_se) = stats(is_sum, is_sq);
                let (f_mean, f_se) = stats(f_sum, f_sq);
                assert!(
                    (is_mean - f_mean).abs() < 5.0 * (is_se * is_se + f_se * f_se).sqrt(),
                    "case {k}: E[f / pdf] = {is_mean} ± {is_se}, ∫ f dA = {f_mean} ± {f_se}"
                );
            }
        }
    }

    /// A point uniform on the boundary's area, its outward normal, and the total area.
    fn uniform_boundary_point(boundary: &Shape, rng: &mut Sampler) -> (DVec3, DVec3, f64) {
        match *boundary {
            Shape::Sphere { center, radius } => {
                let n = msnet_medium::sample_uniform_sphere([rng.random(), rng.random()]);
                (
                    DVec3::from(center) + n * radius,
                    n,
                    4.0 * std::f64::consts::PI * radius * radius,
                )
            }
            Shape::Box { min, max } => {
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
            Shape::Mesh(_) => unreachable!("the tests' scenes are analytic"),
        }
    }
}
