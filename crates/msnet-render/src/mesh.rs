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

/// An interior node of the hierarchy: its two children's bounds (f32, rounded outward) and what each child is,
/// 64 bytes, one cache line, so that a child is fetched only when the ray hits its box.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct Node {
    lo: [[f32; 3]; 2],
    hi: [[f32; 3]; 2],
    /// Per child: an interior node's index, or a leaf's first triangle.
    child: [u32; 2],
    /// Per child: 0 for an interior node, else the leaf's triangles.
    count: [u16; 2],
}

/// A subtree as its parent records it.
#[derive(Debug, Clone, Copy)]
struct ChildRef {
    lo: [f32; 3],
    hi: [f32; 3],
    index: u32,
    count: u16,
}

/// The largest f32 not above `v`, and the smallest not below it: bounds that contain the f64 box.
fn round_down(v: f64) -> f32 {
    let f = v as f32;
    if f64::from(f) > v { f.next_down() } else { f }
}

fn round_up(v: f64) -> f32 {
    let f = v as f32;
    if f64::from(f) < v { f.next_up() } else { f }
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
    /// Unique per hierarchy built (clones share it: they answer alike), the key of the per-thread memos.
    id: u64,
}

/// The next [`MeshShape`]'s id.
static NEXT_MESH_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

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
        // The root is always an interior node, node 0 (a closed mesh has at least four triangles, two a child).
        build(&triangles, &centroids, &mut order, 0, 0, &mut nodes);
        triangles = order.iter().map(|&i| triangles[i as usize]).collect();
        MeshShape {
            nodes,
            triangles,
            min,
            max,
            size: (max - min).max_element(),
            volume: mesh.volume,
            area: mesh.area,
            id: NEXT_MESH_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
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
        let mut stack = [(0u32, 0.0f64); 128];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (index, t_in) = stack[top];
            if t_in > t_far {
                continue;
            }
            let node = &self.nodes[index as usize];
            let enter =
                |i: usize, t_far: f64| box_entry(node.lo[i], node.hi[i], o, inv, t_min, t_far);
            let (e0, e1) = (enter(0, t_far), enter(1, t_far));
            let order = match (e0, e1) {
                (Some(a), Some(b)) if b < a => [(1, e1), (0, e0)],
                _ => [(0, e0), (1, e1)],
            };
            // Leaves now, nearer first; interior children onto the stack, the nearer on top.
            for &(i, entry) in &order {
                if entry.is_none() || node.count[i] == 0 {
                    continue;
                }
                let first = node.child[i];
                for k in first..first + u32::from(node.count[i]) {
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
            for &(i, entry) in order.iter().rev() {
                if let (Some(t), 0) = (entry, node.count[i]) {
                    stack[top] = (node.child[i], t);
                    top += 1;
                }
            }
        }
        best
    }

    /// Every crossing of the ray o + t d with t in (t_min, t_max), by one traversal without pruning (a closed mesh
    /// has few along a line): (t, whether the ray enters there), sorted by t.
    fn crossings(
        &self,
        o: DVec3,
        d: DVec3,
        (t_min, t_max): (f64, f64),
        hits: &mut Vec<(f64, bool)>,
    ) {
        let ray = WatertightRay::new(o, d);
        let inv = d.recip();
        let mut stack = [0u32; 128];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            for i in 0..2 {
                if box_entry(node.lo[i], node.hi[i], o, inv, t_min, t_max).is_none() {
                    continue;
                }
                if node.count[i] == 0 {
                    stack[top] = node.child[i];
                    top += 1;
                    continue;
                }
                let first = node.child[i];
                for k in first..first + u32::from(node.count[i]) {
                    let tri = &self.triangles[k as usize];
                    if let Some(t) = ray.hit(tri, t_min, t_max) {
                        hits.push((t, tri.n.dot(d) < 0.0));
                    }
                }
            }
        }
        hits.sort_by(|a, b| a.0.total_cmp(&b.0));
    }

    /// The intervals of sorted `crossings` for a ray that starts inside (`inside`) or outside: a pass from outside
    /// to inside opens an interval, the next pass out closes it (a second crossing the same way, where the ray
    /// meets a shared edge, is passed over); an interval shorter than 1e-12 of the mesh's size is a graze, as in
    /// [`Self::first_interval`].
    fn pair_crossings(&self, crossings: &[(f64, bool)], inside: bool, mut f: impl FnMut(f64, f64)) {
        let mut entry = inside.then_some(0.0);
        for &(t, entering) in crossings {
            match (entry, entering) {
                (None, true) => entry = Some(t),
                (Some(t0), false) => {
                    if t - t0 > 1e-12 * self.size {
                        f(t0, t);
                    }
                    entry = None;
                }
                _ => {}
            }
        }
    }

    /// Every interval of the ray o + t d (t ≥ 0) inside the medium, in order, by one traversal that collects every
    /// crossing ([`Self::crossings`], [`Self::pair_crossings`]). The origin must be outside.
    pub fn intervals_from_outside(&self, o: DVec3, d: DVec3, out: &mut Vec<(f64, f64)>) {
        let mut hits = Vec::new();
        self.crossings(o, d, (0.0, f64::INFINITY), &mut hits);
        self.pair_crossings(&hits, false, |a, b| out.push((a, b)));
    }

    /// The length of o + t d, t in [0, t_max], inside the medium, by one traversal: the ray starts inside where
    /// its first crossing leaves the medium (crossings within [`Self::self_hit_distance`] of the origin are the
    /// surface it starts on, as in [`Self::first_interval`]).
    pub fn length_inside(&self, o: DVec3, d: DVec3, t_max: f64) -> f64 {
        let mut hits = Vec::new();
        self.crossings(o, d, (self.self_hit_distance(), f64::INFINITY), &mut hits);
        let inside = hits.first().is_some_and(|h| !h.1);
        let mut length = 0.0;
        self.pair_crossings(&hits, inside, |a, b| length += (b.min(t_max) - a).max(0.0));
        length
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
        let key = (self.id, p.to_array().map(f64::to_bits));
        INSIDE.with(|m| m.borrow_mut().get_or(key, || self.inside_uncached(p)))
    }

    fn inside_uncached(&self, p: DVec3) -> bool {
        let d = DVec3::new(0.577_350_3, 0.577_350_2, 0.577_350_4).normalize();
        self.closest_hit(p, d, 0.0, f64::INFINITY, Facing::Any)
            .is_some_and(|h| !h.entering)
    }

    /// The outward unit normal of a hit's triangle.
    pub fn normal(&self, triangle: u32) -> DVec3 {
        self.triangles[triangle as usize].n
    }

    /// The nearest point of the surface to `p`, its distance and the outward normal of its triangle. The fast
    /// method asks this of the same point several times in a row (the receiver's normal, its depth, its images),
    /// so the last few answers are kept per thread ([`Memo`]).
    pub fn nearest(&self, p: DVec3) -> (DVec3, f64, DVec3) {
        let key = (self.id, p.to_array().map(f64::to_bits));
        NEAREST.with(|m| m.borrow_mut().get_or(key, || self.nearest_uncached(p)))
    }

    /// [`Self::nearest`] by one traversal: children nearer to p first, so that the bound tightens early.
    fn nearest_uncached(&self, p: DVec3) -> (DVec3, f64, DVec3) {
        let mut best = (p, f64::INFINITY, DVec3::Z);
        let mut stack = [(0u32, 0.0f64); 128];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (index, gap) = stack[top];
            if gap >= best.1 {
                continue;
            }
            let node = &self.nodes[index as usize];
            let gaps = [0, 1].map(|i| {
                let lo = DVec3::from_array(node.lo[i].map(f64::from));
                let hi = DVec3::from_array(node.hi[i].map(f64::from));
                (lo - p).max(p - hi).max(DVec3::ZERO).length()
            });
            let order = if gaps[1] < gaps[0] { [1, 0] } else { [0, 1] };
            // Leaves now, nearer first; interior children onto the stack, the nearer on top.
            for &i in &order {
                if node.count[i] == 0 || !(gaps[i] < best.1) {
                    continue;
                }
                let first = node.child[i] as usize;
                for tri in &self.triangles[first..first + usize::from(node.count[i])] {
                    let q = closest_point_on_triangle(p, tri.v);
                    let dist = (q - p).length();
                    if dist < best.1 {
                        best = (q, dist, tri.n);
                    }
                }
            }
            for &i in order.iter().rev() {
                if node.count[i] == 0 && gaps[i] < best.1 {
                    stack[top] = (node.child[i], gaps[i]);
                    top += 1;
                }
            }
        }
        best
    }
}

