//! Gradient check, recovery of a known smooth function, and the handling of empty and noisy cells.

use msnet_table::{Grid, Table};
use msnet_train::pairs::PairConfig;
use msnet_train::{Mlp, TrainConfig, channel_data, train};
use msnet_weights::network::{INPUTS, PAPER_ARCHITECTURE};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// The gradient of the ln-J loss against central differences of the loss, for the squared error and for the
/// Huber loss with a threshold most of the samples' residuals lie beyond.
#[test]
fn analytic_gradient_matches_central_differences() {
    for huber in [f64::INFINITY, 0.3] {
        let mut rng = Pcg64Mcg::seed_from_u64(9);
        let mlp = Mlp::init(PAPER_ARCHITECTURE, &mut rng);
        let n = 7;
        let x: [Vec<f64>; INPUTS] =
            std::array::from_fn(|_| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect());
        let t: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        let beyond = mlp
            .forward(&x)
            .iter()
            .zip(&t)
            .filter(|(y, t)| (*y - *t).abs() > huber)
            .count();
        assert!(
            huber.is_infinite() || beyond >= n / 2,
            "{beyond} of {n} beyond {huber}"
        );
        let mut grad = vec![0.0; mlp.params.len()];
        mlp.loss_and_gradient(&x, &t, huber, &mut grad);
        let mut scratch = vec![0.0; mlp.params.len()];
        let mut probe = mlp.clone();
        let worst = msnet_testkit::worst_gradient_error(&mlp.params, &grad, 1e-5, |params| {
            probe.params.copy_from_slice(params);
            probe.loss_and_gradient(&x, &t, huber, &mut scratch)
        });
        println!(
            "huber {huber}: worst relative gradient error over {} parameters: {worst:.2e}",
            mlp.params.len()
        );
        assert!(worst < 1e-6, "huber {huber}: {worst}");
    }
}

/// Beyond the Huber threshold δ a sample's loss is 2δ|d| − δ² (d = y − t) and its gradient is the squared
/// error's for a target at distance δ: an outlier pulls no harder than a sample at the threshold.
#[test]
fn the_huber_loss_is_linear_beyond_its_threshold() {
    let mut rng = Pcg64Mcg::seed_from_u64(12);
    let mlp = Mlp::init(PAPER_ARCHITECTURE, &mut rng);
    let x: [Vec<f64>; INPUTS] = std::array::from_fn(|_| vec![rng.random_range(-1.0..1.0)]);
    let y = mlp.forward(&x)[0];
    let huber = 0.25;
    for d in [7.0, -12.0] {
        let (mut g_huber, mut g_near) = (vec![0.0; mlp.params.len()], vec![0.0; mlp.params.len()]);
        let loss = mlp.loss_and_gradient(&x, &[y - d], huber, &mut g_huber);
        let expected = 2.0 * huber * f64::abs(d) - huber * huber;
        assert!(
            (loss - expected).abs() <= 1e-12 * expected,
            "{loss} vs {expected}"
        );
        mlp.loss_and_gradient(&x, &[y - huber * d.signum()], f64::INFINITY, &mut g_near);
        let scale = g_near.iter().fold(0.0_f64, |m, g| m.max(g.abs()));
        for (p, (a, b)) in g_huber.iter().zip(&g_near).enumerate() {
            assert!(
                (a - b).abs() <= 1e-12 * scale,
                "d {d}, parameter {p}: {a} vs {b}"
            );
        }
    }
}

