//! The calibrated boundary model at oblique incidence: a pencil beam entering the canonical sphere at its pole at
//! an angle θᵢ from the inward normal, the exact order ≥ 3 exitance (analog Monte Carlo) against what the
//! renderer's tilted-image model with the table's calibrated (k, blend) predicts (a Monte Carlo integral of
//! ∫_sphere dV ∫_4π dω max(0, J − J_image) e^{−s}), with both beams cut at the chord as the renderer does
//! (`--infinite-first-flight`: uncut). The calibration itself is fitted at normal incidence only; this
//! shows how far the model holds off it.
//!
//! ```text
//! cargo run --release -p msnet-table --example sphere_oblique_incidence -- --table /tmp/milk --radius 1
//! ```

use std::f64::consts::PI;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Parser;
use glam::DVec3;
use msnet_medium::HenyeyGreenstein;
use msnet_table::Table;
use msnet_table::boundary::{
    DepthProfile, ExtrapolationProfile, blended_plane_normal, mirror, tilted_plane_normal,
};
use msnet_table::frame::SourceCoords;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

#[derive(Debug, Parser)]
struct Args {
    /// A table folder written by msnet-precompute --scene for a sphere.
    #[arg(long)]
    table: PathBuf,
    /// The sphere's radius in scene units.
    #[arg(long)]
    radius: f64,
    /// The channel (0, 1, 2).
    #[arg(long, default_value_t = 1)]
    channel: usize,
    /// Exact photons per angle.
    #[arg(long, default_value_t = 200_000)]
    photons: u64,
    /// Model samples per angle.
    #[arg(long, default_value_t = 4_000_000)]
    samples: u64,
    /// Also print, per angle, the k that would match that angle's exact total (bisection on a quarter of the
    /// samples, common random numbers).
    #[arg(long)]
    fit_k: bool,
    /// Let the beams run on through an unbounded medium (the table's first flight) instead of cutting the real
    /// and the image beam at the chord as the renderer does by default (`--first-flight exact`).
    #[arg(long)]
    infinite_first_flight: bool,
    /// Also fit k(cos)/k(1) by the calibration's own estimator (msnet_table::boundary::incidence_scales) and
    /// print it.
    #[arg(long)]
    fit_scales: bool,
    /// Also print model / exact per bin of the exit cosine.
    #[arg(long)]
    by_cosine: bool,
}

/// Order ≥ 3 power leaving the sphere (centre (0, 0, R)) for a unit pencil beam entering at the origin along `d`.
fn exact(
    albedo: f64,
    hg: &HenyeyGreenstein,
    radius: f64,
    d: DVec3,
    photons: u64,
) -> (f64, f64, [f64; COSINE_BINS]) {
    let center = DVec3::new(0.0, 0.0, radius);
    let mut rng = Pcg64Mcg::seed_from_u64(11);
    let (mut sum, mut sum_sq) = (0.0, 0.0);
    let mut bins = [0.0; COSINE_BINS];
    for _ in 0..photons {
        let (mut pos, mut dir, mut w, mut scatterings) = (DVec3::ZERO, d, 1.0_f64, 0u32);
        let mut out = 0.0;
        loop {
            let t = -(1.0 - rng.random::<f64>()).ln();
            if (pos + dir * t - center).length_squared() > radius * radius {
                if scatterings >= 3 {
                    out = w;
                    let q = pos - center;
                    let b = q.dot(dir);
                    let s = -b
                        + (b * b - (q.length_squared() - radius * radius))
                            .max(0.0)
                            .sqrt();
                    bins[cosine_bin(dir.dot(q + dir * s) / radius)] += w / photons as f64;
                }
                break;
            }
            pos += dir * t;
            scatterings += 1;
            w *= albedo;
            if w < 1e-3 {
                if rng.random::<f64>() > 0.1 {
                    break;
                }
                w *= 10.0;
            }
            dir = hg.sample(dir, [rng.random(), rng.random()]).w_out;
        }
        sum += out;
        sum_sq += out * out;
    }
    let n = photons as f64;
    let mean = sum / n;
    (mean, ((sum_sq / n - mean * mean) / n).sqrt(), bins)
}

/// Bins of the exit cosine (uniform in μ) for `--by-cosine`.
const COSINE_BINS: usize = 5;

fn cosine_bin(mu: f64) -> usize {
    ((mu.clamp(0.0, 1.0) * COSINE_BINS as f64) as usize).min(COSINE_BINS - 1)
}

