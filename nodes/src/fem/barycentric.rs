//! Barycentric coordinates of a parameter-plane triangle and their Jacobians (eqs. 4.1–4.10).
//!
//! For a CCW triangle `P_1 = R, P_2 = S, P_3 = T` in the `(u, v)` plane and `(i, j, k)` a cyclic
//! permutation of `(1, 2, 3)` (0-based here: `(0, 1, 2)`):
//!
//! ```text
//! a_i = u_j v_k − u_k v_j ,  b_i = v_j − v_k ,  c_i = u_k − u_j ,  2A = a_1 + a_2 + a_3 > 0
//! [r, s, t]^T = (1/2A) [[b_1, c_1, a_1], [b_2, c_2, a_2], [b_3, c_3, a_3]] [u, v, 1]^T
//! [∂/∂u; ∂/∂v] = J_1 [∂/∂r; ∂/∂s; ∂/∂t],   J_1 = (1/2A) [[b_1, b_2, b_3], [c_1, c_2, c_3]]
//! [∂²/∂u², ∂²/∂u∂v, ∂²/∂v²]^T = J_2 [∂²/∂r², ∂²/∂s², ∂²/∂t², ∂²/∂r∂s, ∂²/∂s∂t, ∂²/∂t∂r]^T
//! du dv = 2A dr ds
//! ```
//!
//! Edge `k` is the edge opposite vertex `k` (edge 0 = ST, 1 = TR, 2 = RS).

use super::jet::Jet2;
use crate::{Error, Result};

/// A non-degenerate, counter-clockwise triangle in the `(u, v)` parameter plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamTriangle {
    /// Vertices `R, S, T` as `(u, v)`.
    pub vertices: [[f64; 2]; 3],
    /// `a_i = u_j v_k − u_k v_j` (eq. 4.3).
    pub a: [f64; 3],
    /// `b_i = v_j − v_k` (eq. 4.3).
    pub b: [f64; 3],
    /// `c_i = u_k − u_j` (eq. 4.3).
    pub c: [f64; 3],
    /// Area `A > 0` (eq. 4.4).
    pub area: f64,
}

impl ParamTriangle {
    /// Builds the geometry constants; fails for clockwise, degenerate or non-finite triangles.
    pub fn new(vertices: [[f64; 2]; 3]) -> Result<Self> {
        if vertices.iter().flatten().any(|x| !x.is_finite()) {
            return Err(Error::invalid(format!("triangle vertex is not finite: {vertices:?}; check the (u, v) chart")));
        }
        let mut a = [0.0; 3];
        let mut b = [0.0; 3];
        let mut c = [0.0; 3];
        for i in 0..3 {
            let j = (i + 1) % 3;
            let k = (i + 2) % 3;
            let [uj, vj] = vertices[j];
            let [uk, vk] = vertices[k];
            a[i] = uj * vk - uk * vj;
            b[i] = vj - vk;
            c[i] = uk - uj;
        }
        let [p1, p2, p3] = vertices;
        let twice_area = (p2[0] - p1[0]) * (p3[1] - p1[1]) - (p3[0] - p1[0]) * (p2[1] - p1[1]);
        let scale = b.iter().chain(c.iter()).fold(0.0_f64, |m, x| m.max(x.abs()));
        if twice_area <= 1e-12 * scale * scale || scale == 0.0 {
            return Err(Error::invalid(format!(
                "triangle {vertices:?} is clockwise or degenerate (2A = {twice_area:e}); \
                 list its vertices counter-clockwise in (u, v) and remove zero-area triangles"
            )));
        }
        Ok(Self { vertices, a, b, c, area: 0.5 * twice_area })
    }

    /// Barycentric coordinates `(r, s, t)` of a point (eq. 4.1).
    pub fn barycentric(&self, uv: [f64; 2]) -> [f64; 3] {
        let d = 2.0 * self.area;
        std::array::from_fn(|i| (self.b[i] * uv[0] + self.c[i] * uv[1] + self.a[i]) / d)
    }

    /// The point with barycentric coordinates `rst` (eq. 4.2).
    pub fn point(&self, rst: [f64; 3]) -> [f64; 2] {
        let mut p = [0.0; 2];
        for (w, v) in rst.iter().zip(&self.vertices) {
            p[0] += w * v[0];
            p[1] += w * v[1];
        }
        p
    }

    /// `J_1` (2×3, eq. 4.7): row 0 maps to `∂/∂u`, row 1 to `∂/∂v`.
    pub fn j1(&self) -> [[f64; 3]; 2] {
        let d = 2.0 * self.area;
        [self.b.map(|x| x / d), self.c.map(|x| x / d)]
    }

