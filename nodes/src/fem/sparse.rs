//! Global assembly into faer sparse matrices, elimination of prescribed DOFs, and solvers.
//!
//! * [`assemble`]: element matrices (computed in parallel by the caller, collected in element
//!   order) are summed column by column in element order, so the result is bit-for-bit
//!   deterministic regardless of the thread count.
//! * [`DirichletSystem`]: partitions DOFs into free `f` and constrained `c`, stores `K_ff` and
//!   `K_fc`, and forms `R_f − K_fc U_c` for any number of right-hand sides (eq. §17).
//! * [`Factorization`]: sparse `LLᵀ` (SPD) or `LU` with partial pivoting (symmetric indefinite
//!   saddle-point systems such as the mixed u–p matrix). Factor once, solve many right-hand sides.
//! * [`solve_pcg_jacobi`]: conjugate gradients with a diagonal preconditioner, as in the thesis
//!   (SPD systems only).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering};
use faer::sparse::linalg::solvers::Lu;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Mat, Side};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Sparse matrix type used throughout `fem` (column-compressed, `usize` indices).
pub type SparseMatrix = SparseColMat<usize, f64>;

/// A dense element matrix with its global DOF indices.
#[derive(Clone, Debug, PartialEq)]
pub struct ElementMatrix {
    /// Global DOF of each local row/column.
    pub dofs: Vec<usize>,
    /// Row-major `dofs.len() × dofs.len()` entries.
    pub values: Vec<f64>,
}

/// Assembles `K = Σ_e K'_e` (eq. 3.48) into an `n_dofs × n_dofs` sparse matrix.
pub fn assemble(n_dofs: usize, elements: &[ElementMatrix]) -> Result<SparseMatrix> {
    for (index, e) in elements.iter().enumerate() {
        let n = e.dofs.len();
        if e.values.len() != n * n {
            return Err(Error::invalid(format!(
                "element {index}: {} values for {n} DOFs (expected {})",
                e.values.len(),
                n * n
            )));
        }
        if let Some(bad) = e.dofs.iter().find(|&&d| d >= n_dofs) {
            return Err(Error::invalid(format!(
                "element {index}: DOF {bad} is out of range for a system of {n_dofs} DOFs"
            )));
        }
        if let Some(k) = e.values.iter().position(|v| !v.is_finite()) {
            return Err(Error::Numerical(format!(
                "element {index}: non-finite stiffness entry ({}, {}); check its geometry and material",
                k / n,
                k % n
            )));
        }
    }
    Ok(assemble_by(
        n_dofs,
        elements.len(),
        |e| &elements[e].dofs,
        |e, i, j| elements[e].values[i * elements[e].dofs.len() + j],
    ))
}

/// Columns assembled per parallel task (each task keeps one row-position scratch of `n_dofs`).
const COLUMNS_PER_TASK: usize = 2048;

