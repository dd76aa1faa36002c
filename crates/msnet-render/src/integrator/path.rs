//! The brute-force reference: volumetric path tracing with next-event estimation at every medium scattering and
//! every surface hit, one hero channel per path (see [`SpectralThroughput`]), contributions sorted by [`Term`].

use crate::sampler::Sampler;
use glam::DVec3;
use rand::RngExt;

use super::surface::{add_direct_reflection, bounce_pdf, cosine_bounce, facing_normal};
use super::throughput::{SpectralThroughput, continue_path};
use crate::config::RenderConfig;
use crate::geometry::{boundary_interval, boundary_normal};
use crate::interface::{Refractor, cross_interface};
use crate::lights::{Light, balance_weight};
use crate::scene::{RenderScene, Rgb};
use crate::terms::{PerTerm, Term};

/// What a path walk computes and where it stops: the path tracer walks until roulette ends it; the fast method
/// walks camera paths for a few terms only (orders 1 and 2; the indirect light that reaches the camera after at
/// most two scatterings).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PathLimits {
    /// The terms the walk adds to.
    pub wants: PerTerm<bool>,
    /// A scattering beyond this count ends the walk before it contributes.
    pub max_scatterings: u32,
    /// Whether a surface hit continues the path (cosine bounce) or ends it after its direct reflection.
    pub bounce_surfaces: bool,
    /// Whether the walk ends where, after a scattering, it comes back into an index-matched medium from outside
    /// ([`WalkStop::Reentry`]), tracing one more flight after its last useful scattering to find out.
    pub stop_at_reentry: bool,
}

impl PathLimits {
    /// The path tracer's walk for the wanted terms: surfaces bounce only if the indirect term is wanted.
    pub fn for_terms(wants: PerTerm<bool>) -> Self {
        Self {
            wants,
            max_scatterings: u32::MAX,
            bounce_surfaces: wants[Term::Indirect],
            stop_at_reentry: false,
        }
    }

    /// The last medium scattering that can still reach a wanted term (order 1 only needs one scattering).
    /// A walk that stops at re-entries needs its two scatterings to find them, whatever it adds itself.
    fn last_useful_scattering(&self) -> u32 {
        let w = &self.wants;
        let own = if w[Term::Order3Plus] || w[Term::Indirect] {
            u32::MAX
        } else if w[Term::Order2] {
            2
        } else if w[Term::Order1] {
            1
        } else {
            0
        };
        if self.stop_at_reentry {
            own.max(2)
        } else {
            own
        }
    }
}

/// One path from the camera ray (o, d), its contributions sorted by term.
pub fn path_trace(
    scene: &RenderScene,
    o: DVec3,
    d: DVec3,
    config: &RenderConfig,
    rng: &mut Sampler,
) -> PerTerm<Rgb> {
    let limits = PathLimits::for_terms(PerTerm::from_fn(|t| config.wants(t)));
    walk(scene, o, d, config, &limits, rng).0
}

/// Where a walk ended before roulette or its limits ended it.
#[derive(Debug, Clone, Copy)]
pub(crate) enum WalkStop {
    /// On a surface, for a walk that does not bounce.
    Surface(SurfaceStop),
    /// Back at the medium after leaving it, for a walk that stops at re-entries.
    Reentry(Reentry),
}

impl WalkStop {
    /// The medium scatterings before the stop.
    pub fn scatterings(&self) -> u32 {
        match self {
            WalkStop::Surface(s) => s.scatterings,
            WalkStop::Reentry(r) => r.scatterings,
        }
    }
}

/// Where a walk that stops at re-entries met the medium again: the ray (from the point where it left the medium)
/// that is about to enter, the throughput up to there and the medium scatterings before.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Reentry {
    pub o: DVec3,
    pub d: DVec3,
    pub throughput: Rgb,
    pub scatterings: u32,
}

/// Where a walk that does not bounce off surfaces ended on one.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SurfaceStop {
    /// The hit point, the plane's normal on the side the path came from, and the plane's index.
    pub x: DVec3,
    pub n: DVec3,
    pub plane: usize,
    /// The path's throughput up to the hit, and its medium scatterings.
    pub throughput: Rgb,
    pub scatterings: u32,
}

