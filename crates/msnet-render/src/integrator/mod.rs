//! The estimators and the progressive frame loop. One estimator per file:
//!
//! - [`path`]: the reference path tracer, split by term;
//! - [`throughput`]: the hero-channel spectral throughput and Russian roulette it and the light paths share;
//! - [`light_paths`]: light paths of the fast method (emission, continuation through the medium);
//! - [`segment`]: the camera ray's segment through the medium, which the fast method's estimators integrate along;
//! - [`fast`]: the fast method for one camera ray, calling [`surface`], [`single`], [`vrl`] and [`order3`].
//!
//! Every frame draws its own light paths (seeded by frame) and every pixel its own random stream (seeded by frame
//! and pixel), so the image is the same for any thread count.

pub mod entry_points;
pub mod fast;
pub mod images;
pub mod indirect;
pub mod light_paths;
pub mod order3;
pub mod path;
pub mod returning;
pub mod segment;
pub mod single;
pub mod surface;
pub mod through_interface;
mod throughput;
pub mod vrl;

use rand::RngExt;
use rayon::prelude::*;

use crate::config::{Method, MsSource, RenderConfig};
use crate::film::Accumulated;
use crate::sampler::Sampler;
use crate::scene::{RenderScene, Rgb};
use crate::terms::{PerTerm, Term};
use fast::{FastFrame, FastScratch};
pub use light_paths::{LightPath, continue_light_paths, trace_light_paths};
pub use path::path_trace;

fn pixel_rng(config: &RenderConfig, frame: usize, pixel: usize) -> Sampler {
    Sampler::for_pixel(config.sequence, config.seed, frame, pixel)
}

/// One pixel in this many has its terms timed (17: coprime with the usual image widths, so the timed pixels
/// spread over the image instead of lining up in columns).
const TIMED_PIXEL_STRIDE: usize = 17;

/// Whether the fast method needs the light paths' later segments (VRLs for orders ≥ 3): for the order ≥ 3 term,
/// and for the indirect term, whose rays off the planes see every order.
fn needs_later_segments(scene: &RenderScene, config: &RenderConfig) -> bool {
    config.wants(Term::Order3Plus) || (config.wants(Term::Indirect) && !scene.planes.is_empty())
}

/// Render progressively: frame after frame until `frames` or the time budget. `progress` gets the frames done.
pub fn render(
    scene: &RenderScene,
    ms: &MsSource,
    config: &RenderConfig,
    progress: &(dyn Fn(usize) + Sync),
) -> Accumulated {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut acc = Accumulated::new(w, h);
    let start = std::time::Instant::now();
    for frame in 0..config.frames {
        let setup = std::time::Instant::now();
        let mut rng = pixel_rng(config, frame, usize::MAX);
        let fast = config.method == Method::Fast;
        let paths = if fast {
            trace_light_paths(scene, config.light_paths, &mut rng)
        } else {
            Vec::new()
        };
        let later = if !fast || !needs_later_segments(scene, config) {
            Vec::new()
        } else if matches!(ms, MsSource::VrlAllOrders) {
            continue_light_paths(scene, &paths, config, u32::MAX, &mut rng)
        } else if ms.is_precomputed() && config.exact_bounces > 1 {
            continue_light_paths(scene, &paths, config, config.exact_bounces - 1, &mut rng)
        } else {
            Vec::new()
        };
        let images = images::ImagePlanes::new(scene, &config.boundary).map(|i| {
            i.with_first_flight(config.first_flight)
                .with_extrapolation(config.extrapolation)
                .with_incidence_scale(config.incidence_scale)
        });
        let frame_ctx = FastFrame {
            scene,
            ms,
            config,
            paths: &paths,
            later: &later,
            images,
            profile: entry_points::RadialProfile::for_scene(
                scene,
                images.map_or(0.0, |i| i.mean_z_b()),
            ),
            sources: config.sources_for(scene),
            want: PerTerm::from_fn(|t| config.wants(t)),
            returning: returning::gathers_returning_light(scene, ms, config),
        };
        acc.frame_seconds += setup.elapsed().as_secs_f64();
        let rows: Vec<(Vec<PerTerm<Rgb>>, PerTerm<f64>)> = (0..h)
            .into_par_iter()
            .map(|y| {
                let mut scratch = FastScratch::default();
                let row = (0..w)
                    .map(|x| {
                        let mut rng = pixel_rng(config, frame, y * w + x);
                        scratch.seconds.on = (y * w + x) % TIMED_PIXEL_STRIDE == 0;
                        let d = scene.camera.direction(
                            x as f64 + rng.random::<f64>(),
                            y as f64 + rng.random::<f64>(),
                        );
                        let o = scene.camera.origin;
                        match config.method {
                            Method::PathTrace => path_trace(scene, o, d, config, &mut rng),
                            Method::Fast => frame_ctx.radiance(o, d, &mut rng, &mut scratch),
                        }
                    })
                    .collect();
                (row, scratch.seconds.seconds)
            })
            .collect();
        for (_, secs) in &rows {
            for (t, s) in secs.iter() {
                acc.term_seconds[t] += s;
            }
        }
        let film = std::time::Instant::now();
        acc.add_frame(rows.into_iter().flat_map(|(row, _)| row));
        acc.frame_seconds += film.elapsed().as_secs_f64();
        progress(acc.frames);
        if config
            .time_budget
            .is_some_and(|b| start.elapsed().as_secs_f64() >= b)
        {
            break;
        }
    }
    acc.wall_time_s = start.elapsed().as_secs_f64();
    // Thread-seconds to the wall-seconds of the pixels (the frames' light paths and the film are timed apart).
    let busy: f64 = acc.term_seconds.values().sum();
    if busy > 0.0 {
        let scale = (acc.wall_time_s - acc.frame_seconds).max(0.0) / busy;
        acc.term_seconds.0.iter_mut().for_each(|s| *s *= scale);
    }
    acc
}