    /// `J_2` (3×6, eq. 4.9), columns `(rr, ss, tt, rs, st, tr)`, rows `(uu, uv, vv)`.
    pub fn j2(&self) -> [[f64; 6]; 3] {
        let (b, c) = (self.b, self.c);
        let d = 4.0 * self.area * self.area;
        [
            [b[0] * b[0], b[1] * b[1], b[2] * b[2], 2.0 * b[0] * b[1], 2.0 * b[1] * b[2], 2.0 * b[2] * b[0]],
            [
                b[0] * c[0],
                b[1] * c[1],
                b[2] * c[2],
                b[0] * c[1] + b[1] * c[0],
                b[1] * c[2] + b[2] * c[1],
                b[2] * c[0] + b[0] * c[2],
            ],
            [c[0] * c[0], c[1] * c[1], c[2] * c[2], 2.0 * c[0] * c[1], 2.0 * c[1] * c[2], 2.0 * c[2] * c[0]],
        ]
        .map(|row| row.map(|x| x / d))
    }

    /// Maps a gradient in `(r, s, t)` to `(∂/∂u, ∂/∂v)` with `J_1`.
    pub fn gradient_uv(&self, grad_rst: [f64; 3]) -> [f64; 2] {
        let j = self.j1();
        j.map(|row| row.iter().zip(&grad_rst).map(|(a, b)| a * b).sum())
    }

    /// Maps a barycentric Hessian `(rr, ss, tt, rs, st, tr)` to `(uu, uv, vv)` with `J_2`.
    pub fn hessian_uv(&self, hess_rst: [f64; 6]) -> [f64; 3] {
        let j = self.j2();
        j.map(|row| row.iter().zip(&hess_rst).map(|(a, b)| a * b).sum())
    }

    /// Edge lengths `l_k` of the edge opposite vertex `k` (eq. 4.5).
    pub fn edge_lengths(&self) -> [f64; 3] {
        std::array::from_fn(|k| self.b[k].hypot(self.c[k]))
    }

    /// `μ_k = (l_{k+2}² − l_{k+1}²)/l_k²` (eq. 4.6, indices cyclic).
    pub fn mu(&self) -> [f64; 3] {
        let l = self.edge_lengths();
        std::array::from_fn(|k| {
            let lp = l[(k + 2) % 3];
            let ln = l[(k + 1) % 3];
            (lp * lp - ln * ln) / (l[k] * l[k])
        })
    }

    /// Outward unit normal of edge `k` in the `(u, v)` plane: `−(b_k, c_k)/l_k`.
    pub fn outward_normal(&self, k: usize) -> [f64; 2] {
        let l = self.b[k].hypot(self.c[k]);
        [-self.b[k] / l, -self.c[k] / l]
    }

    /// Coefficients of `(∂/∂r, ∂/∂s, ∂/∂t)` in the cross-boundary derivative `∂/∂n_k` (eq. 4.19).
    pub fn normal_derivative_operator(&self, k: usize) -> [f64; 3] {
        let l = self.edge_lengths()[k];
        let mu = self.mu()[k];
        let f = l / (4.0 * self.area);
        // In local order (k, k+1, k+2): −2 ∂_k + ∂_{k+1} + ∂_{k+2} + μ (∂_{k+2} − ∂_{k+1}).
        let mut op = [0.0; 3];
        op[k] = -2.0 * f;
        op[(k + 1) % 3] = f * (1.0 - mu);
        op[(k + 2) % 3] = f * (1.0 + mu);
        op
    }

    /// Barycentric coordinates as [`Jet2`]s at the point `rst` (exact u, v derivatives).
    pub fn barycentric_jets(&self, rst: [f64; 3]) -> [Jet2; 3] {
        let d = 2.0 * self.area;
        std::array::from_fn(|i| Jet2::affine(rst[i], self.b[i] / d, self.c[i] / d))
    }

    /// Midpoint of edge `k` in barycentric coordinates.
    pub fn edge_midpoint_rst(k: usize) -> [f64; 3] {
        let mut p = [0.5; 3];
        p[k] = 0.0;
        p
    }

