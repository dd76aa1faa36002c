//! `msnet-train`: the three networks from a table (DESIGN.md §4, §10).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use msnet_artifacts::sidecar::WEIGHTS_SET;
use msnet_artifacts::sidecar::{
    ChannelFigures, FORMAT_VERSION, InputRef, PairLossRecord, TableMeta, WeightsMeta,
};
use msnet_artifacts::{code_version, content_hash, file_hash, json_bytes, report};
use msnet_table::Table;
use msnet_table::table::{META_FILE, table_dir};
use msnet_train::pairs::PairConfig;
use msnet_train::{TrainConfig, train_with_progress};
use msnet_weights::decode_to_table;
use msnet_weights::network::InputWarp;

/// Train one 4-20-20-1 tanh network per colour channel on ln J of a table (Adam, L2, 70/30 split) and write
/// weights.msnn (1623 floats, 6636 bytes), weights.json and train_log.json into --out.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// Folder holding table.npy, table_stderr.npy and table.json (or the table.json itself).
    #[arg(long)]
    table: PathBuf,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Adam steps per channel. Default: 40 000 (msnet_train::Regime). On far tables (msnet_train::far_regime:
    /// grids reaching beyond 200 mfp, or whose J² weight lies in under 2 % of the cells; lowfatmilk's default
    /// table, R / G / B decoded-table L2 11.9 / 9.7 / 9.5 % at 10 000, 7.3 / 7.5 / 6.8 % at 20 000,
    /// 4.4 / 5.1 / 5.5 % at 40 000, seed 1, about 2 minutes on 2 cores) of 1024 cells;
    /// on the others of 256 (the paper's 10 000 x 1024 cells in four times the steps: whole milk's order-3+ render
    /// against a converged table 0.031-0.049 over five seeds against 0.040-0.062, in 14-16 s).
    #[arg(long)]
    iterations: Option<usize>,
    /// Cells per Adam step. Default: 1024 on far tables (msnet_train::FAR_BATCH: 2048 was no
    /// gain beyond the seeds' spread), 256 on the others.
    #[arg(long)]
    batch: Option<usize>,
    /// Seed of the initial weights, the 70/30 split and the batches.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Fraction of each batch drawn with probability ∝ cell measure × J² (the bright cells near the source,
    /// which dominate the linear-domain error) instead of uniformly; 0 gives uniform batches.
    #[arg(long, default_value_t = msnet_train::DEFAULT_EMPHASIS)]
    emphasis: f64,
    /// Every this many iterations, re-weight the emphasised draws ∝ cell measure × max(J, J_N)² with the
    /// network's current J_N, so that cells where it is far too bright (next to a forward lobe's peak) get drawn;
    /// 0 never. Default: 1000 for far tables (lowfatmilk's default table, 10 000 iterations,
    /// seeds 1 / 2, R / G / B decoded-table L2 36.1 / 20.5 / 17.2 and 69.6 / 29.4 / 21.7 % -> 11.9 / 9.7 / 9.5 and
    /// 17.2 / 10.8 / 10.4 %),
    /// 0 otherwise (whole milk's 60-mfp table: no gain beyond the seeds' spread).
    #[arg(long)]
    emphasis_refresh: Option<usize>,
    /// Fraction of each batch drawn with probability ∝ cell measure × J (where the field's energy is: the far,
    /// diffuse part that a render integrates) instead, taken out of --emphasis's fraction. Default: 0.5 for far
    /// tables (with the polar inputs the lowfat scene table's order-3+ render against the full
    /// table's 0.087-0.108 over three seeds, against 0.110-0.132 at 0.3), 0 otherwise. On the thick sphere's 210-mfp lowfat table (seed 1, 20 000
    /// iterations) 0 / 0.3 / 0.6 give decoded-table L2 R 7.7 / 16.1 / 17.7 % and energy L1 R 54 / 11.5 / 10.3 %,
    /// the order-3+ render against the full table's (64², 512 frames) 0.54 / 0.25 / 0.29; on lowfatmilk's default
    /// table (1030 mfp) 0.3 keeps L2 at 5.6-9.6 % (seeds 1-3). On whole milk's 60-mfp table 0.3 improves both
    /// table figures but not the render (0.094 / 0.102 against 0.059 / 0.074 from a 400 000-photon table's).
    #[arg(long)]
    energy: Option<f64>,
    /// Fraction of the drawn cells trained at a uniform point inside the cell, against the table's multilinear
    /// interpolation there, instead of at the cell's centre. Default: 1 on the tables that are not far
    /// (whole milk's pipeline table, seeds 1 / 2 / 3: the order-3+ render 0.029 / 0.023 / 0.015 from the table's
    /// against 0.045 / 0.025 / 0.039 at 0, no longer 1-2 % dark; the decoded tables move the other way), 0 on the
    /// others (lowfat milk's scene table: render 0.117 against 0.102, decoded-table L2 19.8 % against 6.6 %).
    #[arg(long)]
    jitter: Option<f64>,
    /// Weight of the image-pair loss against the ln-J loss (msnet_train::pairs): the difference J(x) - J(x')
    /// that the renderer's boundary model takes (x' the receiver mirrored about the extrapolated boundary),
    /// trained on a canonical lit half-space with the table's calibrated k; 0 trains on ln J alone (the
    /// paper's loss). Needs the table's boundary calibration. Default: 1 on far tables (lowfat
    /// milk's pipeline table, seeds 1 / 2 / 3, with --average's default: the order-3+ render 0.026 / 0.024 / 0.033
    /// from the table's against 0.083 / 0.090 / 0.086 without), 0 on the others (whole milk's render is within
    /// 3 % of the table's without it, and the pairs would double its training).
    #[arg(long)]
    pair_weight: Option<f64>,
    /// Average the parameters over the last FRACTION of the iterations (stochastic weight averaging) and
    /// write that network instead of the last step's; 0 keeps the last step's (the paper's). Default 0.2: the
    /// order-3+ render against the table's, training seeds 1 / 2 / 3, lowfat milk's pipeline table 0.026 /
    /// 0.024 / 0.033 against 0.035 / 0.039 / 0.044 with the last step's, whole milk's 0.017 / 0.016 / 0.020
    /// against 0.030 / 0.023 / 0.016.
    #[arg(long, value_name = "FRACTION")]
    average: Option<f64>,
    /// Adam's learning rate at the first step, cosine-decayed to 1 % of it at the last
    /// (msnet_train::learning_rate_at). Default: the paper's 0.01.
    #[arg(long, value_name = "RATE", default_value_t = msnet_train::LEARNING_RATE)]
    learning_rate: f64,
    /// Where the ln-J loss turns from squared to linear (the Huber loss), in standard deviations of ln J over
    /// the channel's cells (lowfat milk's pipeline table: 4.5-4.9, so 0.25 is a factor e^1.1-e^1.2 in J): a larger
    /// residual then pulls with a constant force. `inf` keeps the squared error throughout (the paper's loss).
    /// Default: 0.25 on far tables (msnet_train::FAR_HUBER: there a handful of empty or
    /// one-photon cells held a step's gradient), inf on the others.
    #[arg(long, value_name = "SD")]
    huber: Option<f64>,
    /// Warp of the spatial inputs (ρ, z) before their map to [-1, 1]. polar (what auto picks) gives the networks
    /// the distance from the source, as (r / extent)^(1/4), and the half-angle sine of the position's angle to the
    /// beam: on whole milk's 60-mfp table (seeds 1-5) the order-3+ render against a converged table 0.040-0.062
    /// against 0.052-0.083 with signed-sqrt, decoded-table L2 1.7-3.2 % against 3.0-4.5 %; on lowfat milk's
    /// 210-mfp scene table (seed 1) L2 5.3 / 5.2 / 5.9 % against 9.2 / 6.3 / 6.8 % with signed-fourth-root. The
    /// signed roots warp ρ and z each on its own (the fourth root puts more of the range on the first mean free
    /// paths, for grids reaching hundreds of mfp).
    #[arg(long, value_enum, default_value_t = WarpArg::Auto)]
    warp: WarpArg,
}

