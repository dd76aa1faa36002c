//! The canonical sphere: the tilted-plane image the renderer uses on spheres, the order ≥ 3 exitance it
//! predicts for a pencil beam entering a sphere at normal incidence, and the fit of its two constants (k and
//! the tilt blend) against the exact sphere ([`calibrate_sphere`]; module docs of [`super`]).
//!
//! **The tilted plane** (after the modified tangent plane of Frisvad et al. 2014): for a source entering at p along
//! ω through a boundary of outward normal n, and a receiver x at distance h_x from the boundary, the mirror plane
//! passes through p and contains the direction t ⟂ R̂ nearest to n, tilted so that x lies at its true distance
//! h_x below it: with R = x − p, s = clamp(h_x/|R|, 0, 1), n̂ = normalize(√(1 − s²) t − s R̂),
//! t = normalize(n − (n·R̂)R̂). On a flat boundary (h_x = −R·n) this is n itself. It falls back to n only when
//! R ∥ n. The image source sits at p + 2 z_b n̂ with ω mirrored about n̂, also where ω does not enter across the
//! tilted plane (ω·n̂ > 0: an oblique beam seen from a receiver far around the sphere). An earlier rule fell
//! back to the tangent plane there, which is discontinuous and leaves the far field almost uncancelled: with a
//! pencil beam at cos θᵢ = 0.4 into the thick sphere (25.7 mfp), the order ≥ 3 light seen from the side was
//! 3.5× the path tracer's (G) with it and 0.54× without; on the fixtures, without it, the milk sphere's silhouette
//! went from 1.114 to 1.047 and the thick sphere's from 1.087 to 1.062. At normal incidence ω·n̂ ≤ 0 always, so
//! the calibration never met that case.
//!
//! **The sphere's exitance.** The source enters at the origin along +z into the sphere of radius R centred at
//! (0, 0, R) — the table's own frame, so a receiver at table coordinates (ρ, z, θ, φ) is the point (ρ, 0, z) with
//! the direction (sin θ cos φ, sin θ sin φ, cos θ), and the problem is symmetric about the z axis. Light scattered
//! at x into w leaves the sphere unattenuated with probability e^{−s(x, w)}, s the distance to the sphere along w
//! (every direction leaves a convex medium), so, as for the half-space,
//!
//! ```text
//! R3_sphere = ∫_sphere dV ∫_4π dω max(0, J(x; 0, z, w) − J(x; p', ω', w)) e^{−s(x, w)}
//! ```
//!
//! with dV = 2πρ dρ dz over the meridian half-disk and dω = d(cos θ) dφ, 2 dφ over the folded φ ∈ [0, π]. The
//! quadrature follows the table's cells: two Gauss points per ρ cell (cut at R) and per z cell (cut at the
//! chord R ± √(R² − ρ²), so the sphere's surface costs no accuracy), one midpoint per θ cell (in cos θ) and per
//! φ cell. J is the renderer's multilinear lookup for both terms, as in [`super::lookup_model_exitance`].
//!
//! **The cut first flight**, as the renderer does by default (`msnet_render::FirstFlight::Exact`): the beam
//! leaves the sphere after its chord 2R, so each J above becomes J(x; p, ω) − e^{−2R} J(x; p + 2R ω, ω) (the
//! photons that would first collide beyond the exit: a fresh source there), the image's likewise along its own
//! beam. At normal incidence e^{−2R} is below 2e-3 from R = 3.2 mfp on, so this matters only for small spheres.

use std::f64::consts::PI;

use glam::DVec3;
use msnet_medium::CHANNELS;
use msnet_medium::fresnel::fresnel_reflectance;
use rayon::prelude::*;

use super::*;
use crate::frame::SourceCoords;
use crate::table::Table;

/// Below this |n − (n·R̂)R̂| the tilted plane is undefined (the receiver lies on the normal) and n is used.
const TILT_DEGENERATE: f64 = 1e-9;

/// `d` mirrored about the plane of unit normal `n`.
#[inline]
pub fn mirror(d: DVec3, n: DVec3) -> DVec3 {
    d - n * (2.0 * d.dot(n))
}

