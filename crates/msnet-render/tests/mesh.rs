//! The path tracer on a triangle-mesh boundary against the same shape in closed form: the unit sphere as 8 192
//! triangles (`fixtures/meshes/sphere.obj`, 0.1 % of its volume short of the sphere's) renders every term as the
//! analytic sphere does, within the two renders' standard errors; a coarse mesh of the same sphere does not, so
//! the comparison can tell them apart.

mod common;

use msnet_render::{Method, MsSource, RenderScene, TERMS, Term};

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
