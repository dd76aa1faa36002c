//! The `.msnn` file: a fixed little-endian header, the per-channel normalisation, the parameters, a CRC-32.
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | [`MAGIC`] `"MSNN"` |
//! | 4 | 2 | [`FORMAT_VERSION`] (u16) |
//! | 6 | 2 | activation: [`ACTIVATION_TANH`] (u16) |
//! | 8 | 1 | channels (3) |
//! | 9 | 1 | inputs (4) |
//! | 10 | 1 | hidden units, layer 1 |
//! | 11 | 1 | hidden units, layer 2 |
//! | 12 | 1 | outputs (1) |
//! | 13 | 1 | input warp of ρ and z: 0 linear, 1 signed square root, 2 signed fourth root, 3 polar (see [`crate::network::InputWarp`]) |
//! | 14 | 2 | zero |
//! | 16 | 4 | parameter count, all channels (u32) |
//! | 20 | 40 per channel | input minimum ×4, input maximum ×4, output shift, output scale (f32) |
//! | … | 4 × count | parameters (f32), channel by channel, see [`crate::network`] for the order |
//! | end − 4 | 4 | CRC-32 (IEEE) of every byte before it |
//!
//! The paper's configuration (3 × 4 → 20 → 20 → 1) is 6 636 bytes.

/// First four bytes of every weight file.
pub const MAGIC: [u8; 4] = *b"MSNN";
/// The version this crate writes and the only one it reads.
pub const FORMAT_VERSION: u16 = 1;
/// Activation code for tanh hidden layers (the only one defined).
pub const ACTIVATION_TANH: u16 = 1;
/// Bytes before the normalisation block.
pub const HEADER_LEN: usize = 20;
/// Normalisation floats per channel: 4 minima, 4 maxima, output shift, output scale.
pub const NORM_FLOATS: usize = 10;
/// Hidden layers wider than this are rejected (bounds what a header can make a reader allocate).
pub const MAX_HIDDEN: usize = 64;
/// Bytes of the trailing checksum.
pub const CHECKSUM_LEN: usize = 4;

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), by `crc32fast` (table-driven or carry-less multiply).
pub fn crc32(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

/// The bitwise definition, kept as the test's reference (and as the baseline of the checksum bench).
#[doc(hidden)]
pub fn crc32_bitwise(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFF_u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

#[cfg(test)]
mod tests {
    #[test]
    fn crc32_check_value() {
        assert_eq!(super::crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(super::crc32_bitwise(b"123456789"), 0xCBF4_3926);
        assert_eq!(super::crc32(b""), 0);
    }

    /// crc32fast gives the bitwise definition's value for every length up to a weight file's and beyond (its
    /// fast paths start at 64 and 128 bytes) and for every alignment.
    #[test]
    fn crc32fast_equals_the_bitwise_crc() {
        let mut state = 1_u32;
        let bytes: Vec<u8> = (0..9000)
            .map(|_| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (state >> 24) as u8
            })
            .collect();
        for len in (0..300).chain([6632, 6636, 9000 - 3]) {
            for start in 0..3 {
                let b = &bytes[start..start + len];
                assert_eq!(
                    super::crc32(b),
                    super::crc32_bitwise(b),
                    "length {len}, offset {start}"
                );
            }
        }
    }
}
