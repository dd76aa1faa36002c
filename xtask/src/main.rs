//! `cargo xtask pipeline`: plans and runs the stage binaries (DESIGN.md §1, §7, §9, §10) and writes the report.
//!
//! It runs the binaries, not their libraries, so every stage stays usable alone, and it keeps its own dependencies
//! few so that it compiles in seconds. A stage is skipped when its stamp (a hash of its command line, its input
//! files and its binary) matches the one left by the last successful run.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde_json::{Value, json};
use sha2::{Digest, Sha256};

const DEFAULT_SCENE: &str = include_str!("../../fixtures/scenes/milk-sphere.json");
const BINARIES: [(&str, &str); 4] = [
    ("msnet-table", "msnet-precompute"),
    ("msnet-train", "msnet-train"),
    ("msnet-weights", "msnet-weights"),
    ("msnet-render", "msnet-render"),
];

const HELP: &str = "cargo xtask pipeline [--material NAME|FILE] [--scene FILE] [--quality quick|default|paper] [--out DIR]

Plans and runs every stage for one material and scene: precompute the order >= 3 table, train the networks,
render a long path-traced reference and, at a series of sample budgets, path tracing, VRL + full table,
VRL + decoded networks and VRL + networks directly; then writes report.md, report.json and error_vs_time.svg.
Stages whose inputs are unchanged are not run again. Defaults: wholemilk, the embedded milk-sphere scene,
--quality default, --out out/pipeline.";

struct Quality {
    grid: &'static str,
    photons: u64,
    iterations: usize,
    size: u32,
    reference_spp: usize,
    budgets: &'static [usize],
}

