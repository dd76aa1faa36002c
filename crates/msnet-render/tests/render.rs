//! The fast method's terms against the path tracer's, split by order (per-pixel z-tests with both estimates'
//! noise), and order ≥ 3 from a table where the infinite-medium approximation holds. The tests against exact
//! references are in `exact.rs`, the boundary model's in `boundary.rs`, the extreme cases of DESIGN.md §8 in
//! `extreme.rs`.

mod common;

use common::{FLOOR, POINT, medium, run, scene};

use glam::DVec3;
use msnet_artifacts::scene::parse_scene;
use msnet_render::{Accumulated, Method, MsSource, RenderConfig, RenderScene, Term, render};
use msnet_table::grid::Grid;
use msnet_table::precompute::{PrecomputeConfig, precompute};

/// Per-pixel z-scores between two estimates of the same term, each with its own variance of the mean.
fn z_test(a: &Accumulated, b: &Accumulated, term: Term, label: &str) {
    let (ma, va, mb, vb) = (
        a.mean(term),
        a.variance_of_mean(term).expect("two frames or more"),
        b.mean(term),
        b.variance_of_mean(term).expect("two frames or more"),
    );
    // Pixels where either estimate saw no sample with signal have no variance estimate (a rare event: e.g. a
    // grazing ray the path tracer never scattered on) and are left to the image-sum test below.
    let mut z = Vec::new();
    for k in 0..ma.len() {
        if va[k] > 0.0 && vb[k] > 0.0 {
            z.push((ma[k] - mb[k]) / (va[k] + vb[k]).sqrt());
        }
    }
    assert!(
        z.len() > 100,
        "{label}: only {} pixels with signal",
        z.len()
    );
    let mean_abs = z.iter().map(|v| v.abs()).sum::<f64>() / z.len() as f64;
    let mean_z = z.iter().sum::<f64>() / z.len() as f64;
    let above4 = z.iter().filter(|v| v.abs() > 4.0).count();
    let (sa, sb, ss) = common::image_sums(a, b, term);
    println!(
        "{label}: {} pixel-channels, mean z {mean_z:+.3}, mean |z| {mean_abs:.3}, |z| > 4: {above4}; image sums {sa:.5} vs {sb:.5} ± {ss:.5} (z = {:+.2})",
        z.len(),
        (sa - sb) / ss
    );
    // A bias shows in the image sum; its error comes from the spread of whole frames, because the pixels of one
    // frame share their light paths and are correlated. Standard normal per pixel: mean |z| = 0.80.
    assert!(
        (sa - sb).abs() < 4.0 * ss,
        "{label}: image sums differ by {:.2} standard errors",
        (sa - sb) / ss
    );
    assert!(
        (0.6..1.1).contains(&mean_abs),
        "{label}: mean |z| {mean_abs}"
    );
    assert!(
        (above4 as f64) < 0.01 * z.len() as f64 + 2.0,
        "{label}: {above4} outliers"
    );
}

/// Render `term` with the path tracer and the fast method (frames, seeds given) and z-test them.
fn compare_with_path_tracer(
    s: &RenderScene,
    term: Term,
    frames: [usize; 2],
    seeds: [u64; 2],
    label: &str,
) {
    let pt = run(
        s,
        Method::PathTrace,
        &[term],
        frames[0],
        &MsSource::None,
        seeds[0],
    );
    let fast = run(
        s,
        Method::Fast,
        &[term],
        frames[1],
        &MsSource::None,
        seeds[1],
    );
    z_test(&pt, &fast, term, label);
}

#[test]
fn single_scattering_matches_the_path_tracer_order_1() {
    for g in [0.0, 0.8] {
        let s = scene(&medium(g), POINT, FLOOR, 24);
        compare_with_path_tracer(
            &s,
            Term::Order1,
            [512, 128],
            [1, 2],
            &format!("order 1, g = {g}"),
        );
    }
}

#[test]
fn vrls_match_the_path_tracer_order_2() {
    for g in [0.0, 0.8] {
        let s = scene(&medium(g), POINT, FLOOR, 20);
        compare_with_path_tracer(
            &s,
            Term::Order2,
            [2048, 128],
            [3, 4],
            &format!("order 2, g = {g}"),
        );
    }
}

