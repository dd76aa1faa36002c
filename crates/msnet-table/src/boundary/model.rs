//! The image model's order ≥ 3 reflectance of the canonical half-space, from the table's cell averages (exact
//! integration of the piecewise-constant table) or with the renderer's multilinear lookup; the closed-form
//! exponential weights it needs (module docs of [`super`]).

use std::f64::consts::PI;

use msnet_medium::CHANNELS;
use msnet_medium::fresnel::fresnel_reflectance;
use rayon::prelude::*;

use super::*;
use crate::table::Table;

/// The hemispherical order ≥ 3 reflectance that the image model with extrapolation distance `z_b` (mfp; `+inf`: no
/// image) predicts for the canonical half-space at normal incidence, from channel `c`'s cell averages (module docs
/// for the derivation). The clamp `max(0, real − image)` is applied per point, exactly for piecewise-constant cells.
pub fn image_model_exitance(table: &Table, c: usize, z_b: f64) -> Result<f64, CalibrationError> {
    if c >= CHANNELS {
        return Err(CalibrationError::ChannelOutOfRange(c));
    }
    if z_b.is_nan() || z_b < 0.0 {
        return Err(CalibrationError::InvalidExtrapolation(z_b));
    }
    let grid = &table.grids[c];
    let data = table.channel(c);
    let [n_r, n_z, n_t, n_p] = grid.shape();
    let z_max = grid.z.max();
    if z_max <= 0.0 {
        return Ok(0.0);
    }
    let with_image = z_b.is_finite();

    // Depth breakpoints: the real cells' z edges, and the image cells' z' edges mapped through d = −z' − 2 z_b.
    let mut d_breaks = vec![0.0, z_max];
    for &e in grid.z.edges() {
        if e > 0.0 && e < z_max {
            d_breaks.push(e);
        }
        let d = -e - 2.0 * z_b;
        if with_image && d > 0.0 && d < z_max {
            d_breaks.push(d);
        }
    }
    let d_pieces = pieces(d_breaks);

    // Exit-cosine breakpoints: μ = −cos θ for the real cells, μ = cos θ' for the image cells.
    let mut mu_breaks = vec![0.0, 1.0];
    for &e in grid.theta.edges() {
        for mu in [-e.cos(), e.cos()] {
            if mu > 0.0 && mu < 1.0 {
                mu_breaks.push(mu);
            }
        }
    }
    let mu_pieces: Vec<(f64, f64, Option<usize>, Option<usize>)> = pieces(mu_breaks)
        .into_iter()
        .map(|(m0, m1)| {
            let m = 0.5 * (m0 + m1);
            let real = grid.theta.locate((-m).acos());
            let image = grid.theta.locate(m.acos());
            (m0, m1, real, image)
        })
        .collect();

    let ring: Vec<f64> = (0..n_r)
        .map(|i| {
            let (r0, r1) = (grid.rho.edges()[i], grid.rho.edges()[i + 1]);
            PI * (r1 * r1 - r0 * r0)
        })
        .collect();
    let azimuth: Vec<f64> = (0..n_p)
        .map(|i| 2.0 * (grid.phi.edges()[i + 1] - grid.phi.edges()[i]))
        .collect();
    let index = |ir: usize, iz: usize, it: usize| ((ir * n_z + iz) * n_t + it) * n_p;

    // One partial sum per depth piece (in parallel), added in order.
    let partial: Vec<f64> = d_pieces
        .par_iter()
        .map(|&(d0, d1)| {
            let d = 0.5 * (d0 + d1);
            let Some(iz) = grid.z.locate(d) else {
                return 0.0;
            };
            let iz_image = if with_image {
                grid.z.locate(-d - 2.0 * z_b)
            } else {
                None
            };
            let mut sum = 0.0;
            for &(m0, m1, it, it_image) in &mu_pieces {
                let Some(it) = it else { continue };
                let weight = exponential_weight(d0, d1, m0, m1);
                if weight <= 0.0 {
                    continue;
                }
                let image = match (iz_image, it_image) {
                    (Some(iz), Some(it)) => Some((iz, it)),
                    _ => None,
                };
                let mut cells = 0.0;
                for (ir, &area) in ring.iter().enumerate() {
                    let real_row = &data[index(ir, iz, it)..][..n_p];
                    let mut row = 0.0;
                    match image {
                        Some((iz_i, it_i)) => {
                            let image_row = &data[index(ir, iz_i, it_i)..][..n_p];
                            for ((&a, &b), &w) in real_row.iter().zip(image_row).zip(&azimuth) {
                                row += w * (a as f64 - b as f64).max(0.0);
                            }
                        }
                        None => {
                            for (&a, &w) in real_row.iter().zip(&azimuth) {
                                row += w * (a as f64).max(0.0);
                            }
                        }
                    }
                    cells += area * row;
                }
                sum += weight * cells;
            }
            sum
        })
        .collect();
    Ok(partial.iter().sum())
}

