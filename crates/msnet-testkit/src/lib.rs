//! `msnet-testkit`: statistical helpers shared by the tests of every msnet crate. Dev-only: no stage depends on it.
//!
//! - [`chi2_sphere`]: Pearson χ² goodness of fit of a direction sampler against its density, after Mitsuba 3's
//!   `chi2.py`: histogram on (cos θ, φ) with an odd resolution, the density integrated per cell, cells with an
//!   expected count below 5 pooled, and a p-value from the regularised incomplete gamma function.
//! - [`sidak`]: the per-test significance that keeps a family of tests at an overall level.
//! - [`gauss_legendre_unit`]: Gauss–Legendre nodes and weights on [0, 1], for reference quadratures.
//! - [`worst_gradient_error`]: an analytic gradient against central differences of its loss.

use std::f64::consts::PI;

use glam::DVec3;

/// Outcome of a χ² test.
#[derive(Debug, Clone, Copy)]
pub struct Chi2Outcome {
    pub statistic: f64,
    pub dof: usize,
    pub p_value: f64,
}

/// Per-test significance for `n_tests` tests at overall level `alpha` (Šidák correction).
pub fn sidak(alpha: f64, n_tests: usize) -> f64 {
    1.0 - (1.0 - alpha).powf(1.0 / n_tests as f64)
}

/// χ² test of a sampler of unit vectors against `pdf` (per steradian), both in a frame where the reference
/// direction is +z. `sample(i)` returns the i-th sample.
pub fn chi2_sphere(
    n_samples: usize,
    res_cos: usize,
    res_phi: usize,
    mut sample: impl FnMut(usize) -> DVec3,
    pdf: impl Fn(DVec3) -> f64,
) -> Chi2Outcome {
    assert!(
        res_cos % 2 == 1 && res_phi % 2 == 1,
        "use an odd resolution so no cell edge sits on a symmetry plane"
    );
    let mut observed = vec![0.0_f64; res_cos * res_phi];
    for i in 0..n_samples {
        let w = sample(i);
        assert!(
            w.is_finite() && (w.length() - 1.0).abs() < 1e-6,
            "sample {i} is not a unit vector: {w}"
        );
        let cos_theta = w.z.clamp(-1.0, 1.0);
        let phi = w.y.atan2(w.x).rem_euclid(2.0 * PI);
        let ic = (((cos_theta + 1.0) * 0.5 * res_cos as f64) as usize).min(res_cos - 1);
        let ip = ((phi / (2.0 * PI) * res_phi as f64) as usize).min(res_phi - 1);
        observed[ic * res_phi + ip] += 1.0;
    }
    let dc = 2.0 / res_cos as f64;
    let dp = 2.0 * PI / res_phi as f64;
    let mut expected = vec![0.0_f64; res_cos * res_phi];
    for ic in 0..res_cos {
        for ip in 0..res_phi {
            let c0 = -1.0 + ic as f64 * dc;
            let p0 = ip as f64 * dp;
            let density = |c: f64, p: f64| {
                let s = (1.0 - c * c).max(0.0).sqrt();
                pdf(DVec3::new(s * p.cos(), s * p.sin(), c))
            };
            let integral = adaptive_simpson(
                &|c| adaptive_simpson(&|p| density(c, p), p0, p0 + dp, 1e-9, 8),
                c0,
                c0 + dc,
                1e-9,
                14,
            );
            expected[ic * res_phi + ip] = integral * n_samples as f64;
        }
    }
    chi2_from_counts(&observed, &expected)
}

/// Pearson χ² of observed against expected counts, pooling cells whose expected count is below 5.
pub fn chi2_from_counts(observed: &[f64], expected: &[f64]) -> Chi2Outcome {
    let mut order: Vec<usize> = (0..expected.len()).collect();
    order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let (mut pooled_obs, mut pooled_exp) = (0.0, 0.0);
    let mut statistic = 0.0;
    let mut cells = 0usize;
    for &i in &order {
        if expected[i] < 5.0 || pooled_exp > 0.0 && pooled_exp < 5.0 {
            pooled_obs += observed[i];
            pooled_exp += expected[i];
            continue;
        }
        statistic += (observed[i] - expected[i]).powi(2) / expected[i];
        cells += 1;
    }
    if pooled_exp > 0.0 {
        statistic += (pooled_obs - pooled_exp).powi(2) / pooled_exp;
        cells += 1;
    } else if pooled_obs > 0.0 {
        // Samples where the density says none can be: certain rejection.
        return Chi2Outcome {
            statistic: f64::INFINITY,
            dof: cells.max(1),
            p_value: 0.0,
        };
    }
    let dof = cells.saturating_sub(1).max(1);
    Chi2Outcome {
        statistic,
        dof,
        p_value: upper_incomplete_gamma(dof as f64 / 2.0, statistic / 2.0),
    }
}

