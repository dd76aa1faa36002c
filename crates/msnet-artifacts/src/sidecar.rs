//! The JSON sidecars every stage writes beside its artifact. Keys are kebab-case; maps are `BTreeMap`s so the key
//! order is stable and files diff cleanly. Every sidecar starts with `format-version`.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// Version of every sidecar format below. Readers refuse other versions.
pub const FORMAT_VERSION: u32 = 1;

/// An input of a stage, by path and by content hash.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct InputRef {
    pub path: String,
    pub hash: String,
}

/// The material a table was computed for, by value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct MaterialRecord {
    pub name: String,
    pub albedo: [f64; 3],
    pub g: [f64; 3],
    pub sigma_s: [f64; 3],
    pub sigma_a: [f64; 3],
    pub unit: String,
}

/// The bin edges of one channel's table grid (lengths in mean free paths, angles in radians).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableAxes {
    pub rho: Vec<f64>,
    pub z: Vec<f64>,
    pub theta: Vec<f64>,
    pub phi: Vec<f64>,
}

impl TableAxes {
    /// Number of cells along (ρ, z, θ, φ).
    pub fn shape(&self) -> [usize; 4] {
        [
            self.rho.len() - 1,
            self.z.len() - 1,
            self.theta.len() - 1,
            self.phi.len() - 1,
        ]
    }
}

/// What the precompute stage measured about its table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub struct TableFigures {
    /// Scattering events simulated (all photons, all orders).
    pub scattering_events: u64,
    pub events_per_second: f64,
    /// ∫∫ J dV dω inside the grid, per channel, and its standard error.
    pub energy: [f64; 3],
    pub energy_stderr: [f64; 3],
    /// The exact value α³/(1 − α) for an infinite domain (the grid holds less when its extent is finite).
    pub energy_exact: [f64; 3],
    /// Median relative standard error over the cells above 10⁻³ of each channel's peak.
    pub median_rel_stderr: [f64; 3],
}

/// `table.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct TableMeta {
    pub format_version: u32,
    /// Always `"inscattered-radiance"`.
    pub quantity: String,
    /// Always 3: the table holds orders ≥ 3.
    pub min_order: u32,
    /// Always `"optical"`.
    pub units: String,
    pub material: MaterialRecord,
    /// One grid per channel, R, G, B.
    pub axes: Vec<TableAxes>,
    pub photons: u64,
    pub seed: u64,
    pub wall_time_s: f64,
    /// Hash of everything that determines the table's content (material, grid, photons, seed, code version).
    pub inputs_hash: String,
    pub inputs: BTreeMap<String, InputRef>,
    pub code_version: String,
    /// How the extent of each channel's grid was chosen.
    pub extent_rule: String,
    /// Per channel: the distance (mfp) beyond which walks were ended because the scene's medium cannot hold them,
    /// or null for a true infinite medium.
    pub kill_radius: Vec<Option<f64>>,
    pub figures: TableFigures,
    /// The boundary model's extrapolation constants, calibrated for this table (absent in tables written before
    /// the calibration existed: the renderer then asks for a rerun of precompute).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundary_calibration: Option<BoundaryCalibrationRecord>,
}

