//! A scene written as Mitsuba 3 XML: the medium as a `homogeneous` interior of its boundary (a `null` or
//! `dielectric` bsdf), the lights, the surfaces as two-sided diffuse rectangles, the camera, and a `volpath`
//! integrator without a depth cap, as our path tracer's reference has none. Numbers are written in Rust's
//! shortest round-trip form, so reading the file back gives the same values.

use std::fmt::Write;

use glam::DVec3;
use msnet_medium::Frame;

use crate::scene::{Boundary, LightDesc, LoadedScene};

/// Why a scene cannot be written as Mitsuba XML.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExportError {
    #[error(
        "medium.g differs by channel ({0:?}): Mitsuba's hg phase takes one g for every channel"
    )]
    GPerChannel([f64; 3]),
}

fn v3(v: [f64; 3]) -> String {
    format!("{}, {}, {}", v[0], v[1], v[2])
}

/// `<rgb name value>`.
fn rgb(name: &str, v: [f64; 3]) -> String {
    format!("<rgb name=\"{name}\" value=\"{}\"/>", v3(v))
}

/// A `to_world` of a matrix whose columns are `x`, `y`, `z` and the translation `t`.
fn matrix(x: DVec3, y: DVec3, z: DVec3, t: DVec3) -> String {
    let rows = [x, y, z, t].map(|c| c.to_array());
    let mut values = Vec::with_capacity(16);
    for r in 0..3 {
        values.extend(rows.iter().map(|c| c[r].to_string()));
    }
    values.extend(["0", "0", "0", "1"].map(String::from));
    format!(
        "<transform name=\"to_world\"><matrix value=\"{}\"/></transform>",
        values.join(" ")
    )
}

/// A rectangle [-1, 1]² facing `normal`, with half edges `u`, `v` about `center`.
fn rectangle(center: DVec3, u: DVec3, v: DVec3) -> String {
    matrix(u, v, u.cross(v).normalize(), center)
}

