//! The boundary model's calibration on a fresh table (msnet_table::boundary): k, the tilt blend and the incidence
//! scales against an exact simulation of the scene's canonical case, and behind a dielectric boundary the factor
//! on k that the same case with Fresnel's reflection needs.

use std::time::Instant;

use msnet_artifacts::sidecar::{BoundaryCalibrationRecord, DielectricCalibrationRecord};
use msnet_table::boundary::{
    Canonical, DepthProfile, ExtrapolationProfile, INCIDENCE_COSINES, INCIDENCE_K_MAX_REL_STDERR,
    ModelRule, calibrate_dielectric, calibrate_for_table, canonical_model_exitance,
};

use crate::{Args, ProfileArg};

/// Calibrate the image boundary model on the table (msnet_table::boundary), with a progress line; a failure is a
/// warning (the table is still good for the infinite model).
pub(crate) fn calibrate(
    args: &Args,
    table: &msnet_table::Table,
    (albedo, g): ([f64; 3], [f64; 3]),
    cases: [Canonical; 3],
    ior: Option<f64>,
) -> Option<BoundaryCalibrationRecord> {
    if args.calibration_photons == 0 {
        return None;
    }
    let sphere = match cases[0] {
        Canonical::Sphere { .. } => true,
        Canonical::HalfSpace { .. } => false,
    };
    let canonical = if sphere {
        "a sphere of the scene's radius (a mesh: of its mean chord)"
    } else {
        "an index-matched half-space"
    };
    eprintln!(
        "msnet-precompute: calibrating the boundary model: exact simulation of {canonical}, {} photons per channel ...",
        args.calibration_photons
    );
    let start = Instant::now();
    // A seed apart from the table's walks (the module keys its streams apart too).
    let seed = args.seed.wrapping_add(0x5EED);
    let profile = match args.extrapolation_profile {
        ProfileArg::Milne => ExtrapolationProfile::Milne,
        ProfileArg::Constant => ExtrapolationProfile::Constant,
    };
    match calibrate_for_table(
        table,
        albedo,
        g,
        cases,
        (args.calibration_photons, seed),
        profile,
    ) {
        Ok(cal) => {
            let wall = start.elapsed().as_secs_f64();
            let record = BoundaryCalibrationRecord {
                method: if sphere {
                    format!(
                        "k per channel such that the table with the tilted-plane image (z_b = k / sigma_t'), evaluated as the renderer does on a sphere (multilinear lookup), reproduces the exact order >= 3 exitance of a pencil beam entering an index-matched sphere of the scene's radius, for a mesh of radius 3/4 of its mean chord 4V/S ({:.4} / {:.4} / {:.4} mfp) at normal incidence",
                        radius_of(cases[0]),
                        radius_of(cases[1]),
                        radius_of(cases[2])
                    )
                } else {
                    "k per channel such that the image-corrected table (z_b = k / sigma_t'), evaluated as the renderer does (multilinear lookup), reproduces the exact order >= 3 exitance of a pencil beam entering an index-matched half-space at normal incidence".into()
                },
                k: cal.each_ref().map(|c| c.k),
                k_stderr: cal.each_ref().map(|c| c.k_stderr().unwrap_or(0.0)),
                z_b_mfp: cal.each_ref().map(|c| c.z_b),
                saturated: cal.each_ref().map(|c| c.saturated),
                tilt_blend: cal.each_ref().map(|c| c.blend),
                extrapolation_profile: Some(profile.name().to_string()),
                incidence_cosines: Some(INCIDENCE_COSINES.to_vec()),
                incidence_scale: Some(cal.each_ref().map(|c| c.incidence_scale.to_vec())),
                exit_position_error: sphere.then(|| {
                    cal.each_ref()
                        .map(|c| c.position_error.map_or([f64::NAN; 2], |(a, b)| [a, b]))
                }),
                reference_exitance: cal.each_ref().map(|c| c.target),
                reference_stderr: cal
                    .each_ref()
                    .map(|c| c.half_space.as_ref().map_or(0.0, |h| h.order3_plus.stderr)),
                infinite_model_exitance: std::array::from_fn(|c| {
                    canonical_model_exitance(
                        table,
                        c,
                        f64::INFINITY,
                        cases[c],
                        ModelRule::CellAverages,
                        DepthProfile::CONSTANT,
                    )
                    .unwrap_or(f64::NAN)
                }),
                photons: cal[0].half_space.as_ref().map_or(0, |h| h.photons),
                seed,
                wall_time_s: wall,
                dielectric: None,
            };
            println!(
                "msnet-precompute: boundary calibration in {wall:.1} s: k = {:.3} / {:.3} / {:.3} (z_b = {:.3} / {:.3} / {:.3} mfp); exact order >= 3 exitance {:.4} / {:.4} / {:.4}, infinite model {:.3} / {:.3} / {:.3}",
                record.k[0],
                record.k[1],
                record.k[2],
                record.z_b_mfp[0],
                record.z_b_mfp[1],
                record.z_b_mfp[2],
                record.reference_exitance[0],
                record.reference_exitance[1],
                record.reference_exitance[2],
                record.infinite_model_exitance[0],
                record.infinite_model_exitance[1],
                record.infinite_model_exitance[2],
            );
            if let Some(e) = record.exit_position_error {
                println!(
                    "msnet-precompute: sphere calibration: tilt blend {:.3} / {:.3} / {:.3}; exit-position error (RMS of ln model/exact) {:.3} / {:.3} / {:.3}, with the tilted plane alone {:.3} / {:.3} / {:.3}",
                    record.tilt_blend[0],
                    record.tilt_blend[1],
                    record.tilt_blend[2],
                    e[0][0],
                    e[1][0],
                    e[2][0],
                    e[0][1],
                    e[1][1],
                    e[2][1],
                );
            }
            if let Some(scale) = &record.incidence_scale {
                println!(
                    "msnet-precompute: k at incidence cosines {:?} over k: R {:.3?}, G {:.3?}, B {:.3?} (relative stderr of each angle's k: R {:.3?}, G {:.3?}, B {:.3?}; above {INCIDENCE_K_MAX_REL_STDERR} the previous angle's ratio is kept)",
                    INCIDENCE_COSINES,
                    scale[0],
                    scale[1],
                    scale[2],
                    cal[0].incidence_k_rel_stderr,
                    cal[1].incidence_k_rel_stderr,
                    cal[2].incidence_k_rel_stderr
                );
            }
            let mut record = record;
            if let Some(ior) = ior {
                record.dielectric =
                    calibrate_behind_dielectric(args, table, (albedo, g), cases, (&cal, ior), seed);
            }
            Some(record)
        }
        Err(e) => {
            eprintln!(
                "msnet-precompute: warning: boundary calibration failed ({e}); the table is written without it (image boundary models will need --boundary-k)"
            );
            None
        }
    }
}

