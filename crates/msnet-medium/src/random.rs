//! Seeds for independent random streams keyed by work item, so that results never depend on which thread ran what.

/// A well-mixed 64-bit seed for the stream of work item (`a`, `b`) under `seed`: the keys are spread by two odd
/// constants and passed through the SplitMix64 finaliser, so neighbouring items get unrelated streams.
pub fn stream_seed(seed: u64, a: u64, b: u64) -> u64 {
    let mut z =
        seed ^ a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
