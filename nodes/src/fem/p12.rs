//! P12: C¹ top (skin) / C⁰ bottom (skull) prism displacement functions (eq. 4.35) and the
//! P12 (displacement) + P6 (pressure) mixed element matrices (eqs. 4.36–4.56).
//!
//! Per displacement component, in mesh order (ζ = 0 bottom, ζ = 1 top; thesis `q = 1 − ζ`):
//!
//! ```text
//! local j = 3k + d (k = 0..3 top node, d = 0 value, 1 ∂/∂u, 2 ∂/∂v):  φ_j = ζ · N9*_j(r, s, t)
//! local j = 9 + k  (bottom node k, value):                              φ_j = (1 − ζ) · λ_k
//! element DOF order: [U_x (12), U_y (12), U_z (12), p (6, P6 nodes in mesh order)]   (42)
//! ```
//!
//! `N9*` lives on the top face's `(u, v)` parameter triangle (counter-clockwise), so `∂/∂u, ∂/∂v`
//! are derivatives along the skin chart. The geometry is mapped **isoparametrically** with P12
//! (§16.3): top nodes carry their position and the tangents `∂x/∂u`, `∂x/∂v`, bottom nodes their
//! position. Hence every linear field `A x + c` (rigid motions included) lies exactly in the
//! discrete space, which the patch and rigid-mode tests check.

use nalgebra::{Matrix3, Vector3};

use super::barycentric::ParamTriangle;
use super::p6::p6_values;
use super::quadrature::{IntervalRule, TriangleRule};
use super::triangle_shape::N9Star;
use crate::{Error, Result};

/// Geometry of one P12 prism.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct P12Geometry {
    /// Positions (mm) in mesh order (0..3 bottom, 3..6 top).
    pub nodes_mm: [[f64; 3]; 6],
    /// `(u, v)` of the top nodes 3, 4, 5 (counter-clockwise).
    pub top_uv: [[f64; 2]; 3],
    /// `[∂x/∂u, ∂x/∂v]` (mm per parameter unit) at the top nodes 3, 4, 5.
    pub top_tangents_mm: [[[f64; 3]; 2]; 3],
}

/// The 12 P12 functions and their `(r, s, ζ)` derivatives at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct P12Point {
    /// Values `φ_j`.
    pub values: [f64; 12],
    /// `∂φ_j/∂(r, s, ζ)` with `t = 1 − r − s`.
    pub reference_gradients: [[f64; 3]; 12],
}

/// Evaluates P12 at `(r, s, t, ζ)` for a precomputed top-face N9* set.
pub fn p12_point(top: &N9Star, p: [f64; 4]) -> P12Point {
    let [r, s, t, z] = p;
    let n = top.eval([r, s, t]);
    let tri = top.triangle.vertices;
    // (u, v) = P_2 + r (P_0 − P_2) + s (P_1 − P_2).
    let dr = [tri[0][0] - tri[2][0], tri[0][1] - tri[2][1]];
    let ds = [tri[1][0] - tri[2][0], tri[1][1] - tri[2][1]];
    let mut values = [0.0; 12];
    let mut reference_gradients = [[0.0; 3]; 12];
    for j in 0..9 {
        values[j] = z * n[j].v;
        reference_gradients[j] = [z * n[j].directional(dr), z * n[j].directional(ds), n[j].v];
    }
    let l = [r, s, t];
    let dl = [[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]];
    for k in 0..3 {
        values[9 + k] = (1.0 - z) * l[k];
        reference_gradients[9 + k] = [(1.0 - z) * dl[k][0], (1.0 - z) * dl[k][1], -l[k]];
    }
    P12Point { values, reference_gradients }
}

/// Per-component geometry coefficients in P12 order (see module docs).
fn geometry_coefficients(g: &P12Geometry) -> [[f64; 3]; 12] {
    let mut c = [[0.0; 3]; 12];
    for k in 0..3 {
        c[3 * k] = g.nodes_mm[3 + k];
        c[3 * k + 1] = g.top_tangents_mm[k][0];
        c[3 * k + 2] = g.top_tangents_mm[k][1];
        c[9 + k] = g.nodes_mm[k];
    }
    c
}

/// Physical gradients of P12, P6 values and `|det J| w` at the quadrature points of a prism.
#[derive(Clone, Debug, PartialEq)]
pub struct P12Values {
    /// `∂φ_j/∂(x, y, z)` per point.
    pub gradients: Vec<[[f64; 3]; 12]>,
    /// P12 values per point.
    pub values: Vec<[f64; 12]>,
    /// P6 values per point (pressure interpolation).
    pub pressure_values: Vec<[f64; 6]>,
    /// `|det J| · w` (mm³).
    pub jxw: Vec<f64>,
}