/// A table-shaped smooth function: exponential falloff in ρ and z, anisotropy in θ, a little φ dependence,
/// and a second, displaced and smoothed lobe.
fn synthetic_table() -> Table {
    let grid = Grid::warped(20.0, -20.0, 20.0, [12, 16, 8, 4]);
    let mut table = Table::zeros([grid.clone(), grid.clone(), grid.clone()]);
    let [n_r, n_z, n_t, n_p] = grid.shape();
    for c in 0..3 {
        let mut values = vec![0.0_f32; n_r * n_z * n_t * n_p];
        for ir in 0..n_r {
            for iz in 0..n_z {
                for it in 0..n_t {
                    for ip in 0..n_p {
                        let (rho, z, th, ph) = (
                            grid.rho.center(ir),
                            grid.z.center(iz),
                            grid.theta.center(it),
                            grid.phi.center(ip),
                        );
                        let r = (rho * rho + z * z + 4.0).sqrt();
                        let j = (-(0.3 + 0.1 * c as f64) * r).exp()
                            * (1.0 + 0.5 * th.cos() + 0.1 * ph.cos())
                            + 0.2 * (-0.5 * (rho * rho + (z - 3.0).powi(2) + 1.0).sqrt()).exp();
                        values[((ir * n_z + iz) * n_t + it) * n_p + ip] = j as f32;
                    }
                }
            }
        }
        let (v, _) = table.channel_mut(c);
        v.copy_from_slice(&values);
    }
    table
}

/// The last step's network and the average of the last half's both fit a smooth function to the same bounds.
#[test]
fn training_recovers_a_smooth_function() {
    let table = synthetic_table();
    // Half the batches uniform: this test is about the log-domain fit everywhere (the default emphasis, 0.99,
    // trades the dim cells' log error for the bright cells' linear error, which the renderer sees).
    for average in [0.0, 0.5] {
        let config = TrainConfig {
            iterations: 4000,
            batch: 512,
            seed: 4,
            emphasis: 0.5,
            average,
            ..TrainConfig::default()
        };
        let trained = train(&table, &config).unwrap();
        for log in &trained.logs {
            println!(
                "average {average}, {}: validation MSE(ln J) {:.2e}, linear rel. L2 {:.2} %",
                log.channel,
                log.final_validation_loss,
                100.0 * log.validation_linear_rel_l2
            );
            // ln J spans ~8 units here; an RMS log error below 0.05 is a fit to ~5 %.
            assert!(log.final_validation_loss < 2.5e-3, "{log:?}");
            assert!(log.validation_linear_rel_l2 < 0.05, "{log:?}");
            assert!(
                log.validation_loss.last().unwrap() < &log.validation_loss[0],
                "the loss went down"
            );
        }
        // Same seed, same weights.
        assert_eq!(train(&table, &config).unwrap().model, trained.model);
    }
}

/// Averaging the parameters of the last step alone gives the last step's network to the bit; averaging more
/// steps gives another valid one.
#[test]
fn averaging_the_last_step_alone_is_the_last_steps_network() {
    let table = synthetic_table();
    let last = TrainConfig {
        iterations: 300,
        batch: 256,
        seed: 8,
        ..TrainConfig::default()
    };
    let model = |average: f64| {
        train(&table, &TrainConfig { average, ..last })
            .unwrap()
            .model
    };
    let plain = model(0.0);
    assert_eq!(model(1.0 / 300.0), plain);
    assert_ne!(model(0.3), plain);
}

#[test]
fn empty_cells_get_the_floor_and_noisy_cells_are_left_out() {
    let table = synthetic_table();
    let grids = table.grids.clone();
    let mut values = table.values().to_vec();
    let mut stderr = vec![0.0_f32; values.len()];
    let n = values.len() / 3;
    values[5] = 0.0;
    values[17] = 0.0;
    stderr[40] = 2.0 * values[40];
    let table = Table::from_parts(grids, values, stderr).unwrap();
    let data = channel_data(&table, 0, 1, msnet_weights::network::InputWarp::SignedSqrt);
    assert_eq!(data.excluded, 1);
    assert!(data.floored >= 2);
    assert_eq!(data.train.len() + data.validation.len(), n - 1);
    assert!(data.y.iter().all(|v| v.is_finite()));
    let min = data.y.iter().cloned().fold(f64::INFINITY, f64::min);
    let floor_y = (data.floor.ln() - data.norm.output_shift as f64) / data.norm.output_scale as f64;
    assert!(
        (min - floor_y).abs() < 1e-4,
        "empty cells sit at the floor: {min} vs {floor_y}"
    );
}

