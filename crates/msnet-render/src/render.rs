//! The estimators and the progressive frame loop.
//!
//! **Order bookkeeping** (DESIGN.md §2): order n = number of scattering events in the medium on the path; surfaces
//! do not count. The path tracer sorts every contribution into a [`Term`]: surfaces lit directly (no medium
//! scattering), order 1, 2, 3+ (paths without surface bounces), and `indirect` (paths that mix surface bounces with
//! medium scattering or bounce twice), which the fast method does not compute. Their sum is the full image.

use glam::DVec3;
use msnet_medium::sample_uniform_sphere;
use msnet_table::Table;
use msnet_weights::CompactModel;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use crate::geometry::{boundary_interval, bounding_sphere, inside};
use crate::sampling::{Exponential, Mixture};
use crate::scene::{Light, RenderScene, Rgb};

/// The image terms, in output order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Term {
    Surface,
    Order1,
    Order2,
    Order3Plus,
    Indirect,
}

pub const TERMS: [Term; 5] = [
    Term::Surface,
    Term::Order1,
    Term::Order2,
    Term::Order3Plus,
    Term::Indirect,
];

impl Term {
    pub fn name(self) -> &'static str {
        match self {
            Term::Surface => "surface",
            Term::Order1 => "order1",
            Term::Order2 => "order2",
            Term::Order3Plus => "order3plus",
            Term::Indirect => "indirect",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// Where the order ≥ 3 term gets J.
#[derive(Debug, Clone)]
pub enum MsSource {
    None,
    /// A full or decoded table (both look up the same way).
    Table(Box<Table>),
    /// The networks, evaluated per query batch.
    Network(Box<CompactModel>),
    /// No precomputation: the light paths continue through the medium and every later segment is a VRL too
    /// (Novák et al. 2012, VRLs for all orders). Unbiased for the bounded medium; the method the paper compares with.
    Vrl,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Brute-force volumetric path tracing, split by order.
    PathTrace,
    /// Single scattering + VRLs + order ≥ 3 from the precomputed solution.
    Vrl,
}

/// How the VRL estimator picks its pair of points (one on the VRL, one on the camera segment).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VrlSampling {
    /// Novák et al. 2012: a point on the VRL ∝ 1/√(h² + v² sin²θ) (mixed with its transmittance), then
    /// equiangular + exponential on the camera segment towards it.
    Joint,
    /// A point uniform on the VRL, then equiangular on the camera segment towards it: unbiased, noisier, the
    /// cross-check of `Joint`. (Both points uniform would be simpler, but 1/d² makes its variance infinite:
    /// E[f²] ∝ ∫ dh / h² over the distance h between the two lines. Measured: its image sum came out 4 standard
    /// errors low against the joint estimator, the mark of a heavy tail.)
    Uniform,
}

#[derive(Debug, Clone)]
pub struct RenderConfig {
    pub method: Method,
    /// Which terms to render (others are skipped and stay zero).
    pub terms: Vec<Term>,
    pub frames: usize,
    pub light_paths: usize,
    pub seed: u64,
    /// Stop after the frame that crosses this many seconds.
    pub time_budget: Option<f64>,
    /// Bounces before the path tracer's Russian roulette starts.
    pub max_depth_before_roulette: u32,
    pub vrl_sampling: VrlSampling,
}

impl Default for RenderConfig {
    /// The fast method, every term it computes, 16 frames of 64 light paths per light.
    fn default() -> Self {
        Self {
            method: Method::Vrl,
            terms: vec![Term::Surface, Term::Order1, Term::Order2, Term::Order3Plus],
            frames: 16,
            light_paths: 64,
            seed: 1,
            time_budget: None,
            max_depth_before_roulette: 8,
            vrl_sampling: VrlSampling::Joint,
        }
    }
}

/// Per-term accumulated images: sums and sums of squares over frames (for per-pixel variance).
#[derive(Debug, Clone)]
pub struct Accumulated {
    pub width: usize,
    pub height: usize,
    pub frames: usize,
    pub sum: Vec<Vec<f64>>,
    pub sum_sq: Vec<Vec<f64>>,
    /// Seconds spent per term (summed over threads, scaled to wall time).
    pub term_seconds: Vec<f64>,
    pub wall_time_s: f64,
    /// Per term, the image sum of every frame: the frames are independent, the pixels of one frame are not
    /// (they share a light-path set), so the error of an image-wide figure comes from these.
    pub frame_totals: Vec<Vec<f64>>,
    /// Per term and frame, the sums over [`BLOCKS`] × [`BLOCKS`] image blocks (row-major, channels summed):
    /// the regional counterpart of `frame_totals`, for the regression gate.
    pub block_frames: Vec<Vec<[f64; BLOCKS * BLOCKS]>>,
}

/// Blocks per image side in [`Accumulated::block_frames`].
pub const BLOCKS: usize = 4;

impl Accumulated {
    /// Mean image of a term, RGB interleaved, row-major from the top-left.
    pub fn mean(&self, term: Term) -> Vec<f64> {
        self.sum[term.index()]
            .iter()
            .map(|s| s / self.frames.max(1) as f64)
            .collect()
    }