/// The model's order ≥ 3 exitance for the same beam, by Monte Carlo over x (distance from the entry point uniform
/// in [0, 2R], direction uniform) and w (uniform), with common random numbers across angles.
fn model(
    table: &Table,
    c: usize,
    radius: f64,
    d: DVec3,
    (z_b, blend, depth): (f64, f64, DepthProfile),
    samples: u64,
    cut_first_flight: bool,
) -> (f64, [f64; COSINE_BINS]) {
    // The beam's chord through the sphere from the origin: 2 R cos(incidence).
    let chord = 2.0 * radius * d.z;
    let survive = if cut_first_flight {
        (-chord).exp()
    } else {
        0.0
    };
    let center = DVec3::new(0.0, 0.0, radius);
    let n = -DVec3::Z;
    let mut rng = Pcg64Mcg::seed_from_u64(13);
    let mut sum = 0.0;
    let mut bins = [0.0; COSINE_BINS];
    for _ in 0..samples {
        let u: [f64; 5] = std::array::from_fn(|_| rng.random());
        let r = u[0] * 2.0 * radius;
        let x = sphere_direction(u[1], u[2]) * r;
        let q = x - center;
        if q.length_squared() >= radius * radius {
            continue;
        }
        let w = sphere_direction(u[3], u[4]);
        let pdf = 1.0 / (4.0 * PI * r * r * 2.0 * radius) / (4.0 * PI);
        let look = |o: DVec3, dir: DVec3| {
            let s = SourceCoords::new(x - o, dir, w);
            let j = table.lookup(c, s.rho, s.z, s.theta, s.phi);
            if survive > 0.0 {
                let s = SourceCoords::new(x - o - dir * chord, dir, w);
                j - survive * table.lookup(c, s.rho, s.z, s.theta, s.phi)
            } else {
                j
            }
        };
        let real = look(DVec3::ZERO, d);
        if real <= 0.0 {
            continue;
        }
        let h_x = (radius - q.length()).max(0.0);
        let tilted = tilted_plane_normal(DVec3::ZERO, n, x, h_x);
        let normal = blended_plane_normal(tilted, n, blend);
        let image = look(normal * (2.0 * depth.z_b_at(z_b, h_x)), mirror(d, normal));
        let b = q.dot(w);
        let s = -b
            + (b * b - (q.length_squared() - radius * radius))
                .max(0.0)
                .sqrt();
        let v = (real - image).max(0.0) * (-s).exp() / pdf;
        sum += v;
        bins[cosine_bin(w.dot(q + w * s) / radius)] += v / samples as f64;
    }
    (sum / samples as f64, bins)
}

fn sphere_direction(u: f64, v: f64) -> DVec3 {
    let z = 1.0 - 2.0 * u;
    let s = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * v;
    DVec3::new(s * phi.cos(), s * phi.sin(), z)
}

fn main() -> Result<()> {
    let args = Args::parse();
    let (table, meta) = Table::read(&args.table)?;
    let cal = meta
        .boundary_calibration
        .context("the table has no boundary calibration")?;
    let c = args.channel.min(2);
    let m = &meta.material;
    let sigma_t = m.sigma_s[c] + m.sigma_a[c];
    let radius = args.radius * sigma_t;
    let (albedo, g) = (m.albedo[c], m.g[c]);
    let hg = HenyeyGreenstein::new(g)?;
    let z_b = cal.k[c] / (1.0 - albedo * g);
    let depth = DepthProfile {
        profile: ExtrapolationProfile::named_or_constant(cal.extrapolation_profile.as_deref()),
        reduced_extinction: 1.0 - albedo * g,
    };
    println!(
        "channel {c}: sphere {radius:.3} mfp, albedo {albedo:.5}, g {g}, k {:.4}, blend {:.3}",
        cal.k[c], cal.tilt_blend[c]
    );
    if args.fit_scales {
        let t = std::time::Instant::now();
        let fit = msnet_table::boundary::incidence_scales(
            &table,
            c,
            (albedo, g),
            msnet_table::boundary::Canonical::Sphere { radius },
            (cal.tilt_blend[c], depth),
            (args.photons, 17),
        )?;
        println!(
            "  k(cos)/k(1) at cos {:?}: {:.4?}, k's relative stderr {:.4?} ({:.1} s)",
            msnet_table::boundary::INCIDENCE_COSINES,
            fit.scale,
            fit.k_rel_stderr,
            t.elapsed().as_secs_f64()
        );
    }
    println!("  cos(incidence)   exact ± stderr        model    model / exact");
    for mu in [1.0_f64, 0.8, 0.6, 0.4, 0.2, 0.1] {
        let d = DVec3::new((1.0_f64 - mu * mu).sqrt(), 0.0, mu);
        let (e, se, exact_bins) = exact(albedo, &hg, radius, d, args.photons);
        let (f, model_bins) = model(
            &table,
            c,
            radius,
            d,
            (z_b, cal.tilt_blend[c], depth),
            args.samples,
            !args.infinite_first_flight,
        );
        println!(
            "  {mu:>5.2}            {e:.4} ± {se:.4}     {f:.4}   {:.3}",
            f / e
        );
        if args.by_cosine {
            let ratios: Vec<String> = (0..COSINE_BINS)
                .map(|i| format!("{:.3}", model_bins[i] / exact_bins[i]))
                .collect();
            println!(
                "      model / exact by exit cosine (0 .. 1 in {COSINE_BINS} bins): {}",
                ratios.join(" ")
            );
        }
        if args.fit_k {
            let (mut lo, mut hi) = (0.0_f64, 4.0_f64);
            for _ in 0..14 {
                let mid = 0.5 * (lo + hi);
                let v = model(
                    &table,
                    c,
                    radius,
                    d,
                    (mid / (1.0 - albedo * g), cal.tilt_blend[c], depth),
                    args.samples / 4,
                    !args.infinite_first_flight,
                );
                if v.0 < e { lo = mid } else { hi = mid }
            }
            println!("      k for this angle: {:.4}", 0.5 * (lo + hi));
        }
    }
    Ok(())
}
