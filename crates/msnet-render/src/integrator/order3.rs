//! Order ≥ 3 of the fast method from a precomputed infinite-medium solution: every light path's entry into the
//! medium is a dirac source (position, direction, power), and one distance sample per source on the camera segment
//! integrates `Φ · T(t) · σt³ J₁(frame(x_t), −ω_cam)` (DESIGN.md §2–3), with J from a table (full or decoded) or
//! from the networks evaluated in batches.

use rand::RngExt;
use rand_pcg::Pcg64Mcg;

use super::fast::CameraSegment;
use super::light_paths::LightPath;
use super::{add, finite};
use crate::config::MsSource;
use crate::sampling::Mixture;
use crate::scene::{RenderScene, Rgb};
use msnet_table::SourceCoords;

/// Per-ray buffers of the network branch, reused across the pixels of a row.
#[derive(Debug, Default)]
pub(crate) struct NetworkScratch {
    /// Per light path: (ρ, z, θ, φ) per channel, and the sample's weight per channel.
    queries: Vec<[[f32; 4]; 3]>,
    weight: Vec<Rgb>,
    /// One channel's queries in structure-of-arrays form, and the networks' answers.
    cols: [Vec<f32>; 4],
    out: Vec<f32>,
}

/// The order ≥ 3 light along `seg` from every light path's entry point, with J from `ms` (table or networks).
pub(crate) fn order3_from_sources(
    scene: &RenderScene,
    ms: &MsSource,
    paths: &[LightPath],
    seg: &CameraSegment,
    sigma_bar: f64,
    rng: &mut Pcg64Mcg,
    scratch: &mut NetworkScratch,
) -> Rgb {
    let mut out = [0.0; 3];
    let (o, d) = (seg.o, seg.d);
    let w_out = -d;
    scratch.weight.clear();
    scratch.queries.clear();
    for p in paths.iter().filter(|p| p.carries_power()) {
        let s = Mixture::new(o, d, seg.t0, seg.t1, sigma_bar, p.origin)
            .sample(rng.random(), rng.random());
        let x = o + d * s.t;
        let c = SourceCoords::new(x - p.origin, p.dir, w_out);
        let ct = seg.transmittance(scene, s.t);
        let weight: Rgb =
            std::array::from_fn(|k| p.power[k] * ct[k] * scene.sigma_t[k].powi(3) / s.pdf);
        match ms {
            MsSource::Table(table) => {
                let v: Rgb = std::array::from_fn(|k| {
                    let st = scene.sigma_t[k];
                    weight[k] * table.lookup(k, st * c.rho, st * c.z, c.theta, c.phi)
                });
                add(&mut out, finite(v));
            }
            MsSource::Network(_) => {
                scratch.queries.push(std::array::from_fn(|k| {
                    let st = scene.sigma_t[k];
                    [
                        (st * c.rho) as f32,
                        (st * c.z) as f32,
                        c.theta as f32,
                        c.phi as f32,
                    ]
                }));
                scratch.weight.push(weight);
            }
            MsSource::None | MsSource::VrlAllOrders => {}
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
            let net = &model.channels[k];
            net.eval_batch([a, b, c, e], &mut scratch.out);
            let mut sum = 0.0;
            for (q, &j) in scratch.out.iter().enumerate() {
                // The networks are defined on their table's grid: zero outside it, as for the table.
                if net.norm.covers(queries[q][k][0], queries[q][k][1]) {
                    sum += scratch.weight[q][k] * j as f64;
                }
            }
            if sum.is_finite() {
                out[k] += sum;
            }
        }
    }
    out
}
