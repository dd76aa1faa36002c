//! A Mitsuba scene's `<shape>`s: the medium's boundary (with its interior medium and its bsdf), area lights and
//! diffuse rectangles.

use glam::{DMat4, DVec3, Vec4Swizzles};
use msnet_medium::GValue;
use roxmltree::Node;

use super::values::{Doc, describe, elements, similarity_scale};
use super::{Reader, XmlError, is_color, name_of};
use crate::scene::{Boundary, Interface, LightDesc, MediumDesc, SurfaceDesc};

impl<'a, 'input> Reader<'_, 'a, 'input> {
    pub(super) fn shape(&mut self, node: Node<'a, 'input>) -> Result<(), XmlError> {
        let d = self.d;
        let plugin = d.plugin(node)?;
        if !matches!(
            plugin.as_str(),
            "obj" | "ply" | "sphere" | "cube" | "rectangle"
        ) {
            return Err(d.unsupported(
                node,
                "the scene (shapes: obj, ply, sphere, cube, rectangle)",
            ));
        }
        let context = format!("<shape type=\"{plugin}\">");
        let mut to_world = DMat4::IDENTITY;
        let (mut center, mut radius, mut filename) = (DVec3::ZERO, 1.0, None);
        let (mut bsdf, mut interior, mut emitter) = (None, None, None);
        for c in elements(node) {
            let r = d.resolve(c)?;
            match (r.tag_name().name(), name_of(c), plugin.as_str()) {
                ("transform", "to_world", _) => to_world = d.transform(r)?,
                ("point", "center", "sphere") => center = d.vector(r)?,
                ("float", "radius", "sphere") => radius = d.float(r)?,
                ("string", "filename", "obj" | "ply") => filename = Some(d.string(r)?),
                ("boolean", "face_normals", "obj" | "ply") => {}
                ("boolean", "flip_normals", _) if !d.boolean(r)? => {}
                ("bsdf", _, _) if bsdf.is_none() => bsdf = Some(r),
                ("medium", "interior", _) if interior.is_none() => interior = Some(r),
                ("emitter", _, _) if emitter.is_none() => emitter = Some(r),
                _ => return Err(d.unsupported(c, &context)),
            }
        }
        if !to_world.is_finite() {
            return Err(d.error(node, format!("{context}: to_world is not finite")));
        }
        // A sphere's center and radius are in its own space, before to_world.
        let sphere = || -> Result<(DVec3, f64), XmlError> {
            let s = similarity_scale(&to_world).ok_or_else(|| {
                d.error(
                    node,
                    "a sphere's to_world must keep it a sphere (a uniform scale)",
                )
            })?;
            Ok((to_world.transform_point3(center), radius * s))
        };
        if let Some(medium) = interior {
            if self.medium.is_some() {
                return Err(d.error(node, "a second medium: a scene has one"));
            }
            if let Some(e) = emitter {
                return Err(d.unsupported(e, "the medium's shape"));
            }
            let boundary = match plugin.as_str() {
                "sphere" => {
                    let (center, radius) = sphere()?;
                    Boundary::Sphere {
                        center: center.to_array(),
                        radius,
                    }
                }
                "cube" => self.cube(node, &to_world)?,
                "rectangle" => {
                    return Err(d.error(
                        node,
                        "a rectangle encloses nothing: it cannot hold a medium",
                    ));
                }
                _ => mesh_boundary(
                    filename.ok_or_else(|| {
                        d.error(
                            node,
                            format!("{context} needs a <string name=\"filename\">"),
                        )
                    })?,
                    &to_world,
                ),
            };
            let interface = self.interface(node, bsdf)?;
            self.medium = Some(self.homogeneous(medium, boundary, interface)?);
            return Ok(());
        }
        if let Some(e) = emitter {
            if d.plugin(e)? != "area" {
                return Err(d.unsupported(e, &context));
            }
            let radiance = self.one_color(e, "radiance", [1.0; 3])?;
            if let Some(b) = bsdf
                && !is_black_diffuse(d, b)?
            {
                self.defaults.notes.push(format!(
                    "line {}: {}: area lights are black here, its reflection is left out",
                    d.line(b),
                    describe(b)
                ));
            }
            let light = match plugin.as_str() {
                "sphere" => {
                    let (center, radius) = sphere()?;
                    LightDesc::Sphere {
                        center: center.to_array(),
                        radius,
                        radiance,
                    }
                }
                "rectangle" => {
                    let (corner, u, v) = rectangle_edges(&to_world);
                    LightDesc::Quad {
                        corner: corner.to_array(),
                        edge_u: u.to_array(),
                        edge_v: v.to_array(),
                        radiance,
                    }
                }
                _ => {
                    return Err(
                        d.unsupported(e, &format!("{context} (area lights: sphere, rectangle)"))
                    );
                }
            };
            self.lights.push(light);
            return Ok(());
        }
        if plugin != "rectangle" {
            return Err(d.error(
                node,
                format!("{context} with neither a medium nor an emitter: diffuse surfaces are rectangles"),
            ));
        }
        let albedo = match bsdf {
            // Mitsuba's default bsdf.
            None => [0.5; 3],
            Some(b) => self.diffuse_reflectance(b)?,
        };
        let (corner, u, v) = rectangle_edges(&to_world);
        if !(u.dot(v).abs() <= 1e-9 * u.length() * v.length()) {
            return Err(d.error(
                node,
                "the rectangle's to_world shears it: a surface is a rectangle",
            ));
        }
        self.surfaces.push(SurfaceDesc::Rectangle {
            corner: corner.to_array(),
            edge_u: u.to_array(),
            edge_v: v.to_array(),
            albedo,
        });
        Ok(())
    }

    fn cube(&self, node: Node, m: &DMat4) -> Result<Boundary, XmlError> {
        let linear = [m.x_axis.xyz(), m.y_axis.xyz(), m.z_axis.xyz()];
        let big = linear
            .iter()
            .map(|c| c.abs().max_element())
            .fold(0.0, f64::max);
        let axis_aligned =
            (0..3).all(|i| (0..3).all(|j| i == j || linear[i][j].abs() <= 1e-12 * big));
        if !axis_aligned {
            return Err(self.d.error(
                node,
                "a rotated cube is not supported: boxes are axis-aligned (give it as an obj or ply mesh)",
            ));
        }
        let (a, b) = (
            m.transform_point3(DVec3::NEG_ONE),
            m.transform_point3(DVec3::ONE),
        );
        Ok(Boundary::Box {
            min: a.min(b).to_array(),
            max: a.max(b).to_array(),
        })
    }

    fn interface(&self, shape: Node, bsdf: Option<Node>) -> Result<Interface, XmlError> {
        let d = self.d;
        let Some(b) = bsdf else {
            return Err(d.error(
                shape,
                "the medium's shape needs a <bsdf type=\"null\"> or <bsdf type=\"dielectric\"> (Mitsuba's default is an opaque diffuse one)",
            ));
        };
        match d.plugin(b)?.as_str() {
            "null" => Ok(Interface::IndexMatched),
            "dielectric" => {
                let (mut int, mut ext) = (1.5046, 1.000277);
                for c in elements(b) {
                    match (c.tag_name().name(), name_of(c)) {
                        ("float", "int_ior") => int = d.float(c)?,
                        ("float", "ext_ior") => ext = d.float(c)?,
                        ("string", "int_ior") => int = named_ior(d, c)?,
                        ("string", "ext_ior") => ext = named_ior(d, c)?,
                        _ => return Err(d.unsupported(c, "the dielectric bsdf")),
                    }
                }
                if !(int > 0.0 && ext > 0.0) {
                    return Err(d.error(
                        b,
                        format!("int_ior {int} and ext_ior {ext} must be positive"),
                    ));
                }
                Ok(Interface::Dielectric(int / ext))
            }
            _ => Err(d.unsupported(b, "the medium's shape (bsdfs: null, dielectric)")),
        }
    }

    fn homogeneous(
        &self,
        node: Node,
        boundary: Boundary,
        interface: Interface,
    ) -> Result<MediumDesc, XmlError> {
        let d = self.d;
        if d.plugin(node)? != "homogeneous" {
            return Err(d.unsupported(node, "the shape (media: homogeneous)"));
        }
        let (mut sigma_t, mut albedo, mut scale, mut g) = ([1.0; 3], [0.75; 3], 1.0, 0.0);
        for c in elements(node) {
            let r = d.resolve(c)?;
            match (r.tag_name().name(), name_of(c)) {
                (tag, "sigma_t") if is_color(tag) => sigma_t = d.color(r)?,
                (tag, "albedo") if is_color(tag) => albedo = d.color(r)?,
                ("float", "scale") => scale = d.float(r)?,
                ("boolean", "sample_emitters") => {}
                ("phase", _) => g = self.phase(r)?,
                _ => return Err(d.unsupported(c, "the homogeneous medium")),
            }
        }
        let sigma_t = sigma_t.map(|s| s * scale);
        Ok(MediumDesc {
            sigma_s: Some(std::array::from_fn(|k| albedo[k] * sigma_t[k])),
            sigma_a: Some(std::array::from_fn(|k| (1.0 - albedo[k]) * sigma_t[k])),
            g: Some(GValue::All(g)),
            material: None,
            scene_unit_mm: None,
            boundary,
            interface,
        })
    }

    fn phase(&self, node: Node) -> Result<f64, XmlError> {
        let d = self.d;
        match d.plugin(node)?.as_str() {
            "isotropic" => match elements(node).next() {
                Some(c) => Err(d.unsupported(c, "the isotropic phase")),
                None => Ok(0.0),
            },
            "hg" => {
                let mut g = 0.8;
                for c in elements(node) {
                    match (c.tag_name().name(), name_of(c)) {
                        ("float", "g") => g = d.float(c)?,
                        _ => return Err(d.unsupported(c, "the hg phase")),
                    }
                }
                Ok(g)
            }
            _ => Err(d.unsupported(node, "the medium (phases: isotropic, hg)")),
        }
    }

    /// A `diffuse` bsdf's reflectance, or a `twosided` one's around it.
    fn diffuse_reflectance(&self, node: Node) -> Result<[f64; 3], XmlError> {
        let d = self.d;
        match d.plugin(node)?.as_str() {
            "diffuse" => self.one_color(node, "reflectance", [0.5; 3]),
            "twosided" => {
                let inner: Vec<Node> = elements(node).collect();
                match inner[..] {
                    [b] => self.diffuse_reflectance(d.resolve(b)?),
                    _ => Err(d.error(node, "a twosided bsdf holds one diffuse bsdf")),
                }
            }
            _ => Err(d.unsupported(node, "a surface (bsdfs: diffuse, twosided diffuse)")),
        }
    }

    /// The one colour property `name` of a plugin that has no other.
    fn one_color(&self, node: Node, name: &str, default: [f64; 3]) -> Result<[f64; 3], XmlError> {
        let d = self.d;
        let mut value = default;
        for c in elements(node) {
            let r = d.resolve(c)?;
            match (r.tag_name().name(), name_of(c)) {
                (tag, n) if is_color(tag) && n == name => value = d.color(r)?,
                _ => return Err(d.unsupported(c, &describe(node))),
            }
        }
        Ok(value)
    }
}

