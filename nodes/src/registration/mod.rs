//! Registration: landmark fits (affine least squares, Procrustes rigid/similarity), ICP
//! surface refinement, and moving meshes, landmarks and volumes by a [`Transform`].
//!
//! | function | method | thesis |
//! |---|---|---|
//! | [`fit_affine`] | 4×4 affine, $U m_k \approx u'_k$ solved by SVD pseudo-inverse | §5.3.2.2, eq. 5.1–5.8 |
//! | [`fit_rigid`] | Procrustes/Kabsch: $AB^T = USV^T$, $R = V\,\mathrm{diag}(1,1,d)\,U^T$ | §5.3.2.3, eq. 5.9–5.12 |
//! | [`icp_point_to_plane`] | ICP, linearised point-to-plane steps | refinement after a landmark fit |
//! | [`warp_volume`] | $V'(x) = V(M^{-1}x)$, trilinear | §5.3.3 (template skull) |
//!
//! Every fit returns a `target_from_source` transform plus per-pair residuals
//! $|M u_i - u'_i|$ in mm. Degenerate landmark geometry (too few, collinear, coplanar for the
//! affine fit) is rejected with [`crate::Error::InvalidInput`]; the thesis advises ≥ 7 landmark
//! pairs for the affine fit, and fewer produce a warning in [`Registration::warnings`].
//!
//! See also: [`crate::landmarks_io`] for reading and pairing landmarks.

mod apply;
mod icp;
mod linear;
mod mask;
mod nn_grid;
mod rigid;

pub use self::apply::{
    transform_landmarks, transform_mesh, transform_points, warp_volume, RigidMoveParams, WarpVolumeParams,
};
pub use self::icp::{icp_point_to_plane, IcpParams, IcpRefineParams, IcpResult};
pub use self::linear::fit_affine;
pub use self::mask::{ChartBox, ChartMask};
pub use self::nn_grid::PointGrid;
pub use self::rigid::fit_rigid;

use crate::decl::{Declared, Field};
use crate::landmarks_io::paired_points;
use crate::{Cell, Error, Landmarks, Result, Table, Transform};
use serde::{Deserialize, Serialize};

/// Which transform family a landmark fit estimates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitMethod {
    /// Rotation + translation (Procrustes, §5.3.2.3).
    Rigid,
    /// Rotation + translation + one uniform scale (Umeyama).
    Similarity,
    /// Full 12-parameter affine (least squares by SVD, §5.3.2.2).
    Affine,
}

/// Parameters of a landmark-based fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FitParams {
    /// Transform family. Default `Rigid`.
    pub method: FitMethod,
    /// Landmark names to pair; empty = every name in both sets (source order). Default empty.
    pub names: Vec<String>,
    /// Smallest accepted ratio of the least to the largest singular value of the centred source
    /// points (unitless): below it the set counts as coplanar (affine) or collinear (rigid).
    /// Default 1e-3, valid (0, 1).
    pub min_spread_ratio: f64,
}

impl Default for FitParams {
    fn default() -> Self {
        Self { method: FitMethod::Rigid, names: vec![], min_spread_ratio: 1e-3 }
    }
}

impl Declared for FitParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::choice("method", &["rigid", "similarity", "affine"], "transform family"),
            Field::strs("names", "landmarks to pair (empty = every name in both)"),
            Field::float(
                "min_spread_ratio",
                0.0,
                1.0,
                "",
                "reject nearly collinear/coplanar sets below this singular-value ratio",
            ),
        ]
    }
}

impl FitParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !(self.min_spread_ratio > 0.0 && self.min_spread_ratio < 1.0) {
            return Err(Error::invalid(format!("min_spread_ratio must lie in (0, 1), got {}", self.min_spread_ratio)));
        }
        Ok(())
    }
}

