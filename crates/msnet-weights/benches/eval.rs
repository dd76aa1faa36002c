//! Network queries per second on one core (all three channels), batched (with the signed square root and the
//! polar input map) and single, beside a full-table lookup in the same run (flat indexing, and through the ndarray
//! view).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use msnet_table::Grid;
use msnet_weights::CompactModel;
use msnet_weights::network::{ChannelNet, InputWarp, Normalization, PAPER_ARCHITECTURE};

fn model_with(warp: InputWarp) -> CompactModel {
    let norm = Normalization {
        warp,
        input_min: [0.0, -100.0, 0.0, 0.0],
        input_max: [100.0, 100.0, std::f32::consts::PI, std::f32::consts::PI],
        output_shift: -5.0,
        output_scale: 3.0,
    };
    CompactModel::new(std::array::from_fn(|c| {
        ChannelNet::pseudo_random(PAPER_ARCHITECTURE, norm, 0.5, 1 + c as u32)
    }))
    .unwrap()
}

fn bench(c: &mut Criterion) {
    let (model, polar) = (
        model_with(InputWarp::SignedSqrt),
        model_with(InputWarp::Polar),
    );
    let n = 4096;
    let cols: Vec<Vec<f32>> = (0..4)
        .map(|i| {
            (0..n)
                .map(|q| {
                    ((q * 7919 + i * 104_729) % 1000) as f32 / 1000.0 * [100.0, 200.0, 3.1, 3.1][i]
                        - [0.0, 100.0, 0.0, 0.0][i]
                })
                .collect()
        })
        .collect();
    let mut out = vec![0.0_f32; n];
    let mut g = c.benchmark_group("queries_three_channels");
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("network_batched", |b| {
        b.iter(|| {
            for net in &model.channels {
                net.eval_batch([&cols[0], &cols[1], &cols[2], &cols[3]], &mut out);
            }
        })
    });
    g.bench_function("network_batched_polar", |b| {
        b.iter(|| {
            for net in &polar.channels {
                net.eval_batch([&cols[0], &cols[1], &cols[2], &cols[3]], &mut out);
            }
        })
    });
    g.bench_function("network_single", |b| {
        b.iter(|| {
            (0..n)
                .map(|q| model.eval([cols[0][q], cols[1][q], cols[2][q], cols[3][q]])[0])
                .sum::<f32>()
        })
    });
    let grid = Grid::warped(100.0, -100.0, 100.0, [64, 100, 32, 16]);
    let table = msnet_weights::decode_to_table(&model, &[grid.clone(), grid.clone(), grid]);
    type Lookup = fn(&msnet_table::Table, usize, f64, f64, f64, f64) -> f64;
    let lookups: [(&str, Lookup); 2] = [
        ("table_lookup", msnet_table::Table::lookup),
        // The same interpolation with the cells read through the ndarray view (issue 15: is it slower?).
        (
            "table_lookup_ndarray",
            msnet_table::Table::lookup_through_view,
        ),
    ];
    for (name, lookup) in lookups {
        g.bench_function(name, |b| {
            b.iter(|| {
                (0..n)
                    .map(|q| {
                        (0..3)
                            .map(|ch| {
                                lookup(
                                    &table,
                                    ch,
                                    cols[0][q] as f64,
                                    cols[1][q] as f64,
                                    cols[2][q] as f64,
                                    cols[3][q] as f64,
                                )
                            })
                            .sum::<f64>()
                    })
                    .sum::<f64>()
            })
        });
    }
    g.finish();
    let mut d = c.benchmark_group("decode");
    d.sample_size(10);
    let grid = Grid::warped(100.0, -100.0, 100.0, [64, 100, 32, 16]);
    let grids = [grid.clone(), grid.clone(), grid];
    d.bench_function("decode_default_grid_39MB", |b| {
        b.iter(|| msnet_weights::decode_to_table(&model, &grids))
    });
    d.finish();
    let mut k = c.benchmark_group("checksum");
    let bytes = model.encode();
    k.throughput(Throughput::Bytes(bytes.len() as u64));
    k.bench_function("crc32fast_weight_file", |b| {
        b.iter(|| msnet_weights::format::crc32(std::hint::black_box(&bytes)))
    });
    k.bench_function("crc32_bitwise_weight_file", |b| {
        b.iter(|| msnet_weights::format::crc32_bitwise(std::hint::black_box(&bytes)))
    });
    k.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
