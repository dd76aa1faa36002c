//! The renderer's throughput on the milk-sphere fixture, one frame per iteration (run with `RAYON_NUM_THREADS=1`
//! for per-core figures):
//!
//! - `path_trace_128`: path-traced samples per second at 128 × 128 (one sample per pixel, every term);
//! - `vrl_order2`: VRL evaluations per second (pixels × light paths, order 2 only);
//! - `order3_table` / `order3_network`: order ≥ 3 queries per second (pixels × light paths, three channels each)
//!   with the full table and with the networks evaluated directly, in the same run (the infinite model, light-path
//!   sources: the paper's);
//! - `order3_{table,network}_images`: the same with the default boundary model (one mirror source per query on
//!   the sphere: two J evaluations and the tilted plane per query);
//! - `order3_camera_{table,network}_{infinite,images}`: camera-driven sources, 256 entry samples per pixel
//!   (a probe ray, a light connection and one query with its images each): entry samples per second;
//! - `sampler/{independent,sobol}`: a pixel's draws per second, 64 a pixel's frame (the camera's window, then
//!   order 3+'s four entry samples of 8 draws each, as the fast method enters them).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use msnet_artifacts::scene::parse_scene;
use msnet_render::sampler::{ORDER3_WINDOW, Sampler, Sequence};
use msnet_render::{
    BoundaryModel, FirstFlight, Method, MsSource, RenderConfig, RenderScene, SourceSampling, TERMS,
    Term, render,
};
use msnet_table::boundary::ExtrapolationProfile;
use msnet_table::grid::Grid;
use msnet_weights::network::{ChannelNet, InputWarp, Normalization, PAPER_ARCHITECTURE};
use rand::RngExt;

const FIXTURE: &str = include_str!("../../../fixtures/scenes/milk-sphere.json");

fn scene(size: u32) -> RenderScene {
    let mut v: serde_json::Value = serde_json::from_str(FIXTURE).unwrap();
    v["camera"]["width"] = size.into();
    v["camera"]["height"] = size.into();
    RenderScene::new(&parse_scene(&v.to_string()).unwrap())
}

fn model(g: &Grid) -> msnet_weights::CompactModel {
    let norm = Normalization {
        warp: InputWarp::Polar,
        input_min: [g.rho.min(), g.z.min(), g.theta.min(), g.phi.min()].map(|v| v as f32),
        input_max: [g.rho.max(), g.z.max(), g.theta.max(), g.phi.max()].map(|v| v as f32),
        output_shift: -4.0,
        output_scale: 2.0,
    };
    msnet_weights::CompactModel::new(std::array::from_fn(|c| {
        ChannelNet::pseudo_random(PAPER_ARCHITECTURE, norm, 0.5, 3 + c as u32)
    }))
    .unwrap()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("render_one_frame");
    g.sample_size(10);
    let pt_scene = scene(128);
    g.throughput(Throughput::Elements(128 * 128));
    g.bench_function("path_trace_128", |b| {
        let config = RenderConfig {
            method: Method::PathTrace,
            terms: TERMS.to_vec(),
            frames: 1,
            ..RenderConfig::default()
        };
        b.iter(|| render(&pt_scene, &MsSource::None, &config, &|_| {}))
    });

    let size = 32u64;
    let light_paths = 256usize;
    let s = scene(size as u32);
    // Queries only count for pixels whose ray meets the medium; count them once.
    let in_medium = (0..size * size)
        .filter(|&k| {
            let d = s
                .camera
                .direction((k % size) as f64 + 0.5, (k / size) as f64 + 0.5);
            msnet_render::geometry::boundary_interval(&s.boundary, s.camera.origin, d).is_some()
        })
        .count() as u64;
    g.throughput(Throughput::Elements(in_medium * light_paths as u64));
    let config = |terms: Vec<Term>| RenderConfig {
        terms,
        frames: 1,
        light_paths,
        ..RenderConfig::default()
    };
    let order2 = config(vec![Term::Order2]);
    g.bench_function("vrl_order2", |b| {
        b.iter(|| render(&s, &MsSource::None, &order2, &|_| {}))
    });
    let grid = Grid::warped(10.0, -10.0, 10.0, [64, 100, 32, 16]);
    let grids = [grid.clone(), grid.clone(), grid.clone()];
    let networks = model(&grid);
    let table = MsSource::Table(Box::new(msnet_weights::decode_to_table(&networks, &grids)));
    let network = MsSource::Network(Box::new(networks));
    let order3 = config(vec![Term::Order3Plus]);
    g.bench_function("order3_table", |b| {
        b.iter(|| render(&s, &table, &order3, &|_| {}))
    });
    g.bench_function("order3_network", |b| {
        b.iter(|| render(&s, &network, &order3, &|_| {}))
    });
    let k = [0.6; 3];
    let images = RenderConfig {
        boundary: BoundaryModel::Images { k, blend: [0.0; 3] },
        ..order3.clone()
    };
    g.bench_function("order3_table_images", |b| {
        b.iter(|| render(&s, &table, &images, &|_| {}))
    });
    g.bench_function("order3_network_images", |b| {
        b.iter(|| render(&s, &network, &images, &|_| {}))
    });
    // The image model without the cut first flight, with it, and as msnet-precompute now calibrates it: the Milne depth profile and k per incidence angle (a
    // typical thick-sphere table of ratios); "images" alone is the constant profile without them.
    let scales = [[1.0, 0.99, 0.96, 0.92, 0.88, 0.85]; 3];
    for (name, boundary, extrapolation, incidence_scale, first_flight) in [
        (
            "infinite",
            BoundaryModel::Infinite,
            ExtrapolationProfile::Constant,
            None,
            FirstFlight::Exact,
        ),
        (
            "images_uncut",
            BoundaryModel::Images { k, blend: [0.0; 3] },
            ExtrapolationProfile::Constant,
            None,
            FirstFlight::Infinite,
        ),
        (
            "images",
            BoundaryModel::Images { k, blend: [0.0; 3] },
            ExtrapolationProfile::Constant,
            None,
            FirstFlight::Exact,
        ),
        (
            "images_milne_incidence",
            BoundaryModel::Images { k, blend: [0.0; 3] },
            ExtrapolationProfile::Milne,
            Some(scales),
            FirstFlight::Exact,
        ),
    ] {
        let camera = RenderConfig {
            boundary,
            extrapolation,
            incidence_scale,
            first_flight,
            sources: SourceSampling::Camera {
                samples: light_paths,
            },
            ..order3.clone()
        };
        for (ms_name, ms) in [("table", &table), ("network", &network)] {
            g.bench_function(format!("order3_camera_{ms_name}_{name}"), |b| {
                b.iter(|| render(&s, ms, &camera, &|_| {}))
            });
        }
    }
    g.finish();

    let mut g = c.benchmark_group("sampler");
    g.throughput(Throughput::Elements(64 * 1024));
    for (name, sequence) in [
        ("independent", Sequence::Independent),
        ("sobol", Sequence::Sobol),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut sum = 0.0f64;
                for pixel in 0..1024 {
                    let mut rng = Sampler::for_pixel(sequence, 1, 17, pixel);
                    for _ in 0..32 {
                        sum += rng.random::<f64>();
                    }
                    for k in 0..4 {
                        rng.enter(ORDER3_WINDOW, k, 4);
                        for _ in 0..8 {
                            sum += rng.random::<f64>();
                        }
                    }
                }
                sum
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
