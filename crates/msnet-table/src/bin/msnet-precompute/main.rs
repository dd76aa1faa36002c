//! `msnet-precompute`: the order ≥ 3 infinite-medium table for a material (DESIGN.md §3, §10); `calibration`
//! fits the boundary model's constants on it.

mod calibration;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use msnet_artifacts::scene::{Boundary, load_scene};
use msnet_artifacts::sidecar::{
    FORMAT_VERSION, InputRef, MaterialRecord, TABLE_MIN_ORDER, TABLE_QUANTITY, TABLE_UNITS,
    TableFigures, TableMeta,
};
use msnet_artifacts::{code_version, content_hash, load_material, report};
use msnet_table::boundary::Canonical;
use msnet_table::grid::{DEFAULT_RESOLUTION, EXTENT_DYNAMIC_RANGE, Grid, default_extent};
use msnet_table::precompute::{
    PrecomputeConfig, exact_energy, expected_events, expected_events_per_walk, memory_bytes,
    precompute, progress_total,
};

/// Precompute the order >= 3 in-scattered radiance table J(rho, z, theta, phi) of a material by Monte Carlo in an
/// infinite medium (optical units), and write table.npy, table_stderr.npy and table.json into --out.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// A preset name (wholemilk, marble, lowfatmilk, ...) or a material JSON file.
    #[arg(long, default_value = "wholemilk")]
    material: String,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// A scene: the table then covers only the medium's size in mfp, and walks end when they leave it.
    /// The scene's medium replaces --material.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Grid resolution RHOxZxTHETAxPHI (default: the paper's size, ~40 MB for three channels).
    #[arg(long, default_value = "64x100x32x16")]
    grid: String,
    /// Photons per channel group (rounded up to a multiple of 16).
    #[arg(long, default_value_t = 50_000)]
    photons: u64,
    /// Instead of --photons: as many photons as fit in this many seconds (measured by a short pilot run).
    /// The count used is recorded in table.json; pass it as --photons to reproduce the files exactly.
    #[arg(long, conflicts_with = "events")]
    time_budget: Option<f64>,
    /// Instead of --photons: as many photons as this many scattering events take in all, by the work estimate
    /// (photons x expected events per walk, from the albedo, g and the kill radius), at least 1024. One work
    /// budget then suits media whose walks differ in length: the pipeline's default 5e8 gives the thick sphere
    /// in whole milk 364 352 photons and in lowfat milk 57 632 (50 s each on 2 cores). Deterministic, unlike
    /// --time-budget; the count used is recorded in table.json.
    #[arg(long, conflicts_with = "photons")]
    events: Option<f64>,
    /// Seed of every random stream; the files depend only on it and the other flags, not on --threads.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Photons of the exact simulation (half-space or sphere) that calibrates the boundary model's extrapolation distance
    /// (0: no calibration; renders with an image boundary model then need --boundary-k).
    #[arg(long, default_value_t = 50_000)]
    calibration_photons: u64,
    /// The calibration's canonical problem: `auto` takes a sphere of the scene's radius when --scene's medium is
    /// a sphere (the renderer's tilted-plane image on that sphere is what is matched), a sphere of the same mean
    /// chord 4V/S when it is a mesh, and the half-space for a box; `half-space` always takes the half-space (the calibration before spheres had their own)
    #[arg(long, value_enum, default_value = "auto")]
    calibration_case: CalibrationCase,
    /// How the image's extrapolation distance depends on the receiver's depth in the model the calibration fits:
    /// `milne` follows the exact Milne solution (z_b q(tau')/q(inf), q the Hopf function of the reduced depth:
    /// shorter within about a mean free path of the surface, which takes the excess off grazing exits), `constant`
    /// is the same z_b at every depth (the model before). Recorded in table.json; the renderer follows it.
    #[arg(long, value_enum, default_value = "milne")]
    extrapolation_profile: ProfileArg,
    /// Worker threads (default: all cores). The files do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Refuse to start when the estimated scattering events (photons x expected events per walk, from the
    /// albedo, g and the scene's size in mfp) exceed this: an albedo near 1 in a dense medium makes every walk
    /// millions of events long.
    #[arg(long, default_value_t = DEFAULT_MAX_EVENTS)]
    max_events: f64,
}