/// The tilted mirror plane's unit normal for a source entering at `p` along `dir` through a boundary of outward
/// normal `n`, seen from the receiver `x` at distance `h_x` from the boundary (module docs).
#[inline]
pub fn tilted_plane_normal(p: DVec3, n: DVec3, x: DVec3, h_x: f64) -> DVec3 {
    let r = x - p;
    let len = r.length();
    if !(len > 0.0) {
        return n;
    }
    let r_hat = r / len;
    let perp = n - r_hat * n.dot(r_hat);
    let perp_len = perp.length();
    if perp_len < TILT_DEGENERATE {
        return n;
    }
    let s = (h_x / len).clamp(0.0, 1.0);
    (perp / perp_len * (1.0 - s * s).max(0.0).sqrt() - r_hat * s).normalize_or(n)
}

/// The mirror plane's normal with the tilt taken back by the fraction `blend` ∈ [0, 1] toward the entry point's
/// normal `n`: normalize(n̂ + blend (n − n̂)), n̂ = `tilted`; `blend` = 0 is the tilted plane, 1 the tangent plane.
/// The blend is the second constant the sphere's
/// calibration fits (module docs): the tilted plane alone puts the image too close to receivers far from the
/// entry point.
#[inline]
pub fn blended_plane_normal(tilted: DVec3, n: DVec3, blend: f64) -> DVec3 {
    if blend == 0.0 {
        return tilted;
    }
    (tilted + (n - tilted) * blend).normalize_or(n)
}

/// Equal-area bins of the exit point's position on the canonical sphere: bin i holds the light leaving where
/// cos ψ ∈ (1 − 2(i + 1)/N, 1 − 2i/N], ψ the angle of the exit point from the entry pole about the centre.
pub const EXIT_POSITION_BINS: usize = 10;

/// The [`EXIT_POSITION_BINS`] bin of an exit point with cos ψ = `cos_psi`.
#[inline]
pub fn exit_position_bin(cos_psi: f64) -> usize {
    (((1.0 - cos_psi) * 0.5 * EXIT_POSITION_BINS as f64) as usize).min(EXIT_POSITION_BINS - 1)
}

/// The order ≥ 3 exitance that the tilted-image model with extrapolation distance `z_b` (mfp; `+inf`: no image)
/// predicts for a pencil beam entering a sphere of radius `radius` (mfp) at normal incidence, from channel `c` of
/// `table` by the renderer's lookup (module docs), the image's distance following `depth` (z_b at great depth).
pub fn sphere_model_exitance(
    table: &Table,
    c: usize,
    z_b: f64,
    radius: f64,
    depth: DepthProfile,
) -> Result<f64, CalibrationError> {
    Ok(
        sphere_model_exitance_by_position(table, c, (z_b, 0.0), radius, depth)?
            .iter()
            .sum(),
    )
}

/// [`sphere_model_exitance`] with the plane's tilt blended back by `blend` ([`blended_plane_normal`]), split
/// over the [`EXIT_POSITION_BINS`] bins of the exit point (the point where w leaves the sphere).
pub fn sphere_model_exitance_by_position(
    table: &Table,
    c: usize,
    (z_b, blend): (f64, f64),
    radius: f64,
    depth: DepthProfile,
) -> Result<[f64; EXIT_POSITION_BINS], CalibrationError> {
    SphereQuadrature::new(table, c, radius, depth)?.exitance_by_position(z_b, blend)
}

/// Quadrature resolution (ρ, z, θ, φ cells) of the sphere's model integral: the table's own grid where it is
/// coarser, else this grid with the table's extent and warp, so that the calibration's cost does not grow with
/// the table (the default 64 × 100 × 32 × 16 would take 16 times as long for k within ±0.01 of it).
pub const SPHERE_QUADRATURE: [usize; 4] = [32, 50, 16, 8];

