//! The calibrated boundary model at oblique incidence: a pencil beam entering the canonical sphere at its pole at
//! an angle θᵢ from the inward normal, the exact order ≥ 3 exitance (`canonical_exitance_at`, analog Monte Carlo)
//! against what the renderer's tilted-image model with the table's calibrated (k, blend, depth profile) predicts
//! at the normal-incidence k (`ObliqueModel`, the calibration's own Monte Carlo of the model, both beams cut at
//! the chord as the renderer does). `--fit-scales` also fits k per angle as msnet-precompute does.
//!
//! ```text
//! cargo run --release -p msnet-table --example sphere_oblique_incidence -- --table /tmp/milk --radius 1
//! ```

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Parser;
use msnet_table::Table;
use msnet_table::boundary::{
    Canonical, DepthProfile, EXIT_COSINE_BINS, ExtrapolationProfile, INCIDENCE_COSINES,
    ObliqueModel, canonical_exitance_at, incidence_scales,
};

#[derive(Debug, Parser)]
struct Args {
    /// A table folder written by msnet-precompute --scene for a sphere.
    #[arg(long)]
    table: PathBuf,
    /// The sphere's radius in scene units.
    #[arg(long)]
    radius: f64,
    /// The channel (0, 1, 2).
    #[arg(long, default_value_t = 1)]
    channel: usize,
    /// Exact photons per angle.
    #[arg(long, default_value_t = 200_000)]
    photons: u64,
    /// Also fit k(cos)/k(1) by the calibration's own estimator (`incidence_scales`) and print it.
    #[arg(long)]
    fit_scales: bool,
    /// Also print model / exact per bin of the exit cosine.
    #[arg(long)]
    by_cosine: bool,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let (table, meta) = Table::read(&args.table)?;
    let cal = meta
        .boundary_calibration
        .context("the table has no boundary calibration")?;
    let c = args.channel.min(2);
    let m = &meta.material;
    let radius = args.radius * (m.sigma_s[c] + m.sigma_a[c]);
    let (albedo, g) = (m.albedo[c], m.g[c]);
    let z_b = cal.k[c] / (1.0 - albedo * g);
    let depth = DepthProfile {
        profile: ExtrapolationProfile::named_or_constant(cal.extrapolation_profile.as_deref()),
        reduced_extinction: 1.0 - albedo * g,
    };
    let case = Canonical::Sphere { radius };
    println!(
        "channel {c}: sphere {radius:.3} mfp, albedo {albedo:.5}, g {g}, k {:.4}, blend {:.3}",
        cal.k[c], cal.tilt_blend[c]
    );
    if args.fit_scales {
        let t = std::time::Instant::now();
        let fit = incidence_scales(
            &table,
            c,
            (albedo, g),
            case,
            (cal.tilt_blend[c], depth),
            (args.photons, 17),
        )?;
        println!(
            "  k(cos)/k(1) at cos {INCIDENCE_COSINES:?}: {:.4?}, k's relative stderr {:.4?} ({:.1} s)",
            fit.scale,
            fit.k_rel_stderr,
            t.elapsed().as_secs_f64()
        );
    }
    println!("  cos(incidence)   exact ± stderr        model    model / exact");
    for mu in INCIDENCE_COSINES {
        let exact = canonical_exitance_at(albedo, g, case, mu, args.photons, 11)?;
        let model = ObliqueModel::new(&table, c, (case, mu), cal.tilt_blend[c], depth, 13);
        let (e, f) = (exact.order3_plus.mean, model.exitance(z_b));
        println!(
            "  {mu:>5.2}            {e:.4} ± {:.4}     {f:.4}   {:.3}",
            exact.order3_plus.stderr,
            f / e
        );
        if args.by_cosine {
            let bins = model.exitance_by_cosine(z_b);
            let ratios: Vec<String> = (0..EXIT_COSINE_BINS)
                .map(|i| format!("{:.3}", bins[i] / exact.order3_plus_by_cosine[i]))
                .collect();
            println!(
                "      model / exact by exit cosine (0 .. 1 in {EXIT_COSINE_BINS} bins): {}",
                ratios.join(" ")
            );
        }
    }
    Ok(())
}