    /// Variance of the mean per pixel and channel.
    pub fn variance_of_mean(&self, term: Term) -> Vec<f64> {
        let n = self.frames.max(2) as f64;
        self.sum[term.index()]
            .iter()
            .zip(&self.sum_sq[term.index()])
            .map(|(s, s2)| {
                let m = s / n;
                ((s2 / n - m * m) * n / (n - 1.0)).max(0.0) / n
            })
            .collect()
    }

    /// The image sum of a term and its standard error (from the spread of the frames' sums).
    pub fn image_sum(&self, term: Term) -> (f64, f64) {
        let f = &self.frame_totals[term.index()];
        let n = f.len().max(2) as f64;
        let mean = f.iter().sum::<f64>() / n;
        let var = f.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, (var / n).sqrt())
    }

    /// Sum of all terms' means.
    pub fn total(&self) -> Vec<f64> {
        let mut t = vec![0.0; self.width * self.height * 3];
        for term in TERMS {
            for (a, b) in t.iter_mut().zip(self.mean(term)) {
                *a += b;
            }
        }
        t
    }
}

/// A light path's first in-medium segment: the VRL and the dirac source of the order ≥ 3 term.
#[derive(Debug, Clone, Copy)]
pub struct LightPath {
    pub origin: DVec3,
    pub dir: DVec3,
    pub length: f64,
    pub power: Rgb,
}

/// Trace `n` paths per light from the lights into the medium. Paths whose first segment misses the medium or is
/// blocked by a plane carry no power but still count in the normalisation.
pub fn trace_light_paths(scene: &RenderScene, n: usize, rng: &mut Pcg64Mcg) -> Vec<LightPath> {
    let (center, radius) = bounding_sphere(&scene.boundary);
    let mut paths = Vec::with_capacity(n * scene.lights.len());
    for light in &scene.lights {
        for _ in 0..n {
            let (origin, dir, power): (DVec3, DVec3, Rgb) = match *light {
                Light::Point {
                    position,
                    intensity,
                }
                | Light::Spot {
                    position,
                    intensity,
                    ..
                } => {
                    let to_c = center - position;
                    let dist = to_c.length();
                    let (dir, solid_angle) = if dist > radius * 1.000_001 {
                        // Uniform in the cone that holds the bounding sphere.
                        let cos_max = (1.0 - (radius / dist).powi(2)).max(0.0).sqrt();
                        let cos_t = 1.0 - rng.random::<f64>() * (1.0 - cos_max);
                        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
                        let phi = 2.0 * std::f64::consts::PI * rng.random::<f64>();
                        let f = msnet_medium::Frame::from_z(to_c / dist);
                        (
                            f.to_world(DVec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)),
                            2.0 * std::f64::consts::PI * (1.0 - cos_max),
                        )
                    } else {
                        (
                            sample_uniform_sphere([rng.random(), rng.random()]),
                            4.0 * std::f64::consts::PI,
                        )
                    };
                    let p = if light.emits_along(dir) {
                        intensity.map(|i| i * solid_angle / n as f64)
                    } else {
                        [0.0; 3]
                    };
                    (position, dir, p)
                }
                Light::Directional {
                    direction,
                    irradiance,
                } => {
                    // Uniform on the disk facing the light that covers the bounding sphere.
                    let f = msnet_medium::Frame::from_z(direction);
                    let r = radius * rng.random::<f64>().sqrt();
                    let phi = 2.0 * std::f64::consts::PI * rng.random::<f64>();
                    let o = center - direction * (radius * 2.0 + 1.0)
                        + f.to_world(DVec3::new(r * phi.cos(), r * phi.sin(), 0.0));
                    let area = std::f64::consts::PI * radius * radius;
                    (o, direction, irradiance.map(|e| e * area / n as f64))
                }
            };
            let Some((t0, t1)) = boundary_interval(&scene.boundary, origin, dir) else {
                continue;
            };
            let start = if inside(&scene.boundary, origin) {
                0.0
            } else {
                t0
            };
            if start > 0.0 && scene.nearest_surface(origin, dir, start).is_some() {
                continue;
            }
            paths.push(LightPath {
                origin: origin + dir * start,
                dir,
                length: t1 - start,
                power,
            });
        }
    }
    paths
}

