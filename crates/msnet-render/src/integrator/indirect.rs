//! The fast method's indirect term: light that passes between the planes and the medium, or bounces off two
//! planes (the path tracer's `indirect`, DESIGN.md §2 and §6). Every such path is counted once, split by what the
//! camera ray does first:
//!
//! 1. **The camera ray reaches a plane without scattering** (through the medium or past it): the plane reflects
//!    the light that arrives at it by any way except straight from a light (that is the surface term). One
//!    cosine-weighted direction ω from the shading point y, and along it everything the fast method computes for
//!    a camera ray, every term included (so a plane lit by another plane, or by the medium's glow, counts):
//!
//!    ```text
//!    L_ind ≈ T_cam(y) · albedo · Σ_terms L_fast(y, ω) / q,   ω ~ cos θ / π,
//!    ```
//!
//!    (albedo/π · cos θ over the pdf cos θ/π is the albedo), with Russian roulette q = max albedo from the
//!    second bounce on ([`MAX_PLANE_BOUNCES`] caps a path between parallel planes).
//! 2. **The camera ray scatters in the medium first, then the light reaches it from a plane**:
//!    - after one or two scatterings: a camera walk ([`super::path::walk`]) that stops at its third scattering
//!      or at the first plane, where it adds the plane's reflection of the lights (the path tracer's own
//!      estimator) and, by (1)'s recursion, the rest of the plane's light;
//!    - after three or more: camera-driven entry points whose light comes from the planes
//!      ([`Emitters::Planes`]), with J and the boundary model of the order ≥ 3 term. The plane's light there is
//!      its reflection of the lights plus, for every entry point, the rest by (1)'s recursion: light that left
//!      the medium, bounced off the plane and came back (measured 5.3 ± 1.2 % of the indirect term of a 1 mm milk
//!      sphere on its floor; 22 % under the forward box). It was Russian roulette, one entry point in N with
//!      weight N: that multiplied a heavy-tailed estimate by N. In the forward box (g = 0.9) the indirect term's
//!      relative RMSE at 4 s, over six seeds, has the median 2.75 (2.22–3.91) without it against 4.57 (2.58–9.26)
//!      with it; on the thick and milk spheres and the thin slab it costs 10–15 % of the frames for the same
//!      error (two seeds each). On rays that already left a plane that
//!      rest is left out (a few per cent of a few per cent), and they take one entry point, not N. With VRLs for every order (no J) the
//!      camera walk goes on to any number of scatterings instead, and the whole term is unbiased (tested against
//!      the path tracer per pixel).
//!
//! **A departure from VRL renderers:** light paths do not bounce on planes. Emission is aimed at the medium's
//! bounding sphere, so light paths reach only the planes' area in the medium's shadow, not the whole lit floor
//! that shines into the medium; gathering from the camera side sees all of it.

use glam::DVec3;
use rand::RngExt;

use super::fast::{FastFrame, FastScratch, entry_samples};
use super::order3::{Emitters, Field, order3_from_entry_samples};
use super::path::{PathLimits, WalkStop, walk};
use super::returning::AFTER_PLANES;
use super::segment::CameraSegment;
use super::surface::{cosine_bounce, facing_normal};
use crate::config::{MsSource, SourceSampling};
use crate::sampler::{PLANE_ENTRY_WINDOW, Sampler};
use crate::scene::Rgb;
use crate::terms::{PerTerm, Term};

/// Plane bounces after which a path between planes ends (roulette ends almost all of them before).
pub const MAX_PLANE_BOUNCES: u32 = 8;

/// Entry points per camera segment for the planes' light when the order ≥ 3 term takes its sources from the
/// light paths (it has no entry-point count of its own then).
const PLANE_ENTRY_SAMPLES: usize = 4;

/// Camera-side scatterings that the camera walk of part (2) covers when J covers the rest.
const WALK_SCATTERINGS: u32 = 2;

