//! The boundary calibration: the half-space Monte Carlo against exact transport results (Chandrasekhar's H-function
//! for the total reflectance, the closed-form single-scattering reflectance), and the image model's reflectance
//! against an independent sum over the table's cells.
//!
//! Statistical tolerances are 5 standard errors (batch means with 15 degrees of freedom: the stderr itself is known
//! to ±18 %, so 5 estimated σ is at least 4 true σ) plus the quadrature error of the reference (< 1e-9 here).

use std::f64::consts::PI;

use crate::common::{run, small_grid};
use msnet_medium::HenyeyGreenstein;
use msnet_table::Table;
use msnet_table::boundary::{
    BLEND_MAX, CalibrationError, Canonical, DepthProfile, EXIT_COSINE_BINS, EXIT_POSITION_BINS,
    ExitanceEstimate, ExtrapolationProfile, HalfSpaceError, K_MAX, ModelRule,
    calibrate_extrapolation, calibrate_for_table, calibrate_sphere, half_space_exitance,
    image_model_exitance, lookup_model_exitance, sphere_exitance, sphere_model_exitance,
    sphere_model_exitance_by_position,
};
use msnet_table::grid::Grid;

const SIGMAS: f64 = 5.0;

/// ∫ f over [a, b] with `pieces` equal panels of 16-point Gauss–Legendre.
fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64, pieces: usize) -> f64 {
    let gl = msnet_testkit::gauss_legendre_unit(16);
    let h = (b - a) / pieces as f64;
    (0..pieces)
        .map(|p| {
            let a0 = a + p as f64 * h;
            gl.iter().map(|&(x, w)| w * f(a0 + h * x)).sum::<f64>() * h
        })
        .sum()
}

/// Chandrasekhar's H(1) for isotropic scattering with albedo α, from
/// 1/H(μ) = √(1 − α) + (α/2) ∫₀¹ μ' H(μ')/(μ + μ') dμ' on Gauss–Legendre nodes (Nyström), then the same formula at
/// μ = 1. The plain iteration H ← 1/T[H] has the 2-cycle cH* ↔ H*/c at α = 1 (T is linear), so it would stall
/// wherever it starts; the geometric mean H ← √(H / T[H]) removes that scaling mode exactly and converges.
fn chandrasekhar_h1(albedo: f64) -> f64 {
    let gl = msnet_testkit::gauss_legendre_unit(96);
    let s = (1.0 - albedo).sqrt();
    let rhs = |mu: f64, h: &[f64]| {
        s + 0.5
            * albedo
            * gl.iter()
                .zip(h)
                .map(|(&(m, w), &hm)| w * m * hm / (mu + m))
                .sum::<f64>()
    };
    let mut h = vec![1.0; gl.len()];
    for _ in 0..20_000 {
        let next: Vec<f64> = gl
            .iter()
            .zip(&h)
            .map(|(&(mu, _), &hm)| (hm / rhs(mu, &h)).sqrt())
            .collect();
        let change = next
            .iter()
            .zip(&h)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        h = next;
        if change < 1e-14 {
            break;
        }
    }
    1.0 / rhs(1.0, &h)
}

/// Exact total reflectance of an isotropically scattering half-space for normal incidence: 1 − H(1)√(1 − α).
fn exact_total_reflectance(albedo: f64) -> f64 {
    1.0 - chandrasekhar_h1(albedo) * (1.0 - albedo).sqrt()
}

/// Exact single-scattering reflectance at normal incidence with HG(g): first collision at depth s ~ e^{−s}, scattered
/// into exit cosine μ with density 2π p(−μ), escaping with e^{−s/μ}: R₁ = α ∫₀¹ 2π p(−μ) μ/(1 + μ) dμ
/// (for g = 0: (α/2)(1 − ln 2)).
fn exact_single_scattering(albedo: f64, g: f64) -> f64 {
    let hg = HenyeyGreenstein::new(g).unwrap();
    albedo * integrate(|mu| 2.0 * PI * hg.eval(-mu) * mu / (1.0 + mu), 0.0, 1.0, 64)
}

