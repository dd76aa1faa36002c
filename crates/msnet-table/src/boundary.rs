//! Calibration of the image-source boundary model's extrapolation distance against an exact half-space Monte Carlo.
//!
//! **The model.** The table is an infinite-medium quantity. For a light path entering a bounded medium at the
//! boundary point `p` with direction `ω` (outward normal `n`, `ω·n < 0`) the renderer approximates the order ≥ 3
//! in-scattered radiance by one negative image source:
//!
//! ```text
//! J_bnd(x, w) = max(0, J∞(x; p, ω, w) − J∞(x; p', ω', w)),   p' = p + 2 z_b n,   ω' = ω − 2(ω·n) n,
//! z_b = k / σt',   σt' = 1 − α g   (reduced extinction, optical units)
//! ```
//!
//! where `J∞(x; p, ω, w)` is the table evaluated in the frame of a pencil source at `p` travelling along `ω`, and the
//! receiver direction `w` is the same in both terms. The dimensionless `k` is not known from first principles for
//! this quantity (the diffusion Milne value 0.7104 is for the diffuse fluence, not for order ≥ 3 light of a table),
//! so it is fitted here: [`calibrate_extrapolation`] chooses `k ∈ [0, K_MAX]` so that the model's order ≥ 3
//! reflectance of the canonical problem below equals the exact one.
//!
//! **The canonical problem.** A unit-power pencil beam enters an index-matched half-space `z > 0` at the origin
//! along `+z` (normal incidence; no Fresnel reflection, a photon that crosses `z = 0` is gone).
//! [`half_space_exitance`] computes, by an exact analog Monte Carlo, the power that leaves through `z = 0` after
//! exactly 1, 2 and ≥ 3 scatterings: the walk is that of [`mod@crate::precompute`] (free flights of mean 1, HG
//! directions, weight α per scattering, the same Russian roulette and kill radius), with a tally at the surface
//! instead of the collision estimator. With a kill radius `r` (given when a scene bounds the medium) a photon whose
//! collision lies farther than `r` from the entry point is dropped there, as the table's walks are. Errors are batch
//! means over [`BATCHES`] batches; the result is the same for any thread count.
//!
//! **The model's reflectance** ([`image_model_exitance`]). For the real source the frame's `z` axis points into the
//! medium, so a receiver at table coordinates `(ρ, z, θ, φ)` with `z > 0` lies at depth `d = z` and its light
//! travels towards the surface when `μ = −cos θ > 0`. Light scattered at `x` into `w` reaches the surface after the
//! path length `s = d/μ` unattenuated with probability `e^{−d/μ}`, so the radiance leaving the surface at `A` along
//! `w` is `L(A, w) = ∫₀^∞ J(A − s w, w) e^{−s} ds` and the exitance is
//!
//! ```text
//! R3_model = ∫_surface dA ∫_{μ>0} L(A, w) μ dω = ∫_{d>0} dV ∫_{μ>0} dω J_bnd(x, w) e^{−d/μ}
//! ```
//!
//! (the ray tube `μ dA ds` is the volume element `dV`). For the image source the frame's `z` axis is `ω' = n`, out of
//! the medium: the same receiver sits at the image's axial coordinate `z' = −(d + 2 z_b)`, at the same `ρ`, with
//! `θ' = π − θ` (so `μ = cos θ'`) and the same folded `φ` (the image frame's `e_φ` is reversed, and `φ` and `−φ` are
//! one cell). With `dV = 2πρ dρ dd` and `dω = dμ dφ` over `φ ∈ [0, 2π)`, i.e. `2 dμ dφ` over the folded `[0, π]`,
//!
//! ```text
//! R3_model = Σ ∫ 2πρ dρ ∫ dd ∫ dμ ∫ 2 dφ  max(0, J(ρ, d, π − acos μ, φ) − J(ρ, −d − 2 z_b, acos μ, φ)) e^{−d/μ}.
//! ```
//!
//! `J` is taken as its cell averages (piecewise constant, the table's own definition of its values). The clamp acts
//! per point, so the `(d, μ)` axes are split at every edge of *both* terms (the real cells' edges in `d` and
//! `μ = −cos θ`, and the image cells' edges mapped through `d = −z' − 2 z_b` and `μ = cos θ'`). On each piece both
//! terms are constant and the clamp is exact; the remaining weight is integrated analytically:
//!
//! ```text
//! ∫_{μ0}^{μ1} ∫_{d0}^{d1} e^{−d/μ} dd dμ = F(d0, μ1) − F(d0, μ0) − F(d1, μ1) + F(d1, μ0),
//! F(a, μ) = ∫₀^μ m e^{−a/m} dm = μ² E₃(a/μ),   F(0, μ) = μ²/2,   F(a, 0) = 0,
//! ```
//!
//! with the exponential integral `E₃` ([`exponential_integral`]), so the quadratic warp of the grid (tiny cells at
//! `z = 0`, large ones far out) costs no accuracy. The `ρ` and `φ` cells are shared by both terms.
//!
//! **The renderer's rule.** The renderer interpolates the table multilinearly where the above sums cell averages:
//! the two differ by the table's interpolation error, which is largest near the source, where the default grid's
//! cells are a fair fraction of z_b (for wholemilk's 234 mfp extent the first z cells are 0.15 and 0.44 mfp
//! thick). Measured on wholemilk, k moved by −0.011 to −0.036 with the lookup rule. So [`calibrate_for_table`]
//! fits k with [`lookup_model_exitance`], the same integral with J from [`Table::lookup`] by Gauss quadrature; the
//! exact cell-average integral stays as the tested reference of the integral's structure.
//!
//! **Limits.** k moved by ±0.015 between four grid resolutions, against ±0.001 from the half-space Monte Carlo:
//! the table, not this Monte Carlo, limits k. The table's walks score the
//! collision that first lies beyond the kill radius before they end; this Monte Carlo drops the photon there,
//! so light scattered once in a ~1 mfp shell at r is in the table's J but not in the target (negligible for
//! r ≫ 1). The calibration matches one number, the
//! hemispherical order ≥ 3 reflectance at normal incidence; it says nothing of the angular or spatial distribution
//! of the reflected light, of oblique incidence, or of curved boundaries (a scene's medium is matched only through
//! the kill radius). Its uncertainty has two parts: the half-space Monte Carlo's, reported here (`k`'s standard error
//! is the target's over the slope `dR3/dk`), and the table's noise, which this module does not propagate (cells are
//! correlated through shared photons, and the table stores no covariances). α = 1 needs a kill radius, as in
//! [`mod@crate::precompute`].

