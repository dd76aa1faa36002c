//! The renderer against exact references that need no second estimator: the closed-form transmittance of an
//! absorbing sphere, a deterministic quadrature of the single-scattering integral, and energy conservation in a
//! non-absorbing sphere.

mod common;

use common::{POINT, medium, run, scene};
use glam::DVec3;
use msnet_artifacts::scene::parse_scene;
use msnet_render::{Method, MsSource, RenderConfig, RenderScene, Term};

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

/// Henyey–Greenstein written out here, independently of msnet-medium.
fn hg(g: f64, cos: f64) -> f64 {
    (1.0 - g * g) / (4.0 * std::f64::consts::PI * (1.0 + g * g - 2.0 * g * cos).powf(1.5))
}

/// Entry and exit distances of a ray through the sphere |x − c| = r (the test's own intersection).
fn sphere_chord(c: DVec3, r: f64, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
    let oc = o - c;
    let b = oc.dot(d);
    let disc = b * b - (oc.length_squared() - r * r);
    (disc > 0.0).then(|| ((-b - disc.sqrt()).max(0.0), -b + disc.sqrt()))
}

/// The single-scattering integral of one camera ray through a unit sphere lit by a point light, by composite
/// Gauss–Legendre quadrature (64 panels × 4 nodes) along the ray.
fn single_scattering_quadrature(
    sigma_s: [f64; 3],
    sigma_t: [f64; 3],
    g: f64,
    light: DVec3,
    intensity: f64,
    o: DVec3,
    d: DVec3,
) -> [f64; 3] {
    const NODES: [(f64, f64); 4] = [
        (-0.861_136_311_594_052_6, 0.347_854_845_137_453_85),
        (-0.339_981_043_584_856_3, 0.652_145_154_862_546_2),
        (0.339_981_043_584_856_3, 0.652_145_154_862_546_2),
        (0.861_136_311_594_052_6, 0.347_854_845_137_453_85),
    ];
    let Some((t0, t1)) = sphere_chord(DVec3::ZERO, 1.0, o, d) else {
        return [0.0; 3];
    };
    let panels = 64;
    let h = (t1 - t0) / panels as f64;
    let mut sum = [0.0; 3];
    for p in 0..panels {
        let mid = t0 + (p as f64 + 0.5) * h;
        for (xi, w) in NODES {
            let t = mid + 0.5 * h * xi;
            let x = o + d * t;
            let to_light = light - x;
            let dist = to_light.length();
            let wl = to_light / dist;
            // The light is outside: the shadow ray leaves the sphere at the far root.
            let shadow = sphere_chord(DVec3::ZERO, 1.0, x, wl).map_or(0.0, |(_, t_out)| t_out);
            for c in 0..3 {
                sum[c] += 0.5
                    * h
                    * w
                    * (-sigma_t[c] * (t - t0)).exp()
                    * sigma_s[c]
                    * hg(g, wl.dot(d))
                    * (-sigma_t[c] * shadow).exp()
                    * intensity
                    / (dist * dist);
            }
        }
    }
    sum
}

