//! The mesh loaders and checks against meshes whose volume, area and faults are known.

use super::*;

fn tetrahedron() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    (
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
}

#[test]
fn a_tetrahedron_has_its_exact_volume_and_area_in_either_orientation() {
    let (v, t) = tetrahedron();
    let m = check_mesh(v.clone(), t.clone()).unwrap();
    assert!((m.volume - 1.0 / 6.0).abs() < 1e-15);
    let area = 1.5 + 3f64.sqrt() / 2.0;
    assert!((m.area - area).abs() < 1e-14);
    // Inward-facing: turned outward, the same volume.
    let inward: Vec<[u32; 3]> = t.iter().map(|&[a, b, c]| [a, c, b]).collect();
    let flipped = check_mesh(v, inward).unwrap();
    assert!((flipped.volume - 1.0 / 6.0).abs() < 1e-15);
    assert_eq!(flipped.triangles, m.triangles);
}

#[test]
fn the_subdivided_octahedron_converges_to_the_spheres_volume() {
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 8.0;
    let mut last = f64::INFINITY;
    for level in 2..6 {
        let m = tessellated_sphere([1.0, 2.0, 3.0], 2.0, level);
        assert_eq!(m.triangles.len(), 8 << (2 * level));
        let error = (exact - m.volume) / exact;
        // Inscribed: below the sphere, and about four times closer each level.
        assert!(error > 0.0 && error < last / 3.0, "level {level}: {error}");
        last = error;
    }
    assert!(last < 2e-3);
}

#[test]
fn open_inconsistent_degenerate_and_non_finite_meshes_are_refused_by_name() {
    let (v, t) = tetrahedron();
    let open = check_mesh(v.clone(), t[..3].to_vec()).unwrap_err();
    assert!(open.starts_with("not closed: 3 edges"), "{open}");
    let mut turned = t.clone();
    turned[3] = [1, 3, 2];
    let inconsistent = check_mesh(v.clone(), turned).unwrap_err();
    assert!(
        inconsistent.starts_with("inconsistently oriented"),
        "{inconsistent}"
    );
    let mut nan = v.clone();
    nan[2][1] = f64::NAN;
    let non_finite = check_mesh(nan, t.clone()).unwrap_err();
    assert!(
        non_finite.starts_with("1 of 4 vertices are not finite (the first: vertex 2"),
        "{non_finite}"
    );
    let mut flat = v.clone();
    flat[3] = [0.5, 0.5, 0.0];
    let degenerate = check_mesh(flat, t.clone()).unwrap_err();
    assert!(degenerate.contains("degenerate"), "{degenerate}");
    let mut repeated = t.clone();
    repeated.push([0, 0, 1]);
    assert!(check_mesh(v, repeated).unwrap_err().contains("degenerate"));
}

#[test]
fn obj_and_ply_files_load_placed_and_welded() {
    let dir = std::env::temp_dir().join(format!("msnet-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sphere = tessellated_sphere([0.0; 3], 1.0, 2);
    let obj = dir.join("sphere.obj");
    let mut bytes = Vec::new();
    write_obj(&sphere, &mut bytes).unwrap();
    std::fs::write(&obj, &bytes).unwrap();
    let loaded = load_mesh(&obj, 2.0, [1.0, 0.0, 0.0]).unwrap();
    assert_eq!(loaded.triangles.len(), sphere.triangles.len());
    assert!((loaded.volume - 8.0 * sphere.volume).abs() < 1e-9 * loaded.volume);
    // A cube as quads, each corner written once per face (split vertices, as exporters do): welded and closed.
    let mut cube = String::new();
    let corner = |k: u32| [(k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64];
    let faces = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    for (f, face) in faces.iter().enumerate() {
        for &k in face {
            let p = corner(k);
            cube.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
        }
        let b = 4 * f + 1;
        cube.push_str(&format!("f {} {} {} {}\n", b, b + 1, b + 2, b + 3));
    }
    let cube_obj = dir.join("cube.obj");
    std::fs::write(&cube_obj, cube).unwrap();
    let c = load_mesh(&cube_obj, 1.0, [0.0; 3]).unwrap();
    assert_eq!((c.vertices.len(), c.triangles.len()), (8, 12));
    assert!((c.volume - 1.0).abs() < 1e-15 && (c.area - 6.0).abs() < 1e-15);
    // The same tetrahedron as an ASCII PLY with a quad-free face list.
    let ply = dir.join("tetra.ply");
    std::fs::write(
        &ply,
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
         element face 4\nproperty list uchar int vertex_indices\nend_header\n\
         0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n",
    )
    .unwrap();
    let t = load_mesh(&ply, 1.0, [0.0; 3]).unwrap();
    assert!((t.volume - 1.0 / 6.0).abs() < 1e-7);
    // A header that declares more than the file holds, an index out of range, a bad extension.
    std::fs::write(
        dir.join("huge.ply"),
        "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n\
         property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n",
    )
    .unwrap();
    let huge = load_mesh(&dir.join("huge.ply"), 1.0, [0.0; 3])
        .unwrap_err()
        .to_string();
    assert!(huge.contains("more than its"), "{huge}");
    std::fs::write(
        dir.join("range.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n",
    )
    .unwrap();
    assert!(load_mesh(&dir.join("range.obj"), 1.0, [0.0; 3]).is_err());
    std::fs::write(dir.join("mesh.stl"), "solid").unwrap();
    let stl = load_mesh(&dir.join("mesh.stl"), 1.0, [0.0; 3])
        .unwrap_err()
        .to_string();
    assert!(stl.contains("an .obj or a .ply"), "{stl}");
    assert!(load_mesh(&obj, -1.0, [0.0; 3]).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn convex_meshes_are_told_from_concave_and_disconnected_ones() {
    let (v, t) = tetrahedron();
    assert!(check_mesh(v.clone(), t.clone()).unwrap().is_convex());
    for level in 0..=5 {
        assert!(
            tessellated_sphere([1.0, 2.0, 3.0], 2.0, level).is_convex(),
            "level {level}"
        );
    }
    assert!(!torus([0.0; 3], 1.0, 0.4, 32, 16).is_convex());
    assert!(!blob([0.0; 3], 1.0, 3).is_convex());
    // Two tetrahedra apart: every edge convex, but light leaving one can reach the other.
    let mut vertices = v.clone();
    vertices.extend(v.iter().map(|p| [p[0] + 3.0, p[1], p[2]]));
    let mut triangles = t.clone();
    triangles.extend(t.iter().map(|f| f.map(|i| i + 4)));
    assert!(!check_mesh(vertices, triangles).unwrap().is_convex());
    // A dent: one vertex of the octahedron pushed in below its neighbours' plane.
    let mut dented = tessellated_sphere([0.0; 3], 1.0, 0);
    dented.vertices[4] = [0.0, 0.0, -0.2];
    assert!(!dented.is_convex());
}
