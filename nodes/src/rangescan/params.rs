//! Parameters of the simulated range scan.

use super::HeightFieldSmoothParams;
use crate::decl::{Declared, Field};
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
    /// Deepest the edge-confirmed skin crossing may lie below the ray's first tissue crossing,
    /// in pixels of the finer in-plane spacing (the edge detector's own scale); deeper (a ray
    /// that missed the skin's edge and found one inside the mouth or nose), or no edge at all,
    /// and the first crossing is the skin. 0 = always the edge (the thesis's rule, with its
    /// spikes). Default 3, range [0, 100].
    pub max_edge_gap_px: f64,
    /// Tissue no thicker than this along the ray, with air behind it, is a shell in front of the
    /// skin (a thermoplastic radiotherapy mask, a cap, the rim of an ear) and the ray goes on
    /// through it, mm; 0 = off (the first crossing is the skin). Default 0, range [0, 20].
    pub max_shell_mm: f64,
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
            max_edge_gap_px: 3.0,
            max_shell_mm: 0.0,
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
        if !(0.0..=20.0).contains(&self.max_shell_mm) {
            return bad(format!("max_shell_mm {} must be in [0, 20]", self.max_shell_mm));
        }
        if !(0.0..=100.0).contains(&self.max_edge_gap_px) {
            return bad(format!("max_edge_gap_px {} must be in [0, 100]", self.max_edge_gap_px));
        }
        Ok(())
    }
}

/// The range-scan node's parameters: the scan's main settings (the others keep
/// [`RangeScanParams`]'s defaults) and optional local smoothing of both height fields.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeScanNodeParams {
    /// See [`RangeScanParams::n_angles`]. Default 512.
    pub n_angles: usize,
    /// See [`RangeScanParams::phi_min_deg`]. Default −180.
    pub phi_min_deg: f64,
    /// See [`RangeScanParams::phi_max_deg`]; must exceed `phi_min_deg`. Default 180.
    pub phi_max_deg: f64,
    /// See [`RangeScanParams::slice_step`]. Default 1.
    pub slice_step: usize,
    /// See [`RangeScanParams::skin_threshold_hu`]. Default −300 HU.
    pub skin_threshold_hu: f64,
    /// See [`RangeScanParams::bone_threshold_hu`]. Default 300 HU.
    pub bone_threshold_hu: f64,
    /// See [`RangeScanParams::min_radius_mm`]. Default 20 mm.
    pub min_radius_mm: f64,
    /// See [`RangeScanParams::canny_sigma_px`]. Default 1 px.
    pub canny_sigma_px: f64,
    /// See [`RangeScanParams::max_edge_gap_px`]. Default 3 px.
    pub max_edge_gap_px: f64,
    /// See [`RangeScanParams::max_shell_mm`]. Default 0 (off).
    pub max_shell_mm: f64,
    /// Skin samples this far below (or above) the rays on both sides of them in their slice
    /// are spikes and take those rays' median, before any smoothing ([`super::reject_spikes`]);
    /// 0 = off. Default 10 mm.
    pub spike_mm: f64,
    /// Local smoothing passes on both height fields ([`HeightFieldSmoothParams::iterations`]);
    /// 0 = none. Default 0.
    pub smoothing_iterations: usize,
    /// See [`RangeScanParams::axis_xy_mm`]: the cylinder axis (x, y), mm; default none: the
    /// centroid of the tissue in the middle third of the slices (which moves with the field of
    /// view: a scan that starts at the nose puts it 18 mm further forward on cthead than the
    /// whole head does).
    pub axis_xy_mm: Option<[f64; 2]>,
}

impl Default for RangeScanNodeParams {
    fn default() -> Self {
        let d = RangeScanParams::default();
        Self {
            n_angles: d.n_angles,
            phi_min_deg: d.phi_min_deg,
            phi_max_deg: d.phi_max_deg,
            slice_step: d.slice_step,
            skin_threshold_hu: d.skin_threshold_hu,
            bone_threshold_hu: d.bone_threshold_hu,
            min_radius_mm: d.min_radius_mm,
            canny_sigma_px: d.canny_sigma_px,
            max_edge_gap_px: d.max_edge_gap_px,
            max_shell_mm: d.max_shell_mm,
            spike_mm: 10.0,
            smoothing_iterations: 0,
            axis_xy_mm: None,
        }
    }
}

