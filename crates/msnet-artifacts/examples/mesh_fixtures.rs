//! Writes the procedurally generated mesh fixtures (`fixtures/meshes/*.obj`), the same bytes every run:
//!
//! - `sphere.obj`: the unit sphere as a subdivided octahedron, 8 192 triangles (for the tessellated-against-analytic
//!   checks: its volume is 0.1 % under the sphere's);
//! - `torus.obj`: a torus of radii 1 and 0.4 about the z axis, 96 × 48 segments (9 216 triangles): concave, with a
//!   hole, so a line crosses it up to four times;
//! - `blob.obj`: a smooth star-shaped blob of bumps and dents about the unit sphere, 32 768 triangles.
//!
//! `cargo run -p msnet-artifacts --example mesh_fixtures`

use msnet_artifacts::mesh::{TriangleMesh, blob, tessellated_sphere, torus, write_obj};

fn main() -> std::io::Result<()> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/meshes");
    std::fs::create_dir_all(&dir)?;
    let meshes: [(&str, TriangleMesh); 3] = [
        ("sphere.obj", tessellated_sphere([0.0; 3], 1.0, 5)),
        ("torus.obj", torus([0.0; 3], 1.0, 0.4, 96, 48)),
        ("blob.obj", blob([0.0; 3], 1.0, 6)),
    ];
    for (name, mesh) in meshes {
        let mut bytes = Vec::new();
        write_obj(&mesh, &mut bytes)?;
        std::fs::write(dir.join(name), bytes)?;
        println!(
            "{name}: {} vertices, {} triangles, volume {:.6}, area {:.6}",
            mesh.vertices.len(),
            mesh.triangles.len(),
            mesh.volume,
            mesh.area
        );
    }
    Ok(())
}