/// The fast method's camera-path estimator of orders 1 and 2 (`LowOrders::Path`) against the path tracer's terms,
/// with independent seeds: the same estimator restricted to two scatterings must agree within noise.
#[test]
fn camera_paths_for_orders_1_and_2_match_the_path_tracer() {
    let s = scene(&medium(0.8), POINT, FLOOR, 20);
    let terms = [Term::Order1, Term::Order2];
    let pt = run(&s, Method::PathTrace, &terms, 512, &MsSource::None, 61);
    let config = RenderConfig {
        method: Method::Fast,
        terms: terms.to_vec(),
        frames: 512,
        seed: 62,
        low_orders: msnet_render::LowOrders::Path,
        ..RenderConfig::default()
    };
    let fast = render(&s, &MsSource::None, &config, &|_| {});
    for t in terms {
        z_test(&pt, &fast, t, &format!("camera paths, {}", t.name()));
    }
}

#[test]
fn surfaces_seen_directly_match() {
    let s = scene(&medium(0.0), POINT, FLOOR, 24);
    compare_with_path_tracer(&s, Term::Surface, [1024, 64], [5, 6], "surface");
}

#[test]
fn order3_from_the_table_matches_the_path_tracer_deep_inside_a_large_medium() {
    // Camera and light deep inside a sphere of radius 40 mfp: the infinite-medium table is exact there.
    let text = r#"{"camera": {"origin": [0, 0, 4], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 50, "width": 12, "height": 12},
        "medium": {"sigma_s": [0.9, 0.8, 0.7], "sigma_a": [0.1, 0.2, 0.3], "g": 0.5, "boundary": {"shape": "sphere", "center": [0, 0, 0], "radius": 40.0}},
        "lights": [{"type": "point", "position": [1, 0, 0], "intensity": [1, 1, 1]}]}"#;
    let loaded = parse_scene(text).unwrap();
    let s = RenderScene::new(&loaded);
    let albedo = loaded.medium.albedo().0;
    let grids: [Grid; 3] =
        std::array::from_fn(|_| Grid::warped(40.0, -40.0, 40.0, [40, 60, 16, 8]));
    let config = PrecomputeConfig {
        albedo,
        g: [0.5; 3],
        grids,
        kill_radius: [Some(80.0); 3],
        photons: 60_000,
        seed: 7,
    };
    let table = precompute(&config, &|_| {}).unwrap().table;
    let ms = MsSource::Table(Box::new(table));
    let pt = run(
        &s,
        Method::PathTrace,
        &[Term::Order3Plus],
        4096,
        &MsSource::None,
        8,
    );
    let mean = |a: &Accumulated| a.mean(Term::Order3Plus).iter().sum::<f64>();
    let var = |a: &Accumulated| {
        a.variance_of_mean(Term::Order3Plus)
            .expect("two frames")
            .iter()
            .sum::<f64>()
    };
    // K = 1 is the paper's method; K = 2 and 3 trace the first bounces exactly (VRLs of orders 3 and 4) and take
    // the table from the K-th segment's scattering vertex: the same quantity by another split.
    for k in [1, 2, 3] {
        let config = RenderConfig {
            method: Method::Fast,
            terms: vec![Term::Order3Plus],
            frames: 256,
            seed: 9,
            exact_bounces: k,
            ..RenderConfig::default()
        };
        let fast = render(&s, &ms, &config, &|_| {});
        let (a, b) = (mean(&pt), mean(&fast));
        let sigma = (var(&pt) + var(&fast)).sqrt();
        println!(
            "K = {k}: order 3+ image sum: path tracer {a:.5}, table {b:.5} (± {sigma:.5} combined), ratio {:.4}",
            b / a
        );
        // Beyond the render noise, the table's own cell noise (≈1 % after averaging) and its multilinear
        // interpolation of J between cell centres (a few % near the source) enter: 5 % is the budget stated for
        // both together.
        assert!(
            (a - b).abs() < 3.0 * sigma + 0.05 * a,
            "K = {k}: {a} vs {b}"
        );
    }
}

#[test]
fn joint_and_uniform_vrl_sampling_agree() {
    for g in [0.0, 0.8] {
        let s = scene(&medium(g), POINT, FLOOR, 20);
        let with = |vrl_sampling, frames, seed| {
            let config = RenderConfig {
                terms: vec![Term::Order2],
                frames,
                seed,
                vrl_sampling,
                ..RenderConfig::default()
            };
            render(&s, &MsSource::None, &config, &|_| {})
        };
        let joint = with(msnet_render::VrlSampling::Joint, 128, 41);
        let uniform = with(msnet_render::VrlSampling::Uniform, 1024, 42);
        z_test(
            &joint,
            &uniform,
            Term::Order2,
            &format!("VRL joint vs uniform, g = {g}"),
        );
    }
}