impl Declared for RangeScanNodeParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::int("n_angles", 8, 8192, "", "angles around the axis"),
            Field::float("phi_min_deg", -180.0, 180.0, "deg", "first angle (0 = straight ahead, −y)"),
            Field::float("phi_max_deg", -180.0, 180.0, "deg", "last angle"),
            Field::int("slice_step", 1, 64, "slices", "use every n-th slice"),
            Field::float("skin_threshold_hu", -1000.0, 1000.0, "HU", "air/skin threshold"),
            Field::float("bone_threshold_hu", -1000.0, 4000.0, "HU", "soft tissue/bone threshold"),
            Field::float("min_radius_mm", 0.0, 500.0, "mm", "skull radius where no bone is hit"),
            Field::float("canny_sigma_px", 0.1, 10.0, "px", "Gaussian σ of the edge detector"),
            Field::float(
                "max_edge_gap_px",
                0.0,
                100.0,
                "px",
                "deepest an edge-confirmed skin crossing may lie below the first tissue crossing (0: the edge always)",
            ),
            Field::float(
                "max_shell_mm",
                0.0,
                20.0,
                "mm",
                "tissue this thin with air behind it is a shell (radiotherapy mask, ear rim) the rays pass through (0: off)",
            ),
            Field::float(
                "spike_mm",
                0.0,
                1000.0,
                "mm",
                "skin samples this far below (or above) the rays on both sides in their slice are spikes (0: off)",
            ),
            Field::int("smoothing_iterations", 0, 100, "", "local smoothing passes on both height fields (§3.4)"),
            Field::floats("axis_xy_mm", 2, -1e4, 1e4, "mm", "cylinder axis x, y (default: the tissue centroid of the middle third)")
                .optional(),
        ]
    }

    fn validate(&self) -> Result<()> {
        if self.phi_max_deg <= self.phi_min_deg {
            return Err(Error::invalid(format!(
                "`phi_max_deg` must be greater than phi_min_deg ({})",
                self.phi_min_deg
            )));
        }
        Ok(())
    }
}

impl RangeScanNodeParams {
    /// The scan parameters (the settings not declared here at their defaults).
    pub fn scan(&self) -> RangeScanParams {
        RangeScanParams {
            n_angles: self.n_angles,
            phi_min_deg: self.phi_min_deg,
            phi_max_deg: self.phi_max_deg,
            slice_step: self.slice_step,
            skin_threshold_hu: self.skin_threshold_hu,
            bone_threshold_hu: self.bone_threshold_hu,
            min_radius_mm: self.min_radius_mm,
            canny_sigma_px: self.canny_sigma_px,
            max_edge_gap_px: self.max_edge_gap_px,
            max_shell_mm: self.max_shell_mm,
            axis_xy_mm: self.axis_xy_mm,
            ..Default::default()
        }
    }

    /// The smoothing of both height fields, or `None` when `smoothing_iterations` is 0.
    pub fn smoothing(&self) -> Option<HeightFieldSmoothParams> {
        (self.smoothing_iterations > 0)
            .then(|| HeightFieldSmoothParams { iterations: self.smoothing_iterations, ..Default::default() })
    }
}

#[cfg(test)]
impl RangeScanParams {
    /// The face sector the shipped graphs scan (±100°, skull fallback at 30 mm), at `n_angles`
    /// angles and every `slice_step`-th slice: the tests' common scan.
    pub(crate) fn face_sector(n_angles: usize, slice_step: usize) -> Self {
        Self {
            n_angles,
            phi_min_deg: -100.0,
            phi_max_deg: 100.0,
            slice_step,
            min_radius_mm: 30.0,
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod decl_tests {
    use super::*;

    #[test]
    fn declared_fields_are_the_serde_fields() {
        let mut keys: Vec<String> = crate::decl::defaults::<RangeScanNodeParams>().keys().cloned().collect();
        let mut names: Vec<String> = RangeScanNodeParams::fields().iter().map(|f| f.name.to_string()).collect();
        keys.sort();
        names.sort();
        assert_eq!(keys, names);
        assert_eq!(RangeScanNodeParams::default().scan(), RangeScanParams::default());
        assert_eq!(RangeScanNodeParams::default().smoothing(), None);
    }

    #[test]
    fn an_empty_or_reversed_angle_range_is_refused_at_phi_max_deg() {
        assert!(RangeScanNodeParams::default().validate().is_ok());
        for hi in [-180.0, -190.0] {
            let p = RangeScanNodeParams { phi_max_deg: hi, ..Default::default() };
            let e = p.validate().unwrap_err().to_string();
            assert!(e.contains("`phi_max_deg` must be greater than phi_min_deg (-180)"), "{e}");
            assert!(!e.contains("`phi_min_deg`"), "the message names only phi_max_deg: {e}");
        }
        let p = RangeScanNodeParams {
            phi_min_deg: -90.0,
            phi_max_deg: 90.0,
            smoothing_iterations: 2,
            ..Default::default()
        };
        assert!(p.validate().is_ok());
        assert_eq!(p.smoothing().unwrap().iterations, 2);
    }
}