/// The later segments of the light paths (for [`MsSource::Vrl`]): each path continues from its first segment by
/// free flights and phase-sampled directions until it leaves the medium or hits a surface, one hero channel per
/// path with the same path-level spectral MIS as the path tracer, Russian roulette after
/// `max_depth_before_roulette` scatterings. Segment i carries the power that has scattered i times.
pub fn continue_light_paths(
    scene: &RenderScene,
    paths: &[LightPath],
    config: &RenderConfig,
    rng: &mut Pcg64Mcg,
) -> Vec<LightPath> {
    let mut out = Vec::new();
    for first in paths {
        if first.power == [0.0; 3] {
            continue;
        }
        let mut beta = SpectralThroughput::start(rng);
        let mut seg = *first;
        for depth in 0..100_000u32 {
            let s = beta.free_flight(scene, rng);
            if s >= seg.length {
                break;
            }
            beta.scatter_after(scene, s);
            let x = seg.origin + seg.dir * s;
            let dir = beta.scatter_direction(scene, seg.dir, rng);
            continue_path(&mut beta, depth, config, rng);
            if beta.is_zero() {
                break;
            }
            let Some((_, t1)) = boundary_interval(&scene.boundary, x, dir) else {
                break;
            };
            let blocked = scene.nearest_surface(x, dir, t1);
            let value = beta.value();
            seg = LightPath {
                origin: x,
                dir,
                length: blocked.map_or(t1, |b| b.0),
                power: std::array::from_fn(|k| first.power[k] * value[k]),
            };
            out.push(seg);
            if blocked.is_some() {
                // What a surface reflects back into the medium is interreflection (the indirect term).
                break;
            }
        }
    }
    out
}

fn pixel_rng(seed: u64, frame: usize, pixel: usize) -> Pcg64Mcg {
    Pcg64Mcg::seed_from_u64(msnet_medium::stream_seed(seed, frame as u64, pixel as u64))
}

/// Render progressively: frame after frame until `frames` or the time budget.
pub fn render(
    scene: &RenderScene,
    ms: &MsSource,
    config: &RenderConfig,
    progress: &(dyn Fn(usize) + Sync),
) -> Accumulated {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut acc = Accumulated {
        width: w,
        height: h,
        frames: 0,
        sum: vec![vec![0.0; w * h * 3]; 5],
        sum_sq: vec![vec![0.0; w * h * 3]; 5],
        term_seconds: vec![0.0; 5],
        wall_time_s: 0.0,
        frame_totals: vec![Vec::new(); 5],
        block_frames: vec![Vec::new(); 5],
    };
    let start = std::time::Instant::now();
    for frame in 0..config.frames {
        let mut rng = pixel_rng(config.seed, frame, usize::MAX);
        let paths = if config.method == Method::Vrl {
            trace_light_paths(scene, config.light_paths, &mut rng)
        } else {
            Vec::new()
        };
        let later = if config.method == Method::Vrl
            && matches!(ms, MsSource::Vrl)
            && config.terms.contains(&Term::Order3Plus)
        {
            continue_light_paths(scene, &paths, config, &mut rng)
        } else {
            Vec::new()
        };
        let rows: Vec<(Vec<[Rgb; 5]>, [f64; 5])> = (0..h)
            .into_par_iter()
            .map(|y| {
                let mut row = Vec::with_capacity(w);
                let mut secs = [0.0; 5];
                let mut scratch = NetworkScratch::default();
                for x in 0..w {
                    let mut rng = pixel_rng(config.seed, frame, y * w + x);
                    let d = scene.camera.direction(
                        x as f64 + rng.random::<f64>(),
                        y as f64 + rng.random::<f64>(),
                    );
                    let o = scene.camera.origin;
                    let value = match config.method {
                        Method::PathTrace => path_trace(scene, o, d, config, &mut rng),
                        Method::Vrl => fast(
                            scene,
                            ms,
                            &paths,
                            &later,
                            o,
                            d,
                            config,
                            &mut rng,
                            &mut secs,
                            &mut scratch,
                        ),
                    };
                    row.push(value);
                }
                (row, secs)
            })
            .collect();
        let mut totals = [0.0; 5];
        let mut blocks = [[0.0; BLOCKS * BLOCKS]; 5];
        for (y, (row, secs)) in rows.into_iter().enumerate() {
            for (x, v) in row.into_iter().enumerate() {
                let block = (y * BLOCKS / h) * BLOCKS + x * BLOCKS / w;
                for t in 0..5 {
                    let pixel_sum = v[t].iter().sum::<f64>();
                    totals[t] += pixel_sum;
                    blocks[t][block] += pixel_sum;
                    for c in 0..3 {
                        let k = (y * w + x) * 3 + c;
                        acc.sum[t][k] += v[t][c];
                        acc.sum_sq[t][k] += v[t][c] * v[t][c];
                    }
                }
            }
            for t in 0..5 {
                acc.term_seconds[t] += secs[t];
            }
        }
        for t in 0..5 {
            acc.frame_totals[t].push(totals[t]);
            acc.block_frames[t].push(blocks[t]);
        }
        acc.frames += 1;
        progress(acc.frames);
        if config
            .time_budget
            .is_some_and(|b| start.elapsed().as_secs_f64() >= b)
        {
            break;
        }
    }
    acc.wall_time_s = start.elapsed().as_secs_f64();
    // Thread-seconds to wall-seconds.
    let busy: f64 = acc.term_seconds.iter().sum();
    if busy > 0.0 {
        let scale = acc.wall_time_s / busy;
        acc.term_seconds.iter_mut().for_each(|s| *s *= scale);
    }
    acc
}

