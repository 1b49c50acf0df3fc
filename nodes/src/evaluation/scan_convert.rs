//! Scan conversion of a triangle mesh into a height field on a given (φ, z) grid
//! (THESIS §20.4 step 2, thesis §8.1.2).

use super::volume::is_full_circle;
use crate::error::{Error, Result};
use crate::{HeightField, TriMesh};
use std::f64::consts::{PI, TAU};

/// Rasterises `mesh` into the (φ, z) grid and cylinder axis of `grid` (its radii are ignored):
/// each triangle's vertices get chart coordinates (φ, z, ρ) about the axis, φ unwrapped to
/// within π of the first vertex; every grid sample inside the triangle in the (φ, z) plane gets
/// ρ interpolated linearly there (the thesis's float Z-buffer), and where several triangles
/// cover a sample the largest ρ (the outermost surface) wins. Samples that no triangle covers
/// are NaN. On a full-circle grid the samples wrap around the seam. Triangles spanning more
/// than π in φ (around the axis) are skipped.
///
/// Errors: a grid whose sample count or steps are inconsistent, or a mesh that covers no sample.
pub fn heightfield_from_mesh(mesh: &TriMesh, grid: &HeightField) -> Result<HeightField> {
    let (na, nz) = (grid.n_phi, grid.n_z);
    if !(grid.dphi_rad.is_finite() && grid.dphi_rad != 0.0 && grid.dz_mm.is_finite() && grid.dz_mm != 0.0) {
        return Err(Error::invalid(format!(
            "grid steps must be finite and non-zero, got dphi {} rad, dz {} mm",
            grid.dphi_rad, grid.dz_mm
        )));
    }
    let full = is_full_circle(grid);
    let mut r = vec![f64::NAN; na * nz];
    let nv = mesh.positions.len() as u32;
    let period = TAU / grid.dphi_rad;
    for t in &mesh.triangles {
        if t.iter().any(|&i| i >= nv) {
            return Err(Error::invalid(format!("triangle {t:?} indexes past the {nv} vertices")));
        }
        let c = t.map(|i| grid.chart_of(mesh.positions[i as usize]));
        let phi0 = c[0].0;
        let unwrap = |p: f64| p + TAU * ((phi0 - p) / TAU).round();
        let phis = [phi0, unwrap(c[1].0), unwrap(c[2].0)];
        let span =
            phis.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b)) - phis.iter().fold(f64::INFINITY, |a, &b| a.min(b));
        if span >= PI {
            continue;
        }
        // Continuous grid coordinates.
        let u = phis.map(|p| (p - grid.phi0_rad) / grid.dphi_rad);
        let v = [0, 1, 2].map(|k| (c[k].1 - grid.z0_mm) / grid.dz_mm);
        let rho = [c[0].2, c[1].2, c[2].2];
        let det = (u[1] - u[0]) * (v[2] - v[0]) - (u[2] - u[0]) * (v[1] - v[0]);
        if det.abs() < 1e-12 {
            continue;
        }
        let (vlo, vhi) =
            (v.iter().fold(f64::INFINITY, |a, &b| a.min(b)), v.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b)));
        let s0 = vlo.ceil().max(0.0) as i64;
        let s1 = vhi.floor().min(nz as f64 - 1.0) as i64;
        // On a full circle one shift suffices (indices wrap); otherwise try the copies of the
        // triangle one period to either side, which may fall into the grid's angle range.
        let shifts: &[f64] = if full { &[0.0] } else { &[-period, 0.0, period] };
        for &sh in shifts {
            let us = u.map(|x| x + sh);
            let (ulo, uhi) =
                (us.iter().fold(f64::INFINITY, |a, &b| a.min(b)), us.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b)));
            let (mut a0, mut a1) = (ulo.ceil() as i64, uhi.floor() as i64);
            if !full {
                a0 = a0.max(0);
                a1 = a1.min(na as i64 - 1);
            }
            for s in s0..=s1 {
                for a in a0..=a1 {
                    let (x, y) = (a as f64 - us[0], s as f64 - v[0]);
                    let l1 = (x * (v[2] - v[0]) - (us[2] - us[0]) * y) / det;
                    let l2 = ((us[1] - us[0]) * y - x * (v[1] - v[0])) / det;
                    let l0 = 1.0 - l1 - l2;
                    const TOL: f64 = -1e-9;
                    if l0 < TOL || l1 < TOL || l2 < TOL {
                        continue;
                    }
                    let val = l0 * rho[0] + l1 * rho[1] + l2 * rho[2];
                    let idx = a.rem_euclid(na as i64) as usize + na * s as usize;
                    if r[idx].is_nan() || val > r[idx] {
                        r[idx] = val;
                    }
                }
            }
        }
    }
    if r.iter().all(|x| x.is_nan()) {
        return Err(Error::invalid("the mesh covers no sample of the height-field grid (wrong axis or z range?)"));
    }
    Ok(HeightField { r_mm: r, ..grid.clone() })
}