/// Where the ray being traced was sampled, for crediting the emission it finds on an area or environment light:
/// the vertex it left, the solid-angle pdf of its direction there (`None` for a camera ray: it is the only
/// technique that sees a light directly) and the term that vertex's light goes to.
#[derive(Debug, Clone, Copy)]
struct RayOrigin {
    x: DVec3,
    pdf: Option<f64>,
    term: Term,
    /// Where the ray left a dielectric sphere or box by one refraction since `x` (the only interface event a light
    /// sample through it also makes); any other interface event sets `pdf` to `None` instead.
    exit: Option<DVec3>,
}

impl RayOrigin {
    fn new(x: DVec3, pdf: Option<f64>, term: Term) -> Self {
        Self {
            x,
            pdf,
            term,
            exit: None,
        }
    }

    /// The weight of emission found by this ray at `y` on light `light` (`None`: the environment), against
    /// the light's own sample at `x` (the balance heuristic; 1 for a camera ray, and 1 for the environment
    /// seen through a dielectric, which no light sample reaches).
    fn emission_weight(
        &self,
        scene: &RenderScene,
        light: Option<usize>,
        d: DVec3,
        y: DVec3,
    ) -> f64 {
        let Some(p) = self.pdf else { return 1.0 };
        let light_pdf = match (light, self.exit) {
            (Some(i), None) => scene.lights[i].pdf_toward(self.x, d, (y - self.x).length()),
            (None, None) => 1.0 / (4.0 * std::f64::consts::PI),
            (Some(i), Some(q)) => refracted_light_pdf(scene, &scene.lights[i], self.x, q, y),
            (None, Some(_)) => return 1.0,
        };
        balance_weight(p, light_pdf)
    }
}

/// The solid-angle density at `x` (inside a dielectric sphere or box) with which the scene's light sample picks the
/// refracted path through `q` to the point `y` of an area light: its area density over dω_x/dA_y.
fn refracted_light_pdf(scene: &RenderScene, light: &Light, x: DVec3, q: DVec3, y: DVec3) -> f64 {
    let (Some(ior), Some(refractor)) = (scene.ior, Refractor::of(&scene.boundary)) else {
        return 0.0;
    };
    let Some((n_y, density)) = light.surface_density_at(y) else {
        return 0.0;
    };
    let Some(path) = refractor.path_through(ior, x, y, q) else {
        return 0.0;
    };
    let cos_y = (q - y).normalize().dot(n_y);
    if cos_y > 0.0 {
        density / (path.spread * cos_y)
    } else {
        0.0
    }
}

/// A ray along `d` meeting the dielectric boundary at `p`: reflected or refracted by Fresnel's odds
/// ([`cross_interface`]), and started a ray offset off the surface on the side it goes to.
pub(super) fn cross_dielectric(
    scene: &RenderScene,
    p: DVec3,
    d: DVec3,
    ior: f64,
    rng: &mut Sampler,
) -> (DVec3, DVec3, bool) {
    let n = boundary_normal(&scene.boundary, p);
    let (d_new, same_side) = cross_interface(d, n, ior, rng.random());
    let side = if d_new.dot(n) > 0.0 { 1.0 } else { -1.0 };
    (p + n * (side * scene.ray_offset), d_new, !same_side)
}

