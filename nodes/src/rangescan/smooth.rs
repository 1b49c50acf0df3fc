//! Local smoothing of a height field (THESIS §3.4, thesis Fig. 5.7): Laplacian smoothing of r
//! on the (φ, z) grid, restricted to a mask.

use crate::error::{Error, Result};
use crate::HeightField;
use serde::{Deserialize, Serialize};

/// Parameters of [`smooth_heightfield`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HeightFieldSmoothParams {
    /// Jacobi iterations of r ← r + λ·(mean of the finite 4-neighbours − r). Default 3,
    /// range 0..=1000.
    pub iterations: usize,
    /// Step λ. Default 0.5, range (0, 1].
    pub lambda: f64,
}

impl Default for HeightFieldSmoothParams {
    fn default() -> Self {
        Self { iterations: 3, lambda: 0.5 }
    }
}

impl HeightFieldSmoothParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if self.iterations > 1000 {
            return Err(Error::invalid(format!("iterations {} must be ≤ 1000", self.iterations)));
        }
        if !(self.lambda > 0.0 && self.lambda <= 1.0) {
            return Err(Error::invalid(format!("lambda {} must be in (0, 1]", self.lambda)));
        }
        Ok(())
    }
}

/// Laplacian-smoothed copy of `hf`, changing only samples where `mask` is true (all samples
/// when `mask` is `None`); NaN samples stay NaN and are not used as neighbours. A full-circle
/// field wraps around in φ.
pub fn smooth_heightfield(hf: &HeightField, mask: Option<&[bool]>, p: &HeightFieldSmoothParams) -> Result<HeightField> {
    p.validate()?;
    let (na, nz) = (hf.n_phi, hf.n_z);
    if hf.r_mm.len() != na * nz {
        return Err(Error::invalid(format!("height field has {} samples for {na} × {nz}", hf.r_mm.len())));
    }
    if let Some(m) = mask {
        if m.len() != na * nz {
            return Err(Error::invalid(format!("smoothing mask has {} entries for {} samples", m.len(), na * nz)));
        }
    }
    let wrap = na > 2 && ((na as f64 * hf.dphi_rad).abs() - std::f64::consts::TAU).abs() < 1e-9;
    let mut r = hf.r_mm.clone();
    let mut next = r.clone();
    for _ in 0..p.iterations {
        for s in 0..nz {
            for a in 0..na {
                let i = a + na * s;
                if !r[i].is_finite() || mask.is_some_and(|m| !m[i]) {
                    next[i] = r[i];
                    continue;
                }
                let mut nb = [None; 4];
                if a > 0 || wrap {
                    nb[0] = Some((a + na - 1) % na + na * s);
                }
                if a + 1 < na || wrap {
                    nb[1] = Some((a + 1) % na + na * s);
                }
                if s > 0 {
                    nb[2] = Some(i - na);
                }
                if s + 1 < nz {
                    nb[3] = Some(i + na);
                }
                let (sum, n) = nb
                    .iter()
                    .flatten()
                    .map(|&j| r[j])
                    .filter(|v| v.is_finite())
                    .fold((0.0, 0), |(s, n), v| (s + v, n + 1));
                next[i] = if n > 0 { r[i] + p.lambda * (sum / n as f64 - r[i]) } else { r[i] };
            }
        }
        std::mem::swap(&mut r, &mut next);
    }
    Ok(HeightField { r_mm: r, ..hf.clone() })
}
