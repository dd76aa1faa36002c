//! The boundary model behind a smooth dielectric boundary. Light that meets the boundary from inside is partly
//! reflected back in (Fresnel, total internal reflection beyond the critical angle), so the medium near the
//! boundary holds more light than at a matched boundary, and the extrapolated boundary lies farther out: diffusion
//! theory puts it A(n) times farther ([`msnet_medium::fresnel::diffusion_boundary_factor`], 2.64 at n = 1.35), but
//! for the order ≥ 3 light of the table with the renderer's images that is measured 12 % dark on the thick
//! dielectric sphere. So k is calibrated here as at a matched boundary, on the same canonical case with the
//! boundary made dielectric: [`calibrate_dielectric`] finds the factor s on the matched calibration's k for which
//! the model, its exit weighted by Fresnel's transmittance, reproduces the exact order ≥ 3 exitance of the case
//! with Fresnel's reflection in the walk ([`canonical_exitance_through`]). The tilt blend, the depth profile and
//! the incidence scales stay the matched calibration's.

use super::*;

/// The factor on k behind a dielectric boundary for one channel.
#[derive(Debug, Clone, PartialEq)]
pub struct DielectricFit {
    /// The boundary's index of refraction (inside over outside).
    pub ior: f64,
    /// k behind the boundary over the matched calibration's k.
    pub scale: f64,
    /// Its standard error from the exact exitance's (target stderr / slope; 0 where saturated).
    pub scale_stderr: f64,
    /// k pinned at an end of its range: the exact exitance lies outside what the model reaches.
    pub saturated: bool,
    /// The exact order ≥ 3 exitance behind the boundary (per unit power let in) and its error.
    pub target: Estimate,
    /// What the model gives with the matched k (scale 1).
    pub matched_model: f64,
}

/// The factor s on `matched.k` for channel `c` behind a dielectric boundary of index `ior`, on the canonical
/// `case` the matched calibration used (module docs), with `photons` photons.
pub fn calibrate_dielectric(
    table: &Table,
    c: usize,
    (albedo, g): (f64, f64),
    case: Canonical,
    matched: &Calibration,
    ior: f64,
    (photons, seed): (u64, u64),
) -> Result<DielectricFit, CalibrationError> {
    let exact = canonical_exitance_through(albedo, g, case, ior, photons, seed)
        .map_err(|source| CalibrationError::HalfSpace { channel: c, source })?;
    let depth = DepthProfile {
        profile: matched.profile,
        reduced_extinction: 1.0 - albedo * g,
    };
    let quadrature = match case {
        Canonical::Sphere { radius } => {
            Some(SphereQuadrature::new_through(table, c, radius, depth, ior)?)
        }
        Canonical::HalfSpace { .. } => None,
    };
    let model = |k: f64| -> Result<f64, CalibrationError> {
        let z_b = k / depth.reduced_extinction;
        match &quadrature {
            Some(q) => Ok(q.exitance_by_position(z_b, matched.blend)?.iter().sum()),
            None => lookup_model_exitance_through(table, c, z_b, depth, ior),
        }
    };
    let target = exact.order3_plus.mean;
    // The dielectric's k lies above the matched one: search up to three times the matched range.
    let fit = calibrate_within(c, (albedo, g), target, K_TOLERANCE, |z_b| {
        model(z_b * depth.reduced_extinction * DIELECTRIC_K_RANGE)
    })
    .map(|cal| cal.k * DIELECTRIC_K_RANGE);
    let (k, saturated) = match fit {
        Ok(k) => (k, false),
        Err(CalibrationError::TargetAboveRange { .. }) => (K_MAX * DIELECTRIC_K_RANGE, true),
        Err(CalibrationError::TargetBelowRange { .. }) => (0.0, true),
        Err(e) => return Err(e),
    };
    let (a, b) = ((k - SLOPE_STEP).max(0.0), k + SLOPE_STEP);
    let slope = (model(b)? - model(a)?) / (b - a);
    Ok(DielectricFit {
        ior,
        // A matched k of 0 (pinned low) has no factor to scale.
        scale: if matched.k > 0.0 { k / matched.k } else { 1.0 },
        scale_stderr: if slope > 0.0 && !saturated && matched.k > 0.0 {
            exact.order3_plus.stderr / slope / matched.k
        } else {
            0.0
        },
        saturated,
        target: exact.order3_plus,
        matched_model: model(matched.k)?,
    })
}

/// The dielectric's k is searched on [0, K_MAX × this].
const DIELECTRIC_K_RANGE: f64 = 3.0;
