//! What the binary suites share: running a stage binary and tallying the outcome, and small fixtures (a table,
//! a tiny scene, a folder's files).

// Each test binary compiles this module and uses a subset of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::time::Duration;

use msnet_tests::{Outcome, Run, run_bin, workspace_root};

pub const TIMEOUT: Duration = Duration::from_secs(60);

/// Counts of binary runs by outcome, printed like the format tallies.
pub struct Runs {
    pub name: &'static str,
    pub tried: usize,
    pub clean_errors: usize,
    pub successes: usize,
    pub failures: Vec<String>,
}

impl Runs {
    pub fn new(name: &'static str) -> Self {
        Self {
            name,
            tried: 0,
            clean_errors: 0,
            successes: 0,
            failures: vec![],
        }
    }

    /// Run and require a clean error whose message contains every one of `names`, each message once.
    pub fn error(&mut self, bin: &str, args: &[&str], names: &[&str]) -> Run {
        let run = self.run(bin, args);
        match run.outcome {
            Outcome::CleanError => {
                let lines: Vec<&str> = run
                    .stderr
                    .lines()
                    .filter(|l| l.contains("error:"))
                    .collect();
                if let Some(missing) = names.iter().find(|n| !run.stderr.contains(*n)) {
                    self.failures.push(format!(
                        "{bin} {args:?}: the error does not name {missing:?}: {}",
                        run.stderr
                    ));
                } else if lines.len() != 1 {
                    self.failures.push(format!(
                        "{bin} {args:?}: {} error lines: {}",
                        lines.len(),
                        run.stderr
                    ));
                } else if has_repeated_clause(lines[0]) {
                    self.failures.push(format!(
                        "{bin} {args:?}: a message printed twice: {}",
                        lines[0]
                    ));
                } else {
                    self.clean_errors += 1;
                }
            }
            ref o => self.failures.push(format!(
                "{bin} {args:?}: {o:?} instead of a clean error ({:.1} s): {}",
                run.seconds, run.stderr
            )),
        }
        run
    }

    /// Run and require success.
    pub fn success(&mut self, bin: &str, args: &[&str]) -> Run {
        let run = self.run(bin, args);
        if run.outcome == Outcome::Success {
            self.successes += 1;
        } else {
            self.failures
                .push(format!("{bin} {args:?}: {:?}: {}", run.outcome, run.stderr));
        }
        run
    }

    pub fn run(&mut self, bin: &str, args: &[&str]) -> Run {
        self.tried += 1;
        run_bin(bin, args, TIMEOUT)
    }

    pub fn finish(self) {
        println!(
            "malformed-input binaries/{}: tried {}, clean errors {}, successes {}, failures {}",
            self.name,
            self.tried,
            self.clean_errors,
            self.successes,
            self.failures.len()
        );
        assert!(self.failures.is_empty(), "{}", self.failures.join("\n"));
    }
}

/// Whether a `: `-separated clause of at least 12 characters appears twice in an error line (an IO or JSON
/// cause printed by its wrapper and again as the cause).
pub fn has_repeated_clause(line: &str) -> bool {
    let clauses: Vec<&str> = line
        .split(": ")
        .map(str::trim)
        .filter(|c| c.len() >= 12)
        .collect();
    clauses
        .iter()
        .enumerate()
        .any(|(i, c)| clauses[i + 1..].contains(c))
}

pub fn s(p: &Path) -> String {
    p.display().to_string()
}

/// A small table (seed `seed`) in `dir`.
pub fn precompute(runs: &mut Runs, dir: &Path, seed: &str) {
    runs.success(
        "msnet-precompute",
        &[
            "--out",
            &s(dir),
            "--grid",
            "8x8x4x2",
            "--photons",
            "2000",
            "--calibration-photons",
            "2000",
            "--seed",
            seed,
        ],
    );
}

/// The `table.json` of the table in `table`, parsed.
pub fn table_meta(table: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(table.join("table.json")).unwrap()).unwrap()
}

/// A copy of the table in `table` at `out` with `meta_text` as its `table.json`.
pub fn table_with_meta(table: &Path, out: &Path, meta_text: &str) {
    std::fs::create_dir_all(out).unwrap();
    for f in ["table.npy", "table_stderr.npy"] {
        std::fs::copy(table.join(f), out.join(f)).unwrap();
    }
    std::fs::write(out.join("table.json"), meta_text).unwrap();
}

/// A tiny scene (`w`x`h`) from the thick-sphere fixture, written into `dir`.
pub fn tiny_scene(dir: &Path, w: u64, h: u64) -> PathBuf {
    let text = std::fs::read_to_string(workspace_root().join("fixtures/scenes/thick-sphere.json"))
        .unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["camera"]["width"] = w.into();
    v["camera"]["height"] = h.into();
    let path = dir.join(format!("scene-{w}x{h}.json"));
    std::fs::write(&path, v.to_string()).unwrap();
    path
}

pub fn files_of(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.path().is_file())
        .map(|e| {
            (
                e.file_name().to_string_lossy().to_string(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}
