//! The bivariate solve: plate–membrane skin on springs, iterated until the spring forces settle
//! (§3.3.3, §6.4.2, spec §12.4, §18.7).
//!
//! Unknowns: per Cartesian component `c` the plate–membrane weights `a_c` (value, ∂u, ∂v per
//! node for N9*, plus edge DOFs for N12). The plate energy acts on each component separately with
//! the same `K` (as in [`plate`](crate::fem::plate)); the springs couple the components at each
//! vertex, because a spring resists stretch only along its axis. Equilibrium is
//!
//! ```text
//! R(U) = L f(U) − K U = 0,     f(U) = eq. 6.1 at the current skin positions x_s + u
//! ```
//!
//! The thesis iterates "load → solve K U = F → recompute loads". That plain loop needs K alone to
//! be invertible (rigid skin vertices) and converges only when the springs are weak against the
//! plate; a uniform bone translation could not be followed at all. We add the spring tangent to
//! the matrix instead, `A = K ⊗ I₃ + L T` (`T` per vertex from [`spring_tangents`], a
//! non-symmetric block matrix, sparse LU), and iterate only for the geometric non-linearity of
//! the spring lengths and directions:
//!
//! ```text
//! A ΔU = R(U_n),   U_{n+1} = U_n + ω 2^{-h} ΔU,   until ‖R(U_n)‖ ≤ tol ‖R(0)‖
//! ```
//!
//! Each step is the thesis's loop with `L T U` moved to both sides; its fixed point is the same.
//! [`Tangent::Rest`] factorises once (`T₀ = k_c Σ c n₀n₀ᵀ`, modified Newton, linear convergence);
//! [`Tangent::Current`] (default) refactorises at every iterate without the negative lateral
//! term of compressed springs (linear convergence); [`Tangent::Full`] is the exact Jacobian
//! (Newton, quadratic convergence near the solution). `h` halvings (backtracking) keep ‖R‖
//! decreasing.
//!
//! **Continuation.** Eq. 6.1 has more than one equilibrium once the bone moves by about the
//! tissue thickness: a spring whose bone end passes its skin end turns over, and its force then
//! pulls the skin the wrong way. Applied at once, such a move lets the iteration start with the
//! bone already past the skin of the shortest springs. It then either lands on the unphysical
//! equilibrium (on a 10 mm patch, a 12 mm move leaves the skin 7.4 mm *behind* its rest position,
//! 17 springs turned over) or stalls where a spring's length passes through zero and its force
//! flips (a cusp of the spring energy, where ‖R‖ has no descent direction): on the phantom with
//! the thesis's α = 0.01 N/mm, β = 0.02 N·mm and the mandible +6 mm, 2 springs start turned
//! over and ‖R‖/‖R₀‖ stays at 2e-3 (current tangent) or 4e-3 (full) after 30 iterations; a
//! stiff skin (α = 1) carries those vertices along and hides it. `load_steps` applies the move in increments, so the skin is
//! pushed ahead of the bone (the patch's skin then moves 11 mm forward); from the second step
//! on, a secant predictor `2 U_k − U_{k−1}` starts each step closer. On the phantom no spring
//! is turned over at the solution; the full tangent converges quadratically (4 steps: 18 Newton
//! iterations for 2,350 vertices, each step to 1e-10), the current one linearly (6 steps
//! without the predictor: 104 iterations), to the same solution.
//!
//! [`spring_tangents`]: super::spring_tangents

use serde::{Deserialize, Serialize};

use super::loads::{
    load_interpolation, spring_forces, spring_forces_linearised, spring_stretch_mm, spring_tangents,
    spring_tangents_with, surface_loads, turned_over_springs,
};
use super::springs::SpringMesh;
use super::surface::{arc_length_chart, AlphaBeta, AlphaBetaMaskParams};
use crate::decl::{Declared, Field};
use crate::fem::plate::{assemble_plate_membrane, PlateMembraneParams, SurfaceElement};
use crate::fem::sparse::{mat_vec, norm, DirichletSystem, Factorization, FactorizationKind, SparseMatrix};
use crate::{Error, Result, TriMesh};
use faer::sparse::{SparseColMat, Triplet};

