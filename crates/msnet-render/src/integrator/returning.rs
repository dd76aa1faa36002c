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
//! The rays traced on take one entry point each and no returning light of their own: a path that leaves and
//! comes back twice keeps its first return only.
//!
//! [`Emitters::Lights`]: super::order3::Emitters::Lights

use glam::DVec3;

use super::fast::{FastFrame, FastScratch};
use super::path::Reentry;
use crate::config::{Method, MsSource, RenderConfig};
use crate::geometry::boundary_interval;
use crate::sampler::Sampler;
use crate::scene::{RenderScene, Rgb};
use crate::terms::{PerTerm, Term};

/// Whether a render gathers the medium's light that comes back to it: the fast method with J from a table or
/// the networks, asked for ([`RenderConfig::returning_light`]), in an index-matched medium that sees itself.
pub fn gathers_returning_light(scene: &RenderScene, ms: &MsSource, config: &RenderConfig) -> bool {
    config.method == Method::Fast
        && config.returning_light
        && scene.self_visible
        && scene.ior.is_none()
        && ms.is_precomputed()
}

/// The medium's terms of a ray traced on: what the light gathers after it comes back.
fn medium_terms(order1: bool, rest: bool) -> PerTerm<bool> {
    PerTerm::from_fn(|t| match t {
        Term::Order1 => order1,
        Term::Order2 | Term::Order3Plus => rest,
        Term::Surface | Term::Indirect => false,
    })
}

impl FastFrame<'_> {
    /// Part (1) of the module docs: the light of the ray on which the camera walk came back to the medium after
    /// `r.scatterings` (1 or 2) scatterings, added to the `want`ed terms of `out` by the path's order.
    pub(super) fn light_after_reentry(
        &self,
        r: &Reentry,
        want: &PerTerm<bool>,
        rng: &mut Sampler,
        out: &mut PerTerm<Rgb>,
        scratch: &mut FastScratch,
    ) {
        let j = r.scatterings;
        let first = Term::of_scattering(j + 1, false);
        let inner = medium_terms(want[first], want[Term::Order3Plus]);
        let clock = scratch.seconds.start();
        let nested = scratch.nested.get_or_insert_with(Default::default);
        let seen = self.trace(r.o, r.d, &inner, 1, rng, nested);
        out[first] += r.throughput * seen[Term::Order1];
        out[Term::Order3Plus] += r.throughput * (seen[Term::Order2] + seen[Term::Order3Plus]);
        scratch.seconds.add(Term::Order3Plus, clock, 1.0);
    }

    /// Part (2) of the module docs: the radiance that the medium sends back along −ω to the point `o` just
    /// outside its boundary, every medium term of the fast method's ray (o, ω); zero where that ray does not
    /// meet the medium.
    pub(super) fn returning_radiance(
        &self,
        o: DVec3,
        w: DVec3,
        rng: &mut Sampler,
        scratch: &mut FastScratch,
    ) -> Rgb {
        if !boundary_interval(&self.scene.boundary, o, w).is_some_and(|(t0, _)| t0 > 0.0) {
            return Rgb::ZERO;
        }
        let seen = self.trace(o, w, &medium_terms(true, true), 1, rng, scratch);
        seen[Term::Order1] + seen[Term::Order2] + seen[Term::Order3Plus]
    }
}
