//! Bad flags and files through msnet-train, msnet-weights and msnet-render, each run under a memory limit and a
//! timeout: a clean nonzero exit naming the problem, checked before the first write (no output replaces an input,
//! a refused run leaves the previous outputs as they were), or a finite valid result. Precompute, `--help` and the
//! format suite's mutations through the renderer are `binaries.rs`; kills are `kills.rs`.

mod bins;

use std::path::Path;

use bins::*;
use msnet_tests::temp_dir;

/// A tiny table and networks trained on it briefly, in a fresh folder: the inputs of the stages after precompute.
struct Trained {
    dir: std::path::PathBuf,
    table: std::path::PathBuf,
    weights_dir: std::path::PathBuf,
    weights: std::path::PathBuf,
}

fn trained(runs: &mut Runs, tag: &str) -> Trained {
    let dir = temp_dir(tag);
    let table = dir.join("table");
    precompute(runs, &table, "1");
    let weights_dir = dir.join("weights");
    runs.success(
        "msnet-train",
        &[
            "--table",
            &s(&table),
            "--out",
            &s(&weights_dir),
            "--iterations",
            "100",
            "--batch",
            "64",
        ],
    );
    let weights = weights_dir.join("weights.msnn");
    Trained {
        dir,
        table,
        weights_dir,
        weights,
    }
}

/// A copy of `table`'s values whose table.json declares 4001 φ points: a grid its data does not fit.
fn table_with_a_huge_phi_axis(dir: &Path, table: &Path) -> std::path::PathBuf {
    let mut big = table_meta(table);
    for c in 0..3 {
        big["axes"][c]["phi"] = serde_json::json!(
            (0..=4000)
                .map(|i| i as f64 * std::f64::consts::PI / 4000.0)
                .collect::<Vec<_>>()
        );
    }
    let big_dir = dir.join("big-like");
    std::fs::create_dir_all(&big_dir).unwrap();
    std::fs::copy(table.join("table.npy"), big_dir.join("table.npy")).unwrap();
    std::fs::write(big_dir.join("table.json"), big.to_string()).unwrap();
    big_dir
}

/// `msnet-weights eval` of `weights` at an ordinary query succeeds and prints no NaN or infinity.
fn eval_is_finite(runs: &mut Runs, weights: &Path) {
    let run = runs.success(
        "msnet-weights",
        &["eval", &s(weights), "1", "0.5", "1", "1"],
    );
    assert!(
        !run.stdout.contains("NaN") && !run.stdout.contains("inf"),
        "{}",
        run.stdout
    );
}

/// The weights.json in `weights_dir` rewritten with another format version; returns the good text to restore.
fn with_weights_format_version_2(weights_dir: &Path) -> String {
    let meta_path = weights_dir.join("weights.json");
    let good_meta = std::fs::read_to_string(&meta_path).unwrap();
    std::fs::write(
        &meta_path,
        good_meta.replace("\"format-version\": 1", "\"format-version\": 2"),
    )
    .unwrap();
    good_meta
}

