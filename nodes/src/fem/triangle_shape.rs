//! Triangular shape-function sets N3, N9, N9c, the rational blends ē_k, N9* and N12 (eqs. 4.11–4.27).
//!
//! All functions are evaluated as [`Jet2`]s: value and exact first/second derivatives with respect
//! to the global parameters `(u, v)`, at a point given in barycentric coordinates `(r, s, t)` of a
//! [`ParamTriangle`].
//!
//! Local DOF order (vertex `k` = R, S, T for k = 0, 1, 2; edge `k` opposite vertex `k`):
//!
//! ```text
//! N9  : [ω_R, ∂_{R→S}ω, ∂_{R→T}ω,  ω_S, ∂_{S→T}ω, ∂_{S→R}ω,  ω_T, ∂_{T→R}ω, ∂_{T→S}ω]
//! N9c : [ω_R, ω_u,R, ω_v,R,  ω_S, ω_u,S, ω_v,S,  ω_T, ω_u,T, ω_v,T]          (also N9*)
//! N12 : N9c order, then the edge DOFs d_0 (ST), d_1 (TR), d_2 (RS):
//!       d_k = ∂ω/∂(σ_k n_k) at the midpoint of edge k (σ_k from the global sign rule, eq. 4.23)
//!
//!              T
//!             / \
//!        d_1 /   \ d_0        n_k: outward unit normal of edge k
//!           /     \
//!          R ───── S
//!             d_2
//! ```

use super::barycentric::ParamTriangle;
use super::jet::Jet2;

/// N3 = (r, s, t) (eq. 4.11).
pub fn n3(tri: &ParamTriangle, rst: [f64; 3]) -> [Jet2; 3] {
    tri.barycentric_jets(rst)
}

/// N9 in barycentric form (eq. 4.16), derivative DOFs along the edges.
pub fn n9(tri: &ParamTriangle, rst: [f64; 3]) -> [Jet2; 9] {
    let l = tri.barycentric_jets(rst);
    let mut out = [Jet2::default(); 9];
    for i in 0..3 {
        let (li, lj, lk) = (l[i], l[(i + 1) % 3], l[(i + 2) % 3]);
        let half_rst = li * lj * lk * 0.5;
        out[3 * i] = li + li * li * lj + li * li * lk - li * lj * lj - li * lk * lk;
        out[3 * i + 1] = li * li * lj + half_rst;
        out[3 * i + 2] = li * li * lk + half_rst;
    }
    out
}

/// N9c: N9 with global `(∂/∂u, ∂/∂v)` derivative DOFs (eq. 4.17).
pub fn n9c(tri: &ParamTriangle, rst: [f64; 3]) -> [Jet2; 9] {
    let b = n9(tri, rst);
    let p = tri.vertices;
    let mut out = [Jet2::default(); 9];
    for i in 0..3 {
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        out[3 * i] = b[3 * i];
        out[3 * i + 1] = b[3 * i + 1] * (p[j][0] - p[i][0]) + b[3 * i + 2] * (p[k][0] - p[i][0]);
        out[3 * i + 2] = b[3 * i + 1] * (p[j][1] - p[i][1]) + b[3 * i + 2] * (p[k][1] - p[i][1]);
    }
    out
}

/// Zienkiewicz rational blends `e_k` (eq. 4.18); zero (their limit) at the vertices.
pub fn blends_raw(tri: &ParamTriangle, rst: [f64; 3]) -> [Jet2; 3] {
    let l = tri.barycentric_jets(rst);
    std::array::from_fn(|k| {
        let (lk, lj, lm) = (l[k], l[(k + 1) % 3], l[(k + 2) % 3]);
        let (d1, d2) = (lk + lj, lk + lm);
        if d1.v == 0.0 || d2.v == 0.0 {
            return Jet2::default();
        }
        (lk + 1.0) * lk * lj * lj * lm * lm * (d1 * d2).recip()
    })
}

/// Normalised blends `ē_k = −(8A/l_k) e_k`, with `∂ē_k/∂n_k = 1` at the midpoint of edge `k` (eq. 4.21).
pub fn blends(tri: &ParamTriangle, rst: [f64; 3]) -> [Jet2; 3] {
    let e = blends_raw(tri, rst);
    let l = tri.edge_lengths();
    std::array::from_fn(|k| e[k] * (-8.0 * tri.area / l[k]))
}

/// `∂N9c_i/∂n_k` at a point, for all nine functions.
fn n9c_normal_derivatives(tri: &ParamTriangle, rst: [f64; 3], k: usize) -> [f64; 9] {
    let n = tri.outward_normal(k);
    n9c(tri, rst).map(|f| f.directional(n))
}