fn add(into: &mut Rgb, v: Rgb) {
    for c in 0..3 {
        into[c] += v[c];
    }
}

fn finite(v: Rgb) -> Rgb {
    v.map(|x| if x.is_finite() { x } else { 0.0 })
}

/// The brute-force reference: one path per call, contributions sorted by term.
pub fn path_trace(
    scene: &RenderScene,
    mut o: DVec3,
    mut d: DVec3,
    config: &RenderConfig,
    rng: &mut Pcg64Mcg,
) -> [Rgb; 5] {
    let mut out = [[0.0; 3]; 5];
    // One hero channel samples the whole path; the other channels are weighted by path-level MIS.
    let mut beta = SpectralThroughput::start(rng);
    let mut scatterings = 0u32;
    let mut had_surface = false;
    let wants = |t: Term| config.terms.contains(&t);
    // Paths that can no longer reach a wanted term end early (order 1 only needs one scattering).
    let last_useful_scattering = if wants(Term::Order3Plus) || wants(Term::Indirect) {
        u32::MAX
    } else if wants(Term::Order2) {
        2
    } else if wants(Term::Order1) {
        1
    } else {
        0
    };
    // Every iteration moves the path on; 100 000 of them is a path that cannot end (a guard, never reached in tests).
    for depth in 0..100_000 {
        let surface = scene.nearest_surface(o, d, f64::INFINITY);
        let t_surf = surface.map_or(f64::INFINITY, |s| s.0);
        let mut scattered = false;
        if let Some((t0, t1)) =
            boundary_interval(&scene.boundary, o, d).filter(|&(t0, _)| t0 < t_surf)
        {
            let t_end = t1.min(t_surf);
            let s = beta.free_flight(scene, rng);
            if t0 + s < t_end {
                beta.scatter_after(scene, s);
                o += d * (t0 + s);
                scatterings += 1;
                scattered = true;
                let term = if had_surface {
                    Term::Indirect
                } else {
                    match scatterings {
                        1 => Term::Order1,
                        2 => Term::Order2,
                        _ => Term::Order3Plus,
                    }
                };
                // Next-event estimation to every light.
                if wants(term) {
                    let b = beta.value();
                    for (to_light, value) in scene.incident(o) {
                        let v: Rgb = std::array::from_fn(|k| {
                            b[k] * scene.phase[k].eval(to_light.dot(d)) * value[k]
                        });
                        add(&mut out[term.index()], finite(v));
                    }
                }
                d = beta.scatter_direction(scene, d, rng);
            } else {
                let len = t_end - t0;
                let tr: Rgb = std::array::from_fn(|k| (-scene.sigma_t[k] * len).exp());
                beta.step(tr, tr);
                if t_end < t_surf {
                    // Left the medium before any surface: continue from the exit point.
                    o += d * t_end;
                    continue_path(&mut beta, depth, config, rng);
                    if beta.is_zero() {
                        break;
                    }
                    continue;
                }
            }
        }
        if !scattered {
            let Some((t, i)) = surface else { break };
            let plane = scene.planes[i];
            o += d * t;
            let n = if plane.frame.z.dot(d) < 0.0 {
                plane.frame.z
            } else {
                -plane.frame.z
            };
            let term = if scatterings == 0 && !had_surface {
                Term::Surface
            } else {
                Term::Indirect
            };
            if wants(term) {
                let x = o + n * 1e-9;
                let beta = beta.value();
                for (to_light, value) in scene.incident(x) {
                    let cos = to_light.dot(n);
                    if cos > 0.0 {
                        let v: Rgb = std::array::from_fn(|k| {
                            beta[k] * plane.albedo[k] / std::f64::consts::PI * cos * value[k]
                        });
                        add(&mut out[term.index()], finite(v));
                    }
                }
            }
            had_surface = true;
            if !wants(Term::Indirect) {
                break;
            }
            // Cosine-weighted bounce: throughput × albedo.
            let (u1, u2): (f64, f64) = (rng.random(), rng.random());
            let r = u1.sqrt();
            let phi = 2.0 * std::f64::consts::PI * u2;
            let f = msnet_medium::Frame::from_z(n);
            d = f.to_world(DVec3::new(
                r * phi.cos(),
                r * phi.sin(),
                (1.0 - u1).max(0.0).sqrt(),
            ));
            o += n * 1e-9;
            // The cosine-weighted pdf is the same for every channel.
            beta.step(plane.albedo, [1.0; 3]);
        }
        if scatterings >= last_useful_scattering {
            break;
        }
        continue_path(&mut beta, depth, config, rng);
        if beta.is_zero() {
            break;
        }
    }
    out
}

