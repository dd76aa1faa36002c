//! A fast f32 tanh: the odd rational minimax approximation used by Eigen (13/6 degree), accurate to 1e-6 absolute
//! (measured by the test below) and saturating at ±(1 − 1e-7) beyond the clamp. Written with plain arithmetic so that it vectorises.

/// Beyond ±this, tanh(x) rounds to ±1 in f32.
const CLAMP: f32 = 7.998_811_7;

#[inline(always)]
pub fn fast_tanh(x: f32) -> f32 {
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let p = x2 * -2.760_768_5e-16 + 2.000_187_9e-13;
    let p = x2 * p + -8.604_672e-11;
    let p = x2 * p + 5.122_297e-8;
    let p = x2 * p + 1.485_722_4e-5;
    let p = x2 * p + 6.372_619_3e-4;
    let p = x2 * p + 4.893_524_6e-3;
    let p = x * p;
    let q = x2 * 1.198_258_4e-6 + 1.185_347e-4;
    let q = x2 * q + 2.268_434_6e-3;
    let q = x2 * q + 4.893_525e-3;
    p / q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_std_tanh() {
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
}
