//! The elastic curve of thesis ch. 3: `β ω'''' − α ω'' = f` on `(0, 1)`, clamped ends
//! (eqs. 3.1–3.2), discretised with cubic Hermite elements (eqs. 3.36–3.49), plus the global Ritz
//! solution with Bernstein trial functions `B_2^8 … B_6^8` (eqs. 3.28–3.32) for comparison.
//!
//! Global DOF order: `(ω_0, ω'_0, ω_1, ω'_1, …)`, i.e. DOF `2k` is the value and `2k + 1` the slope
//! at node `k`.

use serde::{Deserialize, Serialize};

use super::quadrature::IntervalRule;
use super::sparse::{assemble, DirichletSystem, ElementMatrix, Factorization, FactorizationKind};
use crate::{Error, Result};

/// Parameters of [`solve_elastic_curve`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ElasticCurveParams {
    /// Number of uniform elements. Default 16, range 1..=100000.
    pub n_elements: usize,
    /// Stretching penalty α (≥ 0). Default 1.
    pub alpha: f64,
    /// Bending penalty β (> 0). Default 1.
    pub beta: f64,
}

impl Default for ElasticCurveParams {
    fn default() -> Self {
        Self { n_elements: 16, alpha: 1.0, beta: 1.0 }
    }
}

impl ElasticCurveParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !(1..=100_000).contains(&self.n_elements) {
            return Err(Error::invalid(format!("n_elements {} must be in 1..=100000", self.n_elements)));
        }
        if !(self.alpha >= 0.0 && self.alpha.is_finite()) {
            return Err(Error::invalid(format!("alpha {} must be finite and ≥ 0", self.alpha)));
        }
        if !(self.beta > 0.0 && self.beta.is_finite()) {
            return Err(Error::invalid(format!("beta {} must be finite and > 0", self.beta)));
        }
        Ok(())
    }
}

/// Hermite basis on `ξ ∈ [0, 1]` for an element of length `h`: values, first and second
/// derivatives with respect to `u` (eq. 3.36).
pub fn hermite_basis(xi: f64, h: f64) -> [[f64; 4]; 3] {
    let (x2, x3) = (xi * xi, xi * xi * xi);
    [
        [1.0 - 3.0 * x2 + 2.0 * x3, h * (xi - 2.0 * x2 + x3), 3.0 * x2 - 2.0 * x3, h * (x3 - x2)],
        [(-6.0 * xi + 6.0 * x2) / h, 1.0 - 4.0 * xi + 3.0 * x2, (6.0 * xi - 6.0 * x2) / h, 3.0 * x2 - 2.0 * xi],
        [(-6.0 + 12.0 * xi) / (h * h), (-4.0 + 6.0 * xi) / h, (6.0 - 12.0 * xi) / (h * h), (6.0 * xi - 2.0) / h],
    ]
}

/// Element stiffness (eq. 3.44), DOF order `(ω_m, ω'_m, ω_{m+1}, ω'_{m+1})`.
pub fn hermite_element_stiffness(h: f64, alpha: f64, beta: f64) -> [[f64; 4]; 4] {
    let a = alpha / (30.0 * h);
    let b = beta / (h * h * h);
    let s = [
        [36.0, 3.0 * h, -36.0, 3.0 * h],
        [3.0 * h, 4.0 * h * h, -3.0 * h, -h * h],
        [-36.0, -3.0 * h, 36.0, -3.0 * h],
        [3.0 * h, -h * h, -3.0 * h, 4.0 * h * h],
    ];
    let bb = [
        [12.0, 6.0 * h, -12.0, 6.0 * h],
        [6.0 * h, 4.0 * h * h, -6.0 * h, 2.0 * h * h],
        [-12.0, -6.0 * h, 12.0, -6.0 * h],
        [6.0 * h, 2.0 * h * h, -6.0 * h, 4.0 * h * h],
    ];
    std::array::from_fn(|i| std::array::from_fn(|j| a * s[i][j] + b * bb[i][j]))
}

/// Element load for `f` linear between the end samples `f0`, `f1` (eq. 3.46).
pub fn hermite_element_load(h: f64, f0: f64, f1: f64) -> [f64; 4] {
    let k = h / 60.0;
    [
        k * (21.0 * f0 + 9.0 * f1),
        k * h * (3.0 * f0 + 2.0 * f1),
        k * (9.0 * f0 + 21.0 * f1),
        -k * h * (2.0 * f0 + 3.0 * f1),
    ]
}

/// Nodal values and slopes of a Hermite FE solution on a uniform mesh of `[0, 1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ElasticCurveSolution {
    /// `ω` at the nodes `k / n_elements`.
    pub values: Vec<f64>,
    /// `ω'` at the nodes.
    pub slopes: Vec<f64>,
}