/// A mesh's placement: `scale` and `translate` where `to_world` is just those, else the whole map.
fn mesh_boundary(file: String, m: &DMat4) -> Boundary {
    let linear = [m.x_axis.xyz(), m.y_axis.xyz(), m.z_axis.xyz()];
    let s = linear[0].x;
    let plain = s > 0.0 && linear == [DVec3::X * s, DVec3::Y * s, DVec3::Z * s];
    let translate = m.w_axis.xyz().to_array();
    if plain {
        Boundary::Mesh {
            file,
            scale: s,
            translate,
            to_world: None,
        }
    } else {
        let rows = m.transpose();
        Boundary::Mesh {
            file,
            scale: 1.0,
            translate: [0.0; 3],
            to_world: Some([rows.x_axis, rows.y_axis, rows.z_axis].map(|r| r.to_array())),
        }
    }
}

/// A Mitsuba rectangle ([-1, 1]² in z = 0, facing +z) under `m`: its corner and edges, ordered so that
/// edge_u × edge_v points to the side it faces.
fn rectangle_edges(m: &DMat4) -> (DVec3, DVec3, DVec3) {
    let corner = m.transform_point3(DVec3::new(-1.0, -1.0, 0.0));
    let (u, v) = (
        m.transform_vector3(2.0 * DVec3::X),
        m.transform_vector3(2.0 * DVec3::Y),
    );
    // Its normal is the inverse transpose's image of +z.
    let normal = m.inverse().transpose().transform_vector3(DVec3::Z);
    if u.cross(v).dot(normal) >= 0.0 {
        (corner, u, v)
    } else {
        (corner, v, u)
    }
}

