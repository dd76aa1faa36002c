//! Building the mesh's hierarchy: a binary tree by the binned surface-area heuristic, four triangles a leaf at
//! most, collapsed into a four-wide tree whose nodes hold their children's boxes as f32 lanes, relative to the
//! mesh's centre and padded, so that one node's four slab tests run side by side and never cull a box the ray
//! hits (see [`super::primitives::TraversalRay`]).

use glam::DVec3;

use super::primitives::{LeafBlock, Node4, Triangle};

/// Largest triangles per leaf.
pub(super) const LEAF_TRIANGLES: usize = 4;
/// Bins of the surface-area heuristic per split.
const BINS: usize = 12;
/// Below this depth of the binary tree its split is the list's halves whatever the heuristic says, so that the
/// tree is at most 48 + 32 levels deep and the traversal's stack holds.
const SAH_DEPTH: u32 = 48;

/// A subtree of the binary tree as its parent records it: its box, and an interior node's index into the
/// binary nodes or a leaf's first triangle and count.
#[derive(Debug, Clone, Copy)]
struct ChildRef {
    min: DVec3,
    max: DVec3,
    index: u32,
    count: u32,
}

/// An interior node of the binary tree.
#[derive(Debug, Clone, Copy)]
struct BinaryNode {
    children: [ChildRef; 2],
}

fn surface_area(min: DVec3, max: DVec3) -> f64 {
    let e = (max - min).max(DVec3::ZERO);
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}

/// The hierarchy over `triangles`: the four-wide nodes (the root first) and the triangles' order in its leaves.
/// `anchor` is the point the nodes' boxes are relative to, `pad` how far each box is widened on every side.
pub(super) fn build_hierarchy(
    triangles: &[Triangle],
    anchor: DVec3,
    pad: f64,
) -> (Vec<Node4>, Vec<u32>) {
    let centroids: Vec<DVec3> = triangles
        .iter()
        .map(|t| (t.v[0] + t.v[1] + t.v[2]) / 3.0)
        .collect();
    let mut order: Vec<u32> = (0..triangles.len() as u32).collect();
    let mut binary = Vec::with_capacity(2 * triangles.len() / LEAF_TRIANGLES + 1);
    // The root is always an interior node, binary node 0 (a closed mesh has at least four triangles).
    build_binary(triangles, &centroids, &mut order, 0, 0, &mut binary);
    let mut nodes = Vec::with_capacity(binary.len() / 2 + 1);
    collapse(&binary, 0, anchor, pad, &mut nodes);
    (nodes, order)
}

/// Build the binary subtree over `order[..]` (triangles by index; `offset` is where `order` starts in the final
/// triangle order): a leaf of at most [`LEAF_TRIANGLES`] (never the root), or an interior node appended to `nodes`.
fn build_binary(
    triangles: &[Triangle],
    centroids: &[DVec3],
    order: &mut [u32],
    offset: u32,
    depth: u32,
    nodes: &mut Vec<BinaryNode>,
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
    if order.len() <= LEAF_TRIANGLES && depth > 0 {
        return ChildRef {
            min,
            max,
            index: offset,
            count: order.len() as u32,
        };
    }
    let split = sah_split(triangles, centroids, order, (cmin, cmax), depth);
    let index = nodes.len() as u32;
    let placeholder = ChildRef {
        min,
        max,
        index: 0,
        count: 0,
    };
    nodes.push(BinaryNode {
        children: [placeholder; 2],
    });
    let (first, second) = order.split_at_mut(split);
    let children = [
        build_binary(triangles, centroids, first, offset, depth + 1, nodes),
        build_binary(
            triangles,
            centroids,
            second,
            offset + split as u32,
            depth + 1,
            nodes,
        ),
    ];
    nodes[index as usize].children = children;
    ChildRef {
        min,
        max,
        index,
        count: 0,
    }
}

/// Where to split `order`, partitioned in place: the bin boundary along the centroids' longest axis with the least
/// area-weighted triangle count, or the halves where that leaves a side empty.
fn sah_split(
    triangles: &[Triangle],
    centroids: &[DVec3],
    order: &mut [u32],
    (cmin, cmax): (DVec3, DVec3),
    depth: u32,
) -> usize {
    let extent = cmax - cmin;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    if extent[axis] <= 0.0 || depth >= SAH_DEPTH {
        return order.len() / 2;
    }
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
}

/// The four-wide node for binary node `index`, appended to `nodes` before its subtrees: up to four of its
/// descendants, found by opening the interior child of largest area until four are held, each an interior node
/// (collapsed in turn) or a leaf. Returns the node's index.
fn collapse(
    binary: &[BinaryNode],
    index: u32,
    anchor: DVec3,
    pad: f64,
    nodes: &mut Vec<Node4>,
) -> u32 {
    let mut held: Vec<ChildRef> = binary[index as usize].children.to_vec();
    while held.len() < 4 {
        let widest = held
            .iter()
            .enumerate()
            .filter(|(_, c)| c.count == 0)
            .max_by(|a, b| {
                surface_area(a.1.min, a.1.max).total_cmp(&surface_area(b.1.min, b.1.max))
            })
            .map(|(k, _)| k);
        let Some(k) = widest else { break };
        let opened = held.swap_remove(k);
        held.extend(binary[opened.index as usize].children);
    }
    let me = nodes.len() as u32;
    nodes.push(Node4::EMPTY);
    for (lane, c) in held.iter().enumerate() {
        let child = if c.count == 0 {
            collapse(binary, c.index, anchor, pad, nodes)
        } else {
            c.index
        };
        nodes[me as usize].set_lane(lane, c.min - anchor, c.max - anchor, pad, child, c.count);
    }
    me
}

/// The leaves' triangles as blocks ([`LeafBlock`]), in the order of their nodes; each leaf lane of
/// `nodes` then points at its block instead of its first triangle.
pub(super) fn leaf_blocks(nodes: &mut [Node4], triangles: &[Triangle]) -> Vec<LeafBlock> {
    let mut blocks = Vec::new();
    for node in nodes.iter_mut() {
        for lane in 0..4 {
            let (first, count) = (node.child[lane], node.count[lane]);
            if count > 0 {
                let range = first as usize..(first + count) as usize;
                node.child[lane] = blocks.len() as u32;
                blocks.push(LeafBlock::new(&triangles[range], first));
            }
        }
    }
    blocks
}