impl ElasticCurveSolution {
    /// Evaluates the C¹ piecewise-cubic interpolant at `u ∈ [0, 1]`.
    pub fn evaluate(&self, u: f64) -> f64 {
        let n = self.values.len() - 1;
        let h = 1.0 / n as f64;
        let m = ((u / h).floor() as usize).min(n - 1);
        let xi = (u - m as f64 * h) / h;
        let phi = hermite_basis(xi, h)[0];
        phi[0] * self.values[m] + phi[1] * self.slopes[m] + phi[2] * self.values[m + 1] + phi[3] * self.slopes[m + 1]
    }
}

/// Solves the clamped elastic curve with the linear load approximation (eq. 3.45).
pub fn solve_elastic_curve(params: &ElasticCurveParams, f: impl Fn(f64) -> f64) -> Result<ElasticCurveSolution> {
    params.validate()?;
    let n = params.n_elements;
    let h = 1.0 / n as f64;
    let ke = hermite_element_stiffness(h, params.alpha, params.beta);
    let n_dofs = 2 * (n + 1);
    let mut elements = Vec::with_capacity(n);
    let mut load = vec![0.0; n_dofs];
    for m in 0..n {
        let dofs: Vec<usize> = (2 * m..2 * m + 4).collect();
        let fe = hermite_element_load(h, f(m as f64 * h), f((m + 1) as f64 * h));
        for (d, v) in dofs.iter().zip(fe) {
            load[*d] += v;
        }
        elements.push(ElementMatrix { dofs, values: ke.iter().flatten().copied().collect() });
    }
    let k = assemble(n_dofs, &elements)?;
    let sys = DirichletSystem::new(&k, &[0, 1, n_dofs - 2, n_dofs - 1])?;
    let rhs = sys.reduced_rhs(&load, &[0.0; 4])?;
    let u_f = Factorization::new(sys.k_ff(), FactorizationKind::Cholesky)?.solve(&rhs)?;
    let u = sys.expand(&u_f, &[0.0; 4]);
    Ok(ElasticCurveSolution {
        values: u.iter().step_by(2).copied().collect(),
        slopes: u.iter().skip(1).step_by(2).copied().collect(),
    })
}

/// `B_i^n(u)` with its first and second derivatives.
fn bernstein(n: i32, i: i32, u: f64) -> [f64; 3] {
    let binom = |n: i32, k: i32| -> f64 {
        if k < 0 || k > n {
            0.0
        } else {
            (1..=k).fold(1.0, |acc, j| acc * f64::from(n - k + j) / f64::from(j))
        }
    };
    let b = |n: i32, k: i32| -> f64 {
        if k < 0 || k > n {
            0.0
        } else {
            binom(n, k) * u.powi(k) * (1.0 - u).powi(n - k)
        }
    };
    let nf = f64::from(n);
    let d1 = nf * (b(n - 1, i - 1) - b(n - 1, i));
    let d2 = nf * (nf - 1.0) * (b(n - 2, i - 2) - 2.0 * b(n - 2, i - 1) + b(n - 2, i));
    [b(n, i), d1, d2]
}

/// Ritz coefficients `a_1..a_5` for trial functions `B_2^8..B_6^8` (eq. 3.28, 3.27), with the
/// exact load integrated by 12-point Gauss–Legendre (integrands of degree ≤ 16 for polynomial `f`
/// of degree ≤ 8; exact to degree 23).
pub fn ritz_bernstein(alpha: f64, beta: f64, f: impl Fn(f64) -> f64) -> Result<[f64; 5]> {
    let g = IntervalRule::gauss_legendre(12)?;
    let mut k = nalgebra::SMatrix::<f64, 5, 5>::zeros();
    let mut b = nalgebra::SVector::<f64, 5>::zeros();
    for (u, w) in g.points.iter().zip(&g.weights) {
        let phi: [[f64; 3]; 5] = std::array::from_fn(|i| bernstein(8, i as i32 + 2, *u));
        for i in 0..5 {
            b[i] += w * f(*u) * phi[i][0];
            for j in 0..5 {
                k[(i, j)] += w * (alpha * phi[i][1] * phi[j][1] + beta * phi[i][2] * phi[j][2]);
            }
        }
    }
    let a = k.cholesky().ok_or_else(|| Error::Numerical("Ritz matrix is not positive definite".into()))?.solve(&b);
    Ok(std::array::from_fn(|i| a[i]))
}

