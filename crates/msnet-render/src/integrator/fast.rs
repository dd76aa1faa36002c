//! The fast method for one camera ray: the surface it sees lit directly, then on its segment through the medium
//! order 1 (single scattering), order 2 (the first segments of the light paths as VRLs) and order ≥ 3 (the later
//! segments as VRLs, or the light paths' entry points as dirac sources of the precomputed solution). Each term's
//! estimator lives in its own file; this one decides which run and times them.

use std::time::Instant;

use crate::sampler::{INDIRECT_WINDOW, ORDER3_WINDOW, Sampler};
use glam::DVec3;
use rand::RngExt;

use super::entry_points::RadialProfile;
use super::images::ImagePlanes;
use super::light_paths::LightPath;
use super::order3::{
    Emitters, Field, NetworkScratch, order3_from_entry_samples, order3_from_light_paths,
    order3_from_scattering_vertices,
};
use super::path::{PathLimits, WalkStop, walk};
use super::returning::MEDIUM_TERMS;
use super::segment::{CameraSegment, camera_segments};
use super::single::single_scattering;
use super::surface::{add_direct_reflection, facing_normal};
use super::through_interface::camera_interface_path;
use super::vrl::lit_by_vrls;
use crate::config::{IndirectEstimator, LowOrders, MsSource, RenderConfig, SourceSampling};
use crate::scene::{RenderScene, Rgb};
use crate::terms::{PerTerm, TERMS, Term};

/// What every camera ray of a frame shares: the scene, the configuration, J's source and the frame's light paths.
pub(crate) struct FastFrame<'a> {
    pub scene: &'a RenderScene,
    pub ms: &'a MsSource,
    pub config: &'a RenderConfig,
    /// First in-medium segments (order-2 VRLs, order ≥ 3 dirac sources).
    pub paths: &'a [LightPath],
    /// Later segments: order ≥ 3 VRLs for [`MsSource::VrlAllOrders`]; with exact first bounces (K > 1,
    /// [`RenderConfig::exact_bounces`]) segments 2…K, VRLs of orders 3…K + 1 whose K-th are the table's sources.
    pub later: &'a [LightPath],
    /// The boundary model's image planes (`None`: the infinite model).
    pub images: Option<ImagePlanes>,
    /// The radial profile of camera-driven entry points.
    pub profile: RadialProfile,
    /// Where the order ≥ 3 term takes its sources in this scene ([`RenderConfig::sources_for`]).
    pub sources: SourceSampling,
    /// The terms the configuration asks for (looked up once per frame, not per ray).
    pub want: PerTerm<bool>,
    /// Whether the camera rays gather the medium's light that comes back to it ([`super::returning`]).
    pub returning: bool,
}

/// Per-thread state of the fast method: buffers and the seconds spent per term.
#[derive(Debug, Default)]
pub(crate) struct FastScratch {
    pub network: NetworkScratch,
    pub seconds: TermTimes,
    /// The buffers of the indirect term's rays off a plane that start while `network` holds a camera ray's
    /// sources (created on first use, then reused).
    pub nested: Option<Box<FastScratch>>,
    /// The buffers of the rays that gather the medium's returning light for the indirect term's entry points,
    /// which start while `nested` holds a ray off a plane.
    pub returning: Option<Box<FastScratch>>,
}

/// Seconds spent per term, measured on the pixels whose `on` is set (a systematic sample: reading the clock
/// around every term of every pixel cost 7 % of the fast method's time, measured with perf). The frame loop
/// scales the sums to the wall time, so only their shares matter.
#[derive(Debug, Default)]
pub(crate) struct TermTimes {
    pub seconds: PerTerm<f64>,
    pub on: bool,
}

impl TermTimes {
    /// A clock for this pixel, if it is timed.
    #[inline]
    pub fn start(&self) -> Option<Instant> {
        self.on.then(Instant::now)
    }

    /// Add the time since `clock` to `term`, times `share`.
    #[inline]
    pub fn add(&mut self, term: Term, clock: Option<Instant>, share: f64) {
        if let Some(c) = clock {
            self.seconds[term] += c.elapsed().as_secs_f64() * share;
        }
    }
}

/// Entry points per camera segment for a ray after `bounces` plane bounces: the configured count for camera rays,
/// one for the rays of the indirect term off a plane (each is averaged with many others over the plane's pixels,
/// so more samples per ray buy less than more rays).
pub(super) fn entry_samples(samples: usize, bounces: u32) -> usize {
    if bounces == 0 { samples } else { 1 }
}

/// Where a ray stops on a plane or an area light: the distance and the index.
type Stop = (f64, usize);