/// Networks on the grid `g` (SignedSqrt inputs, J = exp(ln(0.02) + 0.5 y)), parameters ~ amplitude × U(−1, 1).
#[test]
fn table_decoded_and_network_sources_agree_where_the_network_is_exact() {
    let s = scene(&medium(0.0), POINT, FLOOR, 16);
    // Every camera-ray point and light-path origin lie within 2 units (7.6 mfp) of each other: the grid covers it.
    let g = Grid::warped(10.0, -10.0, 10.0, [16, 24, 8, 4]);
    let grids = [g.clone(), g.clone(), g.clone()];
    let order3 = |ms: &MsSource| {
        run(&s, Method::Fast, &[Term::Order3Plus], 8, ms, 51).mean(Term::Order3Plus)
    };
    // A constant network is exactly what its decoded table interpolates to.
    let constant = common::networks_on(&g, 0.0, 1);
    let decoded = MsSource::Table(Box::new(msnet_weights::decode_to_table(&constant, &grids)));
    let direct = MsSource::Network(Box::new(constant));
    let (a, b) = (order3(&decoded), order3(&direct));
    assert!(b.iter().sum::<f64>() > 0.0);
    for (x, y) in a.iter().zip(&b) {
        assert!(
            (x - y).abs() <= 1e-9 * y.abs(),
            "decoded {x} vs network {y}"
        );
    }
    // A varying network: J from the decoded table differs from the network's own value by the multilinear
    // interpolation between cell centres only. The image is a positive combination of J values at the same
    // sample points (same seed), so its relative difference is bounded by the largest relative interpolation
    // error, measured here at 200 000 random points of the grid.
    let model = common::networks_on(&g, 0.3, 7);
    let table = msnet_weights::decode_to_table(&model, &grids);
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(5);
    let mut eps = 0.0_f64;
    for _ in 0..200_000 {
        let x = [
            rng.random::<f64>() * g.rho.max(),
            g.z.min() + rng.random::<f64>() * (g.z.max() - g.z.min()),
            rng.random::<f64>() * g.theta.max(),
            rng.random::<f64>() * g.phi.max(),
        ];
        for c in 0..3 {
            let exact = model.channels[c].eval(x.map(|v| v as f32)) as f64;
            eps = eps.max((table.lookup(c, x[0], x[1], x[2], x[3]) / exact - 1.0).abs());
        }
    }
    let (a, b) = (
        order3(&MsSource::Table(Box::new(table))),
        order3(&MsSource::Network(Box::new(model))),
    );
    let worst = a
        .iter()
        .zip(&b)
        .filter(|(_, y)| **y > 0.0)
        .map(|(x, y)| (x / y - 1.0).abs())
        .fold(0.0, f64::max);
    let image = a.iter().sum::<f64>() / b.iter().sum::<f64>() - 1.0;
    println!(
        "decoded vs network: largest interpolation error {:.2} %, largest pixel difference {:.2} %, image sums {:+.3} %",
        100.0 * eps,
        100.0 * worst,
        100.0 * image
    );
    assert!(
        eps < 0.5,
        "the test network should be smooth on this grid ({eps})"
    );
    assert!(
        worst <= 1.05 * eps,
        "pixel differs by {worst}, more than the interpolation error {eps}"
    );
}

#[test]
fn regions_split_the_sphere_into_interior_and_silhouette() {
    use msnet_render::regions::{Region, classify_pixels};
    let s = scene(&medium(0.0), POINT, FLOOR, 33);
    let r = classify_pixels(&s);
    // The sphere's centre projects to the middle of the image (the camera looks slightly below it, at y = -0.2).
    let centre = s.camera.direction(16.5, 16.5);
    assert!(centre.dot(-s.camera.origin.normalize()) > 0.99);
    let count = |x: Region| r.iter().filter(|v| **v == Some(x)).count();
    assert_eq!(r[0], None, "the corner sees no medium");
    assert!(count(Region::Interior) > 20 && count(Region::Silhouette) > 20);
    // Interior pixels are closer to the sphere's image centre than every silhouette pixel.
    let dist = |k: usize| {
        let d = s
            .camera
            .direction((k % 33) as f64 + 0.5, (k / 33) as f64 + 0.5);
        d.dot(-s.camera.origin.normalize())
    };
    let min_interior = (0..r.len())
        .filter(|&k| r[k] == Some(Region::Interior))
        .map(dist)
        .fold(1.0, f64::min);
    let max_silhouette = (0..r.len())
        .filter(|&k| r[k] == Some(Region::Silhouette))
        .map(dist)
        .fold(-1.0, f64::max);
    assert!(min_interior > max_silhouette);
}

