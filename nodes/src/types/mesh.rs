//! Triangle meshes (positions in mm) with optional per-vertex data and a cylindrical chart.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// An indexed triangle mesh; triangles are counter-clockwise seen from outside.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriMesh {
    /// Vertex positions in mm (patient LPS).
    #[serde(with = "crate::types::pod::vec")]
    pub positions: Vec<[f64; 3]>,
    /// Vertex indices per triangle.
    #[serde(with = "crate::types::pod::vec")]
    pub triangles: Vec<[u32; 3]>,
    /// Unit vertex normals, if computed.
    #[serde(with = "crate::types::pod::opt_vec")]
    pub normals: Option<Vec<[f64; 3]>>,
    /// Cylindrical chart (φ in radians, z in mm) per vertex, for meshes from range scans.
    #[serde(with = "crate::types::pod::opt_vec")]
    pub chart: Option<Vec<[f64; 2]>>,
    /// Texture coordinates (u, v in [0, 1]) per vertex.
    #[serde(with = "crate::types::pod::opt_vec")]
    pub uv: Option<Vec<[f32; 2]>>,
    /// Vertex colours (sRGB).
    #[serde(with = "crate::types::pod::opt_vec")]
    pub colors: Option<Vec<[u8; 3]>>,
    /// Named scalar attributes per vertex (e.g. "error_mm"), each of vertex-count length.
    #[serde(with = "crate::types::pod::map_vec")]
    pub attributes: BTreeMap<String, Vec<f64>>,
}

impl TriMesh {
    /// Mesh from positions and triangles only.
    pub fn new(positions: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> Self {
        Self { positions, triangles, ..Default::default() }
    }
    /// Number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }
    /// Number of triangles.
    pub fn n_triangles(&self) -> usize {
        self.triangles.len()
    }
    /// Area-weighted vertex normals (zero-area neighbourhoods get +z).
    pub fn compute_normals(&self) -> Vec<[f64; 3]> {
        let mut n = vec![[0.0f64; 3]; self.positions.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.positions[i as usize]);
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let cr = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
            for &i in t {
                for k in 0..3 {
                    n[i as usize][k] += cr[k];
                }
            }
        }
        for v in &mut n {
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            *v = if l > 0.0 { [v[0] / l, v[1] / l, v[2] / l] } else { [0.0, 0.0, 1.0] };
        }
        n
    }
    /// Axis-aligned bounding box (min, max) in mm; `None` for an empty mesh.
    pub fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        let mut it = self.positions.iter();
        let first = *it.next()?;
        let (mut lo, mut hi) = (first, first);
        for p in it {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        Some((lo, hi))
    }
    /// Checks indices, attribute lengths and finiteness.
    pub fn sanity_check(&self) -> Result<(), String> {
        let Self { positions, triangles, normals, chart, uv, colors, attributes } = self;
        let n = positions.len();
        if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| p.iter().any(|c| !c.is_finite())) {
            return Err(format!("vertex {i} has a non-finite position {p:?}"));
        }
        if let Some((t, tri)) = triangles.iter().enumerate().find(|(_, t)| t.iter().any(|&i| i as usize >= n)) {
            return Err(format!("triangle {t} {tri:?} indexes past the {n} vertices"));
        }
        let lens = [
            ("normals", normals.as_ref().map(|v| v.len())),
            ("chart", chart.as_ref().map(|v| v.len())),
            ("uv", uv.as_ref().map(|v| v.len())),
            ("colors", colors.as_ref().map(|v| v.len())),
        ];
        for (name, len) in lens {
            if let Some(l) = len {
                if l != n {
                    return Err(format!("{name} has {l} entries for {n} vertices"));
                }
            }
        }
        for (name, a) in attributes {
            if a.len() != n {
                return Err(format!("attribute '{name}' has {} entries for {n} vertices", a.len()));
            }
        }
        Ok(())
    }
}
