//! The renderer's physics: closed-form transmittance, fast terms against the path tracer's split by order
//! (per-pixel z-tests with both estimates' noise), order ≥ 3 from a table where the infinite-medium approximation
//! holds, and the extreme cases of DESIGN.md §8.

use glam::DVec3;
use msnet_artifacts::scene::parse_scene;
use msnet_render::{Accumulated, Method, MsSource, RenderConfig, RenderScene, Term, render};
use msnet_table::grid::Grid;
use msnet_table::precompute::{PrecomputeConfig, precompute};

fn scene(medium: &str, lights: &str, extra: &str, size: u32) -> RenderScene {
    let text = format!(
        r#"{{"camera": {{"origin": [0, 0.6, 5], "target": [0, -0.2, 0], "up": [0, 1, 0], "fov_y_deg": 40, "width": {size}, "height": {size}}},
            "medium": {medium}, "lights": [{lights}] {extra}}}"#
    );
    RenderScene::new(&parse_scene(&text).unwrap())
}

const POINT: &str = r#"{"type": "point", "position": [2, 3, 2], "intensity": [30, 30, 30]}"#;
const FLOOR: &str = r#", "surfaces": [{"shape": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "size": 10, "albedo": [0.5, 0.5, 0.5]}]"#;

fn medium(g: f64) -> String {
    format!(
        r#"{{"sigma_s": [2.55, 3.21, 3.77], "sigma_a": [0.0011, 0.0024, 0.014], "g": {g}, "boundary": {{"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}}}}"#
    )
}

fn run(
    scene: &RenderScene,
    method: Method,
    terms: &[Term],
    frames: usize,
    ms: &MsSource,
    seed: u64,
) -> Accumulated {
    let config = RenderConfig {
        method,
        terms: terms.to_vec(),
        frames,
        light_paths: 64,
        seed,
        time_budget: None,
        max_depth_before_roulette: 8,
    };
    render(scene, ms, &config, &|_| {})
}

/// Per-pixel z-scores between two estimates of the same term, each with its own variance of the mean.
fn z_test(a: &Accumulated, b: &Accumulated, term: Term, label: &str) {
    let (ma, va, mb, vb) = (
        a.mean(term),
        a.variance_of_mean(term),
        b.mean(term),
        b.variance_of_mean(term),
    );
    let mut z = Vec::new();
    for k in 0..ma.len() {
        let var = va[k] + vb[k];
        if var > 0.0 {
            z.push((ma[k] - mb[k]) / var.sqrt());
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
    let ((sa, ea), (sb, eb)) = (a.image_sum(term), b.image_sum(term));
    let ss = (ea * ea + eb * eb).sqrt();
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

#[test]
fn transmittance_through_an_absorbing_sphere_is_exact() {
    let s = scene(
        r#"{"sigma_s": [0, 0, 0], "sigma_a": [1.5, 0.8, 0.3], "boundary": {"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}}"#,
        POINT,
        "",
        8,
    );
    for (o, d, chord) in [
        (DVec3::new(0.0, 0.0, -5.0), DVec3::Z, 2.0),
        (
            DVec3::new(0.6, 0.0, -5.0),
            DVec3::Z,
            2.0 * (1.0 - 0.36_f64).sqrt(),
        ),
    ] {
        let len = s.length_in_medium(o, d, f64::INFINITY);
        assert!((len - chord).abs() < 1e-12);
        for (c, sigma) in [1.5, 0.8, 0.3].into_iter().enumerate() {
            let t = (-s.sigma_t[c] * len).exp();
            assert!((t / (-sigma * chord).exp() - 1.0).abs() < 1e-3);
        }
    }
    let slab = scene(
        r#"{"sigma_s": [0, 0, 0], "sigma_a": [2, 2, 2], "boundary": {"shape": "box", "min": [-1, -0.25, -1], "max": [1, 0.25, 1]}}"#,
        POINT,
        "",
        8,
    );
    let len = slab.length_in_medium(DVec3::new(0.0, 3.0, 0.0), -DVec3::Y, f64::INFINITY);
    assert!(((-2.0 * len).exp() / (-1.0_f64).exp() - 1.0).abs() < 1e-3);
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
        Method::Vrl,
        &[term],
        frames[1],
        &MsSource::None,
        seeds[1],
    );
    z_test(&pt, &fast, term, label);
}

/// The same few frames with both methods, for the finiteness checks.
fn both_methods(s: &RenderScene, terms: &[Term], seed: u64) -> [Accumulated; 2] {
    [Method::PathTrace, Method::Vrl].map(|method| run(s, method, terms, 4, &MsSource::None, seed))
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
    let albedo = loaded.medium.albedo();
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
    let fast = run(&s, Method::Vrl, &[Term::Order3Plus], 256, &ms, 9);
    let mean = |a: &Accumulated| a.mean(Term::Order3Plus).iter().sum::<f64>();
    let var = |a: &Accumulated| a.variance_of_mean(Term::Order3Plus).iter().sum::<f64>();
    let (a, b) = (mean(&pt), mean(&fast));
    let sigma = (var(&pt) + var(&fast)).sqrt();
    println!(
        "order 3+ image sum: path tracer {a:.5}, table {b:.5} (± {sigma:.5} combined), ratio {:.4}",
        b / a
    );
    // Beyond the render noise, the table's own cell noise (≈1 % after averaging) and its multilinear interpolation
    // of J between cell centres (a few % near the source) enter: 5 % is the budget stated for both together.
    assert!((a - b).abs() < 3.0 * sigma + 0.05 * a, "{a} vs {b}");
}

#[test]
fn extreme_media_and_placements_give_finite_images() {
    let cases = [
        r#"{"sigma_s": [9000, 9000, 9000], "sigma_a": [1000, 1000, 1000], "boundary": {"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}}"#.to_string(),
        r#"{"sigma_s": [1e-4, 1e-4, 1e-4], "sigma_a": [1e-5, 1e-5, 1e-5], "boundary": {"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}}"#.to_string(),
        medium(0.99),
        medium(-0.99),
    ];
    for m in &cases {
        let s = scene(m, POINT, FLOOR, 8);
        for a in both_methods(&s, &[Term::Surface, Term::Order1, Term::Order2], 10) {
            assert!(a.total().iter().all(|v| v.is_finite() && *v >= 0.0), "{m}");
        }
    }
    // A light inside the medium, and a camera inside it.
    let inside = r#"{"type": "point", "position": [0.2, 0.1, 0.0], "intensity": [5, 5, 5]}"#;
    let s = scene(&medium(0.3), inside, FLOOR, 8);
    for a in both_methods(&s, &[Term::Surface, Term::Order1, Term::Order2], 11) {
        assert!(a.total().iter().all(|v| v.is_finite()) && a.total().iter().sum::<f64>() > 0.0);
    }
    let text = r#"{"camera": {"origin": [0, 0, 0.5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 60, "width": 8, "height": 8},
        "medium": {"sigma_s": [2, 2, 2], "sigma_a": [0.1, 0.1, 0.1], "boundary": {"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}},
        "lights": [{"type": "directional", "direction": [0, -1, 0], "irradiance": [1, 1, 1]}]}"#;
    let s = RenderScene::new(&parse_scene(text).unwrap());
    for a in both_methods(&s, &[Term::Order1, Term::Order2], 12) {
        assert!(a.total().iter().all(|v| v.is_finite()) && a.total().iter().sum::<f64>() > 0.0);
    }
}
