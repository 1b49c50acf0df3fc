//! Prism meshes with a C¹ skin: P12 in the top layer, P6 below; displacement-only or mixed u–p with
//! a continuous P6 (nodal) pressure — the thesis's element (§16).
//!
//! **Node kinds.** A *skin node* is a top node of some prism and a bottom node of none. Prisms whose
//! three top nodes are skin nodes use P12 (isoparametric, needs the [`SkinChart`]); prisms with no skin
//! nodes use P6; anything else is rejected.
//!
//! **Global DOFs** (see [`C1DofLayout`]): nodes in index order; a skin node owns 9 DOFs
//! `[U_x, ∂U_x/∂u, ∂U_x/∂v, U_y, …, ∂U_z/∂v]`, any other node 3 DOFs `[U_x, U_y, U_z]`; with the
//! mixed formulation, the pressure of node `n` follows all displacement DOFs at `n_u + n`.
//!
//! **Pressure spaces and stability (measured, see `c1_elasticity_tests`).**
//! * `MixedElementPressure` (default): one constant pressure per prism. Plane-strain Lamé at
//!   ν = 0.5: second-order displacement convergence (max |Δu_r|/u_i = 1.3e-2, 3.2e-3, 8.0e-4 for
//!   16/32/64 segments), |ΔV|/V ≈ 1e-18, pressures bounded — with one P12 layer or P12 over P6 layers.
//! * `MixedNodalPressure` (the thesis's P12/P6 pairing, continuous P6 pressure): passes the patch and
//!   rigid-motion tests, but it is **not inf–sup stable** in our tests. With a single P12 layer at
//!   ν = 0.5 the pressure shows spurious modes that grow under refinement (max |p| 0.19 → 3.7 → 64 MPa
//!   where the true value is 5e-6 MPa) and the displacement locks (error ≈ 200 %). With P6 layers
//!   below it converges, slowly (31 %, 9 %, 2.8 %). Use it only for comparison with the thesis.
//! * `Displacement`: SPD, needs ν < 0.5 (thesis ch. 9 recommends ν = 0.49).
//!
//! Units as in [`super::elasticity`]: mm, N, MPa (E given in Pa).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::elasticity::{add_isotropic_block, Moduli};
use super::p12::{p12_element_matrix, P12Geometry, P12Values};
use super::p6::PrismValues;
use super::prism_mesh::PrismMesh;
use super::quadrature::{IntervalRule, PrismRule, TriangleRule};
use super::sparse::{
    assemble, mat_vec, DirichletSystem, ElementMatrix, Factorization, FactorizationKind, SparseMatrix,
};
use crate::{Error, Result};

/// The skin parametrisation needed by P12 prisms.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SkinChart {
    /// Per prism: `(u, v)` of its top nodes 3, 4, 5, counter-clockwise (ignored for P6 prisms).
    pub top_uv: Vec<[[f64; 2]; 3]>,
    /// Per node: `[∂x/∂u, ∂x/∂v]` in mm per parameter unit (read at skin nodes only).
    pub tangents_mm: Vec<[[f64; 3]; 2]>,
}

/// Variational formulation of the C¹ model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum C1Formulation {
    /// Displacement only (SPD, ν < 0.5).
    Displacement,
    /// Mixed u–p with continuous P6 pressure (the thesis's pairing; valid up to ν = 0.5; LU).
    MixedNodalPressure,
    /// Mixed u–p with one constant pressure per prism (valid up to ν = 0.5; LU). More robust than
    /// the nodal pressure in the P6 layers (see the Lamé table in the module docs).
    MixedElementPressure,
}

/// Parameters of the C¹ prism model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct C1ElasticityParams {
    /// Formulation. Default `MixedElementPressure` (stable; see the module docs).
    pub formulation: C1Formulation,
    /// Points per direction of the vertex-collapsed triangle rule for P12 prisms. Default 4, range 2..=10.
    pub triangle_quadrature_order: usize,
    /// Gauss–Legendre points through the thickness. Default 3, range 1..=6.
    pub thickness_gauss_points: usize,
}

impl Default for C1ElasticityParams {
    fn default() -> Self {
        Self {
            formulation: C1Formulation::MixedElementPressure,
            triangle_quadrature_order: 4,
            thickness_gauss_points: 3,
        }
    }
}

