//! The pure part of the pipeline's plan (DESIGN.md §9): what a scene needs, which renders the error-against-time
//! series makes and which it leaves out and why, and the fast method's choices as the plan states them. No IO.

use msnet_artifacts::scene::{Boundary, LoadedScene};
use msnet_medium::Rgb;

/// `msnet_render::INDIRECT_FAST_FROM_TRANSPORT_SIZE`, the transport optical size from which `--indirect auto` takes the
/// fast method's own indirect estimator; repeated here because xtask runs the renderer as a binary and does not link it.
const INDIRECT_FAST_FROM_TRANSPORT_SIZE: f64 = 20.0;

/// Orders ≥ 3 are left out when their estimated share of order 1 is below this (see [`order3_estimate`]).
pub const MS_NEGLIGIBLE: f64 = 0.02;

/// What a scene needs (DESIGN.md §9), from its own coefficients and size.
#[derive(Debug, Clone, PartialEq)]
pub struct Needs {
    /// Whether the medium scatters at all (a pure absorber has only the surface term).
    pub scattering: bool,
    /// Cauchy's mean chord 4V/S (scene units).
    pub chord: f64,
    /// The estimated share of orders ≥ 3 relative to order 1 ([`order3_estimate`]).
    pub order3_share: f64,
    /// Whether the order ≥ 3 term (and so the table and networks) is needed: scattering and a share above
    /// [`MS_NEGLIGIBLE`].
    pub order3: bool,
    /// Whether light can pass between the planes and the medium or between two planes (the indirect term): a
    /// plane and a scattering medium, or two planes.
    pub indirect: bool,
    /// Whether the boundary is a dielectric one: the fast method then takes camera paths and camera-driven entry
    /// points, and the light-path methods (VRLs for all orders, the paper's) are left out.
    pub dielectric: bool,
}

/// The pure part of the plan: what the scene needs.
pub fn scene_needs(loaded: &LoadedScene) -> Needs {
    let scattering = loaded.medium.sigma_s().iter().any(|&v| v > 0.0);
    let chord = loaded.filled().mean_chord();
    let order3_share = order3_estimate(loaded.medium.albedo(), loaded.medium.sigma_t(), chord);
    let planes = loaded.scene.surfaces.len();
    Needs {
        scattering,
        chord,
        order3_share,
        order3: scattering && order3_share >= MS_NEGLIGIBLE,
        indirect: (scattering && planes > 0) || planes > 1,
        dielectric: loaded.dielectric_ior().is_some(),
    }
}

/// Why the pipeline leaves the light-path methods out behind a dielectric boundary.
pub const LIGHT_PATHS_DO_NOT_REFRACT: &str = "their light paths do not refract: behind a dielectric boundary the fast method takes camera paths and camera-driven entry points";

