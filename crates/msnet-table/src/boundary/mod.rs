//! Calibration of the image-source boundary model's extrapolation distance against an exact half-space Monte Carlo.
//!
//! **The model.** The table is an infinite-medium quantity. For a light path entering a bounded medium at the
//! boundary point `p` with direction `ω` (outward normal `n`, `ω·n < 0`) the renderer approximates the order ≥ 3
//! in-scattered radiance by one negative image source:
//!
//! ```text
//! J_bnd(x, w) = max(0, J∞(x; p, ω, w) − J∞(x; p', ω', w)),   p' = p + 2 z_b n,   ω' = ω − 2(ω·n) n,
//! z_b = k / σt',   σt' = 1 − α g   (reduced extinction, optical units)
//! ```
//!
//! where `J∞(x; p, ω, w)` is the table evaluated in the frame of a pencil source at `p` travelling along `ω`, and the
//! receiver direction `w` is the same in both terms. The dimensionless `k` is not known from first principles for
//! this quantity (the diffusion Milne value 0.7104 is for the diffuse fluence, not for order ≥ 3 light of a table),
//! so it is fitted here: [`calibrate_extrapolation`] chooses `k ∈ [0, K_MAX]` so that the model's order ≥ 3
//! reflectance of the canonical problem below equals the exact one.
//!
//! **The sphere.** Where the scene's medium is a sphere, the canonical problem is that sphere (radius in mfp per
//! channel) and the model is the renderer's on it, the tilted-plane image ([`mod@sphere`] has the geometry and the
//! integral and the fit). The tilted plane alone gets the total right with one k but not where the light leaves: on the 1 mm
//! milk sphere it put 9 % too much light near the entry point and 27 % too little at the antipode, and the
//! rendered order ≥ 3 term came out 12 % too bright. [`calibrate_sphere`] therefore fits two constants per
//! channel: the blend b that takes part of the plane's tilt back toward the entry normal, chosen so that the
//! model's exitance over ten equal-area bins of the exit point matches the exact one's best, and k so that the
//! totals agree exactly (at normal incidence).
//!
//! **Beyond normal incidence and a constant z_b.** The model the renderer uses by default and that these fits are
//! for has three more parts: each beam is cut where it leaves the medium (the cut first flight; exact by
//! memorylessness, [`NEGLIGIBLE_SURVIVAL`]); z_b follows the exact Milne depth profile in the receiver's depth
//! ([`mod@milne`], [`ExtrapolationProfile`]); and k is carried to oblique beams by the ratio k(μᵢ)/k fitted on the
//! same canonical case at five incidence angles ([`mod@oblique`], [`incidence_scales`]).
//!
//! **The canonical problem.** A unit-power pencil beam enters an index-matched half-space `z > 0` at the origin
//! along `+z` (normal incidence; no Fresnel reflection, a photon that crosses `z = 0` is gone).
//! [`half_space_exitance`] computes, by an exact analog Monte Carlo, the power that leaves through `z = 0` after
//! exactly 1, 2 and ≥ 3 scatterings: the walk is that of [`mod@crate::precompute`] (free flights of mean 1, HG
//! directions, weight α per scattering, the same Russian roulette and kill radius), with a tally at the surface
//! instead of the collision estimator. With a kill radius `r` (given when a scene bounds the medium) a photon whose
//! collision lies farther than `r` from the entry point is dropped there, as the table's walks are. Errors are batch
//! means over [`BATCHES`] batches; the result is the same for any thread count.
//!
//! **The model's reflectance** ([`image_model_exitance`]). For the real source the frame's `z` axis points into the
//! medium, so a receiver at table coordinates `(ρ, z, θ, φ)` with `z > 0` lies at depth `d = z` and its light
//! travels towards the surface when `μ = −cos θ > 0`. Light scattered at `x` into `w` reaches the surface after the
//! path length `s = d/μ` unattenuated with probability `e^{−d/μ}`, so the radiance leaving the surface at `A` along
//! `w` is `L(A, w) = ∫₀^∞ J(A − s w, w) e^{−s} ds` and the exitance is
//!
//! ```text
//! R3_model = ∫_surface dA ∫_{μ>0} L(A, w) μ dω = ∫_{d>0} dV ∫_{μ>0} dω J_bnd(x, w) e^{−d/μ}
//! ```
//!
//! (the ray tube `μ dA ds` is the volume element `dV`). For the image source the frame's `z` axis is `ω' = n`, out of
//! the medium: the same receiver sits at the image's axial coordinate `z' = −(d + 2 z_b)`, at the same `ρ`, with
//! `θ' = π − θ` (so `μ = cos θ'`) and the same folded `φ` (the image frame's `e_φ` is reversed, and `φ` and `−φ` are
//! one cell). With `dV = 2πρ dρ dd` and `dω = dμ dφ` over `φ ∈ [0, 2π)`, i.e. `2 dμ dφ` over the folded `[0, π]`,
//!
//! ```text
//! R3_model = Σ ∫ 2πρ dρ ∫ dd ∫ dμ ∫ 2 dφ  max(0, J(ρ, d, π − acos μ, φ) − J(ρ, −d − 2 z_b, acos μ, φ)) e^{−d/μ}.
//! ```
//!
//! `J` is taken as its cell averages (piecewise constant, the table's own definition of its values). The clamp acts
//! per point, so the `(d, μ)` axes are split at every edge of *both* terms (the real cells' edges in `d` and
//! `μ = −cos θ`, and the image cells' edges mapped through `d = −z' − 2 z_b` and `μ = cos θ'`). On each piece both
//! terms are constant and the clamp is exact; the remaining weight is integrated analytically:
//!
//! ```text
//! ∫_{μ0}^{μ1} ∫_{d0}^{d1} e^{−d/μ} dd dμ = F(d0, μ1) − F(d0, μ0) − F(d1, μ1) + F(d1, μ0),
//! F(a, μ) = ∫₀^μ m e^{−a/m} dm = μ² E₃(a/μ),   F(0, μ) = μ²/2,   F(a, 0) = 0,
//! ```
//!
//! with the exponential integral `E₃` ([`exponential_integral`]), so the quadratic warp of the grid (tiny cells at
//! `z = 0`, large ones far out) costs no accuracy. The `ρ` and `φ` cells are shared by both terms.
//!
//! **The renderer's rule.** The renderer interpolates the table multilinearly where the above sums cell averages:
//! the two differ by the table's interpolation error, which is largest near the source, where the default grid's
//! cells are a fair fraction of z_b (for wholemilk's 234 mfp extent the first z cells are 0.15 and 0.44 mfp
//! thick). Measured on wholemilk, k moved by −0.011 to −0.036 with the lookup rule. So [`calibrate_for_table`]
//! fits k with [`lookup_model_exitance`], the same integral with J from [`Table::lookup`] by Gauss quadrature; the
//! exact cell-average integral stays as the tested reference of the integral's structure.
//!
//! **Limits.** k moved by ±0.015 between four grid resolutions, against ±0.001 from the half-space Monte Carlo:
//! the table, not this Monte Carlo, limits k. The table's walks score the
//! collision that first lies beyond the kill radius before they end; this Monte Carlo drops the photon there,
//! so light scattered once in a ~1 mfp shell at r is in the table's J but not in the target (negligible for
//! r ≫ 1). The calibration matches one number, the
//! hemispherical order ≥ 3 reflectance at normal incidence; it says nothing of the angular or spatial distribution
//! of the reflected light, of oblique incidence, or of curved boundaries (a scene's medium is matched only through
//! the kill radius). Its uncertainty has two parts: the half-space Monte Carlo's, reported here (`k`'s standard error
//! is the target's over the slope `dR3/dk`), and the table's noise, which this module does not propagate (cells are
//! correlated through shared photons, and the table stores no covariances). α = 1 needs a kill radius, as in
//! [`mod@crate::precompute`].