/// How the image model's reflectance evaluates J.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelRule {
    /// The table's cell averages, integrated exactly ([`image_model_exitance`]).
    CellAverages,
    /// The renderer's multilinear [`Table::lookup`], by [`LOOKUP_POINTS`]-point Gauss–Legendre quadrature per
    /// cell and axis ([`lookup_model_exitance`]): the rule the calibrated k is used with.
    Lookup,
}

/// Gauss points per cell and axis of [`lookup_model_exitance`]. Measured on the default wholemilk table (32 × 50 ×
/// 16 × 8): k with 2 points is 0.003–0.006 below k with 4 (about 0.3 % of the order ≥ 3 reflectance), in 2.2 s
/// per channel against 17–34 s on two cores.
pub const LOOKUP_POINTS: usize = 2;

/// The image model's reflectance of [`image_model_exitance`], with J from the renderer's multilinear
/// [`Table::lookup`] for both terms instead of the cell averages: Gauss quadrature over every real cell with
/// z > 0 and μ = −cos θ > 0 (ρ with 2πρ, d, μ with e^{−d/μ}, φ with 2 for the fold), the clamp per point.
pub fn lookup_model_exitance(table: &Table, c: usize, z_b: f64) -> Result<f64, CalibrationError> {
    lookup_model_exitance_at(table, c, z_b, DepthProfile::CONSTANT)
}

/// [`lookup_model_exitance`] with the image's distance following `depth` (z_b at great depth; the receiver's
/// depth is d).
pub fn lookup_model_exitance_at(
    table: &Table,
    c: usize,
    z_b: f64,
    depth: DepthProfile,
) -> Result<f64, CalibrationError> {
    // Two-point Gauss–Legendre on [0, 1].
    const _: () = assert!(LOOKUP_POINTS == 2);
    let h = 0.5 / 3f64.sqrt();
    lookup_model_exitance_with(table, c, z_b, &[(0.5 - h, 0.5), (0.5 + h, 0.5)], depth)
}

/// [`lookup_model_exitance`] with another quadrature rule on [0, 1] (nodes, weights) per cell and axis: for
/// checking the convergence of the default two-point rule.
pub fn lookup_model_exitance_with(
    table: &Table,
    c: usize,
    z_b: f64,
    gl: &[(f64, f64)],
    depth: DepthProfile,
) -> Result<f64, CalibrationError> {
    lookup_exitance(table, c, z_b, gl, (depth, 1.0))
}

/// [`lookup_model_exitance_at`] behind a dielectric boundary of index `ior`: the radiance reaching the surface
/// at cos θ = μ counts with Fresnel's transmittance 1 − R(μ) (the rest is reflected back in, part of the
/// medium's own light that J stands for).
pub fn lookup_model_exitance_through(
    table: &Table,
    c: usize,
    z_b: f64,
    depth: DepthProfile,
    ior: f64,
) -> Result<f64, CalibrationError> {
    let h = 0.5 / 3f64.sqrt();
    lookup_exitance(
        table,
        c,
        z_b,
        &[(0.5 - h, 0.5), (0.5 + h, 0.5)],
        (depth, ior),
    )
}