use std::f64::consts::PI;

use glam::DVec3;
use msnet_medium::{CHANNELS, HenyeyGreenstein, stream_seed};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use crate::precompute::{BATCHES, CHUNK, MAX_SCATTERINGS, ROULETTE_THRESHOLD};
use crate::table::Table;

/// Upper end of the searched range of `k` (z_b = k/σt'). The diffusion Milne value is 0.7104.
pub const K_MAX: f64 = 4.0;
/// Bins of the exit cosine μ ∈ [0, 1] (uniform in μ) for the order ≥ 3 reflectance.
pub const EXIT_COSINE_BINS: usize = 10;
/// Key of the half-space walks' random streams, apart from the table's (which use the g-group index 0..3).
const HALF_SPACE_STREAM: u64 = 1 << 32;
/// The bisection stops when the bracket on k is this narrow.
const K_TOLERANCE: f64 = 1e-9;
/// Half-width of the secant for dR3/dk: wide enough to step over the kinks of the piecewise-constant cells.
const SLOPE_STEP: f64 = 0.05;

/// A Monte Carlo mean with its standard error (from the spread of the batch means).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Estimate {
    pub mean: f64,
    pub stderr: f64,
}

impl Estimate {
    /// stderr / |mean|, or 0 for a zero mean with zero error.
    pub fn relative_stderr(&self) -> f64 {
        if self.mean != 0.0 {
            self.stderr / self.mean.abs()
        } else if self.stderr == 0.0 {
            0.0
        } else {
            f64::INFINITY
        }
    }
}

/// What leaves the half-space, as fractions of the incident power.
#[derive(Debug, Clone, PartialEq)]
pub struct ExitanceEstimate {
    /// Reflectance after exactly one scattering.
    pub order1: Estimate,
    /// After exactly two.
    pub order2: Estimate,
    /// After three or more: the target of the calibration.
    pub order3_plus: Estimate,
    /// All orders.
    pub total: Estimate,
    /// Absorbed weight, Σ (1 − α) w over the scatterings.
    pub absorbed: Estimate,
    /// Weight dropped beyond the kill radius (or cut after [`MAX_SCATTERINGS`]).
    pub dropped: Estimate,
    /// total + absorbed + dropped: 1 in expectation (Russian roulette conserves it only on average).
    pub balance: Estimate,
    /// `order3_plus` split over [`EXIT_COSINE_BINS`] equal bins of the exit cosine μ (fractions of the incident
    /// power, summing to `order3_plus.mean`).
    pub order3_plus_by_cosine: [f64; EXIT_COSINE_BINS],
    /// Photons used (rounded up to a multiple of [`BATCHES`]).
    pub photons: u64,
    pub scattering_events: u64,
}

/// Why the half-space Monte Carlo cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HalfSpaceError {
    #[error("albedo = {0} is outside [0, 1]")]
    AlbedoOutOfRange(f64),
    #[error(
        "albedo = {0}: with no absorption and no kill radius the walks are not bounded (the table refuses this case too); give a kill radius or an albedo below 1"
    )]
    NoAbsorption(f64),
    #[error("g = {0} is outside (-1, 1)")]
    AsymmetryOutOfRange(f64),
    #[error("kill radius {0} mfp must be positive (or absent)")]
    InvalidKillRadius(f64),
    #[error("photons must be at least {BATCHES}")]
    TooFewPhotons,
}

