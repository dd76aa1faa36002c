//! Which cells each batch draws: a share ∝ measure × J² (the emphasis: the weight of a cell in the linear-domain
//! error), re-weighted on far tables by the network's current values, a share ∝ measure × J (the field's
//! energy) when asked, the rest uniformly; and [`Cumulative`], the sums the draws search.

use msnet_weights::network::{ChannelNet, INPUTS};

use crate::ChannelData;

/// Fraction of each batch drawn ∝ measure × J² instead of uniformly: 0.99. The renderer sees the linear error, and
/// sampling ∝ J² makes the log-domain loss that error to first order (J²·(δ ln J)² ≈ (δJ)²); the 1 % uniform draws keep
/// the dim cells' log fit bounded (validation MSE of ln J 0.6–0.7; 4–6 at 1.0, where the far cells go untrained).
/// Measured with `docs/measurements/network-seeds.sh` (thick sphere's table, 10 000 iterations, the order-3+ render
/// with the image model against the full table's, training seeds 1 / 2 / 3; decoded-table linear rel. L2 R / G / B):
/// 0.9 (the default before): 0.107 / 0.081 / 0.115, L2 4.0 / 3.0 / 4.2 % (seed 1); 0.97: 0.083 / 0.069;
/// **0.99: 0.070 / 0.072 / 0.060**, L2 3.4 / 3.0 / 3.6 %, 3.2 / 3.2 / 3.7 %, 3.0 / 3.1 / 3.3 %; 0.995: 0.087 / 0.072;
/// 1.0: 0.064 / 0.063 / 0.064. Weights ∝ J^p with p ≠ 2 are worse (seeds 1 / 2, 0.97 or 1.0): p = 1 0.22–0.37,
/// p = 3 0.19–0.25. The image model's J_real − J_image amplifies the networks' relative error about fivefold
/// (the same networks with the paper's infinite model are 0.015–0.026 from the table).
pub const DEFAULT_EMPHASIS: f64 = 0.99;
/// Iterations between re-weightings of the emphasised draws with the network's current values
/// ([`emphasis_weights`]) on far tables ([`crate::Regime::emphasis_refresh`], [`crate::far_regime`]): 1000.
/// Measured (`docs/measurements/lowfat.sh`, `docs/measurements/network-seeds.sh`,
/// 10 000 iterations, decoded-table linear rel. L2 R / G / B): lowfatmilk's default table (1030 mfp, fourth-root
/// warp), seeds 1 / 2, never 36.1 / 20.5 / 17.2 and 69.6 / 29.4 / 21.7 %, every 1000: 11.9 / 9.7 / 9.5 and
/// 17.2 / 10.8 / 10.4 % (square-root warp, seed 1: 43.0 / 47.4 / 33.8 → 16.7 / 16.3 / 13.3 %); whole milk's
/// table (thick sphere, seeds 1 / 2 / 3), never 3.4 / 3.0 / 3.6, 3.2 / 3.2 / 3.7, 3.0 / 3.1 / 3.3 % with the
/// order-3+ render 0.070 / 0.072 / 0.060 from the table's, every 1000: 3.4 / 2.9 / 3.5, 3.7 / 3.2 / 3.7,
/// 2.6 / 3.0 / 3.3 %, render 0.091 / 0.067 / 0.050: no gain beyond the seeds' spread, and seed 1 (the pipeline's)
/// worse (its gate render against the table 0.0907 → 0.1087, the networks' 16-s row 0.0337 → 0.0400), so near grids
/// keep the J² weights. Every 250 or 500 was
/// worse on lowfatmilk (seed 1, R 30 and 23 %: the draws chase the last errors). With the pair loss and
/// averaging, never refreshing gave lowfat milk's pipeline table the same order-3+ render against the table's
/// (seeds 1–6: 0.0251 / 0.0282 / 0.0268 / 0.0364 / 0.0274 / 0.0273, mean 0.0285, against 0.0287).
pub const EMPHASIS_REFRESH: usize = 1000;
/// Fraction of each batch drawn ∝ measure × J ([`crate::TrainConfig::energy`]) on the tables that are not far: 0
/// (the far ones, [`crate::far_regime`], take [`crate::FAR_ENERGY`]). The J² draws fit the bright cells next to the
/// source, which carry
/// the linear L2 error; the field's energy (measure × J) can lie far from them (lowfat milk), but on whole milk's
/// 60-mfp table it does not: there, seeds 1 / 2, none gives decoded-table L2 3.4 / 3.0 / 3.6 and
/// 3.2 / 3.2 / 3.7 %, energy L1 4.6 / 3.9 / 6.2 and 4.0 / 4.5 / 6.6 %; 0.3 gives L2 3.3 / 3.2 / 3.8 and
/// 2.6 / 3.4 / 3.6 %, energy L1 3.0 / 2.9 / 3.8 and 2.3 / 2.8 / 3.4 %, but its order-3+ render is farther from a
/// table of 400 000 photons (0.094 / 0.102 against 0.059 / 0.074, 64², 2048 frames), so the table figures alone
/// do not decide it here and near grids keep none.
pub const DEFAULT_ENERGY: f64 = 0.0;
/// The emphasised draws' weight of each training cell (in `data.train`'s order): measure × J² without a network,
/// measure × max(J, J_N)² with one. J² alone is the first-order weight of a cell in the linear-domain L2 error
/// (J² (δ ln J)² ≈ (δJ)²); it misses the cells where the network is far too bright (J_N ≫ J next to a forward
/// lobe's peak, where the linearisation fails and the cell's error is ≈ J_N²), which the brighter of the two
/// weighs as the linear error does. Where the network is close the weight is J²'s.
pub fn emphasis_weights(data: &ChannelData, net: Option<&ChannelNet>, power: i32) -> Vec<f64> {
    let mut weights: Vec<f64> = data
        .train
        .iter()
        .map(|&k| data.measure[k] * data.value[k].powi(power))
        .collect();
    let Some(net) = net else {
        return weights;
    };
    // The network over every usable cell in storage order (the rows are read one after the other, not in the
    // shuffled training order), then each training cell's weight from that. This is the renderer's f32 kernel
    // (the f64 training pass costs seconds per refresh on a 10⁷-cell table): its results are the same bits on
    // every CPU with fused multiply-add (AVX2 or AVX-512); without, they round differently by ~1e-7, which can
    // move a draw across a cell boundary there, so bit-identical weights across such CPUs are not promised.
    let (shift, scale) = (data.norm.output_shift as f64, data.norm.output_scale as f64);
    let mut j_net = vec![0.0f32; data.x.len()];
    let mut y = Vec::new();
    for (rows, out) in data.x.chunks(4096).zip(j_net.chunks_mut(4096)) {
        let x: [Vec<f32>; INPUTS] =
            std::array::from_fn(|i| rows.iter().map(|row| row[i] as f32).collect());
        y.resize(rows.len(), 0.0);
        net.forward_normalized_batch(x.each_ref().map(|c| c.as_slice()), &mut y);
        for (o, &y) in out.iter_mut().zip(&y) {
            *o = y;
        }
    }
    for (&k, w) in data.train.iter().zip(&mut weights) {
        let j = (shift + scale * j_net[k] as f64).exp();
        let brighter = data.measure[k] * j.powi(power);
        if brighter.is_finite() && brighter > *w {
            *w = brighter;
        }
    }
    weights
}

