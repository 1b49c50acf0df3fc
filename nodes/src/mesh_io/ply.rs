//! Stanford PLY reader and writer.

use super::{check_parsed, fan, read_bytes, write_bytes};
use crate::error::{Error, Result};
use crate::TriMesh;
use std::fmt::Write as _;
use std::path::Path;

/// PLY body encoding for [`write_ply`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlyFormat {
    /// Text.
    Ascii,
    /// Binary little endian (the usual choice).
    BinaryLittleEndian,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ty {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Ty {
    fn parse(s: &str) -> Option<Ty> {
        Some(match s {
            "char" | "int8" => Ty::I8,
            "uchar" | "uint8" => Ty::U8,
            "short" | "int16" => Ty::I16,
            "ushort" | "uint16" => Ty::U16,
            "int" | "int32" => Ty::I32,
            "uint" | "uint32" => Ty::U32,
            "float" | "float32" => Ty::F32,
            "double" | "float64" => Ty::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Ty::I8 | Ty::U8 => 1,
            Ty::I16 | Ty::U16 => 2,
            Ty::I32 | Ty::U32 | Ty::F32 => 4,
            Ty::F64 => 8,
        }
    }
}

#[derive(Debug)]
struct Prop {
    name: String,
    /// `Some(count type)` for list properties.
    list: Option<Ty>,
    ty: Ty,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
}

#[derive(Clone, Copy, PartialEq)]
enum Enc {
    Ascii,
    Le,
    Be,
}

struct Body<'a> {
    data: &'a [u8],
    pos: usize,
    enc: Enc,
    path: &'a Path,
}

impl Body<'_> {
    fn err(&self, msg: impl Into<String>) -> Error {
        Error::format(self.path, format!("{} (PLY body byte {})", msg.into(), self.pos))
    }
    fn read(&mut self, ty: Ty) -> Result<f64> {
        if self.enc == Enc::Ascii {
            while self.pos < self.data.len() && self.data[self.pos].is_ascii_whitespace() {
                self.pos += 1;
            }
            let start = self.pos;
            while self.pos < self.data.len() && !self.data[self.pos].is_ascii_whitespace() {
                self.pos += 1;
            }
            if start == self.pos {
                return Err(self.err("unexpected end of ASCII data; the element counts promise more values"));
            }
            let tok = std::str::from_utf8(&self.data[start..self.pos]).unwrap_or("?");
            return tok.parse::<f64>().map_err(|_| self.err(format!("'{tok}' is not a number")));
        }
        let n = ty.size();
        if self.pos + n > self.data.len() {
            return Err(self.err("binary data truncated; the element counts promise more bytes"));
        }
        let mut b = [0u8; 8];
        b[..n].copy_from_slice(&self.data[self.pos..self.pos + n]);
        if self.enc == Enc::Be {
            b[..n].reverse();
        }
        self.pos += n;
        Ok(match ty {
            Ty::I8 => b[0] as i8 as f64,
            Ty::U8 => b[0] as f64,
            Ty::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            Ty::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            Ty::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Ty::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Ty::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Ty::F64 => f64::from_le_bytes(b),
        })
    }
}

/// Reads a PLY file (ASCII or binary).
pub fn read_ply(path: impl AsRef<Path>) -> Result<TriMesh> {
    let path = path.as_ref();
    ply_from_bytes(&read_bytes(path)?, path)
}

