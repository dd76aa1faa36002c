//! `cargo xtask pipeline`: derive the plan from the scene, run the stages whose inputs changed, write the report.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde_json::{Value, json};

use crate::files::{read_image_meta, read_typed};
pub use crate::options::{Options, TableWork, quality};
use crate::plan::{MS_NEGLIGIBLE, model_plan, render_methods, scene_needs};
use crate::report;
pub use crate::runner::{Runner, bin_dir};

/// The embedded default: an optically thick sphere of whole milk (8 mm radius, 41–61 mfp across) on a floor: a scene where
/// the fast method is meant to win, and one whose every term it computes.
const DEFAULT_SCENE: &str = include_str!("../../fixtures/scenes/thick-sphere.json");

/// Seeds of the two independent path-traced references.
pub const REFERENCE_SEEDS: [u64; 2] = [999, 1999];

/// Seed of the gate renders (the blessed reference uses another: see `gate.rs`).
pub const GATE_SEED: u64 = 7;

/// What a pipeline run produced, for the gate.
pub struct Outcome {
    pub out: PathBuf,
    /// Sidecars of the order-3+ gate renders: table, decoded, network (absent when the scene needs no table).
    pub gate: Option<[PathBuf; 3]>,
    pub bin_dir: PathBuf,
    pub table_dir: PathBuf,
    pub weights: PathBuf,
    pub scene: PathBuf,
}

