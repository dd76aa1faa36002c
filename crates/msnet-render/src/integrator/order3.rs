//! Order ≥ 3 of the fast method from a precomputed infinite-medium solution: every light path's entry into the
//! medium is a dirac source (position, direction, power), and one distance sample per source on the camera segment
//! integrates `Φ · T(t) · σt³ J₁(frame(x_t), −ω_cam)` (DESIGN.md §2–3), with J from a table (full or decoded) or
//! from the networks evaluated in batches.
//!
//! **Boundary.** With an image model ([`crate::BoundaryModel`], [`super::images`]) each source that entered
//! through the boundary gets signed mirror images per channel and the field is `max(0, J∞(real) + Σ ±J∞(image))`,
//! clamped per point and channel. A source that does not enter through the boundary (a light inside the medium)
//! keeps the infinite model. Outside the table's grid J is 0 (`msnet_table::grid::covers`), for every image as for
//! the real source.
//!
//! **First flight.** With an image model the source's uncollided beam is cut where it leaves the medium, after
//! the chord L ([`crate::FirstFlight::Exact`]): J∞ from p along ω counts photons that first collide anywhere on
//! the infinite ray, and those that would first collide beyond the exit q = p + L ω are, by memorylessness, a
//! fresh source at q along ω weighted by e^{−σt L}. So each field becomes J∞(x; p, ω) − e^{−σt L} J∞(x; q, ω),
//! the images' too (the image of the segment [p, q] is [p′, p′ + L ω′]), before the clamp.

use std::ops::Range;

use crate::sampler::{Sampler, Window};
use glam::DVec3;
use rand::RngExt;

use super::entry_points::{MAX_LIGHT_AXES, RadialProfile, sample_entry_point};
use super::images::{ImagePlanes, SignedImages};
use super::light_paths::LightPath;
use super::segment::CameraSegment;
use super::surface::{add_direct_reflection, cosine_bounce, facing_normal, gather_direction};
use crate::config::MsSource;
use crate::geometry::boundary_interval;
use crate::interface::{fresnel_reflectance, refract};
use crate::sampling::{Exponential, Mixture};
use crate::scene::{RenderScene, Rgb};
use msnet_table::SourceCoords;

/// Per-ray buffers of the network branch, reused across the pixels of a row.
#[derive(Debug, Default)]
pub(crate) struct NetworkScratch {
    /// The sources of the current camera ray.
    pub sources: Vec<SourceQuery>,
    /// The current source's signed images.
    images: SignedImages,
    /// Every J query of the ray, real sources and images, per channel in structure-of-arrays form as the
    /// networks take them: `inputs[k][i][q]` is input i (ρ, z in optical units, θ, φ) of query q in channel k.
    inputs: [[Vec<f32>; 4]; 3],
    /// Per source: the estimator's weight and the signed sum of J being accumulated (one channel at a time).
    weight: Vec<Rgb>,
    field: Vec<f64>,
    /// Per query: its source and its coefficient per channel (the image's sign, times −e^{−σt L} for a cut
    /// beam's fresh source at the exit).
    query_coefficient: Vec<(u32, [f32; 3])>,
    /// Every source's fields ([`collect_fields`]) and their table coordinates per channel; per source, the range
    /// of its fields and whether it has images (its sum is then clamped at zero).
    fields: Vec<FieldTerm>,
    coords: Vec<[SourceCoords; 3]>,
    fields_of: Vec<(Range<usize>, bool)>,
    /// The networks' answers for one channel.
    out: Vec<f32>,
}

/// Appends table coordinates, in optical units (ρ, z × σt), to one channel's input columns.
fn push_optical_query(columns: &mut [Vec<f32>; 4], c: &SourceCoords, sigma_t: f64) {
    let values = [sigma_t * c.rho, sigma_t * c.z, c.theta, c.phi];
    for (column, v) in columns.iter_mut().zip(values) {
        column.push(v as f32);
    }
}