use msnet_medium::CHANNELS;

use crate::precompute::BATCHES;
use crate::table::Table;

/// Upper end of the searched range of `k` (z_b = k/σt'). The diffusion Milne value is 0.7104.
pub const K_MAX: f64 = 4.0;
/// Below this fraction of a beam surviving its chord, a model that cuts the beam at the medium's exit (the
/// renderer's default first flight; [`SphereQuadrature`]) leaves the cut out: the cut removes the photons that
/// would first collide beyond the exit, this fraction of the source's power (chords beyond 9.2 mfp).
pub const NEGLIGIBLE_SURVIVAL: f64 = 1e-4;
/// Bins of the exit cosine μ ∈ [0, 1] (uniform in μ) for the order ≥ 3 reflectance.
pub const EXIT_COSINE_BINS: usize = 10;
/// Key of the half-space walks' random streams, apart from the table's (which use the g-group index 0..3).
const HALF_SPACE_STREAM: u64 = 1 << 32;
/// The bisection stops when the bracket on k is this narrow.
const K_TOLERANCE: f64 = 1e-9;
/// Half-width of the secant for dR3/dk: wide enough to step over the kinks of the piecewise-constant cells.
const SLOPE_STEP: f64 = 0.05;

/// A Monte Carlo mean with its standard error (from the spread of the batch means).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Estimate {
    pub mean: f64,
    pub stderr: f64,
}

