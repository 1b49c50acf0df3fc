//! Plate–membrane surface element (eqs. 3.54–3.62, 4.28–4.33) with N9* (default) or N12.
//!
//! Per Cartesian component ω of the surface displacement and per triangle `m`:
//!
//! ```text
//! K^(m) = ∫ ( (D1Φ)ᵀ α̂ (D1Φ) + (D2Φ)ᵀ β̂ (D2Φ) ) du dv,   F^(m) = ∫ Φ f du dv
//! D1Φ = [Φ_u; Φ_v],  D2Φ = [Φ_uu; Φ_uv; Φ_vv],  α̂ = [[α11, α12], [α12, α22]],  β̂ = diag(β11, 2β12, β22)
//! ```
//!
//! which is the stationarity condition `K a = F` of `Π = ∫ α|∇ω|² + β(ω_uu² + 2ω_uv² + ω_vv²) − 2fω`,
//! i.e. the strong form `β∇⁴ω − αΔω = f` for scalar α, β. The same `K` serves the x, y and z
//! right-hand sides ([`PlateMembraneModel::solve_many`]).
//!
//! Global DOFs: `3·node + d` with `d = 0` (ω), `1` (ω_u), `2` (ω_v); for N12 additionally one DOF
//! per edge at `3·n_nodes + edge` (the derivative along the global edge normal, eq. 4.23).
//!
//! Quadrature: the second derivatives of the rational blends have direction-dependent limits at the
//! vertices, so symmetric rules converge only algebraically (degree 8: 4 % error in `K`, degree 30:
//! 5e-4). We use [`TriangleRule::vertex_collapsed`] (six Duffy sub-triangles collapsed at the
//! vertices), which converges spectrally: relative error in `K` 1.4e-2, 5.7e-4, 2.5e-5, 7.1e-7 for
//! 2, 3, 4, 5 points per direction (test `quadrature_convergence_of_the_rational_element`).

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::barycentric::ParamTriangle;
use super::jet::Jet2;
use super::quadrature::TriangleRule;
use super::sparse::{assemble, DirichletSystem, ElementMatrix, Factorization, FactorizationKind, SparseMatrix};
use super::triangle_shape::{N9Star, N12};
use crate::{Error, Result};

/// Which C¹ triangle to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SurfaceElement {
    /// 9 nodal DOFs, averaged cross-boundary derivatives (eq. 4.27; the thesis's choice).
    #[serde(rename = "n9star")]
    N9Star,
    /// 9 nodal + 3 edge-midpoint DOFs (eq. 4.24).
    #[serde(rename = "n12")]
    N12,
}

/// Parameters of the plate–membrane model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlateMembraneParams {
    /// Shape-function set. Default `N9Star`.
    pub element: SurfaceElement,
    /// Gauss points per direction of the vertex-collapsed rule (6n² points per triangle).
    /// Default 5 (relative stiffness error ≈ 1e-6), range 2..=16.
    pub quadrature_order: usize,
}

impl Default for PlateMembraneParams {
    fn default() -> Self {
        Self { element: SurfaceElement::N9Star, quadrature_order: 5 }
    }
}

impl PlateMembraneParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !(2..=16).contains(&self.quadrature_order) {
            return Err(Error::invalid(format!(
                "quadrature_order {} must be in 2..=16 (5 recommended)",
                self.quadrature_order
            )));
        }
        Ok(())
    }
}

/// A triangulated parameter domain with per-triangle stretching and bending tensors.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfaceMesh {
    /// Node parameters `(u, v)` (e.g. `(φ, z)`).
    pub nodes_uv: Vec<[f64; 2]>,
    /// Counter-clockwise triangles in `(u, v)`.
    pub triangles: Vec<[u32; 3]>,
    /// Stretching tensor per triangle `(α11, α12, α22)`, positive semidefinite.
    pub alpha: Vec<[f64; 3]>,
    /// Bending tensor per triangle `(β11, β12, β22)`, each ≥ 0.
    pub beta: Vec<[f64; 3]>,
}

