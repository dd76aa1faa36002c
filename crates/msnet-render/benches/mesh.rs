//! Ray queries against a triangle-mesh boundary, next to the analytic sphere's, and the mesh loader (run with
//! `RAYON_NUM_THREADS=1`; every query is single-threaded anyway):
//!
//! - `closest_hit/{sphere_131k,torus_110k}`: closest hits per second of 4 096 rays from a sphere of radius 3 toward
//!   random points inside radius 1, on the unit sphere as 131 072 triangles and a torus of 110 592, and on the
//!   torus fixture's 9 216 (whose hierarchy fits in the core's cache);
//! - `closest_hit/analytic_sphere`: the same rays against the sphere in closed form (`boundary_interval`);
//! - `first_interval/sphere_131k`: the renderer's query, the first interval in the medium (two hits);
//! - `torus_9k/all_intervals`: every interval of the same rays through the torus fixture by one traversal (the
//!   entry points' probe lines), and `torus_9k/nearest`: the nearest surface point of points near the torus;
//! - `load_obj/sphere_131k`: reading, welding and checking that mesh from an OBJ file (triangles per second);
//!   `load_obj/sphere_131k_hierarchy`: building its hierarchy.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::DVec3;
use msnet_artifacts::mesh::{TriangleMesh, load_mesh, tessellated_sphere, torus, write_obj};
use msnet_render::geometry::{Shape, boundary_interval};
use msnet_render::mesh::{Facing, MeshShape};
use rand::{RngExt, SeedableRng};

fn rays(n: usize) -> Vec<(DVec3, DVec3)> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
    (0..n)
        .map(|_| {
            let o = 3.0 * msnet_medium::sample_uniform_sphere([rng.random(), rng.random()]);
            let target = msnet_medium::sample_uniform_sphere([rng.random(), rng.random()])
                * rng.random::<f64>().cbrt();
            (o, (target - o).normalize())
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let rays = rays(4096);
    let meshes: [(&str, TriangleMesh); 3] = [
        ("sphere_131k", tessellated_sphere([0.0; 3], 1.0, 7)),
        ("torus_110k", torus([0.0; 3], 0.7, 0.3, 384, 144)),
        ("torus_9k", torus([0.0; 3], 1.0, 0.4, 96, 48)),
    ];
    let mut g = c.benchmark_group("closest_hit");
    g.throughput(Throughput::Elements(rays.len() as u64));
    for (name, mesh) in &meshes {
        let shape = MeshShape::new(mesh);
        g.bench_function(*name, |b| {
            b.iter(|| {
                rays.iter()
                    .filter_map(|&(o, d)| shape.closest_hit(o, d, 0.0, f64::INFINITY, Facing::Any))
                    .count()
            })
        });
    }
    let analytic = Shape::Sphere {
        center: [0.0; 3],
        radius: 1.0,
    };
    g.bench_function("analytic_sphere", |b| {
        b.iter(|| {
            rays.iter()
                .filter_map(|&(o, d)| boundary_interval(&analytic, o, d))
                .count()
        })
    });
    g.finish();

    let mut g = c.benchmark_group("first_interval");
    g.throughput(Throughput::Elements(rays.len() as u64));
    let shape = MeshShape::new(&meshes[0].1);
    g.bench_function("sphere_131k", |b| {
        b.iter(|| {
            rays.iter()
                .filter_map(|&(o, d)| shape.first_interval(o, d))
                .count()
        })
    });
    g.finish();

    // The fast method's queries on the torus fixture: every interval of a line (the entry points' probes), and
    // the nearest surface point of a receiver (its boundary normal and depth).
    let torus = MeshShape::new(&meshes[2].1);
    let mut g = c.benchmark_group("torus_9k");
    g.throughput(Throughput::Elements(rays.len() as u64));
    g.bench_function("all_intervals", |b| {
        let mut out = Vec::new();
        b.iter(|| {
            rays.iter()
                .map(|&(o, d)| {
                    out.clear();
                    torus.intervals_from_outside(o, d, &mut out);
                    out.len()
                })
                .sum::<usize>()
        })
    });
    g.bench_function("nearest", |b| {
        b.iter(|| {
            rays.iter()
                .map(|&(o, d)| torus.nearest(o + d * 2.5).1)
                .sum::<f64>()
        })
    });
    g.finish();

    let dir = std::env::temp_dir().join(format!("msnet-mesh-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("sphere.obj");
    let mut bytes = Vec::new();
    write_obj(&meshes[0].1, &mut bytes).unwrap();
    std::fs::write(&file, bytes).unwrap();
    let mut g = c.benchmark_group("load_obj");
    g.sample_size(10);
    g.throughput(Throughput::Elements(meshes[0].1.triangles.len() as u64));
    g.bench_function("sphere_131k", |b| {
        b.iter(|| load_mesh(&file, 1.0, [0.0; 3]).unwrap().triangles.len())
    });
    g.bench_function("sphere_131k_hierarchy", |b| {
        b.iter(|| MeshShape::new(&meshes[0].1).size)
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
