//! Plan-basis mode: responses to unit rigid moves of each bone region, so that any plan is a
//! weighted sum of precomputed solves (linear elasticity is linear in the prescribed motion).
//!
//! A rigid move of a region about a centre `c` prescribes `u(x) = (R − I)(x − c) + d` with
//! `d = T(c) − c` the motion of the centre. Linearised about `R = I` with the rotation vector
//! `ω = log R` (axis × angle, rad): `u ≈ d + ω × (x − c)`, the sum of six generators
//!
//! | k | generator `g_k(x)` (mm) | weight `w_k` |
//! |---|---|---|
//! | 0, 1, 2 | `e_k` (a 1 mm translation) | `d_k` (mm) |
//! | 3, 4, 5 | `s · e_{k−3} × (x − c)` (a rotation by `s` = `rotation_scale_rad`, linearised) | `ω_{k−3} / s` |
//!
//! The combination is exact for translations; for a rotation by θ its error is
//! `(R − I − [ω]×)(x − c) = (sin θ − θ) K(x − c) + (1 − cos θ) K²(x − c)` (K the unit axis's cross
//! matrix), of size `|x − c|_⊥ · √(2 − 2 cos θ − 2θ sin θ + θ²) ≤ θ²/2 · |x − c|`. The solver
//! responses to the six generators combine with the same weights; the engine reports the direct
//! solve's difference next to [`linearisation_error_mm`].

use crate::{Error, Result, Transform};
use nalgebra::{Matrix3, Rotation3, Vector3};

/// The six generator fields at `positions` (mm), in the order of the module table.
///
/// Errors: `rotation_scale_rad` not finite and > 0.
pub fn rigid_generators(
    positions: &[[f64; 3]],
    centre: [f64; 3],
    rotation_scale_rad: f64,
) -> Result<[Vec<[f64; 3]>; 6]> {
    check_scale(rotation_scale_rad)?;
    Ok(std::array::from_fn(|k| {
        positions
            .iter()
            .map(|x| {
                if k < 3 {
                    let mut e = [0.0; 3];
                    e[k] = 1.0;
                    e
                } else {
                    let mut axis = Vector3::zeros();
                    axis[k - 3] = rotation_scale_rad;
                    let r = axis.cross(&(Vector3::from(*x) - Vector3::from(centre)));
                    [r.x, r.y, r.z]
                }
            })
            .collect()
    }))
}

fn check_scale(s: f64) -> Result<()> {
    if !(s > 0.0 && s.is_finite()) {
        return Err(Error::invalid(format!("rotation_scale_rad must be finite and > 0 (e.g. 1° = 0.01745), got {s}")));
    }
    Ok(())
}

/// Weights of the generators for the rigid transform `t` about `centre`: the centre's
/// translation (mm) and the rotation vector `log R / rotation_scale_rad`.
///
/// Errors: `t` is not rigid (|RᵀR − I| > 1e-6, det R ≤ 0, or an affine last row other than
/// (0, 0, 0, 1)), is not finite, or the scale is bad.
pub fn plan_weights(t: &Transform, centre: [f64; 3], rotation_scale_rad: f64) -> Result<[f64; 6]> {
    check_scale(rotation_scale_rad)?;
    let (r, d) = rigid_parts(t, centre)?;
    let w = Rotation3::from_matrix_unchecked(r).scaled_axis() / rotation_scale_rad;
    Ok([d.x, d.y, d.z, w.x, w.y, w.z])
}

/// `(R, T(c) − c)` of a rigid transform.
fn rigid_parts(t: &Transform, centre: [f64; 3]) -> Result<(Matrix3<f64>, Vector3<f64>)> {
    let m = t.to_matrix();
    if m.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid("the transform has a non-finite entry"));
    }
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let ortho = (r.transpose() * r - Matrix3::identity()).abs().max();
    let last = (m.row(3) - nalgebra::RowVector4::new(0.0, 0.0, 0.0, 1.0)).abs().max();
    if ortho > 1e-6 || last > 1e-12 || r.determinant() <= 0.0 {
        return Err(Error::invalid(format!(
            "plan-basis weights need a rigid transform (|RᵀR − I| = {ortho:.2e}, det R = {:.4}, last-row error \
             {last:.1e}); scale or shear cannot be expressed by translations and rotations",
            r.determinant()
        )));
    }
    let c = Vector3::from(centre);
    let d = Vector3::from(t.apply(centre)) - c;
    Ok((r, d))
}