impl SurfaceMesh {
    /// Checks sizes, indices and tensor ranges.
    pub fn validate(&self) -> Result<()> {
        let Self { nodes_uv, triangles, alpha, beta } = self;
        if triangles.is_empty() {
            return Err(Error::invalid("surface mesh has no triangles"));
        }
        if alpha.len() != triangles.len() || beta.len() != triangles.len() {
            return Err(Error::invalid(format!(
                "{} triangles but {} α and {} β tensors; give one of each per triangle",
                triangles.len(),
                alpha.len(),
                beta.len()
            )));
        }
        for (t, tri) in triangles.iter().enumerate() {
            if tri.iter().any(|&i| i as usize >= nodes_uv.len()) {
                return Err(Error::invalid(format!("triangle {t} references a node ≥ {}", nodes_uv.len())));
            }
            let [a11, a12, a22] = alpha[t];
            if !(a11 >= 0.0 && a22 >= 0.0 && a11 * a22 >= a12 * a12)
                || beta[t].iter().any(|b| !(*b >= 0.0 && b.is_finite()))
            {
                return Err(Error::invalid(format!(
                    "triangle {t}: α {:?} must be positive semidefinite and β {:?} non-negative",
                    alpha[t], beta[t]
                )));
            }
        }
        Ok(())
    }
}

/// Owners of one edge: `(triangle, local edge k)`.
type EdgeOwners = Vec<(usize, usize)>;

/// Unique edges of a triangle list, numbered in order of first appearance.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EdgeTable {
    index: BTreeMap<(u32, u32), usize>,
    /// Per edge: sorted node pair and owners `(triangle, local edge k)`.
    edges: Vec<([u32; 2], EdgeOwners)>,
}

impl EdgeTable {
    /// Builds the table; local edge `k` of a triangle joins its vertices `k+1` and `k+2`.
    pub fn new(triangles: &[[u32; 3]]) -> Self {
        let mut table = Self::default();
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                let key = (a.min(b), a.max(b));
                let next = table.edges.len();
                let e = *table.index.entry(key).or_insert(next);
                if e == next {
                    table.edges.push(([key.0, key.1], Vec::new()));
                }
                table.edges[e].1.push((t, k));
            }
        }
        table
    }
    /// Number of edges.
    pub fn len(&self) -> usize {
        self.edges.len()
    }
    /// Whether there are no edges.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }
    /// Index of the edge joining `a` and `b`.
    pub fn index(&self, a: u32, b: u32) -> Option<usize> {
        self.index.get(&(a.min(b), a.max(b))).copied()
    }
    /// Edges with exactly two owners.
    pub fn interior_edges(&self) -> impl Iterator<Item = ([u32; 2], [(usize, usize); 2])> + '_ {
        self.edges.iter().filter(|(_, o)| o.len() == 2).map(|(e, o)| (*e, [o[0], o[1]]))
    }
    /// Edges with one owner (the mesh boundary), as sorted node pairs.
    pub fn boundary_edges(&self) -> impl Iterator<Item = (usize, [u32; 2])> + '_ {
        self.edges.iter().enumerate().filter(|(_, (_, o))| o.len() == 1).map(|(i, (e, _))| (i, *e))
    }
}

/// The global DOF layout of a surface model.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceDofs {
    /// Shape-function set.
    pub element: SurfaceElement,
    /// Number of mesh nodes.
    pub n_nodes: usize,
    /// Edge numbering (edge DOFs for N12).
    pub edges: EdgeTable,
}

