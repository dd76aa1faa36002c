//! `msnet-render`: an image of a scene (DESIGN.md §6, §10).

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Parser, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use msnet_artifacts::scene::load_scene;
use msnet_artifacts::sidecar::{ImageMeta, InputRef, TermRecord, image_meta_path};
use msnet_artifacts::{code_version, file_hash, json_bytes, report};
use msnet_render::analysis::{TermImages, compare};
use msnet_render::image::{encode_exr, encode_png};
use msnet_render::{
    Accumulated, BoundaryModel, LowOrders, Method, MsSource, RenderConfig, RenderScene,
    SourceSampling, TERMS, Term, VrlSampling, render,
};
use msnet_table::Table;
use msnet_table::table::table_dir;
use msnet_weights::{CompactModel, decode_to_table};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MethodArg {
    /// Brute-force volumetric path tracing (the reference), split by order.
    Pt,
    /// Single scattering + Virtual Ray Lights + order >= 3 from --ms.
    Vrl,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MsArg {
    /// Leave the order >= 3 term out.
    None,
    /// The full table (--table).
    Table,
    /// A table decoded from the networks (--weights) on the grid of --table.
    Decoded,
    /// The networks evaluated directly, batched (--weights).
    Network,
    /// No precomputation: every later segment of the light paths is a VRL too (VRLs for all orders).
    Vrl,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum BoundaryArg {
    /// The paper's infinite-medium model (no boundary: too bright in finite media).
    Infinite,
    /// Image source about the extrapolated tangent plane at the light's entry point.
    TangentImage,
    /// Image source about a plane tilted to put the receiver at its true depth.
    TiltedImage,
    /// The default: the tilted image on a sphere, images about every face and edge of a box.
    Images,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum LowOrdersArg {
    /// `path` when the medium is optically large (sigma_t x mean chord >= 1), `vrl` otherwise.
    Auto,
    /// Camera paths cut after two scatterings.
    Path,
    /// Single scattering and Virtual Ray Lights.
    Vrl,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum SourcesArg {
    /// Entry points sampled around each camera segment.
    Camera,
    /// The entry points of the frame's light paths.
    Light,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum VrlSamplingArg {
    /// Novák et al. 2012's joint sampling of the two points.
    Joint,
    /// Uniform on the VRL, equiangular on the camera ray (the cross-check).
    Uniform,
}

/// Render a scene: writes FILE.exr (all terms), FILE.TERM.exr per term, FILE.json and FILE.png.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// The scene file (JSON, DESIGN.md §6).
    #[arg(long)]
    scene: PathBuf,
    /// The image FILE.exr; FILE.json, FILE.png and FILE.TERM.exr go beside it. No output may replace an input.
    #[arg(long)]
    out: PathBuf,
    /// Rendering method.
    #[arg(long, value_enum, default_value = "vrl")]
    method: MethodArg,
    /// Where the fast method's order >= 3 term comes from.
    #[arg(long, value_enum, default_value = "table")]
    ms: MsArg,
    /// Table folder (for --ms table, and the grid for --ms decoded).
    #[arg(long)]
    table: Option<PathBuf>,
    /// Weight file (for --ms decoded and --ms network).
    #[arg(long)]
    weights: Option<PathBuf>,
    /// Frames (samples per pixel); each frame traces a new set of light paths.
    #[arg(long, default_value_t = 16)]
    spp: usize,
    /// Light paths per light per frame (VRLs and order >= 3 sources).
    #[arg(long, default_value_t = 64)]
    light_paths: usize,
    /// Comma-separated terms: surface, 1, 2, 3+, indirect. Default: all of them.
    #[arg(long)]
    orders: Option<String>,
    /// Stop after the frame that crosses this many seconds.
    #[arg(long)]
    time_budget: Option<f64>,
    /// Seed of every random stream (keyed by frame and pixel, not by thread).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// How the VRL estimator samples its pair of points: joint (Novák et al. 2012) or uniform (the cross-check).
    #[arg(long, value_enum, default_value = "joint")]
    vrl_sampling: VrlSamplingArg,
    /// Boundary model of the order >= 3 term from a table or the networks. The image models take their
    /// extrapolation constant k per channel from the table's calibration (table.json, or weights.json beside
    /// --weights), computed by msnet-precompute against an exact half-space simulation.
    #[arg(long, value_enum, default_value = "images")]
    ms_boundary: BoundaryArg,
    /// Override the calibrated k (z_b = k / sigma_t') with one value or three comma-separated values (R,G,B),
    /// for studies of the model's sensitivity; the calibrated value is the one to render with.
    #[arg(long)]
    boundary_k: Option<String>,
    /// Dirac sources of the order >= 3 term from a table or the networks: `camera` samples entry points around
    /// every camera segment with a density that follows J's fall-off (low noise; the default), `light` takes the
    /// entry points of the frame's light paths (the paper's method).
    #[arg(long, value_enum, default_value = "camera")]
    ms_sources: SourcesArg,
    /// Camera-driven entry samples per pixel and frame (--ms-sources camera).
    #[arg(long, default_value_t = 4)]
    entry_samples: usize,
    /// How the fast method computes orders 1 and 2: `path` traces camera paths cut after two scatterings (low
    /// noise in optically thick media), `vrl` uses single scattering and Virtual Ray Lights (the paper's; better
    /// in optically thin media), `auto` picks by the medium's optical size (sigma_t x mean chord >= 1: path).
    #[arg(long, value_enum, default_value = "auto")]
    low_orders: LowOrdersArg,
    /// Write each term's per-frame sums over 4 x 4 image blocks into the sidecar ("blocks"), for the regression gate.
    #[arg(long)]
    block_stats: bool,
    /// Another render of the same scene (EXR): the relative RMSE of this image against it goes into the sidecar
    /// ("rel-rmse-vs-compare"), e.g. a decoded-network render against the full-table one.
    #[arg(long)]
    compare_to: Option<PathBuf>,
    /// A reference EXR: the relative RMSE of the image against it goes into the sidecar (DESIGN.md §7).
    #[arg(long)]
    reference: Option<PathBuf>,
}

fn main() {
    if let Err(e) = run(Args::parse()) {
        eprintln!("msnet-render: error: {}", report(e.as_ref()));
        std::process::exit(1);
    }
}

fn parse_terms(text: &str) -> Result<Vec<Term>> {
    text.split(',')
        .map(|t| match t.trim() {
            "surface" => Ok(Term::Surface),
            "1" => Ok(Term::Order1),
            "2" => Ok(Term::Order2),
            "3+" => Ok(Term::Order3Plus),
            "indirect" => Ok(Term::Indirect),
            other => bail!("--orders: unknown term {other:?} (use surface, 1, 2, 3+, indirect)"),
        })
        .collect()
}

/// FILE.TERM.exr beside FILE.exr: a term's image (also how a reference's per-term images are found).
fn term_path(image: &std::path::Path, t: Term) -> PathBuf {
    image.with_extension(format!("{}.exr", t.name()))
}

/// FILE.TERM.var.exr: a term's per-pixel variance of the mean.
fn variance_path(image: &std::path::Path, t: Term) -> PathBuf {
    image.with_extension(format!("{}.var.exr", t.name()))
}

/// Refuse an --out whose files (FILE.exr, FILE.json, FILE.png, FILE.TERM.exr, FILE.TERM.var.exr) would overwrite
/// an input: `--out scene.exr` would otherwise replace `scene.json` with the sidecar.
fn check_outputs_spare_inputs(args: &Args) -> Result<()> {
    if args.out.is_dir() {
        bail!(
            "--out {}: a folder; give the image's file name (FILE.exr)",
            args.out.display()
        );
    }
    let same = |a: &std::path::Path, b: &std::path::Path| {
        a == b || matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
    };
    let mut outputs = vec![
        args.out.clone(),
        args.out.with_extension("json"),
        args.out.with_extension("png"),
    ];
    for t in TERMS {
        outputs.push(term_path(&args.out, t));
        outputs.push(variance_path(&args.out, t));
    }
    let mut inputs = vec![("--scene", args.scene.clone())];
    if let Some(w) = &args.weights {
        inputs.push(("--weights", w.clone()));
        inputs.push(("--weights (its sidecar)", w.with_file_name("weights.json")));
    }
    if let Some(r) = &args.reference {
        inputs.push(("--reference", r.clone()));
        inputs.extend(TERMS.map(|t| ("--reference (a term image)", term_path(r, t))));
    }
    if let Some(c) = &args.compare_to {
        inputs.push(("--compare-to", c.clone()));
    }
    if let Some(t) = &args.table {
        use msnet_table::table::{META_FILE, STDERR_FILE, TABLE_FILE};
        for name in [META_FILE, TABLE_FILE, STDERR_FILE] {
            inputs.push(("--table", table_dir(t).join(name)));
        }
    }
    for (flag, input) in &inputs {
        if let Some(o) = outputs.iter().find(|o| same(o, input)) {
            bail!(
                "--out {}: it would overwrite {} ({flag}); choose another output name",
                args.out.display(),
                o.display()
            );
        }
    }
    Ok(())
}

/// Write a render's files (all beside --out) as one set: a kill leaves the previous render's files or these,
/// and the next render of the same --out finishes or removes what it left.
fn write_outputs(out: &std::path::Path, outputs: &[(PathBuf, Vec<u8>)]) -> Result<()> {
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = |p: &std::path::Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().to_string())
            .with_context(|| format!("--out {}: not a file name", out.display()))
    };
    let names: Vec<String> = outputs
        .iter()
        .map(|(p, _)| name(p))
        .collect::<Result<_>>()?;
    let files: Vec<(&str, &[u8])> = names
        .iter()
        .zip(outputs)
        .map(|(n, (_, b))| (n.as_str(), b.as_slice()))
        .collect();
    msnet_artifacts::set::write_set(&dir, &format!("render-{}", name(out)?), &files)?;
    Ok(())
}

/// Mean of each channel of an RGB-interleaved image.
fn channel_means(image: &[f64]) -> [f64; 3] {
    let n = (image.len() / 3).max(1) as f64;
    std::array::from_fn(|c| image.iter().skip(c).step_by(3).sum::<f64>() / n)
}

/// Parse `--boundary-k`: one value for every channel, or three.
fn parse_k(text: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = text
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| {
            format!("--boundary-k {text:?}: expected a number or three comma-separated numbers")
        })?;
    let k = match v.as_slice() {
        [a] => [*a; 3],
        [a, b, c] => [*a, *b, *c],
        _ => bail!(
            "--boundary-k {text:?}: expected one or three values, found {}",
            v.len()
        ),
    };
    if let Some(bad) = k.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
        bail!("--boundary-k {text:?}: {bad} is not a finite non-negative number");
    }
    Ok(k)
}

