//! The networks: `4 → h₁ → h₂ → 1`, tanh hidden layers, linear output, log-domain standardised target.
//!
//! **Parameter order** of one channel (541 floats for h₁ = h₂ = 20): `W1` (h₁ × 4, row-major: `W1[j][i]` from input
//! i to hidden unit j), `b1` (h₁), `W2` (h₂ × h₁, row-major), `b2` (h₂), `W3` (h₂), `b3` (1). Channels follow one
//! another, R, G, B.
//!
//! **Normalisation.** Input i is mapped (after an optional [`InputWarp`] of ρ and z) linearly from [min_i, max_i]
//! to [−1, 1]; the network's output y gives
//! `J = exp(shift + scale · y)`.

use crate::tanh::{fast_exp, fast_tanh};

/// Layer widths of one channel's network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Architecture {
    pub hidden1: usize,
    pub hidden2: usize,
}

/// Number of inputs: (ρ, z, θ, φ).
pub const INPUTS: usize = 4;

/// The paper's network: 4 → 20 → 20 → 1.
pub const PAPER_ARCHITECTURE: Architecture = Architecture {
    hidden1: 20,
    hidden2: 20,
};

impl Architecture {
    /// Parameters of one channel: (4 + 1) h₁ + (h₁ + 1) h₂ + h₂ + 1.
    pub fn parameter_count(&self) -> usize {
        (INPUTS + 1) * self.hidden1 + (self.hidden1 + 1) * self.hidden2 + self.hidden2 + 1
    }
}

/// How the spatial inputs (ρ, z) are warped before the linear map to [−1, 1]; θ and φ are always linear.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputWarp {
    /// x itself (DESIGN.md §4's plain linear map).
    Linear,
    /// sign(x) √(|x| / max(|min|, |max|)): spreads the cells near the source, where J varies fastest, over the
    /// input range (the default grids are quadratic in the same way).
    SignedSqrt,
}

impl InputWarp {
    pub fn code(self) -> u8 {
        match self {
            InputWarp::Linear => 0,
            InputWarp::SignedSqrt => 1,
        }
    }

    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(InputWarp::Linear),
            1 => Some(InputWarp::SignedSqrt),
            _ => None,
        }
    }
}

/// How one channel's inputs and output are scaled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalization {
    pub warp: InputWarp,
    pub input_min: [f32; INPUTS],
    pub input_max: [f32; INPUTS],
    pub output_shift: f32,
    pub output_scale: f32,
}

impl Normalization {
    /// Whether the networks' table covered (ρ, z): outside it the renderer takes J = 0, as for the table
    /// (`msnet_table::grid::covers`); a network extrapolates there and its value means nothing.
    #[inline]
    pub fn covers(&self, rho: f32, z: f32) -> bool {
        msnet_table::grid::covers(
            rho,
            z,
            self.input_max[0],
            self.input_min[1],
            self.input_max[1],
        )
    }

    /// Map a raw input to [−1, 1], in f64 (the trainer's precision; the kernels use the f32 `kernel_map`).
    #[inline]
    pub fn input_f64(&self, i: usize, x: f64) -> f64 {
        let (a, b, inv_scale) = self.affine(i);
        a * warp(x, inv_scale) + b
    }

    /// Input i as `a · w(x) + b` with `w(x) = x` (inv_scale = 0) or `sign(x) √(|x| · inv_scale)`: the one
    /// definition of the input map, for the trainer (f64) and the kernels (f32).
    fn affine(&self, i: usize) -> (f64, f64, f64) {
        let (lo, hi) = (self.input_min[i] as f64, self.input_max[i] as f64);
        let inv = if self.warp == InputWarp::SignedSqrt && i < 2 {
            1.0 / lo.abs().max(hi.abs())
        } else {
            0.0
        };
        let (wl, wh) = (warp(lo, inv), warp(hi, inv));
        let a = 2.0 / (wh - wl);
        (a, -1.0 - wl * a, inv)
    }

    /// The first input whose map to [−1, 1] is not finite in float32 (a range so narrow, or so wide, that its
    /// coefficients overflow), if any.
    pub fn non_finite_input_map(&self) -> Option<usize> {
        let m = self.kernel_map();
        (0..INPUTS).find(|&i| {
            !(m.a[i].is_finite()
                && m.b[i].is_finite()
                && m.inv_scale[i].is_finite()
                && self.input_f64(i, self.input_min[i] as f64).is_finite())
        })
    }