#[test]
fn a_table_with_extreme_axis_scales_is_an_error_not_a_panic() {
    let base = synthetic_table();
    for (scale, axis) in [(1e40, "rho"), (1e-50, "rho"), (1e40, "z"), (1e-50, "z")] {
        let mut axes = base.grids[0].to_axes();
        let edges = if axis == "rho" {
            &mut axes.rho
        } else {
            &mut axes.z
        };
        edges.iter_mut().for_each(|e| *e *= scale);
        let grid = Grid::from_axes(&axes).unwrap();
        let table = Table::from_parts(
            [grid.clone(), grid.clone(), grid],
            base.values().to_vec(),
            base.stderr().to_vec(),
        )
        .unwrap();
        let config = TrainConfig {
            iterations: 2,
            batch: 8,
            ..TrainConfig::default()
        };
        let result = std::panic::catch_unwind(|| train(&table, &config));
        let err = result
            .unwrap_or_else(|_| panic!("{axis} x {scale}: training panicked"))
            .err()
            .unwrap_or_else(|| panic!("{axis} x {scale}: accepted"));
        assert!(
            matches!(err, msnet_train::TrainError::AxisRange { axis: a, .. } if a == axis),
            "{axis} x {scale}: {err}"
        );
    }
}

#[test]
fn progress_counts_every_iteration_of_every_channel() {
    let table = synthetic_table();
    let config = TrainConfig {
        iterations: 250,
        batch: 16,
        log_every: 100,
        ..TrainConfig::default()
    };
    let seen = std::sync::Mutex::new(Vec::new());
    msnet_train::train_with_progress(&table, &config, &|done| seen.lock().unwrap().push(done))
        .unwrap();
    let mut seen = seen.into_inner().unwrap();
    seen.sort();
    // Three reports per channel (100, 200, 250), summing to 3 × 250.
    assert_eq!(seen.len(), 9, "{seen:?}");
    assert_eq!(seen.last(), Some(&750), "{seen:?}");
}

/// The same weights with 1, 2 and 5 threads: with the paper's draws, and with every kind of draw (energy,
/// emphasis refreshed by the network, jittered) where each batch is drawn while the previous one's gradient runs.
#[test]
fn the_weights_do_not_depend_on_the_thread_count() {
    let table = synthetic_table();
    let plain = TrainConfig {
        iterations: 300,
        batch: 700, // three chunks, the last one partial
        seed: 6,
        ..TrainConfig::default()
    };
    let every_draw = TrainConfig {
        batch: 300,
        energy: 0.3,
        emphasis_refresh: 70,
        jitter: 0.5,
        average: 0.3,
        huber: 0.5,
        pairs: Some(PairConfig::for_material(
            1.0,
            [0.7; 3],
            [0.99, 0.95, 0.9],
            [0.5; 3],
        )),
        ..plain
    };
    for config in [plain, every_draw] {
        let with = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| train(&table, &config).unwrap().model)
        };
        let one = with(1);
        assert_eq!(one, with(2));
        assert_eq!(one, with(5));
    }
}

