//! The mixed u–p system solved as a symmetric positive definite one.
//!
//! The pressures are element-constant and discontinuous, so each prism's pressure row
//! `k_eᵀ u_e − C_e p_e = g_e` (`k_e` = the element's `K_up` column, `C_e = V_e/κ_e`) can be solved
//! for `p_e` inside the element. With a proximal weight `W_e ≥ 0` per prism the iteration
//!
//! * `S_W u⁽ⁱ⁺¹⁾ = f − Σ_e k_e (W_e p_e⁽ⁱ⁾ − g_e)/(C_e + W_e)`, `S_W = K_dev + Σ_e k_e k_eᵀ/(C_e + W_e)`,
//! * `p_e⁽ⁱ⁺¹⁾ = (W_e p_e⁽ⁱ⁾ + k_eᵀ u_e⁽ⁱ⁺¹⁾ − g_e)/(C_e + W_e)`
//!
//! has the mixed solution as its fixed point, and `S_W` is SPD (the deviatoric stiffness plus a
//! positive semi-definite volumetric term) with the sparsity of the displacement-only matrix, so it
//! takes faer's supernodal Cholesky. Where the bulk modulus is moderate (`C_e` not small against the
//! element's own stiffness scale) `W_e = 0`: exact static condensation, one solve. Where the tissue
//! is (nearly) incompressible, `C_e + W_e` is floored at that scale divided by [`PENALTY_RATIO`]: an
//! augmented-Lagrangian (Uzawa-type) iteration on the one factorisation, each step two triangular
//! solves, converging at a rate of about `1/PENALTY_RATIO` per step on inf–sup stable modes,
//! accelerated by GMRES for the modes it converges on slowly.
//! Written by hand: faer factorises, but no crate condenses element pressures.

use super::elasticity::rigid_modes_hint;
use super::sparse::{assemble_by, DirichletSystem, ElementMatrix, Factorization, FactorizationKind};

use crate::{Error, Result};
use rayon::prelude::*;

/// Volumetric penalty cap against an element's deviatoric stiffness scale. Measured on the
/// surgery model at ν = 0.5 (pressure modes its mesh barely controls): 1e3 and 1e4 leave GMRES at
/// 1e-5 and 2e-9 after 300 steps; 1e5 converges in 43 steps with `‖r_u‖` 1e-11 N and 5.5e-8 mm
/// from the LU; 1e6 in 22 steps but `‖r_u‖` 1e-10 N and 4e-7 mm (the conditioning of `S_W`).
const PENALTY_RATIO: f64 = 1e5;

/// Limit of the pressure iteration's steps (each two triangular solves).
const MAX_ITERATIONS: usize = 400;

/// One prism's pressure row.
struct PressureRow {
    /// Global displacement DOFs of the element.
    dofs: [usize; 18],
    /// The element's `K_up` column (N/MPa ≡ mm²).
    k: [f64; 18],
    /// `C_e = V_e / κ_e` (mm³/MPa), ≥ 0.
    c: f64,
    /// The proximal weight `W_e` (0 where the condensation is exact).
    w: f64,
}

/// The condensed, factorised displacement system of a mixed u–p model with prescribed DOFs.
pub(super) struct CondensedMixed {
    n_u: usize,
    rows: Vec<PressureRow>,
    system: DirichletSystem,
    factor: Factorization,
}

/// What a condensed solve returns per case: the global displacement vector and the pressures,
/// and the iterations it took.
pub(super) struct CondensedSolution {
    /// `[u (n_u); p (n_elements)]`, prescribed values included.
    pub full: Vec<f64>,
    /// Iterations of the augmented-Lagrangian loop (1 = exact condensation).
    pub iterations: usize,
}

