//! `msnet-artifacts` is the contract between pipeline stages: the files one stage writes and the next reads.
//!
//! - [`io`]: atomic writes (temporary file + rename), JSON read/write whose errors name the file, content hashes;
//! - [`npy`]: a checked reader and a writer for little-endian float32 C-order `.npy` files. The reader never trusts
//!   the header: the shape must multiply out to exactly the bytes present, so a hostile header cannot make it
//!   allocate (this is why msnet does not use `ndarray-npy`'s reader);
//! - [`sidecar`]: the JSON sidecars (`table.json`, `weights.json`, `train_log.json`, `image.json`) as serde
//!   structs with a `format-version`, shared by every stage and by `xtask`;
//! - [`set`]: several files written as one set (staged in a folder, committed after a `READY` marker), so that
//!   a killed writer leaves the previous set or the new one, never a mix, and no temporaries after the next run;
//! - [`limits`]: the memory a stage may plan to use, checked before sizes from files or flags are allocated;
//! - [`mesh`]: triangle meshes (OBJ, PLY) for a medium's boundary, checked closed, oriented and finite;
//! - [`scene`]: the scene file (JSON, or the Mitsuba 3 XML subset through [`scene::mitsuba`], which also writes a
//!   scene back as Mitsuba XML), validated field by field;
//! - [`report`]: an error and its causes on one line, each message once (what the binaries print);
//! - [`load_material`]: a material by preset name or by file path.
//!
//! It knows nothing of the physics beyond the material type it re-exports.

pub mod io;
pub mod limits;
pub mod mesh;
pub mod npy;
pub mod scene;
pub mod set;
pub mod sidecar;

use std::path::{Path, PathBuf};

pub use io::{
    ArtifactError, content_hash, file_hash, file_len, json_bytes, read_json, report, write_atomic,
    write_json_atomic,
};
use msnet_medium::Material;

/// The package version; [`code_version`] is what sidecars record.
pub const CODE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The code version recorded in every sidecar and hashed into every stage's inputs: the package version and the
/// first 16 hex digits of the running executable's SHA-256, so it changes whenever the code that made an artifact
/// does (a version number alone did not: 0.1.0 for every build). Falls back to the package version alone where
/// the executable cannot be read.
pub fn code_version() -> &'static str {
    static VERSION: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    VERSION.get_or_init(|| {
        let exe = std::env::current_exe()
            .ok()
            .and_then(|p| std::fs::read(p).ok());
        match exe {
            Some(bytes) => format!("{CODE_VERSION}+exe.{}", &content_hash(&bytes)[..16]),
            None => CODE_VERSION.to_string(),
        }
    })
}

/// A material with where it came from and the hash of its text.
#[derive(Debug, Clone)]
pub struct LoadedMaterial {
    pub material: Material,
    /// The preset name or the file path, as given.
    pub origin: String,
    pub hash: String,
}

/// Load a material: a path to a JSON file if `name_or_path` names an existing file or ends in `.json`,
/// otherwise an embedded preset.
pub fn load_material(name_or_path: &str) -> Result<LoadedMaterial, ArtifactError> {
    let path = Path::new(name_or_path);
    if path.is_file() || name_or_path.ends_with(".json") {
        let text = std::fs::read_to_string(path).map_err(|source| ArtifactError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let material =
            Material::from_json_str(&text).map_err(|source| ArtifactError::Material {
                path: path.to_path_buf(),
                source,
            })?;
        return Ok(LoadedMaterial {
            material,
            origin: name_or_path.to_string(),
            hash: content_hash(text.as_bytes()),
        });
    }
    let text = Material::preset_text(name_or_path).ok_or_else(|| ArtifactError::Material {
        path: PathBuf::from(format!("preset:{name_or_path}")),
        source: msnet_medium::MaterialError::UnknownPreset(name_or_path.to_string()),
    })?;
    let material = Material::from_json_str(text).map_err(|source| ArtifactError::Material {
        path: PathBuf::from(format!("preset:{name_or_path}")),
        source,
    })?;
    Ok(LoadedMaterial {
        material,
        origin: name_or_path.to_string(),
        hash: content_hash(text.as_bytes()),
    })
}