impl SurfaceDofs {
    /// Total DOFs per Cartesian component.
    pub fn n_dofs(&self) -> usize {
        match self.element {
            SurfaceElement::N9Star => 3 * self.n_nodes,
            SurfaceElement::N12 => 3 * self.n_nodes + self.edges.len(),
        }
    }
    /// DOF `d` (0 ω, 1 ω_u, 2 ω_v) of `node`.
    pub fn node_dof(&self, node: u32, d: usize) -> usize {
        3 * node as usize + d
    }
    /// Edge DOF (N12 only) of the edge joining `a` and `b`.
    pub fn edge_dof(&self, a: u32, b: u32) -> Option<usize> {
        match self.element {
            SurfaceElement::N9Star => None,
            SurfaceElement::N12 => self.edges.index(a, b).map(|e| 3 * self.n_nodes + e),
        }
    }
    /// Local-to-global DOFs of a triangle, in the element's local order.
    pub fn element_dofs(&self, tri: &[u32; 3]) -> Vec<usize> {
        let mut dofs: Vec<usize> = tri.iter().flat_map(|&n| (0..3).map(move |d| 3 * n as usize + d)).collect();
        if self.element == SurfaceElement::N12 {
            for k in 0..3 {
                dofs.extend(self.edge_dof(tri[(k + 1) % 3], tri[(k + 2) % 3]));
            }
        }
        dofs
    }
}

fn shape_values(element: SurfaceElement, tri: ParamTriangle) -> Box<dyn Fn([f64; 3]) -> Vec<Jet2>> {
    match element {
        SurfaceElement::N9Star => {
            let s = N9Star::new(tri);
            Box::new(move |p| s.eval(p).to_vec())
        }
        SurfaceElement::N12 => {
            let s = N12::new(tri);
            Box::new(move |p| s.eval(p).to_vec())
        }
    }
}

/// Element stiffness (eq. 3.60/4.32), row-major `n × n` with `n` = 9 (N9*) or 12 (N12).
pub fn plate_element_matrix(
    tri: ParamTriangle,
    alpha: [f64; 3],
    beta: [f64; 3],
    element: SurfaceElement,
    rule: &TriangleRule,
) -> Vec<f64> {
    let eval = shape_values(element, tri);
    let n = match element {
        SurfaceElement::N9Star => 9,
        SurfaceElement::N12 => 12,
    };
    let mut k = vec![0.0; n * n];
    let [a11, a12, a22] = alpha;
    let [b11, b12, b22] = beta;
    for (p, w) in rule.points.iter().zip(&rule.weights) {
        let f = eval(*p);
        let jxw = w * 2.0 * tri.area;
        for i in 0..n {
            for j in 0..n {
                let (fi, fj) = (f[i], f[j]);
                let s = a11 * fi.du * fj.du + a12 * (fi.du * fj.dv + fi.dv * fj.du) + a22 * fi.dv * fj.dv;
                let b = b11 * fi.duu * fj.duu + 2.0 * b12 * fi.duv * fj.duv + b22 * fi.dvv * fj.dvv;
                k[i * n + j] += jxw * (s + b);
            }
        }
    }
    k
}

fn triangle(mesh: &SurfaceMesh, t: usize) -> Result<ParamTriangle> {
    ParamTriangle::new(mesh.triangles[t].map(|i| mesh.nodes_uv[i as usize]))
        .map_err(|e| Error::invalid(format!("triangle {t}: {e}")))
}

/// Assembles the global stiffness (one component) and returns the DOF layout.
pub fn assemble_plate_membrane(
    mesh: &SurfaceMesh,
    params: &PlateMembraneParams,
) -> Result<(SparseMatrix, SurfaceDofs)> {
    mesh.validate()?;
    params.validate()?;
    let rule = TriangleRule::vertex_collapsed(params.quadrature_order)?;
    let dofs =
        SurfaceDofs { element: params.element, n_nodes: mesh.nodes_uv.len(), edges: EdgeTable::new(&mesh.triangles) };
    let elements: Vec<ElementMatrix> = (0..mesh.triangles.len())
        .into_par_iter()
        .map(|t| {
            let tri = triangle(mesh, t)?;
            Ok(ElementMatrix {
                dofs: dofs.element_dofs(&mesh.triangles[t]),
                values: plate_element_matrix(tri, mesh.alpha[t], mesh.beta[t], params.element, &rule),
            })
        })
        .collect::<Result<_>>()?;
    Ok((assemble(dofs.n_dofs(), &elements)?, dofs))
}

