//! The mesh hierarchy's ray–primitive tests: four boxes at once in f32 (one SSE register per bound) against a ray
//! moved next to the mesh, the watertight ray–triangle test of Woop, Benthin and Wald (JCGT 2013) in f64 for a
//! leaf's four triangles side by side, and the nearest point of a triangle.
//!
//! Why the f32 box test never culls a box the ray hits: the nodes' boxes are relative to the mesh's centre and
//! padded by [`super::BOX_PAD`] of the mesh's size on every side, and the ray's origin is moved along the ray to
//! the padded root box before it is rounded to f32. Every coordinate the test touches is then within a few mesh
//! sizes of zero, so each slab distance is off by at most about 8 f32 roundings of a few sizes — far less than
//! the pad, which a point of the unpadded box keeps from every padded face. The far limit is rounded up and the
//! near one down.

use glam::DVec3;

/// pbrt-v4's γ₃ = 3ε/(1 − 3ε): the relative error bound of three rounded operations.
const GAMMA3: f64 = 3.0 * f64::EPSILON / 2.0 / (1.0 - 3.0 * f64::EPSILON / 2.0);

#[derive(Debug, Clone, Copy)]
pub(super) struct Triangle {
    pub(super) v: [DVec3; 3],
}

/// A leaf's triangles, up to four, side by side for the watertight test of all four at once: per vertex and axis,
/// the four triangles' coordinates (a missing triangle's are zero, and its lane is never read), and the leaf's first
/// triangle in the hierarchy's order.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub(super) struct LeafBlock {
    v: [[[f64; 4]; 3]; 3],
    pub(super) first: u32,
}

impl LeafBlock {
    /// The block of `triangles` (at most four), the first of which is triangle `first`.
    pub(super) fn new(triangles: &[Triangle], first: u32) -> Self {
        let mut v = [[[0.0; 4]; 3]; 3];
        for (lane, t) in triangles.iter().enumerate() {
            for (k, vertex) in t.v.iter().enumerate() {
                for a in 0..3 {
                    v[k][a][lane] = vertex[a];
                }
            }
        }
        LeafBlock { v, first }
    }
}

/// A node of the four-wide hierarchy: its children's boxes as f32 lanes (per axis, four children), relative to
/// the mesh's anchor and padded, and what each child is; two cache lines. An empty lane's box is inverted
/// (low +∞, high −∞), which no ray hits.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub(super) struct Node4 {
    pub(super) lo: [[f32; 4]; 3],
    pub(super) hi: [[f32; 4]; 3],
    /// Per child: an interior node's index, or a leaf's block (the hierarchy's `blocks`).
    pub(super) child: [u32; 4],
    /// Per child: 0 for an interior node or an empty lane, else the leaf's triangles.
    pub(super) count: [u32; 4],
}

/// The largest f32 not above `v`, and the smallest not below it.
fn round_down(v: f64) -> f32 {
    let f = v as f32;
    if f64::from(f) > v { f.next_down() } else { f }
}

fn round_up(v: f64) -> f32 {
    let f = v as f32;
    if f64::from(f) < v { f.next_up() } else { f }
}

impl Node4 {
    pub(super) const EMPTY: Node4 = Node4 {
        lo: [[f32::INFINITY; 4]; 3],
        hi: [[f32::NEG_INFINITY; 4]; 3],
        child: [0; 4],
        count: [0; 4],
    };

    /// Lane `lane` holds the box [min, max] (relative to the anchor) widened by `pad`, rounded outward.
    pub(super) fn set_lane(
        &mut self,
        lane: usize,
        min: DVec3,
        max: DVec3,
        pad: f64,
        child: u32,
        count: u32,
    ) {
        for a in 0..3 {
            self.lo[a][lane] = round_down(min[a] - pad);
            self.hi[a][lane] = round_up(max[a] + pad);
        }
        self.child[lane] = child;
        self.count[lane] = count;
    }

    /// Lane `lane`'s box as f64, relative to the anchor.
    pub(super) fn lane_box(&self, lane: usize) -> (DVec3, DVec3) {
        let lo = DVec3::from_array([0, 1, 2].map(|a| f64::from(self.lo[a][lane])));
        let hi = DVec3::from_array([0, 1, 2].map(|a| f64::from(self.hi[a][lane])));
        (lo, hi)
    }

    pub(super) fn is_empty_lane(&self, lane: usize) -> bool {
        self.lo[0][lane] > self.hi[0][lane]
    }

    /// Per lane, the squared distance from `p` (relative to the anchor) to the child's box, in f64: 0 inside it,
    /// +∞ for an empty lane.
    #[inline(always)]
    pub(super) fn gaps_squared(&self, p: DVec3) -> [f64; 4] {
        let mut gap2 = [0.0f64; 4];
        for a in 0..3 {
            for (i, g2) in gap2.iter_mut().enumerate() {
                let below = f64::from(self.lo[a][i]) - p[a];
                let above = p[a] - f64::from(self.hi[a][i]);
                let g = below.max(above).max(0.0);
                *g2 += g * g;
            }
        }
        gap2
    }
}