/// `Σ_k weights[k] · basis[k]`, pointwise; `basis` fields must share one length.
///
/// Errors: different counts of fields and weights, or fields of different lengths.
pub fn combine(basis: &[Vec<[f64; 3]>], weights: &[f64]) -> Result<Vec<[f64; 3]>> {
    let n = basis.first().map_or(0, Vec::len);
    let mut out = vec![[0.0; 3]; n];
    combine_into(&mut out, basis, weights)?;
    Ok(out)
}

/// Adds `Σ_k weights[k] · basis[k]` to `out` (the superposition kernel; no allocation).
///
/// Errors: as [`combine`], or `out` of a different length than the fields.
pub fn combine_into(out: &mut [[f64; 3]], basis: &[Vec<[f64; 3]>], weights: &[f64]) -> Result<()> {
    if basis.len() != weights.len() {
        return Err(Error::invalid(format!(
            "{} basis fields but {} weights; give one weight per field",
            basis.len(),
            weights.len()
        )));
    }
    if let Some((k, b)) = basis.iter().enumerate().find(|(_, b)| b.len() != out.len()) {
        return Err(Error::invalid(format!(
            "basis field {k} has {} vectors but the output has {}; all fields must cover the same nodes",
            b.len(),
            out.len()
        )));
    }
    for (b, &w) in basis.iter().zip(weights) {
        if w == 0.0 {
            continue;
        }
        for (o, g) in out.iter_mut().zip(b) {
            o[0] += w * g[0];
            o[1] += w * g[1];
            o[2] += w * g[2];
        }
    }
    Ok(())
}