/// A fitted transform with its per-pair residuals.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Registration {
    /// The map from source to target coordinates (mm).
    pub target_from_source: Transform,
    /// $|M u_i - u'_i|$ per landmark pair, in input order (mm).
    pub residuals_mm: Vec<f64>,
    /// Root mean square of `residuals_mm`.
    pub rms_mm: f64,
    /// Largest entry of `residuals_mm`.
    pub max_residual_mm: f64,
    /// $\sigma_3/\sigma_1$ of the centred source points (1 = isotropic spread, 0 = coplanar).
    pub spread_ratio: f64,
    /// True when Procrustes found det(VUᵀ) = −1 and applied the Kabsch reflection fix.
    pub reflection_corrected: bool,
    /// Uniform scale of the fit (1 for rigid; cube root of |det| for affine).
    pub scale: f64,
    /// Non-fatal remarks (e.g. fewer than the 7 pairs the thesis advises).
    pub warnings: Vec<String>,
}

impl Registration {
    /// Residual table with columns `landmark`, `residual_mm`; `names` label the rows
    /// (numbered when shorter than the residual list).
    pub fn residual_table(&self, names: &[String]) -> Table {
        let mut t = Table::new(&["landmark", "residual_mm"]);
        for (i, r) in self.residuals_mm.iter().enumerate() {
            let name = names.get(i).cloned().unwrap_or_else(|| format!("{i}"));
            t.push(vec![Cell::Text(name), Cell::Num(*r)]);
        }
        t
    }
}

/// Fits source landmarks onto target landmarks by name with the chosen method.
pub fn register_landmarks(source: &Landmarks, target: &Landmarks, params: &FitParams) -> Result<Registration> {
    params.validate()?;
    let pairs = paired_points(source, target, &params.names)?;
    match params.method {
        FitMethod::Affine => fit_affine(&pairs.source_mm, &pairs.target_mm, params.min_spread_ratio),
        FitMethod::Rigid => fit_rigid(&pairs.source_mm, &pairs.target_mm, false, params.min_spread_ratio),
        FitMethod::Similarity => fit_rigid(&pairs.source_mm, &pairs.target_mm, true, params.min_spread_ratio),
    }
}

/// Shared input checks: equal lengths, enough pairs, finite values.
fn check_pairs(source: &[[f64; 3]], target: &[[f64; 3]], min: usize, what: &str) -> Result<()> {
    if source.len() != target.len() {
        return Err(Error::invalid(format!(
            "{what}: {} source points but {} target points; pass corresponding pairs",
            source.len(),
            target.len()
        )));
    }
    if source.len() < min {
        return Err(Error::invalid(format!(
            "{what} needs at least {min} landmark pairs, got {}; add landmarks",
            source.len()
        )));
    }
    if source.iter().chain(target).any(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(Error::invalid(format!("{what}: a landmark position is not finite")));
    }
    Ok(())
}

/// Centroid and singular values (descending) of the centred point cloud.
fn spread(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let n = points.len() as f64;
    let mut c = [0.0; 3];
    for p in points {
        for k in 0..3 {
            c[k] += p[k] / n;
        }
    }
    let mut s = nalgebra::Matrix3::<f64>::zeros();
    for p in points {
        let d = nalgebra::Vector3::new(p[0] - c[0], p[1] - c[1], p[2] - c[2]);
        s += d * d.transpose();
    }
    let mut ev: Vec<f64> = s.symmetric_eigenvalues().iter().map(|v| v.max(0.0).sqrt()).collect();
    ev.sort_by(|a, b| b.total_cmp(a));
    (c, [ev[0], ev[1], ev[2]])
}

/// Residuals, RMS and max of a fitted transform on the pairs.
fn residuals(t: &Transform, source: &[[f64; 3]], target: &[[f64; 3]]) -> (Vec<f64>, f64, f64) {
    let r: Vec<f64> = source
        .iter()
        .zip(target)
        .map(|(s, q)| {
            let p = t.apply(*s);
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        })
        .collect();
    let rms = (r.iter().map(|v| v * v).sum::<f64>() / r.len().max(1) as f64).sqrt();
    let max = r.iter().cloned().fold(0.0, f64::max);
    (r, rms, max)
}

#[cfg(test)]
mod masked_tests;
#[cfg(test)]
pub(crate) mod test_obj;
#[cfg(test)]
mod tests;
