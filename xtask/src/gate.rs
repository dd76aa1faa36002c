//! The CI regression gate (`cargo xtask gate`) and its stored reference (`cargo xtask bless`).
//!
//! The quick pipeline on the embedded thick milk sphere renders the order-3+ term three times with the same seed and
//! frames: from the full table, the decoded networks and the networks directly (`gate-*.json`, with per-frame
//! sums over 4 × 4 image blocks). Frames are independent, so every block's mean has a standard error from the
//! spread of its frames. Two checks, per block:
//!
//! - **drift**: the full-table block means against the blessed ones, z = Δ / √(se² + se_ref²);
//! - **compression**: the relative difference of each compressed render from the full-table render (paired
//!   frame by frame, same samples) against the blessed relative difference, z likewise.
//!
//! The blessed reference comes from independent renders (another seed, four times the frames), so a gate run
//! is a genuine two-sample test, not a comparison of the code with its own earlier output. All |z| must stay
//! below [`Z_LIMIT`]. Perturbing the weights moves the compressed renders by far more (tested in
//! `xtask/tests/pipeline.rs`).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use serde_json::{Value, json};

use msnet_artifacts::sidecar::ImageMeta;

use crate::files::{read_image_meta, read_json, workspace_root};
use crate::pipeline::{self, GATE_SEED, Options, Runner};

/// The stored reference, relative to the workspace root.
pub const REFERENCE: &str = "fixtures/regression/quick-thick-sphere.json";
const BLESS_SEED: u64 = 8;
const BLESS_FRAMES_FACTOR: usize = 4;
/// Two-sided limit on |z| for a family-wise false alarm rate of 1 % over the 48 block tests (3 checks × 16
/// blocks): Šidák's per-test rate 1 − 0.99^(1/48) = 2.09e-4, whose two-sided normal quantile is 3.71.
pub const Z_LIMIT: f64 = 3.71;

/// Per-block means and standard errors.
#[derive(Debug, Clone)]
pub struct Blocks {
    pub value: Vec<f64>,
    pub se: Vec<f64>,
}

fn block_frames(sidecar: &ImageMeta, path: &std::path::Path) -> Result<Vec<Vec<f64>>> {
    sidecar
        .terms
        .get("order3plus")
        .and_then(|t| t.block_frames.clone())
        .with_context(|| {
            format!(
                "{}: no terms.order3plus.block-frames (rendered without --block-stats?)",
                path.display()
            )
        })
}

/// Mean and standard error of the mean; below two samples the spread is unknown and the standard error infinite
/// (it was computed as if there were two, which made one frame look exact).
fn mean_and_se(samples: &[f64]) -> (f64, f64) {
    let n = samples.len() as f64;
    if samples.is_empty() {
        return (0.0, f64::INFINITY);
    }
    let mean = samples.iter().sum::<f64>() / n;
    if samples.len() < 2 {
        return (mean, f64::INFINITY);
    }
    let var = samples.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Block means of one render.
pub fn block_means(frames: &[Vec<f64>]) -> Blocks {
    let blocks = frames.first().map_or(0, |f| f.len());
    let (value, se) = (0..blocks)
        .map(|b| mean_and_se(&frames.iter().map(|f| f[b]).collect::<Vec<_>>()))
        .unzip();
    Blocks { value, se }
}

/// Relative difference of render `a` from render `b` per block, paired frame by frame (both rendered with the
/// same seed): mean(a − b) / mean(b), with the standard error of the paired difference over mean(b).
pub fn paired_relative(a: &[Vec<f64>], b: &[Vec<f64>]) -> Blocks {
    let blocks = b.first().map_or(0, |f| f.len());
    let (value, se) = (0..blocks)
        .map(|k| {
            let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x[k] - y[k]).collect();
            let (md, sd) = mean_and_se(&d);
            let (mb, _) = mean_and_se(&b.iter().map(|f| f[k]).collect::<Vec<_>>());
            if mb > 0.0 {
                (md / mb, sd / mb)
            } else {
                (0.0, 0.0)
            }
        })
        .unzip();
    Blocks { value, se }
}

fn to_json(b: &Blocks) -> Value {
    json!({"value": b.value, "se": b.se})
}

fn from_json(v: &Value, what: &str) -> Result<Blocks> {
    let list = |k: &str| -> Result<Vec<f64>> {
        v[k].as_array()
            .with_context(|| format!("{REFERENCE}: field {what}.{k} is missing"))?
            .iter()
            .map(|x| {
                x.as_f64()
                    .with_context(|| format!("{REFERENCE}: field {what}.{k} holds a non-number"))
            })
            .collect()
    };
    let b = Blocks {
        value: list("value")?,
        se: list("se")?,
    };
    if b.value.len() != b.se.len() {
        bail!("{REFERENCE}: field {what}: value and se differ in length");
    }
    Ok(b)
}

/// The current figures of the three gate renders: table block means, decoded and network relative differences.
fn current(gate: &[PathBuf; 3]) -> Result<[Blocks; 3]> {
    let frames: Vec<Vec<Vec<f64>>> = gate
        .iter()
        .map(|p| block_frames(&read_image_meta(p)?, p))
        .collect::<Result<_>>()?;
    Ok([
        block_means(&frames[0]),
        paired_relative(&frames[1], &frames[0]),
        paired_relative(&frames[2], &frames[0]),
    ])
}

