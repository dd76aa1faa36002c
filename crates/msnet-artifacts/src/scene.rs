//! The scene file of DESIGN.md §6 (`fixtures/scenes/*.json`), in scene units, with validation that names the field.
//!
//! Both the precompute stage (which sizes the table from the medium) and the renderer read it, so it lives here.

use std::path::Path;

use msnet_medium::{GValue, Material, MaterialError, Medium, MediumError};
use serde::{Deserialize, Serialize};

use crate::io::{ArtifactError, content_hash};
pub use crate::mesh::Affine;
use crate::mesh::{TriangleMesh, load_mesh_transformed};

mod interface;
mod lights;
pub mod mitsuba;
mod surfaces;
pub use interface::Interface;
pub use lights::LightDesc;
pub use mitsuba::{SceneDefaults, XmlError};
pub use surfaces::SurfaceDesc;

type V3 = [f64; 3];

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub camera: CameraDesc,
    pub medium: MediumDesc,
    #[serde(default)]
    pub lights: Vec<LightDesc>,
    #[serde(default)]
    pub surfaces: Vec<SurfaceDesc>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    pub origin: V3,
    pub target: V3,
    pub up: V3,
    pub fov_y_deg: f64,
    pub width: u32,
    pub height: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MediumDesc {
    /// Coefficients per scene unit (when no `material` is named).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_s: Option<V3>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_a: Option<V3>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub g: Option<GValue>,
    /// A preset name (coefficients in mm⁻¹), scaled by `scene_unit_mm`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene_unit_mm: Option<f64>,
    pub boundary: Boundary,
    #[serde(default)]
    pub interface: Interface,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Boundary {
    Sphere {
        center: V3,
        radius: f64,
    },
    Box {
        min: V3,
        max: V3,
    },
    /// A closed triangle mesh (`.obj` or `.ply`, relative to the scene file), placed as `p · scale + translate`,
    /// then by `to_world` where it is given.
    Mesh {
        file: String,
        #[serde(default = "unit_scale")]
        scale: f64,
        #[serde(default)]
        translate: V3,
        /// An affine map (three rows of four: the linear part and the translation) applied after `scale` and
        /// `translate`: a Mitsuba shape's `to_world` that is more than a scale and a translation.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        to_world: Option<Affine>,
    },
}

fn unit_scale() -> f64 {
    1.0
}

/// What a loaded scene's medium fills: an analytic shape, or the mesh read from the scene's `boundary.file`.
#[derive(Debug, Clone, Copy)]
pub enum Filled<'a> {
    Sphere { center: V3, radius: f64 },
    Box { min: V3, max: V3 },
    Mesh(&'a TriangleMesh),
}

impl Filled<'_> {
    /// Whether a point lies strictly inside the medium (a mesh: by the parity of a ray's crossings).
    pub fn contains(&self, p: [f64; 3]) -> bool {
        match *self {
            Filled::Sphere { center, radius } => {
                (0..3).map(|i| (p[i] - center[i]).powi(2)).sum::<f64>() < radius * radius
            }
            Filled::Box { min, max } => (0..3).all(|i| p[i] > min[i] && p[i] < max[i]),
            Filled::Mesh(mesh) => mesh.contains(p),
        }
    }

    /// Cauchy's mean chord 4V/S: the typical path length of light crossing a convex body (for a mesh, of its
    /// chords' pieces inside).
    pub fn mean_chord(&self) -> f64 {
        match *self {
            Filled::Sphere { radius, .. } => 4.0 / 3.0 * radius,
            Filled::Box { min, max } => {
                let [a, b, c] = [0, 1, 2].map(|i| max[i] - min[i]);
                4.0 * a * b * c / (2.0 * (a * b + b * c + c * a))
            }
            Filled::Mesh(mesh) => 4.0 * mesh.volume / mesh.area,
        }
    }

    /// The medium's axis-aligned bounds (min, max).
    pub fn bounds(&self) -> (V3, V3) {
        match *self {
            Filled::Sphere { center, radius } => {
                (center.map(|c| c - radius), center.map(|c| c + radius))
            }
            Filled::Box { min, max } => (min, max),
            Filled::Mesh(mesh) => mesh.bounds(),
        }
    }

    /// The largest distance between two points of the medium (a mesh: its bounding box's diagonal, an upper
    /// bound).
    pub fn diameter(&self) -> f64 {
        match *self {
            Filled::Sphere { radius, .. } => 2.0 * radius,
            Filled::Box { min, max } => (0..3)
                .map(|i| (max[i] - min[i]).powi(2))
                .sum::<f64>()
                .sqrt(),
            Filled::Mesh(mesh) => {
                let (lo, hi) = mesh.bounds();
                (0..3).map(|i| (hi[i] - lo[i]).powi(2)).sum::<f64>().sqrt()
            }
        }
    }
}