/// How the image-source boundary model's extrapolation distance z_b = k/σt′ was calibrated: k per channel such
/// that the image-corrected table reproduces the order ≥ 3 exitance of an exact Monte Carlo simulation of a
/// pencil beam entering an index-matched half-space at normal incidence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct BoundaryCalibrationRecord {
    /// What was matched, in words.
    pub method: String,
    /// Per channel: k, its standard error (from the reference's), and z_b in mfp (k/(1 − αg)).
    pub k: [f64; 3],
    pub k_stderr: [f64; 3],
    pub z_b_mfp: [f64; 3],
    /// Per channel: k pinned at an end of its range (the exact value lies outside what the model reaches).
    #[serde(default)]
    pub saturated: [bool; 3],
    /// Per channel: how far the sphere's mirror plane takes its tilt back toward the entry point's normal (0: the
    /// tilted plane; fitted only by the sphere's calibration, 0 elsewhere and in tables written before it).
    #[serde(default)]
    pub tilt_blend: [f64; 3],
    /// How the image's extrapolation distance depends on the receiver's depth in the model k was fitted for:
    /// "milne" (z_b q(σt′h)/q(∞), q the Hopf function) or "constant"; absent in tables written before the
    /// profile, which are constant.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extrapolation_profile: Option<String>,
    /// Per channel, k at each of `incidence-cosines` over k (the canonical case fitted at that incidence); the
    /// renderer interpolates it in each source's incidence cosine. Absent: 1 at every incidence.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub incidence_cosines: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub incidence_scale: Option<[Vec<f64>; 3]>,
    /// The sphere's calibration: per channel, the light-weighted RMS of ln(model / exact) over the exit-position
    /// bins at the chosen (k, blend), and with the tilted plane alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exit_position_error: Option<[[f64; 2]; 3]>,
    /// The exact half-space order ≥ 3 exitance (fraction of the incident power) and its standard error.
    pub reference_exitance: [f64; 3],
    pub reference_stderr: [f64; 3],
    /// What the infinite-medium model (no image) predicts for the same case, for comparison.
    pub infinite_model_exitance: [f64; 3],
    pub photons: u64,
    pub seed: u64,
    pub wall_time_s: f64,
    /// Behind a dielectric boundary (the scene's, where it has one): the factor on k per channel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dielectric: Option<DielectricCalibrationRecord>,
}

/// The boundary model behind a dielectric boundary (msnet_table::boundary::dielectric): per channel the factor on
/// k for which the model, its exit weighted by Fresnel's transmittance, reproduces the exact order ≥ 3 exitance
/// of the calibration's canonical case with Fresnel's reflection at its boundary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct DielectricCalibrationRecord {
    /// The boundary's index of refraction (inside over outside).
    pub ior: f64,
    pub k_scale: [f64; 3],
    /// Per channel: the standard error of k_scale (0 where saturated).
    pub k_scale_stderr: [f64; 3],
    /// Per channel: k pinned at an end of its range (the exact value lies outside what the model reaches).
    #[serde(default)]
    pub saturated: [bool; 3],
    /// The exact exitance (per unit power let in) and its standard error.
    pub reference_exitance: [f64; 3],
    pub reference_stderr: [f64; 3],
    /// What the model gives with the matched k, for comparison.
    pub matched_model_exitance: [f64; 3],
    /// Diffusion theory's factor A(n) on the extrapolation distance, for comparison.
    pub diffusion_factor: f64,
    pub wall_time_s: f64,
}

pub const TABLE_QUANTITY: &str = "inscattered-radiance";
pub const TABLE_UNITS: &str = "optical";
pub const TABLE_MIN_ORDER: u32 = 3;

/// Compression figures of one channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct ChannelFigures {
    pub channel: String,
    /// Mean squared error of ln J over the held-out cells.
    pub validation_loss_log: f64,
    /// Relative L2 of J over the held-out cells, weighted by cell volume × solid angle.
    pub validation_rel_l2_linear: f64,
    /// Relative L2 of the decoded table against the full table, all cells, same weighting.
    pub table_rel_l2_linear: f64,
    /// Relative L1 of the decoded table against the full table, all cells, same weighting: the error in the
    /// field's energy (Σ m |ΔJ| / Σ m J). Absent in weights written before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table_energy_rel_l1: Option<f64>,
}

/// `weights.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct WeightsMeta {
    pub format_version: u32,
    pub architecture: String,
    pub parameters: usize,
    pub bytes: usize,
    pub iterations: usize,
    pub batch: usize,
    pub learning_rate: f64,
    pub seed: u64,
    pub wall_time_s: f64,
    pub code_version: String,
    pub inputs_hash: String,
    pub inputs: BTreeMap<String, InputRef>,
    pub channels: Vec<ChannelFigures>,
    /// The table's boundary calibration, carried with the networks so a render from the weights alone uses it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundary_calibration: Option<BoundaryCalibrationRecord>,
    /// The image-pair loss the networks were trained with (`msnet_train::pairs`), where they were.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pair_loss: Option<PairLossRecord>,
    /// The fraction of the last iterations whose parameters were averaged into the weights (0: the last
    /// step's; absent in files from before the averaging).
    #[serde(default)]
    pub average: f64,
    /// Where the ln-J loss turned from squared to linear, in standard deviations of the targets' ln J (the Huber
    /// threshold); absent for the squared error throughout (the paper's loss, and files from before the threshold).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub huber: Option<f64>,
}