/// [`InputWarp`] as a command-line value (msnet-weights does not depend on clap); the names are
/// [`InputWarp::name`]'s.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum WarpArg {
    /// The regime's warp (msnet_train::Regime): polar on every grid.
    Auto,
    /// ρ and z as they are (DESIGN.md §4's linear map).
    Linear,
    /// sign(x) √(|x| / extent).
    SignedSqrt,
    /// sign(x) (|x| / extent)^(1/4).
    SignedFourthRoot,
    /// Polar about the source: (r / extent)^(1/4) of the distance r = √(ρ² + z²), and 2 sin(α/2) − 1 of the
    /// position's angle α to the beam.
    Polar,
}

impl WarpArg {
    /// The warp a value names (`None` for auto).
    fn fixed(self) -> Option<InputWarp> {
        match self {
            WarpArg::Auto => None,
            WarpArg::Linear => Some(InputWarp::Linear),
            WarpArg::SignedSqrt => Some(InputWarp::SignedSqrt),
            WarpArg::SignedFourthRoot => Some(InputWarp::SignedFourthRoot),
            WarpArg::Polar => Some(InputWarp::Polar),
        }
    }

    /// The named warp, or the regime's.
    fn resolve(self, regime: &msnet_train::Regime) -> InputWarp {
        self.fixed().unwrap_or(regime.warp)
    }
}

