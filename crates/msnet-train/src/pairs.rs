//! Image pairs: what the renderer's boundary model takes from J. With an image model the order ≥ 3 light at a
//! receiver x is J(x) − J(x′), x′ the receiver mirrored about the extrapolated boundary (a plane z_b outside the
//! entry point, `msnet_table::boundary`), and the render's error is that difference's, not J's: on lowfat milk's
//! thick sphere 91–96 % of the networks' squared order-3+ error against the full table's render is in the
//! brightest tenth of the pixels (the lit spot), where the receivers lie within a few mean free paths of the
//! surface and look out of it.
//!
//! The pair loss trains that difference where a render takes it, in a canonical case: a half-space lit by a
//! distant light, seen by a camera ([`fill_half_space_pairs`]). Its z_b comes from the table's own boundary
//! calibration (k, fitted by the precompute stage to an exact simulation), the lateral scale of the sources from
//! the material (one transport mean free path); nothing in it depends on the scene rendered. Each step adds
//! [`PairConfig::count`] pairs' loss Σ aᵢ (ΔNᵢ − ΔTᵢ)² / Dᵢ to the ln-J loss, in its standardised units: ΔN =
//! N(x) − N(x′) with N the network's J, ΔT the same of T, the table's multilinear interpolation, aᵢ the pair's
//! area over its density (its weight in a pixel's sum) and D the network's own difference, held fixed
//! ([`crate::Mlp::pair_loss_and_gradient`]): a pixel's squared error, in units of each pair's light.

use glam::DVec3;
use msnet_table::SourceCoords;
use msnet_table::grid::covers;
use msnet_weights::network::INPUTS;
use rand::RngExt;
use rand_pcg::Pcg64Mcg;

use crate::ChannelData;

/// Pairs per step ([`PairConfig::count`]).
pub const PAIR_COUNT: usize = 256;
/// The fraction of the iterations after which the pair loss is added ([`PairConfig::start`]): 0, from the first
/// step (the clamp of [`crate::Mlp::pair_loss_and_gradient`] keeps the untrained network's pairs from diverging).
/// Starting after the first quarter (ln J alone until then, the first choice) was worse on four seed
/// and table pairs of five: lowfat milk's order-3+ render against the table's, pipeline table seeds 1 / 2 / 3
/// 0.0563 / 0.0299 / 0.0475 from the start against 0.0502 / 0.0480 / 0.0671, the 400 000-photon scene table
/// seeds 1 / 2 0.0402 / 0.0362 against 0.0500 / 0.0691.
pub const PAIR_START: f64 = 0.0;
/// The smallest difference D a pair's error is taken relative to, as a fraction of the network's J at the
/// receiver ([`crate::Mlp::pair_loss_and_gradient`]).
pub const DIFFERENCE_FLOOR: f64 = 0.05;

/// The difference D a pair's error is taken relative to: the network's own, max(N(x) − N(x′),
/// [`DIFFERENCE_FLOOR`] N(x)), from its J at the receiver and at the mirror point.
pub fn difference_scale(n_receiver: f64, n_mirror: f64) -> f64 {
    (n_receiver - n_mirror).max(DIFFERENCE_FLOOR * n_receiver)
}

/// How the pair loss is used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairConfig {
    /// Pairs per step.
    pub count: usize,
    /// The pair loss's weight against the ln-J loss.
    pub weight: f64,
    /// The fraction of the iterations after which it is added.
    pub start: f64,
    /// Per channel, the extrapolation distance z_b = k σt/σt′ (optical units).
    pub z_b: [f64; 3],
    /// Per channel, the lateral scale ℓ of the sources' offsets from the receiver: 1/(1 − α g), one transport
    /// mean free path (optical units).
    pub lateral_scale: [f64; 3],
}

impl PairConfig {
    /// The pair loss of weight `weight` for a material of albedo α and mean cosine g per channel, with the
    /// boundary calibration's k (z_b = k/σt′ in scene units, k/(1 − α g) in optical ones).
    pub fn for_material(weight: f64, k: [f64; 3], albedo: [f64; 3], g: [f64; 3]) -> Self {
        let transport = |c: usize| 1.0 / (1.0 - albedo[c] * g[c]).max(1e-12);
        Self {
            count: PAIR_COUNT,
            weight,
            start: PAIR_START,
            z_b: std::array::from_fn(|c| k[c] * transport(c)),
            lateral_scale: std::array::from_fn(transport),
        }
    }
}

/// One step's pairs: `x` holds the receivers, then their mirror points (`x[i][s]`); per pair the table's
/// difference T(x) − T(x′), the sources' area over the offset's density (the pair's weight in a pixel's sum), and
/// whether the mirror point lies on the grid (outside it J is 0 for the networks as for the table).
#[derive(Debug, Clone, Default)]
pub struct PairBatch {
    pub x: [Vec<f64>; INPUTS],
    pub difference: Vec<f64>,
    pub area: Vec<f64>,
    pub mirror_inside: Vec<bool>,
}

impl PairBatch {
    pub fn len(&self) -> usize {
        self.difference.len()
    }

    pub fn is_empty(&self) -> bool {
        self.difference.is_empty()
    }
}

