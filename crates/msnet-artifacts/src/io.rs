//! Atomic writes, JSON files and content hashes.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;
use sha2::{Digest, Sha256};

/// Everything that can go wrong reading or writing an artifact. Each variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ArtifactError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{path}: {source}")]
    Material {
        path: PathBuf,
        source: msnet_medium::MaterialError,
    },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error(
        "{path}: another process is writing this set of files (it holds this lock file); wait for it to finish, or give this run another --out"
    )]
    Busy { path: PathBuf },
}

impl ArtifactError {
    pub fn invalid(path: &Path, message: impl Into<String>) -> Self {
        ArtifactError::Invalid {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// Write `bytes` to `path` atomically: a temporary file in the same folder, flushed and synced, then renamed over
/// the target. A crash leaves either the old file or the new one, never half of either.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ArtifactError> {
    let io_err = |source| ArtifactError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(io_err)?;
    }
    let file_name = path
        .file_name()
        .ok_or_else(|| ArtifactError::invalid(path, "not a file path"))?;
    let tmp = path.with_file_name(format!(
        ".{}.{}.tmp",
        file_name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io_err)
}

/// Pretty-printed JSON, written atomically.
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> Result<(), ArtifactError> {
    write_atomic(path, &json_bytes(path, value)?)
}

/// The pretty-printed JSON text of `value` with a final newline, as every sidecar is written (`path` names the
/// file in the error).
pub fn json_bytes<T: Serialize>(path: &Path, value: &T) -> Result<Vec<u8>, ArtifactError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|source| ArtifactError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    text.push('\n');
    Ok(text.into_bytes())
}

/// Read and parse a JSON file; errors name the file, and serde's message names the field, line and column.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, ArtifactError> {
    let text = std::fs::read_to_string(path).map_err(|source| ArtifactError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|source| ArtifactError::Json {
        path: path.to_path_buf(),
        source,
    })
}

/// An error and its causes on one line, `outer: cause: cause`, each message once. The crates' errors show their
/// cause in their own message (`{path}: {source}`) *and* return it from `source()`, so printing the chain as is
/// (anyhow's `{:#}`) repeated every IO and JSON message, a material's three times; a cause whose text the line
/// already holds is left out.
pub fn report(error: &(dyn std::error::Error + 'static)) -> String {
    let mut line = error.to_string();
    let mut cause = error.source();
    while let Some(e) = cause {
        let text = e.to_string();
        if !line.contains(&text) {
            line.push_str(": ");
            line.push_str(&text);
        }
        cause = e.source();
    }
    line
}

/// SHA-256 of `bytes`, lower-case hex.
pub fn content_hash(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of a file's bytes.
/// A file's length in bytes, an IO error naming the file if it cannot be read: what loaders check sizes against
/// before they read.
pub fn file_len(path: &Path) -> Result<u64, ArtifactError> {
    std::fs::metadata(path)
        .map(|m| m.len())
        .map_err(|source| ArtifactError::Io {
            path: path.to_path_buf(),
            source,
        })
}

pub fn file_hash(path: &Path) -> Result<String, ArtifactError> {
    let bytes = std::fs::read(path).map_err(|source| ArtifactError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(content_hash(&bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("msnet-artifacts-io-{}", std::process::id()));
        let path = dir.join("a.json");
        write_json_atomic(&path, &vec![1, 2, 3]).unwrap();
        write_json_atomic(&path, &vec![4]).unwrap();
        let back: Vec<i32> = read_json(&path).unwrap();
        assert_eq!(back, vec![4]);
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty());
        let err = read_json::<Vec<String>>(&path).unwrap_err().to_string();
        assert!(err.contains("a.json"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn report_names_each_cause_once() {
        let path = std::env::temp_dir().join(format!("msnet-report-{}.json", std::process::id()));
        std::fs::write(&path, "{\"a\": ").unwrap();
        let err = read_json::<Vec<i32>>(&path).unwrap_err();
        let line = report(&err);
        let serde_message = serde_json::from_str::<Vec<i32>>("{\"a\": ")
            .unwrap_err()
            .to_string();
        assert_eq!(line.matches(&serde_message).count(), 1, "{line}");
        assert!(line.starts_with(&path.display().to_string()), "{line}");
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn hash_is_sha256() {
        assert_eq!(
            content_hash(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