/// Evaluates the Ritz solution `Σ a_i B_{i+1}^8(u)`.
pub fn ritz_evaluate(a: &[f64; 5], u: f64) -> f64 {
    a.iter().enumerate().map(|(i, ai)| ai * bernstein(8, i as i32 + 2, u)[0]).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(u: f64) -> f64 {
        70.0 * u.powi(4) * (1.0 - u).powi(4)
    }

    #[test]
    fn element_stiffness_matches_quadrature_of_the_hermite_basis() {
        // eq. 3.44 against Gauss–Legendre of Φ_u α Φ_uᵀ + Φ_uu β Φ_uuᵀ (degree 4, exact with 4 points).
        let (h, alpha, beta) = (0.37, 1.3, 0.7);
        let k = hermite_element_stiffness(h, alpha, beta);
        let g = IntervalRule::gauss_legendre(4).unwrap();
        for i in 0..4 {
            for j in 0..4 {
                let q: f64 = g
                    .points
                    .iter()
                    .zip(&g.weights)
                    .map(|(x, w)| {
                        let p = hermite_basis(*x, h);
                        w * h * (alpha * p[1][i] * p[1][j] + beta * p[2][i] * p[2][j])
                    })
                    .sum();
                assert!((q - k[i][j]).abs() < 1e-12 * k[i][j].abs().max(1.0), "{i},{j}");
            }
        }
        // §25.1 printed values for h = α = β = 1.
        let k1 = hermite_element_stiffness(1.0, 1.0, 1.0);
        assert!((k1[0][0] - 13.2).abs() < 1e-12 && (k1[0][1] - 6.1).abs() < 1e-12);
        assert!((k1[1][1] - 4.133_333_333_333_333).abs() < 1e-12);
        assert!((k1[1][3] - 1.966_666_666_666_667).abs() < 1e-12);
    }

    #[test]
    fn element_load_matches_quadrature_of_the_linear_load() {
        let (h, f0, f1) = (0.4, 2.0, -1.0);
        let fe = hermite_element_load(h, f0, f1);
        let g = IntervalRule::gauss_legendre(3).unwrap();
        for (i, fi) in fe.iter().enumerate() {
            let q: f64 = g
                .points
                .iter()
                .zip(&g.weights)
                .map(|(x, w)| w * h * hermite_basis(*x, h)[0][i] * (f0 + (f1 - f0) * x))
                .sum();
            assert!((q - fi).abs() < 1e-14);
        }
    }

    #[test]
    fn hermite_fem_reproduces_the_derived_convergence_table() {
        // §25.1 [derived]: ω(0.5) × 1e4 for 2, 4, 8, 16, 32 elements.
        let table = [(2, 4.862964), (4, 4.225075), (8, 4.480875), (16, 4.546413), (32, 4.563099)];
        for (n, expected) in table {
            let params = ElasticCurveParams { n_elements: n, ..Default::default() };
            let sol = solve_elastic_curve(&params, load).unwrap();
            let mid = sol.values[n / 2] * 1e4;
            assert!((mid - expected).abs() < 2e-6, "n={n}: {mid} vs {expected}");
        }
        let sol = solve_elastic_curve(&ElasticCurveParams::default(), load).unwrap();
        assert!((sol.evaluate(0.25) - 2.433967e-4).abs() < 1e-9);
    }

    #[test]
    fn ritz_solution_matches_the_derived_reference_and_fem_converges_to_it() {
        let a = ritz_bernstein(1.0, 1.0, load).unwrap();
        let expected = [2.22247e-4, 4.89750e-4, 7.09213e-4, 4.89750e-4, 2.22247e-4];
        for (x, e) in a.iter().zip(expected) {
            assert!((x - e).abs() < 1e-9, "{a:?}");
        }
        let ritz_mid = ritz_evaluate(&a, 0.5);
        assert!((ritz_mid - 4.568075e-4).abs() < 1e-10);
        // Errors w.r.t. Ritz at u = 0.5 shrink monotonically from 4 elements on (Fig. 3.7).
        let mut last = f64::INFINITY;
        for n in [4, 8, 16, 32, 64, 128] {
            let p = ElasticCurveParams { n_elements: n, ..Default::default() };
            let err = (solve_elastic_curve(&p, load).unwrap().values[n / 2] - ritz_mid).abs();
            assert!(err < last, "n={n}");
            last = err;
        }
        // The remaining gap is the Ritz truncation error (exact ω(0.5) = 4.568690e-4).
        assert!(last < 1e-7);
    }

    #[test]
    fn invalid_curve_parameters_are_rejected() {
        let p = ElasticCurveParams { beta: 0.0, ..Default::default() };
        assert!(solve_elastic_curve(&p, load).is_err());
    }
}