/// The boundary model of --ms-boundary, with k from --boundary-k or the table's calibration.
fn boundary_model(args: &Args, ms: &MsSource) -> Result<BoundaryModel> {
    if args.ms_boundary == BoundaryArg::Infinite || !ms.is_precomputed() {
        return Ok(BoundaryModel::Infinite);
    }
    let k = match &args.boundary_k {
        Some(text) => parse_k(text)?,
        None => calibrated_k(args)?,
    };
    Ok(match args.ms_boundary {
        BoundaryArg::TangentImage => BoundaryModel::TangentImage { k },
        BoundaryArg::TiltedImage => BoundaryModel::TiltedImage { k },
        _ => BoundaryModel::Images { k },
    })
}

/// The calibrated k: from weights.json beside --weights for the networks (decoded or direct), from the table's
/// table.json for --ms table.
fn calibrated_k(args: &Args) -> Result<[f64; 3]> {
    let rerun = "rerun msnet-precompute (and msnet-train) to calibrate it, pass --boundary-k, or use --ms-boundary infinite";
    match (args.ms, &args.weights, &args.table) {
        (MsArg::Decoded | MsArg::Network, Some(w), _) => {
            let path = w.with_file_name("weights.json");
            let meta = msnet_artifacts::sidecar::read_weights_meta(&path)
                .context("the weights' sidecar holds the boundary calibration")?;
            meta.boundary_calibration.map(|c| c.k).with_context(|| {
                format!(
                    "{}: no boundary-calibration (written before it existed); {rerun}",
                    path.display()
                )
            })
        }
        (_, _, Some(t)) => {
            let path = table_dir(t).join(msnet_table::table::META_FILE);
            let meta = msnet_table::table::read_table_meta(&path)?;
            meta.boundary_calibration.map(|c| c.k).with_context(|| {
                format!(
                    "{}: no boundary-calibration (written before it existed); {rerun}",
                    path.display()
                )
            })
        }
        _ => bail!(
            "--ms-boundary {:?}: no table or weights to read the calibration from; {rerun}",
            args.ms_boundary
        ),
    }
}