/// A parsed, validated scene with its resolved medium.
#[derive(Debug, Clone)]
pub struct LoadedScene {
    pub scene: Scene,
    /// Coefficients per scene unit.
    pub medium: Medium,
    /// The scene text's hash, with the mesh file's where the boundary is one.
    pub hash: String,
    /// The boundary's mesh, read and checked, where the boundary is one.
    pub mesh: Option<TriangleMesh>,
    /// What a Mitsuba scene file says beyond the scene (none for a JSON one).
    pub defaults: SceneDefaults,
}

impl LoadedScene {
    /// The dielectric interface's index of refraction (inside over outside), `None` where the boundary is
    /// index-matched; an index of exactly 1 is index-matched too ([`Interface::is_index_matched`]).
    pub fn dielectric_ior(&self) -> Option<f64> {
        match self.scene.medium.interface {
            Interface::Dielectric(ior) if ior != 1.0 => Some(ior),
            _ => None,
        }
    }

    /// What the medium fills.
    pub fn filled(&self) -> Filled<'_> {
        match (&self.scene.medium.boundary, &self.mesh) {
            (&Boundary::Sphere { center, radius }, _) => Filled::Sphere { center, radius },
            (&Boundary::Box { min, max }, _) => Filled::Box { min, max },
            (Boundary::Mesh { .. }, Some(mesh)) => Filled::Mesh(mesh),
            (Boundary::Mesh { .. }, None) => unreachable!("a loaded mesh scene holds its mesh"),
        }
    }
}

/// Whether a scene file is Mitsuba XML (by its extension) rather than JSON.
pub fn is_mitsuba_file(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"))
}