/// The last few answers of a query per thread, keyed by the mesh's id and the query point's bits: a pure
/// function's memo, so every answer is the one the query computes.
struct Memo<V: Copy> {
    entries: [Option<(MemoKey, V)>; MEMO_ENTRIES],
    next: usize,
}

type MemoKey = (u64, [u64; 3]);

/// Entries of a [`Memo`]: a receiver and an entry point, each asked about a few times.
const MEMO_ENTRIES: usize = 4;

impl<V: Copy> Memo<V> {
    const fn new() -> Self {
        Self {
            entries: [None; MEMO_ENTRIES],
            next: 0,
        }
    }

    fn get_or(&mut self, key: MemoKey, compute: impl FnOnce() -> V) -> V {
        if let Some((_, v)) = self.entries.iter().flatten().find(|e| e.0 == key) {
            return *v;
        }
        let v = compute();
        self.entries[self.next] = Some((key, v));
        self.next = (self.next + 1) % MEMO_ENTRIES;
        v
    }
}

thread_local! {
    static NEAREST: std::cell::RefCell<Memo<(DVec3, f64, DVec3)>> =
        const { std::cell::RefCell::new(Memo::new()) };
    static INSIDE: std::cell::RefCell<Memo<bool>> = const { std::cell::RefCell::new(Memo::new()) };
}