impl C1ElasticityParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !(2..=10).contains(&self.triangle_quadrature_order) {
            return Err(Error::invalid(format!(
                "triangle_quadrature_order {} must be in 2..=10",
                self.triangle_quadrature_order
            )));
        }
        if !(1..=6).contains(&self.thickness_gauss_points) {
            return Err(Error::invalid(format!(
                "thickness_gauss_points {} must be in 1..=6",
                self.thickness_gauss_points
            )));
        }
        Ok(())
    }
}

/// Element interpolation of one prism.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PrismKind {
    /// C¹ top, C⁰ bottom.
    P12,
    /// Linear.
    P6,
}

/// Global DOF numbering of a C¹ prism model.
#[derive(Clone, Debug, PartialEq)]
pub struct C1DofLayout {
    node_offset: Vec<usize>,
    skin: Vec<bool>,
    /// Interpolation of each prism.
    pub prism_kind: Vec<PrismKind>,
    /// Number of displacement DOFs.
    pub n_u: usize,
    /// Total DOFs (displacement, then one pressure per node when mixed).
    pub n_dofs: usize,
    formulation: C1Formulation,
}

impl C1DofLayout {
    /// Classifies nodes and prisms and numbers the DOFs.
    pub fn new(mesh: &PrismMesh, formulation: C1Formulation) -> Result<Self> {
        mesh.validate()?;
        let n = mesh.n_nodes();
        let (mut top, mut bottom) = (vec![false; n], vec![false; n]);
        for p in &mesh.prisms {
            for &i in &p[..3] {
                bottom[i as usize] = true;
            }
            for &i in &p[3..] {
                top[i as usize] = true;
            }
        }
        if let Some(i) = (0..n).find(|&i| !top[i] && !bottom[i]) {
            return Err(Error::invalid(format!("node {i} belongs to no prism; remove unused nodes")));
        }
        let skin: Vec<bool> = (0..n).map(|i| top[i] && !bottom[i]).collect();
        let mut prism_kind = Vec::with_capacity(mesh.n_prisms());
        for (e, p) in mesh.prisms.iter().enumerate() {
            let k = p[3..].iter().filter(|&&i| skin[i as usize]).count();
            prism_kind.push(match k {
                3 => PrismKind::P12,
                0 => PrismKind::P6,
                _ => {
                    return Err(Error::invalid(format!(
                    "prism {e} has {k} of 3 top nodes on the skin; a prism's top face must be all skin or all interior"
                )))
                }
            });
        }
        let mut node_offset = Vec::with_capacity(n);
        let mut next = 0;
        for &s in &skin {
            node_offset.push(next);
            next += if s { 9 } else { 3 };
        }
        let n_p = match formulation {
            C1Formulation::Displacement => 0,
            C1Formulation::MixedNodalPressure => n,
            C1Formulation::MixedElementPressure => mesh.n_prisms(),
        };
        Ok(Self { node_offset, skin, prism_kind, n_u: next, n_dofs: next + n_p, formulation })
    }

    /// Whether `node` is a skin (C¹) node.
    pub fn is_skin(&self, node: u32) -> bool {
        self.skin[node as usize]
    }

    /// DOF of displacement component `c` at `node`.
    pub fn value_dof(&self, node: u32, c: usize) -> usize {
        let o = self.node_offset[node as usize];
        if self.skin[node as usize] {
            o + 3 * c
        } else {
            o + c
        }
    }

    /// DOF of `∂U_c/∂u` (`d = 1`) or `∂U_c/∂v` (`d = 2`) at a skin node.
    pub fn derivative_dof(&self, node: u32, c: usize, d: usize) -> Option<usize> {
        (self.skin[node as usize] && (1..=2).contains(&d)).then(|| self.node_offset[node as usize] + 3 * c + d)
    }

    /// Value DOFs `[x, y, z]` of each listed node, flattened (for prescribing displacements).
    pub fn node_value_dofs(&self, nodes: &[u32]) -> Vec<usize> {
        nodes.iter().flat_map(|&n| (0..3).map(move |c| self.value_dof(n, c))).collect()
    }

    /// Pressure DOF of `node` (nodal-pressure formulation only).
    pub fn pressure_dof(&self, node: u32) -> Option<usize> {
        (self.formulation == C1Formulation::MixedNodalPressure).then(|| self.n_u + node as usize)
    }

    /// Pressure DOF of prism `e` (element-pressure formulation only).
    pub fn element_pressure_dof(&self, e: usize) -> Option<usize> {
        (self.formulation == C1Formulation::MixedElementPressure).then(|| self.n_u + e)
    }