impl Estimate {
    /// stderr / |mean|, or 0 for a zero mean with zero error.
    pub fn relative_stderr(&self) -> f64 {
        if self.mean != 0.0 {
            self.stderr / self.mean.abs()
        } else if self.stderr == 0.0 {
            0.0
        } else {
            f64::INFINITY
        }
    }
}

/// What leaves the half-space, as fractions of the incident power.
#[derive(Debug, Clone, PartialEq)]
pub struct ExitanceEstimate {
    /// Reflectance after exactly one scattering.
    pub order1: Estimate,
    /// After exactly two.
    pub order2: Estimate,
    /// After three or more: the target of the calibration.
    pub order3_plus: Estimate,
    /// All orders.
    pub total: Estimate,
    /// Absorbed weight, Σ (1 − α) w over the scatterings.
    pub absorbed: Estimate,
    /// Weight dropped beyond the kill radius (or cut after [`crate::precompute::MAX_SCATTERINGS`]).
    pub dropped: Estimate,
    /// total + absorbed + dropped: 1 in expectation (Russian roulette conserves it only on average).
    pub balance: Estimate,
    /// `order3_plus` split over [`EXIT_COSINE_BINS`] equal bins of the exit cosine μ (fractions of the incident
    /// power, summing to `order3_plus.mean`).
    pub order3_plus_by_cosine: [f64; EXIT_COSINE_BINS],
    /// The sphere only (zeros for the half-space): `order3_plus` split over the [`EXIT_POSITION_BINS`] equal-area
    /// bins of the exit point's angle from the entry pole.
    pub order3_plus_by_position: [f64; EXIT_POSITION_BINS],
    /// The standard errors of `order3_plus_by_position`.
    pub order3_plus_by_position_stderr: [f64; EXIT_POSITION_BINS],
    /// Photons used (rounded up to a multiple of [`BATCHES`]).
    pub photons: u64,
    pub scattering_events: u64,
}

/// Why the half-space Monte Carlo cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HalfSpaceError {
    #[error("albedo = {0} is outside [0, 1]")]
    AlbedoOutOfRange(f64),
    #[error(
        "albedo = {0}: with no absorption and no kill radius the walks are not bounded (the table refuses this case too); give a kill radius or an albedo below 1"
    )]
    NoAbsorption(f64),
    #[error("g = {0} is outside (-1, 1)")]
    AsymmetryOutOfRange(f64),
    #[error("kill radius {0} mfp must be positive (or absent)")]
    InvalidKillRadius(f64),
    #[error("photons must be at least {BATCHES}")]
    TooFewPhotons,
    #[error("sphere radius {0} mfp must be positive and finite")]
    InvalidSphereRadius(f64),
    #[error("incidence cosine {0} must be in (0, 1]")]
    InvalidIncidence(f64),
    #[error("index of refraction {0} must be positive and finite")]
    InvalidIor(f64),
}

