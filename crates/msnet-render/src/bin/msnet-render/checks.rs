//! What `msnet-render` checks before it renders or writes: outputs that would replace inputs, sizes the flags
//! and the scene imply, references, VRLs where they collapse, and a finite result.

use std::collections::BTreeMap;

use anyhow::{Result, bail};
use msnet_render::analysis::TermImages;
use msnet_render::{
    Accumulated, LowOrders, Method, MsSource, RenderConfig, RenderScene, TERMS, Term,
};
use msnet_table::table::table_dir;

use crate::args::*;
use crate::outputs::*;

/// Refuse an --out whose files (FILE.exr, FILE.json, FILE.png, FILE.TERM.exr, FILE.TERM.var.exr) would overwrite
/// an input: `--out scene.exr` would otherwise replace `scene.json` with the sidecar.
pub(crate) fn check_outputs_spare_inputs(args: &Args) -> Result<()> {
    if args.out().is_dir() {
        bail!(
            "--out {}: a folder; give the image's file name (FILE.exr)",
            args.out().display()
        );
    }
    let mut outputs = vec![
        args.out().clone(),
        args.out().with_extension("json"),
        args.out().with_extension("png"),
    ];
    for t in TERMS {
        outputs.push(term_path(args.out(), t));
        outputs.push(variance_path(args.out(), t));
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
    if let Some(r) = &args.reference2 {
        inputs.push(("--reference2", r.clone()));
        inputs.extend(TERMS.map(|t| ("--reference2 (a term image)", term_path(r, t))));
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
                args.out().display(),
                o.display()
            );
        }
    }
    Ok(())
}

/// Memory per pixel of a render: per-term sums and sums of squares, one frame's per-term values, the output
/// images (total, per-term means and variances), f64.
pub(crate) const BYTES_PER_PIXEL: f64 = 1024.0;

/// Memory per light path of a frame (a segment and its bookkeeping).
pub(crate) const BYTES_PER_LIGHT_PATH: f64 = 256.0;

/// Without --time-budget, pixels x frames x (1 + light paths x lights) beyond this is refused: days of work.
pub(crate) const MAX_WORK: f64 = 1e13;

/// Check what the scene's resolution and the size flags imply before anything is allocated or traced.
/// The boundary's interface against the method: the fast method takes it index-matched, so a dielectric one is
/// refused before anything is written; an index of exactly 1 is index-matched, and said so.
pub(crate) fn check_interface(
    args: &Args,
    loaded: &msnet_artifacts::scene::LoadedScene,
    method: Method,
) -> Result<()> {
    use msnet_artifacts::scene::Interface;
    if loaded.scene.medium.interface == Interface::Dielectric(1.0) {
        eprintln!(
            "msnet-render: note: {}: medium.interface has index 1: rendered index-matched",
            args.scene.display()
        );
    }
    // Behind a dielectric boundary the fast method takes orders 1-2 and the indirect term from the path tracer's
    // walk and order >= 3 from camera-driven entry points; the light-path estimators do not refract.
    if let (Method::Fast, Some(ior)) = (method, loaded.dielectric_ior()) {
        let light_paths = [
            (args.ms == MsArg::Vrl, "--ms vrl"),
            (args.ms_sources == SourcesArg::Light, "--ms-sources light"),
            (args.exact_bounces > 1, "--exact-bounces above 1"),
            (args.low_orders == LowOrdersArg::Vrl, "--low-orders vrl"),
            (args.indirect == IndirectArg::Fast, "--indirect fast"),
        ];
        if let Some((_, flag)) = light_paths.iter().find(|(set, _)| *set) {
            bail!(
                "{}: {flag} traces light paths, which do not refract; behind a dielectric boundary (index {ior}) \
                 the fast method takes camera paths and camera-driven entry points (the defaults)",
                args.scene.display()
            );
        }
    }
    Ok(())
}

