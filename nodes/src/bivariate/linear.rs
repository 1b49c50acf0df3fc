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
use super::solve::{plate_system, system_matrix, BivariateParams, PlateSystem};
use super::springs::SpringMesh;
use super::surface::AlphaBeta;
use crate::fem::sparse::{DirichletSystem, Factorization, FactorizationKind};
use crate::{Error, Result, TriMesh};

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