/// Memory per pixel of a render: per-term sums and sums of squares, one frame's per-term values, the output
/// images (total, per-term means and variances), f64.
const BYTES_PER_PIXEL: f64 = 1024.0;
/// Memory per light path of a frame (a segment and its bookkeeping).
const BYTES_PER_LIGHT_PATH: f64 = 256.0;
/// Without --time-budget, pixels x frames x (1 + light paths x lights) beyond this is refused: days of work.
const MAX_WORK: f64 = 1e13;

/// Check what the scene's resolution and the size flags imply before anything is allocated or traced.
fn check_sizes(args: &Args, width: usize, height: usize, lights: usize) -> Result<()> {
    let pixels = width as f64 * height as f64;
    msnet_artifacts::limits::check_memory(
        &format!("a {width}x{height} image"),
        pixels * BYTES_PER_PIXEL,
    )
    .map_err(anyhow::Error::msg)?;
    let paths = args.light_paths.max(1) as f64 * lights as f64;
    msnet_artifacts::limits::check_memory(
        &format!("--light-paths {} x {lights} lights", args.light_paths),
        paths * BYTES_PER_LIGHT_PATH,
    )
    .map_err(anyhow::Error::msg)?;
    if let Some(b) = args.time_budget
        && !(b > 0.0 && b.is_finite())
    {
        bail!("--time-budget {b}: must be a positive number of seconds");
    }
    let per_pixel = 1.0 + paths + args.entry_samples as f64;
    let work = pixels * args.spp.max(1) as f64 * per_pixel;
    if args.time_budget.is_none() && !(work <= MAX_WORK) {
        bail!(
            "{width}x{height} pixels x --spp {} x (1 + --light-paths {} x {lights} lights + --entry-samples {}) = {work:.2e} samples, more than the limit {MAX_WORK:.0e} (days); lower them or give --time-budget",
            args.spp,
            args.light_paths,
            args.entry_samples
        );
    }
    Ok(())
}

