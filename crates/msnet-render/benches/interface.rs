//! The refracted connection through a dielectric sphere (`msnet_render::interface::refracted_paths`): per
//! connection, from 4 096 points inside the unit sphere (n = 1.35) to a point light at distance 4.1, against the
//! straight connection it replaces (a direction and 1/d²); and through the unit sphere as a mesh of 8 192 flat
//! facets (`refracted_mesh_paths`: every facet's connection, the hierarchy pruning by normal cones), from the
//! same points. Run with `cargo bench -p msnet-render --bench interface`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::DVec3;
use msnet_render::interface::{MAX_MESH_PATHS, refracted_mesh_paths, refracted_paths};
use msnet_render::mesh::MeshShape;
use rand::{RngExt, SeedableRng};

fn bench(c: &mut Criterion) {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
    let points: Vec<DVec3> = (0..4096)
        .map(|_| {
            msnet_medium::sample_uniform_sphere([rng.random(), rng.random()])
                * rng.random::<f64>().cbrt()
                * 0.999
        })
        .collect();
    let light = DVec3::new(2.0, 3.0, 2.0);
    let mut g = c.benchmark_group("connection");
    g.throughput(Throughput::Elements(points.len() as u64));
    g.bench_function("refracted_sphere", |b| {
        b.iter(|| {
            points
                .iter()
                .filter_map(|&x| refracted_paths::<2>((DVec3::ZERO, 1.0), 1.35, x, light)[0])
                .map(|p| p.spread)
                .sum::<f64>()
        })
    });
    let mesh = MeshShape::new(&msnet_artifacts::mesh::tessellated_sphere([0.0; 3], 1.0, 5));
    g.bench_function("refracted_mesh_8k", |b| {
        b.iter(|| {
            points
                .iter()
                .map(|&x| {
                    refracted_mesh_paths::<MAX_MESH_PATHS>(&mesh, 1.35, x, light)
                        .iter()
                        .flatten()
                        .map(|p| p.spread)
                        .sum::<f64>()
                })
                .sum::<f64>()
        })
    });
    g.bench_function("straight", |b| {
        b.iter(|| {
            points
                .iter()
                .map(|&x| {
                    let v = light - x;
                    v.normalize().x / v.length_squared()
                })
                .sum::<f64>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