/// The factor on k behind the scene's dielectric boundary of index `ior`, per channel (module docs of
/// msnet_table::boundary::dielectric); a failure is a warning (the renderer then takes diffusion theory's A(n)).
fn calibrate_behind_dielectric(
    args: &Args,
    table: &msnet_table::Table,
    (albedo, g): ([f64; 3], [f64; 3]),
    cases: [Canonical; 3],
    (matched, ior): (&[msnet_table::boundary::Calibration; 3], f64),
    seed: u64,
) -> Option<DielectricCalibrationRecord> {
    eprintln!(
        "msnet-precompute: calibrating behind the dielectric boundary (index {ior}): the same case with Fresnel's reflection, {} photons per channel ...",
        args.calibration_photons
    );
    let start = Instant::now();
    let mut fits = Vec::with_capacity(3);
    for c in 0..3 {
        match calibrate_dielectric(
            table,
            c,
            (albedo[c], g[c]),
            cases[c],
            &matched[c],
            ior,
            (args.calibration_photons, seed.wrapping_add(7)),
        ) {
            Ok(fit) => fits.push(fit),
            Err(e) => {
                eprintln!(
                    "msnet-precompute: warning: the calibration behind the dielectric boundary failed ({e}); renders take diffusion theory's A(n)"
                );
                return None;
            }
        }
    }
    let record = DielectricCalibrationRecord {
        ior,
        k_scale: std::array::from_fn(|c| fits[c].scale),
        k_scale_stderr: std::array::from_fn(|c| fits[c].scale_stderr),
        saturated: std::array::from_fn(|c| fits[c].saturated),
        reference_exitance: std::array::from_fn(|c| fits[c].target.mean),
        reference_stderr: std::array::from_fn(|c| fits[c].target.stderr),
        matched_model_exitance: std::array::from_fn(|c| fits[c].matched_model),
        diffusion_factor: msnet_medium::fresnel::diffusion_boundary_factor(ior),
        wall_time_s: start.elapsed().as_secs_f64(),
    };
    println!(
        "msnet-precompute: behind the dielectric boundary (index {ior}): k x {:.3} / {:.3} / {:.3} (+- {:.3} / {:.3} / {:.3}; diffusion theory's A(n) = {:.3}); exact order >= 3 exitance {:.4} / {:.4} / {:.4}, the matched k's model {:.4} / {:.4} / {:.4}, in {:.1} s",
        record.k_scale[0],
        record.k_scale[1],
        record.k_scale[2],
        record.k_scale_stderr[0],
        record.k_scale_stderr[1],
        record.k_scale_stderr[2],
        record.diffusion_factor,
        record.reference_exitance[0],
        record.reference_exitance[1],
        record.reference_exitance[2],
        record.matched_model_exitance[0],
        record.matched_model_exitance[1],
        record.matched_model_exitance[2],
        record.wall_time_s
    );
    Some(record)
}

/// The sphere radius of a canonical case (mfp), 0 for the half-space.
fn radius_of(case: Canonical) -> f64 {
    match case {
        Canonical::Sphere { radius } => radius,
        Canonical::HalfSpace { .. } => 0.0,
    }
}