/// Build the subtree over `order[..]` (triangles by index into `triangles`; `offset` is where `order` starts in the
/// final triangle order): a leaf of at most [`LEAF_TRIANGLES`] (never the root), or an interior node appended to
/// `nodes`. Below a
/// depth of 48 the split is the list's halves whatever the heuristic says, so the traversal's stack of 128 holds.
fn build(
    triangles: &[Triangle],
    centroids: &[DVec3],
    order: &mut [u32],
    offset: u32,
    depth: u32,
    nodes: &mut Vec<Node>,
) -> ChildRef {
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
    let (lo, hi) = (min.to_array().map(round_down), max.to_array().map(round_up));
    if order.len() <= LEAF_TRIANGLES && depth > 0 {
        return ChildRef {
            lo,
            hi,
            index: offset,
            count: order.len() as u16,
        };
    }
    let extent = cmax - cmin;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let split = if extent[axis] <= 0.0 || depth >= 48 {
        order.len() / 2
    } else {
        // Binned SAH: the bin boundary with the least area-weighted triangle count.
        let bin_of = |i: u32| {
            let f = (centroids[i as usize][axis] - cmin[axis]) / extent[axis];
            ((f * BINS as f64) as usize).min(BINS - 1)
        };
        let empty = (
            0usize,
            DVec3::splat(f64::INFINITY),
            DVec3::splat(f64::NEG_INFINITY),
        );
        let mut bins = [empty; BINS];
        for &i in order.iter() {
            let b = &mut bins[bin_of(i)];
            b.0 += 1;
            for v in triangles[i as usize].v {
                b.1 = b.1.min(v);
                b.2 = b.2.max(v);
            }
        }
        let side = |range: std::ops::Range<usize>| {
            range.fold(empty, |acc, b| {
                (
                    acc.0 + bins[b].0,
                    acc.1.min(bins[b].1),
                    acc.2.max(bins[b].2),
                )
            })
        };
        let mut best = (f64::INFINITY, 0);
        for cut in 1..BINS {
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
    let index = nodes.len() as u32;
    nodes.push(Node {
        lo: [[0.0; 3]; 2],
        hi: [[0.0; 3]; 2],
        child: [0; 2],
        count: [0; 2],
    });
    let (first, second) = order.split_at_mut(split);
    let children = [
        build(triangles, centroids, first, offset, depth + 1, nodes),
        build(
            triangles,
            centroids,
            second,
            offset + split as u32,
            depth + 1,
            nodes,
        ),
    ];
    let node = &mut nodes[index as usize];
    for (i, c) in children.iter().enumerate() {
        node.lo[i] = c.lo;
        node.hi[i] = c.hi;
        node.child[i] = c.index;
        node.count[i] = c.count;
    }
    ChildRef {
        lo,
        hi,
        index,
        count: 0,
    }
}

mod primitives;
use primitives::{WatertightRay, box_entry, closest_point_on_triangle};

#[cfg(test)]
mod tests;
