//! A Mitsuba scene's `<emitter>`s outside shapes: point, spot, directional and constant.

use glam::{DMat4, DVec3};
use roxmltree::Node;

use super::values::elements;
use super::{Reader, XmlError, is_color, name_of};
use crate::scene::LightDesc;

impl Reader<'_, '_, '_> {
    pub(super) fn emitter(&mut self, node: Node) -> Result<(), XmlError> {
        let d = self.d;
        let plugin = d.plugin(node)?;
        let context = format!("<emitter type=\"{plugin}\">");
        let (mut to_world, mut position, mut direction) = (DMat4::IDENTITY, None, None);
        let mut emission = [1.0; 3];
        let (mut cutoff, mut beam) = (20.0, None);
        for c in elements(node) {
            let r = d.resolve(c)?;
            match (r.tag_name().name(), name_of(c), plugin.as_str()) {
                ("transform", "to_world", "point" | "spot" | "directional") => {
                    to_world = d.transform(r)?;
                }
                ("point", "position", "point") => position = Some(d.vector(r)?),
                ("vector", "direction", "directional") => direction = Some(d.vector(r)?),
                (tag, "intensity", "point" | "spot") if is_color(tag) => emission = d.color(r)?,
                (tag, "irradiance", "directional") if is_color(tag) => emission = d.color(r)?,
                (tag, "radiance", "constant") if is_color(tag) => emission = d.color(r)?,
                ("float", "cutoff_angle", "spot") => cutoff = d.float(r)?,
                ("float", "beam_width", "spot") => beam = Some(d.float(r)?),
                _ => return Err(d.unsupported(c, &context)),
            }
        }
        let light = match plugin.as_str() {
            "point" => LightDesc::Point {
                position: position
                    .unwrap_or_else(|| to_world.transform_point3(DVec3::ZERO))
                    .to_array(),
                intensity: emission,
            },
            "spot" => {
                // Mitsuba's default beam_width is 3/4 of the cutoff: a soft edge ours does not have.
                let beam = beam.unwrap_or(cutoff * 0.75);
                if (beam - cutoff).abs() > 1e-9 * cutoff {
                    return Err(d.error(
                        node,
                        format!(
                            "{context}: beam_width {beam} below cutoff_angle {cutoff} is a soft edge; spot lights here have a hard one (give beam_width = cutoff_angle)"
                        ),
                    ));
                }
                LightDesc::Spot {
                    position: to_world.transform_point3(DVec3::ZERO).to_array(),
                    direction: to_world.transform_vector3(DVec3::Z).to_array(),
                    cutoff_deg: cutoff,
                    intensity: emission,
                }
            }
            "directional" => LightDesc::Directional {
                direction: direction
                    .unwrap_or_else(|| to_world.transform_vector3(DVec3::Z))
                    .to_array(),
                irradiance: emission,
            },
            "constant" => LightDesc::Environment { radiance: emission },
            _ => {
                return Err(d.unsupported(
                    node,
                    "the scene (emitters: point, spot, directional, constant; area inside a sphere or rectangle)",
                ));
            }
        };
        self.lights.push(light);
        Ok(())
    }
}