/// What the ray (o, d) meets outside the medium, times `tr`: the `surface` (a plane's index and distance) lit
/// directly, else the `emitter` it meets or the environment where `lights_seen` (a camera ray; a ray off a plane
/// that meets a light is the plane's light sample, counted there).
fn seen_outside(
    scene: &RenderScene,
    (o, d): (DVec3, DVec3),
    (surface, emitter): (Option<Stop>, Option<Stop>),
    tr: Rgb,
    lights_seen: bool,
    rng: &mut Sampler,
) -> Rgb {
    let mut v = Rgb::ZERO;
    if let Some((t, i)) = surface {
        let plane = scene.planes[i];
        let at = (&plane, o + d * t, facing_normal(&plane, d));
        add_direct_reflection(&mut v, scene, at, tr, false, rng);
    } else if lights_seen {
        let radiance = match emitter {
            Some((_, i)) => scene.lights[i].radiance_toward(d),
            None => scene.environment().unwrap_or(Rgb::ZERO),
        };
        v += radiance * tr;
    }
    v
}

/// Run `f` if `term` is wanted, adding its value to `out[term]` and its time to `seconds[term]`.
fn timed(
    wanted: bool,
    term: Term,
    out: &mut PerTerm<Rgb>,
    seconds: &mut TermTimes,
    f: impl FnOnce() -> Rgb,
) {
    if wanted {
        let clock = seconds.start();
        let v = f();
        out[term] += v;
        seconds.add(term, clock, 1.0);
    }
}