/// Parameters of [`solve_bivariate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BivariateParams {
    /// Surface element and quadrature. Default N9*, order 5.
    pub plate: PlateMembraneParams,
    /// The thesis's force scale `k_c` on all spring forces (eq. 6.1). Default 1, range (0, 1e9).
    pub force_scale: f64,
    /// Stop when `‖R(U)‖ ≤ tolerance · ‖R(0)‖`. Default 1e-10, range (0, 1).
    pub tolerance: f64,
    /// Iteration limit. Default 50, range 1..=10000.
    pub max_iterations: usize,
    /// Under-relaxation ω of each update. Default 1, range (0, 1].
    pub relaxation: f64,
    /// Which spring tangent the matrix carries. Default `Current`.
    pub tangent: Tangent,
    /// Use eq. 6.1 linearised about the rest axes ([`spring_forces_linearised`]) instead of the
    /// full non-linear springs: one step, comparable with the linear trivariate model. Default false.
    ///
    /// [`spring_forces_linearised`]: super::spring_forces_linearised
    pub linearised_springs: bool,
    /// Step halvings allowed when a step does not lower the residual (0 = none). Default 12, range 0..=40.
    pub max_halvings: usize,
    /// Continuation: the bone move is applied in this many equal increments, each iterated to
    /// `tolerance` from the previous solution (`max_iterations` per step). Default 1, range 1..=1000.
    pub load_steps: usize,
    /// A load step also ends when the largest Newton update is at most this (mm): the
    /// displacement has converged, even where the round-off floor of ‖R‖ lies above `tolerance`
    /// (penalty-stiff springs beside soft ones). Default 0 (residual criterion only), range [0, 1e-3].
    pub step_tolerance_mm: f64,
}

/// The spring tangent in the iteration matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tangent {
    /// Rest tangent `k_c Σ c n₀n₀ᵀ`: one factorisation, linear convergence (modified Newton).
    Rest,
    /// Tangent at the current state, refactorised every iteration (Newton without the
    /// destabilising lateral term of compressed springs): robust for moves comparable to the
    /// tissue thickness.
    Current,
    /// The exact tangent at the current state, negative lateral term of compressed springs
    /// included (full Newton, quadratic convergence near the solution); refactorised every iteration.
    Full,
}

impl Default for BivariateParams {
    fn default() -> Self {
        Self {
            plate: PlateMembraneParams::default(),
            force_scale: 1.0,
            tolerance: 1e-10,
            max_iterations: 50,
            relaxation: 1.0,
            tangent: Tangent::Current,
            linearised_springs: false,
            max_halvings: 12,
            load_steps: 1,
            step_tolerance_mm: 0.0,
        }
    }
}

impl BivariateParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        self.plate.validate()?;
        if !(self.force_scale > 0.0 && self.force_scale < 1e9) {
            return Err(Error::invalid(format!("force_scale {} must be in (0, 1e9)", self.force_scale)));
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(Error::invalid(format!("tolerance {} must be in (0, 1)", self.tolerance)));
        }
        if !(1..=10_000).contains(&self.max_iterations) {
            return Err(Error::invalid(format!("max_iterations {} must be in 1..=10000", self.max_iterations)));
        }
        if !(self.relaxation > 0.0 && self.relaxation <= 1.0) {
            return Err(Error::invalid(format!("relaxation {} must be in (0, 1]", self.relaxation)));
        }
        if !(0.0..=1e-3).contains(&self.step_tolerance_mm) {
            return Err(Error::invalid(format!("step_tolerance_mm {} must be in [0, 1e-3]", self.step_tolerance_mm)));
        }
        if !(1..=1000).contains(&self.load_steps) {
            return Err(Error::invalid(format!("load_steps {} must be in 1..=1000", self.load_steps)));
        }
        if self.max_halvings > 40 {
            return Err(Error::invalid(format!("max_halvings {} must be in 0..=40", self.max_halvings)));
        }
        Ok(())
    }
}

