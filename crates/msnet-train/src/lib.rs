//! `msnet-train` fits the paper's networks to a table: one `4 → 20 → 20 → 1` tanh network per colour channel,
//! trained on ln J with an L2 loss and Adam (learning rate 0.01, cosine-decayed: see [`learning_rate_at`]), 70 % of the cells for training and 30 % held out,
//! 10 000 iterations of mini-batches of [`DEFAULT_BATCH`] cells drawn at random (with replacement) from the
//! training cells. All arithmetic is f64; the result is stored as f32 by `msnet-weights`.
//!
//! **Empty and noisy cells.** ln 0 does not exist, so every cell's target is `ln max(J, floor)` with
//! `floor` = the smallest positive value of the channel: empty cells teach the network "as dark as the table
//! resolves", and every cell the table did resolve keeps its own value. (A floor at a fixed fraction of the peak,
//! 1e-6, was tried first: in a weakly absorbing medium whose grid reaches 1000 mfp, millions of far cells lie
//! below it, the network learnt the floor there, and their huge volume made the linear-domain error 180 %.)
//! Cells above the floor whose standard error exceeds their value ([`MAX_RELATIVE_STDERR`]) are pure noise in
//! the log domain and are left out of both the training and the validation sets (counted in the log).
//!
//! **Emphasis.** A fraction [`DEFAULT_EMPHASIS`] (0.99) of every batch is drawn not uniformly but with probability
//! ∝ measure × J² (the weight of a cell in the linear-domain L2 error the renderer sees). Uniform batches alone fit
//! the log of the millions of dim cells and neglect the few bright ones next to the source: for forward-scattering
//! media (g ≈ 0.9), where J has a narrow peak along the beam axis, that left the decoded table's linear relative L2
//! error above 100 % (measured on lowfatmilk; see the issue notes).
//!
//! It knows nothing of rendering; it reads tables through `msnet-table` and writes through `msnet-weights`.

pub mod mlp;

use msnet_table::Table;
use msnet_weights::network::{
    Architecture, ChannelNet, INPUTS, InputWarp, Normalization, PAPER_ARCHITECTURE,
};
use msnet_weights::{CompactModel, WeightsError};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use mlp::{Adam, Mlp};

