//! Triangle meshes for a medium's boundary (DESIGN.md §6, `"shape": "mesh"`): OBJ through `tobj`, PLY through
//! `ply-rs-bw`, then checked to be a surface that has an inside before any stage builds on it: every vertex
//! finite, every index in range, no degenerate triangle, closed (every edge shared by exactly two triangles),
//! consistently oriented (those two traverse it in opposite directions) and of positive volume. Vertices at the
//! same position are welded first (an OBJ file splits them by normal or texture coordinate). A mesh oriented
//! inward is turned outward. Sizes read from a file are checked against its length and the memory budget before
//! anything of that size is allocated.

mod convexity;
mod files;
mod procedural;
#[cfg(test)]
mod tests;

use std::collections::HashMap;
use std::path::Path;

use crate::io::ArtifactError;
use crate::limits::human_bytes;

pub use files::write_obj;
use files::{read_obj, read_ply};
pub use procedural::{blob, tessellated_sphere, torus};

/// A closed, outward-oriented triangle mesh in scene units.
#[derive(Debug, Clone, PartialEq)]
pub struct TriangleMesh {
    pub vertices: Vec<[f64; 3]>,
    /// Counter-clockwise seen from outside: the outward normal is (v1 − v0) × (v2 − v0).
    pub triangles: Vec<[u32; 3]>,
    /// Enclosed volume and surface area (for the plan's mean chord 4V/S).
    pub volume: f64,
    pub area: f64,
}

impl TriangleMesh {
    /// The bounding box (smallest and largest coordinate per axis).
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for v in &self.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        (lo, hi)
    }

    /// Whether `p` is inside, by the parity of the crossings of a ray from it (every triangle tested: for the
    /// few points a plan asks about; the renderer's hierarchy answers per ray). The ray's direction is fixed and
    /// irrational to every axis, so that it meets an edge or a vertex only by accident of measure zero.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        let d = [0.577_350_3, 0.577_350_2, 0.577_350_4];
        let mut crossings = 0u32;
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.vertices[i as usize]);
            if ray_crosses_triangle(p, d, a, b, c) {
                crossings += 1;
            }
        }
        crossings % 2 == 1
    }
}