/// The canonical problem a channel's k is calibrated on: a pencil beam at normal incidence into an index-matched
/// half-space (with the table's kill radius, mfp) or into a sphere of the scene's radius (mfp).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Canonical {
    HalfSpace { kill_radius: Option<f64> },
    Sphere { radius: f64 },
}

/// Why the model cannot be evaluated or calibrated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    #[error("channel {0} is outside 0..{CHANNELS}")]
    ChannelOutOfRange(usize),
    #[error("extrapolation distance z_b = {0} must be >= 0 (or +inf: no image)")]
    InvalidExtrapolation(f64),
    #[error("channel {channel}: albedo {albedo} outside [0, 1] or g {g} outside (-1, 1)")]
    InvalidMedium { channel: usize, albedo: f64, g: f64 },
    #[error("channel {channel}: target reflectance {target} must be finite and >= 0")]
    InvalidTarget { channel: usize, target: f64 },
    #[error(
        "channel {channel}: target order >= 3 reflectance {target} is below what the model gives with k = 0 ({lowest}): even an image source on the surface subtracts too little"
    )]
    TargetBelowRange {
        channel: usize,
        target: f64,
        lowest: f64,
    },
    #[error(
        "channel {channel}: target order >= 3 reflectance {target} is above what the model gives with k = {K_MAX} ({highest}): even that image subtracts too much"
    )]
    TargetAboveRange {
        channel: usize,
        target: f64,
        highest: f64,
    },
    #[error(
        "channel {channel}: the model's reflectance does not depend on k ({value} for every k in [0, {K_MAX}]): an empty table channel?"
    )]
    Insensitive { channel: usize, value: f64 },
    #[error("channel {channel}: the model's reflectance is not finite (a non-finite table value?)")]
    NotFinite { channel: usize },
    #[error("channel {channel}: {source}")]
    HalfSpace {
        channel: usize,
        #[source]
        source: HalfSpaceError,
    },
}

/// A calibrated extrapolation distance for one channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The dimensionless constant: z_b = k / σt'.
    pub k: f64,
    /// The extrapolation distance in mfp.
    pub z_b: f64,
    /// σt' = 1 − α g (optical units).
    pub reduced_extinction: f64,
    /// The exact order ≥ 3 reflectance matched.
    pub target: f64,
    /// The model's reflectance at `k`.
    pub model: f64,
    /// model − target.
    pub residual: f64,
    /// dR3_model/dk at `k`: the secant over k ± 0.05 (clipped to [0, K_MAX]).
    pub slope: f64,
    /// The exact estimate of the canonical problem (half-space or sphere) the target came from, where this
    /// module computed it ([`calibrate_for_table`]).
    pub half_space: Option<ExitanceEstimate>,
    /// k was pinned at an end of [0, K_MAX]: the target lies outside what the model reaches.
    pub saturated: bool,
    /// The tilt blend of the mirror plane ([`blended_plane_normal`]): 0 except where the sphere's calibration
    /// fitted it.
    pub blend: f64,
    /// The sphere's calibration: the light-weighted RMS of ln(model / exact) over the exit-position bins, at the
    /// chosen (k, blend), and what it was with blend 0 (the tilted plane alone, k refitted to the total).
    pub position_error: Option<(f64, f64)>,
    /// How the image's distance depends on the receiver's depth in the model k was fitted for.
    pub profile: ExtrapolationProfile,
    /// k(μᵢ)/k per [`INCIDENCE_COSINES`]: the k that matches the canonical case at each incidence, over k
    /// ([`incidence_scales`]; ones where not fitted).
    pub incidence_scale: [f64; INCIDENCE_COSINES.len()],
    /// The relative standard error of each angle's k (NaN where not fitted; [`IncidenceFit`]).
    pub incidence_k_rel_stderr: [f64; INCIDENCE_COSINES.len()],
}