    /// Vertex `k` in barycentric coordinates.
    pub fn vertex_rst(k: usize) -> [f64; 3] {
        let mut p = [0.0; 3];
        p[k] = 1.0;
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn tri() -> ParamTriangle {
        ParamTriangle::new([[0.0, 0.0], [2.0, 1.0 / 3.0], [0.5, 1.0]]).unwrap()
    }

    #[test]
    fn barycentric_coordinates_invert_the_point_map_and_sum_to_one() {
        let t = tri();
        assert!((t.area - 11.0 / 12.0).abs() < 1e-15);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..100 {
            let uv = [rng.random_range(-1.0..3.0), rng.random_range(-1.0..2.0)];
            let rst = t.barycentric(uv);
            assert!((rst.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            let back = t.point(rst);
            assert!((back[0] - uv[0]).abs() < 1e-13 && (back[1] - uv[1]).abs() < 1e-13);
        }
        for k in 0..3 {
            let rst = t.barycentric(t.vertices[k]);
            for (i, x) in rst.iter().enumerate() {
                assert!((x - f64::from(u8::from(i == k))).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn clockwise_or_degenerate_triangles_are_rejected() {
        assert!(ParamTriangle::new([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]]).is_err());
        assert!(ParamTriangle::new([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).is_err());
        assert!(ParamTriangle::new([[0.0, 0.0], [f64::NAN, 1.0], [2.0, 2.0]]).is_err());
    }

    #[test]
    fn second_order_jacobian_maps_barycentric_hessians_like_direct_differentiation() {
        // f = r²s + 3st² + t³ − 2rst: Hessian in (r,s,t) by hand, compared with Jet2 arithmetic.
        let t = tri();
        let rst = [0.2, 0.3, 0.5];
        let [r, s, tt] = rst;
        let hess = [2.0 * s, 0.0, 6.0 * s + 6.0 * tt, 2.0 * r - 2.0 * tt, 6.0 * tt - 2.0 * r, -2.0 * s];
        let grad = [
            2.0 * r * s - 2.0 * s * tt,
            r * r + 3.0 * tt * tt - 2.0 * r * tt,
            6.0 * s * tt + 3.0 * tt * tt - 2.0 * r * s,
        ];
        let [jr, js, jt] = t.barycentric_jets(rst);
        let f = jr * jr * js + js * jt * jt * 3.0 + jt * jt * jt - jr * js * jt * 2.0;
        let g = t.gradient_uv(grad);
        let h = t.hessian_uv(hess);
        assert!((g[0] - f.du).abs() < 1e-12 && (g[1] - f.dv).abs() < 1e-12);
        assert!((h[0] - f.duu).abs() < 1e-12, "{h:?} {f:?}");
        assert!((h[1] - f.duv).abs() < 1e-12);
        assert!((h[2] - f.dvv).abs() < 1e-12);
    }

    #[test]
    fn normal_derivative_operator_equals_outward_normal_gradient() {
        // eq. 4.19 against n_k·∇ for a random cubic in (r, s, t).
        let t = tri();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let coef: Vec<f64> = (0..10).map(|_| rng.random_range(-1.0..1.0)).collect();
        let rst = [0.1, 0.6, 0.3];
        let [r, s, tt] = t.barycentric_jets(rst);
        let f = |r: Jet2, s: Jet2, t: Jet2| {
            r * r * r * coef[0]
                + s * s * s * coef[1]
                + t * t * t * coef[2]
                + r * r * s * coef[3]
                + s * s * t * coef[4]
                + t * t * r * coef[5]
                + r * s * t * coef[6]
                + r * s * coef[7]
                + t * coef[8]
                + r * t * s * s * 0.0
                + s * coef[9]
        };
        let jet = f(r, s, tt);
        // Gradient in (r, s, t) treated as independent, by central differences of the polynomial.
        let h = 1e-6;
        let ev = |p: [f64; 3]| f(Jet2::constant(p[0]), Jet2::constant(p[1]), Jet2::constant(p[2])).v;
        let grad: [f64; 3] = std::array::from_fn(|i| {
            let mut a = rst;
            let mut b = rst;
            a[i] += h;
            b[i] -= h;
            (ev(a) - ev(b)) / (2.0 * h)
        });
        for k in 0..3 {
            let op = t.normal_derivative_operator(k);
            let lhs: f64 = op.iter().zip(&grad).map(|(a, b)| a * b).sum();
            let rhs = jet.directional(t.outward_normal(k));
            assert!((lhs - rhs).abs() < 1e-8, "edge {k}: {lhs} vs {rhs}");
        }
    }

    #[test]
    fn outward_normals_point_away_from_the_opposite_vertex() {
        let t = tri();
        for k in 0..3 {
            let n = t.outward_normal(k);
            let m = t.point(ParamTriangle::edge_midpoint_rst(k));
            let v = t.vertices[k];
            assert!(n[0] * (m[0] - v[0]) + n[1] * (m[1] - v[1]) > 0.0);
            assert!((n[0].hypot(n[1]) - 1.0).abs() < 1e-15);
        }
    }
}
