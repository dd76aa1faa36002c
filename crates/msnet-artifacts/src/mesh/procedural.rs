//! Closed meshes made by formula, for fixtures and tests.

use std::collections::HashMap;

use super::{TriangleMesh, check_mesh};

/// A sphere as a closed mesh: the octahedron subdivided `level` times with its vertices on the sphere (8 · 4^level
/// triangles), for tests and fixtures that compare a mesh with the analytic shape.
pub fn tessellated_sphere(center: [f64; 3], radius: f64, level: u32) -> TriangleMesh {
    let mut vertices: Vec<[f64; 3]> = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    for _ in 0..level {
        let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, vertices: &mut Vec<[f64; 3]>| {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let (p, q) = (vertices[a as usize], vertices[b as usize]);
                let m: [f64; 3] = std::array::from_fn(|k| 0.5 * (p[k] + q[k]));
                let l = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
                vertices.push(m.map(|v| v / l));
                (vertices.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(4 * triangles.len());
        for &[a, b, c] in &triangles {
            let (ab, bc, ca) = (
                midpoint(a, b, &mut vertices),
                midpoint(b, c, &mut vertices),
                midpoint(c, a, &mut vertices),
            );
            next.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        triangles = next;
    }
    let placed = vertices
        .iter()
        .map(|v| std::array::from_fn(|k| center[k] + radius * v[k]))
        .collect();
    check_mesh(placed, triangles).expect("the subdivided octahedron is closed and oriented")
}

/// A torus about the z axis through `center` (tube radius `minor` around a circle of radius `major`), with
/// `around` segments along the circle and `across` around the tube (2 · around · across triangles): closed,
/// concave and with a hole, so a line can cross it four times.
pub fn torus(center: [f64; 3], major: f64, minor: f64, around: u32, across: u32) -> TriangleMesh {
    use std::f64::consts::TAU;
    let mut vertices = Vec::with_capacity((around * across) as usize);
    for i in 0..around {
        let u = TAU * f64::from(i) / f64::from(around);
        for j in 0..across {
            let v = TAU * f64::from(j) / f64::from(across);
            let r = major + minor * v.cos();
            vertices.push([
                center[0] + r * u.cos(),
                center[1] + r * u.sin(),
                center[2] + minor * v.sin(),
            ]);
        }
    }
    let index = |i: u32, j: u32| (i % around) * across + (j % across);
    let mut triangles = Vec::with_capacity(2 * vertices.len());
    for i in 0..around {
        for j in 0..across {
            let (a, b, c, d) = (
                index(i, j),
                index(i + 1, j),
                index(i + 1, j + 1),
                index(i, j + 1),
            );
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    check_mesh(vertices, triangles).expect("the torus is closed and oriented")
}

/// A smooth star-shaped blob: the unit sphere subdivided `level` times (8 · 4^level triangles), each vertex moved
/// along its direction u to radius `radius` · (1 + 0.2 sin(3 u_x + 1) sin(2 u_y) + 0.15 cos(4 u_z − u_x)), so it has
/// bumps and dents of several sizes (concave between them) and stays star-shaped about `center`.
pub fn blob(center: [f64; 3], radius: f64, level: u32) -> TriangleMesh {
    let unit = tessellated_sphere([0.0; 3], 1.0, level);
    let placed = unit
        .vertices
        .iter()
        .map(|u| {
            let r = radius
                * (1.0
                    + 0.2 * (3.0 * u[0] + 1.0).sin() * (2.0 * u[1]).sin()
                    + 0.15 * (4.0 * u[2] - u[0]).cos());
            std::array::from_fn(|k| center[k] + r * u[k])
        })
        .collect();
    check_mesh(placed, unit.triangles)
        .expect("a star-shaped displacement keeps the sphere closed and oriented")
}
