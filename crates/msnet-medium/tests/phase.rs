//! Property and goodness-of-fit tests of the phase functions (pbrt-v4 media tests, Mitsuba chi2).

use std::f64::consts::PI;

use glam::DVec3;
use msnet_medium::{Frame, HenyeyGreenstein, sample_uniform_sphere};
use msnet_testkit::{chi2_sphere, sidak};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

const PROPERTY_GS: [f64; 7] = [-0.99, -0.5, 0.0, 0.3, 0.9, 0.99, 0.999];

/// ∫ f(cos θ) dω by composite Gauss–Legendre on cos θ, with panels packed toward cos θ = ±1 where the lobe of
/// a |g| → 1 phase function lives (panel edges at ±(1 − 2^{-k})).
fn integrate_over_sphere(f: impl Fn(f64) -> f64) -> f64 {
    const X: [f64; 4] = [
        -0.861_136_311_594_052_6,
        -0.339_981_043_584_856_3,
        0.339_981_043_584_856_3,
        0.861_136_311_594_052_6,
    ];
    const W: [f64; 4] = [
        0.347_854_845_137_453_9,
        0.652_145_154_862_546_1,
        0.652_145_154_862_546_1,
        0.347_854_845_137_453_9,
    ];
    let mut edges = vec![0.0];
    for k in 1..=40 {
        edges.push(1.0 - 0.5_f64.powi(k));
    }
    edges.push(1.0);
    let mut all: Vec<f64> = edges.iter().rev().map(|e| -e).collect();
    all.extend(edges.iter().skip(1));
    let mut sum = 0.0;
    for pair in all.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        for sub in 0..8 {
            let (sa, sb) = (
                a + (b - a) * sub as f64 / 8.0,
                a + (b - a) * (sub + 1) as f64 / 8.0,
            );
            for (x, w) in X.iter().zip(W) {
                sum += w * 0.5 * (sb - sa) * f(0.5 * (sa + sb) + 0.5 * (sb - sa) * x);
            }
        }
    }
    2.0 * PI * sum
}

#[test]
fn hg_integrates_to_one_and_its_mean_cosine_is_g() {
    for g in PROPERTY_GS {
        let hg = HenyeyGreenstein::new(g).unwrap();
        let norm = integrate_over_sphere(|c| hg.eval(c));
        let mean_cos = integrate_over_sphere(|c| c * hg.eval(c));
        assert!((norm - 1.0).abs() < 1e-4, "g = {g}: ∫p dω = {norm}");
        assert!((mean_cos - g).abs() < 1e-4, "g = {g}: ⟨cos θ⟩ = {mean_cos}");
    }
}

#[test]
fn hg_sampled_pdf_equals_evaluated_pdf_and_weight_is_one() {
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    for g in PROPERTY_GS {
        let hg = HenyeyGreenstein::new(g).unwrap();
        let w_in = DVec3::new(0.2, -0.5, 0.8).normalize();
        for _ in 0..10_000 {
            let s = hg.sample(w_in, [rng.random(), rng.random()]);
            let eval = hg.eval(w_in.dot(s.w_out));
            assert!(
                (s.pdf - eval).abs() <= 1e-9 * eval.max(1.0),
                "g = {g}: pdf {} vs eval {eval}",
                s.pdf
            );
            assert_eq!(s.weight, 1.0);
            assert!((s.w_out.length() - 1.0).abs() < 1e-12);
        }
        // Monte Carlo mean cosine: ⟨cos θ⟩ = g within 4 standard errors.
        let n = 200_000;
        let cosines: Vec<f64> = (0..n)
            .map(|_| w_in.dot(hg.sample(w_in, [rng.random(), rng.random()]).w_out))
            .collect();
        let mean = cosines.iter().sum::<f64>() / n as f64;
        let var = cosines.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let stderr = (var / n as f64).sqrt();
        assert!(
            (mean - g).abs() < 4.0 * stderr + 1e-12,
            "g = {g}: sampled ⟨cos θ⟩ {mean} ± {stderr}"
        );
    }
}

#[test]
fn no_nan_or_infinity_at_the_extremes() {
    let eps = f64::EPSILON;
    for g in [-0.999, -0.999_999, 0.0, 0.999, 0.999_999] {
        let hg = HenyeyGreenstein::new(g).unwrap();
        for w_in in [
            DVec3::Z,
            -DVec3::Z,
            DVec3::X,
            DVec3::new(0.0, 1e-10, -1.0).normalize(),
        ] {
            for u0 in [0.0, eps, 0.5, 1.0 - eps, 1.0] {
                for u1 in [0.0, 1.0 - eps] {
                    let s = hg.sample(w_in, [u0, u1]);
                    assert!(
                        s.w_out.is_finite() && s.pdf.is_finite() && s.pdf > 0.0,
                        "g = {g}, u = ({u0}, {u1}): {s:?}"
                    );
                }
            }
        }
        for c in [-1.0, -1.0 + eps, 0.0, 1.0 - eps, 1.0] {
            let p = hg.eval(c);
            assert!(p.is_finite() && p > 0.0, "g = {g}, cos = {c}: {p}");
        }
    }
}

/// Šidák-corrected significance for the family of χ² tests below.
fn significance() -> f64 {
    sidak(0.01, 6)
}

fn hg_chi2(g_sampled: f64, g_expected: f64, seed: u64) -> f64 {
    let sampler = HenyeyGreenstein::new(g_sampled).unwrap();
    let reference = HenyeyGreenstein::new(g_expected).unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let w_in = DVec3::new(-0.3, 0.4, 0.2).normalize();
    let frame = Frame::from_z(w_in);
    let outcome = chi2_sphere(
        400_000,
        51,
        11,
        |_| frame.to_local(sampler.sample(w_in, [rng.random(), rng.random()]).w_out),
        |w| reference.eval(w.z),
    );
    outcome.p_value
}

#[test]
fn hg_sampler_passes_chi2() {
    for (i, g) in [-0.9, 0.0, 0.5, 0.9, 0.99].into_iter().enumerate() {
        let p = hg_chi2(g, g, 100 + i as u64);
        assert!(p > significance(), "g = {g}: p = {p}");
    }
}

#[test]
fn chi2_rejects_a_sampler_given_the_wrong_g() {
    let p = hg_chi2(0.55, 0.5, 1);
    assert!(
        p < significance(),
        "the χ² test failed to notice g = 0.55 sampled against g = 0.5 (p = {p})"
    );
}

#[test]
fn uniform_sphere_sampler_passes_chi2() {
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    let outcome = chi2_sphere(
        200_000,
        11,
        11,
        |_| sample_uniform_sphere([rng.random(), rng.random()]),
        |_| 1.0 / (4.0 * PI),
    );
    assert!(outcome.p_value > significance(), "{outcome:?}");
}