#[test]
fn path_traced_order_1_matches_a_quadrature_of_the_single_scattering_integral() {
    let sigma_s = [2.55, 3.21, 3.77];
    let sigma_t = [2.5511, 3.2124, 3.784];
    const SIZE: usize = 24;
    for (g, seed) in [(0.0, 21), (0.8, 22)] {
        let s = scene(&medium(g), POINT, "", SIZE as u32);
        let pt = run(
            &s,
            Method::PathTrace,
            &[Term::Order1],
            1024,
            &MsSource::None,
            seed,
        );
        let (mean, var) = (
            pt.mean(Term::Order1),
            pt.variance_of_mean(Term::Order1).expect("two frames"),
        );
        // The pixel's mean over its area: 8 × 8 sub-pixel positions (the path tracer jitters uniformly).
        let n = 8;
        let mut quad = vec![0.0; mean.len()];
        for y in 0..SIZE {
            for x in 0..SIZE {
                for j in 0..n * n {
                    let d = s.camera.direction(
                        x as f64 + ((j % n) as f64 + 0.5) / n as f64,
                        y as f64 + ((j / n) as f64 + 0.5) / n as f64,
                    );
                    let v = single_scattering_quadrature(
                        sigma_s,
                        sigma_t,
                        g,
                        DVec3::new(2.0, 3.0, 2.0),
                        30.0,
                        s.camera.origin,
                        d,
                    );
                    for c in 0..3 {
                        quad[(y * SIZE + x) * 3 + c] += v[c] / (n * n) as f64;
                    }
                }
            }
        }
        // Interior pixels only: at the silhouette the 8 × 8 sub-pixel rule is not exact.
        let interior = |k: usize| {
            let (x, y) = ((k / 3) % SIZE, (k / 3) / SIZE);
            let d = s.camera.direction(x as f64 + 0.5, y as f64 + 0.5);
            [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
                .iter()
                .all(|&(u, v)| {
                    sphere_chord(
                        DVec3::ZERO,
                        1.0,
                        s.camera.origin,
                        s.camera.direction(x as f64 + u, y as f64 + v),
                    )
                    .is_some()
                })
                && sphere_chord(DVec3::ZERO, 1.0, s.camera.origin, d).is_some()
        };
        let z: Vec<f64> = (0..mean.len())
            .filter(|&k| interior(k) && var[k] > 0.0)
            .map(|k| (mean[k] - quad[k]) / var[k].sqrt())
            .collect();
        let mean_abs = z.iter().map(|v| v.abs()).sum::<f64>() / z.len() as f64;
        let mean_z = z.iter().sum::<f64>() / z.len() as f64;
        // Path-traced pixels are independent: the mean z over N pixels has standard error 1/√N.
        println!(
            "order 1 vs quadrature, g = {g}: {} interior pixel-channels, mean z {mean_z:+.3} (± {:.3}), mean |z| {mean_abs:.3}, max |z| {:.2}",
            z.len(),
            1.0 / (z.len() as f64).sqrt(),
            z.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
        );
        assert!(z.len() > 300, "{} interior pixel-channels", z.len());
        assert!(
            mean_z.abs() < 4.0 / (z.len() as f64).sqrt(),
            "g = {g}: mean z {mean_z}"
        );
        assert!(
            (0.6..1.1).contains(&mean_abs),
            "g = {g}: mean |z| {mean_abs}"
        );
        // Šidák: P(any of N standard normals beyond 4.5) < 0.7 % for N < 1000.
        assert!(z.iter().all(|v| v.abs() < 4.5), "g = {g}: an outlier pixel");
    }
}

#[test]
fn a_non_absorbing_sphere_under_a_directional_light_loses_no_energy() {
    use rand::{RngExt, SeedableRng};
    // α = 1 in every channel, three optical radii (0.5, 2, 15 mfp: hundreds of bounces), anisotropic.
    let sigma = [0.5, 2.0, 15.0];
    let text = r#"{"camera": {"origin": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 40, "width": 4, "height": 4},
        "medium": {"sigma_s": [0.5, 2.0, 15.0], "sigma_a": [0, 0, 0], "g": 0.5, "boundary": {"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}},
        "lights": [{"type": "directional", "direction": [0.3, -1, 0.2], "irradiance": [1, 1, 1]}]}"#;
    let s = RenderScene::new(&parse_scene(text).unwrap());
    let config = RenderConfig {
        method: Method::PathTrace,
        terms: vec![Term::Order1, Term::Order2, Term::Order3Plus],
        ..RenderConfig::default()
    };
    // Scattered flux leaving the sphere = ∫ over a slightly larger sphere (radius R) of the inward radiance × cos:
    // rays from uniform points on it, cosine-distributed inwards, give A π E[L].
    let big_r = 1.001;
    let area = 4.0 * std::f64::consts::PI * big_r * big_r;
    let n = 200_000;
    let mut rng = msnet_render::sampler::Sampler::seed_from_u64(31);
    let (mut sum, mut sum_sq) = ([0.0; 3], [0.0; 3]);
    for _ in 0..n {
        let normal = msnet_medium::sample_uniform_sphere([rng.random(), rng.random()]);
        let (u1, u2): (f64, f64) = (rng.random(), rng.random());
        let (r, phi) = (u1.sqrt(), 2.0 * std::f64::consts::PI * u2);
        let f = msnet_medium::Frame::from_z(-normal);
        let d = f.to_world(DVec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u1).sqrt()));
        let out = msnet_render::integrator::path_trace(&s, normal * big_r, d, &config, &mut rng);
        for c in 0..3 {
            let l = out[Term::Order1][c] + out[Term::Order2][c] + out[Term::Order3Plus][c];
            sum[c] += l;
            sum_sq[c] += l * l;
        }
    }
    for c in 0..3 {
        let mean = sum[c] / n as f64;
        let se = ((sum_sq[c] / n as f64 - mean * mean) / (n as f64 - 1.0)).sqrt();
        let scattered_out = area * std::f64::consts::PI * mean;
        let stderr = area * std::f64::consts::PI * se;
        // What enters: E π r². What leaves unscattered: E ∫ disk exp(−σ chord) dA = 2π[1/(4σ²) − e^{−2σ}(1/(2σ) + 1/(4σ²))].
        let sg: f64 = sigma[c];
        let entering = std::f64::consts::PI;
        let unscattered = 2.0
            * std::f64::consts::PI
            * (0.25 / (sg * sg) - (-2.0 * sg).exp() * (0.5 / sg + 0.25 / (sg * sg)));
        let expected = entering - unscattered;
        println!(
            "σ = {sg}: scattered flux out {scattered_out:.5} ± {stderr:.5}, entering − unscattered {expected:.5} (z = {:+.2})",
            (scattered_out - expected) / stderr
        );
        assert!(
            (scattered_out - expected).abs() < 4.0 * stderr,
            "σ = {sg}: energy not conserved"
        );
        // Russian roulette and the spectral weights keep every path's contribution bounded: 200 000 paths give a
        // relative standard error below 2 % even at 15 mfp (measured 0.8 %; a roulette capped at 0.95 survival,
        // which lets throughputs grow by 1/0.95 per bounce, gave 8.5 %).
        assert!(
            stderr < 0.02 * expected,
            "σ = {sg}: relative standard error {:.3}",
            stderr / expected
        );
    }
}

