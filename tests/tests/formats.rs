//! Hundreds of seeded mutations per input format through the library loaders: each must give a clean error
//! (naming the file, for the loaders that read one) or a finite, valid result; never a panic or a NaN. Each test
//! prints its counts (`cargo test -p msnet-tests --release -- --nocapture`); `-- --ignored soak` runs ten times as
//! many, with other seeds.

use std::collections::BTreeMap;

use msnet_artifacts::npy;
use msnet_artifacts::sidecar::{
    BoundaryCalibrationRecord, ChannelFigures, FORMAT_VERSION, InputRef, MaterialRecord,
    TABLE_MIN_ORDER, TABLE_QUANTITY, TABLE_UNITS, TableFigures, TableMeta, WeightsMeta,
};
use msnet_artifacts::{content_hash, load_material, report};
use msnet_table::Table;
use msnet_table::grid::Grid;
use msnet_table::table::{META_FILE, STDERR_FILE, TABLE_FILE};
use msnet_tests::{Tally, all_finite, byte_mutations, json_mutations, rng, temp_dir};
use msnet_weights::CompactModel;
use msnet_weights::network::{ChannelNet, InputWarp, Normalization, PAPER_ARCHITECTURE};
use rand::RngExt;
use serde_json::Value;

/// `.npy` bytes with an arbitrary header text (padded to 64 bytes) and data bytes.
fn npy_with_header(version: u8, header: &str, data: &[u8]) -> Vec<u8> {
    let mut h = header.to_string();
    let fixed = if version == 1 { 10 } else { 12 };
    let unpadded = fixed + h.len() + 1;
    h.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    h.push('\n');
    let mut b = npy::MAGIC.to_vec();
    b.extend_from_slice(&[version, 0]);
    if version == 1 {
        b.extend_from_slice(&(h.len() as u16).to_le_bytes());
    } else {
        b.extend_from_slice(&(h.len() as u32).to_le_bytes());
    }
    b.extend_from_slice(h.as_bytes());
    b.extend_from_slice(data);
    b
}