/// Where a dirac source sits against the boundary, which decides its images.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum SourcePlace {
    /// Light entering the medium through the boundary, of outward normal n there.
    Entry(DVec3),
    /// A scattering vertex inside the medium (exact first bounces): images about the nearest boundary.
    Interior,
    /// A light inside the medium: the infinite model.
    Free,
}

/// One dirac source seen from one receiver: the source's position, direction of travel, its place against the
/// boundary (for the images) and the length of its beam inside the medium (for the first flight; `INFINITY`
/// where unknown), the receiver, and the estimator's weight per channel (everything but J).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SourceQuery {
    pub origin: DVec3,
    pub dir: DVec3,
    pub place: SourcePlace,
    pub chord: f64,
    pub x: DVec3,
    pub weight: Rgb,
}

/// The order ≥ 3 light along `seg` from every light path's entry point (light-driven sources), with J from `ms`.
pub(crate) fn order3_from_light_paths(
    field: &Field,
    paths: &[LightPath],
    seg: &CameraSegment,
    sigma_bar: f64,
    rng: &mut Sampler,
    scratch: &mut NetworkScratch,
) -> Rgb {
    let sources = paths.iter().map(|p| {
        (
            p,
            p.entry_normal.map_or(SourcePlace::Free, SourcePlace::Entry),
        )
    });
    order3_from_path_segments(field, sources, seg, sigma_bar, rng, scratch)
}

/// The order ≥ K + 2 light along `seg` from the light paths' K-th segments (exact first bounces,
/// [`crate::RenderConfig::exact_bounces`]): each starts at a scattering vertex, whose fresh photon's orders ≥ 3
/// are the path's orders ≥ K + 2; its images are about the nearest boundary
/// ([`ImagePlanes::interior_images`]).
pub(crate) fn order3_from_scattering_vertices<'a>(
    field: &Field,
    segments: impl Iterator<Item = &'a LightPath>,
    seg: &CameraSegment,
    sigma_bar: f64,
    rng: &mut Sampler,
    scratch: &mut NetworkScratch,
) -> Rgb {
    let sources = segments.map(|p| (p, SourcePlace::Interior));
    order3_from_path_segments(field, sources, seg, sigma_bar, rng, scratch)
}

/// One distance sample per light-path segment on `seg` (equiangular toward the segment's start mixed with the
/// camera ray's transmittance), the segment's start a dirac source of the precomputed solution.
fn order3_from_path_segments<'a>(
    field: &Field,
    sources: impl Iterator<Item = (&'a LightPath, SourcePlace)>,
    seg: &CameraSegment,
    sigma_bar: f64,
    rng: &mut Sampler,
    scratch: &mut NetworkScratch,
) -> Rgb {
    let (o, d, scene) = (seg.o, seg.d, field.scene);
    scratch.sources.clear();
    let distance = Exponential::new(seg.t0, seg.t1, sigma_bar);
    for (p, place) in sources.filter(|(p, _)| p.carries_power()) {
        let s = Mixture::new(distance, o, d, p.origin).sample(rng.random(), rng.random());
        let ct = seg.transmittance(scene, s.t);
        scratch.sources.push(SourceQuery {
            origin: p.origin,
            dir: p.dir,
            place,
            chord: p.length,
            x: o + d * s.t,
            weight: p.power * ct * scene.sigma_t_cubed() / s.pdf,
        });
    }
    field.evaluate_collected(-d, scratch)
}

/// The light a plane reflects at a point (position, normal on the side looked from, plane index) besides its
/// reflection of the lights: the indirect term's recursion.
pub(crate) type PlaneReflection<'a> = &'a mut dyn FnMut(DVec3, DVec3, usize, &mut Sampler) -> Rgb;

/// The radiance the medium sends back along −ω to a point just outside its boundary (the point, ω): its light
/// that comes back to it ([`super::returning`]).
pub(crate) type ReturningLight<'a> = &'a mut dyn FnMut(DVec3, DVec3, &mut Sampler) -> Rgb;

