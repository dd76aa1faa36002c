//! Area and environment lights against exact results:
//!
//! - the white furnace: a non-absorbing medium inside a constant environment of radiance L is invisible (every
//!   camera ray sees L), for the path tracer (light samples and phase-sampled rays weighted by MIS) and for the
//!   fast method with VRLs for every order (light paths emitted from the environment);
//! - the same behind a dielectric boundary (Fresnel loses nothing), and the fast method's camera rays through a
//!   dielectric boundary around an empty medium see the environment undimmed;
//! - a sphere light of radius r and radiance L lights every point that sees all of it as a point light of
//!   intensity π r² L at its centre does: the floor's image is the same;
//! - a quad light's floor matches the closed-form irradiance of a parallel rectangle, averaged over each pixel's
//!   area by quadrature.
//!
//! Each tolerance is 4 standard errors of the render's image sum (estimated from its frames).

mod common;

use glam::DVec3;
use msnet_artifacts::scene::parse_scene;
use msnet_render::{Method, MsSource, RenderScene, Term};

const SIZE: u32 = 8;

fn scene_text(medium: &str, lights: &str, floor: bool) -> String {
    let floor = if floor { common::FLOOR } else { "" };
    format!(
        r#"{{"camera": {{"origin": [0, 0.6, 5], "target": [0, -0.2, 0], "up": [0, 1, 0], "fov_y_deg": 40, "width": {SIZE}, "height": {SIZE}}},
            "medium": {medium}, "lights": [{lights}] {floor}}}"#
    )
}

fn scene(medium: &str, lights: &str, floor: bool) -> RenderScene {
    RenderScene::new(&parse_scene(&scene_text(medium, lights, floor)).unwrap())
}

/// The image sum of the given terms over the frames, and its standard error.
fn image_sum(acc: &msnet_render::Accumulated, terms: &[Term]) -> (f64, f64) {
    let totals: Vec<f64> = (0..acc.frames)
        .map(|f| terms.iter().map(|&t| acc.frame_totals[t][f]).sum())
        .collect();
    let (m, se) = msnet_render::film::mean_and_stderr(&totals);
    (m, se.expect("two frames or more"))
}

const ALL: [Term; 5] = msnet_render::TERMS;

/// The dielectric boundaries the furnaces try: a sphere and a box, the two shapes with light samples through them.
const SPHERE: &str = r#""shape": "sphere", "center": [0, 0, 0], "radius": 1.0"#;
const BOX: &str = r#""shape": "box", "min": [-0.8, -0.6, -0.7], "max": [0.8, 0.6, 0.7]"#;

#[test]
fn a_non_absorbing_medium_in_a_constant_environment_is_invisible() {
    // Chromatic, optically 1 to 8 mfp in radius; once with one g, once with a g per channel (the hero
    // channel's phase sampling then weighted by the channels' phase functions).
    for g in ["0.5", "[0.0, 0.5, 0.8]"] {
        let medium = format!(
            r#"{{"sigma_s": [1.0, 3.0, 8.0], "sigma_a": [0, 0, 0], "g": {g}, "boundary": {{"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}}}}"#
        );
        let s = scene(
            &medium,
            r#"{"type": "environment", "radiance": [1, 1, 1]}"#,
            false,
        );
        let expected = 3.0 * (SIZE * SIZE) as f64;
        for (method, ms, frames) in [
            (Method::PathTrace, MsSource::None, 400),
            (Method::Fast, MsSource::VrlAllOrders, 1500),
        ] {
            let acc = common::run(&s, method, &ALL, frames, &ms, 7);
            let (sum, se) = image_sum(&acc, &ALL);
            println!("g = {g}, {method:?}: {sum:.3} ± {se:.3} (expected {expected})");
            assert!(
                (sum - expected).abs() < 4.0 * se,
                "g = {g}, {method:?}: the furnace's image sum is {sum:.3} ± {se:.3}, not {expected}"
            );
            // The test sees a bias of 3 % of the image (at least 4 standard errors).
            assert!(se < 0.0075 * expected, "{method:?}: standard error {se}");
        }
    }
}

