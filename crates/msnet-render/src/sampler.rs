//! The renderer's random numbers. Every pixel of every frame draws from its own [`Sampler`], seeded by the seed,
//! the frame and the pixel, so the image is the same for any thread count. A sampler is one of two sequences
//! ([`Sequence`]):
//!
//! - **independent**: a PCG stream, every draw independent of every other;
//! - **sobol**: the frame's point of an Owen-scrambled Sobol sequence (Burley, "Practical Hash-based Owen
//!   Scrambling", JCGT 2020, built from the `sobol_burley` crate's parts), one scramble per pixel. Its dimensions
//!   are split into [`Window`]s, one per estimator of the camera ray (the camera's, order ≥ 3's, the indirect
//!   term's): an estimator enters its window and its draws are that window's coordinates in order, whatever the
//!   estimators before it drew; draws past a window's end, and between windows, come from the PCG stream.
//!
//! Each coordinate of a scrambled Sobol point is uniform on [0, 1), and the coordinates of one point are
//! independent over the scrambles; no coordinate is drawn twice in a frame (a window is entered once per sample,
//! and the rays an estimator traces itself draw on in its window). So an estimator that is unbiased with
//! independent draws stays unbiased: only the correlation between frames, and between the entry samples of a
//! frame, changes. Over a pixel's frames, the early draws — the pixel jitter, the first distances, entry points
//! and directions — fill their low-dimensional projections evenly, which is where a smooth integrand's error
//! falls below Monte Carlo's. A draw is the Sobol coordinate's 32 bits followed by 32 PCG bits, uniform within
//! the coordinate's cell. The point is built from the crate's parts: its index shuffled once per point, four
//! dimensions at a time.

use rand::SeedableRng;
use rand_core::{Infallible, TryRng};
use rand_pcg::Pcg64Mcg;
use sobol_burley::parts::{
    Int4, hash, hash_int4, owen_scramble_int4_rev, owen_scramble_rev, sobol_int4_rev,
};

/// Keys that make the index shuffle and the dimensions' scrambles of one point independent hashes of its scramble.
const SHUFFLE_KEY: u32 = 0x2c1b_3c6d;
const DIMENSION_KEY: u32 = 0x297a_2d39;

/// Which sequence a pixel's draws come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sequence {
    Independent,
    Sobol,
}

/// A run of the Sobol point's dimensions that one estimator draws from, so that its draws line up across frames
/// whatever the estimators before it drew: the first dimension and how many. A draw past the window comes from
/// the PCG stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    pub first: u32,
    pub width: u32,
}

/// Windows start at a multiple of four dimensions (a set computed at once).
///
/// The camera ray's window (the pixel jitter, then what its estimators draw until the next window), where every
/// pixel's sampler starts.
pub const CAMERA_WINDOW: Window = Window {
    first: 0,
    width: 32,
};
/// The order ≥ 3 term's window: one Sobol point per entry sample (k of n in a frame: point n × frame + k).
pub const ORDER3_WINDOW: Window = Window {
    first: 32,
    width: 16,
};
/// The indirect term's window.
pub const INDIRECT_WINDOW: Window = Window {
    first: 48,
    width: 32,
};

/// The indirect term's entry samples lit by the planes, one point per entry sample as in [`ORDER3_WINDOW`].
pub const PLANE_ENTRY_WINDOW: Window = Window {
    first: 80,
    width: 16,
};

/// Points per Sobol sequence (the crate's longest); point i of a pixel's window is point i mod 2¹⁶ of the
/// sequence scrambled for its pixel and block of 2¹⁶ points.
const SOBOL_POINTS: u64 = 1 << 16;

/// The draws of one pixel in one frame (or of a frame's own work, such as its light paths).
#[derive(Debug, Clone)]
pub struct Sampler {
    rng: Pcg64Mcg,
    sobol: Option<SobolPoint>,
}

#[derive(Debug, Clone)]
struct SobolPoint {
    /// The render's seed, the pixel and the frame.
    seed: u64,
    pixel: u64,
    frame: u64,
    /// The point's index in its sequence and the sequence's scramble.
    index: u32,
    scramble: u32,
    /// The next dimension drawn, and the end of the current window.
    dimension: u32,
    end: u32,
    /// The point's index shuffled by the scramble (bits reversed), shared by all its dimensions.
    shuffled_rev: u32,
    /// The point's coordinates in one set of four dimensions (computed four at once), as 32-bit fractions, and
    /// which set (`u32::MAX`: none yet).
    cached: [u32; 4],
    cached_set: u32,
}

