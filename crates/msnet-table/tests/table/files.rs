//! The table's files against damage and interruption: the integrity check is not optional, sizes are checked
//! before they are allocated, and a write stopped at any step leaves one whole set.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use msnet_artifacts::set::SetStep;
use msnet_artifacts::sidecar::{
    FORMAT_VERSION, MaterialRecord, TABLE_MIN_ORDER, TABLE_QUANTITY, TABLE_UNITS, TableFigures,
    TableMeta,
};
use msnet_table::Table;
use msnet_table::table::{META_FILE, STDERR_FILE, TABLE_FILE};

use crate::common::small_grid;

fn temp(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("msnet-table-files-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A small table whose every value is `fill`, with its sidecar.
fn table(fill: f32) -> (Table, TableMeta) {
    let grid = small_grid(0.9, 0.0, [3, 4, 2, 2]);
    let n = 3 * grid.shape().iter().product::<usize>();
    let table = Table::from_parts(
        [grid.clone(), grid.clone(), grid.clone()],
        vec![fill; n],
        vec![0.0; n],
    )
    .unwrap();
    let meta = TableMeta {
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
        wall_time_s: 0.0,
        inputs_hash: "x".into(),
        inputs: BTreeMap::new(),
        code_version: "test".into(),
        extent_rule: "test".into(),
        kill_radius: vec![None; 3],
        figures: TableFigures::default(),
        boundary_calibration: None,
    };
    (table, meta)
}

fn edit_meta(dir: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let path = dir.join(META_FILE);
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    edit(&mut v);
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
}

#[test]
fn removing_a_hash_entry_does_not_turn_the_integrity_check_off() {
    let dir = temp("hash");
    let (t, meta) = table(1.0);
    t.write(&dir, &meta).unwrap();
    assert!(Table::read(&dir).is_ok());
    for key in ["table.npy", "table_stderr.npy"] {
        t.write(&dir, &meta).unwrap();
        edit_meta(&dir, |v| {
            v["inputs"].as_object_mut().unwrap().remove(key);
        });
        let e = Table::read(&dir).unwrap_err().to_string();
        assert!(
            e.contains(META_FILE) && e.contains(&format!("inputs.{key}")),
            "{e}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_grid_that_does_not_fit_its_data_or_memory_is_refused_before_allocating() {
    let dir = temp("size");
    let (t, meta) = table(1.0);
    t.write(&dir, &meta).unwrap();
    // A huge array file beside the small grid: refused from its length, without being read.
    let big = std::fs::File::create(dir.join(STDERR_FILE)).unwrap();
    big.set_len(1 << 40).unwrap();
    let e = Table::read(&dir).unwrap_err().to_string();
    assert!(e.contains(STDERR_FILE) && e.contains("bytes"), "{e}");
    // A sidecar declaring a grid of 6·10⁹ cells per channel: refused by its size, naming the limit.
    t.write(&dir, &meta).unwrap();
    edit_meta(&dir, |v| {
        for c in 0..3 {
            for axis in ["rho", "z"] {
                let edges: Vec<f64> = (0..=40_000).map(|i| i as f64 * 1e-3).collect();
                let edges: Vec<f64> = if axis == "z" {
                    edges.iter().map(|e| e - 20.0).collect()
                } else {
                    edges
                };
                v["axes"][c][axis] = serde_json::json!(edges);
            }
        }
    });
    let e = Table::read(&dir).unwrap_err().to_string();
    assert!(
        e.contains("field axes")
            && e.contains(&msnet_table::table::MAX_CELLS_PER_CHANNEL.to_string()),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_write_stopped_at_any_step_leaves_the_old_or_the_new_table_and_no_temporaries_after_the_next() {
    let steps = [
        SetStep::Staged(0),
        SetStep::Staged(1),
        SetStep::Staged(2),
        SetStep::Ready,
        SetStep::Committed(0),
        SetStep::Committed(1),
        SetStep::Committed(2),
        SetStep::Done,
    ];
    let (old, meta) = table(1.0);
    let (new, _) = table(2.0);
    for stop in steps {
        let dir = temp("kill");
        old.write(&dir, &meta).unwrap();
        new.write_with(&dir, &meta, &mut |s| s != stop).unwrap();
        let (seen, _) = Table::read(&dir).unwrap_or_else(|e| panic!("stopped at {stop:?}: {e}"));
        let expected = if matches!(stop, SetStep::Staged(_)) {
            &old
        } else {
            &new
        };
        assert_eq!(&seen, expected, "stopped at {stop:?}");
        new.write(&dir, &meta).unwrap();
        assert_eq!(&Table::read(&dir).unwrap().0, &new);
        let mut left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        left.sort();
        assert_eq!(
            left,
            [META_FILE, TABLE_FILE, STDERR_FILE],
            "stopped at {stop:?}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
