//! Triangle meshes for a medium's boundary (DESIGN.md §6, `"shape": "mesh"`): OBJ through `tobj`, PLY through
//! `ply-rs-bw`, then checked to be a surface that has an inside before any stage builds on it: every vertex
//! finite, every index in range, no degenerate triangle, closed (every edge shared by exactly two triangles),
//! consistently oriented (those two traverse it in opposite directions) and of positive volume. Vertices at the
//! same position are welded first (an OBJ file splits them by normal or texture coordinate). A mesh oriented
//! inward is turned outward. Sizes read from a file are checked against its length and the memory budget before
//! anything of that size is allocated.

use std::collections::HashMap;
use std::io::BufReader;
use std::path::Path;

use crate::io::ArtifactError;
use crate::limits::{check_memory, human_bytes};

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
type Soup = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// The largest mesh file read (the file's own length is checked before it is read).
pub const MAX_MESH_FILE_BYTES: u64 = 4 << 30;

/// Bytes of memory per triangle the loaders and a BVH over them plan for (positions, indices, the edge map and
/// the hierarchy's nodes), for the memory check before a file's counts are believed.
pub const BYTES_PER_TRIANGLE: f64 = 200.0;

/// Read a mesh file (`.obj` or `.ply`, by extension), place it in the scene (`p · scale + translate`) and check it.
pub fn load_mesh(
    path: &Path,
    scale: f64,
    translate: [f64; 3],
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
        .map(|p| std::array::from_fn(|k| p[k] * scale + translate[k]))
        .collect();
    check_mesh(placed, triangles).map_err(bad)
}

