//! Round trips and every rejection of the `.msnn` reader (burn-pack style: one test per failure).

use msnet_weights::network::{ChannelNet, InputWarp, Normalization, PAPER_ARCHITECTURE};
use msnet_weights::{CompactModel, WeightsError, encoded_len};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

fn random_model(seed: u64) -> CompactModel {
    random_model_with(seed, InputWarp::SignedSqrt)
}

fn random_model_with(seed: u64, warp: InputWarp) -> CompactModel {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let nets = std::array::from_fn(|c| ChannelNet {
        arch: PAPER_ARCHITECTURE,
        norm: Normalization {
            warp,
            input_min: [0.0, -50.0, 0.0, 0.0],
            input_max: [
                50.0 + c as f32,
                50.0,
                std::f32::consts::PI,
                std::f32::consts::PI,
            ],
            output_shift: -3.0,
            output_scale: 2.5,
        },
        params: (0..PAPER_ARCHITECTURE.parameter_count())
            .map(|_| rng.random_range(-1.0_f32..1.0))
            .collect(),
    });
    CompactModel::new(nets).unwrap()
}

/// Re-seal a modified body with a fresh checksum, so that a test reaches the check it targets.
fn reseal(mut bytes: Vec<u8>) -> Vec<u8> {
    let n = bytes.len() - 4;
    let crc = msnet_weights::format::crc32(&bytes[..n]);
    bytes[n..].copy_from_slice(&crc.to_le_bytes());
    bytes
}

#[test]
fn round_trip_is_bit_identical_and_the_paper_model_fits_in_7000_bytes() {
    for (seed, warp) in [
        (1, InputWarp::SignedSqrt),
        (3, InputWarp::SignedFourthRoot),
        (4, InputWarp::Linear),
        (5, InputWarp::Polar),
    ] {
        round_trip(random_model_with(seed, warp));
    }
}

fn round_trip(model: CompactModel) {
    let bytes = model.encode();
    assert_eq!(model.parameter_count(), 1623);
    assert_eq!(bytes.len(), encoded_len(PAPER_ARCHITECTURE));
    assert!(bytes.len() < 7000, "{} bytes", bytes.len());
    let back = CompactModel::decode(&bytes).unwrap();
    assert_eq!(back, model);
    for x in [
        [0.0, 0.0, 0.0, 0.0],
        [10.0, -3.0, 1.0, 2.0],
        [49.0, 49.0, 3.1, 0.1],
    ] {
        let (a, b) = (model.eval(x), back.eval(x));
        assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits));
    }
}

#[test]
fn batch_evaluation_equals_single_queries() {
    let model = random_model(2);
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    let n = 37;
    let cols: Vec<Vec<f32>> = (0..4)
        .map(|i| {
            (0..n)
                .map(|_| rng.random_range(0.0..[50.0, 50.0, 3.1, 3.1][i]))
                .collect()
        })
        .collect();
    for net in &model.channels {
        let mut out = vec![0.0; n];
        net.eval_batch([&cols[0], &cols[1], &cols[2], &cols[3]], &mut out);
        for q in 0..n {
            let single = net.eval([cols[0][q], cols[1][q], cols[2][q], cols[3][q]]);
            assert!(
                (out[q] - single).abs() <= 1e-6 * single.abs(),
                "query {q}: batch {} vs single {single}",
                out[q]
            );
        }
    }
}

#[test]
fn rejects_bad_magic() {
    let mut bytes = random_model(1).encode();
    bytes[0] = b'X';
    assert!(matches!(
        CompactModel::decode(&bytes),
        Err(WeightsError::BadMagic(_))
    ));
    assert!(matches!(
        CompactModel::decode(b""),
        Err(WeightsError::BadMagic(_))
    ));
}

#[test]
fn rejects_future_version() {
    let mut bytes = random_model(1).encode();
    bytes[4] = 2;
    assert_eq!(
        CompactModel::decode(&reseal(bytes)),
        Err(WeightsError::UnsupportedVersion(2))
    );
}

#[test]
fn rejects_an_unknown_input_warp() {
    let mut bytes = random_model(1).encode();
    bytes[13] = 4;
    let err = CompactModel::decode(&reseal(bytes)).unwrap_err();
    assert!(err.to_string().contains("input warp code 4"), "{err}");
}

