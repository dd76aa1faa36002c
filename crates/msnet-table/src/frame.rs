//! The source-frame map of DESIGN.md §2, written once: a receiver point and direction, relative to a pencil source
//! (position, direction of travel), become the table's coordinates (ρ, z, θ, φ). The precompute stage bins its
//! collisions with it, the scattering kernel folds its directions with [`folded_angles`], and the renderer turns
//! every order ≥ 3 query into table coordinates with [`SourceCoords::with_fast_angles`] (the same map with a
//! polynomial arctangent, within 1e-9 rad).

use glam::DVec3;

/// Below this radial distance (in the units of `rel`) the receiver is on the axis: the local frame is undefined
/// there, the field does not depend on φ, and φ = 0 is used.
pub const ON_AXIS: f64 = 1e-12;

/// A receiver in the table's coordinates: radial distance ρ ≥ 0, axial z, and the receiver direction's polar angle
/// θ ∈ [0, π] from the source direction and azimuth φ ∈ [0, π] from the meridian plane (folded: φ and −φ are equal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SourceCoords {
    pub rho: f64,
    pub z: f64,
    pub theta: f64,
    pub phi: f64,
}

impl SourceCoords {
    /// The coordinates of a receiver at offset `rel` from the source with direction `w` (unit), for a source
    /// travelling along `axis` (unit). The local frame is (e_ρ, e_φ, e_z) = (radial/ρ, axis × e_ρ, axis).
    #[inline]
    pub fn new(rel: DVec3, axis: DVec3, w: DVec3) -> Self {
        Self::with_angles(rel, axis, w, folded_angles)
    }

    /// [`SourceCoords::new`] with the angles from [`fast_folded_angles`] (a polynomial arctangent without
    /// branches, within 1e-9 rad of libm's acos and atan2) instead of [`folded_angles`]: for the renderer's
    /// queries, where a table cell spans ~0.1 rad and the networks' float32 inputs resolve 1e-7 rad at best.
    #[inline]
    pub fn with_fast_angles(rel: DVec3, axis: DVec3, w: DVec3) -> Self {
        Self::with_angles(rel, axis, w, fast_folded_angles)
    }

    #[inline(always)]
    fn with_angles(
        rel: DVec3,
        axis: DVec3,
        w: DVec3,
        angles: impl Fn(f64, f64, f64) -> (f64, f64),
    ) -> Self {
        let z = rel.dot(axis);
        let radial = rel - axis * z;
        let rho = radial.length();
        let cos_t = w.dot(axis);
        let (w_rho, w_phi) = if rho > ON_AXIS {
            let e_rho = radial / rho;
            (w.dot(e_rho), w.dot(axis.cross(e_rho)))
        } else {
            (1.0, 0.0)
        };
        let (theta, phi) = angles(w_rho, w_phi, cos_t);
        Self { rho, z, theta, phi }
    }
}

/// (θ, φ) of a direction from its components along (e_ρ, e_φ, e_z): θ = acos(w_z) (clamped against rounding),
/// φ = |atan2(w_φ, w_ρ)| folded into [0, π]. The components along e_ρ and e_φ need only be proportional to the
/// true ones (atan2 is scale-free).
#[inline]
pub fn folded_angles(w_rho: f64, w_phi: f64, w_z: f64) -> (f64, f64) {
    (w_z.clamp(-1.0, 1.0).acos(), w_phi.atan2(w_rho).abs())
}

/// [`folded_angles`] from one polynomial arctangent ([`atan2_upper`]): θ = atan2(√((1 − w_z)(1 + w_z)), w_z),
/// φ = atan2(|w_φ|, w_ρ). Within 1e-9 rad of [`folded_angles`] (the tests below).
#[inline]
pub fn fast_folded_angles(w_rho: f64, w_phi: f64, w_z: f64) -> (f64, f64) {
    let c = w_z.clamp(-1.0, 1.0);
    (
        atan2_upper(((1.0 - c) * (1.0 + c)).sqrt(), c),
        atan2_upper(w_phi.abs(), w_rho),
    )
}