/// `weights.json` `pair-loss`: the image-pair loss's weight against the ln-J loss, pairs per step, the fraction
/// of the iterations after which it was added, and per channel the extrapolation distance and the sources'
/// lateral scale (optical units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct PairLossRecord {
    pub weight: f64,
    pub count: usize,
    pub start: f64,
    pub z_b: [f64; 3],
    pub lateral_scale: [f64; 3],
}

/// One term of a render (`image.json` `terms.NAME`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct TermRecord {
    /// Per frame, the term's sums over 4 × 4 image blocks (only with `--block-stats`).
    pub block_frames: Option<Vec<Vec<f64>>>,
    /// The term's EXR beside the image, and its per-pixel variance of the mean (none from a single frame).
    pub file: Option<String>,
    pub variance_file: Option<String>,
    /// Seconds spent on the term (the fast method times its terms; the path tracer does not).
    pub wall_time_s: Option<f64>,
    /// Mean over pixels and channels, and per channel.
    pub mean: f64,
    pub mean_rgb: [f64; 3],
}

/// A region's mean against the reference's, for the whole image or one term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct RatioRecord {
    pub render: f64,
    pub reference: f64,
    /// render / reference; null where the reference is zero (a term the region does not have).
    pub ratio: Option<f64>,
}

/// One image region (`image.json` `regions.NAME`, NAME `interior`, `silhouette`, and `concave` where the
/// medium sees itself; `msnet_render::regions`): its pixel count, `total` and one entry per term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct RegionRecord {
    pub pixels: usize,
    #[serde(flatten)]
    pub ratios: BTreeMap<String, RatioRecord>,
}

/// An error against the truth without the references' noise (DESIGN.md §7), from two independent references R₁,
/// R₂ of the same frames: `½(E[(I − R₁)²] + E[(I − R₂)²]) − ½E[(R₁ − R₂)²]` estimates `E[(I − T)²]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct NoiseFreeRecord {
    /// √ of that estimate (0 where the estimate is negative: the error is lost in the references' noise) over
    /// the references' mean.
    pub rel_rmse: f64,
    /// One reference's own relative noise, √(½E[(R₁ − R₂)²]) over the references' mean.
    pub reference_noise: f64,
    /// Whether `rel_rmse` is at least `reference_noise`: below it the figure is not resolved (a longer
    /// reference would be needed to tell it apart from 0).
    pub resolved: bool,
}

/// The figures against a second, independent reference (`msnet-render --reference2`): the raw error against
/// it, and the noise-free errors from both references for the image, for the sum of the render's terms and
/// for each term against the references' own images of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct NoiseFreeErrors {
    pub rel_rmse_reference2: Option<f64>,
    pub image: Option<NoiseFreeRecord>,
    pub same_terms: Option<NoiseFreeRecord>,
    pub per_term: BTreeMap<String, Option<NoiseFreeRecord>>,
}