#[test]
fn rejects_truncated() {
    let bytes = random_model(1).encode();
    for len in [5, 19, 20, 100, bytes.len() - 1] {
        assert!(
            matches!(
                CompactModel::decode(&bytes[..len]),
                Err(WeightsError::Truncated { .. })
            ),
            "length {len}"
        );
    }
}

#[test]
fn rejects_trailing_bytes() {
    let mut bytes = random_model(1).encode();
    bytes.push(0);
    assert!(matches!(
        CompactModel::decode(&bytes),
        Err(WeightsError::TrailingBytes { extra: 1, .. })
    ));
}

#[test]
fn rejects_wrong_parameter_count() {
    let mut bytes = random_model(1).encode();
    bytes[16..20].copy_from_slice(&1622u32.to_le_bytes());
    assert_eq!(
        CompactModel::decode(&reseal(bytes)),
        Err(WeightsError::ParameterCount {
            expected: 1623,
            found: 1622
        })
    );
}

#[test]
fn rejects_hostile_architecture_without_allocating() {
    let mut bytes = random_model(1).encode();
    bytes[10] = 255;
    assert!(matches!(
        CompactModel::decode(&reseal(bytes)),
        Err(WeightsError::Architecture(
            msnet_weights::ArchitectureError::HiddenUnits { units: 255, .. }
        ))
    ));
    let mut bytes = random_model(1).encode();
    bytes[10] = 21;
    // A consistent count for a wider layer: the length check refuses it before any parameter is read.
    let count = 3 * msnet_weights::network::Architecture {
        hidden1: 21,
        hidden2: 20,
    }
    .parameter_count();
    bytes[16..20].copy_from_slice(&(count as u32).to_le_bytes());
    assert!(matches!(
        CompactModel::decode(&reseal(bytes)),
        Err(WeightsError::Truncated { .. })
    ));
}

#[test]
fn rejects_checksum_mismatch() {
    let mut bytes = random_model(1).encode();
    bytes[200] ^= 0x40;
    assert!(matches!(
        CompactModel::decode(&bytes),
        Err(WeightsError::Checksum { .. })
    ));
}

#[test]
fn rejects_nan_and_infinity() {
    for (offset, value) in [
        (20 + 4 * 30 + 4 * 7, f32::NAN),
        (20 + 4 * 30 + 4 * 1000, f32::INFINITY),
        (20 + 4 * 8, f32::NEG_INFINITY),
    ] {
        let mut bytes = random_model(1).encode();
        bytes[offset..offset + 4].copy_from_slice(&value.to_le_bytes());
        assert!(
            matches!(
                CompactModel::decode(&reseal(bytes)),
                Err(WeightsError::NotFinite { .. })
            ),
            "offset {offset}"
        );
    }
}

#[test]
fn rejects_extreme_normalisation_with_a_valid_checksum() {
    // Offsets of channel G's normalisation: input min ×4, input max ×4, shift, scale.
    let norm = 20 + 40;
    for (offset, value, expect) in [
        (norm + 32, 1e30_f32, "output shift"),
        (norm + 32, -200.0, "output shift"),
        (norm + 36, 1e30, "output scale"),
        (norm + 36, 0.0, "output scale"),
        (norm + 36, -1.0, "output scale"),
        // ρ's range [0, 1e-44]: the map's coefficient 2 / 1e-44 overflows float32.
        (norm + 16, 1e-44, "input map"),
    ] {
        let mut bytes = random_model(4).encode();
        bytes[offset..offset + 4].copy_from_slice(&value.to_le_bytes());
        let e = CompactModel::decode(&reseal(bytes)).unwrap_err();
        assert!(
            matches!(
                e,
                WeightsError::Normalization { .. } | WeightsError::InputMap { .. }
            ),
            "{value} at {offset}: {e}"
        );
        assert!(
            e.to_string().contains(expect) && e.to_string().contains("channel G"),
            "{e}"
        );
    }
    // The accepted extremes still evaluate to finite values everywhere.
    let mut bytes = random_model(4).encode();
    bytes[norm + 32..norm + 36].copy_from_slice(&msnet_weights::LN_J_MAX.to_le_bytes());
    let model = CompactModel::decode(&reseal(bytes)).unwrap();
    for x in [
        [0.0, 0.0, 0.0, 0.0],
        [1e30, -1e30, 1e30, -1e30],
        [f32::MAX, f32::MIN, 0.0, 0.0],
    ] {
        assert!(model.eval(x).iter().all(|v| v.is_finite()), "{x:?}");
    }
}
