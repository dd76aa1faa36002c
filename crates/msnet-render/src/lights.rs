//! The renderer's lights: delta lights (point, spot, directional) and area and environment lights (sphere,
//! quad, constant environment), with what every estimator asks of them — a sample of the light arriving at a
//! point, the solid-angle pdf of that sample for multiple importance sampling, where a ray meets an area light
//! and the radiance it sees there.

use std::f64::consts::PI;

use crate::sampler::Sampler;
use glam::DVec3;
use msnet_artifacts::scene::LightDesc;
use msnet_medium::{Frame, Rgb, sample_uniform_sphere};
use rand::RngExt;

/// A light source, in scene units. Area lights are opaque and black apart from their emission.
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
    Sphere {
        center: DVec3,
        radius: f64,
        radiance: Rgb,
    },
    /// `corner + a edge_u + b edge_v`, emitting on the side of `normal` = edge_u × edge_v normalised.
    Quad {
        corner: DVec3,
        edge_u: DVec3,
        edge_v: DVec3,
        normal: DVec3,
        area: f64,
        radiance: Rgb,
    },
    Environment {
        radiance: Rgb,
    },
}

/// Light arriving at a point: the unit direction toward the light, the distance to it, and `value`, the
/// estimate of the incident light before transmittance — I/d² or E for a delta light, L/pdf for a sampled
/// point of an area or environment light.
#[derive(Debug, Clone, Copy)]
pub struct LightSample {
    pub to_light: DVec3,
    pub distance: f64,
    pub value: Rgb,
    /// The solid-angle pdf the direction was drawn with; `None` for a delta light (no other technique can find it).
    pub pdf: Option<f64>,
}

/// 1 − cos of the half-angle of the cone that a sphere of `radius` at `distance` subtends, without the
/// cancellation of 1 − √(1 − s) for a small s = (r/d)².
fn cone_one_minus_cos(radius: f64, distance: f64) -> f64 {
    let s = (radius / distance).powi(2);
    s / (1.0 + (1.0 - s).max(0.0).sqrt())
}

/// Ray parameter where o + t d (d unit) first meets the sphere, if it does after `t_min`.
fn sphere_hit(center: DVec3, radius: f64, o: DVec3, d: DVec3, t_min: f64) -> Option<f64> {
    let oc = o - center;
    let b = oc.dot(d);
    let c = oc.length_squared() - radius * radius;
    let disc = b * b - c;
    if !(disc >= 0.0) {
        return None;
    }
    let root = disc.sqrt();
    // The near root without cancellation, then the far one from their product.
    let q = -b - root.copysign(b);
    let (t0, t1) = if q != 0.0 {
        let (a, bb) = (q, c / q);
        (a.min(bb), a.max(bb))
    } else {
        (0.0, 0.0)
    };
    [t0, t1].into_iter().find(|&t| t > t_min)
}

impl Light {
    pub fn new(desc: &LightDesc) -> Self {
        match *desc {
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
            LightDesc::Sphere {
                center,
                radius,
                radiance,
            } => Light::Sphere {
                center: center.into(),
                radius,
                radiance: radiance.into(),
            },
            LightDesc::Quad {
                corner,
                edge_u,
                edge_v,
                radiance,
            } => {
                let (u, v) = (DVec3::from(edge_u), DVec3::from(edge_v));
                let n = u.cross(v);
                Light::Quad {
                    corner: corner.into(),
                    edge_u: u,
                    edge_v: v,
                    normal: n.normalize(),
                    area: n.length(),
                    radiance: radiance.into(),
                }
            }
            LightDesc::Environment { radiance } => Light::Environment {
                radiance: radiance.into(),
            },
        }
    }

    /// Whether the light is a delta light (found only by sampling it, never by a ray).
    pub fn is_delta(&self) -> bool {
        matches!(
            self,
            Light::Point { .. } | Light::Spot { .. } | Light::Directional { .. }
        )
    }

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