impl P12Values {
    /// Tabulates a prism on the tensor rule `triangle × thickness` (triangle rule in barycentrics,
    /// weights summing to 1/2; interval rule on `[0, 1]`).
    pub fn new(g: &P12Geometry, triangle: &TriangleRule, thickness: &IntervalRule) -> Result<Self> {
        let top = N9Star::new(
            ParamTriangle::new(g.top_uv).map_err(|e| Error::invalid(format!("top face (u, v) triangle: {e}")))?,
        );
        let coef = geometry_coefficients(g);
        let scale = g
            .nodes_mm
            .iter()
            .flat_map(|a| g.nodes_mm.iter().map(move |b| (Vector3::from(*a) - Vector3::from(*b)).norm()))
            .fold(0.0_f64, f64::max);
        let mut out = Self { gradients: Vec::new(), values: Vec::new(), pressure_values: Vec::new(), jxw: Vec::new() };
        let mut sign = 0.0;
        for (tp, tw) in triangle.points.iter().zip(&triangle.weights) {
            for (z, zw) in thickness.points.iter().zip(&thickness.weights) {
                let p = [tp[0], tp[1], tp[2], *z];
                let pt = p12_point(&top, p);
                let mut j = Matrix3::<f64>::zeros();
                for (c, dg) in coef.iter().zip(&pt.reference_gradients) {
                    for i in 0..3 {
                        for k in 0..3 {
                            j[(i, k)] += c[i] * dg[k];
                        }
                    }
                }
                let det = j.determinant();
                if !(det.abs() > 1e-12 * scale.powi(3)) || (sign != 0.0 && det * sign <= 0.0) {
                    return Err(Error::invalid(format!(
                        "P12 prism {:?} is degenerate or inverted (det J = {det:e}); check node order and skin tangents",
                        g.nodes_mm
                    )));
                }
                sign = det.signum();
                let jit = j.try_inverse().ok_or_else(|| Error::Numerical("singular P12 Jacobian".into()))?.transpose();
                out.gradients.push(std::array::from_fn(|a| {
                    let v = jit * Vector3::from(pt.reference_gradients[a]);
                    [v[0], v[1], v[2]]
                }));
                out.values.push(pt.values);
                out.pressure_values.push(p6_values(p));
                out.jxw.push(det.abs() * tw * zw);
            }
        }
        Ok(out)
    }

    /// Prism volume (mm³).
    pub fn volume(&self) -> f64 {
        self.jxw.iter().sum()
    }
}