/// Where the light that enters the medium at an entry point comes from.
pub(crate) enum Emitters<'a> {
    /// The scene's lights, connected by a shadow ray (the order ≥ 3 term), and where given the medium's own light
    /// that comes back to it, gathered by one cosine-weighted ray per entry point.
    Lights(Option<ReturningLight<'a>>),
    /// The planes, gathered by one cosine-weighted ray per entry point (the part of the indirect term that
    /// scatters three times or more after its last surface bounce): their reflection of the lights, plus what
    /// the function gives for the rest of their light; and where given the medium's light that comes back to
    /// it after a plane, gathered by one more cosine-weighted ray.
    Planes(PlaneReflection<'a>, Option<ReturningLight<'a>>),
}

/// The order ≥ 3 light along `seg` from entry points sampled around the camera segment (camera-driven sources,
/// [`super::entry_points`]): `samples` pairs of a distance on the segment (exponential in σ̄t) and an entry point
/// around it. Per pair the source is the light arriving at the entry point p, of flux density F(p) per unit
/// boundary area, travelling along its direction ω_p:
///
/// ```text
/// L₃ ≈ (1/N) Σ T(t) σt³ F(p) J(x_t; p, ω_p, −ω_cam) / (pdf(t) pdf_A(p)).
/// ```
///
/// From the lights ([`Emitters::Lights`]) F = E cos θ_p per light, and the medium's returning light F ≈ π L(ω_i)
/// along one cosine-weighted direction ω_i, ω_p = −ω_i. From the planes ([`Emitters::Planes`]) F is
/// ∫ L_plane cos θ dω over the outer hemisphere, estimated by one cosine-weighted direction ω_i: F ≈ π L_plane(ω_i),
/// with L_plane the plane's reflection of the lights (albedo/π Σ E cos), and ω_p = −ω_i. With a `window`, pair k
/// draws from that window of the Sobol point for sample k of `samples` ([`crate::sampler`]).
pub(crate) fn order3_from_entry_samples(
    field: &Field,
    profile: &RadialProfile,
    (samples, window): (usize, Option<Window>),
    mut emitters: Emitters,
    seg: &CameraSegment,
    rng: &mut Sampler,
    scratch: &mut NetworkScratch,
) -> Rgb {
    let (o, d, scene) = (seg.o, seg.d, field.scene);
    scratch.sources.clear();
    let distance = Exponential::new(seg.t0, seg.t1, scene.mean_sigma_t());
    for k in 0..samples {
        if let Some(w) = window {
            rng.enter(w, k, samples);
        }
        let t = distance.sample(rng.random());
        let pdf_t = distance.pdf(t);
        let x = o + d * t;
        let (toward, count) = light_directions(scene, &emitters, x);
        let Some(entry) = sample_entry_point(scene, profile, x, &toward[..count], rng) else {
            continue;
        };
        let ct = seg.transmittance(scene, t);
        let outside = entry.p + entry.normal * scene.ray_offset;
        let norm = 1.0 / (pdf_t * entry.pdf_area * samples as f64);
        let mut push = |dir: DVec3, flux: Rgb| {
            scratch.sources.push(SourceQuery {
                origin: entry.p,
                dir,
                place: SourcePlace::Entry(entry.normal),
                // A beam that only grazes the boundary does not enter: chord 0, and its cut field is 0.
                chord: boundary_interval(&scene.boundary, entry.p, dir).map_or(0.0, |(_, t1)| t1),
                x,
                weight: flux * ct * scene.sigma_t_cubed() * norm,
            });
        };
        match &mut emitters {
            Emitters::Lights(returning) => {
                for light in &scene.lights {
                    let Some(ls) = light.sample_from(outside, rng) else {
                        continue;
                    };
                    let cos = ls.to_light.dot(entry.normal);
                    if !(cos > 0.0) {
                        continue;
                    }
                    let Some(tr) = scene.shadow_transmittance(outside, &ls) else {
                        continue;
                    };
                    match scene.ior {
                        None => push(-ls.to_light, ls.value * tr * cos),
                        // Behind a dielectric boundary the source is the power it transmits, along the
                        // refracted direction.
                        Some(ior) => {
                            let Some(dir) = refract(-ls.to_light, entry.normal, ior) else {
                                continue;
                            };
                            let t = 1.0 - fresnel_reflectance(cos, ior);
                            push(dir, ls.value * tr * (cos * t));
                        }
                    }
                }
                // After the lights, whose draws keep their place in the sample's window.
                if let Some((dir, flux)) = returning_flux(returning, (outside, entry.normal), rng) {
                    push(dir, flux);
                }
            }
            Emitters::Planes(rest, returning) => {
                // With the returning light, the directions in which the medium hides the plane are its.
                let hidden = returning.is_some();
                if let Some((to_plane, flux)) =
                    plane_light(scene, (outside, entry.normal), x, &mut **rest, hidden, rng)
                {
                    push(-to_plane, flux);
                }
                if let Some((dir, flux)) = returning_flux(returning, (outside, entry.normal), rng) {
                    push(dir, flux);
                }
            }
        }
    }
    if window.is_some() {
        rng.leave();
    }
    field.evaluate_collected(-d, scratch)
}