impl FastFrame<'_> {
    /// The fast method's terms for the camera ray (o, d).
    pub fn radiance(
        &self,
        o: DVec3,
        d: DVec3,
        rng: &mut Sampler,
        scratch: &mut FastScratch,
    ) -> PerTerm<Rgb> {
        self.trace(o, d, &self.want, 0, rng, scratch)
    }

    /// The `want`ed terms for the ray (o, d), traced on after `bounces` plane bounces or returns to the medium (0
    /// for a camera ray; the indirect term traces the rays that leave a plane with every term wanted, the
    /// returning light those that come back to the medium, [`super::returning`]).
    pub(super) fn trace(
        &self,
        o: DVec3,
        d: DVec3,
        want: &PerTerm<bool>,
        bounces: u32,
        rng: &mut Sampler,
        scratch: &mut FastScratch,
    ) -> PerTerm<Rgb> {
        let scene = self.scene;
        if let Some(ior) = scene.ior {
            return self.trace_through_interface(ior, o, d, want, rng, scratch);
        }
        let mut out = PerTerm::<Rgb>::default();
        let surface = scene.nearest_surface(o, d, f64::INFINITY);
        let emitter = scene.nearest_emitter(o, d, surface.map_or(f64::INFINITY, |s| s.0));
        let surface = surface.filter(|_| emitter.is_none());
        let t_surf = emitter.or(surface).map_or(f64::INFINITY, |s| s.0);

        // Surfaces seen directly, shadowed by the medium; area lights and the environment seen by a camera ray
        // (a ray off a plane that meets a light is the plane's light sample, counted there).
        timed(
            want[Term::Surface],
            Term::Surface,
            &mut out,
            &mut scratch.seconds,
            || {
                let tr = scene
                    .sigma_t
                    .map(|s| (-s * scene.length_in_medium(o, d, t_surf)).exp());
                seen_outside(scene, (o, d), (surface, emitter), tr, bounces == 0, rng)
            },
        );
        let segments = camera_segments(scene, o, d, t_surf);
        for (i, seg) in segments.iter().enumerate() {
            self.low_orders((seg, i == 0), want, bounces, rng, &mut out, scratch);
            self.order3((seg, i == 0), want, bounces, rng, &mut out, scratch);
        }
        if want[Term::Indirect] && !scene.planes.is_empty() {
            if bounces == 0 {
                rng.enter(INDIRECT_WINDOW, 0, 1);
            }
            let Some(weight) = self.indirect_weight(bounces, rng) else {
                return out;
            };
            let clock = scratch.seconds.start();
            let v = match self.config.indirect {
                IndirectEstimator::Path if bounces == 0 => {
                    let limits = PathLimits::for_terms(PerTerm::from_fn(|t| t == Term::Indirect));
                    walk(scene, o, d, self.config, &limits, rng).0[Term::Indirect]
                }
                _ => self.indirect((o, d), surface, &segments, bounces, rng, scratch),
            };
            out[Term::Indirect] += v * weight;
            scratch.seconds.add(Term::Indirect, clock, 1.0);
        }
        out
    }

    /// Whether a ray after `bounces` plane bounces takes the indirect term this frame, and its weight: a camera
    /// ray with probability [`RenderConfig::indirect_rate`] q, weighted 1/q (unbiased; no random number is drawn
    /// at q = 1), the rays of the indirect term itself always.
    fn indirect_weight(&self, bounces: u32, rng: &mut Sampler) -> Option<f64> {
        let q = self.config.indirect_rate;
        if bounces > 0 || q >= 1.0 {
            return Some(1.0);
        }
        (rng.random::<f64>() < q).then(|| 1.0 / q)
    }

    /// The `want`ed terms for the camera ray (o, d) behind a dielectric boundary of index `ior`: the surfaces and
    /// lights it sees through and in the boundary ([`camera_interface_path`]), order ≥ 3 on each of its pieces
    /// inside, and orders 1–2 and the indirect term by the path tracer's walk, which refracts as the ray does.
    fn trace_through_interface(
        &self,
        ior: f64,
        o: DVec3,
        d: DVec3,
        want: &PerTerm<bool>,
        rng: &mut Sampler,
        scratch: &mut FastScratch,
    ) -> PerTerm<Rgb> {
        let scene = self.scene;
        let mut out = PerTerm::<Rgb>::default();
        let path = camera_interface_path(scene, ior, o, d, rng);
        timed(
            want[Term::Surface],
            Term::Surface,
            &mut out,
            &mut scratch.seconds,
            || {
                let Some((o, d, beta)) = path.exit else {
                    return Rgb::ZERO;
                };
                let surface = scene.nearest_surface(o, d, f64::INFINITY);
                let emitter = scene.nearest_emitter(o, d, surface.map_or(f64::INFINITY, |s| s.0));
                let surface = surface.filter(|_| emitter.is_none());
                seen_outside(scene, (o, d), (surface, emitter), beta, true, rng)
            },
        );
        let wants = PerTerm::from_fn(|t| matches!(t, Term::Order1 | Term::Order2) && want[t]);
        if wants[Term::Order1] || wants[Term::Order2] {
            let limits = PathLimits {
                wants,
                max_scatterings: u32::MAX,
                bounce_surfaces: false,
                stop_at_reentry: false,
            };
            self.timed_walk(o, d, &limits, rng, &mut out, &mut scratch.seconds);
        }
        for (i, seg) in path.segments.iter().enumerate() {
            self.order3((seg, i == 0), want, 0, rng, &mut out, scratch);
        }
        if want[Term::Indirect]
            && !scene.planes.is_empty()
            && let Some(weight) = self.indirect_weight(0, rng)
        {
            let limits = PathLimits::for_terms(PerTerm::from_fn(|t| t == Term::Indirect));
            let mut indirect = PerTerm::<Rgb>::default();
            self.timed_walk(o, d, &limits, rng, &mut indirect, &mut scratch.seconds);
            out[Term::Indirect] += indirect[Term::Indirect] * weight;
        }
        out
    }

    /// The path tracer's walk from (o, d) within `limits`, its terms added to `out` and its time split among them
    /// by their shares of the light; where it stopped.
    fn timed_walk(
        &self,
        o: DVec3,
        d: DVec3,
        limits: &PathLimits,
        rng: &mut Sampler,
        out: &mut PerTerm<Rgb>,
        seconds: &mut TermTimes,
    ) -> Option<WalkStop> {
        let clock = seconds.start();
        let (v, stop) = walk(self.scene, o, d, self.config, limits, rng);
        let total: f64 = TERMS
            .iter()
            .filter(|&&t| limits.wants[t])
            .map(|&t| v[t].iter().sum::<f64>())
            .sum();
        let count = TERMS.iter().filter(|&&t| limits.wants[t]).count() as f64;
        for &t in TERMS.iter().filter(|&&t| limits.wants[t]) {
            out[t] += v[t];
            let share = if total > 0.0 {
                v[t].iter().sum::<f64>() / total
            } else {
                1.0 / count
            };
            seconds.add(t, clock, share);
        }
        stop
    }

    /// Orders 1 and 2 on the camera segment (`first`: the ray's first), by the configured estimator; rays that left a plane (`bounces` > 0)
    /// always take a camera walk: one walk costs what one VRL evaluation costs, while the VRL estimator loops
    /// over every light path of the frame, and each such ray is averaged with many others anyway.
    fn low_orders(
        &self,
        (seg, first): (&CameraSegment, bool),
        want: &PerTerm<bool>,
        bounces: u32,
        rng: &mut Sampler,
        out: &mut PerTerm<Rgb>,
        scratch: &mut FastScratch,
    ) {
        let (scene, config) = (self.scene, self.config);
        // The walk also finds where a path comes back to the medium after one or two scatterings, for order 3+
        // ([`super::returning`]): a camera ray's walk stops there and the light from there on is traced apart.
        let returning = first && want[Term::Order3Plus] && self.gathers_returning(bounces);
        let seconds = &mut scratch.seconds;
        let sigma_bar = scene.mean_sigma_t();
        let estimator = if bounces > 0 {
            LowOrders::Path
        } else {
            config.low_orders
        };
        match estimator {
            LowOrders::Vrl => {
                timed(want[Term::Order1], Term::Order1, out, seconds, || {
                    single_scattering(scene, seg, sigma_bar, rng)
                });
                timed(want[Term::Order2], Term::Order2, out, seconds, || {
                    lit_by_vrls(scene, self.paths, seg, sigma_bar, config.vrl_sampling, rng)
                });
                if returning {
                    // A walk that adds nothing itself (the VRLs have orders 1–2), for the returns alone.
                    let limits = PathLimits {
                        wants: PerTerm::default(),
                        max_scatterings: u32::MAX,
                        bounce_surfaces: false,
                        stop_at_reentry: true,
                    };
                    let stop = self.timed_walk(seg.o, seg.d, &limits, rng, out, seconds);
                    if let Some(WalkStop::Reentry(r)) = stop {
                        let only = PerTerm::from_fn(|t| t == Term::Order3Plus);
                        self.light_after_reentry(&r, &only, bounces, rng, out, scratch);
                    }
                }
            }
            // The walk follows the camera ray through all of its segments: once, from the first.
            LowOrders::Path if !first => {}
            LowOrders::Path => {
                let wants =
                    PerTerm::from_fn(|t| matches!(t, Term::Order1 | Term::Order2) && want[t]);
                if !wants[Term::Order1] && !wants[Term::Order2] && !returning {
                    return;
                }
                let limits = PathLimits {
                    wants,
                    max_scatterings: u32::MAX,
                    bounce_surfaces: false,
                    stop_at_reentry: returning,
                };
                // The path's two scatterings are timed together; the time is split by the terms' shares.
                let stop = self.timed_walk(seg.o, seg.d, &limits, rng, out, seconds);
                if let Some(WalkStop::Reentry(r)) = stop {
                    self.light_after_reentry(&r, want, bounces, rng, out, scratch);
                }
            }
        }
    }

    /// Order ≥ 3 on the camera segment: the light paths' later segments as VRLs, or the precomputed solution from
    /// light-driven or camera-driven sources.
    fn order3(
        &self,
        (seg, first): (&CameraSegment, bool),
        want: &PerTerm<bool>,
        bounces: u32,
        rng: &mut Sampler,
        out: &mut PerTerm<Rgb>,
        scratch: &mut FastScratch,
    ) {
        let (scene, config) = (self.scene, self.config);
        if !want[Term::Order3Plus] {
            return;
        }
        let sigma_bar = scene.mean_sigma_t();
        // The camera ray's first segment draws from the term's own window of the Sobol point.
        let window = (first && bounces == 0).then_some(ORDER3_WINDOW);
        let FastScratch {
            network,
            seconds,
            nested,
            ..
        } = scratch;
        // Entry points of a camera ray gather the medium's light that comes back to it too.
        let mut returning = |o: DVec3, w: DVec3, rng: &mut Sampler| -> Rgb {
            let nested = nested.get_or_insert_with(Default::default);
            self.returning_radiance(o, w, &MEDIUM_TERMS, bounces, rng, nested)
        };
        let exact_bounces = self.ms.is_precomputed() && config.exact_bounces > 1;
        let vrls = matches!(self.ms, MsSource::VrlAllOrders) || exact_bounces;
        timed(vrls, Term::Order3Plus, out, seconds, || {
            lit_by_vrls(scene, self.later, seg, sigma_bar, config.vrl_sampling, rng)
        });
        let field = Field {
            scene,
            ms: self.ms,
            planes: self.images.as_ref(),
        };
        timed(
            self.ms.is_precomputed(),
            Term::Order3Plus,
            out,
            seconds,
            || match self.sources {
                SourceSampling::LightPaths if exact_bounces => {
                    let last = config.exact_bounces - 1;
                    order3_from_scattering_vertices(
                        &field,
                        self.later.iter().filter(|p| p.scatterings == last),
                        seg,
                        sigma_bar,
                        rng,
                        network,
                    )
                }
                SourceSampling::LightPaths => {
                    order3_from_light_paths(&field, self.paths, seg, sigma_bar, rng, network)
                }
                SourceSampling::Camera { samples } => order3_from_entry_samples(
                    &field,
                    &self.profile,
                    (entry_samples(samples, bounces), window),
                    Emitters::Lights(
                        self.gathers_returning(bounces)
                            .then_some(&mut returning as &mut dyn FnMut(_, _, &mut Sampler) -> Rgb),
                    ),
                    seg,
                    rng,
                    network,
                ),
            },
        );
    }
}
