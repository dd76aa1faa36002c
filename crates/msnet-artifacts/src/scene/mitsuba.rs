//! Mitsuba 3 XML scenes (DESIGN.md §6): the subset of Mitsuba's format that maps onto a [`Scene`], read into
//! one ([`parse_mitsuba`]), and a scene written as Mitsuba XML ([`write_mitsuba`], in `export`).
//!
//! Read:
//! - `<scene version>` (2.x or 3.x); `<default name value>` and `$name` in any attribute; `id`s and `<ref id>`;
//! - `<integrator>` `volpath`, `volpathmis` or `path`: its `max_depth` is kept ([`SceneDefaults::max_depth`]), the
//!   rest ignored with a note;
//! - one `perspective` `<sensor>`: `fov` and `fov_axis` (x, y, diagonal, smaller, larger), `to_world` (a rotation,
//!   translation and uniform scale), an `hdrfilm`'s `width` and `height`, its sampler's `sample_count`
//!   ([`SceneDefaults::frames`]);
//! - `<shape>`s `obj`, `ply`, `sphere`, `cube`, `rectangle` with `to_world`: the one with an `interior`
//!   `homogeneous` medium (`sigma_t`, `albedo`, `scale`; phase `isotropic` or `hg`) is the medium's boundary, its
//!   bsdf `null` (index-matched) or `dielectric` (`int_ior` / `ext_ior`); a sphere or rectangle with an `area`
//!   emitter is a sphere or quad light; a rectangle with a `diffuse` (or `twosided` diffuse) bsdf is a surface;
//! - `<emitter>`s `point`, `spot` (with `beam_width` equal to `cutoff_angle`: ours has a hard edge),
//!   `directional` and `constant`.
//!
//! Anything else is refused with the element, its plugin name and its line ([`XmlError`]).

mod emitters;
mod export;
mod shapes;
mod values;

use std::collections::HashMap;

use glam::{DMat4, Vec4Swizzles};
use roxmltree::Node;

use super::{CameraDesc, LightDesc, MediumDesc, Scene, SurfaceDesc};
pub use export::{ExportError, write_mitsuba};
use values::{Doc, describe, elements, similarity_scale};

/// What a Mitsuba scene says beyond the scene: defaults for the renderer, and what was read but has no
/// counterpart here.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SceneDefaults {
    /// The sensor's sampler's `sample_count`: the frames (samples per pixel) a render takes by default.
    pub frames: Option<u64>,
    /// The integrator's `max_depth` (−1: unbounded).
    pub max_depth: Option<i64>,
    /// Things read and ignored, one line each (the film's reconstruction filter, an integrator's other
    /// parameters).
    pub notes: Vec<String>,
}

/// Why a Mitsuba XML file cannot be read: the line and what is wrong there.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {problem}")]
pub struct XmlError {
    pub line: u32,
    pub problem: String,
}

/// The hdrfilm's defaults in Mitsuba 3.
const FILM_DEFAULT: (u32, u32) = (768, 576);