/// Why the model cannot be evaluated or calibrated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    #[error("channel {0} is outside 0..{CHANNELS}")]
    ChannelOutOfRange(usize),
    #[error("extrapolation distance z_b = {0} must be >= 0 (or +inf: no image)")]
    InvalidExtrapolation(f64),
    #[error("channel {channel}: albedo {albedo} outside [0, 1] or g {g} outside (-1, 1)")]
    InvalidMedium { channel: usize, albedo: f64, g: f64 },
    #[error("channel {channel}: target reflectance {target} must be finite and >= 0")]
    InvalidTarget { channel: usize, target: f64 },
    #[error(
        "channel {channel}: target order >= 3 reflectance {target} is below what the model gives with k = 0 ({lowest}): even an image source on the surface subtracts too little"
    )]
    TargetBelowRange {
        channel: usize,
        target: f64,
        lowest: f64,
    },
    #[error(
        "channel {channel}: target order >= 3 reflectance {target} is above what the model gives with k = {K_MAX} ({highest}): even that image subtracts too much"
    )]
    TargetAboveRange {
        channel: usize,
        target: f64,
        highest: f64,
    },
    #[error(
        "channel {channel}: the model's reflectance does not depend on k ({value} for every k in [0, {K_MAX}]): an empty table channel?"
    )]
    Insensitive { channel: usize, value: f64 },
    #[error("channel {channel}: the model's reflectance is not finite (a non-finite table value?)")]
    NotFinite { channel: usize },
    #[error("channel {channel}: {source}")]
    HalfSpace {
        channel: usize,
        #[source]
        source: HalfSpaceError,
    },
}

/// A calibrated extrapolation distance for one channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The dimensionless constant: z_b = k / σt'.
    pub k: f64,
    /// The extrapolation distance in mfp.
    pub z_b: f64,
    /// σt' = 1 − α g (optical units).
    pub reduced_extinction: f64,
    /// The exact order ≥ 3 reflectance matched.
    pub target: f64,
    /// The model's reflectance at `k`.
    pub model: f64,
    /// model − target.
    pub residual: f64,
    /// dR3_model/dk at `k`: the secant over k ± 0.05 (clipped to [0, K_MAX]).
    pub slope: f64,
    /// The half-space estimate the target came from, where this module computed it ([`calibrate_for_table`]).
    pub half_space: Option<ExitanceEstimate>,
    /// k was pinned at an end of [0, K_MAX]: the target lies outside what the model reaches.
    pub saturated: bool,
}

impl Calibration {
    /// The standard error of `k` from the target's Monte Carlo error (target stderr / slope), where known.
    /// The table's own noise is not included.
    pub fn k_stderr(&self) -> Option<f64> {
        let h = self.half_space.as_ref()?;
        (self.slope > 0.0).then(|| h.order3_plus.stderr / self.slope)
    }
}

// ---------------------------------------------------------------------------------------------------------------
// The exact half-space Monte Carlo
// ---------------------------------------------------------------------------------------------------------------

/// Exact analog Monte Carlo of a unit-power pencil beam entering the index-matched half-space `z > 0` at the origin
/// along `+z`: the power leaving through `z = 0` after exactly 1, 2 and ≥ 3 scatterings (module docs).
/// `kill_radius` in mfp: photons colliding farther than that from the entry point are dropped.
pub fn half_space_exitance(
    albedo: f64,
    g: f64,
    kill_radius: Option<f64>,
    photons: u64,
    seed: u64,
) -> Result<ExitanceEstimate, HalfSpaceError> {
    if !(0.0..=1.0).contains(&albedo) {
        return Err(HalfSpaceError::AlbedoOutOfRange(albedo));
    }
    let hg = HenyeyGreenstein::new(g).map_err(|_| HalfSpaceError::AsymmetryOutOfRange(g))?;
    let kill_radius_sq = match kill_radius {
        None => f64::INFINITY,
        Some(r) if r > 0.0 => r * r,
        Some(r) => return Err(HalfSpaceError::InvalidKillRadius(r)),
    };
    if albedo >= 1.0 && !kill_radius_sq.is_finite() {
        return Err(HalfSpaceError::NoAbsorption(albedo));
    }
    if photons < BATCHES as u64 {
        return Err(HalfSpaceError::TooFewPhotons);
    }
    let per_batch = photons.div_ceil(BATCHES as u64);
    let chunks_per_batch = per_batch.div_ceil(CHUNK as u64);
    let walker = HalfSpaceWalker {
        albedo,
        hg,
        kill_radius_sq,
    };

    // Every chunk of every batch in parallel, each with its own stream keyed by (batch, chunk), collected in order.
    let tallies: Vec<ExitTally> = (0..BATCHES as u64 * chunks_per_batch)
        .into_par_iter()
        .map(|index| {
            let (batch, k) = (index / chunks_per_batch, index % chunks_per_batch);
            let start = k * CHUNK as u64;
            let end = (start + CHUNK as u64).min(per_batch);
            let mut rng = Pcg64Mcg::seed_from_u64(stream_seed(seed, HALF_SPACE_STREAM + batch, k));
            let mut tally = ExitTally::default();
            for _ in start..end {
                walker.walk(&mut rng, &mut tally);
            }
            tally
        })
        .collect();

    // Batch means, reduced in order.
    let mut batches = Vec::with_capacity(BATCHES);
    let mut total = ExitTally::default();
    for chunk in tallies.chunks(chunks_per_batch as usize) {
        let mut batch = ExitTally::default();
        for t in chunk {
            batch.add(t);
        }
        total.add(&batch);
        batches.push(batch.scaled(1.0 / per_batch as f64));
    }
    let estimate = |f: &dyn Fn(&ExitTally) -> f64| mean_and_stderr(batches.iter().map(f));
    let n = (per_batch * BATCHES as u64) as f64;
    Ok(ExitanceEstimate {
        order1: estimate(&|t| t.order[0]),
        order2: estimate(&|t| t.order[1]),
        order3_plus: estimate(&|t| t.order[2]),
        total: estimate(&|t| t.order.iter().sum()),
        absorbed: estimate(&|t| t.absorbed),
        dropped: estimate(&|t| t.dropped),
        balance: estimate(&|t| t.order.iter().sum::<f64>() + t.absorbed + t.dropped),
        order3_plus_by_cosine: total.by_cosine.map(|v| v / n),
        photons: per_batch * BATCHES as u64,
        scattering_events: total.events,
    })
}

