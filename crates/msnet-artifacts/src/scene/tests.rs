//! The scene loader and its validation, field by field.

use super::*;

const GOOD: &str = r#"{
  "camera": {"origin": [0, 0.6, 5], "target": [0, -0.2, 0], "up": [0, 1, 0], "fov_y_deg": 40, "width": 128, "height": 128},
  "medium": {"sigma_s": [2.55, 3.21, 3.77], "sigma_a": [0.0011, 0.0024, 0.014], "g": 0.0,
             "boundary": {"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}, "interface": "index_matched"},
  "lights": [{"type": "point", "position": [2, 3, 2], "intensity": [30, 30, 30]}],
  "surfaces": [{"shape": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "size": 10, "albedo": [0.5, 0.5, 0.5]}]
}"#;

const POINT: &str = r#"{"type": "point", "position": [2, 3, 2], "intensity": [30, 30, 30]}"#;

fn error_of(text: &str) -> String {
    match parse_scene(text) {
        Ok(_) => panic!("accepted: {text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn dielectric_interfaces_parse_and_a_camera_inside_one_is_refused() {
    let dielectric = GOOD.replace("\"index_matched\"", "{\"dielectric\": 1.35}");
    let loaded = parse_scene(&dielectric).unwrap();
    assert_eq!(loaded.dielectric_ior(), Some(1.35));
    // Inside and outside indices: their ratio; outside 1 where it is not given.
    let pair = GOOD.replace(
        "\"index_matched\"",
        "{\"dielectric\": {\"int_ior\": 1.5, \"ext_ior\": 1.333}}",
    );
    assert_eq!(
        parse_scene(&pair).unwrap().dielectric_ior(),
        Some(1.5 / 1.333)
    );
    let inside_only = GOOD.replace("\"index_matched\"", "{\"dielectric\": {\"int_ior\": 1.4}}");
    assert_eq!(
        parse_scene(&inside_only).unwrap().dielectric_ior(),
        Some(1.4)
    );
    for bad in ["{\"int_ior\": 1.5, \"ext_ior\": 0}", "{\"int_ior\": -1.5}"] {
        let text = GOOD.replace("\"index_matched\"", &format!("{{\"dielectric\": {bad}}}"));
        let e = error_of(&text);
        assert!(
            e.contains("int_ior") && e.contains("must be positive"),
            "{e}"
        );
    }
    // An index of 1 is index-matched.
    let one = GOOD.replace("\"index_matched\"", "{\"dielectric\": 1.0}");
    assert_eq!(parse_scene(&one).unwrap().dielectric_ior(), None);
    let inside = dielectric.replace(
        "\"origin\": [0, 0.6, 5], \"target\": [0, -0.2, 0]",
        "\"origin\": [0, 0.2, 0], \"target\": [0, -0.2, 0.5]",
    );
    assert_ne!(inside, dielectric);
    let e = error_of(&inside);
    assert!(e.contains("camera.origin: the camera is inside"), "{e}");
    // Index-matched, the camera may be inside.
    assert!(parse_scene(&inside.replace("{\"dielectric\": 1.35}", "\"index_matched\"")).is_ok());
}

#[test]
fn area_and_environment_lights_parse() {
    let lights = r#"{"type": "sphere", "center": [0, 3, 0], "radius": 0.5, "radiance": [1, 2, 3]},
        {"type": "quad", "corner": [-1, 2, -1], "edge_u": [2, 0, 0], "edge_v": [0, 0, 2], "radiance": [4, 4, 4]},
        {"type": "environment", "radiance": [0.1, 0.1, 0.1]}"#;
    let loaded = parse_scene(&GOOD.replace(POINT, lights)).unwrap();
    assert_eq!(
        loaded.scene.lights[0],
        LightDesc::Sphere {
            center: [0.0, 3.0, 0.0],
            radius: 0.5,
            radiance: [1.0, 2.0, 3.0]
        }
    );
    assert!(matches!(
        loaded.scene.lights[2],
        LightDesc::Environment { .. }
    ));
}

#[test]
fn the_design_example_parses() {
    let s = parse_scene(GOOD).unwrap();
    assert_eq!(s.scene.camera.width, 128);
    assert!((s.medium.sigma_t()[0] - 2.5511).abs() < 1e-12);
    assert_eq!(s.filled().diameter(), 2.0);
    let preset = GOOD.replace(
        r#""sigma_s": [2.55, 3.21, 3.77], "sigma_a": [0.0011, 0.0024, 0.014], "g": 0.0,"#,
        r#""material": "wholemilk", "scene_unit_mm": 2.0,"#,
    );
    let s = parse_scene(&preset).unwrap();
    assert!((s.medium.sigma_s()[0] - 5.1).abs() < 1e-12);
}

#[test]
fn validation_errors_are_typed() {
    let bad = GOOD.replace("\"intensity\": [30, 30, 30]", "\"intensity\": [30, -1, 30]");
    match parse_scene(&bad) {
        Err(SceneError::Invalid(InvalidField {
            field,
            problem: FieldProblem::Negative(v),
        })) => assert_eq!((field.as_str(), v), ("lights[0].intensity[1]", -1.0)),
        other => panic!("{other:?}"),
    }
    let big = GOOD.replace("\"width\": 128", "\"width\": 20000");
    assert!(matches!(
        parse_scene(&big),
        Err(SceneError::Invalid(InvalidField {
            problem: FieldProblem::ImageTooLarge { width: 20000, .. },
            ..
        }))
    ));
    let nowhere = GOOD.replace("\"target\": [0, -0.2, 0]", "\"target\": [0, 0.6, 5]");
    let e = parse_scene(&nowhere).unwrap_err();
    assert!(matches!(
        e,
        SceneError::Invalid(InvalidField {
            problem: FieldProblem::LooksNowhere,
            ..
        })
    ));
    assert_eq!(
        e.to_string(),
        "field camera.target: equals camera.origin, so the camera looks nowhere"
    );
}

#[test]
fn bad_scenes_name_the_field() {
    for (from, to, expect) in [
        ("\"width\": 128", "\"width\": 0", "camera.width"),
        ("\"up\": [0, 1, 0]", "\"up\": [0, 0, 0]", "camera.up"),
        (
            "\"target\": [0, -0.2, 0]",
            "\"target\": [0, 0.6, 5]",
            "camera.target",
        ),
        (
            "\"intensity\": [30, 30, 30]",
            "\"intensity\": [30, -1, 30]",
            "lights[0].intensity[1]",
        ),
        (
            "\"radius\": 1.0",
            "\"radius\": -1.0",
            "medium.boundary.radius",
        ),
        (
            "\"intensity\": [30, 30, 30]",
            "\"intensity\": [30, 1e308, 30]",
            "lights[0].intensity[1]: 1e308 is above 1e20",
        ),
        (
            "\"shape\": \"sphere\", \"center\": [0, 0, 0], \"radius\": 1.0",
            "\"shape\": \"mesh\", \"file\": \"x.obj\", \"scale\": 0",
            "medium.boundary.scale",
        ),
        (
            "\"normal\": [0, 1, 0]",
            "\"normal\": [0, 0, 0]",
            "surfaces[0].normal",
        ),
        (
            "\"type\": \"point\"",
            "\"type\": \"area\"",
            "unknown variant `area`",
        ),
        (
            "\"interface\": \"index_matched\"",
            "\"interface\": {\"dielectric\": 0}",
            "medium.interface.dielectric: 0 is not in (0, 10]",
        ),
        (
            "\"interface\": \"index_matched\"",
            "\"interface\": {\"dielectric\": -1.3}",
            "medium.interface.dielectric: -1.3 is not in (0, 10]",
        ),
        (
            "\"interface\": \"index_matched\"",
            "\"interface\": {\"dielectric\": NaN}",
            "expected value",
        ),
        ("\"g\": 0.0", "\"g\": 1.0", "g[0]"),
        (
            POINT,
            r#"{"type": "sphere", "center": [0, 3, 0], "radius": 0, "radiance": [1, 1, 1]}"#,
            "lights[0].radius: 0 must be positive",
        ),
        (
            POINT,
            r#"{"type": "sphere", "center": [0, 1.5, 0], "radius": 1, "radiance": [1, 1, 1]}"#,
            "lights[0]: an area light must lie outside the medium's bounding box",
        ),
        (
            POINT,
            r#"{"type": "sphere", "center": [0, 3, 0], "radius": 0.5, "radiance": [1, NaN, 1]}"#,
            "expected value",
        ),
        (
            POINT,
            r#"{"type": "quad", "corner": [0, 3, 0], "edge_u": [1, 0, 0], "edge_v": [2, 0, 0], "radiance": [1, 1, 1]}"#,
            "lights[0].edge_v: edge_u and edge_v are parallel",
        ),
        (
            POINT,
            r#"{"type": "quad", "corner": [0, 3, 0], "edge_u": [1, 0, 0], "edge_v": [0, 0, 1], "radiance": [1, 1e21, 1]}"#,
            "lights[0].radiance[1]: 1e21 is above 1e20",
        ),
        (
            POINT,
            r#"{"type": "quad", "corner": [-1, 0, -1], "edge_u": [2, 0, 0], "edge_v": [0, 0, 2], "radiance": [1, 1, 1]}"#,
            "lights[0]: an area light must lie outside",
        ),
        (
            POINT,
            r#"{"type": "environment", "radiance": [1, 1, 1]}, {"type": "environment", "radiance": [2, 2, 2]}"#,
            "lights[1].type: a second environment light",
        ),
        (
            POINT,
            r#"{"type": "environment", "radiance": [-1, 1, 1]}"#,
            "lights[0].radiance[0]: negative value -1",
        ),
        (
            "\"fov_y_deg\": 40",
            "\"fov_y_deg\": 40, \"zoom\": 2",
            "unknown field `zoom`",
        ),
    ] {
        let bad = GOOD.replace(from, to);
        assert_ne!(bad, GOOD, "{from}");
        let e = error_of(&bad);
        assert!(e.contains(expect), "{expect}: {e}");
    }
}