/// Möller–Trumbore: whether the ray p + t d, t > 0, crosses triangle (a, b, c).
fn ray_crosses_triangle(p: [f64; 3], d: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> bool {
    let sub = |x: [f64; 3], y: [f64; 3]| [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
    let cross = |x: [f64; 3], y: [f64; 3]| {
        [
            x[1] * y[2] - x[2] * y[1],
            x[2] * y[0] - x[0] * y[2],
            x[0] * y[1] - x[1] * y[0],
        ]
    };
    let dot = |x: [f64; 3], y: [f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
    let (e1, e2) = (sub(b, a), sub(c, a));
    let h = cross(d, e2);
    let det = dot(e1, h);
    if det == 0.0 {
        return false;
    }
    let s = sub(p, a);
    let u = dot(s, h) / det;
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let q = cross(s, e1);
    let v = dot(d, q) / det;
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    dot(e2, q) / det > 0.0
}

/// A file's positions and triangles as read, before they are welded and checked.
pub(crate) type Soup = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// The largest mesh file read (the file's own length is checked before it is read).
pub const MAX_MESH_FILE_BYTES: u64 = 4 << 30;

/// Bytes of memory per triangle the loaders and a BVH over them plan for (positions, indices, the edge map and
/// the hierarchy's nodes), for the memory check before a file's counts are believed.
pub const BYTES_PER_TRIANGLE: f64 = 200.0;

/// An affine map of points, three rows of four: `p' = A p + b` with `A` the first three columns and `b` the last.
pub type Affine = [[f64; 4]; 3];

/// `m` applied to the point `p`.
pub fn apply_affine(m: &Affine, p: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|r| m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3])
}

/// Read a mesh file (`.obj` or `.ply`, by extension), place it in the scene (`p · scale + translate`) and check it.
pub fn load_mesh(
    path: &Path,
    scale: f64,
    translate: [f64; 3],
) -> Result<TriangleMesh, ArtifactError> {
    load_mesh_transformed(path, scale, translate, None)
}

/// [`load_mesh`] with the placed points mapped by `to_world` too (a mirror is allowed: the check orients the
/// triangles outward whatever the map's handedness).
pub fn load_mesh_transformed(
    path: &Path,
    scale: f64,
    translate: [f64; 3],
    to_world: Option<&Affine>,
) -> Result<TriangleMesh, ArtifactError> {
    let bad = |message: String| ArtifactError::invalid(path, message);
    if !(scale.is_finite() && scale > 0.0) {
        return Err(bad(format!(
            "scale {scale}: must be a finite positive number"
        )));
    }
    if let Some(k) = translate.iter().position(|t| !t.is_finite()) {
        return Err(bad(format!(
            "translate[{k}] {}: not a finite number",
            translate[k]
        )));
    }
    let len = crate::io::file_len(path)?;
    if len > MAX_MESH_FILE_BYTES {
        return Err(bad(format!(
            "{} long, more than the {} a mesh file may be",
            human_bytes(len as f64),
            human_bytes(MAX_MESH_FILE_BYTES as f64)
        )));
    }
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let (positions, triangles) = match extension.as_str() {
        "obj" => read_obj(path, len)?,
        "ply" => read_ply(path, len)?,
        other => {
            return Err(bad(format!(
                "extension {other:?}: a mesh is an .obj or a .ply file"
            )));
        }
    };
    let placed: Vec<[f64; 3]> = positions
        .iter()
        .map(|p| {
            let placed = std::array::from_fn(|k| p[k] * scale + translate[k]);
            to_world.map_or(placed, |m| apply_affine(m, placed))
        })
        .collect();
    check_mesh(placed, triangles).map_err(bad)
}

/// Weld, check and orient a triangle soup: the message names what is wrong, how often, and the first case.
pub fn check_mesh(
    positions: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
) -> Result<TriangleMesh, String> {
    if triangles.is_empty() {
        return Err("no triangles".into());
    }
    let non_finite: Vec<usize> = (0..positions.len())
        .filter(|&k| !positions[k].iter().all(|v| v.is_finite()))
        .collect();
    if let Some(&k) = non_finite.first() {
        return Err(format!(
            "{} of {} vertices are not finite (the first: vertex {k}, {:?})",
            non_finite.len(),
            positions.len(),
            positions[k]
        ));
    }
    // Weld vertices at exactly the same position.
    let mut by_position: HashMap<[u64; 3], u32> = HashMap::new();
    let mut vertices = Vec::new();
    let remap: Vec<u32> = positions
        .iter()
        .map(|p| {
            // +0.0 and −0.0 are one position.
            let key = p.map(|v| (v + 0.0).to_bits());
            *by_position.entry(key).or_insert_with(|| {
                vertices.push(*p);
                (vertices.len() - 1) as u32
            })
        })
        .collect();
    let mut triangles: Vec<[u32; 3]> = triangles
        .iter()
        .map(|t| t.map(|i| remap[i as usize]))
        .collect();
    let extent = {
        let lo = (0..3).map(|k| vertices.iter().map(|v| v[k]).fold(f64::INFINITY, f64::min));
        let hi = (0..3).map(|k| {
            vertices
                .iter()
                .map(|v| v[k])
                .fold(f64::NEG_INFINITY, f64::max)
        });
        lo.zip(hi).map(|(a, b)| b - a).fold(0.0, f64::max)
    };
    let cross = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        let (u, v): ([f64; 3], [f64; 3]) = (
            std::array::from_fn(|k| b[k] - a[k]),
            std::array::from_fn(|k| c[k] - a[k]),
        );
        [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ]
    };
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let degenerate: Vec<usize> = (0..triangles.len())
        .filter(|&k| {
            let t = triangles[k];
            t[0] == t[1]
                || t[1] == t[2]
                || t[0] == t[2]
                || norm(cross(&t)) <= 1e-14 * extent * extent
        })
        .collect();
    if let Some(&k) = degenerate.first() {
        return Err(format!(
            "{} of {} triangles are degenerate (zero area; the first: triangle {k}, vertices {:?})",
            degenerate.len(),
            triangles.len(),
            triangles[k]
        ));
    }
    // Consistently oriented and closed: every directed edge once (a second one is a triangle turned the other way,
    // or an edge of more than two triangles), and its reverse once (else the edge is open).
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(3 * triangles.len());
    for t in &triangles {
        for j in 0..3 {
            *directed.entry((t[j], t[(j + 1) % 3])).or_insert(0) += 1;
        }
    }
    let mut twice: Vec<(u32, u32)> = directed
        .iter()
        .filter(|&(_, &n)| n > 1)
        .map(|(&e, _)| e)
        .collect();
    twice.sort_unstable();
    let mut open: Vec<(u32, u32)> = directed
        .keys()
        .filter(|&&(a, b)| !directed.contains_key(&(b, a)))
        .map(|&(a, b)| (a.min(b), a.max(b)))
        .collect();
    open.sort_unstable();
    open.dedup();
    if let Some(&(a, b)) = twice.first() {
        return Err(format!(
            "inconsistently oriented, or an edge shared by more than two triangles: {} edges are traversed more than once in one direction (the first: from vertex {a} to {b})",
            twice.len()
        ));
    }
    if let Some(&(a, b)) = open.first() {
        return Err(format!(
            "not closed: {} edges are not shared by two triangles (the first: between vertices {a} {:?} and {b} {:?})",
            open.len(),
            vertices[a as usize],
            vertices[b as usize]
        ));
    }
    let volume = triangles
        .iter()
        .map(|t| {
            let a = vertices[t[0] as usize];
            let n = cross(t);
            (a[0] * n[0] + a[1] * n[1] + a[2] * n[2]) / 6.0
        })
        .sum::<f64>();
    let area = triangles.iter().map(|t| 0.5 * norm(cross(t))).sum::<f64>();
    if volume.abs() <= 1e-12 * extent.powi(3) {
        return Err(format!(
            "encloses no volume ({volume:e} for a mesh {extent:e} across)"
        ));
    }
    if volume < 0.0 {
        triangles.iter_mut().for_each(|t| t.swap(1, 2));
    }
    Ok(TriangleMesh {
        vertices,
        triangles,
        volume: volume.abs(),
        area,
    })
}
