//! A triangle-mesh boundary for ray queries: a bounding-volume hierarchy (binned surface-area heuristic, four
//! triangles a leaf at most) over the triangles of a closed, outward-oriented [`TriangleMesh`], with the watertight
//! ray–triangle test of Woop, Benthin and Wald (JCGT 2013), so that no ray slips between two triangles through
//! their shared edge, and the box test's far distance widened by 2γ₃ as pbrt-v4 does, so that rounding never culls
//! a box the ray hits. Every hit knows whether the ray enters or leaves the medium there (the sign of its
//! direction against the outward normal): a mesh need not be convex, and a ray's intervals inside it are found
//! one after the other, entering hit to leaving hit.

use glam::DVec3;
use msnet_artifacts::mesh::TriangleMesh;

/// Which hits a query wants.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Facing {
    Any,
    /// Where the ray enters the medium (its direction against the outward normal).
    Entering,
    /// Where it leaves.
    Leaving,
}

/// The closest hit of a query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub t: f64,
    /// Index into the mesh's triangles (in the hierarchy's order).
    pub triangle: u32,
    pub entering: bool,
}

#[derive(Debug, Clone, Copy)]
struct Node {
    min: DVec3,
    max: DVec3,
    /// A leaf's first triangle, or an interior node's second child (its first is the next node).
    start: u32,
    /// Triangles of a leaf; 0 for an interior node.
    count: u16,
    /// An interior node's split axis: its first child lies toward the axis' smaller values.
    axis: u16,
}

#[derive(Debug, Clone, Copy)]
struct Triangle {
    v: [DVec3; 3],
    /// Outward unit normal.
    n: DVec3,
}

/// A closed mesh ready for ray queries.
#[derive(Debug, Clone)]
pub struct MeshShape {
    nodes: Vec<Node>,
    triangles: Vec<Triangle>,
    /// The bounding box, and the largest of its sides.
    pub min: DVec3,
    pub max: DVec3,
    pub size: f64,
    pub volume: f64,
    pub area: f64,
}

/// Largest triangles per leaf.
const LEAF_TRIANGLES: usize = 4;
/// Bins of the surface-area heuristic per split.
const BINS: usize = 12;
/// pbrt-v4's γ₃ = 3ε/(1 − 3ε): the relative error bound of three rounded operations.
const GAMMA3: f64 = 3.0 * f64::EPSILON / 2.0 / (1.0 - 3.0 * f64::EPSILON / 2.0);

fn surface_area(min: DVec3, max: DVec3) -> f64 {
    let e = (max - min).max(DVec3::ZERO);
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}

impl MeshShape {
    pub fn new(mesh: &TriangleMesh) -> Self {
        let mut triangles: Vec<Triangle> = mesh
            .triangles
            .iter()
            .map(|t| {
                let v = t.map(|i| DVec3::from(mesh.vertices[i as usize]));
                Triangle {
                    v,
                    n: (v[1] - v[0]).cross(v[2] - v[0]).normalize(),
                }
            })
            .collect();
        let (mut min, mut max) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for t in &triangles {
            for v in t.v {
                min = min.min(v);
                max = max.max(v);
            }
        }
        let mut nodes = Vec::with_capacity(2 * triangles.len() / LEAF_TRIANGLES + 1);
        let centroids: Vec<DVec3> = triangles
            .iter()
            .map(|t| (t.v[0] + t.v[1] + t.v[2]) / 3.0)
            .collect();
        let mut order: Vec<u32> = (0..triangles.len() as u32).collect();
        build(&triangles, &centroids, &mut order, 0, &mut nodes);
        triangles = order.iter().map(|&i| triangles[i as usize]).collect();
        MeshShape {
            nodes,
            triangles,
            min,
            max,
            size: (max - min).max_element(),
            volume: mesh.volume,
            area: mesh.area,
        }
    }