/// A ray prepared for the f32 box tests: its origin moved by `shift` along it and taken relative to the anchor,
/// its direction's reciprocal, and which face of each slab it meets first.
#[derive(Debug, Clone, Copy)]
pub(super) struct TraversalRay {
    o: [f32; 3],
    inv: [f32; 3],
    negative: [bool; 3],
    /// The ray parameter where the f32 origin lies; box distances are relative to it.
    pub(super) shift: f64,
}

impl TraversalRay {
    pub(super) fn new(o: DVec3, d: DVec3, anchor: DVec3, shift: f64) -> Self {
        let rel = (o + d * shift) - anchor;
        let d32 = d.to_array().map(|x| x as f32);
        TraversalRay {
            o: rel.to_array().map(|x| x as f32),
            inv: d32.map(|x| 1.0 / x),
            negative: d32.map(|x| x.is_sign_negative()),
            shift,
        }
    }

    /// The bound f32 comparisons use for ray parameter `t` (f64, of the original ray): rounded up for a far
    /// limit, down for a near one.
    pub(super) fn far(&self, t: f64) -> f32 {
        round_up(t - self.shift)
    }

    pub(super) fn near(&self, t: f64) -> f32 {
        round_down(t - self.shift)
    }

    /// Per lane, the ray's entry distance (relative to `shift`) into the child's box within (near, far), and a mask
    /// of the lanes it enters (bit i for lane i). A slab whose plane holds the origin gives NaN, which the
    /// comparisons pass over (a maximum or minimum with NaN keeps the bound), so that slab does not cull.
    #[inline(always)]
    pub(super) fn entries(&self, node: &Node4, near: f32, far: f32) -> ([f32; 4], u32) {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: SSE is part of x86_64's baseline; the loads read the node's own arrays of four.
            unsafe { self.entries_sse(node, near, far) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self.entries_scalar(node, near, far)
        }
    }

    /// [`Self::entries`], four lanes in one SSE register each; `maxps(a, b)` is `a > b ? a : b` and `minps(a, b)`
    /// is `a < b ? a : b`, the scalar version's comparisons, so NaN keeps the bound in both.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn entries_sse(&self, node: &Node4, near: f32, far: f32) -> ([f32; 4], u32) {
        use std::arch::x86_64::*;
        unsafe {
            let mut t0 = _mm_set1_ps(near);
            let mut t1 = _mm_set1_ps(far);
            for a in 0..3 {
                let (first, second) = if self.negative[a] {
                    (&node.hi[a], &node.lo[a])
                } else {
                    (&node.lo[a], &node.hi[a])
                };
                let (o, inv) = (_mm_set1_ps(self.o[a]), _mm_set1_ps(self.inv[a]));
                let tn = _mm_mul_ps(_mm_sub_ps(_mm_loadu_ps(first.as_ptr()), o), inv);
                let tf = _mm_mul_ps(_mm_sub_ps(_mm_loadu_ps(second.as_ptr()), o), inv);
                t0 = _mm_max_ps(tn, t0);
                t1 = _mm_min_ps(tf, t1);
            }
            let mask = _mm_movemask_ps(_mm_cmple_ps(t0, t1)) as u32;
            let mut out = [0.0f32; 4];
            _mm_storeu_ps(out.as_mut_ptr(), t0);
            (out, mask)
        }
    }

    /// [`Self::entries`] lane by lane, for targets without SSE.
    #[cfg(any(test, not(target_arch = "x86_64")))]
    pub(super) fn entries_scalar(&self, node: &Node4, near: f32, far: f32) -> ([f32; 4], u32) {
        let mut t0 = [near; 4];
        let mut t1 = [far; 4];
        for a in 0..3 {
            let (first, second) = if self.negative[a] {
                (&node.hi[a], &node.lo[a])
            } else {
                (&node.lo[a], &node.hi[a])
            };
            for i in 0..4 {
                let tn = (first[i] - self.o[a]) * self.inv[a];
                let tf = (second[i] - self.o[a]) * self.inv[a];
                t0[i] = if tn > t0[i] { tn } else { t0[i] };
                t1[i] = if tf < t1[i] { tf } else { t1[i] };
            }
        }
        let mut mask = 0;
        for i in 0..4 {
            if t0[i] <= t1[i] {
                mask |= 1 << i;
            }
        }
        (t0, mask)
    }
}