impl FastFrame<'_> {
    /// The indirect term for the ray (o, d): its first plane hit `surface` and its segment in the medium `seg`,
    /// after `bounces` plane bounces.
    pub(super) fn indirect(
        &self,
        (o, d): (DVec3, DVec3),
        surface: Option<(f64, usize)>,
        segments: &[CameraSegment],
        bounces: u32,
        rng: &mut Sampler,
        scratch: &mut FastScratch,
    ) -> Rgb {
        let mut v = Rgb::ZERO;
        for (i, seg) in segments.iter().enumerate() {
            v += self.planes_then_medium(seg, i == 0, bounces, rng, scratch);
        }
        if let Some((t, i)) = surface {
            let plane = &self.scene.planes[i];
            let r = self.reflected(o + d * t, facing_normal(plane, d), i, bounces, rng, scratch);
            let cam_len = self.scene.length_in_medium(o, d, t);
            let sigma_t = self.scene.sigma_t;
            v += sigma_t.transmittance(cam_len) * r;
        }
        v
    }

    /// Part (2) of the module docs: light from the planes that scatters in the medium before reaching `seg`
    /// (the camera walk, which follows the ray through all its segments, from the `first` one only).
    fn planes_then_medium(
        &self,
        seg: &CameraSegment,
        first: bool,
        bounces: u32,
        rng: &mut Sampler,
        scratch: &mut FastScratch,
    ) -> Rgb {
        let scene = self.scene;
        let precomputed = self.ms.is_precomputed();
        let limits = PathLimits {
            wants: PerTerm::from_fn(|t| t == Term::Indirect),
            max_scatterings: if matches!(self.ms, MsSource::VrlAllOrders) {
                u32::MAX
            } else {
                WALK_SCATTERINGS
            },
            bounce_surfaces: false,
            // A camera ray's walk stops where it comes back to a medium that sees itself ([`super::returning`]).
            stop_at_reentry: self.gathers_returning(bounces),
        };
        let mut v = Rgb::ZERO;
        if first {
            let (walked, stop) = walk(scene, seg.o, seg.d, self.config, &limits, rng);
            v += walked[Term::Indirect];
            match stop.filter(|s| s.scatterings() > 0) {
                Some(WalkStop::Surface(stop)) => {
                    // The plane's light other than its reflection of the lights (that is in `walked`).
                    let r = self.reflected(stop.x, stop.n, stop.plane, bounces, rng, scratch);
                    v += stop.throughput * r;
                }
                Some(WalkStop::Reentry(r)) => {
                    v += self.indirect_after_reentry(&r, bounces, rng, scratch)
                }
                None => {}
            }
        }
        if precomputed {
            let samples = entry_samples(
                match self.sources {
                    SourceSampling::Camera { samples } => samples,
                    SourceSampling::LightPaths => PLANE_ENTRY_SAMPLES,
                },
                bounces,
            );
            let field = Field {
                scene,
                ms: self.ms,
                planes: self.images.as_ref(),
            };
            // The planes' light besides their reflection of the lights, for every entry point (module docs: a
            // roulette here made the estimate heavy-tailed). Only for camera rays: on rays that already left a
            // plane it is a second-order share of a few per cent.
            let nested = scratch.nested.get_or_insert_with(Default::default);
            let mut rest = |y: DVec3, n: DVec3, i: usize, rng: &mut Sampler| -> Rgb {
                if bounces > 0 {
                    return Rgb::ZERO;
                }
                self.reflected(y, n, i, bounces, rng, nested)
            };
            // And the medium's light that comes back to it after a plane ([`super::returning`]).
            let returning_scratch = scratch.returning.get_or_insert_with(Default::default);
            let mut returning = |o: DVec3, w: DVec3, rng: &mut Sampler| -> Rgb {
                self.returning_radiance(o, w, &AFTER_PLANES, bounces, rng, returning_scratch)
            };
            v += order3_from_entry_samples(
                &field,
                &self.profile,
                // The camera ray's first segment: its own window of the Sobol point per entry sample.
                (
                    samples,
                    (first && bounces == 0).then_some(PLANE_ENTRY_WINDOW),
                ),
                Emitters::Planes(
                    &mut rest,
                    self.gathers_returning(bounces)
                        .then_some(&mut returning as &mut dyn FnMut(_, _, &mut Sampler) -> Rgb),
                ),
                seg,
                rng,
                &mut scratch.network,
            );
        }
        v
    }

    /// What plane `i` reflects at `y` (normal `n` on the side looked from) of the light that reaches it other
    /// than straight from a light: albedo × what the fast method sees along one cosine-weighted direction, every
    /// term included, with Russian roulette from the second plane bounce of a path on.
    fn reflected(
        &self,
        y: DVec3,
        n: DVec3,
        i: usize,
        bounces: u32,
        rng: &mut Sampler,
        scratch: &mut FastScratch,
    ) -> Rgb {
        let albedo = self.scene.planes[i].albedo;
        let q = if bounces == 0 {
            1.0
        } else {
            albedo.iter().cloned().fold(0.0, f64::max).min(1.0)
        };
        if bounces >= MAX_PLANE_BOUNCES || !(q > 0.0) || (q < 1.0 && rng.random::<f64>() >= q) {
            return Rgb::ZERO;
        }
        let w = cosine_bounce(n, rng);
        // Every term of the bounced ray is indirect light here; its time is this term's time.
        let want = PerTerm::from_fn(|_| true);
        let seconds = std::mem::take(&mut scratch.seconds);
        let seen = self.trace(
            y + n * self.scene.ray_offset,
            w,
            &want,
            bounces + 1,
            rng,
            scratch,
        );
        scratch.seconds = seconds;
        albedo * seen.values().copied().sum::<Rgb>() / q
    }
}
