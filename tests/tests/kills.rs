//! The stage binaries killed at many moments while they write: afterwards either the old or the new output set
//! is complete and readable, and after the next complete run nothing else is left in the folder.

mod bins;

use std::path::Path;
use std::time::Duration;

use bins::*;
use msnet_table::Table;
use msnet_tests::{run_bin, temp_dir};

#[test]
fn precompute_killed_at_any_moment_leaves_the_old_or_the_new_table() {
    let dir = temp_dir("bin-kill");
    let out = dir.join("table");
    let o = s(&out);
    let args = |seed: &'static str| -> Vec<String> {
        [
            "--out",
            &o,
            "--grid",
            "64x100x16x8",
            "--photons",
            "32",
            "--calibration-photons",
            "0",
            "--seed",
            seed,
        ]
        .iter()
        .map(|a| a.to_string())
        .collect()
    };
    let mut runs = Runs::new("msnet-precompute (killed)");
    let a = args("2");
    runs.success(
        "msnet-precompute",
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    let new = Table::read(&out).unwrap().0;
    let a = args("1");
    runs.success(
        "msnet-precompute",
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    let old = Table::read(&out).unwrap().0;
    assert_ne!(old, new);
    let new_args = args("2");
    let mut saw = [0usize; 2];
    for kill_ms in (0..400).step_by(15) {
        // The old set, then a run of the new one killed after kill_ms.
        let a = args("1");
        let _ = run_bin(
            "msnet-precompute",
            &a.iter().map(String::as_str).collect::<Vec<_>>(),
            TIMEOUT,
        );
        let _ = run_bin(
            "msnet-precompute",
            &new_args.iter().map(String::as_str).collect::<Vec<_>>(),
            Duration::from_millis(kill_ms),
        );
        runs.tried += 1;
        let (seen, _) =
            Table::read(&out).unwrap_or_else(|e| panic!("killed after {kill_ms} ms: {e}"));
        if seen == old {
            saw[0] += 1;
        } else if seen == new {
            saw[1] += 1;
        } else {
            panic!("killed after {kill_ms} ms: a table that is neither the old nor the new one");
        }
        // The next run cleans up whatever the killed one left.
        let _ = run_bin(
            "msnet-precompute",
            &new_args.iter().map(String::as_str).collect::<Vec<_>>(),
            TIMEOUT,
        );
        let names: Vec<String> = files_of(&out).into_iter().map(|(n, _)| n).collect();
        assert_eq!(
            names,
            ["table.json", "table.npy", "table_stderr.npy"],
            "after a kill at {kill_ms} ms"
        );
        assert!(
            std::fs::read_dir(&out).unwrap().count() == 3,
            "a folder was left behind"
        );
        runs.successes += 1;
    }
    println!(
        "killed precompute: old set seen {} times, new set {} times",
        saw[0], saw[1]
    );
    assert!(
        saw[0] > 0,
        "no kill landed before the write finished: the test does not test"
    );
    runs.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}

fn as_str(a: &[String]) -> Vec<&str> {
    a.iter().map(String::as_str).collect()
}

/// The files `names` of set `set` in `dir` as a reader finds them.
fn current_files(dir: &Path, set: &str, names: &[&str]) -> Vec<Vec<u8>> {
    let at = msnet_artifacts::set::current_set_dir(dir, set);
    names
        .iter()
        .map(|n| {
            let bytes = std::fs::read(at.join(n)).unwrap_or_default();
            if n.ends_with(".json") {
                // Sidecars record wall times, which differ between runs of the same inputs.
                match serde_json::from_slice::<serde_json::Value>(&bytes) {
                    Ok(mut v) => {
                        strip_wall_times(&mut v);
                        v.to_string().into_bytes()
                    }
                    Err(_) => bytes,
                }
            } else {
                bytes
            }
        })
        .collect()
}

fn strip_wall_times(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.retain(|k, _| !k.contains("wall-time"));
            m.values_mut().for_each(strip_wall_times);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(strip_wall_times),
        _ => {}
    }
}

