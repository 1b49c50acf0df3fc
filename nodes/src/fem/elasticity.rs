//! 3D linear elasticity on P6 prisms: displacement-only and mixed u–p (eqs. 3.78–3.86, 4.36–4.56).
//!
//! **Formulations.**
//! * [`Formulation::Displacement`]: `K = ∫ Bᵀ C B dV`, `C = λ m mᵀ + G diag(2,2,2,1,1,1)`; SPD once
//!   rigid motion is constrained; valid for `ν < 0.5` but locks as `ν → 0.5` (the thesis recommends
//!   it with `ν = 0.49`, §22).
//! * [`Formulation::MixedConstantPressure`]: P6 displacement with one pressure per prism (the
//!   fallback pairing until P12/P6 exists). `K_uu = ∫ B_Dᵀ C' B_D dV` (deviatoric, eq. 4.55),
//!   `K_up = −∫ B_Vᵀ dV`, `K_pp = −V/κ` (zero at `ν = 0.5`, eq. 4.58). The global matrix is
//!   symmetric indefinite; by default it is solved as an SPD system with the pressures condensed
//!   per prism ([`super::condensed`]: Cholesky, plus an augmented-Lagrangian loop where ν ≈ 0.5),
//!   and [`ElasticSolver::Lu`] factorises it whole by sparse LU (the check). *Inf–sup caveat:* this pairing is the
//!   prism analogue of Q1/P0; it is not uniformly LBB-stable (checkerboard pressure modes can appear
//!   on structured meshes) but displacements converge and the volume constraint holds element-wise;
//!   inspect pressures before using them quantitatively.
//!
//! **DOF order.** `u`: global DOF `3·node + c` (`c = 0, 1, 2` for x, y, z). Mixed: pressure of prism
//! `e` at `3·n_nodes + e` (block `P` after block `U`).
//!
//! **Units.** mm, N, MPa: Young's modulus is given in Pa and divided by 10⁶ internally, so stiffness
//! is N/mm, and pressures are reported in MPa. Displacements solved from prescribed displacements
//! do not depend on this scale.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::condensed::CondensedMixed;
use super::p6::PrismValues;
use super::prism_mesh::PrismMesh;
use super::quadrature::PrismRule;
use super::sparse::{
    assemble, mat_vec_many, norm, solve_pcg_jacobi, DirichletSystem, ElementMatrix, Factorization, FactorizationKind,
    PcgParams, SparseMatrix,
};
use crate::{Error, Result};

/// Pa → MPa (N/mm²).
pub const MPA_PER_PA: f64 = 1e-6;

/// Which variational formulation to assemble.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Formulation {
    /// Displacement only (SPD; requires ν < 0.5; locks near 0.5).
    Displacement,
    /// Mixed u–p, P6 displacement + element-constant pressure (valid up to ν = 0.5).
    MixedConstantPressure,
}

/// Linear solver choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ElasticSolver {
    /// Sparse direct Cholesky: of the displacement matrix, or of the mixed one with its pressures
    /// condensed per prism.
    Direct,
    /// Sparse LU of the whole (indefinite) matrix: the reference the condensed solve is checked against.
    Lu,
    /// Jacobi-preconditioned CG (displacement formulation only).
    Pcg,
}

/// Parameters of the prism elasticity solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ElasticityParams {
    /// Formulation. Default `MixedConstantPressure`.
    pub formulation: Formulation,
    /// Triangle quadrature degree for the prism rule. Default 2 (exact for straight prisms), range 1..=8.
    pub triangle_quadrature_degree: usize,
    /// Gauss–Legendre points through the thickness. Default 2, range 1..=6.
    pub thickness_gauss_points: usize,
    /// Solver. Default `Direct`.
    pub solver: ElasticSolver,
    /// PCG relative residual tolerance. Default 1e-10, range (0, 1).
    pub pcg_relative_tolerance: f64,
    /// PCG iteration limit. Default 20000, range ≥ 1.
    pub pcg_max_iterations: usize,
}

