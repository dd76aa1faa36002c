//! The table's files: `table.npy`, `table_stderr.npy` and `table.json` written as one set and read back with
//! every size checked against the header and the file before anything is allocated.

use std::path::{Path, PathBuf};

use msnet_artifacts::npy;
use msnet_artifacts::sidecar::{
    FORMAT_VERSION, TABLE_MIN_ORDER, TABLE_QUANTITY, TABLE_UNITS, TableMeta,
};
use msnet_artifacts::{ArtifactError, content_hash, read_json};
use msnet_medium::CHANNELS;

use super::{META_FILE, NPY_OVERHEAD, SET_NAME, STDERR_FILE, TABLE_FILE, Table, check_resolution};
use crate::grid::Grid;

impl Table {
    /// Write `table.npy`, `table_stderr.npy` and `table.json` into `dir` as one file set
    /// ([`msnet_artifacts::set`]): a kill at any point leaves the previous set or the new one readable, and the
    /// next write removes what the killed one left. The sidecar records the hashes of both arrays, which
    /// [`Table::read`] requires, so a set mixed by hand is refused too.
    pub fn write(&self, dir: &Path, meta: &TableMeta) -> Result<(), ArtifactError> {
        self.write_with(dir, meta, &mut |_| true)
    }

    /// [`Table::write`], stopping where `proceed` returns false (see [`msnet_artifacts::set::write_set_with`]).
    pub fn write_with(
        &self,
        dir: &Path,
        meta: &TableMeta,
        proceed: &mut dyn FnMut(msnet_artifacts::set::SetStep) -> bool,
    ) -> Result<(), ArtifactError> {
        let shape = self.shape();
        let values = npy::encode(&shape, &self.values);
        let stderr = npy::encode(&shape, &self.stderr);
        let mut meta = meta.clone();
        meta.inputs.insert(
            "table.npy".into(),
            msnet_artifacts::sidecar::InputRef {
                path: TABLE_FILE.into(),
                hash: content_hash(&values),
            },
        );
        meta.inputs.insert(
            "table_stderr.npy".into(),
            msnet_artifacts::sidecar::InputRef {
                path: STDERR_FILE.into(),
                hash: content_hash(&stderr),
            },
        );
        let meta_path = dir.join(META_FILE);
        let mut meta_text =
            serde_json::to_string_pretty(&meta).map_err(|source| ArtifactError::Json {
                path: meta_path.clone(),
                source,
            })?;
        meta_text.push('\n');
        msnet_artifacts::set::write_set_with(
            dir,
            SET_NAME,
            &[
                (TABLE_FILE, &values),
                (STDERR_FILE, &stderr),
                (META_FILE, meta_text.as_bytes()),
            ],
            proceed,
        )
    }

    /// Read and validate a table folder: sidecar fields, axes, shapes, hashes, finiteness and sign.
    pub fn read(dir: &Path) -> Result<(Self, TableMeta), ArtifactError> {
        let dir = &msnet_artifacts::set::current_set_dir(dir, SET_NAME);
        let meta_path = dir.join(META_FILE);
        let meta = read_table_meta(&meta_path)?;
        let grids = grids_from_meta(&meta, &meta_path)?;
        let [a, b, c, d] = grids[0].shape();
        let shape = [CHANNELS, a, b, c, d];
        let mut arrays = Vec::new();
        for (key, file) in [("table.npy", TABLE_FILE), ("table_stderr.npy", STDERR_FILE)] {
            let path = dir.join(file);
            // The integrity check is not optional: a sidecar without the hash is refused, not trusted.
            let expected = meta.inputs.get(key).ok_or_else(|| {
                ArtifactError::invalid(
                    &meta_path,
                    format!("field inputs.{key}: missing (the hash of {file}; the set cannot be checked)"),
                )
            })?;
            check_array_file_length(&path, &shape)?;
            let bytes = std::fs::read(&path).map_err(|source| ArtifactError::Io {
                path: path.clone(),
                source,
            })?;
            if expected.hash != content_hash(&bytes) {
                return Err(ArtifactError::invalid(
                    &path,
                    format!(
                        "content does not match the hash recorded in {META_FILE} (a mixed or corrupted set of files)"
                    ),
                ));
            }
            let array = npy::decode(&bytes, Some(&shape))
                .map_err(|e| ArtifactError::invalid(&path, e.to_string()))?;
            if let Some(i) = array.data.iter().position(|&v| v < 0.0) {
                return Err(ArtifactError::invalid(
                    &path,
                    format!("negative value {} at flat index {i}", array.data[i]),
                ));
            }
            arrays.push(array.data);
        }
        let (Some(stderr), Some(values)) = (arrays.pop(), arrays.pop()) else {
            unreachable!("the loop above pushes two arrays")
        };
        Ok((
            Self {
                grids,
                values,
                stderr,
            },
            meta,
        ))
    }
}