fn is_black_diffuse(d: &Doc, node: Node) -> Result<bool, XmlError> {
    if d.plugin(node)? != "diffuse" {
        return Ok(false);
    }
    let values: Result<Vec<_>, _> = elements(node).map(|c| d.color(d.resolve(c)?)).collect();
    Ok(values?.iter().all(|v| v.iter().all(|&x| x == 0.0)) && elements(node).count() == 1)
}

/// Mitsuba's named indices of refraction.
fn named_ior(d: &Doc, node: Node) -> Result<f64, XmlError> {
    const NAMED: [(&str, f64); 17] = [
        ("vacuum", 1.0),
        ("helium", 1.000036),
        ("hydrogen", 1.000132),
        ("air", 1.000277),
        ("carbon dioxide", 1.00045),
        ("water", 1.3330),
        ("acetone", 1.36),
        ("ethanol", 1.361),
        ("carbon tetrachloride", 1.461),
        ("glycerol", 1.4729),
        ("benzene", 1.501),
        ("silicone oil", 1.52045),
        ("bromine", 1.661),
        ("water ice", 1.31),
        ("fused quartz", 1.458),
        ("bk7", 1.5046),
        ("diamond", 2.419),
    ];
    let name = d.string(node)?;
    NAMED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|&(_, v)| v)
        .ok_or_else(|| {
            d.error(
                node,
                format!("{name:?} is not one of Mitsuba's named indices of refraction"),
            )
        })
}