impl Default for ElasticityParams {
    fn default() -> Self {
        Self {
            formulation: Formulation::MixedConstantPressure,
            triangle_quadrature_degree: 2,
            thickness_gauss_points: 2,
            solver: ElasticSolver::Direct,
            pcg_relative_tolerance: 1e-10,
            pcg_max_iterations: 20_000,
        }
    }
}

impl ElasticityParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !(1..=8).contains(&self.triangle_quadrature_degree) {
            return Err(Error::invalid(format!(
                "triangle_quadrature_degree {} must be in 1..=8",
                self.triangle_quadrature_degree
            )));
        }
        if !(1..=6).contains(&self.thickness_gauss_points) {
            return Err(Error::invalid(format!(
                "thickness_gauss_points {} must be in 1..=6",
                self.thickness_gauss_points
            )));
        }
        if self.solver == ElasticSolver::Pcg && self.formulation != Formulation::Displacement {
            return Err(Error::invalid(
                "PCG needs an SPD matrix: use solver Direct with the mixed formulation, or the Displacement formulation",
            ));
        }
        self.pcg_params().validate()
    }

    fn pcg_params(&self) -> PcgParams {
        PcgParams { relative_tolerance: self.pcg_relative_tolerance, max_iterations: self.pcg_max_iterations }
    }

    fn rule(&self) -> Result<PrismRule> {
        PrismRule::new(self.triangle_quadrature_degree, self.thickness_gauss_points)
    }
}

/// Isotropic moduli in MPa from `E` (Pa) and `ν`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moduli {
    /// Shear modulus G (MPa).
    pub shear_mpa: f64,
    /// Lamé λ (MPa); infinite at ν = 0.5.
    pub lame_lambda_mpa: f64,
    /// 1/κ (1/MPa); zero at ν = 0.5.
    pub inverse_bulk_per_mpa: f64,
}

impl Moduli {
    /// `G = E/(2(1+ν))`, `λ = Eν/((1+ν)(1−2ν))`, `1/κ = 3(1−2ν)/E` (eq. 3.79).
    pub fn new(youngs_modulus_pa: f64, poisson_ratio: f64) -> Self {
        let e = youngs_modulus_pa * MPA_PER_PA;
        let nu = poisson_ratio;
        Self {
            shear_mpa: e / (2.0 * (1.0 + nu)),
            lame_lambda_mpa: e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
            inverse_bulk_per_mpa: 3.0 * (1.0 - 2.0 * nu) / e,
        }
    }
}

/// Adds `∫ [λ' ∂_i N_a ∂_j N_b + G (δ_ij ∇N_a·∇N_b + ∂_j N_a ∂_i N_b)]` into an 18×18 block
/// (row-major, stride `n`), i.e. `BᵀCB` with `λ' = λ` (displacement) or `λ' = −2G/3` (deviatoric).
pub(super) fn add_isotropic_block(k: &mut [f64], n: usize, pv: &PrismValues, lambda: f64, shear: f64) {
    for (g, w) in pv.gradients.iter().zip(&pv.jxw) {
        for a in 0..6 {
            for b in 0..6 {
                let dot = g[a][0] * g[b][0] + g[a][1] * g[b][1] + g[a][2] * g[b][2];
                for i in 0..3 {
                    for j in 0..3 {
                        let mut v = lambda * g[a][i] * g[b][j] + shear * g[a][j] * g[b][i];
                        if i == j {
                            v += shear * dot;
                        }
                        k[(3 * a + i) * n + 3 * b + j] += w * v;
                    }
                }
            }
        }
    }
}

/// Displacement-only element stiffness (18×18 row-major, local DOF `3a + c`), in N/mm.
pub fn displacement_element_matrix(
    x: &[[f64; 3]; 6],
    youngs_modulus_pa: f64,
    poisson_ratio: f64,
    rule: &PrismRule,
) -> Result<Vec<f64>> {
    if !(poisson_ratio < 0.5) {
        return Err(Error::invalid(format!(
            "displacement formulation needs ν < 0.5 (got {poisson_ratio}); use the mixed formulation"
        )));
    }
    let m = Moduli::new(youngs_modulus_pa, poisson_ratio);
    let pv = PrismValues::new(x, rule)?;
    let mut k = vec![0.0; 18 * 18];
    add_isotropic_block(&mut k, 18, &pv, m.lame_lambda_mpa, m.shear_mpa);
    Ok(k)
}