struct HalfSpaceWalker {
    albedo: f64,
    hg: HenyeyGreenstein,
    kill_radius_sq: f64,
}

impl HalfSpaceWalker {
    /// One photon from the origin along +z until it leaves through z = 0, is dropped, or roulette ends it.
    fn walk(&self, rng: &mut Pcg64Mcg, tally: &mut ExitTally) {
        let mut pos = DVec3::ZERO;
        let mut dir = DVec3::Z;
        let mut weight = 1.0_f64;
        let mut scatterings = 0u32;
        loop {
            // Sample the distance to the next collision (σt = 1); 1 − u ∈ (0, 1] keeps the log finite.
            let t = -(1.0 - rng.random::<f64>()).ln();
            // Leave through the surface: the flight crosses z = 0 (never for the unscattered photon, dir = +z).
            if pos.z + dir.z * t < 0.0 {
                tally.exit(scatterings, weight, -dir.z);
                return;
            }
            pos += dir * t;
            tally.events += 1;
            if pos.length_squared() > self.kill_radius_sq {
                tally.dropped += weight;
                return;
            }
            // Scatter: the photon survives with weight α, the rest is absorbed.
            scatterings += 1;
            tally.absorbed += weight * (1.0 - self.albedo);
            weight *= self.albedo;
            if weight <= 0.0 {
                return;
            }
            if scatterings >= MAX_SCATTERINGS {
                tally.dropped += weight;
                return;
            }
            if weight < ROULETTE_THRESHOLD {
                let survive = weight / ROULETTE_THRESHOLD;
                if rng.random::<f64>() >= survive {
                    return;
                }
                weight /= survive;
            }
            dir = self.hg.sample(dir, [rng.random(), rng.random()]).w_out;
        }
    }
}

/// Weights leaving per order (1, 2, ≥ 3), absorbed and dropped, per chunk or batch.
#[derive(Debug, Clone, Default)]
struct ExitTally {
    order: [f64; 3],
    by_cosine: [f64; EXIT_COSINE_BINS],
    absorbed: f64,
    dropped: f64,
    events: u64,
}

impl ExitTally {
    fn exit(&mut self, scatterings: u32, weight: f64, mu: f64) {
        match scatterings {
            0 => {}
            1 => self.order[0] += weight,
            2 => self.order[1] += weight,
            _ => {
                self.order[2] += weight;
                let bin = ((mu * EXIT_COSINE_BINS as f64) as usize).min(EXIT_COSINE_BINS - 1);
                self.by_cosine[bin] += weight;
            }
        }
    }

    fn add(&mut self, o: &ExitTally) {
        for (a, b) in self.order.iter_mut().zip(o.order) {
            *a += b;
        }
        for (a, b) in self.by_cosine.iter_mut().zip(o.by_cosine) {
            *a += b;
        }
        self.absorbed += o.absorbed;
        self.dropped += o.dropped;
        self.events += o.events;
    }

    fn scaled(&self, s: f64) -> Self {
        Self {
            order: self.order.map(|v| v * s),
            by_cosine: self.by_cosine.map(|v| v * s),
            absorbed: self.absorbed * s,
            dropped: self.dropped * s,
            events: self.events,
        }
    }
}

fn mean_and_stderr(values: impl Iterator<Item = f64>) -> Estimate {
    let v: Vec<f64> = values.collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    Estimate {
        mean,
        stderr: (var / n).sqrt(),
    }
}

// ---------------------------------------------------------------------------------------------------------------
// The image model's reflectance from the table's cells
// ---------------------------------------------------------------------------------------------------------------