    /// The closest hit of the ray o + t d with t in (t_min, t_max) that faces as asked.
    pub fn closest_hit(
        &self,
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
        facing: Facing,
    ) -> Option<Hit> {
        let ray = WatertightRay::new(o, d);
        let inv = d.recip();
        let mut best: Option<Hit> = None;
        let mut t_far = t_max;
        let mut stack = [0u32; 128];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let index = stack[top];
            let node = &self.nodes[index as usize];
            if !box_hit(node.min, node.max, o, inv, t_min, t_far) {
                continue;
            }
            if node.count == 0 {
                // Depth-first layout: the first child follows its parent. The nearer child goes on top.
                let (first, second) = (index + 1, node.start);
                let (near, far) = if d[node.axis as usize] < 0.0 {
                    (second, first)
                } else {
                    (first, second)
                };
                stack[top] = far;
                stack[top + 1] = near;
                top += 2;
                continue;
            }
            for k in node.start..node.start + u32::from(node.count) {
                let tri = &self.triangles[k as usize];
                let entering = tri.n.dot(d) < 0.0;
                let wanted = match facing {
                    Facing::Any => true,
                    Facing::Entering => entering,
                    Facing::Leaving => !entering,
                };
                if !wanted {
                    continue;
                }
                if let Some(t) = ray.hit(tri, t_min, t_far) {
                    t_far = t;
                    best = Some(Hit {
                        t,
                        triangle: k,
                        entering,
                    });
                }
            }
        }
        best
    }

    /// Hits closer than this to a ray's origin are the surface the ray leaves (a point on it, rounded to either
    /// side), not a crossing: 1e-9 of the mesh's size.
    pub fn self_hit_distance(&self) -> f64 {
        1e-9 * self.size
    }

    /// The first interval of o + t d (t ≥ 0) inside the medium, as [`crate::geometry::boundary_interval`]: from
    /// the origin where the ray's first crossing leaves the medium, else from its first entering crossing to the
    /// next leaving one. A graze (entering and leaving at one point) is passed over to the next entering crossing.
    pub fn first_interval(&self, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
        let first = self.closest_hit(o, d, self.self_hit_distance(), f64::INFINITY, Facing::Any)?;
        if !first.entering {
            return Some((0.0, first.t));
        }
        let mut entry = first.t;
        loop {
            let exit = self.closest_hit(o, d, entry, f64::INFINITY, Facing::Leaving)?;
            if exit.t - entry > 1e-12 * self.size {
                return Some((entry, exit.t));
            }
            entry = self
                .closest_hit(o, d, exit.t, f64::INFINITY, Facing::Entering)?
                .t;
        }
    }

    /// Whether `p` is inside: a ray from it (in a direction irrational to every axis) first leaves the medium.
    pub fn inside(&self, p: DVec3) -> bool {
        let d = DVec3::new(0.577_350_3, 0.577_350_2, 0.577_350_4).normalize();
        self.closest_hit(p, d, 0.0, f64::INFINITY, Facing::Any)
            .is_some_and(|h| !h.entering)
    }

    /// The outward unit normal of a hit's triangle.
    pub fn normal(&self, triangle: u32) -> DVec3 {
        self.triangles[triangle as usize].n
    }

    /// The nearest point of the surface to `p`, its distance and the outward normal of its triangle.
    pub fn nearest(&self, p: DVec3) -> (DVec3, f64, DVec3) {
        let mut best = (p, f64::INFINITY, DVec3::Z);
        let mut stack = [0u32; 128];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let index = stack[top];
            let node = &self.nodes[index as usize];
            let gap = (node.min - p).max(p - node.max).max(DVec3::ZERO);
            if gap.length_squared() >= best.1 * best.1 {
                continue;
            }
            if node.count == 0 {
                stack[top] = node.start;
                stack[top + 1] = index + 1;
                top += 2;
                continue;
            }
            let leaf = node.start as usize..node.start as usize + usize::from(node.count);
            for tri in &self.triangles[leaf] {
                let q = closest_point_on_triangle(p, tri.v);
                let dist = (q - p).length();
                if dist < best.1 {
                    best = (q, dist, tri.n);
                }
            }
        }
        best
    }
}