/// Mixed element matrix (19×19 row-major): local DOFs `3a + c` then the element pressure (18).
pub fn mixed_element_matrix(
    x: &[[f64; 3]; 6],
    youngs_modulus_pa: f64,
    poisson_ratio: f64,
    rule: &PrismRule,
) -> Result<Vec<f64>> {
    let m = Moduli::new(youngs_modulus_pa, poisson_ratio);
    let pv = PrismValues::new(x, rule)?;
    let n = 19;
    let mut k = vec![0.0; n * n];
    add_isotropic_block(&mut k, n, &pv, -2.0 * m.shear_mpa / 3.0, m.shear_mpa);
    for (g, w) in pv.gradients.iter().zip(&pv.jxw) {
        for a in 0..6 {
            for i in 0..3 {
                // K_up = −∫ B_Vᵀ H_p dV with H_p = 1.
                k[(3 * a + i) * n + 18] -= w * g[a][i];
                k[18 * n + 3 * a + i] -= w * g[a][i];
            }
        }
    }
    k[18 * n + 18] = -pv.volume() * m.inverse_bulk_per_mpa;
    Ok(k)
}

fn prism_nodes(mesh: &PrismMesh, e: usize) -> [[f64; 3]; 6] {
    mesh.prisms[e].map(|n| mesh.nodes[n as usize])
}

/// Global DOF count for a formulation.
pub fn n_dofs(mesh: &PrismMesh, formulation: Formulation) -> usize {
    match formulation {
        Formulation::Displacement => 3 * mesh.n_nodes(),
        Formulation::MixedConstantPressure => 3 * mesh.n_nodes() + mesh.n_prisms(),
    }
}

/// The element matrices of the mesh (in parallel, in prism order) with their global DOFs.
pub fn element_matrices(mesh: &PrismMesh, params: &ElasticityParams) -> Result<Vec<ElementMatrix>> {
    mesh.validate()?;
    params.validate()?;
    let rule = params.rule()?;
    let n_u = 3 * mesh.n_nodes();
    (0..mesh.n_prisms())
        .into_par_iter()
        .map(|e| {
            let x = prism_nodes(mesh, e);
            let (y, nu) = (mesh.youngs_modulus_pa[e], mesh.poisson_ratio[e]);
            let mut dofs: Vec<usize> =
                mesh.prisms[e].iter().flat_map(|&n| (0..3).map(move |c| 3 * n as usize + c)).collect();
            let values = match params.formulation {
                Formulation::Displacement => displacement_element_matrix(&x, y, nu, &rule),
                Formulation::MixedConstantPressure => {
                    dofs.push(n_u + e);
                    mixed_element_matrix(&x, y, nu, &rule)
                }
            }
            .map_err(|err| Error::invalid(format!("prism {e}: {err}")))?;
            Ok(ElementMatrix { dofs, values })
        })
        .collect()
}

/// Assembles the global matrix (element matrices in parallel, scattered deterministically).
pub fn assemble_elasticity(mesh: &PrismMesh, params: &ElasticityParams) -> Result<SparseMatrix> {
    assemble(n_dofs(mesh, params.formulation), &element_matrices(mesh, params)?)
}

/// One prescribed displacement component.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrescribedComponent {
    /// Mesh node.
    pub node: u32,
    /// Component 0 = x, 1 = y, 2 = z.
    pub component: u8,
    /// Prescribed displacement (mm).
    pub value_mm: f64,
}

/// Prescribes all three components of each listed node.
pub fn prescribe_nodes(nodes: &[u32], displacement_mm: &[[f64; 3]]) -> Result<Vec<PrescribedComponent>> {
    if nodes.len() != displacement_mm.len() {
        return Err(Error::invalid(format!(
            "{} nodes but {} displacement vectors; give one vector per node",
            nodes.len(),
            displacement_mm.len()
        )));
    }
    Ok(nodes
        .iter()
        .zip(displacement_mm)
        .flat_map(|(&node, d)| (0..3).map(move |c| PrescribedComponent { node, component: c as u8, value_mm: d[c] }))
        .collect())
}