/// `image.json`, the sidecar of a render.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct ImageMeta {
    pub format_version: u32,
    /// `pt` or `vrl` (the fast method), and where its order ≥ 3 term came from.
    pub method: String,
    pub ms: String,
    /// The fast method's boundary model, its k, its orders-1–2 estimator and its order-3+ sources (null for pt).
    pub ms_boundary: Option<String>,
    pub boundary_k: Option<[f64; 3]>,
    /// The sphere's tilt blend per channel, where it is not 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt_blend: Option<[f64; 3]>,
    /// How the image models treated a source's uncollided beam ("exact": cut at the exit; "infinite"), where an
    /// image model was used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_flight: Option<String>,
    /// How the image models' extrapolation distance depended on the receiver's depth ("milne", "constant"),
    /// where an image model was used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extrapolation_profile: Option<String>,
    /// Whether k was scaled per source by the calibration's k at its incidence angle, where an image model was
    /// used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub incidence_scaled: Option<bool>,
    pub low_orders: Option<String>,
    /// The fast method's estimator of the indirect term (`fast` or `path`), where it computed that term.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub indirect: Option<String>,
    /// K of the exact first bounces of the order ≥ 3 term (`msnet-render --exact-bounces`), where above 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exact_bounces: Option<u32>,
    pub ms_sources: Option<String>,
    /// Where the pixels' draws came from (`sobol`), where not independent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sampler: Option<String>,
    /// Whether the fast method gathered the medium's light that comes back to it, where the medium sees itself.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub returning_light: Option<bool>,
    pub width: usize,
    pub height: usize,
    pub frames: usize,
    pub light_paths_per_light: usize,
    pub seed: u64,
    pub wall_time_s: f64,
    /// Of the wall time, the seconds outside the pixels (the frames' light paths and the film), which the terms'
    /// times leave out; the fast method's renders only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_wall_time_s: Option<f64>,
    pub terms: BTreeMap<String, TermRecord>,
    /// Against `--reference`: the full image, the sum of the reference's images of this render's terms, each term
    /// against the reference's own image of it (null where that image is all zero), and the regions' means.
    pub rel_rmse: Option<f64>,
    pub rel_rmse_same_terms: Option<f64>,
    pub rel_rmse_per_term: Option<BTreeMap<String, Option<f64>>>,
    pub regions: Option<BTreeMap<String, RegionRecord>>,
    /// Against `--reference` and `--reference2` together: the errors without the references' noise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_free: Option<NoiseFreeErrors>,
    /// Against `--compare-to`.
    pub rel_rmse_vs_compare: Option<f64>,
    pub inputs: BTreeMap<String, InputRef>,
    pub code_version: String,
}

/// The file name of a render's sidecar beside its image: `FILE.json` for `FILE.exr`.
pub fn image_meta_path(image: &std::path::Path) -> std::path::PathBuf {
    image.with_extension("json")
}

/// The file set of a training's outputs (`weights.msnn`, `train_log.json`, `weights.json`; [`crate::set`]).
pub const WEIGHTS_SET: &str = "weights";

/// Read a `weights.json` and check its `format-version` (a sidecar of another version may use its fields
/// differently: it is refused, not guessed at).
pub fn read_weights_meta(path: &std::path::Path) -> Result<WeightsMeta, crate::ArtifactError> {
    let path = &crate::set::resolve(path, WEIGHTS_SET);
    let meta: WeightsMeta = crate::read_json(path)?;
    check_format_version(path, meta.format_version)?;
    if let Some(c) = &meta.boundary_calibration {
        c.check(path)?;
    }
    Ok(meta)
}

impl BoundaryCalibrationRecord {
    /// Check what a render uses: each k finite and non-negative (z_b = k/σt′ is a distance).
    pub fn check(&self, path: &std::path::Path) -> Result<(), crate::ArtifactError> {
        if let Some(c) = self.k.iter().position(|k| !(k.is_finite() && *k >= 0.0)) {
            return Err(crate::ArtifactError::invalid(
                path,
                format!(
                    "field boundary-calibration.k[{c}]: {} is not a finite non-negative number",
                    self.k[c]
                ),
            ));
        }
        if let Some(c) = self
            .tilt_blend
            .iter()
            .position(|b| !(b.is_finite() && (0.0..=1.0).contains(b)))
        {
            return Err(crate::ArtifactError::invalid(
                path,
                format!(
                    "field boundary-calibration.tilt-blend[{c}]: {} is not a number in [0, 1]",
                    self.tilt_blend[c]
                ),
            ));
        }
        match (&self.incidence_cosines, &self.incidence_scale) {
            (None, None) => {}
            (Some(cos), Some(scale)) => {
                let ordered = cos.len() >= 2
                    && cos.windows(2).all(|w| w[0] > w[1])
                    && cos.iter().all(|c| (0.0..=1.0).contains(c));
                if !ordered {
                    return Err(crate::ArtifactError::invalid(
                        path,
                        "field boundary-calibration.incidence-cosines: expected two or more decreasing values in [0, 1]",
                    ));
                }
                if let Some(c) = (0..3).find(|&c| {
                    scale[c].len() != cos.len()
                        || !scale[c].iter().all(|v| v.is_finite() && *v > 0.0)
                }) {
                    return Err(crate::ArtifactError::invalid(
                        path,
                        format!(
                            "field boundary-calibration.incidence-scale[{c}]: expected {} finite positive values",
                            cos.len()
                        ),
                    ));
                }
            }
            _ => {
                return Err(crate::ArtifactError::invalid(
                    path,
                    "fields boundary-calibration.incidence-cosines and incidence-scale: one without the other",
                ));
            }
        }
        if let Some(p) = self
            .extrapolation_profile
            .as_deref()
            .filter(|p| !["milne", "constant"].contains(p))
        {
            return Err(crate::ArtifactError::invalid(
                path,
                format!(
                    "field boundary-calibration.extrapolation-profile: {p:?} is not \"milne\" or \"constant\""
                ),
            ));
        }
        Ok(())
    }
}

