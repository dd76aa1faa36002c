//! Order ≥ 3 of the fast method from a precomputed infinite-medium solution: every light path's entry into the
//! medium is a dirac source (position, direction, power), and one distance sample per source on the camera segment
//! integrates `Φ · T(t) · σt³ J₁(frame(x_t), −ω_cam)` (DESIGN.md §2–3), with J from a table (full or decoded) or
//! from the networks evaluated in batches.
//!
//! **Boundary.** With an image model ([`BoundaryModel`]) each source gets a mirrored partner per channel and the
//! field is `max(0, J∞(real) − J∞(image))`, clamped per point and channel. The mirror plane passes through the
//! extrapolated boundary, z_b = k/σt′ outside the entry point, with normal n̂:
//! - tangent image: n̂ = n, the boundary's outward normal at the entry point p;
//! - tilted image: with R = x − p, the plane through p that contains the direction t ⟂ R̂ nearest to n and
//!   puts the receiver x at its true distance h_x to the boundary: s = clamp(h_x/|R|, 0, 1),
//!   n̂ = normalize(√(1 − s²) t − s R̂), t = normalize(n − (n·R̂)R̂). On a flat boundary (h_x = −R·n) this is n
//!   itself, so the calibration on a half-space holds for both. Falls back to n when R ∥ n or when the entry
//!   direction would not point into the medium across the tilted plane (ω·n̂ ≥ 0).
//!
//! A source that does not enter through the boundary (a light inside the medium) keeps the infinite model.
//! Outside the table's grid J is 0 (`msnet_table::grid::covers`), for the image as for the real source.

use glam::DVec3;
use rand::RngExt;
use rand_pcg::Pcg64Mcg;

use super::entry_points::{RadialProfile, sample_entry_point};
use super::fast::CameraSegment;
use super::light_paths::LightPath;
use super::surface::SURFACE_OFFSET;
use super::{add, finite};
use crate::config::{BoundaryModel, MsSource};
use crate::geometry::distance_to_boundary;
use crate::sampling::{Exponential, Mixture};
use crate::scene::{RenderScene, Rgb};
use msnet_table::SourceCoords;

/// Below this |n − (n·R̂)R̂| the tilted plane is undefined (the receiver lies on the normal) and n is used.
const TILT_DEGENERATE: f64 = 1e-9;

/// Per-ray buffers of the network branch, reused across the pixels of a row.
#[derive(Debug, Default)]
pub(crate) struct NetworkScratch {
    /// The sources of the current camera ray.
    pub sources: Vec<SourceQuery>,
    /// Per light path: (ρ, z, θ, φ) per channel of the real source and of its image (ρ = ∞ when there is none),
    /// and the sample's weight per channel.
    queries: Vec<[[f32; 4]; 3]>,
    images: Vec<[[f32; 4]; 3]>,
    weight: Vec<Rgb>,
    /// One channel's queries in structure-of-arrays form, and the networks' answers.
    cols: [Vec<f32>; 4],
    out: Vec<f32>,
    out_image: Vec<f32>,
}

/// The boundary model resolved for a scene: extrapolation distances in scene units per channel.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ImagePlanes {
    z_b: Rgb,
    tilted: bool,
}

impl ImagePlanes {
    /// `None` for the infinite model. z_b = k/σt′ with σt′ = σt − g σs (scene units).
    pub fn new(scene: &RenderScene, model: &BoundaryModel) -> Option<Self> {
        let k = model.k()?;
        let z_b = std::array::from_fn(|c| {
            let reduced = scene.sigma_t[c] - scene.phase[c].g() * scene.sigma_s[c];
            if reduced > 0.0 { k[c] / reduced } else { 0.0 }
        });
        Some(Self {
            z_b,
            tilted: matches!(model, BoundaryModel::TiltedImage { .. }),
        })
    }

    /// The channels' mean extrapolation distance (scene units).
    pub fn mean_z_b(&self) -> f64 {
        self.z_b.iter().sum::<f64>() / 3.0
    }

    /// The mirror plane's unit normal for a source entering at `p` along `dir` through a boundary of outward
    /// normal `n`, seen from the receiver `x` (see the module docs).
    pub fn mirror_normal(
        &self,
        scene: &RenderScene,
        p: DVec3,
        dir: DVec3,
        n: DVec3,
        x: DVec3,
    ) -> DVec3 {
        if !self.tilted {
            return n;
        }
        let r = x - p;
        let len = r.length();
        if !(len > 0.0) {
            return n;
        }
        let r_hat = r / len;
        let perp = n - r_hat * n.dot(r_hat);
        let perp_len = perp.length();
        if perp_len < TILT_DEGENERATE {
            return n;
        }
        let s = (distance_to_boundary(&scene.boundary, x) / len).clamp(0.0, 1.0);
        let tilted = (perp / perp_len * (1.0 - s * s).max(0.0).sqrt() - r_hat * s).normalize_or(n);
        if dir.dot(tilted) >= 0.0 { n } else { tilted }
    }