/// A batch drawn in two passes (every random number first, then the cells found and the samples computed in
/// parallel chunks, [`msnet_train::Sampler::fill`]) is, to the bit, the batch drawn and resolved sample by sample
/// from the same generator, written out here from the public pieces: the first `energy` share from the sums of
/// measure × J, the emphasised share from those of measure × J², the rest uniform, each optionally jittered. Four
/// batches in a row (the generator carries over), of a size that leaves a partial chunk, after a re-weighting too.
#[test]
fn a_batch_drawn_in_two_passes_is_the_batch_drawn_sample_by_sample() {
    use msnet_train::{Batch, Cumulative, Sampler, emphasis_weights, jittered_sample};
    let table = synthetic_table();
    let data = channel_data(&table, 2, 4, msnet_weights::network::InputWarp::Polar);
    let config = TrainConfig {
        batch: 333,
        energy: 0.3,
        emphasis: 0.9,
        jitter: 0.5,
        ..TrainConfig::default()
    };
    let mut net_rng = Pcg64Mcg::seed_from_u64(8);
    let net = msnet_weights::network::ChannelNet {
        arch: PAPER_ARCHITECTURE,
        norm: data.norm,
        params: Mlp::init(PAPER_ARCHITECTURE, &mut net_rng)
            .params
            .iter()
            .map(|&p| p as f32)
            .collect(),
    };
    for refreshed in [false, true] {
        let mut sampler = Sampler::new(&data, &config);
        let (energy, emphasis) = if refreshed {
            sampler.refresh(&net);
            (Some(&net), Some(&net))
        } else {
            (None, None)
        };
        let energy = Cumulative::new(emphasis_weights(&data, energy, 1).into_iter());
        let emphasis = Cumulative::new(emphasis_weights(&data, emphasis, 2).into_iter());
        let (by_energy, emphasised) = (100, 300); // 0.3 and 0.9 of 333, rounded
        let (mut rng, mut reference_rng) = (Pcg64Mcg::seed_from_u64(5), Pcg64Mcg::seed_from_u64(5));
        let mut batch = Batch::new(config.batch);
        let mut jittered = 0;
        for _ in 0..4 {
            sampler.fill(&mut rng, &mut batch);
            for s in 0..config.batch {
                let last = data.train.len() - 1;
                let r = &mut reference_rng;
                let k = if s < by_energy {
                    data.train[energy.find(r.random::<f64>() * energy.total()).min(last)]
                } else if s < emphasised {
                    data.train[emphasis
                        .find(r.random::<f64>() * emphasis.total())
                        .min(last)]
                } else {
                    data.train[r.random_range(0..data.train.len())]
                };
                let (x, y) = if r.random::<f64>() < config.jitter {
                    jittered += 1;
                    jittered_sample(&data, k, r)
                } else {
                    (data.x[k], data.y[k])
                };
                for (i, (column, v)) in batch.x.iter().zip(x).enumerate() {
                    assert_eq!(column[s].to_bits(), v.to_bits(), "sample {s}, input {i}");
                }
                assert_eq!(batch.y[s].to_bits(), y.to_bits(), "sample {s}");
            }
        }
        assert!(
            jittered > 400 && jittered < 900,
            "{jittered} of 1332 jittered"
        );
        assert_eq!(rng.random::<u64>(), reference_rng.random::<u64>());
    }
}

#[test]
fn the_chunked_gradient_is_the_whole_batch_gradient() {
    let mut rng = Pcg64Mcg::seed_from_u64(10);
    let mlp = Mlp::init(PAPER_ARCHITECTURE, &mut rng);
    let n = 3 * msnet_train::mlp::CHUNK + 17;
    let x: [Vec<f64>; INPUTS] =
        std::array::from_fn(|_| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect());
    let t: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
    let (mut whole, mut chunked) = (vec![0.0; mlp.params.len()], vec![0.0; mlp.params.len()]);
    let a = mlp.loss_and_gradient(&x, &t, 0.5, &mut whole);
    let b = mlp.loss_and_gradient_chunked(&x, &t, 0.5, &mut chunked);
    assert!((a - b).abs() <= 1e-13 * a, "{a} vs {b}");
    let scale = whole.iter().fold(0.0_f64, |m, g| m.max(g.abs()));
    for (p, (g, h)) in whole.iter().zip(&chunked).enumerate() {
        assert!((g - h).abs() <= 1e-12 * scale, "parameter {p}: {g} vs {h}");
    }
}

