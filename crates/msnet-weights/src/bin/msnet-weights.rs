//! `msnet-weights`: inspect, evaluate and decode compact weight files (DESIGN.md §5, §10).

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Parser, Subcommand};
use msnet_artifacts::sidecar::{FORMAT_VERSION, TableFigures, TableMeta, read_weights_meta};
use msnet_artifacts::{code_version, file_hash, report};
use msnet_table::table::{check_grid_against_data, grids_from_meta, read_table_meta};
use msnet_weights::{CompactModel, decode_to_table};

/// Inspect, evaluate or decode an msnet weight file (weights.msnn).
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print the architecture, the parameter count and the training figures (from weights.json beside the file).
    Inspect {
        /// The weight file (weights.msnn).
        file: PathBuf,
    },
    /// Evaluate J of all three channels at one point (rho, z in mfp; theta, phi in radians).
    Eval {
        /// The weight file (weights.msnn).
        file: PathBuf,
        /// Distance from the beam axis, mfp (>= 0).
        rho: f32,
        /// Depth along the beam, mfp.
        z: f32,
        /// Polar angle of the direction, radians in [0, pi].
        theta: f32,
        /// Azimuth of the direction, radians in [0, pi].
        phi: f32,
    },
    /// Rebuild a table on the grid of TABLE.json and write it (same formats as msnet-precompute) into --out.
    Decode {
        /// The weight file (weights.msnn).
        file: PathBuf,
        /// A table folder or its table.json: the grid to decode onto.
        #[arg(long)]
        like: PathBuf,
        /// Output folder (must not be the folder of --like or of the weight file's table).
        #[arg(long)]
        out: PathBuf,
    },
}

fn main() {
    if let Err(e) = run(Args::parse()) {
        eprintln!("msnet-weights: error: {}", report(e.as_ref()));
        std::process::exit(1);
    }
}

/// Refuse an --out folder whose table files would replace an input: `decode --like T --out T` replaced the
/// Monte Carlo table with the decoded one.
fn refuse_overwriting_inputs(out: &std::path::Path, inputs: &[&std::path::Path]) -> Result<()> {
    let same = |a: &std::path::Path, b: &std::path::Path| {
        a == b || matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
    };
    use msnet_table::table::{META_FILE, STDERR_FILE, TABLE_FILE};
    for name in [TABLE_FILE, STDERR_FILE, META_FILE] {
        let output = out.join(name);
        for input in inputs {
            // The input itself, or a table file beside it (the set --like belongs to).
            let beside = input.parent().map(|p| p.join(name));
            if same(&output, input) || beside.is_some_and(|b| b.exists() && same(&output, &b)) {
                bail!(
                    "--out {}: it would overwrite {} (an input of this command, or part of its table); choose another folder",
                    out.display(),
                    output.display()
                );
            }
        }
    }
    Ok(())
}

fn run(args: Args) -> Result<()> {
    match args.command {
        Command::Inspect { file } => {
            let model = CompactModel::read(&file)?;
            let arch = model.architecture();
            let bytes = std::fs::metadata(&file)?.len();
            println!(
                "{}: format version {FORMAT_VERSION}, 3 channels x (4 -> {} -> {} -> 1), tanh",
                file.display(),
                arch.hidden1,
                arch.hidden2
            );
            println!(
                "parameters: {} ({} per channel), {bytes} bytes",
                model.parameter_count(),
                arch.parameter_count()
            );
            for (c, net) in model.channels.iter().enumerate() {
                let n = &net.norm;
                println!(
                    "  {}: inputs [{:?} .. {:?}], ln J = {} + {} y",
                    ["R", "G", "B"][c],
                    n.input_min,
                    n.input_max,
                    n.output_shift,
                    n.output_scale
                );
            }
            let sidecar = file.with_file_name("weights.json");
            if sidecar.exists() {
                let meta = read_weights_meta(&sidecar)?;
                println!(
                    "trained: {} iterations of {} cells, seed {}, {:.1} s",
                    meta.iterations, meta.batch, meta.seed, meta.wall_time_s
                );
                for f in &meta.channels {
                    println!(
                        "  {}: validation MSE(ln J) {:.3e}, validation rel. L2 {:.2} %, decoded table rel. L2 {:.2} %{}",
                        f.channel,
                        f.validation_loss_log,
                        100.0 * f.validation_rel_l2_linear,
                        100.0 * f.table_rel_l2_linear,
                        f.table_energy_rel_l1
                            .map(|e| format!(", energy rel. L1 {:.2} %", 100.0 * e))
                            .unwrap_or_default()
                    );
                }
            }
        }
        Command::Eval {
            file,
            rho,
            z,
            theta,
            phi,
        } => {
            for (name, v) in [("rho", rho), ("z", z), ("theta", theta), ("phi", phi)] {
                if !v.is_finite() {
                    bail!("{name} = {v}: the coordinates must be finite numbers");
                }
            }
            if rho < 0.0 {
                bail!("rho = {rho}: a distance from the axis is not negative");
            }
            let model = CompactModel::read(&file)?;
            let j = model.eval([rho, z, theta, phi]);
            println!(
                "J(rho={rho}, z={z}, theta={theta}, phi={phi}) = R {:e}  G {:e}  B {:e}",
                j[0], j[1], j[2]
            );
        }
        Command::Decode { file, like, out } => {
            let like_json = if like.is_dir() {
                like.join(msnet_table::table::META_FILE)
            } else {
                like
            };
            refuse_overwriting_inputs(&out, &[&like_json, &file])?;
            let model = CompactModel::read(&file)?;
            let template = read_table_meta(&like_json)?;
            let grids = grids_from_meta(&template, &like_json)?;
            check_grid_against_data(&like_json, &grids)?;
            let start = std::time::Instant::now();
            let table = decode_to_table(&model, &grids);
            let wall = start.elapsed().as_secs_f64();
            let mut meta: TableMeta = template.clone();
            meta.inputs.clear();
            meta.inputs.insert(
                "weights".into(),
                msnet_artifacts::sidecar::InputRef {
                    path: file.display().to_string(),
                    hash: file_hash(&file)?,
                },
            );
            meta.inputs.insert(
                "like".into(),
                msnet_artifacts::sidecar::InputRef {
                    path: like_json.display().to_string(),
                    hash: file_hash(&like_json)?,
                },
            );
            meta.wall_time_s = wall;
            meta.code_version = code_version().into();
            meta.extent_rule = format!(
                "decoded from {} on the grid of {}",
                file.display(),
                like_json.display()
            );
            meta.figures = TableFigures {
                energy: std::array::from_fn(|c| table.energy(c)),
                ..Default::default()
            };
            table.write(&out, &meta)?;
            println!(
                "msnet-weights: decoded {} cells in {wall:.2} s into {}",
                table.values().len(),
                out.display()
            );
        }
    }
    Ok(())
}