impl CondensedMixed {
    /// Condenses the mixed 19×19 element matrices (local DOFs `3a + c`, then the pressure),
    /// eliminates the `constrained` displacement DOFs and factorises by Cholesky.
    pub(super) fn new(n_u: usize, elements: &[ElementMatrix], constrained: &[usize]) -> Result<Self> {
        let n = 19;
        let mut rows = Vec::with_capacity(elements.len());
        for (e, m) in elements.iter().enumerate() {
            if m.dofs.len() != n || m.values.len() != n * n {
                return Err(Error::invalid(format!("element {e}: a mixed prism has 19 DOFs, got {}", m.dofs.len())));
            }
            let k: [f64; 18] = std::array::from_fn(|i| m.values[i * n + 18]);
            let c = -m.values[18 * n + 18];
            // The element's deviatoric stiffness scale against its volumetric one: their ratio
            // at `C + W` is `k·k / ((C + W) · mean diag)`; cap it at PENALTY_RATIO.
            let mean_diag = (0..18).map(|i| m.values[i * n + i]).sum::<f64>() / 18.0;
            let kk: f64 = k.iter().map(|v| v * v).sum();
            if !(c >= 0.0) || !(mean_diag > 0.0) {
                return Err(Error::Numerical(format!(
                    "element {e}: the mixed element matrix is not of the u–p form (V/κ = {c}, mean diagonal {mean_diag})"
                )));
            }
            let floor = kk / (PENALTY_RATIO * mean_diag);
            let w = (floor - c).max(0.0);
            if let Some(bad) = m.dofs[..18].iter().find(|&&d| d >= n_u) {
                return Err(Error::invalid(format!(
                    "element {e}: displacement DOF {bad} is out of range ({n_u} DOFs)"
                )));
            }
            let dofs: [usize; 18] = std::array::from_fn(|i| m.dofs[i]);
            rows.push(PressureRow { dofs, k, c, w });
        }
        let s = assemble_by(
            n_u,
            rows.len(),
            |e| &rows[e].dofs,
            |e, i, j| {
                let r = &rows[e];
                elements[e].values[i * n + j] + r.k[i] * r.k[j] / (r.c + r.w)
            },
        );
        let system = DirichletSystem::new(&s, constrained)?;
        let factor = Factorization::new(system.k_ff(), FactorizationKind::Cholesky).map_err(rigid_modes_hint)?;
        Ok(Self { n_u, rows, system, factor })
    }

    /// Whether a solve iterates (some prism is near-incompressible) rather than condensing exactly.
    pub(super) fn iterates(&self) -> bool {
        self.rows.iter().any(|r| r.w > 0.0)
    }

    /// One step of the pressure iteration for a batch: `u = S_W⁻¹(f − Σ k (W p − g)/(C + W))`
    /// with the prescribed values, and `p' = (W p + kᵀu − g)/(C + W)`. A case is
    /// `(load, prescribed values)`; `None` is the homogeneous map (no load, zero prescribed).
    fn step(&self, cases: &[Option<(&[f64], &[f64])>], p: &[Vec<f64>]) -> Result<Vec<(Vec<f64>, Vec<f64>)>> {
        let zeros = vec![0.0; self.system.constrained_dofs().len()];
        let load = |case: &Option<(&[f64], &[f64])>, i: usize| case.and_then(|c| c.0.get(i).copied()).unwrap_or(0.0);
        let rhs = cases
            .par_iter()
            .zip(p)
            .map(|(case, p)| {
                let mut f: Vec<f64> = (0..self.n_u).map(|i| load(case, i)).collect();
                for (e, r) in self.rows.iter().enumerate() {
                    let s = (r.w * p[e] - load(case, self.n_u + e)) / (r.c + r.w);
                    for (d, k) in r.dofs.iter().zip(&r.k) {
                        f[*d] -= k * s;
                    }
                }
                self.system.reduced_rhs(&f, case.map_or(&zeros[..], |c| c.1))
            })
            .collect::<Result<Vec<_>>>()?;
        let solved = self.factor.solve_many(&rhs)?;
        Ok(cases
            .par_iter()
            .zip(p)
            .zip(solved)
            .map(|((case, p), u_f)| {
                let full = self.system.expand(&u_f, case.map_or(&zeros[..], |c| c.1));
                let next = self
                    .rows
                    .iter()
                    .enumerate()
                    .map(|(e, r)| {
                        let ku: f64 = r.dofs.iter().zip(&r.k).map(|(d, k)| k * full[*d]).sum();
                        (r.w * p[e] + ku - load(case, self.n_u + e)) / (r.c + r.w)
                    })
                    .collect();
                (full, next)
            })
            .collect())
    }