/// The ray's entry distance into a box in f64 (its slab test), or `None` where it misses the box within
/// (t_min, t_max); the far distance is widened by 2γ₃ so that rounding never culls a box the ray hits.
#[inline]
pub(super) fn box_entry(
    lo: DVec3,
    hi: DVec3,
    o: DVec3,
    inv: DVec3,
    t_min: f64,
    t_max: f64,
) -> Option<f64> {
    let (a, b) = ((lo - o) * inv, (hi - o) * inv);
    // 0 × ∞ is NaN where the ray runs in a slab's plane; min/max then take the other bound.
    let t0 = a.min(b).max_element().max(t_min);
    let t1 = a.max(b).min_element().min(t_max) * (1.0 + 2.0 * GAMMA3);
    (t0 <= t1).then_some(t0)
}
/// A ray prepared for the watertight test: the axis of its largest component becomes z, and the ray is sheared
/// so that it runs along z; a triangle is hit when the origin lies inside its projection, decided by the signs
/// of three edge functions computed in one consistent way for the edge that two triangles share. (Woop et al.
/// swap x and y where the ray points down its axis, to keep the edge functions' sign for a front face; that
/// negates all three exactly, so the hit and its t are the same without it, and the facing comes from the
/// triangle's normal instead.)
#[derive(Debug, Clone, Copy)]
pub(super) struct WatertightRay {
    o: DVec3,
    /// The axis that becomes z.
    pub(super) kz: usize,
    shear: DVec3,
}

impl WatertightRay {
    pub(super) fn new(o: DVec3, d: DVec3) -> Self {
        let a = d.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let (kx, ky) = ((kz + 1) % 3, (kz + 2) % 3);
        WatertightRay {
            o,
            kz,
            shear: DVec3::new(d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]),
        }
    }

    pub(super) fn origin(&self) -> DVec3 {
        self.o
    }

    /// [`Self::hit_along`] for the four triangles of a leaf at once, lane by lane the same operations (so the same
    /// hits and the same t): per lane, the hit's t, or +∞ where the triangle is missed. Lanes from `count` on are
    /// not triangles and answer +∞.
    #[inline(always)]
    pub(super) fn hits_along<const KZ: usize>(
        &self,
        block: &LeafBlock,
        count: u32,
        t_min: f64,
        t_max: f64,
    ) -> [f64; 4] {
        let (kx, ky) = ((KZ + 1) % 3, (KZ + 2) % 3);
        let s = self.shear;
        // Per vertex k: its sheared, projected coordinates x[k], y[k] and its scaled z[k], four triangles at once.
        let mut x = [[0.0f64; 4]; 3];
        let mut y = [[0.0f64; 4]; 3];
        let mut z = [[0.0f64; 4]; 3];
        for k in 0..3 {
            let v = &block.v[k];
            for i in 0..4 {
                let (rx, ry, rz) = (
                    v[kx][i] - self.o[kx],
                    v[ky][i] - self.o[ky],
                    v[KZ][i] - self.o[KZ],
                );
                x[k][i] = rx - s.x * rz;
                y[k][i] = ry - s.y * rz;
                z[k][i] = s.z * rz;
            }
        }
        let (mut u, mut v, mut w) = ([0.0f64; 4], [0.0f64; 4], [0.0f64; 4]);
        for i in 0..4 {
            u[i] = x[2][i] * y[1][i] - y[2][i] * x[1][i];
            v[i] = x[0][i] * y[2][i] - y[0][i] * x[2][i];
            w[i] = x[1][i] * y[0][i] - y[1][i] * x[0][i];
        }
        let mut out = [f64::INFINITY; 4];
        for i in 0..count as usize {
            let (u, v, w) = (u[i], v[i], w[i]);
            if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
                continue;
            }
            let det = u + v + w;
            if det == 0.0 {
                continue;
            }
            let t = (u * z[0][i] + v * z[1][i] + w * z[2][i]) / det;
            if t > t_min && t < t_max {
                out[i] = t;
            }
        }
        out
    }

    /// The ray parameter of the hit, if the triangle is hit with t in (t_min, t_max) (the tests' brute force;
    /// the traversals call [`Self::hits_along`]).
    #[cfg(test)]
    pub(super) fn hit(&self, tri: &Triangle, t_min: f64, t_max: f64) -> Option<f64> {
        match self.kz {
            0 => self.hit_along::<0>(tri, t_min, t_max),
            1 => self.hit_along::<1>(tri, t_min, t_max),
            _ => self.hit_along::<2>(tri, t_min, t_max),
        }
    }

    /// [`Self::hit`] for a ray whose largest component is on axis `KZ` (the traversal picks it once per ray, so
    /// that the coordinates' permutation is fixed at compile time).
    #[cfg(test)]
    pub(super) fn hit_along<const KZ: usize>(
        &self,
        tri: &Triangle,
        t_min: f64,
        t_max: f64,
    ) -> Option<f64> {
        let (kx, ky) = ((KZ + 1) % 3, (KZ + 2) % 3);
        let s = self.shear;
        let rel = tri.v.map(|v| v - self.o);
        let p = rel.map(|r| (r[kx] - s.x * r[KZ], r[ky] - s.y * r[KZ], s.z * r[KZ]));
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
pub(super) fn closest_point_on_triangle(p: DVec3, v: [DVec3; 3]) -> DVec3 {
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
