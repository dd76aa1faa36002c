//! The values of a Mitsuba 3 XML file: `$name` substitution from the `<default>`s, numbers, colours, points and
//! vectors, and `<transform>`s composed in file order; each error names the element and its line.

use std::collections::HashMap;

use glam::{DMat4, DVec3};
use roxmltree::{Document, Node};

use super::XmlError;

/// A document with its `<default>` values and its objects by id.
#[derive(Debug)]
pub(super) struct Doc<'a, 'input> {
    pub doc: &'a Document<'input>,
    pub defaults: HashMap<String, String>,
    pub ids: HashMap<String, Node<'a, 'input>>,
}

/// The element children of a node.
pub(super) fn elements<'a, 'input>(
    node: Node<'a, 'input>,
) -> impl Iterator<Item = Node<'a, 'input>> {
    node.children().filter(|c| c.is_element())
}

/// An element as the error messages name it: `<float name="fov">`, `<bsdf type="roughplastic">`.
pub(super) fn describe(node: Node) -> String {
    let mut s = format!("<{}", node.tag_name().name());
    for key in ["type", "name", "id"] {
        if let Some(v) = node.attribute(key) {
            s.push_str(&format!(" {key}=\"{v}\""));
        }
    }
    s.push('>');
    s
}

impl<'a, 'input> Doc<'a, 'input> {
    pub fn line(&self, node: Node) -> u32 {
        self.doc.text_pos_at(node.range().start).row
    }

    pub fn error(&self, node: Node, problem: impl Into<String>) -> XmlError {
        XmlError {
            line: self.line(node),
            problem: problem.into(),
        }
    }

    /// `<... > in the CONTEXT is not supported`.
    pub fn unsupported(&self, node: Node, context: &str) -> XmlError {
        self.error(
            node,
            format!("{} in {context} is not supported", describe(node)),
        )
    }

    /// An attribute with every `$name` replaced by its `<default>`.
    pub fn attr(&self, node: Node, key: &str) -> Result<Option<String>, XmlError> {
        let Some(raw) = node.attribute(key) else {
            return Ok(None);
        };
        let mut out = String::with_capacity(raw.len());
        let mut rest = raw;
        while let Some(at) = rest.find('$') {
            out.push_str(&rest[..at]);
            let tail = &rest[at + 1..];
            let len = tail
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(tail.len());
            let name = &tail[..len];
            let value = self.defaults.get(name).ok_or_else(|| {
                self.error(
                    node,
                    format!("{key}=\"{raw}\": ${name} has no <default name=\"{name}\">"),
                )
            })?;
            out.push_str(value);
            rest = &tail[len..];
        }
        out.push_str(rest);
        Ok(Some(out))
    }

    pub fn required(&self, node: Node, key: &str) -> Result<String, XmlError> {
        self.attr(node, key)?
            .ok_or_else(|| self.error(node, format!("{} needs a {key} attribute", describe(node))))
    }

    /// The plugin name of `<bsdf type="...">`.
    pub fn plugin(&self, node: Node) -> Result<String, XmlError> {
        self.required(node, "type")
    }

    /// A `<ref id>` resolved to the object it names (any other node is itself).
    pub fn resolve(&self, node: Node<'a, 'input>) -> Result<Node<'a, 'input>, XmlError> {
        if node.tag_name().name() != "ref" {
            return Ok(node);
        }
        let id = self.required(node, "id")?;
        self.ids
            .get(&id)
            .copied()
            .ok_or_else(|| self.error(node, format!("<ref id=\"{id}\"> names no object")))
    }

