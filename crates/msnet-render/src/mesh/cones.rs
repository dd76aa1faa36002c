//! The cone of outward normals under each lane of the hierarchy, and the test that prunes a subtree from the
//! search for refracted connections: a refraction at p from x inside (index n) toward y outside needs the outward
//! normal along −(n ω_x + ω_y), ω_x and ω_y the unit directions from p toward x and y (Walter et al. 2009's
//! generalised half-vector). Over a box those directions lie in cones about the box's centre; if no normal of
//! the subtree's cone can lie along any such half-vector, no triangle under it carries a connection.

use glam::DVec3;

use super::primitives::{LeafBlock, Node4};

/// A cone of unit vectors: its axis and the cosine and sine of its half-angle (cos −1: every direction), for the
/// pruning test's trigonometry-free comparisons.
#[derive(Debug, Clone, Copy)]
pub(super) struct Cone {
    axis: DVec3,
    cos: f64,
    sin: f64,
}

impl Cone {
    const EVERYTHING: Cone = Cone {
        axis: DVec3::Z,
        cos: -1.0,
        sin: 0.0,
    };

    fn new(axis: DVec3, angle: f64) -> Cone {
        let angle = angle.min(std::f64::consts::PI);
        Cone {
            axis,
            cos: angle.cos(),
            sin: angle.sin(),
        }
    }

    /// The cone of one direction.
    pub(super) fn of(axis: DVec3) -> Cone {
        Cone {
            axis,
            cos: 1.0,
            sin: 0.0,
        }
    }

    /// The cone about the mean of `dirs` (unit vectors) that holds them all.
    fn around(dirs: impl Iterator<Item = DVec3> + Clone) -> Cone {
        let Some(axis) = dirs.clone().sum::<DVec3>().try_normalize() else {
            return Cone::EVERYTHING;
        };
        let angle = dirs.map(|d| angle_between(axis, d)).fold(0.0, f64::max);
        Cone::new(axis, angle)
    }
}

fn angle_between(a: DVec3, b: DVec3) -> f64 {
    // atan2 of the cross and dot products: accurate at small angles, where acos of the dot is not.
    a.cross(b).length().atan2(a.dot(b))
}

/// The directions from the points of the ball (`centre`, `radius`) toward `to`: the cone's axis and the chord
/// 2 sin(θ/2) = √(2 − 2 cos θ) of its half-angle θ (2 for every direction).
fn toward(centre: DVec3, radius: f64, to: DVec3) -> (DVec3, f64) {
    let d = to - centre;
    let dist = d.length();
    if !(dist > radius) {
        return (DVec3::Z, 2.0);
    }
    let sin = radius / dist;
    let cos = (1.0 - sin * sin).sqrt();
    (d / dist, (2.0 - 2.0 * cos).max(0.0).sqrt())
}

/// Per node and lane, the cone of the outward normals of the triangles under it (`normals` in the hierarchy's
/// order).
pub(super) fn normal_cones(
    nodes: &[Node4],
    blocks: &[LeafBlock],
    normals: &[DVec3],
) -> Vec<[Cone; 4]> {
    let mut cones = vec![[Cone::EVERYTHING; 4]; nodes.len()];
    fill(nodes, blocks, normals, 0, &mut cones);
    cones
}

/// Fill the cones of node `index`'s lanes and return the range of triangles under it (a subtree's triangles are
/// contiguous in the hierarchy's order). Each lane's cone is fitted to all the normals under it, not merged from
/// its children's cones, which would widen it level by level.
fn fill(
    nodes: &[Node4],
    blocks: &[LeafBlock],
    normals: &[DVec3],
    index: u32,
    cones: &mut [[Cone; 4]],
) -> (usize, usize) {
    let node = &nodes[index as usize];
    let (mut first, mut end) = (usize::MAX, 0);
    for lane in 0..4 {
        if node.is_empty_lane(lane) {
            continue;
        }
        let (child, count) = (node.child[lane], node.count[lane] as usize);
        let (a, b) = if count > 0 {
            let first = blocks[child as usize].first as usize;
            (first, first + count)
        } else {
            fill(nodes, blocks, normals, child, cones)
        };
        cones[index as usize][lane] = Cone::around(normals[a..b].iter().copied());
        first = first.min(a);
        end = end.max(b);
    }
    (first, end)
}

/// Whether the subtree of normal cone `normals` within the box `[lo, hi]` (absolute) may hold a triangle through
/// which light from `y` (outside) refracts to `x` (inside, index `ior`): false only where no normal of the cone
/// lies within reach of −(n ω_x + ω_y) for any point of the box.
pub(super) fn may_refract(
    normals: &Cone,
    (lo, hi): (DVec3, DVec3),
    ior: f64,
    x: DVec3,
    y: DVec3,
) -> bool {
    if normals.cos <= -1.0 {
        return true;
    }
    let centre = (lo + hi) / 2.0;
    let radius = (hi - lo).length() / 2.0;
    let ((ax, chord_x), (ay, chord_y)) = (toward(centre, radius, x), toward(centre, radius, y));
    let v0 = ax * ior + ay;
    // |v − v0| ≤ n |a − a0| + |b − b0|, each at most its cone's chord.
    let spread = ior * chord_x + chord_y;
    let length = v0.length();
    if !(spread < length) {
        return true;
    }
    // The half-vector deviates from −v0 by at most δ, sin δ = spread / |v0|; the normal from its cone's axis by
    // at most θ: some normal can lie along some half-vector only if the angle between −v0 and the axis is at
    // most δ + θ, that is (for δ + θ ≤ π) if its cosine is at least cos δ cos θ − sin δ sin θ.
    let (sin_d, cos_d) = (spread / length, (1.0 - (spread / length).powi(2)).sqrt());
    if normals.cos < -cos_d {
        return true;
    }
    let cos_angle = (-v0 / length).dot(normals.axis);
    // A margin of 1e-9 for rounding.
    cos_angle >= cos_d * normals.cos - sin_d * normals.sin - 1e-9
}
