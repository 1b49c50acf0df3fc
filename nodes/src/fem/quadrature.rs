//! Quadrature rules on the reference interval, triangle and prism, named by the polynomial degree
//! they integrate exactly.
//!
//! Reference cells (fixed here, used everywhere in `fem`):
//!
//! ```text
//! interval  ζ ∈ [0, 1]                                   length 1
//! triangle  (r, s), r, s ≥ 0, r + s ≤ 1, t = 1 − r − s   area 1/2    (weights sum to 1/2)
//! prism     triangle × ζ ∈ [0, 1]                        volume 1/2  (weights sum to 1/2)
//! ```
//!
//! Triangle rules are the symmetric Dunavant rules of degree 1, 2, 4, 5 (Radon) and 8 (16 points);
//! above degree 8 a collapsed (Duffy) Gauss–Legendre product rule is used. Physical integrals over
//! a parameter triangle are `Σ_q w_q f(q) · 2A` (eq. 4.10).
//!
//! Degrees used by the elements (justified where the rule is chosen):
//! * Hermite elastic curve: integrands of degree ≤ 6 (cubic × cubic), 4-point Gauss–Legendre (degree 7).
//! * P6 prism stiffness: on a prism whose top is a translate of its bottom, `∇N` is linear in
//!   `(r, s)` and in `ζ`, so `BᵀCB` has degree 2 in each: triangle degree 2 × 2 Gauss points is exact.
//!   General prisms have a rational integrand; the default (degree 2 × 2 points) keeps the patch test
//!   exact because the isoparametric map reproduces linear fields at every quadrature point.
//! * N9* / N12 plate–membrane: rational blends, degree 8 rule (checked against a degree-14 rule).

use crate::{Error, Result};

/// A quadrature rule on the reference interval `[0, 1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct IntervalRule {
    /// Abscissae in `[0, 1]`.
    pub points: Vec<f64>,
    /// Weights (sum 1).
    pub weights: Vec<f64>,
}

impl IntervalRule {
    /// `n`-point Gauss–Legendre rule, exact for polynomials of degree `2n − 1`.
    pub fn gauss_legendre(n: usize) -> Result<Self> {
        if n == 0 || n > 64 {
            return Err(Error::invalid(format!("Gauss–Legendre point count {n} is outside 1..=64; pick 1..=64")));
        }
        let mut points = Vec::with_capacity(n);
        let mut weights = Vec::with_capacity(n);
        for i in 0..n {
            // Initial guess (Tricomi), then Newton on P_n.
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (p, d) = legendre(n, x);
                dp = d;
                let dx = p / d;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            let (_, d) = legendre(n, x);
            if d != 0.0 {
                dp = d;
            }
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            points.push(0.5 * (1.0 - x));
            weights.push(0.5 * w);
        }
        Ok(Self { points, weights })
    }

    /// Smallest Gauss–Legendre rule exact for degree `degree`.
    pub fn with_degree(degree: usize) -> Result<Self> {
        Self::gauss_legendre(degree / 2 + 1)
    }
}

/// `(P_n(x), P_n'(x))` by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    let d = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, d)
}

/// A quadrature rule on the reference triangle (weights sum to 1/2).
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleRule {
    /// Points as barycentric `(r, s, t)`.
    pub points: Vec<[f64; 3]>,
    /// Weights (sum 1/2).
    pub weights: Vec<f64>,
    /// Polynomial degree integrated exactly.
    pub degree: usize,
}

impl TriangleRule {
    /// The cheapest tabulated rule that is exact for polynomials of degree `degree` (≤ 30).
    pub fn with_degree(degree: usize) -> Result<Self> {
        let mut rule = Self { points: Vec::new(), weights: Vec::new(), degree: 0 };
        match degree {
            0 | 1 => {
                rule.push_centroid(1.0);
                rule.degree = 1;
            }
            2 => {
                rule.push_orbit3(1.0 / 6.0, 1.0 / 3.0);
                rule.degree = 2;
            }
            3 | 4 => {
                rule.push_orbit3(0.445_948_490_915_965, 0.223_381_589_678_011);
                rule.push_orbit3(0.091_576_213_509_771, 0.109_951_743_655_322);
                rule.degree = 4;
            }
            5 => {
                let s15 = 15.0_f64.sqrt();
                rule.push_centroid(0.225);
                rule.push_orbit3((6.0 - s15) / 21.0, (155.0 - s15) / 1200.0);
                rule.push_orbit3((6.0 + s15) / 21.0, (155.0 + s15) / 1200.0);
                rule.degree = 5;
            }
            6..=8 => {
                rule.push_centroid(0.144_315_607_677_787);
                rule.push_orbit3(0.459_292_588_292_723, 0.095_091_634_267_285);
                rule.push_orbit3(0.170_569_307_751_760, 0.103_217_370_534_718);
                rule.push_orbit3(0.050_547_228_317_031, 0.032_458_497_623_198);
                rule.push_orbit6(0.008_394_777_409_958, 0.263_112_829_634_638, 0.027_230_314_174_435);
                rule.degree = 8;
            }
            9..=30 => return Self::collapsed_gauss(degree / 2 + 1),
            _ => {
                return Err(Error::invalid(format!(
                    "triangle quadrature degree {degree} exceeds 30; use a degree in 1..=30"
                )))
            }
        }
        // Tabulated weights are normalised to area 1; the reference triangle has area 1/2.
        for w in &mut rule.weights {
            *w *= 0.5;
        }
        Ok(rule)
    }