pub fn run(o: &Options) -> Result<Outcome> {
    let q = quality(&o.quality)?;
    std::fs::create_dir_all(&o.out)?;
    let out = o.out.canonicalize()?;

    // The scene, resized for the quality level, with the material named on the command line.
    let mut scene: Value = match &o.scene {
        // A Mitsuba XML scene is read (and checked) by the loader and goes on as the JSON scene it maps onto.
        Some(p) if msnet_artifacts::scene::is_mitsuba_file(p) => {
            serde_json::to_value(&msnet_artifacts::scene::load_scene(p)?.scene)?
        }
        _ => {
            let scene_text = match &o.scene {
                Some(p) => std::fs::read_to_string(p)
                    .with_context(|| format!("reading {}", p.display()))?,
                None => DEFAULT_SCENE.to_string(),
            };
            serde_json::from_str(&scene_text).with_context(|| {
                format!(
                    "{}: not valid JSON",
                    o.scene
                        .as_ref()
                        .map_or("the embedded scene".into(), |p| p.display().to_string())
                )
            })?
        }
    };
    // A mesh boundary's file is named relative to its scene file: the scene written into the output folder names
    // it by its full path.
    if let (Some(p), Some(file)) = (
        &o.scene,
        scene["medium"]["boundary"]["file"]
            .as_str()
            .map(str::to_string),
    ) {
        let dir = p.parent().unwrap_or(Path::new(".")).canonicalize()?;
        scene["medium"]["boundary"]["file"] = json!(dir.join(file).display().to_string());
    }
    let size = o.size.unwrap_or(q.size);
    scene["camera"]["width"] = json!(size);
    scene["camera"]["height"] = json!(size);
    let material = o.material.clone();
    if let Some(name) = &material {
        // A preset replaces the medium's coefficients at the scene's own scale (mm per scene unit; 1 if it has none).
        let m = scene["medium"]
            .as_object_mut()
            .context("the scene has no medium object")?;
        let unit_mm = m
            .get("scene_unit_mm")
            .and_then(Value::as_f64)
            .unwrap_or(1.0);
        for k in ["sigma_s", "sigma_a", "g", "material", "scene_unit_mm"] {
            m.remove(k);
        }
        if msnet_medium::PRESET_NAMES.contains(&name.as_str()) {
            m.insert("material".into(), json!(name));
            m.insert("scene_unit_mm".into(), json!(unit_mm));
        } else {
            // A material file: its coefficients (mm⁻¹) go into the scene, so its content is part of every stamp.
            let loaded = msnet_artifacts::load_material(name)?;
            let medium = loaded
                .material
                .medium_per_mm()
                .with_context(|| format!("material {name}"))?;
            m.insert(
                "sigma_s".into(),
                json!(medium.sigma_s().map(|v| v * unit_mm)),
            );
            m.insert(
                "sigma_a".into(),
                json!(medium.sigma_a().map(|v| v * unit_mm)),
            );
            m.insert("g".into(), json!(medium.g()));
        }
    }
    let scene_path = out.join("scene.json");
    let scene_bytes = serde_json::to_string_pretty(&scene)?;
    if std::fs::read_to_string(&scene_path).ok().as_deref() != Some(scene_bytes.as_str()) {
        msnet_artifacts::write_atomic(&scene_path, scene_bytes.as_bytes())?;
    }
    let loaded = msnet_artifacts::scene::load_scene(&scene_path)?;

    let bin_dir = bin_dir()?;
    let mut r = Runner {
        bin_dir: bin_dir.clone(),
        out: out.clone(),
        plan: Vec::new(),
    };
    let s = |p: &Path| p.display().to_string();

    // What the scene needs (DESIGN.md §9), from its own coefficients and size.
    let needs = scene_needs(&loaded);
    let (scattering, chord, estimate, needs_ms) = (
        needs.scattering,
        needs.chord,
        needs.order3_share,
        needs.order3,
    );
    let estimate_text = format!(
        "orders >= 3 estimated at {:.2} % of order 1: (albedo (1 - exp(-sigma_t l)))^2 with the mean chord l = 4V/S = {chord:.3} scene units, worst channel (threshold {:.0} %)",
        100.0 * estimate,
        100.0 * MS_NEGLIGIBLE
    );
    let estimate_text = if needs_ms {
        format!("{estimate_text}\n\n{}", model_plan(&loaded, chord))
    } else {
        estimate_text
    };
    println!(
        "xtask: plan for {} at {} quality, output in {}\n  {estimate_text}",
        o.scene
            .as_ref()
            .map_or("the embedded thick milk sphere".into(), |p| p
                .display()
                .to_string()),
        o.quality,
        out.display()
    );

    let table_dir = out.join("table");
    let weights_dir = out.join("weights");
    let weights = weights_dir.join("weights.msnn");
    let (mut precompute_s, mut train_s) = (None, None);
    // The table depends on the medium and its boundary (the extent), not on the camera or the lights.
    let medium_key = serde_json::to_string(&scene["medium"])?;
    let (work_flag, work) = match o.photons.map_or(q.table, TableWork::Photons) {
        TableWork::Photons(n) => ("--photons", n.to_string()),
        TableWork::Events(e) => ("--events", format!("{e:e}")),
    };
    if needs_ms {
        r.stage(
            "precompute",
            "msnet-precompute",
            &[
                "--scene".into(),
                s(&scene_path),
                "--out".into(),
                s(&table_dir),
                "--grid".into(),
                o.grid.as_deref().unwrap_or(q.grid).into(),
                work_flag.into(),
                work,
            ],
            &[],
            &medium_key,
            &[table_dir.join("table.json")],
        )?;
        r.stage(
            "train",
            "msnet-train",
            &[
                vec![
                    "--table".into(),
                    s(&table_dir),
                    "--out".into(),
                    s(&weights_dir),
                ],
                q.iterations
                    .map(|n| vec!["--iterations".into(), n.to_string()])
                    .unwrap_or_default(),
            ]
            .concat(),
            &[table_dir.join("table.json")],
            "",
            std::slice::from_ref(&weights),
        )?;
        let tm: msnet_artifacts::sidecar::TableMeta = read_typed(&table_dir.join("table.json"))?;
        precompute_s = Some(tm.wall_time_s);
        // Through msnet-artifacts' reader: the format version is checked and a staged set resolved.
        let wm = msnet_artifacts::sidecar::read_weights_meta(&weights_dir.join("weights.json"))?;
        train_s = Some(wm.wall_time_s);
    } else {
        let why = if scattering {
            format!("{estimate_text}: negligible")
        } else {
            "the medium does not scatter (a pure absorber has no order >= 3 term)".into()
        };
        r.skip("precompute", &why);
        r.skip("train", "no table");
    }

    // Two independent references (another seed each, the same frames): every row's error against the truth
    // without their noise comes from both (DESIGN.md §7).
    let renders = out.join("renders");
    let references = REFERENCE_SEEDS.map(|seed| {
        let name = if seed == REFERENCE_SEEDS[0] {
            "reference"
        } else {
            "reference2"
        };
        (name, seed, renders.join(format!("{name}.exr")))
    });
    for (name, seed, file) in &references {
        let mut a = vec![
            "--scene".into(),
            s(&scene_path),
            "--out".into(),
            s(file),
            "--method".into(),
            "pt".into(),
            "--seed".into(),
            seed.to_string(),
        ];
        match o.reference_seconds {
            Some(secs) => a.extend([
                "--spp".into(),
                "1000000000".into(),
                "--time-budget".into(),
                secs.to_string(),
            ]),
            None => a.extend([
                "--spp".into(),
                o.reference_spp.unwrap_or(q.reference_spp).to_string(),
            ]),
        }
        r.stage(
            name,
            "msnet-render",
            &a,
            std::slice::from_ref(&scene_path),
            "",
            std::slice::from_ref(file),
        )?;
    }
    let [(_, _, reference), (_, _, reference2)] = references;
    let sources = Sources {
        scene: &scene_path,
        table_dir: &table_dir,
        weights: &weights,
    };
    let ms_args = |ms: &str| sources.ms_args(ms);
    let (methods, skips) = render_methods(&needs, ms_args);
    for (name, why) in skips {
        r.skip(name, why);
    }
    let seconds = o.seconds.clone().unwrap_or_else(|| q.seconds.to_vec());
    // Budget by budget, every method one after the other: the renders compared at one budget run minutes apart
    // at most, not a whole series apart, so a drift in the machine's speed (±25 % between runs on the 2-core
    // box) moves them together. The rows are then put back in method order.
    let mut rows = Vec::new();
    for &budget in &seconds {
        for (method_index, (name, extra)) in methods.iter().enumerate() {
            let file = renders.join(format!("{}-{budget}s.exr", name.replace('+', "-")));
            let mut a = vec![
                "--scene".into(),
                s(&scene_path),
                "--out".into(),
                s(&file),
                "--spp".into(),
                "1000000000".into(),
                "--time-budget".into(),
                budget.to_string(),
                "--reference".into(),
                s(&reference),
                "--reference2".into(),
                s(&reference2),
            ];
            a.extend(extra.iter().cloned());
            let mut inputs = vec![scene_path.clone(), reference.clone(), reference2.clone()];
            if name.starts_with("vrl+") || name.starts_with("paper+") {
                inputs.push(table_dir.join("table.json"));
                inputs.push(weights.clone());
            }
            r.stage(
                &format!("{name} {budget} s"),
                "msnet-render",
                &a,
                &inputs,
                "",
                std::slice::from_ref(&file),
            )?;
            let meta = read_image_meta(&file.with_extension("json"))?;
            let noise_free = meta.noise_free.clone().with_context(|| {
                format!(
                    "{}: no noise-free errors, though two references were given",
                    file.with_extension("json").display()
                )
            })?;
            rows.push((method_index, json!({"method": name, "budget-s": budget, "frames": meta.frames, "wall-time-s": meta.wall_time_s, "rel-rmse": meta.rel_rmse, "rel-rmse-same-terms": meta.rel_rmse_same_terms, "rel-rmse-per-term": meta.rel_rmse_per_term, "rel-rmse-noise-free": noise_free.image.map(|e| e.rel_rmse), "resolved": noise_free.image.map(|e| e.resolved), "reference-noise": noise_free.image.map(|e| e.reference_noise), "noise-free": noise_free, "regions": meta.regions, "ms-boundary": meta.ms_boundary, "ms-sources": meta.ms_sources, "low-orders": meta.low_orders, "indirect": meta.indirect, "exact-bounces": meta.exact_bounces, "terms": meta.terms, "image": file.with_extension("png").file_name().map(|f| f.to_string_lossy().to_string())})));
        }
    }
    rows.sort_by_key(|(method_index, _)| *method_index);
    let rows: Vec<_> = rows.into_iter().map(|(_, row)| row).collect();

    // The order-3+ renders the CI gate compares: same seed and frames for all three sources.
    let gate = if needs_ms {
        Some(order3_renders(
            &mut r,
            &Sources {
                scene: &scene_path,
                table_dir: &table_dir,
                weights: &weights,
            },
            "gate",
            q.gate_spp,
            GATE_SEED,
        )?)
    } else {
        None
    };

    report::write(&report::Input {
        out: &out,
        quality: &o.quality,
        material: &material
            .clone()
            .or_else(|| scene["medium"]["material"].as_str().map(str::to_string))
            .unwrap_or_else(|| "(the scene's own medium)".into()),
        plan: &r.plan,
        estimate: &estimate_text,
        rows: &rows,
        precompute_s,
        train_s,
        table_dir: &table_dir,
        weights_dir: &weights_dir,
        gate: gate.as_ref(),
        gate_frames: q.gate_spp,
    })?;
    println!("xtask: report in {}", out.join("report.md").display());
    Ok(Outcome {
        out,
        gate,
        bin_dir,
        table_dir,
        weights,
        scene: scene_path,
    })
}

