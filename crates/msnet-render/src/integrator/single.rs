//! Order 1 of the fast method: single scattering on the camera segment with next-event estimation to every light
//! (one distance sample per light: equiangular + exponential toward a point light or an area light's centre,
//! exponential for a directional or environment light; then one sample of the light), exact transmittance to the
//! medium's boundary.

use crate::sampler::Sampler;
use rand::RngExt;

use super::segment::CameraSegment;
use crate::sampling::{DistanceSample, Exponential, Mixture};
use crate::scene::{RenderScene, Rgb};

/// One sample per light of the light scattered once toward the camera along `seg`.
pub(crate) fn single_scattering(
    scene: &RenderScene,
    seg: &CameraSegment,
    sigma_bar: f64,
    rng: &mut Sampler,
) -> Rgb {
    let mut out = Rgb::ZERO;
    let (o, d) = (seg.o, seg.d);
    let distance = Exponential::new(seg.t0, seg.t1, sigma_bar);
    for light in &scene.lights {
        // Equiangular + exponential toward a light with a position, exponential for lights at infinity.
        let sample = match light.aim_point() {
            Some(p) => Mixture::new(distance, o, d, p).sample(rng.random(), rng.random()),
            None => {
                let t = distance.sample(rng.random());
                DistanceSample {
                    t,
                    pdf: distance.pdf(t),
                }
            }
        };
        let x = o + d * sample.t;
        if let Some(ls) = light.sample_from(x, rng)
            && let Some(tr) = scene.shadow_transmittance(x, &ls)
        {
            let ct = seg.transmittance(scene, sample.t);
            let v = ct * scene.sigma_s * scene.phase_eval(ls.to_light.dot(d)) * tr * ls.value
                / sample.pdf;
            out += v.finite_or_zero();
        }
    }
    out
}