/// Result of an elasticity solve.
#[derive(Clone, Debug, PartialEq)]
pub struct ElasticSolution {
    /// Nodal displacement (mm).
    pub displacement_mm: Vec<[f64; 3]>,
    /// Pressure per prism (MPa): the mixed DOF, or `−κ · mean ε_V` for the displacement form.
    pub pressure_mpa: Vec<f64>,
    /// Linearised volume change `∫ ε_V dV` per prism (mm³).
    pub volume_change_mm3: Vec<f64>,
    /// Rest volume per prism (mm³).
    pub volume_mm3: Vec<f64>,
    /// `‖r_U‖` of the reduced system (N).
    pub residual_u: f64,
    /// `‖r_P‖` of the reduced system (mm³; zero for the displacement form).
    pub residual_p: f64,
    /// Solves on the factorisation this took: 1, or the augmented-Lagrangian steps of the
    /// condensed mixed solve where ν ≈ 0.5.
    pub factor_solves: usize,
}

impl ElasticSolution {
    /// `|Σ ΔV| / Σ V` over the mesh.
    pub fn relative_volume_change(&self) -> f64 {
        self.volume_change_mm3.iter().sum::<f64>().abs() / self.volume_mm3.iter().sum::<f64>()
    }
}

enum Solver {
    Direct(Box<Factorization>),
    Condensed(Box<CondensedMixed>),
    Pcg(PcgParams),
}

/// A factorised elasticity model for one set of prescribed DOFs; solve it for many value sets.
pub struct ElasticModel {
    mesh: PrismMesh,
    params: ElasticityParams,
    system: DirichletSystem,
    solver: Solver,
    prescribed: Vec<(u32, u8)>,
    /// Per prism: `∫ ∇N_a dV` (local DOF `3a + c`), so `∫ ε_V dV` is one dot product, and its volume.
    volumetric: Vec<([f64; 18], f64)>,
    /// The LU of the whole mixed matrix, made on the first batch of many right-hand sides on a
    /// near-incompressible condensed model (each of its right-hand sides would iterate).
    batch_lu: std::sync::OnceLock<Factorization>,
}

/// A failed Cholesky factorisation with the usual cause named: a rigid-body motion left free.
pub(super) fn rigid_modes_hint(e: Error) -> Error {
    Error::Numerical(format!("{e} (prescribe enough displacements to remove all six rigid-body motions)"))
}

/// Right-hand sides in one call beyond which a near-incompressible condensed model solves by LU.
const ITERATIVE_BATCH_LIMIT: usize = 3;

impl std::fmt::Debug for ElasticModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ElasticModel")
            .field("n_nodes", &self.mesh.n_nodes())
            .field("n_prisms", &self.mesh.n_prisms())
            .field("formulation", &self.params.formulation)
            .field("n_prescribed", &self.prescribed.len())
            .finish_non_exhaustive()
    }
}

impl ElasticModel {
    /// Assembles, eliminates the prescribed `(node, component)` pairs and factorises.
    pub fn new(mesh: &PrismMesh, prescribed: &[(u32, u8)], params: &ElasticityParams) -> Result<Self> {
        Self::new_reporting(mesh, prescribed, params, &|_, _| {})
    }