/// σ̄t × mean chord beyond which VRLs cannot estimate the orders they carry. A VRL lights a camera ray only
/// through light paths that enter the medium within about 1/σt of where the ray does, and light-driven paths
/// almost never do: the estimate's expectation is right but its samples miss it (no arithmetic underflow; the
/// products of transmittances are exact). Measured on an albedo-1 sphere of radius 1, 16 frames of 64 light
/// paths, order 2 against the path tracer's 0.0143: σt = 1e2 (133 here) 0.008–0.019 over five seeds;
/// 3e2 (400) 0.0006–0.0066; 1e3 3e-7–4e-4; 1e4 below 1e-20 but for one seed; 1e6 exactly 0.
const VRL_OPTICAL_SIZE_LIMIT: f64 = 200.0;

/// Warn where the configuration makes VRLs carry orders in a medium too dense for them.
fn warn_where_vrls_collapse(scene: &RenderScene, config: &RenderConfig, ms: &MsSource) {
    let optical = scene.mean_sigma_t() * scene.boundary.mean_chord();
    if config.method != Method::Fast || !(optical > VRL_OPTICAL_SIZE_LIMIT) {
        return;
    }
    let mut carried = Vec::new();
    if config.low_orders == LowOrders::Vrl && config.terms.contains(&Term::Order2) {
        carried.push("order 2 (--low-orders vrl)");
    }
    if matches!(ms, MsSource::VrlAllOrders) {
        carried.push("orders >= 3 (--ms vrl)");
    }
    if !carried.is_empty() {
        eprintln!(
            "msnet-render: warning: VRLs carry {} in a medium {optical:.3e} mfp across (mean sigma_t x mean chord, above {VRL_OPTICAL_SIZE_LIMIT}): light paths almost never enter close enough to a camera ray to light it, so expect those terms far too dark; --low-orders path and a table (--ms table) estimate them here",
            carried.join(" and ")
        );
    }
}

