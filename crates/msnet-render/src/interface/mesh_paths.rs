//! Refracted connections through a triangle mesh's dielectric boundary. Each triangle is flat, so a connection
//! through it is its plane's ([`refracted_plane_path`]: Fermat's point and the closed-form spread). The facets
//! overlap: a receiver deep inside sees a point light through several neighbouring facets at once (up to 16 on
//! the blob fixture), each a connection of its own, so every triangle is a candidate. The hierarchy prunes the
//! candidates by its normal cones against the half-vectors the refraction needs (Walter et al. 2009;
//! [`MeshShape::refraction_candidates`]); a candidate is a connection where its plane's Fermat point lies on it,
//! the ray from x toward that point leaves the mesh first through it, and the way on to y meets the mesh no more.

use glam::DVec3;

use super::{RefractedPath, refracted_plane_path};
use crate::mesh::{Facing, MeshShape};

/// Connections a light sample takes through a mesh at most (the blob fixture has up to 16 for one receiver).
pub const MAX_MESH_PATHS: usize = 32;

/// Every refracted connection from `y` outside the mesh to `x` inside it (the first `N` in the hierarchy's
/// order, should there be more).
pub fn refracted_mesh_paths<const N: usize>(
    mesh: &MeshShape,
    ior: f64,
    x: DVec3,
    y: DVec3,
) -> [Option<RefractedPath>; N] {
    let mut out = [None; N];
    let mut found = 0;
    let eps = mesh.self_hit_distance();
    let on_triangle = 1e-9 * mesh.size;
    mesh.refraction_candidates(ior, x, y, |triangle| {
        if found == N {
            return;
        }
        let Some(path) = refracted_plane_path(mesh.plane(triangle), ior, x, y) else {
            return;
        };
        if mesh.distance_to_triangle(triangle, path.p) > on_triangle {
            return;
        }
        let leaves_here = mesh
            .closest_hit(x, path.to_p, eps, f64::INFINITY, Facing::Any)
            .is_some_and(|h| h.triangle == triangle && !h.entering);
        if !leaves_here {
            return;
        }
        let way_out = y - path.p;
        let dist = way_out.length();
        if mesh
            .closest_hit(path.p, way_out / dist, eps, dist, Facing::Any)
            .is_none()
        {
            out[found] = Some(path);
            found += 1;
        }
    });
    out
}

/// The refracted connection from `x` that leaves the mesh through its boundary point `q` toward `y`: the one of
/// [`refracted_mesh_paths`] through q (the balance heuristic weighs a path tracer's ray that leaves through q
/// against the light samples that make the same path).
pub fn refracted_mesh_path_through(
    mesh: &MeshShape,
    ior: f64,
    x: DVec3,
    y: DVec3,
    q: DVec3,
) -> Option<RefractedPath> {
    let tolerance = 1e-6 * mesh.size;
    refracted_mesh_paths::<MAX_MESH_PATHS>(mesh, ior, x, y)
        .into_iter()
        .flatten()
        .find(|path| (path.p - q).length() < tolerance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Every facet's own connection, by brute force over all triangles.
    fn every_connection(mesh: &MeshShape, ior: f64, x: DVec3, y: DVec3) -> Vec<RefractedPath> {
        let eps = mesh.self_hit_distance();
        (0..mesh.triangle_count() as u32)
            .filter_map(|t| {
                let p = refracted_plane_path(mesh.plane(t), ior, x, y)?;
                let h = mesh.closest_hit(x, p.to_p, eps, f64::INFINITY, Facing::Any)?;
                let out = y - p.p;
                let d = out.length();
                let clear = mesh
                    .closest_hit(p.p, out / d, eps, d, Facing::Any)
                    .is_none();
                (h.triangle == t && !h.entering && clear).then_some(p)
            })
            .collect()
    }

    /// On the blob fixture (32 768 facets) and a torus (concave) the pruned search finds exactly brute force's
    /// connections over 300 receivers each, and a ray through each finds it again by
    /// [`refracted_mesh_path_through`].
    #[test]
    fn the_pruned_search_finds_every_connection_brute_force_finds() {
        let file =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/meshes/blob.obj");
        let blob = msnet_artifacts::mesh::load_mesh(&file, 1.0, [0.0; 3]).unwrap();
        let torus = msnet_artifacts::mesh::torus([0.0; 3], 0.9, 0.4, 96, 48);
        for (name, mesh) in [("blob", blob), ("torus", torus)] {
            let mesh = MeshShape::new(&mesh);
            let (ior, y) = (1.35, DVec3::new(2.0, 3.0, 2.0));
            let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
            let (mut receivers, mut connections, mut most) = (0, 0, 0);
            while receivers < 300 {
                let x = DVec3::from_array(std::array::from_fn(|_| rng.random_range(-1.3..1.3)));
                if !mesh.inside(x) {
                    continue;
                }
                receivers += 1;
                let all = every_connection(&mesh, ior, x, y);
                let found: Vec<RefractedPath> =
                    refracted_mesh_paths::<MAX_MESH_PATHS>(&mesh, ior, x, y)
                        .into_iter()
                        .flatten()
                        .collect();
                assert_eq!(found.len(), all.len(), "{name}, from {x}");
                for path in &found {
                    assert!(
                        all.iter().any(|b| b.p == path.p),
                        "{name}, from {x}: {:?} is not brute force's",
                        path.p
                    );
                    let again = refracted_mesh_path_through(&mesh, ior, x, y, path.p).unwrap();
                    assert_eq!(again.spread, path.spread);
                }
                connections += found.len();
                most = most.max(found.len());
            }
            println!("{name}: {connections} connections for {receivers} receivers, at most {most}");
            assert!(
                connections > 300,
                "{name}: too few connections to test anything"
            );
        }
    }
}