/// Assembles `K[dofs(e)[i], dofs(e)[j]] += value(e, i, j)` column by column: the pattern is
/// the union of the elements' DOF sets, and each column sums its elements' entries in element
/// order, so the result is bit-for-bit the same for any thread count. DOFs must be `< n_dofs`.
/// Written by hand: faer's triplet constructor sorts every entry (for the surgery model, 22
/// million) where the element-to-DOF incidence gives each column's rows directly.
pub(super) fn assemble_by<'a, D, V>(n_dofs: usize, n_elements: usize, dofs: D, value: V) -> SparseMatrix
where
    D: Fn(usize) -> &'a [usize] + Sync,
    V: Fn(usize, usize, usize) -> f64 + Sync,
{
    // The incidence DOF → (element, local index), in element order.
    let mut start = vec![0usize; n_dofs + 1];
    for e in 0..n_elements {
        for &d in dofs(e) {
            start[d + 1] += 1;
        }
    }
    for j in 0..n_dofs {
        start[j + 1] += start[j];
    }
    let mut cursor = start.clone();
    let mut incidence = vec![(0usize, 0usize); start[n_dofs]];
    for e in 0..n_elements {
        for (l, &d) in dofs(e).iter().enumerate() {
            incidence[cursor[d]] = (e, l);
            cursor[d] += 1;
        }
    }
    let chunks: Vec<(Vec<usize>, Vec<usize>, Vec<f64>)> = (0..n_dofs.div_ceil(COLUMNS_PER_TASK))
        .into_par_iter()
        .map(|c| {
            let mut position = vec![usize::MAX; n_dofs];
            let (mut counts, mut rows, mut vals) = (vec![], vec![], vec![]);
            for j in c * COLUMNS_PER_TASK..((c + 1) * COLUMNS_PER_TASK).min(n_dofs) {
                let first = rows.len();
                for &(e, _) in &incidence[start[j]..start[j + 1]] {
                    for &r in dofs(e) {
                        if position[r] == usize::MAX {
                            position[r] = 0;
                            rows.push(r);
                        }
                    }
                }
                rows[first..].sort_unstable();
                for (k, &r) in rows[first..].iter().enumerate() {
                    position[r] = first + k;
                }
                vals.resize(rows.len(), 0.0);
                for &(e, l) in &incidence[start[j]..start[j + 1]] {
                    for (i, &r) in dofs(e).iter().enumerate() {
                        vals[position[r]] += value(e, i, l);
                    }
                }
                for &r in &rows[first..] {
                    position[r] = usize::MAX;
                }
                counts.push(rows.len() - first);
            }
            (counts, rows, vals)
        })
        .collect();
    let mut col_ptr = Vec::with_capacity(n_dofs + 1);
    col_ptr.push(0);
    let (mut row_idx, mut val) = (vec![], vec![]);
    for (counts, rows, vals) in chunks {
        for c in counts {
            col_ptr.push(col_ptr.last().copied().unwrap_or(0) + c);
        }
        row_idx.extend(rows);
        val.extend(vals);
    }
    SparseColMat::new(SymbolicSparseColMat::new_checked(n_dofs, n_dofs, col_ptr, None, row_idx), val)
}

/// `y = K x` for a column-compressed matrix.
pub fn mat_vec(k: &SparseMatrix, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; k.nrows()];
    let col_ptr = k.symbolic().col_ptr();
    let row_idx = k.symbolic().row_idx();
    let val = k.val();
    for (j, xj) in x.iter().enumerate().take(k.ncols()) {
        for idx in col_ptr[j]..col_ptr[j + 1] {
            y[row_idx[idx]] += val[idx] * xj;
        }
    }
    y
}

/// `K X` for several vectors at once: each stored entry of `K` is read once for all of them
/// (the residuals of a batch of load cases on one matrix).
pub fn mat_vec_many(k: &SparseMatrix, xs: &[&[f64]]) -> Vec<Vec<f64>> {
    let m = xs.len();
    let (n_rows, n_cols) = (k.nrows(), k.ncols());
    // Row-major blocks: the inner loop runs over the m vectors, contiguous.
    let mut x = vec![0.0; n_cols * m];
    for (c, v) in xs.iter().enumerate() {
        for (j, xj) in v.iter().enumerate().take(n_cols) {
            x[j * m + c] = *xj;
        }
    }
    let mut y = vec![0.0; n_rows * m];
    let col_ptr = k.symbolic().col_ptr();
    let row_idx = k.symbolic().row_idx();
    let val = k.val();
    for j in 0..n_cols {
        let xj = &x[j * m..(j + 1) * m];
        for idx in col_ptr[j]..col_ptr[j + 1] {
            let (a, r) = (val[idx], row_idx[idx]);
            for (yi, xi) in y[r * m..(r + 1) * m].iter_mut().zip(xj) {
                *yi += a * xi;
            }
        }
    }
    (0..m).map(|c| (0..n_rows).map(|i| y[i * m + c]).collect()).collect()
}