/// A path's throughput in a chromatic medium, sampled with one hero channel and weighted by the balance
/// heuristic over the three channels' sampling techniques at the level of the whole path (the hero-wavelength
/// spectral MIS of Wilkie et al. 2014): throughput_k = f_k / ((1/3) Σ_j p_j), where f_k is channel k's path
/// contribution and p_j the path's pdf had channel j sampled it. Each channel's weight stays below 3 f_k / p_k,
/// however long the path; averaging the channels' pdfs per step instead (the first version) multiplies
/// per-step weights up to 3 each and lost 9 % of the energy of a 5-mfp sphere to its heavy tail (measured by
/// the energy test in tests/render.rs).
///
/// Stored relative to the hero's pdf (`f_over_p = f / p_hero`, `ratio = p / p_hero`), rescaled together when the
/// ratios drift far from 1, so nothing under- or overflows on long paths.
struct SpectralThroughput {
    f_over_p: Rgb,
    ratio: Rgb,
    hero: usize,
}

impl SpectralThroughput {
    /// A new path with a hero channel drawn uniformly.
    fn start(rng: &mut Pcg64Mcg) -> Self {
        Self {
            f_over_p: [1.0; 3],
            ratio: [1.0; 3],
            hero: (rng.random::<f64>() * 3.0).min(2.999) as usize,
        }
    }

    /// A free-flight distance from the hero channel's extinction (∞ in a channel that does not extinguish).
    fn free_flight(&self, scene: &RenderScene, rng: &mut Pcg64Mcg) -> f64 {
        let sigma = scene.sigma_t[self.hero];
        if sigma > 0.0 {
            -(1.0 - rng.random::<f64>()).ln() / sigma
        } else {
            f64::INFINITY
        }
    }

    /// Weight a scattering event after a free flight of length `s`.
    fn scatter_after(&mut self, scene: &RenderScene, s: f64) {
        self.step(
            std::array::from_fn(|k| scene.sigma_s[k] * (-scene.sigma_t[k] * s).exp()),
            std::array::from_fn(|k| scene.sigma_t[k] * (-scene.sigma_t[k] * s).exp()),
        );
    }

    /// A new direction after scattering from `d`, sampled with the hero channel's phase function (weighted by
    /// the channels' phase functions when their g differ).
    fn scatter_direction(&mut self, scene: &RenderScene, d: DVec3, rng: &mut Pcg64Mcg) -> DVec3 {
        let w = scene.phase[self.hero]
            .sample(d, [rng.random(), rng.random()])
            .w_out;
        if !scene.phase_shared() {
            let cos = w.dot(d);
            let p: Rgb = std::array::from_fn(|k| scene.phase[k].eval(cos));
            self.step(p, p);
        }
        w
    }

    /// One sampling decision: per-channel contribution factors `f` and pdfs `p` (the hero's drew the sample).
    fn step(&mut self, f: Rgb, p: Rgb) {
        let ph = p[self.hero];
        if !(ph > 0.0) {
            self.f_over_p = [0.0; 3];
            return;
        }
        for k in 0..3 {
            self.f_over_p[k] *= f[k] / ph;
            self.ratio[k] *= p[k] / ph;
        }
        let m = self.ratio.iter().cloned().fold(0.0, f64::max);
        if !(1e-100..=1e100).contains(&m) {
            if m > 0.0 && m.is_finite() {
                self.ratio.iter_mut().for_each(|r| *r /= m);
                self.f_over_p.iter_mut().for_each(|a| *a /= m);
            } else {
                self.f_over_p = [0.0; 3];
            }
        }
    }

