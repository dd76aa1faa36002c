//! The boundary model's order ≥ 3 exitance of the canonical sphere (normal incidence, the calibration's case)
//! from the full table and from the networks (decoded on a grid `--refine` times finer in ρ and z), per channel,
//! at the table's calibrated k and depth profile: would a per-channel gain that makes the networks' canonical
//! exitance the table's correct their renders? Measured on the thick sphere's table (32 × 50 × 16 × 8) and its
//! default networks: networks / table 1.017 / 0.914 / 0.907 (R / G / B), where their order-3+ renders are 0.970 /
//! 1.006 / 0.986 of the table's. The canonical case does not predict the render, so no such gain was built.
//!
//! `cargo run --release -p msnet-train --example network_exitance -- --table T --weights W.msnn --radius 1`
use std::path::PathBuf;

use clap::Parser;
use msnet_table::Table;
use msnet_table::boundary::{DepthProfile, ExtrapolationProfile, sphere_model_exitance};
use msnet_table::grid::{Axis, Grid};
use msnet_weights::{CompactModel, decode_to_table};

#[derive(Parser)]
struct Args {
    #[arg(long)]
    table: PathBuf,
    #[arg(long)]
    weights: PathBuf,
    /// The sphere's radius in scene units (× σt per channel gives mfp).
    #[arg(long, default_value_t = 1.0)]
    radius: f64,
    #[arg(long, default_value_t = 2)]
    refine: usize,
}

fn refined(a: &Axis, f: usize) -> Axis {
    let e = a.edges();
    let mut out = Vec::new();
    for w in e.windows(2) {
        for i in 0..f {
            out.push(w[0] + (w[1] - w[0]) * i as f64 / f as f64);
        }
    }
    out.push(*e.last().unwrap());
    Axis::new(out).unwrap()
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let (table, _) = Table::read(&args.table)?;
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(args.table.join("table.json"))?)?;
    let model = CompactModel::read(&args.weights)?;
    let grids: [Grid; 3] = std::array::from_fn(|c| {
        let g = &table.grids[c];
        Grid::new(
            refined(&g.rho, args.refine),
            refined(&g.z, args.refine),
            g.theta.clone(),
            g.phi.clone(),
        )
        .unwrap()
    });
    let decoded = decode_to_table(&model, &grids);
    let coarse = decode_to_table(&model, &table.grids);
    let cal = &meta["boundary-calibration"];
    for c in 0..3 {
        let albedo = meta["material"]["albedo"][c].as_f64().unwrap();
        let g = meta["material"]["g"][c].as_f64().unwrap();
        let sigma_t = meta["material"]["sigma-s"][c].as_f64().unwrap()
            + meta["material"]["sigma-a"][c].as_f64().unwrap();
        let k = cal["k"][c].as_f64().unwrap();
        let reduced = 1.0 - albedo * g;
        let depth = DepthProfile {
            profile: ExtrapolationProfile::named_or_constant(cal["extrapolation-profile"].as_str()),
            reduced_extinction: reduced,
        };
        let r = args.radius * sigma_t;
        let q = |t: &Table| sphere_model_exitance(t, c, k / reduced, r, depth).unwrap();
        let (qt, qn, qc) = (q(&table), q(&decoded), q(&coarse));
        let exact = cal["reference-exitance"][c].as_f64().unwrap();
        println!(
            "channel {c}: exact {exact:.4}, table {qt:.4}, networks (x{} refined) {qn:.4} ({:.4} of the table), decoded at the table's cells {qc:.4} ({:.4})",
            args.refine,
            qn / qt,
            qc / qt
        );
    }
    Ok(())
}
