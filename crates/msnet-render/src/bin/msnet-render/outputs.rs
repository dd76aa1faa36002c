//! The files a render writes (the image, one EXR and variance EXR per term, PNG, sidecar) as one set, and the
//! scene as Mitsuba XML for --export-mitsuba.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use msnet_artifacts::file_hash;
use msnet_artifacts::scene::mitsuba::write_mitsuba;
use msnet_artifacts::scene::{Boundary, LoadedScene, load_scene};
use msnet_artifacts::sidecar::{InputRef, TermRecord};
use msnet_render::image::encode_exr;
use msnet_render::{Accumulated, TERMS, Term};
use msnet_table::table::table_dir;

use crate::args::*;

/// FILE.TERM.exr beside FILE.exr: a term's image (also how a reference's per-term images are found).
pub(crate) fn term_path(image: &std::path::Path, t: Term) -> PathBuf {
    image.with_extension(format!("{}.exr", t.name()))
}

/// FILE.TERM.var.exr: a term's per-pixel variance of the mean.
pub(crate) fn variance_path(image: &std::path::Path, t: Term) -> PathBuf {
    image.with_extension(format!("{}.var.exr", t.name()))
}

/// Write a render's files (all beside --out) as one set: a kill leaves the previous render's files or these,
/// and the next render of the same --out finishes or removes what it left.
pub(crate) fn write_outputs(out: &std::path::Path, outputs: &[(PathBuf, Vec<u8>)]) -> Result<()> {
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = |p: &std::path::Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().to_string())
            .with_context(|| format!("--out {}: not a file name", out.display()))
    };
    let names: Vec<String> = outputs
        .iter()
        .map(|(p, _)| name(p))
        .collect::<Result<_>>()?;
    let files: Vec<(&str, &[u8])> = names
        .iter()
        .zip(outputs)
        .map(|(n, (_, b))| (n.as_str(), b.as_slice()))
        .collect();
    msnet_artifacts::set::write_set(&dir, &format!("render-{}", name(out)?), &files)?;
    Ok(())
}

/// Mean of each channel of an RGB-interleaved image.
pub(crate) fn channel_means(image: &[f64]) -> [f64; 3] {
    let n = (image.len() / 3).max(1) as f64;
    std::array::from_fn(|c| image.iter().skip(c).step_by(3).sum::<f64>() / n)
}

/// Each term's EXR (and variance EXR, from two frames on) queued in `outputs`, and its sidecar record.
pub(crate) fn term_outputs(
    args: &Args,
    acc: &Accumulated,
    terms: &[Term],
    fast: bool,
    outputs: &mut Vec<(PathBuf, Vec<u8>)>,
) -> Result<BTreeMap<String, TermRecord>> {
    let (w, h) = (acc.width, acc.height);
    let name_of = |p: &std::path::Path| p.file_name().map(|f| f.to_string_lossy().to_string());
    let mut records = BTreeMap::new();
    for t in TERMS.into_iter().filter(|t| terms.contains(t)) {
        let path = term_path(args.out(), t);
        let mean = acc.mean(t);
        outputs.push((path.clone(), encode_exr(&path, w, h, &mean)?));
        // One frame has no spread to measure: no variance image then.
        let var_path = match acc.variance_of_mean(t) {
            Some(var) => {
                let var_path = variance_path(args.out(), t);
                outputs.push((var_path.clone(), encode_exr(&var_path, w, h, &var)?));
                Some(var_path)
            }
            None => None,
        };
        let blocks = args.block_stats.then(|| &acc.block_frames[t]);
        records.insert(
            t.name().to_string(),
            TermRecord {
                block_frames: blocks.map(|b| b.iter().map(|f| f.to_vec()).collect()),
                file: name_of(&path),
                variance_file: var_path.as_deref().and_then(name_of),
                wall_time_s: fast.then_some(acc.term_seconds[t]),
                mean: mean.iter().sum::<f64>() / (w * h * 3) as f64,
                mean_rgb: channel_means(&mean),
            },
        );
    }
    Ok(records)
}

