//! STL reader (binary and ASCII, vertices welded) and writer.

use super::{check_parsed, read_bytes, write_bytes};
use crate::error::{Error, Result};
use crate::TriMesh;
use std::collections::HashMap;
use std::path::Path;

/// Reads an STL file; see [`stl_from_bytes`].
pub fn read_stl(path: impl AsRef<Path>) -> Result<TriMesh> {
    let path = path.as_ref();
    stl_from_bytes(&read_bytes(path)?, path)
}

/// Parses STL data (binary when the size is exactly 84 + 50·n for the count n in bytes 80..84,
/// else ASCII `solid … endsolid`); vertices with bit-identical coordinates are welded.
/// `path` only names the source in error messages.
pub fn stl_from_bytes(bytes: &[u8], path: &Path) -> Result<TriMesh> {
    let corners = if bytes.len() >= 84 && {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        bytes.len() as u64 == 84 + 50 * n
    } {
        binary_corners(bytes)
    } else if bytes.trim_ascii_start().starts_with(b"solid") {
        ascii_corners(bytes, path)?
    } else if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]);
        return Err(Error::format(
            path,
            format!(
                "binary STL declares {n} triangles ({} bytes) but the file has {} bytes (truncated or not STL)",
                84 + 50 * n as u64,
                bytes.len()
            ),
        ));
    } else {
        return Err(Error::format(path, "not an STL file: too short for binary and no 'solid' keyword"));
    };
    if let Some(i) = corners.iter().position(|c| c.iter().any(|x| !x.is_finite())) {
        return Err(Error::format(path, format!("STL triangle {} has a non-finite vertex", i / 3)));
    }
    let mut index: HashMap<[u64; 3], u32> = HashMap::new();
    let mut positions = vec![];
    let ids: Vec<u32> = corners
        .iter()
        .map(|c| {
            // +0.0 so that −0.0 and 0.0 weld.
            let key = c.map(|x| (x + 0.0).to_bits());
            *index.entry(key).or_insert_with(|| {
                positions.push(*c);
                (positions.len() - 1) as u32
            })
        })
        .collect();
    let triangles = ids.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    let mesh = TriMesh::new(positions, triangles);
    check_parsed(&mesh, path)?;
    Ok(mesh)
}

fn binary_corners(bytes: &[u8]) -> Vec<[f64; 3]> {
    let f = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]) as f64;
    bytes[84..]
        .chunks_exact(50)
        .flat_map(|rec| {
            let o = rec.as_ptr() as usize - bytes.as_ptr() as usize;
            (0..3).map(move |k| {
                let b = o + 12 + 12 * k;
                [f(b), f(b + 4), f(b + 8)]
            })
        })
        .collect()
}

fn ascii_corners(bytes: &[u8], path: &Path) -> Result<Vec<[f64; 3]>> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| Error::format(path, format!("ASCII STL is not text (byte {})", e.valid_up_to())))?;
    let mut out = vec![];
    let mut facet: Vec<[f64; 3]> = vec![];
    let mut in_facet = false;
    for (ln, line) in text.lines().enumerate() {
        let t: Vec<&str> = line.split_whitespace().collect();
        let err = |m: &str| Error::format(path, format!("ASCII STL line {}: {m}: '{}'", ln + 1, line.trim()));
        match t.first().copied() {
            Some("facet") => {
                if in_facet {
                    return Err(err("'facet' inside a facet (missing 'endfacet')"));
                }
                in_facet = true;
                facet.clear();
            }
            Some("vertex") => {
                if !in_facet {
                    return Err(err("'vertex' outside a facet"));
                }
                // STL coordinates are f32; parsing as f32 makes ASCII and binary files weld alike.
                let c: Vec<f64> = t[1..].iter().filter_map(|s| s.parse::<f32>().ok().map(f64::from)).collect();
                if c.len() != 3 || t.len() != 4 {
                    return Err(err("a vertex needs 3 numbers"));
                }
                facet.push([c[0], c[1], c[2]]);
            }
            Some("endfacet") => {
                if !in_facet || facet.len() < 3 {
                    return Err(err("facet with fewer than 3 vertices"));
                }
                for k in 1..facet.len() - 1 {
                    out.extend([facet[0], facet[k], facet[k + 1]]);
                }
                in_facet = false;
            }
            Some("solid") | Some("outer") | Some("endloop") | Some("endsolid") | None => {}
            Some(_) => return Err(err("unknown keyword")),
        }
    }
    if in_facet {
        return Err(Error::format(path, "ASCII STL ends inside a facet (truncated?)"));
    }
    Ok(out)
}

/// Writes `mesh` as STL (binary, or ASCII when `ascii`), with facet normals from the vertex order.
/// Only positions are stored (as f32).
pub fn write_stl(path: impl AsRef<Path>, mesh: &TriMesh, ascii: bool) -> Result<()> {
    let path = path.as_ref();
    mesh.sanity_check().map_err(Error::invalid)?;
    let normal = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if l > 0.0 {
            n.map(|x| x / l)
        } else {
            [0.0; 3]
        }
    };
    let mut out = vec![];
    if ascii {
        let mut s = String::from("solid faceflow\n");
        for t in &mesh.triangles {
            let n = normal(t);
            s += &format!("facet normal {} {} {}\n outer loop\n", n[0], n[1], n[2]);
            for &i in t {
                let p = mesh.positions[i as usize].map(|x| x as f32);
                s += &format!("  vertex {} {} {}\n", p[0], p[1], p[2]);
            }
            s += " endloop\nendfacet\n";
        }
        s += "endsolid faceflow\n";
        out = s.into_bytes();
    } else {
        let n_tri = u32::try_from(mesh.n_triangles())
            .map_err(|_| Error::invalid("binary STL holds at most 2^32 - 1 triangles"))?;
        let mut header = [b' '; 80];
        header[..24].copy_from_slice(b"faceflow binary STL (mm)");
        out.extend(header);
        out.extend(n_tri.to_le_bytes());
        for t in &mesh.triangles {
            for x in normal(t) {
                out.extend((x as f32).to_le_bytes());
            }
            for &i in t {
                for x in mesh.positions[i as usize] {
                    out.extend((x as f32).to_le_bytes());
                }
            }
            out.extend([0u8, 0]);
        }
    }
    write_bytes(path, &out)
}
