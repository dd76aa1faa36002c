//! Fresnel's reflectance of a smooth dielectric boundary for unpolarised light, and the diffusion boundary factor
//! it gives a scattering medium: the physics both the table's boundary calibration and the renderer need.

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

/// The diffusion boundary factor A = (1 + R_eff)/(1 − R_eff) of a medium of index `ior` inside a boundary with
/// index 1 outside (Haskell et al. 1994): R_eff = (R_φ + R_j)/(2 − R_φ + R_j), with the Fresnel moments
/// R_φ = ∫ 2 R(μ) μ dμ and R_j = ∫ 3 R(μ) μ² dμ of light inside meeting the boundary at cos θ = μ (total internal
/// reflection included). The extrapolated boundary of diffusion theory lies A times farther out than at a matched
/// boundary (A = 1 at n = 1; 2.64 at n = 1.35).
pub fn diffusion_boundary_factor(ior: f64) -> f64 {
    // Midpoint rule on μ with the total-reflection edge resolved by many points: the moments to ~1e-7.
    const STEPS: usize = 20_000;
    let (mut r_phi, mut r_j) = (0.0, 0.0);
    for i in 0..STEPS {
        let mu = (i as f64 + 0.5) / STEPS as f64;
        let r = fresnel_reflectance(mu, 1.0 / ior);
        r_phi += 2.0 * r * mu / STEPS as f64;
        r_j += 3.0 * r * mu * mu / STEPS as f64;
    }
    let r_eff = (r_phi + r_j) / (2.0 - r_phi + r_j);
    (1.0 + r_eff) / (1.0 - r_eff)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_diffusion_boundary_factor_matches_haskell_et_al() {
        // Haskell et al. 1994 give R_eff = 0.493 at n = 1.4 (A = 1.493 / 0.507 = 2.945), 0.431 at n = 1.33.
        let a = diffusion_boundary_factor(1.4);
        assert!((a - 2.945).abs() < 0.01, "{a}");
        let a = diffusion_boundary_factor(1.33);
        assert!((a - 1.431 / 0.569).abs() < 0.01, "{a}");
        assert!((diffusion_boundary_factor(1.0) - 1.0).abs() < 1e-12);
    }
}
