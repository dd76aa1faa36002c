//! `msnet-tests`: the workspace's malformed-input suite (issue 14). Its two test binaries feed every input format
//! seeded mutations — truncations, bit flips, wrong dtypes and shapes, huge declared sizes, non-finite and
//! out-of-range numbers, missing, extra and wrong-typed fields — and require a clean error or a finite, valid
//! result, never a panic, an abort, a hang or a silent NaN:
//!
//! - `tests/formats.rs`: the bulk, hundreds of inputs per format through the library loaders (fast, in process,
//!   each call under `catch_unwind`);
//! - `tests/binaries.rs`, `tests/stage_inputs.rs`: a smaller set through the stage binaries, each run with a memory
//!   limit and a timeout, for what only a binary does (flags, the order of checks and writes, the messages it prints).
//!
//! This library holds what both share: the [`Tally`] that counts outcomes per format and prints them, the byte
//! and JSON mutators, and the binary runner. It knows nothing of the formats themselves.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde_json::Value;

/// Outcomes of one format's inputs.
#[derive(Debug)]
pub struct Tally {
    pub format: &'static str,
    pub tried: usize,
    pub clean_errors: usize,
    pub finite_results: usize,
    pub panics: usize,
    /// Inputs that broke a rule (a panic, an empty or unnamed error, an invalid result), with what happened.
    pub failures: Vec<String>,
}

impl Tally {
    pub fn new(format: &'static str) -> Self {
        Self {
            format,
            tried: 0,
            clean_errors: 0,
            finite_results: 0,
            panics: 0,
            failures: Vec::new(),
        }
    }

    /// Run one input: `load` returns the result or the error's message; an error must contain every string of
    /// `must_name` (the file, usually); a result must pass `valid` (finite values, in range).
    pub fn check<T>(
        &mut self,
        label: &str,
        must_name: &[&str],
        load: impl FnOnce() -> Result<T, String>,
        valid: impl FnOnce(&T) -> Result<(), String>,
    ) {
        self.tried += 1;
        match catch_unwind(AssertUnwindSafe(load)) {
            Err(payload) => {
                self.panics += 1;
                let msg = payload
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                self.failures.push(format!("{label}: panicked: {msg}"));
            }
            Ok(Err(message)) => {
                if message.trim().is_empty() {
                    self.failures
                        .push(format!("{label}: an empty error message"));
                } else if let Some(missing) = must_name.iter().find(|n| !message.contains(*n)) {
                    self.failures.push(format!(
                        "{label}: the error does not name {missing:?}: {message}"
                    ));
                } else {
                    self.clean_errors += 1;
                }
            }
            Ok(Ok(value)) => match catch_unwind(AssertUnwindSafe(|| valid(&value))) {
                Ok(Ok(())) => self.finite_results += 1,
                Ok(Err(why)) => self.failures.push(format!("{label}: accepted, but {why}")),
                Err(_) => {
                    self.panics += 1;
                    self.failures
                        .push(format!("{label}: using the accepted result panicked"));
                }
            },
        }
    }

    /// Print the counts (the figures quoted in the closing note) and fail on any broken rule.
    pub fn finish(self) {
        println!(
            "malformed-input {}: tried {}, clean errors {}, finite results {}, panics {}, other failures {}",
            self.format,
            self.tried,
            self.clean_errors,
            self.finite_results,
            self.panics,
            self.failures.len() - self.panics
        );
        assert!(
            self.failures.is_empty(),
            "{}: {} of {} inputs broke a rule:\n{}",
            self.format,
            self.failures.len(),
            self.tried,
            self.failures
                .iter()
                .take(30)
                .cloned()
                .collect::<Vec<_>>()
                .join("\n")
        );
    }
}

/// `Ok` when every value is finite, else which one is not.
pub fn all_finite<'a>(what: &str, values: impl IntoIterator<Item = &'a f64>) -> Result<(), String> {
    match values.into_iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((i, v)) => Err(format!("{what}[{i}] = {v}")),
        None => Ok(()),
    }
}

thread_local! {
    static SCALE: std::cell::Cell<usize> = const { std::cell::Cell::new(1) };
}

/// Run `f` with every mutation count multiplied by `scale` (and other seeds), on this thread: the `--ignored`
/// soak runs the format tests this way.
pub fn with_scale(scale: usize, f: impl FnOnce()) {
    let before = SCALE.with(|s| s.replace(scale.max(1)));
    f();
    SCALE.with(|s| s.set(before));
}

fn scale() -> usize {
    SCALE.with(|s| s.get())
}