    fn element_dofs(&self, e: usize, prism: &[u32; 6], kind: PrismKind) -> Vec<usize> {
        let mut dofs = Vec::with_capacity(42);
        match kind {
            PrismKind::P12 => {
                for c in 0..3 {
                    for &node in &prism[3..] {
                        dofs.push(self.value_dof(node, c));
                        dofs.push(self.node_offset[node as usize] + 3 * c + 1);
                        dofs.push(self.node_offset[node as usize] + 3 * c + 2);
                    }
                    for &node in &prism[..3] {
                        dofs.push(self.value_dof(node, c));
                    }
                }
            }
            PrismKind::P6 => {
                for &node in prism {
                    for c in 0..3 {
                        dofs.push(self.value_dof(node, c));
                    }
                }
            }
        }
        match self.formulation {
            C1Formulation::Displacement => {}
            C1Formulation::MixedNodalPressure => dofs.extend(prism.iter().map(|&n| self.n_u + n as usize)),
            C1Formulation::MixedElementPressure => dofs.push(self.n_u + e),
        }
        dofs
    }
}

struct Tabulation {
    triangle: TriangleRule,
    thickness: IntervalRule,
    p6: PrismRule,
}

impl Tabulation {
    fn new(params: &C1ElasticityParams) -> Result<Self> {
        Ok(Self {
            triangle: TriangleRule::vertex_collapsed(params.triangle_quadrature_order)?,
            thickness: IntervalRule::gauss_legendre(params.thickness_gauss_points)?,
            p6: PrismRule::new(2, params.thickness_gauss_points)?,
        })
    }
}

fn p12_geometry(mesh: &PrismMesh, chart: &SkinChart, e: usize) -> P12Geometry {
    let p = mesh.prisms[e];
    P12Geometry {
        nodes_mm: p.map(|n| mesh.nodes[n as usize]),
        top_uv: chart.top_uv[e],
        top_tangents_mm: [0, 1, 2].map(|k| chart.tangents_mm[p[3 + k] as usize]),
    }
}

/// `∫ div u dV` and `V` of one prism for a global DOF vector.
fn prism_volume_change(
    mesh: &PrismMesh,
    chart: &SkinChart,
    layout: &C1DofLayout,
    tab: &Tabulation,
    e: usize,
    u: &[f64],
) -> Result<(f64, f64)> {
    let kind = layout.prism_kind[e];
    let dofs = layout.element_dofs(e, &mesh.prisms[e], kind);
    let mut dv = 0.0;
    match kind {
        PrismKind::P12 => {
            let pv = P12Values::new(&p12_geometry(mesh, chart, e), &tab.triangle, &tab.thickness)?;
            for (g, w) in pv.gradients.iter().zip(&pv.jxw) {
                for c in 0..3 {
                    for (a, ga) in g.iter().enumerate() {
                        dv += w * ga[c] * u[dofs[12 * c + a]];
                    }
                }
            }
            Ok((dv, pv.volume()))
        }
        PrismKind::P6 => {
            let pv = PrismValues::new(&mesh.prisms[e].map(|n| mesh.nodes[n as usize]), &tab.p6)?;
            for (g, w) in pv.gradients.iter().zip(&pv.jxw) {
                for (a, ga) in g.iter().enumerate() {
                    for c in 0..3 {
                        dv += w * ga[c] * u[dofs[3 * a + c]];
                    }
                }
            }
            Ok((dv, pv.volume()))
        }
    }
}

/// Deviatoric displacement block plus one constant pressure (`K_up = −∫ div φ`, `K_pp = −V/κ`).
fn element_pressure_matrix(
    mesh: &PrismMesh,
    chart: &SkinChart,
    tab: &Tabulation,
    e: usize,
    kind: PrismKind,
    m: &Moduli,
) -> Result<Vec<f64>> {
    let dev_lambda = -2.0 * m.shear_mpa / 3.0;
    let wrap = |err: Error| Error::invalid(format!("prism {e}: {err}"));
    // (deviatoric block, ∫ ∂_c φ_a per local u DOF, volume)
    let (block, div, volume, nu) = match kind {
        PrismKind::P12 => {
            let pv = P12Values::new(&p12_geometry(mesh, chart, e), &tab.triangle, &tab.thickness).map_err(wrap)?;
            let block = p12_element_matrix(&pv, dev_lambda, m.shear_mpa, 0.0, false);
            let mut div = vec![0.0; 36];
            for (g, w) in pv.gradients.iter().zip(&pv.jxw) {
                for c in 0..3 {
                    for a in 0..12 {
                        div[12 * c + a] += w * g[a][c];
                    }
                }
            }
            (block, div, pv.volume(), 36)
        }
        PrismKind::P6 => {
            let pv = PrismValues::new(&mesh.prisms[e].map(|n| mesh.nodes[n as usize]), &tab.p6).map_err(wrap)?;
            let mut block = vec![0.0; 18 * 18];
            add_isotropic_block(&mut block, 18, &pv, dev_lambda, m.shear_mpa);
            let mut div = vec![0.0; 18];
            for (g, w) in pv.gradients.iter().zip(&pv.jxw) {
                for a in 0..6 {
                    for c in 0..3 {
                        div[3 * a + c] += w * g[a][c];
                    }
                }
            }
            (block, div, pv.volume(), 18)
        }
    };
    let n = nu + 1;
    let mut k = vec![0.0; n * n];
    for i in 0..nu {
        k[i * n..i * n + nu].copy_from_slice(&block[i * nu..(i + 1) * nu]);
        k[i * n + nu] = -div[i];
        k[nu * n + i] = -div[i];
    }
    k[nu * n + nu] = -volume * m.inverse_bulk_per_mpa;
    Ok(k)
}