/// Forward and backward passes over this many cells per Adam step (iterations x batch) are refused beyond it.
const MAX_CELL_STEPS: f64 = 1e10;
/// Memory of one batch cell in one channel's training (inputs, targets, activations and their gradients, f64).
const BYTES_PER_BATCH_CELL: f64 = 1024.0;

fn main() {
    if let Err(e) = run(Args::parse()) {
        eprintln!("msnet-train: error: {}", report(e.as_ref()));
        std::process::exit(1);
    }
}

fn run(args: Args) -> Result<()> {
    anyhow::ensure!(
        args.iterations != Some(0) && args.batch != Some(0),
        "--iterations and --batch must be positive"
    );
    // Each flag is in range; their product may still be absurd (without a flag: the most a table can ask).
    let most_iterations = args.iterations.unwrap_or(msnet_train::FAR_ITERATIONS);
    let most_batch = args.batch.unwrap_or(msnet_train::FAR_BATCH);
    let steps = most_iterations as f64 * most_batch as f64;
    anyhow::ensure!(
        steps <= MAX_CELL_STEPS,
        "--iterations {most_iterations} x --batch {most_batch} = {steps:.2e} cell evaluations per channel, more than the limit {MAX_CELL_STEPS:.0e} (1000 x the default, hours of training)"
    );
    if let Some(energy) = args.energy {
        anyhow::ensure!(
            (0.0..=1.0).contains(&energy),
            "--energy {energy} must lie in [0, 1]"
        );
    }
    msnet_artifacts::limits::check_memory(
        &format!("--batch {most_batch}"),
        most_batch as f64 * BYTES_PER_BATCH_CELL * 3.0,
    )
    .map_err(anyhow::Error::msg)?;
    if let Some(weight) = args.pair_weight {
        anyhow::ensure!(
            weight.is_finite() && weight >= 0.0,
            "--pair-weight {weight} must be a finite number >= 0"
        );
    }
    if let Some(average) = args.average {
        anyhow::ensure!(
            (0.0..=1.0).contains(&average),
            "--average {average} must lie in [0, 1]"
        );
    }
    anyhow::ensure!(
        args.learning_rate.is_finite() && args.learning_rate > 0.0,
        "--learning-rate {} must be a finite number > 0",
        args.learning_rate
    );
    if let Some(huber) = args.huber {
        anyhow::ensure!(
            huber > 0.0,
            "--huber {huber} must be a number > 0 (inf for the squared error throughout)"
        );
    }
    if let Some(jitter) = args.jitter {
        anyhow::ensure!(
            (0.0..=1.0).contains(&jitter),
            "--jitter {jitter} must lie in [0, 1]"
        );
    }
    anyhow::ensure!(
        (0.0..=1.0).contains(&args.emphasis),
        "--emphasis {} must lie in [0, 1]",
        args.emphasis
    );
    let dir = table_dir(&args.table);
    let (table, table_meta) = Table::read(&dir)?;
    let regime = msnet_train::Regime::for_table(&table);
    let warp = args.warp.resolve(&regime);
    let config = TrainConfig {
        iterations: args.iterations.unwrap_or(regime.iterations),
        batch: args.batch.unwrap_or(regime.batch),
        seed: args.seed,
        emphasis: args.emphasis,
        emphasis_refresh: args.emphasis_refresh.unwrap_or(regime.emphasis_refresh),
        energy: args.energy.unwrap_or(regime.energy),
        jitter: args.jitter.unwrap_or(regime.jitter),
        warp,
        pairs: pair_loss(&args, &regime, &table_meta)?,
        average: args.average.unwrap_or(regime.average),
        learning_rate: args.learning_rate,
        huber: args.huber.unwrap_or(regime.huber),
        ..TrainConfig::default()
    };
    eprintln!(
        "msnet-train: training 3 networks, {} iterations of {} cells, inputs warped by {warp:?}, energy draws {}, jittered draws {}, image-pair loss {}, parameters averaged over the last {:.0} %, ln-J loss {} ...",
        config.iterations,
        config.batch,
        config.energy,
        config.jitter,
        config.pairs.map_or("none".to_string(), |p| format!(
            "weight {} ({} pairs per step after {:.0} % of the steps)",
            p.weight,
            p.count,
            100.0 * p.start
        )),
        100.0 * config.average,
        if config.huber.is_finite() {
            format!("linear beyond {} standard deviations of ln J", config.huber)
        } else {
            "squared".to_string()
        }
    );
    let start = Instant::now();
    let bar = ProgressBar::new(3 * config.iterations as u64).with_style(
        ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} iterations (3 channels), eta {eta}",
        )
        .expect("valid template"),
    );
    bar.set_prefix("train");
    let trained = train_with_progress(&table, &config, &|done| bar.set_position(done as u64))
        .map_err(|e| anyhow::anyhow!("{}: {e}", dir.join(META_FILE).display()));
    bar.finish_and_clear();
    let trained = trained?;
    let wall = start.elapsed().as_secs_f64();

    // Compression quality of the table the networks decode to, against the full table.
    let decoded = decode_to_table(&trained.model, &table.grids);
    let channels: Vec<ChannelFigures> = trained
        .logs
        .iter()
        .enumerate()
        .map(|(c, log)| ChannelFigures {
            channel: log.channel.clone(),
            validation_loss_log: log.final_validation_loss,
            validation_rel_l2_linear: log.validation_linear_rel_l2,
            table_rel_l2_linear: decoded.relative_l2_error(&table, c),
            table_energy_rel_l1: Some(decoded.relative_energy_error(&table, c)),
        })
        .collect();
    let pair_record = config.pairs.map(|p| PairLossRecord {
        weight: p.weight,
        count: p.count,
        start: p.start,
        z_b: p.z_b,
        lateral_scale: p.lateral_scale,
    });
    let bytes = trained.model.encode();
    let mut inputs = BTreeMap::new();
    inputs.insert(
        "table.json".into(),
        InputRef {
            path: dir.join(META_FILE).display().to_string(),
            hash: file_hash(&dir.join(META_FILE))?,
        },
    );
    let huber_record = config.huber.is_finite().then_some(config.huber);
    let meta = WeightsMeta {
        format_version: FORMAT_VERSION,
        architecture: "3 x (4 -> 20 -> 20 -> 1), tanh hidden, linear output, ln J standardised"
            .into(),
        parameters: trained.model.parameter_count(),
        bytes: bytes.len(),
        iterations: config.iterations,
        batch: config.batch,
        learning_rate: config.learning_rate,
        seed: config.seed,
        wall_time_s: wall,
        code_version: code_version().into(),
        // Every option that changes the weights, serialised stably (JSON of named fields, not Debug output).
        inputs_hash: content_hash(
            serde_json::to_string(&serde_json::json!({
                "inputs": inputs,
                "iterations": config.iterations,
                "batch": config.batch,
                "learning-rate": config.learning_rate,
                "seed": config.seed,
                "architecture": [config.arch.hidden1, config.arch.hidden2],
                "warp": config.warp.name(),
                "emphasis": config.emphasis,
                "emphasis-refresh": config.emphasis_refresh,
                "energy": config.energy,
                "jitter": config.jitter,
                "pair-loss": pair_record,
                "average": config.average,
                "huber": huber_record,
                "code-version": code_version(),
            }))?
            .as_bytes(),
        ),
        inputs,
        channels: channels.clone(),
        boundary_calibration: table_meta.boundary_calibration.clone(),
        pair_loss: pair_record,
        average: config.average,
        huber: huber_record,
    };
    // One set: a kill leaves the previous weights or these, never this file with that sidecar.
    let log = json_bytes(&args.out.join("train_log.json"), &trained.logs)?;
    let sidecar = json_bytes(&args.out.join("weights.json"), &meta)?;
    msnet_artifacts::set::write_set(
        &args.out,
        WEIGHTS_SET,
        &[
            ("weights.msnn", &bytes),
            ("train_log.json", &log),
            ("weights.json", &sidecar),
        ],
    )?;
    println!(
        "msnet-train: {} parameters, {} bytes, trained in {wall:.1} s",
        meta.parameters, meta.bytes
    );
    for f in &channels {
        println!(
            "  {}: validation MSE(ln J) {:.3e}, validation rel. L2 {:.2} %, decoded table rel. L2 {:.2} %, energy rel. L1 {:.2} %",
            f.channel,
            f.validation_loss_log,
            100.0 * f.validation_rel_l2_linear,
            100.0 * f.table_rel_l2_linear,
            100.0 * f.table_energy_rel_l1.unwrap_or(f64::NAN)
        );
    }
    Ok(())
}