impl SobolPoint {
    /// Point `point` of the pixel's sequences, from dimension `window.first`.
    fn enter(&mut self, window: Window, point: u64) {
        self.index = (point % SOBOL_POINTS) as u32;
        // One scramble per pixel and block of 2¹⁶ points.
        self.scramble =
            msnet_medium::stream_seed(self.seed ^ 0x50b0_1d5e, point / SOBOL_POINTS, self.pixel)
                as u32;
        self.dimension = window.first;
        self.end = window.first + window.width;
        self.shuffled_rev =
            owen_scramble_rev(self.index.reverse_bits(), hash(self.scramble ^ SHUFFLE_KEY));
        self.cached_set = u32::MAX;
    }

    /// The coordinate in the next dimension, a 32-bit fraction of 1.
    fn next(&mut self) -> u32 {
        let set = self.dimension / 4;
        if set != self.cached_set {
            let sobol = sobol_int4_rev(self.shuffled_rev, set);
            // One nested uniform scramble per dimension, keyed by the point's scramble and the dimension.
            let base = self.scramble.wrapping_mul(DIMENSION_KEY) ^ (4 * set);
            let keys = Int4::from([base, base ^ 1, base ^ 2, base ^ 3]);
            self.cached = owen_scramble_int4_rev(sobol, hash_int4(keys))
                .reverse_bits()
                .into();
            self.cached_set = set;
        }
        let u = self.cached[(self.dimension % 4) as usize];
        self.dimension += 1;
        u
    }
}

impl Sampler {
    /// The sampler of `pixel` in `frame` for the render's `seed` (`pixel` = `usize::MAX`: the frame's own draws,
    /// always independent), in the camera's window.
    pub fn for_pixel(sequence: Sequence, seed: u64, frame: usize, pixel: usize) -> Self {
        let rng =
            Pcg64Mcg::seed_from_u64(msnet_medium::stream_seed(seed, frame as u64, pixel as u64));
        let sobol = (sequence == Sequence::Sobol && pixel != usize::MAX).then(|| {
            let mut p = SobolPoint {
                seed,
                pixel: pixel as u64,
                frame: frame as u64,
                index: 0,
                scramble: 0,
                dimension: 0,
                end: 0,
                shuffled_rev: 0,
                cached: [0; 4],
                cached_set: u32::MAX,
            };
            p.enter(CAMERA_WINDOW, frame as u64);
            p
        });
        Sampler { rng, sobol }
    }

    /// Draw from `window` of the Sobol point for sample `sample` of `samples` in this frame (of an estimator that
    /// takes several per frame; 0 of 1 otherwise). A window must be entered at most once per sample and frame:
    /// the estimators enter theirs at the camera ray only, never on the rays they trace themselves.
    pub fn enter(&mut self, window: Window, sample: usize, samples: usize) {
        if let Some(p) = &mut self.sobol {
            p.enter(window, p.frame * samples as u64 + sample as u64);
        }
    }

    /// Leave the current window: the draws until the next window come from the PCG stream.
    pub fn leave(&mut self) {
        if let Some(p) = &mut self.sobol {
            p.dimension = p.end;
        }
    }
}

impl TryRng for Sampler {
    type Error = Infallible;

    #[inline]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok((self.try_next_u64()? >> 32) as u32)
    }

    #[inline]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        let bits = self.rng.try_next_u64()?;
        match &mut self.sobol {
            // The coordinate's 32 bits on top, uniform PCG bits below.
            Some(p) if p.dimension < p.end => Ok((u64::from(p.next()) << 32) | (bits >> 32)),
            _ => Ok(bits),
        }
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for chunk in dst.chunks_mut(8) {
            let bytes = self.try_next_u64()?.to_le_bytes();
            chunk.copy_from_slice(&bytes[..chunk.len()]);
        }
        Ok(())
    }
}

impl SeedableRng for Sampler {
    type Seed = <Pcg64Mcg as SeedableRng>::Seed;

    fn from_seed(seed: Self::Seed) -> Self {
        Sampler {
            rng: Pcg64Mcg::from_seed(seed),
            sobol: None,
        }
    }