/// Assembles the global matrix of the C¹ model (elements in parallel, deterministic scatter).
pub fn assemble_c1_elasticity(
    mesh: &PrismMesh,
    chart: &SkinChart,
    params: &C1ElasticityParams,
) -> Result<(SparseMatrix, C1DofLayout)> {
    params.validate()?;
    let layout = C1DofLayout::new(mesh, params.formulation)?;
    if chart.top_uv.len() != mesh.n_prisms() || chart.tangents_mm.len() != mesh.n_nodes() {
        return Err(Error::invalid(format!(
            "skin chart has {} top (u, v) triples and {} tangent pairs for {} prisms and {} nodes",
            chart.top_uv.len(),
            chart.tangents_mm.len(),
            mesh.n_prisms(),
            mesh.n_nodes()
        )));
    }
    let tab = Tabulation::new(params)?;
    let mixed = params.formulation == C1Formulation::MixedNodalPressure;
    let element_pressure = params.formulation == C1Formulation::MixedElementPressure;
    let elements: Vec<ElementMatrix> = (0..mesh.n_prisms())
        .into_par_iter()
        .map(|e| {
            let (y, nu) = (mesh.youngs_modulus_pa[e], mesh.poisson_ratio[e]);
            if params.formulation == C1Formulation::Displacement && !(nu < 0.5) {
                return Err(Error::invalid(format!(
                    "prism {e}: displacement formulation needs ν < 0.5 (got {nu}); use MixedNodalPressure"
                )));
            }
            let m = Moduli::new(y, nu);
            let kind = layout.prism_kind[e];
            if element_pressure {
                return Ok(ElementMatrix {
                    dofs: layout.element_dofs(e, &mesh.prisms[e], kind),
                    values: element_pressure_matrix(mesh, chart, &tab, e, kind, &m)?,
                });
            }
            let values = match kind {
                PrismKind::P12 => {
                    let pv = P12Values::new(&p12_geometry(mesh, chart, e), &tab.triangle, &tab.thickness)
                        .map_err(|err| Error::invalid(format!("prism {e}: {err}")))?;
                    p12_element_matrix(&pv, m.lame_lambda_mpa, m.shear_mpa, m.inverse_bulk_per_mpa, mixed)
                }
                PrismKind::P6 => {
                    let pv = PrismValues::new(&mesh.prisms[e].map(|n| mesh.nodes[n as usize]), &tab.p6)
                        .map_err(|err| Error::invalid(format!("prism {e}: {err}")))?;
                    let n = if mixed { 24 } else { 18 };
                    let mut k = vec![0.0; n * n];
                    let lambda = if mixed { -2.0 * m.shear_mpa / 3.0 } else { m.lame_lambda_mpa };
                    add_isotropic_block(&mut k, n, &pv, lambda, m.shear_mpa);
                    if mixed {
                        for ((g, h), w) in pv.gradients.iter().zip(&pv.values).zip(&pv.jxw) {
                            for a in 0..6 {
                                for c in 0..3 {
                                    for (p, hp) in h.iter().enumerate() {
                                        let v = -w * g[a][c] * hp;
                                        k[(3 * a + c) * n + 18 + p] += v;
                                        k[(18 + p) * n + 3 * a + c] += v;
                                    }
                                }
                            }
                            for (p, hp) in h.iter().enumerate() {
                                for (q, hq) in h.iter().enumerate() {
                                    k[(18 + p) * n + 18 + q] -= w * m.inverse_bulk_per_mpa * hp * hq;
                                }
                            }
                        }
                    }
                    k
                }
            };
            Ok(ElementMatrix { dofs: layout.element_dofs(e, &mesh.prisms[e], kind), values })
        })
        .collect::<Result<_>>()?;
    Ok((assemble(layout.n_dofs, &elements)?, layout))
}

