//! The multilayer perceptron in f64: forward, backward (hand-written backpropagation), Adam.
//!
//! Activations are stored unit-major (`h[j][s]` for unit j, sample s) so the inner loops run over the samples of a
//! batch and vectorise; the forward and backward passes are compiled for AVX-512F and AVX2 as well and picked at run
//! time, without fused multiply-adds, so the weights are the same bits on every CPU (training the default pipeline's
//! table: 17.5–21.3 s → 12.3–13.2 s wall on two cores; the 39 MB default table 19.3 → 16.4 s). The parameter order
//! is the one of `msnet_weights::network`. A sample-major backward pass (a sample's units side by side in vectors,
//! the sums of four rows at once, the same bits) was measured slower: one gradient of 256 samples
//! 142–179 µs against 126–137 µs for this one, three interleaved pairs; the forward pass alone took 64–70 µs of this
//! one's 126–150 µs.

use msnet_weights::network::{Architecture, INPUTS, layers};
use rand::RngExt;
use rand_pcg::Pcg64Mcg;

use crate::ChannelData;
use rayon::prelude::*;

/// `self.$body(args)` compiled for the widest vectors this CPU has (AVX-512F, AVX2, or the baseline), picked at run
/// time: the body is `#[inline(always)]`, so each wrapper below gets its own copy built with its target features.
/// The features add no fused multiply-add and Rust does not reassociate floating point, so every path gives the
/// same bits. (A closure passed to one generic wrapper is not compiled with the wrapper's features: measured, it
/// lost the whole gain.)
macro_rules! on_widest_vectors {
    ($self:ident . $body:ident ( $($arg:ident : $ty:ty),* $(,)? ) -> $ret:ty) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f")]
            unsafe fn avx512(m: &Mlp, $($arg: $ty),*) -> $ret {
                m.$body($($arg),*)
            }
            #[target_feature(enable = "avx2")]
            unsafe fn avx2(m: &Mlp, $($arg: $ty),*) -> $ret {
                m.$body($($arg),*)
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has AVX-512F (checked just above).
                return unsafe { avx512($self, $($arg),*) };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                return unsafe { avx2($self, $($arg),*) };
            }
        }
        $self.$body($($arg),*)
    }};
}

/// Samples per chunk of [`Mlp::loss_and_gradient_chunked`] (a fixed size, so that the sums do not depend on
/// the thread count).
pub const CHUNK: usize = 256;

/// The largest relative error of a pair's difference the pair loss counts ([`Mlp::pair_loss_and_gradient`]).
pub const PAIR_CLAMP: f64 = 2.0;

/// A network's parameters in f64 plus scratch space for a batch.
#[derive(Debug, Clone)]
pub struct Mlp {
    pub arch: Architecture,
    pub params: Vec<f64>,
}

impl Mlp {
    /// Glorot-uniform weights, zero biases.
    pub fn init(arch: Architecture, rng: &mut Pcg64Mcg) -> Self {
        let mut params = vec![0.0; arch.parameter_count()];
        let (h1, h2) = (arch.hidden1, arch.hidden2);
        let mut fill = |start: usize, fan_in: usize, fan_out: usize| {
            let limit = (6.0 / (fan_in + fan_out) as f64).sqrt();
            for p in &mut params[start..start + fan_in * fan_out] {
                *p = rng.random_range(-limit..limit);
            }
        };
        fill(0, INPUTS, h1);
        fill(INPUTS * h1 + h1, h1, h2);
        fill(INPUTS * h1 + h1 + h1 * h2 + h2, h2, 1);
        Self { arch, params }
    }

    /// Standardised outputs for a batch (`x[i][s]`).
    pub fn forward(&self, x: &[Vec<f64>; INPUTS]) -> Vec<f64> {
        self.forward_cached(x.each_ref().map(|c| c.as_slice()), x[0].len())
            .2
    }

    fn forward_cached(
        &self,
        x: [&[f64]; INPUTS],
        n: usize,
    ) -> (Vec<Vec<f64>>, Vec<Vec<f64>>, Vec<f64>) {
        on_widest_vectors!(self.forward_cached_body(x: [&[f64]; INPUTS], n: usize) -> (Vec<Vec<f64>>, Vec<Vec<f64>>, Vec<f64>))
    }

