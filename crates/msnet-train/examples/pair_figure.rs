//! The image-pair loss's figures on a fixed, held-out set of half-space pairs ([`msnet_train::pairs`]), per
//! channel, for one or more weight files against their table: the weighted RMS of the pairs' relative error
//! (the loss's r and w, D from each network) and the level, the ratio of the networks' pixel sum
//! Σ area/pdf × ΔN to the table's, over all pairs and per band of the receiver's direction θ from the beam (a
//! render's level follows the band of its light-to-camera angle: docs/method.md, "Tried and not kept").
//!
//! `cargo run --release -p msnet-train --example pair_figure -- --table T W1.msnn [W2.msnn ...]`
use std::path::PathBuf;

use clap::Parser;
use msnet_table::grid::covers;
use msnet_table::{SourceCoords, Table};
use msnet_train::mlp::PAIR_CLAMP;
use msnet_train::pairs::{PairConfig, difference_scale, half_space_pair};
use msnet_weights::CompactModel;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

#[derive(Parser)]
struct Args {
    #[arg(long)]
    table: PathBuf,
    /// Pairs per channel.
    #[arg(long, default_value_t = 200_000)]
    pairs: usize,
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Bands of equal width in θ ∈ [0, π] for the per-band levels.
    #[arg(long, default_value_t = 8)]
    theta_bands: usize,
    /// The weight files (`weights.msnn`) trained on the table.
    weights: Vec<PathBuf>,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let (table, _) = Table::read(&args.table)?;
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(args.table.join("table.json"))?)?;
    let three = |v: &serde_json::Value, field: &str| -> anyhow::Result<[f64; 3]> {
        let mut out = [0.0; 3];
        for (c, o) in out.iter_mut().enumerate() {
            *o = v[c]
                .as_f64()
                .ok_or_else(|| anyhow::anyhow!("table.json: {field}[{c}] is not a number"))?;
        }
        Ok(out)
    };
    let pc = PairConfig::for_material(
        1.0,
        three(&meta["boundary-calibration"]["k"], "boundary-calibration.k")?,
        three(&meta["material"]["albedo"], "material.albedo")?,
        three(&meta["material"]["g"], "material.g")?,
    );
    let models: Vec<CompactModel> = args
        .weights
        .iter()
        .map(|p| CompactModel::read(p))
        .collect::<Result<_, _>>()?;
    let bands = args.theta_bands.max(1);
    for c in 0..3 {
        let g = &table.grids[c];
        let (rho_max, z_min, z_max) = (g.rho.max(), g.z.min(), g.z.max());
        let mut rng = Pcg64Mcg::seed_from_u64(args.seed ^ ((c as u64) << 32));
        // Per model: Σ w r², Σ w; per model and θ band: Σ a ΔN, Σ a ΔT (the level's sums are the bands' total).
        let mut sums = vec![[0.0f64; 2]; models.len()];
        let mut band_sums = vec![vec![[0.0f64; 2]; bands]; models.len()];
        let mut n = 0;
        while n < args.pairs {
            let u: [f64; 6] = std::array::from_fn(|_| rng.random::<f64>());
            let p = half_space_pair(u, pc.z_b[c], pc.lateral_scale[c]);
            let (a, m) = (p.receiver, p.mirror);
            if !covers(a.rho, a.z, rho_max, z_min, z_max) {
                continue;
            }
            let ta = table.lookup(c, a.rho, a.z, a.theta, a.phi);
            if !(ta > 0.0) {
                continue;
            }
            let inside = covers(m.rho, m.z, rho_max, z_min, z_max);
            let tb = if inside {
                table.lookup(c, m.rho, m.z, m.theta, m.phi)
            } else {
                0.0
            };
            n += 1;
            let band = ((a.theta / std::f64::consts::PI * bands as f64) as usize).min(bands - 1);
            for ((model, s), b) in models.iter().zip(sums.iter_mut()).zip(band_sums.iter_mut()) {
                let net = &model.channels[c];
                let q = |x: SourceCoords| {
                    net.eval([x.rho as f32, x.z as f32, x.theta as f32, x.phi as f32]) as f64
                };
                let na = q(a);
                let nb = if inside { q(m) } else { 0.0 };
                let d = difference_scale(na, nb);
                let r = ((na - nb) - (ta - tb)) / d;
                let w = p.area_over_pdf * d;
                s[0] += w * r.clamp(-PAIR_CLAMP, PAIR_CLAMP).powi(2);
                s[1] += w;
                b[band][0] += p.area_over_pdf * (na - nb);
                b[band][1] += p.area_over_pdf * (ta - tb);
            }
        }
        for ((path, s), b) in args.weights.iter().zip(&sums).zip(&band_sums) {
            let by_band: Vec<String> = b.iter().map(|b| format!("{:.4}", b[0] / b[1])).collect();
            let networks: f64 = b.iter().map(|b| b[0]).sum();
            let table: f64 = b.iter().map(|b| b[1]).sum();
            println!(
                "{} channel {c}: pair rms {:.4}, level {:.4}, by theta band {}",
                path.display(),
                (s[0] / s[1]).sqrt(),
                networks / table,
                by_band.join(" / ")
            );
        }
    }
    Ok(())
}