/// Parameters of the bivariate prediction node: α and β inside and outside their masks, the
/// element, and the iteration ([`BivariateParams`] with the node's own defaults: the full
/// tangent, 4 load steps and a 1e-9 mm update floor).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolveBivariateParams {
    /// Stretching α outside the α mask, N/mm. Default 0.01.
    pub alpha: f64,
    /// α where the α mask is 1, N/mm. Default 0.1.
    pub alpha_in_mask: f64,
    /// Bending β outside the β mask, N·mm. Default 0.02.
    pub beta: f64,
    /// β where the β mask is 1, N·mm. Default 0.2.
    pub beta_in_mask: f64,
    /// Surface element. Default N9*.
    pub element: SurfaceElement,
    /// Gauss points per direction. Default 5.
    pub quadrature_order: usize,
    /// The thesis's k_c on every spring force. Default 1.
    pub force_scale: f64,
    /// Relative residual that ends a load step. Default 1e-10.
    pub tolerance: f64,
    /// Newton iterations per load step. Default 50.
    pub max_iterations: usize,
    /// Under-relaxation ω. Default 1.
    pub relaxation: f64,
    /// Spring tangent in the matrix. Default full.
    pub tangent: Tangent,
    /// Eq. 6.1 linearised about the rest axes. Default false.
    pub linearised_springs: bool,
    /// Backtracking halvings. Default 12.
    pub max_halvings: usize,
    /// Increments of the bone move. Default 4.
    pub load_steps: usize,
    /// Largest Newton update that also ends a load step, mm. Default 1e-9.
    pub step_tolerance_mm: f64,
}

impl Default for SolveBivariateParams {
    fn default() -> Self {
        let (ab, d) = (AlphaBetaMaskParams::default(), BivariateParams::default());
        Self {
            alpha: ab.alpha,
            alpha_in_mask: ab.alpha_in_mask,
            beta: ab.beta,
            beta_in_mask: ab.beta_in_mask,
            element: d.plate.element,
            quadrature_order: d.plate.quadrature_order,
            force_scale: d.force_scale,
            tolerance: d.tolerance,
            max_iterations: d.max_iterations,
            relaxation: d.relaxation,
            tangent: Tangent::Full,
            linearised_springs: d.linearised_springs,
            max_halvings: d.max_halvings,
            load_steps: 4,
            step_tolerance_mm: 1e-9,
        }
    }
}

impl SolveBivariateParams {
    /// α and β inside and outside the masks.
    pub fn mask_params(&self) -> AlphaBetaMaskParams {
        AlphaBetaMaskParams {
            alpha: self.alpha,
            alpha_in_mask: self.alpha_in_mask,
            beta: self.beta,
            beta_in_mask: self.beta_in_mask,
        }
    }
    /// The solver's parameters.
    pub fn solver_params(&self) -> BivariateParams {
        BivariateParams {
            plate: PlateMembraneParams { element: self.element, quadrature_order: self.quadrature_order },
            force_scale: self.force_scale,
            tolerance: self.tolerance,
            max_iterations: self.max_iterations,
            relaxation: self.relaxation,
            tangent: self.tangent,
            linearised_springs: self.linearised_springs,
            max_halvings: self.max_halvings,
            load_steps: self.load_steps,
            step_tolerance_mm: self.step_tolerance_mm,
        }
    }
}

/// The declared names of [`SurfaceElement`].
pub const ELEMENT_NAMES: &[&str] = &["n9star", "n12"];