fn assert_within(what: &str, value: f64, exact: f64, stderr: f64, extra: f64) {
    let tol = SIGMAS * stderr + extra;
    assert!(
        (value - exact).abs() <= tol,
        "{what}: {value} vs exact {exact} (|diff| {:.3e} > {SIGMAS} σ + {extra:e} = {tol:.3e})",
        (value - exact).abs()
    );
}

#[test]
fn h_function_reference_is_right() {
    // Chandrasekhar (1960), table XI: H(1) = 2.9078 for conservative isotropic scattering.
    let h1 = chandrasekhar_h1(1.0);
    println!(
        "H(1) = {h1} at α = 1, {} at 0.5, {} at 0.9",
        chandrasekhar_h1(0.5),
        chandrasekhar_h1(0.9)
    );
    assert!((h1 - 2.9078).abs() < 1e-4, "{h1}");
    assert!((exact_single_scattering(0.8, 0.0) - 0.4 * (1.0 - 2.0_f64.ln())).abs() < 1e-13);
    // α = 0: nothing is reflected.
    assert!(exact_total_reflectance(0.0).abs() < 1e-14);
}

#[test]
fn isotropic_half_space_matches_chandrasekhar_and_single_scattering() {
    for (albedo, photons) in [(0.5, 1_000_000), (0.9, 1_000_000), (0.99, 400_000)] {
        let e = half_space_exitance(albedo, 0.0, None, photons, 11).unwrap();
        let total = exact_total_reflectance(albedo);
        let r1 = 0.5 * albedo * (1.0 - 2.0_f64.ln());
        println!(
            "α = {albedo}: R = {:.5} ± {:.5} (exact {total:.5}), R1 = {:.5} ± {:.5} (exact {r1:.5}), R3 = {:.5} ± {:.5}",
            e.total.mean,
            e.total.stderr,
            e.order1.mean,
            e.order1.stderr,
            e.order3_plus.mean,
            e.order3_plus.stderr
        );
        assert_within(
            "total reflectance",
            e.total.mean,
            total,
            e.total.stderr,
            1e-9,
        );
        assert_within(
            "single scattering",
            e.order1.mean,
            r1,
            e.order1.stderr,
            1e-12,
        );
        assert_within(
            "energy balance",
            e.balance.mean,
            1.0,
            e.balance.stderr,
            1e-12,
        );
        let by_cosine: f64 = e.order3_plus_by_cosine.iter().sum();
        assert!((by_cosine - e.order3_plus.mean).abs() < 1e-12);
        assert_eq!(e.order3_plus_by_cosine.len(), EXIT_COSINE_BINS);
        assert_eq!(e.dropped.mean, 0.0);
    }
}

#[test]
fn anisotropic_single_scattering_and_ordering() {
    for g in [0.9, -0.5] {
        let e = half_space_exitance(0.9, g, None, 100_000, 12).unwrap();
        let r1 = exact_single_scattering(0.9, g);
        assert_within(
            &format!("R1 at g = {g}"),
            e.order1.mean,
            r1,
            e.order1.stderr,
            1e-9,
        );
        assert_within(
            "energy balance",
            e.balance.mean,
            1.0,
            e.balance.stderr,
            1e-12,
        );
    }
    // Forward scattering sends the light deeper: less comes back at the same α.
    let forward = half_space_exitance(0.99, 0.9, None, 50_000, 13).unwrap();
    let isotropic = half_space_exitance(0.99, 0.0, None, 50_000, 13).unwrap();
    let gap = isotropic.total.mean - forward.total.mean;
    let sigma = forward.total.stderr.hypot(isotropic.total.stderr);
    assert!(gap > SIGMAS * sigma, "gap {gap}, σ {sigma}");
}

