//! `msnet-train` fits the paper's networks to a table: one `4 → 20 → 20 → 1` tanh network per colour channel,
//! trained on ln J with an L2 loss (or the Huber loss: [`TrainConfig::huber`]) and Adam (learning rate 0.01,
//! cosine-decayed: see [`learning_rate_at`]), 70 % of the cells for training and 30 % held out,
//! mini-batches of cells drawn at random (with replacement) from the training cells: [`TrainConfig`]'s default is
//! the paper's 10 000 steps of [`DEFAULT_BATCH`], the `msnet-train` binary takes [`Regime`]'s (40 000 steps of
//! [`NEAR_BATCH`] cells, or of [`DEFAULT_BATCH`] on far tables, [`far_regime`]) and its polar input map. All
//! arithmetic is f64; the result is stored as f32 by `msnet-weights`.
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
//! **Jittered draws.** With [`TrainConfig::jitter`] a drawn cell is trained at a uniform point inside it against
//! the table's multilinear interpolation there ([`jittered_sample`]) instead of at its centre: trained at the
//! centres only, the networks were right there and dark between them ([`NEAR_JITTER`]).
//!
//! **Outliers.** With [`TrainConfig::huber`] finite the ln-J loss is the Huber loss: squared up to a residual of
//! `huber` standard deviations of the targets, linear beyond, so that a cell the table left empty or saw one photon
//! in, where the network's smooth field and the floored target are orders of magnitude apart, pulls no harder than
//! a cell at the threshold ([`FAR_HUBER`] has the measurements).
//!
//! **Image pairs.** With [`TrainConfig::pairs`] each step also trains the difference J(x) − J(x′) of a receiver and
//! its mirror image about the extrapolated boundary, which the renderer's image model takes ([`pairs`]): on
//! far-reaching grids, where the networks' render was 0.06–0.13 from the table's with the ln-J loss alone.
//!
//! It knows nothing of the renderer (the pairs' mirror is `msnet_table::boundary`'s image model, which the renderer
//! shares); it reads tables through `msnet-table` and writes through `msnet-weights`.

pub mod batch;
pub mod draws;
pub mod mlp;
pub mod pairs;
pub mod regime;

use msnet_table::Table;
use msnet_weights::network::{
    Architecture, ChannelNet, INPUTS, InputWarp, Normalization, PAPER_ARCHITECTURE,
};
use msnet_weights::{CompactModel, WeightsError};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use batch::{Batch, Sampler, jittered_sample};
pub use draws::{Cumulative, DEFAULT_EMPHASIS, DEFAULT_ENERGY, EMPHASIS_REFRESH, emphasis_weights};
pub use mlp::{Adam, Mlp};
pub use regime::{
    AVERAGE, FAR_BATCH, FAR_ENERGY, FAR_EXTENT, FAR_HUBER, FAR_ITERATIONS, FAR_PAIR_WEIGHT,
    NEAR_BATCH, NEAR_ITERATIONS, NEAR_JITTER, PEAKED_CELLS, PEAKED_WEIGHT, Regime, far_reaching,
    far_regime, peaked,
};

/// Cells per Adam step.
pub const DEFAULT_BATCH: usize = 1024;
/// The paper's iteration count.
pub const DEFAULT_ITERATIONS: usize = 10_000;
/// The paper's learning rate (msnet-train's `--learning-rate` default). Lowfat milk's order-3+ render with the
/// networks against the pipeline table's (64², 512 frames, training seeds 1 / 2): 0.003 gives
/// 0.0363 / 0.0406 and 0.02 0.0302 / 0.0326, against 0.0264 / 0.0243 at 0.01.
pub const LEARNING_RATE: f64 = 0.01;
/// Fraction of cells held out for validation.
pub const VALIDATION_FRACTION: f64 = 0.3;
/// Cells above the floor with stderr/value above this are excluded.
pub const MAX_RELATIVE_STDERR: f64 = 1.0;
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
    /// [`Regime::emphasis_refresh`]) keeps measure × J² throughout.
    pub emphasis_refresh: usize,
    /// Fraction of each batch drawn ∝ measure × J (the field's energy, where a render's light is) instead; taken
    /// out of the emphasised fraction.
    pub energy: f64,
    /// Fraction of the drawn cells trained at a uniform point of the cell instead of its centre, against the
    /// table's multilinear interpolation there ([`jittered_sample`]): the networks then learn the field the table
    /// renders between its centres, not only at them ([`crate::NEAR_JITTER`] has the measurements).
    pub jitter: f64,
    /// The image-pair loss added to the ln-J loss ([`pairs`]); `None`: the ln-J loss alone.
    pub pairs: Option<pairs::PairConfig>,
    /// The fraction of the last iterations whose parameters are averaged (uniformly, after each step) into the
    /// trained network, stochastic weight averaging; 0 (the paper's, and the default here; msnet-train takes
    /// [`Regime::average`]) keeps the last step's. The loss curve follows the running parameters; the final
    /// figures are the averaged network's.
    pub average: f64,
    /// Where the ln-J loss turns from squared to linear ([`Mlp::loss_and_gradient`]), in the targets' standardised
    /// units: standard deviations of ln J over the channel's usable cells ([`ChannelData::ln_std`]).
    /// `f64::INFINITY` (the paper's L2, and the default here; msnet-train takes [`Regime::huber`]) keeps the squared
    /// error everywhere. Must be > 0.
    pub huber: f64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            iterations: DEFAULT_ITERATIONS,
            batch: DEFAULT_BATCH,
            learning_rate: LEARNING_RATE,
            seed: 1,
            arch: PAPER_ARCHITECTURE,
            warp: InputWarp::Polar,
            log_every: 100,
            emphasis: DEFAULT_EMPHASIS,
            emphasis_refresh: 0,
            energy: DEFAULT_ENERGY,
            jitter: 0.0,
            pairs: None,
            average: 0.0,
            huber: f64::INFINITY,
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
    #[error(
        "the Huber threshold {0} is not a positive number (f64::INFINITY for the squared error)"
    )]
    Huber(f64),
}