/// P12 element matrix: 36×36 displacement-only (`mixed = false`, needs ν < 0.5) or 42×42 mixed
/// u–p with P6 pressure (eq. 4.54); row-major; moduli in MPa.
pub fn p12_element_matrix(
    pv: &P12Values,
    lame_lambda_mpa: f64,
    shear_mpa: f64,
    inverse_bulk_per_mpa: f64,
    mixed: bool,
) -> Vec<f64> {
    let n = if mixed { 42 } else { 36 };
    let lambda = if mixed { -2.0 * shear_mpa / 3.0 } else { lame_lambda_mpa };
    let mut k = vec![0.0; n * n];
    for q in 0..pv.jxw.len() {
        let (g, w) = (&pv.gradients[q], pv.jxw[q]);
        for a in 0..12 {
            for b in 0..12 {
                let dot = g[a][0] * g[b][0] + g[a][1] * g[b][1] + g[a][2] * g[b][2];
                for i in 0..3 {
                    for j in 0..3 {
                        let mut v = lambda * g[a][i] * g[b][j] + shear_mpa * g[a][j] * g[b][i];
                        if i == j {
                            v += shear_mpa * dot;
                        }
                        k[(12 * i + a) * n + 12 * j + b] += w * v;
                    }
                }
            }
        }
        if mixed {
            let h = &pv.pressure_values[q];
            for a in 0..12 {
                for i in 0..3 {
                    for (pi, hp) in h.iter().enumerate() {
                        let v = -w * g[a][i] * hp;
                        k[(12 * i + a) * n + 36 + pi] += v;
                        k[(36 + pi) * n + 12 * i + a] += v;
                    }
                }
            }
            for (pi, hp) in h.iter().enumerate() {
                for (pj, hq) in h.iter().enumerate() {
                    k[(36 + pi) * n + 36 + pj] -= w * inverse_bulk_per_mpa * hp * hq;
                }
            }
        }
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry() -> P12Geometry {
        // A prism under a curved skin patch z = 2 + 0.1 x² + 0.05 y (chart u = x, v = y).
        let top_uv = [[0.0, 0.0], [1.2, 0.1], [0.3, 1.0]];
        let h = |u: f64, v: f64| 2.0 + 0.1 * u * u + 0.05 * v;
        let top: [[f64; 3]; 3] = top_uv.map(|[u, v]| [u, v, h(u, v)]);
        let tangents = top_uv.map(|[u, _]| [[1.0, 0.0, 0.2 * u], [0.0, 1.0, 0.05]]);
        P12Geometry {
            nodes_mm: [[0.1, 0.0, 0.0], [1.1, 0.2, 0.1], [0.2, 0.9, -0.1], top[0], top[1], top[2]],
            top_uv,
            top_tangents_mm: tangents,
        }
    }

    #[test]
    fn p12_is_a_partition_of_unity_interpolates_its_dofs_and_is_linear_at_the_bottom() {
        let g = geometry();
        let top = N9Star::new(ParamTriangle::new(g.top_uv).unwrap());
        let p = p12_point(&top, [0.2, 0.3, 0.5, 0.4]);
        let unity = p.values[0] + p.values[3] + p.values[6] + p.values[9] + p.values[10] + p.values[11];
        assert!((unity - 1.0).abs() < 1e-14);
        // Bottom face (ζ = 0): only the linear bottom functions, equal to (r, s, t): C⁰ with P6 neighbours.
        let b = p12_point(&top, [0.2, 0.3, 0.5, 0.0]);
        assert!(b.values[..9].iter().all(|v| v.abs() < 1e-15));
        assert_eq!(&b.values[9..], &[0.2, 0.3, 0.5]);
        // Top vertices: value DOF k is 1 at top node k; bottom corners: bottom DOFs.
        for k in 0..3 {
            let mut rst = [0.0; 3];
            rst[k] = 1.0;
            let t = p12_point(&top, [rst[0], rst[1], rst[2], 1.0]);
            for j in 0..12 {
                assert!((t.values[j] - f64::from(u8::from(j == 3 * k))).abs() < 1e-12);
            }
            let bt = p12_point(&top, [rst[0], rst[1], rst[2], 0.0]);
            for j in 0..12 {
                assert!((bt.values[j] - f64::from(u8::from(j == 9 + k))).abs() < 1e-12);
            }
        }
    }

    fn rules() -> (TriangleRule, IntervalRule) {
        (TriangleRule::vertex_collapsed(4).unwrap(), IntervalRule::gauss_legendre(3).unwrap())
    }

    /// Element DOF vector of the linear field `u = A x + c` (values and chart derivatives).
    fn linear_dofs(g: &P12Geometry, a: &[[f64; 3]; 3], c: [f64; 3]) -> Vec<f64> {
        let coef = geometry_coefficients(g);
        let mut u = vec![0.0; 36];
        for i in 0..3 {
            for (j, x) in coef.iter().enumerate() {
                let is_value = j >= 9 || j % 3 == 0;
                let ax: f64 = (0..3).map(|m| a[i][m] * x[m]).sum();
                u[12 * i + j] = ax + if is_value { c[i] } else { 0.0 };
            }
        }
        u
    }

    #[test]
    fn p12_element_has_six_rigid_modes_and_mixed_inertia_thirty_six_zero_six() {
        let g = geometry();
        let (tr, th) = rules();
        let pv = P12Values::new(&g, &tr, &th).unwrap();
        let k = p12_element_matrix(&pv, 1.0, 0.5, 0.2, false);
        let m = nalgebra::DMatrix::from_row_slice(36, 36, &k);
        assert!((&m - m.transpose()).abs().max() < 1e-12 * m.abs().max());
        let e = m.clone().symmetric_eigen().eigenvalues;
        let tol = 1e-9 * e.max();
        assert_eq!(e.iter().filter(|v| v.abs() < tol).count(), 6, "{e}");
        assert!(e.iter().all(|v| *v > -tol));
        // Rigid rotation about z and a translation: zero force.
        for (a, c) in [([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0; 3]], [0.0; 3]), ([[0.0; 3]; 3], [1.0, 2.0, 3.0])] {
            let u = nalgebra::DVector::from_vec(linear_dofs(&g, &a, c));
            assert!((&m * &u).norm() < 1e-10 * m.abs().max() * u.norm());
        }
        for ikappa in [0.2, 0.0] {
            let k = p12_element_matrix(&pv, 0.0, 0.5, ikappa, true);
            let m = nalgebra::DMatrix::from_row_slice(42, 42, &k);
            let e = m.symmetric_eigen().eigenvalues;
            let tol = 1e-9 * e.abs().max();
            let neg = e.iter().filter(|v| **v < -tol).count();
            let zero = e.iter().filter(|v| v.abs() <= tol).count();
            assert_eq!((neg, zero), (6, 6), "1/κ={ikappa}: {e}");
        }
    }

    #[test]
    fn p12_strain_of_a_linear_field_is_constant_and_exact() {
        let g = geometry();
        let (tr, th) = rules();
        let pv = P12Values::new(&g, &tr, &th).unwrap();
        let a = [[0.01, 0.02, -0.03], [0.005, -0.01, 0.0], [0.02, 0.01, 0.015]];
        let u = linear_dofs(&g, &a, [0.1, 0.2, 0.3]);
        for grad in &pv.gradients {
            for i in 0..3 {
                for m in 0..3 {
                    let du: f64 = (0..12).map(|j| u[12 * i + j] * grad[j][m]).sum();
                    assert!((du - a[i][m]).abs() < 1e-12, "∂u_{i}/∂x_{m} = {du}");
                }
            }
        }
    }
}
