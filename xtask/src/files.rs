//! The helpers every task shares: where the workspace is, and reading the stages' sidecars.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde_json::Value;

/// The workspace's root folder (xtask's parent).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask sits in the workspace")
        .to_path_buf()
}

/// A render's `image.json`, through its struct: a missing or mistyped field is an error naming the file.
pub fn read_image_meta(path: &Path) -> Result<msnet_artifacts::sidecar::ImageMeta> {
    read_typed(path)
}

/// A sidecar through its struct in msnet-artifacts (table.json, weights.json, image.json): a missing or mistyped
/// field is an error naming the file and the field.
pub fn read_typed<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| {
        let kind = std::any::type_name::<T>()
            .rsplit("::")
            .next()
            .unwrap_or("sidecar");
        format!("{}: not a valid {kind}", path.display())
    })
}

pub fn read_json(path: &Path) -> Result<Value> {
    serde_json::from_str(
        &std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?,
    )
    .with_context(|| format!("{}: not valid JSON", path.display()))
}