impl Calibration {
    /// The standard error of `k` from the target's Monte Carlo error (target stderr / slope), where known.
    /// The table's own noise is not included.
    pub fn k_stderr(&self) -> Option<f64> {
        let h = self.half_space.as_ref()?;
        (self.slope > 0.0).then(|| h.order3_plus.stderr / self.slope)
    }
}

mod dielectric;
mod half_space;
mod milne;
mod model;
mod oblique;
mod sphere;

pub use dielectric::{DielectricFit, calibrate_dielectric};
pub use half_space::{
    canonical_exitance, canonical_exitance_at, canonical_exitance_through, half_space_exitance,
    sphere_exitance,
};
pub use milne::{DepthProfile, ExtrapolationProfile, HOPF_INFINITY, HOPF_TABLE, hopf};
pub use model::{
    LOOKUP_POINTS, ModelRule, exponential_integral, exponential_weight, image_model_exitance,
    lookup_model_exitance, lookup_model_exitance_at, lookup_model_exitance_through,
    lookup_model_exitance_with, model_exitance,
};
pub use oblique::{
    INCIDENCE_COSINES, INCIDENCE_K_MAX_REL_STDERR, OBLIQUE_MODEL_SAMPLES, ObliqueModel,
    incidence_scale, incidence_scales,
};
pub use sphere::{
    BLEND_GAIN, BLEND_MAX, EXIT_POSITION_BINS, SPHERE_QUADRATURE, SphereQuadrature,
    blended_plane_normal, calibrate_sphere, exit_position_bin, mirror, sphere_model_exitance,
    sphere_model_exitance_by_position, tilted_plane_normal,
};

// ---------------------------------------------------------------------------------------------------------------
// Calibration
// ---------------------------------------------------------------------------------------------------------------

/// Find `k ∈ [0, K_MAX]` (z_b = k/σt', σt' = 1 − α g) for which [`image_model_exitance`] of channel `c` equals
/// `target`, the exact order ≥ 3 reflectance (e.g. `half_space_exitance(..).order3_plus.mean`), by bisection.
/// The model's reflectance grows with `k` (a farther image subtracts less); a target outside its range on
/// [0, K_MAX] is a typed error that says which end.
pub fn calibrate_extrapolation(
    table: &Table,
    c: usize,
    albedo: f64,
    g: f64,
    target: f64,
    rule: ModelRule,
) -> Result<Calibration, CalibrationError> {
    calibrate_with(c, albedo, g, target, |z_b| {
        model_exitance(table, c, z_b, rule)
    })
}

/// [`calibrate_extrapolation`] for the canonical problem `case`: the half-space with `rule`, or the sphere with
/// its tilted-image lookup model ([`sphere_model_exitance`]).
pub fn calibrate_canonical(
    table: &Table,
    c: usize,
    (albedo, g): (f64, f64),
    case: Canonical,
    target: f64,
    rule: ModelRule,
) -> Result<Calibration, CalibrationError> {
    match case {
        Canonical::HalfSpace { .. } => calibrate_extrapolation(table, c, albedo, g, target, rule),
        Canonical::Sphere { radius } => calibrate_with(c, albedo, g, target, |z_b| {
            sphere_model_exitance(table, c, z_b, radius, DepthProfile::CONSTANT)
        }),
    }
}

/// The bisection of [`calibrate_extrapolation`] on any model reflectance `model_of(z_b)`.
fn calibrate_with(
    c: usize,
    albedo: f64,
    g: f64,
    target: f64,
    model_of: impl Fn(f64) -> Result<f64, CalibrationError>,
) -> Result<Calibration, CalibrationError> {
    calibrate_within(c, (albedo, g), target, K_TOLERANCE, model_of)
}

