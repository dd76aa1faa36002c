//! The fast method's camera ray behind a dielectric boundary: where it meets the boundary it is reflected or
//! refracted by Fresnel's odds (weight F/F = 1, as the path tracer's rays), inside it runs straight to the far
//! side, where it leaves or is reflected back in. Each straight piece inside is a [`CameraSegment`] for the
//! order ≥ 3 estimator; the piece that finally leaves is the ray the surface term looks along.
//!
//! Radiance: J is the medium's own radiance, and radiance leaving into index 1 is divided by n² (its solid angle
//! widens by n²), so each segment's weight carries 1/n². The sources' side needs no n²: an entry point's source is
//! the power the boundary transmits (Fresnel's T times the flux density). The path tracer, which the fast method
//! runs for orders 1–2 and the indirect term here, carries radiance / n² inside throughout, so it needs neither.

use crate::sampler::Sampler;
use glam::DVec3;

use super::path::cross_dielectric;
use super::segment::CameraSegment;
use crate::geometry::boundary_interval;
use crate::scene::{RenderScene, Rgb};

/// Interface events one camera ray may take before it is dropped (Fresnel's odds end almost every ray within a
/// handful; total internal reflection in a sphere can trap one).
const MAX_INTERFACE_EVENTS: usize = 64;

/// A camera ray's path through a dielectric boundary.
#[derive(Debug, Default)]
pub(crate) struct InterfacePath {
    /// Its straight pieces inside the medium, each weighted by the transmittance before it and 1/n².
    pub segments: Vec<CameraSegment>,
    /// The ray it leaves along for good, and its throughput (the medium's transmittance along the way); `None`
    /// where it was dropped after [`MAX_INTERFACE_EVENTS`].
    pub exit: Option<(DVec3, DVec3, Rgb)>,
}

/// The camera ray (o, d) through the dielectric boundary of index `ior`, in front of the surfaces and lights.
pub(crate) fn camera_interface_path(
    scene: &RenderScene,
    ior: f64,
    mut o: DVec3,
    mut d: DVec3,
    rng: &mut Sampler,
) -> InterfacePath {
    let mut path = InterfacePath::default();
    let mut beta = Rgb::ONE;
    let mut inside = false;
    let radiance_out = 1.0 / (ior * ior);
    for _ in 0..MAX_INTERFACE_EVENTS {
        let t_stop = nearest_stop(scene, o, d);
        let Some((t0, t1)) = boundary_interval(&scene.boundary, o, d) else {
            path.exit = Some((o, d, beta));
            return path;
        };
        if inside {
            // From just inside the boundary: the piece to the far side (or to a surface inside the medium).
            let end = t1.min(t_stop);
            path.segments.push(CameraSegment {
                o,
                d,
                t0: 0.0,
                t1: end,
                before: beta * radiance_out,
            });
            beta *= scene.sigma_t.transmittance(end);
            if t_stop < t1 {
                path.exit = Some((o, d, beta));
                return path;
            }
            let left;
            (o, d, left) = cross_dielectric(scene, o + d * t1, d, ior, rng);
            inside = !left;
        } else {
            if t0 >= t_stop {
                path.exit = Some((o, d, beta));
                return path;
            }
            (o, d, inside) = cross_dielectric(scene, o + d * t0, d, ior, rng);
        }
    }
    path
}

/// The distance along (o, d) to the nearest surface or area light.
fn nearest_stop(scene: &RenderScene, o: DVec3, d: DVec3) -> f64 {
    let surface = scene.nearest_surface(o, d, f64::INFINITY);
    let emitter = scene.nearest_emitter(o, d, surface.map_or(f64::INFINITY, |s| s.0));
    emitter.or(surface).map_or(f64::INFINITY, |s| s.0)
}
