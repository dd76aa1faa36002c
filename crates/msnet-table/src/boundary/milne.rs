//! The image's extrapolation distance as a function of the receiver's depth, from the exact Milne problem.
//!
//! A constant extrapolation distance makes the image model's field far from the source linear in depth down to
//! the surface, J ∝ τ + z_b (the diffusion picture). The exact solution of the conservative Milne problem
//! (isotropic scattering, a half-space lit from deep inside) is J ∝ τ + q(τ), with the Hopf function q rising from
//! q(0) = 1/√3 at the surface to q(∞) = 0.710 446 (the Milne extrapolation length) within about one mean free path.
//! The emergent radiance is that source function seen along e^{−τ/μ}: with q the exact H(μ) law, with a constant
//! the Eddington law, which is too bright at grazing exits. On the canonical thick sphere (25.7 mfp) the constant
//! model gave, per exit-cosine bin from grazing to normal, model / exact 1.084 / 1.020 / 0.981 / 0.992 / 0.988;
//! with the profile, 0.964 / 0.954 / 0.938 / 0.959 / 0.962 before k is refitted (flat within noise).
//!
//! [`ExtrapolationProfile::Milne`] therefore takes the image's distance at a receiver of depth h as
//! z_b(h) = z_b · q(τ′)/q(∞), with τ′ = σt′ h the reduced optical depth (the similarity relation for g ≠ 0, and
//! the conservative q for every albedo: the calibration's k absorbs the rest). [`hopf`] interpolates q from
//! [`HOPF_TABLE`], which the unit test below re-derives from the Milne integral equation.

/// The Milne extrapolation length q(∞) (mfp).
pub const HOPF_INFINITY: f64 = 0.710_446_089_5;

/// The Hopf function q(τ) at reduced optical depths τ: (τ, q). Solved from
/// q(τ) = ½E₃(τ) + ½∫₀^∞ E₁(|τ − t|) q(t) dt by product integration (q piecewise linear on 460 nodes to τ = 15,
/// q(∞) beyond); q(0) comes out 0.577 345 against the exact 1/√3 = 0.577 350.
pub const HOPF_TABLE: [(f64, f64); 13] = [
    (0.0, 0.577_35),
    (0.05, 0.610_75),
    (0.1, 0.627_91),
    (0.2, 0.649_54),
    (0.3, 0.663_36),
    (0.5, 0.680_29),
    (0.75, 0.691_91),
    (1.0, 0.698_53),
    (1.5, 0.705_12),
    (2.0, 0.707_91),
    (3.0, 0.709_80),
    (4.0, 0.710_26),
    (6.0, 0.710_42),
];

/// The Hopf function q(τ) (linear between [`HOPF_TABLE`]'s nodes, q(∞) beyond the last; q(0) below 0).
pub fn hopf(tau: f64) -> f64 {
    let (last_tau, _) = HOPF_TABLE[HOPF_TABLE.len() - 1];
    if tau.is_nan() {
        return f64::NAN;
    }
    if tau >= last_tau {
        return HOPF_INFINITY;
    }
    let tau = tau.max(0.0);
    let i = HOPF_TABLE.iter().rposition(|&(t, _)| t <= tau).unwrap_or(0);
    let ((t0, q0), (t1, q1)) = (HOPF_TABLE[i], HOPF_TABLE[i + 1]);
    q0 + (tau - t0) / (t1 - t0) * (q1 - q0)
}

/// How the image's extrapolation distance depends on the receiver's depth (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExtrapolationProfile {
    /// z_b at every depth (the model before the profile; tables whose calibration does not name a profile).
    Constant,
    /// z_b · q(σt′ h)/q(∞): the exact Milne depth profile (the default).
    #[default]
    Milne,
}

impl ExtrapolationProfile {
    /// The name in table.json, weights.json, image.json and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ExtrapolationProfile::Constant => "constant",
            ExtrapolationProfile::Milne => "milne",
        }
    }

    /// The profile named `name` (see [`Self::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "constant" => Some(ExtrapolationProfile::Constant),
            "milne" => Some(ExtrapolationProfile::Milne),
            _ => None,
        }
    }

    /// The profile a calibration record names (`None`: a table written before profiles, constant; an unknown name
    /// is refused when the record is read, so it is taken as constant here).
    pub fn named_or_constant(name: Option<&str>) -> Self {
        name.and_then(Self::from_name)
            .unwrap_or(ExtrapolationProfile::Constant)
    }

    /// The factor on z_b for a receiver at reduced optical depth `reduced_depth` = σt′ h (≥ 0; 1 at great depth).
    #[inline]
    pub fn factor(self, reduced_depth: f64) -> f64 {
        match self {
            ExtrapolationProfile::Constant => 1.0,
            ExtrapolationProfile::Milne => hopf(reduced_depth) / HOPF_INFINITY,
        }
    }
}

