//! Least-squares derivatives over one-rings of an unstructured mesh (eq. 4.68–4.70).

use super::MeshDerivatives;
use crate::{Error, Result, TriMesh};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Parameters of [`one_ring_derivatives`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OneRingParams {
    /// Also re-fit the centre value $t_1$ (eq. 4.68) instead of fixing it to $x_0$ (eq. 4.69);
    /// needs 3 neighbours instead of 2. Default false.
    pub refit_center: bool,
    /// Use the two-ring where the one-ring is too small or degenerate in the chart. Default true.
    pub two_ring_fallback: bool,
    /// Smallest accepted ratio of least to largest singular value of the (column-scaled) offset
    /// matrix $[\Delta u_k\ \Delta v_k]$ (unitless). Default 1e-6, valid (0, 1).
    pub min_rcond: f64,
}

impl Default for OneRingParams {
    fn default() -> Self {
        Self { refit_center: false, two_ring_fallback: true, min_rcond: 1e-6 }
    }
}

impl OneRingParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !(self.min_rcond > 0.0 && self.min_rcond < 1.0) {
            return Err(Error::invalid(format!("min_rcond must lie in (0, 1), got {}", self.min_rcond)));
        }
        Ok(())
    }
}

/// Chart offset φ_k − φ_0 wrapped to (−π, π].
fn dphi(a: f64, b: f64) -> f64 {
    let mut d = a - b;
    while d > PI {
        d -= TAU;
    }
    while d <= -PI {
        d += TAU;
    }
    d
}

/// For every vertex, solves $x_0 + x_u\,\Delta u_k + x_v\,\Delta v_k = x_k$ over its neighbours
/// $k$ in the least-squares sense by SVD (one right-hand side per coordinate), with
/// $(u, v) = (\varphi, z)$ from the mesh chart (Δφ wrapped across the seam). Columns are scaled to
/// unit norm before the rank check, so rad and mm mix safely. Exact for positions that are
/// affine in the chart; first-order accurate otherwise.
pub fn one_ring_derivatives(mesh: &TriMesh, params: &OneRingParams) -> Result<MeshDerivatives> {
    params.validate()?;
    mesh.sanity_check().map_err(Error::invalid)?;
    let chart = mesh
        .chart
        .as_ref()
        .ok_or_else(|| Error::invalid("one-ring derivatives need the mesh's (φ, z) chart; compute it first"))?;
    let n = mesh.n_vertices();
    let mut nbrs: Vec<Vec<usize>> = vec![vec![]; n];
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            nbrs[a].push(b);
            nbrs[b].push(a);
        }
    }
    for l in &mut nbrs {
        l.sort_unstable();
        l.dedup();
    }
    let mut out = MeshDerivatives { dpos_dphi_mm_per_rad: vec![[0.0; 3]; n], dpos_dz: vec![[0.0; 3]; n] };
    for v in 0..n {
        let mut ring = nbrs[v].clone();
        let mut sol = solve(mesh, chart, v, &ring, params);
        if sol.is_none() && params.two_ring_fallback {
            for &w in &nbrs[v] {
                ring.extend(nbrs[w].iter().copied().filter(|&x| x != v));
            }
            ring.sort_unstable();
            ring.dedup();
            sol = solve(mesh, chart, v, &ring, params);
        }
        let (du, dv) = sol.ok_or_else(|| {
            Error::Numerical(format!(
                "vertex {v}: its {} neighbours are too few or collinear in the (φ, z) chart to fit derivatives; \
                 enable two_ring_fallback or repair the mesh",
                nbrs[v].len()
            ))
        })?;
        out.dpos_dphi_mm_per_rad[v] = du;
        out.dpos_dz[v] = dv;
    }
    Ok(out)
}

fn solve(
    mesh: &TriMesh,
    chart: &[[f64; 2]],
    v: usize,
    ring: &[usize],
    p: &OneRingParams,
) -> Option<([f64; 3], [f64; 3])> {
    let off = usize::from(p.refit_center);
    let cols = 2 + off;
    if ring.len() < cols {
        return None;
    }
    let m = ring.len();
    let mut a = DMatrix::<f64>::zeros(m, cols);
    let mut b = DMatrix::<f64>::zeros(m, 3);
    let (c0, x0) = (chart[v], mesh.positions[v]);
    for (r, &k) in ring.iter().enumerate() {
        if off == 1 {
            a[(r, 0)] = 1.0;
        }
        a[(r, off)] = dphi(chart[k][0], c0[0]);
        a[(r, off + 1)] = chart[k][1] - c0[1];
        for c in 0..3 {
            b[(r, c)] = mesh.positions[k][c] - if off == 1 { 0.0 } else { x0[c] };
        }
    }
    let scale: Vec<f64> = (0..cols).map(|c| a.column(c).norm()).collect();
    if scale.iter().any(|s| *s <= 0.0 || !s.is_finite()) {
        return None;
    }
    for (c, s) in scale.iter().enumerate() {
        a.column_mut(c).scale_mut(1.0 / s);
    }
    let svd = a.svd(true, true);
    let (smax, smin) = (svd.singular_values.max(), svd.singular_values.min());
    if smin < p.min_rcond * smax {
        return None;
    }
    let x = svd.solve(&b, 0.0).ok()?;
    let du = [0, 1, 2].map(|c| x[(off, c)] / scale[off]);
    let dv = [0, 1, 2].map(|c| x[(off + 1, c)] / scale[off + 1]);
    Some((du, dv))
}
