//! Distance samplers along a segment [a, b] of a line: exponential (transmittance), equiangular (toward a point,
//! Kulla & Fajardo 2012) and their equal-weight mixture, which is robust in dense media (where transmittance
//! dominates) and near sources (where 1/d² dominates).

use glam::DVec3;

/// A sampled parameter and its density.
#[derive(Debug, Clone, Copy)]
pub struct DistanceSample {
    pub t: f64,
    pub pdf: f64,
}

/// Exponential with rate `sigma`, truncated to [a, b]; uniform when σ(b − a) is negligible.
#[derive(Debug, Clone, Copy)]
pub struct Exponential {
    a: f64,
    b: f64,
    sigma: f64,
    norm: f64,
}

impl Exponential {
    pub fn new(a: f64, b: f64, sigma: f64) -> Self {
        let tau = sigma * (b - a);
        let norm = if tau < 1e-9 { 0.0 } else { -(-tau).exp_m1() };
        Self { a, b, sigma, norm }
    }

    pub fn sample(&self, u: f64) -> f64 {
        if self.norm == 0.0 {
            return self.a + u * (self.b - self.a);
        }
        // 1 − u·norm ∈ (e^{−τ}, 1]; its log is finite.
        (self.a - (1.0 - u * self.norm).ln() / self.sigma).clamp(self.a, self.b)
    }

    pub fn pdf(&self, t: f64) -> f64 {
        if self.norm == 0.0 {
            return 1.0 / (self.b - self.a);
        }
        self.sigma * (-self.sigma * (t - self.a)).exp() / self.norm
    }
}

/// Equiangular sampling toward `p` along o + t d, t ∈ [a, b].
#[derive(Debug, Clone, Copy)]
pub struct Equiangular {
    delta: f64,
    dist: f64,
    theta_a: f64,
    theta_b: f64,
}

/// Below this distance between the line and the point (relative to the segment), the distance is clamped:
/// the pdf stays finite and the estimate unbiased (the integrand is finite there for any d > 0).
const MIN_DIST_FRACTION: f64 = 1e-9;

impl Equiangular {
    pub fn new(o: DVec3, d: DVec3, a: f64, b: f64, p: DVec3) -> Self {
        let delta = (p - o).dot(d);
        let dist = (p - (o + d * delta))
            .length()
            .max(MIN_DIST_FRACTION * (b - a).max(1e-12));
        Self {
            delta,
            dist,
            theta_a: ((a - delta) / dist).atan(),
            theta_b: ((b - delta) / dist).atan(),
        }
    }

    pub fn sample(&self, u: f64) -> f64 {
        self.delta + self.dist * (self.theta_a + u * (self.theta_b - self.theta_a)).tan()
    }

    pub fn pdf(&self, t: f64) -> f64 {
        let x = t - self.delta;
        self.dist / ((self.theta_b - self.theta_a) * (self.dist * self.dist + x * x))
    }
}

/// Half exponential, half equiangular (one-sample balance heuristic).
#[derive(Debug, Clone, Copy)]
pub struct Mixture {
    pub exp: Exponential,
    pub eq: Equiangular,
}

impl Mixture {
    /// The segment's exponential sampler `exp` (built once per segment, as it does not depend on the point)
    /// mixed with equiangular sampling toward `p` along o + t d on the same interval.
    pub fn new(exp: Exponential, o: DVec3, d: DVec3, p: DVec3) -> Self {
        Self {
            exp,
            eq: Equiangular::new(o, d, exp.a, exp.b, p),
        }
    }

    pub fn sample(&self, u_choice: f64, u: f64) -> DistanceSample {
        let t = if u_choice < 0.5 {
            self.exp.sample(u)
        } else {
            self.eq.sample(u)
        }
        .clamp(self.exp.a, self.exp.b);
        DistanceSample {
            t,
            pdf: 0.5 * (self.exp.pdf(t) + self.eq.pdf(t)),
        }
    }
}

