//! Helpers shared by the renderer's test binaries.

use msnet_artifacts::scene::{LoadedScene, parse_scene};

/// A fixture scene (`fixtures/scenes/NAME.json`) at `size` × `size` pixels.
pub fn fixture(name: &str, size: u32) -> LoadedScene {
    let text = std::fs::read_to_string(format!(
        "{}/../../fixtures/scenes/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["camera"]["width"] = size.into();
    v["camera"]["height"] = size.into();
    parse_scene(&v.to_string()).unwrap()
}
