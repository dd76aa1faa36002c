//! The renderer's view of a scene: camera, medium, lights, planes, and the queries every estimator shares
//! (nearest surface, transmittance, light arriving at a point).

use crate::sampler::Sampler;
use glam::DVec3;
use msnet_artifacts::scene::LoadedScene;
use msnet_medium::{HenyeyGreenstein, Medium};
use rand::RngExt;

use crate::geometry::inside;
use crate::geometry::{Camera, Plane, Shape, boundary_interval};
use crate::interface::Refractor;

pub use crate::lights::{Light, LightSample};
pub use msnet_medium::Rgb;

/// The most refracted paths from one light point to one receiver that the light samples take: three faces of a
/// box can face a point outside it, and a mesh's flat facets overlap (up to 16 on the blob fixture).
const MAX_REFRACTED: usize = crate::interface::MAX_MESH_PATHS;
/// How far, in world radii, a directional light's stand-in point light sits for the refracted light samples.
const FAR_LIGHT: f64 = 1e6;

/// One sample of a light arriving at a point, with the transmittance to it: the direction toward it, the
/// estimate of its light, and the solid-angle pdf of the direction (`None` for a delta light).
#[derive(Debug, Clone, Copy)]
pub struct Incident {
    pub to_light: DVec3,
    pub value: Rgb,
    pub pdf: Option<f64>,
}

/// A scene ready to render.
#[derive(Debug, Clone)]
pub struct RenderScene {
    pub camera: Camera,
    pub boundary: Shape,
    /// Cauchy's mean chord 4V/S of the medium ([`msnet_artifacts::scene::Filled::mean_chord`]), for the rules
    /// that pick estimators by optical size.
    pub mean_chord: f64,
    pub medium: Medium,
    pub sigma_s: Rgb,
    pub sigma_t: Rgb,
    pub phase: [HenyeyGreenstein; 3],
    pub lights: Vec<Light>,
    pub planes: Vec<Plane>,
    /// A radius about the origin that holds the camera, the medium, the planes and the area lights: where
    /// light from infinity starts its paths.
    pub world_radius: f64,
    /// The boundary's index of refraction where it is a dielectric interface (`None`: index-matched).
    pub ior: Option<f64>,
    /// Whether light samples reach through a dielectric sphere by their refracted connection (on by default);
    /// off, only rays that leave the medium find the lights there, as in Mitsuba 3 (for comparisons).
    pub refracted_light_samples: bool,
    /// How far a ray that leaves a surface starts off it ([`crate::geometry::ray_offset`]).
    pub ray_offset: f64,
    /// Whether light that leaves the medium can meet it again without a surface between: a mesh that is not
    /// convex ([`msnet_artifacts::mesh::TriangleMesh::is_convex`]); a sphere or a box cannot.
    pub self_visible: bool,
}

impl RenderScene {
    pub fn new(loaded: &LoadedScene) -> Self {
        let s = &loaded.scene;
        let medium = loaded.medium;
        let lights: Vec<Light> = s.lights.iter().map(Light::new).collect();
        let sigma_t = medium.sigma_t();
        let min_mfp = sigma_t
            .iter()
            .filter(|&&st| st > 0.0)
            .map(|st| 1.0 / st)
            .fold(f64::INFINITY, f64::min);
        let boundary = Shape::new(loaded);
        let (center, radius) = crate::geometry::bounding_sphere(&boundary);
        let mut size = DVec3::from(s.camera.origin)
            .length()
            .max(center.length() + radius);
        for surface in &s.surfaces {
            let (center, u, v) = surface.center_and_half_edges();
            let reach = (DVec3::from(u) + DVec3::from(v)).length();
            size = size.max(DVec3::from(center).length() + reach);
        }
        for l in &s.lights {
            if let Some((lo, hi)) = l.area_bounds() {
                size = size
                    .max(DVec3::from(lo).length())
                    .max(DVec3::from(hi).length());
            }
        }
        let ray_offset = crate::geometry::ray_offset(size, min_mfp);
        let planes = s
            .surfaces
            .iter()
            .map(|surface| Plane::new(surface, ray_offset))
            .collect();
        Self {
            camera: Camera::new(&s.camera),
            boundary,
            mean_chord: loaded.filled().mean_chord(),
            sigma_s: medium.sigma_s(),
            sigma_t,
            phase: std::array::from_fn(|c| medium.phase(c)),
            medium,
            lights,
            planes,
            world_radius: size,
            ior: loaded.dielectric_ior(),
            refracted_light_samples: true,
            ray_offset,
            self_visible: loaded.mesh.as_ref().is_some_and(|m| !m.is_convex()),
        }
    }

