//! The medium's boundary interface: index-matched, or a smooth dielectric of a relative index, as the scene's
//! text writes it (one index, or the inside and outside ones).

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", try_from = "InterfaceText")]
pub enum Interface {
    #[default]
    IndexMatched,
    /// A smooth dielectric surface of this relative index of refraction (inside over outside). Written
    /// `{"dielectric": n}`, or `{"dielectric": {"int_ior": a, "ext_ior": b}}` for an object in a clear medium of
    /// index b (water, oil) seen by a camera and lit by lights in that medium: only a / b enters the image, as
    /// the radiance every path carries is the same over n² on both sides.
    Dielectric(f64),
}

/// An interface as the scene's text may write it.
#[derive(Deserialize)]
#[serde(rename_all = "snake_case")]
enum InterfaceText {
    IndexMatched,
    Dielectric(IndexText),
}

#[derive(Deserialize)]
#[serde(untagged)]
enum IndexText {
    Relative(f64),
    Pair(IndexPair),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct IndexPair {
    int_ior: f64,
    #[serde(default = "one")]
    ext_ior: f64,
}

fn one() -> f64 {
    1.0
}

impl TryFrom<InterfaceText> for Interface {
    type Error = String;

    fn try_from(text: InterfaceText) -> Result<Self, String> {
        Ok(match text {
            InterfaceText::IndexMatched => Interface::IndexMatched,
            InterfaceText::Dielectric(IndexText::Relative(n)) => Interface::Dielectric(n),
            InterfaceText::Dielectric(IndexText::Pair(IndexPair { int_ior, ext_ior })) => {
                if !(int_ior > 0.0 && int_ior.is_finite() && ext_ior > 0.0 && ext_ior.is_finite()) {
                    return Err(format!(
                        "dielectric: int_ior {int_ior} and ext_ior {ext_ior} must be positive and finite"
                    ));
                }
                Interface::Dielectric(int_ior / ext_ior)
            }
        })
    }
}

impl Interface {
    /// Whether light crosses the boundary unbent: index-matched, or a dielectric of index exactly 1.
    pub fn is_index_matched(&self) -> bool {
        matches!(self, Interface::IndexMatched | Interface::Dielectric(1.0))
    }
}