#[test]
fn kill_radius_extremes_and_determinism() {
    // A kill radius drops weight; energy still balances, and α = 1 becomes finite.
    let e = half_space_exitance(1.0, 0.0, Some(5.0), 20_000, 14).unwrap();
    assert!(e.dropped.mean > 0.0 && e.absorbed.mean == 0.0);
    assert_within(
        "balance with kill radius",
        e.balance.mean,
        1.0,
        e.balance.stderr,
        1e-12,
    );
    assert!(e.total.mean.is_finite() && e.total.mean < 1.0);
    assert_eq!(
        half_space_exitance(1.0, 0.0, None, 1000, 1),
        Err(HalfSpaceError::NoAbsorption(1.0))
    );
    assert!(matches!(
        half_space_exitance(0.5, 0.0, Some(-1.0), 1000, 1),
        Err(HalfSpaceError::InvalidKillRadius(_))
    ));
    assert!(matches!(
        half_space_exitance(0.5, 1.0, None, 1000, 1),
        Err(HalfSpaceError::AsymmetryOutOfRange(_))
    ));
    assert!(matches!(
        half_space_exitance(1.5, 0.0, None, 1000, 1),
        Err(HalfSpaceError::AlbedoOutOfRange(_))
    ));
    assert_eq!(
        half_space_exitance(0.5, 0.0, None, 3, 1),
        Err(HalfSpaceError::TooFewPhotons)
    );
    let zero = half_space_exitance(0.0, 0.0, None, 1000, 1).unwrap();
    assert_eq!(zero.total.mean, 0.0);
    assert_eq!(zero.order3_plus.relative_stderr(), 0.0);
    assert_within("balance at α = 0", zero.balance.mean, 1.0, 0.0, 1e-12);

    // The same numbers for any thread count (an odd photon count exercises the partial last chunk).
    let with = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| half_space_exitance(0.95, 0.3, Some(20.0), 10_001, 15).unwrap())
    };
    assert_eq!(with(1), with(3));
}

/// A small α = 0.9, g = 0.5 table (direction-dependent, so the image's θ → π − θ mapping matters).
fn small_table() -> Table {
    let grid = small_grid(0.9, 0.5, [12, 16, 8, 4]);
    run(0.9, 0.5, grid, 20_000, 21).table
}

/// The model's reflectance with no image, by an independent route: every real cell with z > 0 and θ > π/2, its value
/// times ring area × 2Δφ × ∫∫ e^{−d/μ} dd dμ, the d integral in closed form (μ(e^{−d0/μ} − e^{−d1/μ})) and the
/// μ integral by composite Gauss–Legendre (no exponential integrals, no breakpoint merging).
fn no_image_sum(table: &Table, c: usize) -> f64 {
    let g = &table.grids[c];
    let [n_r, n_z, n_t, n_p] = g.shape();
    let (rho, z, theta, phi) = (g.rho.edges(), g.z.edges(), g.theta.edges(), g.phi.edges());
    let mut sum = 0.0;
    for iz in 0..n_z {
        let (d0, d1) = (z[iz], z[iz + 1]);
        if d0 < 0.0 {
            continue;
        }
        for it in 0..n_t {
            let (m0, m1) = (-theta[it].cos(), -theta[it + 1].cos());
            if m0 < -1e-12 {
                continue;
            }
            let m0 = m0.max(0.0);
            let w = integrate(|mu| mu * ((-d0 / mu).exp() - (-d1 / mu).exp()), m0, m1, 64);
            for ir in 0..n_r {
                let area = PI * (rho[ir + 1].powi(2) - rho[ir].powi(2));
                for ip in 0..n_p {
                    let j = table.cell(c, [ir, iz, it, ip]) as f64;
                    sum += j * area * 2.0 * (phi[ip + 1] - phi[ip]) * w;
                }
            }
        }
    }
    sum
}

