//! Malformed inputs and absurd flags through the stage binaries, each run under a memory limit and a timeout:
//! a clean nonzero exit with a message naming the problem (printed once), or a finite valid result; never a
//! panic, an abort or a hang. Here: `--help`, precompute (and its `--events` budget's photon count), and the
//! format suite's mutations through the renderer;
//! train, weights and render's own flags and files (checked before the first write) are `stage_inputs.rs`;
//! killing the stages while they write is `kills.rs`.

mod bins;

use std::path::Path;

use bins::*;
use msnet_tests::{Outcome, temp_dir, workspace_root};

#[test]
fn help_shows_each_binarys_own_text() {
    let mut runs = Runs::new("help");
    for (bin, text) in [
        ("msnet-precompute", "Precompute the order >= 3"),
        ("msnet-train", "Train one 4-20-20-1"),
        ("msnet-weights", "Inspect, evaluate or decode"),
        ("msnet-render", "Render a scene"),
    ] {
        let run = runs.success(bin, &["--help"]);
        assert!(run.stdout.contains(text), "{bin} --help:\n{}", run.stdout);
        // Every flag has text of its own: on its line, or on the next (clap's layout for long help).
        let lines: Vec<&str> = run.stdout.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            let t = line.trim_start();
            if !t.starts_with('-') || t.starts_with("-h") || t.starts_with("-V") {
                continue;
            }
            let own = t.split_whitespace().count() > 2;
            let next = lines.get(i + 1).map(|l| l.trim_start()).unwrap_or("");
            let below = !next.is_empty() && !next.starts_with('-');
            assert!(own || below, "{bin}: an undocumented flag: {line}");
        }
    }
    runs.finish();
}