/// The hemispherical order ≥ 3 reflectance that the image model with extrapolation distance `z_b` (mfp; `+inf`: no
/// image) predicts for the canonical half-space at normal incidence, from channel `c`'s cell averages (module docs
/// for the derivation). The clamp `max(0, real − image)` is applied per point, exactly for piecewise-constant cells.
pub fn image_model_exitance(table: &Table, c: usize, z_b: f64) -> Result<f64, CalibrationError> {
    if c >= CHANNELS {
        return Err(CalibrationError::ChannelOutOfRange(c));
    }
    if z_b.is_nan() || z_b < 0.0 {
        return Err(CalibrationError::InvalidExtrapolation(z_b));
    }
    let grid = &table.grids[c];
    let data = table.channel(c);
    let [n_r, n_z, n_t, n_p] = grid.shape();
    let z_max = grid.z.max();
    if z_max <= 0.0 {
        return Ok(0.0);
    }
    let with_image = z_b.is_finite();

    // Depth breakpoints: the real cells' z edges, and the image cells' z' edges mapped through d = −z' − 2 z_b.
    let mut d_breaks = vec![0.0, z_max];
    for &e in grid.z.edges() {
        if e > 0.0 && e < z_max {
            d_breaks.push(e);
        }
        let d = -e - 2.0 * z_b;
        if with_image && d > 0.0 && d < z_max {
            d_breaks.push(d);
        }
    }
    let d_pieces = pieces(d_breaks);

    // Exit-cosine breakpoints: μ = −cos θ for the real cells, μ = cos θ' for the image cells.
    let mut mu_breaks = vec![0.0, 1.0];
    for &e in grid.theta.edges() {
        for mu in [-e.cos(), e.cos()] {
            if mu > 0.0 && mu < 1.0 {
                mu_breaks.push(mu);
            }
        }
    }
    let mu_pieces: Vec<(f64, f64, Option<usize>, Option<usize>)> = pieces(mu_breaks)
        .into_iter()
        .map(|(m0, m1)| {
            let m = 0.5 * (m0 + m1);
            let real = grid.theta.locate((-m).acos());
            let image = grid.theta.locate(m.acos());
            (m0, m1, real, image)
        })
        .collect();

    let ring: Vec<f64> = (0..n_r)
        .map(|i| {
            let (r0, r1) = (grid.rho.edges()[i], grid.rho.edges()[i + 1]);
            PI * (r1 * r1 - r0 * r0)
        })
        .collect();
    let azimuth: Vec<f64> = (0..n_p)
        .map(|i| 2.0 * (grid.phi.edges()[i + 1] - grid.phi.edges()[i]))
        .collect();
    let index = |ir: usize, iz: usize, it: usize| ((ir * n_z + iz) * n_t + it) * n_p;

    // One partial sum per depth piece (in parallel), added in order.
    let partial: Vec<f64> = d_pieces
        .par_iter()
        .map(|&(d0, d1)| {
            let d = 0.5 * (d0 + d1);
            let Some(iz) = grid.z.locate(d) else {
                return 0.0;
            };
            let iz_image = if with_image {
                grid.z.locate(-d - 2.0 * z_b)
            } else {
                None
            };
            let mut sum = 0.0;
            for &(m0, m1, it, it_image) in &mu_pieces {
                let Some(it) = it else { continue };
                let weight = exponential_weight(d0, d1, m0, m1);
                if weight <= 0.0 {
                    continue;
                }
                let image = match (iz_image, it_image) {
                    (Some(iz), Some(it)) => Some((iz, it)),
                    _ => None,
                };
                let mut cells = 0.0;
                for (ir, &area) in ring.iter().enumerate() {
                    let real_row = &data[index(ir, iz, it)..][..n_p];
                    let mut row = 0.0;
                    match image {
                        Some((iz_i, it_i)) => {
                            let image_row = &data[index(ir, iz_i, it_i)..][..n_p];
                            for ((&a, &b), &w) in real_row.iter().zip(image_row).zip(&azimuth) {
                                row += w * (a as f64 - b as f64).max(0.0);
                            }
                        }
                        None => {
                            for (&a, &w) in real_row.iter().zip(&azimuth) {
                                row += w * (a as f64).max(0.0);
                            }
                        }
                    }
                    cells += area * row;
                }
                sum += weight * cells;
            }
            sum
        })
        .collect();
    Ok(partial.iter().sum())
}

/// How the image model's reflectance evaluates J.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelRule {
    /// The table's cell averages, integrated exactly ([`image_model_exitance`]).
    CellAverages,
    /// The renderer's multilinear [`Table::lookup`], by [`LOOKUP_POINTS`]-point Gauss–Legendre quadrature per
    /// cell and axis ([`lookup_model_exitance`]): the rule the calibrated k is used with.
    Lookup,
}

/// Gauss points per cell and axis of [`lookup_model_exitance`]. Measured on the default wholemilk table (32 × 50 ×
/// 16 × 8): k with 2 points is 0.003–0.006 below k with 4 (about 0.3 % of the order ≥ 3 reflectance), in 2.2 s
/// per channel against 17–34 s on two cores.
pub const LOOKUP_POINTS: usize = 2;

/// The image model's reflectance of [`image_model_exitance`], with J from the renderer's multilinear
/// [`Table::lookup`] for both terms instead of the cell averages: Gauss quadrature over every real cell with
/// z > 0 and μ = −cos θ > 0 (ρ with 2πρ, d, μ with e^{−d/μ}, φ with 2 for the fold), the clamp per point.
pub fn lookup_model_exitance(table: &Table, c: usize, z_b: f64) -> Result<f64, CalibrationError> {
    // Two-point Gauss–Legendre on [0, 1].
    const _: () = assert!(LOOKUP_POINTS == 2);
    let h = 0.5 / 3f64.sqrt();
    lookup_model_exitance_with(table, c, z_b, &[(0.5 - h, 0.5), (0.5 + h, 0.5)])
}