/// Cells per Adam step.
pub const DEFAULT_BATCH: usize = 1024;
/// The paper's iteration count.
pub const DEFAULT_ITERATIONS: usize = 10_000;
/// The paper's learning rate.
pub const LEARNING_RATE: f64 = 0.01;
/// Fraction of cells held out for validation.
pub const VALIDATION_FRACTION: f64 = 0.3;
/// Cells above the floor with stderr/value above this are excluded.
pub const MAX_RELATIVE_STDERR: f64 = 1.0;
/// Fraction of each batch drawn ∝ measure × J² instead of uniformly: 0.99. The renderer sees the linear error, and
/// sampling ∝ J² makes the log-domain loss that error to first order (J²·(δ ln J)² ≈ (δJ)²); the 1 % uniform draws keep
/// the dim cells' log fit bounded (validation MSE of ln J 0.6–0.7; 4–6 at 1.0, where the far cells go untrained).
/// Measured with `docs/measurements/network-seeds.sh` (thick sphere's table, 10 000 iterations, the order-3+ render
/// with the image model against the full table's, training seeds 1 / 2 / 3; decoded-table linear rel. L2 R / G / B):
/// 0.9 (the default before): 0.107 / 0.081 / 0.115, L2 4.0 / 3.0 / 4.2 % (seed 1); 0.97: 0.083 / 0.069;
/// **0.99: 0.070 / 0.072 / 0.060**, L2 3.4 / 3.0 / 3.6 %, 3.2 / 3.2 / 3.7 %, 3.0 / 3.1 / 3.3 %; 0.995: 0.087 / 0.072;
/// 1.0: 0.064 / 0.063 / 0.064. Weights ∝ J^p with p ≠ 2 are worse (seeds 1 / 2, 0.97 or 1.0): p = 1 0.22–0.37,
/// p = 3 0.19–0.25. The image model's J_real − J_image amplifies the networks' relative error about fivefold
/// (the same networks with the paper's infinite model are 0.015–0.026 from the table).
pub const DEFAULT_EMPHASIS: f64 = 0.99;
/// Iterations between re-weightings of the emphasised draws with the network's current values
/// ([`emphasis_weights`]) on grids that reach far ([`auto_emphasis_refresh`]): 1000. Measured (`docs/measurements/lowfat.sh`, `docs/measurements/network-seeds.sh`,
/// 10 000 iterations, decoded-table linear rel. L2 R / G / B): lowfatmilk's default table (1030 mfp, fourth-root
/// warp), seeds 1 / 2, never 36.1 / 20.5 / 17.2 and 69.6 / 29.4 / 21.7 %, every 1000: 11.9 / 9.7 / 9.5 and
/// 17.2 / 10.8 / 10.4 % (square-root warp, seed 1: 43.0 / 47.4 / 33.8 → 16.7 / 16.3 / 13.3 %); whole milk's
/// table (thick sphere, seeds 1 / 2 / 3), never 3.4 / 3.0 / 3.6, 3.2 / 3.2 / 3.7, 3.0 / 3.1 / 3.3 % with the
/// order-3+ render 0.070 / 0.072 / 0.060 from the table's, every 1000: 3.4 / 2.9 / 3.5, 3.7 / 3.2 / 3.7,
/// 2.6 / 3.0 / 3.3 %, render 0.091 / 0.067 / 0.050: no gain beyond the seeds' spread, and seed 1 (the pipeline's)
/// worse (its gate render against the table 0.0907 → 0.1087, the networks' 16-s row 0.0337 → 0.0400), so near grids
/// keep the J² weights. Every 250 or 500 was
/// worse on lowfatmilk (seed 1, R 30 and 23 %: the draws chase the last errors).
pub const EMPHASIS_REFRESH: usize = 1000;
/// Fraction of each batch drawn ∝ measure × J ([`TrainConfig::energy`]): 0. The J² draws fit the bright cells
/// next to the source, which carry the linear L2 error; the field's energy (measure × J) can lie far from them: on
/// lowfatmilk's 210-mfp scene table 40 % of it is 30–100 mfp from the source and 50 % beyond, where the networks
/// trained on J² alone are 0.4–0.9 of the table. Measured in `msnet-train --energy`'s help: a share of energy
/// draws mends that render and costs the L2 error, and whole milk's render is worse with it.
pub const DEFAULT_ENERGY: f64 = 0.0;
/// Validation cells used for the loss curve (the final figures use all of them).
const CURVE_VALIDATION_CELLS: usize = 8192;

#[derive(Debug, Clone, Copy)]
pub struct TrainConfig {
    pub iterations: usize,
    pub batch: usize,
    pub learning_rate: f64,
    pub seed: u64,
    pub arch: Architecture,
    pub warp: InputWarp,
    /// Loss-curve points every this many iterations.
    pub log_every: usize,
    /// Fraction of each batch drawn ∝ measure × J² (0: uniform batches only).
    pub emphasis: f64,
    /// Every this many iterations the emphasised draws are re-weighted ∝ measure × max(J, J_N)² with the
    /// network's current J_N ([`emphasis_weights`]); 0 (the default here; msnet-train takes
    /// [`auto_emphasis_refresh`]) keeps measure × J² throughout.
    pub emphasis_refresh: usize,
    /// Fraction of each batch drawn ∝ measure × J (the field's energy, where a render's light is) instead; taken
    /// out of the emphasised fraction.
    pub energy: f64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            iterations: DEFAULT_ITERATIONS,
            batch: DEFAULT_BATCH,
            learning_rate: LEARNING_RATE,
            seed: 1,
            arch: PAPER_ARCHITECTURE,
            warp: InputWarp::SignedSqrt,
            log_every: 100,
            emphasis: DEFAULT_EMPHASIS,
            emphasis_refresh: 0,
            energy: DEFAULT_ENERGY,
        }
    }
}