/// Running sums of cell weights, and the cell a uniform draw in [0, total) falls in: [`Cumulative::find`] is
/// `partition_point(|&c| c <= u)` on the sums (the same index, bit for bit), started from a guide table of
/// equal-width buckets of u instead of a binary search over millions of sums (one cache miss per step).
#[derive(Debug, Clone)]
pub struct Cumulative {
    sums: Vec<f64>,
    /// `guide[b]`: the first index whose sum exceeds b · total / buckets.
    guide: Vec<u32>,
    scale: f64,
}

impl Cumulative {
    pub fn new(weights: impl Iterator<Item = f64>) -> Self {
        let mut total = 0.0;
        let sums: Vec<f64> = weights
            .map(|w| {
                total += w;
                total
            })
            .collect();
        let buckets = sums.len().max(1);
        let scale = if total > 0.0 && total.is_finite() {
            buckets as f64 / total
        } else {
            0.0
        };
        let mut guide = Vec::with_capacity(buckets + 1);
        let mut i = 0;
        for b in 0..=buckets {
            let edge = b as f64 * (total / buckets as f64);
            while i < sums.len() && sums[i] <= edge {
                i += 1;
            }
            guide.push(i as u32);
        }
        Self { sums, guide, scale }
    }

    /// The sum of every weight.
    pub fn total(&self) -> f64 {
        self.sums.last().copied().unwrap_or(0.0)
    }