fn quality(name: &str) -> Result<Quality> {
    Ok(match name {
        "quick" => Quality {
            grid: "16x24x8x4",
            photons: 4_000,
            iterations: 600,
            size: 32,
            reference_spp: 1024,
            budgets: &[2, 8, 32],
        },
        "default" => Quality {
            grid: "32x50x16x8",
            photons: 40_000,
            iterations: 4_000,
            size: 64,
            reference_spp: 4096,
            budgets: &[4, 16, 64, 256],
        },
        "paper" => Quality {
            grid: "64x100x32x16",
            photons: 50_000,
            iterations: 10_000,
            size: 128,
            reference_spp: 8192,
            budgets: &[4, 16, 64, 256],
        },
        other => bail!("--quality {other}: expected quick, default or paper"),
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("pipeline") => pipeline(&args[1..]),
        Some("-h" | "--help") | None => {
            println!("{HELP}");
            Ok(())
        }
        Some(other) => Err(anyhow::anyhow!("unknown task {other:?}\n\n{HELP}")),
    };
    if let Err(e) = result {
        eprintln!("xtask: error: {e:#}");
        std::process::exit(1);
    }
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask sits in the workspace")
        .to_path_buf()
}

fn hash(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn file_hash(path: &Path) -> Result<String> {
    Ok(hash(
        &std::fs::read(path).with_context(|| format!("reading {}", path.display()))?,
    ))
}

struct Runner {
    bin_dir: PathBuf,
    out: PathBuf,
    plan: Vec<(String, String)>,
}

impl Runner {
    /// Run a stage unless its stamp is current. `inputs` are files whose content the outputs depend on.
    fn stage(
        &mut self,
        name: &str,
        binary: &str,
        args: &[String],
        inputs: &[PathBuf],
        outputs: &[PathBuf],
    ) -> Result<bool> {
        let exe = self.bin_dir.join(binary);
        let mut key = format!("{binary} {args:?} {}", file_hash(&exe)?);
        for i in inputs {
            key.push_str(&file_hash(i)?);
        }
        let stamp_path = self.out.join(format!(".stamp-{name}"));
        let stamp = hash(key.as_bytes());
        if outputs.iter().all(|o| o.exists())
            && std::fs::read_to_string(&stamp_path).ok().as_deref() == Some(stamp.as_str())
        {
            println!("  {name:<28} up to date (cached)");
            self.plan.push((name.into(), "up to date (cached)".into()));
            return Ok(false);
        }
        println!("  {name:<28} run: {binary} {}", args.join(" "));
        let start = Instant::now();
        let log = self.out.join(format!("{name}.log"));
        let output = Command::new(&exe)
            .args(args)
            .output()
            .with_context(|| format!("stage {name}: cannot start {}", exe.display()))?;
        std::fs::write(
            &log,
            [output.stdout.as_slice(), output.stderr.as_slice()].concat(),
        )?;
        if !output.status.success() {
            bail!(
                "stage {name} failed ({}): {} {}\nlog: {}\n{}",
                output.status,
                exe.display(),
                args.join(" "),
                log.display(),
                String::from_utf8_lossy(&output.stderr)
            );
        }
        std::fs::write(&stamp_path, &stamp)?;
        println!(
            "  {:<28} done in {:.1} s",
            "",
            start.elapsed().as_secs_f64()
        );
        self.plan.push((name.into(), "run".into()));
        Ok(true)
    }

    fn skip(&mut self, name: &str, why: &str) {
        println!("  {name:<28} skipped: {why}");
        self.plan.push((name.into(), format!("skipped: {why}")));
    }
}

fn pipeline(args: &[String]) -> Result<()> {
    let mut material = "wholemilk".to_string();
    let mut scene_arg: Option<PathBuf> = None;
    let mut quality_name = "default".to_string();
    let mut out = workspace_root().join("out/pipeline");
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = || {
            it.next()
                .cloned()
                .with_context(|| format!("{a} needs a value"))
        };
        match a.as_str() {
            "--material" => material = value()?,
            "--scene" => scene_arg = Some(PathBuf::from(value()?)),
            "--quality" => quality_name = value()?,
            "--out" => out = PathBuf::from(value()?),
            "-h" | "--help" => {
                println!("{HELP}");
                return Ok(());
            }
            other => bail!("unknown flag {other:?}\n\n{HELP}"),
        }
    }
    let q = quality(&quality_name)?;
    std::fs::create_dir_all(&out)?;
    let out = out.canonicalize()?;

    // The scene, resized for the quality level, with the material named on the command line.
    let scene_text = match &scene_arg {
        Some(p) => {
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?
        }
        None => DEFAULT_SCENE.to_string(),
    };
    let mut scene: Value =
        serde_json::from_str(&scene_text).context("the scene is not valid JSON")?;
    scene["camera"]["width"] = json!(q.size);
    scene["camera"]["height"] = json!(q.size);
    if scene_arg.is_none() {
        // The embedded scene is milk-sized: a 1 mm sphere of the chosen preset, in millimetres.
        let m = &mut scene["medium"];
        for k in ["sigma_s", "sigma_a", "g"] {
            m.as_object_mut().expect("medium object").remove(k);
        }
        m["material"] = json!(material);
        m["scene_unit_mm"] = json!(1.0);
    }
    let scene_path = out.join("scene.json");
    let scene_bytes = serde_json::to_string_pretty(&scene)?;
    if std::fs::read_to_string(&scene_path).ok().as_deref() != Some(scene_bytes.as_str()) {
        std::fs::write(&scene_path, &scene_bytes)?;
    }

    // Build the stage binaries (release) once.
    println!("xtask: building the stage binaries (release) ...");
    let mut build = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    build
        .current_dir(workspace_root())
        .args(["build", "--release", "--quiet"]);
    for (pkg, _) in BINARIES {
        build.args(["-p", pkg]);
    }
    let status = build.status().context("cannot run cargo build")?;
    if !status.success() {
        bail!("building the stage binaries failed");
    }
    let bin_dir = workspace_root().join("target/release");
    let mut r = Runner {
        bin_dir,
        out: out.clone(),
        plan: Vec::new(),
    };
    let s = |p: &Path| p.display().to_string();

    // What the scene needs (DESIGN.md §9), from its own coefficients.
    let medium = &scene["medium"];
    let scattering = !medium["sigma_s"]
        .as_array()
        .is_some_and(|v| v.iter().all(|x| x.as_f64() == Some(0.0)));
    println!(
        "xtask: plan for {} at {quality_name} quality, output in {}",
        scene_arg
            .as_ref()
            .map_or("the embedded milk sphere".into(), |p| p
                .display()
                .to_string()),
        out.display()
    );

    let table_dir = out.join("table");
    let weights_dir = out.join("weights");
    let mut precompute_s = None;
    let mut train_s = None;
    if scattering {
        r.stage(
            "precompute",
            "msnet-precompute",
            &[
                "--scene".into(),
                s(&scene_path),
                "--out".into(),
                s(&table_dir),
                "--grid".into(),
                q.grid.into(),
                "--photons".into(),
                q.photons.to_string(),
            ],
            &[scene_path.clone()],
            &[table_dir.join("table.json")],
        )?;
        r.stage(
            "train",
            "msnet-train",
            &[
                "--table".into(),
                s(&table_dir),
                "--out".into(),
                s(&weights_dir),
                "--iterations".into(),
                q.iterations.to_string(),
            ],
            &[table_dir.join("table.json")],
            &[weights_dir.join("weights.msnn")],
        )?;
        let tm: Value =
            serde_json::from_str(&std::fs::read_to_string(table_dir.join("table.json"))?)?;
        precompute_s = tm["wall-time-s"].as_f64();
        let wm: Value =
            serde_json::from_str(&std::fs::read_to_string(weights_dir.join("weights.json"))?)?;
        train_s = wm["wall-time-s"].as_f64();
    } else {
        r.skip(
            "precompute",
            "the medium does not scatter (a pure absorber has no order >= 3 term)",
        );
        r.skip("train", "no table");
    }

    // Reference and the error-against-time series.
    let renders = out.join("renders");
    let reference = renders.join("reference.exr");
    r.stage(
        "reference",
        "msnet-render",
        &[
            "--scene".into(),
            s(&scene_path),
            "--out".into(),
            s(&reference),
            "--method".into(),
            "pt".into(),
            "--spp".into(),
            q.reference_spp.to_string(),
            "--seed".into(),
            "999".into(),
        ],
        &[scene_path.clone()],
        &[reference.clone()],
    )?;
    let mut methods: Vec<(&str, Vec<String>)> = vec![("pt", vec!["--method".into(), "pt".into()])];
    if scattering {
        methods.push((
            "vrl+table",
            vec![
                "--ms".into(),
                "table".into(),
                "--table".into(),
                s(&table_dir),
            ],
        ));
        methods.push((
            "vrl+decoded",
            vec![
                "--ms".into(),
                "decoded".into(),
                "--table".into(),
                s(&table_dir),
                "--weights".into(),
                s(&weights_dir.join("weights.msnn")),
            ],
        ));
        methods.push((
            "vrl+network",
            vec![
                "--ms".into(),
                "network".into(),
                "--weights".into(),
                s(&weights_dir.join("weights.msnn")),
            ],
        ));
    } else {
        r.skip(
            "vrl+table / decoded / network",
            "no scattering: the path tracer and the surface term are all there is",
        );
    }
    let mut rows = Vec::new();
    for (name, extra) in &methods {
        for &spp in q.budgets {
            let spp = if *name == "pt" { spp * 16 } else { spp };
            let file = renders.join(format!("{}-{spp}.exr", name.replace('+', "-")));
            let mut a = vec![
                "--scene".into(),
                s(&scene_path),
                "--out".into(),
                s(&file),
                "--spp".into(),
                spp.to_string(),
                "--reference".into(),
                s(&reference),
            ];
            a.extend(extra.iter().cloned());
            let mut inputs = vec![scene_path.clone(), reference.clone()];
            if *name != "pt" {
                inputs.push(table_dir.join("table.json"));
                inputs.push(weights_dir.join("weights.msnn"));
            }
            r.stage(
                &format!("{name} {spp} spp"),
                "msnet-render",
                &a,
                &inputs,
                &[file.clone()],
            )?;
            let meta: Value =
                serde_json::from_str(&std::fs::read_to_string(file.with_extension("json"))?)?;
            rows.push(json!({"method": name, "spp": spp, "wall-time-s": meta["wall-time-s"], "rel-rmse": meta["rel-rmse"], "terms": meta["terms"], "image": file.with_extension("png").file_name().map(|f| f.to_string_lossy().to_string())}));
        }
    }
    write_report(
        &out,
        &quality_name,
        &material,
        &r.plan,
        &rows,
        precompute_s,
        train_s,
        &table_dir,
        &weights_dir,
    )?;
    println!("xtask: report in {}", out.join("report.md").display());
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn write_report(
    out: &Path,
    quality: &str,
    material: &str,
    plan: &[(String, String)],
    rows: &[Value],
    precompute_s: Option<f64>,
    train_s: Option<f64>,
    table_dir: &Path,
    weights_dir: &Path,
) -> Result<()> {
    let table_bytes = std::fs::metadata(table_dir.join("table.npy"))
        .map(|m| m.len())
        .ok();
    let weights_bytes = std::fs::metadata(weights_dir.join("weights.msnn"))
        .map(|m| m.len())
        .ok();
    let weights_meta: Option<Value> = std::fs::read_to_string(weights_dir.join("weights.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let mut md = format!(
        "# msnet pipeline report\n\nmaterial `{material}`, quality `{quality}`\n\n## Plan\n\n| stage | status |\n|---|---|\n"
    );
    for (name, status) in plan {
        md.push_str(&format!("| {name} | {status} |\n"));
    }
    md.push_str("\n## Sizes and times\n\n");
    if let (Some(b), Some(t)) = (table_bytes, precompute_s) {
        md.push_str(&format!(
            "- full table: {:.2} MB, precomputed in {t:.1} s\n",
            b as f64 / 1e6
        ));
    }
    if let (Some(b), Some(t)) = (weights_bytes, train_s) {
        md.push_str(&format!(
            "- networks: {b} bytes (1623 floats), trained in {t:.1} s\n"
        ));
    }
    if let Some(w) = &weights_meta {
        md.push_str("\n| channel | validation MSE (ln J) | validation rel. L2 | decoded table rel. L2 |\n|---|---|---|---|\n");
        for c in w["channels"].as_array().into_iter().flatten() {
            md.push_str(&format!(
                "| {} | {:.3e} | {:.2} % | {:.2} % |\n",
                c["channel"].as_str().unwrap_or("?"),
                c["validation-loss-log"].as_f64().unwrap_or(f64::NAN),
                100.0 * c["validation-rel-l2-linear"].as_f64().unwrap_or(f64::NAN),
                100.0 * c["table-rel-l2-linear"].as_f64().unwrap_or(f64::NAN)
            ));
        }
    }
    md.push_str("\n## Error against run time\n\nRelative RMSE against the long path-traced reference (which contains every term, the surface-medium interreflection included).\n\n| method | spp | wall time (s) | rel. RMSE | per-term times (s) |\n|---|---|---|---|---|\n");
    for row in rows {
        let terms = row["terms"]
            .as_object()
            .map(|t| {
                t.iter()
                    .map(|(k, v)| format!("{k} {:.2}", v["wall-time-s"].as_f64().unwrap_or(0.0)))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default();
        md.push_str(&format!(
            "| {} | {} | {:.2} | {:.4} | {terms} |\n",
            row["method"].as_str().unwrap_or("?"),
            row["spp"],
            row["wall-time-s"].as_f64().unwrap_or(0.0),
            row["rel-rmse"].as_f64().unwrap_or(f64::NAN)
        ));
    }
    md.push_str("\n![error against run time](error_vs_time.svg)\n\n## Images (highest budget of each method)\n\n");
    let mut last = std::collections::BTreeMap::new();
    for row in rows {
        last.insert(
            row["method"].as_str().unwrap_or("?").to_string(),
            row["image"].as_str().unwrap_or("").to_string(),
        );
    }
    md.push_str("![reference](renders/reference.png)");
    for (m, img) in &last {
        md.push_str(&format!(" ![{m}](renders/{img})"));
    }
    md.push('\n');
    std::fs::write(out.join("report.md"), md)?;
    std::fs::write(
        out.join("report.json"),
        serde_json::to_string_pretty(
            &json!({"material": material, "quality": quality, "plan": plan, "precompute-s": precompute_s, "train-s": train_s, "table-bytes": table_bytes, "weights-bytes": weights_bytes, "weights": weights_meta, "error-vs-time": rows}),
        )?,
    )?;
    std::fs::write(out.join("error_vs_time.svg"), svg_plot(rows))?;
    Ok(())
}

/// Whole decades [floor(min), ceil(max)] covering log10 values, at least one decade wide ([0, 1] when empty).
fn decade_range(logs: &[f64]) -> (f64, f64) {
    let lo = logs.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = logs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    (lo.floor(), hi.ceil().max(lo.floor() + 1.0))
}

/// A log-log plot of relative RMSE against wall time, one polyline per method, hand-written SVG.
fn svg_plot(rows: &[Value]) -> String {
    let pts: Vec<(String, f64, f64)> = rows
        .iter()
        .filter_map(|r| {
            Some((
                r["method"].as_str()?.to_string(),
                r["wall-time-s"].as_f64()?.max(1e-3),
                r["rel-rmse"].as_f64()?.max(1e-6),
            ))
        })
        .collect();
    let (w, h, m) = (640.0, 420.0, 60.0);
    let lx: Vec<f64> = pts.iter().map(|p| p.1.log10()).collect();
    let ly: Vec<f64> = pts.iter().map(|p| p.2.log10()).collect();
    let (x0, x1) = decade_range(&lx);
    let (y0, y1) = decade_range(&ly);
    let px = |v: f64| m + (v.log10() - x0) / (x1 - x0) * (w - 2.0 * m);
    let py = |v: f64| h - m - (v.log10() - y0) / (y1 - y0) * (h - 2.0 * m);
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<rect x=\"{m}\" y=\"{m}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n",
        w - 2.0 * m,
        h - 2.0 * m
    );
    for e in (x0 as i32)..=(x1 as i32) {
        let x = px(10f64.powi(e));
        svg.push_str(&format!(
            "<text x=\"{x}\" y=\"{}\" text-anchor=\"middle\">1e{e}</text>\n",
            h - m + 16.0
        ));
    }
    for e in (y0 as i32)..=(y1 as i32) {
        let y = py(10f64.powi(e));
        svg.push_str(&format!(
            "<text x=\"{}\" y=\"{y}\" text-anchor=\"end\">1e{e}</text>\n",
            m - 6.0
        ));
    }
    svg.push_str(&format!("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">wall time (s)</text>\n<text x=\"14\" y=\"{}\" transform=\"rotate(-90 14 {})\" text-anchor=\"middle\">relative RMSE</text>\n", w / 2.0, h - 12.0, h / 2.0, h / 2.0));
    let colors = ["#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e"];
    let mut methods: Vec<String> = pts.iter().map(|p| p.0.clone()).collect();
    methods.dedup();
    for (i, name) in methods.iter().enumerate() {
        let line: Vec<String> = pts
            .iter()
            .filter(|p| &p.0 == name)
            .map(|p| format!("{:.1},{:.1}", px(p.1), py(p.2)))
            .collect();
        let color = colors[i % colors.len()];
        svg.push_str(&format!(
            "<polyline fill=\"none\" stroke=\"{color}\" stroke-width=\"2\" points=\"{}\"/>\n",
            line.join(" ")
        ));
        svg.push_str(&format!(
            "<text x=\"{}\" y=\"{}\" fill=\"{color}\">{name}</text>\n",
            w - m - 100.0,
            m + 16.0 + 14.0 * i as f64
        ));
    }
    svg.push_str("</svg>\n");
    svg
}
