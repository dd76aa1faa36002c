use std::f64::consts::PI;

use glam::DVec3;

use crate::frame::Frame;

/// Density of the isotropic phase function, 1/(4π) per steradian.
pub fn isotropic_pdf() -> f64 {
    1.0 / (4.0 * PI)
}

/// A uniformly distributed direction from two uniform numbers in [0, 1).
pub fn sample_uniform_sphere(u: [f64; 2]) -> DVec3 {
    let cos_theta = 1.0 - 2.0 * u[0];
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = 2.0 * PI * u[1];
    DVec3::new(sin_theta * phi.cos(), sin_theta * phi.sin(), cos_theta)
}

/// A direction drawn from a phase function, with its density.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseSample {
    /// The new direction of travel.
    pub w_out: DVec3,
    /// Density of `w_out` per steradian.
    pub pdf: f64,
    /// Phase value divided by pdf: exactly 1 for HG, which is sampled perfectly.
    pub weight: f64,
}

/// The Henyey–Greenstein phase function
/// `p(cos θ) = (1 − g²) / (4π (1 + g² − 2g cos θ)^{3/2})`, `cos θ = w_in · w_out` (directions of travel).
///
/// Any `g` in the open interval (−1, 1) is accepted, `g = 0` being exactly isotropic.
///
/// **Numerical caveats.** Near |g| → 1 the lobe has width ~(1 − |g|) and a peak ~1/(1 − |g|)²: the denominator
/// is written `(1 − g)² + 2g(1 − cos θ)` so that it never cancels to zero or goes negative, and the whole crate
/// works in f64, which keeps g = ±0.999999 finite. The textbook inverse CDF divides by 2g and cancels badly
/// near g = 0; [`HenyeyGreenstein::sample_cos_theta`] uses an algebraically equal form with no division by g,
/// which is exact at g = 0 and smooth through it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HenyeyGreenstein {
    g: f64,
}

/// |g| ≥ 1 or not a number.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("Henyey-Greenstein asymmetry g = {0} is outside (-1, 1)")]
pub struct AsymmetryOutOfRange(pub f64);

impl HenyeyGreenstein {
    pub fn new(g: f64) -> Result<Self, AsymmetryOutOfRange> {
        if g.is_finite() && g.abs() < 1.0 {
            Ok(Self { g })
        } else {
            Err(AsymmetryOutOfRange(g))
        }
    }

    pub fn g(&self) -> f64 {
        self.g
    }

    /// Phase value (= pdf) per steradian at `cos θ = w_in · w_out`.
    pub fn eval(&self, cos_theta: f64) -> f64 {
        let g = self.g;
        let cos_theta = cos_theta.clamp(-1.0, 1.0);
        // 1 + g² − 2g cos θ, in a form that cannot cancel to a negative number near g = ±1.
        let denom = (1.0 - g) * (1.0 - g) + 2.0 * g * (1.0 - cos_theta);
        let denom = denom.max(f64::MIN_POSITIVE);
        (1.0 - g * g) / (4.0 * PI * denom * denom.sqrt())
    }

    /// The CDF of cos θ inverted: maps u ∈ [0, 1] onto cos θ ∈ [−1, 1], increasing.
    ///
    /// With s = 2u − 1 the textbook `(1 + g² − ((1 − g²)/(1 + g s))²)/(2g)` equals
    /// `(s + g(3 + s²)/2 + g² s + g³(s² − 1)/2) / (1 + g s)²`, which needs no division by g.
    pub fn sample_cos_theta(&self, u: f64) -> f64 {
        let g = self.g;
        let s = 2.0 * u - 1.0;
        let num = s + 0.5 * g * (3.0 + s * s) + g * g * s + 0.5 * g * g * g * (s * s - 1.0);
        let den = (1.0 + g * s) * (1.0 + g * s);
        (num / den).clamp(-1.0, 1.0)
    }

    /// Sample an outgoing direction of travel for a photon travelling along `w_in`.
    pub fn sample(&self, w_in: DVec3, u: [f64; 2]) -> PhaseSample {
        let cos_theta = self.sample_cos_theta(u[0]);
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        let phi = 2.0 * PI * u[1];
        let local = DVec3::new(sin_theta * phi.cos(), sin_theta * phi.sin(), cos_theta);
        let w_out = Frame::from_z(w_in).to_world(local);
        PhaseSample {
            w_out,
            pdf: self.eval(cos_theta),
            weight: 1.0,
        }
    }

    /// Integral of the phase function over a band of cos θ ∈ [c0, c1] (all azimuths), in closed form:
    /// the CDF of cos θ is `(1 − g²)/(2g) · (1/√(1 + g² − 2g c) − 1/(1 + g))` (the limit (c + 1)/2 at g = 0).
    pub fn band_probability(&self, c0: f64, c1: f64) -> f64 {
        (self.cdf(c1) - self.cdf(c0)).max(0.0)
    }

    fn cdf(&self, c: f64) -> f64 {
        let g = self.g;
        let c = c.clamp(-1.0, 1.0);
        if g.abs() < 1e-6 {
            return 0.5 * (c + 1.0);
        }
        let denom = ((1.0 - g) * (1.0 - g) + 2.0 * g * (1.0 - c)).sqrt();
        ((1.0 - g * g) / (2.0 * g) * (1.0 / denom - 1.0 / (1.0 + g))).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampled_cos_theta_is_monotone_and_hits_the_ends() {
        for g in [-0.999, -0.5, 0.0, 1e-9, 0.3, 0.999] {
            let hg = HenyeyGreenstein::new(g).unwrap();
            assert!((hg.sample_cos_theta(0.0) + 1.0).abs() < 1e-12);
            assert!((hg.sample_cos_theta(1.0) - 1.0).abs() < 1e-12);
            let mut last = -1.0;
            for i in 0..=1000 {
                let c = hg.sample_cos_theta(i as f64 / 1000.0);
                assert!(c >= last - 1e-15);
                last = c;
            }
        }
    }

    #[test]
    fn inverse_cdf_inverts_the_closed_form_cdf() {
        for g in [-0.9, -0.2, 0.0, 0.4, 0.95] {
            let hg = HenyeyGreenstein::new(g).unwrap();
            for u in [0.01, 0.3, 0.5, 0.77, 0.99] {
                assert!(
                    (hg.cdf(hg.sample_cos_theta(u)) - u).abs() < 1e-9,
                    "g = {g}, u = {u}"
                );
            }
        }
    }
}
