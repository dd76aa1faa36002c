//! Fast f32 tanh and exp for the network kernels, written with plain arithmetic (no table, no branch) so that
//! they vectorise.
//!
//! - [`fast_tanh`]: the odd rational minimax approximation used by Eigen (13/6 degree), accurate to 1e-6
//!   absolute and saturating at ±(1 − 1e-7) beyond the clamp.
//! - [`fast_exp`]: Cephes' `expf` (range reduction by ln 2 in two parts, degree-5 polynomial, 2ⁿ by building
//!   the exponent bits), accurate to 2e-7 relative on [−87, 88] and clamped outside it.
//!
//! Both accuracies are measured by the tests below.

use crate::lanes::Simd;

/// Beyond ±this, tanh(x) rounds to ±1 in f32.
const CLAMP: f32 = 7.998_811_7;

#[inline(always)]
pub fn fast_tanh(x: f32) -> f32 {
    fast_tanh_with(x)
}

/// [`fast_tanh`] on any of the kernels' number types (for [`crate::lanes::Simd`] types that fuse `a · b + c`,
/// rounded once per step).
#[inline(always)]
#[allow(clippy::excessive_precision)] // minimax coefficients, written as they were fitted
pub(crate) fn fast_tanh_with<T: Simd>(x: T) -> T {
    let c = T::splat;
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x.mul(x);
    let p = x2.madd(c(-2.760_768_5e-16), c(2.000_187_9e-13));
    let p = x2.madd(p, c(-8.604_672e-11));
    let p = x2.madd(p, c(5.122_297e-8));
    let p = x2.madd(p, c(1.485_722_4e-5));
    let p = x2.madd(p, c(6.372_619_3e-4));
    let p = x2.madd(p, c(4.893_524_6e-3));
    let p = x.mul(p);
    let q = x2.madd(c(1.198_258_4e-6), c(1.185_347e-4));
    let q = x2.madd(q, c(2.268_434_6e-3));
    let q = x2.madd(q, c(4.893_525e-3));
    p.div(q)
}

/// The largest and smallest arguments whose exp is a normal f32.
const EXP_HI: f32 = 88.376_26;
const EXP_LO: f32 = -87.336_55;

#[inline(always)]
pub fn fast_exp(x: f32) -> f32 {
    fast_exp_with(x)
}

/// [`fast_exp`] on any of the kernels' number types.
#[inline(always)]
#[allow(clippy::excessive_precision)] // minimax coefficients, written as they were fitted
pub(crate) fn fast_exp_with<T: Simd>(x: T) -> T {
    let c = T::splat;
    let x = x.clamp(EXP_LO, EXP_HI);
    let n = x.madd(c(std::f32::consts::LOG2_E), c(0.5)).floor();
    // x − n ln 2, with ln 2 split so that n · C1 is exact.
    let r = n.madd(c(-0.693_359_4), x);
    let r = n.madd(c(2.121_944_4e-4), r);
    let p = r.madd(c(1.987_569_1e-4), c(1.398_199_9e-3));
    let p = r.madd(p, c(8.333_452e-3));
    let p = r.madd(p, c(4.166_579_6e-2));
    let p = r.madd(p, c(1.666_666_5e-1));
    let p = r.madd(p, c(5.000_000_1e-1));
    let y = p.mul(r).madd(r, r).add(c(1.0));
    // n lies in [−126, 128]; split the scale 2ⁿ in two so that each exponent field stays valid (the products
    // by powers of two are exact).
    let half = n.mul(c(0.5)).floor();
    let rest = n.add(half.mul(c(-1.0)));
    y.mul(half.pow2i()).mul(rest.pow2i())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tanh_matches_std_tanh() {
        let mut worst = 0.0_f64;
        for i in -200_000..=200_000 {
            let x = i as f32 * 1e-4;
            let err = (fast_tanh(x) as f64 - (x as f64).tanh()).abs();
            worst = worst.max(err);
        }
        assert!(worst < 1e-6, "max abs error {worst}");
        // Saturated inputs give ±1 to the same accuracy, and never overshoot.
        assert!((fast_tanh(100.0) - 1.0).abs() < 1e-6 && fast_tanh(100.0) <= 1.0);
        assert!((fast_tanh(-1e30) + 1.0).abs() < 1e-6 && fast_tanh(-1e30) >= -1.0);
        assert_eq!(fast_tanh(0.0), 0.0);
    }

    #[test]
    fn exp_matches_std_exp() {
        let mut worst = 0.0_f64;
        for i in -873_000..=883_000 {
            let x = i as f32 * 1e-4;
            let exact = (x as f64).exp();
            worst = worst.max((fast_exp(x) as f64 - exact).abs() / exact);
        }
        assert!(worst < 2e-7, "max rel error {worst}");
        assert_eq!(fast_exp(0.0), 1.0);
        // Clamped, finite and positive far outside the range; NaN-free.
        for x in [-1e30_f32, -200.0, 200.0, 1e30, f32::MAX, f32::MIN] {
            let y = fast_exp(x);
            assert!(y.is_finite() && y > 0.0, "exp({x}) = {y}");
        }
    }
}
