//! Procrustes / Kabsch rigid (or similarity) registration (thesis §5.3.2.3, eq. 5.9–5.12).

use super::{check_pairs, residuals, spread, Registration};
use crate::{Error, Result, Transform};
use nalgebra::{Matrix3, Matrix4, Vector3};

/// Best rotation + translation (+ uniform scale when `allow_scale`) mapping source onto target.
///
/// Centroids $\bar u, \bar u'$; $A B^T = \sum_i a_i b_i^T = U S V^T$; $R = V\,\mathrm{diag}(1,1,d)\,U^T$
/// with $d = \operatorname{sign}\det(V U^T)$ (the Kabsch reflection fix, flagged in
/// [`Registration::reflection_corrected`]); scale (Umeyama) $s = (\sigma_1+\sigma_2+d\sigma_3)/\sum|a_i|^2$;
/// $t = \bar u' - s R \bar u$. Needs ≥ 3 pairs that are not collinear.
pub fn fit_rigid(
    source_mm: &[[f64; 3]],
    target_mm: &[[f64; 3]],
    allow_scale: bool,
    min_spread_ratio: f64,
) -> Result<Registration> {
    check_pairs(source_mm, target_mm, 3, "rigid registration")?;
    let (cs, sv) = spread(source_mm);
    let (ct, _) = spread(target_mm);
    let ratio2 = if sv[0] > 0.0 { sv[1] / sv[0] } else { 0.0 };
    if ratio2 < min_spread_ratio {
        return Err(Error::invalid(format!(
            "rigid registration: the {} source landmarks are collinear or coincident (σ2/σ1 = {ratio2:.2e}), \
             so the rotation about their line is undetermined; add a landmark off that line",
            source_mm.len()
        )));
    }
    let mut h = Matrix3::<f64>::zeros();
    let mut ss = 0.0;
    for (s, q) in source_mm.iter().zip(target_mm) {
        let a = Vector3::new(s[0] - cs[0], s[1] - cs[1], s[2] - cs[2]);
        let b = Vector3::new(q[0] - ct[0], q[1] - ct[1], q[2] - ct[2]);
        h += a * b.transpose();
        ss += a.norm_squared();
    }
    let svd = h.svd(true, true);
    let (u, v_t) = (
        svd.u.ok_or_else(|| Error::Numerical("Procrustes SVD gave no U".into()))?,
        svd.v_t.ok_or_else(|| Error::Numerical("Procrustes SVD gave no V".into()))?,
    );
    let v = v_t.transpose();
    let d = if (v * u.transpose()).determinant() < 0.0 { -1.0 } else { 1.0 };
    let rot = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let sigma = svd.singular_values;
    let scale = if allow_scale { (sigma[0] + sigma[1] + d * sigma[2]) / ss } else { 1.0 };
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::Numerical(format!("similarity fit gave scale {scale}")));
    }
    let t = Vector3::from(ct) - scale * rot * Vector3::from(cs);
    let mut m = Matrix4::<f64>::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&(scale * rot));
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&t);
    let tf = Transform::from_matrix(&m);
    let (r, rms, max) = residuals(&tf, source_mm, target_mm);
    let mut warnings = vec![];
    if d < 0.0 {
        warnings.push("det(VUᵀ) = −1: the landmark sets look mirrored; returned the best proper rotation".into());
    }
    Ok(Registration {
        target_from_source: tf,
        residuals_mm: r,
        rms_mm: rms,
        max_residual_mm: max,
        spread_ratio: if sv[0] > 0.0 { sv[2] / sv[0] } else { 0.0 },
        reflection_corrected: d < 0.0,
        scale,
        warnings,
    })
}
