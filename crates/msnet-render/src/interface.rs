//! The boundary as a smooth dielectric interface (`"interface": {"dielectric": n}`): Fresnel's reflectance of
//! unpolarised light, total internal reflection included, and the mirror and refracted directions. Radiance is
//! carried across unscaled by n²: every path the renderer follows starts and ends outside, where the factors
//! cancel.

use glam::DVec3;

/// Fresnel's reflectance for light arriving at cos θᵢ (≥ 0) from the normal onto a medium of relative index
/// `eta` (transmitted side over incident side): 1 beyond the critical angle.
pub fn fresnel_reflectance(cos_i: f64, eta: f64) -> f64 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin_t2 = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin_t2 >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin_t2).sqrt();
    let parallel = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let perpendicular = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (parallel * parallel + perpendicular * perpendicular)
}

/// The mirror direction of `d` about the normal `n` (either side).
pub fn reflect(d: DVec3, n: DVec3) -> DVec3 {
    d - n * (2.0 * d.dot(n))
}

/// The refracted direction of `d` through a surface of normal `n` facing the incident side (d · n < 0) onto a
/// relative index `eta`; `None` beyond the critical angle.
pub fn refract(d: DVec3, n: DVec3, eta: f64) -> Option<DVec3> {
    let cos_i = -d.dot(n);
    let sin_t2 = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin_t2 >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin_t2).sqrt();
    Some((d / eta + n * (cos_i / eta - cos_t)).normalize())
}

/// What a ray travelling along `d` does where it meets the interface at a point of outward normal `n_out`
/// (medium index `ior` inside, 1 outside), chosen with the uniform `u`: reflected with probability F, refracted
/// otherwise (the estimator's weight F/F = 1). Returns the new direction and whether it is on the side it came
/// from.
pub fn cross_interface(d: DVec3, n_out: DVec3, ior: f64, u: f64) -> (DVec3, bool) {
    let entering = d.dot(n_out) < 0.0;
    let (n, eta) = if entering {
        (n_out, ior)
    } else {
        (-n_out, 1.0 / ior)
    };
    let f = fresnel_reflectance(-d.dot(n), eta);
    match refract(d, n, eta) {
        Some(t) if u >= f => (t, false),
        _ => (reflect(d, n), true),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_matches_its_known_values() {
        // Normal incidence: ((n − 1)/(n + 1))²; water 0.0200 at n = 1.333, glass 0.0400 at 1.5.
        for n in [1.333_f64, 1.5, 2.4] {
            let exact = ((n - 1.0) / (n + 1.0)).powi(2);
            assert!(
                (fresnel_reflectance(1.0, n) - exact).abs() < 1e-12,
                "n = {n}"
            );
            // The same from inside (reciprocity at normal incidence).
            assert!((fresnel_reflectance(1.0, 1.0 / n) - exact).abs() < 1e-12);
        }
        // Brewster's angle: the parallel part vanishes, R = R_perp / 2 = ½ ((n² − 1)/(n² + 1))².
        let n: f64 = 1.5;
        let brewster = n.atan();
        let r = fresnel_reflectance(brewster.cos(), n);
        let exact = 0.5 * ((n * n - 1.0) / (n * n + 1.0)).powi(2);
        assert!((r - exact).abs() < 1e-12, "{r} against {exact}");
        // Grazing incidence reflects everything; beyond the critical angle inside, total internal reflection.
        assert!((fresnel_reflectance(0.0, n) - 1.0).abs() < 1e-12);
        let critical = (1.0 / n).asin();
        assert_eq!(fresnel_reflectance((critical + 1e-3).cos(), 1.0 / n), 1.0);
        assert!(fresnel_reflectance((critical - 1e-3).cos(), 1.0 / n) < 1.0);
    }

    #[test]
    fn refraction_obeys_snell_and_reverses() {
        let n = DVec3::Z;
        let eta = 1.35;
        for deg in [0.0_f64, 10.0, 45.0, 80.0] {
            let th = deg.to_radians();
            let d = DVec3::new(th.sin(), 0.0, -th.cos());
            let t = refract(d, n, eta).unwrap();
            // sin θᵢ = η sin θₜ, in the plane of incidence, on the far side.
            assert!((th.sin() - eta * t.x).abs() < 1e-12 && t.y.abs() < 1e-15 && t.z < 0.0);
            // Back out through the same surface: the incident direction again.
            let back = refract(-t, -n, 1.0 / eta).unwrap();
            assert!((back + d).length() < 1e-12, "{deg}°");
        }
        assert!(refract(DVec3::new(0.9, 0.0, -(0.19f64).sqrt()), n, 1.0 / eta).is_none());
        let r = reflect(DVec3::new(0.6, 0.0, -0.8), n);
        assert!((r - DVec3::new(0.6, 0.0, 0.8)).length() < 1e-15);
    }
}