/// What training measured for one channel. Losses are mean squared errors of ln J (natural log units²).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct ChannelLog {
    pub channel: String,
    pub iterations: Vec<usize>,
    pub train_loss: Vec<f64>,
    pub validation_loss: Vec<f64>,
    /// Over every validation cell, at the end.
    pub final_validation_loss: f64,
    /// Relative L2 error of J over the validation cells, weighted by cell volume × solid angle.
    pub validation_linear_rel_l2: f64,
    pub train_cells: usize,
    pub validation_cells: usize,
    pub floored_cells: usize,
    pub excluded_noisy_cells: usize,
    pub floor: f64,
    pub wall_time_s: f64,
}

/// Why a table cannot be trained on, or training did not give a valid model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrainError {
    #[error(
        "channel {channel}: axis {axis} spans [{min:e}, {max:e}] mfp, which the float32 input map of the networks cannot normalise (the range must be finite and non-empty in float32)"
    )]
    AxisRange {
        channel: &'static str,
        axis: &'static str,
        min: f64,
        max: f64,
    },
    #[error(
        "channel {channel}: {cells} usable cells; at least {MIN_CELLS} are needed for the 70/30 split"
    )]
    TooFewCells { channel: &'static str, cells: usize },
    #[error("the trained networks are not a valid model: {0}")]
    Model(WeightsError),
}

/// The fewest usable cells a channel can be trained on.
pub const MIN_CELLS: usize = 4;

const CHANNEL_NAMES: [&str; 3] = ["R", "G", "B"];

/// Grids reaching beyond this (mfp) are far-reaching ([`far_reaching`]): the fourth-root warp and refreshed
/// emphasis weights.
pub const FAR_EXTENT: f64 = 200.0;

/// Whether any channel's grid reaches beyond [`FAR_EXTENT`] mfp: a weakly absorbing medium whose peak next to the
/// source (the first few mfp) is a sliver of the grid. There the square root maps the first mean free path to under
/// 7 % of the input range (13 % at whole milk's 60 mfp, 3 % at lowfat milk's 1030), and the J² weights leave
/// the network's overshoot next to the peak undrawn (lowfat milk: cells of weight share 0.001 fitted e^4–e^5 too
/// bright, carrying half the error).
pub fn far_reaching(table: &Table) -> bool {
    let reach = table
        .grids
        .iter()
        .map(|g| g.rho.max().max(g.z.max()).max(-g.z.min()))
        .fold(0.0, f64::max);
    reach > FAR_EXTENT
}

/// The input warp for a table: [`InputWarp::SignedFourthRoot`] where it is [`far_reaching`], which gives the first
/// mean free path 18 % of the input range at 1030 mfp, [`InputWarp::SignedSqrt`] otherwise. Measured (10 000
/// iterations, emphasis refreshed every 1000): lowfatmilk's default table, decoded-table L2 R / G / B seed 1,
/// square root 16.7 / 16.3 / 13.3 %, fourth root 11.9 / 9.7 / 9.5 %; whole milk's 60-mfp table is better with the
/// square root (the fourth root: 3.65 / 3.34 / 2.78 %, render 0.097 against the table's, seed 1).
pub fn auto_warp(table: &Table) -> InputWarp {
    if far_reaching(table) {
        InputWarp::SignedFourthRoot
    } else {
        InputWarp::SignedSqrt
    }
}

/// Adam steps on far-reaching grids ([`auto_iterations`]): 20 000. lowfatmilk's default table (1030 mfp, seeds
/// 1 / 2 / 3, decoded-table L2 R / G / B) at 10 000: 11.9 / 9.7 / 9.5, 17.2 / 10.8 / 10.4, 12.8 / 8.8 / 9.8 %; at
/// 20 000: 6.9 / 6.2 / 7.2, 6.9 / 7.1 / 7.1, 6.3 / 6.3 / 6.4 % (82 s of training on 2 cores against 41 s).
/// Refreshing every 2000 or 700 instead of 1000 moved which seed was worst, not the spread (R 13.2 / 11.7 / 16.2 %;
/// seed 2 at 700: 13.4 %), and training the same time on two seeds per channel cannot beat one seed trained twice
/// as long.
pub const FAR_ITERATIONS: usize = 20_000;