    /// The image source of channel `c`: position and direction, mirrored about the plane at z_b outside `p`.
    pub fn image(&self, c: usize, p: DVec3, dir: DVec3, normal: DVec3) -> (DVec3, DVec3) {
        (
            p + normal * (2.0 * self.z_b[c]),
            dir - normal * (2.0 * dir.dot(normal)),
        )
    }
}

/// Table coordinates in optical units (× σt per channel) as the networks take them.
fn optical_query(c: &SourceCoords, sigma_t: f64) -> [f32; 4] {
    [
        (sigma_t * c.rho) as f32,
        (sigma_t * c.z) as f32,
        c.theta as f32,
        c.phi as f32,
    ]
}

/// A query that no grid covers: the networks' branch takes J = 0 for it.
const NO_QUERY: [f32; 4] = [f32::INFINITY, 0.0, 0.0, 0.0];

/// One dirac source seen from one receiver: the source's position, direction of travel and entry normal (for the
/// image), the receiver, and the estimator's weight per channel (everything but J).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SourceQuery {
    pub origin: DVec3,
    pub dir: DVec3,
    pub entry_normal: Option<DVec3>,
    pub x: DVec3,
    pub weight: Rgb,
}

/// The order ≥ 3 light along `seg` from every light path's entry point (light-driven sources), with J from `ms`.
#[allow(clippy::too_many_arguments)] // one per input of the estimator; bundling them would only rename them
pub(crate) fn order3_from_light_paths(
    scene: &RenderScene,
    ms: &MsSource,
    images: Option<&ImagePlanes>,
    paths: &[LightPath],
    seg: &CameraSegment,
    sigma_bar: f64,
    rng: &mut Pcg64Mcg,
    scratch: &mut NetworkScratch,
) -> Rgb {
    let (o, d) = (seg.o, seg.d);
    scratch.sources.clear();
    for p in paths.iter().filter(|p| p.carries_power()) {
        let s = Mixture::new(o, d, seg.t0, seg.t1, sigma_bar, p.origin)
            .sample(rng.random(), rng.random());
        let ct = seg.transmittance(scene, s.t);
        scratch.sources.push(SourceQuery {
            origin: p.origin,
            dir: p.dir,
            entry_normal: p.entry_normal,
            x: o + d * s.t,
            weight: std::array::from_fn(|k| p.power[k] * ct[k] * scene.sigma_t[k].powi(3) / s.pdf),
        });
    }
    let sources = std::mem::take(&mut scratch.sources);
    let out = evaluate_sources(scene, ms, images, -d, &sources, scratch);
    scratch.sources = sources;
    out
}

/// The order ≥ 3 light along `seg` from entry points sampled around the camera segment (camera-driven sources,
/// [`super::entry_points`]): `samples` pairs of a distance on the segment (exponential in σ̄t) and an entry point
/// around it, each connected to every light. Per pair and light the source is the light arriving at the entry
/// point p, of flux density E·cos θ_p per unit boundary area, travelling along the light's direction:
///
/// ```text
/// L₃ ≈ (1/N) Σ T(t) σt³ E(p) cos θ_p J(x_t; p, ω_p, −ω_cam) / (pdf(t) pdf_A(p)).
/// ```
#[allow(clippy::too_many_arguments)] // one per input of the estimator; bundling them would only rename them
pub(crate) fn order3_from_entry_samples(
    scene: &RenderScene,
    ms: &MsSource,
    images: Option<&ImagePlanes>,
    profile: &RadialProfile,
    samples: usize,
    seg: &CameraSegment,
    sigma_bar: f64,
    rng: &mut Pcg64Mcg,
    scratch: &mut NetworkScratch,
) -> Rgb {
    let (o, d) = (seg.o, seg.d);
    scratch.sources.clear();
    let distance = Exponential::new(seg.t0, seg.t1, sigma_bar);
    for _ in 0..samples {
        let t = distance.sample(rng.random());
        let pdf_t = distance.pdf(t);
        let x = o + d * t;
        let Some(entry) = sample_entry_point(scene, profile, x, rng) else {
            continue;
        };
        let ct = seg.transmittance(scene, t);
        let outside = entry.p + entry.normal * SURFACE_OFFSET;
        for light in &scene.lights {
            let Some(ls) = light.sample_at(outside) else {
                continue;
            };
            let cos = ls.to_light.dot(entry.normal);
            if !(cos > 0.0) {
                continue;
            }
            let Some(tr) = scene.shadow_transmittance(outside, &ls) else {
                continue;
            };
            let norm = cos / (pdf_t * entry.pdf_area * samples as f64);
            scratch.sources.push(SourceQuery {
                origin: entry.p,
                dir: -ls.to_light,
                entry_normal: Some(entry.normal),
                x,
                weight: std::array::from_fn(|k| {
                    ls.value[k] * tr[k] * ct[k] * scene.sigma_t[k].powi(3) * norm
                }),
            });
        }
    }
    let sources = std::mem::take(&mut scratch.sources);
    let out = evaluate_sources(scene, ms, images, -d, &sources, scratch);
    scratch.sources = sources;
    out
}