/// The refreshed emphasis weights are measure × max(J, J_N)² cell by cell, with J_N the network's value at the
/// cell's centre (evaluated here through `ChannelNet::eval` at raw coordinates, not the trainer's normalised rows),
/// and measure × J² without a network.
#[test]
fn refreshed_emphasis_weights_are_the_brighter_of_table_and_network() {
    use msnet_weights::network::{ChannelNet, PAPER_ARCHITECTURE};
    let table = synthetic_table();
    let data = channel_data(&table, 1, 3, msnet_weights::network::InputWarp::SignedSqrt);
    let plain = msnet_train::emphasis_weights(&data, None, 2);
    let energy = msnet_train::emphasis_weights(&data, None, 1);
    // A network whose values straddle the table's: brighter in some cells, darker in others.
    let net = ChannelNet::pseudo_random(PAPER_ARCHITECTURE, data.norm, 0.3, 7);
    let refreshed = msnet_train::emphasis_weights(&data, Some(&net), 2);
    let g = &table.grids[1];
    let [_, n_z, n_t, n_p] = g.shape();
    let values = table.channel_view(1);
    let measures = table.cell_measures(1);
    let (mut brighter, mut darker) = (0, 0);
    for (i, &k) in data.train.iter().enumerate() {
        // Recover the cell from its table value and measure (the synthetic table has no excluded cells, so
        // usable cell k is storage cell k).
        let (ir, iz, it, ip) = (
            k / (n_z * n_t * n_p),
            k / (n_t * n_p) % n_z,
            k / n_p % n_t,
            k % n_p,
        );
        let j = values[[ir, iz, it, ip]] as f64;
        let m = measures[k];
        assert!(
            (plain[i] - m * j * j).abs() <= 1e-14 * m * j * j,
            "cell {k}"
        );
        assert!((energy[i] - m * j).abs() <= 1e-14 * m * j, "cell {k}");
        let x = [
            g.rho.center(ir),
            g.z.center(iz),
            g.theta.center(it),
            g.phi.center(ip),
        ];
        let j_net = net.eval(x.map(|v| v as f32)) as f64;
        let expected = m * j.max(j_net).powi(2);
        assert!(
            (refreshed[i] - expected).abs() <= 1e-4 * expected,
            "cell {k}: {} vs {expected} (J {j}, J_N {j_net})",
            refreshed[i]
        );
        if j_net > j {
            brighter += 1
        } else {
            darker += 1
        }
    }
    assert!(
        brighter > 0 && darker > 0,
        "the test network must straddle the table: {brighter} / {darker}"
    );
}

/// Training with every kind of draw at once (energy, refreshed J², uniform) learns: the validation loss falls by
/// more than half from its first checkpoint, and the model is valid.
#[test]
fn training_with_energy_and_refreshed_draws_learns() {
    let table = synthetic_table();
    let config = TrainConfig {
        iterations: 1500,
        batch: 256,
        seed: 5,
        energy: 0.4,
        emphasis_refresh: 300,
        ..TrainConfig::default()
    };
    assert_training_learns(&table, &config);
}

/// Trains `table` with `config` and checks that every channel's validation loss fell by more than half from its
/// first checkpoint, to a finite value.
fn assert_training_learns(table: &Table, config: &TrainConfig) {
    let trained = train(table, config).unwrap();
    for log in &trained.logs {
        let (first, last) = (log.validation_loss[0], log.final_validation_loss);
        println!(
            "{}: validation MSE(ln J) {first:.3e} -> {last:.3e}",
            log.channel
        );
        assert!(
            last.is_finite() && last < 0.5 * first,
            "{}: {first} -> {last}",
            log.channel
        );
    }
}