/// The OBJ file's triangles (polygons fanned into triangles by `tobj`), every object of the file in one mesh.
fn read_obj(path: &Path, len: u64) -> Result<Soup, ArtifactError> {
    // An OBJ line holds at most one vertex or face, of at least 6 bytes ("v 0 0 0" less a separator).
    check_memory(
        &format!("mesh {}", path.display()),
        len as f64 / 6.0 * BYTES_PER_TRIANGLE,
    )
    .map_err(|e| ArtifactError::invalid(path, e.to_string()))?;
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let file = std::fs::File::open(path).map_err(|source| ArtifactError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut reader = BufReader::new(file);
    // Materials are not the medium's business: every `mtllib` resolves to none.
    let (models, _) = tobj::load_obj_buf(&mut reader, &options, |_| {
        Ok((Vec::new(), Default::default()))
    })
    .map_err(|e| ArtifactError::invalid(path, format!("not a readable OBJ file: {e}")))?;
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for model in &models {
        let mesh = &model.mesh;
        let base = positions.len();
        positions.extend(mesh.positions.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
        let count = (positions.len() - base) as u64;
        for (k, t) in mesh.indices.chunks_exact(3).enumerate() {
            if let Some(&i) = t.iter().find(|&&i| u64::from(i) >= count) {
                return Err(ArtifactError::invalid(
                    path,
                    format!(
                        "object {:?}: triangle {k} refers to vertex {i} of {count}",
                        model.name
                    ),
                ));
            }
            triangles.push(std::array::from_fn(|j| {
                (base as u64 + u64::from(t[j])) as u32
            }));
        }
    }
    Ok((positions, triangles))
}

/// The PLY file's `vertex` (x, y, z) and `face` (`vertex_indices` or `vertex_index`, polygons fanned into
/// triangles) elements, in any of the three encodings.
fn read_ply(path: &Path, len: u64) -> Result<Soup, ArtifactError> {
    use ply_rs_bw::parser::{Parser, Reader};
    use ply_rs_bw::ply::{DefaultElement, Property};
    let bad = |message: String| ArtifactError::invalid(path, message);
    let file = std::fs::File::open(path).map_err(|source| ArtifactError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut reader = Reader::new(BufReader::new(file));
    let parser = Parser::<DefaultElement>::new();
    let header = parser
        .read_header(&mut reader)
        .map_err(|e| bad(format!("not a readable PLY header: {e}")))?;
    let count = |name: &str| header.elements.get(name).map_or(0, |e| e.count as u64);
    let (vertices, faces) = (count("vertex"), count("face"));
    if vertices == 0 || faces == 0 {
        return Err(bad(format!(
            "the header declares {vertices} vertices and {faces} faces: a mesh needs both"
        )));
    }
    // Each vertex takes at least 3 bytes and each face 4 (binary: one byte per coordinate, a count and three
    // one-byte indices): a header that declares more than the file holds is refused before the payload is read.
    if vertices
        .saturating_mul(3)
        .saturating_add(faces.saturating_mul(4))
        > len
    {
        return Err(bad(format!(
            "the header declares {vertices} vertices and {faces} faces, more than its {len} bytes can hold"
        )));
    }
    check_memory(
        &format!("mesh {}", path.display()),
        faces.max(vertices) as f64 * BYTES_PER_TRIANGLE,
    )
    .map_err(|e| bad(e.to_string()))?;
    let payload = parser
        .read_payload(&mut reader, &header)
        .map_err(|e| bad(format!("not a readable PLY payload: {e}")))?;
    let scalar = |p: &Property| -> Option<f64> {
        Some(match *p {
            Property::Char(v) => f64::from(v),
            Property::UChar(v) => f64::from(v),
            Property::Short(v) => f64::from(v),
            Property::UShort(v) => f64::from(v),
            Property::Int(v) => f64::from(v),
            Property::UInt(v) => f64::from(v),
            Property::Float(v) => f64::from(v),
            Property::Double(v) => v,
            _ => return None,
        })
    };
    let list = |p: &Property| -> Option<Vec<i64>> {
        Some(match p {
            Property::ListChar(v) => v.iter().map(|&x| i64::from(x)).collect(),
            Property::ListUChar(v) => v.iter().map(|&x| i64::from(x)).collect(),
            Property::ListShort(v) => v.iter().map(|&x| i64::from(x)).collect(),
            Property::ListUShort(v) => v.iter().map(|&x| i64::from(x)).collect(),
            Property::ListInt(v) => v.iter().map(|&x| i64::from(x)).collect(),
            Property::ListUInt(v) => v.iter().map(|&x| i64::from(x)).collect(),
            _ => return None,
        })
    };
    let mut positions = Vec::new();
    for (k, v) in payload.get("vertex").into_iter().flatten().enumerate() {
        let mut p = [0.0; 3];
        for (axis, name) in ["x", "y", "z"].iter().enumerate() {
            p[axis] = v
                .get(*name)
                .and_then(scalar)
                .ok_or_else(|| bad(format!("vertex {k}: no numeric property {name:?}")))?;
        }
        positions.push(p);
    }
    let mut triangles = Vec::new();
    for (k, f) in payload.get("face").into_iter().flatten().enumerate() {
        let indices = f
            .get("vertex_indices")
            .or_else(|| f.get("vertex_index"))
            .and_then(list)
            .ok_or_else(|| bad(format!("face {k}: no integer list \"vertex_indices\"")))?;
        if indices.len() < 3 {
            return Err(bad(format!(
                "face {k}: {} vertices, fewer than three",
                indices.len()
            )));
        }
        if let Some(&i) = indices
            .iter()
            .find(|&&i| i < 0 || i as u64 >= positions.len() as u64)
        {
            return Err(bad(format!(
                "face {k} refers to vertex {i} of {}",
                positions.len()
            )));
        }
        for j in 1..indices.len() - 1 {
            triangles.push([indices[0] as u32, indices[j] as u32, indices[j + 1] as u32]);
        }
    }
    Ok((positions, triangles))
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

/// Write a mesh as a Wavefront OBJ (for fixtures and exports).
pub fn write_obj(mesh: &TriangleMesh, mut out: impl std::io::Write) -> std::io::Result<()> {
    for v in &mesh.vertices {
        writeln!(out, "v {} {} {}", v[0], v[1], v[2])?;
    }
    for t in &mesh.triangles {
        writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetrahedron() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        (
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
            vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        )
    }

    #[test]
    fn a_tetrahedron_has_its_exact_volume_and_area_in_either_orientation() {
        let (v, t) = tetrahedron();
        let m = check_mesh(v.clone(), t.clone()).unwrap();
        assert!((m.volume - 1.0 / 6.0).abs() < 1e-15);
        let area = 1.5 + 3f64.sqrt() / 2.0;
        assert!((m.area - area).abs() < 1e-14);
        // Inward-facing: turned outward, the same volume.
        let inward: Vec<[u32; 3]> = t.iter().map(|&[a, b, c]| [a, c, b]).collect();
        let flipped = check_mesh(v, inward).unwrap();
        assert!((flipped.volume - 1.0 / 6.0).abs() < 1e-15);
        assert_eq!(flipped.triangles, m.triangles);
    }

    #[test]
    fn the_subdivided_octahedron_converges_to_the_spheres_volume() {
        let exact = 4.0 / 3.0 * std::f64::consts::PI * 8.0;
        let mut last = f64::INFINITY;
        for level in 2..6 {
            let m = tessellated_sphere([1.0, 2.0, 3.0], 2.0, level);
            assert_eq!(m.triangles.len(), 8 << (2 * level));
            let error = (exact - m.volume) / exact;
            // Inscribed: below the sphere, and about four times closer each level.
            assert!(error > 0.0 && error < last / 3.0, "level {level}: {error}");
            last = error;
        }
        assert!(last < 2e-3);
    }

    #[test]
    fn open_inconsistent_degenerate_and_non_finite_meshes_are_refused_by_name() {
        let (v, t) = tetrahedron();
        let open = check_mesh(v.clone(), t[..3].to_vec()).unwrap_err();
        assert!(open.starts_with("not closed: 3 edges"), "{open}");
        let mut turned = t.clone();
        turned[3] = [1, 3, 2];
        let inconsistent = check_mesh(v.clone(), turned).unwrap_err();
        assert!(
            inconsistent.starts_with("inconsistently oriented"),
            "{inconsistent}"
        );
        let mut nan = v.clone();
        nan[2][1] = f64::NAN;
        let non_finite = check_mesh(nan, t.clone()).unwrap_err();
        assert!(
            non_finite.starts_with("1 of 4 vertices are not finite (the first: vertex 2"),
            "{non_finite}"
        );
        let mut flat = v.clone();
        flat[3] = [0.5, 0.5, 0.0];
        let degenerate = check_mesh(flat, t.clone()).unwrap_err();
        assert!(degenerate.contains("degenerate"), "{degenerate}");
        let mut repeated = t.clone();
        repeated.push([0, 0, 1]);
        assert!(check_mesh(v, repeated).unwrap_err().contains("degenerate"));
    }

    #[test]
    fn obj_and_ply_files_load_placed_and_welded() {
        let dir = std::env::temp_dir().join(format!("msnet-mesh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let sphere = tessellated_sphere([0.0; 3], 1.0, 2);
        let obj = dir.join("sphere.obj");
        let mut bytes = Vec::new();
        write_obj(&sphere, &mut bytes).unwrap();
        std::fs::write(&obj, &bytes).unwrap();
        let loaded = load_mesh(&obj, 2.0, [1.0, 0.0, 0.0]).unwrap();
        assert_eq!(loaded.triangles.len(), sphere.triangles.len());
        assert!((loaded.volume - 8.0 * sphere.volume).abs() < 1e-9 * loaded.volume);
        // A cube as quads, each corner written once per face (split vertices, as exporters do): welded and closed.
        let mut cube = String::new();
        let corner = |k: u32| [(k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64];
        let faces = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        for (f, face) in faces.iter().enumerate() {
            for &k in face {
                let p = corner(k);
                cube.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
            }
            let b = 4 * f + 1;
            cube.push_str(&format!("f {} {} {} {}\n", b, b + 1, b + 2, b + 3));
        }
        let cube_obj = dir.join("cube.obj");
        std::fs::write(&cube_obj, cube).unwrap();
        let c = load_mesh(&cube_obj, 1.0, [0.0; 3]).unwrap();
        assert_eq!((c.vertices.len(), c.triangles.len()), (8, 12));
        assert!((c.volume - 1.0).abs() < 1e-15 && (c.area - 6.0).abs() < 1e-15);
        // The same tetrahedron as an ASCII PLY with a quad-free face list.
        let ply = dir.join("tetra.ply");
        std::fs::write(
            &ply,
            "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
             element face 4\nproperty list uchar int vertex_indices\nend_header\n\
             0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n",
        )
        .unwrap();
        let t = load_mesh(&ply, 1.0, [0.0; 3]).unwrap();
        assert!((t.volume - 1.0 / 6.0).abs() < 1e-7);
        // A header that declares more than the file holds, an index out of range, a bad extension.
        std::fs::write(
            dir.join("huge.ply"),
            "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n\
             property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n",
        )
        .unwrap();
        let huge = load_mesh(&dir.join("huge.ply"), 1.0, [0.0; 3])
            .unwrap_err()
            .to_string();
        assert!(huge.contains("more than its"), "{huge}");
        std::fs::write(
            dir.join("range.obj"),
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n",
        )
        .unwrap();
        assert!(load_mesh(&dir.join("range.obj"), 1.0, [0.0; 3]).is_err());
        std::fs::write(dir.join("mesh.stl"), "solid").unwrap();
        let stl = load_mesh(&dir.join("mesh.stl"), 1.0, [0.0; 3])
            .unwrap_err()
            .to_string();
        assert!(stl.contains("an .obj or a .ply"), "{stl}");
        assert!(load_mesh(&obj, -1.0, [0.0; 3]).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