    fn value(&self) -> Rgb {
        let mean = self.ratio.iter().sum::<f64>() / 3.0;
        std::array::from_fn(|k| {
            let v = self.f_over_p[k] / mean;
            if v.is_finite() { v } else { 0.0 }
        })
    }

    fn is_zero(&self) -> bool {
        self.f_over_p == [0.0; 3]
    }

    fn scale(&mut self, s: f64) {
        self.f_over_p.iter_mut().for_each(|a| *a *= s);
    }
}

/// Russian roulette after a few bounces: survive with probability q = min(1, largest channel throughput) and
/// divide by q (unbiased). Capping q below 1 instead (0.95, the first version) lets a path in a high-albedo medium
/// survive hundreds of times with throughput ≈ 1 and grow by 1/0.95 each time: fireflies of 10⁴ and more in the
/// 20-mfp thick sphere. With q ≤ 1 the throughput stays below the spectral-MIS bound of 3, and in a bounded
/// medium every path still ends (it leaves).
fn continue_path(
    beta: &mut SpectralThroughput,
    depth: u32,
    config: &RenderConfig,
    rng: &mut Pcg64Mcg,
) {
    if depth < config.max_depth_before_roulette {
        return;
    }
    let q = beta.value().iter().cloned().fold(0.0, f64::max).min(1.0);
    if !(q > 0.0) || rng.random::<f64>() >= q {
        beta.scale(0.0);
        return;
    }
    beta.scale(1.0 / q);
}

#[derive(Default)]
struct NetworkScratch {
    /// Per light path: (ρ, z, θ, φ) per channel, and the sample's weight per channel.
    queries: Vec<[[f32; 4]; 3]>,
    weight: Vec<Rgb>,
    /// One channel's queries in structure-of-arrays form, and the networks' answers.
    cols: [Vec<f32>; 4],
    out: Vec<f32>,
}

