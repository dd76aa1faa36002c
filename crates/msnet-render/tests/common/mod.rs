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
