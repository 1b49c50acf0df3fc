//! Wavefront OBJ reader and writer.

use super::{check_parsed, fan, read_bytes, write_bytes};
use crate::error::{Error, Result};
use crate::TriMesh;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// What an OBJ file held beyond the mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjInfo {
    /// `mtllib` file names, as written (relative to the OBJ file).
    pub mtllib: Vec<String>,
    /// `usemtl` material names in order of first use.
    pub materials: Vec<String>,
    /// `v` records in the file.
    pub n_positions: usize,
    /// Vertices added because one `v` was used with several `vt`/`vn` indices.
    pub n_split_vertices: usize,
    /// Faces with more than three corners that were fan-triangulated.
    pub n_polygons_triangulated: usize,
    /// Lines with a keyword that is not read (`l`, `p`, `vp`, curves), counted.
    pub n_ignored_lines: usize,
}

/// Reads an OBJ file; see [`obj_from_bytes`].
pub fn read_obj(path: impl AsRef<Path>) -> Result<(TriMesh, ObjInfo)> {
    let path = path.as_ref();
    obj_from_bytes(&read_bytes(path)?, path)
}

/// Parses OBJ text; `path` only names the source in error messages.
///
/// Output vertex `i < n_positions` is the file's `v` number `i + 1` with the first `vt`/`vn`
/// it was used with; later different combinations become extra vertices (counted in
/// `ObjInfo::n_split_vertices`). Vertices without `vt` (or `vn`) in a mesh that has them get
/// (0, 0) (or the area-weighted normal).
pub fn obj_from_bytes(bytes: &[u8], path: &Path) -> Result<(TriMesh, ObjInfo)> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| Error::format(path, format!("OBJ is not UTF-8 text (byte {})", e.valid_up_to())))?;
    let mut info = ObjInfo::default();
    let mut v: Vec<[f64; 3]> = vec![];
    let mut vc: Vec<Option<[u8; 3]>> = vec![];
    let mut vt: Vec<[f32; 2]> = vec![];
    let mut vn: Vec<[f64; 3]> = vec![];
    // Face corners as (v, vt, vn) zero-based, u32::MAX when absent.
    let mut faces: Vec<Vec<[u32; 3]>> = vec![];
    for (ln, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        let mut tok = line.split_whitespace();
        let Some(kw) = tok.next() else { continue };
        let err = |m: String| Error::format(path, format!("OBJ line {}: {m}: '{}'", ln + 1, raw.trim()));
        let nums = |tok: std::str::SplitWhitespace| -> Result<Vec<f64>> {
            tok.map(|s| s.parse::<f64>().map_err(|_| err(format!("'{s}' is not a number")))).collect()
        };
        match kw {
            "v" => {
                let x = nums(tok)?;
                if x.len() < 3 || x.iter().any(|c| !c.is_finite()) {
                    return Err(err("a vertex needs 3 finite coordinates".into()));
                }
                v.push([x[0], x[1], x[2]]);
                // `v x y z r g b` (colour extension, components in [0, 1]).
                vc.push(
                    (x.len() == 6).then(|| [x[3], x[4], x[5]].map(|c| (c * 255.0).round().clamp(0.0, 255.0) as u8)),
                );
            }
            "vt" => {
                let x = nums(tok)?;
                if x.is_empty() || x.iter().any(|c| !c.is_finite()) {
                    return Err(err("a texture coordinate needs 1 to 3 finite numbers".into()));
                }
                vt.push([x[0] as f32, x.get(1).copied().unwrap_or(0.0) as f32]);
            }
            "vn" => {
                let x = nums(tok)?;
                if x.len() < 3 || x.iter().any(|c| !c.is_finite()) {
                    return Err(err("a normal needs 3 finite numbers".into()));
                }
                vn.push([x[0], x[1], x[2]]);
            }
            "f" => {
                let mut corners = vec![];
                for c in tok {
                    let mut parts = c.split('/');
                    let mut idx = [u32::MAX; 3];
                    let counts = [v.len(), vt.len(), vn.len()];
                    for (k, slot) in idx.iter_mut().enumerate() {
                        match parts.next() {
                            None | Some("") if k > 0 => {}
                            None | Some("") => return Err(err(format!("face corner '{c}' has no vertex index"))),
                            Some(s) => {
                                let i: i64 = s.parse().map_err(|_| err(format!("'{s}' is not an index")))?;
                                // 1-based, negative counts back from the latest record.
                                let z = if i > 0 { i - 1 } else { counts[k] as i64 + i };
                                if i == 0 || z < 0 || z >= counts[k] as i64 {
                                    return Err(err(format!(
                                        "index {i} is out of range (only {} {} so far)",
                                        counts[k],
                                        ["v", "vt", "vn"][k]
                                    )));
                                }
                                *slot = z as u32;
                            }
                        }
                    }
                    if parts.next().is_some() {
                        return Err(err(format!("face corner '{c}' has more than v/vt/vn")));
                    }
                    corners.push(idx);
                }
                if corners.len() < 3 {
                    return Err(err(format!("a face needs at least 3 corners, got {}", corners.len())));
                }
                if corners.len() > 3 {
                    info.n_polygons_triangulated += 1;
                }
                faces.push(corners);
            }
            "mtllib" => info.mtllib.extend(tok.map(String::from)),
            "usemtl" => {
                let name = tok.collect::<Vec<_>>().join(" ");
                if !info.materials.contains(&name) {
                    info.materials.push(name);
                }
            }
            "o" | "g" | "s" => {}
            _ => info.n_ignored_lines += 1,
        }
    }
    info.n_positions = v.len();
    let use_uv = faces.iter().flatten().any(|c| c[1] != u32::MAX);
    let use_n = faces.iter().flatten().any(|c| c[2] != u32::MAX);
    // First combination used with each position keeps the position's index.
    let mut first: Vec<Option<(u32, u32)>> = vec![None; v.len()];
    let mut extra: HashMap<[u32; 3], u32> = HashMap::new();
    let mut positions = v.clone();
    let mut uv = vec![[0.0f32; 2]; v.len()];
    let mut nrm = vec![[f64::NAN; 3]; v.len()];
    let mut colors: Vec<[u8; 3]> = vc.iter().map(|c| c.unwrap_or([255; 3])).collect();
    let mut triangles = vec![];
    let mut poly = vec![];
    for f in &faces {
        poly.clear();
        for c in f {
            let p = c[0] as usize;
            let id = match first[p] {
                None => {
                    first[p] = Some((c[1], c[2]));
                    if c[1] != u32::MAX {
                        uv[p] = vt[c[1] as usize];
                    }
                    if c[2] != u32::MAX {
                        nrm[p] = vn[c[2] as usize];
                    }
                    c[0]
                }
                Some(k) if k == (c[1], c[2]) => c[0],
                Some(_) => *extra.entry(*c).or_insert_with(|| {
                    positions.push(v[p]);
                    colors.push(colors[p]);
                    uv.push(if c[1] != u32::MAX { vt[c[1] as usize] } else { [0.0; 2] });
                    nrm.push(if c[2] != u32::MAX { vn[c[2] as usize] } else { [f64::NAN; 3] });
                    (positions.len() - 1) as u32
                }),
            };
            poly.push(id);
        }
        fan(&poly, &mut triangles);
    }
    info.n_split_vertices = positions.len() - v.len();
    let mut mesh = TriMesh::new(positions, triangles);
    if use_uv {
        mesh.uv = Some(uv);
    }
    if use_n {
        let fallback = mesh.compute_normals();
        for (n, f) in nrm.iter_mut().zip(fallback) {
            if n[0].is_nan() {
                *n = f;
            }
        }
        mesh.normals = Some(nrm);
    }
    if vc.iter().any(|c| c.is_some()) {
        mesh.colors = Some(colors);
    }
    check_parsed(&mesh, path)?;
    Ok((mesh, info))
}

