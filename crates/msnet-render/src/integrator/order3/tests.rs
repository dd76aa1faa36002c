//! The order-3+ estimators' tests: the cut first flight against its closed form, and the two ways of gathering a plane's flux.

use super::*;
use rand::SeedableRng;

fn slab_over_a_floor(g: f64) -> RenderScene {
    let json = format!(
        r#"{{"camera": {{"origin": [0, 3, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 40, "width": 4, "height": 4}},
        "medium": {{"sigma_s": [2.0, 3.0, 4.0], "sigma_a": [0.1, 0.1, 0.1], "g": {g}, "boundary": {{"shape": "box", "min": [-50, 0, -50], "max": [50, 1, 50]}}, "interface": "index_matched"}},
        "lights": [{{"type": "point", "position": [0.2, -0.5, 0.1], "intensity": [1, 2, 3]}}],
        "surfaces": [{{"shape": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "size": 100, "albedo": [0.5, 0.5, 0.5]}}]}}"#
    );
    RenderScene::new(&msnet_artifacts::scene::parse_scene(&json).unwrap())
}

/// The cut first flight against its closed form: with a field that is constant (C) on the table's grid and an
/// image far outside it, a source whose beam leaves the medium after a chord L gives C (1 − e^{−σt L}) per
/// channel (its exit's fresh source is inside the grid), for the table and for the networks alike; an uncut
/// beam (FirstFlight::Infinite, or a chord so long that e^{−σt L} is negligible) gives C.
#[test]
fn a_cut_beam_loses_the_field_of_its_fresh_source_at_the_exit() {
    use crate::FirstFlight;
    use msnet_table::grid::Grid;
    use msnet_weights::network::{ChannelNet, InputWarp, Normalization, PAPER_ARCHITECTURE};
    let json = r#"{"camera": {"origin": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 40, "width": 4, "height": 4},
        "medium": {"sigma_s": [2.0, 3.0, 4.0], "sigma_a": [0.5, 0.5, 0.5], "g": 0.0, "boundary": {"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}, "interface": "index_matched"},
        "lights": [{"type": "point", "position": [2, 3, 2], "intensity": [1, 1, 1]}]}"#;
    let scene = RenderScene::new(&msnet_artifacts::scene::parse_scene(json).unwrap());
    let g = Grid::warped(6.0, -6.0, 6.0, [8, 12, 4, 2]);
    let norm = Normalization {
        warp: InputWarp::SignedSqrt,
        input_min: [g.rho.min(), g.z.min(), g.theta.min(), g.phi.min()].map(|v| v as f32),
        input_max: [g.rho.max(), g.z.max(), g.theta.max(), g.phi.max()].map(|v| v as f32),
        output_shift: 0.02_f32.ln(),
        output_scale: 0.5,
    };
    let model = msnet_weights::CompactModel::new(std::array::from_fn(|c| {
        ChannelNet::pseudo_random(PAPER_ARCHITECTURE, norm, 0.0, 1 + c as u32)
    }))
    .unwrap();
    let table = msnet_weights::decode_to_table(&model, &[g.clone(), g.clone(), g]);
    let constant: [f64; 3] = std::array::from_fn(|c| table.lookup(c, 0.5, 0.5, 1.0, 1.0));
    let sources = [
        MsSource::Table(Box::new(table)),
        MsSource::Network(Box::new(model)),
    ];
    // k = 100: the image is 2 z_b ≈ 60–90 mfp away, outside the grid.
    let images = ImagePlanes::new(
        &scene,
        &crate::BoundaryModel::TangentImage { k: [100.0; 3] },
    )
    .unwrap();
    let source = |chord: f64| SourceQuery {
        origin: DVec3::Y,
        dir: -DVec3::Y,
        place: SourcePlace::Entry(DVec3::Y),
        chord,
        x: DVec3::new(0.1, 0.5, 0.0),
        weight: Rgb::ONE,
    };
    let w_out = DVec3::new(0.3, 0.2, 0.9).normalize();
    let mut scratch = NetworkScratch::default();
    for ms in &sources {
        let tolerance = if matches!(ms, MsSource::Table(_)) {
            1e-12
        } else {
            1e-6
        };
        let field = |first: FirstFlight, chord: f64, scratch: &mut NetworkScratch| {
            let planes = images.with_first_flight(first);
            evaluate_sources(&scene, ms, Some(&planes), w_out, &[source(chord)], scratch)
        };
        let cut = field(FirstFlight::Exact, 1.0, &mut scratch);
        let uncut = field(FirstFlight::Infinite, 1.0, &mut scratch);
        let long = field(FirstFlight::Exact, 100.0, &mut scratch);
        for c in 0..3 {
            let expected = constant[c] * (1.0 - (-scene.sigma_t[c]).exp());
            assert!(
                (cut[c] - expected).abs() <= tolerance * constant[c],
                "channel {c}: cut {} vs {expected}",
                cut[c]
            );
            for v in [uncut[c], long[c]] {
                assert!((v - constant[c]).abs() <= tolerance * constant[c], "{v}");
            }
        }
    }
}

/// The flux density from the floor into a point of the slab's underside, by the cosine rule (g = 0) and by the
/// forward lobe mixed with it (g = 0.9, receiver above): two unbiased estimators of the same integral (the
/// floor's light does not depend on g), so their means agree within 4 standard errors per channel.
#[test]
fn the_forward_lobe_and_the_cosine_rule_estimate_the_same_flux_from_a_plane() {
    let (outside, n, x) = (
        DVec3::new(0.3, -1e-9, 0.2),
        -DVec3::Y,
        DVec3::new(0.8, 0.4, 0.1),
    );
    let estimate = |g: f64, seed: u64| {
        let scene = slab_over_a_floor(g);
        let mut rng = Sampler::seed_from_u64(seed);
        let mut none = |_: DVec3, _: DVec3, _: usize, _: &mut Sampler| Rgb::ZERO;
        let count = 200_000;
        let (mut sum, mut sum_sq) = (Rgb::ZERO, Rgb::ZERO);
        for _ in 0..count {
            let f = plane_light(&scene, (outside, n), x, &mut none, false, &mut rng)
                .map_or(Rgb::ZERO, |(_, f)| f);
            sum += f;
            sum_sq += f * f;
        }
        let mean = sum / count as f64;
        let var = sum_sq / count as f64 - mean * mean;
        (mean, Rgb::from_fn(|c| (var[c] / count as f64).sqrt()))
    };
    let (cosine, e_cosine) = estimate(0.0, 1);
    let (lobe, e_lobe) = estimate(0.9, 2);
    for c in 0..3 {
        let sigma = (e_cosine[c].powi(2) + e_lobe[c].powi(2)).sqrt();
        println!(
            "channel {c}: cosine {:.5} ± {:.5}, forward lobe {:.5} ± {:.5}",
            cosine[c], e_cosine[c], lobe[c], e_lobe[c]
        );
        assert!(cosine[c] > 0.0 && (cosine[c] - lobe[c]).abs() < 4.0 * sigma);
    }
}
