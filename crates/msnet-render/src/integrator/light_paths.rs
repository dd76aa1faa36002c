//! Light paths of the fast method: emitted from the lights into the medium ([`trace_light_paths`]; their first
//! in-medium segment is a VRL of order 2 and their entry point a dirac source of the order ≥ 3 term), and
//! continued through the medium for VRLs of every order ([`continue_light_paths`]).

use crate::sampler::Sampler;
use glam::DVec3;
use msnet_medium::{Frame, sample_uniform_sphere};
use rand::RngExt;

use super::throughput::{SpectralThroughput, continue_path};
use crate::config::RenderConfig;
use crate::geometry::{Shape, boundary_interval, boundary_normal, bounding_sphere, inside};
use crate::sampling::{cone_solid_angle, sample_uniform_cone, sample_uniform_disk};
use crate::scene::{Light, RenderScene, Rgb};

/// A light path's in-medium segment: a VRL, and (for the first one) the dirac source of the order ≥ 3 term.
#[derive(Debug, Clone, Copy)]
pub struct LightPath {
    pub origin: DVec3,
    pub dir: DVec3,
    pub length: f64,
    pub power: Rgb,
    /// The boundary's outward normal where the path entered the medium (first segments of paths from lights
    /// outside it); `None` for a path that starts inside the medium and for later segments.
    pub entry_normal: Option<DVec3>,
    /// Medium scatterings before this segment: 0 for a first segment, i for the segment that starts at the i-th
    /// scattering vertex (its power has scattered i times).
    pub scatterings: u32,
}

impl LightPath {
    pub fn carries_power(&self) -> bool {
        self.power != Rgb::ZERO
    }
}

/// A direction uniform in the cone from `from` that holds the sphere (`center`, `radius`), and the cone's solid
/// angle; the whole sphere of directions from inside it.
fn toward_sphere(from: DVec3, center: DVec3, radius: f64, rng: &mut Sampler) -> (DVec3, f64) {
    let to_c = center - from;
    let dist = to_c.length();
    if dist > radius * 1.000_001 {
        let cos_max = (1.0 - (radius / dist).powi(2)).max(0.0).sqrt();
        let local = sample_uniform_cone(cos_max, [rng.random(), rng.random()]);
        (
            Frame::from_z(to_c / dist).to_world(local),
            cone_solid_angle(cos_max),
        )
    } else {
        (
            sample_uniform_sphere([rng.random(), rng.random()]),
            4.0 * std::f64::consts::PI,
        )
    }
}

/// An emitted ray toward the medium: origin, direction and the power it carries (for `n` rays per light). Rays
/// are aimed at the medium's bounding sphere (`center`, `radius`): from a point light uniformly in the cone that
/// holds it; from an area light, from a uniform point of its surface, likewise (power L cos θ × area × cone / n,
/// none from a quad's back or into a sphere light's own surface); from a directional or environment light, from
/// a uniform point of the disk that covers the sphere, starting `far` from it (outside every plane).
fn emit_toward_medium(
    light: &Light,
    (center, radius, far): (DVec3, f64, f64),
    n: usize,
    rng: &mut Sampler,
) -> (DVec3, DVec3, Rgb) {
    let from_infinity = |direction: DVec3, rng: &mut Sampler| {
        let f = Frame::from_z(direction);
        center - direction * far
            + f.to_world(sample_uniform_disk(radius, [rng.random(), rng.random()]))
    };
    let disk = std::f64::consts::PI * radius * radius;
    match *light {
        Light::Point {
            position,
            intensity,
        }
        | Light::Spot {
            position,
            intensity,
            ..
        } => {
            let (dir, solid_angle) = toward_sphere(position, center, radius, rng);
            let p = if light.emits_along(dir) {
                intensity.map(|i| i * solid_angle / n as f64)
            } else {
                Rgb::ZERO
            };
            (position, dir, p)
        }
        Light::Directional {
            direction,
            irradiance,
        } => (
            from_infinity(direction, rng),
            direction,
            irradiance.map(|e| e * disk / n as f64),
        ),
        Light::Environment { radiance } => {
            let direction = sample_uniform_sphere([rng.random(), rng.random()]);
            let power = radiance * (4.0 * std::f64::consts::PI * disk / n as f64);
            (from_infinity(direction, rng), direction, power)
        }
        Light::Sphere { radiance, .. } | Light::Quad { radiance, .. } => {
            // Every area light has a surface; the else is for the type system.
            let Some((y, normal, density)) = light.sample_surface([rng.random(), rng.random()])
            else {
                return (center, DVec3::Z, Rgb::ZERO);
            };
            let (dir, solid_angle) = toward_sphere(y, center, radius, rng);
            let cos = dir.dot(normal).max(0.0);
            (
                y,
                dir,
                radiance * (cos * solid_angle / (density * n as f64)),
            )
        }
    }
}