/// Build the subtree over `order[..]` (triangles by index into `triangles`), appended to `nodes` depth first;
/// `offset` is where `order` starts in the final triangle order.
fn build(
    triangles: &[Triangle],
    centroids: &[DVec3],
    order: &mut [u32],
    offset: u32,
    nodes: &mut Vec<Node>,
) -> u32 {
    let index = nodes.len() as u32;
    let (mut min, mut max) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    let (mut cmin, mut cmax) = (min, max);
    for &i in order.iter() {
        for v in triangles[i as usize].v {
            min = min.min(v);
            max = max.max(v);
        }
        cmin = cmin.min(centroids[i as usize]);
        cmax = cmax.max(centroids[i as usize]);
    }
    nodes.push(Node {
        min,
        max,
        start: offset,
        count: order.len() as u16,
        axis: 0,
    });
    if order.len() <= LEAF_TRIANGLES {
        return index;
    }
    let extent = cmax - cmin;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let split = if extent[axis] <= 0.0 {
        // Every centroid in one place: split the list in half.
        order.len() / 2
    } else {
        // Binned SAH: the bin boundary with the least area-weighted triangle count.
        let bin_of = |i: u32| {
            let f = (centroids[i as usize][axis] - cmin[axis]) / extent[axis];
            ((f * BINS as f64) as usize).min(BINS - 1)
        };
        let mut bins = [(
            0usize,
            DVec3::splat(f64::INFINITY),
            DVec3::splat(f64::NEG_INFINITY),
        ); BINS];
        for &i in order.iter() {
            let b = &mut bins[bin_of(i)];
            b.0 += 1;
            for v in triangles[i as usize].v {
                b.1 = b.1.min(v);
                b.2 = b.2.max(v);
            }
        }
        let mut best = (f64::INFINITY, 0);
        for cut in 1..BINS {
            let side = |range: std::ops::Range<usize>| {
                range.fold(
                    (
                        0usize,
                        DVec3::splat(f64::INFINITY),
                        DVec3::splat(f64::NEG_INFINITY),
                    ),
                    |acc, b| {
                        (
                            acc.0 + bins[b].0,
                            acc.1.min(bins[b].1),
                            acc.2.max(bins[b].2),
                        )
                    },
                )
            };
            let (l, r) = (side(0..cut), side(cut..BINS));
            if l.0 == 0 || r.0 == 0 {
                continue;
            }
            let cost = l.0 as f64 * surface_area(l.1, l.2) + r.0 as f64 * surface_area(r.1, r.2);
            if cost < best.0 {
                best = (cost, cut);
            }
        }
        let mut left = 0;
        for k in 0..order.len() {
            if bin_of(order[k]) < best.1 {
                order.swap(k, left);
                left += 1;
            }
        }
        if left == 0 || left == order.len() {
            order.len() / 2
        } else {
            left
        }
    };
    let (first, second) = order.split_at_mut(split);
    build(triangles, centroids, first, offset, nodes);
    let second_index = build(triangles, centroids, second, offset + split as u32, nodes);
    let node = &mut nodes[index as usize];
    node.start = second_index;
    node.count = 0;
    node.axis = axis as u16;
    index
}

/// The ray's slab test against a box, the far distance widened by 2γ₃ so that rounding never culls a hit box.
#[inline]
fn box_hit(min: DVec3, max: DVec3, o: DVec3, inv: DVec3, t_min: f64, t_max: f64) -> bool {
    let (a, b) = ((min - o) * inv, (max - o) * inv);
    // 0 × ∞ is NaN where the ray runs in a slab's plane; min/max then take the other bound.
    let near = a.min(b);
    let far = a.max(b);
    let t0 = near.max_element().max(t_min);
    let t1 = far.min_element().min(t_max) * (1.0 + 2.0 * GAMMA3);
    t0 <= t1
}

/// A ray prepared for the watertight test: the axis of its largest component becomes z, and the ray is sheared
/// so that it runs along z; a triangle is hit when the origin lies inside its projection, decided by the signs
/// of three edge functions computed in one consistent way for the edge that two triangles share.
#[derive(Debug, Clone, Copy)]
struct WatertightRay {
    o: DVec3,
    k: [usize; 3],
    shear: DVec3,
}

impl WatertightRay {
    fn new(o: DVec3, d: DVec3) -> Self {
        let a = d.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
        // Keep the winding: swap x and y where the ray points down its axis.
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        WatertightRay {
            o,
            k: [kx, ky, kz],
            shear: DVec3::new(d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]),
        }
    }

    /// The ray parameter of the hit, if the triangle is hit with t in (t_min, t_max).
    #[inline]
    fn hit(&self, tri: &Triangle, t_min: f64, t_max: f64) -> Option<f64> {
        let [kx, ky, kz] = self.k;
        let s = self.shear;
        let rel = tri.v.map(|v| v - self.o);
        let p = rel.map(|r| (r[kx] - s.x * r[kz], r[ky] - s.y * r[kz], s.z * r[kz]));
        let (a, b, c) = (p[0], p[1], p[2]);
        let u = c.0 * b.1 - c.1 * b.0;
        let v = a.0 * c.1 - a.1 * c.0;
        let w = b.0 * a.1 - b.1 * a.0;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        let t = (u * a.2 + v * b.2 + w * c.2) / det;
        (t > t_min && t < t_max).then_some(t)
    }
}

