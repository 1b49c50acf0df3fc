//! Taubin λ/μ smoothing (G. Taubin, "A signal processing approach to fair surface design",
//! SIGGRAPH 1995): a shrinking Laplacian step with λ > 0 followed by an inflating step with
//! μ < −λ, a low-pass filter that does not shrink the mesh like plain Laplacian smoothing.

use crate::error::{Error, Result};
use crate::TriMesh;
use serde::{Deserialize, Serialize};

/// Parameters of [`taubin_smooth`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaubinParams {
    /// Number of λ/μ iteration pairs; default 10, range 0..=10000.
    pub iterations: usize,
    /// Shrinking step λ; default 0.5, range (0, 1).
    pub lambda: f64,
    /// Pass-band frequency k_PB; μ = 1/(k_PB − 1/λ); default 0.1, range (0, 1/λ − 1) so μ < −λ.
    pub pass_band: f64,
    /// Keep boundary vertices (on edges used by one triangle) fixed; default true.
    pub fix_boundary: bool,
}

impl Default for TaubinParams {
    fn default() -> Self {
        Self { iterations: 10, lambda: 0.5, pass_band: 0.1, fix_boundary: true }
    }
}

impl TaubinParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if self.iterations > 10_000 {
            return Err(Error::invalid(format!("taubin iterations {} > 10000; use fewer iterations", self.iterations)));
        }
        if !(self.lambda > 0.0 && self.lambda < 1.0) {
            return Err(Error::invalid(format!("taubin lambda {} must be in (0, 1); 0.5 is typical", self.lambda)));
        }
        if !(self.pass_band > 0.0 && self.mu() < -self.lambda) {
            return Err(Error::invalid(format!(
                "taubin pass_band {} must be in (0, 1/lambda - 1) = (0, {}); 0.1 is typical",
                self.pass_band,
                1.0 / self.lambda - 1.0
            )));
        }
        Ok(())
    }
    /// The inflating factor μ = 1/(k_PB − 1/λ).
    pub fn mu(&self) -> f64 {
        1.0 / (self.pass_band - 1.0 / self.lambda)
    }
}

/// Taubin-smoothed copy of `mesh` (uniform umbrella weights); normals, if present, are recomputed.
pub fn taubin_smooth(mesh: &TriMesh, p: &TaubinParams) -> Result<TriMesh> {
    let mut m = mesh.clone();
    taubin_smooth_in_place(&mut m, p)?;
    Ok(m)
}

/// Taubin smoothing of the positions of `mesh` in place; normals, if present, are recomputed.
pub fn taubin_smooth_in_place(mesh: &mut TriMesh, p: &TaubinParams) -> Result<()> {
    p.validate()?;
    mesh.sanity_check().map_err(Error::invalid)?;
    let n = mesh.n_vertices();
    // Neighbour lists (CSR) from undirected edges.
    let mut edges: Vec<(u32, u32)> = Vec::with_capacity(mesh.n_triangles() * 6);
    let mut edge_use: std::collections::HashMap<(u32, u32), u32> = Default::default();
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a == b {
                continue;
            }
            *edge_use.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let mut fixed = vec![false; n];
    for (&(a, b), &c) in &edge_use {
        edges.push((a, b));
        edges.push((b, a));
        if p.fix_boundary && c == 1 {
            fixed[a as usize] = true;
            fixed[b as usize] = true;
        }
    }
    edges.sort_unstable();
    let mut start = vec![0usize; n + 1];
    for &(a, _) in &edges {
        start[a as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let nbr: Vec<u32> = edges.iter().map(|e| e.1).collect();
    let mut next = mesh.positions.clone();
    let mu = p.mu();
    for _ in 0..p.iterations {
        for factor in [p.lambda, mu] {
            for i in 0..n {
                let ns = &nbr[start[i]..start[i + 1]];
                if fixed[i] || ns.is_empty() {
                    next[i] = mesh.positions[i];
                    continue;
                }
                let mut avg = [0.0; 3];
                for &j in ns {
                    let q = mesh.positions[j as usize];
                    avg = [avg[0] + q[0], avg[1] + q[1], avg[2] + q[2]];
                }
                let x = mesh.positions[i];
                for k in 0..3 {
                    next[i][k] = x[k] + factor * (avg[k] / ns.len() as f64 - x[k]);
                }
            }
            std::mem::swap(&mut mesh.positions, &mut next);
        }
    }
    if mesh.normals.is_some() {
        mesh.normals = Some(mesh.compute_normals());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_params_are_rejected() {
        let p = TaubinParams { lambda: 1.5, ..Default::default() };
        assert!(p.validate().is_err());
        let p = TaubinParams { pass_band: 2.0, ..Default::default() };
        assert!(p.validate().is_err());
        assert!(TaubinParams::default().validate().is_ok());
    }

    #[test]
    fn planar_grid_stays_planar_and_boundary_is_fixed() {
        // Noisy-in-plane grid: smoothing must keep z = 0 and the boundary vertices.
        let n = 6;
        let mut pos = vec![];
        for j in 0..n {
            for i in 0..n {
                let jitter = if (i + j) % 2 == 0 { 0.1 } else { -0.1 };
                let inner = i > 0 && j > 0 && i < n - 1 && j < n - 1;
                pos.push([i as f64 + if inner { jitter } else { 0.0 }, j as f64, 0.0]);
            }
        }
        let mut tri = vec![];
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = (i + n * j) as u32;
                tri.push([a, a + 1, a + n as u32 + 1]);
                tri.push([a, a + n as u32 + 1, a + n as u32]);
            }
        }
        let m = TriMesh::new(pos.clone(), tri);
        let s = taubin_smooth(&m, &TaubinParams::default()).unwrap();
        assert_eq!(s.positions[0], pos[0]);
        assert_eq!(s.positions[n - 1], pos[n - 1]);
        assert!(s.positions.iter().all(|p| p[2] == 0.0));
    }
}