fn lookup_exitance(
    table: &Table,
    c: usize,
    z_b: f64,
    gl: &[(f64, f64)],
    (depth, ior): (DepthProfile, f64),
) -> Result<f64, CalibrationError> {
    if c >= CHANNELS {
        return Err(CalibrationError::ChannelOutOfRange(c));
    }
    if z_b.is_nan() || z_b < 0.0 {
        return Err(CalibrationError::InvalidExtrapolation(z_b));
    }
    let grid = &table.grids[c];
    let (rho, z, theta, phi) = (
        grid.rho.edges(),
        grid.z.edges(),
        grid.theta.edges(),
        grid.phi.edges(),
    );
    let sums: Vec<f64> = (0..grid.rho.len())
        .into_par_iter()
        .map(|ir| {
            let mut sum = 0.0;
            for iz in (0..grid.z.len()).filter(|&iz| z[iz] >= 0.0) {
                for it in 0..grid.theta.len() {
                    let (m0, m1) = ((-theta[it].cos()).max(0.0), -theta[it + 1].cos());
                    if m1 <= m0 {
                        continue;
                    }
                    for ip in 0..grid.phi.len() {
                        for &(xr, wr) in gl {
                            let r = rho[ir] + (rho[ir + 1] - rho[ir]) * xr;
                            let wr = wr * (rho[ir + 1] - rho[ir]) * 2.0 * PI * r;
                            for &(xd, wd) in gl {
                                let d = z[iz] + (z[iz + 1] - z[iz]) * xd;
                                let wd = wd * (z[iz + 1] - z[iz]);
                                let z_image = depth.z_b_at(z_b, d);
                                for &(xm, wm) in gl {
                                    let mu = m0 + (m1 - m0) * xm;
                                    let transmitted = if ior == 1.0 {
                                        1.0
                                    } else {
                                        1.0 - fresnel_reflectance(mu, 1.0 / ior)
                                    };
                                    let wm = wm * (m1 - m0) * (-d / mu).exp() * transmitted;
                                    for &(xp, wp) in gl {
                                        let p = phi[ip] + (phi[ip + 1] - phi[ip]) * xp;
                                        let wp = wp * (phi[ip + 1] - phi[ip]) * 2.0;
                                        let real = table.lookup(c, r, d, (-mu).acos(), p);
                                        let image = if z_b.is_finite() {
                                            table.lookup(c, r, -d - 2.0 * z_image, mu.acos(), p)
                                        } else {
                                            0.0
                                        };
                                        sum += wr * wd * wm * wp * (real - image).max(0.0);
                                    }
                                }
                            }
                        }
                    }
                }
            }
            sum
        })
        .collect();
    Ok(sums.iter().sum())
}

/// The image model's reflectance by `rule`.
pub fn model_exitance(
    table: &Table,
    c: usize,
    z_b: f64,
    rule: ModelRule,
) -> Result<f64, CalibrationError> {
    match rule {
        ModelRule::CellAverages => image_model_exitance(table, c, z_b),
        ModelRule::Lookup => lookup_model_exitance(table, c, z_b),
    }
}

/// Sorted breakpoints → consecutive intervals, without slivers narrower than 1e-12 (rounding of cos(π − e)).
fn pieces(mut breaks: Vec<f64>) -> Vec<(f64, f64)> {
    breaks.sort_by(f64::total_cmp);
    breaks.dedup_by(|b, a| (*b - *a).abs() < 1e-12);
    breaks.windows(2).map(|w| (w[0], w[1])).collect()
}

/// ∫_{μ0}^{μ1} ∫_{d0}^{d1} e^{−d/μ} dd dμ (0 ≤ d0 < d1, 0 ≤ μ0 < μ1 ≤ 1), in closed form with
/// F(a, μ) = ∫₀^μ m e^{−a/m} dm = μ² E₃(a/μ).
pub fn exponential_weight(d0: f64, d1: f64, mu0: f64, mu1: f64) -> f64 {
    let f = |a: f64, mu: f64| {
        if mu <= 0.0 {
            0.0
        } else {
            mu * mu * exponential_integral(3, a / mu)
        }
    };
    (f(d0, mu1) - f(d0, mu0) - f(d1, mu1) + f(d1, mu0)).max(0.0)
}

