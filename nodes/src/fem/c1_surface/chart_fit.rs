//! Chart derivatives of a per-vertex field by least squares over one-rings (quadratic model).

use super::interpolant::{wrap_dphi, NodalField};
use crate::{Error, Result, TriMesh};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Sorted, deduplicated neighbour lists.
fn neighbours(n: usize, triangles: &[[u32; 3]]) -> Vec<Vec<usize>> {
    let mut nb: Vec<Vec<usize>> = vec![vec![]; n];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            nb[a].push(b);
            nb[b].push(a);
        }
    }
    for l in &mut nb {
        l.sort_unstable();
        l.dedup();
    }
    nb
}

/// The weights of `f[k] − f[v]` (k in `ring`) in the least-squares `(∂f/∂φ, ∂f/∂z)` at `v`,
/// with the quadratic terms if `quadratic`; `None` if the ring is too small or degenerate
/// (ratio of singular values below 1e-8). They depend on the chart only, not on `f`.
fn weights(chart: &[[f64; 2]], v: usize, ring: &[usize], quadratic: bool) -> Option<Vec<(u32, f64, f64)>> {
    let cols = if quadratic { 5 } else { 2 };
    if ring.len() < cols {
        return None;
    }
    let mut a = DMatrix::<f64>::zeros(ring.len(), cols);
    for (r, &k) in ring.iter().enumerate() {
        let (dp, dz) = (wrap_dphi(chart[k][0], chart[v][0]), chart[k][1] - chart[v][1]);
        let row = [dp, dz, 0.5 * dp * dp, dp * dz, 0.5 * dz * dz];
        for c in 0..cols {
            a[(r, c)] = row[c];
        }
    }
    let scale: Vec<f64> = (0..cols).map(|c| a.column(c).norm()).collect();
    if scale.iter().any(|s| !(*s > 0.0 && s.is_finite())) {
        return None;
    }
    for (c, s) in scale.iter().enumerate() {
        a.column_mut(c).scale_mut(1.0 / s);
    }
    let svd = a.svd(true, true);
    if !(svd.singular_values.min() >= 1e-8 * svd.singular_values.max()) {
        return None;
    }
    let pinv = svd.pseudo_inverse(0.0).ok()?;
    Some(ring.iter().enumerate().map(|(r, &k)| (k as u32, pinv[(0, r)] / scale[0], pinv[(1, r)] / scale[1])).collect())
}

/// The chart-derivative estimator of a mesh as a fixed linear map (it is linear in the field):
/// per vertex, the weights of its neighbours' differences. Built once per mesh, applied to each
/// displacement of a what-if loop.
pub(super) struct ChartOperator {
    rows: Vec<Vec<(u32, f64, f64)>>,
}

impl ChartOperator {
    /// The estimator on `mesh` with chart `chart` (see the module doc), vertices in parallel.
    pub(super) fn new(mesh: &TriMesh, chart: &[[f64; 2]]) -> Result<Self> {
        let n = mesh.n_vertices();
        let nb = neighbours(n, &mesh.triangles);
        let rows = (0..n)
            .into_par_iter()
            .map(|v| {
                if nb[v].is_empty() {
                    return Ok(vec![]); // an unused vertex: no triangle evaluates it
                }
                let mut two: Vec<usize> =
                    nb[v].iter().flat_map(|&w| nb[w].iter().copied()).chain(nb[v].iter().copied()).collect();
                two.sort_unstable();
                two.dedup();
                two.retain(|&w| w != v);
                weights(chart, v, &nb[v], true)
                    .or_else(|| weights(chart, v, &two, true))
                    .or_else(|| weights(chart, v, &nb[v], false))
                    .or_else(|| weights(chart, v, &two, false))
                    .ok_or_else(|| {
                        Error::Numerical(format!(
                            "vertex {v}: its neighbourhood is too small or collinear in the (φ, z) chart to estimate the \
                             displacement's chart derivatives; repair the mesh (isolated fans, slivers)"
                        ))
                    })
            })
            .collect::<Result<_>>()?;
        Ok(Self { rows })
    }

    /// The field `f` with its estimated chart derivatives.
    pub(super) fn apply(&self, f: &[[f64; 3]]) -> NodalField {
        let (d_phi, d_z) = self
            .rows
            .par_iter()
            .enumerate()
            .map(|(v, row)| {
                let (mut gp, mut gz) = ([0.0; 3], [0.0; 3]);
                for &(k, wp, wz) in row {
                    for c in 0..3 {
                        let d = f[k as usize][c] - f[v][c];
                        gp[c] += wp * d;
                        gz[c] += wz * d;
                    }
                }
                (gp, gz)
            })
            .unzip();
        NodalField { value: f.to_vec(), d_phi, d_z }
    }
}

/// Chart derivatives of a per-vertex vector field `f` (see the module doc for the estimator).
#[cfg(test)]
pub(super) fn field_chart_derivatives(mesh: &TriMesh, chart: &[[f64; 2]], f: &[[f64; 3]]) -> Result<NodalField> {
    Ok(ChartOperator::new(mesh, chart)?.apply(f))
}
