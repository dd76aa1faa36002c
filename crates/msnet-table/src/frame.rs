//! The source-frame map of DESIGN.md §2, written once: a receiver point and direction, relative to a pencil source
//! (position, direction of travel), become the table's coordinates (ρ, z, θ, φ). The precompute stage bins its
//! collisions with it, the scattering kernel folds its directions with [`folded_angles`], and the renderer turns
//! every order ≥ 3 query into table coordinates with [`SourceCoords::new`].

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
        let (theta, phi) = folded_angles(w_rho, w_phi, cos_t);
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