impl Declared for SolveBivariateParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::float("alpha", 0.0, 1e6, "N/mm", "stretching α outside the α mask (thesis typical 0.01)"),
            Field::float("alpha_in_mask", 0.0, 1e6, "N/mm", "α where alpha_mask is 1 (cartilage: nose, ears)"),
            Field::float("beta", 0.0, 1e6, "N·mm", "bending β outside the β mask (thesis typical 0.02)"),
            Field::float("beta_in_mask", 0.0, 1e6, "N·mm", "β where beta_mask is 1"),
            Field::choice(
                "element",
                ELEMENT_NAMES,
                "surface element: reduced cubic N9* (the thesis's) or N12 with edge DOFs",
            ),
            Field::int("quadrature_order", 2, 16, "", "Gauss points per direction of the collapsed triangle rule"),
            Field::float("force_scale", 1e-9, 1e9, "", "the thesis's k_c on every spring force (eq. 6.1)"),
            Field::float("tolerance", 1e-15, 0.5, "", "stop a load step when ‖R‖ ≤ tolerance · ‖R₀‖"),
            Field::int("max_iterations", 1, 10_000, "", "Newton iterations allowed per load step"),
            Field::float("relaxation", 1e-6, 1.0, "", "under-relaxation ω of each update"),
            Field::choice(
                "tangent",
                &["full", "current", "rest"],
                "spring tangent in the matrix: exact (full), without the negative lateral term (current), or the rest tangent factorised once (rest)",
            ),
            Field::bool(
                "linearised_springs",
                "eq. 6.1 linearised about the rest axes: one linear solve, comparable with the linear trivariate model",
            ),
            Field::int("max_halvings", 0, 40, "", "step halvings of the backtracking line search"),
            Field::int("load_steps", 1, 1000, "", "increments of the bone move (continuation)"),
            Field::float(
                "step_tolerance_mm",
                0.0,
                1e-3,
                "mm",
                "also end a load step when the largest Newton update is this small (the round-off floor; counted in stats)",
            ),
        ]
    }

    /// The rest tangent converges linearly: it needs at least 5 iterations per step.
    fn validate(&self) -> Result<()> {
        if self.tangent == Tangent::Rest && !self.linearised_springs && self.max_iterations < 5 {
            return Err(Error::invalid(format!(
                "`max_iterations` = {} is too few for the rest tangent's linear convergence; give ≥ 5",
                self.max_iterations
            )));
        }
        Ok(())
    }
}

/// Spring-force statistics at the converged state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SpringForceStats {
    /// Largest vertex traction magnitude `‖f_i‖`, N/mm².
    pub max_traction_n_per_mm2: f64,
    /// Mean vertex traction magnitude, N/mm².
    pub mean_traction_n_per_mm2: f64,
    /// Largest spring elongation `‖d‖ − ℓ` (springs with stiffness > 0), mm.
    pub max_stretch_mm: f64,
    /// Most negative elongation (compression), mm.
    pub min_stretch_mm: f64,
}

/// Result of [`solve_bivariate`].
#[derive(Clone, Debug, PartialEq)]
pub struct BivariateSolution {
    /// Skin displacement per vertex, mm.
    pub displacement_mm: Vec<[f64; 3]>,
    /// `‖R(U_n)‖ / ‖R(U_prev)‖` per load step, for n = 0, 1, …, where `U_prev` is the previous
    /// step's solution under this step's bone move (a step starts at 1, or below 1 when the
    /// secant predictor `2 U_prev − U_prevprev` starts it closer; a zero residual gives 0), all
    /// steps in order.
    pub residual_history: Vec<f64>,
    /// The load step (1-based) of each `residual_history` entry.
    pub history_step: Vec<usize>,
    /// Load steps that ended because the Newton update fell below `step_tolerance_mm` (the
    /// round-off floor) before the residual reached `tolerance`.
    pub stopped_on_update: Vec<usize>,
    /// Linear solves done.
    pub iterations: usize,
    /// Remaining spring traction per skin vertex at the solution, N/mm².
    pub traction_n_per_mm2: Vec<[f64; 3]>,
    /// Force statistics.
    pub forces: SpringForceStats,
}