/// The flux density F ≈ π L(ω) that the medium's returning light sends into the boundary point `outside`
/// (outward normal `n`) along one cosine-weighted direction ω, with the direction it travels (−ω); `None` without
/// the returning light or where it sends none.
fn returning_flux(
    returning: &mut Option<ReturningLight>,
    (outside, n): (DVec3, DVec3),
    rng: &mut Sampler,
) -> Option<(DVec3, Rgb)> {
    let returning = returning.as_mut()?;
    let w = cosine_bounce(n, rng);
    let radiance = returning(outside, w, rng);
    (radiance != Rgb::ZERO).then(|| (-w, radiance * std::f64::consts::PI))
}

/// Directions from the receiver `x` toward the lights, for the entry points' probes toward the light
/// ([`super::entry_points`]). None for the planes' light: probes toward the planes, tried, doubled the
/// indirect term's cost (every entry point on the face toward a plane gathers from it, recursively) and gained
/// nothing at equal time (forward box: full-image error × time unchanged; thin slab: 37 % slower, same error).
fn light_directions(
    scene: &RenderScene,
    emitters: &Emitters,
    x: DVec3,
) -> ([DVec3; MAX_LIGHT_AXES], usize) {
    let mut dirs = [DVec3::ZERO; MAX_LIGHT_AXES];
    let mut count = 0;
    if let Emitters::Lights(_) = emitters {
        for axis in scene.lights.iter().filter_map(|l| l.axis_from(x)) {
            if count < MAX_LIGHT_AXES && axis.is_finite() {
                dirs[count] = axis;
                count += 1;
            }
        }
    }
    (dirs, count)
}

/// The flux density F = ∫ L_plane cos θ dω that the planes send into the boundary point `outside` (outward
/// normal `n`), estimated along one direction ω, with the direction: π × the radiance the plane met along ω sends
/// back along −ω (its reflection of the lights plus `rest`), for a cosine-weighted ω. In a forward-scattering
/// medium ω comes from [`gather_direction`] with a lobe about the direction away from the receiver `x`, so that
/// the light arriving along −ω travels toward x, where J is peaked. With `medium_hides`, a plane behind the medium
/// along ω sends nothing (the returning light gathers it, through the medium).
fn plane_light(
    scene: &RenderScene,
    (outside, n): (DVec3, DVec3),
    x: DVec3,
    rest: &mut dyn FnMut(DVec3, DVec3, usize, &mut Sampler) -> Rgb,
    medium_hides: bool,
    rng: &mut Sampler,
) -> Option<(DVec3, Rgb)> {
    let axis = (outside - x).normalize_or(n);
    let (w, factor) = gather_direction(scene, n, &[axis], rng)?;
    let (t, i) = scene.nearest_surface(outside, w, f64::INFINITY)?;
    if medium_hides
        && boundary_interval(&scene.boundary, outside, w).is_some_and(|(t0, _)| t0 > 0.0 && t0 < t)
    {
        return None;
    }
    let plane = scene.planes[i];
    let (y, facing) = (outside + w * t, facing_normal(&plane, w));
    let mut radiance = rest(y, facing, i, rng);
    add_direct_reflection(
        &mut radiance,
        scene,
        (&plane, y, facing),
        Rgb::ONE,
        false,
        rng,
    );
    Some((w, radiance * (std::f64::consts::PI * factor)))
}