/// The iterations for a table: [`FAR_ITERATIONS`] where it is [`far_reaching`], [`DEFAULT_ITERATIONS`] otherwise.
pub fn auto_iterations(table: &Table) -> usize {
    if far_reaching(table) {
        FAR_ITERATIONS
    } else {
        DEFAULT_ITERATIONS
    }
}

/// The emphasis refresh for a table: [`EMPHASIS_REFRESH`] where it is [`far_reaching`], 0 (never) otherwise.
pub fn auto_emphasis_refresh(table: &Table) -> usize {
    if far_reaching(table) {
        EMPHASIS_REFRESH
    } else {
        0
    }
}

/// Check, before any training, that every channel's grid can be normalised for float32 networks.
pub fn check_table(table: &Table, warp: InputWarp) -> Result<(), TrainError> {
    for (c, g) in table.grids.iter().enumerate() {
        let ranges = [
            ("rho", g.rho.min(), g.rho.max()),
            ("z", g.z.min(), g.z.max()),
            ("theta", g.theta.min(), g.theta.max()),
            ("phi", g.phi.min(), g.phi.max()),
        ];
        let norm = Normalization {
            warp,
            input_min: ranges.map(|r| r.1 as f32),
            input_max: ranges.map(|r| r.2 as f32),
            output_shift: 0.0,
            output_scale: 1.0,
        };
        let bad = (0..INPUTS).find(|&i| {
            !(norm.input_min[i].is_finite()
                && norm.input_max[i].is_finite()
                && norm.input_max[i] > norm.input_min[i])
        });
        if let Some(i) = bad.or_else(|| norm.non_finite_input_map()) {
            return Err(TrainError::AxisRange {
                channel: CHANNEL_NAMES[c],
                axis: ranges[i].0,
                min: ranges[i].1,
                max: ranges[i].2,
            });
        }
    }
    Ok(())
}

/// The networks and the per-channel logs.
#[derive(Debug, Clone)]
pub struct Trained {
    pub model: CompactModel,
    pub logs: Vec<ChannelLog>,
}

/// Training data of one channel: normalised inputs, standardised targets and cell weights.
#[derive(Debug, Clone)]
pub struct ChannelData {
    pub norm: Normalization,
    /// `x[k][i]`: input i of usable cell k, in [−1, 1] (one row per cell: a batch gathers a cell's inputs from
    /// one cache line rather than four arrays).
    pub x: Vec<[f64; INPUTS]>,
    /// Standardised ln J.
    pub y: Vec<f64>,
    /// Table value and cell measure of each usable cell.
    pub value: Vec<f64>,
    pub measure: Vec<f64>,
    pub train: Vec<usize>,
    pub validation: Vec<usize>,
    pub floored: usize,
    pub excluded: usize,
    pub floor: f64,
}