/// Writes `mesh` as OBJ: `v` (with the `r g b` colour extension if colours are present), `vt`
/// if uv, `vn` if normals, faces `f a/a/a` with shared indices, and an optional `mtllib` line
/// written verbatim (e.g. `Some("fran_cut.mtl")`; materials themselves are not written).
pub fn write_obj(path: impl AsRef<Path>, mesh: &TriMesh, mtllib: Option<&str>) -> Result<()> {
    let path = path.as_ref();
    mesh.sanity_check().map_err(Error::invalid)?;
    let mut s = String::from("# written by faceflow (units: mm)\n");
    if let Some(m) = mtllib {
        let _ = writeln!(s, "mtllib {m}");
    }
    for (i, p) in mesh.positions.iter().enumerate() {
        match &mesh.colors {
            Some(c) => {
                let c = c[i].map(|x| x as f64 / 255.0);
                let _ = writeln!(s, "v {} {} {} {} {} {}", p[0], p[1], p[2], c[0], c[1], c[2]);
            }
            None => {
                let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
            }
        }
    }
    for t in mesh.uv.iter().flatten() {
        let _ = writeln!(s, "vt {} {}", t[0], t[1]);
    }
    for n in mesh.normals.iter().flatten() {
        let _ = writeln!(s, "vn {} {} {}", n[0], n[1], n[2]);
    }
    let (has_t, has_n) = (mesh.uv.is_some(), mesh.normals.is_some());
    for t in &mesh.triangles {
        s += "f";
        for &i in t {
            let i = i + 1;
            let _ = match (has_t, has_n) {
                (false, false) => write!(s, " {i}"),
                (true, false) => write!(s, " {i}/{i}"),
                (false, true) => write!(s, " {i}//{i}"),
                (true, true) => write!(s, " {i}/{i}/{i}"),
            };
        }
        s += "\n";
    }
    write_bytes(path, s.as_bytes())
}