/// [`lookup_model_exitance`] with another quadrature rule on [0, 1] (nodes, weights) per cell and axis: for
/// checking the convergence of the default two-point rule.
pub fn lookup_model_exitance_with(
    table: &Table,
    c: usize,
    z_b: f64,
    gl: &[(f64, f64)],
) -> Result<f64, CalibrationError> {
    if c >= CHANNELS {
        return Err(CalibrationError::ChannelOutOfRange(c));
    }
    if z_b.is_nan() || z_b < 0.0 {
        return Err(CalibrationError::InvalidExtrapolation(z_b));
    }
    let grid = &table.grids[c];
    let (rho, z, theta, phi) = (
        grid.rho.edges(),
        grid.z.edges(),
        grid.theta.edges(),
        grid.phi.edges(),
    );
    let sums: Vec<f64> = (0..grid.rho.len())
        .into_par_iter()
        .map(|ir| {
            let mut sum = 0.0;
            for iz in (0..grid.z.len()).filter(|&iz| z[iz] >= 0.0) {
                for it in 0..grid.theta.len() {
                    let (m0, m1) = ((-theta[it].cos()).max(0.0), -theta[it + 1].cos());
                    if m1 <= m0 {
                        continue;
                    }
                    for ip in 0..grid.phi.len() {
                        for &(xr, wr) in gl {
                            let r = rho[ir] + (rho[ir + 1] - rho[ir]) * xr;
                            let wr = wr * (rho[ir + 1] - rho[ir]) * 2.0 * PI * r;
                            for &(xd, wd) in gl {
                                let d = z[iz] + (z[iz + 1] - z[iz]) * xd;
                                let wd = wd * (z[iz + 1] - z[iz]);
                                for &(xm, wm) in gl {
                                    let mu = m0 + (m1 - m0) * xm;
                                    let wm = wm * (m1 - m0) * (-d / mu).exp();
                                    for &(xp, wp) in gl {
                                        let p = phi[ip] + (phi[ip + 1] - phi[ip]) * xp;
                                        let wp = wp * (phi[ip + 1] - phi[ip]) * 2.0;
                                        let real = table.lookup(c, r, d, (-mu).acos(), p);
                                        let image = if z_b.is_finite() {
                                            table.lookup(c, r, -d - 2.0 * z_b, mu.acos(), p)
                                        } else {
                                            0.0
                                        };
                                        sum += wr * wd * wm * wp * (real - image).max(0.0);
                                    }
                                }
                            }
                        }
                    }
                }
            }
            sum
        })
        .collect();
    Ok(sums.iter().sum())
}

/// The image model's reflectance by `rule`.
pub fn model_exitance(
    table: &Table,
    c: usize,
    z_b: f64,
    rule: ModelRule,
) -> Result<f64, CalibrationError> {
    match rule {
        ModelRule::CellAverages => image_model_exitance(table, c, z_b),
        ModelRule::Lookup => lookup_model_exitance(table, c, z_b),
    }
}

/// Sorted breakpoints → consecutive intervals, without slivers narrower than 1e-12 (rounding of cos(π − e)).
fn pieces(mut breaks: Vec<f64>) -> Vec<(f64, f64)> {
    breaks.sort_by(f64::total_cmp);
    breaks.dedup_by(|b, a| (*b - *a).abs() < 1e-12);
    breaks.windows(2).map(|w| (w[0], w[1])).collect()
}

/// ∫_{μ0}^{μ1} ∫_{d0}^{d1} e^{−d/μ} dd dμ (0 ≤ d0 < d1, 0 ≤ μ0 < μ1 ≤ 1), in closed form with
/// F(a, μ) = ∫₀^μ m e^{−a/m} dm = μ² E₃(a/μ).
pub fn exponential_weight(d0: f64, d1: f64, mu0: f64, mu1: f64) -> f64 {
    let f = |a: f64, mu: f64| {
        if mu <= 0.0 {
            0.0
        } else {
            mu * mu * exponential_integral(3, a / mu)
        }
    };
    (f(d0, mu1) - f(d0, mu0) - f(d1, mu1) + f(d1, mu0)).max(0.0)
}