/// atan2(y, x) ∈ [0, π] for y ≥ 0 (0 at the origin): the octant reduction to t = min / max ∈ [0, 1] and
/// atan t ≈ t P(t²), P of degree 9 fitted minimax on [0, 1] (error 9e-10 rad), no branch but selects.
#[inline]
#[allow(clippy::excessive_precision)] // minimax coefficients, written as they were fitted
fn atan2_upper(y: f64, x: f64) -> f64 {
    const P: [f64; 10] = [
        0.99999998056218,
        -0.33333180389539635,
        0.19996437061042058,
        -0.1424722486649286,
        0.10878020289500881,
        -0.08213790280792539,
        0.05502857445289028,
        -0.028491239416414432,
        0.009567587051826589,
        -0.0015093582862372073,
    ];
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    let t = if hi > 0.0 { lo / hi } else { 0.0 };
    let s = t * t;
    let mut p = P[9];
    for &c in P[..9].iter().rev() {
        // Not mul_add: on the baseline x86-64 target that is a library call.
        p = p * s + c;
    }
    let a = t * p;
    let a = if ay > ax {
        std::f64::consts::FRAC_PI_2 - a
    } else {
        a
    };
    if x < 0.0 { std::f64::consts::PI - a } else { a }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn canonical_frame_values() {
        // Source along +z at the origin; receiver at (2, 0, 3) looking along +y: θ = π/2, φ = π/2.
        let c = SourceCoords::new(DVec3::new(2.0, 0.0, 3.0), DVec3::Z, DVec3::Y);
        assert!((c.rho - 2.0).abs() < 1e-15 && (c.z - 3.0).abs() < 1e-15);
        assert!((c.theta - PI / 2.0).abs() < 1e-15 && (c.phi - PI / 2.0).abs() < 1e-15);
        // Looking outward along e_ρ: φ = 0; inward: φ = π; mirror (−e_φ): the same φ as +e_φ.
        assert_eq!(
            SourceCoords::new(DVec3::new(2.0, 0.0, 0.0), DVec3::Z, DVec3::X).phi,
            0.0
        );
        let inward = SourceCoords::new(DVec3::new(2.0, 0.0, 0.0), DVec3::Z, -DVec3::X).phi;
        assert!((inward - PI).abs() < 1e-15);
        let w = DVec3::new(0.3, -0.4, 0.5).normalize();
        let m = DVec3::new(0.3, 0.4, 0.5).normalize();
        let rel = DVec3::new(1.0, 0.0, -1.0);
        assert_eq!(
            SourceCoords::new(rel, DVec3::Z, w).phi,
            SourceCoords::new(rel, DVec3::Z, m).phi
        );
        // On the axis: φ = 0 whatever the direction, θ from the axis.
        let on = SourceCoords::new(DVec3::new(0.0, 0.0, -2.0), DVec3::Z, -DVec3::Z);
        assert_eq!((on.rho, on.phi), (0.0, 0.0));
        assert!((on.theta - PI).abs() < 1e-15);
    }

    #[test]
    fn fast_angles_match_libm_within_1e_9_rad() {
        // Every octant, the axes, both poles, the origin, and random directions.
        let mut worst: f64 = 0.0;
        let mut check = |w_rho: f64, w_phi: f64, w_z: f64| {
            let (t, p) = folded_angles(w_rho, w_phi, w_z);
            let (ft, fp) = fast_folded_angles(w_rho, w_phi, w_z);
            assert!(
                (0.0..=PI).contains(&ft) && (0.0..=PI).contains(&fp),
                "{ft} {fp}"
            );
            worst = worst.max((t - ft).abs()).max((p - fp).abs());
        };
        for (a, b) in [
            (0.0, 0.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (0.0, 1.0),
            (0.0, -1.0),
            (1.0, 1.0),
            (-1.0, -1.0),
        ] {
            for w_z in [-1.0, -0.5, 0.0, 0.5, 1.0, 1.0 - 1e-15, -1.0 + 1e-15] {
                check(a, b, w_z);
            }
        }
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut uniform = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200_000 {
            let (z, a) = (2.0 * uniform() - 1.0, 2.0 * PI * uniform());
            let s = (1.0 - z * z).sqrt();
            check(s * a.cos(), s * a.sin(), z);
        }
        assert!(worst < 1e-9, "worst {worst:e} rad");
    }

    #[test]
    fn fast_coords_match_the_exact_map() {
        let (rel, axis, w) = (
            DVec3::new(0.7, -1.3, 2.1),
            DVec3::new(0.2, 0.9, -0.3).normalize(),
            DVec3::new(-0.6, 0.1, 0.8).normalize(),
        );
        let (a, b) = (
            SourceCoords::new(rel, axis, w),
            SourceCoords::with_fast_angles(rel, axis, w),
        );
        assert_eq!((a.rho, a.z), (b.rho, b.z));
        assert!((a.theta - b.theta).abs() < 1e-9 && (a.phi - b.phi).abs() < 1e-9);
        let on = SourceCoords::with_fast_angles(DVec3::new(0.0, 0.0, -2.0), DVec3::Z, -DVec3::Z);
        assert_eq!((on.rho, on.phi), (0.0, 0.0));
        assert!((on.theta - PI).abs() < 1e-15);
    }

    #[test]
    fn invariant_under_rotation_of_the_whole_configuration() {
        let rot = glam::DQuat::from_axis_angle(DVec3::new(1.0, 2.0, -0.5).normalize(), 1.1);
        let (rel, axis, w) = (
            DVec3::new(0.7, -1.3, 2.1),
            DVec3::new(0.2, 0.9, -0.3).normalize(),
            DVec3::new(-0.6, 0.1, 0.8).normalize(),
        );
        let a = SourceCoords::new(rel, axis, w);
        let b = SourceCoords::new(rot * rel, rot * axis, rot * w);
        for (x, y) in [
            (a.rho, b.rho),
            (a.z, b.z),
            (a.theta, b.theta),
            (a.phi, b.phi),
        ] {
            assert!((x - y).abs() < 1e-12, "{x} vs {y}");
        }
        assert!((a.rho.hypot(a.z) - rel.length()).abs() < 1e-12);
    }
}
