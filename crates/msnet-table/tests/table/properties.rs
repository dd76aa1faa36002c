//! Error bars, symmetry, determinism and the extreme cases of DESIGN.md §8.

use crate::common::{cells_above, median, run, small_grid};
use glam::DVec3;
use msnet_table::grid::Grid;
use msnet_table::precompute::{
    PrecomputeConfig, PrecomputeError, direction_bin, exact_energy, precompute,
};

#[test]
fn reported_stderr_matches_the_spread_over_seeds() {
    let grid = small_grid(0.9, 0.5, [10, 12, 6, 3]);
    let runs: Vec<_> = (0..8)
        .map(|seed| run(0.9, 0.5, grid.clone(), 40_000, 500 + seed))
        .collect();
    let cells = cells_above(&runs[0], 1e-3);
    let ratios: Vec<f64> = cells
        .iter()
        .map(|&k| {
            let v: Vec<f64> = runs.iter().map(|r| r.table.channel(0)[k] as f64).collect();
            let mean = v.iter().sum::<f64>() / 8.0;
            let spread = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 7.0).sqrt();
            let reported = (runs
                .iter()
                .map(|r| (r.table.channel_stderr(0)[k] as f64).powi(2))
                .sum::<f64>()
                / 8.0)
                .sqrt();
            spread / reported
        })
        .collect();
    let m = median(ratios);
    println!(
        "median(spread over 8 seeds / reported stderr) = {m:.3} over {} cells",
        cells.len()
    );
    assert!((0.8..=1.25).contains(&m), "{m}");
}

#[test]
fn forward_scattering_is_forward_peaked_and_all_cells_are_finite() {
    let grid = small_grid(0.9, 0.9, [8, 12, 8, 4]);
    let p = run(0.9, 0.9, grid.clone(), 20_000, 3);
    let [_, _, n_t, n_p] = grid.shape();
    assert!(
        p.table.values().iter().all(|v| v.is_finite())
            && p.table.stderr().iter().all(|v| v.is_finite())
    );
    // On the axis ahead of the source, light still travels mostly along +z: θ bin 0 beats θ bin n_t − 1.
    let iz = grid.z.locate(2.0).unwrap();
    let forward: f32 = (0..n_p).map(|ip| p.table.cell(0, [0, iz, 0, ip])).sum();
    let backward: f32 = (0..n_p)
        .map(|ip| p.table.cell(0, [0, iz, n_t - 1, ip]))
        .sum();
    assert!(
        forward > 3.0 * backward,
        "forward {forward}, backward {backward}"
    );
    // Cells on the axis and at the source plane hold light.
    let iz0 = grid.z.locate(0.0).unwrap();
    assert!(p.table.cell(0, [0, iz0, n_t / 2, 0]) > 0.0);
}

#[test]
fn phi_folding_is_mirror_symmetric() {
    let grid = Grid::warped(10.0, -10.0, 10.0, [4, 4, 9, 7]);
    for (pos, dir) in [
        (DVec3::new(1.0, 0.5, 0.3), DVec3::new(0.3, -0.8, 0.2)),
        (DVec3::new(-2.0, 0.1, -1.0), DVec3::new(-0.6, 0.2, 0.7)),
        (DVec3::new(0.0, 3.0, 1.0), DVec3::new(0.1, 0.1, -0.9)),
    ] {
        let dir = dir.normalize();
        let rho = (pos.x * pos.x + pos.y * pos.y).sqrt();
        let e_rho = DVec3::new(pos.x / rho, pos.y / rho, 0.0);
        let e_phi = DVec3::Z.cross(e_rho);
        // Mirror through the meridian plane (spanned by e_ρ and e_z): flip the e_φ component.
        let mirrored = dir - 2.0 * dir.dot(e_phi) * e_phi;
        assert_eq!(
            direction_bin(&grid, pos, dir),
            direction_bin(&grid, pos, mirrored)
        );
        // And the frame is the local one: rotating position and direction about z changes nothing.
        let rot = glam::DQuat::from_rotation_z(1.234);
        assert_eq!(
            direction_bin(&grid, pos, dir),
            direction_bin(&grid, rot * pos, rot * dir)
        );
    }
    // A direction along e_ρ has φ = 0, along −e_ρ φ = π.
    let pos = DVec3::new(0.0, 2.0, 0.0);
    let n_p = grid.phi.len();
    assert_eq!(direction_bin(&grid, pos, DVec3::Y) % n_p, 0);
    assert_eq!(direction_bin(&grid, pos, -DVec3::Y) % n_p, n_p - 1);
}

