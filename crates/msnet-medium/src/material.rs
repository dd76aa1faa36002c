use serde::Deserialize;

use crate::medium::{Medium, MediumError, Rgb};

/// The one coefficient unit material files use.
pub const MATERIAL_UNIT: &str = "mm^-1";

/// Names of the embedded presets (`fixtures/materials/NAME.json`).
pub const PRESET_NAMES: [&str; 17] = [
    "apple",
    "applejuice",
    "chocolatemilk",
    "cream",
    "espresso",
    "ketchup",
    "lowfatmilk",
    "marble",
    "mintmochacoffee",
    "potato",
    "regularmilk",
    "shampoo",
    "skimmilk",
    "skin1",
    "skin2",
    "soymilk",
    "wholemilk",
];

const PRESET_FILES: [&str; 17] = [
    include_str!("../../../fixtures/materials/apple.json"),
    include_str!("../../../fixtures/materials/applejuice.json"),
    include_str!("../../../fixtures/materials/chocolatemilk.json"),
    include_str!("../../../fixtures/materials/cream.json"),
    include_str!("../../../fixtures/materials/espresso.json"),
    include_str!("../../../fixtures/materials/ketchup.json"),
    include_str!("../../../fixtures/materials/lowfatmilk.json"),
    include_str!("../../../fixtures/materials/marble.json"),
    include_str!("../../../fixtures/materials/mintmochacoffee.json"),
    include_str!("../../../fixtures/materials/potato.json"),
    include_str!("../../../fixtures/materials/regularmilk.json"),
    include_str!("../../../fixtures/materials/shampoo.json"),
    include_str!("../../../fixtures/materials/skimmilk.json"),
    include_str!("../../../fixtures/materials/skin1.json"),
    include_str!("../../../fixtures/materials/skin2.json"),
    include_str!("../../../fixtures/materials/soymilk.json"),
    include_str!("../../../fixtures/materials/wholemilk.json"),
];

/// Why a material file's text is not a material. The caller adds the file name.
#[derive(Debug, thiserror::Error)]
pub enum MaterialError {
    #[error("not a valid material: {0}")]
    Json(#[from] serde_json::Error),
    #[error("field unit: expected \"{MATERIAL_UNIT}\", found \"{0}\"")]
    Unit(String),
    #[error(transparent)]
    Medium(#[from] MediumError),
    #[error("unknown material preset \"{0}\" (known: {list})", list = PRESET_NAMES.join(", "))]
    UnknownPreset(String),
}

/// The asymmetry of a material: one number for all channels or one per channel.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(untagged)]
pub enum GValue {
    All(f64),
    PerChannel(Rgb),
}

impl GValue {
    pub fn per_channel(self) -> Rgb {
        match self {
            GValue::All(g) => Rgb::splat(g),
            GValue::PerChannel(g) => g,
        }
    }
}

/// A measured material: `{"name", "sigma_s": [r,g,b], "sigma_a": [r,g,b], "g": number or [r,g,b], "unit": "mm^-1", "source"}`.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    pub name: String,
    pub sigma_s: Rgb,
    pub sigma_a: Rgb,
    pub g: GValue,
    pub unit: String,
    #[serde(default)]
    pub source: String,
}

impl Material {
    /// Parse and validate a material file's text.
    pub fn from_json_str(text: &str) -> Result<Self, MaterialError> {
        let material: Material = serde_json::from_str(text)?;
        if material.unit != MATERIAL_UNIT {
            return Err(MaterialError::Unit(material.unit));
        }
        material.medium_per_mm()?;
        Ok(material)
    }

    /// An embedded preset by name.
    pub fn preset(name: &str) -> Result<Self, MaterialError> {
        let index = PRESET_NAMES
            .iter()
            .position(|&n| n == name)
            .ok_or_else(|| MaterialError::UnknownPreset(name.to_string()))?;
        Self::from_json_str(PRESET_FILES[index])
    }

    /// The embedded preset's file text, byte for byte (for hashing and copying next to artifacts).
    pub fn preset_text(name: &str) -> Option<&'static str> {
        PRESET_NAMES
            .iter()
            .position(|&n| n == name)
            .map(|i| PRESET_FILES[i])
    }

    /// The medium with coefficients per millimetre.
    pub fn medium_per_mm(&self) -> Result<Medium, MediumError> {
        Medium::new(self.sigma_s, self.sigma_a, self.g.per_channel())
    }

    /// The medium with coefficients per scene unit, one scene unit being `scene_unit_mm` millimetres.
    pub fn medium_per_scene_unit(&self, scene_unit_mm: f64) -> Result<Medium, MediumError> {
        self.medium_per_mm()?.scaled(scene_unit_mm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_parses_and_albedos_match_the_reference_table() {
        for name in PRESET_NAMES {
            let m = Material::preset(name).unwrap();
            assert_eq!(m.name, name);
        }
        // materials.md: "Derived albedos: whole milk (Jensen) 0.9996 / 0.9993 / 0.9963; skin1 0.96 / 0.84 / 0.68".
        let a = Material::preset("wholemilk")
            .unwrap()
            .medium_per_mm()
            .unwrap()
            .albedo();
        for (got, want) in a.iter().zip([0.9996, 0.9993, 0.9963]) {
            assert!((got - want).abs() < 5e-5, "{got} vs {want}");
        }
        let a = Material::preset("skin1")
            .unwrap()
            .medium_per_mm()
            .unwrap()
            .albedo();
        for (got, want) in a.iter().zip([0.96, 0.84, 0.68]) {
            assert!((got - want).abs() < 5e-3, "{got} vs {want}");
        }
        assert_eq!(
            Material::preset("lowfatmilk").unwrap().g.per_channel(),
            [0.932, 0.902, 0.859]
        );
    }

    fn error_of(text: &str) -> String {
        Material::from_json_str(text).unwrap_err().to_string()
    }

    #[test]
    fn bad_files_name_the_field() {
        let ok = r#"{"name": "x", "sigma_s": [1, 1, 1], "sigma_a": [0.1, 0.1, 0.1], "g": 0.5, "unit": "mm^-1"}"#;
        assert!(Material::from_json_str(ok).is_ok());
        let missing = r#"{"name": "x", "sigma_s": [1, 1, 1], "g": 0.5, "unit": "mm^-1"}"#;
        assert!(
            error_of(missing).contains("missing field `sigma_a`"),
            "{}",
            error_of(missing)
        );
        let negative = ok.replace("[0.1, 0.1, 0.1]", "[0.1, -0.1, 0.1]");
        assert!(
            error_of(&negative).contains("sigma_a[1]"),
            "{}",
            error_of(&negative)
        );
        let g = ok.replace("\"g\": 0.5", "\"g\": [0.5, 1.0, 0.0]");
        assert!(error_of(&g).contains("g[1]"), "{}", error_of(&g));
        let short = ok.replace("[1, 1, 1]", "[1, 1]");
        assert!(
            error_of(&short).contains("invalid length 2"),
            "{}",
            error_of(&short)
        );
        assert!(error_of("not json").contains("not a valid material"));
        let unit = ok.replace("mm^-1", "m^-1");
        assert!(error_of(&unit).contains("field unit"));
        assert!(
            Material::preset("milkshake")
                .unwrap_err()
                .to_string()
                .contains("wholemilk")
        );
    }
}
