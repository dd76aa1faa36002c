//! Shared helpers of the table's integration tests.

use msnet_table::grid::{Grid, default_extent};
use msnet_table::precompute::{PrecomputeConfig, Precomputed, precompute};

/// A small grid with the default extent rule for (α, g).
pub fn small_grid(albedo: f64, g: f64, resolution: [usize; 4]) -> Grid {
    let r = default_extent(albedo, g);
    Grid::warped(r, -r, r, resolution)
}

pub fn run(albedo: f64, g: f64, grid: Grid, photons: u64, seed: u64) -> Precomputed {
    let config = PrecomputeConfig {
        albedo: [albedo; 3],
        g: [g; 3],
        grids: [grid.clone(), grid.clone(), grid],
        kill_radius: [None; 3],
        photons,
        seed,
    };
    precompute(&config, &|_| {}).expect("valid configuration")
}

/// Cells of channel 0 above `fraction` of its peak.
pub fn cells_above(p: &Precomputed, fraction: f32) -> Vec<usize> {
    let values = p.table.channel(0);
    let peak = values.iter().cloned().fold(0.0_f32, f32::max);
    (0..values.len())
        .filter(|&i| values[i] > fraction * peak)
        .collect()
}

pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
