//! The linearised bivariate model, factorised once, for many load cases (§19.8 on the bivariate
//! model): muscle tractions of action units and small bone moves (jaw rotation), one solve each.
//!
//! With eq. 6.1 linearised about the rest axes ([`spring_forces_linearised`]), equilibrium
//! `K U = L (t + f_lin(U, τ))` is linear in the surface traction `t` and the bone move `τ`:
//!
//! ```text
//! (K ⊗ I₃ + L T₀) U = L (t + f_lin(0, τ)),     T₀ = k_c Σ c n₀n₀ᵀ
//! ```
//!
//! so one LU of `A₀` serves every right-hand side, and responses superpose exactly.

use super::loads::{spring_forces_linearised, spring_tangents, surface_loads};
use super::solve::ELEMENT_NAMES;
use super::solve::{plate_system, system_matrix, BivariateParams, PlateSystem};
use super::springs::SpringMesh;
use super::surface::AlphaBeta;
use crate::decl::{Declared, Field};
use crate::expression::facs::{default_facs, FacsTable};
use crate::expression::muscles::MuscleSet;
use crate::fem::plate::{PlateMembraneParams, SurfaceElement};
use crate::fem::sparse::{DirichletSystem, Factorization, FactorizationKind};
use crate::{Error, Result, TriMesh};
use serde::{Deserialize, Serialize};

/// Parameters of the action-unit basis on the bivariate model: muscles, action units, the
/// skin's uniform α and β, and the surface element.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BivariateActionUnitBasisParams {
    /// The muscle set; empty means the phantom's default muscles from the landmarks.
    pub muscles: MuscleSet,
    /// The action units. Default [`default_facs`] (Table 7.1).
    pub facs: FacsTable,
    /// Stretching α of the skin, N/mm. Default 0.01.
    pub alpha: f64,
    /// Bending β of the skin, N·mm. Default 0.02.
    pub beta: f64,
    /// Surface element. Default N9*.
    pub element: SurfaceElement,
    /// Gauss points per direction. Default 5.
    pub quadrature_order: usize,
    /// The thesis's k_c on the spring forces. Default 1.
    pub force_scale: f64,
}

impl Default for BivariateActionUnitBasisParams {
    fn default() -> Self {
        let d = BivariateParams::default();
        Self {
            muscles: MuscleSet::default(),
            facs: default_facs(),
            alpha: 0.01,
            beta: 0.02,
            element: d.plate.element,
            quadrature_order: d.plate.quadrature_order,
            force_scale: d.force_scale,
        }
    }
}

impl BivariateActionUnitBasisParams {
    /// The linear model's parameters (the iteration parameters are unused).
    pub fn solver_params(&self) -> BivariateParams {
        BivariateParams {
            plate: PlateMembraneParams { element: self.element, quadrature_order: self.quadrature_order },
            force_scale: self.force_scale,
            ..Default::default()
        }
    }
}

impl Declared for BivariateActionUnitBasisParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::record::<MuscleSet>(
                "muscles",
                "MuscleSet",
                "muscle file (mm, Pa), usually include(\"muscles_phantom.ron\"); default empty = the phantom's default muscles from `landmarks`",
            ),
            Field::record::<FacsTable>(
                "facs",
                "FacsTable",
                "action units FacsTable(action_units: [(name, number, muscles: {muscle: activation}, jaw_deg)]); default Table 7.1",
            ),
            Field::float("alpha", 0.0, 1e6, "N/mm", "stretching α of the skin (thesis typical 0.01)"),
            Field::float("beta", 0.0, 1e6, "N·mm", "bending β of the skin (thesis typical 0.02)"),
            Field::choice("element", ELEMENT_NAMES, "surface element"),
            Field::int("quadrature_order", 2, 16, "", "Gauss points per direction"),
            Field::float("force_scale", 1e-9, 1e9, "", "the thesis's k_c on the spring forces"),
        ]
    }
}

/// The linearised bivariate system of one skin, springs and α, β, factorised.
pub struct LinearBivariate {
    springs: SpringMesh,
    plate: PlateSystem,
    system: DirichletSystem,
    lu: Factorization,
    force_scale: f64,
}

impl LinearBivariate {
    /// Assembles `A₀ = K ⊗ I₃ + L T₀` and factorises it (`p.plate`, `p.force_scale`; the
    /// iteration parameters are not used). `rigid_vertices` as in
    /// [`solve_bivariate`](super::solve_bivariate).
    pub fn new(
        skin: &TriMesh,
        springs: &SpringMesh,
        alpha_beta: &AlphaBeta,
        rigid_vertices: &[bool],
        p: &BivariateParams,
    ) -> Result<Self> {
        p.validate()?;
        let nv = skin.n_vertices();
        if springs.skin_mm.len() != nv {
            return Err(Error::invalid(format!(
                "skin has {nv} vertices, the spring mesh {}: build the springs on this skin",
                springs.skin_mm.len()
            )));
        }
        if !rigid_vertices.is_empty() && rigid_vertices.len() != nv {
            return Err(Error::invalid(format!("{} rigid flags for {nv} skin vertices", rigid_vertices.len())));
        }
        let plate = plate_system(skin, alpha_beta, rigid_vertices, &p.plate)?;
        let t0 = spring_tangents(springs, &vec![[0.0; 3]; nv], &vec![[0.0; 3]; springs.skull_mm.len()], p.force_scale)?;
        let system = DirichletSystem::new(&system_matrix(&plate.k, &plate.l, &t0)?, &plate.constrained)?;
        let lu = Factorization::new(system.k_ff(), FactorizationKind::Lu)?;
        Ok(Self { springs: springs.clone(), plate, system, lu, force_scale: p.force_scale })
    }

    /// Skin vertices.
    pub fn n_vertices(&self) -> usize {
        self.springs.skin_mm.len()
    }

    /// The skin displacement (mm per vertex) under a surface traction (N/mm² per skin vertex,
    /// linear over each triangle; empty = none) and a bone move (mm per skull vertex; empty =
    /// none).
    pub fn response(&self, traction_n_per_mm2: &[[f64; 3]], bone_mm: &[[f64; 3]]) -> Result<Vec<[f64; 3]>> {
        let nv = self.n_vertices();
        let mut f = vec![[0.0; 3]; nv];
        if !traction_n_per_mm2.is_empty() {
            if traction_n_per_mm2.len() != nv {
                return Err(Error::invalid(format!("{} tractions for {nv} skin vertices", traction_n_per_mm2.len())));
            }
            f.copy_from_slice(traction_n_per_mm2);
        }
        if !bone_mm.is_empty() {
            let z = vec![[0.0; 3]; nv];
            for (fi, g) in f.iter_mut().zip(spring_forces_linearised(&self.springs, &z, bone_mm, self.force_scale)?) {
                for c in 0..3 {
                    fi[c] += g[c];
                }
            }
        }
        if f.iter().flatten().any(|x| !x.is_finite()) {
            return Err(Error::invalid("traction or bone move has a non-finite component"));
        }
        let r: Vec<f64> = surface_loads(&self.plate.l, &f).concat();
        let du = self.lu.solve(&self.system.reduced_rhs(&r, &vec![0.0; self.plate.constrained.len()])?)?;
        let mut u = vec![0.0; 3 * self.plate.n];
        for (g, d) in self.system.free_dofs().iter().zip(du) {
            u[*g] = d;
        }
        let n = self.plate.n;
        Ok((0..nv).map(|v| std::array::from_fn(|c| u[c * n + 3 * v])).collect())
    }
}
