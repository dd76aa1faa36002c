//! The path tracer on a triangle-mesh boundary against the same shape in closed form: the unit sphere as 8 192
//! triangles (`fixtures/meshes/sphere.obj`, 0.1 % of its volume short of the sphere's) renders every term as the
//! analytic sphere does, within the two renders' standard errors; a coarse mesh of the same sphere does not, so
//! the comparison can tell them apart. Where a mesh sees itself, the fast method's camera walk stops where it
//! comes back to the medium, and orders 1 and 2 stay the path tracer's; its concave region is where it does.

mod common;

use glam::DVec3;
use msnet_render::{LowOrders, Method, MsSource, RenderConfig, RenderScene, TERMS, Term, render};
use msnet_table::grid::Grid;

const FRAMES: usize = 600;

/// The largest |a − b| / σ over the terms of two path-traced renders, and its term.
fn largest_z(a: &RenderScene, b: &RenderScene) -> (f64, Term) {
    let ra = common::run(a, Method::PathTrace, &TERMS, FRAMES, &MsSource::None, 1);
    let rb = common::run(b, Method::PathTrace, &TERMS, FRAMES, &MsSource::None, 2);
    TERMS
        .iter()
        .map(|&t| {
            let (sa, sb, se) = common::image_sums(&ra, &rb, t);
            ((sa - sb).abs() / se, t)
        })
        .fold(
            (0.0, Term::Surface),
            |best, z| if z.0 > best.0 { z } else { best },
        )
}

#[test]
fn the_path_tracer_renders_the_tessellated_sphere_as_the_analytic_sphere() {
    let analytic = RenderScene::new(&common::fixture("milk-sphere", 12));
    let mesh = RenderScene::new(&common::fixture("mesh-sphere", 12));
    // Five terms: |z| < 3.5 for all of them holds with probability 0.998 if the images agree.
    let (z, term) = largest_z(&analytic, &mesh);
    assert!(
        z < 3.5,
        "{term:?}: the mesh differs from the sphere by {z:.2} standard errors"
    );

    // 32 triangles (the octahedron subdivided once): 40 % of the volume short; its render must differ.
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("mesh-test");
    std::fs::create_dir_all(&dir).unwrap();
    let coarse = dir.join("coarse.obj");
    let mut bytes = Vec::new();
    msnet_artifacts::mesh::write_obj(
        &msnet_artifacts::mesh::tessellated_sphere([0.0; 3], 1.0, 1),
        &mut bytes,
    )
    .unwrap();
    std::fs::write(&coarse, bytes).unwrap();
    let scenes = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/scenes");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scenes.join("mesh-sphere.json")).unwrap())
            .unwrap();
    v["camera"]["width"] = 12.into();
    v["camera"]["height"] = 12.into();
    v["medium"]["boundary"]["file"] = coarse.display().to_string().into();
    let coarse_scene =
        RenderScene::new(&msnet_artifacts::scene::parse_scene(&v.to_string()).unwrap());
    let (z, term) = largest_z(&analytic, &coarse_scene);
    assert!(
        z > 10.0,
        "{term:?}: the coarse mesh is only {z:.2} standard errors off"
    );
}

/// On the blob (lit by a sphere light and the environment) and the torus, the fast method's camera walk for
/// orders 1 and 2 ends where it comes back to the medium after a scattering, and the ray from there is traced
/// on apart (`integrator::returning`), its emission past the medium counted by the walk. Orders 1 and 2 must
/// stay the path tracer's: image sums within 4 standard errors (from the frames' spread). The same seed without
/// the returning light gives another order 2, so the stop was taken.
#[test]
fn orders_1_and_2_stay_the_path_tracers_where_the_walk_stops_at_its_returns_to_the_medium() {
    // A J for the order ≥ 3 term; orders 1–2 do not use it.
    let g = Grid::warped(10.0, -10.0, 10.0, [16, 24, 8, 4]);
    let ms = MsSource::Network(Box::new(common::networks_on(&g, 0.3, 7)));
    let terms = [Term::Order1, Term::Order2];
    for (name, seed) in [("blob", 71), ("torus", 81)] {
        let s = RenderScene::new(&common::fixture(name, 16));
        assert!(s.self_visible, "{name} is not convex");
        let pt = common::run(&s, Method::PathTrace, &terms, 4096, &MsSource::None, seed);
        // With order 3+ asked for, which is what the walk's stops serve.
        let fast = |returning_light| {
            let config = RenderConfig {
                method: Method::Fast,
                terms: vec![Term::Order1, Term::Order2, Term::Order3Plus],
                frames: 2048,
                seed: seed + 1,
                low_orders: LowOrders::Path,
                returning_light,
                ..RenderConfig::default()
            };
            render(&s, &ms, &config, &|_| {})
        };
        let (with, without) = (fast(true), fast(false));
        for t in terms {
            let (a, b, se) = common::image_sums(&pt, &with, t);
            println!(
                "{name}, {t:?}: path tracer {a:.5}, fast {b:.5} ± {se:.5} (z = {:+.2})",
                (b - a) / se
            );
            assert!(
                (a - b).abs() < 4.0 * se,
                "{name}, {t:?}: {:.2} standard errors apart",
                (b - a) / se
            );
        }
        assert_ne!(
            with.mean(Term::Order2),
            without.mean(Term::Order2),
            "{name}: no walk came back"
        );
    }
}

/// The concave region is where the boundary the camera sees sees the medium: none on a sphere (analytic or
/// tessellated), and on the torus only points of the tube's inner half (nearer the axis than the tube's centre
/// circle), where the hole is.
#[test]
fn the_concave_region_is_the_torus_inner_half() {
    use msnet_render::regions::concave_pixels;
    for convex in ["milk-sphere", "mesh-sphere"] {
        let s = RenderScene::new(&common::fixture(convex, 24));
        assert!(!s.self_visible);
        assert!(!concave_pixels(&s).contains(&true), "{convex}");
    }
    let loaded = common::fixture("torus", 32);
    let s = RenderScene::new(&loaded);
    let (lo, hi) = loaded.mesh.as_ref().unwrap().bounds();
    // The torus's axis is its bounding box's thinnest side; the tube's radius is half of it.
    let extent: [f64; 3] = std::array::from_fn(|k| hi[k] - lo[k]);
    let axis = (0..3)
        .min_by(|&a, &b| extent[a].total_cmp(&extent[b]))
        .unwrap();
    let centre = DVec3::from(std::array::from_fn(|k| 0.5 * (lo[k] + hi[k])));
    let minor = 0.5 * extent[axis];
    let major = 0.5 * extent[(axis + 1) % 3] - minor;
    let concave = concave_pixels(&s);
    let mut count = 0;
    for (k, _) in concave.iter().enumerate().filter(|(_, c)| **c) {
        let d = s
            .camera
            .direction((k % 32) as f64 + 0.5, (k / 32) as f64 + 0.5);
        let (t0, _) =
            msnet_render::geometry::boundary_interval(&s.boundary, s.camera.origin, d).unwrap();
        let mut r = s.camera.origin + d * t0 - centre;
        r[axis] = 0.0;
        assert!(
            r.length() < major,
            "pixel {k}: {} from the axis, the tube's centre {major}",
            r.length()
        );
        count += 1;
    }
    assert!(count > 10, "{count} concave pixels");
}
