//! Mesh files: OBJ read through `tobj`, PLY through `ply-rs-bw`, OBJ written.

use std::io::BufReader;
use std::path::Path;

use super::{BYTES_PER_TRIANGLE, Soup, TriangleMesh};
use crate::io::ArtifactError;
use crate::limits::check_memory;

/// The OBJ file's triangles (polygons fanned into triangles by `tobj`), every object of the file in one mesh.
pub(super) fn read_obj(path: &Path, len: u64) -> Result<Soup, ArtifactError> {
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
pub(super) fn read_ply(path: &Path, len: u64) -> Result<Soup, ArtifactError> {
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
