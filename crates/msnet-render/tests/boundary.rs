//! The boundary-aware order ≥ 3 term (`--ms-boundary`, `--ms-sources`): the camera-driven and light-driven
//! estimators of the same model agree within their noise (two unbiased estimators of one integral); the table,
//! decoded and network sources apply the same model; and the calibrated image model reproduces the path tracer's
//! order ≥ 3 light in optically thick objects within the accuracy the issue sets for it (±15 % per channel,
//! ±25 % per region), where the paper's infinite-medium model is several times too bright.

mod common;

use msnet_artifacts::scene::Boundary;
use msnet_render::{
    Accumulated, BoundaryModel, Method, MsSource, RenderConfig, RenderScene, SourceSampling, Term,
    render,
};
use msnet_table::Table;
use msnet_table::boundary::{Canonical, ExtrapolationProfile, calibrate_for_table};
use msnet_table::grid::Grid;
use msnet_table::precompute::{PrecomputeConfig, precompute};

/// A fixture scene at `size` × `size` pixels, for rendering and with its medium.
fn fixture(name: &str, size: u32) -> (RenderScene, msnet_artifacts::scene::LoadedScene) {
    let loaded = common::fixture(name, size);
    (RenderScene::new(&loaded), loaded)
}

/// The scene's table as msnet-precompute makes it (extent = the medium's diameter in mfp, walks ended beyond it)
/// on a small grid, and its boundary calibration as msnet-precompute makes it (on a sphere, the sphere's: k and
/// the tilt blend; on a mesh, those of the sphere of its mean chord; on a box, the half-space's k; both with the Milne depth profile, which [`order3`] renders
/// with), as the default image model.
fn table_for(loaded: &msnet_artifacts::scene::LoadedScene, photons: u64) -> (Table, BoundaryModel) {
    let albedo = loaded.medium.albedo().0;
    let g = loaded.medium.g().0;
    let sigma_t = loaded.medium.sigma_t();
    let diameter = loaded.filled().diameter();
    let extent: [f64; 3] = std::array::from_fn(|c| diameter * sigma_t[c]);
    let config = PrecomputeConfig {
        albedo,
        g,
        grids: extent.map(|e| Grid::warped(e, -e, e, [32, 50, 16, 8])),
        kill_radius: extent.map(Some),
        photons,
        seed: 3,
    };
    let table = precompute(&config, &|_| {}).unwrap().table;
    let cases = std::array::from_fn(|c| match loaded.scene.medium.boundary {
        Boundary::Sphere { radius, .. } => Canonical::Sphere {
            radius: radius * sigma_t[c],
        },
        Boundary::Mesh { .. } => Canonical::Sphere {
            radius: 0.75 * loaded.filled().mean_chord() * sigma_t[c],
        },
        Boundary::Box { .. } => Canonical::HalfSpace {
            kill_radius: config.kill_radius[c],
        },
    });
    let cal = calibrate_for_table(
        &table,
        albedo,
        g,
        cases,
        (40_000, 5),
        ExtrapolationProfile::Milne,
    )
    .unwrap();
    let (k, blend) = (cal.each_ref().map(|c| c.k), cal.each_ref().map(|c| c.blend));
    (table, BoundaryModel::Images { k, blend })
}

fn order3(
    s: &RenderScene,
    ms: &MsSource,
    boundary: BoundaryModel,
    sources: SourceSampling,
    frames: usize,
    seed: u64,
) -> Accumulated {
    let config = RenderConfig {
        method: Method::Fast,
        terms: vec![Term::Order3Plus],
        frames,
        seed,
        boundary,
        sources,
        extrapolation: ExtrapolationProfile::Milne,
        ..RenderConfig::default()
    };
    render(s, ms, &config, &|_| {})
}

fn path_traced_order3(s: &RenderScene, frames: usize) -> Accumulated {
    let config = RenderConfig {
        method: Method::PathTrace,
        terms: vec![Term::Order3Plus],
        frames,
        seed: 77,
        ..RenderConfig::default()
    };
    render(s, &MsSource::None, &config, &|_| {})
}

/// Per channel, the mean of the order ≥ 3 image and its standard error, from the per-pixel variances: valid for
/// estimators whose pixels are independent (the path tracer, and the camera-driven sources, which share no light
/// paths between pixels).
fn channel_means(a: &Accumulated) -> [(f64, f64); 3] {
    term_channel_means(a, Term::Order3Plus)
}