/// Read and validate a scene file, JSON or Mitsuba XML by its extension (a mesh boundary's file is found relative
/// to the scene file's folder).
pub fn load_scene(path: &Path) -> Result<LoadedScene, ArtifactError> {
    let text = std::fs::read_to_string(path).map_err(|source| ArtifactError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let parsed = if is_mitsuba_file(path) {
        parse_mitsuba_scene_in(&text, path.parent())
    } else {
        parse_scene_in(&text, path.parent())
    };
    parsed.map_err(|e| match e {
        SceneError::Json(source) => ArtifactError::Json {
            path: path.to_path_buf(),
            source,
        },
        SceneError::Invalid(m) => ArtifactError::invalid(path, m.to_string()),
        SceneError::Xml(e) => ArtifactError::invalid(path, e.to_string()),
        // The scene names the mesh file, and the mesh's own error names it again with what is wrong.
        SceneError::Mesh(e) => ArtifactError::invalid(
            path,
            format!("field medium.boundary.file: {}", crate::report(&e)),
        ),
    })
}

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    #[error(transparent)]
    Invalid(#[from] InvalidField),
    #[error(transparent)]
    Xml(#[from] XmlError),
    /// The boundary's mesh file (the error names it).
    #[error(transparent)]
    Mesh(ArtifactError),
}

/// A field of a scene that fails validation: its path in the file (e.g. `lights[0].intensity[1]`) and what is
/// wrong with it.
#[derive(Debug, thiserror::Error)]
#[error("field {field}: {problem}")]
pub struct InvalidField {
    pub field: String,
    pub problem: FieldProblem,
}

/// What is wrong with a scene field ([`InvalidField`]).
#[derive(Debug, thiserror::Error)]
pub enum FieldProblem {
    #[error("{0} is not finite")]
    NotFinite(f64),
    #[error("negative value {0}")]
    Negative(f64),
    #[error("{0} must be positive")]
    NotPositive(f64),
    #[error("{0} is above 1")]
    AboveOne(f64),
    #[error("the zero vector {0:?} cannot be normalised")]
    ZeroVector(V3),
    #[error("equals camera.origin, so the camera looks nowhere")]
    LooksNowhere,
    #[error("parallel to the view direction")]
    ParallelToView,
    #[error("{value} is not in {range}")]
    OutOfRange { value: f64, range: &'static str },
    #[error("the image is {width}x{height}, it needs at least one pixel")]
    NoPixels { width: u32, height: u32 },
    #[error("{width}x{height} is larger than {limit} on a side")]
    ImageTooLarge { width: u32, height: u32, limit: u32 },
    #[error("{max} is not above min[{axis}] = {min}")]
    NotAboveMin { axis: usize, min: f64, max: f64 },
    #[error(
        "{value:e} is above {limit:e}: the image's values could not stay finite in the EXR's 32-bit floats"
    )]
    TooBright { value: f64, limit: f64 },
    #[error(
        "the camera is inside a medium with a dielectric boundary: it must look at it from outside"
    )]
    CameraInsideDielectric,
    #[error("edge_u and edge_v are parallel: the quad has no area")]
    ParallelEdges,
    #[error("edge_u and edge_v are not perpendicular: a surface is a rectangle")]
    NotPerpendicular,
    #[error("a second environment light: a scene has at most one")]
    SecondEnvironment,
    #[error(
        "an area light must lie outside the medium's bounding box (min {lo:?}, max {hi:?}); its bounds overlap it"
    )]
    LightOverlapsMedium { lo: V3, hi: V3 },
    #[error("required with medium.material")]
    RequiredWithMaterial,
    #[error("only used with medium.material")]
    OnlyWithMaterial,
    #[error("give either material (+ scene_unit_mm) or sigma_s and sigma_a, not both")]
    BothMediumForms,
    #[error("needs sigma_s and sigma_a, or material and scene_unit_mm")]
    NoMediumForm,
    #[error("{0}")]
    Material(MaterialError),
    #[error("{0}")]
    Medium(MediumError),
}

/// The largest index of refraction a dielectric interface may have (diamond is 2.4).
pub const MAX_IOR: f64 = 10.0;

/// The largest image side a scene may ask for.
pub const MAX_IMAGE_SIDE: u32 = 16384;

fn invalid(field: impl Into<String>, problem: FieldProblem) -> InvalidField {
    InvalidField {
        field: field.into(),
        problem,
    }
}

/// Parse and validate a scene's text.
pub fn parse_scene(text: &str) -> Result<LoadedScene, SceneError> {
    parse_scene_in(text, None)
}

/// [`parse_scene`] with a mesh boundary's relative file name resolved in `dir` (the current folder without one).
pub fn parse_scene_in(text: &str, dir: Option<&Path>) -> Result<LoadedScene, SceneError> {
    let scene: Scene = serde_json::from_str(text)?;
    checked_scene(scene, SceneDefaults::default(), text, dir)
}

/// A Mitsuba 3 XML scene's text parsed ([`mitsuba::parse_mitsuba`]) and validated as a JSON one is, a mesh's
/// `filename` resolved in `dir`.
pub fn parse_mitsuba_scene_in(text: &str, dir: Option<&Path>) -> Result<LoadedScene, SceneError> {
    let (scene, defaults) = mitsuba::parse_mitsuba(text)?;
    checked_scene(scene, defaults, text, dir)
}