/// Euclidean norm of `K x − b`.
pub fn residual_norm(k: &SparseMatrix, x: &[f64], b: &[f64]) -> f64 {
    mat_vec(k, x).iter().zip(b).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt()
}

/// Diagonal of a square sparse matrix.
pub fn diagonal(k: &SparseMatrix) -> Vec<f64> {
    let mut d = vec![0.0; k.nrows()];
    let col_ptr = k.symbolic().col_ptr();
    let row_idx = k.symbolic().row_idx();
    for (j, dj) in d.iter_mut().enumerate().take(k.ncols()) {
        for idx in col_ptr[j]..col_ptr[j + 1] {
            if row_idx[idx] == j {
                *dj += k.val()[idx];
            }
        }
    }
    d
}

/// Norm of `x`.
pub fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// `K_ff`, `K_fc` and the DOF maps of a system with prescribed (Dirichlet) DOFs.
#[derive(Clone, Debug)]
pub struct DirichletSystem {
    n_dofs: usize,
    /// Global DOF of each free index.
    free_dofs: Vec<usize>,
    /// Global DOF of each constrained index (order as given to [`DirichletSystem::new`]).
    constrained_dofs: Vec<usize>,
    k_ff: SparseMatrix,
    k_fc: SparseMatrix,
}

const UNSET: usize = usize::MAX;

impl DirichletSystem {
    /// Splits `k` (square) by the constrained DOF list (no duplicates, each `< n`).
    pub fn new(k: &SparseMatrix, constrained_dofs: &[usize]) -> Result<Self> {
        let n = k.nrows();
        if k.ncols() != n {
            return Err(Error::invalid(format!("stiffness matrix is {}×{}; it must be square", n, k.ncols())));
        }
        // slot[g] = free index, or constrained index + n (UNSET never survives).
        let mut slot = vec![UNSET; n];
        for (ci, &g) in constrained_dofs.iter().enumerate() {
            if g >= n {
                return Err(Error::invalid(format!("prescribed DOF {g} is out of range for a system of {n} DOFs")));
            }
            if slot[g] != UNSET {
                return Err(Error::invalid(format!("DOF {g} is prescribed twice; give each DOF one value")));
            }
            slot[g] = n + ci;
        }
        let mut free_dofs = Vec::with_capacity(n - constrained_dofs.len());
        for (g, s) in slot.iter_mut().enumerate() {
            if *s == UNSET {
                *s = free_dofs.len();
                free_dofs.push(g);
            }
        }
        // Free indices keep the global order, so each column's rows stay sorted: the blocks
        // are copied column by column (K_fc's columns in the order the constraints are given).
        let col_ptr = k.symbolic().col_ptr();
        let row_idx = k.symbolic().row_idx();
        let val = k.val();
        let block = |columns: &mut dyn Iterator<Item = usize>, n_cols: usize| {
            let (mut ptr, mut rows, mut vals) = (vec![0], vec![], vec![]);
            for j in columns {
                for idx in col_ptr[j]..col_ptr[j + 1] {
                    let si = slot[row_idx[idx]];
                    if si < n {
                        rows.push(si);
                        vals.push(val[idx]);
                    }
                }
                ptr.push(rows.len());
            }
            SparseColMat::new(SymbolicSparseColMat::new_checked(free_dofs.len(), n_cols, ptr, None, rows), vals)
        };
        let k_ff = block(&mut free_dofs.iter().copied(), free_dofs.len());
        let k_fc = block(&mut constrained_dofs.iter().copied(), constrained_dofs.len());
        Ok(Self { n_dofs: n, free_dofs, constrained_dofs: constrained_dofs.to_vec(), k_ff, k_fc })
    }

    /// The free-free block `K_ff`.
    pub fn k_ff(&self) -> &SparseMatrix {
        &self.k_ff
    }

    /// Global DOF of each free index.
    pub fn free_dofs(&self) -> &[usize] {
        &self.free_dofs
    }

