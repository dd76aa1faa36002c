//! Renders with Sobol draws against renders with independent draws: the same mean of every term (the sampler
//! keeps the estimators unbiased) and a lower error where the integrand is low-dimensional. The frames of one
//! Sobol render are not independent, so the spread of its frames is not its error: each figure's standard error
//! comes from renders with independent seeds (independent scrambles).

mod common;

use common::{FLOOR, POINT, medium, scene};
use msnet_render::sampler::Sequence;
use msnet_render::{
    IndirectEstimator, LowOrders, Method, MsSource, RenderConfig, SourceSampling, Term, render,
};
use msnet_table::grid::Grid;

const TERMS: [Term; 5] = [
    Term::Surface,
    Term::Order1,
    Term::Order2,
    Term::Order3Plus,
    Term::Indirect,
];

/// Per term, the mean and the standard error of the image sum over `seeds` renders of `frames` frames each.
fn image_sums(
    sequence: Sequence,
    ms: &MsSource,
    seeds: std::ops::Range<u64>,
    frames: usize,
) -> Vec<(f64, f64)> {
    let s = scene(&medium(0.0), POINT, FLOOR, 12);
    let n = seeds.end - seeds.start;
    let sums: Vec<Vec<f64>> = seeds
        .map(|seed| {
            let config = RenderConfig {
                method: Method::Fast,
                terms: TERMS.to_vec(),
                frames,
                seed,
                sequence,
                sources: SourceSampling::Camera { samples: 4 },
                low_orders: LowOrders::Path,
                indirect: IndirectEstimator::Fast,
                ..RenderConfig::default()
            };
            let acc = render(&s, ms, &config, &|_| {});
            TERMS
                .iter()
                .map(|&t| acc.mean(t).iter().sum::<f64>())
                .collect()
        })
        .collect();
    (0..TERMS.len())
        .map(|k| {
            let mean = sums.iter().map(|v| v[k]).sum::<f64>() / n as f64;
            let var = sums.iter().map(|v| (v[k] - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            (mean, (var / n as f64).sqrt())
        })
        .collect()
}

#[test]
fn sobol_draws_keep_every_terms_mean_and_lower_order_1s_error() {
    // Order ≥ 3 and the indirect term's entry samples from a smooth J (the sampler, not the table, is tested).
    let g = Grid::warped(10.0, -10.0, 10.0, [16, 24, 8, 4]);
    let ms = MsSource::Network(Box::new(common::networks_on(&g, 0.3, 7)));
    let sobol = image_sums(Sequence::Sobol, &ms, 1..25, 256);
    let independent = image_sums(Sequence::Independent, &ms, 101..125, 256);
    for (k, term) in TERMS.iter().enumerate() {
        let ((a, sa), (b, sb)) = (sobol[k], independent[k]);
        let se = (sa * sa + sb * sb).sqrt();
        println!(
            "{term:?}: sobol {a:.5} ± {sa:.5}, independent {b:.5} ± {sb:.5} (z = {:+.2})",
            (a - b) / se
        );
        assert!(
            a > 0.0 && (a - b).abs() < 4.0 * se,
            "{term:?}: {a} against {b} ± {se}"
        );
    }
    // Order 1 is a three-dimensional integral per pixel (jitter, distance; the light is a point): its error
    // falls far below independent sampling's (measured about 10x lower on the default scene).
    let (order1_sobol, order1_independent) = (sobol[1].1, independent[1].1);
    assert!(
        order1_sobol < 0.5 * order1_independent,
        "order 1: {order1_sobol} against {order1_independent}"
    );
}