/// What both source estimators evaluate: the scene, where J comes from, and the boundary model's images.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Field<'a> {
    pub scene: &'a RenderScene,
    pub ms: &'a MsSource,
    pub planes: Option<&'a ImagePlanes>,
}

impl Field<'_> {
    /// [`Field::evaluate`] of the sources collected in `scratch.sources`.
    fn evaluate_collected(&self, w_out: DVec3, scratch: &mut NetworkScratch) -> Rgb {
        let sources = std::mem::take(&mut scratch.sources);
        let out = self.evaluate(w_out, &sources, scratch);
        scratch.sources = sources;
        out
    }

    /// Σ over `sources` of weight · J(x; source, w_out), with the boundary model's images added per point (and
    /// the sum clamped at zero per point and channel).
    pub fn evaluate(
        &self,
        w_out: DVec3,
        sources: &[SourceQuery],
        scratch: &mut NetworkScratch,
    ) -> Rgb {
        evaluate_sources(self.scene, self.ms, self.planes, w_out, sources, scratch)
    }
}

fn evaluate_sources(
    scene: &RenderScene,
    ms: &MsSource,
    planes: Option<&ImagePlanes>,
    w_out: DVec3,
    sources: &[SourceQuery],
    scratch: &mut NetworkScratch,
) -> Rgb {
    // First every source's fields as positions and directions (the images need the boundary), then all their
    // coordinates in one loop: its iterations are independent, so the processor overlaps the arctangents'
    // dependent arithmetic across queries instead of waiting on each (docs/method.md, "Speed").
    scratch.fields.clear();
    scratch.fields_of.clear();
    for q in sources {
        let survival = match (planes, q.place) {
            (Some(planes), SourcePlace::Entry(n)) => {
                planes.images(scene, (q.origin, q.dir, n), q.x, &mut scratch.images);
                planes.beam_survival(scene, q.chord)
            }
            (Some(planes), SourcePlace::Interior) => {
                planes.interior_images(scene, (q.origin, q.dir), q.x, &mut scratch.images);
                planes.beam_survival(scene, q.chord)
            }
            _ => {
                scratch.images.clear();
                None
            }
        };
        let start = scratch.fields.len();
        collect_fields(q, survival, &scratch.images, &mut scratch.fields);
        scratch
            .fields_of
            .push((start..scratch.fields.len(), !scratch.images.is_empty()));
    }
    scratch.coords.clear();
    scratch
        .coords
        .extend(scratch.fields.iter().map(|f| f.coords(w_out)));
    let mut out = Rgb::ZERO;
    match ms {
        MsSource::Table(table) => {
            for (q, (range, clamp)) in sources.iter().zip(&scratch.fields_of) {
                let v: Rgb = Rgb::from_fn(|k| {
                    let st = scene.sigma_t[k];
                    let mut j = 0.0;
                    for (field, coords) in scratch.fields[range.clone()]
                        .iter()
                        .zip(&scratch.coords[range.clone()])
                    {
                        let c = &coords[k];
                        j += field.coefficient[k]
                            * table.lookup(k, st * c.rho, st * c.z, c.theta, c.phi);
                    }
                    if *clamp {
                        j = j.max(0.0);
                    }
                    q.weight[k] * j
                });
                out += v.finite_or_zero();
            }
        }
        MsSource::Network(model) => {
            scratch.weight.clear();
            scratch.inputs.iter_mut().flatten().for_each(Vec::clear);
            scratch.query_coefficient.clear();
            for (src, (q, (range, _))) in sources.iter().zip(&scratch.fields_of).enumerate() {
                let src = src as u32;
                for (field, coords) in scratch.fields[range.clone()]
                    .iter()
                    .zip(&scratch.coords[range.clone()])
                {
                    for (k, columns) in scratch.inputs.iter_mut().enumerate() {
                        push_optical_query(columns, &coords[k], scene.sigma_t[k]);
                    }
                    scratch
                        .query_coefficient
                        .push((src, field.coefficient.map(|v| v as f32)));
                }
                scratch.weight.push(q.weight);
            }
            if !scratch.query_coefficient.is_empty() {
                out += network_batch(model, planes.is_some(), scratch);
            }
        }
        MsSource::None | MsSource::VrlAllOrders => {}
    }
    out
}