/// The exponential integral Eₙ(x) = ∫₁^∞ e^{−x t} t^{−n} dt for x ≥ 0 (E₀(x) = e^{−x}/x; E₀(0) = E₁(0) = +inf).
/// Series for x ≤ 1, Lentz's continued fraction beyond (Numerical Recipes §6.3); relative error ~1e-15.
/// Non-finite or negative x gives NaN; large x underflows to 0.
pub fn exponential_integral(n: u32, x: f64) -> f64 {
    const EULER: f64 = 0.577_215_664_901_532_9;
    const EPS: f64 = 1e-16;
    const MAX_ITERATIONS: u32 = 1000;
    if x.is_nan() || x < 0.0 {
        return f64::NAN;
    }
    if x.is_infinite() {
        return 0.0;
    }
    if n == 0 {
        return (-x).exp() / x;
    }
    let nm1 = n - 1;
    if x == 0.0 {
        return if nm1 == 0 {
            f64::INFINITY
        } else {
            1.0 / nm1 as f64
        };
    }
    if x > 1.0 {
        let tiny = f64::MIN_POSITIVE / EPS;
        let mut b = x + n as f64;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..=MAX_ITERATIONS {
            let an = -(i as f64) * (nm1 + i) as f64;
            b += 2.0;
            d = 1.0 / (an * d + b);
            c = b + an / c;
            let delta = c * d;
            h *= delta;
            if (delta - 1.0).abs() < EPS {
                break;
            }
        }
        return h * (-x).exp();
    }
    let mut ans = if nm1 != 0 {
        1.0 / nm1 as f64
    } else {
        -x.ln() - EULER
    };
    let mut fact = 1.0;
    for i in 1..=MAX_ITERATIONS {
        fact *= -x / i as f64;
        let delta = if i != nm1 {
            -fact / (i as f64 - nm1 as f64)
        } else {
            let psi = -EULER + (1..=nm1).map(|k| 1.0 / k as f64).sum::<f64>();
            fact * (-x.ln() + psi)
        };
        ans += delta;
        if delta.abs() < ans.abs() * EPS {
            break;
        }
    }
    ans
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eₙ(x) by brute-force quadrature of ∫₀¹ e^{−x/s} s^{n−2} ds (t = 1/s), midpoint rule with many points.
    fn e_n_quadrature(n: u32, x: f64) -> f64 {
        let m = 200_000;
        (0..m)
            .map(|i| {
                let s = (i as f64 + 0.5) / m as f64;
                (-x / s).exp() * s.powi(n as i32 - 2)
            })
            .sum::<f64>()
            / m as f64
    }

    #[test]
    fn exponential_integral_matches_known_values_and_quadrature() {
        // E₁(1) = 0.219383934395520 (Abramowitz & Stegun table 5.1); E₃ by the recurrence E_{n+1} = (e^{−x} − x Eₙ)/n.
        assert!((exponential_integral(1, 1.0) - 0.219_383_934_395_520).abs() < 1e-14);
        let e1 = 0.219_383_934_395_520_3;
        let e2 = (-1.0_f64).exp() - e1;
        let e3 = ((-1.0_f64).exp() - e2) / 2.0;
        assert!((exponential_integral(3, 1.0) - e3).abs() < 1e-14);
        assert_eq!(exponential_integral(3, 0.0), 0.5);
        for x in [1e-6, 0.01, 0.3, 0.999, 1.001, 2.5, 10.0, 40.0] {
            let (a, b) = (exponential_integral(3, x), e_n_quadrature(3, x));
            assert!((a - b).abs() <= 1e-8 * b.max(1e-300), "x = {x}: {a} vs {b}");
        }
        assert_eq!(exponential_integral(3, 1e4), 0.0);
        assert!(exponential_integral(3, f64::NAN).is_nan());
    }

    #[test]
    fn exponential_weight_matches_a_direct_double_integral() {
        for (d0, d1, m0, m1) in [
            (0.0, 0.01, 0.0, 0.1),
            (0.3, 0.9, 0.2, 0.7),
            (2.0, 5.0, 0.5, 1.0),
            (0.0, 100.0, 0.0, 1.0),
        ] {
            let n = 2000;
            let mut direct = 0.0;
            for i in 0..n {
                let mu = m0 + (m1 - m0) * (i as f64 + 0.5) / n as f64;
                direct += mu * ((-d0 / mu).exp() - (-d1 / mu).exp()) * (m1 - m0) / n as f64;
            }
            let w = exponential_weight(d0, d1, m0, m1);
            assert!((w - direct).abs() < 1e-6 * direct, "{w} vs {direct}");
        }
        // The whole half-space and hemisphere: ∫₀¹ ∫₀^∞ e^{−d/μ} dd dμ = ∫₀¹ μ dμ = 1/2.
        assert!((exponential_weight(0.0, 1e9, 0.0, 1.0) - 0.5).abs() < 1e-15);
    }
}