/// The fewest usable cells a channel can be trained on.
pub const MIN_CELLS: usize = 4;

const CHANNEL_NAMES: [&str; 3] = ["R", "G", "B"];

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

/// Training data of one channel: normalised inputs, standardised targets and cell weights, and the table they
/// come from (for the jittered draws).
#[derive(Debug, Clone)]
pub struct ChannelData<'t> {
    pub table: &'t Table,
    pub channel: usize,
    /// (iρ, iz, iθ, iφ) of each usable cell.
    pub cells: Vec<[usize; INPUTS]>,
    /// Mean and standard deviation of ln J over the usable cells (the targets' standardisation).
    pub ln_mean: f64,
    pub ln_std: f64,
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
pub fn channel_data(table: &Table, c: usize, seed: u64, warp: InputWarp) -> ChannelData<'_> {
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
    let mut cells = Vec::new();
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
        x.push(norm.inputs_f64(raw));
        cells.push([ir, iz, it, ip]);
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
        table,
        channel: c,
        cells,
        ln_mean: mean,
        ln_std: std,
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
    let mut sampler = Sampler::new(data, config);
    let refresh_at = |it: usize| {
        config.emphasis_refresh > 0 && it > 1 && (it - 1).is_multiple_of(config.emphasis_refresh)
    };
    // `current` holds batch `it` when `ready`: each batch after the first is drawn while the previous one's
    // gradient is computed, except the batch after a re-weighting, which needs the network of the step before.
    let (mut current, mut next) = (Batch::new(config.batch), Batch::new(config.batch));
    let mut ready = false;
    let mut pair_rng = Pcg64Mcg::seed_from_u64(
        config.seed.wrapping_mul(0xD1B5_4A32_D192_ED03) ^ (channel as u64 + 0x9A1C),
    );
    let (mut pair_batch, mut pair_scales, mut pair_grad) = (
        pairs::PairBatch::default(),
        Vec::new(),
        vec![0.0; mlp.params.len()],
    );
    let mut running = 0.0;
    let mut running_n = 0;
    let average_after = (1.0 - config.average.clamp(0.0, 1.0)) * config.iterations as f64;
    let (mut average, mut averaged) = (vec![0.0; mlp.params.len()], 0.0);
    for it in 1..=config.iterations {
        if refresh_at(it) {
            sampler.refresh(&ChannelNet {
                arch: config.arch,
                norm: data.norm,
                params: mlp.params.iter().map(|&p| p as f32).collect(),
            });
        }
        if !ready {
            sampler.fill(&mut rng, &mut current);
        }
        let draw_next = it < config.iterations && !refresh_at(it + 1);
        let pairs_now = config
            .pairs
            .filter(|pc| it as f64 > pc.start * config.iterations as f64);
        let (loss, ((), ())) = rayon::join(
            || mlp.loss_and_gradient_chunked(&current.x, &current.y, config.huber, &mut grad),
            || {
                rayon::join(
                    || {
                        if draw_next {
                            sampler.fill(&mut rng, &mut next);
                        }
                    },
                    || {
                        if let Some(pc) = pairs_now {
                            pairs::fill_half_space_pairs(
                                data,
                                pc.z_b[channel],
                                pc.lateral_scale[channel],
                                pc.count,
                                &mut pair_rng,
                                &mut pair_batch,
                            );
                            mlp.pair_loss_and_gradient(
                                &pair_batch,
                                (data.ln_mean, data.ln_std),
                                None,
                                &mut pair_scales,
                                &mut pair_grad,
                            );
                        }
                    },
                )
            },
        );
        if draw_next {
            std::mem::swap(&mut current, &mut next);
        }
        ready = draw_next;
        if let Some(pc) = pairs_now {
            for (g, p) in grad.iter_mut().zip(&pair_grad) {
                *g += pc.weight * p;
            }
        }
        adam.set_learning_rate(learning_rate_at(config, it));
        adam.step(&mut mlp.params, &grad);
        if config.average > 0.0 && it as f64 > average_after {
            averaged += 1.0;
            for (m, p) in average.iter_mut().zip(&mlp.params) {
                *m += (p - *m) / averaged;
            }
        }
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
    if averaged > 0.0 {
        mlp.params.copy_from_slice(&average);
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
    if !(config.huber > 0.0) {
        return Err(TrainError::Huber(config.huber));
    }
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