    /// The input map as f32 coefficients for the evaluation kernels.
    fn kernel_map(&self) -> KernelMap {
        let mut m = KernelMap {
            a: [0.0; INPUTS],
            b: [0.0; INPUTS],
            inv_scale: [0.0; INPUTS],
        };
        for i in 0..INPUTS {
            let (a, b, inv) = self.affine(i);
            m.a[i] = a as f32;
            m.b[i] = b as f32;
            m.inv_scale[i] = inv as f32;
        }
        m
    }
}

/// The spatial warp of [`InputWarp::SignedSqrt`], `sign(x) √(|x| · inv_scale)`; the identity for inv_scale = 0.
#[inline]
fn warp(x: f64, inv_scale: f64) -> f64 {
    if inv_scale != 0.0 {
        (x.abs() * inv_scale).sqrt().copysign(x)
    } else {
        x
    }
}

/// [`Normalization`]'s input map, precomputed in f32 (see [`Normalization::kernel_map`]).
#[derive(Debug, Clone, Copy)]
struct KernelMap {
    a: [f32; INPUTS],
    b: [f32; INPUTS],
    /// 0 for a linear input.
    inv_scale: [f32; INPUTS],
}

impl KernelMap {
    #[inline(always)]
    fn apply(&self, i: usize, x: f32) -> f32 {
        let w = if self.inv_scale[i] != 0.0 {
            (x.abs() * self.inv_scale[i]).sqrt().copysign(x)
        } else {
            x
        };
        self.a[i] * w + self.b[i]
    }
}

/// One channel's network.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelNet {
    pub arch: Architecture,
    pub norm: Normalization,
    /// In the documented order; `arch.parameter_count()` floats.
    pub params: Vec<f32>,
}

/// Views of a parameter vector by layer.
#[derive(Debug)]
pub struct Layers<'a, T> {
    pub w1: &'a [T],
    pub b1: &'a [T],
    pub w2: &'a [T],
    pub b2: &'a [T],
    pub w3: &'a [T],
    pub b3: T,
}

/// Split a parameter vector into its layers (also used by the trainer, in f64).
pub fn layers<T: Copy>(arch: Architecture, p: &[T]) -> Layers<'_, T> {
    let (h1, h2) = (arch.hidden1, arch.hidden2);
    let (w1, rest) = p.split_at(INPUTS * h1);
    let (b1, rest) = rest.split_at(h1);
    let (w2, rest) = rest.split_at(h1 * h2);
    let (b2, rest) = rest.split_at(h2);
    let (w3, rest) = rest.split_at(h2);
    Layers {
        w1,
        b1,
        w2,
        b2,
        w3,
        b3: rest[0],
    }
}

/// Lanes evaluated together by the batch kernel.
pub const LANES: usize = 8;

