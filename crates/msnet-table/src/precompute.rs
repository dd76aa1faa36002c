//! The random walks and their accumulation into the table.
//!
//! **Estimator.** A photon starts at the origin travelling along +z with weight 1 and is never absorbed in the walk
//! itself: channel c carries the weight α_c^k after k scatterings, so one walk serves every channel that shares
//! its g. Free flights are exponential (σt = 1). At each collision of a photon that has already scattered at least
//! twice (its third or later collision), the collision weight α_c^k is added to the histogram of incoming directions
//! of that spatial cell (collision estimator of the collision density ψ≥2). After each batch the histogram is turned
//! into in-scattered radiance with the [`ScatterKernel`]: `J = α Σ_i H[i] K[i][o] / (N V)`.
//!
//! **Termination.** Russian roulette once the largest channel weight drops below [`ROULETTE_THRESHOLD`] (unbiased).
//! With a `kill_radius` (given when a scene bounds the medium) a channel's weight is zeroed once the photon is
//! farther than that from the source: in the scene it would have left the medium. α = 1 without a kill radius is
//! refused: nothing would end the walks.
//!
//! **Errors and determinism.** Photons are split into [`BATCHES`] batches, each into chunks of [`CHUNK`] photons
//! with their own random stream (keyed by seed, g-group and chunk index). Histograms are summed with fixed-point
//! atomic integers, which add in any order to the same bits, and batches are reduced in order: the files are
//! identical for any thread count. The standard error of each cell is the spread of the batch means.

use std::sync::atomic::{AtomicU64, Ordering};

use glam::DVec3;
use msnet_medium::{CHANNELS, HenyeyGreenstein, stream_seed};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use crate::frame::SourceCoords;
use crate::grid::Grid;
use crate::kernel::ScatterKernel;
use crate::table::Table;

/// Batches for the batch-means standard error (B − 1 = 15 degrees of freedom: the stderr itself is known to ±18 %).
pub const BATCHES: usize = 16;
/// Photons per random stream.
pub const CHUNK: usize = 512;
/// Russian roulette starts below this largest channel weight.
pub const ROULETTE_THRESHOLD: f64 = 0.25;
/// Fixed-point scale of the histograms: 2⁻³² resolution, room for 4·10⁹ units of weight per cell and batch.
const FIXED_SCALE: f64 = 4_294_967_296.0;
/// A walk longer than this many scatterings is cut (only reachable for α within 10⁻⁸ of 1 with a huge kill radius).
pub const MAX_SCATTERINGS: u32 = 100_000_000;

/// What to compute.
#[derive(Debug, Clone)]
pub struct PrecomputeConfig {
    pub albedo: [f64; CHANNELS],
    pub g: [f64; CHANNELS],
    /// One grid per channel; all with the same shape.
    pub grids: [Grid; CHANNELS],
    /// Per channel, in mfp: walks end beyond this distance from the source. `None`: infinite medium.
    pub kill_radius: [Option<f64>; CHANNELS],
    /// Rounded up to a multiple of [`BATCHES`].
    pub photons: u64,
    pub seed: u64,
}

/// Why a table cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PrecomputeError {
    #[error(
        "albedo[{channel}] = {albedo}: with no absorption (albedo 1) the infinite-medium order >= 3 field has infinite energy and the walks never end; give a scene (its size bounds the walks) or an albedo below 1"
    )]
    NoAbsorption { channel: usize, albedo: f64 },
    #[error("albedo[{channel}] = {albedo} is outside [0, 1]")]
    AlbedoOutOfRange { channel: usize, albedo: f64 },
    #[error("g[{channel}] = {g} is outside (-1, 1)")]
    AsymmetryOutOfRange { channel: usize, g: f64 },
    #[error("the channels' grids differ in shape ({0:?} vs {1:?}): table.npy stores one shape")]
    ShapeMismatch([usize; 4], [usize; 4]),
    #[error("photons must be at least {BATCHES}")]
    TooFewPhotons,
}

/// Exact-identity checks measured during the walk (not from the binned table), per channel.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Moments {
    /// ∫∫ J dV dω over all space (the estimator of α³/(1 − α)) and its standard error.
    pub energy: [f64; CHANNELS],
    pub energy_stderr: [f64; CHANNELS],
    /// The part of it that fell outside the grid.
    pub energy_outside: [f64; CHANNELS],
    /// ∫∫ z J dV dω over all space and its standard error.
    pub z_moment: [f64; CHANNELS],
    pub z_moment_stderr: [f64; CHANNELS],
    pub z_moment_outside: [f64; CHANNELS],
}