    /// Global DOF of each constrained index.
    pub fn constrained_dofs(&self) -> &[usize] {
        &self.constrained_dofs
    }

    /// `R_f − K_fc U_c`; `r_global` has `n` entries (or is empty for zero loads), `u_c` one per
    /// constrained DOF in the order given to [`DirichletSystem::new`].
    pub fn reduced_rhs(&self, r_global: &[f64], u_c: &[f64]) -> Result<Vec<f64>> {
        if u_c.len() != self.constrained_dofs.len() {
            return Err(Error::invalid(format!(
                "{} prescribed values for {} prescribed DOFs",
                u_c.len(),
                self.constrained_dofs.len()
            )));
        }
        if !r_global.is_empty() && r_global.len() != self.n_dofs {
            return Err(Error::invalid(format!("load vector has {} entries for {} DOFs", r_global.len(), self.n_dofs)));
        }
        let kfc_uc = mat_vec(&self.k_fc, u_c);
        Ok(self.free_dofs.iter().zip(kfc_uc).map(|(&g, k)| r_global.get(g).copied().unwrap_or(0.0) - k).collect())
    }

    /// Scatters free and prescribed values back into a global vector.
    pub fn expand(&self, u_f: &[f64], u_c: &[f64]) -> Vec<f64> {
        let mut u = vec![0.0; self.n_dofs];
        for (&g, v) in self.free_dofs.iter().zip(u_f) {
            u[g] = *v;
        }
        for (&g, v) in self.constrained_dofs.iter().zip(u_c) {
            u[g] = *v;
        }
        u
    }
}

/// Which sparse direct factorisation to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FactorizationKind {
    /// `LLᵀ` (Cholesky) for symmetric positive definite matrices; fails on a non-positive pivot.
    Cholesky,
    /// `LU` with partial pivoting, for symmetric indefinite (saddle-point) or general matrices.
    Lu,
}

enum Inner {
    Llt(Box<Cholesky>),
    Lu(Box<Lu<usize, f64>>),
}

/// A Cholesky factor: the symbolic structure (AMD order, supernodal or simplicial as faer
/// chooses) and the values of `L`.
struct Cholesky {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
}

impl Cholesky {
    /// Factorises `k` (lower triangle read).
    fn new(k: &SparseMatrix) -> std::result::Result<Self, String> {
        let symbolic =
            factorize_symbolic_cholesky(k.symbolic(), Side::Lower, SymmetricOrdering::Amd, Default::default())
                .map_err(|e| format!("{e:?}"))?;
        let mut values = vec![0.0; symbolic.len_val()];
        let par = faer::get_global_parallelism();
        let mut mem = MemBuffer::try_new(symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()))
            .map_err(|e| format!("{e:?}"))?;
        symbolic
            .factorize_numeric_llt(
                &mut values,
                k.as_ref(),
                Side::Lower,
                Default::default(),
                par,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .map_err(|e| format!("{e:?}"))?;
        Ok(Self { symbolic, values })
    }

    /// Solves in place for every column of `x`. Several columns are split among the threads,
    /// each solving its share sequentially: on the 36 unit moves of the plan basis that takes
    /// 0.8 s against 1.4 s for faer's parallel solve of all of them (2 cores).
    fn solve_in_place(&self, x: faer::MatMut<'_, f64>) {
        let threads = rayon::current_num_threads().max(1);
        if x.ncols() < 2 || threads < 2 {
            self.solve_with(x, faer::get_global_parallelism());
            return;
        }
        let chunk = x.ncols().div_ceil(threads);
        let mut parts = vec![];
        let mut rest = x;
        while rest.ncols() > chunk {
            let (a, b) = rest.split_at_col_mut(chunk);
            parts.push(a);
            rest = b;
        }
        parts.push(rest);
        parts.into_par_iter().for_each(|part| self.solve_with(part, faer::Par::Seq));
    }

