//! The flags of `msnet-render` and their translation into the library's types (terms, the source of J, the
//! boundary model and its k, the render configuration).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Parser, ValueEnum};
use msnet_artifacts::sidecar::BoundaryCalibrationRecord;
use msnet_render::sampler::Sequence;
use msnet_render::{
    BoundaryModel, FirstFlight, IndirectEstimator, LowOrders, Method, MsSource, RenderConfig,
    RenderScene, SourceSampling, Term, VrlSampling,
};
use msnet_table::Table;
use msnet_table::boundary::{ExtrapolationProfile, INCIDENCE_COSINES};
use msnet_table::table::table_dir;
use msnet_weights::{CompactModel, decode_to_table};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum MethodArg {
    /// Brute-force volumetric path tracing (the reference), split by order.
    Pt,
    /// Single scattering + Virtual Ray Lights + order >= 3 from --ms.
    Vrl,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum MsArg {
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
pub(crate) enum BoundaryArg {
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
pub(crate) enum ProfileArg {
    /// The exact Milne depth profile: z_b q(tau')/q(inf), q the Hopf function of the reduced depth.
    Milne,
    /// One extrapolation distance at every depth.
    Constant,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum FirstFlightArg {
    /// Cut each source's uncollided beam where it leaves the medium (exact for the first collision).
    Exact,
    /// Let the beam run on through an unbounded medium, as in the table.
    Infinite,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum IndirectArg {
    /// `fast` in a medium of 20 transport mean free paths or more across (sigma_t' x mean chord), `path` below.
    Auto,
    /// The fast method's own estimator (J for three or more scatterings after a plane).
    Fast,
    /// The path tracer's estimator restricted to the indirect term.
    Path,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum LowOrdersArg {
    /// `path` when the medium is optically large (sigma_t x mean chord >= 1) or seen with planes, `vrl`
    /// otherwise.
    Auto,
    /// Camera paths cut after two scatterings.
    Path,
    /// Single scattering and Virtual Ray Lights.
    Vrl,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum SourcesArg {
    /// Entry points sampled around each camera segment.
    Camera,
    /// The entry points of the frame's light paths.
    Light,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum VrlSamplingArg {
    /// Novák et al. 2012's joint sampling of the two points.
    Joint,
    /// Uniform on the VRL, equiangular on the camera ray (the cross-check).
    Uniform,
}

/// Frames when neither --spp nor the scene gives them.
pub(crate) const DEFAULT_SPP: usize = 16;

impl Args {
    /// The image's path (clap requires --out without --export-mitsuba, and run() exports before it asks).
    pub(crate) fn out(&self) -> &PathBuf {
        self.out
            .as_ref()
            .expect("clap requires --out unless --export-mitsuba is given")
    }

    /// The frames: --spp, else the scene's default (set by run() from a Mitsuba scene), else [`DEFAULT_SPP`].
    pub(crate) fn spp(&self) -> usize {
        self.spp.unwrap_or(DEFAULT_SPP)
    }
}

/// Render a scene: writes FILE.exr (all terms), FILE.TERM.exr per term, FILE.json and FILE.png.
#[derive(Debug, Parser)]
#[command(version)]
pub(crate) struct Args {
    /// The scene file: JSON (DESIGN.md §6) or Mitsuba 3 XML (`.xml`, the subset of DESIGN.md §6).
    #[arg(long)]
    pub(crate) scene: PathBuf,
    /// The image FILE.exr; FILE.json, FILE.png and FILE.TERM.exr go beside it. No output may replace an input.
    #[arg(long, required_unless_present = "export_mitsuba")]
    pub(crate) out: Option<PathBuf>,
    /// Write the scene as Mitsuba 3 XML to this file (a volpath integrator without a depth cap, --spp samples
    /// per pixel) and exit without rendering; a mesh boundary's file is named by its path from the XML's folder.
    #[arg(long, value_name = "OUT.xml")]
    pub(crate) export_mitsuba: Option<PathBuf>,
    /// Rendering method.
    #[arg(long, value_enum, default_value = "vrl")]
    pub(crate) method: MethodArg,
    /// Where the fast method's order >= 3 term comes from.
    #[arg(long, value_enum, default_value = "table")]
    pub(crate) ms: MsArg,
    /// Table folder (for --ms table, and the grid for --ms decoded).
    #[arg(long)]
    pub(crate) table: Option<PathBuf>,
    /// Weight file (for --ms decoded and --ms network).
    #[arg(long)]
    pub(crate) weights: Option<PathBuf>,
    /// Frames (samples per pixel); each frame traces a new set of light paths. Default: a Mitsuba scene's
    /// sample_count, else 16.
    #[arg(long)]
    pub(crate) spp: Option<usize>,
    /// The path tracer's cap on interactions per path (scatterings, surface bounces, dielectric reflections and
    /// refractions), as Mitsuba's max_depth: 1 renders the lights seen directly, 2 direct lighting; -1 is
    /// unbounded. Default: a Mitsuba scene's integrator's max_depth, else unbounded. The fast method takes none.
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) max_depth: Option<i64>,
    /// Light paths per light per frame (VRLs and order >= 3 sources).
    #[arg(long, default_value_t = 64)]
    pub(crate) light_paths: usize,
    /// Comma-separated terms: surface, 1, 2, 3+, indirect. Default: all of them.
    #[arg(long)]
    pub(crate) orders: Option<String>,
    /// Stop after the frame that crosses this many seconds.
    #[arg(long)]
    pub(crate) time_budget: Option<f64>,
    /// Seed of every random stream (keyed by frame and pixel, not by thread).
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// How the VRL estimator samples its pair of points: joint (Novák et al. 2012) or uniform (the cross-check).
    #[arg(long, value_enum, default_value = "joint")]
    pub(crate) vrl_sampling: VrlSamplingArg,
    /// Boundary model of the order >= 3 term from a table or the networks. The image models take their
    /// extrapolation constant k per channel from the table's calibration (table.json, or weights.json beside
    /// --weights), computed by msnet-precompute against an exact simulation: of the scene's sphere (which also
    /// fits the tilted plane's blend) or of a half-space.
    #[arg(long, value_enum, default_value = "images")]
    pub(crate) ms_boundary: BoundaryArg,
    /// Override the calibrated k (z_b = k / sigma_t') with one value or three comma-separated values (R,G,B),
    /// for studies of the model's sensitivity; the calibrated value is the one to render with.
    #[arg(long)]
    pub(crate) boundary_k: Option<String>,
    /// Override the calibrated tilt blend of the sphere's mirror plane (0: the tilted plane; 1: the tangent
    /// plane) with one value or three comma-separated values (R,G,B). Default: the calibration's (0 where it
    /// fitted none: boxes, and tables written before the sphere's calibration).
    #[arg(long)]
    pub(crate) tilt_blend: Option<String>,
    /// How the image models treat a source's uncollided beam: `exact` cuts it where it leaves the medium (by
    /// memorylessness: the field of a fresh source at the exit point, weighted by the beam's transmittance, is
    /// subtracted, for the real source and each image), `infinite` keeps the table's unbounded first flight.
    /// The infinite boundary model (the paper's) never cuts it.
    #[arg(long, value_enum, default_value = "exact")]
    pub(crate) first_flight: FirstFlightArg,
    /// Override how the image models' extrapolation distance depends on the receiver's depth (`milne`: shorter
    /// within about a mean free path of the surface, after the exact Milne solution; `constant`). Default: the
    /// profile the calibration fitted k for (table.json / weights.json; `constant` for tables written before
    /// the profile). k belongs to its profile: override it only for studies.
    #[arg(long, value_enum)]
    pub(crate) extrapolation_profile: Option<ProfileArg>,
    /// Leave out the calibration's k per incidence angle (k(cos)/k, fitted by msnet-precompute on the canonical
    /// case at oblique incidence) and use one k for every source, as before it, for studies.
    #[arg(long)]
    pub(crate) no_incidence_scale: bool,
    /// Dirac sources of the order >= 3 term from a table or the networks: `camera` samples entry points around
    /// every camera segment with a density that follows J's fall-off (low noise; the default), `light` takes the
    /// entry points of the frame's light paths (the paper's method).
    #[arg(long, value_enum, default_value = "camera")]
    pub(crate) ms_sources: SourcesArg,
    /// Camera-driven entry samples per pixel and frame (--ms-sources camera).
    #[arg(long, default_value_t = 4)]
    pub(crate) entry_samples: usize,
    /// K, the light paths' bounces traced exactly before the table or the networks take over: the VRLs of
    /// segments 2..K give orders 3..K+1, and the K-th segment's start (a scattering vertex) is the dirac source of
    /// orders >= K+2, with its images about the nearest boundary. 1 (the default) is the paper's method; above 1
    /// the sources are the light paths' (--ms-sources camera does not apply), leakage through the boundary
    /// during the first K bounces is exact, and the VRLs add noise.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=msnet_render::MAX_EXACT_BOUNCES as i64))]
    pub(crate) exact_bounces: u32,
    /// How the fast method computes orders 1 and 2: `path` traces camera paths cut after two scatterings (low
    /// noise in optically thick media), `vrl` uses single scattering and Virtual Ray Lights (the paper's; better
    /// in optically thin media without planes), `auto` picks by the medium's optical size and the planes (sigma_t x
    /// mean chord >= 1, or any plane: path).
    #[arg(long, value_enum, default_value = "auto")]
    pub(crate) low_orders: LowOrdersArg,
    /// How the fast method computes the indirect term (light between the planes and the medium): `fast`, its own
    /// estimator with J for three or more scatterings after a plane; `path`, the path tracer's estimator
    /// restricted to that term (unbiased, no J); `auto` picks by the medium's transport optical size
    /// (sigma_t' x mean chord >= 20: fast).
    #[arg(long, value_enum, default_value = "auto")]
    pub(crate) indirect: IndirectArg,
    /// The share q in (0, 1] of the fast method's camera rays that take the indirect term in a frame, each
    /// weighted 1/q (unbiased: the term costs q times as much and is about 1/q times as noisy per frame).
    #[arg(long, default_value_t = 1.0)]
    pub(crate) indirect_rate: f64,
    /// Where each pixel's random draws come from: `sobol` (the default), the frame's point of an Owen-scrambled
    /// Sobol sequence (one scramble per pixel), a window of its dimensions per estimator (the camera ray's, order
    /// 3+'s entry samples, the indirect term's), which spreads the pixel jitter, the first distances and the
    /// entry points evenly over the frames; `independent`, a PCG stream per pixel and frame. Unbiased either way;
    /// with `sobol` the frames are not independent, so the variance files (and --block-stats) overstate the
    /// error of the mean: statistical comparisons that take their error from the frames' spread want
    /// `independent`.
    #[arg(long, value_enum, default_value = "sobol")]
    pub(crate) sampler: SamplerArg,
    /// The fast method's estimate of the light that leaves the medium and comes back to it without meeting a
    /// surface (across a torus's hole, between a blob's lobes): `on` gathers it at the camera walk's re-entries
    /// and at the entry points; `off` leaves it out (for comparisons). Only a mesh that is not convex sees itself;
    /// elsewhere the switch changes nothing and costs nothing.
    #[arg(long, value_enum, default_value = "on")]
    pub(crate) returning_light: Switch,
    /// Light samples through a dielectric sphere boundary: `on` connects each light to a point inside by its
    /// refracted path; `off` leaves the lights to the rays that leave the medium, as Mitsuba 3 does (for
    /// comparisons: a point light's light inside is then missing).
    #[arg(long, value_enum, default_value = "on")]
    pub(crate) refracted_light_samples: Switch,
    /// Write each term's per-frame sums over 4 x 4 image blocks into the sidecar ("blocks"), for the regression gate.
    #[arg(long)]
    pub(crate) block_stats: bool,
    /// Another render of the same scene (EXR): the relative RMSE of this image against it goes into the sidecar
    /// ("rel-rmse-vs-compare"), e.g. a decoded-network render against the full-table one.
    #[arg(long)]
    pub(crate) compare_to: Option<PathBuf>,
    /// A reference EXR: the relative RMSE of the image against it goes into the sidecar (DESIGN.md §7).
    #[arg(long)]
    pub(crate) reference: Option<PathBuf>,
    /// A second reference, rendered independently of --reference (another seed, same frames): the sidecar then
    /// also gives the errors against the truth without the references' noise ("noise-free": ½(E[(I − R₁)²] +
    /// E[(I − R₂)²]) − ½E[(R₁ − R₂)²]), each reference's own noise, and whether each figure is resolved (at
    /// least that noise). Needs --reference.
    #[arg(long, requires = "reference")]
    pub(crate) reference2: Option<PathBuf>,
}

pub(crate) fn parse_terms(text: &str) -> Result<Vec<Term>> {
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

/// Parse a per-channel flag: one value for every channel, or three comma-separated (R,G,B).
fn parse_three(flag: &str, text: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = text
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| {
            format!("{flag} {text:?}: expected a number or three comma-separated numbers")
        })?;
    match v.as_slice() {
        [a] => Ok([*a; 3]),
        [a, b, c] => Ok([*a, *b, *c]),
        _ => bail!(
            "{flag} {text:?}: expected one or three values, found {}",
            v.len()
        ),
    }
}

/// Parse `--boundary-k`: one value for every channel, or three.
pub(crate) fn parse_k(text: &str) -> Result<[f64; 3]> {
    let k = parse_three("--boundary-k", text)?;
    if let Some(bad) = k.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
        bail!("--boundary-k {text:?}: {bad} is not a finite non-negative number");
    }
    Ok(k)
}

/// What the renderer takes from the boundary calibration, read once: the model of --ms-boundary (k from
/// --boundary-k or the calibration, the tilt blend from --tilt-blend or the calibration), the depth profile of z_b
/// (--extrapolation-profile, else the calibration's; constant where it names none or there is none), and k per
/// incidence angle (the calibration's, unless --no-incidence-scale or --boundary-k, a k of the user's own; a
/// calibration fitted at other cosines is an error).
pub(crate) struct BoundarySettings {
    pub model: BoundaryModel,
    pub extrapolation: ExtrapolationProfile,
    pub incidence_scale: Option<[[f64; INCIDENCE_COSINES.len()]; 3]>,
}

pub(crate) fn boundary_settings(
    args: &Args,
    ms: &MsSource,
    ior: Option<f64>,
) -> Result<BoundarySettings> {
    let profile_flag = args.extrapolation_profile.map(|p| match p {
        ProfileArg::Milne => ExtrapolationProfile::Milne,
        ProfileArg::Constant => ExtrapolationProfile::Constant,
    });
    if args.ms_boundary == BoundaryArg::Infinite || !ms.is_precomputed() {
        return Ok(BoundarySettings {
            model: BoundaryModel::Infinite,
            extrapolation: profile_flag.unwrap_or(ExtrapolationProfile::Constant),
            incidence_scale: None,
        });
    }
    // Needed unless --boundary-k gives k; then it is read where present, for what the flags leave to it.
    let calibrated = match &args.boundary_k {
        Some(_) => calibration(args).ok(),
        None => Some(calibration(args)?),
    };
    let k = match &args.boundary_k {
        Some(text) => parse_k(text)?,
        None => calibrated.as_ref().map_or([0.0; 3], |c| c.k),
    };
    // Behind a dielectric boundary the calibration's factor on k for that index, else diffusion theory's A(n).
    let k = match (ior, &args.boundary_k) {
        (Some(n), None) => {
            let scale = match calibrated.as_ref().and_then(|c| c.dielectric.as_ref()) {
                Some(d) if d.ior == n => d.k_scale,
                other => {
                    let a = msnet_render::interface::diffusion_boundary_factor(n);
                    let why = match other {
                        Some(d) => format!("its calibration is for index {}", d.ior),
                        None => "its calibration has none".into(),
                    };
                    eprintln!(
                        "msnet-render: note: the table's boundary model behind the dielectric boundary (index {n}): {why}, so k is scaled by diffusion theory's A(n) = {a:.3} (measured 12 % dark on the thick dielectric sphere; msnet-precompute --scene with this scene calibrates it)"
                    );
                    [a; 3]
                }
            };
            std::array::from_fn(|c| k[c] * scale[c])
        }
        _ => k,
    };
    let blend = match &args.tilt_blend {
        Some(text) => {
            let b = parse_three("--tilt-blend", text)?;
            if let Some(bad) = b.iter().find(|x| !(0.0..=1.0).contains(*x)) {
                bail!("--tilt-blend {text:?}: {bad} is not in [0, 1]");
            }
            b
        }
        None => calibrated.as_ref().map_or([0.0; 3], |c| c.tilt_blend),
    };
    let model = match args.ms_boundary {
        BoundaryArg::TangentImage => BoundaryModel::TangentImage { k },
        BoundaryArg::TiltedImage => BoundaryModel::TiltedImage { k, blend },
        _ => BoundaryModel::Images { k, blend },
    };
    let extrapolation = match (
        profile_flag,
        calibrated
            .as_ref()
            .and_then(|c| c.extrapolation_profile.as_deref()),
    ) {
        (Some(p), _) => p,
        (None, None) => ExtrapolationProfile::Constant,
        (None, Some(name)) => ExtrapolationProfile::from_name(name).with_context(|| {
            format!("the calibration's extrapolation-profile {name:?} is not milne or constant")
        })?,
    };
    let incidence_scale = match &calibrated {
        Some(cal) if !args.no_incidence_scale && args.boundary_k.is_none() => {
            match (&cal.incidence_cosines, &cal.incidence_scale) {
                (Some(cosines), Some(scale)) => {
                    if *cosines != INCIDENCE_COSINES {
                        bail!(
                            "the calibration's incidence-cosines {cosines:?} are not this renderer's {INCIDENCE_COSINES:?}: rerun msnet-precompute (or pass --no-incidence-scale)"
                        );
                    }
                    Some(std::array::from_fn(|c| {
                        std::array::from_fn(|i| scale[c][i])
                    }))
                }
                _ => None,
            }
        }
        _ => None,
    };
    Ok(BoundarySettings {
        model,
        extrapolation,
        incidence_scale,
    })
}

/// The boundary calibration: from weights.json beside --weights for the networks (decoded or direct), from the
/// table's table.json for --ms table.
pub(crate) fn calibration(args: &Args) -> Result<BoundaryCalibrationRecord> {
    let rerun = "rerun msnet-precompute (and msnet-train) to calibrate it, pass --boundary-k, or use --ms-boundary infinite";
    match (args.ms, &args.weights, &args.table) {
        (MsArg::Decoded | MsArg::Network, Some(w), _) => {
            let path = w.with_file_name("weights.json");
            let meta = msnet_artifacts::sidecar::read_weights_meta(&path)
                .context("the weights' sidecar holds the boundary calibration")?;
            meta.boundary_calibration.with_context(|| {
                format!(
                    "{}: no boundary-calibration (written before it existed); {rerun}",
                    path.display()
                )
            })
        }
        (_, _, Some(t)) => {
            let path = table_dir(t).join(msnet_table::table::META_FILE);
            let meta = msnet_table::table::read_table_meta(&path)?;
            meta.boundary_calibration.with_context(|| {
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

/// Where J comes from, from the flags: nothing for the path tracer, or when no term needs J.
pub(crate) fn ms_source(args: &Args, method: Method, terms: &[Term]) -> Result<MsSource> {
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
pub(crate) fn render_config(
    args: &Args,
    scene: &RenderScene,
    method: Method,
    terms: &[Term],
    ms: &MsSource,
) -> Result<RenderConfig> {
    let boundary = boundary_settings(args, ms, scene.ior)?;
    Ok(RenderConfig {
        method,
        terms: terms.to_vec(),
        frames: args.spp().max(1),
        max_depth: match (method, args.max_depth) {
            (Method::PathTrace, Some(d)) if d >= 0 => Some(u32::try_from(d).unwrap_or(u32::MAX)),
            _ => None,
        },
        light_paths: args.light_paths.max(1),
        seed: args.seed,
        time_budget: args.time_budget,
        vrl_sampling: match args.vrl_sampling {
            VrlSamplingArg::Joint => VrlSampling::Joint,
            VrlSamplingArg::Uniform => VrlSampling::Uniform,
        },
        boundary: boundary.model,
        extrapolation: boundary.extrapolation,
        incidence_scale: boundary.incidence_scale,
        first_flight: match args.first_flight {
            FirstFlightArg::Exact => FirstFlight::Exact,
            FirstFlightArg::Infinite => FirstFlight::Infinite,
        },
        low_orders: match args.low_orders {
            LowOrdersArg::Auto => LowOrders::for_scene(scene),
            LowOrdersArg::Path => LowOrders::Path,
            LowOrdersArg::Vrl => LowOrders::Vrl,
        },
        exact_bounces: args.exact_bounces,
        indirect_rate: {
            let q = args.indirect_rate;
            if !(q > 0.0 && q <= 1.0) {
                bail!("--indirect-rate {q}: the share of camera rays must be in (0, 1]");
            }
            q
        },
        indirect: match args.indirect {
            IndirectArg::Auto => IndirectEstimator::for_scene(scene),
            IndirectArg::Fast => IndirectEstimator::Fast,
            IndirectArg::Path => IndirectEstimator::Path,
        },
        sources: match args.ms_sources {
            SourcesArg::Light => SourceSampling::LightPaths,
            SourcesArg::Camera => SourceSampling::Camera {
                samples: args.entry_samples.max(1),
            },
        },
        sequence: match args.sampler {
            SamplerArg::Independent => Sequence::Independent,
            SamplerArg::Sobol => Sequence::Sobol,
        },
        returning_light: args.returning_light == Switch::On,
        ..RenderConfig::default()
    })
}

/// The --sampler choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum SamplerArg {
    Independent,
    Sobol,
}

/// A feature on or off.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum Switch {
    On,
    Off,
}