/// Σ over `sources` of weight · J(x; source, w_out), with the boundary model's image subtracted per point.
pub(crate) fn evaluate_sources(
    scene: &RenderScene,
    ms: &MsSource,
    images: Option<&ImagePlanes>,
    w_out: DVec3,
    sources: &[SourceQuery],
    scratch: &mut NetworkScratch,
) -> Rgb {
    let mut out = [0.0; 3];
    scratch.weight.clear();
    scratch.queries.clear();
    scratch.images.clear();
    for q in sources {
        let x = q.x;
        let c = SourceCoords::new(x - q.origin, q.dir, w_out);
        // Per channel, the image's coordinates (when the model and the source have one).
        let image: Option<[SourceCoords; 3]> = match (images, q.entry_normal) {
            (Some(planes), Some(n)) => {
                let normal = planes.mirror_normal(scene, q.origin, q.dir, n, x);
                Some(std::array::from_fn(|k| {
                    let (ip, iw) = planes.image(k, q.origin, q.dir, normal);
                    SourceCoords::new(x - ip, iw, w_out)
                }))
            }
            _ => None,
        };
        let weight = q.weight;
        match ms {
            MsSource::Table(table) => {
                let v: Rgb = std::array::from_fn(|k| {
                    let st = scene.sigma_t[k];
                    let look =
                        |c: &SourceCoords| table.lookup(k, st * c.rho, st * c.z, c.theta, c.phi);
                    let j = match &image {
                        Some(im) => (look(&c) - look(&im[k])).max(0.0),
                        None => look(&c),
                    };
                    weight[k] * j
                });
                add(&mut out, finite(v));
            }
            MsSource::Network(_) => {
                scratch
                    .queries
                    .push(std::array::from_fn(|k| optical_query(&c, scene.sigma_t[k])));
                if images.is_some() {
                    scratch.images.push(std::array::from_fn(|k| match &image {
                        Some(im) => optical_query(&im[k], scene.sigma_t[k]),
                        None => NO_QUERY,
                    }));
                }
                scratch.weight.push(weight);
            }
            MsSource::None | MsSource::VrlAllOrders => {}
        }
    }
    if let MsSource::Network(model) = ms
        && !scratch.queries.is_empty()
    {
        for k in 0..3 {
            let net = &model.channels[k];
            evaluate_channel(
                net,
                &scratch.queries,
                k,
                &mut scratch.cols,
                &mut scratch.out,
            );
            let with_images = !scratch.images.is_empty();
            if with_images {
                evaluate_channel(
                    net,
                    &scratch.images,
                    k,
                    &mut scratch.cols,
                    &mut scratch.out_image,
                );
            }
            let mut sum = 0.0;
            for (q, &j) in scratch.out.iter().enumerate() {
                let real = &scratch.queries[q][k];
                // The networks are defined on their table's grid: zero outside it, as for the table.
                let mut jv = if net.norm.covers(real[0], real[1]) {
                    j as f64
                } else {
                    0.0
                };
                if with_images {
                    let im = &scratch.images[q][k];
                    if net.norm.covers(im[0], im[1]) {
                        jv = (jv - scratch.out_image[q] as f64).max(0.0);
                    }
                }
                sum += scratch.weight[q][k] * jv;
            }
            if sum.is_finite() {
                out[k] += sum;
            }
        }
    }
    out
}

/// The networks' answers for channel `k` of a batch of queries.
fn evaluate_channel(
    net: &msnet_weights::network::ChannelNet,
    queries: &[[[f32; 4]; 3]],
    k: usize,
    cols: &mut [Vec<f32>; 4],
    out: &mut Vec<f32>,
) {
    for (i, col) in cols.iter_mut().enumerate() {
        col.clear();
        col.extend(queries.iter().map(|q| q[k][i]));
    }
    out.resize(queries.len(), 0.0);
    let [a, b, c, e] = &*cols;
    net.eval_batch([a, b, c, e], out);
}