/// [`calibrate_with`] bisecting k to the width `tolerance`.
fn calibrate_within(
    c: usize,
    (albedo, g): (f64, f64),
    target: f64,
    tolerance: f64,
    model_of: impl Fn(f64) -> Result<f64, CalibrationError>,
) -> Result<Calibration, CalibrationError> {
    if c >= CHANNELS {
        return Err(CalibrationError::ChannelOutOfRange(c));
    }
    if !((0.0..=1.0).contains(&albedo) && g.is_finite() && g.abs() < 1.0) {
        return Err(CalibrationError::InvalidMedium {
            channel: c,
            albedo,
            g,
        });
    }
    if !(target.is_finite() && target >= 0.0) {
        return Err(CalibrationError::InvalidTarget { channel: c, target });
    }
    // σt' = 1 − α g ∈ (0, 2) for α ∈ [0, 1], |g| < 1.
    let reduced_extinction = 1.0 - albedo * g;
    let model = |k: f64| -> Result<f64, CalibrationError> {
        let value = model_of(k / reduced_extinction)?;
        if value.is_finite() {
            Ok(value)
        } else {
            Err(CalibrationError::NotFinite { channel: c })
        }
    };
    let (mut k_lo, mut k_hi) = (0.0, K_MAX);
    let (lowest, highest) = (model(k_lo)?, model(k_hi)?);
    if highest <= lowest {
        return Err(CalibrationError::Insensitive {
            channel: c,
            value: lowest,
        });
    }
    if target < lowest {
        return Err(CalibrationError::TargetBelowRange {
            channel: c,
            target,
            lowest,
        });
    }
    if target > highest {
        return Err(CalibrationError::TargetAboveRange {
            channel: c,
            target,
            highest,
        });
    }
    // Bisection keeping model(k_lo) <= target <= model(k_hi) (which survives noise-induced non-monotonicity).
    while k_hi - k_lo > tolerance {
        let mid = 0.5 * (k_lo + k_hi);
        if model(mid)? < target {
            k_lo = mid;
        } else {
            k_hi = mid;
        }
    }
    let k = 0.5 * (k_lo + k_hi);
    let value = model(k)?;
    let (a, b) = ((k - SLOPE_STEP).max(0.0), (k + SLOPE_STEP).min(K_MAX));
    let slope = (model(b)? - model(a)?) / (b - a);
    Ok(Calibration {
        k,
        z_b: k / reduced_extinction,
        reduced_extinction,
        target,
        model: value,
        residual: value - target,
        slope,
        half_space: None,
        saturated: false,
        blend: 0.0,
        position_error: None,
        profile: ExtrapolationProfile::Constant,
        incidence_scale: [1.0; INCIDENCE_COSINES.len()],
        incidence_k_rel_stderr: [f64::NAN; INCIDENCE_COSINES.len()],
    })
}

/// The model reflectance of channel `c` for the canonical problem `case` at extrapolation distance `z_b`, the
/// image's distance following `depth` (the half-space's [`ModelRule::CellAverages`] is the constant profile's
/// closed form and ignores it).
pub fn canonical_model_exitance(
    table: &Table,
    c: usize,
    z_b: f64,
    case: Canonical,
    rule: ModelRule,
    depth: DepthProfile,
) -> Result<f64, CalibrationError> {
    match (case, rule) {
        (Canonical::HalfSpace { .. }, ModelRule::Lookup) => {
            lookup_model_exitance_at(table, c, z_b, depth)
        }
        (Canonical::HalfSpace { .. }, _) => model_exitance(table, c, z_b, rule),
        (Canonical::Sphere { radius }, _) => sphere_model_exitance(table, c, z_b, radius, depth),
    }
}