/// The images a render is compared against, read and checked before the render (so a bad one fails before
/// any output is replaced).
struct References {
    /// --reference and the reference's own images of this render's terms (where it wrote them).
    reference: Option<(Vec<f64>, TermImages)>,
    compare_to: Option<Vec<f64>>,
}

fn read_references(args: &Args, terms: &[Term], w: usize, h: usize) -> Result<References> {
    let read = |p: &std::path::Path| msnet_render::image::read_exr_sized(p, w, h);
    let reference = match &args.reference {
        Some(r) => {
            let data = read(r)?;
            // A relative error needs a reference with light in it: an all-zero one has none to be relative to.
            if !data.iter().any(|&v| v > 0.0) {
                bail!(
                    "--reference {}: every pixel is zero, so there is no relative error to measure against it",
                    r.display()
                );
            }
            let mut ref_terms = BTreeMap::new();
            for &t in terms {
                let ref_term = term_path(r, t);
                if ref_term.exists() {
                    ref_terms.insert(t, read(&ref_term)?);
                }
            }
            Some((data, ref_terms))
        }
        None => None,
    };
    let compare_to = match &args.compare_to {
        Some(c) => {
            let data = read(c)?;
            if !data.iter().any(|&v| v > 0.0) {
                bail!(
                    "--compare-to {}: every pixel is zero, so there is no relative error to measure against it",
                    c.display()
                );
            }
            Some(data)
        }
        None => None,
    };
    Ok(References {
        reference,
        compare_to,
    })
}

/// Where J comes from, from the flags: nothing for the path tracer, or when no term needs J.
fn ms_source(args: &Args, method: Method, terms: &[Term]) -> Result<MsSource> {
    // The indirect term uses J too (light from the planes that scatters three times or more) where one is given;
    // without order 3+ and without a table or weights it keeps to the light that scatters once or twice.
    let j_given = args.table.is_some() || args.weights.is_some() || args.ms == MsArg::Vrl;
    let needs_j = terms.contains(&Term::Order3Plus) || (terms.contains(&Term::Indirect) && j_given);
    if method == Method::PathTrace || !needs_j {
        return Ok(MsSource::None);
    }
    Ok(match args.ms {
        MsArg::None => MsSource::None,
        MsArg::Table => {
            let dir = args
                .table
                .as_ref()
                .context("--ms table needs --table DIR")?;
            MsSource::Table(Box::new(Table::read(&table_dir(dir))?.0))
        }
        MsArg::Decoded => {
            let dir = args
                .table
                .as_ref()
                .context("--ms decoded needs --table DIR (for its grid)")?;
            let model = CompactModel::read(
                args.weights
                    .as_ref()
                    .context("--ms decoded needs --weights FILE")?,
            )?;
            let meta_path = table_dir(dir).join(msnet_table::table::META_FILE);
            let grids = msnet_table::table::grids_from_meta(
                &msnet_table::table::read_table_meta(&meta_path)?,
                &meta_path,
            )?;
            msnet_table::table::check_grid_against_data(&meta_path, &grids)?;
            MsSource::Table(Box::new(decode_to_table(&model, &grids)))
        }
        MsArg::Vrl => MsSource::VrlAllOrders,
        MsArg::Network => MsSource::Network(Box::new(CompactModel::read(
            args.weights
                .as_ref()
                .context("--ms network needs --weights FILE")?,
        )?)),
    })
}