#[test]
fn a_non_absorbing_medium_behind_a_dielectric_boundary_is_invisible_too() {
    // Fresnel reflection and refraction lose nothing: the furnace stays uniform, total internal reflection and
    // all (the path tracer; the fast method's order 3+ is a model, so it is checked against the path tracer).
    for (shape, ior) in [(SPHERE, 1.5), (BOX, 1.33)] {
        let medium = format!(
            r#"{{"sigma_s": [0.5, 3.0, 8.0], "sigma_a": [0, 0, 0], "g": 0.3, "boundary": {{{shape}}}, "interface": {{"dielectric": {ior}}}}}"#
        );
        let s = scene(
            &medium,
            r#"{"type": "environment", "radiance": [1, 1, 1]}"#,
            false,
        );
        let expected = 3.0 * (SIZE * SIZE) as f64;
        let acc = common::run(&s, Method::PathTrace, &ALL, 100, &MsSource::None, 8);
        let (sum, se) = image_sum(&acc, &ALL);
        println!("{shape}, n = {ior}: {sum:.6} ± {se:.2e} (expected {expected})");
        // No light sample reaches through the interface, so every path ends on the environment with its whole
        // weight of 1: the estimate is exact, to rounding, whatever the path did inside.
        assert!(
            (sum - expected).abs() <= 4.0 * se + 1e-9 * expected,
            "n = {ior}: the furnace's image sum is {sum:.6} ± {se:.2e}, not {expected}"
        );
    }
}

#[test]
fn the_fast_methods_camera_rays_through_a_dielectric_boundary_lose_nothing() {
    // An empty medium behind a dielectric boundary: every camera ray, reflected or refracted by Fresnel's odds
    // at each meeting with the boundary (total internal reflection included), leaves for the environment with
    // its whole weight, so every term but the surface's is zero and that one is L exactly.
    for (shape, ior) in [(SPHERE, 1.5), (BOX, 2.4)] {
        let medium = format!(
            r#"{{"sigma_s": [0, 0, 0], "sigma_a": [0, 0, 0], "boundary": {{{shape}}}, "interface": {{"dielectric": {ior}}}}}"#
        );
        let s = scene(
            &medium,
            r#"{"type": "environment", "radiance": [1, 1, 1]}"#,
            false,
        );
        let expected = 3.0 * (SIZE * SIZE) as f64;
        let acc = common::run(&s, Method::Fast, &ALL, 20, &MsSource::None, 9);
        let (sum, _) = image_sum(&acc, &ALL);
        let (surface, _) = image_sum(&acc, &[Term::Surface]);
        assert!(
            (sum - expected).abs() <= 1e-9 * expected
                && (surface - expected).abs() <= 1e-9 * expected,
            "n = {ior}: the image sum is {sum}, the surface term's {surface}, not {expected}"
        );
    }
}

#[test]
fn light_samples_through_a_dielectric_boundary_agree_with_the_rays_that_leave_it() {
    // Inside a dielectric sphere or box a light sample reaches the light by its refracted connection; without them
    // (as in Mitsuba 3) only the path tracer's rays that leave the medium and meet the light find it. The two
    // share no estimator: (1) a point light (light samples alone can find it) against a small sphere light of
    // intensity π r² L found by escaping rays alone, its limit as r → 0 (here r/d ≈ 0.07: a sphere light
    // lights an unobstructed point as the point light does; through the curved interface the two differ by
    // well under 1 %); (2) the sphere light with light samples and the balance heuristic against the same
    // light by escaping rays alone.
    //
    // A point light's sample takes one refraction; light that reflects inside the medium before reaching x
    // (total internal reflection at a box's side faces) it misses, so (1) holds on the sphere, where that share
    // is within the noise, and not in the box (9.5 % short there); (2) holds on both, the rays that leave
    // after an internal reflection counting whole. The blob (a star-shaped mesh of 32 768 flat facets) takes
    // its connections through every facet (`interface/mesh_paths.rs`); its concave bumps reflect a few per cent
    // of a point light's light inside before it reaches x (0.965–0.98 of the escaping rays' at 24², measured),
    // so (2) alone.
    let blob = format!(
        r#""shape": "mesh", "file": "{}/../../fixtures/meshes/blob.obj""#,
        env!("CARGO_MANIFEST_DIR")
    );
    let sphere = r#""shape": "sphere", "center": [0, 0, 0], "radius": 1.0"#;
    let boxed = r#""shape": "box", "min": [-0.8, -0.9, -0.7], "max": [0.8, 0.9, 0.7]"#;
    for (shape, point_light, frames) in [
        (sphere, true, 2000),
        (boxed, false, 20_000),
        (blob.as_str(), false, 4000),
    ] {
        let medium = format!(
            r#"{{"sigma_s": [2.0, 2.5, 3.0], "sigma_a": [0.05, 0.05, 0.05], "g": 0.3, "boundary": {{{shape}}}, "interface": {{"dielectric": 1.35}}}}"#
        );
        light_samples_agree_with_escaping_rays(&medium, point_light, frames);
    }
}