/// The scene as Mitsuba 3 XML; `mesh_file` is what the boundary's `filename` says (the mesh's path as the XML's
/// reader finds it), `frames` the sampler's `sample_count`.
pub fn write_mitsuba(
    loaded: &LoadedScene,
    mesh_file: Option<&str>,
    frames: u64,
) -> Result<String, ExportError> {
    let s = &loaded.scene;
    let m = &loaded.medium;
    let g = m.g().0;
    if g.iter().any(|&x| x != g[0]) {
        return Err(ExportError::GPerChannel(g));
    }
    let mut x = String::new();
    let w = &mut x;
    // Writing to a String cannot fail.
    let _ = writeln!(w, "<scene version=\"3.0.0\">");
    let _ = writeln!(
        w,
        "    <integrator type=\"volpath\"><integer name=\"max_depth\" value=\"-1\"/></integrator>"
    );
    let cam = &s.camera;
    let _ = writeln!(
        w,
        "    <sensor type=\"perspective\">\n        <float name=\"fov\" value=\"{}\"/>\n        <string name=\"fov_axis\" value=\"y\"/>\n        <transform name=\"to_world\"><lookat origin=\"{}\" target=\"{}\" up=\"{}\"/></transform>\n        <sampler type=\"independent\"><integer name=\"sample_count\" value=\"{frames}\"/></sampler>\n        <film type=\"hdrfilm\"><integer name=\"width\" value=\"{}\"/><integer name=\"height\" value=\"{}\"/><rfilter type=\"box\"/><string name=\"pixel_format\" value=\"rgb\"/></film>\n    </sensor>",
        cam.fov_y_deg,
        v3(cam.origin),
        v3(cam.target),
        v3(cam.up),
        cam.width,
        cam.height
    );
    // An RGB value is a colour to Mitsuba: σt goes in as its shape times `scale`.
    let (sigma_s, sigma_t) = (m.sigma_s().0, m.sigma_t().0);
    let top = sigma_t.iter().copied().fold(0.0, f64::max);
    let shape_of = sigma_t.map(|t| if top > 0.0 { t / top } else { 0.0 });
    let albedo: [f64; 3] = std::array::from_fn(|k| {
        if sigma_t[k] > 0.0 {
            sigma_s[k] / sigma_t[k]
        } else {
            0.0
        }
    });
    let phase = if g[0] == 0.0 {
        "<phase type=\"isotropic\"/>".to_string()
    } else {
        format!(
            "<phase type=\"hg\"><float name=\"g\" value=\"{}\"/></phase>",
            g[0]
        )
    };
    let bsdf = match loaded.dielectric_ior() {
        Some(n) => format!(
            "<bsdf type=\"dielectric\"><float name=\"int_ior\" value=\"{n}\"/><float name=\"ext_ior\" value=\"1\"/></bsdf>"
        ),
        None => "<bsdf type=\"null\"/>".to_string(),
    };
    let medium = format!(
        "<medium type=\"homogeneous\" name=\"interior\">{}{}<float name=\"scale\" value=\"{top}\"/>{phase}</medium>",
        rgb("sigma_t", shape_of),
        rgb("albedo", albedo)
    );
    let placement = match &s.medium.boundary {
        Boundary::Sphere { center, radius } => format!(
            "<shape type=\"sphere\"><point name=\"center\" value=\"{}\"/><float name=\"radius\" value=\"{radius}\"/>",
            v3(*center)
        ),
        Boundary::Box { min, max } => {
            let (lo, hi) = (DVec3::from(*min), DVec3::from(*max));
            let half = (hi - lo) * 0.5;
            format!(
                "<shape type=\"cube\">{}",
                matrix(
                    half * DVec3::X,
                    half * DVec3::Y,
                    half * DVec3::Z,
                    (lo + hi) * 0.5
                )
            )
        }
        Boundary::Mesh {
            file,
            scale,
            translate,
            to_world,
        } => {
            let kind = if file.to_ascii_lowercase().ends_with(".ply") {
                "ply"
            } else {
                "obj"
            };
            let mut t = format!(
                "<scale value=\"{scale}\"/><translate value=\"{}\"/>",
                v3(*translate)
            );
            if let Some(m) = to_world {
                let values: Vec<String> = m.iter().flatten().map(|v| v.to_string()).collect();
                let _ = write!(t, "<matrix value=\"{} 0 0 0 1\"/>", values.join(" "));
            }
            format!(
                "<shape type=\"{kind}\"><string name=\"filename\" value=\"{}\"/><boolean name=\"face_normals\" value=\"true\"/><transform name=\"to_world\">{t}</transform>",
                xml_escape(mesh_file.unwrap_or(file))
            )
        }
    };
    let _ = writeln!(
        w,
        "    {placement}\n        {bsdf}\n        {medium}\n    </shape>"
    );
    let black = "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0, 0, 0\"/></bsdf>";
    for light in &s.lights {
        let _ = match *light {
            LightDesc::Point {
                position,
                intensity,
            } => writeln!(
                w,
                "    <emitter type=\"point\"><point name=\"position\" value=\"{}\"/>{}</emitter>",
                v3(position),
                rgb("intensity", intensity)
            ),
            LightDesc::Spot {
                position,
                direction,
                cutoff_deg,
                intensity,
            } => {
                let frame = Frame::from_z(DVec3::from(direction).normalize());
                let p = DVec3::from(position);
                writeln!(
                    w,
                    "    <emitter type=\"spot\">{}<float name=\"cutoff_angle\" value=\"{cutoff_deg}\"/><float name=\"beam_width\" value=\"{cutoff_deg}\"/>{}</emitter>",
                    matrix(frame.x, frame.y, frame.z, p),
                    rgb("intensity", intensity)
                )
            }
            LightDesc::Directional {
                direction,
                irradiance,
            } => writeln!(
                w,
                "    <emitter type=\"directional\"><vector name=\"direction\" value=\"{}\"/>{}</emitter>",
                v3(direction),
                rgb("irradiance", irradiance)
            ),
            LightDesc::Sphere {
                center,
                radius,
                radiance,
            } => writeln!(
                w,
                "    <shape type=\"sphere\"><point name=\"center\" value=\"{}\"/><float name=\"radius\" value=\"{radius}\"/>{black}<emitter type=\"area\">{}</emitter></shape>",
                v3(center),
                rgb("radiance", radiance)
            ),
            LightDesc::Quad {
                corner,
                edge_u,
                edge_v,
                radiance,
            } => {
                let (u, v) = (DVec3::from(edge_u) * 0.5, DVec3::from(edge_v) * 0.5);
                writeln!(
                    w,
                    "    <shape type=\"rectangle\">{}{black}<emitter type=\"area\">{}</emitter></shape>",
                    rectangle(DVec3::from(corner) + u + v, u, v),
                    rgb("radiance", radiance)
                )
            }
            LightDesc::Environment { radiance } => writeln!(
                w,
                "    <emitter type=\"constant\">{}</emitter>",
                rgb("radiance", radiance)
            ),
        };
    }
    for surface in &s.surfaces {
        let (center, u, v) = surface.center_and_half_edges();
        let _ = writeln!(
            w,
            "    <shape type=\"rectangle\">{}<bsdf type=\"twosided\"><bsdf type=\"diffuse\">{}</bsdf></bsdf></shape>",
            rectangle(center.into(), u.into(), v.into()),
            rgb("reflectance", surface.albedo())
        );
    }
    let _ = writeln!(w, "</scene>");
    Ok(x)
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