/// The error for a sidecar whose `format-version` is not [`FORMAT_VERSION`].
pub fn check_format_version(
    path: &std::path::Path,
    found: u32,
) -> Result<(), crate::ArtifactError> {
    if found != FORMAT_VERSION {
        return Err(crate::ArtifactError::invalid(
            path,
            format!("field format-version: {found} is not the supported version {FORMAT_VERSION}"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record() -> BoundaryCalibrationRecord {
        BoundaryCalibrationRecord {
            method: "test".into(),
            k: [0.6; 3],
            k_stderr: [0.01; 3],
            z_b_mfp: [0.6; 3],
            saturated: [false; 3],
            tilt_blend: [0.0; 3],
            extrapolation_profile: Some("milne".into()),
            incidence_cosines: Some(vec![1.0, 0.5, 0.1]),
            incidence_scale: Some([
                vec![1.0, 0.9, 0.8],
                vec![1.0, 0.9, 0.8],
                vec![1.0, 0.9, 0.8],
            ]),
            exit_position_error: None,
            reference_exitance: [0.1; 3],
            reference_stderr: [0.001; 3],
            infinite_model_exitance: [0.2; 3],
            photons: 16,
            seed: 1,
            wall_time_s: 0.1,
            dielectric: None,
        }
    }

    /// A channel's figures from weights written before the energy error read with none, and a figure of none
    /// writes no key (so those files round-trip unchanged); with it, the value reads back.
    #[test]
    fn the_energy_figure_is_optional_in_the_channel_figures() {
        let old = r#"{"channel": "R", "validation-loss-log": 0.5, "validation-rel-l2-linear": 0.04,
            "table-rel-l2-linear": 0.03}"#;
        let figures: ChannelFigures = serde_json::from_str(old).unwrap();
        assert_eq!(figures.table_energy_rel_l1, None);
        assert!(!serde_json::to_string(&figures).unwrap().contains("energy"));
        let with = ChannelFigures {
            table_energy_rel_l1: Some(0.05),
            ..figures
        };
        let back: ChannelFigures =
            serde_json::from_str(&serde_json::to_string(&with).unwrap()).unwrap();
        assert_eq!(back, with);
    }

    /// The profile and the incidence table are checked on load, and the error names the field.
    #[test]
    fn a_calibration_with_an_unknown_profile_or_a_ragged_incidence_table_is_refused() {
        let path = std::path::Path::new("table.json");
        assert!(record().check(path).is_ok());
        let message = |r: BoundaryCalibrationRecord| r.check(path).unwrap_err().to_string();
        let mut r = record();
        r.extrapolation_profile = Some("diffusion".into());
        assert!(message(r).contains("extrapolation-profile"));
        let mut r = record();
        r.incidence_scale.as_mut().unwrap()[2].pop();
        assert!(message(r).contains("incidence-scale[2]"));
        let mut r = record();
        r.incidence_scale.as_mut().unwrap()[1][1] = f64::NAN;
        assert!(message(r).contains("incidence-scale[1]"));
        let mut r = record();
        r.incidence_cosines = Some(vec![0.5, 1.0, 0.1]);
        assert!(message(r).contains("incidence-cosines"));
        let mut r = record();
        r.incidence_cosines = None;
        assert!(message(r).contains("one without the other"));
    }
}
