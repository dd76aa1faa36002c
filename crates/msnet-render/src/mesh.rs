//! A triangle-mesh boundary for ray queries: a four-wide bounding-volume hierarchy (built by the binned
//! surface-area heuristic, four triangles a leaf at most, [`build`]) over the triangles of a closed,
//! outward-oriented [`TriangleMesh`]. A node's four boxes are tested at once in f32, with its boxes padded and the
//! ray's origin moved next to the mesh so that rounding never culls a box the ray hits ([`primitives`]); a
//! leaf's triangles are stored side by side and tested four at once in f64 by the watertight test of Woop,
//! Benthin and Wald (JCGT 2013), so that no ray slips between two triangles through their shared edge. A ray
//! goes down to the nearest child it enters; its other children wait on a stack. Every hit knows whether the ray
//! enters or leaves the medium there (the sign of its direction against the outward normal): a mesh need not be
//! convex, and a ray's intervals inside it are found one after the other, entering hit to leaving hit.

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

/// A closed mesh ready for ray queries.
#[derive(Debug, Clone)]
pub struct MeshShape {
    nodes: Vec<Node4>,
    /// The leaves' triangles side by side, for the ray queries.
    blocks: Vec<LeafBlock>,
    /// The triangles in the hierarchy's order, for the other queries.
    triangles: Vec<Triangle>,
    /// Per triangle (in the hierarchy's order), its outward unit normal.
    normals: Vec<DVec3>,
    /// Per node and lane, the cone of the outward normals under it ([`cones`]).
    cones: Vec<[Cone; 4]>,
    /// The centre of the bounding box, which the nodes' boxes are relative to, and their pad.
    anchor: DVec3,
    pad: f64,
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

/// How far every box of the hierarchy is widened on each side, in mesh sizes: 20 times the f32 box test's
/// worst rounding (see [`primitives`]).
const BOX_PAD: f64 = 1e-5;
/// Entries of a traversal's stack: three more a level at most, on a tree at most 80 levels deep.
const STACK: usize = 256;

impl MeshShape {
    pub fn new(mesh: &TriangleMesh) -> Self {
        let triangles: Vec<Triangle> = mesh
            .triangles
            .iter()
            .map(|t| Triangle {
                v: t.map(|i| DVec3::from(mesh.vertices[i as usize])),
            })
            .collect();
        let (mut min, mut max) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for t in &triangles {
            for v in t.v {
                min = min.min(v);
                max = max.max(v);
            }
        }
        let size = (max - min).max_element();
        let (anchor, pad) = ((min + max) / 2.0, BOX_PAD * size);
        let (mut nodes, order) = build_hierarchy(&triangles, anchor, pad);
        let triangles: Vec<Triangle> = order.iter().map(|&i| triangles[i as usize]).collect();
        let normals: Vec<DVec3> = triangles
            .iter()
            .map(|t| (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]).normalize())
            .collect();
        let blocks = leaf_blocks(&mut nodes, &triangles);
        let cones = normal_cones(&nodes, &blocks, &normals);
        MeshShape {
            nodes,
            blocks,
            triangles,
            normals,
            cones,
            anchor,
            pad,
            min,
            max,
            size,
            volume: mesh.volume,
            area: mesh.area,
            id: NEXT_MESH_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        }
    }

