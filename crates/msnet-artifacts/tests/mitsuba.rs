//! Mitsuba 3 XML scenes: every fixture written as XML and read back is the same scene; a hand-written file of
//! every supported element reads into the values worked out by hand; what is outside the subset is refused by
//! element, plugin and line.

use std::path::{Path, PathBuf};

use msnet_artifacts::scene::mitsuba::write_mitsuba;
use msnet_artifacts::scene::{
    Boundary, LightDesc, LoadedScene, SceneError, SurfaceDesc, load_scene, parse_mitsuba_scene_in,
};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/scenes")
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300)
}

fn close3(what: &str, a: [f64; 3], b: [f64; 3]) {
    assert!(
        (0..3).all(|k| close(a[k], b[k])),
        "{what}: {a:?} against {b:?}"
    );
}

/// A light as its kind and every number it holds.
fn light_numbers(l: &LightDesc) -> (&'static str, Vec<f64>) {
    let mut v = Vec::new();
    let kind = match *l {
        LightDesc::Point {
            position,
            intensity,
        } => {
            v.extend(position.iter().chain(&intensity));
            "point"
        }
        LightDesc::Spot {
            position,
            direction,
            cutoff_deg,
            intensity,
        } => {
            let len = direction.iter().map(|x| x * x).sum::<f64>().sqrt();
            v.extend(position.iter().chain(&direction.map(|x| x / len)));
            v.extend([cutoff_deg].iter().chain(&intensity));
            "spot"
        }
        LightDesc::Directional {
            direction,
            irradiance,
        } => {
            v.extend(direction.iter().chain(&irradiance));
            "directional"
        }
        LightDesc::Sphere {
            center,
            radius,
            radiance,
        } => {
            v.extend(center.iter().chain(&[radius]).chain(&radiance));
            "sphere"
        }
        LightDesc::Quad {
            corner,
            edge_u,
            edge_v,
            radiance,
        } => {
            v.extend(corner.iter().chain(&edge_u).chain(&edge_v).chain(&radiance));
            "quad"
        }
        LightDesc::Environment { radiance } => {
            v.extend(radiance);
            "environment"
        }
    };
    (kind, v)
}

/// Two loaded scenes describe the same picture: camera, resolved medium, interface, boundary (a mesh: the same
/// triangles), lights and surfaces (as rectangles) equal to 1e-12.
fn assert_same_scene(name: &str, a: &LoadedScene, b: &LoadedScene) {
    let (ca, cb) = (&a.scene.camera, &b.scene.camera);
    close3(&format!("{name} camera.origin"), ca.origin, cb.origin);
    let dir = |c: &msnet_artifacts::scene::CameraDesc| {
        let d: [f64; 3] = std::array::from_fn(|k| c.target[k] - c.origin[k]);
        let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        d.map(|x| x / len)
    };
    close3(&format!("{name} camera direction"), dir(ca), dir(cb));
    assert!(close(ca.fov_y_deg, cb.fov_y_deg), "{name} fov");
    assert_eq!((ca.width, ca.height), (cb.width, cb.height), "{name}");
    let (ma, mb) = (&a.medium, &b.medium);
    close3(&format!("{name} sigma_s"), ma.sigma_s().0, mb.sigma_s().0);
    close3(&format!("{name} sigma_a"), ma.sigma_a().0, mb.sigma_a().0);
    close3(&format!("{name} g"), ma.g().0, mb.g().0);
    assert_eq!(a.dielectric_ior(), b.dielectric_ior(), "{name} interface");
    match (&a.scene.medium.boundary, &b.scene.medium.boundary) {
        (Boundary::Mesh { .. }, Boundary::Mesh { .. }) => {
            let (x, y) = (a.mesh.as_ref().unwrap(), b.mesh.as_ref().unwrap());
            assert_eq!(x.triangles, y.triangles, "{name} mesh triangles");
            for (p, q) in x.vertices.iter().zip(&y.vertices) {
                close3(&format!("{name} mesh vertex"), *p, *q);
            }
        }
        (x, y) => assert_eq!(x, y, "{name} boundary"),
    }
    assert_eq!(a.scene.lights.len(), b.scene.lights.len(), "{name} lights");
    for (la, lb) in a.scene.lights.iter().zip(&b.scene.lights) {
        let ((ka, va), (kb, vb)) = (light_numbers(la), light_numbers(lb));
        assert_eq!(ka, kb, "{name} light kind");
        assert!(
            va.iter()
                .zip(&vb)
                .all(|(x, y)| close(*x, *y) || (x - y).abs() < 1e-15),
            "{name} {ka} light: {va:?} against {vb:?}"
        );
    }
    assert_eq!(a.scene.surfaces.len(), b.scene.surfaces.len(), "{name}");
    for (sa, sb) in a.scene.surfaces.iter().zip(&b.scene.surfaces) {
        let ((pa, ua, va), (pb, ub, vb)) = (sa.center_and_half_edges(), sb.center_and_half_edges());
        for (what, x, y) in [("centre", pa, pb), ("u", ua, ub), ("v", va, vb)] {
            assert!(
                (0..3).all(|k| (x[k] - y[k]).abs() <= 1e-12 * (1.0 + x[k].abs())),
                "{name} surface {what}: {x:?} against {y:?}"
            );
        }
        close3(&format!("{name} albedo"), sa.albedo(), sb.albedo());
    }
}