/// The renderer's configuration from the flags.
fn render_config(
    args: &Args,
    scene: &RenderScene,
    method: Method,
    terms: &[Term],
    ms: &MsSource,
) -> Result<RenderConfig> {
    Ok(RenderConfig {
        method,
        terms: terms.to_vec(),
        frames: args.spp.max(1),
        light_paths: args.light_paths.max(1),
        seed: args.seed,
        time_budget: args.time_budget,
        vrl_sampling: match args.vrl_sampling {
            VrlSamplingArg::Joint => VrlSampling::Joint,
            VrlSamplingArg::Uniform => VrlSampling::Uniform,
        },
        boundary: boundary_model(args, ms)?,
        low_orders: match args.low_orders {
            LowOrdersArg::Auto => LowOrders::for_scene(scene),
            LowOrdersArg::Path => LowOrders::Path,
            LowOrdersArg::Vrl => LowOrders::Vrl,
        },
        sources: match args.ms_sources {
            SourcesArg::Light => SourceSampling::LightPaths,
            SourcesArg::Camera => SourceSampling::Camera {
                samples: args.entry_samples.max(1),
            },
        },
        ..RenderConfig::default()
    })
}

/// A render is finite or it is an error: never an image of NaN or infinity with exit 0.
fn check_finite(acc: &Accumulated, terms: &[Term]) -> Result<()> {
    for &t in terms {
        let mean = acc.mean(t);
        if let Some(k) = mean.iter().position(|v| !v.is_finite()) {
            bail!(
                "the {} term is {} at pixel ({}, {}); nothing was written",
                t.name(),
                mean[k],
                (k / 3) % acc.width,
                (k / 3) / acc.width
            );
        }
    }
    Ok(())
}

/// Each term's EXR (and variance EXR, from two frames on) queued in `outputs`, and its sidecar record.
fn term_outputs(
    args: &Args,
    acc: &Accumulated,
    terms: &[Term],
    fast: bool,
    outputs: &mut Vec<(PathBuf, Vec<u8>)>,
) -> Result<BTreeMap<String, TermRecord>> {
    let (w, h) = (acc.width, acc.height);
    let name_of = |p: &std::path::Path| p.file_name().map(|f| f.to_string_lossy().to_string());
    let mut records = BTreeMap::new();
    for t in TERMS.into_iter().filter(|t| terms.contains(t)) {
        let path = term_path(&args.out, t);
        let mean = acc.mean(t);
        outputs.push((path.clone(), encode_exr(&path, w, h, &mean)?));
        // One frame has no spread to measure: no variance image then.
        let var_path = match acc.variance_of_mean(t) {
            Some(var) => {
                let var_path = variance_path(&args.out, t);
                outputs.push((var_path.clone(), encode_exr(&var_path, w, h, &var)?));
                Some(var_path)
            }
            None => None,
        };
        let blocks = args.block_stats.then(|| &acc.block_frames[t]);
        records.insert(
            t.name().to_string(),
            TermRecord {
                block_frames: blocks.map(|b| b.iter().map(|f| f.to_vec()).collect()),
                file: name_of(&path),
                variance_file: var_path.as_deref().and_then(name_of),
                wall_time_s: fast.then_some(acc.term_seconds[t]),
                mean: mean.iter().sum::<f64>() / (w * h * 3) as f64,
                mean_rgb: channel_means(&mean),
            },
        );
    }
    Ok(records)
}

/// The inputs a render read, with their hashes.
fn input_records(args: &Args, scene_hash: &str) -> Result<BTreeMap<String, InputRef>> {
    let mut inputs = BTreeMap::new();
    let input = |path: &std::path::Path, hash: String| InputRef {
        path: path.display().to_string(),
        hash,
    };
    inputs.insert(
        "scene".to_string(),
        input(&args.scene, scene_hash.to_string()),
    );
    if let Some(t) = &args.table {
        let p = table_dir(t).join(msnet_table::table::META_FILE);
        inputs.insert("table".to_string(), input(&p, file_hash(&p)?));
    }
    if let Some(wf) = &args.weights {
        inputs.insert("weights".to_string(), input(wf, file_hash(wf)?));
    }
    Ok(inputs)
}

