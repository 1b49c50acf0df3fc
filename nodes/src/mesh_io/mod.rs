//! Mesh files: PLY (ASCII, binary little/big endian), Wavefront OBJ and STL (binary, ASCII).
//!
//! [`read_mesh`] and [`write_mesh`] dispatch on the file extension (`.ply`, `.obj`, `.stl`,
//! case-insensitive). Readers never panic on malformed input: truncated data, wrong counts,
//! out-of-range indices and non-finite coordinates are `Error::Format`
//! naming the file and the cause. Polygons are triangulated as fans. Each format also has a
//! `*_from_bytes` parser (for fuzzing and in-memory data) and a format-specific writer.
//!
//! What is kept: PLY keeps positions, normals, colours, texture coordinates (`s t`, `u v` or
//! `texture_u texture_v`), the (φ, z) chart (`chart_phi chart_z`) and any other scalar vertex
//! property as a named attribute; OBJ keeps positions, `vt`, `vn`, per-vertex colours
//! (`v x y z r g b`), `mtllib`/`usemtl` names ([`ObjInfo`]); STL keeps positions only
//! (vertices welded by exact coordinate equality).

mod obj;
mod params;
mod ply;
mod stl;
mod vtu;

pub use self::obj::{obj_from_bytes, read_obj, write_obj, ObjInfo};
pub use self::params::{ReadMeshParams, WriteMeshParams};
pub use self::ply::{ply_from_bytes, read_ply, write_ply, write_ply_with, PlyFormat};
pub use self::stl::{read_stl, stl_from_bytes, write_stl};
pub use self::vtu::{vtk_cell, write_vtu, write_vtu_as, VtuCounts, VtuEncoding, WriteModelParams};

use crate::error::{Error, Result};
use crate::TriMesh;
use std::path::Path;

fn extension(path: &Path) -> String {
    path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase()
}

/// Reads a mesh, choosing the format by extension (`.ply`, `.obj`, `.stl`).
pub fn read_mesh(path: impl AsRef<Path>) -> Result<TriMesh> {
    let path = path.as_ref();
    match extension(path).as_str() {
        "ply" => read_ply(path),
        "obj" => read_obj(path).map(|(m, _)| m),
        "stl" => read_stl(path),
        e => Err(Error::format(path, format!("unknown mesh extension '.{e}'; use .ply, .obj or .stl"))),
    }
}

/// Writes a mesh, choosing the format by extension: `.ply` (binary little endian), `.obj`,
/// `.stl` (binary).
pub fn write_mesh(path: impl AsRef<Path>, mesh: &TriMesh) -> Result<()> {
    write_mesh_with(path, mesh, true)
}

/// [`write_mesh`]; a PLY leaves out the chart and the nodal chart derivatives unless
/// `chart_data` (see [`write_ply_with`]).
pub fn write_mesh_with(path: impl AsRef<Path>, mesh: &TriMesh, chart_data: bool) -> Result<()> {
    let path = path.as_ref();
    match extension(path).as_str() {
        "ply" => write_ply_with(path, mesh, PlyFormat::BinaryLittleEndian, chart_data),
        "obj" => write_obj(path, mesh, None),
        "stl" => write_stl(path, mesh, false),
        e => Err(Error::format(path, format!("unknown mesh extension '.{e}'; use .ply, .obj or .stl"))),
    }
}

/// Reads a whole file.
fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// Writes a whole file.
fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| Error::io(path, e))
}

/// Checks indices and finiteness of a freshly parsed mesh.
fn check_parsed(mesh: &TriMesh, path: &Path) -> Result<()> {
    mesh.sanity_check().map_err(|m| Error::format(path, m))
}

/// Fan-triangulates polygon `poly` (≥ 3 vertices) into `out`.
fn fan(poly: &[u32], out: &mut Vec<[u32; 3]>) {
    for k in 1..poly.len() - 1 {
        out.push([poly[0], poly[k], poly[k + 1]]);
    }
}

#[cfg(test)]
mod tests;
