//! The skin as a plate–membrane surface: its (u, v) parameters and per-triangle α, β (§10.3).

use serde::{Deserialize, Serialize};

use crate::fem::plate::SurfaceMesh;
use crate::{Error, HeightField, Result, TriMesh};

/// Arc-length surface parameters of a mesh with a cylindrical (φ, z) chart.
#[derive(Clone, Debug, PartialEq)]
pub struct ArcChart {
    /// `(u, v) = (R̄ φ, z)` per vertex, mm.
    pub uv: Vec<[f64; 2]>,
    /// Cylinder axis (x, y) fitted to the vertices and their φ, mm.
    pub axis_xy_mm: [f64; 2],
    /// Mean distance R̄ of the vertices from the axis, mm.
    pub radius_mm: f64,
}

/// `(u, v) = (R̄ φ, z)`: the thesis uses `(u, v) = (φ, z)` (§5.2.2); scaling φ by the mean skin
/// radius makes both parameters lengths at the skin, so a scalar α or β acts alike along φ and z
/// (impl. choice). The axis is the least-squares solution of `(p − a)·(cos φ, sin φ) = 0` (each
/// vertex lies on the ray of its φ, `p = a + r (sin φ, −cos φ)`).
pub fn arc_length_chart(mesh: &TriMesh) -> Result<ArcChart> {
    let chart = mesh.chart.as_ref().ok_or_else(|| {
        Error::invalid("skin mesh has no (φ, z) chart; take it from RangeScan (heightfield_to_mesh) or Decimate")
    })?;
    if chart.len() != mesh.n_vertices() {
        return Err(Error::invalid(format!("chart has {} entries for {} vertices", chart.len(), mesh.n_vertices())));
    }
    let (mut m, mut rhs) = ([0.0; 3], [0.0; 2]);
    for (p, [phi, _]) in mesh.positions.iter().zip(chart) {
        let (s, c) = phi.sin_cos();
        let q = p[0] * c + p[1] * s;
        m[0] += c * c;
        m[1] += c * s;
        m[2] += s * s;
        rhs[0] += q * c;
        rhs[1] += q * s;
    }
    let det = m[0] * m[2] - m[1] * m[1];
    if !(det > 1e-9 * (m[0] + m[2]).powi(2)) {
        return Err(Error::invalid(
            "the chart's φ values span too little angle to locate the cylinder axis; use a wider patch",
        ));
    }
    let axis = [(rhs[0] * m[2] - rhs[1] * m[1]) / det, (m[0] * rhs[1] - m[1] * rhs[0]) / det];
    let radius_mm = mesh
        .positions
        .iter()
        .zip(chart)
        .map(|(p, [phi, _])| (p[0] - axis[0]) * phi.sin() - (p[1] - axis[1]) * phi.cos())
        .sum::<f64>()
        / mesh.n_vertices() as f64;
    if !(radius_mm > 0.0) {
        return Err(Error::invalid(format!("mean radius {radius_mm} mm about the fitted axis is not positive")));
    }
    Ok(ArcChart { uv: chart.iter().map(|[phi, z]| [radius_mm * phi, *z]).collect(), axis_xy_mm: axis, radius_mm })
}

/// Scalar stretching α (N/mm) and bending β (N·mm) per triangle (`α11 = α22 = α`, `β11 = β12 =
/// β22 = β`, spec §12.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AlphaBeta {
    /// α per triangle, ≥ 0.
    pub alpha: Vec<f64>,
    /// β per triangle, ≥ 0.
    pub beta: Vec<f64>,
}

impl AlphaBeta {
    /// The same α and β on `n_triangles` triangles.
    pub fn uniform(n_triangles: usize, alpha: f64, beta: f64) -> Self {
        Self { alpha: vec![alpha; n_triangles], beta: vec![beta; n_triangles] }
    }

    /// The plate–membrane mesh of `uv` and `triangles` with these tensors.
    pub fn surface_mesh(&self, uv: Vec<[f64; 2]>, triangles: &[[u32; 3]]) -> Result<SurfaceMesh> {
        if self.alpha.len() != triangles.len() || self.beta.len() != triangles.len() {
            return Err(Error::invalid(format!(
                "{} α and {} β values for {} triangles; give one of each per triangle",
                self.alpha.len(),
                self.beta.len(),
                triangles.len()
            )));
        }
        let mesh = SurfaceMesh {
            nodes_uv: uv,
            triangles: triangles.to_vec(),
            alpha: self.alpha.iter().map(|&a| [a, 0.0, a]).collect(),
            beta: self.beta.iter().map(|&b| [b; 3]).collect(),
        };
        mesh.validate()?;
        Ok(mesh)
    }
}