/// `max_x |T x − x − Σ_k w_k g_k(x)|` (mm) over `positions`: how far the linearised rigid move
/// about `centre` is from the exact one (0 for translations; the scale of the rotation
/// generators cancels).
///
/// Errors: `t` is not rigid.
pub fn linearisation_error_mm(t: &Transform, centre: [f64; 3], positions: &[[f64; 3]]) -> Result<f64> {
    let (r, d) = rigid_parts(t, centre)?;
    let w = Rotation3::from_matrix_unchecked(r).scaled_axis();
    let c = Vector3::from(centre);
    Ok(positions
        .iter()
        .map(|x| {
            let x = Vector3::from(*x);
            let exact = Vector3::from(t.apply([x.x, x.y, x.z])) - x;
            (exact - d - w.cross(&(x - c))).norm()
        })
        .fold(0.0, f64::max))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn cloud(n: usize, seed: u64) -> Vec<[f64; 3]> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| std::array::from_fn(|_| rng.random_range(-60.0..60.0))).collect()
    }

    /// Rotation by `angle_rad` about unit `axis` through `c`, then a translation `t`.
    fn rigid(axis: [f64; 3], angle_rad: f64, c: [f64; 3], t: [f64; 3]) -> Transform {
        let r = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(Vector3::from(axis)), angle_rad);
        let c = Vector3::from(c);
        let m = nalgebra::Matrix4::new_translation(&(Vector3::from(t) + c))
            * r.to_homogeneous()
            * nalgebra::Matrix4::new_translation(&-c);
        Transform::from_matrix(&m)
    }

    fn sum_field(t: &Transform, c: [f64; 3], xs: &[[f64; 3]], scale: f64) -> Vec<[f64; 3]> {
        let g = rigid_generators(xs, c, scale).unwrap();
        combine(&g, &plan_weights(t, c, scale).unwrap()).unwrap()
    }

    #[test]
    fn a_pure_translation_is_reproduced_exactly() {
        let xs = cloud(200, 1);
        let c = [5.0, -70.0, -40.0];
        let t = Transform::translation([3.0, -1.5, 2.25]);
        let u = sum_field(&t, c, &xs, 0.01);
        for (x, ux) in xs.iter().zip(&u) {
            let e = t.apply(*x);
            for k in 0..3 {
                assert!((x[k] + ux[k] - e[k]).abs() < 1e-12);
            }
        }
        assert!(linearisation_error_mm(&t, c, &xs).unwrap() < 1e-12);
        assert_eq!(plan_weights(&t, c, 0.01).unwrap()[3..], [0.0; 3]);
    }

    #[test]
    fn a_two_degree_rotation_has_the_analytic_second_order_error() {
        let xs = cloud(500, 2);
        let c = [2.0, -75.0, -35.0];
        let axis = [0.3, -0.8, 0.52];
        let k = Vector3::from(axis).normalize();
        let theta = 2.0_f64.to_radians();
        let t = rigid(axis, theta, c, [1.0, 2.0, -0.5]);
        let w = plan_weights(&t, c, 1.0_f64.to_radians()).unwrap();
        // log map: ω = θ k, expressed in units of 1°.
        for i in 0..3 {
            assert!((w[3 + i] - 2.0 * k[i]).abs() < 1e-12, "{w:?}");
            assert!((w[i] - [1.0, 2.0, -0.5][i]).abs() < 1e-12);
        }
        let err = linearisation_error_mm(&t, c, &xs).unwrap();
        let (mut max_perp, mut max_r) = (0.0_f64, 0.0_f64);
        for x in &xs {
            let v = Vector3::from(*x) - Vector3::from(c);
            max_perp = max_perp.max((v - k * k.dot(&v)).norm());
            max_r = max_r.max(v.norm());
        }
        let exact = max_perp * (2.0 - 2.0 * theta.cos() - 2.0 * theta * theta.sin() + theta * theta).sqrt();
        eprintln!(
            "2° rotation, |x − c| ≤ {max_r:.1} mm: linearisation error {err:.5} mm, analytic {exact:.5} mm, \
             bound θ²/2·|x − c| = {:.5} mm",
            theta * theta / 2.0 * max_r
        );
        assert!((err - exact).abs() < 1e-9 * exact.max(1.0), "{err} vs {exact}");
        assert!(err <= theta * theta / 2.0 * max_r);
        assert!(err >= (1.0 - theta.cos()) * max_perp, "lower side: the error is genuinely second order");
        // The combined field matches the exact motion up to that error.
        let u = sum_field(&t, c, &xs, 0.5_f64.to_radians());
        for (x, ux) in xs.iter().zip(&u) {
            let e = t.apply(*x);
            let d = (0..3).map(|i| (x[i] + ux[i] - e[i]).powi(2)).sum::<f64>().sqrt();
            assert!(d <= err + 1e-12);
        }
    }

    #[test]
    fn weights_of_a_composed_transform_are_the_sum_to_first_order() {
        // Genioplasty relative to the mandible: T_chin = T_mandible ∘ T_own.
        let c = [0.0, -80.0, -50.0];
        let xs = cloud(50, 3);
        let mut prev = None;
        for eps in [0.1, 0.05, 0.025] {
            let mand = rigid(
                [0.1, 1.0, 0.2],
                3.0_f64.to_radians() * eps * 10.0,
                [0.0, -20.0, -30.0],
                [2.0 * eps, 5.0 * eps, 0.0],
            );
            let own = rigid([1.0, 0.0, 0.1], 2.0_f64.to_radians() * eps * 10.0, c, [0.0, -3.0 * eps, 1.0 * eps]);
            let chin = mand.compose(&own);
            let s = 1.0_f64.to_radians();
            let (wc, wm, wo) = (
                plan_weights(&chin, c, s).unwrap(),
                plan_weights(&mand, c, s).unwrap(),
                plan_weights(&own, c, s).unwrap(),
            );
            let diff = (0..6).map(|k| (wc[k] - wm[k] - wo[k]).abs()).fold(0.0, f64::max);
            let size = (0..6).map(|k| wc[k].abs()).fold(0.0, f64::max);
            eprintln!("ε = {eps}: |w(chin) − w(mandible) − w(own)| = {diff:.2e} of |w| = {size:.2}");
            assert!(diff < 0.1 * size);
            if let Some(p) = prev {
                let ratio: f64 = p / diff;
                assert!((3.5..4.5).contains(&ratio), "second order: halving ε divides the defect by {ratio}");
            }
            prev = Some(diff);
            assert!(linearisation_error_mm(&chin, c, &xs).unwrap() > 0.0);
        }
    }

    #[test]
    fn bad_inputs_are_rejected() {
        let xs = cloud(3, 4);
        assert!(rigid_generators(&xs, [0.0; 3], 0.0).is_err());
        assert!(plan_weights(&Transform::identity(), [0.0; 3], f64::NAN).is_err());
        let mut scaled = Transform::identity();
        scaled.matrix[0][0] = 1.1;
        let e = plan_weights(&scaled, [0.0; 3], 0.01).unwrap_err().to_string();
        assert!(e.contains("rigid"), "{e}");
        let g = rigid_generators(&xs, [0.0; 3], 0.01).unwrap();
        assert!(combine(&g, &[1.0; 5]).unwrap_err().to_string().contains("one weight per field"));
        let mut uneven = g.to_vec();
        uneven[2].pop();
        assert!(combine(&uneven, &[1.0; 6]).is_err());
        let mut out = vec![[1.0; 3]; 3];
        combine_into(&mut out, &g, &[0.0, 0.0, 2.0, 0.0, 0.0, 0.0]).unwrap();
        assert_eq!(out[1], [1.0, 1.0, 3.0]);
    }
}
