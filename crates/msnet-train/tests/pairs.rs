//! The image-pair loss (`msnet_train::pairs`): its gradient, and its canonical pairs against the renderer's image
//! source.

use glam::DVec3;
use msnet_table::SourceCoords;
use msnet_table::boundary::mirror;
use msnet_train::Mlp;
use msnet_train::pairs::{DIFFERENCE_FLOOR, PairBatch, half_space_pair};
use msnet_weights::network::PAPER_ARCHITECTURE;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// The image-pair loss's gradient (`Mlp::pair_loss_and_gradient`) against central differences of its loss with
/// the scales D it used held fixed, with one mirror point off the grid (its network term left out); and the loss
/// itself against the formula: mean of w r², w = a D / mean(a D), r = (ΔN − ΔT) / D, D = max(ΔN, 0.05 N(x)).
#[test]
fn the_pair_loss_gradient_matches_central_differences() {
    let mut rng = Pcg64Mcg::seed_from_u64(11);
    let mlp = Mlp::init(PAPER_ARCHITECTURE, &mut rng);
    let pairs = 6;
    let mut batch = PairBatch::default();
    for column in &mut batch.x {
        column.extend((0..2 * pairs).map(|_| rng.random_range(-1.0..1.0)));
    }
    batch.mirror_inside = (0..pairs).map(|i| i != 2).collect();
    batch.area = (0..pairs).map(|_| rng.random_range(0.2..2.0)).collect();
    let ln = (-0.2, 0.4);
    let y = mlp.forward(&batch.x);
    let j = |s: usize| (ln.0 + ln.1 * y[s]).exp();
    let mirror = |i: usize| {
        if batch.mirror_inside[i] {
            j(pairs + i)
        } else {
            0.0
        }
    };
    // Targets within 30 % of the network's differences, so that every pair adds to the gradient.
    batch.difference = (0..pairs)
        .map(|i| (j(i) - mirror(i)) * rng.random_range(0.7..1.3))
        .collect();
    let mut grad = vec![0.0; mlp.params.len()];
    let mut used = Vec::new();
    let loss = mlp.pair_loss_and_gradient(&batch, ln, None, &mut used, &mut grad);
    let d: Vec<f64> = (0..pairs)
        .map(|i| (j(i) - mirror(i)).max(DIFFERENCE_FLOOR * j(i)))
        .collect();
    assert_eq!(used, d);
    let mean = (0..pairs).map(|i| batch.area[i] * d[i]).sum::<f64>() / pairs as f64;
    let r: Vec<f64> = (0..pairs)
        .map(|i| (j(i) - mirror(i) - batch.difference[i]) / d[i])
        .collect();
    assert!(
        r.iter().all(|r| r.abs() < msnet_train::mlp::PAIR_CLAMP),
        "{r:?}"
    );
    let expected = (0..pairs)
        .map(|i| batch.area[i] * d[i] / mean * r[i] * r[i])
        .sum::<f64>()
        / (pairs as f64 * ln.1 * ln.1);
    assert!(
        (loss - expected).abs() <= 1e-12 * expected,
        "{loss} {expected}"
    );
    let (mut scratch, mut scratch_used) = (vec![0.0; mlp.params.len()], Vec::new());
    let mut probe = mlp.clone();
    let worst = msnet_testkit::worst_gradient_error(&mlp.params, &grad, 1e-5, |params| {
        probe.params.copy_from_slice(params);
        probe.pair_loss_and_gradient(&batch, ln, Some(&used), &mut scratch_used, &mut scratch)
    });
    assert!(worst < 1e-6, "{worst}");
}

/// Each canonical pair is the receiver and the renderer's image source of `msnet_render`'s boundary model: the
/// mirror point's coordinates are those of the receiver seen from the image source at 2 z_b n (n the outward
/// normal), travelling along ω mirrored about the boundary (`msnet_table::boundary::mirror`), with the same
/// direction w; the receiver lies in the medium, the beam enters it, and the density of the offsets integrates to
/// the plane's area (the mean of area / pdf over draws is unbiased for the area of a disc).
#[test]
fn half_space_pairs_are_the_receiver_and_its_image_source() {
    let mut rng = Pcg64Mcg::seed_from_u64(4);
    let (z_b, scale) = (2.3, 4.0);
    let n = DVec3::Z;
    let radius = 10.0;
    let (mut disc, mut disc2, draws) = (0.0, 0.0, 200_000);
    for _ in 0..draws {
        let u: [f64; 6] = std::array::from_fn(|_| rng.random::<f64>());
        let pair = half_space_pair(u, z_b, scale);
        assert!(pair.x.z <= 0.0 && pair.beam.dot(n) < 0.0 && pair.w.dot(n) > 0.0);
        let at = |c: SourceCoords| [c.rho, c.z, c.theta, c.phi];
        assert_eq!(
            at(pair.receiver),
            at(SourceCoords::new(pair.x, pair.beam, pair.w))
        );
        let image = SourceCoords::new(pair.x - n * (2.0 * z_b), mirror(pair.beam, n), pair.w);
        for (a, b) in at(pair.mirror).iter().zip(at(image)) {
            assert!((a - b).abs() < 1e-9, "{:?} against {image:?}", pair.mirror);
        }
        let offset = (pair.x + pair.w * (-pair.x.z / pair.w.z))
            .truncate()
            .length();
        if offset < radius {
            disc += pair.area_over_pdf;
            disc2 += pair.area_over_pdf * pair.area_over_pdf;
        }
    }
    // The estimate of the disc's area, within four of its standard errors (estimated from the same draws).
    let area = std::f64::consts::PI * radius * radius;
    let mean = disc / draws as f64;
    let stderr = ((disc2 / draws as f64 - mean * mean) / draws as f64).sqrt();
    assert!(
        (mean - area).abs() < 4.0 * stderr,
        "{mean} against {area} (standard error {stderr})"
    );
}