    /// Where the light is seen from `x`, for samplers that aim at it (distance samplers, probe axes): a point
    /// light's position, an area light's centre; `None` for lights at infinity.
    pub fn aim_point(&self) -> Option<DVec3> {
        match *self {
            Light::Point { position, .. } | Light::Spot { position, .. } => Some(position),
            Light::Sphere { center, .. } => Some(center),
            Light::Quad {
                corner,
                edge_u,
                edge_v,
                ..
            } => Some(corner + 0.5 * (edge_u + edge_v)),
            Light::Directional { .. } | Light::Environment { .. } => None,
        }
    }

    /// The direction from `x` toward the light, if it has one (a directional light's, an aim point's).
    pub fn axis_from(&self, x: DVec3) -> Option<DVec3> {
        match *self {
            Light::Directional { direction, .. } => Some(-direction),
            _ => self.aim_point().and_then(|p| (p - x).try_normalize()),
        }
    }

    /// One sample of the light arriving at `x`, from the uniform numbers `u`: a delta light's exact light; a
    /// sphere light's cone of directions, a quad's area and the environment's sphere of directions, sampled
    /// uniformly.
    pub fn sample_at(&self, x: DVec3, u: [f64; 2]) -> Option<LightSample> {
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
                    pdf: None,
                })
            }
            Light::Directional {
                direction,
                irradiance,
            } => Some(LightSample {
                to_light: -direction,
                distance: f64::INFINITY,
                value: irradiance,
                pdf: None,
            }),
            Light::Sphere {
                center,
                radius,
                radiance,
            } => {
                let v = center - x;
                let dist = v.length();
                if !(dist > radius) {
                    return None;
                }
                let omc = cone_one_minus_cos(radius, dist);
                let omc_t = u[0] * omc;
                let cos_t = 1.0 - omc_t;
                let sin_t = (omc_t * (2.0 - omc_t)).max(0.0).sqrt();
                let phi = 2.0 * PI * u[1];
                let to_light = Frame::from_z(v / dist).to_world(DVec3::new(
                    sin_t * phi.cos(),
                    sin_t * phi.sin(),
                    cos_t,
                ));
                // A direction at the cone's rim may miss by rounding: it meets the sphere at the tangent point.
                let distance = sphere_hit(center, radius, x, to_light, 0.0)
                    .unwrap_or_else(|| (dist * dist - radius * radius).max(0.0).sqrt());
                let pdf = 1.0 / (2.0 * PI * omc);
                Some(LightSample {
                    to_light,
                    distance,
                    value: radiance / pdf,
                    pdf: Some(pdf),
                })
            }
            Light::Quad {
                corner,
                edge_u,
                edge_v,
                normal,
                area,
                radiance,
            } => {
                let y = corner + edge_u * u[0] + edge_v * u[1];
                let w = y - x;
                let d2 = w.length_squared();
                let distance = d2.sqrt();
                let to_light = w / distance;
                let cos_l = -to_light.dot(normal);
                if !(cos_l > 0.0 && distance > 0.0) {
                    return None;
                }
                let pdf = d2 / (area * cos_l);
                Some(LightSample {
                    to_light,
                    distance,
                    value: radiance / pdf,
                    pdf: Some(pdf),
                })
            }
            Light::Environment { radiance } => {
                let pdf = 1.0 / (4.0 * PI);
                Some(LightSample {
                    to_light: sample_uniform_sphere(u),
                    distance: f64::INFINITY,
                    value: radiance / pdf,
                    pdf: Some(pdf),
                })
            }
        }
    }

    /// [`Light::sample_at`] with uniform numbers from `rng`, drawn only for lights that need them (a delta
    /// light's sample takes none, so its renders keep their random streams).
    pub fn sample_from(&self, x: DVec3, rng: &mut Sampler) -> Option<LightSample> {
        let u = if self.is_delta() {
            [0.0; 2]
        } else {
            [rng.random(), rng.random()]
        };
        self.sample_at(x, u)
    }

    /// A point of an area light's surface, uniform in area (a sphere light's whole sphere, a quad's
    /// parallelogram), from the uniform numbers `u`: the point, the surface's normal there (the side it emits
    /// from) and the area density. `None` for the other lights.
    pub fn sample_surface(&self, u: [f64; 2]) -> Option<(DVec3, DVec3, f64)> {
        match *self {
            Light::Sphere { center, radius, .. } => {
                let n = sample_uniform_sphere(u);
                Some((center + n * radius, n, 1.0 / (4.0 * PI * radius * radius)))
            }
            Light::Quad {
                corner,
                edge_u,
                edge_v,
                normal,
                area,
                ..
            } => Some((corner + edge_u * u[0] + edge_v * u[1], normal, 1.0 / area)),
            _ => None,
        }
    }

    /// The area density of [`Light::sample_surface`], and the emitting side's normal at a point `y` of the
    /// light's surface.
    pub fn surface_density_at(&self, y: DVec3) -> Option<(DVec3, f64)> {
        match *self {
            Light::Sphere { center, radius, .. } => {
                Some(((y - center) / radius, 1.0 / (4.0 * PI * radius * radius)))
            }
            Light::Quad { normal, area, .. } => Some((normal, 1.0 / area)),
            _ => None,
        }
    }

    /// The radiance an area light emits (from its front, for a quad).
    pub fn radiance(&self) -> Option<Rgb> {
        match *self {
            Light::Sphere { radiance, .. } | Light::Quad { radiance, .. } => Some(radiance),
            _ => None,
        }
    }

    /// The solid-angle pdf with which [`Light::sample_at`] at `x` draws the direction `d`, for a ray that meets
    /// the light at ray parameter `t` (an area light; ∞ for the environment). 0 for delta lights.
    pub fn pdf_toward(&self, x: DVec3, d: DVec3, t: f64) -> f64 {
        match *self {
            Light::Sphere { center, radius, .. } => {
                let dist = (center - x).length();
                if dist > radius {
                    1.0 / (2.0 * PI * cone_one_minus_cos(radius, dist))
                } else {
                    0.0
                }
            }
            Light::Quad { normal, area, .. } => {
                let cos_l = -d.dot(normal);
                if cos_l > 0.0 {
                    t * t / (area * cos_l)
                } else {
                    0.0
                }
            }
            Light::Environment { .. } => 1.0 / (4.0 * PI),
            _ => 0.0,
        }
    }

    /// Where the ray o + t d (d unit) meets an area light's surface, t in (`t_min`, `t_max`); `None` for the
    /// other lights.
    pub fn hit(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<f64> {
        match *self {
            Light::Sphere { center, radius, .. } => {
                sphere_hit(center, radius, o, d, t_min).filter(|&t| t < t_max)
            }
            Light::Quad {
                corner,
                edge_u,
                edge_v,
                normal,
                ..
            } => {
                let denom = d.dot(normal);
                if denom == 0.0 {
                    return None;
                }
                let t = (corner - o).dot(normal) / denom;
                if !(t > t_min && t < t_max) {
                    return None;
                }
                // Coordinates in the parallelogram's (possibly oblique) basis: p = a u + b v.
                let p = o + d * t - corner;
                let n = edge_u.cross(edge_v);
                let n2 = n.length_squared();
                let a = p.cross(edge_v).dot(n) / n2;
                let b = edge_u.cross(p).dot(n) / n2;
                ((0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b)).then_some(t)
            }
            _ => None,
        }
    }

    /// The radiance an area light sends back along −d to a ray travelling along d that meets it (a quad's back
    /// side is black).
    pub fn radiance_toward(&self, d: DVec3) -> Rgb {
        match *self {
            Light::Sphere { radiance, .. } => radiance,
            Light::Quad {
                normal, radiance, ..
            } if d.dot(normal) < 0.0 => radiance,
            _ => Rgb::ZERO,
        }
    }
}

/// The balance heuristic's weight of a technique of pdf `a` against one of pdf `b`.
pub fn balance_weight(a: f64, b: f64) -> f64 {
    if a + b > 0.0 { a / (a + b) } else { 0.0 }
}