/// Build the training data of channel `c`: targets, the usable cells and the shuffled 70/30 split.
pub fn channel_data(table: &Table, c: usize, seed: u64, warp: InputWarp) -> ChannelData {
    let g = &table.grids[c];
    let values = table.channel_view(c);
    let errors = table.channel_stderr(c);
    let measures = table.cell_measures(c);
    let smallest = values
        .iter()
        .filter(|&&v| v > 0.0)
        .cloned()
        .fold(f32::INFINITY, f32::min) as f64;
    // An all-zero channel (albedo 0) still trains: to a constant tiny floor.
    let floor = if smallest.is_finite() {
        smallest
    } else {
        1e-30
    };
    let mut x: Vec<[f64; INPUTS]> = Vec::new();
    let (mut ln_y, mut value, mut measure) = (Vec::new(), Vec::new(), Vec::new());
    let (mut floored, mut excluded) = (0, 0);
    let ranges = [
        (g.rho.min(), g.rho.max()),
        (g.z.min(), g.z.max()),
        (g.theta.min(), g.theta.max()),
        (g.phi.min(), g.phi.max()),
    ];
    let mut norm = Normalization {
        warp,
        input_min: ranges.map(|r| r.0 as f32),
        input_max: ranges.map(|r| r.1 as f32),
        output_shift: 0.0,
        output_scale: 1.0,
    };
    // The view's order is the flat storage's, so k is the cell's flat index into the errors and measures.
    for (k, ((ir, iz, it, ip), &v)) in values.indexed_iter().enumerate() {
        let (v, e) = (v as f64, errors[k] as f64);
        if v > floor && e > MAX_RELATIVE_STDERR * v {
            excluded += 1;
            continue;
        }
        if v < floor {
            floored += 1;
        }
        let raw = [
            g.rho.center(ir),
            g.z.center(iz),
            g.theta.center(it),
            g.phi.center(ip),
        ];
        x.push(std::array::from_fn(|i| norm.input_f64(i, raw[i])));
        ln_y.push(v.max(floor).ln());
        value.push(v);
        measure.push(measures[k]);
    }
    let n = ln_y.len();
    let mean = ln_y.iter().sum::<f64>() / n as f64;
    let std = (ln_y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64)
        .sqrt()
        .max(1e-6);
    let y = ln_y.iter().map(|v| (v - mean) / std).collect();
    // Shuffled split (Fisher–Yates with the seed).
    let mut order: Vec<usize> = (0..n).collect();
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x5EED_5EED);
    for i in (1..n).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    let n_val = ((n as f64) * VALIDATION_FRACTION).round() as usize;
    let validation = order[..n_val].to_vec();
    let train = order[n_val..].to_vec();
    norm.output_shift = mean as f32;
    norm.output_scale = std as f32;
    ChannelData {
        norm,
        x,
        y,
        value,
        measure,
        train,
        validation,
        floored,
        excluded,
        floor,
    }
}

/// Train one channel's network.
pub fn train_channel(
    data: &ChannelData,
    config: &TrainConfig,
    channel: usize,
) -> (ChannelNet, ChannelLog) {
    train_channel_with_progress(data, config, channel, &|_| {})
}