/// A fixture scene at a reduced size.
fn fixture(name: &str, size: u32) -> RenderScene {
    RenderScene::new(&common::fixture(name, size))
}

#[test]
fn scenes_the_pipeline_trims_still_match_the_path_tracer() {
    // The pure absorber: the surface term seen through it is the whole image.
    let s = fixture("absorber", 24);
    let pt = run(
        &s,
        Method::PathTrace,
        &msnet_render::TERMS,
        256,
        &MsSource::None,
        61,
    );
    for t in [Term::Order1, Term::Order2, Term::Order3Plus, Term::Indirect] {
        assert_eq!(pt.image_sum(t).0, 0.0, "{t:?} in a non-scattering medium");
    }
    let fast = run(&s, Method::Fast, &[Term::Surface], 64, &MsSource::None, 62);
    z_test(&pt, &fast, Term::Surface, "absorber, surface");
    // The thin slab: the plan keeps surface, 1 and 2; order 3+ must be as small as the plan's estimate says.
    let s = fixture("thin-slab", 24);
    let pt = run(
        &s,
        Method::PathTrace,
        &msnet_render::TERMS,
        8192,
        &MsSource::None,
        63,
    );
    let fast = run(
        &s,
        Method::Fast,
        &[Term::Surface, Term::Order1, Term::Order2],
        1024,
        &MsSource::None,
        64,
    );
    for t in [Term::Surface, Term::Order1, Term::Order2] {
        z_test(&pt, &fast, t, &format!("thin slab, {}", t.name()));
    }
    let (o1, _) = pt.image_sum(Term::Order1);
    let (o3, e3) = pt.image_sum(Term::Order3Plus);
    let e3 = e3.expect("two frames");
    println!(
        "thin slab: order 3+ / order 1 = {:.4} ± {:.4}",
        o3 / o1,
        e3 / o1
    );
    assert!(
        o3 / o1 < 0.02,
        "order 3+ is {:.2} % of order 1, not negligible",
        100.0 * o3 / o1
    );
}

#[test]
fn vrls_for_all_orders_match_the_path_tracer_order_3_and_up() {
    // At g = 0.8 both estimators are heavy-tailed here (frame sums up to 70× their median, measured), too much for a
    // per-pixel z-test at test sizes; two seeds of 16 384 path-traced and 4 096 VRL frames gave image sums of
    // 8.57 ± 0.04 and 8.59 ± 0.14.
    for g in [0.0, 0.5] {
        let s = scene(&medium(g), POINT, FLOOR, 16);
        let pt = run(
            &s,
            Method::PathTrace,
            &[Term::Order3Plus],
            4096,
            &MsSource::None,
            71,
        );
        let vrl = run(
            &s,
            Method::Fast,
            &[Term::Order3Plus],
            1024,
            &MsSource::VrlAllOrders,
            72,
        );
        z_test(
            &pt,
            &vrl,
            Term::Order3Plus,
            &format!("order 3+ by VRLs, g = {g}"),
        );
    }
}