/// The point of triangle `v` nearest to `p` (Ericson, Real-Time Collision Detection, 5.1.5).
fn closest_point_on_triangle(p: DVec3, v: [DVec3; 3]) -> DVec3 {
    let [a, b, c] = v;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::*;
    use msnet_artifacts::mesh::{tessellated_sphere, torus};
    use rand::{RngExt, SeedableRng};

    fn brute_force(shape: &MeshShape, o: DVec3, d: DVec3, t_min: f64) -> Option<(f64, bool)> {
        let ray = WatertightRay::new(o, d);
        shape
            .triangles
            .iter()
            .filter_map(|t| Some((ray.hit(t, t_min, f64::INFINITY)?, t.n.dot(d) < 0.0)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// The hierarchy finds the closest hit every triangle tested one by one finds, on a concave mesh.
    #[test]
    fn the_hierarchy_finds_the_brute_force_closest_hit() {
        let shape = MeshShape::new(&torus([0.1, -0.2, 0.3], 1.0, 0.35, 48, 24));
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(5);
        let mut hits = 0;
        for _ in 0..4000 {
            let o = DVec3::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-1.0..1.0),
            );
            let d = msnet_medium::sample_uniform_sphere([rng.random(), rng.random()]);
            let got = shape
                .closest_hit(o, d, 0.0, f64::INFINITY, Facing::Any)
                .map(|h| (h.t, h.entering));
            assert_eq!(got, brute_force(&shape, o, d, 0.0), "from {o} along {d}");
            hits += usize::from(got.is_some());
        }
        assert!(hits > 500, "too few rays hit to test anything: {hits}");
    }

    /// Rays from the centre of a tessellated sphere aimed exactly at its vertices and at the midpoints of its
    /// edges (where two or more triangles meet) always leave through the surface: none slips between triangles.
    #[test]
    fn no_ray_slips_through_a_shared_edge_or_vertex() {
        let mesh = tessellated_sphere([0.0; 3], 1.0, 3);
        let shape = MeshShape::new(&mesh);
        let o = DVec3::ZERO;
        let mut targets: Vec<DVec3> = mesh.vertices.iter().map(|&v| DVec3::from(v)).collect();
        for t in &mesh.triangles {
            for j in 0..3 {
                let (a, b) = (
                    mesh.vertices[t[j] as usize],
                    mesh.vertices[t[(j + 1) % 3] as usize],
                );
                targets.push((DVec3::from(a) + DVec3::from(b)) * 0.5);
            }
        }
        for target in targets {
            let d = (target - o).normalize();
            let hit = shape.closest_hit(o, d, 0.0, f64::INFINITY, Facing::Any);
            assert!(
                hit.is_some_and(|h| !h.entering),
                "slipped through toward {target}"
            );
            assert!(shape.inside(o + d * 0.5));
        }
    }

    /// A line through a torus across its hole crosses it four times: two intervals, each of the tube's width
    /// (exact up to the tessellation), found one after the other; a point in the hole is outside.
    #[test]
    fn a_ray_through_a_torus_finds_both_intervals() {
        let (major, minor) = (1.0, 0.3);
        let shape = MeshShape::new(&torus([0.0; 3], major, minor, 256, 64));
        let (o, d) = (DVec3::new(-3.0, 0.01, 0.0), DVec3::X);
        let (a0, b0) = shape.first_interval(o, d).unwrap();
        let (a1, b1) = shape
            .first_interval(o + d * b0, d)
            .map(|(a, b)| (a + b0, b + b0))
            .unwrap();
        let expected = [
            3.0 - major - minor,
            3.0 - major + minor,
            3.0 + major - minor,
            3.0 + major + minor,
        ];
        for (got, want) in [a0, b0, a1, b1].iter().zip(expected) {
            assert!((got - want).abs() < 1e-3, "{got} against {want}");
        }
        assert!(shape.first_interval(o + d * b1, d).is_none());
        assert!(!shape.inside(DVec3::ZERO));
        assert!(shape.inside(DVec3::new(major, 0.0, 0.0)));
        assert!(!shape.inside(DVec3::new(major, 0.0, 0.5)));
    }

    /// The nearest surface point matches every triangle tested one by one.
    #[test]
    fn the_nearest_point_matches_brute_force() {
        let mesh = torus([0.0; 3], 1.0, 0.4, 32, 16);
        let shape = MeshShape::new(&mesh);
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(9);
        for _ in 0..500 {
            let p = DVec3::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-1.0..1.0),
            );
            let (q, dist, _) = shape.nearest(p);
            let best = shape
                .triangles
                .iter()
                .map(|t| (closest_point_on_triangle(p, t.v) - p).length())
                .fold(f64::INFINITY, f64::min);
            assert!((dist - best).abs() < 1e-12 && ((q - p).length() - dist).abs() < 1e-12);
        }
    }
}