/// Consistent load `F = ∫ Φ f du dv` (eq. 3.61/4.33) for a distributed load `f(u, v)`.
pub fn consistent_load(
    mesh: &SurfaceMesh,
    dofs: &SurfaceDofs,
    params: &PlateMembraneParams,
    f: impl Fn([f64; 2]) -> f64 + Sync,
) -> Result<Vec<f64>> {
    let rule = TriangleRule::vertex_collapsed(params.quadrature_order)?;
    let per: Vec<(Vec<usize>, Vec<f64>)> = (0..mesh.triangles.len())
        .into_par_iter()
        .map(|t| {
            let tri = triangle(mesh, t)?;
            let eval = shape_values(params.element, tri);
            let ld = dofs.element_dofs(&mesh.triangles[t]);
            let mut fe = vec![0.0; ld.len()];
            for (p, w) in rule.points.iter().zip(&rule.weights) {
                let fv = f(tri.point(*p)) * w * 2.0 * tri.area;
                for (x, s) in fe.iter_mut().zip(eval(*p)) {
                    *x += fv * s.v;
                }
            }
            Ok((ld, fe))
        })
        .collect::<Result<_>>()?;
    let mut load = vec![0.0; dofs.n_dofs()];
    for (ld, fe) in per {
        for (d, v) in ld.iter().zip(fe) {
            load[*d] += v;
        }
    }
    Ok(load)
}

/// Evaluates the interpolant `ω` (with derivatives) of a solution inside triangle `t`.
pub fn evaluate_surface(
    mesh: &SurfaceMesh,
    dofs: &SurfaceDofs,
    solution: &[f64],
    t: usize,
    rst: [f64; 3],
) -> Result<Jet2> {
    let tri = triangle(mesh, t)?;
    let f = shape_values(dofs.element, tri)(rst);
    Ok(dofs.element_dofs(&mesh.triangles[t]).iter().zip(f).fold(Jet2::default(), |acc, (&d, s)| acc + s * solution[d]))
}

/// A factorised plate–membrane system for a fixed set of prescribed DOFs.
#[derive(Debug)]
pub struct PlateMembraneModel {
    /// DOF layout.
    pub dofs: SurfaceDofs,
    system: DirichletSystem,
    factorization: Factorization,
}

impl PlateMembraneModel {
    /// Assembles, eliminates `constrained_dofs` and factorises (Cholesky; K is SPD once rigid
    /// translation — and for β-only, tilt — is constrained).
    pub fn new(mesh: &SurfaceMesh, params: &PlateMembraneParams, constrained_dofs: &[usize]) -> Result<Self> {
        let (k, dofs) = assemble_plate_membrane(mesh, params)?;
        let system = DirichletSystem::new(&k, constrained_dofs)?;
        let factorization = Factorization::new(system.k_ff(), FactorizationKind::Cholesky).map_err(|e| {
            Error::Numerical(format!("{e} (fix enough DOFs to remove rigid translation of the surface)"))
        })?;
        Ok(Self { dofs, system, factorization })
    }

    /// Solves one system per right-hand side (e.g. the x, y, z components) with one factorisation.
    ///
    /// `loads[c]` has `n_dofs` entries (or is empty); `values[c]` one entry per constrained DOF.
    pub fn solve_many(&self, loads: &[Vec<f64>], values: &[Vec<f64>]) -> Result<Vec<Vec<f64>>> {
        if loads.len() != values.len() {
            return Err(Error::invalid(format!(
                "{} load vectors but {} prescribed-value vectors",
                loads.len(),
                values.len()
            )));
        }
        let rhs: Vec<Vec<f64>> =
            loads.iter().zip(values).map(|(l, v)| self.system.reduced_rhs(l, v)).collect::<Result<_>>()?;
        let sol = self.factorization.solve_many(&rhs)?;
        Ok(sol.iter().zip(values).map(|(u, v)| self.system.expand(u, v)).collect())
    }
}