/// The suite's random stream for one format (another one under [`with_scale`]).
pub fn rng(seed: u64) -> Pcg64Mcg {
    Pcg64Mcg::seed_from_u64(seed ^ ((scale() as u64 - 1) << 32))
}

/// Byte-level mutations of a valid file, labelled.
pub fn byte_mutations(
    bytes: &[u8],
    rng: &mut Pcg64Mcg,
    truncations: usize,
    flips: usize,
) -> Vec<(String, Vec<u8>)> {
    let (truncations, flips) = (truncations * scale(), flips * scale());
    let mut out = Vec::new();
    let n = bytes.len();
    // Truncation at evenly spread offsets, the empty file and one byte short included.
    let mut offsets: Vec<usize> = (0..truncations)
        .map(|i| i * n / truncations.max(1))
        .collect();
    offsets.push(n.saturating_sub(1));
    offsets.dedup();
    for at in offsets {
        out.push((format!("truncated at {at} of {n}"), bytes[..at].to_vec()));
    }
    // Bit flips, and bytes set to extreme values.
    for _ in 0..flips {
        let at = rng.random_range(0..n);
        let bit = rng.random_range(0..8);
        let mut b = bytes.to_vec();
        b[at] ^= 1 << bit;
        out.push((format!("bit {bit} of byte {at} flipped"), b));
    }
    for _ in 0..flips / 4 {
        let at = rng.random_range(0..n);
        for v in [0x00, 0xFF, 0x7F, 0x80] {
            let mut b = bytes.to_vec();
            b[at] = v;
            out.push((format!("byte {at} set to {v:#04x}"), b));
        }
    }
    // Trailing garbage.
    let mut b = bytes.to_vec();
    b.extend_from_slice(&[0xAB; 17]);
    out.push(("17 trailing bytes".into(), b));
    out
}

/// Values that stand in for a JSON field: wrong types, out-of-range and non-finite numbers. `RAW:` entries are
/// written into the text as they are (JSON has no NaN; 1e999 overflows f64).
pub const JSON_REPLACEMENTS: [&str; 16] = [
    "null",
    "\"text\"",
    "[]",
    "{}",
    "true",
    "-1",
    "0",
    "1e308",
    "-1e308",
    "1e-320",
    "18446744073709551615",
    "4294967296",
    "RAW:1e999",
    "RAW:NaN",
    "RAW:-Infinity",
    "[1e308, -1e308, 0]",
];

/// Every JSON pointer of `value` (objects' fields and arrays' elements, recursively).
fn pointers(value: &Value, prefix: String, out: &mut Vec<String>) {
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                let p = format!("{prefix}/{k}");
                out.push(p.clone());
                pointers(v, p, out);
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                let p = format!("{prefix}/{i}");
                out.push(p.clone());
                pointers(v, p, out);
            }
        }
        _ => {}
    }
}

/// Field-level mutations of a JSON document: each field removed, replaced by each of [`JSON_REPLACEMENTS`],
/// an unknown field added to each object and an element added to and removed from each array; `limit` of them
/// drawn at random (all when there are fewer). Labels name the field.
pub fn json_mutations(doc: &Value, rng: &mut Pcg64Mcg, limit: usize) -> Vec<(String, String)> {
    let limit = limit * scale();
    let mut ptrs = Vec::new();
    pointers(doc, String::new(), &mut ptrs);
    let mut all: Vec<(String, String)> = Vec::new();
    let marker = "__msnet_raw__";
    for p in &ptrs {
        let (parent, key) = p.rsplit_once('/').unwrap_or(("", p));
        // Removed.
        let mut d = doc.clone();
        match d.pointer_mut(parent) {
            Some(Value::Object(m)) => {
                m.remove(key);
                all.push((format!("{p} removed"), d.to_string()));
            }
            Some(Value::Array(a)) => {
                a.pop();
                all.push((format!("{parent}: last element removed"), d.to_string()));
                let mut d = doc.clone();
                if let Some(Value::Array(a)) = d.pointer_mut(parent) {
                    let last = a.last().cloned().unwrap_or(Value::Null);
                    a.push(last);
                }
                all.push((format!("{parent}: an element added"), d.to_string()));
            }
            _ => {}
        }
        for r in JSON_REPLACEMENTS {
            let mut d = doc.clone();
            let (replacement, raw) = match r.strip_prefix("RAW:") {
                Some(raw) => (Value::String(marker.into()), Some(raw)),
                None => (serde_json::from_str(r).unwrap_or(Value::Null), None),
            };
            if let Some(slot) = d.pointer_mut(p) {
                *slot = replacement;
            }
            let mut text = d.to_string();
            if let Some(raw) = raw {
                text = text.replace(&format!("\"{marker}\""), raw);
            }
            all.push((format!("{p} = {r}"), text));
        }
    }
    // An unknown field in each object.
    for p in std::iter::once(String::new()).chain(ptrs.iter().cloned()) {
        let mut d = doc.clone();
        if let Some(Value::Object(m)) = d.pointer_mut(&p) {
            m.insert("zz-unknown-field".into(), Value::from(1));
            all.push((format!("{p}: unknown field added"), d.to_string()));
        }
    }
    // Not JSON at all, or not an object.
    for (label, text) in [
        ("empty", String::new()),
        ("an array", "[]".to_string()),
        ("a number", "1".to_string()),
        ("deeply nested", "[".repeat(10_000)),
    ] {
        all.push((label.to_string(), text));
    }
    if all.len() > limit {
        // Keep the document-level cases, draw the rest.
        let keep = all.split_off(all.len() - 4);
        for i in (1..all.len()).rev() {
            all.swap(i, rng.random_range(0..=i));
        }
        all.truncate(limit.saturating_sub(keep.len()));
        all.extend(keep);
    }
    all
}