fn out_dir(args: &[String], default: &str) -> Result<PathBuf> {
    match args {
        [] => Ok(workspace_root().join(default)),
        [flag, dir] if flag == "--out" => Ok(PathBuf::from(dir)),
        _ => bail!("expected [--out DIR]\n\n{}", crate::HELP),
    }
}

fn quick_pipeline(out: PathBuf) -> Result<pipeline::Outcome> {
    let mut o = Options::with_out(out);
    o.quality = "quick".into();
    let outcome = pipeline::run(&o)?;
    if outcome.gate.is_none() {
        bail!("the quick pipeline produced no gate renders");
    }
    Ok(outcome)
}

/// One check's worst block: (largest |z|, block index, current value, reference value).
fn worst_z(now: &Blocks, reference: &Blocks) -> Result<(f64, usize, f64, f64)> {
    if now.value.len() != reference.value.len() {
        bail!(
            "{} blocks now, {} in {REFERENCE}: re-bless",
            now.value.len(),
            reference.value.len()
        );
    }
    let mut worst = (0.0, 0, 0.0, 0.0);
    for k in 0..now.value.len() {
        let diff = now.value[k] - reference.value[k];
        let se = (now.se[k].powi(2) + reference.se[k].powi(2)).sqrt();
        let z = if se > 0.0 {
            diff / se
        } else if diff == 0.0 {
            0.0
        } else {
            f64::INFINITY
        };
        if !(z.abs() <= worst.0) {
            worst = (z.abs(), k, now.value[k], reference.value[k]);
        }
    }
    Ok(worst)
}

pub fn gate(args: &[String]) -> Result<()> {
    let out = out_dir(args, "out/gate")?;
    let outcome = quick_pipeline(out)?;
    let now = current(outcome.gate.as_ref().expect("checked"))?;
    let path = workspace_root().join(REFERENCE);
    let reference = read_json(&path).with_context(|| {
        format!("no stored reference: run `cargo xtask bless` to create {REFERENCE}")
    })?;
    let names = ["table", "decoded", "network"];
    let mut failures = Vec::new();
    println!("xtask gate: |z| per check (limit {Z_LIMIT}), worst block of 16");
    for (k, name) in names.iter().enumerate() {
        let r = from_json(&reference[name], name)?;
        let (z, block, v, rv) = worst_z(&now[k], &r)?;
        let what = if k == 0 {
            "full-table order 3+ block mean"
        } else {
            "relative difference from the full-table render"
        };
        println!(
            "  {name:<8} {what}: worst |z| {z:.2} (block {block}: {v:.5} now, {rv:.5} blessed)"
        );
        if !(z < Z_LIMIT) {
            failures.push(format!("{name}: {what} of block {block} is {v:.5}, blessed {rv:.5} (|z| = {z:.2} > {Z_LIMIT})"));
        }
    }
    if !failures.is_empty() {
        bail!(
            "regression gate failed:\n  {}\n(if the change is intended, run `cargo xtask bless` and commit {REFERENCE})",
            failures.join("\n  ")
        );
    }
    println!("xtask gate: passed");
    Ok(())
}

pub fn bless(args: &[String]) -> Result<()> {
    let out = out_dir(args, "out/bless")?;
    let outcome = quick_pipeline(out.clone())?;
    let q = pipeline::quality("quick")?;
    let mut r = Runner {
        bin_dir: outcome.bin_dir.clone(),
        out: outcome.out.clone(),
        plan: Vec::new(),
    };
    let sidecars = pipeline::order3_renders(
        &mut r,
        &pipeline::Sources {
            scene: &outcome.scene,
            table_dir: &outcome.table_dir,
            weights: &outcome.weights,
        },
        "bless",
        q.gate_spp * BLESS_FRAMES_FACTOR,
        BLESS_SEED,
    )?;
    let blessed = current(&sidecars)?;
    let reference = json!({
        "about": "Regenerated by `cargo xtask bless`; never edit by hand. Order-3+ renders of the quick pipeline on the embedded thick milk sphere, 4 x 4 image blocks: full-table block means, and the compressed renders' relative differences from the full-table render (paired, same seed), each with its standard error.",
        "quality": "quick",
        "seed": BLESS_SEED,
        "frames": q.gate_spp * BLESS_FRAMES_FACTOR,
        "gate-seed": GATE_SEED,
        "z-limit": Z_LIMIT,
        "code-version": env!("CARGO_PKG_VERSION"),
        "table": to_json(&blessed[0]),
        "decoded": to_json(&blessed[1]),
        "network": to_json(&blessed[2]),
    });
    let path = workspace_root().join(REFERENCE);
    msnet_artifacts::write_json_atomic(&path, &reference)?;
    println!("xtask bless: wrote {}", path.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::mean_and_se;

    #[test]
    fn standard_error_needs_two_samples() {
        assert_eq!(mean_and_se(&[3.0]), (3.0, f64::INFINITY));
        // Two samples 1 and 3: mean 2, sample variance 2, standard error √(2/2) = 1.
        let (m, se) = mean_and_se(&[1.0, 3.0]);
        assert_eq!(m, 2.0);
        assert!((se - 1.0).abs() < 1e-15);
    }
}