/// More worker threads than this is refused (each has its own stack; the files do not depend on the count).
const MAX_THREADS: usize = 1024;
/// About 300 x the events of the default wholemilk table (3e8), an hour or more on a few cores.
const DEFAULT_MAX_EVENTS: f64 = 1e11;
/// Events the --time-budget pilot may simulate (a second or two), whatever the medium.
const PILOT_EVENTS: f64 = 2e7;
/// Scattering events per second that no machine this runs on exceeds (several times a fast multi-core rate): a
/// --time-budget run whose smallest possible table needs more than budget x this is refused up front.
const FASTEST_EVENTS_PER_SECOND: f64 = 2e8;

fn main() {
    if let Err(e) = run(Args::parse()) {
        eprintln!("msnet-precompute: error: {}", report(e.as_ref()));
        std::process::exit(1);
    }
}

fn parse_grid(text: &str) -> Result<[usize; 4]> {
    let parts: Vec<usize> = text
        .split('x')
        .map(|p| p.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .with_context(|| {
            format!(
                "--grid {text}: expected RHOxZxTHETAxPHI, e.g. {}x{}x{}x{}",
                DEFAULT_RESOLUTION[0],
                DEFAULT_RESOLUTION[1],
                DEFAULT_RESOLUTION[2],
                DEFAULT_RESOLUTION[3]
            )
        })?;
    let Ok(res) = <[usize; 4]>::try_from(parts) else {
        bail!("--grid {text}: expected four sizes RHOxZxTHETAxPHI")
    };
    if res.iter().any(|&n| n == 0 || n > 4096) || res[1] < 2 {
        bail!("--grid {text}: each size must be in 1..=4096 and z needs at least 2 bins");
    }
    // Each size is in range; their product may still be absurd.
    msnet_table::table::check_resolution(
        &format!("--grid {text}"),
        res,
        msnet_table::precompute::BYTES_PER_CELL,
    )
    .map_err(anyhow::Error::msg)?;
    msnet_artifacts::limits::check_memory(
        &format!("--grid {text} (with its direction kernels)"),
        memory_bytes(res),
    )
    .map_err(anyhow::Error::msg)?;
    Ok(res)
}

fn run(args: Args) -> Result<()> {
    if let Some(threads) = args.threads {
        if !(1..=MAX_THREADS).contains(&threads) {
            bail!("--threads {threads}: must be in 1..={MAX_THREADS}");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global()?;
    }
    let resolution = parse_grid(&args.grid)?;
    if !(args.max_events > 0.0) {
        bail!(
            "--max-events {}: must be a positive number",
            args.max_events
        );
    }
    if let Some(b) = args.time_budget
        && !(b > 0.0 && b.is_finite())
    {
        bail!("--time-budget {b}: must be a positive number of seconds");
    }
    if let Some(e) = args.events
        && !(e > 0.0 && e.is_finite())
    {
        bail!("--events {e}: must be a positive number of scattering events");
    }
    let mut inputs = BTreeMap::new();
    let (record, medium, diameter, sphere_radius, ior) = match &args.scene {
        Some(path) => {
            let scene = load_scene(path)?;
            inputs.insert(
                "scene".to_string(),
                InputRef {
                    path: path.display().to_string(),
                    hash: scene.hash.clone(),
                },
            );
            let name = scene
                .scene
                .medium
                .material
                .clone()
                .unwrap_or_else(|| "scene-medium".into());
            let sphere_radius = match scene.scene.medium.boundary {
                Boundary::Sphere { radius, .. } => Some(radius),
                // A mesh: the sphere of its mean chord 4V/S (radius 3/4 of it), the canonical body of its
                // size and curvature on average; a tessellated sphere gets its own sphere's calibration.
                Boundary::Mesh { .. } => Some(0.75 * scene.filled().mean_chord()),
                // A box: the half-space, the canonical case of a locally flat boundary.
                Boundary::Box { .. } => None,
            };
            (
                name,
                scene.medium,
                Some(scene.filled().diameter()),
                sphere_radius,
                scene.dielectric_ior(),
            )
        }
        None => {
            let loaded = load_material(&args.material)?;
            inputs.insert(
                "material".to_string(),
                InputRef {
                    path: loaded.origin.clone(),
                    hash: loaded.hash.clone(),
                },
            );
            (
                loaded.material.name.clone(),
                loaded.material.medium_per_mm()?,
                None,
                None,
                None,
            )
        }
    };
    let albedo = medium.albedo().0;
    let g = medium.g().0;
    let sigma_t = medium.sigma_t();

    // Extent per channel: the default rule, or no farther than the scene's medium reaches (its diameter in mfp).
    let mut grids = Vec::new();
    let mut kill_radius = [None; 3];
    for c in 0..3 {
        let rule = default_extent(albedo[c], g[c]);
        let extent = match diameter {
            Some(d) => {
                let optical = (d * sigma_t[c]).max(1e-3);
                kill_radius[c] = Some(optical);
                optical.min(rule)
            }
            None => rule,
        };
        grids.push(Grid::warped(extent, -extent, extent, resolution));
    }
    let grids: [Grid; 3] = grids.try_into().expect("three grids");
    let extent_rule = match diameter {
        Some(d) => format!(
            "min(scene medium diameter {d} x sigma_t, radius where the asymptotic field e^(-kappa r)/r falls by {EXTENT_DYNAMIC_RANGE:e} from 1 mfp); walks end beyond the diameter"
        ),
        None => format!(
            "radius where the asymptotic field e^(-kappa r)/r falls by {EXTENT_DYNAMIC_RANGE:e} from its value at 1 mfp (kappa from the similarity relation), clamped to [8, 2000] mfp; rho in [0, R], z in [-R, R]"
        ),
    };

    let mut config = PrecomputeConfig {
        albedo,
        g,
        grids,
        kill_radius,
        photons: args.photons,
        seed: args.seed,
    };
    // The work, estimated before any walk: long walks (albedo near 1 in a dense medium) are refused here, not an
    // hour into the run.
    let per_photon = expected_events(&PrecomputeConfig {
        photons: 16,
        ..config.clone()
    }) / 16.0;
    if let Some(budget) = args.events {
        let batches = msnet_table::precompute::BATCHES as u64;
        config.photons = ((budget / per_photon) as u64)
            .max(16 * 64)
            .div_ceil(batches)
            * batches;
        eprintln!(
            "msnet-precompute: {per_photon:.0} expected events per walk; using {} photons for {budget:.2e} events",
            config.photons
        );
    }
    if let Some(budget) = args.time_budget {
        let smallest = per_photon * msnet_table::precompute::BATCHES as f64;
        if smallest > budget * FASTEST_EVENTS_PER_SECOND {
            bail!(
                "--time-budget {budget}: even the smallest table ({} photons) takes about {smallest:.2e} scattering events ({per_photon:.2e} per walk: albedo {:?}, g {:?}), far beyond what {budget} s can hold",
                msnet_table::precompute::BATCHES,
                albedo,
                g
            );
        }
        let mut pilot = config.clone();
        // A pilot of at most PILOT_EVENTS events (2048 photons unless the walks are long).
        pilot.photons = ((PILOT_EVENTS / per_photon) as u64).clamp(16, 2048);
        let start = Instant::now();
        precompute(&pilot, &|_| {})?;
        let rate = pilot.photons as f64 / start.elapsed().as_secs_f64().max(1e-6);
        config.photons = ((rate * budget) as u64).max(16 * 64);
        eprintln!(
            "msnet-precompute: pilot ran {rate:.0} photons/s; using {} photons for a {budget} s budget",
            config.photons
        );
    }

    let events = expected_events(&config);
    // The boundary calibration's half-space walks end no later than the table's (they also leave through the
    // surface): photons per channel x the table's walk length bounds them.
    let calibration_events = args.calibration_photons as f64
        * (0..3)
            .map(|c| expected_events_per_walk(albedo[c], g[c], kill_radius[c]))
            .sum::<f64>();
    if !(calibration_events <= args.max_events) {
        bail!(
            "--calibration-photons {}: the boundary calibration would take up to {calibration_events:.2e} scattering events, more than --max-events {:.1e}; use fewer or raise --max-events",
            args.calibration_photons,
            args.max_events
        );
    }
    if !(events <= args.max_events) {
        let longest = (0..3)
            .map(|c| (c, expected_events_per_walk(albedo[c], g[c], kill_radius[c])))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map_or((0, 0.0), |x| x);
        let c = longest.0;
        bail!(
            "the table would take about {events:.2e} scattering events ({} photons x {:.2e} events per walk: channel {c} has albedo {}, g {}, {}), more than --max-events {:.1e}; use fewer --photons, a --time-budget, or raise --max-events",
            config.photons,
            longest.1,
            albedo[c],
            g[c],
            match kill_radius[c] {
                Some(r) => format!("the medium is {r:.3e} mfp across"),
                None => "an infinite medium".to_string(),
            },
            args.max_events
        );
    }
    let total = progress_total(&config);
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} photons, eta {eta}",
        )
        .expect("valid template"),
    );
    bar.set_prefix("precompute");
    let start = Instant::now();
    let result = precompute(&config, &|done| bar.set_position(done))?;
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();

    let mut figures = TableFigures {
        scattering_events: result.scattering_events,
        events_per_second: result.scattering_events as f64 / wall,
        ..Default::default()
    };
    #[allow(clippy::needless_range_loop)] // c indexes five per-channel arrays at once
    for c in 0..3 {
        figures.energy[c] = result.table.energy(c);
        figures.energy_stderr[c] = result.moments.energy_stderr[c];
        figures.energy_exact[c] = if albedo[c] < 1.0 {
            exact_energy(albedo[c])
        } else {
            f64::MAX
        };
        figures.median_rel_stderr[c] =
            median_relative_stderr(result.table.channel(c), result.table.channel_stderr(c));
    }
    // The canonical problem of the calibration: the scene's sphere (in mfp per channel) where the medium is one
    // and --calibration-case allows it, the half-space with the table's kill radius otherwise.
    let cases: [Canonical; 3] =
        std::array::from_fn(|c| match (args.calibration_case, sphere_radius) {
            (CalibrationCase::Auto, Some(r)) => Canonical::Sphere {
                radius: r * sigma_t[c],
            },
            _ => Canonical::HalfSpace {
                kill_radius: kill_radius[c],
            },
        });
    let calibration = calibration::calibrate(&args, &result.table, (albedo, g), cases, ior);
    // Everything that determines the files, serialised stably (JSON of named fields, not Debug output).
    let inputs_text = serde_json::to_string(&serde_json::json!({
        "inputs": inputs,
        "grid": resolution,
        "photons": result.photons,
        "seed": args.seed,
        "calibration-photons": args.calibration_photons,
        "code-version": code_version(),
    }))?;
    let meta = TableMeta {
        format_version: FORMAT_VERSION,
        quantity: TABLE_QUANTITY.into(),
        min_order: TABLE_MIN_ORDER,
        units: TABLE_UNITS.into(),
        material: MaterialRecord {
            name: record,
            albedo,
            g,
            sigma_s: medium.sigma_s().0,
            sigma_a: medium.sigma_a().0,
            unit: if diameter.is_some() {
                "1/scene-unit".into()
            } else {
                "mm^-1".into()
            },
        },
        axes: config.grids.iter().map(Grid::to_axes).collect(),
        photons: result.photons,
        seed: args.seed,
        wall_time_s: wall,
        inputs_hash: content_hash(inputs_text.as_bytes()),
        inputs,
        code_version: code_version().into(),
        extent_rule,
        kill_radius: kill_radius.to_vec(),
        figures: figures.clone(),
        boundary_calibration: calibration.clone(),
    };
    result.table.write(&args.out, &meta)?;
    let mb = result.table.values().len() as f64 * 4.0 / 1e6;
    println!(
        "msnet-precompute: {} photons, {:.3e} scattering events in {wall:.1} s ({:.2e}/s); table {mb:.1} MB in {}; median rel. stderr (cells > 1e-3 of peak) R {:.2} % G {:.2} % B {:.2} %",
        result.photons,
        result.scattering_events as f64,
        figures.events_per_second,
        args.out.display(),
        100.0 * figures.median_rel_stderr[0],
        100.0 * figures.median_rel_stderr[1],
        100.0 * figures.median_rel_stderr[2],
    );
    Ok(())
}

/// The --extrapolation-profile choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ProfileArg {
    /// The exact Milne depth profile of the extrapolation distance.
    Milne,
    /// One extrapolation distance at every depth.
    Constant,
}

/// The --calibration-case choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum CalibrationCase {
    Auto,
    HalfSpace,
}

/// Median of stderr/value over the cells above 10⁻³ of the channel's peak.
fn median_relative_stderr(values: &[f32], stderr: &[f32]) -> f64 {
    let peak = values.iter().cloned().fold(0.0_f32, f32::max);
    if peak <= 0.0 {
        return 0.0;
    }
    let mut rel: Vec<f64> = values
        .iter()
        .zip(stderr)
        .filter(|(v, _)| **v > 1e-3 * peak)
        .map(|(v, e)| (*e / *v) as f64)
        .collect();
    rel.sort_by(f64::total_cmp);
    rel[rel.len() / 2]
}
