//! Where the order ≥ 3 light leaves the canonical sphere: the exact Monte Carlo against the tilted-image model
//! of a table, per equal-area bin of the exit point's angle ψ from the entry pole (`msnet_table::boundary`,
//! module `sphere`). Shows what the sphere's calibration fits and what it leaves.
//!
//! ```text
//! cargo run --release -p msnet-table --bin msnet-precompute -- --scene fixtures/scenes/milk-sphere.json \
//!     --grid 32x50x16x8 --photons 40000 --out /tmp/milk
//! cargo run --release -p msnet-table --example sphere_exit_distribution -- --table /tmp/milk --radius 1
//! ```

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Parser;
use msnet_table::Table;
use msnet_table::boundary::{
    DepthProfile, EXIT_POSITION_BINS, ExtrapolationProfile, SphereQuadrature, sphere_exitance,
};

#[derive(Debug, Parser)]
struct Args {
    /// A table folder written by msnet-precompute --scene for a sphere (its calibration gives k and the blend).
    #[arg(long)]
    table: PathBuf,
    /// The sphere's radius in scene units (the table's sigma_t converts it to mfp).
    #[arg(long)]
    radius: f64,
    /// Exact photons per channel.
    #[arg(long, default_value_t = 100_000)]
    photons: u64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let (table, meta) = Table::read(&args.table)?;
    let cal = meta
        .boundary_calibration
        .context("the table has no boundary calibration")?;
    let material = &meta.material;
    for c in 0..3 {
        let sigma_t = material.sigma_s[c] + material.sigma_a[c];
        let radius = args.radius * sigma_t;
        let (albedo, g) = (material.albedo[c], material.g[c]);
        let exact = sphere_exitance(albedo, g, radius, args.photons, args.seed)?;
        let depth = DepthProfile {
            profile: ExtrapolationProfile::named_or_constant(cal.extrapolation_profile.as_deref()),
            reduced_extinction: 1.0 - albedo * g,
        };
        let quadrature = SphereQuadrature::new(&table, c, radius, depth)?;
        let z_b = cal.k[c] / (1.0 - albedo * g);
        let fitted = quadrature.exitance_by_position(z_b, cal.tilt_blend[c])?;
        let tilted = quadrature.exitance_by_position(z_b, 0.0)?;
        println!(
            "channel {c}: radius {radius:.3} mfp, k {:.4}, blend {:.4}; order 3+ exact {:.5} ± {:.5}, model {:.5} (blend 0: {:.5})",
            cal.k[c],
            cal.tilt_blend[c],
            exact.order3_plus.mean,
            exact.order3_plus.stderr,
            fitted.iter().sum::<f64>(),
            tilted.iter().sum::<f64>()
        );
        println!("  cos psi from .. to      exact ± stderr        model / exact   blend 0 / exact");
        for i in 0..EXIT_POSITION_BINS {
            let (hi, lo) = (
                1.0 - 2.0 * i as f64 / EXIT_POSITION_BINS as f64,
                1.0 - 2.0 * (i + 1) as f64 / EXIT_POSITION_BINS as f64,
            );
            let e = exact.order3_plus_by_position[i];
            println!(
                "  {hi:>5.2} .. {lo:>5.2}   {e:.5} ± {:.5}   {:>8.3}        {:>8.3}",
                exact.order3_plus_by_position_stderr[i],
                fitted[i] / e,
                tilted[i] / e
            );
        }
    }
    Ok(())
}
