//! The networks: `4 → h₁ → h₂ → 1`, tanh hidden layers, linear output, log-domain standardised target.
//!
//! **Parameter order** of one channel (541 floats for h₁ = h₂ = 20): `W1` (h₁ × 4, row-major: `W1[j][i]` from input
//! i to hidden unit j), `b1` (h₁), `W2` (h₂ × h₁, row-major), `b2` (h₂), `W3` (h₂), `b3` (1). Channels follow one
//! another, R, G, B.
//!
//! **Normalisation.** Input i is mapped (after an optional [`InputWarp`] of ρ and z) linearly from [min_i, max_i]
//! to [−1, 1]; the network's output y gives
//! `J = exp(shift + scale · y)`.

use crate::format::MAX_HIDDEN;
use crate::lanes::{Lanes, Simd};
use crate::tanh::{fast_exp_with, fast_tanh_with};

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

/// How the spatial inputs (ρ, z) are warped before the linear map to [−1, 1] (each on its own, or both into polar
/// coordinates about the source); θ and φ are always linear.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputWarp {
    /// x itself (DESIGN.md §4's plain linear map).
    Linear,
    /// sign(x) √(|x| / max(|min|, |max|)): spreads the cells near the source, where J varies fastest, over the
    /// input range (the default grids are quadratic in the same way).
    SignedSqrt,
    /// sign(x) (|x| / max(|min|, |max|))^¼: the same for grids that reach hundreds of mfp, where the square root
    /// still leaves the first mean free paths (all of a forward-scattering medium's peak) in a sliver of the input
    /// range (`msnet-train --warp signed-fourth-root`; its measurements are in that flag's help).
    SignedFourthRoot,
    /// Polar coordinates about the source, the default: input 0 is (r / extent)^¼ of the distance r = √(ρ² + z²)
    /// (extent: the grid's farthest corner), input 1 is 2 s − 1 with s = sin(α/2) = √((1 − z/r) / 2) of the
    /// position's angle α to the beam (0 ahead of the source, 1 behind it, ½ at the source itself). The field is
    /// mostly a function of r (the diffusion asymptote e^(−κr)/r), which the first layer then sees as one input
    /// instead of building it from ρ and z, and s resolves a forward-scattering medium's lobe along the beam (s ≈ α/2
    /// near the axis, where the cosine would crowd it into a sliver next to 1) without a trigonometric function.
    /// Measured (the training otherwise 10 000 steps of 1024 on whole milk; decoded-table L2 R / G / B; order-3+ render with the
    /// image model): whole milk's 60-mfp table (the thick sphere's), seeds 1–5, against a converged 64×100×32×16
    /// table: 0.062 / 0.043 / 0.040 / 0.045 / 0.061 with L2 1.7–3.2 %, against 0.065 / 0.073 / 0.052 / 0.083 / 0.066
    /// and 3.0–4.5 % with [`InputWarp::SignedSqrt`] (the full table of the same photons: 0.038); lowfat milk's
    /// 210-mfp scene table (40 000 steps of 1024), seeds 1 / 2 / 3, against the full table: 0.132 / 0.127 / 0.110
    /// with L2 5.4 / 5.2 / 5.9 % (seed 1), against 0.151 / 0.194 / 0.204 and 9.2 / 6.3 / 6.8 % with
    /// [`InputWarp::SignedFourthRoot`]. (Whole milk with msnet-train's defaults since, 40 000 steps of 256:
    /// 0.041 / 0.035 / 0.031 / 0.046 / 0.049, `msnet_train::NEAR_ITERATIONS`.) With the cosine z / r as input 1
    /// whole milk was as good (0.047 / 0.053 / 0.038 / 0.040 / 0.044, L2 2.4–4.2 %) but lowfat milk's L2 22 / 20 /
    /// 16 %; with (r / extent)^½ whole milk did not gain (0.062 / 0.068 / 0.066).
    Polar,
}