/// `Y` (eq. 4.25, endpoint averages) and `Z` (eq. 4.26, midpoints), `[i][k]`.
fn y_and_z(tri: &ParamTriangle) -> ([[f64; 3]; 9], [[f64; 3]; 9]) {
    let mut y = [[0.0; 3]; 9];
    let mut z = [[0.0; 3]; 9];
    for k in 0..3 {
        let a = n9c_normal_derivatives(tri, ParamTriangle::vertex_rst((k + 1) % 3), k);
        let b = n9c_normal_derivatives(tri, ParamTriangle::vertex_rst((k + 2) % 3), k);
        let m = n9c_normal_derivatives(tri, ParamTriangle::edge_midpoint_rst(k), k);
        for i in 0..9 {
            y[i][k] = 0.5 * (a[i] + b[i]);
            z[i][k] = m[i];
        }
    }
    (y, z)
}

/// The C¹ 9-DOF set N9* = N9c + (Y − Z) ē on one triangle (eq. 4.27); precomputes `Y − Z`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct N9Star {
    /// The parameter triangle.
    pub triangle: ParamTriangle,
    y_minus_z: [[f64; 3]; 9],
}

impl N9Star {
    /// Precomputes the correction coefficients for `triangle`.
    pub fn new(triangle: ParamTriangle) -> Self {
        let (y, z) = y_and_z(&triangle);
        let y_minus_z = std::array::from_fn(|i| std::array::from_fn(|k| y[i][k] - z[i][k]));
        Self { triangle, y_minus_z }
    }

    /// The nine functions at `rst`.
    pub fn eval(&self, rst: [f64; 3]) -> [Jet2; 9] {
        let base = n9c(&self.triangle, rst);
        let e = blends(&self.triangle, rst);
        std::array::from_fn(|i| (0..3).fold(base[i], |acc, k| acc + e[k] * self.y_minus_z[i][k]))
    }
}

/// The sign rule σ(a → b) of eq. 4.23.
pub fn edge_sign(a: [f64; 2], b: [f64; 2]) -> f64 {
    let du = a[0] - b[0];
    if du > 0.0 || (du == 0.0 && a[1] - b[1] > 0.0) {
        1.0
    } else {
        -1.0
    }
}

/// The 12-DOF set N12 with edge-midpoint cross-boundary DOFs (eqs. 4.22–4.24).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct N12 {
    /// The parameter triangle.
    pub triangle: ParamTriangle,
    z: [[f64; 3]; 9],
    /// σ_k for edges 0 (ST), 1 (TR), 2 (RS).
    pub signs: [f64; 3],
}

impl N12 {
    /// Precomputes `Z` and the edge signs for `triangle`.
    pub fn new(triangle: ParamTriangle) -> Self {
        let (_, z) = y_and_z(&triangle);
        let p = triangle.vertices;
        let signs = std::array::from_fn(|k| edge_sign(p[(k + 1) % 3], p[(k + 2) % 3]));
        Self { triangle, z, signs }
    }