/// The sphere's model integral with everything that does not depend on (z_b, blend) computed once: the nodes,
/// their weights, the real source's J, the escape probability and the exit bin (module docs).
#[derive(Debug)]
pub struct SphereQuadrature<'a> {
    table: &'a Table,
    c: usize,
    /// Per spatial node: position, tilted-plane normal (blend 0), the factor on z_b at its depth
    /// ([`DepthProfile`]), and the range of its direction entries.
    nodes: Vec<(DVec3, DVec3, f64, std::ops::Range<usize>)>,
    /// Per (node, direction) with J > 0: direction, J (the beam cut at the exit), weight × escape probability,
    /// exit bin.
    entries: Vec<(DVec3, f64, f64, usize)>,
    /// The beam's chord 2R (mfp) and the weight e^{−2R} of the fresh source at its exit (module docs; 0 below
    /// [`NEGLIGIBLE_SURVIVAL`]).
    chord: f64,
    survival: f64,
}

impl<'a> SphereQuadrature<'a> {
    pub fn new(
        table: &'a Table,
        c: usize,
        radius: f64,
        depth: DepthProfile,
    ) -> Result<Self, CalibrationError> {
        Self::new_through(table, c, radius, depth, 1.0)
    }

    /// The quadrature behind a dielectric boundary of index `ior`: the radiance reaching the surface counts with
    /// Fresnel's transmittance at its exit cosine (the part reflected back in is the medium's own light, which
    /// the model's J stands for).
    pub fn new_through(
        table: &'a Table,
        c: usize,
        radius: f64,
        depth: DepthProfile,
        ior: f64,
    ) -> Result<Self, CalibrationError> {
        if c >= CHANNELS {
            return Err(CalibrationError::ChannelOutOfRange(c));
        }
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(CalibrationError::HalfSpace {
                channel: c,
                source: HalfSpaceError::InvalidSphereRadius(radius),
            });
        }
        let table_grid = &table.grids[c];
        let resolution = std::array::from_fn(|i| table_grid.shape()[i].min(SPHERE_QUADRATURE[i]));
        let grid = crate::grid::Grid::warped(
            table_grid.rho.max(),
            table_grid.z.min(),
            table_grid.z.max(),
            resolution,
        );
        let (rho, z, theta, phi) = (
            grid.rho.edges(),
            grid.z.edges(),
            grid.theta.edges(),
            grid.phi.edges(),
        );
        let h = 0.5 / 3f64.sqrt();
        let gauss = [(0.5 - h, 0.5), (0.5 + h, 0.5)];
        // Direction nodes: one midpoint per (θ, φ) cell, in cos θ and φ, weight Δcos θ · 2Δφ (the fold).
        let directions: Vec<(DVec3, f64, f64, f64)> = (0..grid.theta.len())
            .flat_map(|it| (0..grid.phi.len()).map(move |ip| (it, ip)))
            .map(|(it, ip)| {
                let (u0, u1) = (theta[it + 1].cos(), theta[it].cos());
                let u = 0.5 * (u0 + u1);
                let f = 0.5 * (phi[ip] + phi[ip + 1]);
                let sin = (1.0 - u * u).max(0.0).sqrt();
                (
                    DVec3::new(sin * f.cos(), sin * f.sin(), u),
                    u.clamp(-1.0, 1.0).acos(),
                    f,
                    (u1 - u0) * 2.0 * (phi[ip + 1] - phi[ip]),
                )
            })
            .collect();
        let center = DVec3::new(0.0, 0.0, radius);
        let chord = 2.0 * radius;
        let survival = Some((-chord).exp())
            .filter(|&s| s > NEGLIGIBLE_SURVIVAL)
            .unwrap_or(0.0);
        // Spatial nodes (ρ with 2πρ, z cut to the chord), in order.
        let mut spatial = Vec::new();
        for ir in 0..grid.rho.len() {
            let (r0, r1) = (rho[ir], rho[ir + 1].min(radius));
            if r1 <= r0 {
                continue;
            }
            for &(xr, wr) in &gauss {
                let r = r0 + (r1 - r0) * xr;
                let wr = wr * (r1 - r0) * 2.0 * PI * r;
                let half_chord = (radius * radius - r * r).max(0.0).sqrt();
                let (lo, hi) = (radius - half_chord, radius + half_chord);
                for iz in 0..grid.z.len() {
                    let (z0, z1) = (z[iz].max(lo), z[iz + 1].min(hi));
                    if z1 <= z0 {
                        continue;
                    }
                    for &(xd, wd) in &gauss {
                        spatial
                            .push((DVec3::new(r, 0.0, z0 + (z1 - z0) * xd), wr * wd * (z1 - z0)));
                    }
                }
            }
        }
        type Entries = Vec<(DVec3, f64, f64, usize)>;
        let per_node: Vec<(DVec3, DVec3, f64, Entries)> = spatial
            .par_iter()
            .map(|&(x, weight)| {
                let q = x - center;
                let h_x = (radius - q.length()).max(0.0);
                let tilted = tilted_plane_normal(DVec3::ZERO, -DVec3::Z, x, h_x);
                let q2 = q.length_squared() - radius * radius;
                let list = directions
                    .iter()
                    .filter_map(|&(w, w_theta, w_phi, ww)| {
                        let mut real = table.lookup(c, x.x, x.z, w_theta, w_phi);
                        if survival > 0.0 {
                            let b = SourceCoords::new(x - DVec3::Z * chord, DVec3::Z, w);
                            real -= survival * table.lookup(c, b.rho, b.z, b.theta, b.phi);
                        }
                        (real > 0.0).then(|| {
                            let b = q.dot(w);
                            let s = -b + (b * b - q2).max(0.0).sqrt();
                            let exit = q + w * s;
                            let transmitted = if ior == 1.0 {
                                1.0
                            } else {
                                1.0 - fresnel_reflectance(exit.dot(w) / radius, 1.0 / ior)
                            };
                            (
                                w,
                                real,
                                weight * ww * (-s).exp() * transmitted,
                                exit_position_bin(-exit.z / radius),
                            )
                        })
                    })
                    .collect();
                (x, tilted, depth.factor(h_x), list)
            })
            .collect();
        let mut nodes = Vec::with_capacity(per_node.len());
        let mut entries = Vec::new();
        for (x, tilted, factor, list) in per_node {
            let start = entries.len();
            entries.extend(list);
            nodes.push((x, tilted, factor, start..entries.len()));
        }
        Ok(Self {
            table,
            c,
            nodes,
            entries,
            chord,
            survival,
        })
    }

    /// The model's exitance per exit-position bin with extrapolation distance `z_b` (mfp; `+inf`: no image) and
    /// tilt blend `blend`. The clamp max(0, J − J_image) acts per point, as in the renderer.
    pub fn exitance_by_position(
        &self,
        z_b: f64,
        blend: f64,
    ) -> Result<[f64; EXIT_POSITION_BINS], CalibrationError> {
        if z_b.is_nan() || z_b < 0.0 {
            return Err(CalibrationError::InvalidExtrapolation(z_b));
        }
        let (table, c) = (self.table, self.c);
        let sums: Vec<[f64; EXIT_POSITION_BINS]> = self
            .nodes
            .par_iter()
            .map(|(x, tilted, factor, range)| {
                let mut sum = [0.0; EXIT_POSITION_BINS];
                let entries = &self.entries[range.clone()];
                if !z_b.is_finite() {
                    for &(_, j, weight, bin) in entries {
                        sum[bin] += weight * j;
                    }
                    return sum;
                }
                let n_hat = blended_plane_normal(*tilted, -DVec3::Z, blend);
                let (p_img, w_img) = (n_hat * (2.0 * z_b * factor), mirror(DVec3::Z, n_hat));
                let rel = *x - p_img;
                for &(w, j, weight, bin) in entries {
                    let ic = SourceCoords::new(rel, w_img, w);
                    let mut image = table.lookup(c, ic.rho, ic.z, ic.theta, ic.phi);
                    if self.survival > 0.0 {
                        let ie = SourceCoords::new(rel - w_img * self.chord, w_img, w);
                        image -= self.survival * table.lookup(c, ie.rho, ie.z, ie.theta, ie.phi);
                    }
                    sum[bin] += weight * (j - image).max(0.0);
                }
                sum
            })
            .collect();
        let mut out = [0.0; EXIT_POSITION_BINS];
        for part in &sums {
            for (o, v) in out.iter_mut().zip(part) {
                *o += v;
            }
        }
        Ok(out)
    }
}