/// [`train_channel`], calling `progress(n)` after every `log_every` iterations with the iterations done since
/// the last call.
pub fn train_channel_with_progress(
    data: &ChannelData,
    config: &TrainConfig,
    channel: usize,
    progress: &(dyn Fn(usize) + Sync),
) -> (ChannelNet, ChannelLog) {
    let start = std::time::Instant::now();
    let mut rng =
        Pcg64Mcg::seed_from_u64(config.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ channel as u64);
    let mut mlp = Mlp::init(config.arch, &mut rng);
    let mut adam = Adam::new(mlp.params.len(), config.learning_rate);
    let mut batch_x: [Vec<f64>; INPUTS] = std::array::from_fn(|_| vec![0.0; config.batch]);
    let mut batch_y = vec![0.0; config.batch];
    let mut grad = vec![0.0; mlp.params.len()];
    let curve_cells: Vec<usize> = data
        .validation
        .iter()
        .copied()
        .take(CURVE_VALIDATION_CELLS)
        .collect();
    let scale2 = (data.norm.output_scale as f64).powi(2);
    let mut log = ChannelLog {
        channel: ["R", "G", "B"][channel].into(),
        iterations: vec![],
        train_loss: vec![],
        validation_loss: vec![],
        final_validation_loss: 0.0,
        validation_linear_rel_l2: 0.0,
        train_cells: data.train.len(),
        validation_cells: data.validation.len(),
        floored_cells: data.floored,
        excluded_noisy_cells: data.excluded,
        floor: data.floor,
        wall_time_s: 0.0,
    };
    // Cumulative L2 weights of the training cells, for the emphasised part of each batch.
    let mut cumulative = Cumulative::new(emphasis_weights(data, None, 2).into_iter());
    let mut total = cumulative.total();
    let mut energy = Cumulative::new(emphasis_weights(data, None, 1).into_iter());
    let mut energy_total = energy.total();
    let emphasised = if total > 0.0 && total.is_finite() {
        ((config.emphasis.clamp(0.0, 1.0) * config.batch as f64).round() as usize).min(config.batch)
    } else {
        0
    };
    let by_energy = if energy_total > 0.0 && energy_total.is_finite() {
        ((config.energy.clamp(0.0, 1.0) * config.batch as f64).round() as usize).min(emphasised)
    } else {
        0
    };
    let mut running = 0.0;
    let mut running_n = 0;
    for it in 1..=config.iterations {
        if config.emphasis_refresh > 0 && it > 1 && (it - 1) % config.emphasis_refresh == 0 {
            let net = ChannelNet {
                arch: config.arch,
                norm: data.norm,
                params: mlp.params.iter().map(|&p| p as f32).collect(),
            };
            let refreshed = Cumulative::new(emphasis_weights(data, Some(&net), 2).into_iter());
            if refreshed.total() > 0.0 && refreshed.total().is_finite() {
                cumulative = refreshed;
                total = cumulative.total();
            }
            if by_energy > 0 {
                let refreshed = Cumulative::new(emphasis_weights(data, Some(&net), 1).into_iter());
                if refreshed.total() > 0.0 && refreshed.total().is_finite() {
                    energy = refreshed;
                    energy_total = energy.total();
                }
            }
        }
        for s in 0..config.batch {
            let k = if s < by_energy {
                let u = rng.random::<f64>() * energy_total;
                data.train[energy.find(u).min(data.train.len() - 1)]
            } else if s < emphasised {
                let u = rng.random::<f64>() * total;
                data.train[cumulative.find(u).min(data.train.len() - 1)]
            } else {
                data.train[rng.random_range(0..data.train.len())]
            };
            let row = &data.x[k];
            for (column, &v) in batch_x.iter_mut().zip(row) {
                column[s] = v;
            }
            batch_y[s] = data.y[k];
        }
        let loss = mlp.loss_and_gradient_chunked(&batch_x, &batch_y, &mut grad);
        adam.set_learning_rate(learning_rate_at(config, it));
        adam.step(&mut mlp.params, &grad);
        running += loss;
        running_n += 1;
        if it % config.log_every == 0 || it == config.iterations {
            progress(it - log.iterations.last().copied().unwrap_or(0));
            log.iterations.push(it);
            log.train_loss.push(running / running_n as f64 * scale2);
            log.validation_loss
                .push(mlp.mean_squared_error(data, &curve_cells) * scale2);
            running = 0.0;
            running_n = 0;
        }
    }
    log.final_validation_loss = mlp.mean_squared_error(data, &data.validation) * scale2;
    let net = ChannelNet {
        arch: config.arch,
        norm: data.norm,
        params: mlp.params.iter().map(|&p| p as f32).collect(),
    };
    log.validation_linear_rel_l2 = linear_rel_l2(&net, data, &data.validation);
    log.wall_time_s = start.elapsed().as_secs_f64();
    (net, log)
}

/// The emphasised draws' weight of each training cell (in `data.train`'s order): measure × J² without a network,
/// measure × max(J, J_N)² with one. J² alone is the first-order weight of a cell in the linear-domain L2 error
/// (J² (δ ln J)² ≈ (δJ)²); it misses the cells where the network is far too bright (J_N ≫ J next to a forward
/// lobe's peak, where the linearisation fails and the cell's error is ≈ J_N²), which the brighter of the two
/// weighs as the linear error does. Where the network is close the weight is J²'s.
pub fn emphasis_weights(data: &ChannelData, net: Option<&ChannelNet>, power: i32) -> Vec<f64> {
    let mut weights: Vec<f64> = data
        .train
        .iter()
        .map(|&k| data.measure[k] * data.value[k].powi(power))
        .collect();
    let Some(net) = net else {
        return weights;
    };
    // The network over every usable cell in storage order (the rows are read one after the other, not in the
    // shuffled training order), then each training cell's weight from that. This is the renderer's f32 kernel
    // (the f64 training pass costs seconds per refresh on a 10⁷-cell table): its results are the same bits on
    // every CPU with fused multiply-add (AVX2 or AVX-512); without, they round differently by ~1e-7, which can
    // move a draw across a cell boundary there, so bit-identical weights across such CPUs are not promised.
    let (shift, scale) = (data.norm.output_shift as f64, data.norm.output_scale as f64);
    let mut j_net = vec![0.0f32; data.x.len()];
    let mut y = Vec::new();
    for (rows, out) in data.x.chunks(4096).zip(j_net.chunks_mut(4096)) {
        let x: [Vec<f32>; INPUTS] =
            std::array::from_fn(|i| rows.iter().map(|row| row[i] as f32).collect());
        y.resize(rows.len(), 0.0);
        net.forward_normalized_batch(x.each_ref().map(|c| c.as_slice()), &mut y);
        for (o, &y) in out.iter_mut().zip(&y) {
            *o = y;
        }
    }
    for (&k, w) in data.train.iter().zip(&mut weights) {
        let j = (shift + scale * j_net[k] as f64).exp();
        let brighter = data.measure[k] * j.powi(power);
        if brighter.is_finite() && brighter > *w {
            *w = brighter;
        }
    }
    weights
}