fn parse_header<'a>(bytes: &'a [u8], path: &Path) -> Result<(Enc, Vec<Element>, &'a [u8])> {
    let ferr = |m: String| Error::format(path, m);
    if !bytes.starts_with(b"ply") {
        return Err(ferr("not a PLY file: it does not start with 'ply'".into()));
    }
    let end = bytes
        .windows(10)
        .position(|w| w == b"end_header")
        .ok_or_else(|| ferr("PLY header has no 'end_header' line".into()))?;
    let mut body_start = end + 10;
    if bytes.get(body_start) == Some(&b'\r') {
        body_start += 1;
    }
    if bytes.get(body_start) == Some(&b'\n') {
        body_start += 1;
    }
    let header = std::str::from_utf8(&bytes[..end]).map_err(|_| ferr("PLY header is not UTF-8 text".into()))?;
    let mut enc = None;
    let mut elems: Vec<Element> = vec![];
    for (ln, line) in header.lines().enumerate().skip(1) {
        let t: Vec<&str> = line.split_whitespace().collect();
        let bad = |what: &str| ferr(format!("PLY header line {}: {what}: '{line}'", ln + 1));
        match t.first().copied() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                enc = Some(match t.get(1).copied() {
                    Some("ascii") => Enc::Ascii,
                    Some("binary_little_endian") => Enc::Le,
                    Some("binary_big_endian") => Enc::Be,
                    _ => return Err(bad("unknown format")),
                })
            }
            Some("element") => {
                let (Some(name), Some(count)) = (t.get(1), t.get(2).and_then(|c| c.parse::<usize>().ok())) else {
                    return Err(bad("expected 'element NAME COUNT'"));
                };
                elems.push(Element { name: name.to_string(), count, props: vec![] });
            }
            Some("property") => {
                let e = elems.last_mut().ok_or_else(|| bad("property before any element"))?;
                let p = if t.get(1) == Some(&"list") {
                    match (t.get(2).and_then(|s| Ty::parse(s)), t.get(3).and_then(|s| Ty::parse(s)), t.get(4)) {
                        (Some(c), Some(i), Some(n)) => Prop { name: n.to_string(), list: Some(c), ty: i },
                        _ => return Err(bad("expected 'property list COUNT_TYPE ITEM_TYPE NAME'")),
                    }
                } else {
                    match (t.get(1).and_then(|s| Ty::parse(s)), t.get(2)) {
                        (Some(ty), Some(n)) => Prop { name: n.to_string(), list: None, ty },
                        _ => return Err(bad("expected 'property TYPE NAME'")),
                    }
                };
                e.props.push(p);
            }
            Some(_) => return Err(bad("unknown header keyword")),
        }
    }
    let enc = enc.ok_or_else(|| ferr("PLY header has no 'format' line".into()))?;
    Ok((enc, elems, &bytes[body_start..]))
}

/// Parses PLY data; `path` only names the source in error messages.
pub fn ply_from_bytes(bytes: &[u8], path: &Path) -> Result<TriMesh> {
    let (enc, elems, body) = parse_header(bytes, path)?;
    let mut b = Body { data: body, pos: 0, enc, path };
    let mut mesh = TriMesh::default();
    let mut saw_vertex = false;
    for e in &elems {
        // Each record takes at least one byte (binary) or two (ASCII): bound allocations.
        let min_rec = if enc == Enc::Ascii {
            2
        } else {
            e.props.iter().map(|p| p.list.unwrap_or(p.ty).size()).sum::<usize>().max(1)
        };
        if e.count.saturating_mul(min_rec) > body.len() {
            return Err(
                b.err(format!("element '{}' declares {} records but the file is too short for them", e.name, e.count))
            );
        }
        match e.name.as_str() {
            "vertex" => {
                saw_vertex = true;
                read_vertices(&mut b, e, &mut mesh)?
            }
            "face" => read_faces(&mut b, e, &mut mesh)?,
            _ => skip_element(&mut b, e)?,
        }
    }
    if !saw_vertex {
        return Err(Error::format(path, "PLY file has no 'vertex' element"));
    }
    check_parsed(&mesh, path)?;
    Ok(mesh)
}

fn read_list_len(b: &mut Body, ty: Ty) -> Result<usize> {
    let n = b.read(ty)?;
    if !(n >= 0.0 && n.fract() == 0.0 && n <= 1e6) {
        return Err(b.err(format!("list length {n} is not a count in 0..=1000000")));
    }
    Ok(n as usize)
}

fn skip_element(b: &mut Body, e: &Element) -> Result<()> {
    for _ in 0..e.count {
        for p in &e.props {
            let n = match p.list {
                Some(ct) => read_list_len(b, ct)?,
                None => 1,
            };
            for _ in 0..n {
                b.read(p.ty)?;
            }
        }
    }
    Ok(())
}