    /// The ray prepared for the box tests, or `None` where it misses the padded bounding box within
    /// (t_min, t_max). An origin more than two sizes from the mesh is first moved along the ray to that box.
    fn traversal_ray(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<TraversalRay> {
        let (lo, hi) = (self.min - self.pad, self.max + self.pad);
        let entry = box_entry(lo, hi, o, d.recip(), t_min, t_max)?;
        let far_away = (o - self.anchor).length() > 2.0 * self.size;
        Some(TraversalRay::new(
            o,
            d,
            self.anchor,
            if far_away { entry } else { 0.0 },
        ))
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
        match ray.kz {
            0 => self.closest_hit_along::<0>(&ray, d, (t_min, t_max), facing),
            1 => self.closest_hit_along::<1>(&ray, d, (t_min, t_max), facing),
            _ => self.closest_hit_along::<2>(&ray, d, (t_min, t_max), facing),
        }
    }

    /// [`Self::closest_hit`] for a ray whose largest component is on axis `KZ`. At each node, the leaves the ray
    /// enters are tested at once (their four triangles side by side), the nearest interior child the ray enters is
    /// visited next and the others wait on the stack, nearest on top.
    fn closest_hit_along<const KZ: usize>(
        &self,
        ray: &WatertightRay,
        d: DVec3,
        (t_min, t_max): (f64, f64),
        facing: Facing,
    ) -> Option<Hit> {
        let boxes = self.traversal_ray(ray.origin(), d, t_min, t_max)?;
        let near = boxes.near(t_min);
        let (mut t_far, mut far) = (t_max, boxes.far(t_max));
        let mut best: Option<Hit> = None;
        let mut stack = [MaybeUninit::<(u32, f32)>::uninit(); STACK];
        let mut top = 0;
        let mut current = 0u32;
        loop {
            let node = &self.nodes[current as usize];
            let (entries, mut lanes) = boxes.entries(node, near, far);
            let mut inner = [(0.0f32, 0u32); 4];
            let mut n = 0;
            while lanes != 0 {
                let i = lanes.trailing_zeros() as usize;
                lanes &= lanes - 1;
                let entry = entries[i];
                // `far` may have come nearer in this loop.
                if entry > far {
                    continue;
                }
                if node.count[i] == 0 {
                    inner[n] = (entry, node.child[i]);
                    n += 1;
                    continue;
                }
                let block = &self.blocks[node.child[i] as usize];
                let ts = ray.hits_along::<KZ>(block, node.count[i], t_min, t_far);
                for (lane, &t) in ts.iter().enumerate() {
                    if !(t < t_far) {
                        continue;
                    }
                    let k = block.first + lane as u32;
                    let entering = self.normals[k as usize].dot(d) < 0.0;
                    let wanted = match facing {
                        Facing::Any => true,
                        Facing::Entering => entering,
                        Facing::Leaving => !entering,
                    };
                    if wanted {
                        (t_far, far) = (t, boxes.far(t));
                        best = Some(Hit {
                            t,
                            triangle: k,
                            entering,
                        });
                    }
                }
            }
            // The interior children still within reach, farthest first.
            let mut m = 0;
            for k in 0..n {
                let lane = inner[k];
                if lane.0 <= far {
                    let mut j = m;
                    while j > 0 && inner[j - 1].0 < lane.0 {
                        inner[j] = inner[j - 1];
                        j -= 1;
                    }
                    inner[j] = lane;
                    m += 1;
                }
            }
            if m > 0 {
                for &(entry, child) in &inner[..m - 1] {
                    stack[top] = MaybeUninit::new((child, entry));
                    top += 1;
                }
                current = inner[m - 1].1;
                continue;
            }
            loop {
                if top == 0 {
                    return best;
                }
                top -= 1;
                // SAFETY: every entry below `top` was written before it was counted.
                let (child, entry) = unsafe { stack[top].assume_init() };
                if entry <= far {
                    current = child;
                    break;
                }
            }
        }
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
        match ray.kz {
            0 => self.crossings_along::<0>(&ray, d, (t_min, t_max), hits),
            1 => self.crossings_along::<1>(&ray, d, (t_min, t_max), hits),
            _ => self.crossings_along::<2>(&ray, d, (t_min, t_max), hits),
        }
        hits.sort_by(|a, b| a.0.total_cmp(&b.0));
    }

    /// [`Self::crossings`], unsorted, for a ray whose largest component is on axis `KZ`.
    fn crossings_along<const KZ: usize>(
        &self,
        ray: &WatertightRay,
        d: DVec3,
        (t_min, t_max): (f64, f64),
        hits: &mut Vec<(f64, bool)>,
    ) {
        let Some(boxes) = self.traversal_ray(ray.origin(), d, t_min, t_max) else {
            return;
        };
        let (near, far) = (boxes.near(t_min), boxes.far(t_max));
        let mut stack = [MaybeUninit::<u32>::uninit(); STACK];
        let mut top = 0;
        let mut current = 0u32;
        loop {
            // Every lane the ray enters, in any order: nothing is pruned.
            let node = &self.nodes[current as usize];
            let (_, mut lanes) = boxes.entries(node, near, far);
            while lanes != 0 {
                let i = lanes.trailing_zeros() as usize;
                lanes &= lanes - 1;
                if node.count[i] == 0 {
                    stack[top] = MaybeUninit::new(node.child[i]);
                    top += 1;
                    continue;
                }
                let block = &self.blocks[node.child[i] as usize];
                let ts = ray.hits_along::<KZ>(block, node.count[i], t_min, t_max);
                for (lane, &t) in ts.iter().enumerate() {
                    if t != f64::INFINITY {
                        let k = (block.first + lane as u32) as usize;
                        hits.push((t, self.normals[k].dot(d) < 0.0));
                    }
                }
            }
            if top == 0 {
                return;
            }
            top -= 1;
            // SAFETY: every entry below `top` was written before it was counted.
            current = unsafe { stack[top].assume_init() };
        }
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

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Every triangle under the lanes whose normal cones may carry a refraction of light from `y` (outside) to
    /// `x` (inside, index `ior`), by one traversal ([`cones::may_refract`]): the candidates for a light sample's
    /// refracted connections, each passed to `f` once.
    pub fn refraction_candidates(&self, ior: f64, x: DVec3, y: DVec3, mut f: impl FnMut(u32)) {
        let mut stack = [0u32; STACK];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let index = stack[top] as usize;
            let node = &self.nodes[index];
            for lane in 0..4 {
                if node.is_empty_lane(lane) {
                    continue;
                }
                let (lo, hi) = node.lane_box(lane);
                let bounds = (lo + self.anchor, hi + self.anchor);
                if !may_refract(&self.cones[index][lane], bounds, ior, x, y) {
                    continue;
                }
                let (child, count) = (node.child[lane], node.count[lane]);
                if count > 0 {
                    // Each triangle by its own normal and bounds, a far tighter test than its leaf's.
                    let first = self.blocks[child as usize].first;
                    for k in first..first + count {
                        let [a, b, c] = self.triangles[k as usize].v;
                        let bounds = (a.min(b).min(c), a.max(b).max(c));
                        if may_refract(&Cone::of(self.normals[k as usize]), bounds, ior, x, y) {
                            f(k);
                        }
                    }
                } else {
                    stack[top] = child;
                    top += 1;
                }
            }
        }
    }

    /// The distance from a point to a triangle.
    pub fn distance_to_triangle(&self, triangle: u32, p: DVec3) -> f64 {
        (closest_point_on_triangle(p, self.triangles[triangle as usize].v) - p).length()
    }

    /// The plane of a hit's triangle: one of its vertices and its outward unit normal.
    pub fn plane(&self, triangle: u32) -> (DVec3, DVec3) {
        (
            self.triangles[triangle as usize].v[0],
            self.normals[triangle as usize],
        )
    }

    /// The outward unit normal of a hit's triangle.
    pub fn normal(&self, triangle: u32) -> DVec3 {
        self.normals[triangle as usize]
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
        let rel = p - self.anchor;
        let mut stack = [(0u32, 0u32, 0.0f64); STACK];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (index, count, gap) = stack[top];
            if gap >= best.1 {
                continue;
            }
            if count > 0 {
                let first = self.blocks[index as usize].first;
                for k in first as usize..(first + count) as usize {
                    let q = closest_point_on_triangle(p, self.triangles[k].v);
                    let dist = (q - p).length();
                    if dist < best.1 {
                        best = (q, dist, self.normals[k]);
                    }
                }
                continue;
            }
            let node = &self.nodes[index as usize];
            let gaps = node.gaps_squared(rel);
            let mut lanes = [(0.0f64, 0usize); 4];
            let mut n = 0;
            for (i, &gap2) in gaps.iter().enumerate() {
                // An empty lane's gap is +∞.
                if !(gap2 < best.1 * best.1) {
                    continue;
                }
                let gap = gap2.sqrt();
                // Farthest first, so that the nearest ends on top.
                let mut k = n;
                while k > 0 && lanes[k - 1].0 < gap {
                    lanes[k] = lanes[k - 1];
                    k -= 1;
                }
                lanes[k] = (gap, i);
                n += 1;
            }
            for &(gap, i) in &lanes[..n] {
                stack[top] = (node.child[i], node.count[i], gap);
                top += 1;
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

mod build;
mod cones;
mod primitives;
use build::{build_hierarchy, leaf_blocks};
use cones::{Cone, may_refract, normal_cones};
use primitives::{
    LeafBlock, Node4, TraversalRay, Triangle, WatertightRay, box_entry, closest_point_on_triangle,
};
use std::mem::MaybeUninit;

#[cfg(test)]
mod tests;
