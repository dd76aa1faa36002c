//! k per incidence angle: the calibration at normal incidence, carried to oblique beams.
//!
//! The constants of [`super::calibrate_for_table`] are fitted to a pencil beam at normal incidence. Off normal the
//! model keeps too much light on the thick sphere (25.7 mfp): model / exact 0.996 / 1.025 / 1.045 / 1.092 / 1.137
//! at cos θᵢ = 0.8 / 0.6 / 0.4 / 0.2 / 0.1, the same in every exit-cosine bin (the `sphere_oblique_incidence`
//! example), and lights reach a sphere at every angle: that was the rendered +2–4 % over its lit side. The exact
//! exitance falls faster with obliquity than the model's because a shallower first collision loses more light to
//! orders 1 and 2, which the image about the extrapolated plane does not see.
//!
//! [`incidence_scales`] fits, per incidence cosine in [`INCIDENCE_COSINES`], the k that makes the model's total
//! order ≥ 3 exitance equal to the exact one (the same canonical case at that incidence,
//! [`super::canonical_exitance_at`]), and returns it as a ratio to the k at normal incidence fitted by the same
//! estimator. The model's exitance here is a Monte Carlo integral with fixed samples (common random numbers
//! across k and across angles), so that the ratio cancels most of its noise and its small difference from the
//! quadrature the normal-incidence calibration uses; the renderer multiplies the calibrated k by the ratio
//! interpolated in cos θᵢ of each source.

use std::f64::consts::PI;

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use super::*;
use crate::frame::SourceCoords;
use crate::table::Table;

/// The incidence cosines of the k ratios (1 first: the reference, ratio 1).
pub const INCIDENCE_COSINES: [f64; 6] = [1.0, 0.8, 0.6, 0.4, 0.2, 0.1];

/// Samples of the model's Monte Carlo integral per angle.
pub const OBLIQUE_MODEL_SAMPLES: usize = 400_000;

/// One fixed sample of the model integral: the receiver, the direction, the real (cut) J, the weight (escape over
/// pdf), the mirror plane's normal and the depth factor of z_b.
#[derive(Debug, Clone, Copy)]
struct Sample {
    x: DVec3,
    w: DVec3,
    real: f64,
    weight: f64,
    normal: DVec3,
    depth_factor: f64,
    /// The [`EXIT_COSINE_BINS`] bin of the exit cosine where w leaves the medium.
    exit_bin: usize,
}

/// The model's order ≥ 3 exitance for a pencil beam at incidence cosine μ into the canonical case, as a function
/// of z_b (module docs). The beam enters at the origin along (√(1 − μ²), 0, μ); the medium is z > 0 or the sphere
/// of radius R centred at (0, 0, R), as in [`super::canonical_exitance_at`].
#[derive(Debug)]
pub struct ObliqueModel<'a> {
    table: &'a Table,
    c: usize,
    dir: DVec3,
    /// The beam's chord and the weight of its fresh source at the exit (0: not cut).
    chord: f64,
    survival: f64,
    samples: Vec<Sample>,
}