    /// [`ElasticModel::new`], telling `report` (fraction of the work, phase) as each phase starts:
    /// element matrices, assembly, factorisation.
    pub fn new_reporting(
        mesh: &PrismMesh,
        prescribed: &[(u32, u8)],
        params: &ElasticityParams,
        report: &dyn Fn(f64, &str),
    ) -> Result<Self> {
        report(0.0, &format!("element matrices of {} prisms", mesh.n_prisms()));
        let elements = element_matrices(mesh, params)?;
        report(0.15, &format!("assembling {} unknowns", n_dofs(mesh, params.formulation)));
        let k = assemble(n_dofs(mesh, params.formulation), &elements)?;
        let mut dofs = Vec::with_capacity(prescribed.len());
        for &(node, c) in prescribed {
            if node as usize >= mesh.n_nodes() || c > 2 {
                return Err(Error::invalid(format!(
                    "prescribed (node {node}, component {c}) is out of range: {} nodes, components 0..=2",
                    mesh.n_nodes()
                )));
            }
            dofs.push(3 * node as usize + c as usize);
        }
        let system = DirichletSystem::new(&k, &dofs)?;
        let factor = |kind, phase: &str| {
            report(0.35, phase);
            Factorization::new(system.k_ff(), kind).map(Box::new)
        };
        let solver = match (params.solver, params.formulation) {
            (ElasticSolver::Pcg, _) => {
                report(0.35, "preparing PCG");
                Solver::Pcg(params.pcg_params())
            }
            (ElasticSolver::Direct, Formulation::Displacement) => {
                Solver::Direct(factor(FactorizationKind::Cholesky, "Cholesky factorisation").map_err(rigid_modes_hint)?)
            }
            (ElasticSolver::Direct, Formulation::MixedConstantPressure) => {
                report(0.35, "condensing the pressures and Cholesky factorisation");
                Solver::Condensed(Box::new(CondensedMixed::new(3 * mesh.n_nodes(), &elements, &dofs)?))
            }
            (ElasticSolver::Lu, _) => {
                Solver::Direct(factor(FactorizationKind::Lu, "LU factorisation of the saddle-point matrix")?)
            }
        };
        let rule = params.rule()?;
        let volumetric = (0..mesh.n_prisms())
            .into_par_iter()
            .map(|e| {
                let pv = PrismValues::new(&prism_nodes(mesh, e), &rule)?;
                let mut div = [0.0; 18];
                for (g, w) in pv.gradients.iter().zip(&pv.jxw) {
                    for a in 0..6 {
                        for c in 0..3 {
                            div[3 * a + c] += w * g[a][c];
                        }
                    }
                }
                Ok((div, pv.volume()))
            })
            .collect::<Result<_>>()?;
        Ok(Self {
            mesh: mesh.clone(),
            params: params.clone(),
            system,
            solver,
            prescribed: prescribed.to_vec(),
            volumetric,
            batch_lu: std::sync::OnceLock::new(),
        })
    }

    /// Solves for prescribed values (mm) in the order given to [`ElasticModel::new`].
    pub fn solve(&self, values_mm: &[f64]) -> Result<ElasticSolution> {
        let mut out = self.solve_cases(&[(&[], values_mm)])?;
        Ok(out.pop().expect("one case in, one solution out"))
    }

    /// The full solution vectors `[u; p]` of `(global load, prescribed values)` cases on the one
    /// factorisation, with the factor solves each took, and the reduced right-hand sides if the
    /// path computed them.
    #[allow(clippy::type_complexity)]
    fn full_solutions(&self, cases: &[(&[f64], &[f64])]) -> Result<(Vec<(Vec<f64>, usize)>, Option<Vec<Vec<f64>>>)> {
        let rhs = || self.reduced_rhs_all(cases);
        let direct = |f: &Factorization, rhs: &[Vec<f64>]| -> Result<Vec<(Vec<f64>, usize)>> {
            Ok(f.solve_many(rhs)?
                .iter()
                .zip(cases)
                .map(|(u_f, (_, values))| (self.system.expand(u_f, values), 1))
                .collect())
        };
        Ok(match &self.solver {
            Solver::Direct(f) => {
                let b = rhs()?;
                (direct(f, &b)?, Some(b))
            }
            // Near ν = 0.5 each right-hand side iterates (tens of triangular solves); a large batch
            // (PlanBasis: 12 per segment) is cheaper on one LU of the whole matrix.
            Solver::Condensed(c) if c.iterates() && cases.len() > ITERATIVE_BATCH_LIMIT => {
                let lu = match self.batch_lu.get() {
                    Some(lu) => lu,
                    None => {
                        let lu = Factorization::new(self.system.k_ff(), FactorizationKind::Lu)?;
                        self.batch_lu.get_or_init(|| lu)
                    }
                };
                let b = rhs()?;
                (direct(lu, &b)?, Some(b))
            }
            Solver::Condensed(c) => (c.solve_many(cases)?.into_iter().map(|s| (s.full, s.iterations)).collect(), None),
            Solver::Pcg(p) => {
                let b = rhs()?;
                let full = b
                    .iter()
                    .zip(cases)
                    .map(|(b, (_, values))| {
                        Ok((self.system.expand(&solve_pcg_jacobi(self.system.k_ff(), b, None, p)?.solution, values), 1))
                    })
                    .collect::<Result<_>>()?;
                (full, Some(b))
            }
        })
    }