/// Read a Mitsuba 3 XML scene (a mesh's `filename` stays relative to the file, as a JSON scene's is).
pub fn parse_mitsuba(text: &str) -> Result<(Scene, SceneDefaults), XmlError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| XmlError {
        line: e.pos().row,
        problem: format!("not well-formed XML: {e}"),
    })?;
    let root = doc.root_element();
    let mut d = Doc {
        doc: &doc,
        defaults: HashMap::new(),
        ids: HashMap::new(),
    };
    if root.tag_name().name() != "scene" {
        return Err(d.error(
            root,
            format!("the root element is {}, not <scene>", describe(root)),
        ));
    }
    let version = d.required(root, "version")?;
    if !(version.starts_with("2.") || version.starts_with("3.")) {
        return Err(d.error(
            root,
            format!("<scene version=\"{version}\">: only Mitsuba 2 and 3 scenes are read"),
        ));
    }
    for c in elements(root) {
        if c.tag_name().name() == "default" {
            let (name, value) = (d.required(c, "name")?, d.required(c, "value")?);
            d.defaults.insert(name, value);
        }
    }
    for c in root.descendants().filter(|c| c.is_element()) {
        if let Some(id) = c.attribute("id")
            && c.tag_name().name() != "ref"
            && d.ids.insert(id.to_string(), c).is_some()
        {
            return Err(d.error(c, format!("a second object with id \"{id}\"")));
        }
    }
    let mut reader = Reader {
        d: &d,
        defaults: SceneDefaults::default(),
        camera: None,
        medium: None,
        lights: Vec::new(),
        surfaces: Vec::new(),
    };
    for c in elements(root) {
        match c.tag_name().name() {
            "default" => {}
            "integrator" => reader.integrator(c)?,
            "sensor" => reader.sensor(c)?,
            "shape" => reader.shape(c)?,
            "emitter" => reader.emitter(c)?,
            "bsdf" | "medium" if c.attribute("id").is_some() => {}
            _ => return Err(d.unsupported(c, "the scene")),
        }
    }
    let camera = reader
        .camera
        .ok_or_else(|| d.error(root, "the scene has no <sensor>"))?;
    let medium = reader.medium.ok_or_else(|| {
        d.error(
            root,
            "no <shape> holds a medium (a <medium name=\"interior\">)",
        )
    })?;
    let scene = Scene {
        camera,
        medium,
        lights: reader.lights,
        surfaces: reader.surfaces,
    };
    Ok((scene, reader.defaults))
}

struct Reader<'d, 'a, 'input> {
    d: &'d Doc<'a, 'input>,
    defaults: SceneDefaults,
    camera: Option<CameraDesc>,
    medium: Option<MediumDesc>,
    lights: Vec<LightDesc>,
    surfaces: Vec<SurfaceDesc>,
}

/// A child's `name` attribute (empty without one).
fn name_of<'a>(node: Node<'a, '_>) -> &'a str {
    node.attribute("name").unwrap_or("")
}

/// Whether `tag` is one of the colour-valued property elements.
fn is_color(tag: &str) -> bool {
    matches!(tag, "rgb" | "float" | "spectrum")
}