#[test]
fn image_model_without_image_is_the_plain_sum_and_grows_with_z_b() {
    let table = small_table();
    let reference = no_image_sum(&table, 0);
    let far = image_model_exitance(&table, 0, 1e6).unwrap();
    let none = image_model_exitance(&table, 0, f64::INFINITY).unwrap();
    assert!(reference > 0.0);
    assert!(
        (far - reference).abs() < 1e-9 * reference,
        "{far} vs {reference}"
    );
    assert_eq!(far, none);

    let sigma_t_reduced = 1.0 - 0.9 * 0.5;
    let values: Vec<f64> = [0.0, 0.1, 0.25, 0.5, 1.0, 2.0, K_MAX]
        .iter()
        .map(|k| image_model_exitance(&table, 0, k / sigma_t_reduced).unwrap())
        .chain([far])
        .collect();
    println!("R3_model at k = 0, 0.1, 0.25, 0.5, 1, 2, 4, inf: {values:?}");
    assert!(values[0] > 0.0);
    assert!(
        values.windows(2).all(|w| w[0] < w[1]),
        "not increasing: {values:?}"
    );
    assert!(matches!(
        image_model_exitance(&table, 0, -1.0),
        Err(CalibrationError::InvalidExtrapolation(_))
    ));
    assert!(matches!(
        image_model_exitance(&table, 0, f64::NAN),
        Err(CalibrationError::InvalidExtrapolation(_))
    ));
    assert_eq!(
        image_model_exitance(&table, 3, 1.0),
        Err(CalibrationError::ChannelOutOfRange(3))
    );
}

#[test]
fn calibration_inverts_the_model_and_names_the_end_it_misses() {
    let table = small_table();
    let (albedo, g) = (0.9, 0.5);
    let reduced = 1.0 - albedo * g;
    let target = image_model_exitance(&table, 1, 0.7 / reduced).unwrap();
    let cal =
        calibrate_extrapolation(&table, 1, albedo, g, target, ModelRule::CellAverages).unwrap();
    assert!((cal.k - 0.7).abs() < 1e-6, "{cal:?}");
    assert!((cal.z_b - 0.7 / reduced).abs() < 1e-6);
    assert!(cal.residual.abs() < 1e-9 * target && cal.slope > 0.0);
    assert_eq!(cal.k_stderr(), None);

    let top = image_model_exitance(&table, 1, K_MAX / reduced).unwrap();
    let bottom = image_model_exitance(&table, 1, 0.0).unwrap();
    assert!(matches!(
        calibrate_extrapolation(&table, 1, albedo, g, top * 1.01, ModelRule::CellAverages),
        Err(CalibrationError::TargetAboveRange { channel: 1, .. })
    ));
    assert!(matches!(
        calibrate_extrapolation(&table, 1, albedo, g, bottom * 0.99, ModelRule::CellAverages),
        Err(CalibrationError::TargetBelowRange { channel: 1, .. })
    ));
    assert!(matches!(
        calibrate_extrapolation(&table, 1, albedo, g, f64::NAN, ModelRule::CellAverages),
        Err(CalibrationError::InvalidTarget { .. })
    ));
    assert!(matches!(
        calibrate_extrapolation(&table, 0, albedo, 1.0, target, ModelRule::CellAverages),
        Err(CalibrationError::InvalidMedium { .. })
    ));
    let empty = Table::zeros(table.grids.clone());
    assert!(matches!(
        calibrate_extrapolation(&empty, 0, 0.0, 0.0, 0.0, ModelRule::CellAverages),
        Err(CalibrationError::Insensitive { .. })
    ));
}

#[test]
fn calibrate_for_table_runs_both_steps() {
    let table = small_table();
    let cal = calibrate_for_table(
        &table,
        [0.9; 3],
        [0.5; 3],
        [Canonical::HalfSpace { kill_radius: None }; 3],
        (40_000, 31),
        ExtrapolationProfile::Milne,
    )
    .unwrap();
    for c in &cal {
        let h = c.half_space.as_ref().unwrap();
        println!(
            "k = {:.4} ± {:.4}, R3 = {:.5} ± {:.5}",
            c.k,
            c.k_stderr().unwrap(),
            h.order3_plus.mean,
            h.order3_plus.stderr
        );
        assert!((0.0..=K_MAX).contains(&c.k) && c.residual.abs() < 1e-6 * c.target);
        assert_eq!(c.target, h.order3_plus.mean);
        assert!(c.k_stderr().unwrap().is_finite());
    }
    assert_eq!(cal[0].half_space, cal[2].half_space);
    assert!(matches!(
        calibrate_for_table(
            &table,
            [0.9, 1.0, 0.9],
            [0.5; 3],
            [Canonical::HalfSpace { kill_radius: None }; 3],
            (1000, 1),
            ExtrapolationProfile::Milne
        ),
        Err(CalibrationError::HalfSpace { channel: 1, .. })
    ));
}