/// The calibration pinned at the end `k` of the range, for a target outside it.
fn saturated(
    table: &Table,
    (c, albedo, g): (usize, f64, f64),
    (case, depth): (Canonical, DepthProfile),
    target: f64,
    k: f64,
) -> Result<Calibration, CalibrationError> {
    let reduced_extinction = 1.0 - albedo * g;
    let model = canonical_model_exitance(
        table,
        c,
        k / reduced_extinction,
        case,
        ModelRule::Lookup,
        depth,
    )?;
    Ok(Calibration {
        k,
        z_b: k / reduced_extinction,
        reduced_extinction,
        target,
        model,
        residual: model - target,
        slope: 0.0,
        half_space: None,
        saturated: true,
        blend: 0.0,
        position_error: None,
        profile: depth.profile,
        incidence_scale: [1.0; INCIDENCE_COSINES.len()],
        incidence_k_rel_stderr: [f64::NAN; INCIDENCE_COSINES.len()],
    })
}

/// Both steps for every channel (a target outside the model's range pins k at the nearer end, `saturated`): the
/// exact order ≥ 3 reflectance of channel c's canonical problem `cases[c]` (the half-space with its kill radius, or
/// the scene's sphere) for (α_c, g_c) with `photons` photons ([`canonical_exitance`]), then the bisection on
/// `table`'s channel c with the renderer's evaluation rule ([`ModelRule::Lookup`] on the half-space, the
/// tilted-image lookup on the sphere: the k the renderer uses is fitted with the J and the images it sees).
/// Channels with the same inputs share one Monte Carlo run; all channels use the same `seed` (common random
/// numbers across channels).
pub fn calibrate_for_table(
    table: &Table,
    albedo: [f64; CHANNELS],
    g: [f64; CHANNELS],
    cases: [Canonical; CHANNELS],
    (photons, seed): (u64, u64),
    profile: ExtrapolationProfile,
) -> Result<[Calibration; CHANNELS], CalibrationError> {
    let mut estimates: Vec<ExitanceEstimate> = Vec::with_capacity(CHANNELS);
    let mut out = Vec::with_capacity(CHANNELS);
    for c in 0..CHANNELS {
        let same = (0..c).find(|&o| albedo[o] == albedo[c] && g[o] == g[c] && cases[o] == cases[c]);
        let estimate = match same {
            Some(o) => estimates[o].clone(),
            None => canonical_exitance(albedo[c], g[c], cases[c], photons, seed)
                .map_err(|source| CalibrationError::HalfSpace { channel: c, source })?,
        };
        let target = estimate.order3_plus.mean;
        let depth = DepthProfile {
            profile,
            reduced_extinction: 1.0 - albedo[c] * g[c],
        };
        let fitted = match cases[c] {
            Canonical::Sphere { radius } => {
                calibrate_sphere(table, c, (albedo[c], g[c]), radius, &estimate, profile)
            }
            Canonical::HalfSpace { .. } => calibrate_with(c, albedo[c], g[c], target, |z_b| {
                lookup_model_exitance_at(table, c, z_b, depth)
            }),
        };
        let mut calibration = match fitted {
            // A target beyond what any k reaches: the nearest end is the best k (k = K_MAX is an image so far
            // that it hardly subtracts: optically thin media, where order ≥ 3 barely sees the boundary).
            Err(CalibrationError::TargetAboveRange { .. }) => saturated(
                table,
                (c, albedo[c], g[c]),
                (cases[c], depth),
                target,
                K_MAX,
            )?,
            Err(CalibrationError::TargetBelowRange { .. }) => {
                saturated(table, (c, albedo[c], g[c]), (cases[c], depth), target, 0.0)?
            }
            other => other?,
        };
        calibration.half_space = Some(estimate.clone());
        calibration.profile = profile;
        if !calibration.saturated {
            let fit = incidence_scales(
                table,
                c,
                (albedo[c], g[c]),
                cases[c],
                (calibration.blend, depth),
                (photons, seed.wrapping_add(1)),
            )?;
            calibration.incidence_scale = fit.scale;
            calibration.incidence_k_rel_stderr = fit.k_rel_stderr;
        }
        estimates.push(estimate);
        out.push(calibration);
    }
    out.try_into()
        .map_err(|_| CalibrationError::ChannelOutOfRange(CHANNELS))
}