impl InputWarp {
    /// The warp's name in text (msnet-train's `--warp` values, its inputs hash).
    pub fn name(self) -> &'static str {
        match self {
            InputWarp::Linear => "linear",
            InputWarp::SignedSqrt => "signed-sqrt",
            InputWarp::SignedFourthRoot => "signed-fourth-root",
            InputWarp::Polar => "polar",
        }
    }

    pub fn code(self) -> u8 {
        match self {
            InputWarp::Linear => 0,
            InputWarp::SignedSqrt => 1,
            InputWarp::SignedFourthRoot => 2,
            InputWarp::Polar => 3,
        }
    }

    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(InputWarp::Linear),
            1 => Some(InputWarp::SignedSqrt),
            2 => Some(InputWarp::SignedFourthRoot),
            3 => Some(InputWarp::Polar),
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

    /// Map a raw input to [−1, 1], in f64 (the trainer's precision; the kernels use the f32 `kernel_map`). With
    /// [`InputWarp::Polar`] inputs 0 and 1 are r and the half-angle term 2 s − 1 ([`Normalization::inputs_f64`] maps
    /// a point).
    #[inline]
    pub fn input_f64(&self, i: usize, x: f64) -> f64 {
        let (a, b, inv_scale) = self.affine(i);
        a * warp(x, inv_scale, self.fourth_root()) + b
    }

    /// A point's raw coordinates (ρ, z, θ, φ) mapped to the networks' inputs, in f64: each through
    /// [`Normalization::input_f64`], after (ρ, z) → (r, 2 sin(α/2) − 1) with [`InputWarp::Polar`].
    pub fn inputs_f64(&self, raw: [f64; INPUTS]) -> [f64; INPUTS] {
        let [a, b] = if self.is_polar() {
            polar_inputs(raw[0], raw[1])
        } else {
            [raw[0], raw[1]]
        };
        let x = [a, b, raw[2], raw[3]];
        std::array::from_fn(|i| self.input_f64(i, x[i]))
    }

    fn fourth_root(&self) -> bool {
        matches!(self.warp, InputWarp::SignedFourthRoot | InputWarp::Polar)
    }

    fn is_polar(&self) -> bool {
        self.warp == InputWarp::Polar
    }

    /// Input i as `a · w(x) + b` with `w(x) = x` (inv_scale = 0) or `sign(x) (|x| · inv_scale)^½` (or `^¼`): the
    /// one definition of the input map, for the trainer (f64) and the kernels (f32). Polar: r from 0 to the grid's
    /// farthest corner, and the half-angle term as it is (already in [−1, 1]).
    fn affine(&self, i: usize) -> (f64, f64, f64) {
        let (lo, hi) = (self.input_min[i] as f64, self.input_max[i] as f64);
        if self.is_polar() && i < 2 {
            if i == 1 {
                return (1.0, 0.0, 0.0);
            }
            let z_reach = (self.input_min[1] as f64)
                .abs()
                .max((self.input_max[1] as f64).abs());
            let extent = (lo.abs().max(hi.abs()).powi(2) + z_reach.powi(2)).sqrt();
            return (2.0, -1.0, 1.0 / extent);
        }
        let inv = if self.warp != InputWarp::Linear && i < 2 {
            1.0 / lo.abs().max(hi.abs())
        } else {
            0.0
        };
        let fourth = self.fourth_root();
        let (wl, wh) = (warp(lo, inv, fourth), warp(hi, inv, fourth));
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
            fourth_root: self.fourth_root(),
            polar: self.is_polar(),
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

/// (ρ, z) → (r, 2 sin(α/2) − 1) for [`InputWarp::Polar`] (0 at r = 0); the same arithmetic in f64 and (the kernels'
/// [`KernelMap::polar_inputs`]) f32.
#[inline]
fn polar_inputs(rho: f64, z: f64) -> [f64; 2] {
    let (r, half_angle) = polar_map!(rho, z);
    [r, half_angle]
}

/// (r, 2 sin(α/2) − 1) of (ρ, z), one text for both precisions (the literals take the operands' type): r − z is
/// written ρ² / (r + z) ahead of the source, without the cancellation next to the beam's axis (z ≈ r).
macro_rules! polar_map {
    ($rho:expr, $z:expr) => {{
        let (rho, z) = ($rho, $z);
        let r = (rho * rho + z * z).sqrt();
        let r_minus_z = if z > 0.0 { rho * rho / (r + z) } else { r - z };
        let half_angle_sine = if r > 0.0 {
            (r_minus_z / (2.0 * r)).sqrt()
        } else {
            0.5
        };
        (r, 2.0 * half_angle_sine - 1.0)
    }};
}
use polar_map;

/// The spatial warp of [`InputWarp::SignedSqrt`], `sign(x) √(|x| · inv_scale)`, or with `fourth_root` that of
/// [`InputWarp::SignedFourthRoot`] (the square root taken twice); the identity for inv_scale = 0.
#[inline]
fn warp(x: f64, inv_scale: f64, fourth_root: bool) -> f64 {
    if inv_scale != 0.0 {
        let r = (x.abs() * inv_scale).sqrt();
        if fourth_root { r.sqrt() } else { r }.copysign(x)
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
    /// [`InputWarp::SignedFourthRoot`] and [`InputWarp::Polar`]: the square root taken twice.
    fourth_root: bool,
    /// [`InputWarp::Polar`]: inputs 0 and 1 are r and 2 sin(α/2) − 1 of the raw (ρ, z).
    polar: bool,
}

impl KernelMap {
    #[inline(always)]
    fn apply(&self, i: usize, x: f32) -> f32 {
        let w = if self.inv_scale[i] != 0.0 {
            let r = (x.abs() * self.inv_scale[i]).sqrt();
            if self.fourth_root { r.sqrt() } else { r }.copysign(x)
        } else {
            x
        };
        self.a[i] * w + self.b[i]
    }

    /// Raw (ρ, z) → the polar inputs 0 and 1, as [`polar_inputs`] does in f64.
    #[inline(always)]
    fn polar_inputs(&self, rho: f32, z: f32) -> [f32; 2] {
        let (r, half_angle) = polar_map!(rho, z);
        [self.apply(0, r), half_angle]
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

pub use crate::lanes::LANES;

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

    /// The standardised network output y for already-normalised inputs (one query): the batch kernel with one
    /// query, so that it agrees with [`ChannelNet::forward_normalized_batch`] to the bit.
    pub fn forward_normalized(&self, x: [f32; INPUTS]) -> f32 {
        let mut y = [0.0_f32];
        self.forward_normalized_batch(x.each_ref().map(std::slice::from_ref), &mut y);
        y[0]
    }

    /// The standardised outputs y for a batch of already-normalised inputs (structure of arrays, as
    /// [`ChannelNet::eval_batch`]).
    pub fn forward_normalized_batch(&self, inputs: [&[f32]; INPUTS], out: &mut [f32]) {
        self.dispatch::<false>(inputs, out);
    }

    /// J at raw coordinates (ρ, z, θ, φ): the batch kernel with one query (the same arithmetic as
    /// [`ChannelNet::eval_batch`], to the bit).
    pub fn eval(&self, x: [f32; INPUTS]) -> f32 {
        let mut j = [0.0_f32];
        self.eval_batch(x.each_ref().map(std::slice::from_ref), &mut j);
        j[0]
    }

    /// J for a batch in structure-of-arrays form: `inputs[i][q]` is input i of query q; results go to `out[q]`.
    pub fn eval_batch(&self, inputs: [&[f32]; INPUTS], out: &mut [f32]) {
        self.dispatch::<true>(inputs, out);
    }

    /// The kernel for this CPU, detected at run time (the build targets baseline x86-64): with AVX-512F sixteen
    /// queries per register, with AVX2 and FMA eight, both with every `a · b + c` one fused multiply-add;
    /// otherwise eight lanes of plain arithmetic. A query's result does not depend on its group or lane, and the
    /// two fused kernels agree to the bit; the plain kernel rounds differently (by ~1e-7 relative). On one
    /// machine the result is always the same.
    fn dispatch<const RAW: bool>(&self, inputs: [&[f32]; INPUTS], out: &mut [f32]) {
        let n = out.len();
        assert!(
            inputs.iter().all(|s| s.len() == n),
            "every input slice must have one value per query"
        );
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports the feature the function is compiled for (checked just above).
                unsafe { self.batch_avx512::<RAW>(inputs, out) };
                return;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports the features the function is compiled for (checked just above).
                unsafe { self.batch_avx2_fma::<RAW>(inputs, out) };
                return;
            }
        }
        self.batch::<Lanes, RAW>(inputs, out);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    unsafe fn batch_avx512<const RAW: bool>(&self, inputs: [&[f32]; INPUTS], out: &mut [f32]) {
        self.batch::<crate::lanes::Avx512, RAW>(inputs, out);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn batch_avx2_fma<const RAW: bool>(&self, inputs: [&[f32]; INPUTS], out: &mut [f32]) {
        self.batch::<crate::lanes::Avx2, RAW>(inputs, out);
    }

    /// The batch loop, lane group by lane group. `RAW`: inputs are raw coordinates (apply the input map, return
    /// J); otherwise they are normalised and y is returned.
    #[inline(always)]
    fn batch<V: Simd, const RAW: bool>(&self, inputs: [&[f32]; INPUTS], out: &mut [f32]) {
        let (h1n, h2n) = (self.arch.hidden1, self.arch.hidden2);
        // The paper's widths as constants: the compiler unrolls the layers and drops the bounds checks.
        const P: Architecture = PAPER_ARCHITECTURE;
        if (h1n, h2n) == (P.hidden1, P.hidden2) {
            self.batch_widths::<V, RAW, { P.hidden1 }>(P.hidden1, P.hidden2, inputs, out);
        } else {
            self.batch_widths::<V, RAW, MAX_HIDDEN>(h1n, h2n, inputs, out);
        }
    }

    #[inline(always)]
    fn batch_widths<V: Simd, const RAW: bool, const CAP: usize>(
        &self,
        h1n: usize,
        h2n: usize,
        inputs: [&[f32]; INPUTS],
        out: &mut [f32],
    ) {
        let n = out.len();
        let arch = Architecture {
            hidden1: h1n,
            hidden2: h2n,
        };
        let l = layers(arch, &self.params);
        let map = self.norm.kernel_map();
        let (shift, scale) = (
            V::splat(self.norm.output_shift),
            V::splat(self.norm.output_scale),
        );
        let mut start = 0;
        while start < n {
            let len = V::N.min(n - start);
            // A group's inputs, mapped; the last, partial group is padded with zeros.
            let mut buf = [[0.0_f32; MAX_LANES]; INPUTS];
            for (i, b) in buf.iter_mut().enumerate() {
                let src = &inputs[i][start..start + len];
                if RAW && map.polar && i < 2 {
                    continue;
                }
                if RAW {
                    for (d, &v) in b.iter_mut().zip(src) {
                        *d = map.apply(i, v);
                    }
                } else {
                    b[..len].copy_from_slice(src);
                }
            }
            if RAW && map.polar {
                let (rho, z) = (
                    &inputs[0][start..start + len],
                    &inputs[1][start..start + len],
                );
                for (q, (&rho, &z)) in rho.iter().zip(z).enumerate() {
                    [buf[0][q], buf[1][q]] = map.polar_inputs(rho, z);
                }
            }
            let x = buf.each_ref().map(|b| V::load(b));
            let mut y = forward_group::<V, CAP>(&l, h1n, h2n, &x);
            if RAW {
                y = fast_exp_with(scale.madd(y, shift));
            }
            if len == V::N {
                y.store(&mut out[start..start + len]);
            } else {
                let mut tmp = [0.0_f32; MAX_LANES];
                y.store(&mut tmp);
                out[start..start + len].copy_from_slice(&tmp[..len]);
            }
            start += len;
        }
    }
}

/// The widest group any kernel uses.
const MAX_LANES: usize = 16;

/// One lane group through the network: y for `V::N` normalised queries. `CAP` ≥ h₁ sizes the first layer's
/// outputs.
#[inline(always)]
fn forward_group<V: Simd, const CAP: usize>(
    l: &Layers<'_, f32>,
    h1n: usize,
    h2n: usize,
    x: &[V; INPUTS],
) -> V {
    let mut h1 = [V::splat(0.0); CAP];
    for (j, h) in h1.iter_mut().enumerate().take(h1n) {
        let w = &l.w1[j * INPUTS..(j + 1) * INPUTS];
        let mut a = V::splat(l.b1[j]);
        for i in 0..INPUTS {
            a = V::splat(w[i]).madd(x[i], a);
        }
        *h = fast_tanh_with(a);
    }
    // The second layer several units at a time: one accumulator per unit, so that independent FMA chains run
    // side by side instead of one chain of `hidden1` dependent FMAs per unit (latency-bound). Each unit sums
    // its terms in order, and y adds the units in order, whatever the blocking.
    let h1 = &h1[..h1n];
    let mut y = V::splat(l.b3);
    let mut k0 = 0;
    while k0 + 8 <= h2n {
        second_layer_units::<V, 8>(l, h1, k0, &mut y);
        k0 += 8;
    }
    if k0 + 4 <= h2n {
        second_layer_units::<V, 4>(l, h1, k0, &mut y);
        k0 += 4;
    }
    while k0 < h2n {
        second_layer_units::<V, 1>(l, h1, k0, &mut y);
        k0 += 1;
    }
    y
}

/// Second-layer units k0 .. k0 + U for a lane group: their pre-activations from the first layer's outputs `h1`
/// (U independent accumulators), then `y += w3[k] tanh(a_k)` in unit order.
#[inline(always)]
fn second_layer_units<V: Simd, const U: usize>(
    l: &Layers<'_, f32>,
    h1: &[V],
    k0: usize,
    y: &mut V,
) {
    let h1n = h1.len();
    let w2 = &l.w2[k0 * h1n..(k0 + U) * h1n];
    let w3 = &l.w3[k0..k0 + U];
    let mut acc: [V; U] = std::array::from_fn(|u| V::splat(l.b2[k0 + u]));
    for (j, &hj) in h1.iter().enumerate() {
        for (u, a) in acc.iter_mut().enumerate() {
            *a = V::splat(w2[u * h1n + j]).madd(hj, *a);
        }
    }
    for (a, &w) in acc.into_iter().zip(w3) {
        *y = V::splat(w).madd(fast_tanh_with(a), *y);
    }
}

#[cfg(test)]
mod tests;