/// The jittered draws: every sample lies inside its cell, and its target is the table's multilinear interpolation
/// there. On a table whose values are exp(a + b ρ + c z) at the cell centres (nothing in θ, φ) the interpolation
/// between centres is bilinear in the centre values around the point, so the target of a cell inside the grid is
/// checked against that formula, not against the code's lookup; the draws spread over the cell; training with
/// every draw jittered still learns.
#[test]
fn jittered_samples_lie_in_their_cell_with_the_interpolated_target() {
    use msnet_train::jittered_sample;
    let grid = Grid::warped(10.0, -10.0, 10.0, [8, 12, 4, 2]);
    let [n_r, n_z, n_t, n_p] = grid.shape();
    let field = |rho: f64, z: f64| (-0.3 * rho + 0.1 * z).exp();
    let mut table = Table::zeros([grid.clone(), grid.clone(), grid.clone()]);
    for c in 0..3 {
        let (values, _) = table.channel_mut(c);
        for ir in 0..n_r {
            for iz in 0..n_z {
                for k in 0..n_t * n_p {
                    values[(ir * n_z + iz) * n_t * n_p + k] =
                        field(grid.rho.center(ir), grid.z.center(iz)) as f32;
                }
            }
        }
    }
    let data = channel_data(&table, 1, 1, msnet_weights::network::InputWarp::Linear);
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    // The two centres around x along an axis and x's fraction of the way between them.
    let around = |axis: &msnet_table::Axis, x: f64| {
        let i = (0..axis.len() - 1)
            .find(|&i| axis.center(i) <= x && x <= axis.center(i + 1))
            .expect("a point between two centres");
        let (a, b) = (axis.center(i), axis.center(i + 1));
        (a, b, (x - a) / (b - a))
    };
    let (mut checked, mut off_centre) = (0, 0);
    for k in 0..data.cells.len() {
        let cell = data.cells[k];
        let (x, y) = jittered_sample(&data, k, &mut rng);
        // The linear warp maps each axis's range onto [-1, 1]: back to the raw coordinates.
        let raw: Vec<f64> = (0..INPUTS)
            .map(|i| {
                let (lo, hi) = (data.norm.input_min[i] as f64, data.norm.input_max[i] as f64);
                lo + (x[i] + 1.0) * 0.5 * (hi - lo)
            })
            .collect();
        for (i, axis) in [&grid.rho, &grid.z, &grid.theta, &grid.phi]
            .iter()
            .enumerate()
        {
            let e = axis.edges();
            let slack = 1e-5 * (e[e.len() - 1] - e[0]);
            assert!(
                raw[i] >= e[cell[i]] - slack && raw[i] <= e[cell[i] + 1] + slack,
                "axis {i} of cell {cell:?}: {} outside [{}, {}]",
                raw[i],
                e[cell[i]],
                e[cell[i] + 1]
            );
        }
        let (e, i) = (grid.rho.edges(), cell[0]);
        if (raw[0] - grid.rho.center(i)).abs() > 0.1 * (e[i + 1] - e[i]) {
            off_centre += 1;
        }
        if (1..n_r - 1).contains(&cell[0]) && (1..n_z - 1).contains(&cell[1]) {
            let (r0, r1, fr) = around(&grid.rho, raw[0]);
            let (z0, z1, fz) = around(&grid.z, raw[1]);
            let expected = (1.0 - fr) * ((1.0 - fz) * field(r0, z0) + fz * field(r0, z1))
                + fr * ((1.0 - fz) * field(r1, z0) + fz * field(r1, z1));
            let target = y * data.ln_std + data.ln_mean;
            assert!(
                (target - expected.ln()).abs() < 1e-4,
                "cell {cell:?}: ln target {target} against {}",
                expected.ln()
            );
            checked += 1;
        }
    }
    assert!(checked > 100, "{checked} interior cells checked");
    // Uniform in the cell: 80 % of the draws lie farther than a tenth of the cell's width from its centre along ρ.
    let share = off_centre as f64 / data.cells.len() as f64;
    assert!(share > 0.7, "{share} of the draws away from the centre");
    let config = TrainConfig {
        iterations: 1500,
        batch: 256,
        jitter: 1.0,
        ..TrainConfig::default()
    };
    assert_training_learns(&table, &config);
}