fn read_vertices(b: &mut Body, e: &Element, mesh: &mut TriMesh) -> Result<()> {
    let has = |names: &[&str]| names.iter().all(|n| e.props.iter().any(|p| p.name == *n && p.list.is_none()));
    if !has(&["x", "y", "z"]) {
        return Err(b.err("PLY vertex element lacks scalar x, y, z properties"));
    }
    let uv_names = [["s", "t"], ["u", "v"], ["texture_u", "texture_v"]].into_iter().find(|n| has(n));
    let has_n = has(&["nx", "ny", "nz"]);
    let has_c = has(&["red", "green", "blue"]);
    let has_chart = has(&["chart_phi", "chart_z"]);
    let n = e.count;
    let mut vals = vec![0.0f64; e.props.len()];
    let known = ["x", "y", "z", "nx", "ny", "nz", "red", "green", "blue", "alpha", "chart_phi", "chart_z"];
    let is_known = |name: &str| known.contains(&name) || uv_names.is_some_and(|u| u.contains(&name));
    let mut attrs: Vec<(usize, Vec<f64>)> = e
        .props
        .iter()
        .enumerate()
        .filter(|(_, p)| p.list.is_none() && !is_known(&p.name))
        .map(|(i, _)| (i, Vec::with_capacity(n)))
        .collect();
    let col = |name: &str| e.props.iter().position(|p| p.name == name);
    let ix = [col("x"), col("y"), col("z")].map(|c| c.unwrap_or(0));
    let (mut nrm, mut cols, mut uvs, mut chart) = (vec![], vec![], vec![], vec![]);
    mesh.positions.reserve(n);
    for vi in 0..n {
        for (k, p) in e.props.iter().enumerate() {
            match p.list {
                Some(ct) => {
                    let len = read_list_len(b, ct)?;
                    for _ in 0..len {
                        b.read(p.ty)?;
                    }
                }
                None => vals[k] = b.read(p.ty)?,
            }
        }
        let pos = ix.map(|i| vals[i]);
        if pos.iter().any(|c| !c.is_finite()) {
            return Err(b.err(format!("vertex {vi} has a non-finite position {pos:?}")));
        }
        mesh.positions.push(pos);
        if has_n {
            nrm.push(["nx", "ny", "nz"].map(|c| vals[col(c).unwrap_or(0)]));
        }
        if has_c {
            let is_float =
                e.props[col("red").unwrap_or(0)].ty == Ty::F32 || e.props[col("red").unwrap_or(0)].ty == Ty::F64;
            cols.push(["red", "green", "blue"].map(|c| {
                let v = vals[col(c).unwrap_or(0)];
                (if is_float { v * 255.0 } else { v }).round().clamp(0.0, 255.0) as u8
            }));
        }
        if let Some(u) = uv_names {
            uvs.push(u.map(|c| vals[col(c).unwrap_or(0)] as f32));
        }
        if has_chart {
            chart.push(["chart_phi", "chart_z"].map(|c| vals[col(c).unwrap_or(0)]));
        }
        for (k, a) in &mut attrs {
            a.push(vals[*k]);
        }
    }
    mesh.normals = has_n.then_some(nrm);
    mesh.colors = has_c.then_some(cols);
    mesh.uv = uv_names.map(|_| uvs);
    mesh.chart = has_chart.then_some(chart);
    for (k, a) in attrs {
        mesh.attributes.insert(e.props[k].name.clone(), a);
    }
    Ok(())
}

fn read_faces(b: &mut Body, e: &Element, mesh: &mut TriMesh) -> Result<()> {
    let Some(fi) =
        e.props.iter().position(|p| p.list.is_some() && (p.name == "vertex_indices" || p.name == "vertex_index"))
    else {
        return Err(b.err("PLY face element lacks a 'vertex_indices' list property"));
    };
    let nv = mesh.n_vertices();
    let mut poly: Vec<u32> = vec![];
    for f in 0..e.count {
        for (k, p) in e.props.iter().enumerate() {
            let len = match p.list {
                Some(ct) => read_list_len(b, ct)?,
                None => 1,
            };
            if k == fi {
                poly.clear();
                for _ in 0..len {
                    let v = b.read(p.ty)?;
                    if !(v >= 0.0 && v.fract() == 0.0 && v < nv as f64) {
                        return Err(b.err(format!("face {f} has vertex index {v}, outside 0..{nv}")));
                    }
                    poly.push(v as u32);
                }
                if len < 3 {
                    return Err(b.err(format!("face {f} has {len} vertices; faces need at least 3")));
                }
                fan(&poly, &mut mesh.triangles);
            } else {
                for _ in 0..len {
                    b.read(p.ty)?;
                }
            }
        }
    }
    Ok(())
}