/// A fresh temporary folder for one test.
pub fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "msnet-tests-{tag}-{}-x{}",
        std::process::id(),
        scale()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    dir
}

/// The workspace's root.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ sits in the workspace root")
        .to_path_buf()
}

/// The folder of the stage binaries of this profile, built (a no-op when `cargo test --workspace` has just
/// built them) on first use; `MSNET_BIN_DIR` names another folder instead (to run the suite against other
/// builds, e.g. an older commit's, as xtask's tests do).
pub fn bin_dir() -> &'static Path {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        if let Some(dir) = std::env::var_os("MSNET_BIN_DIR") {
            return PathBuf::from(dir);
        }
        // target/<profile>/deps/<test> → target/<profile>.
        let exe = std::env::current_exe().expect("the test's path");
        let dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("target/<profile>/deps")
            .to_path_buf();
        let release = dir.file_name().is_some_and(|n| n == "release");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut build = Command::new(cargo);
        build
            .current_dir(workspace_root())
            .args(["build", "--quiet", "--bins"]);
        for p in [
            "msnet-table",
            "msnet-train",
            "msnet-weights",
            "msnet-render",
        ] {
            build.args(["-p", p]);
        }
        if release {
            build.arg("--release");
        }
        let status = build.status().expect("cargo runs");
        assert!(status.success(), "building the stage binaries failed");
        dir
    })
}

/// How a binary run ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// Exit 0.
    Success,
    /// A nonzero exit with one `error:` line.
    CleanError,
    /// Exit 101 with a panic message.
    Panic,
    /// Killed by a signal (an abort: out of memory, a stack overflow).
    Abort,
    /// Still running at the timeout (killed then).
    Hang,
}

/// A finished binary run.
#[derive(Debug)]
pub struct Run {
    pub outcome: Outcome,
    pub stdout: String,
    pub stderr: String,
    pub seconds: f64,
}

/// Address space a binary may use in the suite (`ulimit -v`): enough for every legitimate run here, far below
/// what an unchecked size from a file would allocate.
pub const MEMORY_LIMIT_KIB: u64 = 4 << 20;

/// Run stage binary `name` with `args`, under [`MEMORY_LIMIT_KIB`] and `timeout`.
pub fn run_bin(name: &str, args: &[&str], timeout: Duration) -> Run {
    let exe = bin_dir().join(name);
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {MEMORY_LIMIT_KIB}; exec \"$0\" \"$@\""))
        .arg(&exe)
        .args(args)
        .env("RAYON_NUM_THREADS", "2")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let start = Instant::now();
    // Drain the pipes on threads so that a chatty child cannot block on a full pipe.
    let mut out_pipe = child.stdout.take().expect("piped");
    let mut err_pipe = child.stderr.take().expect("piped");
    let out_thread = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut out_pipe, &mut s);
        s
    });
    let err_thread = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut err_pipe, &mut s);
        s
    });
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break Some(status);
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stdout = out_thread.join().unwrap_or_default();
    let stderr = err_thread.join().unwrap_or_default();
    let outcome = match status {
        None => Outcome::Hang,
        Some(s) if s.success() => Outcome::Success,
        Some(s) => match s.code() {
            Some(101) if stderr.contains("panicked") => Outcome::Panic,
            Some(_) if stderr.contains("panicked") || stderr.contains("memory allocation") => {
                Outcome::Abort
            }
            Some(_) => Outcome::CleanError,
            None => Outcome::Abort,
        },
    };
    Run {
        outcome,
        stdout,
        stderr,
        seconds: start.elapsed().as_secs_f64(),
    }
}