/// Blends tried by [`calibrate_sphere`] before its refinement: 0, 0.1, …, [`BLEND_MAX`].
const BLEND_STEP: f64 = 0.1;
/// The sphere's search solves k for the total to this width (the final k is bisected to [`K_TOLERANCE`]).
const SPHERE_K_TOLERANCE: f64 = 1e-5;
/// The largest blend searched (1 would be the tangent plane, far too bright on a sphere: measured 1.4× on the
/// 1 mm milk sphere's canonical exitance).
pub const BLEND_MAX: f64 = 0.6;
/// The blend must bring the exit-position error to at most this fraction of the tilted plane's (see
/// [`calibrate_sphere`]).
pub const BLEND_GAIN: f64 = 0.5;
/// Golden-section steps refining the best blend within ± [`BLEND_STEP`].
const BLEND_REFINEMENTS: usize = 6;

/// The sphere's two constants for channel `c`: for each blend, k so that the model's total order ≥ 3 exitance
/// equals the exact one (`exact.order3_plus`), and of those the blend whose exitance over the exit-position bins
/// is closest to the exact one's (light-weighted RMS of the log ratio), if it halves the tilted plane's error
/// ([`BLEND_GAIN`]; else blend 0). The tilted plane alone (blend 0) gets
/// the total right but puts too much light near the entry point and too little far from it (measured on the
/// 1 mm milk sphere: +9 % in the first bin, −27 % at the antipode); taking part of the tilt back moves the far
/// receivers' image away.
pub fn calibrate_sphere(
    table: &Table,
    c: usize,
    (albedo, g): (f64, f64),
    radius: f64,
    exact: &ExitanceEstimate,
    profile: ExtrapolationProfile,
) -> Result<Calibration, CalibrationError> {
    let target = exact.order3_plus.mean;
    let shares = exact.order3_plus_by_position;
    let reduced_extinction = 1.0 - albedo * g;
    let depth = DepthProfile {
        profile,
        reduced_extinction,
    };
    let quadrature = SphereQuadrature::new(table, c, radius, depth)?;
    let total = |k: f64, blend: f64| -> Result<f64, CalibrationError> {
        Ok(quadrature
            .exitance_by_position(k / reduced_extinction, blend)?
            .iter()
            .sum())
    };
    let (lowest, highest) = (total(0.0, 0.0)?, total(K_MAX, 0.0)?);
    if !(lowest <= target && target <= highest && lowest < highest) {
        // Out of the tilted plane's reach: the plain calibration says which end (and the caller saturates).
        return calibrate_with(c, albedo, g, target, |z_b| {
            Ok(quadrature.exitance_by_position(z_b, 0.0)?.iter().sum())
        });
    }
    // The exit-position error of a blend, with k solved for the total (Illinois regula falsi: the model's total
    // grows smoothly with k).
    let error_of = |blend: f64| -> Result<(f64, f64), CalibrationError> {
        let (mut a, mut b) = (0.0, K_MAX);
        let (mut fa, mut fb) = (total(a, blend)? - target, total(b, blend)? - target);
        // A blend whose range misses the target, or that does not depend on k, cannot match the total.
        if fa > 0.0 || fb < 0.0 || !(fb > fa) {
            return Ok((f64::NAN, f64::INFINITY));
        }
        let mut side = 0;
        for _ in 0..60 {
            if !(fb > fa) {
                break;
            }
            let k = (a * fb - b * fa) / (fb - fa);
            let fk = total(k, blend)? - target;
            if fk < 0.0 {
                (a, fa) = (k, fk);
                if side == -1 {
                    fb *= 0.5;
                }
                side = -1;
            } else {
                (b, fb) = (k, fk);
                if side == 1 {
                    fa *= 0.5;
                }
                side = 1;
            }
            if b - a < SPHERE_K_TOLERANCE || fk.abs() <= 1e-9 * target {
                break;
            }
        }
        let k = if fb > fa {
            (a * fb - b * fa) / (fb - fa)
        } else {
            0.5 * (a + b)
        };
        let bins = quadrature.exitance_by_position(k / reduced_extinction, blend)?;
        Ok((k, position_error(&bins, &shares)))
    };
    let steps = (BLEND_MAX / BLEND_STEP).round() as usize;
    let tilted_alone = error_of(0.0)?.1;
    let (mut best_blend, mut best_error) = (0.0, tilted_alone);
    for i in 1..=steps {
        let blend = i as f64 * BLEND_STEP;
        let error = error_of(blend)?.1;
        if error < best_error {
            (best_blend, best_error) = (blend, error);
        }
    }
    // Golden-section refinement on [blend − step, blend + step] ∩ [0, BLEND_MAX].
    let phi = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (
        (best_blend - BLEND_STEP).max(0.0),
        (best_blend + BLEND_STEP).min(BLEND_MAX),
    );
    let (mut x1, mut x2) = (b - phi * (b - a), a + phi * (b - a));
    let (mut e1, mut e2) = (error_of(x1)?.1, error_of(x2)?.1);
    for _ in 0..BLEND_REFINEMENTS {
        if e1 < e2 {
            (b, x2, e2) = (x2, x1, e1);
            x1 = b - phi * (b - a);
            e1 = error_of(x1)?.1;
        } else {
            (a, x1, e1) = (x1, x2, e2);
            x2 = a + phi * (b - a);
            e2 = error_of(x2)?.1;
        }
    }
    let (mut blend, mut error) = if e1.min(e2) < best_error {
        if e1 < e2 { (x1, e1) } else { (x2, e2) }
    } else {
        (best_blend, best_error)
    };
    // The blend corrects one known error of the tilted plane, its far field. It is kept only where it removes at
    // least half of the shape error (the error was that far field, not the table's resolution or noise, which a
    // blend can only trade against k: measured on a 16 x 24 x 8 x 4 table of the thick sphere, 0.44 -> 0.32 with a
    // red order 3+ 12 % too dark) and beats the tilted plane by more than the exact bins' own noise could fake;
    // otherwise the parameter-free tilted plane stays (thick spheres, where it is already right).
    let noise = position_noise(&shares, &exact.order3_plus_by_position_stderr);
    if !(error < tilted_alone - noise && error <= BLEND_GAIN * tilted_alone) {
        (blend, error) = (0.0, tilted_alone);
    }
    // The record: k for that blend by the bisection every calibration uses (with its slope for k's error).
    let mut calibration = calibrate_with(c, albedo, g, target, |z_b| {
        Ok(quadrature.exitance_by_position(z_b, blend)?.iter().sum())
    })?;
    calibration.blend = blend;
    calibration.position_error = Some((error, tilted_alone));
    Ok(calibration)
}