/// A parsed scene validated, its mesh read, hashed with the file's `text`.
fn checked_scene(
    scene: Scene,
    defaults: SceneDefaults,
    text: &str,
    dir: Option<&Path>,
) -> Result<LoadedScene, SceneError> {
    let medium = scene.validate()?;
    let mut hash = content_hash(text.as_bytes());
    let mesh = match &scene.medium.boundary {
        Boundary::Mesh {
            file,
            scale,
            translate,
            to_world,
        } => {
            let path = dir.map_or_else(|| Path::new(file).to_path_buf(), |d| d.join(file));
            let mesh = load_mesh_transformed(&path, *scale, *translate, to_world.as_ref())
                .map_err(SceneError::Mesh)?;
            let file_hash = crate::io::file_hash(&path).map_err(SceneError::Mesh)?;
            hash = content_hash(format!("{hash} {file_hash}").as_bytes());
            Some(mesh)
        }
        _ => None,
    };
    let loaded = LoadedScene {
        scene,
        medium,
        hash,
        mesh,
        defaults,
    };
    loaded.scene.check_area_lights_outside(&loaded.filled())?;
    if loaded.dielectric_ior().is_some() && loaded.filled().contains(loaded.scene.camera.origin) {
        return Err(invalid("camera.origin", FieldProblem::CameraInsideDielectric).into());
    }
    Ok(loaded)
}

fn finite3(field: &str, v: V3) -> Result<(), InvalidField> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(invalid(
            format!("{field}[{i}]"),
            FieldProblem::NotFinite(v[i]),
        )),
        None => Ok(()),
    }
}

fn non_negative3(field: &str, v: V3) -> Result<(), InvalidField> {
    finite3(field, v)?;
    match v.iter().position(|&x| x < 0.0) {
        Some(i) => Err(invalid(
            format!("{field}[{i}]"),
            FieldProblem::Negative(v[i]),
        )),
        None => Ok(()),
    }
}

/// The largest intensity, irradiance or radiance a light may have: a pixel sums up to ~10⁹ contributions of at
/// most this over a squared distance, and the image is written as 32-bit floats (largest 3.4·10³⁸).
pub const MAX_EMISSION: f64 = 1e20;

/// A light's emission: non-negative, finite and at most [`MAX_EMISSION`].
fn emission3(field: &str, v: V3) -> Result<(), InvalidField> {
    non_negative3(field, v)?;
    match v.iter().position(|&x| x > MAX_EMISSION) {
        Some(i) => Err(invalid(
            format!("{field}[{i}]"),
            FieldProblem::TooBright {
                value: v[i],
                limit: MAX_EMISSION,
            },
        )),
        None => Ok(()),
    }
}

fn unit3(field: &str, v: V3) -> Result<(), InvalidField> {
    finite3(field, v)?;
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if !(len > 1e-12) {
        return Err(invalid(field, FieldProblem::ZeroVector(v)));
    }
    Ok(())
}

fn positive(field: &str, v: f64) -> Result<(), InvalidField> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, FieldProblem::NotPositive(v)))
    }
}

impl Scene {
    /// Check every field; return the medium with coefficients per scene unit.
    pub fn validate(&self) -> Result<Medium, InvalidField> {
        self.validate_camera()?;
        let medium = self.validate_medium()?;
        self.validate_lights()?;
        self.validate_surfaces()?;
        Ok(medium)
    }