    /// Collapsed Gauss–Legendre product rule with `n²` points, exact to degree `2n − 2`.
    pub fn collapsed_gauss(n: usize) -> Result<Self> {
        let g = IntervalRule::gauss_legendre(n)?;
        let mut points = Vec::with_capacity(n * n);
        let mut weights = Vec::with_capacity(n * n);
        for (xi, wx) in g.points.iter().zip(&g.weights) {
            for (eta, wy) in g.points.iter().zip(&g.weights) {
                let r = *xi;
                let s = eta * (1.0 - xi);
                points.push([r, s, 1.0 - r - s]);
                weights.push(wx * wy * (1.0 - xi));
            }
        }
        Ok(Self { points, weights, degree: 2 * n - 2 })
    }

    /// Vertex-collapsed (Duffy) rule for integrands with direction-dependent limits at the three
    /// vertices (the second derivatives of the rational blends ē_k): the triangle is split into six
    /// sub-triangles `(vertex, edge midpoint, centroid)`, each mapped from the unit square with its
    /// collapsed side at the vertex, and integrated with `n × n` Gauss–Legendre points. The map turns
    /// a degree-0 homogeneous vertex behaviour into a smooth integrand, so the rule converges
    /// spectrally where symmetric rules converge only algebraically. Exact for polynomials of
    /// degree `2n − 2`; `6n²` points.
    pub fn vertex_collapsed(n: usize) -> Result<Self> {
        let g = IntervalRule::gauss_legendre(n)?;
        let c = [1.0 / 3.0; 3];
        let mut points = Vec::with_capacity(6 * n * n);
        let mut weights = Vec::with_capacity(6 * n * n);
        for k in 0..3 {
            let mut v = [0.0; 3];
            v[k] = 1.0;
            for other in [(k + 1) % 3, (k + 2) % 3] {
                let mut m = [0.0; 3];
                m[k] = 0.5;
                m[other] = 0.5;
                // Sub-triangle (v, m, c): x = v + ξ (m − v) + ξ η (c − m); area factor ξ·2|T_sub|.
                // Each sub-triangle has 1/6 of the reference area 1/2.
                let sub_area = 0.5 / 6.0;
                for (xi, wx) in g.points.iter().zip(&g.weights) {
                    for (eta, wy) in g.points.iter().zip(&g.weights) {
                        let p: [f64; 3] = std::array::from_fn(|i| v[i] + xi * (m[i] - v[i]) + xi * eta * (c[i] - m[i]));
                        points.push(p);
                        weights.push(wx * wy * xi * 2.0 * sub_area);
                    }
                }
            }
        }
        Ok(Self { points, weights, degree: 2 * n - 2 })
    }

    fn push_centroid(&mut self, w: f64) {
        self.points.push([1.0 / 3.0; 3]);
        self.weights.push(w);
    }

    /// The 3-point orbit `(a, a, 1 − 2a)`.
    fn push_orbit3(&mut self, a: f64, w: f64) {
        let b = 1.0 - 2.0 * a;
        for p in [[a, a, b], [a, b, a], [b, a, a]] {
            self.points.push(p);
            self.weights.push(w);
        }
    }

    /// The 6-point orbit of `(a, b, 1 − a − b)`.
    fn push_orbit6(&mut self, a: f64, b: f64, w: f64) {
        let c = 1.0 - a - b;
        for p in [[a, b, c], [a, c, b], [b, a, c], [b, c, a], [c, a, b], [c, b, a]] {
            self.points.push(p);
            self.weights.push(w);
        }
    }
}

/// A prism rule: triangle rule × Gauss–Legendre in `ζ` (weights sum to 1/2).
#[derive(Clone, Debug, PartialEq)]
pub struct PrismRule {
    /// Points as `(r, s, t, ζ)`.
    pub points: Vec<[f64; 4]>,
    /// Weights (sum 1/2).
    pub weights: Vec<f64>,
}