/// One path from (o, d) within `limits` (roulette from `config`): its contributions sorted by term, and where it
/// stopped on a surface if `limits` does not bounce, or at the medium if it stops at re-entries.
///
/// Area and environment lights are reached two ways, weighted by the balance heuristic: by the light's sample at
/// each vertex, and by the next ray (phase or cosine sampled) meeting the light. Where the walk does not trace
/// the next ray (the last useful scattering, a surface it stops at) the light's sample counts whole.
/// (A long function: one loop over the path's events, kept whole; split, its state would travel through every
/// piece.)
pub(crate) fn walk(
    scene: &RenderScene,
    mut o: DVec3,
    mut d: DVec3,
    config: &RenderConfig,
    limits: &PathLimits,
    rng: &mut Sampler,
) -> (PerTerm<Rgb>, Option<WalkStop>) {
    let mut out = PerTerm::<Rgb>::default();
    // One hero channel samples the whole path; the other channels are weighted by path-level MIS.
    let mut beta = SpectralThroughput::start(rng);
    let mut scatterings = 0u32;
    let mut had_surface = false;
    // Interactions so far (scatterings, surface bounces, dielectric reflections and refractions), for the cap of
    // a Mitsuba scene's max_depth: the light of the k-th counts while k < max_depth.
    let mut interactions = 0u32;
    let max_depth = config.max_depth.unwrap_or(u32::MAX);
    if max_depth == 0 {
        return (out, None);
    }
    let last_useful = limits.last_useful_scattering();
    // Behind a dielectric boundary a light sample cannot reach the light that reflects inside before it meets x:
    // the walk goes on from its last useful scattering to the next one, so that its ray finds that light (and the
    // rest, weighed against the light samples by the balance heuristic), and ends there.
    let seeks_light_after_last = scene.ior.is_some() && last_useful < u32::MAX;
    // One flight more after the last useful scattering, to see whether the path leaves the medium and comes back.
    let seeks_reentry = limits.stop_at_reentry && scene.ior.is_none();
    let mut from = RayOrigin::new(o, None, Term::Surface);
    // Every iteration moves the path on; 100 000 of them is a path that cannot end (a guard, never reached in tests).
    for depth in 0..100_000 {
        let surface = scene.nearest_surface(o, d, f64::INFINITY);
        let emitter = scene.nearest_emitter(o, d, surface.map_or(f64::INFINITY, |s| s.0));
        let surface = surface.filter(|_| emitter.is_none());
        let t_stop = emitter.or(surface).map_or(f64::INFINITY, |s| s.0);
        let mut scattered = false;
        if let Some((t0, t1)) =
            boundary_interval(&scene.boundary, o, d).filter(|&(t0, _)| t0 < t_stop)
        {
            if seeks_reentry && scatterings > 0 && t0 > 0.0 {
                // Back at the medium from outside after a scattering. What this ray meets past the medium is
                // the light that the last vertex's light sample is weighed against: counted here.
                if scatterings < last_useful && surface.is_none() && limits.wants[from.term] {
                    let radiance = match emitter {
                        Some((_, i)) => scene.lights[i].radiance_toward(d),
                        None => scene.environment().unwrap_or(Rgb::ZERO),
                    };
                    if radiance != Rgb::ZERO {
                        let w =
                            from.emission_weight(scene, emitter.map(|e| e.1), d, o + d * t_stop);
                        let tr = scene
                            .sigma_t
                            .transmittance(scene.length_in_medium(o, d, t_stop));
                        out[from.term] += (beta.value() * tr * radiance * w).finite_or_zero();
                    }
                }
                let stop = Reentry {
                    o,
                    d,
                    throughput: beta.value(),
                    scatterings,
                };
                return (out, Some(WalkStop::Reentry(stop)));
            }
            if let Some(ior) = scene.ior
                && t0 > 0.0
            {
                // From outside onto a dielectric boundary: reflected or refracted there.
                (o, d, _) = cross_dielectric(scene, o + d * t0, d, ior, rng);
                from.pdf = None;
                interactions += 1;
                if interactions >= max_depth {
                    break;
                }
                continue;
            }
            let t_end = t1.min(t_stop);
            let s = beta.free_flight(scene, rng);
            if t0 + s < t_end {
                if scatterings >= limits.max_scatterings
                    || ((seeks_light_after_last || seeks_reentry) && scatterings >= last_useful)
                {
                    break;
                }
                interactions += 1;
                if interactions >= max_depth {
                    break;
                }
                beta.scatter_after(scene, s);
                o += d * (t0 + s);
                scatterings += 1;
                scattered = true;
                let term = Term::of_scattering(scatterings, had_surface);
                let traces_on = scatterings < last_useful || seeks_light_after_last;
                // Next-event estimation to every light. Behind a dielectric boundary a light sample passes it
                // once more, one interaction more toward the depth cap (as the ray that leaves would count it).
                let refracts = scene.ior.is_some() as u32;
                if limits.wants[term] && interactions + refracts < max_depth {
                    let b = beta.value();
                    for inc in scene.incident(o, rng) {
                        let phase = scene.phase_eval(inc.to_light.dot(d));
                        let w = match inc.pdf {
                            Some(p) if traces_on => balance_weight(p, phase.mean()),
                            _ => 1.0,
                        };
                        let v = b * phase * inc.value * w;
                        out[term] += v.finite_or_zero();
                    }
                }
                let d_in = d;
                d = beta.scatter_direction(scene, d, rng);
                from = RayOrigin::new(o, Some(scene.phase_eval(d.dot(d_in)).mean()), term);
            } else {
                let len = t_end - t0;
                let tr = scene.sigma_t.transmittance(len);
                beta.step(tr, tr);
                if t_end < t_stop {
                    // Left the medium before any surface: continue from the exit point (a dielectric boundary
                    // reflects or refracts it there).
                    o += d * t_end;
                    if let Some(ior) = scene.ior {
                        let p = o;
                        let refracted;
                        (o, d, refracted) = cross_dielectric(scene, p, d, ior, rng);
                        interactions += 1;
                        if interactions >= max_depth {
                            break;
                        }
                        // One refraction out of the boundary is what a light sample through it makes too.
                        let sampled = scene.refracted_light_samples
                            && Refractor::of(&scene.boundary).is_some();
                        if refracted && sampled && from.exit.is_none() {
                            from.exit = Some(p);
                        } else {
                            from.pdf = None;
                        }
                    }
                    continue_path(&mut beta, depth, config, rng);
                    if beta.is_zero() {
                        break;
                    }
                    continue;
                }
            }
        }
        if !scattered {
            if seeks_reentry && scatterings >= last_useful {
                // The flight after the last useful scattering left the medium for good.
                break;
            }
            if surface.is_none() {
                // The ray ends on an area light or leaves to the environment.
                let light = emitter.map(|e| e.1);
                let radiance = match emitter {
                    Some((_, i)) => scene.lights[i].radiance_toward(d),
                    None => scene.environment().unwrap_or(Rgb::ZERO),
                };
                if limits.wants[from.term] && radiance != Rgb::ZERO {
                    let y = o + d * t_stop;
                    let w = from.emission_weight(scene, light, d, y);
                    out[from.term] += (beta.value() * radiance * w).finite_or_zero();
                }
                break;
            }
            let Some((t, i)) = surface else { break };
            interactions += 1;
            if interactions >= max_depth {
                break;
            }
            let plane = scene.planes[i];
            o += d * t;
            let n = facing_normal(&plane, d);
            let term = if scatterings == 0 && !had_surface {
                Term::Surface
            } else {
                Term::Indirect
            };
            let traces_on = limits.bounce_surfaces && scatterings < last_useful;
            if limits.wants[term] {
                let at = (&plane, o, n);
                add_direct_reflection(&mut out[term], scene, at, beta.value(), traces_on, rng);
            }
            had_surface = true;
            if !limits.bounce_surfaces {
                let stop = SurfaceStop {
                    x: o,
                    n,
                    plane: i,
                    throughput: beta.value(),
                    scatterings,
                };
                return (out, Some(WalkStop::Surface(stop)));
            }
            d = cosine_bounce(n, rng);
            from = RayOrigin::new(o, Some(bounce_pdf(n, d)), term);
            o += n * scene.ray_offset;
            // The cosine-weighted pdf is the same for every channel.
            beta.step(plane.albedo, Rgb::ONE);
        }
        if scatterings >= last_useful && !seeks_light_after_last && !seeks_reentry {
            break;
        }
        continue_path(&mut beta, depth, config, rng);
        if beta.is_zero() {
            break;
        }
    }
    (out, None)
}