#[test]
fn identical_files_for_one_and_two_threads() {
    let grid = small_grid(0.95, 0.3, [6, 8, 4, 2]);
    let config = PrecomputeConfig {
        albedo: [0.95, 0.9, 0.8],
        g: [0.3, 0.3, 0.0],
        grids: [grid.clone(), grid.clone(), grid],
        kill_radius: [None; 3],
        photons: 6_000,
        seed: 42,
    };
    let in_pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| precompute(&config, &|_| {}).unwrap())
    };
    let (one, two) = (in_pool(1), in_pool(2));
    assert_eq!(one.table, two.table);
    assert_eq!(one.moments, two.moments);
    assert_eq!(one.scattering_events, two.scattering_events);
}

#[test]
fn extreme_albedos_finish_with_finite_tables_or_clear_errors() {
    // α = 0.9999: the default extent is capped, walks are long but end.
    let p = run(0.9999, 0.0, small_grid(0.9999, 0.0, [6, 6, 2, 1]), 64, 1);
    assert!(p.table.values().iter().all(|v| v.is_finite()));
    assert!(p.moments.energy[0] > 0.0);
    // α = 0.999 with g = 0.99: a very forward medium.
    let p = run(0.999, 0.99, small_grid(0.999, 0.99, [6, 6, 4, 2]), 256, 2);
    assert!(p.table.values().iter().all(|v| v.is_finite()));
    let z_exact = msnet_table::precompute::exact_z_moment(0.999, 0.99);
    assert!(p.moments.z_moment[0].is_finite() && z_exact.is_finite());
    // α = 0.01: almost nothing reaches a third scattering.
    let p = run(0.01, 0.0, small_grid(0.01, 0.0, [6, 6, 2, 1]), 100_000, 3);
    assert!(
        (p.moments.energy[0] - exact_energy(0.01)).abs() < 4.0 * p.moments.energy_stderr[0] + 1e-12
    );
    // α = 0: the table is exactly zero.
    let p = run(0.0, 0.5, small_grid(0.0, 0.5, [6, 6, 2, 1]), 1_000, 4);
    assert!(
        p.table.values().iter().all(|&v| v == 0.0) && p.table.stderr().iter().all(|&v| v == 0.0)
    );
    // α = 1: refused in an infinite medium …
    let grid = small_grid(0.5, 0.0, [6, 6, 2, 1]);
    let mut config = PrecomputeConfig {
        albedo: [1.0, 0.5, 0.5],
        g: [0.0; 3],
        grids: [grid.clone(), grid.clone(), grid],
        kill_radius: [None; 3],
        photons: 200,
        seed: 5,
    };
    let err = precompute(&config, &|_| {}).unwrap_err();
    assert_eq!(
        err,
        PrecomputeError::NoAbsorption {
            channel: 0,
            albedo: 1.0
        }
    );
    assert!(err.to_string().contains("give a scene"));
    // … and bounded by a scene's size: walks end at the kill radius, the energy is finite.
    config.kill_radius = [Some(10.0); 3];
    let p = precompute(&config, &|_| {}).unwrap();
    assert!(p.table.values().iter().all(|v| v.is_finite()) && p.moments.energy[0].is_finite());
    assert!(p.moments.energy[0] > p.moments.energy[1]);
}

#[test]
fn the_work_estimate_is_within_a_factor_of_two_of_the_measured_events() {
    use msnet_table::precompute::expected_events;
    for (albedo, g, kill) in [
        (0.5_f64, 0.0, None),
        (0.9, 0.0, None),
        (0.99, 0.5, None),
        (0.999, 0.9, None),
        (1.0, 0.0, Some(10.0)),
        (1.0, 0.8, Some(20.0)),
        (0.999, 0.0, Some(8.0)),
    ] {
        let grid = small_grid(albedo.min(0.99), g, [4, 4, 2, 1]);
        let config = PrecomputeConfig {
            albedo: [albedo; 3],
            g: [g; 3],
            grids: [grid.clone(), grid.clone(), grid],
            kill_radius: [kill; 3],
            photons: 2_048,
            seed: 9,
        };
        let estimate = expected_events(&config);
        let measured = precompute(&config, &|_| {}).unwrap().scattering_events as f64;
        let ratio = estimate / measured;
        assert!(
            (0.5..=2.0).contains(&ratio),
            "albedo {albedo}, g {g}, kill {kill:?}: estimated {estimate:.3e}, measured {measured:.3e}"
        );
    }
}
