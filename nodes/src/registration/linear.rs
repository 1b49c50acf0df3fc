//! Linear (affine) least-squares registration by SVD (thesis §5.3.2.2, eq. 5.1–5.8).

use super::{check_pairs, residuals, spread, Registration};
use crate::{Error, Result, Transform};
use nalgebra::{DMatrix, Matrix4};

/// Least-squares affine `M` with $[u'_i; 1] \approx M [u_i; 1]$.
///
/// Builds $U = [x_i\ y_i\ z_i\ 1]$ (n×4, coordinates centred on the source centroid for
/// conditioning, which leaves the least-squares solution unchanged) and solves the three systems
/// $U m_k \approx u'_k$ with the SVD pseudo-inverse $m = V S^{-1} O^T u'$ (eq. 5.8), never with the
/// normal equations. Needs ≥ 4 pairs that are not coplanar (spread ratio ≥ `min_spread_ratio`);
/// fewer than 7 pairs gives a warning (the thesis's practical minimum).
pub fn fit_affine(source_mm: &[[f64; 3]], target_mm: &[[f64; 3]], min_spread_ratio: f64) -> Result<Registration> {
    check_pairs(source_mm, target_mm, 4, "affine registration")?;
    let (c, sv) = spread(source_mm);
    let ratio = if sv[0] > 0.0 { sv[2] / sv[0] } else { 0.0 };
    if ratio < min_spread_ratio {
        let shape =
            if sv[0] == 0.0 || sv[1] / sv[0] < min_spread_ratio { "collinear or coincident" } else { "coplanar" };
        return Err(Error::invalid(format!(
            "affine registration: the {} source landmarks are {shape} (spread ratio {ratio:.2e} < {min_spread_ratio:.1e}), \
             so the 4×4 matrix is not determined; add landmarks off that plane (e.g. ears, back of head)",
            source_mm.len()
        )));
    }
    let n = source_mm.len();
    let u = DMatrix::from_fn(n, 4, |i, j| if j < 3 { source_mm[i][j] - c[j] } else { 1.0 });
    let rhs = DMatrix::from_fn(n, 3, |i, k| target_mm[i][k]);
    let svd = u.svd(true, true);
    let smax = svd.singular_values.max();
    let m = svd.solve(&rhs, smax * 1e-12).map_err(|e| Error::Numerical(format!("affine SVD solve failed: {e}")))?;
    // Columns of `m` are m_k (4 entries: linear part on centred coords, then offset).
    let mut mat = Matrix4::<f64>::identity();
    for k in 0..3 {
        let mut off = m[(3, k)];
        for j in 0..3 {
            mat[(k, j)] = m[(j, k)];
            off -= m[(j, k)] * c[j];
        }
        mat[(k, 3)] = off;
    }
    if mat.iter().any(|v| !v.is_finite()) {
        return Err(Error::Numerical("affine fit produced non-finite entries".into()));
    }
    let t = Transform::from_matrix(&mat);
    let (r, rms, max) = residuals(&t, source_mm, target_mm);
    let det = mat.fixed_view::<3, 3>(0, 0).determinant();
    let mut warnings = vec![];
    if n < 7 {
        warnings.push(format!("only {n} landmark pairs; the thesis advises at least 7 for the affine fit"));
    }
    if det <= 0.0 {
        warnings.push(format!("the affine map reverses orientation (det = {det:.3e})"));
    }
    Ok(Registration {
        target_from_source: t,
        residuals_mm: r,
        rms_mm: rms,
        max_residual_mm: max,
        spread_ratio: ratio,
        reflection_corrected: false,
        scale: det.abs().cbrt(),
        warnings,
    })
}