#[test]
fn every_fixture_round_trips_through_mitsuba_xml() {
    let dir = fixtures();
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let loaded = load_scene(&path).unwrap();
        let xml = write_mitsuba(&loaded, None, 64).unwrap();
        let back = parse_mitsuba_scene_in(&xml, Some(&dir))
            .unwrap_or_else(|e| panic!("{name}: {e}\n{xml}"));
        assert_same_scene(&name, &loaded, &back);
        assert_eq!(back.defaults.frames, Some(64));
        assert_eq!(back.defaults.max_depth, Some(-1));
        count += 1;
    }
    assert!(count >= 10, "{count} fixtures");
}

/// Every supported element once, with `<default>`s, `$names`, ids and refs; the expected values worked out by
/// hand from Mitsuba's definitions.
const EVERY_ELEMENT: &str = r#"<?xml version="1.0"?>
<scene version="3.0.0">
    <default name="spp" value="32"/>
    <default name="res" value="40"/>
    <integrator type="volpathmis">
        <integer name="max_depth" value="12"/>
        <boolean name="hide_emitters" value="false"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="60"/>
        <string name="fov_axis" value="x"/>
        <transform name="to_world">
            <lookat origin="0, 1, 5" target="0, 1, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="20"/>
            <rfilter type="gaussian"/>
        </film>
    </sensor>
    <medium type="homogeneous" id="milk">
        <rgb name="sigma_t" value="0.5, 1, 0.25"/>
        <float name="scale" value="4"/>
        <rgb name="albedo" value="0.9 0.8 0.5"/>
        <phase type="hg"><float name="g" value="0.3"/></phase>
    </medium>
    <bsdf type="dielectric" id="glass">
        <float name="int_ior" value="1.5"/>
        <string name="ext_ior" value="water"/>
    </bsdf>
    <shape type="cube">
        <transform name="to_world">
            <scale x="1" y="0.5" z="2"/>
            <translate x="0" y="1" z="0"/>
        </transform>
        <ref id="glass"/>
        <ref name="interior" id="milk"/>
    </shape>
    <emitter type="point">
        <point name="position" x="1" y="4" z="2"/>
        <rgb name="intensity" value="10, 20, 30"/>
    </emitter>
    <emitter type="spot">
        <transform name="to_world"><lookat origin="0, 5, 0" target="0, 0, 0" up="1, 0, 0"/></transform>
        <float name="cutoff_angle" value="30"/>
        <float name="beam_width" value="30"/>
        <spectrum name="intensity" value="7"/>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="0, -1, 0"/>
        <float name="irradiance" value="2"/>
    </emitter>
    <emitter type="constant"><rgb name="radiance" value="0.1, 0.2, 0.3"/></emitter>
    <shape type="sphere">
        <point name="center" value="3, 3, 3"/>
        <float name="radius" value="0.5"/>
        <emitter type="area"><rgb name="radiance" value="5, 5, 5"/></emitter>
        <bsdf type="diffuse"><rgb name="reflectance" value="0, 0, 0"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.5" y="0.25"/>
            <rotate x="1" angle="90"/>
            <translate y="6"/>
        </transform>
        <emitter type="area"><rgb name="radiance" value="8, 8, 8"/></emitter>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="4" y="3" z="1"/>
            <rotate x="1" angle="-90"/>
            <translate value="0, -1, 0"/>
        </transform>
        <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.4"/></bsdf></bsdf>
    </shape>
</scene>
"#;

fn near3(what: &str, a: [f64; 3], b: [f64; 3]) {
    assert!(
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12),
        "{what}: {a:?} against {b:?}"
    );
}