#[test]
fn precompute_refuses_absurd_sizes_and_work_quickly() {
    let dir = temp_dir("bin-precompute");
    let out = dir.join("table");
    let o = s(&out);
    let mut runs = Runs::new("msnet-precompute");
    for grid in ["4096x4096x4096x4096", "4096x4096x64x1", "64x100x512x512"] {
        runs.error(
            "msnet-precompute",
            &["--out", &o, "--grid", grid, "--calibration-photons", "0"],
            &["--grid", grid],
        );
    }
    for grid in ["0x1x1x1", "8x1x4x2", "8x8x4", "axbxcxd", "8x8x4x99999"] {
        runs.error(
            "msnet-precompute",
            &["--out", &o, "--grid", grid],
            &["--grid"],
        );
    }
    runs.error(
        "msnet-precompute",
        &["--out", &o, "--photons", "18446744073709551615"],
        &["scattering events", "--max-events"],
    );
    runs.error(
        "msnet-precompute",
        &["--out", &o, "--calibration-photons", "18446744073709551615"],
        &["--calibration-photons", "--max-events"],
    );
    runs.error(
        "msnet-precompute",
        &["--out", &o, "--max-events", "NaN"],
        &["--max-events"],
    );
    for threads in ["0", "1000000000"] {
        runs.error(
            "msnet-precompute",
            &["--out", &o, "--threads", threads],
            &["--threads"],
        );
    }
    for budget in ["-1", "NaN", "inf", "0"] {
        for name in ["--time-budget", "--events"] {
            let flag = format!("{name}={budget}");
            runs.error("msnet-precompute", &["--out", &o, &flag], &[name]);
        }
    }
    runs.error(
        "msnet-precompute",
        &["--out", &o, "--events", "1e8", "--photons", "1000"],
        &["--events", "--photons"],
    );
    // Albedo within 1e-9 of 1 in a medium 2e6 mfp across: walks of ~1e9 events, refused from the estimate
    // (with or without a time budget) instead of running for hours.
    let scene = dir.join("dense.json");
    std::fs::write(
        &scene,
        r#"{"camera": {"origin": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 40, "width": 8, "height": 8},
            "medium": {"sigma_s": [1e6, 1e6, 1e6], "sigma_a": [1e-3, 1e-3, 1e-3], "g": 0.0,
                       "boundary": {"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}},
            "lights": [{"type": "point", "position": [2, 3, 2], "intensity": [1, 1, 1]}]}"#,
    )
    .unwrap();
    for extra in [
        &[][..],
        &["--time-budget", "5"][..],
        &["--events", "1e9"][..],
    ] {
        let mut args = vec![
            "--out",
            &o,
            "--scene",
            scene.to_str().unwrap(),
            "--grid",
            "8x8x4x2",
            "--calibration-photons",
            "0",
        ];
        args.extend_from_slice(extra);
        let run = runs.error("msnet-precompute", &args, &["scattering events", "albedo"]);
        assert!(run.seconds < 20.0, "took {:.1} s to refuse", run.seconds);
    }
    // Damaged material files: one message each, printed once.
    let good = std::fs::read_to_string(workspace_root().join("fixtures/materials/wholemilk.json"))
        .unwrap();
    for (i, text) in [
        good[..good.len() / 2].to_string(),
        good.replace("\"g\": 0.0", "\"g\": 1.0"),
        good.replace("2.55", "-2.55"),
        good.replace("mm^-1", "m^-1"),
        good.replace("\"sigma_a\"", "\"sigma_q\""),
        "".to_string(),
    ]
    .iter()
    .enumerate()
    {
        let path = dir.join(format!("material{i}.json"));
        std::fs::write(&path, text).unwrap();
        runs.error(
            "msnet-precompute",
            &["--out", &o, "--material", &s(&path), "--grid", "8x8x4x2"],
            &[&s(&path)],
        );
    }
    runs.error(
        "msnet-precompute",
        &["--out", &o, "--material", &s(&dir.join("missing.json"))],
        &["missing.json"],
    );
    assert!(!out.exists(), "a refused run wrote {}", out.display());
    runs.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A dielectric boundary: the fast method refuses the estimators whose light paths do not refract by name,
/// before it reads a table or writes anything, and the path tracer renders it.
#[test]
fn render_refuses_light_path_estimators_behind_a_dielectric_boundary() {
    let mut runs = Runs::new("msnet-render (dielectric)");
    let dir = temp_dir("bin-dielectric");
    let scene = tiny_scene(&dir, 12, 10);
    let text = std::fs::read_to_string(&scene).unwrap();
    let glass = dir.join("dielectric.json");
    std::fs::write(
        &glass,
        text.replace("\"index_matched\"", "{\"dielectric\":1.35}"),
    )
    .unwrap();
    assert_ne!(std::fs::read_to_string(&glass).unwrap(), text);
    let (g, out) = (s(&glass), s(&dir.join("render").join("img.exr")));
    let missing = s(&dir.join("no-table"));
    let args = [
        "--scene",
        g.as_str(),
        "--out",
        out.as_str(),
        "--ms",
        "table",
        "--table",
        missing.as_str(),
    ];
    for flags in [["--ms-sources", "light"], ["--low-orders", "vrl"]] {
        let mut refused = args.to_vec();
        refused.extend(flags);
        let named = flags.join(" ");
        runs.error(
            "msnet-render",
            &refused,
            &[named.as_str(), "do not refract"],
        );
        assert!(
            !dir.join("render").exists(),
            "a refused render wrote its folder"
        );
    }
    let mut pt = args[..4].to_vec();
    pt.extend(["--method", "pt", "--spp", "2"]);
    runs.success("msnet-render", &pt);
    runs.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--events` is a work budget: the photons follow from the work estimate (events per walk of the medium and
/// size), so four times the events give four times the photons (up to the multiple of 16 they are rounded to),
/// and table.json records the count used.
#[test]
fn precompute_events_budget_sets_the_photons() {
    let dir = temp_dir("events-budget");
    let scene = tiny_scene(&dir, 4, 4);
    let mut runs = Runs::new("events budget");
    let photons = |runs: &mut Runs, events: &str| -> u64 {
        let out = dir.join(format!("t-{events}"));
        let run = runs.success(
            "msnet-precompute",
            &[
                "--scene",
                &s(&scene),
                "--out",
                &s(&out),
                "--grid",
                "8x8x4x2",
                "--events",
                events,
                "--calibration-photons",
                "0",
            ],
        );
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("table.json")).unwrap())
                .unwrap();
        let n = meta["photons"].as_u64().unwrap();
        assert!(
            run.stderr.contains(&format!("using {n} photons")),
            "{}",
            run.stderr
        );
        n
    };
    let (small, large) = (photons(&mut runs, "1e7"), photons(&mut runs, "4e7"));
    assert!(
        small > 1024,
        "{small} photons: the budget should be above the floor"
    );
    assert!(
        large.abs_diff(4 * small) <= 64,
        "{small} and {large} photons"
    );
    runs.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A sample of the format suite's mutations through the renderer itself: scenes, tables and weights it is given.
#[test]
fn mutated_inputs_through_the_renderer() {
    let dir = temp_dir("bin-mutated");
    let mut runs = Runs::new("msnet-render (mutated inputs)");
    let mut rng = msnet_tests::rng(11);
    let scene = tiny_scene(&dir, 8, 6);
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&scene).unwrap()).unwrap();
    let mut outcomes = [0usize; 2];
    let mut check = |runs: &mut Runs, label: &str, args: &[&str], out: &Path| {
        let run = runs.run("msnet-render", args);
        match run.outcome {
            Outcome::CleanError
                if run.stderr.lines().filter(|l| l.contains("error:")).count() == 1 =>
            {
                runs.clean_errors += 1;
                outcomes[0] += 1;
            }
            Outcome::Success => {
                let meta: serde_json::Value = serde_json::from_str(
                    &std::fs::read_to_string(out.with_extension("json")).unwrap(),
                )
                .unwrap();
                let finite = meta["terms"]
                    .as_object()
                    .unwrap()
                    .values()
                    .all(|t| t["mean"].as_f64().is_some_and(f64::is_finite));
                if finite {
                    runs.successes += 1;
                    outcomes[1] += 1;
                } else {
                    runs.failures
                        .push(format!("{label}: exit 0 with a non-finite term: {meta}"));
                }
            }
            ref o => runs
                .failures
                .push(format!("{label}: {o:?}: {}", run.stderr)),
        }
    };
    // Scenes.
    for (i, (label, text)) in msnet_tests::json_mutations(&doc, &mut rng, 60)
        .iter()
        .enumerate()
    {
        let path = dir.join(format!("scene{i}.json"));
        std::fs::write(&path, text).unwrap();
        let out = dir.join(format!("r{i}.exr"));
        check(
            &mut runs,
            &format!("scene {label}"),
            &[
                "--scene",
                &s(&path),
                "--out",
                &s(&out),
                "--method",
                "pt",
                "--spp",
                "1",
            ],
            &out,
        );
    }
    // Tables and weights given to the fast method.
    let table = dir.join("table");
    precompute(&mut runs, &table, "1");
    let weights = dir.join("weights");
    runs.success(
        "msnet-train",
        &[
            "--table",
            &s(&table),
            "--out",
            &s(&weights),
            "--iterations",
            "50",
            "--batch",
            "32",
        ],
    );
    let meta = table_meta(&table);
    for (i, (label, text)) in msnet_tests::json_mutations(&meta, &mut rng, 30)
        .iter()
        .enumerate()
    {
        let t = dir.join(format!("t{i}"));
        table_with_meta(&table, &t, text);
        let out = dir.join(format!("t{i}.exr"));
        check(
            &mut runs,
            &format!("table.json {label}"),
            &[
                "--scene",
                &s(&scene),
                "--out",
                &s(&out),
                "--ms",
                "table",
                "--table",
                &s(&t),
                "--spp",
                "1",
            ],
            &out,
        );
    }
    let good = std::fs::read(weights.join("weights.msnn")).unwrap();
    for (i, (label, bytes)) in msnet_tests::byte_mutations(&good, &mut rng, 10, 20)
        .iter()
        .enumerate()
    {
        let w = dir.join(format!("w{i}"));
        std::fs::create_dir_all(&w).unwrap();
        std::fs::copy(weights.join("weights.json"), w.join("weights.json")).unwrap();
        // Half of them resealed, so the checks past the checksum are reached.
        let mut b = bytes.clone();
        if i % 2 == 1 && b.len() >= 4 {
            let n = b.len() - 4;
            let crc = msnet_weights::format::crc32(&b[..n]);
            b[n..].copy_from_slice(&crc.to_le_bytes());
        }
        std::fs::write(w.join("weights.msnn"), &b).unwrap();
        let out = dir.join(format!("w{i}.exr"));
        let wf = s(&w.join("weights.msnn"));
        check(
            &mut runs,
            &format!(".msnn {label}"),
            &[
                "--scene",
                &s(&scene),
                "--out",
                &s(&out),
                "--ms",
                "network",
                "--weights",
                &wf,
                "--spp",
                "1",
            ],
            &out,
        );
    }
    println!(
        "mutated inputs through msnet-render: {} clean errors, {} finite renders",
        outcomes[0], outcomes[1]
    );
    runs.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}
