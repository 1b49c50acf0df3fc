//! Parameters of the iso-surface node.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Parameters of [`isosurface`](super::isosurface).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IsoParams {
    /// Iso value in the volume's unit (HU for CT); inside is `value ≥ iso`. Default −300 HU
    /// (air/skin); use ≈ 300 HU for bone. Any finite value.
    pub iso_value_hu: f64,
    /// Pad the grid with one layer of "outside" so objects touching the border are closed.
    /// Default true.
    pub close_borders: bool,
    /// Keep only the largest connected component (by triangle count). Default false.
    pub largest_component_only: bool,
    /// Taubin λ/μ smoothing iterations after extraction (normals then come from the mesh).
    /// Default 0 (none), range 0..=1000.
    pub smoothing_iterations: usize,
    /// Taubin shrinking factor λ. Default 0.5, range (0, 1).
    pub smoothing_lambda: f64,
    /// Taubin pass-band k_PB (μ = 1/(k_PB − 1/λ)). Default 0.1, range (0, 1/λ − 1).
    pub smoothing_pass_band: f64,
    /// Optional region of interest `[x_min, y_min, z_min, x_max, y_max, z_max]` in mm; only voxels
    /// whose centres lie inside are used. Default `None` (whole volume).
    pub roi_mm: Option<[f64; 6]>,
}

impl Default for IsoParams {
    fn default() -> Self {
        Self {
            iso_value_hu: -300.0,
            close_borders: true,
            largest_component_only: false,
            smoothing_iterations: 0,
            smoothing_lambda: 0.5,
            smoothing_pass_band: 0.1,
            roi_mm: None,
        }
    }
}

impl IsoParams {
    /// The Taubin parameters implied by the smoothing fields.
    pub fn taubin(&self) -> crate::mesh_ops::TaubinParams {
        crate::mesh_ops::TaubinParams {
            iterations: self.smoothing_iterations,
            lambda: self.smoothing_lambda,
            pass_band: self.smoothing_pass_band,
            fix_boundary: true,
        }
    }

    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !self.iso_value_hu.is_finite() {
            return Err(Error::invalid(format!("iso_value_hu must be finite, got {}", self.iso_value_hu)));
        }
        if self.smoothing_iterations > 1000 {
            return Err(Error::invalid(format!(
                "smoothing_iterations {} > 1000; use fewer",
                self.smoothing_iterations
            )));
        }
        self.taubin().validate()?;
        if let Some(r) = self.roi_mm {
            if r.iter().any(|v| !v.is_finite()) || (0..3).any(|k| r[k] > r[k + 3]) {
                return Err(Error::invalid(format!(
                    "roi_mm {r:?} must be finite [x_min, y_min, z_min, x_max, y_max, z_max] with min ≤ max"
                )));
            }
        }
        Ok(())
    }
}