/// A computed table with what was measured on the way.
#[derive(Debug, Clone)]
pub struct Precomputed {
    pub table: Table,
    pub moments: Moments,
    pub photons: u64,
    pub scattering_events: u64,
}

/// Exact ∫∫ J dV dω in an infinite medium: α³/(1 − α) (validation.md §1).
pub fn exact_energy(albedo: f64) -> f64 {
    albedo.powi(3) / (1.0 - albedo)
}

/// Exact ∫∫ z J dV dω in an infinite medium: α [α²/(1 − α) − g (αg)²/(1 − αg)]/(1 − g) (validation.md §1).
pub fn exact_z_moment(albedo: f64, g: f64) -> f64 {
    albedo * (albedo * albedo / (1.0 - albedo) - g * (albedo * g).powi(2) / (1.0 - albedo * g))
        / (1.0 - g)
}

/// Bytes per cell and channel while computing: the table's value and standard error, the fixed-point histogram
/// and the batch sums of J and J².
pub const BYTES_PER_CELL: f64 = 32.0;

/// Memory a computation of this resolution needs: [`BYTES_PER_CELL`] per cell and channel, plus one direction
/// kernel of (θ bins × φ bins)² f64 per channel.
pub fn memory_bytes(resolution: [usize; 4]) -> f64 {
    let [r, z, t, p] = resolution.map(|n| n as f64);
    CHANNELS as f64 * (BYTES_PER_CELL * r * z * t * p + 8.0 * (t * p).powi(2))
}

/// The expected number of scattering events of one walk for channel weights that end by absorption (albedo α:
/// Russian roulette below [`ROULETTE_THRESHOLD`], then survival α per step) or by leaving a medium of radius
/// `kill_radius` mfp (diffusion: ⟨r²⟩ ≈ 2n/(1 − g) after n events, so n ≈ R²(1 − g)/2, and at least R), whichever
/// comes first, capped at [`MAX_SCATTERINGS`]. An estimate for sizing the work (within a factor of about two of
/// what a run measures; tested), not a figure of the table.
pub fn expected_events_per_walk(albedo: f64, g: f64, kill_radius: Option<f64>) -> f64 {
    let absorption = if albedo < 1.0 {
        let deterministic = if albedo > ROULETTE_THRESHOLD {
            (ROULETTE_THRESHOLD.ln() / albedo.ln()).ceil()
        } else {
            1.0
        };
        deterministic + albedo / (1.0 - albedo)
    } else {
        f64::INFINITY
    };
    let leaving = kill_radius.map_or(f64::INFINITY, |r| r + r * r * (1.0 - g) / 2.0);
    absorption.min(leaving).min(MAX_SCATTERINGS as f64).max(1.0)
}

/// The expected scattering events of a whole computation: photons (rounded up as [`precompute`] does) × the
/// longest walk of each g-group (a walk serves every channel of its group and ends when the last one does).
pub fn expected_events(config: &PrecomputeConfig) -> f64 {
    let photons = config.photons.div_ceil(BATCHES as u64) as f64 * BATCHES as f64;
    g_groups(&config.g)
        .iter()
        .map(|(g, channels)| {
            channels
                .iter()
                .map(|&c| expected_events_per_walk(config.albedo[c], *g, config.kill_radius[c]))
                .fold(0.0, f64::max)
        })
        .sum::<f64>()
        * photons
}