    /// Each case's reduced right-hand side of the whole (for the mixed form: uncondensed) system.
    fn reduced_rhs_all(&self, cases: &[(&[f64], &[f64])]) -> Result<Vec<Vec<f64>>> {
        cases.iter().map(|(load, values)| self.system.reduced_rhs(load, values)).collect()
    }

    /// Solves `(global load, prescribed values)` cases on the one factorisation; each solution
    /// carries the residual of the whole (uncondensed) system.
    fn solve_cases(&self, cases: &[(&[f64], &[f64])]) -> Result<Vec<ElasticSolution>> {
        let (full, rhs) = self.full_solutions(cases)?;
        let rhs = match rhs {
            Some(b) => b,
            None => self.reduced_rhs_all(cases)?,
        };
        let n_u = 3 * self.mesh.n_nodes();
        let u_fs: Vec<Vec<f64>> =
            full.iter().map(|(full, _)| self.system.free_dofs().iter().map(|&g| full[g]).collect()).collect();
        let products = mat_vec_many(self.system.k_ff(), &u_fs.iter().map(Vec::as_slice).collect::<Vec<_>>());
        full.par_iter()
            .zip(&rhs)
            .zip(&products)
            .map(|(((full, steps), b), r)| {
                let (mut ru, mut rp) = (0.0f64, 0.0f64);
                for ((&g, a), b) in self.system.free_dofs().iter().zip(r).zip(b) {
                    let d = (a - b) * (a - b);
                    if g < n_u {
                        ru += d;
                    } else {
                        rp += d;
                    }
                }
                let mut sol = self.postprocess(full, ru.sqrt(), rp.sqrt())?;
                sol.factor_solves = *steps;
                Ok(sol)
            })
            .collect()
    }

    fn postprocess(&self, full: &[f64], residual_u: f64, residual_p: f64) -> Result<ElasticSolution> {
        let mesh = &self.mesh;
        let n_u = 3 * mesh.n_nodes();
        let displacement_mm = nodal_displacements(full, mesh.n_nodes());
        let per: Vec<(f64, f64, f64)> = (0..mesh.n_prisms())
            .into_par_iter()
            .map(|e| {
                let (div, vol) = &self.volumetric[e];
                let dv: f64 = mesh.prisms[e]
                    .iter()
                    .enumerate()
                    .map(|(a, &n)| (0..3).map(|c| div[3 * a + c] * full[3 * n as usize + c]).sum::<f64>())
                    .sum();
                let p = match self.params.formulation {
                    Formulation::MixedConstantPressure => full[n_u + e],
                    Formulation::Displacement => {
                        let m = Moduli::new(mesh.youngs_modulus_pa[e], mesh.poisson_ratio[e]);
                        -dv / vol / m.inverse_bulk_per_mpa
                    }
                };
                (dv, *vol, p)
            })
            .collect();
        Ok(ElasticSolution {
            displacement_mm,
            pressure_mpa: per.iter().map(|x| x.2).collect(),
            volume_change_mm3: per.iter().map(|x| x.0).collect(),
            volume_mm3: per.iter().map(|x| x.1).collect(),
            residual_u,
            residual_p,
            factor_solves: 1,
        })
    }

    /// The free-free block of the assembled (for the mixed form: uncondensed) matrix.
    pub fn reduced_matrix(&self) -> &SparseMatrix {
        self.system.k_ff()
    }
}

/// The displacement vectors (mm) of the first `n_nodes` nodes of a full solution `[u; p]`.
fn nodal_displacements(full: &[f64], n_nodes: usize) -> Vec<[f64; 3]> {
    full[..3 * n_nodes].chunks_exact(3).map(|u| [u[0], u[1], u[2]]).collect()
}