    /// The independent sampler whose draws are `Pcg64Mcg::seed_from_u64(state)`'s.
    fn seed_from_u64(state: u64) -> Self {
        Sampler {
            rng: Pcg64Mcg::seed_from_u64(state),
            sobol: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, RngExt};

    /// Whether `values` (in [0, 1)) fall one to each of `values.len()` equal bins.
    fn one_per_bin(values: &[f64]) -> bool {
        let n = values.len();
        let mut seen = vec![false; n];
        for &u in values {
            let bin = (u * n as f64) as usize;
            if bin >= n || seen[bin] {
                return false;
            }
            seen[bin] = true;
        }
        true
    }

    #[test]
    fn independent_draws_are_the_pixels_pcg_streams() {
        let mut s = Sampler::for_pixel(Sequence::Independent, 7, 3, 11);
        let mut pcg = Pcg64Mcg::seed_from_u64(msnet_medium::stream_seed(7, 3, 11));
        for _ in 0..100 {
            assert_eq!(s.next_u64(), pcg.next_u64());
        }
        // The frame's own draws are independent whatever the sequence.
        let mut s = Sampler::for_pixel(Sequence::Sobol, 7, 3, usize::MAX);
        let mut pcg = Pcg64Mcg::seed_from_u64(msnet_medium::stream_seed(7, 3, u64::MAX));
        assert_eq!(s.next_u64(), pcg.next_u64());
    }

    /// Over a pixel's first 1 024 frames, each dimension of the camera's window takes one value in each
    /// 1/1 024 of [0, 1), and the first two dimensions one point in each cell of a 32 × 32 grid (the Sobol
    /// sequence's (0, 2) net, which Owen scrambling keeps); independent draws do not.
    #[test]
    fn a_pixels_frames_fill_each_dimension_and_the_first_pair_evenly() {
        let frames = 1024;
        let draws = |sequence| -> Vec<Vec<f64>> {
            (0..frames)
                .map(|f| {
                    let mut s = Sampler::for_pixel(sequence, 5, f, 17);
                    (0..CAMERA_WINDOW.width)
                        .map(|_| s.random::<f64>())
                        .collect()
                })
                .collect()
        };
        let sobol = draws(Sequence::Sobol);
        for d in 0..CAMERA_WINDOW.width as usize {
            let column: Vec<f64> = sobol.iter().map(|p| p[d]).collect();
            assert!(one_per_bin(&column), "dimension {d}");
        }
        let cells: Vec<f64> = sobol
            .iter()
            .map(|p| ((p[0] * 32.0).floor() * 32.0 + (p[1] * 32.0).floor()) / 1024.0)
            .collect();
        assert!(one_per_bin(&cells), "the first two dimensions");
        let independent = draws(Sequence::Independent);
        let column: Vec<f64> = independent.iter().map(|p| p[0]).collect();
        assert!(!one_per_bin(&column));
    }

    /// An estimator's window: sample k of n in frame f is point n f + k, so the frames' samples together fill
    /// each of its dimensions evenly, whatever was drawn before the window; after `leave` the draws are not
    /// the window's.
    #[test]
    fn a_window_lines_its_samples_up_across_frames() {
        let (frames, samples) = (256, 4);
        let mut first = Vec::new();
        let mut after = Vec::new();
        for f in 0..frames {
            let mut s = Sampler::for_pixel(Sequence::Sobol, 5, f, 3);
            // A frame-dependent number of draws before the window.
            for _ in 0..(f % 7) {
                s.random::<f64>();
            }
            for k in 0..samples {
                s.enter(ORDER3_WINDOW, k, samples);
                first.push(s.random::<f64>());
            }
            s.leave();
            after.push(s.random::<f64>());
        }
        assert!(one_per_bin(&first));
        // 256 draws from the PCG stream: in 256 bins, about 256 (1 − 1/e) ≈ 162 are filled.
        let mut bins = [false; 256];
        after.iter().for_each(|u| bins[(u * 256.0) as usize] = true);
        let filled = bins.iter().filter(|&&b| b).count();
        assert!((130..200).contains(&filled), "{filled} bins");
    }

    /// Past 2¹⁶ points a window goes on in a sequence with another scramble: its draws stay in [0, 1).
    #[test]
    fn points_past_the_sequences_length_take_a_new_scramble() {
        let mut a = Sampler::for_pixel(Sequence::Sobol, 1, 5, 2);
        let mut b = Sampler::for_pixel(Sequence::Sobol, 1, 5 + (1 << 16), 2);
        let (u, v) = (a.random::<f64>(), b.random::<f64>());
        assert!((0.0..1.0).contains(&u) && (0.0..1.0).contains(&v));
        assert_ne!(u, v);
    }
}