/// The fast method's indirect term is unbiased when no part of it comes from J: with VRLs for every order, the
/// plane's reflection of what the fast method sees (camera ray on the floor) and the camera walks to the floor (camera
/// ray in the medium) sum to the path tracer's indirect term, per pixel and in the image sum.
#[test]
fn the_fast_indirect_term_matches_the_path_tracer_with_vrls_for_all_orders_and_by_paths() {
    for (label, s) in [
        (
            "milk sphere on a floor",
            scene(&medium(0.0), POINT, FLOOR, 16),
        ),
        ("thin slab above a floor", fixture("thin-slab", 16)),
    ] {
        let pt = run(
            &s,
            Method::PathTrace,
            &[Term::Indirect],
            2048,
            &MsSource::None,
            81,
        );
        let fast = run(
            &s,
            Method::Fast,
            &[Term::Indirect],
            256,
            &MsSource::VrlAllOrders,
            82,
        );
        z_test(&pt, &fast, Term::Indirect, &format!("indirect, {label}"));
        // The path tracer's estimator inside the fast method (`IndirectEstimator::Path`, what `--indirect auto`
        // picks for these optically small media), beside a table for order 3+ that it must not touch.
        assert_eq!(
            msnet_render::IndirectEstimator::for_scene(&s),
            msnet_render::IndirectEstimator::Path
        );
        let path = render(
            &s,
            &MsSource::VrlAllOrders,
            &RenderConfig {
                terms: vec![Term::Indirect],
                frames: 256,
                seed: 83,
                indirect: msnet_render::IndirectEstimator::Path,
                ..RenderConfig::default()
            },
            &|_| {},
        );
        z_test(
            &pt,
            &path,
            Term::Indirect,
            &format!("indirect by paths, {label}"),
        );
    }
}

#[test]
fn a_ray_leaving_from_the_boundary_sees_no_medium() {
    use msnet_render::geometry::{Shape, boundary_interval};
    let sphere = Shape::Sphere {
        center: [0.1, 0.2, 0.3],
        radius: 0.7,
    };
    let cube = Shape::Box {
        min: [-1.0, -0.1, -1.0],
        max: [1.0, 0.1, 1.0],
    };
    let mesh = Shape::Mesh(std::sync::Arc::new(msnet_render::mesh::MeshShape::new(
        &msnet_artifacts::mesh::tessellated_sphere([0.1, 0.2, 0.3], 0.7, 4),
    )));
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
    for _ in 0..10_000 {
        let d = msnet_medium::sample_uniform_sphere([rng.random(), rng.random()]);
        // Exit points of rays from inside: leaving again from there must not find a (zero-length) medium, which
        // would keep a path tracer stepping in place.
        for (b, o) in [
            (&sphere, DVec3::new(0.1, 0.2, 0.3)),
            (&cube, DVec3::new(0.2, 0.0, -0.3)),
            (&mesh, DVec3::new(0.1, 0.25, 0.3)),
        ] {
            let (_, t1) = boundary_interval(b, o, d).unwrap();
            assert!(
                boundary_interval(b, o + d * t1, d).is_none(),
                "{b:?} from {o} along {d}"
            );
        }
    }
}

#[test]
fn the_renderer_refuses_an_output_that_would_overwrite_its_scene() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("overwrite-guard");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("milk.json");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/scenes/absorber.json"
    ))
    .unwrap();
    std::fs::write(&scene, &text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_msnet-render"))
        .args([
            "--scene",
            scene.to_str().unwrap(),
            "--method",
            "pt",
            "--spp",
            "1",
            "--out",
        ])
        .arg(dir.join("milk.exr"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("would overwrite") && stderr.contains("--scene"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(&scene).unwrap(),
        text,
        "the scene is intact"
    );
    assert!(!dir.join("milk.exr").exists());
}

#[test]
fn the_indirect_term_sampled_at_a_rate_keeps_its_mean() {
    // A share q of the camera rays takes the indirect term, weighted 1/q: the same mean within 4 standard errors,
    // and fewer evaluations (here: the estimate's frames are noisier).
    let s = common::scene(&common::medium(0.0), common::POINT, common::FLOOR, 8);
    let run_at = |q: f64, seed: u64| {
        let config = RenderConfig {
            method: Method::Fast,
            terms: vec![Term::Indirect],
            frames: 300,
            seed,
            indirect_rate: q,
            ..RenderConfig::default()
        };
        msnet_render::render(&s, &MsSource::VrlAllOrders, &config, &|_| {})
    };
    let (all, some) = (run_at(1.0, 41), run_at(0.3, 42));
    let (a, b, se) = common::image_sums(&all, &some, Term::Indirect);
    assert!(
        a > 0.0 && (a - b).abs() < 4.0 * se,
        "{a} against {b} ± {se}"
    );
    let (_, se_all) = all.image_sum(Term::Indirect);
    let (_, se_some) = some.image_sum(Term::Indirect);
    assert!(
        se_some.unwrap() > se_all.unwrap(),
        "{se_some:?} against {se_all:?}"
    );
}