/// Running sums of cell weights, and the cell a uniform draw in [0, total) falls in: [`Cumulative::find`] is
/// `partition_point(|&c| c <= u)` on the sums (the same index, bit for bit), started from a guide table of
/// equal-width buckets of u instead of a binary search over millions of sums (one cache miss per step).
#[derive(Debug, Clone)]
pub struct Cumulative {
    sums: Vec<f64>,
    /// `guide[b]`: the first index whose sum exceeds b · total / buckets.
    guide: Vec<u32>,
    scale: f64,
}

impl Cumulative {
    pub fn new(weights: impl Iterator<Item = f64>) -> Self {
        let mut total = 0.0;
        let sums: Vec<f64> = weights
            .map(|w| {
                total += w;
                total
            })
            .collect();
        let buckets = sums.len().max(1);
        let scale = if total > 0.0 && total.is_finite() {
            buckets as f64 / total
        } else {
            0.0
        };
        let mut guide = Vec::with_capacity(buckets + 1);
        let mut i = 0;
        for b in 0..=buckets {
            let edge = b as f64 * (total / buckets as f64);
            while i < sums.len() && sums[i] <= edge {
                i += 1;
            }
            guide.push(i as u32);
        }
        Self { sums, guide, scale }
    }

    /// The sum of every weight.
    pub fn total(&self) -> f64 {
        self.sums.last().copied().unwrap_or(0.0)
    }

    /// The first index whose running sum exceeds `u` (`sums.len()` if none).
    #[inline]
    pub fn find(&self, u: f64) -> usize {
        let below = |i: usize| self.sums[i] <= u;
        let b = (u * self.scale) as usize;
        if b + 1 < self.guide.len() {
            let (lo, hi) = (self.guide[b] as usize, self.guide[b + 1] as usize);
            // The bucket's edges are rounded: accept its range only where it provably holds the answer.
            let lo_ok = lo == 0 || below(lo - 1);
            let hi_ok = hi == self.sums.len() || !below(hi);
            if lo_ok && hi_ok {
                return lo + self.sums[lo..hi].partition_point(|&c| c <= u);
            }
        }
        self.sums.partition_point(|&c| c <= u)
    }
}

/// The schedule: the paper's 0.01 at the start, cosine-decayed to 1 % of it at the last iteration. A constant
/// rate leaves the final weights wherever the last noisy Adam step put them (measured: the validation loss of the
/// smooth-function test jumps by ×4 between neighbouring checkpoints at a constant 0.01).
pub fn learning_rate_at(config: &TrainConfig, iteration: usize) -> f64 {
    let progress = iteration as f64 / config.iterations.max(1) as f64;
    config.learning_rate * (0.01 + 0.99 * 0.5 * (1.0 + (std::f64::consts::PI * progress).cos()))
}