    /// True when every channel has the same phase function.
    pub fn phase_shared(&self) -> bool {
        self.medium.shares_g()
    }

    /// Nearest plane hit before `t_max`: (t, plane index).
    pub fn nearest_surface(&self, o: DVec3, d: DVec3, t_max: f64) -> Option<(f64, usize)> {
        let mut best: Option<(f64, usize)> = None;
        for (i, p) in self.planes.iter().enumerate() {
            if let Some(t) = p.hit(o, d, best.map_or(t_max, |b| b.0)) {
                best = Some((t, i));
            }
        }
        best
    }

    /// Length of the segment o + t d, t ∈ [0, t_max], inside the medium: every interval of it (a mesh need not
    /// be convex).
    pub fn length_in_medium(&self, o: DVec3, d: DVec3, t_max: f64) -> f64 {
        if let Shape::Mesh(mesh) = &self.boundary {
            return mesh.length_inside(o, d, t_max);
        }
        boundary_interval(&self.boundary, o, d)
            .filter(|&(a, _)| a < t_max)
            .map_or(0.0, |(a, b)| (b.min(t_max) - a).max(0.0))
    }

    /// Nearest area light hit before `t_max`: (t, light index).
    pub fn nearest_emitter(&self, o: DVec3, d: DVec3, t_max: f64) -> Option<(f64, usize)> {
        let mut best: Option<(f64, usize)> = None;
        for (i, l) in self.lights.iter().enumerate() {
            if let Some(t) = l.hit(o, d, self.ray_offset, best.map_or(t_max, |b| b.0)) {
                best = Some((t, i));
            }
        }
        best
    }

    /// The environment light's radiance, if the scene has one.
    pub fn environment(&self) -> Option<Rgb> {
        self.lights.iter().find_map(|l| match *l {
            Light::Environment { radiance } => Some(radiance),
            _ => None,
        })
    }

    /// Transmittance per channel from x toward a light (planes and area lights block, the medium attenuates).
    pub fn shadow_transmittance(&self, x: DVec3, ls: &LightSample) -> Option<Rgb> {
        // The light's own surface is at `distance`: stop a ray offset short of it.
        let reach = ls.distance - self.ray_offset;
        if self.nearest_surface(x, ls.to_light, reach).is_some()
            || self.nearest_emitter(x, ls.to_light, reach).is_some()
        {
            return None;
        }
        let len = self.length_in_medium(x, ls.to_light, ls.distance);
        // A dielectric boundary bends the light: a straight shadow ray through it does not reach the light.
        if self.ior.is_some() && len > 0.0 {
            return None;
        }
        Some(self.sigma_t.map(|s| (-s * len).exp()))
    }

