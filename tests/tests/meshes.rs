//! Seeded mutations of mesh files through the mesh loader (`msnet_artifacts::mesh`), as `formats.rs` does for the
//! other formats: each must give a clean error naming the file or a finite, closed mesh; never a panic.

use msnet_artifacts::report;
use msnet_tests::{Tally, all_finite, byte_mutations, rng, temp_dir};

/// Mesh files (OBJ and PLY, `msnet_artifacts::mesh`): byte mutations of small valid files, and meshes that are
/// open, inconsistently oriented, flat, non-finite or out of range.
#[test]
fn mesh_files() {
    use msnet_artifacts::mesh::{load_mesh, tessellated_sphere, write_obj};
    let mut r = rng(12);
    let dir = temp_dir("meshes");
    let mut tally = Tally::new("mesh files");
    let mut obj = Vec::new();
    write_obj(&tessellated_sphere([0.0; 3], 1.0, 1), &mut obj).unwrap();
    let ply = b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
                element face 4\nproperty list uchar int vertex_indices\nend_header\n\
                0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"
        .to_vec();
    let mut inputs: Vec<(String, &str, Vec<u8>)> = Vec::new();
    for (ext, good) in [("obj", &obj), ("ply", &ply)] {
        for (label, bytes) in byte_mutations(good, &mut r, 150, 40) {
            inputs.push((format!("{ext}: {label}"), ext, bytes));
        }
    }
    let text = String::from_utf8(obj.clone()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let faces: Vec<&str> = lines
        .iter()
        .copied()
        .filter(|l| l.starts_with("f "))
        .collect();
    let vertices: Vec<&str> = lines
        .iter()
        .copied()
        .filter(|l| l.starts_with("v "))
        .collect();
    let join = |v: &[&str], f: &[&str]| format!("{}\n{}\n", v.join("\n"), f.join("\n"));
    let flipped = {
        let mut f = faces.clone();
        let turned = {
            let parts: Vec<&str> = f[0].split(' ').collect();
            format!("f {} {} {}", parts[1], parts[3], parts[2])
        };
        f[0] = &turned;
        join(&vertices, &f)
    };
    for (label, body) in [
        ("open (a face removed)", join(&vertices, &faces[1..])),
        ("a face turned", flipped),
        (
            "a NaN vertex",
            join(&[&["v nan 0 0"], &vertices[1..]].concat(), &faces),
        ),
        (
            "an index out of range",
            join(&vertices, &[&faces[..1], &["f 1 2 99999"]].concat()),
        ),
        (
            "flat",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\nf 1 3 2\nf 2 3 4\n".into(),
        ),
        ("empty", String::new()),
    ] {
        inputs.push((label.to_string(), "obj", body.into_bytes()));
    }
    for (j, (label, ext, bytes)) in inputs.iter().enumerate() {
        let path = dir.join(format!("mesh{j}.{ext}"));
        std::fs::write(&path, bytes).unwrap();
        let name = path.display().to_string();
        tally.check(
            label,
            &[&name],
            || load_mesh(&path, 1.0, [0.0; 3]).map_err(|e| report(&e)),
            |m| {
                all_finite("vertices", m.vertices.iter().flatten())?;
                (m.volume > 0.0 && m.area > 0.0)
                    .then_some(())
                    .ok_or_else(|| format!("volume {} area {}", m.volume, m.area))?;
                let _ = msnet_render::mesh::MeshShape::new(m);
                Ok(())
            },
        );
        let _ = std::fs::remove_file(&path);
    }
    std::fs::remove_dir_all(&dir).unwrap();
    tally.finish();
}