    #[inline(always)]
    fn forward_cached_body(
        &self,
        x: [&[f64]; INPUTS],
        n: usize,
    ) -> (Vec<Vec<f64>>, Vec<Vec<f64>>, Vec<f64>) {
        let l = layers(self.arch, &self.params);
        let (n1, n2) = (self.arch.hidden1, self.arch.hidden2);
        let mut a1 = vec![vec![0.0; n]; n1];
        for (j, a) in a1.iter_mut().enumerate() {
            a.fill(l.b1[j]);
            for (i, xi) in x.iter().enumerate().take(INPUTS) {
                let w = l.w1[j * INPUTS + i];
                for (av, &xv) in a.iter_mut().zip(&xi[..n]) {
                    *av += w * xv;
                }
            }
            a.iter_mut().for_each(|v| *v = tanh(*v));
        }
        let mut a2 = vec![vec![0.0; n]; n2];
        for (k, a) in a2.iter_mut().enumerate() {
            a.fill(l.b2[k]);
            for (j, h) in a1.iter().enumerate() {
                let w = l.w2[k * n1 + j];
                for (av, &hv) in a.iter_mut().zip(h) {
                    *av += w * hv;
                }
            }
            a.iter_mut().for_each(|v| *v = tanh(*v));
        }
        let mut y = vec![l.b3; n];
        for (k, h) in a2.iter().enumerate() {
            let w = l.w3[k];
            for (yv, &hv) in y.iter_mut().zip(h) {
                *yv += w * hv;
            }
        }
        (a1, a2, y)
    }

    /// Mean loss over a batch and its gradient with respect to every parameter (written to `grad`): the squared
    /// error (y − t)² of each sample where |y − t| ≤ `huber`, and 2 huber |y − t| − huber² beyond it (the Huber
    /// loss, whose gradient stops growing there). `f64::INFINITY` gives the mean squared error, the paper's loss.
    pub fn loss_and_gradient(
        &self,
        x: &[Vec<f64>; INPUTS],
        target: &[f64],
        huber: f64,
        grad: &mut [f64],
    ) -> f64 {
        let n = target.len();
        self.huber_loss_and_gradient(x.each_ref().map(|c| c.as_slice()), target, huber, n, grad)
            / n as f64
    }