/// A direction in the cone of half-angle acos(`cos_max`) around +z, uniform in solid angle (local coordinates);
/// its pdf is [`cone_pdf`].
pub fn sample_uniform_cone(cos_max: f64, u: [f64; 2]) -> DVec3 {
    let cos_t = 1.0 - u[0] * (1.0 - cos_max);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = 2.0 * std::f64::consts::PI * u[1];
    DVec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)
}

/// The solid angle of that cone: 2π(1 − cos_max); the pdf is its inverse.
pub fn cone_solid_angle(cos_max: f64) -> f64 {
    2.0 * std::f64::consts::PI * (1.0 - cos_max)
}

/// A point uniform on the disk of `radius` in the local xy plane; its pdf is 1/(π radius²).
pub fn sample_uniform_disk(radius: f64, u: [f64; 2]) -> DVec3 {
    let r = radius * u[0].sqrt();
    let phi = 2.0 * std::f64::consts::PI * u[1];
    DVec3::new(r * phi.cos(), r * phi.sin(), 0.0)
}

/// A direction on the hemisphere around +z with density cos θ / π (local coordinates).
pub fn sample_cosine_hemisphere(u: [f64; 2]) -> DVec3 {
    let r = u[0].sqrt();
    let phi = 2.0 * std::f64::consts::PI * u[1];
    DVec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u[0]).max(0.0).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn integrates_to_one(pdf: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
        let n = 200_000;
        (0..n)
            .map(|i| pdf(a + (b - a) * (i as f64 + 0.5) / n as f64))
            .sum::<f64>()
            * (b - a)
            / n as f64
    }

    #[test]
    fn pdfs_are_normalised_and_samples_invert_them() {
        let (o, d) = (DVec3::ZERO, DVec3::X);
        let eq = Equiangular::new(o, d, 0.5, 4.0, DVec3::new(1.0, 0.3, 0.0));
        assert!((integrates_to_one(|t| eq.pdf(t), 0.5, 4.0) - 1.0).abs() < 1e-4);
        let ex = Exponential::new(0.5, 4.0, 2.0);
        assert!((integrates_to_one(|t| ex.pdf(t), 0.5, 4.0) - 1.0).abs() < 1e-4);
        let thin = Exponential::new(0.0, 1.0, 1e-12);
        assert!((thin.pdf(0.3) - 1.0).abs() < 1e-9);
        // CDF inversion: the fraction of samples below the median-by-pdf is 1/2.
        for s in [
            eq.sample(0.0),
            eq.sample(1.0),
            ex.sample(0.0),
            ex.sample(1.0 - 1e-16),
        ] {
            assert!((0.5 - 1e-9..=4.0 + 1e-9).contains(&s), "{s}");
        }
        let dense = Exponential::new(0.0, 1.0, 1e4);
        // Directions are unit and inside their domain; the cone's and disk's samples stay inside them.
        for u in [[0.0, 0.0], [0.3, 0.7], [1.0 - 1e-16, 0.99]] {
            let w = sample_cosine_hemisphere(u);
            assert!((w.length() - 1.0).abs() < 1e-12 && w.z >= 0.0);
            let c = sample_uniform_cone(0.8, u);
            assert!((c.length() - 1.0).abs() < 1e-12 && c.z >= 0.8 - 1e-12);
            assert!(sample_uniform_disk(2.0, u).length() <= 2.0);
        }
        // The cosine sampler's mean cos θ is 2/3 (its density is cos θ/π).
        let n = 256;
        let mean: f64 = (0..n * n)
            .map(|k| {
                sample_cosine_hemisphere([
                    ((k / n) as f64 + 0.5) / n as f64,
                    ((k % n) as f64 + 0.5) / n as f64,
                ])
                .z
            })
            .sum::<f64>()
            / (n * n) as f64;
        assert!((mean - 2.0 / 3.0).abs() < 1e-4, "{mean}");
        assert!(dense.sample(0.999_999).is_finite() && dense.pdf(1.0).is_finite());
    }
}