/// Convenience: assemble, constrain, factorise and solve once.
pub fn solve_elasticity(
    mesh: &PrismMesh,
    prescribed: &[PrescribedComponent],
    params: &ElasticityParams,
) -> Result<ElasticSolution> {
    let pairs: Vec<(u32, u8)> = prescribed.iter().map(|p| (p.node, p.component)).collect();
    let values: Vec<f64> = prescribed.iter().map(|p| p.value_mm).collect();
    let model = ElasticModel::new(mesh, &pairs, params)?;
    let sol = model.solve(&values)?;
    let scale = norm(&values).max(f64::MIN_POSITIVE);
    if !sol.residual_u.is_finite() || !(sol.residual_u / scale).is_finite() {
        return Err(Error::Numerical("elasticity residual is not finite".into()));
    }
    Ok(sol)
}

/// Loads: nodal forces on the free DOFs besides the prescribed values (muscle forces, §19.1).
impl ElasticModel {
    /// Solves `K u = f` with prescribed values (mm, order of [`ElasticModel::new`]) and a nodal
    /// force (N) per mesh node; force components on prescribed DOFs are reactions and ignored.
    pub fn solve_with_forces(&self, values_mm: &[f64], nodal_forces_n: &[[f64; 3]]) -> Result<ElasticSolution> {
        let mut out = self.solve_many_with_forces(&[(values_mm, nodal_forces_n)])?;
        Ok(out.pop().expect("one case in, one solution out"))
    }

    /// Solves several load cases `(prescribed values mm, nodal forces N)` on the one factorisation
    /// (multiple right-hand sides in one triangular-solve pass for the direct solver).
    pub fn solve_many_with_forces(&self, cases: &[(&[f64], &[[f64; 3]])]) -> Result<Vec<ElasticSolution>> {
        let cases = self.global_cases(cases)?;
        let cases: Vec<(&[f64], &[f64])> = cases.iter().map(|(l, v)| (l.as_slice(), *v)).collect();
        self.solve_cases(&cases)
    }

    /// [`ElasticModel::solve_many_with_forces`], the nodal displacements only (mm): no residual,
    /// pressures or volume changes, for a caller that keeps only the fields (PlanBasis: 36 cases,
    /// where those checks cost as much as the solves).
    pub fn solve_displacements_with_forces(&self, cases: &[(&[f64], &[[f64; 3]])]) -> Result<Vec<Vec<[f64; 3]>>> {
        let cases = self.global_cases(cases)?;
        let cases: Vec<(&[f64], &[f64])> = cases.iter().map(|(l, v)| (l.as_slice(), *v)).collect();
        let (full, _) = self.full_solutions(&cases)?;
        Ok(full.iter().map(|(f, _)| nodal_displacements(f, self.mesh.n_nodes())).collect())
    }

    /// Each case's global load vector (its nodal forces, N, at the displacement rows), checked,
    /// with its prescribed values.
    fn global_cases<'c>(&self, cases: &[(&'c [f64], &[[f64; 3]])]) -> Result<Vec<(Vec<f64>, &'c [f64])>> {
        let n_nodes = self.mesh.n_nodes();
        let n_total = n_dofs(&self.mesh, self.params.formulation);
        let mut loads = Vec::with_capacity(cases.len());
        for (k, (_, forces)) in cases.iter().enumerate() {
            if forces.len() != n_nodes {
                return Err(Error::invalid(format!(
                    "load case {k}: {} nodal forces for {n_nodes} mesh nodes; give one [fx, fy, fz] (N) per node",
                    forces.len()
                )));
            }
            if forces.iter().flatten().any(|f| !f.is_finite()) {
                return Err(Error::invalid(format!("load case {k}: a nodal force is not finite")));
            }
            let mut global = vec![0.0; n_total];
            for (n, f) in forces.iter().enumerate() {
                global[3 * n..3 * n + 3].copy_from_slice(f);
            }
            loads.push(global);
        }
        Ok(loads.into_iter().zip(cases).map(|(l, (v, _))| (l, *v)).collect())
    }
}