#[test]
fn train_refuses_absurd_flags_and_extreme_axes_before_writing() {
    let dir = temp_dir("bin-train");
    let mut runs = Runs::new("msnet-train");
    let table = dir.join("table");
    precompute(&mut runs, &table, "1");
    let t = s(&table);
    let weights_dir = dir.join("weights");
    let w_dir = s(&weights_dir);

    // msnet-train: absurd flags, a table with extreme axes.
    runs.error(
        "msnet-train",
        &[
            "--table",
            &t,
            "--out",
            &w_dir,
            "--batch",
            "18446744073709551615",
        ],
        &["--batch"],
    );
    runs.error(
        "msnet-train",
        &[
            "--table",
            &t,
            "--out",
            &w_dir,
            "--iterations",
            "1000000000",
            "--batch",
            "100000",
        ],
        &["--iterations", "--batch"],
    );
    for (flag, value) in [
        ("--emphasis", "NaN"),
        ("--average", "1.5"),
        ("--learning-rate", "0"),
        ("--huber", "NaN"),
    ] {
        runs.error(
            "msnet-train",
            &["--table", &t, "--out", &w_dir, flag, value],
            &[flag],
        );
    }
    let extreme = dir.join("extreme-table");
    let mut meta = table_meta(&table);
    for c in 0..3 {
        for e in meta["axes"][c]["rho"].as_array_mut().unwrap() {
            *e = (e.as_f64().unwrap() * 1e40).into();
        }
    }
    table_with_meta(&table, &extreme, &meta.to_string());
    runs.error(
        "msnet-train",
        &[
            "--table",
            &s(&extreme),
            "--out",
            &w_dir,
            "--iterations",
            "5",
            "--batch",
            "16",
        ],
        &["table.json", "rho"],
    );
    // The image-pair loss: a weight that is not finite, and one asked of a table without the boundary calibration that
    // gives the pairs their extrapolation distance.
    runs.error(
        "msnet-train",
        &["--table", &t, "--out", &w_dir, "--pair-weight", "inf"],
        &["--pair-weight"],
    );
    let uncalibrated = dir.join("uncalibrated-table");
    let mut meta = table_meta(&table);
    assert!(
        meta.as_object_mut()
            .unwrap()
            .remove("boundary-calibration")
            .is_some()
    );
    table_with_meta(&table, &uncalibrated, &meta.to_string());
    runs.error(
        "msnet-train",
        &[
            "--table",
            &s(&uncalibrated),
            "--out",
            &w_dir,
            "--pair-weight",
            "1",
            "--iterations",
            "5",
            "--batch",
            "16",
        ],
        &["--pair-weight", "boundary-calibration"],
    );
    assert!(!weights_dir.exists(), "a refused training wrote its folder");
    runs.success(
        "msnet-train",
        &[
            "--table",
            &t,
            "--out",
            &w_dir,
            "--iterations",
            "100",
            "--batch",
            "64",
        ],
    );
    // The fourth-root warp is written into the header (byte 13 = 2) and evaluates to a finite J.
    let fourth = dir.join("fourth-root");
    runs.success(
        "msnet-train",
        &[
            "--table",
            &t,
            "--out",
            &s(&fourth),
            "--iterations",
            "20",
            "--batch",
            "64",
            "--warp",
            "signed-fourth-root",
        ],
    );
    let msnn = fourth.join("weights.msnn");
    assert_eq!(std::fs::read(&msnn).unwrap()[13], 2);
    eval_is_finite(&mut runs, &msnn);
    runs.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Non-finite arguments, a decode over its own table, a grid its data do not fit, another weights.json version.
#[test]
fn weights_refuse_bad_arguments_and_outputs_over_a_table() {
    let mut runs = Runs::new("msnet-weights");
    let Trained {
        dir,
        table,
        weights_dir,
        weights,
    } = trained(&mut runs, "bin-weights");
    let t = s(&table);
    let wf = s(&weights);

    // msnet-weights: NaN arguments, a decode onto its own --like table, a grid that does not fit its data.
    for args in [
        ["NaN", "0", "1", "1"],
        ["1", "inf", "1", "1"],
        ["-1", "0", "1", "1"],
        ["1", "0", "NaN", "1"],
    ] {
        let mut a = vec!["eval", wf.as_str(), "--"];
        a.extend(args);
        runs.error("msnet-weights", &a, &["="]);
    }
    eval_is_finite(&mut runs, &weights);
    let before = files_of(&table);
    runs.error(
        "msnet-weights",
        &["decode", &wf, "--like", &t, "--out", &t],
        &["--out", "overwrite"],
    );
    runs.error(
        "msnet-weights",
        &[
            "decode",
            &wf,
            "--like",
            &s(&table.join("table.json")),
            "--out",
            &format!("{t}/."),
        ],
        &["--out"],
    );
    assert_eq!(
        files_of(&table),
        before,
        "a refused decode changed the table"
    );
    let big_dir = table_with_a_huge_phi_axis(&dir, &table);
    runs.error(
        "msnet-weights",
        &[
            "decode",
            &wf,
            "--like",
            &s(&big_dir),
            "--out",
            &s(&dir.join("decoded")),
        ],
        &["table.npy", "bytes"],
    );
    // weights.json of another format version: refused where it is read.
    with_weights_format_version_2(&weights_dir);
    runs.error(
        "msnet-weights",
        &["inspect", &wf],
        &["weights.json", "format-version"],
    );
    runs.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bad references, outputs over inputs, absurd sizes and extreme weights: refused before the first write.
#[test]
fn render_refuses_bad_inputs_before_writing() {
    let mut runs = Runs::new("msnet-render");
    let Trained {
        dir,
        table,
        weights_dir,
        weights,
    } = trained(&mut runs, "bin-render");
    let t = s(&table);
    let wf = s(&weights);
    let big_dir = table_with_a_huge_phi_axis(&dir, &table);
    let before = files_of(&table);

    // msnet-render: a first good render, then bad references that must leave it untouched.
    let scene = tiny_scene(&dir, 12, 10);
    let sc = s(&scene);
    // --ms decoded takes only the grid of --table: checked against that table's data before it is allocated.
    let decoded_out = s(&dir.join("decoded-render").join("img.exr"));
    runs.error(
        "msnet-render",
        &[
            "--scene",
            &sc,
            "--out",
            &decoded_out,
            "--ms",
            "decoded",
            "--table",
            &s(&big_dir),
            "--weights",
            &wf,
            "--spp",
            "1",
        ],
        &["table.npy", "bytes"],
    );
    let render_dir = dir.join("render");
    std::fs::create_dir_all(&render_dir).unwrap();
    let out = render_dir.join("img.exr");
    let o = s(&out);
    let base = [
        "--scene",
        sc.as_str(),
        "--out",
        o.as_str(),
        "--method",
        "pt",
        "--spp",
        "2",
    ];
    runs.success("msnet-render", &base);
    let rendered = files_of(&render_dir);
    let refs = dir.join("refs");
    std::fs::create_dir_all(&refs).unwrap();
    let (w, h) = (12, 10);
    let write = |name: &str, f: &dyn Fn(usize) -> f64| {
        let p = refs.join(name);
        let px: Vec<f64> = (0..w * h * 3).map(f).collect();
        msnet_render::image::write_exr(&p, w, h, &px).unwrap();
        p
    };
    let nan = write("nan.exr", &|i| if i == 17 { f64::NAN } else { 1.0 });
    let inf = write("inf.exr", &|i| if i == 3 { f64::INFINITY } else { 1.0 });
    let zero = write("zero.exr", &|_| 0.0);
    let small = {
        let p = refs.join("small.exr");
        msnet_render::image::write_exr(&p, 4, 4, &[1.0; 48]).unwrap();
        p
    };
    let huge = {
        // The 12x10 reference with its data window declaring 60001 x 60001 pixels.
        let good = write("good.exr", &|_| 1.0);
        let mut b = std::fs::read(&good).unwrap();
        let key = b"dataWindow\0box2i\0";
        let at = b.windows(key.len()).position(|x| x == key).unwrap() + key.len() + 4;
        b[at + 8..at + 12].copy_from_slice(&60_000i32.to_le_bytes());
        b[at + 12..at + 16].copy_from_slice(&60_000i32.to_le_bytes());
        let p = refs.join("huge.exr");
        std::fs::write(&p, b).unwrap();
        p
    };
    let truncated = {
        let b = std::fs::read(refs.join("good.exr")).unwrap();
        let p = refs.join("truncated.exr");
        std::fs::write(&p, &b[..b.len() / 2]).unwrap();
        p
    };
    for (reference, names) in [
        (&nan, vec!["nan.exr", "NaN"]),
        (&inf, vec!["inf.exr", "inf"]),
        (&zero, vec!["zero.exr", "zero"]),
        (&small, vec!["small.exr", "4x4"]),
        (&huge, vec!["huge.exr", "60001x60001"]),
        (&truncated, vec!["truncated.exr"]),
        (&refs.join("missing.exr"), vec!["missing.exr"]),
    ] {
        for flag in ["--reference", "--compare-to"] {
            let r = s(reference);
            let mut a = base.to_vec();
            a.extend([flag, r.as_str()]);
            let run = runs.error(
                "msnet-render",
                &a,
                &names.iter().map(|n| &**n).collect::<Vec<_>>(),
            );
            assert!(run.seconds < 20.0, "{flag} {r}: {:.1} s", run.seconds);
        }
    }
    assert_eq!(
        files_of(&render_dir),
        rendered,
        "a render with a bad reference replaced its outputs"
    );
    // Outputs that would replace an input.
    for out in [
        table.join("table.npy"),
        table.join("table_stderr.npy"),
        table.join("table.exr"),
        weights_dir.join("weights.exr"),
    ] {
        let mut a = vec!["--scene", sc.as_str(), "--out"];
        let os = s(&out);
        a.push(&os);
        a.extend([
            "--ms",
            "table",
            "--table",
            t.as_str(),
            "--weights",
            wf.as_str(),
            "--spp",
            "1",
        ]);
        runs.error("msnet-render", &a, &["--out", "overwrite"]);
    }
    runs.error(
        "msnet-render",
        &["--scene", &sc, "--out", &t, "--spp", "1"],
        &["--out", "a folder"],
    );
    assert_eq!(
        files_of(&table),
        before,
        "a refused render changed the table"
    );
    // Sizes: at the validator's cap, and flags whose product is absurd.
    let capped = tiny_scene(&dir, 16384, 16384);
    runs.error(
        "msnet-render",
        &["--scene", &s(&capped), "--out", &o, "--method", "pt"],
        &["16384x16384", "memory"],
    );
    runs.error(
        "msnet-render",
        &[
            "--scene",
            &sc,
            "--out",
            &o,
            "--spp",
            "18446744073709551615",
            "--ms",
            "none",
        ],
        &["--spp", "limit"],
    );
    runs.error(
        "msnet-render",
        &[
            "--scene",
            &sc,
            "--out",
            &o,
            "--light-paths",
            "18446744073709551615",
            "--ms",
            "none",
        ],
        &["--light-paths", "memory"],
    );
    runs.error(
        "msnet-render",
        &["--scene", &sc, "--out", &o, "--time-budget", "NaN"],
        &["--time-budget"],
    );
    // Weights with a valid checksum and extreme normalisation; weights.json of another version.
    let mut b = std::fs::read(&weights).unwrap();
    b[20 + 32..20 + 36].copy_from_slice(&1e30_f32.to_le_bytes());
    let n = b.len() - 4;
    let crc = msnet_weights::format::crc32(&b[..n]);
    b[n..].copy_from_slice(&crc.to_le_bytes());
    let extreme_w = dir.join("extreme.msnn");
    std::fs::write(&extreme_w, b).unwrap();
    runs.error(
        "msnet-render",
        &[
            "--scene",
            &sc,
            "--out",
            &o,
            "--ms",
            "network",
            "--weights",
            &s(&extreme_w),
            "--spp",
            "1",
        ],
        &["extreme.msnn", "output shift"],
    );
    let good_meta = with_weights_format_version_2(&weights_dir);
    runs.error(
        "msnet-render",
        &[
            "--scene",
            &sc,
            "--out",
            &o,
            "--ms",
            "network",
            "--weights",
            &wf,
            "--spp",
            "1",
        ],
        &["weights.json", "format-version"],
    );
    std::fs::write(weights_dir.join("weights.json"), &good_meta).unwrap();
    assert_eq!(
        files_of(&render_dir),
        rendered,
        "a refused render replaced its outputs"
    );
    // And the good inputs still work: a finite render against a good reference.
    let good = s(&refs.join("good.exr"));
    let mut a = base.to_vec();
    a.extend(["--reference", good.as_str()]);
    runs.success("msnet-render", &a);
    let sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(render_dir.join("img.json")).unwrap())
            .unwrap();
    assert!(
        sidecar["rel-rmse"].as_f64().is_some_and(f64::is_finite),
        "{sidecar}"
    );
    runs.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn vrls_in_a_medium_too_dense_for_them_render_finite_with_a_warning() {
    let dir = temp_dir("bin-dense");
    let mut runs = Runs::new("msnet-render, dense medium");
    let scene = tiny_scene(&dir, 12, 10);
    // VRLs in a medium too dense for them (sigma_t = 1e6: order 2 exactly 0, the path tracer's 0.0143): a
    // finite render and a warning that says why, not a silent dark image.
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&scene).unwrap()).unwrap();
    v["medium"] = serde_json::json!({"sigma_s": [1e6, 1e6, 1e6], "sigma_a": [0.0, 0.0, 0.0], "g": 0.0,
        "boundary": {"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}});
    let dense = dir.join("dense-scene.json");
    std::fs::write(&dense, v.to_string()).unwrap();
    let dense_out = s(&dir.join("dense").join("img.exr"));
    let run = runs.success(
        "msnet-render",
        &[
            "--scene",
            &s(&dense),
            "--out",
            &dense_out,
            "--method",
            "vrl",
            "--low-orders",
            "vrl",
            "--ms",
            "none",
            "--orders",
            "2",
            "--spp",
            "2",
        ],
    );
    assert!(
        run.stderr.contains("warning: VRLs carry order 2"),
        "{}",
        run.stderr
    );
    runs.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}
