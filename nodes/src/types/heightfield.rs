//! Cylindrical height fields r(φ, z), the thesis's range-image representation.

use serde::{Deserialize, Serialize};

/// Radius samples on a regular (φ, z) grid around a vertical axis through `axis_xy_mm`.
///
/// Sample `(a, s)` (angle index, slice index) is at φ = `phi0_rad + a·dphi_rad`,
/// z = `z0_mm + s·dz_mm`, stored at `a + n_phi·s`. φ = 0 points along −y (the face), and φ grows
/// towards +x (patient left), so the point is `axis + r·(sin φ, −cos φ)`. NaN marks "no surface".
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeightField {
    /// Number of angles.
    pub n_phi: usize,
    /// Number of slices.
    pub n_z: usize,
    /// First angle in radians.
    pub phi0_rad: f64,
    /// Angle step in radians.
    pub dphi_rad: f64,
    /// z of the first slice in mm.
    pub z0_mm: f64,
    /// Slice step in mm.
    pub dz_mm: f64,
    /// Cylinder axis position (x, y) in mm.
    pub axis_xy_mm: [f64; 2],
    /// Radius in mm per sample, angle fastest; NaN where nothing was hit.
    #[serde(with = "crate::types::pod::vec")]
    pub r_mm: Vec<f64>,
}

impl HeightField {
    /// Radius at angle index `a`, slice `s`.
    #[inline]
    pub fn r(&self, a: usize, s: usize) -> f64 {
        self.r_mm[a + self.n_phi * s]
    }
    /// Angle (rad) of index `a`.
    #[inline]
    pub fn phi(&self, a: usize) -> f64 {
        self.phi0_rad + a as f64 * self.dphi_rad
    }
    /// z (mm) of slice `s`.
    #[inline]
    pub fn z(&self, s: usize) -> f64 {
        self.z0_mm + s as f64 * self.dz_mm
    }
    /// World point (mm) for chart coordinates (φ, z) at radius r.
    #[inline]
    pub fn point(&self, phi: f64, z: f64, r: f64) -> [f64; 3] {
        [self.axis_xy_mm[0] + r * phi.sin(), self.axis_xy_mm[1] - r * phi.cos(), z]
    }
    /// Chart coordinates (φ, z) and radius of a world point (mm).
    pub fn chart_of(&self, p: [f64; 3]) -> (f64, f64, f64) {
        let dx = p[0] - self.axis_xy_mm[0];
        let dy = p[1] - self.axis_xy_mm[1];
        (dx.atan2(-dy), p[2], (dx * dx + dy * dy).sqrt())
    }
}