/// [`channel_means`] of any term.
fn term_channel_means(a: &Accumulated, term: Term) -> [(f64, f64); 3] {
    let n = (a.width * a.height) as f64;
    let mean = a.mean(term);
    let var = a.variance_of_mean(term).expect("two frames or more");
    std::array::from_fn(|c| {
        let m = mean.iter().skip(c).step_by(3).sum::<f64>() / n;
        let v = var.iter().skip(c).step_by(3).sum::<f64>() / (n * n);
        (m, v.sqrt())
    })
}

/// The ratio of two channel means and its standard error (first order).
fn ratio((a, ea): (f64, f64), (b, eb): (f64, f64)) -> (f64, f64) {
    let r = a / b;
    (r, r * ((ea / a).powi(2) + (eb / b).powi(2)).sqrt())
}

#[test]
fn camera_and_light_driven_sources_agree_for_every_boundary_model() {
    for name in ["milk-sphere", "forward-box"] {
        let (s, loaded) = fixture(name, 16);
        let (table, images) = table_for(&loaded, 20_000);
        let (k, blend) = (images.k().unwrap(), images.blend());
        let ms = MsSource::Table(Box::new(table));
        for model in [
            BoundaryModel::Infinite,
            BoundaryModel::TangentImage { k },
            BoundaryModel::TiltedImage { k, blend },
            images,
        ] {
            let light = order3(&s, &ms, model, SourceSampling::LightPaths, 96, 11);
            let camera = order3(
                &s,
                &ms,
                model,
                SourceSampling::Camera { samples: 4 },
                96,
                12,
            );
            let (a, b, sigma) = common::image_sums(&light, &camera, Term::Order3Plus);
            println!(
                "{name}, {}: light-driven {a:.5}, camera-driven {b:.5} ± {sigma:.5} (z = {:+.2})",
                model.name(),
                (b - a) / sigma
            );
            assert!(
                (a - b).abs() < 4.0 * sigma,
                "{name}, {}: {a} vs {b} ± {sigma}",
                model.name()
            );
        }
    }
}

/// Objects below or near the thick limit (the 1 mm milk sphere, σt′ × diameter 5–7.6; the forward-scattering
/// box, g = 0.9, under one transport mean free path thick): the image model at least halves the infinite
/// model's |log(ratio)| to the path tracer, per channel (issue 12's limit for them).
#[test]
fn the_image_model_at_least_halves_the_infinite_models_error_in_small_and_forward_scattering_objects()
 {
    for name in ["milk-sphere", "forward-box"] {
        let cmp = Comparison::new(name, 16, 31);
        for (c, (r, e, ri)) in cmp.channel_ratios().into_iter().enumerate() {
            println!("{name} channel {c}: image model {r:.3} ± {e:.3}, infinite model {ri:.3}");
            assert!(
                r.ln().abs() <= 0.5 * ri.ln().abs() + 3.0 * e / r,
                "{name} channel {c}: |ln {r}| is not half of |ln {ri}|"
            );
        }
    }
}

/// A fixture rendered at `size` × `size` by the path tracer (order 3+), the default image model and the infinite
/// model (both with camera-driven sources), from a table computed and calibrated for it.
struct Comparison {
    scene: RenderScene,
    pt: Accumulated,
    images: Accumulated,
    infinite: Accumulated,
}

impl Comparison {
    fn new(name: &str, size: u32, seed: u64) -> Self {
        let (scene, loaded) = fixture(name, size);
        let (table, images) = table_for(&loaded, 40_000);
        println!(
            "{name}: calibrated k = {:.3?}, tilt blend {:.3?}",
            images.k().unwrap(),
            images.blend()
        );
        let ms = MsSource::Table(Box::new(table));
        let camera = SourceSampling::Camera { samples: 4 };
        Self {
            pt: path_traced_order3(&scene, 1024),
            images: order3(&scene, &ms, images, camera, 256, seed),
            infinite: order3(&scene, &ms, BoundaryModel::Infinite, camera, 128, seed + 1),
            scene,
        }
    }

    /// Per channel: (image model / path tracer, its standard error, infinite model / path tracer).
    fn channel_ratios(&self) -> [(f64, f64, f64); 3] {
        let (p, f, i) = (
            channel_means(&self.pt),
            channel_means(&self.images),
            channel_means(&self.infinite),
        );
        std::array::from_fn(|c| {
            let (r, e) = ratio(f[c], p[c]);
            (r, e, ratio(i[c], p[c]).0)
        })
    }
}

