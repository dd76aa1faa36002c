//! A path's spectral throughput (hero channel + path-level MIS) and Russian roulette, shared by the path tracer
//! and the light paths of the fast method.

use crate::sampler::Sampler;
use glam::DVec3;
use rand::RngExt;

use crate::config::RenderConfig;
use crate::scene::{RenderScene, Rgb};

/// A path's throughput in a chromatic medium, sampled with one hero channel and weighted by the balance
/// heuristic over the three channels' sampling techniques at the level of the whole path (the hero-wavelength
/// spectral MIS of Wilkie et al. 2014): throughput_k = f_k / ((1/3) Σ_j p_j), where f_k is channel k's path
/// contribution and p_j the path's pdf had channel j sampled it. Each channel's weight stays below 3 f_k / p_k,
/// however long the path; averaging the channels' pdfs per step instead (the first version) multiplies
/// per-step weights up to 3 each and lost 9 % of the energy of a 5-mfp sphere to its heavy tail (measured by
/// the energy test in tests/render.rs).
///
/// Stored relative to the hero's pdf (`f_over_p = f / p_hero`, `ratio = p / p_hero`), rescaled together when the
/// ratios drift far from 1, so nothing under- or overflows on long paths.
pub(crate) struct SpectralThroughput {
    f_over_p: Rgb,
    ratio: Rgb,
    hero: usize,
}

impl SpectralThroughput {
    /// A new path with a hero channel drawn uniformly.
    pub(crate) fn start(rng: &mut Sampler) -> Self {
        Self {
            f_over_p: Rgb::ONE,
            ratio: Rgb::ONE,
            hero: (rng.random::<f64>() * 3.0).min(2.999) as usize,
        }
    }

    /// A free-flight distance from the hero channel's extinction (∞ in a channel that does not extinguish).
    pub(crate) fn free_flight(&self, scene: &RenderScene, rng: &mut Sampler) -> f64 {
        let sigma = scene.sigma_t[self.hero];
        if sigma > 0.0 {
            -(1.0 - rng.random::<f64>()).ln() / sigma
        } else {
            f64::INFINITY
        }
    }

    /// Weight a scattering event after a free flight of length `s`.
    pub(crate) fn scatter_after(&mut self, scene: &RenderScene, s: f64) {
        self.step(
            scene.sigma_s * scene.sigma_t.transmittance(s),
            scene.sigma_t * scene.sigma_t.transmittance(s),
        );
    }

    /// A new direction after scattering from `d`, sampled with the hero channel's phase function (weighted by
    /// the channels' phase functions when their g differ).
    pub(crate) fn scatter_direction(
        &mut self,
        scene: &RenderScene,
        d: DVec3,
        rng: &mut Sampler,
    ) -> DVec3 {
        let w = scene.phase[self.hero]
            .sample(d, [rng.random(), rng.random()])
            .w_out;
        if !scene.phase_shared() {
            let cos = w.dot(d);
            let p = scene.phase_eval(cos);
            self.step(p, p);
        }
        w
    }

    /// One sampling decision: per-channel contribution factors `f` and pdfs `p` (the hero's drew the sample).
    pub(crate) fn step(&mut self, f: Rgb, p: Rgb) {
        let ph = p[self.hero];
        if !(ph > 0.0) {
            self.f_over_p = Rgb::ZERO;
            return;
        }
        for k in 0..3 {
            self.f_over_p[k] *= f[k] / ph;
            self.ratio[k] *= p[k] / ph;
        }
        let m = self.ratio.iter().cloned().fold(0.0, f64::max);
        if !(1e-100..=1e100).contains(&m) {
            if m > 0.0 && m.is_finite() {
                self.ratio.iter_mut().for_each(|r| *r /= m);
                self.f_over_p.iter_mut().for_each(|a| *a /= m);
            } else {
                self.f_over_p = Rgb::ZERO;
            }
        }
    }

    pub(crate) fn value(&self) -> Rgb {
        let mean = self.ratio.iter().sum::<f64>() / 3.0;
        (self.f_over_p / mean).finite_or_zero()
    }

    pub(crate) fn is_zero(&self) -> bool {
        self.f_over_p == Rgb::ZERO
    }

    pub(crate) fn scale(&mut self, s: f64) {
        self.f_over_p.iter_mut().for_each(|a| *a *= s);
    }
}

/// Russian roulette after a few bounces: survive with probability q = min(1, largest channel throughput) and
/// divide by q (unbiased). Capping q below 1 instead (0.95, the first version) lets a path in a high-albedo medium
/// survive hundreds of times with throughput ≈ 1 and grow by 1/0.95 each time: fireflies of 10⁴ and more in the
/// 20-mfp thick sphere. With q ≤ 1 the throughput stays below the spectral-MIS bound of 3, and in a bounded
/// medium every path still ends (it leaves).
pub(crate) fn continue_path(
    beta: &mut SpectralThroughput,
    depth: u32,
    config: &RenderConfig,
    rng: &mut Sampler,
) {
    if depth < config.max_depth_before_roulette {
        return;
    }
    let q = beta.value().iter().cloned().fold(0.0, f64::max).min(1.0);
    if !(q > 0.0) || rng.random::<f64>() >= q {
        beta.scale(0.0);
        return;
    }
    beta.scale(1.0 / q);
}
