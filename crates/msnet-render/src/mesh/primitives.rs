//! The mesh hierarchy's ray–primitive tests: the slab test of a node's box, the watertight ray–triangle test of
//! Woop, Benthin and Wald (JCGT 2013), and the nearest point of a triangle.

use glam::DVec3;

use super::{GAMMA3, Triangle};

/// The ray's entry distance into a box (its slab test), or `None` where it misses the box within (t_min, t_max);
/// the far distance is widened by 2γ₃ so that rounding never culls a box the ray hits.
#[inline]
pub(super) fn box_entry(
    lo: [f32; 3],
    hi: [f32; 3],
    o: DVec3,
    inv: DVec3,
    t_min: f64,
    t_max: f64,
) -> Option<f64> {
    let lo = DVec3::new(f64::from(lo[0]), f64::from(lo[1]), f64::from(lo[2]));
    let hi = DVec3::new(f64::from(hi[0]), f64::from(hi[1]), f64::from(hi[2]));
    let (a, b) = ((lo - o) * inv, (hi - o) * inv);
    // 0 × ∞ is NaN where the ray runs in a slab's plane; min/max then take the other bound.
    let t0 = a.min(b).max_element().max(t_min);
    let t1 = a.max(b).min_element().min(t_max) * (1.0 + 2.0 * GAMMA3);
    (t0 <= t1).then_some(t0)
}

/// A ray prepared for the watertight test: the axis of its largest component becomes z, and the ray is sheared
/// so that it runs along z; a triangle is hit when the origin lies inside its projection, decided by the signs
/// of three edge functions computed in one consistent way for the edge that two triangles share.
#[derive(Debug, Clone, Copy)]
pub(super) struct WatertightRay {
    o: DVec3,
    k: [usize; 3],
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
    pub(super) fn hit(&self, tri: &Triangle, t_min: f64, t_max: f64) -> Option<f64> {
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