/// The mean of the order ≥ 3 term over a region's pixels, fast / path-traced.
fn region_ratio(
    s: &RenderScene,
    fast: &Accumulated,
    pt: &Accumulated,
    region: msnet_render::regions::Region,
) -> f64 {
    use msnet_render::regions::{region_masks, region_mean};
    let masks = region_masks(s);
    let (_, mask) = masks
        .iter()
        .find(|(r, _)| *r == region)
        .expect("the region");
    region_mean(&fast.mean(Term::Order3Plus), mask).0
        / region_mean(&pt.mean(Term::Order3Plus), mask).0
}

/// Thick objects (σt′ × diameter ≥ 5): the calibrated image model (the default: the tilted image on the sphere,
/// with the sphere's calibration of k and the tilt blend; face and edge images on the box) within ±15 % of the
/// path tracer per channel and ±25 % per region (the limits of issue 12), plus three standard errors of the
/// comparison (per region: a 5 % allowance for the regions' noise); the paper's infinite model is far outside
/// them (which makes the test able to fail). The 1 mm milk sphere (σt′ × diameter 5.1–7.6) failed them with the
/// half-space calibration (+16 %, silhouette +27 %).
#[test]
fn the_calibrated_image_model_matches_the_path_tracer_in_thick_objects() {
    use msnet_render::regions::Region;
    for name in ["thick-sphere", "thick-box", "milk-sphere"] {
        let cmp = Comparison::new(name, 24, 21);
        for (c, (r, e, ri)) in cmp.channel_ratios().into_iter().enumerate() {
            println!(
                "  channel {c}: image model / path tracer = {r:.3} ± {e:.3}; infinite model {ri:.2}"
            );
            assert!(
                (r - 1.0).abs() < 0.15 + 3.0 * e,
                "{name} channel {c}: {r} ± {e}"
            );
            assert!(
                ri > 2.0,
                "{name} channel {c}: the infinite model should be far too bright ({ri})"
            );
        }
        for region in [Region::Interior, Region::Silhouette] {
            let r = region_ratio(&cmp.scene, &cmp.images, &cmp.pt, region);
            println!("  {}: {r:.3}", region.name());
            assert!(
                (r - 1.0).abs() < 0.25 + 0.05,
                "{name} {}: {r}",
                region.name()
            );
        }
    }
}

/// The table, decoded and network sources apply the same boundary model: a constant network and its decoded table
/// give the same image under the image model with camera-driven sources (J_real − J_image vanishes where both are
/// inside the grid, and the image is taken as zero outside it, for the table as for the networks).
#[test]
fn decoded_and_network_sources_apply_the_same_boundary_model() {
    let (s, _) = fixture("milk-sphere", 12);
    let g = Grid::warped(6.0, -6.0, 6.0, [16, 24, 8, 4]);
    let model = common::networks_on(&g, 0.0, 1);
    let decoded = MsSource::Table(Box::new(msnet_weights::decode_to_table(
        &model,
        &[g.clone(), g.clone(), g],
    )));
    let direct = MsSource::Network(Box::new(model));
    let k = [0.6; 3];
    for (sources, model) in [
        (
            SourceSampling::LightPaths,
            BoundaryModel::TiltedImage { k, blend: [0.0; 3] },
        ),
        (
            SourceSampling::Camera { samples: 4 },
            BoundaryModel::Images { k, blend: [0.0; 3] },
        ),
    ] {
        let a = order3(&s, &decoded, model, sources, 4, 3).mean(Term::Order3Plus);
        let b = order3(&s, &direct, model, sources, 4, 3).mean(Term::Order3Plus);
        assert!(
            b.iter().sum::<f64>() > 0.0,
            "{sources:?}: the grid should not cover every image"
        );
        // Equal up to rounding: J_real − J_image of a constant field is exactly 0 for the network and a few ulps
        // of J for the table's interpolation weights.
        let scale = b.iter().cloned().fold(0.0, f64::max);
        for (x, y) in a.iter().zip(&b) {
            assert!(
                (x - y).abs() <= 1e-9 * scale,
                "{sources:?}: decoded {x} vs network {y}"
            );
        }
    }
}