/// The fast method for one camera ray.
#[allow(clippy::too_many_arguments)]
fn fast(
    scene: &RenderScene,
    ms: &MsSource,
    paths: &[LightPath],
    later: &[LightPath],
    o: DVec3,
    d: DVec3,
    config: &RenderConfig,
    rng: &mut Pcg64Mcg,
    secs: &mut [f64; 5],
    scratch: &mut NetworkScratch,
) -> [Rgb; 5] {
    let mut out = [[0.0; 3]; 5];
    let wants = |t: Term| config.terms.contains(&t);
    let surface = scene.nearest_surface(o, d, f64::INFINITY);
    let t_surf = surface.map_or(f64::INFINITY, |s| s.0);
    let segment = boundary_interval(&scene.boundary, o, d)
        .filter(|&(t0, _)| t0 < t_surf)
        .map(|(t0, t1)| (t0, t1.min(t_surf)));

    // Surfaces seen directly, shadowed by the medium.
    if wants(Term::Surface) {
        let clock = std::time::Instant::now();
        if let Some((t, i)) = surface {
            let plane = scene.planes[i];
            let x = o + d * t;
            let n = if plane.frame.z.dot(d) < 0.0 {
                plane.frame.z
            } else {
                -plane.frame.z
            };
            let cam_len = scene.length_in_medium(o, d, t);
            for (to_light, value) in scene.incident(x + n * 1e-9) {
                let cos = to_light.dot(n);
                if cos > 0.0 {
                    let v: Rgb = std::array::from_fn(|k| {
                        (-scene.sigma_t[k] * cam_len).exp() * plane.albedo[k] / std::f64::consts::PI
                            * cos
                            * value[k]
                    });
                    add(&mut out[Term::Surface.index()], finite(v));
                }
            }
        }
        secs[0] += clock.elapsed().as_secs_f64();
    }
    let Some((t0, t1)) = segment else { return out };
    let sigma_bar = scene.mean_sigma_t();
    let cam_t = |t: f64| -> Rgb { std::array::from_fn(|k| (-scene.sigma_t[k] * (t - t0)).exp()) };

    // Order 1: next-event estimation along the camera segment, one mixture sample per light.
    if wants(Term::Order1) {
        let clock = std::time::Instant::now();
        for light in &scene.lights {
            let sample = match *light {
                Light::Point { position, .. } | Light::Spot { position, .. } => {
                    Mixture::new(o, d, t0, t1, sigma_bar, position)
                        .sample(rng.random(), rng.random())
                }
                Light::Directional { .. } => {
                    let e = Exponential::new(t0, t1, sigma_bar);
                    let t = e.sample(rng.random());
                    crate::sampling::DistanceSample { t, pdf: e.pdf(t) }
                }
            };
            let x = o + d * sample.t;
            if let Some(ls) = light.sample_at(x)
                && let Some(tr) = scene.shadow_transmittance(x, &ls)
            {
                let ct = cam_t(sample.t);
                let v: Rgb = std::array::from_fn(|k| {
                    ct[k]
                        * scene.sigma_s[k]
                        * scene.phase[k].eval(ls.to_light.dot(d))
                        * tr[k]
                        * ls.value[k]
                        / sample.pdf
                });
                add(&mut out[Term::Order1.index()], finite(v));
            }
        }
        secs[1] += clock.elapsed().as_secs_f64();
    }

    // What a set of VRLs scatters once more towards the camera along its segment: one sample per VRL.
    let lit_by_vrls = |vrls: &[LightPath], rng: &mut Pcg64Mcg| -> Rgb {
        let mut sum = [0.0; 3];
        for p in vrls.iter().filter(|p| p.power != [0.0; 3]) {
            let sampling = config.vrl_sampling;
            if let Some(v) = vrl_estimate(scene, p, o, d, (t0, t1), sigma_bar, sampling, rng) {
                add(&mut sum, v);
            }
        }
        sum
    };

    // Order 2: every VRL lights the camera segment; one joint sample per VRL.
    if wants(Term::Order2) {
        let clock = std::time::Instant::now();
        add(&mut out[Term::Order2.index()], lit_by_vrls(paths, rng));
        secs[2] += clock.elapsed().as_secs_f64();
    }

    // Order ≥ 3 by VRLs: every later segment of every light path lights the camera segment.
    if wants(Term::Order3Plus) && matches!(ms, MsSource::Vrl) {
        let clock = std::time::Instant::now();
        add(&mut out[Term::Order3Plus.index()], lit_by_vrls(later, rng));
        secs[3] += clock.elapsed().as_secs_f64();
    }

    // Order ≥ 3: every light path's entry is a dirac source; one sample per path along the camera segment.
    if wants(Term::Order3Plus) && matches!(ms, MsSource::Table(_) | MsSource::Network(_)) {
        let clock = std::time::Instant::now();
        let w_out = -d;
        scratch.weight.clear();
        scratch.queries.clear();
        for p in paths {
            if p.power == [0.0; 3] {
                continue;
            }
            let s =
                Mixture::new(o, d, t0, t1, sigma_bar, p.origin).sample(rng.random(), rng.random());
            let x = o + d * s.t;
            let rel = x - p.origin;
            let z = rel.dot(p.dir);
            let radial = rel - p.dir * z;
            let rho = radial.length();
            let cos_t = w_out.dot(p.dir).clamp(-1.0, 1.0);
            let phi = if rho > 1e-12 {
                let e_rho = radial / rho;
                let e_phi = p.dir.cross(e_rho);
                w_out.dot(e_phi).atan2(w_out.dot(e_rho)).abs()
            } else {
                0.0
            };
            let theta = cos_t.acos();
            let ct = cam_t(s.t);
            let weight: Rgb =
                std::array::from_fn(|k| p.power[k] * ct[k] * scene.sigma_t[k].powi(3) / s.pdf);
            match ms {
                MsSource::Table(table) => {
                    let v: Rgb = std::array::from_fn(|k| {
                        weight[k]
                            * table.lookup(
                                k,
                                scene.sigma_t[k] * rho,
                                scene.sigma_t[k] * z,
                                theta,
                                phi,
                            )
                    });
                    add(&mut out[Term::Order3Plus.index()], finite(v));
                }
                MsSource::Network(_) => {
                    scratch.queries.push(std::array::from_fn(|k| {
                        [
                            (scene.sigma_t[k] * rho) as f32,
                            (scene.sigma_t[k] * z) as f32,
                            theta as f32,
                            phi as f32,
                        ]
                    }));
                    scratch.weight.push(weight);
                }
                MsSource::None | MsSource::Vrl => {}
            }
        }
        if let MsSource::Network(model) = ms
            && !scratch.queries.is_empty()
        {
            let queries = &scratch.queries;
            for k in 0..3 {
                for (i, col) in scratch.cols.iter_mut().enumerate() {
                    col.clear();
                    col.extend(queries.iter().map(|q| q[k][i]));
                }
                scratch.out.resize(queries.len(), 0.0);
                let [a, b, c, e] = &scratch.cols;
                model.channels[k].eval_batch([a, b, c, e], &mut scratch.out);
                let mut sum = 0.0;
                for (q, &j) in scratch.out.iter().enumerate() {
                    // The networks are defined on their table's grid: zero outside it, as for the table.
                    let n = &model.channels[k].norm;
                    let inside = queries[q][k][0] <= n.input_max[0]
                        && queries[q][k][1] >= n.input_min[1]
                        && queries[q][k][1] <= n.input_max[1];
                    if inside {
                        sum += scratch.weight[q][k] * j as f64;
                    }
                }
                if sum.is_finite() {
                    out[Term::Order3Plus.index()][k] += sum;
                }
            }
        }
        secs[3] += clock.elapsed().as_secs_f64();
    }
    out
}

