//! The g = 0 table against the exact Green's function (validation.md §2–3), computed here independently of the
//! Monte Carlo: numerical Fourier inversion of φ̂≥1(k) = c K²/(1 − cK), K = arctan(k)/k, the line integral along
//! the beam, and cell averaging over (2πρ dρ dz).

use std::f64::consts::PI;

use crate::common::{median, run};
use msnet_table::grid::Grid;

const GL_X: [f64; 8] = [
    -0.960_289_856_497_536_3,
    -0.796_666_477_413_626_7,
    -0.525_532_409_916_329,
    -0.183_434_642_495_649_8,
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
const GL_W: [f64; 8] = [
    0.101_228_536_290_376_3,
    0.222_381_034_453_374_5,
    0.313_706_645_877_887_3,
    0.362_683_783_378_362,
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

fn gauss(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let (h, m) = (0.5 * (b - a), 0.5 * (a + b));
    GL_X.iter()
        .zip(GL_W)
        .map(|(x, w)| w * f(m + h * x))
        .sum::<f64>()
        * h
}

/// φ^iso_{≥1}(r): fluence of an isotropic unit point source from photons scattered at least once, tabulated on a
/// log grid of r and interpolated in (log r, log φ).
struct PointSourceFluence {
    log_r: Vec<f64>,
    log_phi: Vec<f64>,
}

impl PointSourceFluence {
    fn new(c: f64, r_max: f64) -> Self {
        let k_fn = |k: f64| {
            if k < 1e-8 {
                1.0 - k * k / 3.0
            } else {
                k.atan() / k
            }
        };
        let phi_hat = |k: f64| c * k_fn(k).powi(2) / (1.0 - c * k_fn(k));
        // k φ̂(k) → cπ²/(4k): subtract A(k) = (cπ²/4) k/(k² + 1), whose sine transform is (cπ²/4)(π/2)e^{−r}.
        let a = c * PI * PI / 4.0;
        let remainder = |k: f64| k * phi_hat(k) - a * k / (k * k + 1.0);
        // The remainder decays like B/k²; beyond k_max its sine transform is ≈ B cos(k_max r)/(r k_max²).
        let b = c * c * PI.powi(3) / 8.0 - c * PI - a;
        let k_max = 4000.0;
        let n = 240;
        let (r_lo, r_hi) = (1e-4_f64, r_max);
        let mut log_r = Vec::with_capacity(n);
        let mut log_phi = Vec::with_capacity(n);
        // Far field: the pole at k = iν₀, c artanh(ν₀)/ν₀ = 1, gives φ → ν₀²(1 − ν₀²)/(c(ν₀² + c − 1)) e^{−ν₀r}/(2πr)
        // (validation.md §2). Once the Fourier integral has lost relative precision (φ below 1e-7 of φ(1)) the
        // tabulation continues with the pole term, scaled to match at the switch.
        let (mut lo, mut hi) = (1e-12_f64, 1.0 - 1e-16);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if c * mid.atanh() / mid > 1.0 {
                hi = mid
            } else {
                lo = mid
            }
        }
        let nu = 0.5 * (lo + hi);
        let pole = |r: f64| {
            nu * nu * (1.0 - nu * nu) / (c * (nu * nu + c - 1.0)) * (-nu * r).exp() / (2.0 * PI * r)
        };
        let mut phi_at_1 = None;
        let mut pole_scale: Option<f64> = None;
        for i in 0..n {
            let r = r_lo * (r_hi / r_lo).powf(i as f64 / (n - 1) as f64);
            let phi = match pole_scale {
                Some(scale) => scale * pole(r),
                None => {
                    let h = (PI / r).min(0.5);
                    let mut integral = 0.0;
                    let mut k0 = 0.0;
                    while k0 < k_max {
                        let k1 = (k0 + h).min(k_max);
                        integral += gauss(|k| (k * r).sin() * remainder(k), k0, k1);
                        k0 = k1;
                    }
                    integral += b * (k_max * r).cos() / (r * k_max * k_max);
                    let phi = (a * PI / 2.0 * (-r).exp() + integral) / (2.0 * PI * PI * r);
                    assert!(phi > 0.0, "oracle lost precision at r = {r}: φ = {phi}");
                    if r >= 1.0 && phi_at_1.is_none() {
                        phi_at_1 = Some(phi);
                    }
                    if phi_at_1.is_some_and(|p1| phi < 1e-7 * p1) {
                        pole_scale = Some(phi / pole(r));
                    }
                    phi
                }
            };
            log_r.push(r.ln());
            log_phi.push(phi.ln());
        }
        if let Some(scale) = pole_scale {
            assert!(
                (scale - 1.0).abs() < 0.05,
                "the Fourier result does not join the exact far field (ratio {scale})"
            );
        }
        Self { log_r, log_phi }
    }

    fn eval(&self, r: f64) -> f64 {
        let x = r.max(self.log_r[0].exp()).ln();
        let n = self.log_r.len();
        if x >= self.log_r[n - 1] {
            return self.log_phi[n - 1].exp() * (-(r - self.log_r[n - 1].exp())).exp();
        }
        let i = self.log_r.partition_point(|&v| v <= x).clamp(1, n - 1) - 1;
        let f = (x - self.log_r[i]) / (self.log_r[i + 1] - self.log_r[i]);
        (self.log_phi[i] + f * (self.log_phi[i + 1] - self.log_phi[i])).exp()
    }
}

/// J(ρ, z) = c Φ≥2/(4π), Φ≥2(ρ, z) = ∫₀^∞ c e^{−t} φ^iso_{≥1}(√(ρ² + (z − t)²)) dt (validation.md §3).
fn exact_j(phi: &PointSourceFluence, c: f64, rho: f64, z: f64) -> f64 {
    let f = |t: f64| c * (-t).exp() * phi.eval((rho * rho + (z - t) * (z - t)).sqrt());
    let mut breaks = vec![0.0];
    for d in [-3.0, -1.0, -0.3, -0.1, -0.03, 0.0, 0.03, 0.1, 0.3, 1.0, 3.0] {
        if z + d > 0.0 {
            breaks.push(z + d);
        }
    }
    let end = z.max(0.0) + 50.0;
    let mut t = breaks.last().copied().unwrap_or(0.0) + 1.0;
    while t < end {
        breaks.push(t);
        t += 1.0;
    }
    breaks.push(end);
    let integral: f64 = breaks.windows(2).map(|w| gauss(f, w[0], w[1])).sum();
    c * integral / (4.0 * PI)
}

/// Cell average over (2πρ dρ dz).
fn exact_cell(phi: &PointSourceFluence, c: f64, grid: &Grid, ir: usize, iz: usize) -> f64 {
    let (r0, r1) = (grid.rho.edges()[ir], grid.rho.edges()[ir + 1]);
    let (z0, z1) = (grid.z.edges()[iz], grid.z.edges()[iz + 1]);
    let integral = gauss(
        |rho| 2.0 * PI * rho * gauss(|z| exact_j(phi, c, rho, z), z0, z1),
        r0,
        r1,
    );
    integral / grid.cell_volume(ir, iz)
}

fn compare(albedo: f64, seed: u64) {
    let grid = Grid::warped(12.0, -8.0, 16.0, [14, 20, 2, 1]);
    let mc = run(albedo, 0.0, grid.clone(), 1_500_000, seed);
    let phi = PointSourceFluence::new(albedo, 200.0);
    // The oracle's own check: ∫ 4πr² φ≥1 dr = c/(1 − c) (validation.md §1).
    let total: f64 = (0..4000)
        .map(|i| {
            gauss(
                |r| 4.0 * PI * r * r * phi.eval(r),
                i as f64 * 0.05,
                (i + 1) as f64 * 0.05,
            )
        })
        .sum();
    assert!(
        (total / (albedo / (1.0 - albedo)) - 1.0).abs() < 2e-3,
        "oracle normalisation {total}"
    );

    let values = mc.table.channel(0);
    let errors = mc.table.channel_stderr(0);
    let peak = values.iter().cloned().fold(0.0, f32::max) as f64;
    let [n_r, n_z, n_t, n_p] = grid.shape();
    let mut rel = Vec::new();
    let mut z_scores = Vec::new();
    for ir in 0..n_r {
        for iz in 0..n_z {
            let k = mc.table.cell_index([ir, iz, 0, 0]);
            let (v, e) = (values[k] as f64, errors[k] as f64);
            if v < 1e-3 * peak {
                continue;
            }
            let exact = exact_cell(&phi, albedo, &grid, ir, iz);
            rel.push(((v - exact) / exact).abs());
            z_scores.push((v - exact) / e);
            // g = 0: every direction bin of the cell holds the same value.
            for d in 0..n_t * n_p {
                assert_eq!(values[k + d], values[k]);
            }
        }
    }
    let mean_abs_z = z_scores.iter().map(|z| z.abs()).sum::<f64>() / z_scores.len() as f64;
    let above4 = z_scores.iter().filter(|z| z.abs() > 4.0).count();
    let med = median(rel.clone());
    println!(
        "α = {albedo}: {} cells above 1e-3 of peak; median |rel diff| = {:.2} %, mean |z| = {mean_abs_z:.2}, |z| > 4 in {above4}",
        rel.len(),
        100.0 * med
    );
    assert!(med <= 0.02, "median relative difference {med}");
    // |z| of standard normal noise has mean √(2/π) ≈ 0.80; allow for the ±18 % uncertainty of a 16-batch stderr.
    assert!((0.6..1.05).contains(&mean_abs_z), "mean |z| = {mean_abs_z}");
    assert!(
        above4 as f64 <= 0.01 * z_scores.len() as f64 + 1.0,
        "{above4} cells with |z| > 4"
    );
}

#[test]
fn g0_albedo_070_matches_the_greens_function() {
    compare(0.7, 11);
}

#[test]
fn g0_albedo_095_matches_the_greens_function() {
    compare(0.95, 12);
}