    /// Ask the cache for the guide entry [`Cumulative::find`] reads first for `u` (a batch's finds issue these for
    /// every draw, then [`Cumulative::prefetch_sums`], then the finds, so that their cache misses overlap instead
    /// of following one another).
    #[inline]
    pub fn prefetch_guide(&self, u: f64) {
        if let Some(g) = self.guide.get((u * self.scale) as usize) {
            prefetch(g);
        }
    }

    /// Ask the cache for the sums [`Cumulative::find`] compares `u` with (the guide entry is read here).
    #[inline]
    pub fn prefetch_sums(&self, u: f64) {
        let b = (u * self.scale) as usize;
        if b + 1 < self.guide.len() {
            let lo = (self.guide[b] as usize).saturating_sub(1);
            let hi = (self.guide[b + 1] as usize).min(self.sums.len().saturating_sub(1));
            if let (Some(lo), Some(hi)) = (self.sums.get(lo), self.sums.get(hi)) {
                prefetch(lo);
                prefetch(hi);
            }
        }
    }

    /// The first index whose running sum exceeds `u` (`sums.len()` if none).
    #[inline]
    pub fn find(&self, u: f64) -> usize {
        let below = |i: usize| self.sums[i] <= u;
        let b = (u * self.scale) as usize;
        if b + 1 < self.guide.len() {
            let (lo, hi) = (self.guide[b] as usize, self.guide[b + 1] as usize);
            // The bucket's edges are rounded: accept its range only where it provably holds the answer.
            let lo_ok = lo == 0 || below(lo - 1);
            let hi_ok = hi == self.sums.len() || !below(hi);
            if lo_ok && hi_ok {
                return lo + self.sums[lo..hi].partition_point(|&c| c <= u);
            }
        }
        self.sums.partition_point(|&c| c <= u)
    }
}

/// A hint to bring `value`'s cache line in (no effect on results; nothing on targets without the instruction).
#[inline(always)]
pub(crate) fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch never faults and changes no state a program can observe; the pointer is a valid reference.
    #[allow(unused_unsafe)]
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((value as *const T).cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    /// The guide table finds the binary search's index for every draw, including the bucket edges, zero
    /// weights (runs of equal sums) and weights spanning 30 orders of magnitude.
    #[test]
    fn cumulative_find_is_the_binary_search() {
        let mut rng = Pcg64Mcg::seed_from_u64(11);
        for n in [1, 2, 7, 1000, 50_000] {
            let weights: Vec<f64> = (0..n)
                .map(|i| match i % 5 {
                    0 => 0.0,
                    1 => 10f64.powf(rng.random_range(-30.0..0.0)),
                    _ => rng.random::<f64>(),
                })
                .collect();
            let c = Cumulative::new(weights.iter().copied());
            let total = c.total();
            let mut draws: Vec<f64> = (0..20_000).map(|_| rng.random::<f64>() * total).collect();
            draws.extend((0..=n).map(|b| b as f64 * (total / n as f64)));
            draws.extend(c.sums.iter().copied());
            draws.extend([0.0, total, f64::MIN_POSITIVE, total * (1.0 - f64::EPSILON)]);
            for u in draws {
                assert_eq!(
                    c.find(u),
                    c.sums.partition_point(|&s| s <= u),
                    "n {n}, u {u:e}"
                );
            }
        }
        assert_eq!(Cumulative::new(std::iter::empty()).find(0.0), 0);
        assert_eq!(Cumulative::new([0.0, 0.0].into_iter()).find(0.0), 2);
    }
}