    fn solve_with(&self, x: faer::MatMut<'_, f64>, par: faer::Par) {
        let mut mem = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(x.ncols(), par));
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            faer::Conj::No,
            x,
            par,
            MemStack::new(&mut mem),
        );
    }
}

/// A sparse factorisation that solves many right-hand sides without refactorising.
pub struct Factorization {
    n: usize,
    kind: FactorizationKind,
    inner: Inner,
}

impl std::fmt::Debug for Factorization {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Factorization").field("n", &self.n).field("kind", &self.kind).finish_non_exhaustive()
    }
}

impl Factorization {
    /// Factorises a square matrix (for `Cholesky` only the lower triangle is read).
    pub fn new(k: &SparseMatrix, kind: FactorizationKind) -> Result<Self> {
        let n = k.nrows();
        if k.ncols() != n || n == 0 {
            return Err(Error::invalid(format!(
                "cannot factorise a {}×{} matrix; it must be square and non-empty",
                n,
                k.ncols()
            )));
        }
        let inner = match kind {
            FactorizationKind::Cholesky => Inner::Llt(Box::new(Cholesky::new(k).map_err(|e| {
                Error::Numerical(format!(
                    "sparse Cholesky failed ({e}): the matrix is not positive definite; \
                     constrain rigid-body motion or use LU for indefinite systems"
                ))
            })?)),
            FactorizationKind::Lu => Inner::Lu(Box::new(k.sp_lu().map_err(|e| {
                Error::Numerical(format!(
                    "sparse LU failed ({e:?}): the matrix is structurally singular; check the constraints"
                ))
            })?)),
        };
        Ok(Self { n, kind, inner })
    }

    /// Number of unknowns.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Solves `K x = b` for one right-hand side.
    pub fn solve(&self, b: &[f64]) -> Result<Vec<f64>> {
        Ok(self.solve_many(&[b.to_vec()])?.remove(0))
    }

    /// Solves `K X = B` for several right-hand sides at once (one factorisation).
    pub fn solve_many(&self, rhs: &[Vec<f64>]) -> Result<Vec<Vec<f64>>> {
        if let Some(bad) = rhs.iter().find(|b| b.len() != self.n) {
            return Err(Error::invalid(format!(
                "right-hand side has {} entries for a system of {} unknowns",
                bad.len(),
                self.n
            )));
        }
        let mut x = Mat::<f64>::from_fn(self.n, rhs.len(), |i, j| rhs[j][i]);
        match &self.inner {
            Inner::Llt(f) => f.solve_in_place(x.as_mut()),
            Inner::Lu(f) => f.solve_in_place(x.as_mut()),
        }
        let out: Vec<Vec<f64>> = (0..rhs.len()).map(|j| (0..self.n).map(|i| x[(i, j)]).collect()).collect();
        if out.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::Numerical(
                "solution is not finite: the matrix is numerically singular; check the constraints".into(),
            ));
        }
        Ok(out)
    }
}

/// Parameters of [`solve_pcg_jacobi`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PcgParams {
    /// Stop when `‖b − Kx‖ ≤ relative_tolerance · ‖b‖`. Default 1e-10, range (0, 1).
    pub relative_tolerance: f64,
    /// Iteration limit. Default 20000, range ≥ 1.
    pub max_iterations: usize,
}

impl Default for PcgParams {
    fn default() -> Self {
        Self { relative_tolerance: 1e-10, max_iterations: 20_000 }
    }
}

impl PcgParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !(self.relative_tolerance > 0.0 && self.relative_tolerance < 1.0) {
            return Err(Error::invalid(format!(
                "pcg relative_tolerance {} must be in (0, 1), e.g. 1e-10",
                self.relative_tolerance
            )));
        }
        if self.max_iterations == 0 {
            return Err(Error::invalid("pcg max_iterations must be ≥ 1"));
        }
        Ok(())
    }
}