/// The renderer's rule ([`lookup_model_exitance`]): on a table that is 1 in every cell, the lookup is 1 wherever
/// the grid covers a point, so without an image the reflectance is the closed-form integral
/// π ρ_max² · 2π · ∫₀¹ μ (1 − e^{−z_max/μ}) dμ (the μ integral by fine composite Gauss–Legendre). The two-point rule
/// per cell integrates e^{−d/μ} across the first z cells, steep at grazing μ: 1 % allows for that.
#[test]
fn the_lookup_rule_integrates_a_constant_table_exactly_enough_and_inverts() {
    let mut table = Table::zeros(small_table().grids.clone());
    for c in 0..3 {
        table.channel_mut(c).0.iter_mut().for_each(|v| *v = 1.0);
    }
    let g = &table.grids[0];
    let (rho_max, z_max) = (g.rho.max(), g.z.max());
    let mu_integral = integrate(|mu| mu * (1.0 - (-z_max / mu).exp()), 0.0, 1.0, 256);
    let exact = std::f64::consts::PI * rho_max * rho_max * 2.0 * std::f64::consts::PI * mu_integral;
    let none = lookup_model_exitance(&table, 0, f64::INFINITY).unwrap();
    println!("constant table: lookup rule {none:.6}, closed form {exact:.6}");
    assert!((none / exact - 1.0).abs() < 0.01, "{none} vs {exact}");

    // Monotone in z_b, and calibration with the lookup rule inverts it.
    let table = small_table();
    let (albedo, gg) = (0.9, 0.5);
    let reduced = 1.0 - albedo * gg;
    let values: Vec<f64> = [0.0, 0.25, 0.5, 1.0, 2.0]
        .iter()
        .map(|k| lookup_model_exitance(&table, 1, k / reduced).unwrap())
        .collect();
    assert!(values.windows(2).all(|w| w[0] < w[1]), "{values:?}");
    let target = lookup_model_exitance(&table, 1, 0.7 / reduced).unwrap();
    let cal = calibrate_extrapolation(&table, 1, albedo, gg, target, ModelRule::Lookup).unwrap();
    assert!((cal.k - 0.7).abs() < 1e-6, "{cal:?}");
    assert!(matches!(
        lookup_model_exitance(&table, 0, -1.0),
        Err(CalibrationError::InvalidExtrapolation(_))
    ));
}

/// The sphere's Monte Carlo against the half-space's: on a sphere of 10⁴ mfp radius at α = 0.9 the light that
/// leaves after 1, 2 and ≥ 3 scatterings does so within a few tens of mfp of the entry point, where the surface
/// departs from its tangent plane by under 0.05 mfp, so both agree within their combined errors (at 40 mfp the
/// curvature already adds 8 % to order 3+); the balance holds; the exit-position bins add up to the order ≥ 3
/// exitance; and spheres of 40 and 1 mfp let more light out than the half-space.
#[test]
fn the_sphere_monte_carlo_tends_to_the_half_space_and_balances() {
    let (albedo, g) = (0.9, 0.5);
    let half = half_space_exitance(albedo, g, None, 40_000, 41).unwrap();
    let sphere = sphere_exitance(albedo, g, 1e4, 40_000, 42).unwrap();
    for (name, a, b) in [
        ("order 1", half.order1, sphere.order1),
        ("order 2", half.order2, sphere.order2),
        ("order 3+", half.order3_plus, sphere.order3_plus),
    ] {
        let sigma = (a.stderr.powi(2) + b.stderr.powi(2)).sqrt();
        println!(
            "{name}: half-space {:.5} ± {:.5}, sphere {:.5} ± {:.5}",
            a.mean, a.stderr, b.mean, b.stderr
        );
        assert!((a.mean - b.mean).abs() < SIGMAS * sigma, "{name}");
    }
    for e in [&half, &sphere] {
        assert!(
            (e.balance.mean - 1.0).abs() < SIGMAS * e.balance.stderr + 1e-12,
            "{:?}",
            e.balance
        );
    }
    let binned: f64 = sphere.order3_plus_by_position.iter().sum();
    assert!((binned - sphere.order3_plus.mean).abs() < 1e-9);
    assert_eq!(half.order3_plus_by_position, [0.0; EXIT_POSITION_BINS]);
    let total = |e: &ExitanceEstimate| e.total.mean;
    for radius in [40.0, 1.0] {
        let small = sphere_exitance(albedo, g, radius, 40_000, 43).unwrap();
        assert!(total(&small) > total(&half) + SIGMAS * (small.total.stderr + half.total.stderr));
    }
    // α = 1 needs no kill radius in a sphere: every photon leaves, e^{−2R} of them unscattered along the
    // diameter (not counted in `total`, which starts at one scattering).
    let lossless = sphere_exitance(1.0, 0.0, 2.0, 4_000, 44).unwrap();
    assert!(lossless.absorbed.mean == 0.0 && lossless.dropped.mean == 0.0);
    let scattered = 1.0 - (-4.0f64).exp();
    assert!(
        (lossless.total.mean - scattered).abs() < SIGMAS * lossless.total.stderr,
        "{:?} vs {scattered}",
        lossless.total
    );
    assert!(matches!(
        sphere_exitance(albedo, g, 0.0, 1000, 1),
        Err(HalfSpaceError::InvalidSphereRadius(_))
    ));
}