    /// One sample of the light from every source arriving at x, with transmittance. Inside a dielectric sphere or box a
    /// point, spot or area light's light arrives refracted ([`Self::refracted_incident`],
    /// [`Self::refracted_area_incident`]); the environment's light there is found by the path tracer's rays that
    /// leave the medium instead.
    pub fn incident<'a>(
        &'a self,
        x: DVec3,
        rng: &'a mut Sampler,
    ) -> impl Iterator<Item = Incident> + 'a {
        let refracting = match (self.ior, Refractor::of(&self.boundary)) {
            (Some(ior), Some(r)) if self.refracted_light_samples && inside(&self.boundary, x) => {
                Some((r, ior))
            }
            _ => None,
        };
        self.lights
            .iter()
            .flat_map(move |l| {
                if let Some(sphere) = refracting {
                    return match l {
                        Light::Sphere { .. } | Light::Quad { .. } => {
                            let u = [rng.random(), rng.random()];
                            self.refracted_area_incident(x, l, sphere, u)
                        }
                        _ => self.refracted_incident(x, l, sphere),
                    };
                }
                let straight = l.sample_from(x, rng).and_then(|ls| {
                    let tr = self.shadow_transmittance(x, &ls)?;
                    Some(Incident {
                        to_light: ls.to_light,
                        value: ls.value * tr,
                        pdf: ls.pdf,
                    })
                });
                let mut one = [None; MAX_REFRACTED];
                one[0] = straight;
                one
            })
            .flatten()
    }

    /// Whether a plane or an area light blocks the straight way from the boundary point `p` along `dir` to a light
    /// `dist` away (the refracted connection's part outside the medium).
    fn blocked_outside(&self, p: DVec3, dir: DVec3, dist: f64) -> bool {
        let from = p + dir * self.ray_offset;
        let reach = dist - 2.0 * self.ray_offset;
        self.nearest_surface(from, dir, reach).is_some()
            || self.nearest_emitter(from, dir, reach).is_some()
    }

    /// One sample of an area light's light reaching `x` inside a dielectric sphere or box: a point y of the light's
    /// surface uniform in area (from `u`), connected to x by its refracted path: L cos θ_y × Fresnel's
    /// transmittance × the spread × the transmittance inside / the area density. Its pdf, for the balance
    /// heuristic against a phase-sampled ray that leaves through the same point and meets y, is the area
    /// density over dω_x/dA_y = spread × cos θ_y.
    fn refracted_area_incident(
        &self,
        x: DVec3,
        light: &Light,
        (refractor, ior): (Refractor, f64),
        u: [f64; 2],
    ) -> [Option<Incident>; MAX_REFRACTED] {
        let (Some((y, n_y, density)), Some(radiance)) = (light.sample_surface(u), light.radiance())
        else {
            return [None; MAX_REFRACTED];
        };
        refractor.paths::<MAX_REFRACTED>(ior, x, y).map(|path| {
            let path = path?;
            let out = y - path.p;
            let dist = out.length();
            let dir = out / dist;
            let cos_y = -dir.dot(n_y);
            if !(cos_y > 0.0) || self.blocked_outside(path.p, dir, dist) {
                return None;
            }
            let per_area = path.transmittance * path.spread * cos_y;
            Some(Incident {
                to_light: path.to_p,
                value: self.sigma_t.transmittance(path.inside) * radiance * (per_area / density),
                pdf: Some(density / (path.spread * cos_y)),
            })
        })
    }

    /// The light of a point or spot light reaching `x` inside a dielectric sphere or box (index `ior`),
    /// refracted where it enters ([`Refractor::paths`]): I × Fresnel's transmittance × the beam's spread
    /// dω_x/dA⊥_y × the transmittance inside, the spread taking 1/d²'s place. By étendue the physical
    /// irradiance has n² dω_x/dA⊥_y; the renderer carries radiance inside divided by n² (its rays cross the
    /// interface unscaled), so the factors meet. A directional light is a point light [`FAR_LIGHT`] world radii
    /// away against its direction, of intensity E d²: its rays' directions across the medium then differ by under
    /// 10⁻⁶ rad, and its irradiance by under 10⁻⁶ relative. Nothing for other lights.
    fn refracted_incident(
        &self,
        x: DVec3,
        light: &Light,
        (refractor, ior): (Refractor, f64),
    ) -> [Option<Incident>; MAX_REFRACTED] {
        let (position, intensity) = match *light {
            Light::Point {
                position,
                intensity,
            }
            | Light::Spot {
                position,
                intensity,
                ..
            } => (position, intensity),
            Light::Directional {
                direction,
                irradiance,
            } => {
                let far = FAR_LIGHT * self.world_radius.max(1.0);
                (x - direction * far, irradiance * (far * far))
            }
            _ => return [None; MAX_REFRACTED],
        };
        refractor
            .paths::<MAX_REFRACTED>(ior, x, position)
            .map(|path| {
                let path = path?;
                let out = position - path.p;
                let dist = out.length();
                let dir = out / dist;
                if !light.emits_along(-dir) {
                    return None;
                }
                if self.blocked_outside(path.p, dir, dist) {
                    return None;
                }
                let factor = path.transmittance * path.spread;
                Some(Incident {
                    to_light: path.to_p,
                    value: self.sigma_t.transmittance(path.inside) * intensity * factor,
                    pdf: None,
                })
            })
    }

    /// Whether every light is outside the medium (so that all light enters through its boundary).
    pub fn lights_outside_medium(&self) -> bool {
        self.lights.iter().all(|l| match *l {
            Light::Point { position, .. } | Light::Spot { position, .. } => {
                !crate::geometry::inside(&self.boundary, position)
            }
            _ => true,
        })
    }

    /// The phase functions of the three channels at `cos θ`.
    pub fn phase_eval(&self, cos: f64) -> Rgb {
        Rgb::from_fn(|k| self.phase[k].eval(cos))
    }

    /// σt³ per channel: the Jacobian of the table's optical units (J per mfp³).
    pub fn sigma_t_cubed(&self) -> Rgb {
        self.sigma_t.map(|s| s.powi(3))
    }

    pub fn mean_sigma_t(&self) -> f64 {
        self.sigma_t.iter().sum::<f64>() / 3.0
    }
}