#[test]
fn a_depth_cap_keeps_exactly_the_orders_it_allows() {
    // Mitsuba's max_depth: the light of the k-th interaction counts while k < max_depth. At 2 (direct lighting)
    // the path tracer renders single scattering and the floor lit directly and nothing else; at 3 it adds order 2
    // and the floor's light scattered once, and still no order 3. What it keeps matches the uncapped render's term
    // within 4 standard errors.
    let s = scene(&medium(0.3), POINT, common::FLOOR, 8);
    let render_capped = |cap: Option<u32>, seed: u64| {
        let config = RenderConfig {
            method: Method::PathTrace,
            terms: msnet_render::TERMS.to_vec(),
            frames: 200,
            seed,
            max_depth: cap,
            ..RenderConfig::default()
        };
        msnet_render::render(&s, &MsSource::None, &config, &|_| {})
    };
    let free = render_capped(None, 21);
    for (cap, kept, dropped) in [
        (
            2,
            vec![Term::Surface, Term::Order1],
            vec![Term::Order2, Term::Order3Plus],
        ),
        (3, vec![Term::Order1, Term::Order2], vec![Term::Order3Plus]),
    ] {
        let capped = render_capped(Some(cap), 22);
        for t in dropped {
            assert_eq!(
                capped.image_sum(t).0,
                0.0,
                "max_depth {cap}: {t:?} is not empty"
            );
        }
        for t in kept {
            let (a, b, se) = common::image_sums(&capped, &free, t);
            assert!(
                (a - b).abs() < 4.0 * se,
                "max_depth {cap}: {t:?} {a} against {b} ± {se}"
            );
        }
    }
    // Lights seen directly only: a camera ray that meets the medium and scatters stops.
    let capped = render_capped(Some(1), 23);
    for t in [Term::Order1, Term::Order2, Term::Order3Plus, Term::Indirect] {
        assert_eq!(capped.image_sum(t).0, 0.0, "max_depth 1: {t:?}");
    }
}

#[test]
fn single_scattering_in_a_dielectric_slab_matches_its_closed_form() {
    // A thick slab (σt = 5, 2 deep: its far face sends back e⁻²⁰) of index n under a directional light at normal
    // incidence, seen straight down through a 1° pixel. The light enters with Fresnel's T₀ = 1 − ((n − 1)/(n + 1))²
    // and irradiance E/n² in the renderer's units (radiance over n² inside), scatters once back up with
    // p(π) = (1 − g²)/(4π(1 + g)³), and leaves with T₀ (the camera ray's odds):
    // L₁ = T₀² E σs p(π) (1 − e^{−2σt L}) / (2 σt n²).
    let (sigma_s, sigma_a, g, depth, ior): (f64, f64, f64, f64, f64) = (4.0, 1.0, 0.3, 2.0, 1.35);
    let text = format!(
        r#"{{"camera": {{"origin": [0, 5, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 1, "width": 1, "height": 1}},
            "medium": {{"sigma_s": [{sigma_s}, {sigma_s}, {sigma_s}], "sigma_a": [{sigma_a}, {sigma_a}, {sigma_a}], "g": {g},
                       "boundary": {{"shape": "box", "min": [-30, -{depth}, -30], "max": [30, 0, 30]}},
                       "interface": {{"dielectric": {ior}}}}},
            "lights": [{{"type": "directional", "direction": [0, -1, 0], "irradiance": [1, 1, 1]}}]}}"#
    );
    let s = RenderScene::new(&parse_scene(&text).unwrap());
    let acc = run(
        &s,
        Method::PathTrace,
        &[Term::Order1],
        40_000,
        &MsSource::None,
        31,
    );
    let (sum, se) = acc.image_sum(Term::Order1);
    let se = se.unwrap();
    let sigma_t = sigma_s + sigma_a;
    let t0 = 1.0 - ((ior - 1.0) / (ior + 1.0)).powi(2);
    let phase = (1.0 - g * g) / (4.0 * std::f64::consts::PI * (1.0 + g).powi(3));
    let exact = t0 * t0 * sigma_s * phase * (1.0 - (-2.0 * sigma_t * depth).exp())
        / (2.0 * sigma_t * ior * ior);
    // Three channels of one pixel.
    let expected = 3.0 * exact;
    println!("slab order 1: {sum:.6} ± {se:.6} against {expected:.6}");
    assert!(
        (sum - expected).abs() < 4.0 * se,
        "{sum} ± {se} against {expected}"
    );
    assert!(se < 0.01 * expected, "standard error {se} of {expected}");
}