/// Draw `count` pairs as the camera of a half-space lit by a distant light sees them: the boundary z = 0 (outward
/// normal +z), a source at the origin entering along ω (incidence cosine μᵢ ∝ μ), a receiver at optical depth
/// t μ_c below a point of the surface offset from the source by s (area density ∝ (s² + ℓ²)^{−3/2}, uniform
/// azimuth: [`half_space_pair`]), t exponential (the camera ray's transmittance × σt), and the direction to the
/// camera w (μ_c uniform, azimuth uniform); the mirror point about the plane z = z_b with w mirrored. A lit
/// pixel's light is the mean over the pairs of area / pdf × (J(x) − J(x′)).
pub fn fill_half_space_pairs(
    data: &ChannelData,
    z_b: f64,
    scale: f64,
    count: usize,
    rng: &mut Pcg64Mcg,
    out: &mut PairBatch,
) {
    let g = &data.table.grids[data.channel];
    let (rho_max, z_min, z_max) = (g.rho.max(), g.z.min(), g.z.max());
    let table = data.table;
    let mut a_rows = Vec::with_capacity(count);
    let mut b_rows = Vec::with_capacity(count);
    out.difference.clear();
    out.area.clear();
    out.mirror_inside.clear();
    let mut tries = 0usize;
    while a_rows.len() < count && tries < 64 * count {
        tries += 1;
        let u: [f64; 6] = std::array::from_fn(|_| rng.random::<f64>());
        let pair = half_space_pair(u, z_b, scale);
        let c = pair.receiver;
        if !covers(c.rho, c.z, rho_max, z_min, z_max) {
            continue;
        }
        let t_a = table.lookup(data.channel, c.rho, c.z, c.theta, c.phi);
        if !(t_a > data.floor) {
            continue;
        }
        let m = pair.mirror;
        let inside = covers(m.rho, m.z, rho_max, z_min, z_max);
        let t_b = if inside {
            table.lookup(data.channel, m.rho, m.z, m.theta, m.phi)
        } else {
            0.0
        };
        a_rows.push(data.norm.inputs_f64([c.rho, c.z, c.theta, c.phi]));
        b_rows.push(data.norm.inputs_f64([m.rho, m.z, m.theta, m.phi]));
        out.difference.push(t_a - t_b);
        out.area.push(pair.area_over_pdf);
        out.mirror_inside.push(inside);
    }
    for (i, column) in out.x.iter_mut().enumerate() {
        column.clear();
        column.extend(a_rows.iter().map(|r| r[i]));
        column.extend(b_rows.iter().map(|r| r[i]));
    }
}

/// One pair of [`fill_half_space_pairs`] in the table's coordinates, with the world-frame geometry it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfSpacePair {
    pub receiver: SourceCoords,
    pub mirror: SourceCoords,
    /// The sources' area over the offset's density at this one (2π (s² + ℓ²)^{3/2} / ℓ).
    pub area_over_pdf: f64,
    /// The beam's direction ω, the receiver x (the source at the origin, the boundary z = 0, the medium below)
    /// and the direction to the camera w.
    pub beam: DVec3,
    pub x: DVec3,
    pub w: DVec3,
}

/// The pair of [`fill_half_space_pairs`] drawn from six uniforms `u`: μᵢ = √u₀, the offset s from the density
/// s ℓ / (s² + ℓ²)^{3/2} (by inversion of its distribution 1 − ℓ / √(s² + ℓ²) at u₁) at azimuth 2π u₂, μ_c = u₃
/// at azimuth 2π u₄, and the camera ray's optical length t = −ln(1 − u₅) to the receiver.
///
/// The offsets' density falls as 1/s² where a half-space's diffuse exitance does (1/s³ per area beyond the
/// extrapolation distance, inside the diffusion length): the pairs land where a pixel's light comes from. The
/// earlier density s e^{−s/ℓ} / ℓ² fell off exponentially, and the pairs beyond 9 ℓ (0.1 % of the draws) held
/// 13–36 % of the weight on lowfat milk's pipeline table: about one pair of a step's 256 carried its gradient.
pub fn half_space_pair(u: [f64; 6], z_b: f64, scale: f64) -> HalfSpacePair {
    let tau = std::f64::consts::TAU;
    let mu_i = u[0].sqrt();
    let beam = DVec3::new((1.0 - mu_i * mu_i).max(0.0).sqrt(), 0.0, -mu_i);
    let s = scale * ((1.0 - u[1]).powi(-2) - 1.0).max(0.0).sqrt();
    let azimuth = tau * u[2];
    let mu_c = u[3].max(1e-6);
    let cam_azimuth = tau * u[4];
    let sc = (1.0 - mu_c * mu_c).max(0.0).sqrt();
    let w = DVec3::new(sc * cam_azimuth.cos(), sc * cam_azimuth.sin(), mu_c);
    let t = -(1.0 - u[5]).ln();
    let x = DVec3::new(s * azimuth.cos(), s * azimuth.sin(), 0.0) + w * (-t);
    // The receiver and its direction mirrored about the extrapolated plane z = z_b: the renderer's image source
    // (at 2 z_b n, travelling along ω mirrored) seen from x, by the reflection that maps one onto the other.
    let mirrored = DVec3::new(x.x, x.y, 2.0 * z_b - x.z);
    let w_m = DVec3::new(w.x, w.y, -w.z);
    HalfSpacePair {
        receiver: SourceCoords::new(x, beam, w),
        mirror: SourceCoords::new(mirrored, beam, w_m),
        area_over_pdf: tau * (s * s + scale * scale).powf(1.5) / scale,
        beam,
        x,
        w,
    }
}
