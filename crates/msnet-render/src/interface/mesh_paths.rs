//! Refracted connections through a triangle mesh's dielectric boundary. Each triangle is flat, so a connection
//! through it is the plane's ([`refracted_plane_path`]: Fermat's point and the closed-form spread); which
//! triangle carries it is found by walking from where the straight line x → y leaves the mesh: solve on the
//! current triangle's plane, follow the ray from x toward that solution to the triangle it actually leaves
//! through, and stop when the two agree (Walter et al. 2009 solve per candidate triangle with pruning instead).
//! The walk finds at most one connection: where the facets' refractions overlap, near a crease or across a
//! concavity, a second one is missed, and light samples there fall short by its share (measured in the
//! closing checks, `tests/dielectric.rs`).

use glam::DVec3;

use super::{RefractedPath, refracted_plane_path};
use crate::mesh::{Facing, MeshShape};

/// Connections a light sample takes through a mesh at most (a brute force over the blob fixture's 32 768 facets
/// finds up to 16 for one receiver).
pub const MAX_MESH_PATHS: usize = 16;
/// Triangles the walk visits before it gives up.
const WALK_STEPS: usize = 16;
/// Triangles the search around the walk's end solves on, at most.
const SEARCH_TRIANGLES: usize = 256;
/// A triangle's neighbours are searched while its plane's solution lies within this many of its sizes of it.
const SEARCH_REACH: f64 = 6.0;

/// Where the walk from the straight line x → y ends: the triangle whose own plane's solution the ray from x
/// leaves through, or the last one it reached.
fn walk(mesh: &MeshShape, ior: f64, x: DVec3, y: DVec3) -> Option<u32> {
    let eps = mesh.self_hit_distance();
    let first = mesh.closest_hit(x, (y - x).try_normalize()?, eps, f64::INFINITY, Facing::Any)?;
    if first.entering {
        return None;
    }
    let mut triangle = first.triangle;
    let mut visited = [u32::MAX; WALK_STEPS];
    for step in 0..WALK_STEPS {
        visited[step] = triangle;
        let Some(path) = refracted_plane_path(mesh.plane(triangle), ior, x, y) else {
            return Some(triangle);
        };
        let Some(hit) = mesh.closest_hit(x, path.to_p, eps, f64::INFINITY, Facing::Any) else {
            return Some(triangle);
        };
        if hit.entering || hit.triangle == triangle || visited[..=step].contains(&hit.triangle) {
            return Some(triangle);
        }
        triangle = hit.triangle;
    }
    Some(triangle)
}

/// Every refracted connection from `y` outside the mesh to `x` inside it that the search finds, at most `N`:
/// from the walk's end, each triangle's own plane gives a candidate ([`refracted_plane_path`]), kept where the
/// ray from x toward it leaves the mesh first through that triangle and the way on to y meets the mesh no more;
/// the search spreads to a triangle's neighbours while its candidate lies within [`SEARCH_REACH`] of its sizes.
/// Flat facets overlap: a point deep inside sees a point light through several neighbouring facets at once,
/// each a connection of its own.
pub fn refracted_mesh_paths<const N: usize>(
    mesh: &MeshShape,
    ior: f64,
    x: DVec3,
    y: DVec3,
) -> [Option<RefractedPath>; N] {
    let mut out = [None; N];
    let Some(start) = walk(mesh, ior, x, y) else {
        return out;
    };
    let eps = mesh.self_hit_distance();
    let mut queue = [u32::MAX; SEARCH_TRIANGLES];
    queue[0] = start;
    let (mut next, mut queued, mut found) = (0, 1, 0);
    while next < queued && found < N {
        let triangle = queue[next];
        next += 1;
        let Some(path) = refracted_plane_path(mesh.plane(triangle), ior, x, y) else {
            continue;
        };
        let off = mesh.distance_to_triangle(triangle, path.p);
        if off > SEARCH_REACH * mesh.triangle_size(triangle) {
            continue;
        }
        for n in mesh.neighbours(triangle) {
            if n != u32::MAX && queued < SEARCH_TRIANGLES && !queue[..queued].contains(&n) {
                queue[queued] = n;
                queued += 1;
            }
        }
        let leaves_here = mesh
            .closest_hit(x, path.to_p, eps, f64::INFINITY, Facing::Any)
            .is_some_and(|h| h.triangle == triangle && !h.entering);
        if !leaves_here {
            continue;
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
    }
    out
}

/// The refracted connection from `x` that leaves the mesh through its boundary point `q` toward `y`, if the
/// search of [`refracted_mesh_paths`] finds it: the balance heuristic weighs a path tracer's ray that leaves
/// through q against the light samples that could have made it, and a connection the search misses none could,
/// so the ray then counts whole and the estimator stays unbiased whatever the search misses.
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

    /// Every facet's own connection, by brute force: where the ray toward it leaves first through that facet
    /// and the way on is clear.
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

    /// On the blob fixture (32 768 facets) the search's connections are brute force's, one for one, and carry
    /// most of their light: 89 % of brute force's summed T·dω/dA over 300 receivers (measured; the rest lies in
    /// facets the search does not reach from the walk's end). Rays through a connection the search keeps find
    /// it again by [`refracted_mesh_path_through`].
    #[test]
    fn the_search_finds_brute_forces_connections() {
        let file =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/meshes/blob.obj");
        let mesh = MeshShape::new(&msnet_artifacts::mesh::load_mesh(&file, 1.0, [0.0; 3]).unwrap());
        let (ior, y) = (1.35, DVec3::new(2.0, 3.0, 2.0));
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let (mut receivers, mut searched, mut brute) = (0, 0.0, 0.0);
        while receivers < 300 {
            let x = DVec3::from_array(std::array::from_fn(|_| rng.random_range(-1.2..1.2)));
            if !mesh.inside(x) {
                continue;
            }
            receivers += 1;
            let all = every_connection(&mesh, ior, x, y);
            for path in refracted_mesh_paths::<MAX_MESH_PATHS>(&mesh, ior, x, y)
                .into_iter()
                .flatten()
            {
                assert!(
                    all.iter().any(|b| (b.p - path.p).length() < 1e-9),
                    "from {x}: {:?} is not a connection",
                    path.p
                );
                let again = refracted_mesh_path_through(&mesh, ior, x, y, path.p).unwrap();
                assert!((again.spread - path.spread).abs() <= 1e-12 * path.spread);
                searched += path.transmittance * path.spread;
            }
            brute += all.iter().map(|p| p.transmittance * p.spread).sum::<f64>();
        }
        let share = searched / brute;
        println!("the search's share of brute force's light: {share:.3}");
        assert!(share > 0.85, "the search found {share:.3} of the light");
    }
}