/// Result of a C¹ model solve.
#[derive(Clone, Debug, PartialEq)]
pub struct C1Solution {
    /// All global DOFs (layout of [`C1DofLayout`]).
    pub dofs: Vec<f64>,
    /// Nodal displacement values (mm).
    pub displacement_mm: Vec<[f64; 3]>,
    /// Pressure (MPa): per node (nodal formulation), per prism (element formulation), or empty.
    pub pressure_mpa: Vec<f64>,
    /// Linearised volume change `∫ div u dV` (mm³), whole mesh.
    pub volume_change_mm3: f64,
    /// Rest volume (mm³).
    pub volume_mm3: f64,
    /// `‖r_U‖` of the reduced system (N).
    pub residual_u: f64,
    /// `‖r_P‖` of the reduced system.
    pub residual_p: f64,
}

/// A factorised C¹ model for one set of prescribed DOFs.
pub struct C1ElasticModel {
    mesh: PrismMesh,
    chart: SkinChart,
    params: C1ElasticityParams,
    /// DOF layout (use it to build prescribed DOF lists).
    pub layout: C1DofLayout,
    system: DirichletSystem,
    factorization: Factorization,
}

impl std::fmt::Debug for C1ElasticModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("C1ElasticModel")
            .field("n_dofs", &self.layout.n_dofs)
            .field("formulation", &self.params.formulation)
            .finish_non_exhaustive()
    }
}

impl C1ElasticModel {
    /// Assembles, eliminates the prescribed global DOFs and factorises (Cholesky or LU).
    pub fn new(
        mesh: &PrismMesh,
        chart: &SkinChart,
        prescribed_dofs: &[usize],
        params: &C1ElasticityParams,
    ) -> Result<Self> {
        let (k, layout) = assemble_c1_elasticity(mesh, chart, params)?;
        if let Some(d) = prescribed_dofs.iter().find(|&&d| d >= layout.n_u) {
            return Err(Error::invalid(format!(
                "prescribed DOF {d} is not a displacement DOF (< {}); pressures are never prescribed",
                layout.n_u
            )));
        }
        let system = DirichletSystem::new(&k, prescribed_dofs)?;
        let kind = match params.formulation {
            C1Formulation::Displacement => FactorizationKind::Cholesky,
            C1Formulation::MixedNodalPressure | C1Formulation::MixedElementPressure => FactorizationKind::Lu,
        };
        let factorization = Factorization::new(system.k_ff(), kind)?;
        Ok(Self { mesh: mesh.clone(), chart: chart.clone(), params: params.clone(), layout, system, factorization })
    }

    /// Solves for the prescribed values (order of `prescribed_dofs`).
    pub fn solve(&self, values: &[f64]) -> Result<C1Solution> {
        let rhs = self.system.reduced_rhs(&[], values)?;
        let u_f = self.factorization.solve(&rhs)?;
        let r = mat_vec(self.system.k_ff(), &u_f);
        let (mut ru, mut rp) = (0.0, 0.0);
        for ((&g, a), b) in self.system.free_dofs().iter().zip(&r).zip(&rhs) {
            if g < self.layout.n_u {
                ru += (a - b) * (a - b);
            } else {
                rp += (a - b) * (a - b);
            }
        }
        let dofs = self.system.expand(&u_f, values);
        let l = &self.layout;
        let displacement_mm =
            (0..self.mesh.n_nodes() as u32).map(|n| [0, 1, 2].map(|c| dofs[l.value_dof(n, c)])).collect();
        let pressure_mpa = dofs[l.n_u..].to_vec();
        let tab = Tabulation::new(&self.params)?;
        let per: Vec<(f64, f64)> = (0..self.mesh.n_prisms())
            .into_par_iter()
            .map(|e| prism_volume_change(&self.mesh, &self.chart, l, &tab, e, &dofs))
            .collect::<Result<_>>()?;
        Ok(C1Solution {
            displacement_mm,
            pressure_mpa,
            volume_change_mm3: per.iter().map(|x| x.0).sum(),
            volume_mm3: per.iter().map(|x| x.1).sum(),
            residual_u: ru.sqrt(),
            residual_p: rp.sqrt(),
            dofs,
        })
    }
}
