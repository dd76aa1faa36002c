//! The extreme cases of DESIGN.md §8 through both renderers: dense and tenuous media, strongly forward and
//! backward scattering, lights and cameras inside the medium, and a stiff medium where light-driven VRLs fail.

mod common;

use common::{FLOOR, POINT, medium, run, scene};

use msnet_artifacts::scene::parse_scene;
use msnet_render::{Accumulated, Method, MsSource, RenderConfig, RenderScene, Term, render};

/// The same few frames with both methods, for the finiteness checks.
fn both_methods(s: &RenderScene, terms: &[Term], seed: u64) -> [Accumulated; 2] {
    [Method::PathTrace, Method::Fast].map(|method| run(s, method, terms, 4, &MsSource::None, seed))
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

/// A stiff medium (σt = 10⁶ per scene unit, a sphere 10⁶ mfp across): the fast method's default orders 1 and 2
/// (`LowOrders::for_scene`: camera paths there) keep the path tracer's finite, non-zero order 2. VRLs cannot:
/// their light paths enter the sphere at random over its lit side, and a VRL lights a camera ray only if it
/// enters within a few mean free paths (10⁻⁶) of it, so in practice none does (a sampling limit, not an
/// underflow; msnet-render warns when VRLs are asked for in such a medium).
#[test]
fn the_default_low_orders_keep_order_2_in_a_stiff_medium() {
    let m = r#"{"sigma_s": [9e5, 9e5, 9e5], "sigma_a": [1e5, 1e5, 1e5], "g": 0.3, "boundary": {"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}}"#;
    let s = scene(m, POINT, "", 16);
    assert_eq!(
        msnet_render::LowOrders::for_scene(&s),
        msnet_render::LowOrders::Path
    );
    let terms = [Term::Order1, Term::Order2];
    let pt = run(&s, Method::PathTrace, &terms, 256, &MsSource::None, 21);
    let fast = render(
        &s,
        &MsSource::None,
        &RenderConfig {
            terms: terms.to_vec(),
            frames: 256,
            seed: 22,
            low_orders: msnet_render::LowOrders::for_scene(&s),
            ..RenderConfig::default()
        },
        &|_| {},
    );
    for term in terms {
        let (a, b, sigma) = common::image_sums(&pt, &fast, term);
        println!("{term:?}: path tracer {a:.5e}, fast {b:.5e} ± {sigma:.2e}");
        assert!(
            a > 0.0 && b > 0.0 && a.is_finite() && b.is_finite(),
            "{term:?}: {a} {b}"
        );
        assert!(
            (a - b).abs() < 4.0 * sigma,
            "{term:?}: {a} vs {b} ± {sigma}"
        );
    }
}