    /// The twelve functions at `rst`.
    pub fn eval(&self, rst: [f64; 3]) -> [Jet2; 12] {
        let base = n9c(&self.triangle, rst);
        let e = blends(&self.triangle, rst);
        std::array::from_fn(|i| {
            if i < 9 {
                (0..3).fold(base[i], |acc, k| acc - e[k] * self.z[i][k])
            } else {
                e[i - 9] * self.signs[i - 9]
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn tri_a() -> ParamTriangle {
        ParamTriangle::new([[0.0, 0.0], [2.0, 1.0 / 3.0], [0.5, 1.0]]).unwrap()
    }
    fn tri_b() -> ParamTriangle {
        ParamTriangle::new([[2.0, 1.0 / 3.0], [2.5, 1.5], [0.5, 1.0]]).unwrap()
    }

    /// Value/∂u/∂v of function `i` at vertex `k` must be δ(i, 3k + d).
    fn check_kronecker(f: impl Fn([f64; 3]) -> Vec<Jet2>) {
        for k in 0..3 {
            let jets = f(ParamTriangle::vertex_rst(k));
            for (i, j) in jets.iter().enumerate().take(9) {
                for (d, v) in [j.v, j.du, j.dv].iter().enumerate() {
                    let e = f64::from(u8::from(i == 3 * k + d));
                    assert!((v - e).abs() < 1e-12, "function {i}, vertex {k}, dof {d}: {v}");
                }
            }
        }
    }

    #[test]
    fn n3_and_n9_are_partitions_of_unity() {
        let t = tri_a();
        let rst = [0.2, 0.5, 0.3];
        let s: f64 = n3(&t, rst).iter().map(|j| j.v).sum();
        assert!((s - 1.0).abs() < 1e-15);
        let f = n9(&t, rst);
        let planar = f[0] + f[3] + f[6];
        assert!((planar.v - 1.0).abs() < 1e-15 && planar.du.abs() < 1e-14 && planar.duu.abs() < 1e-13);
    }

    #[test]
    fn n9c_n9star_and_n12_interpolate_nodal_values_and_derivatives() {
        let t = tri_a();
        check_kronecker(|p| n9c(&t, p).to_vec());
        let s = N9Star::new(t);
        check_kronecker(|p| s.eval(p).to_vec());
        let n = N12::new(t);
        check_kronecker(|p| n.eval(p).to_vec());
        // Edge functions vanish in value and gradient at the vertices.
        for k in 0..3 {
            let j = n.eval(ParamTriangle::vertex_rst(k));
            for e in &j[9..] {
                assert!(e.v.abs() < 1e-15 && e.du.abs() < 1e-15 && e.dv.abs() < 1e-15);
            }
        }
    }

    /// Random quadratic q(u, v) and its nodal DOFs on triangle `t`.
    fn quadratic(rng: &mut ChaCha8Rng) -> impl Fn([f64; 2]) -> [f64; 6] {
        let c: Vec<f64> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
        move |p: [f64; 2]| {
            let [u, v] = p;
            [
                c[0] + c[1] * u + c[2] * v + c[3] * u * u + c[4] * u * v + c[5] * v * v,
                c[1] + 2.0 * c[3] * u + c[4] * v,
                c[2] + c[4] * u + 2.0 * c[5] * v,
                2.0 * c[3],
                c[4],
                2.0 * c[5],
            ]
        }
    }

    #[test]
    fn n9c_and_n9star_reproduce_quadratics_exactly() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let t = tri_a();
        let star = N9Star::new(t);
        for _ in 0..5 {
            let q = quadratic(&mut rng);
            let dofs: Vec<f64> = t
                .vertices
                .iter()
                .flat_map(|p| {
                    let e = q(*p);
                    [e[0], e[1], e[2]]
                })
                .collect();
            for rst in [[0.2, 0.3, 0.5], [0.6, 0.1, 0.3], [0.05, 0.9, 0.05]] {
                let exact = q(t.point(rst));
                for set in [n9c(&t, rst), star.eval(rst)] {
                    let mut w = Jet2::default();
                    for (f, d) in set.iter().zip(&dofs) {
                        w = w + *f * *d;
                    }
                    let got = [w.v, w.du, w.dv, w.duu, w.duv, w.dvv];
                    for (g, e) in got.iter().zip(&exact) {
                        assert!((g - e).abs() < 1e-11, "{got:?} vs {exact:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn rational_blend_has_the_derived_midpoint_normal_derivative() {
        let t = tri_a();
        let e = blends_raw(&t, ParamTriangle::edge_midpoint_rst(0));
        let dn = e[0].directional(t.outward_normal(0));
        assert!((dn + 97.0_f64.sqrt() / 44.0).abs() < 1e-12, "{dn}");
        let l = t.edge_lengths();
        for k in 0..3 {
            let m = ParamTriangle::edge_midpoint_rst(k);
            let raw = blends_raw(&t, m)[k].directional(t.outward_normal(k));
            assert!((raw + l[k] / (8.0 * t.area)).abs() < 1e-12);
            let e = blends(&t, m);
            assert!((e[k].directional(t.outward_normal(k)) - 1.0).abs() < 1e-12);
            // Other blends: zero value and zero normal derivative on edge k.
            for j in 0..3 {
                assert!(e[j].v.abs() < 1e-15);
                if j != k {
                    assert!(e[j].directional(t.outward_normal(k)).abs() < 1e-12);
                }
            }
        }
    }

    /// Value and normal derivative of `Σ dofs_i f_i` at a point.
    fn field(jets: &[Jet2], dofs: &[f64], n: [f64; 2]) -> (f64, f64) {
        let mut w = Jet2::default();
        for (f, d) in jets.iter().zip(dofs) {
            w = w + *f * *d;
        }
        (w.v, w.directional(n))
    }

    #[test]
    fn n9star_and_n12_are_c1_across_the_reference_shared_edge_and_n9c_is_not() {
        // §25.2: the shared edge is S_a T_a = R_b T_b, i.e. edge 0 of `a` and edge 1 of `b`.
        let (a, b) = (tri_a(), tri_b());
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let g: Vec<[f64; 3]> = (0..4).map(|_| std::array::from_fn(|_| rng.random_range(-1.0..1.0))).collect();
        // Global nodes: 0 = R_a, 1 = S_a = R_b, 2 = T_a = T_b, 3 = S_b.
        let dofs_a: Vec<f64> = [0, 1, 2].iter().flat_map(|&i| g[i]).collect();
        let dofs_b: Vec<f64> = [1, 3, 2].iter().flat_map(|&i| g[i]).collect();
        let n = a.outward_normal(0);
        let (sa, sb) = (N9Star::new(a), N9Star::new(b));
        let (na, nb) = (N12::new(a), N12::new(b));
        assert_eq!(na.signs[0], -nb.signs[1], "exactly one side owns the global edge normal");
        let d_edge: f64 = rng.random_range(-1.0..1.0);
        let mut n9c_jump = 0.0_f64;
        for lam in [0.1, 0.27, 0.5, 0.81] {
            let p = [
                (1.0 - lam) * a.vertices[1][0] + lam * a.vertices[2][0],
                (1.0 - lam) * a.vertices[1][1] + lam * a.vertices[2][1],
            ];
            let (ra, rb) = (a.barycentric(p), b.barycentric(p));
            let (va, da) = field(&sa.eval(ra), &dofs_a, n);
            let (vb, db) = field(&sb.eval(rb), &dofs_b, n);
            assert!((va - vb).abs() < 1e-12 && (da - db).abs() < 1e-12, "N9*: λ={lam}: {da} vs {db}");
            let mut da12 = dofs_a.clone();
            da12.extend([d_edge, 0.3, -0.2]);
            let mut db12 = dofs_b.clone();
            db12.extend([0.7, d_edge, 0.1]);
            let (va, da) = field(&na.eval(ra), &da12, n);
            let (vb, db) = field(&nb.eval(rb), &db12, n);
            assert!((va - vb).abs() < 1e-12 && (da - db).abs() < 1e-12, "N12: λ={lam}: {da} vs {db}");
            let (_, da) = field(&n9c(&a, ra), &dofs_a, n);
            let (_, db) = field(&n9c(&b, rb), &dofs_b, n);
            n9c_jump = n9c_jump.max((da - db).abs());
        }
        assert!(n9c_jump > 1e-3, "N9c should not be C¹ across edges ({n9c_jump})");
    }

    #[test]
    fn n9star_and_n12_are_c1_on_random_meshes_at_edge_quadrature_points() {
        use super::super::plate::{structured_square_mesh, EdgeTable};
        use super::super::quadrature::IntervalRule;
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        let gauss = IntervalRule::gauss_legendre(4).unwrap();
        for trial in 0..3 {
            let (mut nodes, tris) = structured_square_mesh(4, 1.0);
            for p in nodes.iter_mut() {
                if p[0] > 0.0 && p[0] < 1.0 && p[1] > 0.0 && p[1] < 1.0 {
                    p[0] += rng.random_range(-0.08..0.08);
                    p[1] += rng.random_range(-0.08..0.08);
                }
            }
            let edges = EdgeTable::new(&tris);
            let node_dofs: Vec<[f64; 3]> =
                nodes.iter().map(|_| std::array::from_fn(|_| rng.random_range(-1.0..1.0))).collect();
            let edge_dofs: Vec<f64> = (0..edges.len()).map(|_| rng.random_range(-1.0..1.0)).collect();
            let geo: Vec<ParamTriangle> =
                tris.iter().map(|t| ParamTriangle::new(t.map(|i| nodes[i as usize])).unwrap()).collect();
            for (edge, owners) in edges.interior_edges() {
                let [(ta, _), (tb, _)] = owners;
                let [p0, p1] = edge.map(|i| nodes[i as usize]);
                let k_a = owners[0].1;
                let n = geo[ta].outward_normal(k_a);
                let eid = edges.index(edge[0], edge[1]).unwrap();
                for x in &gauss.points {
                    let p = [(1.0 - x) * p0[0] + x * p1[0], (1.0 - x) * p0[1] + x * p1[1]];
                    let mut vals = Vec::new();
                    for &t in &[ta, tb] {
                        let rst = geo[t].barycentric(p);
                        let dofs: Vec<f64> = tris[t].iter().flat_map(|&i| node_dofs[i as usize]).collect();
                        let (v9, d9) = field(&N9Star::new(geo[t]).eval(rst), &dofs, n);
                        let mut d12 = dofs.clone();
                        for k in 0..3 {
                            let (i, j) = (tris[t][(k + 1) % 3], tris[t][(k + 2) % 3]);
                            d12.push(edge_dofs[edges.index(i, j).unwrap()]);
                        }
                        let (v12, dd12) = field(&N12::new(geo[t]).eval(rst), &d12, n);
                        vals.push([v9, d9, v12, dd12]);
                    }
                    for c in 0..4 {
                        assert!(
                            (vals[0][c] - vals[1][c]).abs() < 1e-10,
                            "trial {trial} edge {eid} comp {c}: {:?}",
                            vals
                        );
                    }
                }
            }
        }
    }
}