/// The light-weighted RMS of ln(model / exact) that the exact bins' Monte Carlo errors alone would give:
/// √(Σ wᵢ (σᵢ/eᵢ)²), wᵢ = eᵢ/Σe.
fn position_noise(exact: &[f64; EXIT_POSITION_BINS], stderr: &[f64; EXIT_POSITION_BINS]) -> f64 {
    let total: f64 = exact.iter().sum();
    if !(total > 0.0) {
        return 0.0;
    }
    exact
        .iter()
        .zip(stderr)
        .filter(|(e, _)| **e > 0.0)
        .map(|(e, s)| e / total * (s / e).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Light-weighted RMS of ln(model / exact) over the bins (`exact` as fractions of the incident power); a bin where
/// either is not positive counts with ln ratio 1 (far off).
fn position_error(model: &[f64; EXIT_POSITION_BINS], exact: &[f64; EXIT_POSITION_BINS]) -> f64 {
    let total: f64 = exact.iter().sum();
    if !(total > 0.0) {
        return f64::INFINITY;
    }
    let sum: f64 = model
        .iter()
        .zip(exact)
        .map(|(&m, &e)| {
            let ln = if m > 0.0 && e > 0.0 {
                (m / e).ln()
            } else {
                1.0
            };
            e / total * ln * ln
        })
        .sum();
    sum.sqrt()
}
