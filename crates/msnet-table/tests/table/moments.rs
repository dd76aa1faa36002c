//! The table against the exact moment identities of validation.md §1, for α ∈ {0.5, 0.9, 0.99} × g ∈ {0, ±0.5, 0.9}.

use crate::common::{run, small_grid};
use msnet_table::precompute::{exact_energy, exact_z_moment};

#[test]
fn energy_and_z_moment_match_the_exact_identities() {
    let mut report = Vec::new();
    for (i, albedo) in [0.5, 0.9, 0.99].into_iter().enumerate() {
        for (j, g) in [0.0, 0.5, -0.5, 0.9].into_iter().enumerate() {
            let photons = if albedo > 0.95 { 12_000 } else { 40_000 };
            let p = run(
                albedo,
                g,
                small_grid(albedo, g, [12, 16, 6, 3]),
                photons,
                1000 + (i * 4 + j) as u64,
            );
            let m = &p.moments;
            let (e, e_exact, e_err) = (m.energy[0], exact_energy(albedo), m.energy_stderr[0]);
            let (z, z_exact, z_err) = (
                m.z_moment[0],
                exact_z_moment(albedo, g),
                m.z_moment_stderr[0],
            );
            report.push(format!(
                "α={albedo} g={g}: ∫∫J = {e:.5} ± {e_err:.5} (exact {e_exact:.5}, z = {:+.2}); ∫∫zJ = {z:.4} ± {z_err:.4} (exact {z_exact:.4}, z = {:+.2}); outside grid {:.2e}",
                (e - e_exact) / e_err,
                (z - z_exact) / z_err,
                m.energy_outside[0]
            ));
            assert!(
                (e - e_exact).abs() < 3.0 * e_err,
                "{}",
                report.last().unwrap()
            );
            assert!(
                (z - z_exact).abs() < 3.0 * z_err,
                "{}",
                report.last().unwrap()
            );
            // The binned table holds exactly the in-grid part of the same contributions (up to fixed-point rounding) …
            let in_grid = p.table.energy(0);
            let scored_inside = e - m.energy_outside[0];
            assert!(
                (in_grid - scored_inside).abs() < 1e-5 * e_exact,
                "table {in_grid} vs scored inside {scored_inside}"
            );
            // … and so meets the identity within 3 standard errors plus the energy outside the grid.
            assert!(
                (in_grid - e_exact).abs() < 3.0 * e_err + m.energy_outside[0],
                "table energy {in_grid} vs {e_exact}"
            );
        }
    }
    println!("{}", report.join("\n"));
}