impl<'a> ObliqueModel<'a> {
    /// Draw the samples: receivers at distance r from the entry point from an equal mixture of an exponential of
    /// mean 2 mfp and a uniform density out to the table's extent (or the sphere's diameter), uniform in
    /// direction; exit directions uniform.
    pub fn new(
        table: &'a Table,
        c: usize,
        (case, incidence): (Canonical, f64),
        blend: f64,
        depth: DepthProfile,
        seed: u64,
    ) -> Self {
        let dir = DVec3::new(
            (1.0 - incidence * incidence).max(0.0).sqrt(),
            0.0,
            incidence,
        );
        let n = -DVec3::Z;
        let grid = &table.grids[c];
        let extent = grid.rho.max().min(grid.z.max());
        let (r_max, radius) = match case {
            Canonical::Sphere { radius } => ((2.0 * radius).min(extent), Some(radius)),
            Canonical::HalfSpace { .. } => (extent, None),
        };
        let chord = radius.map_or(f64::INFINITY, |r| 2.0 * r * incidence);
        let survival = Some((-chord).exp())
            .filter(|&s| s > NEGLIGIBLE_SURVIVAL)
            .unwrap_or(0.0);
        let mean = 2.0;
        let lookup = |o: DVec3, d: DVec3, x: DVec3, w: DVec3| {
            let s = SourceCoords::new(x - o, d, w);
            table.lookup(c, s.rho, s.z, s.theta, s.phi)
        };
        let chunks = 64;
        let per = OBLIQUE_MODEL_SAMPLES.div_ceil(chunks);
        let mut samples: Vec<Sample> = (0..chunks)
            .into_par_iter()
            .flat_map_iter(|k| {
                let mut rng = Pcg64Mcg::seed_from_u64(seed ^ (0x0B11_0000 + k as u64));
                let mut out = Vec::with_capacity(per);
                for _ in 0..per {
                    let u: [f64; 6] = std::array::from_fn(|_| rng.random());
                    let r = if u[0] < 0.5 {
                        -mean * (1.0 - u[1]).ln()
                    } else {
                        u[1] * r_max
                    };
                    let pdf_r =
                        0.5 * (-r / mean).exp() / mean + if r < r_max { 0.5 / r_max } else { 0.0 };
                    let x = unit_vector(u[2], u[3]) * r;
                    let w = unit_vector(u[4], u[5]);
                    // Depth below the boundary, the distance to it along w, and the exit cosine there.
                    let (h, s, mu_exit) = match radius {
                        None => (
                            x.z,
                            if w.z < 0.0 { x.z / -w.z } else { f64::INFINITY },
                            -w.z,
                        ),
                        Some(rad) => {
                            let q = x - DVec3::new(0.0, 0.0, rad);
                            let b = q.dot(w);
                            let s = -b + (b * b - (q.length_squared() - rad * rad)).max(0.0).sqrt();
                            (rad - q.length(), s, w.dot(q + w * s) / rad)
                        }
                    };
                    if !(h > 0.0 && s.is_finite() && r > 0.0) {
                        continue;
                    }
                    let mut real = lookup(DVec3::ZERO, dir, x, w);
                    if survival > 0.0 {
                        real -= survival * lookup(dir * chord, dir, x, w);
                    }
                    if !(real > 0.0) {
                        continue;
                    }
                    let normal = match radius {
                        None => n,
                        Some(_) => blended_plane_normal(
                            tilted_plane_normal(DVec3::ZERO, n, x, h),
                            n,
                            blend,
                        ),
                    };
                    let pdf = pdf_r / (4.0 * PI * r * r) / (4.0 * PI);
                    out.push(Sample {
                        x,
                        w,
                        real,
                        weight: (-s).exp() / pdf,
                        normal,
                        depth_factor: depth.factor(h),
                        exit_bin: ((mu_exit.clamp(0.0, 1.0) * EXIT_COSINE_BINS as f64) as usize)
                            .min(EXIT_COSINE_BINS - 1),
                    });
                }
                out
            })
            .collect();
        // Rejected draws count as zeros of the estimator.
        let drawn = (chunks * per) as f64;
        for s in &mut samples {
            s.weight /= drawn;
        }
        Self {
            table,
            c,
            dir,
            chord,
            survival,
            samples,
        }
    }

    /// The model's exitance at extrapolation distance `z_b` (mfp, at great depth).
    pub fn exitance(&self, z_b: f64) -> f64 {
        self.samples
            .par_iter()
            .map(|s| self.contribution(s, z_b))
            .sum()
    }

    /// [`Self::exitance`] split over [`EXIT_COSINE_BINS`] equal bins of the exit cosine (as
    /// [`ExitanceEstimate::order3_plus_by_cosine`]).
    pub fn exitance_by_cosine(&self, z_b: f64) -> [f64; EXIT_COSINE_BINS] {
        let mut bins = [0.0; EXIT_COSINE_BINS];
        for s in &self.samples {
            bins[s.exit_bin] += self.contribution(s, z_b);
        }
        bins
    }