/// Read `table.json` and check its fixed fields.
pub fn read_table_meta(path: &Path) -> Result<TableMeta, ArtifactError> {
    let meta: TableMeta = read_json(path)?;
    let bad = |m: String| ArtifactError::invalid(path, m);
    if meta.format_version != FORMAT_VERSION {
        return Err(bad(format!(
            "field format-version: {} is not the supported version {FORMAT_VERSION}",
            meta.format_version
        )));
    }
    if meta.quantity != TABLE_QUANTITY {
        return Err(bad(format!(
            "field quantity: expected \"{TABLE_QUANTITY}\", found \"{}\"",
            meta.quantity
        )));
    }
    if meta.units != TABLE_UNITS {
        return Err(bad(format!(
            "field units: expected \"{TABLE_UNITS}\", found \"{}\"",
            meta.units
        )));
    }
    if meta.min_order != TABLE_MIN_ORDER {
        return Err(bad(format!(
            "field min-order: expected {TABLE_MIN_ORDER}, found {}",
            meta.min_order
        )));
    }
    if let Some(c) = &meta.boundary_calibration {
        c.check(path)?;
    }
    Ok(meta)
}

/// The per-channel grids a sidecar describes.
pub fn grids_from_meta(meta: &TableMeta, path: &Path) -> Result<[Grid; CHANNELS], ArtifactError> {
    if meta.axes.len() != CHANNELS {
        return Err(ArtifactError::invalid(
            path,
            format!(
                "field axes: expected {CHANNELS} channels, found {}",
                meta.axes.len()
            ),
        ));
    }
    let grids: Vec<Grid> = meta
        .axes
        .iter()
        .enumerate()
        .map(|(c, a)| {
            Grid::from_axes(a)
                .map_err(|m| ArtifactError::invalid(path, format!("field axes[{c}]: {m}")))
        })
        .collect::<Result<_, _>>()?;
    if grids.iter().any(|g| g.shape() != grids[0].shape()) {
        return Err(ArtifactError::invalid(
            path,
            "field axes: the channels' grids differ in shape",
        ));
    }
    check_resolution("field axes", grids[0].shape(), TABLE_BYTES_PER_CELL)
        .map_err(|e| ArtifactError::invalid(path, e.to_string()))?;
    let [r, g, b]: [Grid; CHANNELS] = match grids.try_into() {
        Ok(three) => three,
        Err(_) => unreachable!("axes.len() was checked to be {CHANNELS}"),
    };
    Ok([r, g, b])
}

/// Bytes per cell and channel of a table in memory: a float32 value and its standard error.
pub const TABLE_BYTES_PER_CELL: f64 = 8.0;

/// Check that an array file is no longer than a `.npy` of `shape` can be, before reading it into memory (a
/// sidecar and its arrays are checked against each other first: a huge file beside a small grid is refused
/// without being read).
pub fn check_array_file_length(path: &Path, shape: &[usize]) -> Result<(), ArtifactError> {
    let len = msnet_artifacts::file_len(path)?;
    let data = shape
        .iter()
        .fold(4u64, |acc, &n| acc.saturating_mul(n as u64));
    if len > data + NPY_OVERHEAD || len < data {
        return Err(ArtifactError::invalid(
            path,
            format!(
                "{len} bytes, but the grid of {META_FILE} ({shape:?}) needs {data} bytes of float32 data plus a header of at most {NPY_OVERHEAD} bytes"
            ),
        ));
    }
    Ok(())
}

/// The table files beside a `table.json` that a stage uses only for its grid (`msnet-weights decode --like`,
/// `msnet-render --ms decoded`): when `table.npy` is there, its length must agree with the grid, so a sidecar
/// edited to a grid that its own data does not have is refused before the grid is allocated.
pub fn check_grid_against_data(
    meta_path: &Path,
    grids: &[Grid; CHANNELS],
) -> Result<(), ArtifactError> {
    let dir = meta_path.parent().unwrap_or(Path::new("."));
    let data = dir.join(TABLE_FILE);
    if data.is_file() {
        let [a, b, c, d] = grids[0].shape();
        check_array_file_length(&data, &[CHANNELS, a, b, c, d])?;
    }
    Ok(())
}

/// The folder of a table given either the folder or its `table.json`.
pub fn table_dir(path: &Path) -> PathBuf {
    if path.file_name().is_some_and(|n| n == META_FILE) {
        path.parent().unwrap_or(Path::new(".")).to_path_buf()
    } else {
        path.to_path_buf()
    }
}