pub(crate) fn check_sizes(args: &Args, width: usize, height: usize, lights: usize) -> Result<()> {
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
    let work = pixels * args.spp().max(1) as f64 * per_pixel;
    if args.time_budget.is_none() && !(work <= MAX_WORK) {
        bail!(
            "{width}x{height} pixels x --spp {} x (1 + --light-paths {} x {lights} lights + --entry-samples {}) = {work:.2e} samples, more than the limit {MAX_WORK:.0e} (days); lower them or give --time-budget",
            args.spp(),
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
pub(crate) const VRL_OPTICAL_SIZE_LIMIT: f64 = 200.0;

/// Warn where the configuration makes VRLs carry orders in a medium too dense for them.
pub(crate) fn warn_where_vrls_collapse(scene: &RenderScene, config: &RenderConfig, ms: &MsSource) {
    let optical = scene.mean_sigma_t() * scene.mean_chord;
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

/// Albedo above which a medium counts as non-absorbing for [`warn_where_order3_is_unreliable`].
pub(crate) const NEAR_LOSSLESS_ALBEDO: f64 = 0.999;
/// Optical size (σ̄t × mean chord) above which a near-lossless medium's order ≥ 3 term is unreliable.
pub(crate) const NEAR_LOSSLESS_OPTICAL_SIZE: f64 = 50.0;

/// Warn where order ≥ 3 from a table or the networks is known to be unreliable: a medium that hardly absorbs and
/// is many mean free paths across. There J falls off like 1/r and the image model subtracts two nearly equal
/// fields, so its result follows the table's noise. Measured on an albedo-1 sphere of 100 mfp radius, 16²
/// (`docs/measurements/albedo1.sh`): the image model at 0.83, 0.91, 1.05 and 1.43 of the path tracer for four
/// tables of 2 000–8 000 photons, at 0.968 and 0.982 for two tables of 20 000 (32 × 50 × 16 × 8, seeds 1 and 2;
/// path tracer 150 s); at 30 mfp radius, 64², 0.986 (20 000 photons). The paper's infinite model at 46× (456× at
/// 1 000 mfp).
pub(crate) fn warn_where_order3_is_unreliable(
    scene: &RenderScene,
    config: &RenderConfig,
    ms: &MsSource,
) {
    if config.method != Method::Fast
        || !ms.is_precomputed()
        || !config.terms.contains(&Term::Order3Plus)
    {
        return;
    }
    let albedo = (0..3)
        .map(|c| scene.sigma_s[c] / scene.sigma_t[c])
        .filter(|a| a.is_finite())
        .fold(0.0, f64::max);
    let optical = scene.mean_sigma_t() * scene.mean_chord;
    if albedo > NEAR_LOSSLESS_ALBEDO && optical > NEAR_LOSSLESS_OPTICAL_SIZE {
        let model = if config.boundary.k().is_some() {
            "the image model subtracts two nearly equal fields there, so the term follows the table's noise (on an albedo-1 sphere 100 mfp in radius: 0.83-1.43 of the path tracer across four tables of 2 000-8 000 photons, 0.97-0.98 with 20 000; use at least that many)"
        } else {
            "the infinite model keeps all of that light in the medium (measured 46x the path tracer's at 100 mfp radius, 456x at 1000)"
        };
        eprintln!(
            "msnet-render: warning: order >= 3 in a medium of albedo {albedo:.5} that is {optical:.3e} mfp across (mean sigma_t x mean chord, above {NEAR_LOSSLESS_OPTICAL_SIZE} at albedo above {NEAR_LOSSLESS_ALBEDO}) is unreliable: {model}; the path tracer (--method pt) is the reference"
        );
    }
}

/// Whether two paths name one file (as given, or once resolved).
fn same(a: &std::path::Path, b: &std::path::Path) -> bool {
    a == b || matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
}

/// The images a render is compared against, read and checked before the render (so a bad one fails before
/// any output is replaced).
pub(crate) struct References {
    /// --reference and the reference's own images of this render's terms (where it wrote them).
    pub(crate) reference: Option<(Vec<f64>, TermImages)>,
    /// --reference2, the same way.
    pub(crate) reference2: Option<(Vec<f64>, TermImages)>,
    pub(crate) compare_to: Option<Vec<f64>>,
}

pub(crate) fn read_references(
    args: &Args,
    terms: &[Term],
    w: usize,
    h: usize,
) -> Result<References> {
    let read = |p: &std::path::Path| msnet_render::image::read_exr_sized(p, w, h);
    // A relative error needs a reference with light in it: an all-zero one has none to be relative to.
    let read_lit = |flag: &str, p: &std::path::Path| -> Result<Vec<f64>> {
        let data = read(p)?;
        if !data.iter().any(|&v| v > 0.0) {
            bail!(
                "{flag} {}: every pixel is zero, so there is no relative error to measure against it",
                p.display()
            );
        }
        Ok(data)
    };
    let with_terms = |flag: &str, r: &std::path::Path| -> Result<(Vec<f64>, TermImages)> {
        let data = read_lit(flag, r)?;
        let mut ref_terms = BTreeMap::new();
        for &t in terms {
            let ref_term = term_path(r, t);
            if ref_term.exists() {
                ref_terms.insert(t, read(&ref_term)?);
            }
        }
        Ok((data, ref_terms))
    };
    if let (Some(a), Some(b)) = (&args.reference, &args.reference2)
        && same(a, b)
    {
        bail!(
            "--reference2 {}: the same file as --reference; the noise-free error needs two independently rendered references (another --seed)",
            b.display()
        );
    }
    let reference = args
        .reference
        .as_deref()
        .map(|r| with_terms("--reference", r))
        .transpose()?;
    let reference2 = args
        .reference2
        .as_deref()
        .map(|r| with_terms("--reference2", r))
        .transpose()?;
    if let (Some((a, _)), Some((b, _))) = (&reference, &reference2)
        && a == b
    {
        bail!(
            "--reference2: its image is identical to --reference's, so it is not an independent reference (render it with another --seed)",
        );
    }
    let compare_to = args
        .compare_to
        .as_deref()
        .map(|c| read_lit("--compare-to", c))
        .transpose()?;
    Ok(References {
        reference,
        reference2,
        compare_to,
    })
}

/// A render is finite or it is an error: never an image of NaN or infinity with exit 0, nor one whose values (or
/// per-pixel variances) overflow the EXR's 32-bit floats into infinity.
pub(crate) fn check_finite(acc: &Accumulated, terms: &[Term]) -> Result<()> {
    let fits = |v: f64| v.is_finite() && v.abs() <= f64::from(f32::MAX);
    for &t in terms {
        let variance = acc.variance_of_mean(t);
        for (what, image) in [("term", Some(acc.mean(t))), ("term's variance", variance)] {
            let Some(image) = image else { continue };
            if let Some(k) = image.iter().position(|&v| !fits(v)) {
                bail!(
                    "the {} {what} is {:e} at pixel ({}, {}), not a finite 32-bit float; nothing was written",
                    t.name(),
                    image[k],
                    (k / 3) % acc.width,
                    (k / 3) / acc.width
                );
            }
        }
    }
    Ok(())
}