/// The image-pair loss from --pair-weight (or the regime's) and the table's boundary calibration. Without a
/// calibration there is no z_b: an error where --pair-weight asked for the loss, a note where the regime did.
fn pair_loss(
    args: &Args,
    regime: &msnet_train::Regime,
    meta: &TableMeta,
) -> Result<Option<PairConfig>> {
    let weight = args.pair_weight.unwrap_or(regime.pair_weight);
    if weight == 0.0 {
        return Ok(None);
    }
    let Some(calibration) = &meta.boundary_calibration else {
        anyhow::ensure!(
            args.pair_weight.is_none(),
            "--pair-weight {weight}: the table has no boundary calibration (table.json field boundary-calibration), so no extrapolation distance for the pairs; rerun msnet-precompute with its calibration or pass --pair-weight 0"
        );
        eprintln!(
            "msnet-train: note: the table has no boundary calibration (table.json field boundary-calibration): training without the image-pair loss"
        );
        return Ok(None);
    };
    let m = &meta.material;
    Ok(Some(PairConfig::for_material(
        weight,
        calibration.k,
        m.albedo,
        m.g,
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;

    /// `--warp`'s values other than auto are the names the inputs hash records (auto records what it chose).
    #[test]
    fn warp_values_are_the_warps_names() {
        for v in WarpArg::value_variants() {
            let value = v.to_possible_value().unwrap();
            match v.fixed() {
                Some(w) => assert_eq!(value.get_name(), w.name()),
                None => assert_eq!(value.get_name(), "auto"),
            }
        }
    }
}
