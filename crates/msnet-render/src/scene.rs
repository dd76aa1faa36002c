//! The renderer's view of a scene: camera, medium, lights, planes, and the queries every estimator shares
//! (nearest surface, transmittance, light arriving at a point).

use glam::DVec3;
use msnet_artifacts::scene::{LightDesc, LoadedScene, SurfaceDesc};
use msnet_medium::{Frame, HenyeyGreenstein, Medium};

use crate::geometry::{Camera, Plane, Shape, boundary_interval};

pub use msnet_medium::Rgb;

/// A light source, in scene units.
#[derive(Debug, Clone, Copy)]
pub enum Light {
    Point {
        position: DVec3,
        intensity: Rgb,
    },
    Spot {
        position: DVec3,
        direction: DVec3,
        cos_cutoff: f64,
        intensity: Rgb,
    },
    Directional {
        direction: DVec3,
        irradiance: Rgb,
    },
}

/// Light arriving at a point: the unit direction toward the light, the distance, the unoccluded radiance-like
/// factor (I/d² or E), before transmittance.
#[derive(Debug, Clone, Copy)]
pub struct LightSample {
    pub to_light: DVec3,
    pub distance: f64,
    pub value: Rgb,
}

impl Light {
    /// Whether the light emits along the direction of travel `dir`: always, except outside a spot's cone.
    pub fn emits_along(&self, dir: DVec3) -> bool {
        match *self {
            Light::Spot {
                direction,
                cos_cutoff,
                ..
            } => dir.dot(direction) >= cos_cutoff,
            _ => true,
        }
    }

    pub fn sample_at(&self, x: DVec3) -> Option<LightSample> {
        match *self {
            Light::Point {
                position,
                intensity,
            }
            | Light::Spot {
                position,
                intensity,
                ..
            } => {
                let v = position - x;
                let d2 = v.length_squared();
                if d2 <= 0.0 {
                    return None;
                }
                let distance = d2.sqrt();
                let to_light = v / distance;
                if !self.emits_along(-to_light) {
                    return None;
                }
                Some(LightSample {
                    to_light,
                    distance,
                    value: intensity.map(|i| i / d2),
                })
            }
            Light::Directional {
                direction,
                irradiance,
            } => Some(LightSample {
                to_light: -direction,
                distance: f64::INFINITY,
                value: irradiance,
            }),
        }
    }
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
    /// How far a ray that leaves a surface starts off it ([`crate::geometry::ray_offset`]).
    pub ray_offset: f64,
}

impl RenderScene {
    pub fn new(loaded: &LoadedScene) -> Self {
        let s = &loaded.scene;
        let medium = loaded.medium;
        let lights = s
            .lights
            .iter()
            .map(|l| match *l {
                LightDesc::Point {
                    position,
                    intensity,
                } => Light::Point {
                    position: position.into(),
                    intensity: intensity.into(),
                },
                LightDesc::Spot {
                    position,
                    direction,
                    cutoff_deg,
                    intensity,
                } => Light::Spot {
                    position: position.into(),
                    direction: DVec3::from(direction).normalize(),
                    cos_cutoff: cutoff_deg.to_radians().cos(),
                    intensity: intensity.into(),
                },
                LightDesc::Directional {
                    direction,
                    irradiance,
                } => Light::Directional {
                    direction: DVec3::from(direction).normalize(),
                    irradiance: irradiance.into(),
                },
            })
            .collect();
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
        for SurfaceDesc::Plane {
            point, size: side, ..
        } in &s.surfaces
        {
            size = size.max(DVec3::from(*point).length() + side * 0.5);
        }
        let ray_offset = crate::geometry::ray_offset(size, min_mfp);
        let planes = s
            .surfaces
            .iter()
            .map(
                |SurfaceDesc::Plane {
                     point,
                     normal,
                     size,
                     albedo,
                 }| Plane {
                    point: (*point).into(),
                    frame: Frame::from_z(DVec3::from(*normal).normalize()),
                    half_size: size * 0.5,
                    albedo: (*albedo).into(),
                    min_t: ray_offset,
                },
            )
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
            ray_offset,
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
        let mut length = 0.0;
        let mut from = 0.0;
        // Each interval starts past the last one's end; a closed mesh has finitely many.
        while let Some((a, b)) = boundary_interval(&self.boundary, o + d * from, d) {
            let (a, b) = (from + a, from + b);
            if a >= t_max {
                break;
            }
            length += (b.min(t_max) - a).max(0.0);
            if !matches!(self.boundary, Shape::Mesh(_)) || b >= t_max {
                break;
            }
            from = b;
        }
        length
    }

    /// Transmittance per channel from x toward a light (planes block, the medium attenuates).
    pub fn shadow_transmittance(&self, x: DVec3, ls: &LightSample) -> Option<Rgb> {
        if self.nearest_surface(x, ls.to_light, ls.distance).is_some() {
            return None;
        }
        let len = self.length_in_medium(x, ls.to_light, ls.distance);
        Some(self.sigma_t.map(|s| (-s * len).exp()))
    }

    /// Light from every source arriving at x, with transmittance, as (direction toward the light, value) pairs.
    pub fn incident(&self, x: DVec3) -> impl Iterator<Item = (DVec3, Rgb)> + '_ {
        self.lights.iter().filter_map(move |l| {
            let ls = l.sample_at(x)?;
            let tr = self.shadow_transmittance(x, &ls)?;
            Some((ls.to_light, ls.value * tr))
        })
    }

    /// Whether every light is outside the medium (so that all light enters through its boundary).
    pub fn lights_outside_medium(&self) -> bool {
        self.lights.iter().all(|l| match *l {
            Light::Point { position, .. } | Light::Spot { position, .. } => {
                !crate::geometry::inside(&self.boundary, position)
            }
            Light::Directional { .. } => true,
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
