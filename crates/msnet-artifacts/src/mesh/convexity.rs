//! Whether a closed mesh bounds a convex body: then light that leaves the medium never meets it again, and the
//! renderer leaves out the estimators of the medium's light that comes back to it.

use std::collections::HashMap;

use super::TriangleMesh;

/// How far (in the mesh's bounding-box diagonals) a vertex may lie above a neighbouring triangle's plane for
/// their shared edge to count as convex: rounding of a flat edge, e.g. the diagonal of a planar quad.
const FLAT_EDGE_TOLERANCE: f64 = 1e-9;

impl TriangleMesh {
    /// Whether the mesh bounds a convex body: it is connected, and at every edge each triangle's vertex off the
    /// edge lies on or below the other triangle's plane ([`FLAT_EDGE_TOLERANCE`]). A closed surface that is
    /// connected and convex at every edge bounds a convex body (a surface that winds around twice is one a mesh
    /// check would not catch, and none of a scene's).
    pub fn is_convex(&self) -> bool {
        let p = |i: u32| self.vertices[i as usize];
        let (lo, hi) = self.bounds();
        let diagonal = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
        let tolerance = FLAT_EDGE_TOLERANCE * diagonal;
        // Directed edge (a, b) → (its triangle, the triangle's third vertex).
        let mut edges: HashMap<(u32, u32), (usize, u32)> =
            HashMap::with_capacity(3 * self.triangles.len());
        for (t, &[a, b, c]) in self.triangles.iter().enumerate() {
            edges.insert((a, b), (t, c));
            edges.insert((b, c), (t, a));
            edges.insert((c, a), (t, b));
        }
        let mut components = UnionFind::new(self.triangles.len());
        for (t, &[a, b, c]) in self.triangles.iter().enumerate() {
            let n = normal(p(a), p(b), p(c));
            for (u, v) in [(a, b), (b, c), (c, a)] {
                // A closed, consistently oriented mesh has every edge's reverse.
                let Some(&(neighbour, opposite)) = edges.get(&(v, u)) else {
                    return false;
                };
                let q = p(opposite);
                let above = (0..3).map(|k| (q[k] - p(u)[k]) * n[k]).sum::<f64>();
                if above > tolerance {
                    return false;
                }
                components.union(t, neighbour);
            }
        }
        (0..self.triangles.len()).all(|t| components.find(t) == components.find(0))
    }
}

/// The unit normal of the triangle (a, b, c), counter-clockwise seen from outside.
fn normal(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let (u, v) = (
        [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
        [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
    );
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    n.map(|x| x / l)
}

/// Disjoint sets of triangles, by path halving.
struct UnionFind(Vec<usize>);

impl UnionFind {
    fn new(n: usize) -> Self {
        Self((0..n).collect())
    }

    fn find(&mut self, mut i: usize) -> usize {
        while self.0[i] != i {
            self.0[i] = self.0[self.0[i]];
            i = self.0[i];
        }
        i
    }

    fn union(&mut self, a: usize, b: usize) {
        let (a, b) = (self.find(a), self.find(b));
        self.0[a] = b;
    }
}