    /// One sample's weight × max(0, J − J_image), both beams cut at the exit.
    fn contribution(&self, s: &Sample, z_b: f64) -> f64 {
        let (table, c) = (self.table, self.c);
        let p = s.normal * (2.0 * z_b * s.depth_factor);
        let d = mirror(self.dir, s.normal);
        let look = |o: DVec3| {
            let q = SourceCoords::new(s.x - o, d, s.w);
            table.lookup(c, q.rho, q.z, q.theta, q.phi)
        };
        let mut image = look(p);
        if self.survival > 0.0 {
            image -= self.survival * look(p + d * self.chord);
        }
        s.weight * (s.real - image).max(0.0)
    }
}

fn unit_vector(u: f64, v: f64) -> DVec3 {
    let z = 1.0 - 2.0 * u;
    let s = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * v;
    DVec3::new(s * phi.cos(), s * phi.sin(), z)
}

/// The width to which [`incidence_scales`] bisects each angle's k (its Monte Carlo error is 0.4 % or more of k).
const INCIDENCE_K_TOLERANCE: f64 = 1e-4;

/// The largest relative standard error of an angle's k (from the exact target's Monte Carlo error over the
/// model's slope) for which [`incidence_scales`] uses it. Measured at 50k photons: 0.4–0.8 % per angle on the thick
/// sphere, 0.6–1.8 % on the 1 mm milk sphere, 15–68 % on the thin slab (albedo 0.3, order 3+ a 0.3 % share of its
/// light), where the ratios fitted without this limit scattered between 0.5 and 1.1.
pub const INCIDENCE_K_MAX_REL_STDERR: f64 = 0.03;

/// Per [`INCIDENCE_COSINES`], k(μ)/k(1) for channel `c` of `table` (module docs): the exact order ≥ 3 exitance of
/// `case` at each incidence (`photons` photons), the model with the calibrated `blend` and `depth`, k solved per
/// angle. An angle whose k cannot be solved (target out of reach, e.g. an optically thin case) or is too noisy
/// ([`INCIDENCE_K_MAX_REL_STDERR`]) keeps the previous angle's ratio; 1 throughout if normal incidence fails so.
pub fn incidence_scales(
    table: &Table,
    c: usize,
    (albedo, g): (f64, f64),
    case: Canonical,
    (blend, depth): (f64, DepthProfile),
    (photons, seed): (u64, u64),
) -> Result<IncidenceFit, CalibrationError> {
    let mut ks = [f64::NAN; INCIDENCE_COSINES.len()];
    let mut k_rel_stderr = [f64::NAN; INCIDENCE_COSINES.len()];
    for (i, &mu) in INCIDENCE_COSINES.iter().enumerate() {
        let exact = canonical_exitance_at(albedo, g, case, mu, photons, seed)
            .map_err(|source| CalibrationError::HalfSpace { channel: c, source })?;
        let model = ObliqueModel::new(table, c, (case, mu), blend, depth, seed);
        let fit = calibrate_within(
            c,
            (albedo, g),
            exact.order3_plus.mean,
            INCIDENCE_K_TOLERANCE,
            |z_b| Ok(model.exitance(z_b)),
        );
        let Ok(Calibration { k, slope, .. }) = fit else {
            continue;
        };
        // k's standard error: the target's over the model's slope in k.
        let k_stderr = exact.order3_plus.stderr / slope;
        k_rel_stderr[i] = k_stderr / k;
        if slope > 0.0 && k > 0.0 && k_stderr < INCIDENCE_K_MAX_REL_STDERR * k {
            ks[i] = k;
        }
    }
    let mut scale = [1.0; INCIDENCE_COSINES.len()];
    if ks[0] > 0.0 {
        for i in 1..scale.len() {
            scale[i] = if ks[i].is_finite() {
                ks[i] / ks[0]
            } else {
                scale[i - 1]
            };
        }
    }
    Ok(IncidenceFit {
        scale,
        k: ks,
        k_rel_stderr,
    })
}