/// Relative L2 error in the linear domain, weighted by cell measure: √(Σ m (J_N − J)²) / √(Σ m J²).
pub fn linear_rel_l2(net: &ChannelNet, data: &ChannelData, cells: &[usize]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    let mut y = Vec::new();
    for chunk in cells.chunks(4096) {
        let x: [Vec<f32>; INPUTS] =
            std::array::from_fn(|i| chunk.iter().map(|&k| data.x[k][i] as f32).collect());
        y.resize(chunk.len(), 0.0);
        net.forward_normalized_batch(x.each_ref().map(|c| c.as_slice()), &mut y);
        for (&k, &y) in chunk.iter().zip(&y) {
            let j_net =
                (data.norm.output_shift as f64 + data.norm.output_scale as f64 * y as f64).exp();
            num += data.measure[k] * (j_net - data.value[k]).powi(2);
            den += data.measure[k] * data.value[k].powi(2);
        }
    }
    if den > 0.0 { (num / den).sqrt() } else { 0.0 }
}

/// Train all three channels (in parallel; each channel's result depends only on the seed). The table is checked
/// first ([`check_table`], and at least [`MIN_CELLS`] usable cells per channel); a model that comes out
/// invalid (parameters that diverged, a normalisation out of range) is an error, not a panic.
pub fn train(table: &Table, config: &TrainConfig) -> Result<Trained, TrainError> {
    train_with_progress(table, config, &|_| {})
}

/// [`train`], calling `progress(done)` with the iterations finished so far, all channels together (3 ×
/// `config.iterations` at the end).
pub fn train_with_progress(
    table: &Table,
    config: &TrainConfig,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Trained, TrainError> {
    check_table(table, config.warp)?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let report = |n: usize| progress(done.fetch_add(n, std::sync::atomic::Ordering::Relaxed) + n);
    let data: Vec<ChannelData> = (0..3)
        .into_par_iter()
        .map(|c| channel_data(table, c, config.seed.wrapping_add(c as u64), config.warp))
        .collect();
    for (c, d) in data.iter().enumerate() {
        if d.train.len() + d.validation.len() < MIN_CELLS || d.train.is_empty() {
            return Err(TrainError::TooFewCells {
                channel: CHANNEL_NAMES[c],
                cells: d.y.len(),
            });
        }
    }
    let results: Vec<(ChannelNet, ChannelLog)> = data
        .par_iter()
        .enumerate()
        .map(|(c, d)| train_channel_with_progress(d, config, c, &report))
        .collect();
    let (nets, logs): (Vec<_>, Vec<_>) = results.into_iter().unzip();
    let [r, g, b]: [ChannelNet; 3] = match nets.try_into() {
        Ok(three) => three,
        Err(_) => unreachable!("three channels were trained"),
    };
    let model = CompactModel::new([r, g, b]).map_err(TrainError::Model)?;
    Ok(Trained { model, logs })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The guide table finds the binary search's index for every draw, including the bucket edges, zero
    /// weights (runs of equal sums) and weights spanning 30 orders of magnitude.
    #[test]
    fn cumulative_find_is_the_binary_search() {
        let mut rng = Pcg64Mcg::seed_from_u64(11);
        for n in [1, 2, 7, 1000, 50_000] {
            let weights: Vec<f64> = (0..n)
                .map(|i| match i % 5 {
                    0 => 0.0,
                    1 => 10f64.powf(rng.random_range(-30.0..0.0)),
                    _ => rng.random::<f64>(),
                })
                .collect();
            let c = Cumulative::new(weights.iter().copied());
            let total = c.total();
            let mut draws: Vec<f64> = (0..20_000).map(|_| rng.random::<f64>() * total).collect();
            draws.extend((0..=n).map(|b| b as f64 * (total / n as f64)));
            draws.extend(c.sums.iter().copied());
            draws.extend([0.0, total, f64::MIN_POSITIVE, total * (1.0 - f64::EPSILON)]);
            for u in draws {
                assert_eq!(
                    c.find(u),
                    c.sums.partition_point(|&s| s <= u),
                    "n {n}, u {u:e}"
                );
            }
        }
        assert_eq!(Cumulative::new(std::iter::empty()).find(0.0), 0);
        assert_eq!(Cumulative::new([0.0, 0.0].into_iter()).find(0.0), 2);
    }
}
