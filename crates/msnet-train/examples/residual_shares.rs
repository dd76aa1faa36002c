//! Where a step's squared ln-J loss comes from: for trained networks on their table, draw one large batch per
//! channel as training draws them (msnet-train's regime for the table, the J² draws re-weighted by the network),
//! and print the share of the squared ln-residuals held by the largest 0.1 %, 1 % and 10 % of the draws, then
//! the cells behind the largest (their table value, relative standard error, the network's value and the
//! residual). The measurement behind `msnet_train::FAR_HUBER`.
//!
//! `cargo run --release -p msnet-train --example residual_shares -- --table T --weights W/weights.msnn`
use std::collections::HashMap;
use std::path::PathBuf;

use clap::Parser;
use msnet_table::Table;
use msnet_train::{Batch, Mlp, Regime, Sampler, TrainConfig, channel_data};
use msnet_weights::CompactModel;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

#[derive(Parser)]
struct Args {
    #[arg(long)]
    table: PathBuf,
    /// The networks (`weights.msnn`) trained on the table.
    #[arg(long)]
    weights: PathBuf,
    /// Draws per channel.
    #[arg(long, default_value_t = 32_768)]
    draws: usize,
    /// How many of the largest residuals' cells to list per channel.
    #[arg(long, default_value_t = 8)]
    cells: usize,
    #[arg(long, default_value_t = 7)]
    seed: u64,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let (table, _) = Table::read(&args.table)?;
    let model = CompactModel::read(&args.weights)?;
    let regime = Regime::for_table(&table);
    let config = TrainConfig {
        batch: args.draws,
        emphasis_refresh: regime.emphasis_refresh,
        energy: regime.energy,
        jitter: 0.0,
        warp: regime.warp,
        ..TrainConfig::default()
    };
    for (c, net) in model.channels.iter().enumerate() {
        let data = channel_data(&table, c, 1, config.warp);
        let mut sampler = Sampler::new(&data, &config);
        if config.emphasis_refresh > 0 {
            sampler.refresh(net);
        }
        let mut batch = Batch::new(args.draws);
        sampler.fill(
            &mut Pcg64Mcg::seed_from_u64(args.seed ^ c as u64),
            &mut batch,
        );
        let mlp = Mlp {
            arch: net.arch,
            params: net.params.iter().map(|&p| p as f64).collect(),
        };
        // ln J_N − ln J_target per draw (natural-log units).
        let residual: Vec<f64> = mlp
            .forward(&batch.x)
            .iter()
            .zip(&batch.y)
            .map(|(y, t)| data.ln_std * (y - t))
            .collect();
        let mut order: Vec<usize> = (0..residual.len()).collect();
        order.sort_by(|&a, &b| residual[b].abs().total_cmp(&residual[a].abs()));
        let total: f64 = residual.iter().map(|r| r * r).sum();
        let share = |f: f64| {
            let n = ((residual.len() as f64 * f).ceil() as usize).max(1);
            order[..n].iter().map(|&i| residual[i].powi(2)).sum::<f64>() / total
        };
        println!(
            "channel {c}: {} draws, squared ln-residual held by the largest 0.1 % {:.2}, 1 % {:.2}, 10 % {:.2}",
            residual.len(),
            share(0.001),
            share(0.01),
            share(0.1)
        );
        let cell_of: HashMap<[u64; 4], usize> = data
            .x
            .iter()
            .enumerate()
            .map(|(k, x)| (x.map(f64::to_bits), k))
            .collect();
        let errors = table.channel_stderr(c);
        let g = &table.grids[c];
        let mut listed = Vec::new();
        for &i in &order {
            if listed.len() >= args.cells {
                break;
            }
            let x = std::array::from_fn(|d| batch.x[d][i].to_bits());
            let Some(&k) = cell_of.get(&x) else { continue };
            if listed.contains(&k) {
                continue;
            }
            listed.push(k);
            let [ir, iz, it, ip] = data.cells[k];
            let flat = table.cell_index(data.cells[k]);
            let rel = if data.value[k] > 0.0 {
                format!("{:.2}", errors[flat] as f64 / data.value[k])
            } else {
                "-".into()
            };
            println!(
                "  cell (ρ {ir}, z {iz}, θ {it}, φ {ip}) of {:?}: table {:.3e} (rel. stderr {rel}, floor {:.3e}), network {:.3e}, ln-residual {:+.2}, {:.1} % of the squared loss per draw",
                g.shape(),
                data.value[k],
                data.floor,
                (batch.y[i] * data.ln_std + data.ln_mean + residual[i]).exp(),
                residual[i],
                100.0 * residual[i].powi(2) / total
            );
        }
    }
    Ok(())
}