/// One field a source adds at its receiver, before its table coordinates: the receiver's offset from the field's
/// source and that source's direction, per channel (`shared`: the same in every channel, for the real source and
/// its exit), and the field's coefficient per channel.
#[derive(Debug, Clone, Copy)]
struct FieldTerm {
    at: [(DVec3, DVec3); 3],
    shared: bool,
    coefficient: [f64; 3],
}

impl FieldTerm {
    /// The table coordinates per channel, with [`SourceCoords::with_fast_angles`]' angles (within 1e-9 rad of
    /// libm's, far below what a table cell or the networks' float32 inputs resolve).
    #[inline]
    fn coords(&self, w_out: DVec3) -> [SourceCoords; 3] {
        let of = |(rel, dir): (DVec3, DVec3)| SourceCoords::with_fast_angles(rel, dir, w_out);
        if self.shared {
            [of(self.at[0]); 3]
        } else {
            self.at.map(of)
        }
    }
}

/// The fields one source adds at its receiver, appended to `out`: per channel, the real source, then each image,
/// each followed by its cut beam's fresh source at the exit where the beam is cut (`survival`, module docs). The
/// real source and its exit are the same in every channel; the images move with each channel's z_b.
fn collect_fields(
    q: &SourceQuery,
    survival: Option<Rgb>,
    images: &SignedImages,
    out: &mut Vec<FieldTerm>,
) {
    let mut field = |per_channel: [(DVec3, DVec3); 3], shared: bool, sign: f64| {
        let offset = |(o, d): (DVec3, DVec3), shift: f64| (q.x - (o + d * shift), d);
        let at = |shift: f64| {
            if shared {
                [offset(per_channel[0], shift); 3]
            } else {
                per_channel.map(|f| offset(f, shift))
            }
        };
        out.push(FieldTerm {
            at: at(0.0),
            shared,
            coefficient: [sign; 3],
        });
        if let Some(s) = survival {
            out.push(FieldTerm {
                at: at(q.chord),
                shared,
                coefficient: std::array::from_fn(|k| -sign * s[k]),
            });
        }
    };
    field([(q.origin, q.dir); 3], true, 1.0);
    for (sign, per_channel) in images {
        field(*per_channel, false, *sign);
    }
}

/// Σ over the sources collected in `scratch` of weight · J from the networks: every query (real sources and
/// images) evaluated in one batch per channel, summed per source with its sign, clamped at 0 when `clamp`.
fn network_batch(
    model: &msnet_weights::CompactModel,
    clamp: bool,
    scratch: &mut NetworkScratch,
) -> Rgb {
    let mut out = Rgb::ZERO;
    for (k, total) in out.iter_mut().enumerate() {
        let net = &model.channels[k];
        let [rho, z, theta, phi] = &scratch.inputs[k];
        scratch.out.resize(rho.len(), 0.0);
        net.eval_batch([rho, z, theta, phi], &mut scratch.out);
        scratch.field.clear();
        scratch.field.resize(scratch.weight.len(), 0.0);
        for (((&rho, &z), &j), &(src, coefficient)) in rho
            .iter()
            .zip(z)
            .zip(&scratch.out)
            .zip(&scratch.query_coefficient)
        {
            // The networks are defined on their table's grid: zero outside it, as for the table.
            if net.norm.covers(rho, z) {
                scratch.field[src as usize] += coefficient[k] as f64 * j as f64;
            }
        }
        let mut sum = 0.0;
        for (w, &f) in scratch.weight.iter().zip(&scratch.field) {
            sum += w[k] * if clamp { f.max(0.0) } else { f };
        }
        if sum.is_finite() {
            *total = sum;
        }
    }
    out
}

#[cfg(test)]
mod tests;