impl ChannelNet {
    /// A network with deterministic pseudo-random parameters, uniform in [−amplitude, amplitude) (a 32-bit LCG
    /// started at `seed`): for benchmarks and tests that need a network without training one.
    pub fn pseudo_random(
        arch: Architecture,
        norm: Normalization,
        amplitude: f32,
        seed: u32,
    ) -> Self {
        let mut state = seed;
        let params = (0..arch.parameter_count())
            .map(|_| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                amplitude * ((state >> 8) as f32 / (1u32 << 23) as f32 - 1.0)
            })
            .collect();
        Self { arch, norm, params }
    }

    /// The standardised network output y for already-normalised inputs (one query).
    #[allow(clippy::needless_range_loop)] // j indexes a weight row and the hidden unit together
    pub fn forward_normalized(&self, x: [f32; INPUTS]) -> f32 {
        let l = layers(self.arch, &self.params);
        let mut h1 = [0.0_f32; crate::format::MAX_HIDDEN];
        for j in 0..self.arch.hidden1 {
            let w = &l.w1[j * INPUTS..(j + 1) * INPUTS];
            h1[j] = fast_tanh(l.b1[j] + w[0] * x[0] + w[1] * x[1] + w[2] * x[2] + w[3] * x[3]);
        }
        let mut y = l.b3;
        for k in 0..self.arch.hidden2 {
            let w = &l.w2[k * self.arch.hidden1..(k + 1) * self.arch.hidden1];
            let mut a = l.b2[k];
            for j in 0..self.arch.hidden1 {
                a += w[j] * h1[j];
            }
            y += l.w3[k] * fast_tanh(a);
        }
        y
    }

    /// J at raw coordinates (ρ, z, θ, φ). The same arithmetic as [`ChannelNet::eval_batch`] (f32 input map,
    /// [`fast_exp`]), so the two agree to rounding.
    pub fn eval(&self, x: [f32; INPUTS]) -> f32 {
        let map = self.norm.kernel_map();
        let n = std::array::from_fn(|i| map.apply(i, x[i]));
        fast_exp(self.norm.output_shift + self.norm.output_scale * self.forward_normalized(n))
    }

    /// J for a batch in structure-of-arrays form: `inputs[i][q]` is input i of query q; results go to `out[q]`.
    pub fn eval_batch(&self, inputs: [&[f32]; INPUTS], out: &mut [f32]) {
        let n = out.len();
        assert!(
            inputs.iter().all(|s| s.len() == n),
            "every input slice must have one value per query"
        );
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports the features the function is compiled for (checked just above).
                unsafe { self.eval_batch_avx2(inputs, out) };
                return;
            }
        }
        self.eval_batch_portable(inputs, out);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn eval_batch_avx2(&self, inputs: [&[f32]; INPUTS], out: &mut [f32]) {
        self.eval_batch_portable(inputs, out);
    }

    #[inline(always)]
    fn eval_batch_portable(&self, inputs: [&[f32]; INPUTS], out: &mut [f32]) {
        let n = out.len();
        let map = self.norm.kernel_map();
        let (shift, scale) = (self.norm.output_shift, self.norm.output_scale);
        let mut start = 0;
        while start < n {
            let len = LANES.min(n - start);
            let mut x = [[0.0_f32; LANES]; INPUTS];
            for (i, xi) in x.iter_mut().enumerate() {
                if len == LANES {
                    let src: &[f32; LANES] = inputs[i][start..start + LANES]
                        .try_into()
                        .expect("a full lane group");
                    for lane in 0..LANES {
                        xi[lane] = map.apply(i, src[lane]);
                    }
                } else {
                    for lane in 0..len {
                        xi[lane] = map.apply(i, inputs[i][start + lane]);
                    }
                }
            }
            let y = self.forward_lanes(&x);
            let mut j = [0.0_f32; LANES];
            for lane in 0..LANES {
                j[lane] = fast_exp(shift + scale * y[lane]);
            }
            out[start..start + len].copy_from_slice(&j[..len]);
            start += len;
        }
    }

    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // lane loops over fixed arrays: the form the compiler vectorises
    fn forward_lanes(&self, x: &[[f32; LANES]; INPUTS]) -> [f32; LANES] {
        let l = layers(self.arch, &self.params);
        let (h1n, h2n) = (self.arch.hidden1, self.arch.hidden2);
        let mut h1 = [[0.0_f32; LANES]; crate::format::MAX_HIDDEN];
        for j in 0..h1n {
            let w = &l.w1[j * INPUTS..(j + 1) * INPUTS];
            let mut a = [l.b1[j]; LANES];
            for i in 0..INPUTS {
                for lane in 0..LANES {
                    a[lane] += w[i] * x[i][lane];
                }
            }
            for lane in 0..LANES {
                h1[j][lane] = fast_tanh(a[lane]);
            }
        }
        // The second layer several units at a time: one accumulator per unit, so that independent FMA chains
        // run side by side instead of one chain of `hidden1` dependent FMAs per unit (latency-bound). Each unit
        // still sums its terms in the same order, and y adds the units in order: the same result to the bit.
        let mut y = [l.b3; LANES];
        let mut k0 = 0;
        while k0 + 8 <= h2n {
            second_layer_units::<8>(&l, &h1, h1n, k0, &mut y);
            k0 += 8;
        }
        if k0 + 4 <= h2n {
            second_layer_units::<4>(&l, &h1, h1n, k0, &mut y);
            k0 += 4;
        }
        while k0 < h2n {
            second_layer_units::<1>(&l, &h1, h1n, k0, &mut y);
            k0 += 1;
        }
        y
    }
}

/// Second-layer units k0 .. k0 + U for a lane group: their pre-activations from the first layer's outputs `h1`
/// (U independent accumulators), then `y += w3[k] tanh(a_k)` in unit order.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane loops over fixed arrays: the form the compiler vectorises
fn second_layer_units<const U: usize>(
    l: &Layers<'_, f32>,
    h1: &[[f32; LANES]],
    h1n: usize,
    k0: usize,
    y: &mut [f32; LANES],
) {
    let mut acc = [[0.0_f32; LANES]; U];
    for u in 0..U {
        acc[u] = [l.b2[k0 + u]; LANES];
    }
    for j in 0..h1n {
        let hj = &h1[j];
        for u in 0..U {
            let w = l.w2[(k0 + u) * h1n + j];
            for lane in 0..LANES {
                acc[u][lane] += w * hj[lane];
            }
        }
    }
    for u in 0..U {
        for lane in 0..LANES {
            y[lane] += l.w3[k0 + u] * fast_tanh(acc[u][lane]);
        }
    }
}