    fn numbers(&self, node: Node, text: &str) -> Result<Vec<f64>, XmlError> {
        text.split(|c: char| c == ',' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .map(|s| {
                s.parse::<f64>().map_err(|_| {
                    self.error(node, format!("{}: {s:?} is not a number", describe(node)))
                })
            })
            .collect()
    }

    pub fn float(&self, node: Node) -> Result<f64, XmlError> {
        let text = self.required(node, "value")?;
        match self.numbers(node, &text)?[..] {
            [v] => Ok(v),
            _ => Err(self.error(
                node,
                format!("{}: {text:?} is not one number", describe(node)),
            )),
        }
    }

    pub fn integer(&self, node: Node) -> Result<i64, XmlError> {
        let text = self.required(node, "value")?;
        text.trim().parse().map_err(|_| {
            self.error(
                node,
                format!("{}: {text:?} is not an integer", describe(node)),
            )
        })
    }

    pub fn boolean(&self, node: Node) -> Result<bool, XmlError> {
        match self.required(node, "value")?.trim() {
            "true" => Ok(true),
            "false" => Ok(false),
            other => Err(self.error(
                node,
                format!("{}: {other:?} is neither true nor false", describe(node)),
            )),
        }
    }

    pub fn string(&self, node: Node) -> Result<String, XmlError> {
        self.required(node, "value")
    }

    /// An RGB value: `<rgb value="r, g, b">` (or one value for all three), `<float>` or a uniform `<spectrum>`.
    pub fn color(&self, node: Node) -> Result<[f64; 3], XmlError> {
        let text = self.required(node, "value")?;
        let values = self.numbers(node, &text)?;
        match (node.tag_name().name(), &values[..]) {
            ("rgb" | "float" | "spectrum", &[v]) => Ok([v; 3]),
            ("rgb", &[r, g, b]) => Ok([r, g, b]),
            ("spectrum", _) if text.contains(':') => Err(self.error(
                node,
                format!(
                    "{}: a spectrum sampled at wavelengths is not supported (give an <rgb>)",
                    describe(node)
                ),
            )),
            _ => Err(self.error(
                node,
                format!("{}: {text:?} is not one or three numbers", describe(node)),
            )),
        }
    }

    /// `<point x y z>` / `<vector ...>` or `value="x, y, z"`.
    pub fn vector(&self, node: Node) -> Result<DVec3, XmlError> {
        if let Some(text) = self.attr(node, "value")? {
            return self.three(node, &text);
        }
        let mut v = [0.0; 3];
        for (k, key) in ["x", "y", "z"].iter().enumerate() {
            if let Some(text) = self.attr(node, key)? {
                v[k] = self.one(node, &text)?;
            }
        }
        Ok(DVec3::from(v))
    }

    fn one(&self, node: Node, text: &str) -> Result<f64, XmlError> {
        match self.numbers(node, text)?[..] {
            [v] => Ok(v),
            _ => Err(self.error(
                node,
                format!("{}: {text:?} is not one number", describe(node)),
            )),
        }
    }

    fn three(&self, node: Node, text: &str) -> Result<DVec3, XmlError> {
        match self.numbers(node, text)?[..] {
            [x, y, z] => Ok(DVec3::new(x, y, z)),
            _ => Err(self.error(
                node,
                format!("{}: {text:?} is not three numbers", describe(node)),
            )),
        }
    }

    /// A `<transform>`: its steps composed in file order (each applied after the ones before it).
    pub fn transform(&self, node: Node) -> Result<DMat4, XmlError> {
        let mut m = DMat4::IDENTITY;
        for step in elements(node) {
            let xyz = |default: f64| -> Result<DVec3, XmlError> {
                let mut v = [default; 3];
                for (k, key) in ["x", "y", "z"].iter().enumerate() {
                    if let Some(text) = self.attr(step, key)? {
                        v[k] = self.one(step, &text)?;
                    }
                }
                Ok(DVec3::from(v))
            };
            let value = self.attr(step, "value")?;
            let op = match step.tag_name().name() {
                "translate" => DMat4::from_translation(match &value {
                    Some(text) => self.three(step, text)?,
                    None => xyz(0.0)?,
                }),
                "scale" => DMat4::from_scale(match &value {
                    Some(text) => match self.numbers(step, text)?[..] {
                        [s] => DVec3::splat(s),
                        _ => self.three(step, text)?,
                    },
                    None => xyz(1.0)?,
                }),
                "rotate" => {
                    let axis = match &value {
                        Some(text) => self.three(step, text)?,
                        None => xyz(0.0)?,
                    };
                    if !(axis.length() > 0.0) {
                        return Err(self.error(step, "<rotate> needs a non-zero axis"));
                    }
                    let angle = self.one(step, &self.required(step, "angle")?)?;
                    DMat4::from_axis_angle(axis.normalize(), angle.to_radians())
                }
                "matrix" => {
                    let text = self.required(step, "value")?;
                    let v = self.numbers(step, &text)?;
                    let rows: [f64; 16] = v.try_into().map_err(|_| {
                        self.error(step, "<matrix value> needs 16 numbers, row by row")
                    })?;
                    DMat4::from_cols_array(&rows).transpose()
                }
                "lookat" => {
                    let [origin, target, up] = ["origin", "target", "up"]
                        .map(|key| self.required(step, key).and_then(|t| self.three(step, &t)));
                    look_at(origin?, target?, up?).ok_or_else(|| {
                        self.error(
                            step,
                            "<lookat>: target equals origin, or up is parallel to the view",
                        )
                    })?
                }
                _ => return Err(self.unsupported(step, "a <transform>")),
            };
            if !op.is_finite() {
                return Err(self.error(step, format!("{} is not finite", describe(step))));
            }
            m = op * m;
        }
        Ok(m)
    }
}

/// Mitsuba's `lookat`: local +z along the view, +y the up vector made perpendicular, +x = up × view (to the left
/// of the image).
pub(super) fn look_at(origin: DVec3, target: DVec3, up: DVec3) -> Option<DMat4> {
    let dir = (target - origin).try_normalize()?;
    let left = up.try_normalize()?.cross(dir).try_normalize()?;
    let new_up = dir.cross(left);
    Some(DMat4::from_cols(
        left.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        origin.extend(1.0),
    ))
}

/// The uniform scale of a map's linear part when it is a rotation times that scale (within 1e-9), else `None`.
pub(super) fn similarity_scale(m: &DMat4) -> Option<f64> {
    let cols = [
        m.x_axis.truncate(),
        m.y_axis.truncate(),
        m.z_axis.truncate(),
    ];
    let s = cols[0].length();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * s * s;
    let orthogonal = close(cols[0].dot(cols[1]), 0.0)
        && close(cols[1].dot(cols[2]), 0.0)
        && close(cols[0].dot(cols[2]), 0.0);
    let uniform = cols.iter().all(|c| close(c.length_squared(), s * s));
    (s > 0.0 && orthogonal && uniform).then_some(s)
}