/// The fast method's indirect term with J (the default: image model, camera-driven sources) on the fixtures with a
/// floor: its part that scatters three times or more after leaving the floor carries the order ≥ 3 model's bias,
/// so it is held to the same ±15 % per channel as order 3+ in thick objects, plus three standard errors.
#[test]
fn the_fast_indirect_term_with_the_table_matches_the_path_tracer_on_a_floor() {
    for name in ["thick-sphere", "milk-sphere"] {
        let (scene, loaded) = fixture(name, 16);
        let (table, images) = table_for(&loaded, 40_000);
        let ms = MsSource::Table(Box::new(table));
        let render_indirect = |method, ms: &MsSource, frames, seed| {
            let config = RenderConfig {
                method,
                terms: vec![Term::Indirect],
                frames,
                seed,
                boundary: images,
                sources: SourceSampling::Camera { samples: 4 },
                extrapolation: ExtrapolationProfile::Milne,
                low_orders: msnet_render::LowOrders::for_scene(&scene),
                ..RenderConfig::default()
            };
            render(&scene, ms, &config, &|_| {})
        };
        let pt = render_indirect(Method::PathTrace, &MsSource::None, 1024, 41);
        let fast = render_indirect(Method::Fast, &ms, 128, 42);
        let (p, f) = (
            term_channel_means(&pt, Term::Indirect),
            term_channel_means(&fast, Term::Indirect),
        );
        for c in 0..3 {
            let (r, e) = ratio(f[c], p[c]);
            println!("{name} indirect, channel {c}: fast / path tracer = {r:.3} ± {e:.3}");
            assert!(
                (r - 1.0).abs() < 0.15 + 3.0 * e,
                "{name} channel {c}: {r} ± {e}"
            );
        }
    }
}

/// Issue 13's limit for the 1 mm milk sphere on its floor: the fast method's whole image (every term, defaults
/// but for the image size) within 10 % of the path tracer's per channel, plus three standard errors. The terms of
/// one path are correlated, so the standard error of their sum is bounded by the sum of theirs (Cauchy–Schwarz).
#[test]
fn the_fast_methods_whole_image_of_the_milk_sphere_is_within_ten_percent() {
    let (scene, loaded) = fixture("milk-sphere", 16);
    let (table, images) = table_for(&loaded, 40_000);
    let ms = MsSource::Table(Box::new(table));
    let whole = |method, ms: &MsSource, frames, seed| {
        let config = RenderConfig {
            method,
            terms: msnet_render::TERMS.to_vec(),
            frames,
            seed,
            boundary: images,
            sources: SourceSampling::Camera { samples: 4 },
            extrapolation: ExtrapolationProfile::Milne,
            low_orders: msnet_render::LowOrders::for_scene(&scene),
            ..RenderConfig::default()
        };
        let a = render(&scene, ms, &config, &|_| {});
        let per_term: Vec<[(f64, f64); 3]> = msnet_render::TERMS
            .iter()
            .map(|&t| term_channel_means(&a, t))
            .collect();
        let channel: [(f64, f64); 3] = std::array::from_fn(|c| {
            per_term
                .iter()
                .fold((0.0, 0.0), |(m, e), t| (m + t[c].0, e + t[c].1))
        });
        channel
    };
    let pt = whole(Method::PathTrace, &MsSource::None, 1024, 51);
    let fast = whole(Method::Fast, &ms, 128, 52);
    for c in 0..3 {
        let (r, e) = ratio(fast[c], pt[c]);
        println!("milk sphere whole image, channel {c}: fast / path tracer = {r:.3} ± {e:.3}");
        assert!((r - 1.0).abs() < 0.10 + 3.0 * e, "channel {c}: {r} ± {e}");
    }
}

/// The fast method's order 3+ on the unit sphere as 8 192 triangles is the analytic sphere's, within the two
/// renders' standard errors, with the same table and image model: camera-driven entry points drawn from every
/// crossing of the mesh's probe lines, and the light paths' entry points (one path per interval of a ray).
#[test]
fn the_fast_method_renders_the_tessellated_sphere_as_the_analytic_sphere() {
    let (analytic, loaded) = fixture("milk-sphere", 12);
    let (mesh, _) = fixture("mesh-sphere", 12);
    let (table, images) = table_for(&loaded, 20_000);
    let ms = MsSource::Table(Box::new(table));
    for (sources, frames) in [
        (SourceSampling::Camera { samples: 4 }, 400),
        (SourceSampling::LightPaths, 256),
    ] {
        let a = order3(&analytic, &ms, images, sources, frames, 21);
        let b = order3(&mesh, &ms, images, sources, frames, 22);
        // Light paths are shared by a frame's pixels: the image sum's error from the frames' spread.
        let (sa, sb, se) = common::image_sums(&a, &b, Term::Order3Plus);
        let z = (sa - sb) / se;
        println!("{sources:?}: analytic {sa:.4}, mesh {sb:.4}, z = {z:+.2}");
        assert!(
            z.abs() < 4.0,
            "{sources:?}: the mesh is {z:.2} standard errors off"
        );
        // Sensitive to a difference of 12 % (4 standard errors of at most 3 %).
        assert!(
            se < 0.03 * sa,
            "{sources:?}: standard error {se:.4} of {sa:.4}"
        );
    }
}