/// Compute the table. `progress(done)` is called with the number of photons finished so far.
pub fn precompute(
    config: &PrecomputeConfig,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Precomputed, PrecomputeError> {
    for c in 0..CHANNELS {
        let (albedo, g) = (config.albedo[c], config.g[c]);
        if !(0.0..=1.0).contains(&albedo) {
            return Err(PrecomputeError::AlbedoOutOfRange { channel: c, albedo });
        }
        if albedo >= 1.0 && config.kill_radius[c].is_none() {
            return Err(PrecomputeError::NoAbsorption { channel: c, albedo });
        }
        if HenyeyGreenstein::new(g).is_err() {
            return Err(PrecomputeError::AsymmetryOutOfRange { channel: c, g });
        }
        if config.grids[c].shape() != config.grids[0].shape() {
            return Err(PrecomputeError::ShapeMismatch(
                config.grids[0].shape(),
                config.grids[c].shape(),
            ));
        }
    }
    if config.photons < BATCHES as u64 {
        return Err(PrecomputeError::TooFewPhotons);
    }
    let per_batch = config.photons.div_ceil(BATCHES as u64);
    let photons = per_batch * BATCHES as u64;

    let mut table = Table::zeros(config.grids.clone());
    let mut moments = Moments::default();
    let mut events = 0u64;
    let done = AtomicU64::new(0);
    let report = |n: u64| progress(done.fetch_add(n, Ordering::Relaxed) + n);

    let groups = g_groups(&config.g);
    for (group_index, (g, channels)) in groups.iter().enumerate() {
        let group = Group::new(config, *g, channels);
        let mut sums: Vec<BatchSums> = group
            .members
            .iter()
            .map(|m| BatchSums::new(m.n_dir, &config.grids[m.c]))
            .collect();
        let mut scalar = ScalarBatches::default();
        for batch in 0..BATCHES {
            let first = batch as u64 * per_batch;
            let n_chunks = per_batch.div_ceil(CHUNK as u64);
            let tallies: Vec<Tally> = (0..n_chunks)
                .into_par_iter()
                .map(|k| {
                    let start = first + k * CHUNK as u64;
                    let end = (start + CHUNK as u64).min(first + per_batch);
                    // A stream per (batch, chunk): `start / CHUNK` repeated streams across batches whenever
                    // the photons per batch were not a multiple of CHUNK (1.6 % duplicate walks at 2·10⁵ photons,
                    // which made the batch-means standard errors too small).
                    let chunk_id = batch as u64 * n_chunks + k;
                    let mut rng = Pcg64Mcg::seed_from_u64(stream_seed(
                        config.seed,
                        group_index as u64,
                        chunk_id,
                    ));
                    let mut tally = Tally::default();
                    for _ in start..end {
                        group.walk(&mut rng, &mut tally);
                    }
                    report(end - start);
                    tally
                })
                .collect();
            let mut batch_tally = Tally::default();
            for t in &tallies {
                batch_tally.add(t);
            }
            events += batch_tally.events;
            scalar.push(&batch_tally, per_batch as f64);
            for (m, sum) in group.members.iter().zip(&mut sums) {
                sum.add_batch(m, &config.grids[m.c], config.albedo[m.c], per_batch as f64);
            }
        }
        for (m, sum) in group.members.iter().zip(&sums) {
            sum.finish_into(&mut table, m.c);
            scalar.finish_into(&mut moments, m.c);
        }
    }
    Ok(Precomputed {
        table,
        moments,
        photons,
        scattering_events: events,
    })
}

/// Channels grouped by equal g: one set of walks per group.
pub fn g_groups(g: &[f64; CHANNELS]) -> Vec<(f64, Vec<usize>)> {
    let mut groups: Vec<(f64, Vec<usize>)> = Vec::new();
    for (c, &gc) in g.iter().enumerate() {
        match groups.iter_mut().find(|(g, _)| *g == gc) {
            Some((_, members)) => members.push(c),
            None => groups.push((gc, vec![c])),
        }
    }
    groups
}

/// The photon count [`precompute`] reports through `progress` when it is done.
pub fn progress_total(config: &PrecomputeConfig) -> u64 {
    config.photons.div_ceil(BATCHES as u64) * BATCHES as u64 * g_groups(&config.g).len() as u64
}

/// Per-chunk scalar tallies, per channel (summed in chunk order, so deterministic).
#[derive(Debug, Default, Clone)]
struct Tally {
    events: u64,
    energy: [f64; CHANNELS],
    energy_outside: [f64; CHANNELS],
    z: [f64; CHANNELS],
    z_outside: [f64; CHANNELS],
}

impl Tally {
    fn add(&mut self, o: &Tally) {
        self.events += o.events;
        for c in 0..CHANNELS {
            self.energy[c] += o.energy[c];
            self.energy_outside[c] += o.energy_outside[c];
            self.z[c] += o.z[c];
            self.z_outside[c] += o.z_outside[c];
        }
    }
}

#[derive(Debug, Default)]
struct ScalarBatches {
    energy: Vec<[f64; CHANNELS]>,
    energy_outside: Vec<[f64; CHANNELS]>,
    z: Vec<[f64; CHANNELS]>,
    z_outside: Vec<[f64; CHANNELS]>,
}

impl ScalarBatches {
    fn push(&mut self, t: &Tally, n: f64) {
        self.energy.push(t.energy.map(|v| v / n));
        self.energy_outside.push(t.energy_outside.map(|v| v / n));
        self.z.push(t.z.map(|v| v / n));
        self.z_outside.push(t.z_outside.map(|v| v / n));
    }

    fn finish_into(&self, m: &mut Moments, c: usize) {
        let (mean, stderr) = mean_and_stderr(self.energy.iter().map(|v| v[c]));
        m.energy[c] = mean;
        m.energy_stderr[c] = stderr;
        m.energy_outside[c] = mean_and_stderr(self.energy_outside.iter().map(|v| v[c])).0;
        let (mean, stderr) = mean_and_stderr(self.z.iter().map(|v| v[c]));
        m.z_moment[c] = mean;
        m.z_moment_stderr[c] = stderr;
        m.z_moment_outside[c] = mean_and_stderr(self.z_outside.iter().map(|v| v[c])).0;
    }
}

fn mean_and_stderr(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let v: Vec<f64> = values.collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// One channel of a walk group.
struct Member {
    c: usize,
    kernel: ScatterKernel,
    /// Direction bins per spatial cell: 1 for the isotropic kernel, θ × φ otherwise.
    n_dir: usize,
    /// Slot of the first member with the same direction axes: members sharing it share one direction bin per
    /// collision (and one kernel).
    direction_key: usize,
    /// Fixed-point histogram of incoming directions, spatial-major.
    histogram: Vec<AtomicU64>,
}

/// Everything one walk needs for one group of channels sharing g.
struct Group<'a> {
    config: &'a PrecomputeConfig,
    hg: HenyeyGreenstein,
    members: Vec<Member>,
    kill_radius_sq: [f64; CHANNELS],
}

impl<'a> Group<'a> {
    fn new(config: &'a PrecomputeConfig, g: f64, channels: &[usize]) -> Self {
        let mut members: Vec<Member> = Vec::with_capacity(channels.len());
        for &c in channels {
            let grid = &config.grids[c];
            let same_directions = |m: &Member| {
                let other = &config.grids[m.c];
                other.theta == grid.theta && other.phi == grid.phi
            };
            let (direction_key, kernel) = match members.iter().position(same_directions) {
                Some(slot) => (slot, members[slot].kernel.clone()),
                None => (members.len(), ScatterKernel::new(g, grid)),
            };
            let n_dir = kernel.direction_bins(grid);
            let histogram = (0..grid.spatial_cells() * n_dir)
                .map(|_| AtomicU64::new(0))
                .collect();
            members.push(Member {
                c,
                kernel,
                n_dir,
                direction_key,
                histogram,
            });
        }
        let kill_radius_sq =
            std::array::from_fn(|c| config.kill_radius[c].map_or(f64::INFINITY, |r| r * r));
        Self {
            config,
            hg: HenyeyGreenstein::new(g).expect("validated"),
            members,
            kill_radius_sq,
        }
    }

    /// One photon from the origin along +z until roulette ends it.
    fn walk(&self, rng: &mut Pcg64Mcg, tally: &mut Tally) {
        let config = self.config;
        let mut pos = DVec3::ZERO;
        let mut dir = DVec3::Z;
        let mut weight = [0.0; CHANNELS];
        for m in &self.members {
            weight[m.c] = 1.0;
        }
        let mut scatterings = 0u32;
        loop {
            // Sample the distance to the next collision (σt = 1); 1 − u ∈ (0, 1] keeps the log finite.
            let t = -(1.0 - rng.random::<f64>()).ln();
            pos += dir * t;
            tally.events += 1;
            if scatterings >= 2 {
                self.score(pos, dir, &weight, tally);
            }
            // Scatter: the photon survives with weight α per channel.
            scatterings += 1;
            let mut w_max = 0.0_f64;
            let r_sq = pos.length_squared();
            for m in &self.members {
                weight[m.c] *= config.albedo[m.c];
                if r_sq > self.kill_radius_sq[m.c] {
                    weight[m.c] = 0.0;
                }
                w_max = w_max.max(weight[m.c]);
            }
            if w_max <= 0.0 || scatterings >= MAX_SCATTERINGS {
                break;
            }
            if w_max < ROULETTE_THRESHOLD {
                let survive = w_max / ROULETTE_THRESHOLD;
                if rng.random::<f64>() >= survive {
                    break;
                }
                for m in &self.members {
                    weight[m.c] /= survive;
                }
            }
            dir = self.hg.sample(dir, [rng.random(), rng.random()]).w_out;
        }
    }

    /// Score a collision of a photon with ≥ 2 scatterings behind it, arriving along `dir`.
    #[inline]
    fn score(&self, pos: DVec3, dir: DVec3, weight: &[f64; CHANNELS], tally: &mut Tally) {
        let rho = (pos.x * pos.x + pos.y * pos.y).sqrt();
        // The direction bin is the same for every member with the same direction axes: computed once.
        let mut dir_bins = [None; CHANNELS];
        for m in &self.members {
            let c = m.c;
            let w = weight[c];
            if w == 0.0 {
                continue;
            }
            let scattered = w * self.config.albedo[c];
            tally.energy[c] += scattered;
            tally.z[c] += scattered * pos.z;
            let grid = &self.config.grids[c];
            let (Some(ir), Some(iz)) = (grid.rho.locate(rho), grid.z.locate(pos.z)) else {
                tally.energy_outside[c] += scattered;
                tally.z_outside[c] += scattered * pos.z;
                continue;
            };
            let dir_bin = if m.n_dir == 1 {
                0
            } else {
                *dir_bins[m.direction_key].get_or_insert_with(|| direction_bin(grid, pos, dir))
            };
            let index = (ir * grid.z.len() + iz) * m.n_dir + dir_bin;
            m.histogram[index].fetch_add((w * FIXED_SCALE).round() as u64, Ordering::Relaxed);
        }
    }
}

/// The (θ, φ) bin of direction `dir` in the local frame (e_ρ, e_φ, e_z) at `pos` of the canonical source (origin,
/// +z), φ folded into [0, π]; on the axis φ = 0 ([`SourceCoords::new`] is the one definition of the map).
#[inline]
pub fn direction_bin(grid: &Grid, pos: DVec3, dir: DVec3) -> usize {
    let c = SourceCoords::new(pos, DVec3::Z, dir);
    grid.direction_bin(c.theta, c.phi)
}

/// Running sums over batches of one channel's J and J².
struct BatchSums {
    n_out: usize,
    sum: Vec<f64>,
    sum_sq: Vec<f64>,
    batches: usize,
}

impl BatchSums {
    fn new(n_out: usize, grid: &Grid) -> Self {
        let n = grid.spatial_cells() * n_out;
        Self {
            n_out,
            sum: vec![0.0; n],
            sum_sq: vec![0.0; n],
            batches: 0,
        }
    }

    /// Drain the histogram of one batch (resetting it to zero) and add that batch's J to the sums.
    fn add_batch(&mut self, member: &Member, grid: &Grid, albedo: f64, photons: f64) {
        let (histogram, kernel) = (&member.histogram, &member.kernel);
        let (n_in, n_out) = (member.n_dir, self.n_out);
        let n_z = grid.z.len();
        self.sum
            .par_chunks_mut(n_out)
            .zip(self.sum_sq.par_chunks_mut(n_out))
            .zip(histogram.par_chunks(n_in))
            .enumerate()
            .for_each_init(
                || (vec![0.0; n_in], vec![0.0; n_out]),
                |(h, j), (cell, ((sum, sum_sq), hist))| {
                    let norm =
                        1.0 / (FIXED_SCALE * photons * grid.cell_volume(cell / n_z, cell % n_z));
                    for (hv, a) in h.iter_mut().zip(hist) {
                        *hv = a.swap(0, Ordering::Relaxed) as f64 * norm;
                    }
                    kernel.apply(albedo, h, j);
                    for ((s, s2), &v) in sum.iter_mut().zip(sum_sq.iter_mut()).zip(j.iter()) {
                        *s += v;
                        *s2 += v * v;
                    }
                },
            );
        self.batches += 1;
    }

    fn finish_into(&self, table: &mut Table, c: usize) {
        let b = self.batches as f64;
        let n_dir = table.grids[c].direction_cells();
        let (values, stderr) = table.channel_mut(c);
        for cell in 0..self.sum.len() / self.n_out {
            for d in 0..n_dir {
                let k = cell * self.n_out + if self.n_out == 1 { 0 } else { d };
                let mean = self.sum[k] / b;
                let var = ((self.sum_sq[k] / b - mean * mean) * b / (b - 1.0)).max(0.0);
                values[cell * n_dir + d] = mean as f32;
                stderr[cell * n_dir + d] = (var / b).sqrt() as f32;
            }
        }
    }
}
