//! Parameters of the iso-surface node.

use crate::decl::{Declared, Field};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// How the iso-surface is triangulated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IsoMethod {
    /// Marching cubes with a face-consistent generated table (watertight; the default).
    #[default]
    MarchingCubes,
    /// Marching tetrahedra, six per voxel (the exact level set of a piecewise-linear field;
    /// about twice the triangles).
    MarchingTetrahedra,
}

/// Parameters of [`isosurface`](super::isosurface).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IsoParams {
    /// Triangulation method. Default marching cubes.
    pub method: IsoMethod,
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
            method: IsoMethod::MarchingCubes,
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

/// The iso-surface node's parameters: [`IsoParams`] over the whole volume (no region of interest).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IsoSurfaceParams {
    /// See [`IsoParams::method`]. Default marching cubes.
    #[serde(default)]
    pub method: IsoMethod,
    /// See [`IsoParams::iso_value_hu`]. Default −300 HU.
    pub iso_value_hu: f64,
    /// See [`IsoParams::close_borders`]. Default true.
    pub close_borders: bool,
    /// See [`IsoParams::largest_component_only`]. Default false.
    pub largest_component_only: bool,
    /// See [`IsoParams::smoothing_iterations`]. Default 0.
    pub smoothing_iterations: usize,
    /// See [`IsoParams::smoothing_lambda`]. Default 0.5.
    pub smoothing_lambda: f64,
    /// See [`IsoParams::smoothing_pass_band`]. Default 0.1.
    pub smoothing_pass_band: f64,
}

impl Default for IsoSurfaceParams {
    fn default() -> Self {
        let d = IsoParams::default();
        Self {
            method: d.method,
            iso_value_hu: d.iso_value_hu,
            close_borders: d.close_borders,
            largest_component_only: d.largest_component_only,
            smoothing_iterations: d.smoothing_iterations,
            smoothing_lambda: d.smoothing_lambda,
            smoothing_pass_band: d.smoothing_pass_band,
        }
    }
}

impl Declared for IsoSurfaceParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::choice("method", &["marching_cubes", "marching_tetrahedra"], "triangulation"),
            Field::float("iso_value_hu", -1e5, 1e5, "HU", "threshold; inside is value ≥ iso"),
            Field::bool("close_borders", "close surfaces cut by the volume border"),
            Field::bool("largest_component_only", "keep only the largest connected piece"),
            Field::int("smoothing_iterations", 0, 1000, "", "Taubin λ/μ iterations (0 = off)"),
            Field::float("smoothing_lambda", 0.0, 1.0, "", "Taubin λ"),
            Field::float("smoothing_pass_band", 0.001, 1.0, "", "Taubin pass band k_PB"),
        ]
    }
}

impl IsoSurfaceParams {
    /// The extraction parameters (whole volume).
    pub fn iso(&self) -> IsoParams {
        IsoParams {
            method: self.method,
            iso_value_hu: self.iso_value_hu,
            close_borders: self.close_borders,
            largest_component_only: self.largest_component_only,
            smoothing_iterations: self.smoothing_iterations,
            smoothing_lambda: self.smoothing_lambda,
            smoothing_pass_band: self.smoothing_pass_band,
            roi_mm: None,
        }
    }
}

#[cfg(test)]
mod decl_tests {
    use super::*;

    #[test]
    fn declared_fields_are_the_serde_fields_and_defaults_are_iso_params() {
        let mut keys: Vec<String> = crate::decl::defaults::<IsoSurfaceParams>().keys().cloned().collect();
        let mut names: Vec<String> = IsoSurfaceParams::fields().iter().map(|f| f.name.to_string()).collect();
        keys.sort();
        names.sort();
        assert_eq!(keys, names);
        assert_eq!(IsoSurfaceParams::default().iso(), IsoParams::default());
    }
}