/// What [`incidence_scales`] fitted, per [`INCIDENCE_COSINES`].
#[derive(Debug, Clone, PartialEq)]
pub struct IncidenceFit {
    /// k(μ)/k(1), the angles left out holding the previous one's.
    pub scale: [f64; INCIDENCE_COSINES.len()],
    /// The k solved by the Monte Carlo model (NaN: out of reach, or left out as too noisy).
    pub k: [f64; INCIDENCE_COSINES.len()],
    /// Its relative standard error from the exact target's (NaN where not solved).
    pub k_rel_stderr: [f64; INCIDENCE_COSINES.len()],
}

/// The ratio at incidence cosine `mu` from `scales` (per [`INCIDENCE_COSINES`]): linear in μ between the nodes,
/// the last node's below it.
#[inline]
pub fn incidence_scale(scales: &[f64; INCIDENCE_COSINES.len()], mu: f64) -> f64 {
    let m = &INCIDENCE_COSINES;
    if !(mu < 1.0) {
        return scales[0];
    }
    for i in 0..m.len() - 1 {
        if mu >= m[i + 1] {
            let f = (mu - m[i + 1]) / (m[i] - m[i + 1]);
            return scales[i + 1] + f * (scales[i] - scales[i + 1]);
        }
    }
    scales[m.len() - 1]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;

    /// The Monte Carlo integral against a closed form at every incidence: on a table that is 1 wherever its grid
    /// covers a point and with no image (z_b = +inf puts it off the grid), the model is the sphere's escape integral
    /// ∫dV ∫dω e^{−s} = 8π²R² [1/2 − (1 − e^{−a}(1 + a))/a²], a = 2R (see the sphere's closed-form test), times the
    /// cut first flight's 1 − e^{−2Rμ} (the fresh source at the exit is on the grid too). Measured within 0.1–0.4 %
    /// over the seeds tried; the 1.5 % allowance is several times that spread (a missing cut would be off by
    /// 2–45 %, a wrong pdf by far more).
    #[test]
    fn the_oblique_model_integrates_a_constant_table_in_closed_form() {
        let radius = 1.5;
        let grid = Grid::warped(2.0 * radius, -2.0 * radius, 2.0 * radius, [16, 40, 16, 8]);
        let mut table = Table::zeros([grid.clone(), grid.clone(), grid]);
        table.channel_mut(0).0.iter_mut().for_each(|v| *v = 1.0);
        let a = 2.0 * radius;
        let escape =
            8.0 * PI * PI * radius * radius * (0.5 - (1.0 - (-a).exp() * (1.0 + a)) / (a * a));
        for mu in [1.0, 0.6, 0.2] {
            let model = ObliqueModel::new(
                &table,
                0,
                (Canonical::Sphere { radius }, mu),
                0.0,
                DepthProfile::CONSTANT,
                5,
            );
            let value = model.exitance(f64::INFINITY);
            let exact = escape * (1.0 - (-2.0 * radius * mu).exp());
            println!("cos {mu}: Monte Carlo {value:.4}, closed form {exact:.4}");
            assert!(
                (value / exact - 1.0).abs() < 0.015,
                "cos {mu}: {value} vs {exact}"
            );
        }
    }

    #[test]
    fn the_incidence_scale_is_linear_between_its_nodes_and_held_below_them() {
        let scales = [1.0, 0.9, 0.8, 0.7, 0.6, 0.5];
        for (i, &mu) in INCIDENCE_COSINES.iter().enumerate() {
            assert!((incidence_scale(&scales, mu) - scales[i]).abs() < 1e-12);
        }
        assert!((incidence_scale(&scales, 0.7) - 0.85).abs() < 1e-12);
        assert_eq!(incidence_scale(&scales, 0.0), 0.5);
        assert_eq!(incidence_scale(&scales, 1.0), 1.0);
    }
}