    fn validate_camera(&self) -> Result<(), InvalidField> {
        let cam = &self.camera;
        finite3("camera.origin", cam.origin)?;
        finite3("camera.target", cam.target)?;
        unit3("camera.up", cam.up)?;
        let view = [
            cam.target[0] - cam.origin[0],
            cam.target[1] - cam.origin[1],
            cam.target[2] - cam.origin[2],
        ];
        unit3("camera.target", view)
            .map_err(|_| invalid("camera.target", FieldProblem::LooksNowhere))?;
        let cross = [
            view[1] * cam.up[2] - view[2] * cam.up[1],
            view[2] * cam.up[0] - view[0] * cam.up[2],
            view[0] * cam.up[1] - view[1] * cam.up[0],
        ];
        unit3("camera.up", cross)
            .map_err(|_| invalid("camera.up", FieldProblem::ParallelToView))?;
        if !(cam.fov_y_deg > 0.0 && cam.fov_y_deg < 180.0) {
            let range = "(0, 180)";
            return Err(invalid(
                "camera.fov_y_deg",
                FieldProblem::OutOfRange {
                    value: cam.fov_y_deg,
                    range,
                },
            ));
        }
        let (width, height) = (cam.width, cam.height);
        if width == 0 || height == 0 {
            return Err(invalid(
                "camera.width/height",
                FieldProblem::NoPixels { width, height },
            ));
        }
        if width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
            return Err(invalid(
                "camera.width/height",
                FieldProblem::ImageTooLarge {
                    width,
                    height,
                    limit: MAX_IMAGE_SIDE,
                },
            ));
        }
        Ok(())
    }

    fn validate_medium(&self) -> Result<Medium, InvalidField> {
        let m = &self.medium;
        match m.boundary {
            Boundary::Sphere { center, radius } => {
                finite3("medium.boundary.center", center)?;
                positive("medium.boundary.radius", radius)?;
            }
            Boundary::Mesh {
                scale, translate, ..
            } => {
                positive("medium.boundary.scale", scale)?;
                finite3("medium.boundary.translate", translate)?;
            }
            Boundary::Box { min, max } => {
                finite3("medium.boundary.min", min)?;
                finite3("medium.boundary.max", max)?;
                if let Some(axis) = (0..3).find(|&i| !(max[i] > min[i])) {
                    return Err(invalid(
                        format!("medium.boundary.max[{axis}]"),
                        FieldProblem::NotAboveMin {
                            axis,
                            min: min[axis],
                            max: max[axis],
                        },
                    ));
                }
            }
        }
        if let Interface::Dielectric(ior) = m.interface
            && !(ior > 0.0 && ior.is_finite() && ior <= MAX_IOR)
        {
            return Err(invalid(
                "medium.interface.dielectric",
                FieldProblem::OutOfRange {
                    value: ior,
                    range: "(0, 10]",
                },
            ));
        }
        let medium_error = |e| invalid("medium", FieldProblem::Medium(e));
        match (&m.material, m.sigma_s, m.sigma_a) {
            (Some(name), None, None) => {
                let unit = m.scene_unit_mm.ok_or_else(|| {
                    invalid("medium.scene_unit_mm", FieldProblem::RequiredWithMaterial)
                })?;
                positive("medium.scene_unit_mm", unit)?;
                let material = Material::preset(name)
                    .map_err(|e| invalid("medium.material", FieldProblem::Material(e)))?;
                let mut medium = material.medium_per_scene_unit(unit).map_err(medium_error)?;
                if let Some(g) = m.g {
                    medium = Medium::new(medium.sigma_s(), medium.sigma_a(), g.per_channel())
                        .map_err(medium_error)?;
                }
                Ok(medium)
            }
            (None, Some(sigma_s), Some(sigma_a)) => {
                if m.scene_unit_mm.is_some() {
                    return Err(invalid(
                        "medium.scene_unit_mm",
                        FieldProblem::OnlyWithMaterial,
                    ));
                }
                let g = m.g.unwrap_or(GValue::All(0.0)).per_channel();
                Medium::new(sigma_s, sigma_a, g).map_err(medium_error)
            }
            (Some(_), _, _) => Err(invalid("medium", FieldProblem::BothMediumForms)),
            _ => Err(invalid("medium", FieldProblem::NoMediumForm)),
        }
    }
}

#[cfg(test)]
mod tests;