/// The exponential integral Eₙ(x) = ∫₁^∞ e^{−x t} t^{−n} dt for x ≥ 0 (E₀(x) = e^{−x}/x; E₀(0) = E₁(0) = +inf).
/// Series for x ≤ 1, Lentz's continued fraction beyond (Numerical Recipes §6.3); relative error ~1e-15.
/// Non-finite or negative x gives NaN; large x underflows to 0.
pub fn exponential_integral(n: u32, x: f64) -> f64 {
    const EULER: f64 = 0.577_215_664_901_532_9;
    const EPS: f64 = 1e-16;
    const MAX_ITERATIONS: u32 = 1000;
    if x.is_nan() || x < 0.0 {
        return f64::NAN;
    }
    if x.is_infinite() {
        return 0.0;
    }
    if n == 0 {
        return (-x).exp() / x;
    }
    let nm1 = n - 1;
    if x == 0.0 {
        return if nm1 == 0 {
            f64::INFINITY
        } else {
            1.0 / nm1 as f64
        };
    }
    if x > 1.0 {
        let tiny = f64::MIN_POSITIVE / EPS;
        let mut b = x + n as f64;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..=MAX_ITERATIONS {
            let an = -(i as f64) * (nm1 + i) as f64;
            b += 2.0;
            d = 1.0 / (an * d + b);
            c = b + an / c;
            let delta = c * d;
            h *= delta;
            if (delta - 1.0).abs() < EPS {
                break;
            }
        }
        return h * (-x).exp();
    }
    let mut ans = if nm1 != 0 {
        1.0 / nm1 as f64
    } else {
        -x.ln() - EULER
    };
    let mut fact = 1.0;
    for i in 1..=MAX_ITERATIONS {
        fact *= -x / i as f64;
        let delta = if i != nm1 {
            -fact / (i as f64 - nm1 as f64)
        } else {
            let psi = -EULER + (1..=nm1).map(|k| 1.0 / k as f64).sum::<f64>();
            fact * (-x.ln() + psi)
        };
        ans += delta;
        if delta.abs() < ans.abs() * EPS {
            break;
        }
    }
    ans
}

// ---------------------------------------------------------------------------------------------------------------
// Calibration
// ---------------------------------------------------------------------------------------------------------------

/// Find `k ∈ [0, K_MAX]` (z_b = k/σt', σt' = 1 − α g) for which [`image_model_exitance`] of channel `c` equals
/// `target`, the exact order ≥ 3 reflectance (e.g. `half_space_exitance(..).order3_plus.mean`), by bisection.
/// The model's reflectance grows with `k` (a farther image subtracts less); a target outside its range on
/// [0, K_MAX] is a typed error that says which end.
pub fn calibrate_extrapolation(
    table: &Table,
    c: usize,
    albedo: f64,
    g: f64,
    target: f64,
    rule: ModelRule,
) -> Result<Calibration, CalibrationError> {
    if c >= CHANNELS {
        return Err(CalibrationError::ChannelOutOfRange(c));
    }
    if !((0.0..=1.0).contains(&albedo) && g.is_finite() && g.abs() < 1.0) {
        return Err(CalibrationError::InvalidMedium {
            channel: c,
            albedo,
            g,
        });
    }
    if !(target.is_finite() && target >= 0.0) {
        return Err(CalibrationError::InvalidTarget { channel: c, target });
    }
    // σt' = 1 − α g ∈ (0, 2) for α ∈ [0, 1], |g| < 1.
    let reduced_extinction = 1.0 - albedo * g;
    let model = |k: f64| -> Result<f64, CalibrationError> {
        let value = model_exitance(table, c, k / reduced_extinction, rule)?;
        if value.is_finite() {
            Ok(value)
        } else {
            Err(CalibrationError::NotFinite { channel: c })
        }
    };
    let (mut k_lo, mut k_hi) = (0.0, K_MAX);
    let (lowest, highest) = (model(k_lo)?, model(k_hi)?);
    if highest <= lowest {
        return Err(CalibrationError::Insensitive {
            channel: c,
            value: lowest,
        });
    }
    if target < lowest {
        return Err(CalibrationError::TargetBelowRange {
            channel: c,
            target,
            lowest,
        });
    }
    if target > highest {
        return Err(CalibrationError::TargetAboveRange {
            channel: c,
            target,
            highest,
        });
    }
    // Bisection keeping model(k_lo) <= target <= model(k_hi) (which survives noise-induced non-monotonicity).
    while k_hi - k_lo > K_TOLERANCE {
        let mid = 0.5 * (k_lo + k_hi);
        if model(mid)? < target {
            k_lo = mid;
        } else {
            k_hi = mid;
        }
    }
    let k = 0.5 * (k_lo + k_hi);
    let value = model(k)?;
    let (a, b) = ((k - SLOPE_STEP).max(0.0), (k + SLOPE_STEP).min(K_MAX));
    let slope = (model(b)? - model(a)?) / (b - a);
    Ok(Calibration {
        k,
        z_b: k / reduced_extinction,
        reduced_extinction,
        target,
        model: value,
        residual: value - target,
        slope,
        half_space: None,
        saturated: false,
    })
}

/// The calibration pinned at the end `k` of the range, for a target outside it.
fn saturated(
    table: &Table,
    (c, albedo, g): (usize, f64, f64),
    target: f64,
    k: f64,
    rule: ModelRule,
) -> Result<Calibration, CalibrationError> {
    let reduced_extinction = 1.0 - albedo * g;
    let model = model_exitance(table, c, k / reduced_extinction, rule)?;
    Ok(Calibration {
        k,
        z_b: k / reduced_extinction,
        reduced_extinction,
        target,
        model,
        residual: model - target,
        slope: 0.0,
        half_space: None,
        saturated: true,
    })
}

