//! The fast method's light that leaves the medium and comes back to it without meeting a surface: across a
//! torus's hole, between a blob's lobes. J is a field of the infinite medium, so the order ≥ 3 term from the
//! lights' entry points holds none of it (on the thick torus the path tracer's order 3+ loses 4 % inside and
//! 13 % at the silhouette without it). Only a medium that sees itself has it
//! ([`crate::scene::RenderScene::self_visible`]: a mesh that is not convex, index-matched); elsewhere nothing
//! here runs.
//!
//! Each such path is counted once, split by j, the scatterings between its last re-entry and the camera (the
//! camera-side scatterings before the walk from the camera first leaves the medium and comes back):
//!
//! 1. **j = 1 or 2**: the camera walk of orders 1–2 ([`super::path::walk`]) stops where it comes back to the
//!    medium (tracing one flight more after its second scattering to find out), and there the fast method traces
//!    the ray on, every medium term of it: its m scatterings make the path's order j + m. The light the ray
//!    meets past the medium is the walk's own (weighed against its light sample), counted before it stops.
//! 2. **j ≥ 3**: each camera-driven entry point gathers, besides the lights, the medium's light along one
//!    cosine-weighted direction ([`Emitters::Lights`]'s `returning`): every medium term the fast method sees
//!    along it, with J and the boundary model from the entry point to the camera segment (three scatterings or
//!    more after the re-entry).
//!
//! The indirect term (a plane bounce somewhere on the path) is split alike: its camera walk
//! ([`super::indirect`]) stops where it comes back and the ray is traced on for its indirect light; its entry
//! points gather, besides the planes they see, the planes seen through the medium and the medium's light after
//! a plane along one more cosine-weighted direction ([`AFTER_PLANES`]), and leave to that gather the
//! directions in which the medium hides a plane.
//!
//! The rays traced on take one entry point each, and gather the returning light of their own once more
//! ([`RETURNS`]): a path keeps its first two returns to the medium. On the thick torus (networks, 30 s each)
//! one return left order 3+ at 0.948 of the path tracer's in the concave region, two 0.977 at the same cost,
//! three 0.982 at 10 % fewer frames.
//!
//! [`Emitters::Lights`]: super::order3::Emitters::Lights

use glam::DVec3;

use super::fast::{FastFrame, FastScratch};
use super::path::Reentry;
use crate::config::{Method, MsSource, RenderConfig};
use crate::geometry::boundary_interval;
use crate::sampler::Sampler;
use crate::scene::{RenderScene, Rgb};
use crate::terms::{PerTerm, TERMS, Term};

/// Whether a render gathers the medium's light that comes back to it: the fast method with J from a table or
/// the networks, asked for ([`RenderConfig::returning_light`]), in an index-matched medium that sees itself.
pub fn gathers_returning_light(scene: &RenderScene, ms: &MsSource, config: &RenderConfig) -> bool {
    config.method == Method::Fast
        && config.returning_light
        && scene.self_visible
        && scene.ior.is_none()
        && ms.is_precomputed()
}

/// The medium's terms of a ray traced on (in [`crate::terms::TERMS`]' order): order 1 and orders 2–3+, as asked.
const fn medium_terms(order1: bool, rest: bool) -> PerTerm<bool> {
    PerTerm([false, order1, rest, rest, false])
}

/// Every medium term without a surface bounce (orders 1, 2 and 3+): the light a camera ray's entry point gathers
/// from the medium for the order ≥ 3 term.
pub(super) const MEDIUM_TERMS: PerTerm<bool> = medium_terms(true, true);
/// The indirect term alone: what the indirect term's camera walk gathers where it comes back to the medium.
pub(super) const INDIRECT_TERM: PerTerm<bool> = PerTerm([false, false, false, false, true]);
/// The planes' light, seen directly or through the medium, and the medium's light after a plane: what the
/// indirect term's entry points gather from a medium in front of them (a ray's surface term is a plane it sees).
pub(super) const AFTER_PLANES: PerTerm<bool> = PerTerm([true, false, false, false, true]);

/// Rays traced on, for plane bounces or returns, after which a ray gathers no returning light of its own: a path
/// keeps its first two returns to the medium.
pub(super) const RETURNS: u32 = 2;

impl FastFrame<'_> {
    /// Whether a ray after `bounces` rays traced on gathers the returning light.
    pub(super) fn gathers_returning(&self, bounces: u32) -> bool {
        self.returning && bounces < RETURNS
    }

    /// Part (1) of the module docs: the light of the ray on which the camera walk came back to the medium after
    /// `r.scatterings` (1 or 2) scatterings, added to the `want`ed terms of `out` by the path's order.
    pub(super) fn light_after_reentry(
        &self,
        r: &Reentry,
        want: &PerTerm<bool>,
        bounces: u32,
        rng: &mut Sampler,
        out: &mut PerTerm<Rgb>,
        scratch: &mut FastScratch,
    ) {
        let j = r.scatterings;
        let first = Term::of_scattering(j + 1, false);
        let inner = medium_terms(want[first], want[Term::Order3Plus]);
        let clock = scratch.seconds.start();
        let nested = scratch.nested.get_or_insert_with(Default::default);
        let seen = self.trace(r.o, r.d, &inner, bounces + 1, rng, nested);
        out[first] += r.throughput * seen[Term::Order1];
        out[Term::Order3Plus] += r.throughput * (seen[Term::Order2] + seen[Term::Order3Plus]);
        scratch.seconds.add(Term::Order3Plus, clock, 1.0);
    }

    /// Part (2) of the module docs: the radiance that the medium sends back along −ω to the point `o` just
    /// outside its boundary, the sum of the fast method's `terms` of the ray (o, ω); zero where that ray does not
    /// meet the medium first.
    pub(super) fn returning_radiance(
        &self,
        o: DVec3,
        w: DVec3,
        terms: &PerTerm<bool>,
        bounces: u32,
        rng: &mut Sampler,
        scratch: &mut FastScratch,
    ) -> Rgb {
        let Some((t0, _)) =
            boundary_interval(&self.scene.boundary, o, w).filter(|&(t0, _)| t0 > 0.0)
        else {
            return Rgb::ZERO;
        };
        if self.scene.nearest_surface(o, w, t0).is_some() {
            return Rgb::ZERO;
        }
        let seen = self.trace(o, w, terms, bounces + 1, rng, scratch);
        TERMS.iter().filter(|&&t| terms[t]).map(|&t| seen[t]).sum()
    }

    /// Part (1) for the indirect term: the light from the planes on the ray on which the indirect term's camera
    /// walk came back to the medium.
    pub(super) fn indirect_after_reentry(
        &self,
        r: &Reentry,
        bounces: u32,
        rng: &mut Sampler,
        scratch: &mut FastScratch,
    ) -> Rgb {
        let nested = scratch.nested.get_or_insert_with(Default::default);
        r.throughput
            * self.trace(r.o, r.d, &INDIRECT_TERM, bounces + 1, rng, nested)[Term::Indirect]
    }
}
