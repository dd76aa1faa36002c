//! The hierarchy's queries against brute force and against shapes whose crossings are known.

use super::*;
use msnet_artifacts::mesh::{tessellated_sphere, torus};
use rand::{RngExt, SeedableRng};

fn brute_force(shape: &MeshShape, o: DVec3, d: DVec3, t_min: f64) -> Option<(f64, bool)> {
    let ray = WatertightRay::new(o, d);
    shape
        .triangles
        .iter()
        .zip(&shape.normals)
        .filter_map(|(t, n)| Some((ray.hit(t, t_min, f64::INFINITY)?, n.dot(d) < 0.0)))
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

/// One traversal's intervals are the intervals found one after the other by `first_interval`, on rays from
/// outside a torus (up to two intervals) and a tessellated sphere.
#[test]
fn collected_intervals_match_the_first_interval_chain() {
    let torus = MeshShape::new(&torus([0.0; 3], 1.0, 0.4, 48, 24));
    let sphere = MeshShape::new(&tessellated_sphere([0.0; 3], 1.0, 3));
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(9);
    let mut two = 0;
    for k in 0..3000 {
        let shape = if k % 3 == 0 { &sphere } else { &torus };
        let o = 4.0 * msnet_medium::sample_uniform_sphere([rng.random(), rng.random()]);
        let target = DVec3::new(
            rng.random_range(-1.2..1.2),
            rng.random_range(-1.2..1.2),
            rng.random_range(-0.5..0.5),
        );
        let d = (target - o).normalize();
        let mut chain = Vec::new();
        let mut from = 0.0;
        while let Some((a, b)) = shape.first_interval(o + d * from, d) {
            chain.push((from + a, from + b));
            from += b;
        }
        let mut collected = Vec::new();
        shape.intervals_from_outside(o, d, &mut collected);
        assert_eq!(collected.len(), chain.len(), "from {o} along {d}");
        for (c, f) in collected.iter().zip(&chain) {
            assert!(
                (c.0 - f.0).abs() < 1e-9 && (c.1 - f.1).abs() < 1e-9,
                "{c:?} against {f:?}"
            );
        }
        two += usize::from(chain.len() == 2);
    }
    assert!(two > 100, "too few rays crossed the torus twice: {two}");
}

/// The length inside by one traversal is the sum of the `first_interval` chain's pieces, from points inside and
/// outside a torus, with and without a t_max that cuts an interval.
#[test]
fn the_length_inside_matches_the_first_interval_chain() {
    let shape = MeshShape::new(&torus([0.0; 3], 1.0, 0.4, 48, 24));
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(13);
    let mut inside = 0;
    for _ in 0..3000 {
        let o = DVec3::new(
            rng.random_range(-1.5..1.5),
            rng.random_range(-1.5..1.5),
            rng.random_range(-0.5..0.5),
        );
        let d = msnet_medium::sample_uniform_sphere([rng.random(), rng.random()]);
        let t_max = if rng.random::<f64>() < 0.5 {
            f64::INFINITY
        } else {
            rng.random_range(0.0..3.0)
        };
        let mut chain = 0.0;
        let mut from = 0.0;
        while let Some((a, b)) = shape.first_interval(o + d * from, d) {
            let (a, b) = (from + a, from + b);
            chain += (b.min(t_max) - a).max(0.0);
            from = b;
        }
        let got = shape.length_inside(o, d, t_max);
        assert!(
            (got - chain).abs() < 1e-9,
            "from {o} along {d}: {got} against {chain}"
        );
        inside += usize::from(shape.inside(o));
    }
    assert!(inside > 200, "too few origins inside: {inside}");
}

/// The f32 box tests run on a ray moved next to the mesh: rays from a million mesh sizes away (a directional
/// light's far origin), and rays along the axes lying exactly in the planes of boxes' faces (through vertices
/// of an axis-aligned grid), find the closest hit every triangle tested one by one finds.
#[test]
fn far_origins_and_rays_in_box_planes_find_the_brute_force_hit() {
    let shape = MeshShape::new(&tessellated_sphere([3.0, -2.0, 1.0], 0.5, 4));
    let centre = DVec3::new(3.0, -2.0, 1.0);
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(21);
    let mut hits = 0;
    for _ in 0..2000 {
        let d = msnet_medium::sample_uniform_sphere([rng.random(), rng.random()]);
        let aim = centre + 0.6 * msnet_medium::sample_uniform_sphere([rng.random(), rng.random()]);
        let o = aim - d * 1e6;
        let got = shape
            .closest_hit(o, d, 0.0, f64::INFINITY, Facing::Any)
            .map(|h| (h.t, h.entering));
        assert_eq!(got, brute_force(&shape, o, d, 0.0), "from {o} along {d}");
        hits += usize::from(got.is_some());
    }
    // Axis rays through the vertices' own coordinates: their origins lie in the planes of leaf boxes' faces.
    // Where the ray grazes the sphere at a vertex, triangles facing both ways meet it at one t: either is right.
    for (k, v) in shape
        .triangles
        .iter()
        .flat_map(|t| t.v)
        .enumerate()
        .step_by(7)
    {
        let d = [DVec3::X, DVec3::NEG_Y, DVec3::Z][k % 3];
        let o = v - d * 2.0;
        let got = shape.closest_hit(o, d, 0.0, f64::INFINITY, Facing::Any);
        let want = brute_force(&shape, o, d, 0.0);
        assert_eq!(got.map(|h| h.t), want.map(|w| w.0), "from {o} along {d}");
        if let Some(h) = got {
            let ray = WatertightRay::new(o, d);
            let facings_at_t = shape
                .triangles
                .iter()
                .zip(&shape.normals)
                .filter(|(t, _)| ray.hit(t, 0.0, f64::INFINITY) == Some(h.t))
                .map(|(_, n)| n.dot(d) < 0.0);
            assert!(
                facings_at_t.into_iter().any(|e| e == h.entering),
                "from {o} along {d}"
            );
        }
        hits += usize::from(got.is_some());
    }
    assert!(hits > 1000, "too few rays hit to test anything: {hits}");
}

/// The SSE box test and the lane-by-lane one agree bit for bit, on the hierarchy's own nodes and on rays along
/// axes whose origins lie in the boxes' faces (the slabs that give NaN), and the leaf blocks' four-at-once
/// triangle test gives each triangle's own hit.
#[test]
fn the_side_by_side_tests_match_their_lane_by_lane_forms() {
    let shape = MeshShape::new(&torus([0.0; 3], 1.0, 0.4, 24, 12));
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(9);
    for r in 0..2000 {
        let node = &shape.nodes[rng.random_range(0..shape.nodes.len())];
        let (o, d) = if r % 2 == 0 {
            let o = DVec3::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-1.0..1.0),
            );
            (
                o,
                msnet_medium::sample_uniform_sphere([rng.random(), rng.random()]),
            )
        } else {
            // An origin on a face of lane 0's box, along an axis.
            let (lo, _) = node.lane_box(0);
            let axis = [DVec3::X, DVec3::Y, DVec3::Z][r % 3];
            (lo + shape.anchor, if r % 4 == 1 { axis } else { -axis })
        };
        let ray = TraversalRay::new(o, d, shape.anchor, 0.0);
        let (near, far) = (ray.near(0.0), ray.far(f64::INFINITY));
        let (a, b) = (
            ray.entries(node, near, far),
            ray.entries_scalar(node, near, far),
        );
        assert_eq!(a.1, b.1, "lanes entered from {o} along {d}");
        for lane in 0..4 {
            if a.1 & (1 << lane) != 0 {
                assert_eq!(a.0[lane].to_bits(), b.0[lane].to_bits(), "lane {lane}");
            }
        }
    }
    let mut hits = 0;
    for _ in 0..2000 {
        let o = DVec3::new(
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
            0.5,
        );
        let d = (DVec3::new(
            rng.random_range(-1.5..1.5),
            rng.random_range(-1.5..1.5),
            0.0,
        ) - o)
            .normalize();
        let ray = WatertightRay::new(o, d);
        for node in &shape.nodes {
            for lane in 0..4 {
                let count = node.count[lane];
                if count == 0 {
                    continue;
                }
                let block = &shape.blocks[node.child[lane] as usize];
                let got = match ray.kz {
                    0 => ray.hits_along::<0>(block, count, 0.0, f64::INFINITY),
                    1 => ray.hits_along::<1>(block, count, 0.0, f64::INFINITY),
                    _ => ray.hits_along::<2>(block, count, 0.0, f64::INFINITY),
                };
                for (i, &t) in got.iter().enumerate() {
                    let want = (i < count as usize)
                        .then(|| {
                            ray.hit(
                                &shape.triangles[block.first as usize + i],
                                0.0,
                                f64::INFINITY,
                            )
                        })
                        .flatten();
                    assert_eq!(t, want.unwrap_or(f64::INFINITY));
                    hits += usize::from(want.is_some());
                }
            }
        }
    }
    assert!(hits > 1000, "too few hits to test anything: {hits}");
}