/// Run `old` to completion, then `new` killed at many moments: each time the set `names` in `dir` must be
/// wholly the old or wholly the new one, and after the next complete run only the set's files may remain.
/// A stage's output set: its folder, its set name and its files.
struct Outputs<'a> {
    dir: &'a Path,
    set: &'a str,
    names: &'a [&'a str],
}

fn killed_at_any_moment(
    runs: &mut Runs,
    bin: &str,
    [old, new]: [&[String]; 2],
    outputs: Outputs,
    step_ms: u64,
) {
    let Outputs { dir, set, names } = outputs;
    runs.success(bin, &as_str(new));
    let new_files = current_files(dir, set, names);
    runs.success(bin, &as_str(old));
    let old_files = current_files(dir, set, names);
    assert_ne!(
        old_files, new_files,
        "{bin}: the two runs write the same files"
    );
    let before: Vec<String> = files_of(dir).into_iter().map(|(n, _)| n).collect();
    let mut saw = [0usize; 2];
    for kill_ms in (0..20).map(|i| i * step_ms) {
        let _ = run_bin(bin, &as_str(old), TIMEOUT);
        let _ = run_bin(bin, &as_str(new), Duration::from_millis(kill_ms));
        runs.tried += 1;
        let seen = current_files(dir, set, names);
        if seen == old_files {
            saw[0] += 1;
        } else if seen == new_files {
            saw[1] += 1;
        } else {
            panic!("{bin} killed after {kill_ms} ms: a mix of the old and the new files");
        }
        let _ = run_bin(bin, &as_str(new), TIMEOUT);
        let after: Vec<String> = files_of(dir).into_iter().map(|(n, _)| n).collect();
        assert_eq!(
            after, before,
            "{bin}: files left after a kill at {kill_ms} ms and a complete run"
        );
        let folders = std::fs::read_dir(dir)
            .unwrap()
            .filter(|e| e.as_ref().unwrap().path().is_dir())
            .count();
        assert_eq!(
            folders, 0,
            "{bin}: a staging folder left after a kill at {kill_ms} ms and a complete run"
        );
        runs.successes += 1;
    }
    println!(
        "killed {bin}: old set seen {} times, new set {} times",
        saw[0], saw[1]
    );
    assert!(
        saw[0] > 0,
        "{bin}: no kill landed before the write: the test does not test"
    );
}

#[test]
fn train_and_render_killed_at_any_moment_leave_the_old_or_the_new_outputs() {
    let dir = temp_dir("bin-kill-stages");
    let mut runs = Runs::new("msnet-train, msnet-render (killed)");
    let table = dir.join("table");
    precompute(&mut runs, &table, "1");
    let weights = dir.join("weights");
    let train = |seed: &str| -> Vec<String> {
        [
            "--table",
            &s(&table),
            "--out",
            &s(&weights),
            "--iterations",
            "200",
            "--batch",
            "64",
            "--seed",
            seed,
        ]
        .iter()
        .map(|a| a.to_string())
        .collect()
    };
    killed_at_any_moment(
        &mut runs,
        "msnet-train",
        [&train("1"), &train("2")],
        Outputs {
            dir: &weights,
            set: "weights",
            names: &["weights.msnn", "train_log.json", "weights.json"],
        },
        15,
    );
    let scene = tiny_scene(&dir, 48, 40);
    let out = dir.join("render");
    let render = |seed: &str| -> Vec<String> {
        [
            "--scene",
            &s(&scene),
            "--out",
            &s(&out.join("img.exr")),
            "--method",
            "pt",
            "--spp",
            "4",
            "--seed",
            seed,
        ]
        .iter()
        .map(|a| a.to_string())
        .collect()
    };
    let names = [
        "img.exr",
        "img.json",
        "img.png",
        "img.order1.exr",
        "img.order2.exr",
        "img.order3plus.exr",
    ];
    killed_at_any_moment(
        &mut runs,
        "msnet-render",
        [&render("1"), &render("2")],
        Outputs {
            dir: &out,
            set: "render-img.exr",
            names: &names,
        },
        25,
    );
    runs.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}