    /// [`Mlp::loss_and_gradient`] with the batch cut into chunks of [`CHUNK`] samples evaluated in parallel
    /// and their gradients summed in chunk order: the same result for any number of threads.
    pub fn loss_and_gradient_chunked(
        &self,
        x: &[Vec<f64>; INPUTS],
        target: &[f64],
        huber: f64,
        grad: &mut [f64],
    ) -> f64 {
        let n = target.len();
        let parts: Vec<(f64, Vec<f64>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let r = c * CHUNK..((c + 1) * CHUNK).min(n);
                let mut g = vec![0.0; grad.len()];
                let xs = x.each_ref().map(|col| &col[r.clone()]);
                let e = self.huber_loss_and_gradient(xs, &target[r], huber, n, &mut g);
                (e, g)
            })
            .collect();
        grad.fill(0.0);
        let mut sum = 0.0;
        for (e, g) in parts {
            sum += e;
            for (a, b) in grad.iter_mut().zip(&g) {
                *a += b;
            }
        }
        sum / n as f64
    }

    /// Σ of the Huber loss of y − t ([`Mlp::loss_and_gradient`]) over `target` and its gradient divided by `n`
    /// (the whole batch's size), written to `grad`: the same body compiled for the widest vectors the CPU has
    /// (AVX-512F, AVX2, or the baseline), without fused multiply-adds or reassociation, so every CPU gives the
    /// same bits.
    fn huber_loss_and_gradient(
        &self,
        x: [&[f64]; INPUTS],
        target: &[f64],
        huber: f64,
        batch: usize,
        grad: &mut [f64],
    ) -> f64 {
        on_widest_vectors!(self.huber_loss_and_gradient_body(
            x: [&[f64]; INPUTS],
            target: &[f64],
            huber: f64,
            batch: usize,
            grad: &mut [f64]
        ) -> f64)
    }

    #[inline(always)]
    fn huber_loss_and_gradient_body(
        &self,
        x: [&[f64]; INPUTS],
        target: &[f64],
        huber: f64,
        batch: usize,
        grad: &mut [f64],
    ) -> f64 {
        let n = target.len();
        let (h1, h2, y) = self.forward_cached_body(x, n);
        // dL/dy for L = mean of (y − t)², linear beyond |y − t| = huber.
        let dy: Vec<f64> = y
            .iter()
            .zip(target)
            .map(|(y, t)| 2.0 * (y - t).max(-huber).min(huber) / batch as f64)
            .collect();
        let loss = y
            .iter()
            .zip(target)
            .map(|(y, t)| {
                let d = (y - t).abs();
                if d <= huber {
                    d * d
                } else {
                    2.0 * huber * d - huber * huber
                }
            })
            .sum::<f64>();
        self.backward_body(x, &h1, &h2, &dy, grad);
        loss
    }

    /// The gradient of a loss with respect to every parameter (written to `grad`), from its gradient `dy` with
    /// respect to the outputs of the samples `x` and their activations `h1`, `h2` from the forward pass.
    #[inline(always)]
    fn backward_body(
        &self,
        x: [&[f64]; INPUTS],
        h1: &[Vec<f64>],
        h2: &[Vec<f64>],
        dy: &[f64],
        grad: &mut [f64],
    ) {
        let n = dy.len();
        let l = layers(self.arch, &self.params);
        let (n1, n2) = (self.arch.hidden1, self.arch.hidden2);
        let (o_b1, o_w2) = (INPUTS * n1, INPUTS * n1 + n1);
        let (o_b2, o_w3) = (o_w2 + n1 * n2, o_w2 + n1 * n2 + n2);
        let o_b3 = o_w3 + n2;
        grad.fill(0.0);
        grad[o_b3] = dy.iter().sum();
        // Layer 3 and back through tanh of layer 2: dz2[k][s] = dy[s] w3[k] (1 − h2²).
        let h2_rows: Vec<&[f64]> = h2.iter().map(|h| &h[..n]).collect();
        dot_products(dy, &h2_rows, &mut grad[o_w3..o_w3 + n2]);
        let mut dz2 = vec![vec![0.0; n]; n2];
        for k in 0..n2 {
            let w = l.w3[k];
            for s in 0..n {
                dz2[k][s] = dy[s] * w * (1.0 - h2[k][s] * h2[k][s]);
            }
            grad[o_b2 + k] = dz2[k].iter().sum();
        }
        // Layer 2 weights, and back to layer 1: dz1[j][s] = Σ_k dz2[k][s] w2[k][j] (1 − h1²).
        let h1_rows: Vec<&[f64]> = h1.iter().map(|h| &h[..n]).collect();
        let mut dz1 = vec![vec![0.0; n]; n1];
        for k in 0..n2 {
            dot_products(
                &dz2[k],
                &h1_rows,
                &mut grad[o_w2 + k * n1..o_w2 + (k + 1) * n1],
            );
            for (j, row) in dz1.iter_mut().enumerate() {
                let w = l.w2[k * n1 + j];
                for (acc, &d) in row.iter_mut().zip(&dz2[k]) {
                    *acc += d * w;
                }
            }
        }
        let x_rows: [&[f64]; INPUTS] = x.map(|c| &c[..n]);
        for j in 0..n1 {
            for s in 0..n {
                dz1[j][s] *= 1.0 - h1[j][s] * h1[j][s];
            }
            grad[o_b1 + j] = dz1[j].iter().sum();
            dot_products(&dz1[j], &x_rows, &mut grad[j * INPUTS..(j + 1) * INPUTS]);
        }
    }

    /// The image-pair loss ([`crate::pairs`]) over `pairs` and its gradient (written to `grad`). With the
    /// networks' J = exp(μ + σ y) (`ln` = (μ, σ), the targets' standardisation) and ΔN = N(x) − N(x′), ΔT the
    /// table's: per pair the relative error r = (ΔN − ΔT) / D and the weight w = a D / mean(a D), a the pair's
    /// area over its density and D = max(ΔN, [`crate::pairs::DIFFERENCE_FLOOR`] N(x)); the loss is mean w r² / σ²
    /// (standardised units, as the ln-J loss, where an error r in J is r / σ in y). w r² = a (ΔN − ΔT)² / D, a
    /// pixel's squared error in units of the pair's light. D comes from the network, not the table, and is held
    /// fixed in the gradient: over the table's noise, a D the noisy ΔT set would pull ΔN to the harmonic mean of
    /// ΔT, below its mean (with D = max(ΔT, 0.05 T(x)) lowfat milk's networks rendered 0.7–2.3 % below the
    /// table, and weighting the pairs 4 × lowered them further). A pair with |r| above [`PAIR_CLAMP`] counts
    /// PAIR_CLAMP² and adds no gradient (the ln-J loss brings it back). `scales`, where given, are the D to use
    /// (the gradient check's frozen ones); the D used are left in `used`.
    pub fn pair_loss_and_gradient(
        &self,
        pairs: &crate::pairs::PairBatch,
        ln: (f64, f64),
        scales: Option<&[f64]>,
        used: &mut Vec<f64>,
        grad: &mut [f64],
    ) -> f64 {
        on_widest_vectors!(self.pair_loss_and_gradient_body(
            pairs: &crate::pairs::PairBatch,
            ln: (f64, f64),
            scales: Option<&[f64]>,
            used: &mut Vec<f64>,
            grad: &mut [f64]
        ) -> f64)
    }

    #[inline(always)]
    fn pair_loss_and_gradient_body(
        &self,
        pairs: &crate::pairs::PairBatch,
        (mu, sigma): (f64, f64),
        scales: Option<&[f64]>,
        used: &mut Vec<f64>,
        grad: &mut [f64],
    ) -> f64 {
        let p = pairs.len();
        let x = pairs.x.each_ref().map(|c| c.as_slice());
        let (h1, h2, y) = self.forward_cached_body(x, 2 * p);
        let j = |s: usize| (mu + sigma * y[s]).exp();
        // The networks' J at each receiver and its mirror point (0 off the grid).
        let nets: Vec<(f64, f64)> = (0..p)
            .map(|i| {
                (
                    j(i),
                    if pairs.mirror_inside[i] {
                        j(p + i)
                    } else {
                        0.0
                    },
                )
            })
            .collect();
        used.clear();
        used.extend(nets.iter().enumerate().map(|(i, &(na, nb))| match scales {
            Some(d) => d[i],
            None => crate::pairs::difference_scale(na, nb),
        }));
        let mean = (0..p).map(|i| pairs.area[i] * used[i]).sum::<f64>() / p.max(1) as f64;
        if p == 0 || !(mean > 0.0 && mean.is_finite()) {
            grad.fill(0.0);
            return 0.0;
        }
        let mut dy = vec![0.0; 2 * p];
        let mut loss = 0.0;
        for (i, &(na, nb)) in nets.iter().enumerate() {
            let d = used[i];
            let r = (na - nb - pairs.difference[i]) / d;
            let weight = pairs.area[i] * d / mean;
            if !(r.abs() <= PAIR_CLAMP) {
                loss += weight * PAIR_CLAMP * PAIR_CLAMP;
                continue;
            }
            loss += weight * r * r;
            let g = 2.0 * weight * r / (d * p as f64 * sigma);
            dy[i] = g * na;
            dy[p + i] = -g * nb;
        }
        self.backward_body(x, &h1, &h2, &dy, grad);
        loss / (p as f64 * sigma * sigma)
    }

    /// Mean squared error (standardised units) over some cells of a channel's data.
    pub fn mean_squared_error(&self, data: &ChannelData, cells: &[usize]) -> f64 {
        if cells.is_empty() {
            return 0.0;
        }
        let mut total = 0.0;
        for chunk in cells.chunks(4096) {
            let x: [Vec<f64>; INPUTS] =
                std::array::from_fn(|i| chunk.iter().map(|&k| data.x[k][i]).collect());
            let y = self.forward(&x);
            total += y
                .iter()
                .zip(chunk)
                .map(|(y, &k)| (y - data.y[k]).powi(2))
                .sum::<f64>();
        }
        total / cells.len() as f64
    }
}