/// (1) and (2) above, the light samples' render of the sphere light taking `frames`.
fn light_samples_agree_with_escaping_rays(medium: &str, point_light: bool, frames: usize) {
    let (r, i) = (0.3_f64, 30.0_f64);
    let l = i / (std::f64::consts::PI * r * r);
    let point = scene(
        medium,
        &format!(r#"{{"type": "point", "position": [2, 3, 2], "intensity": [{i}, {i}, {i}]}}"#),
        false,
    );
    let sphere = scene(
        medium,
        &format!(
            r#"{{"type": "sphere", "center": [2, 3, 2], "radius": {r}, "radiance": [{l}, {l}, {l}]}}"#
        ),
        false,
    );
    let mut escaping = sphere.clone();
    escaping.refracted_light_samples = false;
    let terms = [Term::Order1, Term::Order2, Term::Order3Plus];
    let by_escape = common::run(
        &escaping,
        Method::PathTrace,
        &terms,
        120_000,
        &MsSource::None,
        4,
    );
    let (sb, eb) = image_sum(&by_escape, &terms);
    let cases = [
        ("point light", &point, 1000),
        // The box's light samples are noisier (the spread falls steeply toward a face's grazing directions).
        ("sphere light, light samples", &sphere, frames),
    ];
    for (name, s, frames) in cases.into_iter().skip(usize::from(!point_light)) {
        let a = common::run(s, Method::PathTrace, &terms, frames, &MsSource::None, 3);
        let (sa, ea) = image_sum(&a, &terms);
        let se = (ea * ea + eb * eb).sqrt();
        println!("{name} {sa:.4} ± {ea:.4}, sphere light by escaping rays {sb:.4} ± {eb:.4}");
        assert!(
            (sa - sb).abs() < 4.0 * se,
            "{name} {sa:.4}, by escaping rays {sb:.4}: {:.1} standard errors apart",
            (sa - sb).abs() / se
        );
        // The test sees a 12 % difference (n² = 1.82 were a factor of it wrong).
        assert!(se < 0.03 * sa, "{name}: standard error {se:.4} of {sa:.4}");
    }
}

#[test]
fn a_sphere_light_lights_the_floor_as_a_point_light_of_intensity_pi_r2_l() {
    // A small medium far from the light's cone to the floor, so only the floor's direct light is compared; the
    // light is above the camera's view.
    let medium = r#"{"sigma_s": [1, 1, 1], "sigma_a": [0.1, 0.1, 0.1], "g": 0, "boundary": {"shape": "sphere", "center": [4, 3, -4], "radius": 0.2}}"#;
    let (r, l) = (0.4_f64, 3.0_f64);
    let sphere = scene(
        medium,
        &format!(
            r#"{{"type": "sphere", "center": [0.5, 3.0, 0], "radius": {r}, "radiance": [{l}, {l}, {l}]}}"#
        ),
        true,
    );
    let i = std::f64::consts::PI * r * r * l;
    let point = scene(
        medium,
        &format!(r#"{{"type": "point", "position": [0.5, 3.0, 0], "intensity": [{i}, {i}, {i}]}}"#),
        true,
    );
    for method in [Method::PathTrace, Method::Fast] {
        let terms = [Term::Surface];
        let a = common::run(&sphere, method, &terms, 300, &MsSource::None, 3);
        let b = common::run(&point, method, &terms, 300, &MsSource::None, 4);
        let ((sa, ea), (sb, eb)) = (image_sum(&a, &terms), image_sum(&b, &terms));
        let se = (ea * ea + eb * eb).sqrt();
        println!("{method:?}: sphere light {sa:.4} ± {ea:.4}, point light {sb:.4} ± {eb:.4}");
        assert!(
            (sa - sb).abs() < 4.0 * se,
            "{method:?}: sphere light {sa:.4}, point light {sb:.4}, {:.1} standard errors apart",
            (sa - sb).abs() / se
        );
        assert!(se < 0.01 * sb, "{method:?}: standard error {se}");
    }
}

/// π × the form factor from a point to the rectangle [0, a] × [0, b] parallel to it at height h, one corner
/// above the point (odd in a and in b, so signed sides add up any rectangle).
fn corner_irradiance_factor(a: f64, b: f64, h: f64) -> f64 {
    let (a, b) = (a / h, b / h);
    let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
    0.5 * (a / sa * (b / sa).atan() + b / sb * (a / sb).atan())
}

#[test]
fn a_quad_light_lights_the_floor_with_the_closed_form_irradiance() {
    let medium = r#"{"sigma_s": [1, 1, 1], "sigma_a": [0.1, 0.1, 0.1], "g": 0, "boundary": {"shape": "sphere", "center": [4, 3, -4], "radius": 0.2}}"#;
    // A 1.2 × 0.8 quad facing down at height 3.5 above the floor (y = −1), radiance 2, above the camera's view.
    let (x0, x1, z0, z1, y, l) = (-0.4, 0.8, -0.6, 0.2, 2.5, 2.0);
    let light = format!(
        r#"{{"type": "quad", "corner": [{x0}, {y}, {z0}], "edge_u": [{}, 0, 0], "edge_v": [0, 0, {}], "radiance": [{l}, {l}, {l}]}}"#,
        x1 - x0,
        z1 - z0
    );
    let s = scene(medium, &light, true);
    let albedo = 0.5;
    let h = y - (-1.0);
    let irradiance = |p: DVec3| {
        let f = |a: f64, b: f64| corner_irradiance_factor(a, b, h);
        let (ax, bx, az, bz) = (x0 - p.x, x1 - p.x, z0 - p.z, z1 - p.z);
        l * (f(bx, bz) - f(ax, bz) - f(bx, az) + f(ax, az))
    };
    // The expected image sum: each pixel's value averaged over its area on a 24 × 24 grid.
    let grid = 24;
    let mut expected = 0.0;
    for py in 0..SIZE {
        for px in 0..SIZE {
            let mut v = 0.0;
            for j in 0..grid {
                for k in 0..grid {
                    let d = s.camera.direction(
                        px as f64 + (k as f64 + 0.5) / grid as f64,
                        py as f64 + (j as f64 + 0.5) / grid as f64,
                    );
                    if let Some((t, _)) = s.nearest_surface(s.camera.origin, d, f64::INFINITY) {
                        v += albedo / std::f64::consts::PI * irradiance(s.camera.origin + d * t);
                    }
                }
            }
            expected += 3.0 * v / (grid * grid) as f64;
        }
    }
    for method in [Method::PathTrace, Method::Fast] {
        let terms = [Term::Surface];
        let acc = common::run(&s, method, &terms, 400, &MsSource::None, 5);
        let (sum, se) = image_sum(&acc, &terms);
        println!("{method:?}: {sum:.4} ± {se:.4}, closed form {expected:.4}");
        assert!(
            (sum - expected).abs() < 4.0 * se,
            "{method:?}: {sum:.4} ± {se:.4} against the closed form's {expected:.4}"
        );
        assert!(se < 0.01 * expected, "{method:?}: standard error {se}");
    }
}

#[test]
fn a_walk_for_orders_1_and_2_alone_finds_their_light_behind_a_dielectric_boundary() {
    // The fast method takes orders 1 and 2 from a walk that ends after its second scattering. Behind a dielectric
    // boundary a light sample misses the light that reflects inside before it reaches the vertex, so the walk goes
    // on to the next scattering to find it: its orders 1 and 2 equal the whole path tracer's, with the light
    // samples through the boundary and without them (rays that leave the medium alone). The box reflects 9.5 %
    // of a point light's light inside at n = 1.35; the sphere light here is reached both ways.
    let medium = format!(
        r#"{{"sigma_s": [2.0, 2.5, 3.0], "sigma_a": [0.05, 0.05, 0.05], "g": 0.3, "boundary": {{{BOX}}}, "interface": {{"dielectric": 1.35}}}}"#
    );
    let light =
        r#"{"type": "sphere", "center": [2, 3, 2], "radius": 0.6, "radiance": [30, 30, 30]}"#;
    let lit = scene(&medium, light, false);
    let terms = [Term::Order1, Term::Order2];
    let whole = common::run(&lit, Method::PathTrace, &ALL, 60_000, &MsSource::None, 8);
    // Without light samples the rays that leave are noisier: more frames, and a test that sees 12 %.
    for (samples, frames, precision) in [(true, 60_000, 0.022), (false, 200_000, 0.03)] {
        let mut s = lit.clone();
        s.refracted_light_samples = samples;
        let cut = common::run(&s, Method::PathTrace, &terms, frames, &MsSource::None, 9);
        for t in terms {
            let (a, ea) = image_sum(&cut, &[t]);
            let (b, eb) = image_sum(&whole, &[t]);
            let se = (ea * ea + eb * eb).sqrt();
            println!(
                "{t:?}, light samples {samples}: orders 1-2 alone {a:.4} ± {ea:.4}, whole {b:.4} ± {eb:.4}"
            );
            assert!(
                (a - b).abs() < 4.0 * se,
                "{t:?}, light samples {samples}: {a:.4} against {b:.4}, {:.1} standard errors",
                (a - b).abs() / se
            );
            // With light samples the test sees a 9 % shortfall.
            assert!(
                se < precision * b,
                "{t:?}: standard error {se:.4} of {b:.4}"
            );
        }
    }
}