#[test]
fn npy() {
    let mut r = rng(1);
    let shape = [3usize, 2, 4, 5];
    let data: Vec<f32> = (0..120).map(|_| r.random_range(0.0..10.0)).collect();
    let good = npy::encode(&shape, &data);
    let data_bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    let mut cases = byte_mutations(&good, &mut r, 150, 400);
    let header = |descr: &str, fortran: &str, shape: &str| {
        format!("{{'descr': '{descr}', 'fortran_order': {fortran}, 'shape': {shape}, }}")
    };
    for descr in ["<f8", ">f4", "|u1", "<i4", "<f2", "", "f4", "<f4'"] {
        cases.push((
            format!("dtype {descr}"),
            npy_with_header(1, &header(descr, "False", "(3, 2, 4, 5)"), &data_bytes),
        ));
    }
    for fortran in ["True", "1", "", "None"] {
        cases.push((
            format!("fortran_order {fortran}"),
            npy_with_header(1, &header("<f4", fortran, "(3, 2, 4, 5)"), &data_bytes),
        ));
    }
    for s in [
        "(99999999999999999999,)",
        "(18446744073709551615, 2)",
        "(4611686018427387904, 4)",
        "(4611686018427387904,)",
        "(-1, 120)",
        "()",
        "(0,)",
        "(120)",
        "((2, 3), 20)",
        "(1, 1, 1, 1, 1, 1, 1, 1, 120)",
        "(3, 2, 4, 5, 1)",
        "(3, 2, 4, 6)",
        "[3, 2, 4, 5]",
        "(3, 2, 4, 5",
        "(a, b)",
        "(1e3,)",
    ] {
        cases.push((
            format!("shape {s}"),
            npy_with_header(1, &header("<f4", "False", s), &data_bytes),
        ));
    }
    for v in [2u8, 3, 0, 4, 255] {
        cases.push((
            format!("version {v}"),
            npy_with_header(v, &header("<f4", "False", "(3, 2, 4, 5)"), &data_bytes),
        ));
    }
    let mut huge_len = good.clone();
    huge_len[6] = 2;
    huge_len[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
    cases.push(("version 2, header length u32::MAX".into(), huge_len));
    cases.push(("no keys".into(), npy_with_header(1, "{}", &data_bytes)));
    cases.push((
        "not text".into(),
        npy_with_header(1, "\u{0}\u{1}\u{2}", &data_bytes),
    ));
    for (k, v) in [
        (7usize, f32::NAN),
        (0, f32::INFINITY),
        (119, f32::NEG_INFINITY),
    ] {
        let mut d = data.clone();
        d[k] = v;
        cases.push((format!("value {k} = {v}"), npy::encode(&shape, &d)));
    }
    let mut tally = Tally::new("npy");
    let valid = |a: &npy::NpyArray| -> Result<(), String> {
        if a.shape.iter().product::<usize>() != a.data.len() {
            return Err(format!("shape {:?} with {} values", a.shape, a.data.len()));
        }
        match a.data.iter().position(|v| !v.is_finite()) {
            Some(i) => Err(format!("value {i} is {}", a.data[i])),
            None => Ok(()),
        }
    };
    for (label, bytes) in &cases {
        tally.check(
            label,
            &[],
            || npy::decode(bytes, None).map_err(|e| e.to_string()),
            valid,
        );
        tally.check(
            &format!("{label} (expected shape)"),
            &[],
            || npy::decode(bytes, Some(&shape)).map_err(|e| e.to_string()),
            valid,
        );
    }
    // Through a file: the error names it.
    let dir = temp_dir("npy");
    for (i, (label, bytes)) in cases.iter().enumerate().step_by(7) {
        let path = dir.join(format!("case{i}.npy"));
        std::fs::write(&path, bytes).unwrap();
        let name = path.display().to_string();
        tally.check(
            &format!("{label} (file)"),
            &[&name],
            || npy::read(&path, None).map_err(|e| e.to_string()),
            valid,
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
    tally.finish();
}

fn small_grid() -> Grid {
    Grid::warped(12.0, -12.0, 12.0, [3, 4, 2, 2])
}

fn table_meta(grid: &Grid) -> TableMeta {
    TableMeta {
        format_version: FORMAT_VERSION,
        quantity: TABLE_QUANTITY.into(),
        min_order: TABLE_MIN_ORDER,
        units: TABLE_UNITS.into(),
        material: MaterialRecord {
            name: "test".into(),
            albedo: [0.9; 3],
            g: [0.0; 3],
            sigma_s: [0.9; 3],
            sigma_a: [0.1; 3],
            unit: "mm^-1".into(),
        },
        axes: vec![grid.to_axes(); 3],
        photons: 16,
        seed: 1,
        wall_time_s: 0.5,
        inputs_hash: "x".into(),
        inputs: BTreeMap::new(),
        code_version: "test".into(),
        extent_rule: "test".into(),
        kill_radius: vec![None; 3],
        figures: TableFigures::default(),
        boundary_calibration: Some(calibration()),
    }
}

fn calibration() -> BoundaryCalibrationRecord {
    BoundaryCalibrationRecord {
        method: "test".into(),
        k: [0.7; 3],
        k_stderr: [0.01; 3],
        z_b_mfp: [0.7; 3],
        saturated: [false; 3],
        tilt_blend: [0.1; 3],
        extrapolation_profile: Some("milne".into()),
        incidence_cosines: Some(vec![1.0, 0.5]),
        incidence_scale: Some([vec![1.0, 0.9], vec![1.0, 0.9], vec![1.0, 0.9]]),
        exit_position_error: None,
        reference_exitance: [0.1; 3],
        reference_stderr: [0.001; 3],
        infinite_model_exitance: [0.2; 3],
        photons: 16,
        seed: 1,
        wall_time_s: 0.1,
        dielectric: None,
    }
}

fn small_table() -> (Table, TableMeta) {
    let grid = small_grid();
    let n = 3 * grid.shape().iter().product::<usize>();
    let values: Vec<f32> = (0..n).map(|i| 1.0 + (i % 7) as f32).collect();
    let table = Table::from_parts(
        [grid.clone(), grid.clone(), grid.clone()],
        values,
        vec![0.01; n],
    )
    .unwrap();
    (table, table_meta(&grid))
}

fn valid_table(t: &(Table, TableMeta)) -> Result<(), String> {
    let v = t.0.values();
    match v
        .iter()
        .chain(t.0.stderr())
        .position(|x| !(x.is_finite() && *x >= 0.0))
    {
        Some(i) => Err(format!(
            "value {i} is {}",
            v.get(i).copied().unwrap_or(f32::NAN)
        )),
        None => Ok(()),
    }
}

#[test]
fn table_json_and_its_arrays() {
    let mut r = rng(2);
    let dir = temp_dir("table");
    let (table, meta) = small_table();
    table.write(&dir, &meta).unwrap();
    let good_meta = std::fs::read_to_string(dir.join(META_FILE)).unwrap();
    let good_npy = std::fs::read(dir.join(TABLE_FILE)).unwrap();
    let good_stderr = std::fs::read(dir.join(STDERR_FILE)).unwrap();
    let doc: Value = serde_json::from_str(&good_meta).unwrap();
    let dir_name = dir.display().to_string();
    let mut tally = Tally::new("table.json");
    let restore = || {
        std::fs::write(dir.join(TABLE_FILE), &good_npy).unwrap();
        std::fs::write(dir.join(STDERR_FILE), &good_stderr).unwrap();
    };
    let mut texts = json_mutations(&doc, &mut r, 700);
    for (label, bytes) in byte_mutations(good_meta.as_bytes(), &mut r, 60, 150) {
        texts.push((label, String::from_utf8_lossy(&bytes).to_string()));
    }
    for (label, text) in &texts {
        std::fs::write(dir.join(META_FILE), text).unwrap();
        tally.check(
            label,
            &[&dir_name],
            || Table::read(&dir).map_err(|e| report(&e)),
            valid_table,
        );
        // What decode and --ms decoded do with a table.json: its grid only, checked against its data.
        let meta_path = dir.join(META_FILE);
        tally.check(
            &format!("{label} (grid only)"),
            &[&dir_name],
            || {
                let m = msnet_table::table::read_table_meta(&meta_path).map_err(|e| report(&e))?;
                let grids =
                    msnet_table::table::grids_from_meta(&m, &meta_path).map_err(|e| report(&e))?;
                msnet_table::table::check_grid_against_data(&meta_path, &grids)
                    .map_err(|e| report(&e))?;
                Ok(grids)
            },
            |g| {
                let cells = g[0].shape().iter().product::<usize>();
                if cells <= msnet_table::table::MAX_CELLS_PER_CHANNEL {
                    Ok(())
                } else {
                    Err(format!("{cells} cells"))
                }
            },
        );
    }
    tally.finish();

    // The arrays: damaged as they are (the hash catches them), and resealed (the hash updated, so the .npy
    // reader itself is reached).
    let mut tally = Tally::new("table.npy");
    std::fs::write(dir.join(META_FILE), &good_meta).unwrap();
    for (label, bytes) in byte_mutations(&good_npy, &mut r, 60, 150) {
        for reseal in [false, true] {
            restore();
            std::fs::write(dir.join(TABLE_FILE), &bytes).unwrap();
            let mut d = doc.clone();
            if reseal {
                d["inputs"]["table.npy"]["hash"] = Value::from(content_hash(&bytes));
            }
            std::fs::write(dir.join(META_FILE), d.to_string()).unwrap();
            tally.check(
                &format!("{label} (resealed {reseal})"),
                &[&dir_name],
                || Table::read(&dir).map_err(|e| report(&e)),
                valid_table,
            );
        }
    }
    tally.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}

fn model(seed: u64) -> CompactModel {
    let mut r = rng(seed);
    let nets = std::array::from_fn(|c| ChannelNet {
        arch: PAPER_ARCHITECTURE,
        norm: Normalization {
            warp: InputWarp::SignedSqrt,
            input_min: [0.0, -12.0, 0.0, 0.0],
            input_max: [
                12.0 + c as f32,
                12.0,
                std::f32::consts::PI,
                std::f32::consts::PI,
            ],
            output_shift: -3.0,
            output_scale: 2.5,
        },
        params: (0..PAPER_ARCHITECTURE.parameter_count())
            .map(|_| r.random_range(-1.0_f32..1.0))
            .collect(),
    });
    CompactModel::new(nets).unwrap()
}

fn reseal(mut bytes: Vec<u8>) -> Vec<u8> {
    if bytes.len() >= 4 {
        let n = bytes.len() - 4;
        let crc = msnet_weights::format::crc32(&bytes[..n]);
        bytes[n..].copy_from_slice(&crc.to_le_bytes());
    }
    bytes
}

#[test]
fn msnn() {
    let mut r = rng(3);
    let good = model(4).encode();
    let mut cases = byte_mutations(&good, &mut r, 200, 300);
    // Resealed: the checksum fixed after the damage, so every later check is reached.
    let resealed: Vec<(String, Vec<u8>)> = byte_mutations(&good, &mut r, 0, 400)
        .into_iter()
        .map(|(l, b)| (format!("{l}, resealed"), reseal(b)))
        .collect();
    cases.extend(resealed);
    // Header fields and normalisation floats set to extremes, resealed.
    for at in 0..20 {
        for v in [0u8, 1, 3, 64, 65, 255] {
            let mut b = good.clone();
            b[at] = v;
            cases.push((format!("header byte {at} = {v}, resealed"), reseal(b)));
        }
    }
    for k in 0..30 {
        for v in [
            f32::NAN,
            f32::INFINITY,
            1e30,
            -1e30,
            1e-44,
            0.0,
            -0.0,
            f32::MAX,
            100.0,
            -100.0,
        ] {
            let mut b = good.clone();
            b[20 + 4 * k..24 + 4 * k].copy_from_slice(&v.to_le_bytes());
            cases.push((
                format!("normalisation float {k} = {v}, resealed"),
                reseal(b),
            ));
        }
    }
    for k in (0..1623).step_by(37) {
        for v in [1e30_f32, -1e30, f32::MAX] {
            let mut b = good.clone();
            let at = 20 + 120 + 4 * k;
            b[at..at + 4].copy_from_slice(&v.to_le_bytes());
            cases.push((format!("parameter {k} = {v}, resealed"), reseal(b)));
        }
    }
    let grid = small_grid();
    let grids = [grid.clone(), grid.clone(), grid];
    let mut tally = Tally::new(".msnn");
    for (label, bytes) in &cases {
        tally.check(
            label,
            &[],
            || CompactModel::decode(bytes).map_err(|e| e.to_string()),
            |m| {
                for x in [
                    [0.0, 0.0, 0.0, 0.0],
                    [3.0, -2.0, 1.0, 2.0],
                    [1e6, -1e6, 3.1, 3.1],
                    [11.9, 11.9, 0.0, 3.0],
                ] {
                    let j = m.eval(x);
                    if !j.iter().all(|v| v.is_finite() && *v >= 0.0) {
                        return Err(format!("J{x:?} = {j:?}"));
                    }
                }
                let t = msnet_weights::decode_to_table(m, &grids);
                match t.values().iter().position(|v| !v.is_finite()) {
                    Some(i) => Err(format!("decoded cell {i} is {}", t.values()[i])),
                    None => Ok(()),
                }
            },
        );
    }
    tally.finish();
}

#[test]
fn weights_json() {
    let mut r = rng(5);
    let meta = WeightsMeta {
        format_version: FORMAT_VERSION,
        architecture: "test".into(),
        parameters: 1623,
        bytes: 6636,
        iterations: 10,
        batch: 8,
        learning_rate: 0.01,
        seed: 1,
        wall_time_s: 1.0,
        code_version: "test".into(),
        inputs_hash: "x".into(),
        inputs: BTreeMap::from([(
            "table.json".to_string(),
            InputRef {
                path: "t".into(),
                hash: "h".into(),
            },
        )]),
        channels: vec![
            ChannelFigures {
                channel: "R".into(),
                validation_loss_log: 0.1,
                validation_rel_l2_linear: 0.1,
                table_rel_l2_linear: 0.1,
                table_energy_rel_l1: Some(0.1),
            };
            3
        ],
        boundary_calibration: Some(calibration()),
        pair_loss: None,
        average: 0.0,
        huber: Some(1.0),
    };
    let good = serde_json::to_string_pretty(&meta).unwrap();
    let doc: Value = serde_json::from_str(&good).unwrap();
    let dir = temp_dir("weights-json");
    let path = dir.join("weights.json");
    let name = path.display().to_string();
    let mut texts = json_mutations(&doc, &mut r, 600);
    for (label, bytes) in byte_mutations(good.as_bytes(), &mut r, 60, 150) {
        texts.push((label, String::from_utf8_lossy(&bytes).to_string()));
    }
    let mut tally = Tally::new("weights.json");
    for (label, text) in &texts {
        std::fs::write(&path, text).unwrap();
        tally.check(
            label,
            &[&name],
            || msnet_artifacts::sidecar::read_weights_meta(&path).map_err(|e| report(&e)),
            |m| match &m.boundary_calibration {
                Some(c) if !c.k.iter().all(|k| k.is_finite() && *k >= 0.0) => {
                    Err(format!("boundary k {:?}", c.k))
                }
                _ => Ok(()),
            },
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
    tally.finish();
}

#[test]
fn scene_json() {
    let mut r = rng(6);
    let scenes = msnet_tests::workspace_root().join("fixtures/scenes");
    // The JSON scenes (the Mitsuba XML ones have their own suite, tests/mitsuba_xml.rs).
    let mut files: Vec<_> = std::fs::read_dir(&scenes)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    let dir = temp_dir("scenes");
    let mut tally = Tally::new("scene json");
    for (i, file) in files.iter().enumerate() {
        let mut doc: Value = serde_json::from_str(&std::fs::read_to_string(file).unwrap()).unwrap();
        // A mesh boundary's file is relative to its scene: the mutated copies elsewhere name it in full.
        if let Some(mesh) = doc["medium"]["boundary"]["file"].as_str() {
            doc["medium"]["boundary"]["file"] =
                Value::from(scenes.join(mesh).display().to_string());
        }
        let good = serde_json::to_string_pretty(&doc).unwrap();
        let mut texts = json_mutations(&doc, &mut r, 110);
        for (label, bytes) in byte_mutations(good.as_bytes(), &mut r, 10, 30) {
            texts.push((label, String::from_utf8_lossy(&bytes).to_string()));
        }
        // Sizes at and beyond the validator's caps.
        for (w, h) in [
            (16384, 16384),
            (16384, 1),
            (16385, 1),
            (4_000_000_000u64, 1),
        ] {
            let mut d = doc.clone();
            d["camera"]["width"] = Value::from(w);
            d["camera"]["height"] = Value::from(h);
            texts.push((format!("camera {w}x{h}"), d.to_string()));
        }
        for (j, (label, text)) in texts.iter().enumerate() {
            let label = format!("{}: {label}", file.file_name().unwrap().to_string_lossy());
            let path = dir.join(format!("scene{i}-{j}.json"));
            std::fs::write(&path, text).unwrap();
            let name = path.display().to_string();
            tally.check(
                &label,
                &[&name],
                || msnet_artifacts::scene::load_scene(&path).map_err(|e| report(&e)),
                |s| {
                    let m = &s.medium;
                    all_finite("sigma_t", &m.sigma_t())?;
                    all_finite("albedo", &m.albedo())?;
                    let _ = msnet_render::RenderScene::new(s);
                    Ok(())
                },
            );
            let _ = std::fs::remove_file(&path);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
    tally.finish();
}

#[test]
fn material_json() {
    let mut r = rng(7);
    let materials = msnet_tests::workspace_root().join("fixtures/materials");
    let dir = temp_dir("materials");
    let mut tally = Tally::new("material json");
    for (i, name) in ["wholemilk", "marble", "ketchup"].iter().enumerate() {
        let good = std::fs::read_to_string(materials.join(format!("{name}.json"))).unwrap();
        let doc: Value = serde_json::from_str(&good).unwrap();
        let mut texts = json_mutations(&doc, &mut r, 400);
        for (label, bytes) in byte_mutations(good.as_bytes(), &mut r, 30, 60) {
            texts.push((label, String::from_utf8_lossy(&bytes).to_string()));
        }
        for (j, (label, text)) in texts.iter().enumerate() {
            let path = dir.join(format!("m{i}-{j}.json"));
            std::fs::write(&path, text).unwrap();
            let file = path.display().to_string();
            tally.check(
                &format!("{name}: {label}"),
                &[&file],
                || {
                    let loaded = load_material(&file).map_err(|e| report(&e))?;
                    loaded
                        .material
                        .medium_per_mm()
                        .map_err(|e| format!("{file}: {e}"))
                },
                |m| {
                    all_finite("sigma_t", &m.sigma_t())?;
                    let a = m.albedo();
                    let g = m.g();
                    if !(a.iter().all(|x| (0.0..=1.0).contains(x))
                        && g.iter().all(|x| *x > -1.0 && *x < 1.0))
                    {
                        return Err(format!("albedo {a:?}, g {g:?}"));
                    }
                    Ok(())
                },
            );
            let _ = std::fs::remove_file(&path);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
    tally.finish();
}

/// The byte offset of an EXR attribute's value (after its name, type and size fields).
fn attribute_value(bytes: &[u8], name: &str) -> Option<usize> {
    let key = [name.as_bytes(), b"\0"].concat();
    let at = bytes.windows(key.len()).position(|w| w == key.as_slice())?;
    let after_name = at + key.len();
    let type_end = after_name + bytes[after_name..].iter().position(|&b| b == 0)? + 1;
    Some(type_end + 4)
}

#[test]
fn exr() {
    let mut r = rng(8);
    let dir = temp_dir("exr");
    let (w, h) = (7usize, 5usize);
    let pixels: Vec<f64> = (0..w * h * 3).map(|_| r.random_range(0.0..2.0)).collect();
    let good_path = dir.join("good.exr");
    msnet_render::image::write_exr(&good_path, w, h, &pixels).unwrap();
    let good = std::fs::read(&good_path).unwrap();
    let mut cases = byte_mutations(&good, &mut r, 120, 400);
    // Declared sizes: the data window's max corner set far out (60 001 x 60 001 pixels and beyond).
    if let Some(at) = attribute_value(&good, "dataWindow") {
        for (x, y) in [
            (60_000i32, 60_000i32),
            (i32::MAX, i32::MAX),
            (-5, -5),
            (6, 60_000),
            (100_000_000, 0),
        ] {
            let mut b = good.clone();
            b[at + 8..at + 12].copy_from_slice(&x.to_le_bytes());
            b[at + 12..at + 16].copy_from_slice(&y.to_le_bytes());
            cases.push((format!("dataWindow max ({x}, {y})"), b));
        }
    } else {
        panic!("the test image has no dataWindow attribute");
    }
    for (k, v) in [
        (0usize, f64::NAN),
        (40, f64::INFINITY),
        (104, f64::NEG_INFINITY),
    ] {
        let mut p = pixels.clone();
        p[k] = v;
        let path = dir.join("nonfinite.exr");
        msnet_render::image::write_exr(&path, w, h, &p).unwrap();
        cases.push((
            format!("pixel value {k} = {v}"),
            std::fs::read(&path).unwrap(),
        ));
    }
    let mut tally = Tally::new("EXR");
    for (i, (label, bytes)) in cases.iter().enumerate() {
        let path = dir.join(format!("case{i}.exr"));
        std::fs::write(&path, bytes).unwrap();
        let name = path.display().to_string();
        tally.check(
            label,
            &[&name],
            || msnet_render::image::read_exr(&path).map_err(|e| report(&e)),
            |(rw, rh, d)| {
                if d.len() != rw * rh * 3 {
                    return Err(format!("{rw}x{rh} with {} values", d.len()));
                }
                all_finite("pixel", d)
            },
        );
        tally.check(
            &format!("{label} (sized)"),
            &[&name],
            || msnet_render::image::read_exr_sized(&path, w, h).map_err(|e| report(&e)),
            |d| all_finite("pixel", d),
        );
        let _ = std::fs::remove_file(&path);
    }
    std::fs::remove_dir_all(&dir).unwrap();
    tally.finish();
}

#[test]
#[ignore = "soak: ten times the mutations of every format, other seeds (about a minute)"]
fn soak() {
    msnet_tests::with_scale(10, || {
        npy();
        table_json_and_its_arrays();
        msnn();
        weights_json();
        scene_json();
        material_json();
        exr();
    });
}
