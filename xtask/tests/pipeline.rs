//! The pipeline driven as a user drives it: the `xtask` binary with the stage binaries that `cargo test
//! --workspace` built (target/<profile>/msnet-*), each test in its own output folder.
//!
//! - the regression gate passes, and fails once the weights are perturbed;
//! - a second run does nothing; a changed material re-runs everything downstream of it; a changed camera re-runs
//!   the renders but not the table or the training;
//! - a run killed halfway resumes without corrupt artifacts;
//! - a pure absorber and an optically thin scene get plans that skip what they do not need.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn xtask(args: &[&str]) -> Command {
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_xtask"));
    let dir = exe.parent().unwrap().to_path_buf();
    let mut c = Command::new(&exe);
    c.args(args);
    let stages = [
        "msnet-precompute",
        "msnet-train",
        "msnet-weights",
        "msnet-render",
    ];
    if stages.iter().all(|b| dir.join(b).exists()) {
        c.env("MSNET_BIN_DIR", &dir);
    }
    c
}

fn run_ok(args: &[&str]) -> Output {
    let out = xtask(args).output().unwrap();
    assert!(
        out.status.success(),
        "xtask {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("xtask-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The plan of the last run: stage → status.
fn plan(out: &Path) -> Vec<(String, String)> {
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    report["plan"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p[0].as_str().unwrap().to_string(),
                p[1].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

fn status<'a>(plan: &'a [(String, String)], stage: &str) -> &'a str {
    &plan
        .iter()
        .find(|p| p.0 == stage)
        .unwrap_or_else(|| panic!("no stage {stage} in {plan:?}"))
        .1
}

#[test]
fn the_gate_passes_and_fails_once_the_weights_are_perturbed() {
    let out = tmp("gate");
    let o = out.to_str().unwrap();
    let first = run_ok(&["gate", "--out", o]);
    println!("{}", String::from_utf8_lossy(&first.stdout));
    // Make the compressed render wrong on purpose: every network's output × 1.3.
    let path = out.join("weights/weights.msnn");
    let mut model = msnet_weights::CompactModel::read(&path).unwrap();
    for net in &mut model.channels {
        net.norm.output_shift += 1.3_f32.ln();
    }
    model.write(&path).unwrap();
    let second = xtask(&["gate", "--out", o]).output().unwrap();
    let stderr = String::from_utf8_lossy(&second.stderr);
    println!("{}\n{stderr}", String::from_utf8_lossy(&second.stdout));
    assert!(
        !second.status.success(),
        "the gate passed perturbed weights"
    );
    assert!(
        stderr.contains("regression gate failed")
            && stderr.contains("decoded")
            && stderr.contains("network"),
        "{stderr}"
    );
    assert!(
        !stderr.contains("table: full-table"),
        "the full-table render did not change: {stderr}"
    );
}

#[test]
fn reruns_do_only_what_changed_inputs_need() {
    let out = tmp("rerun");
    let material = out.join("milk.json");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../fixtures/materials/wholemilk.json"
    ))
    .unwrap();
    std::fs::write(&material, &text).unwrap();
    let (o, m) = (out.join("p"), material.to_str().unwrap().to_string());
    let args = |size: &'static str| -> Vec<String> {
        [
            "pipeline",
            "--quality",
            "quick",
            "--seconds",
            "0.1",
            "--size",
            size,
            "--material",
            &m,
            "--out",
            o.to_str().unwrap(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let run = |size: &'static str| {
        let a = args(size);
        run_ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
        plan(&o)
    };
    let first = run("24");
    assert!(first.iter().all(|p| p.1 == "run"), "{first:?}");
    let second = run("24");
    assert!(
        second.iter().all(|p| p.1 == "up to date (cached)"),
        "{second:?}"
    );
    // Another material: everything downstream of it runs again (all stages are).
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["sigma_a"][0] = serde_json::json!(v["sigma_a"][0].as_f64().unwrap() * 2.0);
    std::fs::write(&material, v.to_string()).unwrap();
    let third = run("24");
    assert!(third.iter().all(|p| p.1 == "run"), "{third:?}");
    // Another camera (image size): the renders run, the table and the networks do not.
    let fourth = run("20");
    assert_eq!(status(&fourth, "precompute"), "up to date (cached)");
    assert_eq!(status(&fourth, "train"), "up to date (cached)");
    assert_eq!(status(&fourth, "reference"), "run");
    assert_eq!(status(&fourth, "vrl+network 0.1 s"), "run");
}

#[test]
fn a_killed_run_resumes_without_corrupt_artifacts() {
    use std::os::unix::process::CommandExt;
    let out = tmp("kill");
    let o = out.to_str().unwrap();
    let args = [
        "pipeline",
        "--quality",
        "quick",
        "--seconds",
        "0.1",
        "--size",
        "24",
        "--out",
        o,
    ];
    let mut child = xtask(&args)
        .process_group(0)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Kill the whole process group (xtask and its running stage) as soon as the precompute stage is stamped done:
    // during the training.
    let start = std::time::Instant::now();
    while !out.join(".stamp-precompute").exists() && start.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let killed = Command::new("kill")
        .args(["-s", "KILL", "--", &format!("-{}", child.id())])
        .status()
        .unwrap();
    assert!(killed.success());
    let _ = child.wait();
    assert!(
        !out.join("report.json").exists(),
        "the run finished before it was killed"
    );
    run_ok(&args);
    let p = plan(&out);
    assert_eq!(status(&p, "precompute"), "up to date (cached)", "{p:?}");
    assert_eq!(status(&p, "train"), "run", "{p:?}");
    assert!(
        out.join("weights/weights.msnn").exists() && out.join("renders/gate-network.json").exists()
    );
}

#[test]
fn absorbing_and_thin_scenes_skip_what_they_do_not_need() {
    for (scene, skipped_because) in [
        ("absorber", "does not scatter"),
        ("thin-slab", "negligible"),
    ] {
        let (_, p) = quick_pipeline_on(&format!("{scene}.json"), 16);
        println!("{scene}: {p:?}");
        assert!(
            status(&p, "precompute").starts_with("skipped")
                && status(&p, "precompute").contains(skipped_because),
            "{p:?}"
        );
        assert!(status(&p, "train").starts_with("skipped"), "{p:?}");
        assert!(
            p.iter()
                .all(|s| !s.0.starts_with("vrl+") || s.1.starts_with("skipped")),
            "{p:?}"
        );
        assert_eq!(status(&p, "vrl 0.1 s"), "run");
    }
}

/// The quick pipeline at `size`² and 0.1 s on the fixture `fixtures/scenes/NAME.json` (its files named relative
/// to it), in a fresh folder: its output folder and plan.
/// `cargo xtask pipeline --quality quick` on a fixture scene (`file`: its name in fixtures/scenes, JSON or XML).
fn quick_pipeline_on(file: &str, size: u32) -> (PathBuf, Vec<(String, String)>) {
    let name = file.rsplit_once('.').map_or(file, |(stem, _)| stem);
    let file = format!("{}/../fixtures/scenes/{file}", env!("CARGO_MANIFEST_DIR"));
    let out = tmp(name);
    run_ok(&[
        "pipeline",
        "--scene",
        &file,
        "--quality",
        "quick",
        "--seconds",
        "0.1",
        "--size",
        &size.to_string(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let p = plan(&out);
    (out, p)
}

/// A mesh scene runs the whole pipeline: the table sized and calibrated for it (a sphere of its mean chord), and
/// the fast method beside the path tracer.
#[test]
fn a_mesh_scene_runs_the_whole_pipeline() {
    let (out, p) = quick_pipeline_on("mesh-sphere.json", 12);
    assert_eq!(status(&p, "precompute"), "run", "{p:?}");
    assert_eq!(status(&p, "pt 0.1 s"), "run", "{p:?}");
    assert_eq!(status(&p, "vrl+network 0.1 s"), "run", "{p:?}");
    let table: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("table/table.json")).unwrap())
            .unwrap();
    let method = table["boundary-calibration"]["method"].as_str().unwrap();
    assert!(method.contains("mean chord"), "{method}");
}

/// A Mitsuba 3 XML scene (a rotated mesh, a point light, a floor) runs the whole pipeline as the JSON scene it
/// maps onto.
#[test]
fn a_mitsuba_xml_scene_runs_the_whole_pipeline() {
    let (out, p) = quick_pipeline_on("torus-tilted.xml", 12);
    assert_eq!(status(&p, "precompute"), "run", "{p:?}");
    assert_eq!(status(&p, "vrl+network 0.1 s"), "run", "{p:?}");
    let scene: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("scene.json")).unwrap()).unwrap();
    assert!(
        scene["medium"]["boundary"]["to_world"].is_array(),
        "{scene}"
    );
}

/// A scene with a dielectric boundary runs the fast method with the table and the networks (camera paths and
/// camera-driven entry points), and leaves out the light-path methods, saying why.
#[test]
fn a_dielectric_scene_runs_the_fast_method_without_light_paths() {
    let (out, p) = quick_pipeline_on("milk-sphere-dielectric.json", 12);
    assert_eq!(status(&p, "precompute"), "run", "{p:?}");
    assert_eq!(status(&p, "pt 0.1 s"), "run", "{p:?}");
    assert_eq!(status(&p, "vrl+network 0.1 s"), "run", "{p:?}");
    assert!(
        status(&p, "vrl-all, paper+network").contains("do not refract"),
        "{p:?}"
    );
    let table: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("table/table.json")).unwrap())
            .unwrap();
    let scale = &table["boundary-calibration"]["dielectric"]["k-scale"];
    assert!(scale.as_array().is_some_and(|s| s.len() == 3), "{table}");
}