#[test]
fn a_file_of_every_supported_element_reads_as_worked_out_by_hand() {
    let s = parse_mitsuba_scene_in(EVERY_ELEMENT, None).unwrap();
    assert_eq!(s.defaults.frames, Some(32));
    assert_eq!(s.defaults.max_depth, Some(12));
    // The gaussian filter and hide_emitters are noted.
    assert_eq!(s.defaults.notes.len(), 2, "{:?}", s.defaults.notes);
    let cam = &s.scene.camera;
    assert_eq!((cam.width, cam.height), (40, 20));
    near3("camera origin", cam.origin, [0.0, 1.0, 5.0]);
    near3("camera target", cam.target, [0.0, 1.0, 4.0]);
    near3("camera up", cam.up, [0.0, 1.0, 0.0]);
    // 60° across 40 pixels is 2 atan(tan 30° / 2) over 20.
    let fov_y = 2.0 * (30f64.to_radians().tan() * 0.5).atan();
    assert!((cam.fov_y_deg - fov_y.to_degrees()).abs() < 1e-12);
    // σt = (2, 4, 1), albedo (0.9, 0.8, 0.5).
    near3("sigma_s", s.medium.sigma_s().0, [1.8, 3.2, 0.5]);
    near3("sigma_a", s.medium.sigma_a().0, [0.2, 0.8, 0.5]);
    near3("g", s.medium.g().0, [0.3; 3]);
    assert_eq!(s.dielectric_ior(), Some(1.5 / 1.3330));
    assert_eq!(
        s.scene.medium.boundary,
        Boundary::Box {
            min: [-1.0, 0.5, -2.0],
            max: [1.0, 1.5, 2.0]
        }
    );
    let lights = &s.scene.lights;
    assert_eq!(lights.len(), 6);
    assert_eq!(
        lights[0],
        LightDesc::Point {
            position: [1.0, 4.0, 2.0],
            intensity: [10.0, 20.0, 30.0]
        }
    );
    let LightDesc::Spot {
        position,
        direction,
        cutoff_deg,
        intensity,
    } = lights[1]
    else {
        panic!("{:?}", lights[1])
    };
    near3("spot position", position, [0.0, 5.0, 0.0]);
    near3("spot direction", direction, [0.0, -1.0, 0.0]);
    assert_eq!((cutoff_deg, intensity), (30.0, [7.0; 3]));
    assert_eq!(
        lights[2],
        LightDesc::Directional {
            direction: [0.0, -1.0, 0.0],
            irradiance: [2.0; 3]
        }
    );
    assert_eq!(
        lights[3],
        LightDesc::Environment {
            radiance: [0.1, 0.2, 0.3]
        }
    );
    assert_eq!(
        lights[4],
        LightDesc::Sphere {
            center: [3.0; 3],
            radius: 0.5,
            radiance: [5.0; 3]
        }
    );
    // [-1, 1]² scaled to 1 × 0.5, turned 90° about x (its +z normal to −y), lifted to y = 6: it faces down.
    let LightDesc::Quad {
        corner,
        edge_u,
        edge_v,
        radiance,
    } = lights[5]
    else {
        panic!("{:?}", lights[5])
    };
    near3("quad corner", corner, [-0.5, 6.0, -0.25]);
    near3("quad edge_u", edge_u, [1.0, 0.0, 0.0]);
    near3("quad edge_v", edge_v, [0.0, 0.0, 0.5]);
    assert_eq!(radiance, [8.0; 3]);
    // Faces down: edge_u × edge_v = (0, -0.5, 0).
    let SurfaceDesc::Rectangle {
        corner,
        edge_u,
        edge_v,
        albedo,
    } = s.scene.surfaces[0]
    else {
        panic!("{:?}", s.scene.surfaces[0])
    };
    // 8 × 6 turned −90° about x: its normal +z goes to +y, its y edge to −z.
    near3("floor corner", corner, [-4.0, -1.0, 3.0]);
    near3("floor edge_u", edge_u, [8.0, 0.0, 0.0]);
    near3("floor edge_v", edge_v, [0.0, 0.0, -6.0]);
    assert_eq!(albedo, [0.4; 3]);
}

/// The problem a text is refused with (no scene loads).
fn refusal(text: &str) -> String {
    match parse_mitsuba_scene_in(text, None) {
        Err(SceneError::Xml(e)) => e.to_string(),
        Err(e) => format!("not an XML error: {e}"),
        Ok(_) => "loaded".into(),
    }
}

/// EVERY_ELEMENT with `from` replaced by `to` (which must occur).
fn variant(from: &str, to: &str) -> String {
    assert!(EVERY_ELEMENT.contains(from), "{from}");
    EVERY_ELEMENT.replacen(from, to, 1)
}