/// Both steps for every channel (a target outside the model's range pins k at the nearer end, `saturated`): the exact half-space order ≥ 3 reflectance of (α_c, g_c, kill radius_c) with
/// `photons` photons, then [`calibrate_extrapolation`] on `table`'s channel c with the renderer's evaluation
/// rule ([`ModelRule::Lookup`]: the k the renderer uses is fitted with the J it sees). Channels with the same inputs share
/// one Monte Carlo run; all channels use the same `seed` (common random numbers across channels).
pub fn calibrate_for_table(
    table: &Table,
    albedo: [f64; CHANNELS],
    g: [f64; CHANNELS],
    kill_radius: [Option<f64>; CHANNELS],
    photons: u64,
    seed: u64,
) -> Result<[Calibration; CHANNELS], CalibrationError> {
    let mut estimates: Vec<ExitanceEstimate> = Vec::with_capacity(CHANNELS);
    let mut out = Vec::with_capacity(CHANNELS);
    for c in 0..CHANNELS {
        let same = (0..c)
            .find(|&o| albedo[o] == albedo[c] && g[o] == g[c] && kill_radius[o] == kill_radius[c]);
        let estimate = match same {
            Some(o) => estimates[o].clone(),
            None => half_space_exitance(albedo[c], g[c], kill_radius[c], photons, seed)
                .map_err(|source| CalibrationError::HalfSpace { channel: c, source })?,
        };
        let target = estimate.order3_plus.mean;
        let rule = ModelRule::Lookup;
        let mut calibration = match calibrate_extrapolation(table, c, albedo[c], g[c], target, rule)
        {
            // A target beyond what any k reaches: the nearest end is the best k (k = K_MAX is an image so far
            // that it hardly subtracts: optically thin media, where order ≥ 3 barely sees the boundary).
            Err(CalibrationError::TargetAboveRange { .. }) => {
                saturated(table, (c, albedo[c], g[c]), target, K_MAX, rule)?
            }
            Err(CalibrationError::TargetBelowRange { .. }) => {
                saturated(table, (c, albedo[c], g[c]), target, 0.0, rule)?
            }
            other => other?,
        };
        calibration.half_space = Some(estimate.clone());
        estimates.push(estimate);
        out.push(calibration);
    }
    out.try_into()
        .map_err(|_| CalibrationError::ChannelOutOfRange(CHANNELS))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eₙ(x) by brute-force quadrature of ∫₀¹ e^{−x/s} s^{n−2} ds (t = 1/s), midpoint rule with many points.
    fn e_n_quadrature(n: u32, x: f64) -> f64 {
        let m = 200_000;
        (0..m)
            .map(|i| {
                let s = (i as f64 + 0.5) / m as f64;
                (-x / s).exp() * s.powi(n as i32 - 2)
            })
            .sum::<f64>()
            / m as f64
    }

    #[test]
    fn exponential_integral_matches_known_values_and_quadrature() {
        // E₁(1) = 0.219383934395520 (Abramowitz & Stegun table 5.1); E₃ by the recurrence E_{n+1} = (e^{−x} − x Eₙ)/n.
        assert!((exponential_integral(1, 1.0) - 0.219_383_934_395_520).abs() < 1e-14);
        let e1 = 0.219_383_934_395_520_3;
        let e2 = (-1.0_f64).exp() - e1;
        let e3 = ((-1.0_f64).exp() - e2) / 2.0;
        assert!((exponential_integral(3, 1.0) - e3).abs() < 1e-14);
        assert_eq!(exponential_integral(3, 0.0), 0.5);
        for x in [1e-6, 0.01, 0.3, 0.999, 1.001, 2.5, 10.0, 40.0] {
            let (a, b) = (exponential_integral(3, x), e_n_quadrature(3, x));
            assert!((a - b).abs() <= 1e-8 * b.max(1e-300), "x = {x}: {a} vs {b}");
        }
        assert_eq!(exponential_integral(3, 1e4), 0.0);
        assert!(exponential_integral(3, f64::NAN).is_nan());
    }

    #[test]
    fn exponential_weight_matches_a_direct_double_integral() {
        for (d0, d1, m0, m1) in [
            (0.0, 0.01, 0.0, 0.1),
            (0.3, 0.9, 0.2, 0.7),
            (2.0, 5.0, 0.5, 1.0),
            (0.0, 100.0, 0.0, 1.0),
        ] {
            let n = 2000;
            let mut direct = 0.0;
            for i in 0..n {
                let mu = m0 + (m1 - m0) * (i as f64 + 0.5) / n as f64;
                direct += mu * ((-d0 / mu).exp() - (-d1 / mu).exp()) * (m1 - m0) / n as f64;
            }
            let w = exponential_weight(d0, d1, m0, m1);
            assert!((w - direct).abs() < 1e-6 * direct, "{w} vs {direct}");
        }
        // The whole half-space and hemisphere: ∫₀¹ ∫₀^∞ e^{−d/μ} dd dμ = ∫₀¹ μ dμ = 1/2.
        assert!((exponential_weight(0.0, 1e9, 0.0, 1.0) - 0.5).abs() < 1e-15);
    }
}