fn run(args: Args) -> Result<()> {
    check_outputs_spare_inputs(&args)?;
    let loaded = load_scene(&args.scene)?;
    let (width, height) = (
        loaded.scene.camera.width as usize,
        loaded.scene.camera.height as usize,
    );
    check_sizes(&args, width, height, loaded.scene.lights.len())?;
    let scene = RenderScene::new(&loaded);
    let method = match args.method {
        MethodArg::Pt => Method::PathTrace,
        MethodArg::Vrl => Method::Fast,
    };
    let mut terms = match &args.orders {
        Some(t) => parse_terms(t)?,
        None => TERMS.to_vec(),
    };
    let ms = ms_source(&args, method, &terms)?;
    if matches!(ms, MsSource::None) {
        terms.retain(|&t| t != Term::Order3Plus || method == Method::PathTrace);
    }
    let config = render_config(&args, &scene, method, &terms, &ms)?;
    warn_where_vrls_collapse(&scene, &config, &ms);
    let references = read_references(&args, &terms, width, height)?;
    let bar = ProgressBar::new(config.frames as u64).with_style(
        ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} frames, eta {eta}",
        )
        .expect("valid template"),
    );
    bar.set_prefix("render");
    let acc = render(&scene, &ms, &config, &|f| bar.set_position(f as u64));
    bar.finish_and_clear();
    check_finite(&acc, &terms)?;

    let (w, h) = (acc.width, acc.height);
    let total = acc.total();
    let fast = method == Method::Fast;
    // Every output is encoded first and written at the end as one set (msnet_artifacts::set).
    let mut outputs: Vec<(PathBuf, Vec<u8>)> =
        vec![(args.out.clone(), encode_exr(&args.out, w, h, &total)?)];
    let png = args.out.with_extension("png");
    outputs.push((png.clone(), encode_png(&png, w, h, &total)?));
    let term_info = term_outputs(&args, &acc, &terms, fast, &mut outputs)?;
    let comparison = references
        .reference
        .map(|(data, ref_terms)| compare(&scene, &acc, &total, &terms, &data, &ref_terms));
    let rel_rmse_vs_compare = references
        .compare_to
        .and_then(|c| msnet_render::image::relative_rmse(&total, &c));
    let sidecar = ImageMeta {
        format_version: msnet_artifacts::sidecar::FORMAT_VERSION,
        method: format!("{:?}", args.method).to_lowercase(),
        ms: format!("{:?}", args.ms).to_lowercase(),
        ms_boundary: fast.then(|| config.boundary.name().to_string()),
        boundary_k: config.boundary.k(),
        low_orders: fast.then(|| format!("{:?}", config.low_orders).to_lowercase()),
        ms_sources: (fast && ms.is_precomputed()).then(|| match config.sources_for(&scene) {
            SourceSampling::LightPaths => "light".to_string(),
            SourceSampling::Camera { samples } => format!("camera x{samples}"),
        }),
        width: w,
        height: h,
        frames: acc.frames,
        light_paths_per_light: config.light_paths,
        seed: args.seed,
        wall_time_s: acc.wall_time_s,
        terms: term_info,
        rel_rmse: comparison.as_ref().and_then(|c| c.rel_rmse),
        rel_rmse_same_terms: comparison.as_ref().and_then(|c| c.rel_rmse_same_terms),
        rel_rmse_per_term: comparison.as_ref().map(|c| c.per_term.clone()),
        regions: comparison.map(|c| c.regions),
        rel_rmse_vs_compare,
        inputs: input_records(&args, &loaded.hash)?,
        code_version: code_version().to_string(),
    };
    let meta_path = image_meta_path(&args.out);
    outputs.push((meta_path.clone(), json_bytes(&meta_path, &sidecar)?));
    write_outputs(&args.out, &outputs)?;
    println!(
        "msnet-render: {} frames of {w}x{h} in {:.2} s -> {}",
        acc.frames,
        acc.wall_time_s,
        args.out.display()
    );
    Ok(())
}