    /// Solves the mixed system for several cases `(global load, prescribed values)`; the load has
    /// `n_u + n_elements` entries (displacement rows, then pressure rows) or is empty for none.
    ///
    /// With every `W_e = 0` one step is exact. Otherwise the pressures solve `(I − T₀) p = T(0)`,
    /// `T` the step above and `T₀` its homogeneous part, by GMRES: the plain iteration gains
    /// about three digits a step on well-controlled pressure modes but only `W/(C + W)` on modes
    /// the displacements barely see (e.g. ν = 0.4999 with most nodes prescribed), which GMRES
    /// takes in a few more steps.
    pub(super) fn solve_many(&self, cases: &[(&[f64], &[f64])]) -> Result<Vec<CondensedSolution>> {
        let n_e = self.rows.len();
        let some: Vec<Option<(&[f64], &[f64])>> = cases.iter().map(|&c| Some(c)).collect();
        let first = self.step(&some, &vec![vec![0.0; n_e]; cases.len()])?;
        if !self.iterates() {
            return Ok(first
                .into_iter()
                .map(|(mut full, p)| {
                    full.extend(p);
                    CondensedSolution { full, iterations: 1 }
                })
                .collect());
        }
        let mut out = Vec::with_capacity(cases.len());
        for (c, (_, t)) in first.into_iter().enumerate() {
            let mut steps = 1;
            let operator = |v: &[f64], steps: &mut usize| -> Result<Vec<f64>> {
                *steps += 1;
                let (_, tv) = self.step(&[None], &[v.to_vec()])?.pop().expect("one case");
                Ok(v.iter().zip(tv).map(|(a, b)| a - b).collect())
            };
            let p = gmres(&t, |v| operator(v, &mut steps)).map_err(|e| {
                Error::Numerical(format!(
                    "the condensed mixed solve (case {c}): {e}; the pressure field has modes the displacements do not control, use solver \"lu\""
                ))
            })?;
            let (mut full, p_final) = self.step(&some[c..=c], &[p])?.pop().expect("one case");
            full.extend(p_final);
            out.push(CondensedSolution { full, iterations: steps + 1 });
        }
        Ok(out)
    }
}

/// Relative residual at which [`gmres`] stops.
const GMRES_TOLERANCE: f64 = 1e-13;

/// Krylov vectors kept before a restart.
const GMRES_RESTART: usize = 100;

/// Solves `A x = b` by restarted GMRES (modified Gram–Schmidt, Givens rotations), `A` given as a
/// product; the pressure spaces are small (one unknown per prism) and `A` is close to the
/// identity, so no preconditioner. Written by hand: faer has no sparse Krylov solver.
fn gmres(b: &[f64], mut apply: impl FnMut(&[f64]) -> Result<Vec<f64>>) -> std::result::Result<Vec<f64>, String> {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let norm = |a: &[f64]| dot(a, a).sqrt();
    let b_norm = norm(b);
    let mut x = vec![0.0; b.len()];
    if b_norm == 0.0 {
        return Ok(x);
    }
    let mut residual = b_norm;
    for _ in 0..MAX_ITERATIONS.div_ceil(GMRES_RESTART) {
        let ax = apply(&x).map_err(|e| e.to_string())?;
        let r: Vec<f64> = b.iter().zip(&ax).map(|(b, a)| b - a).collect();
        let beta = norm(&r);
        if beta <= GMRES_TOLERANCE * b_norm {
            return Ok(x);
        }
        let mut basis = vec![r.iter().map(|v| v / beta).collect::<Vec<f64>>()];
        let mut h: Vec<Vec<f64>> = vec![];
        let (mut cs, mut sn): (Vec<f64>, Vec<f64>) = (vec![], vec![]);
        let mut g = vec![beta];
        for j in 0..GMRES_RESTART {
            let mut w = apply(&basis[j]).map_err(|e| e.to_string())?;
            let mut col = Vec::with_capacity(j + 2);
            for v in &basis {
                let hij = dot(&w, v);
                for (wi, vi) in w.iter_mut().zip(v) {
                    *wi -= hij * vi;
                }
                col.push(hij);
            }
            let wn = norm(&w);
            col.push(wn);
            for i in 0..j {
                let (a, b) = (col[i], col[i + 1]);
                col[i] = cs[i] * a + sn[i] * b;
                col[i + 1] = -sn[i] * a + cs[i] * b;
            }
            let d = col[j].hypot(col[j + 1]);
            cs.push(col[j] / d);
            sn.push(col[j + 1] / d);
            col[j] = d;
            col[j + 1] = 0.0;
            g.push(-sn[j] * g[j]);
            g[j] *= cs[j];
            h.push(col);
            residual = g[j + 1].abs();
            let done = residual <= GMRES_TOLERANCE * b_norm || wn == 0.0;
            if !done {
                basis.push(w.iter().map(|v| v / wn).collect());
            }
            if done || j + 1 == GMRES_RESTART {
                // Back-substitution for the Krylov coefficients.
                let k = h.len();
                let mut y = vec![0.0; k];
                for i in (0..k).rev() {
                    let s: f64 = (i + 1..k).map(|l| h[l][i] * y[l]).sum();
                    y[i] = (g[i] - s) / h[i][i];
                }
                for (yi, v) in y.iter().zip(&basis) {
                    for (xi, vi) in x.iter_mut().zip(v) {
                        *xi += yi * vi;
                    }
                }
                if done {
                    return Ok(x);
                }
                break;
            }
        }
    }
    Err(format!("GMRES stopped at a relative residual of {:.1e} after {MAX_ITERATIONS} steps", residual / b_norm))
}