/// `out[r] = Σ_s v[s] · rows[r][s]` for every row, each sum in the order of s from −0.0 (the same bits as
/// `v.iter().zip(row).map(|(a, b)| a * b).sum::<f64>()`), four rows at a time: the four sums are independent
/// chains of additions, which the CPU runs side by side where one sum alone waits on each addition's latency (the
/// gradient's 540 dot products were most of training).
#[inline(always)]
fn dot_products(v: &[f64], rows: &[&[f64]], out: &mut [f64]) {
    let n = v.len();
    let mut blocks = rows.chunks_exact(4);
    let mut r = 0;
    for block in &mut blocks {
        let (a, b, c, d) = (
            &block[0][..n],
            &block[1][..n],
            &block[2][..n],
            &block[3][..n],
        );
        let mut sums = [-0.0f64; 4];
        for s in 0..n {
            let x = v[s];
            sums[0] += x * a[s];
            sums[1] += x * b[s];
            sums[2] += x * c[s];
            sums[3] += x * d[s];
        }
        out[r..r + 4].copy_from_slice(&sums);
        r += 4;
    }
    for row in blocks.remainder() {
        out[r] = v.iter().zip(&row[..n]).map(|(a, b)| a * b).sum();
        r += 1;
    }
}

/// tanh in f64 without a branch or a libm call, so that the layers' loops vectorise: Cephes' `tanh` (a rational
/// function below |x| = 0.625, `1 − 2 / (e^{2|x|} + 1)` above, with Cephes' `exp`), both arms computed and one
/// selected. Within a few ulp of `f64::tanh` (measured by the test below); libm's tanh was 40 % of training.
#[inline(always)]
#[allow(clippy::excessive_precision)] // Cephes' coefficients as published
pub fn tanh(x: f64) -> f64 {
    let a = x.abs();
    // Small |x|: x + x³ P(x²) / Q(x²).
    let s = x * x;
    let p = (-9.643_991_794_250_522_386_28e-1 * s - 9.928_772_310_019_185_865_64e1) * s
        - 1.614_687_684_417_084_479_52e3;
    let q = ((s + 1.128_116_784_916_329_314_02e2) * s + 2.235_488_390_601_004_485_83e3) * s
        + 4.844_063_053_251_254_860_48e3;
    let small = x + x * s * (p / q);
    // Large |x|: e^{2|x|} for 2|x| in [1.25, 40] (tanh(20) rounds to 1), by Cephes' exp.
    let t = 2.0 * a.clamp(0.625, 20.0);
    let n = (t * std::f64::consts::LOG2_E + 0.5) as i32 as f64; // t > 0: truncation is floor
    let r = t - n * 6.931_457_519_531_25e-1 - n * 1.428_606_820_309_417_232_12e-6;
    let rr = r * r;
    let px = r
        * ((1.261_771_930_748_105_908_78e-4 * rr + 3.029_944_077_074_419_613_00e-2) * rr
            + 9.999_999_999_999_999_999_10e-1);
    let qx = ((3.001_985_051_386_644_550_42e-6 * rr + 2.524_483_403_496_841_041_92e-3) * rr
        + 2.272_655_482_081_550_287_66e-1)
        * rr
        + 2.000_000_000_000_000_000_09;
    let e = (1.0 + 2.0 * px / (qx - px)) * f64::from_bits(((n as i64 + 1023) as u64) << 52);
    let large = (1.0 - 2.0 / (e + 1.0)).copysign(x);
    if a < 0.625 { small } else { large }
}