/// Structured `n × n` grid on `[0, a]²` (nodes row-major, `(n+1)²`), each cell split by its
/// `(i, j)–(i+1, j+1)` diagonal into two CCW triangles.
pub fn structured_square_mesh(n: usize, a: f64) -> (Vec<[f64; 2]>, Vec<[u32; 3]>) {
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let nodes =
        (0..=n).flat_map(|j| (0..=n).map(move |i| [a * i as f64 / n as f64, a * j as f64 / n as f64])).collect();
    let mut tris = Vec::new();
    for j in 0..n {
        for i in 0..n {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (nodes, tris)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn square(n: usize, alpha: f64, beta: f64) -> SurfaceMesh {
        let (nodes_uv, triangles) = structured_square_mesh(n, 1.0);
        let nt = triangles.len();
        SurfaceMesh { nodes_uv, triangles, alpha: vec![[alpha, 0.0, alpha]; nt], beta: vec![[beta; 3]; nt] }
    }

    fn boundary(n: usize) -> impl Fn(usize) -> (bool, bool) {
        // (on a u = const side, on a v = const side)
        move |node: usize| {
            let (i, j) = (node % (n + 1), node / (n + 1));
            (i == 0 || i == n, j == 0 || j == n)
        }
    }

    /// Centre deflection of the clamped plate (β only) or the membrane (α only).
    fn centre(n: usize, element: SurfaceElement, case: &str) -> f64 {
        let (alpha, beta) = if case == "membrane" { (1.0, 0.0) } else { (0.0, 1.0) };
        let mesh = square(n, alpha, beta);
        let params = PlateMembraneParams { element, ..Default::default() };
        let on_b = boundary(n);
        let (_, dofs) = assemble_plate_membrane(&mesh, &params).unwrap();
        let mut fixed = Vec::new();
        for node in 0..mesh.nodes_uv.len() {
            let (bu, bv) = on_b(node);
            if !(bu || bv) {
                continue;
            }
            fixed.push(dofs.node_dof(node as u32, 0));
            if case == "membrane" {
                // ω = 0 along the side ⇒ its tangential derivative vanishes too.
                if bv {
                    fixed.push(dofs.node_dof(node as u32, 1));
                }
                if bu {
                    fixed.push(dofs.node_dof(node as u32, 2));
                }
            } else {
                fixed.push(dofs.node_dof(node as u32, 1));
                fixed.push(dofs.node_dof(node as u32, 2));
            }
        }
        if case != "membrane" {
            // Clamped: the normal derivative also vanishes at the edge midpoints (N12 DOFs).
            fixed.extend(dofs.edges.boundary_edges().filter_map(|(_, e)| dofs.edge_dof(e[0], e[1])));
        }
        let model = PlateMembraneModel::new(&mesh, &params, &fixed).unwrap();
        let centre_node = (n / 2) * (n + 1) + n / 2;
        let load = if case == "point" {
            let mut l = vec![0.0; model.dofs.n_dofs()];
            l[model.dofs.node_dof(centre_node as u32, 0)] = 1.0;
            l
        } else {
            consistent_load(&mesh, &model.dofs, &params, |_| 1.0).unwrap()
        };
        let u = model.solve_many(&[load], &[vec![0.0; fixed.len()]]).unwrap();
        u[0][model.dofs.node_dof(centre_node as u32, 0)]
    }

    #[test]
    fn element_stiffness_is_symmetric_psd_with_the_expected_null_space() {
        let tri = ParamTriangle::new([[0.0, 0.0], [2.0, 1.0 / 3.0], [0.5, 1.0]]).unwrap();
        let rule = TriangleRule::vertex_collapsed(5).unwrap();
        for element in [SurfaceElement::N9Star, SurfaceElement::N12] {
            let n = if element == SurfaceElement::N9Star { 9 } else { 12 };
            // (α, β, expected zero modes): constants only; constants + linears (plate).
            for (alpha, beta, zeros) in [([1.0, 0.2, 0.8], [0.5, 0.3, 0.7], 1), ([0.0; 3], [1.0; 3], 3)] {
                let k = plate_element_matrix(tri, alpha, beta, element, &rule);
                let m = DMatrix::from_row_slice(n, n, &k);
                assert!((&m - m.transpose()).abs().max() < 1e-12 * m.abs().max());
                let e = m.symmetric_eigen().eigenvalues;
                let tol = 1e-9 * e.max();
                assert!(e.iter().all(|v| *v > -tol), "{element:?}: {e}");
                assert_eq!(e.iter().filter(|v| v.abs() < tol).count(), zeros, "{element:?} β={beta:?}: {e}");
            }
        }
    }

    #[test]
    #[ignore = "diagnostic: prints quadrature convergence of the rational element"]
    fn quadrature_convergence_of_the_rational_element() {
        let tri = ParamTriangle::new([[0.0, 0.0], [2.0, 1.0 / 3.0], [0.5, 1.0]]).unwrap();
        let reference = plate_element_matrix(
            tri,
            [1.0, 0.0, 1.0],
            [1.0; 3],
            SurfaceElement::N9Star,
            &TriangleRule::vertex_collapsed(16).unwrap(),
        );
        let scale = reference.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let diff = |rule: TriangleRule| {
            let k = plate_element_matrix(tri, [1.0, 0.0, 1.0], [1.0; 3], SurfaceElement::N9Star, &rule);
            k.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale
        };
        for d in [4, 5, 8, 14, 20, 30] {
            eprintln!(
                "symmetric/collapsed degree {d}: rel. max diff {:.3e}",
                diff(TriangleRule::with_degree(d).unwrap())
            );
        }
        for n in [2, 3, 4, 5, 6, 8] {
            eprintln!("vertex-collapsed n={n}: rel. max diff {:.3e}", diff(TriangleRule::vertex_collapsed(n).unwrap()));
        }
    }

    #[test]
    fn default_quadrature_is_converged_for_the_rational_elements() {
        let tri = ParamTriangle::new([[0.0, 0.0], [2.0, 1.0 / 3.0], [0.5, 1.0]]).unwrap();
        let order = PlateMembraneParams::default().quadrature_order;
        for element in [SurfaceElement::N9Star, SurfaceElement::N12] {
            let k = plate_element_matrix(
                tri,
                [1.0, 0.0, 1.0],
                [1.0; 3],
                element,
                &TriangleRule::vertex_collapsed(order).unwrap(),
            );
            let kr = plate_element_matrix(
                tri,
                [1.0, 0.0, 1.0],
                [1.0; 3],
                element,
                &TriangleRule::vertex_collapsed(12).unwrap(),
            );
            let scale = kr.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let diff = k.iter().zip(&kr).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(diff < 1e-5 * scale, "{element:?}: {diff} / {scale}");
        }
    }

    #[test]
    fn membrane_and_clamped_plate_benchmarks_converge_to_the_series_solutions() {
        // −Δw = 1: w(½,½) = 0.0736713; ∇⁴w = 1 clamped: 0.00126532; unit point load: 0.0056114
        // (Timoshenko prints 0.00560). Tolerances are the measured n = 16 errors with ~40 % margin;
        // the 8 → 16 error ratio must show at least second-order convergence (≥ 3.3).
        for (element, tol) in
            [(SurfaceElement::N9Star, [1e-5, 1.5e-2, 2.7e-2]), (SurfaceElement::N12, [1e-5, 1.1e-3, 7e-3])]
        {
            for ((case, exact), tol) in
                [("membrane", 0.073_671_3), ("uniform", 0.001_265_32), ("point", 0.005_611_4)].iter().zip(tol)
            {
                let e8 = (centre(8, element, case) / exact - 1.0).abs();
                let e16 = (centre(16, element, case) / exact - 1.0).abs();
                assert!(e16 < tol, "{element:?} {case}: rel. error {e16}");
                if *case != "membrane" {
                    assert!(e8 / e16 > 3.3, "{element:?} {case}: {e8} → {e16}");
                }
            }
        }
    }

    /// Prints the table, then asserts the observed orders of the centre deflection (measured
    /// rates for n = 4 → 8 → 16 → 32 in the comments):
    /// - clamped plate, uniform load: N9* second order (2.03, 2.06 asserted ≥ 1.8 and ≤ 2.3),
    ///   N12 approaching fourth (3.62, 3.82 asserted ≥ 3.4);
    /// - clamped plate, point load (r² log r at the load): N9* 1.79, 1.85 (asserted ≥ 1.6),
    ///   N12 2.24, 2.20 (asserted ≥ 1.9); at n = 32 N12 is ≥ 3× more accurate than N9* for both
    ///   loads (measured 49× and 5×);
    /// - membrane: far above second order from n = 2 to 8 (N9* 4.55, 7.35; N12 3.98, 5.33;
    ///   asserted ≥ 3.5); the table's rate then collapses only because its 7-digit reference
    ///   0.0736713 is itself off by 7.2e-7: against the series value 0.07367135328 the n = 32
    ///   error is below 3e-7 (measured ≈ 9e-8 for both elements).
    #[test]
    #[ignore = "convergence study (~20 s); run with --ignored --nocapture for the table"]
    fn plate_membrane_convergence_table() {
        let ns = [2, 4, 8, 16, 32];
        let mut finest = std::collections::HashMap::new();
        for element in [SurfaceElement::N9Star, SurfaceElement::N12] {
            for (case, exact) in [("membrane", 0.073_671_3), ("uniform", 0.001_265_32), ("point", 0.005_611_4)] {
                let mut last: Option<f64> = None;
                let mut rates = vec![];
                let mut w32 = 0.0;
                for n in ns {
                    let w = centre(n, element, case);
                    let err = (w / exact - 1.0).abs();
                    let rate = last.map(|l| (l / err).log2());
                    eprintln!("{element:?} {case:<8} n={n:<3} w={w:.7e} rel.err={err:.3e} rate={rate:?}");
                    last = Some(err);
                    rates.extend(rate);
                    w32 = w;
                }
                // rates[k] is the rate from ns[k] to ns[k + 1].
                let (lo, hi) = match (element, case) {
                    (SurfaceElement::N9Star, "uniform") => (1.8, 2.3),
                    (SurfaceElement::N12, "uniform") => (3.4, 4.3),
                    (SurfaceElement::N9Star, "point") => (1.6, 2.3),
                    (SurfaceElement::N12, "point") => (1.9, 2.6),
                    _ => (3.5, f64::INFINITY),
                };
                let asserted = if case == "membrane" { &rates[0..2] } else { &rates[2..4] };
                assert!(asserted.iter().all(|r| (lo..=hi).contains(r)), "{element:?} {case}: rates {rates:?}");
                if case == "membrane" {
                    let series = 0.073_671_353_28;
                    let err = (w32 / series - 1.0).abs();
                    assert!(err < 3e-7, "{element:?} membrane n=32: rel. error {err} against the series value");
                }
                finest.insert((element == SurfaceElement::N12, case), last.unwrap());
            }
        }
        for case in ["uniform", "point"] {
            let (n9, n12) = (finest[&(false, case)], finest[&(true, case)]);
            assert!(n12 * 3.0 <= n9, "{case} at n=32: N12 {n12} vs N9* {n9}");
        }
    }

    #[test]
    fn surface_parameters_and_meshes_are_validated() {
        let mut mesh = square(2, 1.0, 1.0);
        mesh.alpha[0] = [1.0, 2.0, 1.0];
        assert!(mesh.validate().is_err());
        let bad = PlateMembraneParams { quadrature_order: 1, ..Default::default() };
        assert!(bad.validate().is_err());
    }
}