/// The sphere's model integral on a table that is 1 wherever its grid covers a point, without an image: then
/// R3 = ∫_sphere dV ∫_4π e^{−s(x, w)} dω, which by the ray-tube identity dV dω = μ dA dω dt over the surface is
/// 4πR² · 2π ∫₀¹ μ (1 − e^{−2Rμ}) dμ = 8π²R² [1/2 − (1 − e^{−a}(1 + a))/a²], a = 2R (the chord at exit cosine μ is
/// 2Rμ). The model cuts the beam at its exit after the chord 2R (the renderer's default first flight), and the
/// exit's fresh source is on the grid too, so every J is 1 − e^{−2R} (0.95 here): the closed form takes that
/// factor. The quadrature cuts z at the sphere exactly and takes one midpoint per direction cell (16 × 8 here) for
/// a smooth escape factor: 1 % allows for that rule's error.
#[test]
fn the_sphere_model_integrates_a_constant_table_in_closed_form() {
    let radius = 1.5;
    let grid = Grid::warped(2.0 * radius, -2.0 * radius, 2.0 * radius, [16, 40, 16, 8]);
    let mut table = Table::zeros([grid.clone(), grid.clone(), grid]);
    for c in 0..3 {
        table.channel_mut(c).0.iter_mut().for_each(|v| *v = 1.0);
    }
    let a = 2.0 * radius;
    let exact = 8.0
        * PI
        * PI
        * radius
        * radius
        * (0.5 - (1.0 - (-a).exp() * (1.0 + a)) / (a * a))
        * (1.0 - (-a).exp());
    let model =
        sphere_model_exitance(&table, 0, f64::INFINITY, radius, DepthProfile::CONSTANT).unwrap();
    println!(
        "constant table on a sphere of {radius} mfp: quadrature {model:.5}, closed form {exact:.5}"
    );
    assert!((model / exact - 1.0).abs() < 0.01, "{model} vs {exact}");
    // An image subtracts (clamped at 0 per point), the more the nearer it is.
    let near = sphere_model_exitance(&table, 0, 0.1, radius, DepthProfile::CONSTANT).unwrap();
    let far = sphere_model_exitance(&table, 0, 10.0, radius, DepthProfile::CONSTANT).unwrap();
    assert!(near <= far && far <= model, "{near} {far} {model}");
    assert!(matches!(
        sphere_model_exitance(&table, 0, -1.0, radius, DepthProfile::CONSTANT),
        Err(CalibrationError::InvalidExtrapolation(_))
    ));
}

/// A table of one medium for every channel as msnet-precompute makes it for a sphere scene: extent and kill radius
/// = the sphere's diameter in mfp.
fn sphere_table(
    (albedo, g): (f64, f64),
    extent: f64,
    resolution: [usize; 4],
    photons: u64,
    seed: u64,
) -> Table {
    let config = msnet_table::precompute::PrecomputeConfig {
        albedo: [albedo; 3],
        g: [g; 3],
        grids: std::array::from_fn(|_| Grid::warped(extent, -extent, extent, resolution)),
        kill_radius: [Some(extent); 3],
        photons,
        seed,
    };
    msnet_table::precompute::precompute(&config, &|_| {})
        .unwrap()
        .table
}