/// Adam (Kingma & Ba 2015) with β₁ = 0.9, β₂ = 0.999, ε = 10⁻⁸, bias-corrected.
#[derive(Debug, Clone)]
pub struct Adam {
    lr: f64,
    m: Vec<f64>,
    v: Vec<f64>,
    t: i32,
}

impl Adam {
    pub fn new(n: usize, lr: f64) -> Self {
        Self {
            lr,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// Change the learning rate (for a schedule).
    pub fn set_learning_rate(&mut self, lr: f64) {
        self.lr = lr;
    }

    pub fn step(&mut self, params: &mut [f64], grad: &[f64]) {
        const B1: f64 = 0.9;
        const B2: f64 = 0.999;
        self.t += 1;
        let (c1, c2) = (1.0 - B1.powi(self.t), 1.0 - B2.powi(self.t));
        for ((p, g), (m, v)) in params
            .iter_mut()
            .zip(grad)
            .zip(self.m.iter_mut().zip(self.v.iter_mut()))
        {
            *m = B1 * *m + (1.0 - B1) * g;
            *v = B2 * *v + (1.0 - B2) * g * g;
            *p -= self.lr * (*m / c1) / ((*v / c2).sqrt() + 1e-8);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Four rows at a time give each dot product the bits of the plain sequential sum, for any number of rows
    /// (a remainder after the blocks of four), values of mixed sign and size, and all-negative-zero products.
    #[test]
    fn dot_products_are_the_sequential_sums_to_the_bit() {
        let n = 257;
        let v: Vec<f64> = (0..n)
            .map(|s| ((s * 37 % 101) as f64 - 50.0) * 1.1e-3)
            .collect();
        for count in [0, 1, 3, 4, 5, 20] {
            let rows: Vec<Vec<f64>> = (0..count)
                .map(|r| {
                    (0..n)
                        .map(|s| {
                            ((s * 13 + r * 7) % 29) as f64 * 10f64.powi((s % 9) as i32 - 4) - 3.0
                        })
                        .collect()
                })
                .collect();
            let views: Vec<&[f64]> = rows.iter().map(|r| r.as_slice()).collect();
            let mut out = vec![f64::NAN; count];
            dot_products(&v, &views, &mut out);
            for (row, got) in rows.iter().zip(&out) {
                let plain: f64 = v.iter().zip(row).map(|(a, b)| a * b).sum();
                assert_eq!(got.to_bits(), plain.to_bits(), "{count} rows");
            }
        }
        let zeros = vec![-0.0; 8];
        let positive = vec![1.0; 8];
        let mut out = [f64::NAN; 5];
        dot_products(&zeros, &[positive.as_slice(); 5], &mut out);
        let plain: f64 = zeros.iter().zip(&positive).map(|(a, b)| a * b).sum();
        assert!(out.iter().all(|o| o.to_bits() == plain.to_bits()));
    }

    /// The loss, gradient and forward pass compiled for this CPU's widest vectors are the baseline body's to the
    /// bit (no fused multiply-add, no reassociation), so trained weights do not depend on the CPU.
    #[test]
    fn the_vectorised_passes_give_the_baseline_bits() {
        let arch = msnet_weights::network::PAPER_ARCHITECTURE;
        let mut rng = <Pcg64Mcg as rand::SeedableRng>::seed_from_u64(3);
        let mlp = Mlp::init(arch, &mut rng);
        let n = 301;
        let x: [Vec<f64>; INPUTS] =
            std::array::from_fn(|_| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect());
        let target: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        let cols = x.each_ref().map(|c| c.as_slice());
        let (mut g_fast, mut g_base) = (
            vec![0.0; arch.parameter_count()],
            vec![0.0; arch.parameter_count()],
        );
        let e_fast = mlp.huber_loss_and_gradient(cols, &target, 1.0, n, &mut g_fast);
        let e_base = mlp.huber_loss_and_gradient_body(cols, &target, 1.0, n, &mut g_base);
        assert_eq!(e_fast.to_bits(), e_base.to_bits());
        assert!(
            g_fast
                .iter()
                .zip(&g_base)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        let (y_fast, y_base) = (
            mlp.forward_cached(cols, n).2,
            mlp.forward_cached_body(cols, n).2,
        );
        assert!(
            y_fast
                .iter()
                .zip(&y_base)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
    }

    #[test]
    fn tanh_matches_libm() {
        let mut worst = 0.0_f64;
        for i in -400_000..=400_000 {
            let x = i as f64 * 6.1e-5 + 1e-9;
            let (a, b) = (super::tanh(x), x.tanh());
            worst = worst.max((a - b).abs() / b.abs().max(f64::MIN_POSITIVE));
        }
        println!("max rel. error against libm tanh: {worst:.2e}");
        assert!(worst < 1e-15, "{worst:e}");
        for x in [
            0.0,
            -0.0,
            1e-300,
            0.625,
            -0.625,
            19.9,
            20.0,
            1e3,
            -1e300,
            f64::MAX,
        ] {
            let (a, b) = (super::tanh(x), x.tanh());
            assert!(
                (a - b).abs() <= 4.0 * f64::EPSILON * b.abs(),
                "{x}: {a} vs {b}"
            );
        }
        assert!(super::tanh(f64::NAN).is_nan());
    }
}