/// α and β inside and outside the painted masks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AlphaBetaMaskParams {
    /// α where the α mask is 0 (N/mm). Default 0.01 (thesis typical), range [0, 1e6].
    pub alpha: f64,
    /// α where the α mask is 1 (cartilage: nose, ears), N/mm. Default 0.1 (impl. choice), range [0, 1e6].
    pub alpha_in_mask: f64,
    /// β where the β mask is 0 (N·mm). Default 0.02 (thesis typical), range [0, 1e6].
    pub beta: f64,
    /// β where the β mask is 1, N·mm. Default 0.2 (impl. choice), range [0, 1e6].
    pub beta_in_mask: f64,
}

impl Default for AlphaBetaMaskParams {
    fn default() -> Self {
        Self { alpha: 0.01, alpha_in_mask: 0.1, beta: 0.02, beta_in_mask: 0.2 }
    }
}

impl AlphaBetaMaskParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("alpha", self.alpha),
            ("alpha_in_mask", self.alpha_in_mask),
            ("beta", self.beta),
            ("beta_in_mask", self.beta_in_mask),
        ] {
            if !(0.0..=1e6).contains(&v) {
                return Err(Error::invalid(format!("{name} = {v} must be in [0, 1e6]")));
            }
        }
        Ok(())
    }
}

/// A bool mask (e.g. from [`read_mask_png`](crate::surgery::read_mask_png)) as grey values 0/1.
pub fn grey_of(mask: &[bool]) -> Vec<f64> {
    mask.iter().map(|&b| f64::from(u8::from(b))).collect()
}

/// Per-triangle α and β from grey masks on the (φ, z) grid of `grid` (index `a + n_phi·s`,
/// values in [0, 1]; `None` = 0 everywhere): each triangle samples the nearest grid sample to its
/// centroid in (φ, z) (§10.1) and blends `value = outside + m (inside − outside)`, so a bool mask
/// switches and a grey one paints deviations (Fig. 5.28).
pub fn alpha_beta_from_masks(
    chart: &[[f64; 2]],
    triangles: &[[u32; 3]],
    grid: &HeightField,
    alpha_mask: Option<&[f64]>,
    beta_mask: Option<&[f64]>,
    p: &AlphaBetaMaskParams,
) -> Result<AlphaBeta> {
    p.validate()?;
    let n = grid.n_phi * grid.n_z;
    for (name, m) in [("alpha", alpha_mask), ("beta", beta_mask)] {
        if let Some(m) = m {
            if m.len() != n {
                return Err(Error::invalid(format!(
                    "{name} mask has {} samples for the {} × {} grid",
                    m.len(),
                    grid.n_phi,
                    grid.n_z
                )));
            }
            if let Some(i) = m.iter().position(|v| !(0.0..=1.0).contains(v)) {
                return Err(Error::invalid(format!("{name} mask sample {i} = {} is outside [0, 1]", m[i])));
            }
        }
    }
    let full = (grid.n_phi as f64 * grid.dphi_rad).abs() >= std::f64::consts::TAU - 1e-9;
    let mut out = AlphaBeta { alpha: Vec::with_capacity(triangles.len()), beta: Vec::with_capacity(triangles.len()) };
    for (t, tri) in triangles.iter().enumerate() {
        let mut c = [0.0; 2];
        for &v in tri {
            let q = chart
                .get(v as usize)
                .ok_or_else(|| Error::invalid(format!("triangle {t} references a vertex past the chart")))?;
            c[0] += q[0] / 3.0;
            c[1] += q[1] / 3.0;
        }
        let mut a = ((c[0] - grid.phi0_rad) / grid.dphi_rad).round();
        if full {
            a = a.rem_euclid(grid.n_phi as f64);
        }
        let s = ((c[1] - grid.z0_mm) / grid.dz_mm).round();
        if !(a >= 0.0 && s >= 0.0 && (a as usize) < grid.n_phi && (s as usize) < grid.n_z) {
            return Err(Error::invalid(format!(
                "triangle {t}'s centroid (φ = {:.4} rad, z = {:.2} mm) is outside the mask grid; paint the masks on this scan's grid",
                c[0], c[1]
            )));
        }
        let i = a as usize + grid.n_phi * s as usize;
        let blend = |m: Option<&[f64]>, lo: f64, hi: f64| lo + m.map_or(0.0, |m| m[i]) * (hi - lo);
        out.alpha.push(blend(alpha_mask, p.alpha, p.alpha_in_mask));
        out.beta.push(blend(beta_mask, p.beta, p.beta_in_mask));
    }
    Ok(out)
}