/// `A = K ⊗ I₃ + L T₀` on the component-major layout `c·n + dof`.
pub(super) fn system_matrix(k: &SparseMatrix, l: &SparseMatrix, t0: &[[[f64; 3]; 3]]) -> Result<SparseMatrix> {
    let n = k.nrows();
    let mut trip = Vec::new();
    for (m, off) in [(k, None), (l, Some(()))] {
        let (cp, ri, val) = (m.symbolic().col_ptr(), m.symbolic().row_idx(), m.val());
        for j in 0..m.ncols() {
            for idx in cp[j]..cp[j + 1] {
                let (i, v) = (ri[idx], val[idx]);
                for c in 0..3 {
                    match off {
                        None => trip.push(Triplet::new(c * n + i, c * n + j, v)),
                        Some(()) => {
                            for (d, &tcd) in t0[j][c].iter().enumerate() {
                                if tcd != 0.0 {
                                    trip.push(Triplet::new(c * n + i, d * n + 3 * j, v * tcd));
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    SparseColMat::try_new_from_triplets(3 * n, 3 * n, &trip)
        .map_err(|e| Error::Numerical(format!("bivariate system assembly failed: {e:?}")))
}

/// The plate–membrane stiffness `K` (per component), the load interpolation `L`, the DOFs per
/// component `n`, and the constrained rows of the component-major layout `c·n + dof`.
pub(super) struct PlateSystem {
    pub k: SparseMatrix,
    pub l: SparseMatrix,
    pub n: usize,
    pub constrained: Vec<usize>,
}

/// Assembles the skin's [`PlateSystem`] with all DOFs of the `rigid_vertices` (and of edges
/// between two of them) constrained.
pub(super) fn plate_system(
    skin: &TriMesh,
    alpha_beta: &AlphaBeta,
    rigid_vertices: &[bool],
    plate: &PlateMembraneParams,
) -> Result<PlateSystem> {
    let nv = skin.n_vertices();
    let chart = arc_length_chart(skin)?;
    let surface = alpha_beta.surface_mesh(chart.uv, &skin.triangles)?;
    let (k, dofs) = assemble_plate_membrane(&surface, plate)?;
    let n = dofs.n_dofs();
    let l = load_interpolation(&surface, &dofs, plate)?;
    let rigid = |v: u32| rigid_vertices.get(v as usize).copied().unwrap_or(false);
    let mut fixed: Vec<usize> =
        (0..nv as u32).filter(|&v| rigid(v)).flat_map(|v| (0..3).map(move |d| 3 * v as usize + d)).collect();
    let edges = dofs.edges.boundary_edges().map(|(_, e)| e).chain(dofs.edges.interior_edges().map(|(e, _)| e));
    fixed.extend(edges.filter_map(|e| (rigid(e[0]) && rigid(e[1])).then(|| dofs.edge_dof(e[0], e[1])).flatten()));
    fixed.sort_unstable();
    fixed.dedup();
    let constrained: Vec<usize> = (0..3).flat_map(|c| fixed.iter().map(move |&d| c * n + d)).collect();
    Ok(PlateSystem { k, l, n, constrained })
}

/// Solves the bivariate model for a bone displacement per skull vertex (mm). `rigid_vertices`
/// (empty = none) fixes skin vertices with all their DOFs (face mask, §10.2). See the module docs
/// for the iteration; it fails with the residual history when it does not converge.
pub fn solve_bivariate(
    skin: &TriMesh,
    springs: &SpringMesh,
    bone_displacement_mm: &[[f64; 3]],
    alpha_beta: &AlphaBeta,
    rigid_vertices: &[bool],
    p: &BivariateParams,
) -> Result<BivariateSolution> {
    p.validate()?;
    let nv = skin.n_vertices();
    if springs.skin_mm.len() != nv || bone_displacement_mm.len() != springs.skull_mm.len() {
        return Err(Error::invalid(format!(
            "skin has {nv} vertices, the spring mesh {} skin and {} skull vertices, and {} bone displacements were given",
            springs.skin_mm.len(),
            springs.skull_mm.len(),
            bone_displacement_mm.len()
        )));
    }
    if !rigid_vertices.is_empty() && rigid_vertices.len() != nv {
        return Err(Error::invalid(format!("{} rigid flags for {nv} skin vertices", rigid_vertices.len())));
    }
    if bone_displacement_mm.iter().flatten().any(|x| !x.is_finite()) {
        return Err(Error::invalid("bone displacement has a non-finite component"));
    }
    let PlateSystem { k, l, n, constrained } = plate_system(skin, alpha_beta, rigid_vertices, &p.plate)?;
    let zeros = vec![0.0; constrained.len()];
    let nodal = |u: &[f64]| -> Vec<[f64; 3]> { (0..nv).map(|v| std::array::from_fn(|c| u[c * n + 3 * v])).collect() };
    let zero_bone = vec![[0.0; 3]; springs.skull_mm.len()];
    let factorise = |u: &[f64], bone: &[[f64; 3]]| -> Result<(DirichletSystem, Factorization)> {
        let t = match (p.linearised_springs, p.tangent) {
            (true, _) | (false, Tangent::Rest) => {
                spring_tangents(springs, &vec![[0.0; 3]; nv], &zero_bone, p.force_scale)?
            }
            (false, Tangent::Current) => spring_tangents(springs, &nodal(u), bone, p.force_scale)?,
            (false, Tangent::Full) => spring_tangents_with(springs, &nodal(u), bone, p.force_scale, true)?,
        };
        let system = DirichletSystem::new(&system_matrix(&k, &l, &t)?, &constrained)?;
        let lu = Factorization::new(system.k_ff(), FactorizationKind::Lu)?;
        Ok((system, lu))
    };
    let (mut system, mut lu) = factorise(&vec![0.0; 3 * n], &zero_bone)?;
    // R(U) on the free DOFs (the constrained ones stay 0).
    let residual = |u: &[f64], bone: &[[f64; 3]], system: &DirichletSystem| -> Result<(Vec<f64>, Vec<[f64; 3]>)> {
        let law = if p.linearised_springs { spring_forces_linearised } else { spring_forces };
        let f = law(springs, &nodal(u), bone, p.force_scale)?;
        let loads = surface_loads(&l, &f);
        let mut r = Vec::with_capacity(3 * n);
        for (c, load) in loads.iter().enumerate() {
            let ku = mat_vec(&k, &u[c * n..(c + 1) * n]);
            r.extend(load.iter().zip(ku).map(|(a, b)| a - b));
        }
        Ok((system.reduced_rhs(&r, &zeros)?, f))
    };
    let refactorise = p.tangent != Tangent::Rest && !p.linearised_springs;
    let mut u = vec![0.0; 3 * n];
    let (mut history, mut history_step) = (vec![], vec![]);
    let mut iterations = 0;
    let mut stopped_on_update = vec![];
    let mut f = vec![[0.0; 3]; nv];
    let mut bone = zero_bone.clone();
    let mut u_before = u.clone();
    // Continuation: the bone move in `load_steps` equal increments, each solved from the last.
    for step in 1..=p.load_steps {
        let frac = step as f64 / p.load_steps as f64;
        bone = bone_displacement_mm.iter().map(|t| t.map(|x| frac * x)).collect();
        let mut r;
        (r, f) = residual(&u, &bone, &system)?;
        // The step's reference residual: the new increment at the last solution. The tolerance
        // is relative to it, not to the predictor's (possibly round-off sized) residual.
        let r0 = norm(&r);
        // Secant predictor: extrapolate the last increment's response when that lowers ‖R‖.
        if step > 1 {
            let guess: Vec<f64> = u.iter().zip(&u_before).map(|(a, b)| 2.0 * a - b).collect();
            let (rg, fg) = residual(&guess, &bone, &system)?;
            if norm(&rg) < r0 {
                (u_before, u, r, f) = (u.clone(), guess, rg, fg);
            } else {
                u_before = u.clone();
            }
        } else {
            u_before = u.clone();
        }
        if refactorise && step > 1 {
            (system, lu) = factorise(&u, &bone)?;
        }
        history.push(if r0 > 0.0 { norm(&r) / r0 } else { 0.0 });
        history_step.push(step);
        let mut step_iterations = 0;
        while r0 > 0.0 && *history.last().unwrap_or(&0.0) > p.tolerance {
            if step_iterations == p.max_iterations {
                let this: Vec<f64> =
                    history.iter().zip(&history_step).filter(|(_, &s)| s == step).map(|(h, _)| *h).collect();
                return Err(Error::Numerical(format!(
                    "the bivariate iteration did not converge in {} iterations at load step {step} of {} (relative \
                     residuals {:?}; {} springs turned over, their bone end moved past the skin end); raise \
                     max_iterations or load_steps, use tangent Full, soften the springs (force_scale), or use \
                     linearised_springs",
                    p.max_iterations,
                    p.load_steps,
                    this,
                    turned_over_springs(springs, &nodal(&u), &bone)
                )));
            }
            if step_iterations > 0 && refactorise {
                (system, lu) = factorise(&u, &bone)?;
            }
            let du = lu.solve(&r)?;
            let check = norm(&mat_vec(system.k_ff(), &du).iter().zip(&r).map(|(a, b)| a - b).collect::<Vec<_>>());
            if !(check <= 1e-6 * norm(&r)) {
                return Err(Error::Numerical(format!(
                    "the bivariate system is singular (linear-solve residual {check:.3e}): the springs and rigid \
                     vertices do not hold the skin; enable strut springs, or mark rigid skin vertices"
                )));
            }
            // Round-off floor: an update this small cannot lower ‖R‖ any further (stiff rigid
            // springs beside soft ones put the floor above a strict `tolerance`).
            if du.iter().fold(0.0f64, |a, d| a.max(d.abs())) <= p.step_tolerance_mm {
                stopped_on_update.push(step);
                break;
            }
            // Backtracking: halve the step until the residual drops.
            let (r_now, mut omega, mut halvings) = (norm(&r), p.relaxation, 0);
            loop {
                let mut trial = u.clone();
                for (g, d) in system.free_dofs().iter().zip(&du) {
                    trial[*g] += omega * d;
                }
                let (rt, ft) = residual(&trial, &bone, &system)?;
                if norm(&rt) < r_now || halvings >= p.max_halvings {
                    (u, r, f) = (trial, rt, ft);
                    break;
                }
                omega *= 0.5;
                halvings += 1;
            }
            iterations += 1;
            step_iterations += 1;
            let rel = norm(&r) / r0;
            history.push(rel);
            history_step.push(step);
            if !(rel < 1e6) {
                return Err(Error::Numerical(format!(
                    "the bivariate iteration diverged at load step {step} (relative residuals {history:?}); raise \
                     load_steps, lower relaxation or force_scale"
                )));
            }
        }
    }
    let bone_displacement_mm = &bone;
    let displacement_mm = nodal(&u);
    let stretch = spring_stretch_mm(springs, &displacement_mm, bone_displacement_mm)?;
    let live = || stretch.iter().zip(&springs.springs).filter(|(_, s)| s.stiffness_n_per_mm3 > 0.0).map(|(x, _)| *x);
    let mags: Vec<f64> = f.iter().map(|v| norm(v)).collect();
    let forces = SpringForceStats {
        max_traction_n_per_mm2: mags.iter().copied().fold(0.0, f64::max),
        mean_traction_n_per_mm2: mags.iter().sum::<f64>() / nv as f64,
        max_stretch_mm: live().fold(f64::NEG_INFINITY, f64::max).max(0.0),
        min_stretch_mm: live().fold(f64::INFINITY, f64::min).min(0.0),
    };
    Ok(BivariateSolution {
        displacement_mm,
        residual_history: history,
        history_step,
        stopped_on_update,
        iterations,
        traction_n_per_mm2: f,
        forces,
    })
}
