//! Stiff and extreme cases through the stage binaries (DESIGN.md §8): where a result is known to be unreliable,
//! the binary says so. Malformed inputs are `binaries.rs`; kills are `kills.rs`.

mod bins;

use bins::*;
use msnet_tests::temp_dir;

/// A stiff case is not a silent one (DESIGN.md §8): order ≥ 3 from a table in a medium that hardly absorbs and is
/// 133 mfp across gets a warning that says why it is unreliable, for the image model and for the infinite model;
/// the default thick sphere (albedo 0.9996, 34 mfp) renders without one.
#[test]
fn order3_in_a_non_absorbing_medium_many_mfp_across_is_warned_about() {
    let dir = temp_dir("stiff-warning");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tiny_scene(&dir, 4, 4)).unwrap()).unwrap();
    v["medium"] = serde_json::json!({
        "sigma_s": [100, 100, 100], "sigma_a": [0, 0, 0], "g": 0.0,
        "boundary": v["medium"]["boundary"].clone(), "interface": "index_matched"
    });
    let scene = dir.join("stiff.json");
    std::fs::write(&scene, v.to_string()).unwrap();
    let mut runs = Runs::new("stiff warning");
    let table = dir.join("table");
    runs.success(
        "msnet-precompute",
        &[
            "--scene",
            &s(&scene),
            "--out",
            &s(&table),
            "--grid",
            "8x8x4x2",
            "--photons",
            "16",
            "--calibration-photons",
            "0",
        ],
    );
    for model in ["images", "infinite"] {
        let run = runs.success(
            "msnet-render",
            &[
                "--scene",
                &s(&scene),
                "--ms",
                "table",
                "--table",
                &s(&table),
                "--orders",
                "3+",
                "--spp",
                "1",
                "--ms-boundary",
                model,
                "--boundary-k",
                "0.5",
                "--out",
                &s(&dir.join(format!("{model}.exr"))),
            ],
        );
        assert!(
            run.stderr
                .contains("warning: order >= 3 in a medium of albedo 1.00000")
                && run.stderr.contains("unreliable"),
            "{model}: {}",
            run.stderr
        );
    }
    let thick = tiny_scene(&dir, 4, 4);
    let thick_table = dir.join("thick-table");
    precompute(&mut runs, &thick_table, "3");
    let run = runs.success(
        "msnet-render",
        &[
            "--scene",
            &s(&thick),
            "--ms",
            "table",
            "--table",
            &s(&thick_table),
            "--orders",
            "3+",
            "--spp",
            "1",
            "--boundary-k",
            "0.5",
            "--out",
            &s(&dir.join("thick.exr")),
        ],
    );
    assert!(!run.stderr.contains("unreliable"), "{}", run.stderr);
    runs.finish();
}
