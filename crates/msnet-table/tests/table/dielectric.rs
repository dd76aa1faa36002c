//! The canonical cases behind a dielectric boundary (msnet_table::boundary::dielectric): at index 1 the walk is the
//! matched one draw for draw; Fresnel's reflection loses no power (a non-absorbing sphere sends out all it lets
//! in, less what the walks drop); and it keeps light in, so more of it leaves after three scatterings or more.

use msnet_table::boundary::{Canonical, canonical_exitance, canonical_exitance_through};

#[test]
fn at_index_one_the_dielectric_walk_is_the_matched_one() {
    for case in [
        Canonical::Sphere { radius: 3.0 },
        Canonical::HalfSpace {
            kill_radius: Some(40.0),
        },
    ] {
        let a = canonical_exitance(0.95, 0.3, case, 20_000, 5).unwrap();
        let b = canonical_exitance_through(0.95, 0.3, case, 1.0, 20_000, 5).unwrap();
        assert_eq!(a, b, "{case:?}");
    }
}

#[test]
fn fresnel_reflection_keeps_the_power_and_moves_it_to_higher_orders() {
    let case = Canonical::Sphere { radius: 2.0 };
    let matched = canonical_exitance(1.0, 0.0, case, 40_000, 9).unwrap();
    for ior in [1.35, 1.5, 0.75] {
        let e = canonical_exitance_through(1.0, 0.0, case, ior, 40_000, 9).unwrap();
        // Every photon leaves after scattering, is dropped at the scattering cap, is absorbed (none at albedo
        // 1), or crosses unscattered: along the diameter, e^-4 of them, less the few that Fresnel's R at normal
        // incidence turns back (a binomial count: its standard error is √(p/N)).
        let out = e.order1.mean + e.order2.mean + e.order3_plus.mean;
        let r = ((ior - 1.0) / (ior + 1.0)).powi(2);
        let unscattered = (-4.0f64).exp() * (1.0 - r);
        let se = (unscattered / 40_000.0).sqrt();
        assert!(e.absorbed.mean.abs() < 1e-12, "{e:?}");
        assert!(
            (out + e.dropped.mean + unscattered - 1.0).abs() < 5.0 * se,
            "n = {ior}: {out} + {} + {unscattered} (± {se})",
            e.dropped.mean
        );
        // Reflected back in (totally, beyond the critical angle, where the medium is the denser side), light
        // scatters more before it leaves: order 3+ gains against the matched sphere by many standard errors.
        if ior < 1.0 {
            continue;
        }
        let gain = e.order3_plus.mean - matched.order3_plus.mean;
        let se = e.order3_plus.stderr.hypot(matched.order3_plus.stderr);
        assert!(
            gain > 5.0 * se,
            "n = {ior}: order 3+ {} against {} (± {se})",
            e.order3_plus.mean,
            matched.order3_plus.mean
        );
    }
    assert!(canonical_exitance_through(1.0, 0.0, case, f64::NAN, 1000, 1).is_err());
}