/// Where the order ≥ 3 term comes from.
pub struct Sources<'a> {
    pub scene: &'a Path,
    pub table_dir: &'a Path,
    pub weights: &'a Path,
}

impl Sources<'_> {
    /// msnet-render's flags for `--ms ms` (table, decoded or network).
    pub fn ms_args(&self, ms: &str) -> Vec<String> {
        let mut a = vec!["--ms".to_string(), ms.to_string()];
        if ms != "network" {
            a.extend(["--table".into(), self.table_dir.display().to_string()]);
        }
        if ms != "table" {
            a.extend(["--weights".into(), self.weights.display().to_string()]);
        }
        a
    }
}

/// Render the order-3+ term alone from the table, the decoded networks and the networks (in that order), all with
/// the same seed and frames and with per-frame block sums: `renders/{prefix}-{ms}.exr`. Returns the sidecars.
pub fn order3_renders(
    r: &mut Runner,
    src: &Sources,
    prefix: &str,
    spp: usize,
    seed: u64,
) -> Result<[PathBuf; 3]> {
    let renders = r.out.join("renders");
    let table_render = renders.join(format!("{prefix}-table.exr"));
    let mut sidecars = Vec::new();
    for ms in ["table", "decoded", "network"] {
        let file = renders.join(format!("{prefix}-{ms}.exr"));
        let mut a: Vec<String> = [
            "--scene",
            &src.scene.display().to_string(),
            "--out",
            &file.display().to_string(),
            "--orders",
            "3+",
            "--spp",
            &spp.to_string(),
            "--seed",
            &seed.to_string(),
            "--block-stats",
            // The gate's errors come from the spread of the frames, which must be independent.
            "--sampler",
            "independent",
        ]
        .iter()
        .map(|v| v.to_string())
        .collect();
        a.extend(src.ms_args(ms));
        let mut inputs = vec![
            src.scene.to_path_buf(),
            src.table_dir.join("table.json"),
            src.weights.to_path_buf(),
        ];
        if ms != "table" {
            a.extend(["--compare-to".into(), table_render.display().to_string()]);
            inputs.push(table_render.clone());
        }
        r.stage(
            &format!("{prefix} {ms}"),
            "msnet-render",
            &a,
            &inputs,
            "",
            std::slice::from_ref(&file),
        )?;
        sidecars.push(file.with_extension("json"));
    }
    Ok(<[PathBuf; 3]>::try_from(sidecars).expect("three renders"))
}