/// Trace `n` paths per light from the lights into the medium: one light path per interval of the emitted ray in
/// the medium (one for a convex boundary). Rays that miss the medium or are blocked by a plane or an area light
/// add no path but still count in the normalisation.
pub fn trace_light_paths(scene: &RenderScene, n: usize, rng: &mut Sampler) -> Vec<LightPath> {
    let (center, radius) = bounding_sphere(&scene.boundary);
    let far = 2.0 * (scene.world_radius + center.length() + radius) + 1.0;
    let mut paths = Vec::with_capacity(n * scene.lights.len());
    for light in &scene.lights {
        for _ in 0..n {
            let (origin, dir, power) = emit_toward_medium(light, (center, radius, far), n, rng);
            // Every interval of the ray in the medium (a mesh may have several), each carrying what the ones
            // before it let through.
            let (mut from, mut carried) = (0.0, power);
            while let Some((a, b)) = boundary_interval(&scene.boundary, origin + dir * from, dir) {
                let (t0, t1) = (from + a, from + b);
                let start = if from == 0.0 && inside(&scene.boundary, origin) {
                    0.0
                } else {
                    t0
                };
                let at = origin + dir * from;
                if start > 0.0
                    && (scene.nearest_surface(at, dir, start - from).is_some()
                        || scene.nearest_emitter(at, dir, start - from).is_some())
                {
                    break;
                }
                let entry = origin + dir * start;
                paths.push(LightPath {
                    origin: entry,
                    dir,
                    length: t1 - start,
                    power: carried,
                    entry_normal: (start > 0.0).then(|| boundary_normal(&scene.boundary, entry)),
                    scatterings: 0,
                });
                if !matches!(scene.boundary, Shape::Mesh(_)) {
                    break;
                }
                carried *= scene.sigma_t.transmittance(t1 - start);
                from = t1;
            }
        }
    }
    paths
}

/// The later segments of the light paths (for [`crate::MsSource::VrlAllOrders`]): each path continues from its
/// first segment by free flights and phase-sampled directions until it leaves the medium or hits a surface, one
/// hero channel per path with the same path-level spectral MIS as the path tracer, Russian roulette after
/// `max_depth_before_roulette` scatterings. Segment i carries the power that has scattered i times. A path stops
/// after `max_scatterings` scatterings (`u32::MAX`: when it leaves; the exact first bounces of the order ≥ 3 term
/// stop at K − 1).
pub fn continue_light_paths(
    scene: &RenderScene,
    paths: &[LightPath],
    config: &RenderConfig,
    max_scatterings: u32,
    rng: &mut Sampler,
) -> Vec<LightPath> {
    let mut out = Vec::new();
    for first in paths.iter().filter(|p| p.carries_power()) {
        let mut beta = SpectralThroughput::start(rng);
        let mut seg = *first;
        for depth in 0..100_000u32.min(max_scatterings) {
            let s = beta.free_flight(scene, rng);
            if s >= seg.length {
                break;
            }
            beta.scatter_after(scene, s);
            let x = seg.origin + seg.dir * s;
            let dir = beta.scatter_direction(scene, seg.dir, rng);
            continue_path(&mut beta, depth, config, rng);
            if beta.is_zero() {
                break;
            }
            let Some((_, t1)) = boundary_interval(&scene.boundary, x, dir) else {
                break;
            };
            let blocked = scene.nearest_surface(x, dir, t1);
            let value = beta.value();
            seg = LightPath {
                origin: x,
                dir,
                length: blocked.map_or(t1, |b| b.0),
                power: first.power * value,
                entry_normal: None,
                scatterings: depth + 1,
            };
            out.push(seg);
            if blocked.is_some() {
                // What a surface reflects back into the medium is interreflection (the indirect term).
                break;
            }
        }
    }
    out
}