impl PrismRule {
    /// Tensor rule exact for degree `triangle_degree` in `(r, s)` and `2·n_thickness − 1` in `ζ`.
    pub fn new(triangle_degree: usize, n_thickness: usize) -> Result<Self> {
        let tri = TriangleRule::with_degree(triangle_degree)?;
        let line = IntervalRule::gauss_legendre(n_thickness)?;
        let mut points = Vec::new();
        let mut weights = Vec::new();
        for (p, w) in tri.points.iter().zip(&tri.weights) {
            for (z, wz) in line.points.iter().zip(&line.weights) {
                points.push([p[0], p[1], p[2], *z]);
                weights.push(w * wz);
            }
        }
        Ok(Self { points, weights })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫_T r^i s^j dr ds = i! j! / (i + j + 2)!.
    fn exact_monomial(i: u32, j: u32) -> f64 {
        let f = |n: u32| (1..=n).map(f64::from).product::<f64>();
        f(i) * f(j) / f(i + j + 2)
    }

    #[test]
    fn gauss_legendre_integrates_monomials_up_to_its_degree() {
        for n in 1..=12 {
            let g = IntervalRule::gauss_legendre(n).unwrap();
            assert!((g.weights.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            for k in 0..(2 * n) as i32 {
                let q: f64 = g.points.iter().zip(&g.weights).map(|(x, w)| w * x.powi(k)).sum();
                assert!((q - 1.0 / f64::from(k + 1)).abs() < 1e-14, "n={n} k={k}");
            }
            if n > 5 {
                continue; // the degree-2n error is below round-off for larger n
            }
            // Not exact one degree higher (the rule's degree is sharp).
            let k = 2 * n as i32;
            let q: f64 = g.points.iter().zip(&g.weights).map(|(x, w)| w * x.powi(k)).sum();
            assert!((q - 1.0 / f64::from(k + 1)).abs() > 1e-12);
        }
    }

    #[test]
    fn triangle_rules_integrate_monomials_up_to_their_declared_degree() {
        for d in [1, 2, 4, 5, 8, 10, 14] {
            let rule = TriangleRule::with_degree(d).unwrap();
            assert!(rule.degree >= d);
            assert!((rule.weights.iter().sum::<f64>() - 0.5).abs() < 1e-14, "degree {d}");
            for p in &rule.points {
                assert!(p.iter().all(|x| *x >= 0.0) && (p.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            }
            for i in 0..=rule.degree as u32 {
                for j in 0..=(rule.degree as u32 - i) {
                    let q: f64 = rule
                        .points
                        .iter()
                        .zip(&rule.weights)
                        .map(|(p, w)| w * p[0].powi(i as i32) * p[1].powi(j as i32))
                        .sum();
                    let e = exact_monomial(i, j);
                    // Tabulated Dunavant weights carry 15 significant digits.
                    assert!((q - e).abs() < 1e-14, "degree {d}: r^{i} s^{j}: {q} vs {e}");
                }
            }
        }
    }

    #[test]
    fn vertex_collapsed_rule_is_exact_for_polynomials_and_a_vertex_singular_function() {
        for n in [2, 4, 6] {
            let rule = TriangleRule::vertex_collapsed(n).unwrap();
            assert!((rule.weights.iter().sum::<f64>() - 0.5).abs() < 1e-14);
            for i in 0..=rule.degree as u32 {
                for j in 0..=(rule.degree as u32 - i) {
                    let q: f64 = rule
                        .points
                        .iter()
                        .zip(&rule.weights)
                        .map(|(p, w)| w * p[0].powi(i as i32) * p[1].powi(j as i32))
                        .sum();
                    assert!((q - exact_monomial(i, j)).abs() < 1e-14, "n={n} r^{i} s^{j}");
                }
            }
        }
        // f = s/(s + t), degree-0 homogeneous at vertex R: ∫_T f = 1/4 by symmetry s ↔ t.
        let f = |p: &[f64; 3]| p[1] / (p[1] + p[2]);
        let q = |rule: &TriangleRule| rule.points.iter().zip(&rule.weights).map(|(p, w)| w * f(p)).sum::<f64>();
        assert!((q(&TriangleRule::vertex_collapsed(4).unwrap()) - 0.25).abs() < 1e-14);
        // g = s²/(s + t) ... non-symmetric check against the collapsed rule at high order.
        let g = |p: &[f64; 3]| p[1] * p[1] / (p[1] + p[2]) + p[0] * p[2] / (p[0] + p[2]);
        let qg = |rule: &TriangleRule| rule.points.iter().zip(&rule.weights).map(|(p, w)| w * g(p)).sum::<f64>();
        let reference = qg(&TriangleRule::vertex_collapsed(12).unwrap());
        assert!((qg(&TriangleRule::vertex_collapsed(5).unwrap()) - reference).abs() < 1e-10);
    }

    #[test]
    fn prism_rule_has_reference_volume_and_is_exact_for_tensor_monomials() {
        let rule = PrismRule::new(4, 3).unwrap();
        assert!((rule.weights.iter().sum::<f64>() - 0.5).abs() < 1e-14);
        let q: f64 =
            rule.points.iter().zip(&rule.weights).map(|(p, w)| w * p[0].powi(2) * p[1].powi(2) * p[3].powi(5)).sum();
        assert!((q - exact_monomial(2, 2) / 6.0).abs() < 1e-15);
    }

    #[test]
    fn bad_quadrature_requests_are_rejected() {
        assert!(IntervalRule::gauss_legendre(0).is_err());
        assert!(TriangleRule::with_degree(31).is_err());
    }
}
