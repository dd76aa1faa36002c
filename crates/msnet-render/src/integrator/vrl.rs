//! Virtual Ray Lights (Novák et al. 2012): a light path's in-medium segment lights the camera segment once more.
//! One sample per VRL of the double integral over both segments, with both phase functions, both transmittances
//! and 1/d²; the pair of points is drawn by [`VrlSampling`].

use crate::sampler::Sampler;
use glam::DVec3;
use rand::RngExt;

use super::light_paths::LightPath;
use super::segment::CameraSegment;
use crate::config::VrlSampling;
use crate::sampling::{DistanceSample, Equiangular, Exponential, Mixture};
use crate::scene::{RenderScene, Rgb};

/// What a set of VRLs scatters once more toward the camera along `seg`: one sample per VRL that carries power.
pub(crate) fn lit_by_vrls(
    scene: &RenderScene,
    vrls: &[LightPath],
    seg: &CameraSegment,
    sigma_bar: f64,
    sampling: VrlSampling,
    rng: &mut Sampler,
) -> Rgb {
    let mut sum = Rgb::ZERO;
    let distance = Exponential::new(seg.t0, seg.t1, sigma_bar);
    for p in vrls.iter().filter(|p| p.carries_power()) {
        if let Some(v) = vrl_estimate(scene, p, seg, sigma_bar, distance, sampling, rng) {
            sum += v;
        }
    }
    sum
}

/// One sample of a VRL's light scattered once more on the camera segment. `sigma_bar` is the channels' mean
/// extinction, which the distance samplers use, and `distance` the camera segment's exponential sampler in it.
fn vrl_estimate(
    scene: &RenderScene,
    p: &LightPath,
    seg: &CameraSegment,
    sigma_bar: f64,
    distance: Exponential,
    sampling: VrlSampling,
    rng: &mut Sampler,
) -> Option<Rgb> {
    let (o, d, t0, t1) = (seg.o, seg.d, seg.t0, seg.t1);
    let (u, pdf_u, s) = match sampling {
        VrlSampling::Joint => {
            let (u, pdf_u) = sample_on_vrl(p, o, d, sigma_bar, rng);
            let y = p.origin + p.dir * u;
            let s = Mixture::new(distance, o, d, y).sample(rng.random(), rng.random());
            (u, pdf_u, s)
        }
        VrlSampling::Uniform => {
            let u = rng.random::<f64>() * p.length;
            let y = p.origin + p.dir * u;
            let e = Equiangular::new(o, d, t0, t1, y);
            let t = e.sample(rng.random());
            (u, 1.0 / p.length, DistanceSample { t, pdf: e.pdf(t) })
        }
    };
    let y = p.origin + p.dir * u;
    let x = o + d * s.t;
    let r = x - y;
    let d2 = r.length_squared();
    if !(d2 > 0.0) {
        return None;
    }
    let dist = d2.sqrt();
    let w_yx = r / dist;
    let ct = seg.transmittance(scene, s.t);
    let v: Rgb = Rgb::from_fn(|k| {
        let st = scene.sigma_t[k];
        p.power[k]
            * (-st * u).exp()
            * scene.sigma_s[k]
            * scene.phase[k].eval(p.dir.dot(w_yx))
            * (-st * dist).exp()
            / d2
            * scene.sigma_s[k]
            * scene.phase[k].eval(-w_yx.dot(d))
            * ct[k]
            / (pdf_u * s.pdf)
    });
    Some(v.finite_or_zero())
}

/// A point on the VRL: half the time with density ∝ 1/√(h² + v² sin²θ) (the distance to the camera line, Novák et
/// al. 2012), half the time ∝ the VRL's transmittance. Returns (u, pdf).
fn sample_on_vrl(p: &LightPath, o: DVec3, d: DVec3, sigma: f64, rng: &mut Sampler) -> (f64, f64) {
    let len = p.length;
    // Closest points of the two lines.
    let w = p.dir;
    let r = p.origin - o;
    let b = w.dot(d);
    let sin2 = (1.0 - b * b).max(0.0);
    let sin = sin2.sqrt();
    let exp = Exponential::new(0.0, len, sigma);
    if sin < 1e-6 {
        let u = exp.sample(rng.random());
        return (u, exp.pdf(u));
    }
    // Parameter on the VRL closest to the camera line, and the distance between the lines.
    let u_c = (b * r.dot(d) - r.dot(w)) / sin2;
    let h = (r.dot(w.cross(d)) / sin).abs().max(1e-9 * len.max(1e-9));
    let a0 = ((0.0 - u_c) * sin / h).asinh();
    let a1 = ((len - u_c) * sin / h).asinh();
    let pdf_novak = |u: f64| sin / ((h * h + (u - u_c).powi(2) * sin2).sqrt() * (a1 - a0));
    let u = if rng.random::<f64>() < 0.5 {
        (u_c + h / sin * (a0 + rng.random::<f64>() * (a1 - a0)).sinh()).clamp(0.0, len)
    } else {
        exp.sample(rng.random())
    };
    (u, 0.5 * (pdf_novak(u) + exp.pdf(u)))
}