fn adaptive_simpson(f: &dyn Fn(f64) -> f64, a: f64, b: f64, eps: f64, depth: u32) -> f64 {
    #[allow(clippy::too_many_arguments)] // the recursion carries the interval, its three values and the whole estimate
    fn step(
        f: &dyn Fn(f64) -> f64,
        a: f64,
        b: f64,
        fa: f64,
        fm: f64,
        fb: f64,
        whole: f64,
        eps: f64,
        depth: u32,
    ) -> f64 {
        let m = 0.5 * (a + b);
        let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
        let (flm, frm) = (f(lm), f(rm));
        let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
        let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
        if depth == 0 || (left + right - whole).abs() <= 15.0 * eps {
            return left + right + (left + right - whole) / 15.0;
        }
        step(f, a, m, fa, flm, fm, left, eps / 2.0, depth - 1)
            + step(f, m, b, fm, frm, fb, right, eps / 2.0, depth - 1)
    }
    let (fa, fm, fb) = (f(a), f(0.5 * (a + b)), f(b));
    let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
    step(f, a, b, fa, fm, fb, whole, eps, depth)
}

/// Regularised upper incomplete gamma Q(a, x) (Numerical Recipes: series below a + 1, continued fraction above).
pub fn upper_incomplete_gamma(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    if !x.is_finite() {
        return 0.0;
    }
    let ln_prefactor = -x + a * x.ln() - ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut term, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (1.0 - sum * ln_prefactor.exp()).clamp(0.0, 1.0)
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (ln_prefactor.exp() * h).clamp(0.0, 1.0)
    }
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, n = 9).
pub fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return (PI / (PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, &c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Gauss–Legendre nodes and weights on [0, 1] (Newton iteration on Pₙ from Tricomi's initial guesses): exact for
/// polynomials of degree up to 2n − 1.
pub fn gauss_legendre_unit(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let step = p1 / dp;
                x -= step;
                if step.abs() < 1e-16 {
                    break;
                }
            }
            (0.5 * (1.0 + x), 1.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// The worst relative error of an analytic gradient `analytic` of `loss` at `params` against central differences
/// of step `h`, per parameter |g − numeric| / max(|g|, |numeric|, 1e-3).
pub fn worst_gradient_error(
    params: &[f64],
    analytic: &[f64],
    h: f64,
    mut loss: impl FnMut(&[f64]) -> f64,
) -> f64 {
    let mut shifted = params.to_vec();
    let mut worst = 0.0_f64;
    for (p, &g) in analytic.iter().enumerate() {
        shifted[p] = params[p] + h;
        let plus = loss(&shifted);
        shifted[p] = params[p] - h;
        let minus = loss(&shifted);
        shifted[p] = params[p];
        let numeric = (plus - minus) / (2.0 * h);
        worst = worst.max((g - numeric).abs() / g.abs().max(numeric.abs()).max(1e-3));
    }
    worst
}

#[cfg(test)]
mod tests {

    #[test]
    fn gauss_legendre_is_exact_to_degree_2n_minus_1() {
        for n in [1, 2, 5, 16] {
            let rule = super::gauss_legendre_unit(n);
            for degree in 0..2 * n {
                let q: f64 = rule.iter().map(|(x, w)| w * x.powi(degree as i32)).sum();
                let exact = 1.0 / (degree + 1) as f64;
                assert!(
                    (q - exact).abs() < 1e-13,
                    "n = {n}, degree {degree}: {q} vs {exact}"
                );
            }
        }
    }

    use super::*;

    #[test]
    fn gamma_functions_match_known_values() {
        assert!((ln_gamma(5.0) - 24.0_f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - PI.sqrt().ln()).abs() < 1e-12);
        // Q(k/2, x/2) is the χ² survival function: for 2 dof it is e^{−x/2}.
        assert!((upper_incomplete_gamma(1.0, 3.0) - (-3.0_f64).exp()).abs() < 1e-12);
        // χ²(10 dof) critical value at p = 0.05 is 18.307.
        assert!((upper_incomplete_gamma(5.0, 18.307 / 2.0) - 0.05).abs() < 1e-4);
    }

    #[test]
    fn uniform_sampler_passes_and_a_biased_one_fails() {
        let mut state = 0x853c49e6748fea9b_u64;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let uniform = |bias: f64| {
            move |_| {
                let c: f64 = (1.0 - 2.0 * next()).clamp(-1.0, 1.0);
                let c = (c + bias * (1.0 - c * c)).clamp(-1.0, 1.0);
                let p = 2.0 * PI * next();
                let s = (1.0 - c * c).sqrt();
                DVec3::new(s * p.cos(), s * p.sin(), c)
            }
        };
        let ok = chi2_sphere(200_000, 11, 11, uniform(0.0), |_| 1.0 / (4.0 * PI));
        assert!(ok.p_value > 0.001, "{ok:?}");
        let bad = chi2_sphere(200_000, 11, 11, uniform(0.05), |_| 1.0 / (4.0 * PI));
        assert!(bad.p_value < 1e-6, "{bad:?}");
    }
}