/// The inputs a render read, with their hashes.
pub(crate) fn input_records(args: &Args, scene_hash: &str) -> Result<BTreeMap<String, InputRef>> {
    let mut inputs = BTreeMap::new();
    let input = |path: &std::path::Path, hash: String| InputRef {
        path: path.display().to_string(),
        hash,
    };
    inputs.insert(
        "scene".to_string(),
        input(&args.scene, scene_hash.to_string()),
    );
    if let Some(t) = &args.table {
        let p = table_dir(t).join(msnet_table::table::META_FILE);
        inputs.insert("table".to_string(), input(&p, file_hash(&p)?));
    }
    if let Some(wf) = &args.weights {
        inputs.insert("weights".to_string(), input(wf, file_hash(wf)?));
    }
    Ok(inputs)
}

/// `--export-mitsuba`: the scene as Mitsuba 3 XML, written atomically; a mesh boundary's file named by its path
/// from the XML's folder (absolute where the two folders share no root).
pub(crate) fn export_mitsuba(args: &Args, xml: &Path) -> Result<()> {
    let loaded = load_scene(&args.scene)?;
    if xml == args.scene.as_path() {
        bail!(
            "--export-mitsuba {}: that is the scene itself",
            xml.display()
        );
    }
    let mesh_file = match &loaded.scene.medium.boundary {
        Boundary::Mesh { file, .. } => {
            let scene_dir = args.scene.parent().unwrap_or(Path::new(""));
            let resolved = |p: &Path| p.canonicalize().or_else(|_| std::path::absolute(p));
            let mesh = resolved(&scene_dir.join(file))?;
            let out_dir = resolved(xml.parent().unwrap_or(Path::new("")))?;
            Some(relative_path(&mesh, &out_dir).display().to_string())
        }
        _ => None,
    };
    let frames = args
        .spp
        .unwrap_or(loaded.defaults.frames.map_or(DEFAULT_SPP, |n| n as usize));
    let text = write_mitsuba(&loaded, mesh_file.as_deref(), frames as u64)
        .map_err(|e| anyhow::anyhow!("--scene {}: {e}", args.scene.display()))?;
    msnet_artifacts::io::write_atomic(xml, text.as_bytes())?;
    println!(
        "msnet-render: {} as Mitsuba 3 XML -> {}",
        args.scene.display(),
        xml.display()
    );
    Ok(())
}

/// `path` from `dir` (both absolute): `../` for each of dir's components past their common root.
fn relative_path(path: &Path, dir: &Path) -> PathBuf {
    let (p, d): (Vec<_>, Vec<_>) = (path.components().collect(), dir.components().collect());
    let common = p.iter().zip(&d).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return path.to_path_buf();
    }
    let mut out = PathBuf::new();
    for _ in common..d.len() {
        out.push("..");
    }
    for c in &p[common..] {
        out.push(c);
    }
    out
}

/// A Mitsuba scene's notes (what it says that has no counterpart here), on stderr; a finite max_depth is the
/// path tracer's cap (`path_traced`), and has none in the fast method.
pub(crate) fn note_mitsuba_defaults(args: &Args, loaded: &LoadedScene, path_traced: bool) {
    for note in &loaded.defaults.notes {
        eprintln!("msnet-render: note: {}: {note}", args.scene.display());
    }
    if let Some(depth) = loaded.defaults.max_depth.filter(|&d| d >= 0) {
        let what = if path_traced {
            format!(
                "caps the path tracer's paths at {depth} interactions (--max-depth -1 lifts it)"
            )
        } else {
            "is not applied: the fast method renders light of every order".to_string()
        };
        eprintln!(
            "msnet-render: note: {}: the integrator's max_depth {depth} {what}",
            args.scene.display()
        );
    }
}
