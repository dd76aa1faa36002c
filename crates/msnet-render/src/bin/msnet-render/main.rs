//! `msnet-render`: an image of a scene (DESIGN.md §6, §10). `args` turns the flags into the library's types,
//! `checks` refuses what cannot work before anything is written, `outputs` writes the render as one file set.

mod args;
mod checks;
mod outputs;

use std::path::PathBuf;

use anyhow::Result;
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use msnet_artifacts::scene::load_scene;
use msnet_artifacts::sidecar::{ImageMeta, image_meta_path};
use msnet_artifacts::{code_version, json_bytes, report};
use msnet_render::analysis::{Reference, compare};
use msnet_render::image::{encode_exr, encode_png};
use msnet_render::{Method, MsSource, RenderScene, SourceSampling, TERMS, Term, render};

use args::*;
use checks::*;
use outputs::*;

fn main() {
    if let Err(e) = run(Args::parse()) {
        eprintln!("msnet-render: error: {}", report(e.as_ref()));
        std::process::exit(1);
    }
}

fn run(mut args: Args) -> Result<()> {
    if let Some(xml) = &args.export_mitsuba {
        return export_mitsuba(&args, xml);
    }
    check_outputs_spare_inputs(&args)?;
    let loaded = load_scene(&args.scene)?;
    note_mitsuba_defaults(&args, &loaded, args.method == MethodArg::Pt);
    if args.spp.is_none() {
        args.spp = loaded.defaults.frames.map(|n| n as usize);
    }
    if args.max_depth.is_none() {
        args.max_depth = loaded.defaults.max_depth;
    }
    let (width, height) = (
        loaded.scene.camera.width as usize,
        loaded.scene.camera.height as usize,
    );
    check_sizes(&args, width, height, loaded.scene.lights.len())?;
    let mut scene = RenderScene::new(&loaded);
    scene.refracted_light_samples = args.refracted_light_samples == Switch::On;
    let method = match args.method {
        MethodArg::Pt => Method::PathTrace,
        MethodArg::Vrl => Method::Fast,
    };
    check_interface(&args, &loaded, method)?;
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
    warn_where_order3_is_unreliable(&scene, &config, &ms);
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
        vec![(args.out().clone(), encode_exr(args.out(), w, h, &total)?)];
    let png = args.out().with_extension("png");
    outputs.push((png.clone(), encode_png(&png, w, h, &total)?));
    let term_info = term_outputs(&args, &acc, &terms, fast, &mut outputs)?;
    let comparison = references.reference.as_ref().map(|(image, ref_terms)| {
        let second = references
            .reference2
            .as_ref()
            .map(|(image, terms)| Reference { image, terms });
        let first = Reference {
            image,
            terms: ref_terms,
        };
        compare(&scene, &acc, &total, &terms, &first, second.as_ref())
    });
    let rel_rmse_vs_compare = references
        .compare_to
        .and_then(|c| msnet_render::image::relative_rmse(&total, &c));
    let sidecar = ImageMeta {
        format_version: msnet_artifacts::sidecar::FORMAT_VERSION,
        method: format!("{:?}", args.method).to_lowercase(),
        ms: format!("{:?}", args.ms).to_lowercase(),
        ms_boundary: fast.then(|| config.boundary.name().to_string()),
        boundary_k: config.boundary.k(),
        tilt_blend: config
            .boundary
            .k()
            .map(|_| config.boundary.blend())
            .filter(|b| *b != [0.0; 3]),
        first_flight: config
            .boundary
            .k()
            .map(|_| format!("{:?}", config.first_flight).to_lowercase()),
        extrapolation_profile: config
            .boundary
            .k()
            .map(|_| config.extrapolation.name().to_string()),
        incidence_scaled: config
            .boundary
            .k()
            .map(|_| config.incidence_scale.is_some()),
        low_orders: fast.then(|| format!("{:?}", config.low_orders).to_lowercase()),
        indirect: (fast && config.terms.contains(&Term::Indirect) && !scene.planes.is_empty())
            .then(|| format!("{:?}", config.indirect).to_lowercase()),
        exact_bounces: (fast && ms.is_precomputed() && config.exact_bounces > 1)
            .then_some(config.exact_bounces),
        ms_sources: (fast && ms.is_precomputed()).then(|| match config.sources_for(&scene) {
            SourceSampling::LightPaths => "light".to_string(),
            SourceSampling::Camera { samples } => format!("camera x{samples}"),
        }),
        sampler: (config.sequence == msnet_render::sampler::Sequence::Sobol)
            .then(|| "sobol".to_string()),
        returning_light: (fast && ms.is_precomputed() && scene.self_visible).then(|| {
            msnet_render::integrator::returning::gathers_returning_light(&scene, &ms, &config)
        }),
        width: w,
        height: h,
        frames: acc.frames,
        light_paths_per_light: config.light_paths,
        seed: args.seed,
        wall_time_s: acc.wall_time_s,
        frame_wall_time_s: fast.then_some(acc.frame_seconds),
        terms: term_info,
        rel_rmse: comparison.as_ref().and_then(|c| c.rel_rmse),
        rel_rmse_same_terms: comparison.as_ref().and_then(|c| c.rel_rmse_same_terms),
        rel_rmse_per_term: comparison.as_ref().map(|c| c.per_term.clone()),
        noise_free: comparison.as_ref().and_then(|c| c.noise_free.clone()),
        regions: comparison.map(|c| c.regions),
        rel_rmse_vs_compare,
        inputs: input_records(&args, &loaded.hash)?,
        code_version: code_version().to_string(),
    };
    let meta_path = image_meta_path(args.out());
    outputs.push((meta_path.clone(), json_bytes(&meta_path, &sidecar)?));
    write_outputs(args.out(), &outputs)?;
    println!(
        "msnet-render: {} frames of {w}x{h} in {:.2} s -> {}",
        acc.frames,
        acc.wall_time_s,
        args.out().display()
    );
    Ok(())
}
