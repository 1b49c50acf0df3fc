//! Central differences on the regular (φ, z) scan grid (eq. 4.64).

use super::MeshDerivatives;
use crate::decl::{Declared, Field};
use crate::{Error, HeightField, Result, TriMesh};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// Parameters of [`heightfield_derivatives`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GridDerivativeParams {
    /// Treat the first and last angle as neighbours across the φ seam. Only valid when the grid
    /// closes the circle (n_phi·dphi = 2π). Default false.
    pub wrap_phi: bool,
}

impl GridDerivativeParams {
    /// Rejects out-of-range values (there are none for a bool; kept for the node interface).
    pub fn validate(&self) -> Result<()> {
        Ok(())
    }
}

impl Declared for GridDerivativeParams {
    fn fields() -> Vec<Field> {
        vec![Field::bool("wrap_phi", "grid only: the height field closes around 2π")]
    }
}

/// Derivatives on the height-field grid, indexed like [`HeightField::r_mm`] (angle fastest);
/// NaN where r is NaN or no neighbour exists along a direction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeightFieldDerivatives {
    /// ∂r/∂φ (mm/rad).
    pub dr_dphi_mm_per_rad: Vec<f64>,
    /// ∂r/∂z (mm/mm).
    pub dr_dz: Vec<f64>,
    /// ∂x/∂φ of the surface point (mm/rad).
    pub dpos_dphi_mm_per_rad: Vec<[f64; 3]>,
    /// ∂x/∂z of the surface point (mm/mm).
    pub dpos_dz: Vec<[f64; 3]>,
}

/// Finite difference of `f` at `i` along a line of `n` samples: central where both neighbours
/// are valid, one-sided next to borders and NaN samples, NaN if neither neighbour is valid.
fn diff1(f: impl Fn(usize) -> f64, i: usize, n: usize, h: f64, wrap: bool) -> f64 {
    let c = f(i);
    if c.is_nan() {
        return f64::NAN;
    }
    let prev = if i > 0 {
        Some(i - 1)
    } else if wrap {
        Some(n - 1)
    } else {
        None
    };
    let next = if i + 1 < n {
        Some(i + 1)
    } else if wrap {
        Some(0)
    } else {
        None
    };
    let pv = prev.map(&f).filter(|v| !v.is_nan());
    let nv = next.map(&f).filter(|v| !v.is_nan());
    match (pv, nv) {
        (Some(p), Some(q)) => (q - p) / (2.0 * h),
        (None, Some(q)) => (q - c) / h,
        (Some(p), None) => (c - p) / h,
        (None, None) => f64::NAN,
    }
}

/// Central differences of r(φ, z) (eq. 4.64, one-sided at borders and void samples), and the
/// position derivatives by the chain rule on $x = (a_x + r\sin\varphi,\ a_y - r\cos\varphi,\ z)$:
/// $\partial x/\partial\varphi = r_\varphi(\sin\varphi, -\cos\varphi, 0) + r(\cos\varphi, \sin\varphi, 0)$,
/// $\partial x/\partial z = r_z(\sin\varphi, -\cos\varphi, 0) + (0, 0, 1)$.
/// For a pure cylinder this is eq. 4.63 exactly.
pub fn heightfield_derivatives(hf: &HeightField, params: &GridDerivativeParams) -> Result<HeightFieldDerivatives> {
    params.validate()?;
    let (np, nz) = (hf.n_phi, hf.n_z);
    if np == 0 || nz == 0 || hf.r_mm.len() != np * nz {
        return Err(Error::invalid(format!("height field has {} samples for a {np}×{nz} grid", hf.r_mm.len())));
    }
    if !(hf.dphi_rad > 0.0 && hf.dz_mm > 0.0) {
        return Err(Error::invalid(format!(
            "height field steps must be positive (dphi {} rad, dz {} mm)",
            hf.dphi_rad, hf.dz_mm
        )));
    }
    if params.wrap_phi && ((np as f64) * hf.dphi_rad - TAU).abs() > 1e-6 * TAU {
        return Err(Error::invalid(format!(
            "wrap_phi needs a closed scan (n_phi·dphi = 2π), but {np}·{} = {:.6} rad; set wrap_phi false",
            hf.dphi_rad,
            np as f64 * hf.dphi_rad
        )));
    }
    let n = np * nz;
    let mut out = HeightFieldDerivatives {
        dr_dphi_mm_per_rad: vec![f64::NAN; n],
        dr_dz: vec![f64::NAN; n],
        dpos_dphi_mm_per_rad: vec![[f64::NAN; 3]; n],
        dpos_dz: vec![[f64::NAN; 3]; n],
    };
    for s in 0..nz {
        for a in 0..np {
            let idx = a + np * s;
            let r = hf.r_mm[idx];
            let rp = diff1(|i| hf.r(i, s), a, np, hf.dphi_rad, params.wrap_phi);
            let rz = diff1(|j| hf.r(a, j), s, nz, hf.dz_mm, false);
            out.dr_dphi_mm_per_rad[idx] = rp;
            out.dr_dz[idx] = rz;
            let (sn, cs) = hf.phi(a).sin_cos();
            out.dpos_dphi_mm_per_rad[idx] = [rp * sn + r * cs, -rp * cs + r * sn, 0.0];
            out.dpos_dz[idx] = [rz * sn, -rz * cs, if rz.is_nan() { f64::NAN } else { 1.0 }];
        }
    }
    Ok(out)
}

/// Picks the grid derivatives for each vertex of a mesh built from the height field's samples,
/// locating each vertex by its chart (φ, z) on the grid (within 1e-6 of a step).
pub fn mesh_derivatives_from_heightfield(
    mesh: &TriMesh,
    hf: &HeightField,
    d: &HeightFieldDerivatives,
) -> Result<MeshDerivatives> {
    let chart = mesh
        .chart
        .as_ref()
        .ok_or_else(|| Error::invalid("mesh has no (φ, z) chart; build it from the height field"))?;
    let mut out = MeshDerivatives {
        dpos_dphi_mm_per_rad: Vec::with_capacity(chart.len()),
        dpos_dz: Vec::with_capacity(chart.len()),
    };
    for (v, c) in chart.iter().enumerate() {
        let fa = (c[0] - hf.phi0_rad) / hf.dphi_rad;
        let fs = (c[1] - hf.z0_mm) / hf.dz_mm;
        let (a, s) = (fa.round(), fs.round());
        if (fa - a).abs() > 1e-6
            || (fs - s).abs() > 1e-6
            || a < 0.0
            || s < 0.0
            || a as usize >= hf.n_phi
            || s as usize >= hf.n_z
        {
            return Err(Error::invalid(format!(
                "vertex {v} at chart ({:.6} rad, {:.4} mm) is not a sample of the height-field grid",
                c[0], c[1]
            )));
        }
        let idx = a as usize + hf.n_phi * s as usize;
        out.dpos_dphi_mm_per_rad.push(d.dpos_dphi_mm_per_rad[idx]);
        out.dpos_dz.push(d.dpos_dz[idx]);
    }
    Ok(out)
}
