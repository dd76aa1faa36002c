//! Helpers shared by the renderer's test binaries.

// Each test binary compiles this module and uses a subset of it.
#![allow(dead_code)]

use msnet_artifacts::scene::{LoadedScene, parse_scene, parse_scene_in};
use msnet_render::{Accumulated, Method, MsSource, RenderConfig, RenderScene, Term, render};
use msnet_table::grid::Grid;

/// A fixture scene (`fixtures/scenes/NAME.json`) at `size` × `size` pixels.
pub fn fixture(name: &str, size: u32) -> LoadedScene {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/scenes");
    let text = std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["camera"]["width"] = size.into();
    v["camera"]["height"] = size.into();
    parse_scene_in(&v.to_string(), Some(&dir)).unwrap()
}

/// Compare two renders' image sums of `term` (the frames are independent, the pixels of one frame are not, so the
/// error comes from the spread of whole frames): returns (sum a, sum b, combined standard error).
pub fn image_sums(
    a: &msnet_render::Accumulated,
    b: &msnet_render::Accumulated,
    term: msnet_render::Term,
) -> (f64, f64, f64) {
    let ((sa, ea), (sb, eb)) = (a.image_sum(term), b.image_sum(term));
    let (ea, eb) = (
        ea.expect("two frames or more"),
        eb.expect("two frames or more"),
    );
    (sa, sb, (ea * ea + eb * eb).sqrt())
}

pub fn scene(medium: &str, lights: &str, extra: &str, size: u32) -> RenderScene {
    let text = format!(
        r#"{{"camera": {{"origin": [0, 0.6, 5], "target": [0, -0.2, 0], "up": [0, 1, 0], "fov_y_deg": 40, "width": {size}, "height": {size}}},
            "medium": {medium}, "lights": [{lights}] {extra}}}"#
    );
    RenderScene::new(&parse_scene(&text).unwrap())
}

pub const POINT: &str = r#"{"type": "point", "position": [2, 3, 2], "intensity": [30, 30, 30]}"#;
pub const FLOOR: &str = r#", "surfaces": [{"shape": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "size": 10, "albedo": [0.5, 0.5, 0.5]}]"#;

pub fn medium(g: f64) -> String {
    format!(
        r#"{{"sigma_s": [2.55, 3.21, 3.77], "sigma_a": [0.0011, 0.0024, 0.014], "g": {g}, "boundary": {{"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}}}}"#
    )
}

pub fn run(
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
        seed,
        ..RenderConfig::default()
    };
    render(scene, ms, &config, &|_| {})
}

/// Pseudo-random networks of the paper's architecture on grid `g` (a smooth J for tests that need one).
pub fn networks_on(g: &Grid, amplitude: f32, seed: u32) -> msnet_weights::CompactModel {
    use msnet_weights::network::{ChannelNet, InputWarp, Normalization, PAPER_ARCHITECTURE};
    let norm = Normalization {
        warp: InputWarp::SignedSqrt,
        input_min: [g.rho.min(), g.z.min(), g.theta.min(), g.phi.min()].map(|v| v as f32),
        input_max: [g.rho.max(), g.z.max(), g.theta.max(), g.phi.max()].map(|v| v as f32),
        output_shift: 0.02_f32.ln(),
        output_scale: 0.5,
    };
    msnet_weights::CompactModel::new(std::array::from_fn(|c| {
        ChannelNet::pseudo_random(PAPER_ARCHITECTURE, norm, amplitude, seed + c as u32)
    }))
    .unwrap()
}