#[test]
fn what_is_outside_the_subset_is_refused_by_element_and_line() {
    let line_of =
        |text: &str, needle: &str| text[..text.find(needle).unwrap()].matches('\n').count() + 1;
    let cases = [
        (
            variant(
                r#"<bsdf type="diffuse"><rgb name="reflectance" value="0.4"/></bsdf>"#,
                r#"<bsdf type="roughplastic"/>"#,
            ),
            r#"<bsdf type="roughplastic"/>"#,
            "is not supported",
        ),
        (
            variant(
                r#"<float name="scale" value="4"/>"#,
                r#"<float name="scale" value="4"/><texture type="bitmap" name="albedo"/>"#,
            ),
            r#"<texture type="bitmap" name="albedo"/>"#,
            "is not supported",
        ),
        (
            variant(
                "<emitter type=\"constant\">",
                r#"<shape type="sphere"><ref name="interior" id="milk"/><bsdf type="null"/></shape><emitter type="constant">"#,
            ),
            r#"<shape type="sphere"><ref name="interior""#,
            "a second medium",
        ),
        (
            variant(r#"<float name="beam_width" value="30"/>"#, ""),
            r#"<emitter type="spot">"#,
            "soft edge",
        ),
        (
            variant(r#"value="$spp""#, r#"value="$samples""#),
            r#"value="$samples""#,
            "$samples has no <default",
        ),
        (
            variant(r#"<emitter type="constant">"#, r#"<emitter type="envmap">"#),
            r#"<emitter type="envmap">"#,
            "is not supported",
        ),
        (
            variant(
                r#"<rotate x="1" angle="-90"/>"#,
                r#"<rotate x="1" angle="-90"/><skew/>"#,
            ),
            "<skew/>",
            "is not supported",
        ),
        (
            variant(
                r#"<scale x="1" y="0.5" z="2"/>"#,
                r#"<rotate y="1" angle="30"/>"#,
            ),
            r#"<shape type="cube">"#,
            "rotated cube",
        ),
        (
            variant(r#"<ref id="glass"/>"#, ""),
            r#"<shape type="cube">"#,
            "needs a <bsdf type=\"null\">",
        ),
    ];
    for (text, at, expected) in &cases {
        let message = refusal(text);
        let line = line_of(text, at);
        assert!(
            message.starts_with(&format!("line {line}: ")) && message.contains(expected),
            "expected line {line} and {expected:?}, got {message:?}"
        );
    }
    assert!(refusal("<scene version=\"3.0.0\"><shape").starts_with("line 1: not well-formed XML"));
    assert!(refusal("<scene version=\"0.6.0\"/>").contains("only Mitsuba 2 and 3"));
    assert!(refusal("<scene version=\"3.0.0\"/>").contains("no <sensor>"));
}

#[test]
fn a_mesh_under_a_rotation_keeps_its_transform() {
    let dir = fixtures();
    let text = format!(
        r#"<scene version="3.0.0">
    <sensor type="perspective"><float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 0, 6" target="0, 0, 0" up="0, 1, 0"/></transform>
    </sensor>
    <shape type="obj">
        <string name="filename" value="{}"/>
        <transform name="to_world"><rotate y="1" angle="90"/><scale value="2"/><translate value="1, 0, 0"/></transform>
        <bsdf type="null"/>
        <medium type="homogeneous" name="interior"><float name="sigma_t" value="3"/></medium>
    </shape>
</scene>"#,
        dir.join("../meshes/torus.obj").display()
    );
    let s = parse_mitsuba_scene_in(&text, None).unwrap();
    let Boundary::Mesh { to_world, .. } = &s.scene.medium.boundary else {
        panic!()
    };
    let m = to_world.unwrap();
    // x → −z (90° about y), doubled, moved by +1 in x.
    near3("row 0", [m[0][0], m[0][1], m[0][2]], [0.0, 0.0, 2.0]);
    near3("row 2", [m[2][0], m[2][1], m[2][2]], [-2.0, 0.0, 0.0]);
    assert_eq!([m[0][3], m[1][3], m[2][3]], [1.0, 0.0, 0.0]);
    // Mitsuba's default albedo 0.75, isotropic.
    near3("sigma_s", s.medium.sigma_s().0, [2.25; 3]);
    // Mitsuba's default film.
    assert_eq!((s.scene.camera.width, s.scene.camera.height), (768, 576));
    let plain =
        msnet_artifacts::mesh::load_mesh(&dir.join("../meshes/torus.obj"), 1.0, [0.0; 3]).unwrap();
    let placed = s.mesh.as_ref().unwrap();
    assert_eq!(plain.triangles.len(), placed.triangles.len());
    for (p, q) in plain.vertices.iter().zip(&placed.vertices).take(100) {
        let expected = [1.0 + 2.0 * p[2], 2.0 * p[1], -2.0 * p[0]];
        near3("torus vertex", *q, expected);
    }
}
