//! Chart derivatives of a per-vertex field by least squares over one-rings (quadratic model).

use super::interpolant::{wrap_dphi, NodalField};
use crate::{Error, Result, TriMesh};
use nalgebra::DMatrix;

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

/// Least-squares `(∂f/∂φ, ∂f/∂z)` at `v` over `ring`, with the quadratic terms if `quadratic`;
/// `None` if the ring is too small or degenerate (ratio of singular values below 1e-8).
fn fit(chart: &[[f64; 2]], f: &[[f64; 3]], v: usize, ring: &[usize], quadratic: bool) -> Option<[[f64; 3]; 2]> {
    let cols = if quadratic { 5 } else { 2 };
    if ring.len() < cols {
        return None;
    }
    let mut a = DMatrix::<f64>::zeros(ring.len(), cols);
    let mut b = DMatrix::<f64>::zeros(ring.len(), 3);
    for (r, &k) in ring.iter().enumerate() {
        let (dp, dz) = (wrap_dphi(chart[k][0], chart[v][0]), chart[k][1] - chart[v][1]);
        let row = [dp, dz, 0.5 * dp * dp, dp * dz, 0.5 * dz * dz];
        for c in 0..cols {
            a[(r, c)] = row[c];
        }
        for c in 0..3 {
            b[(r, c)] = f[k][c] - f[v][c];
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
    let x = svd.solve(&b, 0.0).ok()?;
    Some([0, 1].map(|d| [0, 1, 2].map(|c| x[(d, c)] / scale[d])))
}

/// Chart derivatives of a per-vertex vector field `f` (see the module doc for the estimator).
pub(super) fn field_chart_derivatives(mesh: &TriMesh, chart: &[[f64; 2]], f: &[[f64; 3]]) -> Result<NodalField> {
    let n = mesh.n_vertices();
    let nb = neighbours(n, &mesh.triangles);
    let (mut d_phi, mut d_z) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
    for v in 0..n {
        if nb[v].is_empty() {
            continue; // an unused vertex: no triangle evaluates it
        }
        let mut two: Vec<usize> =
            nb[v].iter().flat_map(|&w| nb[w].iter().copied()).chain(nb[v].iter().copied()).collect();
        two.sort_unstable();
        two.dedup();
        two.retain(|&w| w != v);
        let g = fit(chart, f, v, &nb[v], true)
            .or_else(|| fit(chart, f, v, &two, true))
            .or_else(|| fit(chart, f, v, &nb[v], false))
            .or_else(|| fit(chart, f, v, &two, false))
            .ok_or_else(|| {
                Error::Numerical(format!(
                    "vertex {v}: its neighbourhood is too small or collinear in the (φ, z) chart to estimate the \
                     displacement's chart derivatives; repair the mesh (isolated fans, slivers)"
                ))
            })?;
        d_phi[v] = g[0];
        d_z[v] = g[1];
    }
    Ok(NodalField { value: f.to_vec(), d_phi, d_z })
}