/// A render of the error-against-time series: its name and msnet-render flags.
pub type Method = (&'static str, Vec<String>);
/// A render left out, and why.
pub type Skip = (&'static str, &'static str);

/// The renders of the error-against-time series (name, msnet-render flags) and the renders left out with why,
/// from what the scene needs; `ms_args` gives the flags of an order-3+ source (table, decoded, network).
pub fn render_methods(
    needs: &Needs,
    ms_args: impl Fn(&str) -> Vec<String>,
) -> (Vec<Method>, Vec<Skip>) {
    let flags = |f: &[&str]| f.iter().map(|v| v.to_string()).collect::<Vec<_>>();
    let mut methods = vec![("pt", flags(&["--method", "pt"]))];
    let mut skips = Vec::new();
    if needs.order3 {
        // VRLs for all orders (Novák et al. 2012): the paper's comparison, no precomputation.
        // One light path per frame: every path carries all its bounces as VRLs, so a frame of 64 would take
        // minutes in an optically thick medium and overshoot the smallest time budget.
        if needs.dielectric {
            skips.push(("vrl-all, paper+network", LIGHT_PATHS_DO_NOT_REFRACT));
        } else {
            methods.push((
                "vrl-all",
                flags(&["--ms", "vrl", "--light-paths", "1", "--low-orders", "vrl"]),
            ));
        }
        for (name, ms) in [
            ("vrl+table", "table"),
            ("vrl+decoded", "decoded"),
            ("vrl+network", "network"),
        ] {
            methods.push((name, ms_args(ms)));
        }
        // The paper's method as published: the infinite-medium model from the light paths' entry points, single
        // scattering and VRLs for orders 1 and 2.
        if !needs.dielectric {
            let mut paper = ms_args("network");
            paper.extend(PAPER_FLAGS.iter().map(|f| f.to_string()));
            methods.push(("paper+network", paper));
        }
    } else if needs.scattering {
        let orders = if needs.indirect {
            "surface,1,2,indirect"
        } else {
            "surface,1,2"
        };
        methods.push(("vrl", flags(&["--orders", orders])));
        skips.push((
            "vrl+table / decoded / network",
            "orders >= 3 negligible: the fast method renders surfaces, orders 1 and 2 only",
        ));
    } else {
        let orders = if needs.indirect {
            "surface,indirect"
        } else {
            "surface"
        };
        methods.push(("vrl", flags(&["--orders", orders])));
        skips.push((
            "vrl orders 1, 2, 3+",
            "no scattering: the surface term seen through the absorber is all there is",
        ));
    }
    (methods, skips)
}

/// msnet-render's flags for the paper's configuration of the fast method (which leaves out the light between the
/// planes and the medium).
pub const PAPER_FLAGS: [&str; 8] = [
    "--orders",
    "surface,1,2,3+",
    "--ms-boundary",
    "infinite",
    "--ms-sources",
    "light",
    "--low-orders",
    "vrl",
];

/// What the fast method will use for this scene and why (the renderer's own rules, stated in the plan).
pub fn model_plan(loaded: &LoadedScene, chord: f64) -> String {
    let sigma_t = loaded.medium.sigma_t();
    let optical = sigma_t.iter().sum::<f64>() / 3.0 * chord;
    let low = if optical >= 1.0 {
        format!(
            "camera paths cut after two scatterings (optical size sigma_t x mean chord = {optical:.2} mfp >= 1: measured 0.044 vs 0.89 relative RMSE for VRLs at 2 s on the thick sphere)"
        )
    } else if !loaded.scene.surfaces.is_empty() {
        format!(
            "camera paths cut after two scatterings (optical size {optical:.2} mfp < 1, but with planes, which are most of the image and want frames: on the thin slab's floor the full image at 4 s measured 0.022 for paths vs 0.031 for VRLs)"
        )
    } else {
        format!(
            "single scattering + VRLs (optical size {optical:.2} mfp < 1 and no planes: on the thin slab without its floor VRLs measured 0.048 vs 0.117 for camera paths at 4 s)"
        )
    };
    let reduced = loaded
        .medium
        .sigma_t()
        .iter()
        .zip(loaded.medium.sigma_s().iter())
        .zip(loaded.medium.g().iter())
        .map(|((t, s), g)| t - g * s)
        .sum::<f64>()
        / 3.0
        * chord;
    let indirect = if loaded.scene.surfaces.is_empty() {
        String::new()
    } else if reduced >= INDIRECT_FAST_FROM_TRANSPORT_SIZE {
        format!(
            "; the indirect term by its own estimator with J (transport optical size sigma_t' x mean chord = {reduced:.1} >= 20: on the thick sphere, 34, it measured 0.075 against 0.084 for the path tracer's estimator at 4 s)"
        )
    } else {
        format!(
            "; the indirect term by the path tracer's estimator restricted to it (transport optical size sigma_t' x mean chord = {reduced:.1} < 20: camera paths are short there; measured at 4 s, 0.076 against 0.090 on the 1 mm milk sphere, 0.41 against 0.77 on the forward box)"
        )
    };
    let shape = match loaded.scene.medium.boundary {
        Boundary::Sphere { .. } => {
            "a sphere: one image about the tilted tangent plane; k and the tilt blend calibrated by precompute against an exact simulation of this sphere (total and exit distribution), k carried to oblique beams by the same simulation at five incidence angles; z_b following the Milne depth profile; each source's beam cut where it leaves the medium; in table.json"
        }
        Boundary::Mesh { .. } => {
            "a triangle mesh: one image about the tilted tangent plane at the boundary point nearest the receiver (found through the mesh's hierarchy); k and the tilt blend calibrated by precompute against an exact simulation of a sphere of the mesh's mean chord 4V/S (radius 3/4 of it), k carried to oblique beams at five incidence angles; z_b following the Milne depth profile; each source's beam cut where it leaves the medium; camera-driven entry points from probe lines with every crossing of the mesh as a candidate; in table.json"
        }
        Boundary::Box { .. } => {
            "a box: images about the entry face and the receiver's two nearest faces, and their wedges; k calibrated by precompute against an exact half-space simulation, at normal and five oblique incidence angles; z_b following the Milne depth profile; each source's beam cut where it leaves the medium; in table.json"
        }
    };
    let lights_inside = loaded.scene.lights.iter().any(|l| match l {
        msnet_artifacts::scene::LightDesc::Point { position, .. }
        | msnet_artifacts::scene::LightDesc::Spot { position, .. } => {
            loaded.filled().contains(*position)
        }
        // Area lights lie outside the medium (the scene loader checks), light from infinity too.
        _ => false,
    });
    let sources = if lights_inside {
        "the light paths' entry points (a light inside the medium: camera-driven entry sampling needs all light to enter through the boundary)"
    } else {
        "entry points sampled around each camera segment (camera-driven, 4 per pixel and frame)"
    };
    if let Some(n) = loaded.dielectric_ior() {
        return format!(
            "fast method behind the dielectric boundary (index {n}): the camera ray reflected or refracted by Fresnel's odds where it meets the boundary, each straight piece inside a camera segment; orders 1-2 and the indirect term by the path tracer's walk (which refracts); order >= 3 with the boundary-aware image model ({shape}; k scaled per channel by precompute's calibration behind the dielectric boundary, the same exact simulation with Fresnel's reflection), sources: entry points sampled around each camera segment, each the power the boundary transmits along the refracted direction. The light-path methods (vrl-all, the paper's) are left out: their light paths do not refract."
        );
    }
    let returning = if loaded.mesh.as_ref().is_some_and(|m| !m.is_convex()) {
        "; the light that leaves the medium and comes back to it (the mesh is not convex) gathered where the camera walk comes back to the medium and at every entry point (msnet-render --returning-light; on the thick torus it took order 3+ from 0.970 / 0.841 of the path tracer's to 1.002 / 0.941, interior / silhouette)"
    } else {
        ""
    };
    format!(
        "fast method: orders 1-2 by {low}{indirect}; order >= 3 with the boundary-aware image model ({shape}), sources: {sources}{returning}; exact first bounces K = 1 (msnet-render --exact-bounces K > 1 traces the first K bounces and takes the table from the K-th scattering vertex, but needs the light paths' sources, about 30x the camera-driven sources' cost per frame, and on the forward box, the scene it was meant for, moved order 3+ only from 1.155 / 1.135 / 1.118 of the path tracer's to 1.128 / 1.119 / 1.101 at K = 2, with K = 3 and 5 no better and 6-9x noisier); every render but the gate's draws each pixel's random numbers from an Owen-scrambled Sobol sequence, a window of dimensions per estimator (msnet-render --sampler; on this scene at 4 s it took the networks' error from 0.037 to 0.022, path tracing's from 0.070 to 0.068). The paper's model (infinite medium, light-path sources, VRLs) is rendered as paper+network for comparison."
    )
}

/// The share of orders ≥ 3 relative to order 1, estimated as (α (1 − e^(−σt ℓ̄)))² for the worst channel: each
/// further order needs the light to scatter once more (probability α) before leaving along a typical chord ℓ̄.
pub fn order3_estimate(albedo: Rgb, sigma_t: Rgb, chord: f64) -> f64 {
    (0..3)
        .map(|c| (albedo[c] * (1.0 - (-sigma_t[c] * chord).exp())).powi(2))
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::files::workspace_root;

    fn fixture(name: &str) -> msnet_artifacts::scene::LoadedScene {
        msnet_artifacts::scene::load_scene(
            &workspace_root().join(format!("fixtures/scenes/{name}.json")),
        )
        .unwrap()
    }

    fn names(needs: &Needs) -> Vec<&'static str> {
        render_methods(needs, |ms| vec![ms.to_string()])
            .0
            .into_iter()
            .map(|m| m.0)
            .collect()
    }

    #[test]
    fn an_absorber_needs_only_the_surface_term() {
        let needs = scene_needs(&fixture("absorber"));
        assert!(!needs.scattering && !needs.order3);
        assert_eq!(names(&needs), ["pt", "vrl"]);
        let (methods, skips) = render_methods(&needs, |ms| vec![ms.to_string()]);
        assert_eq!(methods[1].1, ["--orders", "surface"]);
        assert!(skips[0].1.contains("no scattering"));
    }

    #[test]
    fn an_optically_thin_slab_skips_the_order_3_term() {
        let needs = scene_needs(&fixture("thin-slab"));
        assert!(needs.scattering && !needs.order3, "{needs:?}");
        assert!(needs.order3_share < MS_NEGLIGIBLE);
        let (methods, skips) = render_methods(&needs, |ms| vec![ms.to_string()]);
        assert_eq!(
            methods[1],
            (
                "vrl",
                vec!["--orders".to_string(), "surface,1,2,indirect".to_string()]
            )
        );
        assert!(skips[0].1.contains("negligible"));
    }

    #[test]
    fn a_thick_object_gets_every_method_and_the_papers() {
        for name in ["thick-sphere", "thick-box", "milk-sphere"] {
            let needs = scene_needs(&fixture(name));
            assert!(needs.order3, "{name}: {needs:?}");
            assert_eq!(
                names(&needs),
                [
                    "pt",
                    "vrl-all",
                    "vrl+table",
                    "vrl+decoded",
                    "vrl+network",
                    "paper+network"
                ]
            );
            let (methods, skips) = render_methods(&needs, |ms| vec![ms.to_string()]);
            assert!(skips.is_empty());
            assert_eq!(methods[5].1[0], "network");
            assert!(methods[5].1.ends_with(&PAPER_FLAGS.map(String::from)));
        }
    }
}