/// The sphere's calibration on a 1 mm milk-like sphere (3.2 mfp, α = 0.999, isotropic): the fitted (k, blend)
/// reproduces the exact total order ≥ 3 exitance, and the exit distribution over the sphere much better than the
/// tilted plane alone (measured: an RMS log error of 0.02 against 0.10; asserted: under half).
#[test]
fn the_sphere_calibration_matches_the_total_and_the_exit_distribution() {
    let (albedo, g, radius) = (0.999, 0.0, 3.2);
    let table = sphere_table((albedo, g), 2.0 * radius, [32, 50, 16, 8], 20_000, 45);
    let exact = sphere_exitance(albedo, g, radius, 40_000, 46).unwrap();
    let cal = calibrate_sphere(
        &table,
        0,
        (albedo, g),
        radius,
        &exact,
        ExtrapolationProfile::Milne,
    )
    .unwrap();
    let (error, tilted_alone) = cal.position_error.unwrap();
    println!(
        "k = {:.4}, blend = {:.4}, exit-position error {error:.4} (tilted plane alone {tilted_alone:.4})",
        cal.k, cal.blend
    );
    assert!(cal.residual.abs() < 1e-6 * cal.target, "{cal:?}");
    assert!(cal.blend > 0.0 && cal.blend <= BLEND_MAX);
    assert!(error < 0.5 * tilted_alone, "{error} vs {tilted_alone}");
    let depth = DepthProfile {
        profile: ExtrapolationProfile::Milne,
        reduced_extinction: 1.0 - albedo * g,
    };
    let bins =
        sphere_model_exitance_by_position(&table, 0, (cal.z_b, cal.blend), radius, depth).unwrap();
    assert!((bins.iter().sum::<f64>() - cal.model).abs() < 1e-9 * cal.model);
}

/// Extreme spheres (DESIGN.md §8): optically tiny (0.05 mfp) and huge (10⁴ mfp) radii, albedo near 0 and exactly 1,
/// strong forward scattering: the sphere's calibration ends with finite constants in range (saturated where the
/// target is out of the model's reach) or a typed error, never a panic or a non-finite value.
#[test]
fn the_sphere_calibration_of_extreme_spheres_is_finite_or_a_clear_error() {
    for (albedo, g, radius) in [
        (0.01, 0.0, 1.0_f64),
        (0.9, 0.0, 0.05),
        (0.9, 0.0, 1e4),
        (1.0, 0.0, 2.0),
        (0.99, 0.95, 3.0),
    ] {
        let extent = (2.0 * radius).clamp(1.0, 200.0);
        let table = sphere_table((albedo, g), extent, [12, 16, 8, 4], 2_000, 47);
        let cases = [Canonical::Sphere { radius }; 3];
        match calibrate_for_table(
            &table,
            [albedo; 3],
            [g; 3],
            cases,
            (2_000, 48),
            ExtrapolationProfile::Milne,
        ) {
            Ok(cal) => {
                for c in &cal {
                    println!(
                        "albedo {albedo}, g {g}, radius {radius}: k {:.4}, blend {:.3}, saturated {}",
                        c.k, c.blend, c.saturated
                    );
                    assert!((0.0..=K_MAX).contains(&c.k) && (0.0..=BLEND_MAX).contains(&c.blend));
                    assert!(c.model.is_finite() && c.target.is_finite());
                }
            }
            Err(e) => {
                println!("albedo {albedo}, g {g}, radius {radius}: {e}");
                // Only a medium whose order ≥ 3 light the table does not resolve at all may fail, and it says so
                // (before the fix, the search divided by a zero slope and reported z_b = NaN).
                assert!(
                    albedo < 0.1 && matches!(e, CalibrationError::Insensitive { .. }),
                    "{e}"
                );
            }
        }
    }
}
