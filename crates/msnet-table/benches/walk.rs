//! Random-walk throughput: scattering events per second on one core, for an isotropic milk-like medium (direction
//! histogram of one bin) and a forward-scattering one (full 32 × 16 direction histogram).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use msnet_table::grid::{DEFAULT_RESOLUTION, Grid, default_extent};
use msnet_table::precompute::{PrecomputeConfig, precompute};

fn config(albedo: f64, g: f64, photons: u64, resolution: [usize; 4]) -> PrecomputeConfig {
    let r = default_extent(albedo, g);
    let grid = Grid::warped(r, -r, r, resolution);
    PrecomputeConfig {
        albedo: [albedo, albedo * 0.999, albedo * 0.997],
        g: [g; 3],
        grids: [grid.clone(), grid.clone(), grid],
        kill_radius: [None; 3],
        photons,
        seed: 1,
    }
}

fn bench_walk(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("walk_one_core");
    group.sample_size(10);
    // The anisotropic case on a small grid measures the walk; on the default grid the per-batch kernel dominates.
    for (name, albedo, g, photons, resolution) in [
        (
            "isotropic_albedo_0.999_default_grid",
            0.999,
            0.0,
            512,
            DEFAULT_RESOLUTION,
        ),
        (
            "forward_g0.9_albedo_0.99_grid_16x20x8x4",
            0.99,
            0.9,
            4096,
            [16, 20, 8, 4],
        ),
        (
            "forward_g0.9_albedo_0.99_default_grid",
            0.99,
            0.9,
            1024,
            DEFAULT_RESOLUTION,
        ),
    ] {
        let cfg = config(albedo, g, photons, resolution);
        let events = pool.install(|| precompute(&cfg, &|_| {}).unwrap().scattering_events);
        group.throughput(Throughput::Elements(events));
        group.bench_function(name, |b| {
            b.iter(|| pool.install(|| precompute(&cfg, &|_| {}).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_walk);
criterion_main!(benches);