impl<'a, 'input> Reader<'_, 'a, 'input> {
    fn integrator(&mut self, node: Node) -> Result<(), XmlError> {
        let d = self.d;
        let plugin = d.plugin(node)?;
        if !matches!(plugin.as_str(), "volpath" | "volpathmis" | "path") {
            return Err(d.unsupported(node, "the scene (integrators: volpath, volpathmis, path)"));
        }
        for c in elements(node) {
            match (c.tag_name().name(), name_of(c)) {
                ("integer", "max_depth") => self.defaults.max_depth = Some(d.integer(c)?),
                _ => self.defaults.notes.push(format!(
                    "line {}: {} of the integrator is ignored",
                    d.line(c),
                    describe(c)
                )),
            }
        }
        Ok(())
    }

    fn sensor(&mut self, node: Node) -> Result<(), XmlError> {
        let d = self.d;
        if self.camera.is_some() {
            return Err(d.error(node, "a second <sensor>: a scene has one camera"));
        }
        if d.plugin(node)? != "perspective" {
            return Err(d.unsupported(node, "the scene (sensors: perspective)"));
        }
        let (mut fov, mut axis, mut to_world) = (None, "x".to_string(), DMat4::IDENTITY);
        let mut size = FILM_DEFAULT;
        for c in elements(node) {
            match (c.tag_name().name(), name_of(c)) {
                ("float", "fov") => fov = Some(d.float(c)?),
                ("string", "fov_axis") => axis = d.string(c)?,
                ("transform", "to_world") => to_world = d.transform(c)?,
                ("float", "near_clip" | "far_clip") => {}
                ("film", _) => size = self.film(c)?,
                ("sampler", _) => self.sampler(c)?,
                _ => return Err(d.unsupported(c, "the perspective sensor")),
            }
        }
        let fov = fov
            .ok_or_else(|| d.error(node, "the perspective sensor needs a <float name=\"fov\">"))?;
        if !(fov > 0.0 && fov < 180.0) {
            return Err(d.error(node, format!("fov {fov} is not in (0, 180)")));
        }
        let (w, h) = (f64::from(size.0), f64::from(size.1));
        let tan_half = (fov.to_radians() / 2.0).tan();
        let horizontal = match axis.as_str() {
            "x" => true,
            "y" => false,
            "smaller" => w < h,
            "larger" => w > h,
            "diagonal" => {
                let tan_y = tan_half * h / w.hypot(h);
                return self.set_camera(node, &to_world, 2.0 * tan_y.atan(), size);
            }
            other => {
                return Err(d.error(
                    node,
                    format!("fov_axis {other:?} is not x, y, diagonal, smaller or larger"),
                ));
            }
        };
        let fov_y = if horizontal {
            2.0 * (tan_half * h / w).atan()
        } else {
            fov.to_radians()
        };
        self.set_camera(node, &to_world, fov_y, size)
    }

    fn set_camera(
        &mut self,
        node: Node,
        to_world: &DMat4,
        fov_y: f64,
        (width, height): (u32, u32),
    ) -> Result<(), XmlError> {
        if similarity_scale(to_world).is_none() || to_world.determinant() <= 0.0 {
            return Err(self.d.error(
                node,
                "the sensor's to_world must be a rotation, a translation and a uniform scale (no mirror, no shear)",
            ));
        }
        let origin = to_world.w_axis.xyz();
        let forward = to_world.z_axis.xyz().normalize();
        self.camera = Some(CameraDesc {
            origin: origin.to_array(),
            target: (origin + forward).to_array(),
            up: to_world.y_axis.xyz().normalize().to_array(),
            fov_y_deg: fov_y.to_degrees(),
            width,
            height,
        });
        Ok(())
    }

    fn film(&mut self, node: Node) -> Result<(u32, u32), XmlError> {
        let d = self.d;
        if d.plugin(node)? != "hdrfilm" {
            return Err(d.unsupported(node, "the sensor (films: hdrfilm)"));
        }
        let mut size = FILM_DEFAULT;
        for c in elements(node) {
            match (c.tag_name().name(), name_of(c)) {
                ("integer", side @ ("width" | "height")) => {
                    let v = d.integer(c)?;
                    let v = u32::try_from(v)
                        .map_err(|_| d.error(c, format!("{side} {v} is not a pixel count")))?;
                    *(if side == "width" {
                        &mut size.0
                    } else {
                        &mut size.1
                    }) = v;
                }
                ("string", "pixel_format" | "component_format" | "file_format") => {}
                ("rfilter", _) => {
                    if d.plugin(c)? != "box" {
                        self.defaults.notes.push(format!(
                            "line {}: {}: our pixels are box-filtered",
                            d.line(c),
                            describe(c)
                        ));
                    }
                }
                _ => return Err(d.unsupported(c, "the hdrfilm")),
            }
        }
        Ok(size)
    }

    fn sampler(&mut self, node: Node) -> Result<(), XmlError> {
        let d = self.d;
        for c in elements(node) {
            match (c.tag_name().name(), name_of(c)) {
                ("integer", "sample_count") => {
                    let n = d.integer(c)?;
                    let n = u64::try_from(n)
                        .ok()
                        .filter(|&n| n > 0)
                        .ok_or_else(|| d.error(c, format!("sample_count {n} is not positive")))?;
                    self.defaults.frames = Some(n);
                }
                ("integer", "seed") => {}
                _ => return Err(d.unsupported(c, "the sampler")),
            }
        }
        Ok(())
    }
}
