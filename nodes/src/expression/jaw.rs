//! Jaw rotation about the condylar axis (§19.4, spec-1) as prescribed bone displacements.
//!
//! The axis runs from the right condyle `c_R` to the left `c_L` (patient's +x for a level head);
//! Rodrigues' formula rotates mandible points `x' = c + R(k̂, θ)(x − c)` and the prescribed
//! displacement is `u = x' − x`. With this axis direction a **positive θ opens the mouth**: a
//! point in front of and below the axis (the chin) moves down and back. Exact in θ (not
//! linearised), so a precomputed field holds for the angle it was computed at.

use super::v3::{self, V};
use crate::{Error, Result};

/// A rotation about an axis through a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JawRotation {
    /// A point on the axis (the right condyle), mm.
    pub origin_mm: V,
    /// Unit axis from the right to the left condyle.
    pub axis: V,
    /// Rotation matrix `R(k̂, θ)`, row-major.
    pub matrix: [[f64; 3]; 3],
}

impl JawRotation {
    /// The rotation by `angle_rad` (|θ| ≤ π/4; positive opens) about the axis through the condyles.
    pub fn new(condyle_left_mm: V, condyle_right_mm: V, angle_rad: f64) -> Result<Self> {
        if !(angle_rad.is_finite() && angle_rad.abs() <= std::f64::consts::FRAC_PI_4) {
            return Err(Error::invalid(format!("jaw angle {angle_rad} rad must be finite and within ±π/4 (45°)")));
        }
        if condyle_left_mm.iter().chain(&condyle_right_mm).any(|x| !x.is_finite()) {
            return Err(Error::invalid("condyle positions must be finite"));
        }
        let d = v3::sub(condyle_left_mm, condyle_right_mm);
        if !(v3::norm(d) > 1.0) {
            return Err(Error::invalid(format!(
                "the condyles are {} mm apart; give the left and right condyle landmarks (≥ 1 mm apart)",
                v3::norm(d)
            )));
        }
        let k = v3::scale(d, 1.0 / v3::norm(d));
        let (s, c) = angle_rad.sin_cos();
        let kx = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]];
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = if i == j { c } else { 0.0 } + s * kx[i][j] + (1.0 - c) * k[i] * k[j];
            }
        }
        Ok(Self { origin_mm: condyle_right_mm, axis: k, matrix: r })
    }

    /// The rotated point `c + R(x − c)`.
    pub fn apply(&self, x: V) -> V {
        let d = v3::sub(x, self.origin_mm);
        let r = &self.matrix;
        v3::add(self.origin_mm, [v3::dot(r[0], d), v3::dot(r[1], d), v3::dot(r[2], d)])
    }

    /// The displacement `u = R x − x` (about the axis) of each point.
    pub fn displacements_mm(&self, points_mm: &[V]) -> Vec<V> {
        points_mm.iter().map(|&x| v3::sub(self.apply(x), x)).collect()
    }
}
