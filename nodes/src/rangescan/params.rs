//! Parameters of the simulated range scan.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Parameters of [`range_scan`](super::range_scan).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RangeScanParams {
    /// Number of ray angles. Default 512, range 3..=16384.
    pub n_angles: usize,
    /// First angle in degrees (0 looks along −y, the face; positive towards patient left, +x).
    /// Default −180, range [−360, 360].
    pub phi_min_deg: f64,
    /// Last angle in degrees. A span of exactly 360° is a full circle (endpoint excluded, step
    /// 360°/n); a smaller span includes both endpoints (e.g. the face sector −110..110).
    /// Default 180, range (phi_min_deg, phi_min_deg + 360].
    pub phi_max_deg: f64,
    /// Lowest slice z in mm; default `None` (first slice).
    pub z_min_mm: Option<f64>,
    /// Highest slice z in mm; default `None` (last slice).
    pub z_max_mm: Option<f64>,
    /// Use every n-th slice. Default 1, range 1..=1000.
    pub slice_step: usize,
    /// Cylinder axis (x, y) in mm; default `None`: the centroid of the voxels
    /// ≥ `skin_threshold_hu` in the middle third of the scanned slices.
    pub axis_xy_mm: Option<[f64; 2]>,
    /// Air/skin threshold in HU. Default −300, range (−2000, 4000).
    pub skin_threshold_hu: f64,
    /// Bone threshold in HU. Default 300, range (skin_threshold_hu, 4000).
    pub bone_threshold_hu: f64,
    /// Skull radius used where no bone is met (orbits). Default 20 mm, range [0, 1000].
    pub min_radius_mm: f64,
    /// Ray marching step in pixels (of the smaller in-plane spacing). Default 0.25, range (0, 0.5].
    pub ray_step_px: f64,
    /// Canny Gaussian sigma in pixels (0 disables smoothing). Default 1.0, range [0, 10].
    pub canny_sigma_px: f64,
    /// Canny hysteresis low threshold on |∇I| in HU/mm. Default 20, range (0, canny_high].
    pub canny_low_hu_per_mm: f64,
    /// Canny hysteresis high threshold on |∇I| in HU/mm. Default 60, range [canny_low, 1e6).
    pub canny_high_hu_per_mm: f64,
    /// Intensity window [lo, hi] (HU) applied before skin edge detection. Default [−1000, 100].
    pub skin_window_hu: [f64; 2],
    /// Intensity window [lo, hi] (HU) applied before bone edge detection. Default [100, 1500].
    pub bone_window_hu: [f64; 2],
    /// A threshold crossing counts when an edge pixel lies within this many pixels (Chebyshev)
    /// of it. Default 1, range 0..=5.
    pub edge_search_px: usize,
}

impl Default for RangeScanParams {
    fn default() -> Self {
        Self {
            n_angles: 512,
            phi_min_deg: -180.0,
            phi_max_deg: 180.0,
            z_min_mm: None,
            z_max_mm: None,
            slice_step: 1,
            axis_xy_mm: None,
            skin_threshold_hu: -300.0,
            bone_threshold_hu: 300.0,
            min_radius_mm: 20.0,
            ray_step_px: 0.25,
            canny_sigma_px: 1.0,
            canny_low_hu_per_mm: 20.0,
            canny_high_hu_per_mm: 60.0,
            skin_window_hu: [-1000.0, 100.0],
            bone_window_hu: [100.0, 1500.0],
            edge_search_px: 1,
        }
    }
}

impl RangeScanParams {
    /// True when the angle range is a full circle.
    pub fn is_full_circle(&self) -> bool {
        (self.phi_max_deg - self.phi_min_deg - 360.0).abs() < 1e-9
    }

    /// Angle step in radians.
    pub fn dphi_rad(&self) -> f64 {
        let span = (self.phi_max_deg - self.phi_min_deg).to_radians();
        if self.is_full_circle() {
            span / self.n_angles as f64
        } else {
            span / (self.n_angles - 1) as f64
        }
    }

    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::invalid(m));
        if !(3..=16384).contains(&self.n_angles) {
            return bad(format!("n_angles {} must be in 3..=16384", self.n_angles));
        }
        let span = self.phi_max_deg - self.phi_min_deg;
        if !(self.phi_min_deg.abs() <= 360.0 && span > 0.0 && span <= 360.0 + 1e-9) {
            return bad(format!(
                "phi range [{}, {}] deg must have 0 < span ≤ 360 and |phi_min_deg| ≤ 360",
                self.phi_min_deg, self.phi_max_deg
            ));
        }
        if let (Some(a), Some(b)) = (self.z_min_mm, self.z_max_mm) {
            if a > b {
                return bad(format!("z_min_mm {a} must be ≤ z_max_mm {b}"));
            }
        }
        if [self.z_min_mm, self.z_max_mm].iter().flatten().any(|z| !z.is_finite()) {
            return bad("z_min_mm / z_max_mm must be finite".into());
        }
        if !(1..=1000).contains(&self.slice_step) {
            return bad(format!("slice_step {} must be in 1..=1000", self.slice_step));
        }
        if self.axis_xy_mm.is_some_and(|a| a.iter().any(|v| !v.is_finite())) {
            return bad(format!("axis_xy_mm {:?} must be finite", self.axis_xy_mm));
        }
        if !(self.skin_threshold_hu > -2000.0 && self.skin_threshold_hu < 4000.0) {
            return bad(format!("skin_threshold_hu {} must be in (-2000, 4000)", self.skin_threshold_hu));
        }
        if !(self.bone_threshold_hu > self.skin_threshold_hu && self.bone_threshold_hu < 4000.0) {
            return bad(format!(
                "bone_threshold_hu {} must be in (skin_threshold_hu = {}, 4000)",
                self.bone_threshold_hu, self.skin_threshold_hu
            ));
        }
        if !(0.0..=1000.0).contains(&self.min_radius_mm) {
            return bad(format!("min_radius_mm {} must be in [0, 1000]", self.min_radius_mm));
        }
        if !(self.ray_step_px > 0.0 && self.ray_step_px <= 0.5) {
            return bad(format!("ray_step_px {} must be in (0, 0.5]", self.ray_step_px));
        }
        if !(0.0..=10.0).contains(&self.canny_sigma_px) {
            return bad(format!("canny_sigma_px {} must be in [0, 10]", self.canny_sigma_px));
        }
        if !(self.canny_low_hu_per_mm > 0.0
            && self.canny_low_hu_per_mm <= self.canny_high_hu_per_mm
            && self.canny_high_hu_per_mm < 1e6)
        {
            return bad(format!(
                "canny thresholds low {} / high {} HU/mm need 0 < low ≤ high < 1e6",
                self.canny_low_hu_per_mm, self.canny_high_hu_per_mm
            ));
        }
        for (name, w) in [("skin_window_hu", self.skin_window_hu), ("bone_window_hu", self.bone_window_hu)] {
            if !(w[0].is_finite() && w[1].is_finite() && w[0] < w[1]) {
                return bad(format!("{name} {w:?} must be finite with lo < hi"));
            }
        }
        if self.edge_search_px > 5 {
            return bad(format!("edge_search_px {} must be in 0..=5", self.edge_search_px));
        }
        Ok(())
    }
}