/// A profile with the medium's reduced extinction σt′ per unit of the depths it will be given (1 − αg in mfp).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthProfile {
    pub profile: ExtrapolationProfile,
    pub reduced_extinction: f64,
}

impl DepthProfile {
    /// No depth dependence.
    pub const CONSTANT: DepthProfile = DepthProfile {
        profile: ExtrapolationProfile::Constant,
        reduced_extinction: 1.0,
    };

    /// The factor on z_b at a receiver of depth `depth` (in the units `reduced_extinction` is per).
    #[inline]
    pub fn factor(&self, depth: f64) -> f64 {
        self.profile
            .factor(self.reduced_extinction * depth.max(0.0))
    }

    /// The extrapolation distance `z_b` at a receiver of depth `depth` (same units as `z_b`).
    #[inline]
    pub fn z_b_at(&self, z_b: f64, depth: f64) -> f64 {
        z_b * self.factor(depth)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::exponential_integral;

    /// The table against the Milne equation itself: q(τ) = ½E₃(τ) + ½∫₀^∞ E₁(|τ − t|) q(t) dt, the integral of the
    /// table's piecewise-linear q done exactly per piece with the antiderivatives of E₁ and t E₁ (−E₂ and
    /// −t E₂ − E₃), q(∞) beyond the last node (½ q(∞) E₂(T − τ)). The residual is the table's interpolation error
    /// (13 nodes): under 2e-3 where a wrong value by 1 % would leave 7e-3. And the exact end points.
    #[test]
    fn the_hopf_table_solves_the_milne_equation() {
        let e = exponential_integral;
        let f0 = |x: f64| -e(2, x);
        let f1 = |x: f64| -x * e(2, x) - e(3, x);
        let integral = |tau: f64| {
            let mut sum = 0.0;
            for w in HOPF_TABLE.windows(2) {
                let ((a, qa), (b, qb)) = (w[0], w[1]);
                let slope = (qb - qa) / (b - a);
                // ∫_lo^hi E1(|τ − s|) (qa + slope (s − a)) ds, split at τ.
                let mut piece = |lo: f64, hi: f64| {
                    if hi <= lo {
                        return;
                    }
                    let (i0, i1) = if lo >= tau {
                        let (x0, x1) = (lo - tau, hi - tau);
                        (
                            f0(x1) - f0(x0),
                            (tau - a) * (f0(x1) - f0(x0)) + f1(x1) - f1(x0),
                        )
                    } else {
                        let (x0, x1) = (tau - hi, tau - lo);
                        (
                            f0(x1) - f0(x0),
                            (tau - a) * (f0(x1) - f0(x0)) - (f1(x1) - f1(x0)),
                        )
                    };
                    sum += qa * i0 + slope * i1;
                };
                piece(a, b.min(tau));
                piece(a.max(tau), b);
            }
            let last = HOPF_TABLE[HOPF_TABLE.len() - 1].0;
            0.5 * sum + 0.5 * HOPF_INFINITY * e(2, last - tau)
        };
        for tau in [0.0, 0.1, 0.3, 0.75, 1.5, 3.0] {
            let residual = 0.5 * e(3, tau) + integral(tau) - hopf(tau);
            println!(
                "tau {tau}: q {:.5}, Milne residual {residual:+.2e}",
                hopf(tau)
            );
            assert!(residual.abs() < 2e-3, "tau {tau}: residual {residual}");
        }
        assert!((hopf(0.0) - 1.0 / 3f64.sqrt()).abs() < 1e-4);
        assert_eq!(hopf(100.0), HOPF_INFINITY);
        assert!(
            HOPF_TABLE
                .windows(2)
                .all(|w| w[0].1 < w[1].1 && w[1].1 < HOPF_INFINITY)
        );
    }

    #[test]
    fn the_profile_shortens_the_extrapolation_distance_near_the_surface_only() {
        let milne = DepthProfile {
            profile: ExtrapolationProfile::Milne,
            reduced_extinction: 0.5,
        };
        assert!((milne.z_b_at(2.0, 0.0) - 2.0 / (3f64.sqrt() * HOPF_INFINITY)).abs() < 1e-4);
        assert!(milne.z_b_at(2.0, 1.0) < milne.z_b_at(2.0, 2.0));
        assert_eq!(milne.z_b_at(2.0, 1e3), 2.0);
        assert_eq!(DepthProfile::CONSTANT.z_b_at(2.0, 0.0), 2.0);
        for p in [ExtrapolationProfile::Constant, ExtrapolationProfile::Milne] {
            assert_eq!(ExtrapolationProfile::from_name(p.name()), Some(p));
        }
    }
}