/// Writes `mesh` as PLY: `double x y z`, then optional `double nx ny nz`, `uchar red green blue`,
/// `float s t`, `double chart_phi chart_z`, one `double` per named attribute, and
/// `list uchar uint vertex_indices` faces.
pub fn write_ply(path: impl AsRef<Path>, mesh: &TriMesh, format: PlyFormat) -> Result<()> {
    write_ply_with(path, mesh, format, true)
}

/// [`write_ply`], leaving out the (φ, z) chart and the nodal chart derivatives unless
/// `chart_data`: viewers have no use for them, and on a dense C¹ face they are half the file.
pub fn write_ply_with(path: impl AsRef<Path>, mesh: &TriMesh, format: PlyFormat, chart_data: bool) -> Result<()> {
    let path = path.as_ref();
    let derivative = |name: &str| {
        crate::derivatives::DPOS_DPHI_ATTRS.contains(&name) || crate::derivatives::DPOS_DZ_ATTRS.contains(&name)
    };
    let attributes: Vec<(&String, &Vec<f64>)> =
        mesh.attributes.iter().filter(|(name, _)| chart_data || !derivative(name)).collect();
    let chart = if chart_data { mesh.chart.as_deref() } else { None };
    mesh.sanity_check().map_err(Error::invalid)?;
    for (name, _) in &attributes {
        if name.is_empty() || name.chars().any(|c| c.is_whitespace()) {
            return Err(Error::invalid(format!(
                "attribute name '{name}' cannot be a PLY property name (empty or with spaces); rename it"
            )));
        }
    }
    let mut h = String::from("ply\n");
    h += match format {
        PlyFormat::Ascii => "format ascii 1.0\n",
        PlyFormat::BinaryLittleEndian => "format binary_little_endian 1.0\n",
    };
    h += "comment written by faceflow (units: mm)\n";
    h += &format!("element vertex {}\nproperty double x\nproperty double y\nproperty double z\n", mesh.n_vertices());
    if mesh.normals.is_some() {
        h += "property double nx\nproperty double ny\nproperty double nz\n";
    }
    if mesh.colors.is_some() {
        h += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    }
    if mesh.uv.is_some() {
        h += "property float s\nproperty float t\n";
    }
    if chart.is_some() {
        h += "property double chart_phi\nproperty double chart_z\n";
    }
    for (name, _) in &attributes {
        h += &format!("property double {name}\n");
    }
    h += &format!("element face {}\nproperty list uchar uint vertex_indices\nend_header\n", mesh.n_triangles());
    let ascii = format == PlyFormat::Ascii;
    let mut out = h.into_bytes();
    if !ascii {
        let per_vertex = 8
            * (3 + 3 * usize::from(mesh.normals.is_some()) + 2 * usize::from(chart.is_some()) + attributes.len())
            + 3 * usize::from(mesh.colors.is_some())
            + 8 * usize::from(mesh.uv.is_some());
        out.reserve(per_vertex * mesh.n_vertices() + 13 * mesh.n_triangles());
    }
    let mut line = String::new();
    // One number: as text (ASCII) or little-endian bytes (binary).
    let put = |out: &mut Vec<u8>, line: &mut String, v: f64| {
        if ascii {
            let _ = write!(line, "{v} ");
        } else {
            out.extend_from_slice(&v.to_le_bytes());
        }
    };
    for i in 0..mesh.n_vertices() {
        for v in mesh.positions[i] {
            put(&mut out, &mut line, v);
        }
        if let Some(n) = &mesh.normals {
            for v in n[i] {
                put(&mut out, &mut line, v);
            }
        }
        if let Some(c) = &mesh.colors {
            for v in c[i] {
                if ascii {
                    let _ = write!(line, "{v} ");
                } else {
                    out.push(v);
                }
            }
        }
        if let Some(uv) = &mesh.uv {
            for v in uv[i] {
                if ascii {
                    let _ = write!(line, "{v} ");
                } else {
                    out.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        if let Some(c) = chart {
            for v in c[i] {
                put(&mut out, &mut line, v);
            }
        }
        for (_, a) in &attributes {
            put(&mut out, &mut line, a[i]);
        }
        if ascii {
            line.pop();
            line.push('\n');
            out.extend(line.as_bytes());
            line.clear();
        }
    }
    for t in &mesh.triangles {
        if ascii {
            out.extend(format!("3 {} {} {}\n", t[0], t[1], t[2]).as_bytes());
        } else {
            out.push(3);
            for v in t {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    write_bytes(path, &out)
}
