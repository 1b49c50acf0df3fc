//! P6: the linear 6-node prism (eq. 4.34) and its isoparametric geometry map.
//!
//! In mesh order (see [`super::prism_mesh`]) with `λ = (r, s, t = 1 − r − s)`:
//! `N_i = λ_i (1 − ζ)` (bottom, i = 0..3), `N_{3+i} = λ_i ζ` (top). With the thesis's `q = 1 − ζ`
//! this is `P6 = [r q, s q, t q, r(1 − q), s(1 − q), t(1 − q)]` reordered bottom-first.

use nalgebra::{Matrix3, Vector3};

use super::quadrature::PrismRule;
use crate::{Error, Result};

/// P6 values at `(r, s, t, ζ)`.
pub fn p6_values(p: [f64; 4]) -> [f64; 6] {
    let [r, s, t, z] = p;
    [r * (1.0 - z), s * (1.0 - z), t * (1.0 - z), r * z, s * z, t * z]
}

/// P6 derivatives with respect to the independent reference coordinates `(r, s, ζ)`
/// (`t = 1 − r − s`), indexed `[node][direction]`.
pub fn p6_reference_gradients(p: [f64; 4]) -> [[f64; 3]; 6] {
    let [r, s, t, z] = p;
    let dl = [[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]];
    let l = [r, s, t];
    let mut g = [[0.0; 3]; 6];
    for i in 0..3 {
        g[i] = [dl[i][0] * (1.0 - z), dl[i][1] * (1.0 - z), -l[i]];
        g[3 + i] = [dl[i][0] * z, dl[i][1] * z, l[i]];
    }
    g
}

/// Physical gradients and `|det J|·w` of P6 at every quadrature point of a prism.
#[derive(Clone, Debug, PartialEq)]
pub struct PrismValues {
    /// `∂N_a/∂(x, y, z)` per quadrature point, `[q][a][direction]`.
    pub gradients: Vec<[[f64; 3]; 6]>,
    /// P6 values per quadrature point.
    pub values: Vec<[f64; 6]>,
    /// `|det J| · w` per quadrature point (mm³).
    pub jxw: Vec<f64>,
}

impl PrismValues {
    /// Evaluates the isoparametric map of the prism `x` (mm) at the points of `rule`.
    ///
    /// Fails if `det J` vanishes or changes sign inside the prism (inverted or degenerate).
    pub fn new(x: &[[f64; 3]; 6], rule: &PrismRule) -> Result<Self> {
        let mut gradients = Vec::with_capacity(rule.points.len());
        let mut values = Vec::with_capacity(rule.points.len());
        let mut jxw = Vec::with_capacity(rule.points.len());
        let scale = (0..6)
            .flat_map(|a| (0..6).map(move |b| (a, b)))
            .map(|(a, b)| {
                let d = Vector3::from(x[a]) - Vector3::from(x[b]);
                d.norm()
            })
            .fold(0.0_f64, f64::max);
        let mut sign = 0.0;
        for (p, w) in rule.points.iter().zip(&rule.weights) {
            let dref = p6_reference_gradients(*p);
            // J_ij = ∂x_i/∂ξ_j.
            let mut j = Matrix3::<f64>::zeros();
            for a in 0..6 {
                for i in 0..3 {
                    for k in 0..3 {
                        j[(i, k)] += x[a][i] * dref[a][k];
                    }
                }
            }
            let det = j.determinant();
            if !(det.abs() > 1e-12 * scale * scale * scale) || (sign != 0.0 && det * sign <= 0.0) {
                return Err(Error::invalid(format!(
                    "prism with nodes {x:?} is degenerate or inverted (det J = {det:e}); \
                     check that top nodes lie above their bottom nodes"
                )));
            }
            sign = det.signum();
            let jinv_t = j.try_inverse().ok_or_else(|| Error::Numerical("singular prism Jacobian".into()))?.transpose();
            let g: [[f64; 3]; 6] = std::array::from_fn(|a| {
                let v = jinv_t * Vector3::from(dref[a]);
                [v[0], v[1], v[2]]
            });
            gradients.push(g);
            values.push(p6_values(*p));
            jxw.push(det.abs() * w);
        }
        Ok(Self { gradients, values, jxw })
    }

    /// Volume of the prism (mm³).
    pub fn volume(&self) -> f64 {
        self.jxw.iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p6_is_a_partition_of_unity_and_interpolates_its_nodes() {
        let corners = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0, 1.0],
            [0.0, 0.0, 1.0, 1.0],
        ];
        for (k, c) in corners.iter().enumerate() {
            let v = p6_values(*c);
            for (a, x) in v.iter().enumerate() {
                assert_eq!(*x, f64::from(u8::from(a == k)));
            }
        }
        let p = [0.2, 0.3, 0.5, 0.7];
        assert!((p6_values(p).iter().sum::<f64>() - 1.0).abs() < 1e-15);
        let g = p6_reference_gradients(p);
        for d in 0..3 {
            assert!(g.iter().map(|ga| ga[d]).sum::<f64>().abs() < 1e-15);
        }
    }

    #[test]
    fn p6_bottom_face_trace_is_the_linear_triangle() {
        // C⁰ at prism bottoms: at ζ = 0 only the bottom nodes contribute, linearly (N3).
        let p = [0.2, 0.3, 0.5, 0.0];
        let v = p6_values(p);
        assert_eq!(&v[..3], &[0.2, 0.3, 0.5]);
        assert!(v[3..].iter().all(|x| *x == 0.0));
    }

    #[test]
    fn prism_volume_and_gradients_are_exact_for_a_sheared_prism() {
        let x = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.2, 3.0], [2.5, 0.2, 3.0], [0.5, 1.2, 3.0]];
        let rule = PrismRule::new(2, 2).unwrap();
        let pv = PrismValues::new(&x, &rule).unwrap();
        assert!((pv.volume() - 3.0).abs() < 1e-13);
        // Gradients reproduce ∇x = I (linear completeness).
        for g in &pv.gradients {
            for i in 0..3 {
                for d in 0..3 {
                    let s: f64 = (0..6).map(|a| x[a][i] * g[a][d]).sum();
                    assert!((s - f64::from(u8::from(i == d))).abs() < 1e-13);
                }
            }
        }
        let mut flat = x;
        for p in &mut flat[3..] {
            p[2] = 0.0;
        }
        assert!(PrismValues::new(&flat, &rule).is_err());
    }
}