/// One sample of a VRL's light scattered once more on the camera segment [t0, t1] of the ray (o, d): the double
/// integral over both segments with both phase functions, both transmittances and 1/d². `sigma_bar` is the
/// channels' mean extinction, which the distance samplers use.
fn vrl_estimate(
    scene: &RenderScene,
    p: &LightPath,
    o: DVec3,
    d: DVec3,
    (t0, t1): (f64, f64),
    sigma_bar: f64,
    sampling: VrlSampling,
    rng: &mut Pcg64Mcg,
) -> Option<Rgb> {
    let (u, pdf_u, s) = match sampling {
        VrlSampling::Joint => {
            let (u, pdf_u) = sample_on_vrl(p, o, d, sigma_bar, rng);
            let y = p.origin + p.dir * u;
            let s = Mixture::new(o, d, t0, t1, sigma_bar, y).sample(rng.random(), rng.random());
            (u, pdf_u, s)
        }
        VrlSampling::Uniform => {
            let u = rng.random::<f64>() * p.length;
            let y = p.origin + p.dir * u;
            let e = crate::sampling::Equiangular::new(o, d, t0, t1, y);
            let t = e.sample(rng.random());
            (
                u,
                1.0 / p.length,
                crate::sampling::DistanceSample { t, pdf: e.pdf(t) },
            )
        }
    };
    let y = p.origin + p.dir * u;
    let x = o + d * s.t;
    let r = x - y;
    let d2 = r.length_squared();
    if !(d2 > 0.0) {
        return None;
    }
    let dist = d2.sqrt();
    let w_yx = r / dist;
    let ct: Rgb = std::array::from_fn(|k| (-scene.sigma_t[k] * (s.t - t0)).exp());
    let v: Rgb = std::array::from_fn(|k| {
        let st = scene.sigma_t[k];
        p.power[k]
            * (-st * u).exp()
            * scene.sigma_s[k]
            * scene.phase[k].eval(p.dir.dot(w_yx))
            * (-st * dist).exp()
            / d2
            * scene.sigma_s[k]
            * scene.phase[k].eval(-w_yx.dot(d))
            * ct[k]
            / (pdf_u * s.pdf)
    });
    Some(finite(v))
}

/// A point on the VRL: half the time with density ∝ 1/√(h² + v² sin²θ) (the distance to the camera line, Novák et
/// al. 2012), half the time ∝ the VRL's transmittance. Returns (u, pdf).
fn sample_on_vrl(p: &LightPath, o: DVec3, d: DVec3, sigma: f64, rng: &mut Pcg64Mcg) -> (f64, f64) {
    let len = p.length;
    // Closest points of the two lines.
    let w = p.dir;
    let r = p.origin - o;
    let b = w.dot(d);
    let sin2 = (1.0 - b * b).max(0.0);
    let sin = sin2.sqrt();
    let exp = Exponential::new(0.0, len, sigma);
    if sin < 1e-6 {
        let u = exp.sample(rng.random());
        return (u, exp.pdf(u));
    }
    // Parameter on the VRL closest to the camera line, and the distance between the lines.
    let u_c = (b * r.dot(d) - r.dot(w)) / sin2;
    let h = (r.dot(w.cross(d)) / sin).abs().max(1e-9 * len.max(1e-9));
    let a0 = ((0.0 - u_c) * sin / h).asinh();
    let a1 = ((len - u_c) * sin / h).asinh();
    let pdf_novak = |u: f64| sin / ((h * h + (u - u_c).powi(2) * sin2).sqrt() * (a1 - a0));
    let u = if rng.random::<f64>() < 0.5 {
        (u_c + h / sin * (a0 + rng.random::<f64>() * (a1 - a0)).sinh()).clamp(0.0, len)
    } else {
        exp.sample(rng.random())
    };
    (u, 0.5 * (pdf_novak(u) + exp.pdf(u)))
}