/// Result of [`solve_pcg_jacobi`].
#[derive(Clone, Debug, PartialEq)]
pub struct PcgOutcome {
    /// The solution.
    pub solution: Vec<f64>,
    /// Iterations used.
    pub iterations: usize,
    /// Final `‖b − Kx‖ / ‖b‖` (true residual).
    pub relative_residual: f64,
}

/// Jacobi-preconditioned conjugate gradients for SPD `K` (the thesis solver, §17).
pub fn solve_pcg_jacobi(k: &SparseMatrix, b: &[f64], x0: Option<&[f64]>, params: &PcgParams) -> Result<PcgOutcome> {
    params.validate()?;
    let n = k.nrows();
    if k.ncols() != n || b.len() != n || x0.is_some_and(|x| x.len() != n) {
        return Err(Error::invalid(format!(
            "pcg: matrix {}×{}, rhs {}, initial guess {:?}: sizes must agree",
            n,
            k.ncols(),
            b.len(),
            x0.map(<[f64]>::len)
        )));
    }
    let d = diagonal(k);
    if let Some(i) = d.iter().position(|v| !(*v > 0.0)) {
        return Err(Error::Numerical(format!(
            "pcg: diagonal entry {i} is {} (≤ 0); Jacobi preconditioning needs an SPD matrix \
             (use the LU factorisation for saddle-point systems)",
            d[i]
        )));
    }
    let b_norm = norm(b);
    let mut x = x0.map_or_else(|| vec![0.0; n], <[f64]>::to_vec);
    if b_norm == 0.0 {
        return Ok(PcgOutcome { solution: vec![0.0; n], iterations: 0, relative_residual: 0.0 });
    }
    let kx = mat_vec(k, &x);
    let mut r: Vec<f64> = b.iter().zip(&kx).map(|(b, k)| b - k).collect();
    let mut z: Vec<f64> = r.iter().zip(&d).map(|(r, d)| r / d).collect();
    let mut p = z.clone();
    let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
    let tol = params.relative_tolerance * b_norm;
    for it in 0..params.max_iterations {
        if norm(&r) <= tol {
            let rel = residual_norm(k, &x, b) / b_norm;
            return Ok(PcgOutcome { solution: x, iterations: it, relative_residual: rel });
        }
        let kp = mat_vec(k, &p);
        let pkp: f64 = p.iter().zip(&kp).map(|(a, b)| a * b).sum();
        if !(pkp > 0.0) {
            return Err(Error::Numerical(format!(
                "pcg: pᵀKp = {pkp:e} ≤ 0 at iteration {it}; the matrix is not positive definite"
            )));
        }
        let alpha = rz / pkp;
        for i in 0..n {
            x[i] += alpha * p[i];
            r[i] -= alpha * kp[i];
            z[i] = r[i] / d[i];
        }
        let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let beta = rz_new / rz;
        rz = rz_new;
        for i in 0..n {
            p[i] = z[i] + beta * p[i];
        }
    }
    Err(Error::Numerical(format!(
        "pcg did not reach relative residual {} in {} iterations (now {:e}); \
         raise max_iterations or use a direct factorisation",
        params.relative_tolerance,
        params.max_iterations,
        norm(&r) / b_norm
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// 1D Laplacian element matrices on a chain of `n` nodes (SPD once one node is fixed).
    fn chain(n: usize, rng: &mut ChaCha8Rng) -> Vec<ElementMatrix> {
        (0..n - 1)
            .map(|e| {
                let k = rng.random_range(0.5..2.0);
                ElementMatrix { dofs: vec![e, e + 1], values: vec![k, -k, -k, k] }
            })
            .collect()
    }

    #[test]
    fn assembly_sums_overlapping_element_matrices() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let els = chain(5, &mut rng);
        let k = assemble(5, &els).unwrap();
        let dense = k.to_dense();
        for e in 0..4 {
            let ke = els[e].values[0];
            let left = if e > 0 { els[e - 1].values[0] } else { 0.0 };
            assert!((dense[(e, e)] - ke - left).abs() < 1e-15);
            assert_eq!(dense[(e, e + 1)], -ke);
        }
        // Deterministic: re-assembly gives identical bits.
        let k2 = assemble(5, &els).unwrap();
        assert_eq!(k.val(), k2.val());
    }

    #[test]
    fn assembly_rejects_bad_elements() {
        let bad = ElementMatrix { dofs: vec![0, 7], values: vec![1.0; 4] };
        assert!(assemble(3, &[bad]).is_err());
    }

    #[test]
    fn dirichlet_elimination_reproduces_the_full_solution() {
        // Chain with both ends prescribed: exact solution is the piecewise-linear interpolation
        // between the end values weighted by element flexibilities.
        for n in [4, 17, 60] {
            let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
            let els = chain(n, &mut rng);
            let k = assemble(n, &els).unwrap();
            let sys = DirichletSystem::new(&k, &[0, n - 1]).unwrap();
            let u_c = [1.0, 3.0];
            let rhs = sys.reduced_rhs(&[], &u_c).unwrap();
            for kind in [FactorizationKind::Cholesky, FactorizationKind::Lu] {
                let f = Factorization::new(sys.k_ff(), kind).unwrap();
                let u_f = f.solve(&rhs).unwrap();
                let res = residual_norm(sys.k_ff(), &u_f, &rhs);
                assert!(res < 1e-12 * n as f64 * norm(&rhs).max(1.0));
                let u = sys.expand(&u_f, &u_c);
                let flex: Vec<f64> = els.iter().map(|e| 1.0 / e.values[0]).collect();
                let total: f64 = flex.iter().sum();
                let mut acc = 0.0;
                for i in 1..n {
                    acc += flex[i - 1];
                    let exact = 1.0 + 2.0 * acc / total;
                    assert!((u[i] - exact).abs() < 1e-12, "{kind:?} n={n} i={i}");
                }
            }
        }
    }

    #[test]
    fn one_factorization_solves_many_right_hand_sides() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let n = 40;
        let mut els = chain(n, &mut rng);
        // Add a mass term so K is SPD without constraints.
        for i in 0..n {
            els.push(ElementMatrix { dofs: vec![i], values: vec![0.1] });
        }
        let k = assemble(n, &els).unwrap();
        let f = Factorization::new(&k, FactorizationKind::Cholesky).unwrap();
        let rhs: Vec<Vec<f64>> = (0..5).map(|_| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
        let xs = f.solve_many(&rhs).unwrap();
        for (x, b) in xs.iter().zip(&rhs) {
            assert!(residual_norm(&k, x, b) < 1e-12 * n as f64 * norm(b));
        }
        let pcg = solve_pcg_jacobi(&k, &rhs[0], None, &PcgParams::default()).unwrap();
        let diff: f64 = pcg.solution.iter().zip(&xs[0]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(diff < 1e-8, "pcg vs cholesky {diff}");
        assert!(pcg.relative_residual < 1e-10);
    }

    #[test]
    fn cholesky_rejects_an_indefinite_matrix_and_lu_solves_it() {
        let k = assemble(2, &[ElementMatrix { dofs: vec![0, 1], values: vec![1.0, 2.0, 2.0, 1.0] }]).unwrap();
        assert!(Factorization::new(&k, FactorizationKind::Cholesky).is_err());
        let x = Factorization::new(&k, FactorizationKind::Lu).unwrap().solve(&[3.0, 3.0]).unwrap();
        assert!((x[0] - 1.0).abs() < 1e-15 && (x[1] - 1.0).abs() < 1e-15);
        assert!(solve_pcg_jacobi(&k, &[3.0, -3.0], None, &PcgParams::default()).is_err());
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let k = assemble(6, &chain(6, &mut rng)).unwrap();
        assert!(DirichletSystem::new(&k, &[1, 1]).is_err());
        assert!(DirichletSystem::new(&k, &[6]).is_err());
    }
}
