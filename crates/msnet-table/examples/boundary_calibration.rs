//! Calibrate the image-source boundary model's k per channel for a table folder written by `msnet-precompute`
//! (see `msnet_table::boundary`): albedo, g and kill radius come from its `table.json`; the exact half-space Monte
//! Carlo runs per channel and k is fitted. Prints the numbers and timings.
//!
//! ```text
//! cargo run --release -p msnet-table --bin msnet-precompute -- --material wholemilk --grid 48x80x16x8 \
//!     --photons 200000 --out /tmp/milk
//! cargo run --release -p msnet-table --example boundary_calibration -- --table /tmp/milk
//! ```

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Parser;
use msnet_table::Table;
use msnet_table::boundary::{
    K_MAX, calibrate_extrapolation, half_space_exitance, image_model_exitance,
};

#[derive(Debug, Parser)]
struct Args {
    /// A table folder (table.npy, table_stderr.npy, table.json).
    #[arg(long)]
    table: PathBuf,
    /// Half-space photons per channel.
    #[arg(long, default_value_t = 200_000)]
    photons: u64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also print the model's R3 at these many k in [0, K_MAX] (and with no image).
    #[arg(long, default_value_t = 0)]
    scan: usize,
    /// Also fit k with the renderer's multilinear `Table::lookup` for both terms (Gauss points per cell, this
    /// many per axis) instead of the cell averages: how much the evaluation rule moves k.
    #[arg(long, default_value_t = 0)]
    lookup_points: usize,
}

/// The image model's R3 with `Table::lookup` for both terms, by `n`-point Gauss quadrature per cell and axis.
fn lookup_model(table: &Table, c: usize, z_b: f64, n: usize) -> f64 {
    let gl = msnet_testkit::gauss_legendre_unit(n);
    msnet_table::boundary::lookup_model_exitance_with(
        table,
        c,
        z_b,
        &gl,
        msnet_table::boundary::DepthProfile::CONSTANT,
    )
    .unwrap_or(f64::NAN)
}

fn main() -> Result<()> {
    let args = Args::parse();
    let (table, meta) = Table::read(&args.table)?;
    let (albedo, g) = (meta.material.albedo, meta.material.g);
    let kill_radius: Vec<Option<f64>> = (0..3)
        .map(|c| meta.kill_radius.get(c).copied().flatten())
        .collect();
    println!(
        "{}: albedo {albedo:?}, g {g:?}, kill radius {kill_radius:?}, extent {:?} mfp, shape {:?}, {} photons",
        args.table.display(),
        table.grids.iter().map(|g| g.z.max()).collect::<Vec<_>>(),
        table.shape(),
        meta.photons
    );
    for c in 0..3 {
        let start = Instant::now();
        let e = half_space_exitance(albedo[c], g[c], kill_radius[c], args.photons, args.seed)?;
        let mc_time = start.elapsed().as_secs_f64();
        let start = Instant::now();
        let cal = calibrate_extrapolation(
            &table,
            c,
            albedo[c],
            g[c],
            e.order3_plus.mean,
            msnet_table::boundary::ModelRule::CellAverages,
        );
        let fit_time = start.elapsed().as_secs_f64();
        let rel = e.order3_plus.relative_stderr();
        let needed = (e.photons as f64 * (rel / 0.005).powi(2)).ceil();
        println!(
            "channel {c}: R1 {:.5} R2 {:.5} R3 {:.5} ± {:.5} ({:.2} %), total {:.5}, dropped {:.4}; MC {} photons in {mc_time:.2} s ({:.1} events/photon); 0.5 % needs {needed:.0} photons (~{:.2} s)",
            e.order1.mean,
            e.order2.mean,
            e.order3_plus.mean,
            e.order3_plus.stderr,
            100.0 * rel,
            e.total.mean,
            e.dropped.mean,
            e.photons,
            e.scattering_events as f64 / e.photons as f64,
            mc_time * needed / e.photons as f64,
        );
        println!(
            "channel {c}: R3 by exit cosine (10 bins, per unit mu): {:?}",
            e.order3_plus_by_cosine
                .iter()
                .map(|v| (v * 10.0 * 1e4).round() / 1e4)
                .collect::<Vec<_>>()
        );
        match cal {
            Ok(cal) => println!(
                "channel {c}: k = {:.4} ± {:.4} (MC only), z_b = {:.4} mfp, sigma_t' = {:.5}, model {:.5}, residual {:.2e}, slope dR3/dk {:.4}; fit {fit_time:.2} s",
                cal.k,
                e.order3_plus.stderr / cal.slope,
                cal.z_b,
                cal.reduced_extinction,
                cal.model,
                cal.residual,
                cal.slope
            ),
            Err(err) => println!("channel {c}: {err}"),
        }
        if args.lookup_points > 0 {
            let start = Instant::now();
            let reduced = 1.0 - albedo[c] * g[c];
            let n = args.lookup_points;
            let f = |k: f64| lookup_model(&table, c, k / reduced, n);
            let (mut lo, mut hi) = (0.0, K_MAX);
            let target = e.order3_plus.mean;
            let (f_lo, f_hi, f_inf) = (f(lo), f(hi), lookup_model(&table, c, f64::INFINITY, n));
            if f_lo <= target && target <= f_hi {
                while hi - lo > 1e-4 {
                    let mid = 0.5 * (lo + hi);
                    if f(mid) < target { lo = mid } else { hi = mid }
                }
                println!(
                    "channel {c}: lookup rule ({n}^4 points per cell): k = {:.4}; R3_model(0) {f_lo:.5}, (4) {f_hi:.5}, (inf) {f_inf:.5} (cells: {:.5}); {:.1} s",
                    0.5 * (lo + hi),
                    image_model_exitance(&table, c, f64::INFINITY)?,
                    start.elapsed().as_secs_f64()
                );
            } else {
                println!("channel {c}: lookup rule: target {target} outside [{f_lo}, {f_hi}]");
            }
        }
        if args.scan > 0 {
            let reduced = 1.0 - albedo[c] * g[c];
            let mut line = Vec::new();
            for i in 0..=args.scan {
                let k = K_MAX * i as f64 / args.scan as f64;
                line.push(format!(
                    "{k:.3}:{:.5}",
                    image_model_exitance(&table, c, k / reduced)?
                ));
            }
            line.push(format!(
                "inf:{:.5}",
                image_model_exitance(&table, c, f64::INFINITY)?
            ));
            println!("channel {c}: R3_model(k) {}", line.join(" "));
        }
    }
    Ok(())
}
