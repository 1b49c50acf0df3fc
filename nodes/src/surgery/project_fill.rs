//! Harmonic fill of the skull radius where the radial projection met no bone
//! ([`super::project::project_to_skull`], `fallback: interpolate`).
//!
//! A no-bone vertex (orbit, nasal cavity, under the mandible, behind the molars) has no skull
//! point of its own. Putting it at `min_radius_mm` leaves a cliff of 15–30 mm beside the bone, and
//! the prisms on that cliff are slivers that fold under a chin move. Instead the skull radius is
//! the discrete harmonic interpolant of the bone-hit radii over the mesh's vertex graph:
//! Dirichlet data on bone-hit vertices, `Σ_j w_ij (r_i − r_j) = 0` at every no-bone vertex.
//!
//! **Weights.** Floater's mean-value weights `w_ij = (tan(α/2) + tan(β/2)) / ‖x_j − x_i‖`, with
//! `α`, `β` the angles at `i` of the two triangles beside edge `ij`. They are positive for any
//! triangle (unlike cotangent weights, which turn negative on the obtuse triangles a decimated
//! mesh is full of), so the fill obeys the maximum principle: every filled radius lies between the
//! smallest and largest bone radius around the hole, and no overshoot pushes the skull through
//! the skin. They also reproduce linear functions exactly on a planar mesh (the weighted mean of a
//! vertex's neighbours is the vertex), for any triangulation, which uniform weights do only on a
//! symmetric grid. The angles are taken on the mesh itself (the face, nearly developable over one
//! vertex star).
//!
//! **Solve.** The weights are not symmetric, so the system is solved by sparse LU (faer), exactly,
//! once: no iteration tolerance to choose, and a few thousand unknowns factorise in milliseconds.
//! It is an irreducibly diagonally dominant M-matrix on every connected piece of no-bone vertices
//! that touches a bone-hit vertex, hence non-singular. A piece that touches none has no data to
//! interpolate from; it keeps the caller's fallback and is reported.

use std::collections::HashMap;

use crate::fem::sparse::{Factorization, FactorizationKind, SparseMatrix};
use crate::{Error, Result, TriMesh};
use faer::sparse::Triplet;

/// Largest `tan(α/2)` used in a weight: an angle of 179.9°, where a flat triangle would make the
/// weight infinite. Reached only by degenerate triangles, whose weight then stays finite.
const MAX_HALF_TAN: f64 = 1.2e3;

/// The result of [`harmonic_fill`].
#[derive(Clone, Debug, PartialEq)]
pub struct Fill {
    /// Values: the known ones unchanged, the unknown ones interpolated (or left as given when
    /// their piece touches no known vertex).
    pub values: Vec<f64>,
    /// Per vertex: whether it was interpolated.
    pub filled: Vec<bool>,
    /// Unknown vertices that were interpolated.
    pub n_filled: usize,
    /// Unknown vertices in pieces without a known vertex, left as given.
    pub n_unreached: usize,
}

/// Mean-value weight contributions `(i, j, w_ij)` of every triangle corner.
fn mean_value_weights(mesh: &TriMesh) -> Result<HashMap<(u32, u32), f64>> {
    let p = &mesh.positions;
    let sub = |a: usize, b: usize| [p[a][0] - p[b][0], p[a][1] - p[b][1], p[a][2] - p[b][2]];
    let norm = |a: [f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let mut w: HashMap<(u32, u32), f64> = HashMap::new();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for c in 0..3 {
            let (i, j, k) = (tri[c], tri[(c + 1) % 3], tri[(c + 2) % 3]);
            let (a, b) = (sub(j as usize, i as usize), sub(k as usize, i as usize));
            let (la, lb) = (norm(a), norm(b));
            if !(la > 0.0 && lb > 0.0) {
                return Err(Error::invalid(format!(
                    "triangle {t} {tri:?} has a zero-length edge at vertex {i}; merge duplicate vertices first"
                )));
            }
            let cross = norm([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]);
            let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            // tan(α/2) = sin α / (1 + cos α), stable for small angles.
            let half_tan = (cross / (la * lb + dot)).min(MAX_HALF_TAN);
            let half_tan = if half_tan.is_finite() { half_tan } else { MAX_HALF_TAN };
            *w.entry((i, j)).or_default() += half_tan / la;
            *w.entry((i, k)).or_default() += half_tan / lb;
        }
    }
    Ok(w)
}

/// Fills `values[v]` for every `v` with `!known[v]` by the discrete harmonic interpolant
/// (mean-value weights, see the module doc) of the known values over `mesh`'s vertex graph.
pub fn harmonic_fill(mesh: &TriMesh, values: &[f64], known: &[bool]) -> Result<Fill> {
    let n = mesh.n_vertices();
    if values.len() != n || known.len() != n {
        return Err(Error::invalid(format!(
            "harmonic fill: {} values and {} flags for a mesh of {n} vertices; give one per vertex",
            values.len(),
            known.len()
        )));
    }
    mesh.sanity_check().map_err(|e| Error::invalid(format!("harmonic fill: {e}")))?;
    if let Some(v) = (0..n).find(|&v| known[v] && !values[v].is_finite()) {
        return Err(Error::invalid(format!("harmonic fill: known value at vertex {v} is {}", values[v])));
    }
    let weights = mean_value_weights(mesh)?;
    let mut adj: Vec<Vec<(u32, f64)>> = vec![vec![]; n];
    for (&(i, j), &w) in &weights {
        adj[i as usize].push((j, w));
    }
    // Unknown vertices whose piece of unknown vertices touches a known one.
    let mut reached = vec![false; n];
    let mut stack: Vec<usize> =
        (0..n).filter(|&v| !known[v] && adj[v].iter().any(|&(j, _)| known[j as usize])).collect();
    for &v in &stack {
        reached[v] = true;
    }
    while let Some(v) = stack.pop() {
        for &(j, _) in &adj[v] {
            let j = j as usize;
            if !known[j] && !reached[j] {
                reached[j] = true;
                stack.push(j);
            }
        }
    }
    let unknowns: Vec<usize> = (0..n).filter(|&v| reached[v]).collect();
    let n_unreached = (0..n).filter(|&v| !known[v] && !reached[v]).count();
    let mut out = values.to_vec();
    if unknowns.is_empty() {
        return Ok(Fill { values: out, filled: reached, n_filled: 0, n_unreached });
    }
    let mut index = vec![usize::MAX; n];
    for (row, &v) in unknowns.iter().enumerate() {
        index[v] = row;
    }
    let (mut triplets, mut rhs) = (vec![], vec![0.0; unknowns.len()]);
    for (row, &v) in unknowns.iter().enumerate() {
        let mut diag = 0.0;
        for &(j, w) in &adj[v] {
            let j = j as usize;
            diag += w;
            if known[j] {
                rhs[row] += w * values[j];
            } else {
                triplets.push(Triplet::new(row, index[j], -w));
            }
        }
        triplets.push(Triplet::new(row, row, diag));
    }
    let m = unknowns.len();
    let a = SparseMatrix::try_new_from_triplets(m, m, &triplets)
        .map_err(|e| Error::Numerical(format!("harmonic fill: cannot assemble the {m}×{m} system ({e:?})")))?;
    let x = Factorization::new(&a, FactorizationKind::Lu)?.solve(&rhs)?;
    for (&v, xv) in unknowns.iter().zip(x) {
        out[v] = xv;
    }
    Ok(Fill { values: out, filled: reached, n_filled: m, n_unreached })
}

/// Max-heap entry: a radius and its vertex.
struct Peak(f64, usize);
impl PartialEq for Peak {
    fn eq(&self, o: &Self) -> bool {
        self.0.total_cmp(&o.0).is_eq()
    }
}
impl Eq for Peak {}
impl PartialOrd for Peak {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Peak {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

/// Raises pits of the skull surface so it climbs at most `max_slope` mm of radius per mm along the
/// surface: `r'_i = min(cap_i, max(r_i, max_j (r'_j − max_slope · d_ij)))` over mesh edges, `d_ij`
/// the distance between rays `i` and `j` at their mean radius (`√((r̄ Δφ)² + Δz²)`, angles about
/// `axis_xy_mm`). Returns the new radii and how many rose.
///
/// A ray that grazes the crest of a bone (the alveolar rim, the lower border of the mandible)
/// meets it centimetres deeper than its neighbour, and the prism between them stands almost
/// tangent to its own base, a sliver that folds under a bone move. The upper envelope of cones
/// of slope `max_slope` from every skull point removes such pits and only them: a surface already
/// flatter than that is unchanged. It is found exactly by one Dijkstra sweep from the highest
/// radius down (each vertex is settled by its highest cone), so there is no iteration to tune.
pub fn limit_pits(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    radii: &[f64],
    cap: &[f64],
    axis_xy_mm: [f64; 2],
    max_slope: f64,
) -> (Vec<f64>, usize) {
    let n = radii.len();
    let phi: Vec<f64> = positions.iter().map(|x| (x[1] - axis_xy_mm[1]).atan2(x[0] - axis_xy_mm[0])).collect();
    let mut adj: Vec<Vec<(usize, f64)>> = vec![vec![]; n];
    for tri in triangles {
        for c in 0..3 {
            let (i, j) = (tri[c] as usize, tri[(c + 1) % 3] as usize);
            let mut dphi = (phi[i] - phi[j]).abs();
            if dphi > std::f64::consts::PI {
                dphi = 2.0 * std::f64::consts::PI - dphi;
            }
            let d = (0.5 * (radii[i] + radii[j]) * dphi).hypot(positions[i][2] - positions[j][2]);
            adj[i].push((j, d));
            adj[j].push((i, d));
        }
    }
    let mut r = radii.to_vec();
    let mut heap: std::collections::BinaryHeap<Peak> = (0..n).map(|v| Peak(r[v], v)).collect();
    let mut settled = vec![false; n];
    while let Some(Peak(rv, v)) = heap.pop() {
        if settled[v] || rv < r[v] {
            continue;
        }
        settled[v] = true;
        for &(k, d) in &adj[v] {
            let cand = (rv - max_slope * d).min(cap[k]);
            if !settled[k] && cand > r[k] {
                r[k] = cand;
                heap.push(Peak(cand, k));
            }
        }
    }
    let lifted = r.iter().zip(radii).filter(|(a, b)| a > b).count();
    (r, lifted)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Planar `nx × ny` grid over [0, 1]², z = 0, each vertex jittered (not on the boundary) so the
    /// triangulation is irregular; two triangles per cell, counter-clockwise.
    fn jittered_grid(nx: usize, ny: usize) -> TriMesh {
        let mut pos = vec![];
        for j in 0..ny {
            for i in 0..nx {
                let (mut x, mut y) = (i as f64 / (nx - 1) as f64, j as f64 / (ny - 1) as f64);
                if i > 0 && j > 0 && i + 1 < nx && j + 1 < ny {
                    // Deterministic jitter up to 0.25 cell: every triangle stays counter-clockwise.
                    let h = ((i * 7919 + j * 104_729) % 1000) as f64 / 1000.0 - 0.5;
                    let g = ((i * 6151 + j * 3571) % 1000) as f64 / 1000.0 - 0.5;
                    x += 0.5 * h / (nx - 1) as f64;
                    y += 0.5 * g / (ny - 1) as f64;
                }
                pos.push([x, y, 0.0]);
            }
        }
        let id = |i: usize, j: usize| (i + nx * j) as u32;
        let mut tris = vec![];
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        TriMesh::new(pos, tris)
    }

    #[test]
    fn a_linear_field_is_reproduced_exactly_on_an_irregular_planar_mesh() {
        let mesh = jittered_grid(12, 9);
        let f = |p: [f64; 3]| 40.0 + 7.0 * p[0] - 3.5 * p[1];
        let exact: Vec<f64> = mesh.positions.iter().map(|&p| f(p)).collect();
        // Known: the boundary ring; everything inside (70 vertices) is filled.
        let known: Vec<bool> =
            mesh.positions.iter().map(|p| p[0] <= 0.0 || p[0] >= 1.0 || p[1] <= 0.0 || p[1] >= 1.0).collect();
        let start: Vec<f64> = exact.iter().zip(&known).map(|(&e, &k)| if k { e } else { f64::NAN }).collect();
        let fill = harmonic_fill(&mesh, &start, &known).unwrap();
        assert_eq!((fill.n_filled, fill.n_unreached), (70, 0));
        for (v, (a, b)) in fill.values.iter().zip(&exact).enumerate() {
            // Mean-value coordinates reproduce linear functions to round-off.
            assert!((a - b).abs() < 1e-10, "vertex {v}: {a} vs {b}");
        }
    }

    #[test]
    fn filled_values_obey_the_maximum_principle_and_unreached_pieces_are_kept() {
        let mesh = jittered_grid(10, 10);
        // Known on the left and right edges only, with a nonlinear pattern: the fill lies within
        // the known range and is strictly inside it away from the data.
        let known: Vec<bool> = mesh.positions.iter().map(|p| p[0] <= 0.0 || p[0] >= 1.0).collect();
        let vals: Vec<f64> = mesh
            .positions
            .iter()
            .zip(&known)
            .map(|(p, &k)| if k { 45.0 + 10.0 * (6.0 * p[1]).sin() } else { 30.0 })
            .collect();
        let (lo, hi) = (35.0, 55.0);
        let fill = harmonic_fill(&mesh, &vals, &known).unwrap();
        assert_eq!(fill.n_filled, 80);
        assert!(fill.values.iter().all(|&r| (lo..=hi).contains(&r)));
        // No known vertex: nothing to interpolate from, values stay.
        let fill = harmonic_fill(&mesh, &vals, &vec![false; vals.len()]).unwrap();
        assert_eq!((fill.n_filled, fill.n_unreached), (0, 100));
        assert_eq!(fill.values, vals);
    }

    #[test]
    fn a_pit_rises_to_the_steepest_allowed_cone_and_a_flat_surface_stays() {
        // Cylinder grid about the z axis: 36 angles (10°) × 5 rows (2 mm), skull radius 50 with one
        // 10 mm pit in the middle row.
        let (na, nz) = (36usize, 5usize);
        let mut pos = vec![];
        for l in 0..nz {
            for j in 0..na {
                let phi = (10.0 * j as f64).to_radians();
                pos.push([60.0 * phi.cos(), 60.0 * phi.sin(), 2.0 * l as f64]);
            }
        }
        let id = |j: usize, l: usize| (j % na + na * l) as u32;
        let mut tris = vec![];
        for l in 0..nz - 1 {
            for j in 0..na {
                tris.push([id(j, l), id(j + 1, l), id(j + 1, l + 1)]);
                tris.push([id(j, l), id(j + 1, l + 1), id(j, l + 1)]);
            }
        }
        let pit = id(5, 2) as usize;
        let mut r = vec![50.0; pos.len()];
        r[pit] = 40.0;
        let cap = vec![59.0; pos.len()];
        // Slope 1: the rows above and below (2 mm away, radius 50) lift it to 48; the ring
        // neighbours (45 mm · 10° = 7.9 mm away) only to 42.1.
        let (out, n) = limit_pits(&pos, &tris, &r, &cap, [0.0, 0.0], 1.0);
        assert_eq!(n, 1);
        assert!((out[pit] - 48.0).abs() < 1e-12, "{}", out[pit]);
        assert!(out.iter().enumerate().all(|(v, &x)| v == pit || x == 50.0));
        // Slope 10 allows the 10 mm step over 2 mm: nothing changes.
        let (out, n) = limit_pits(&pos, &tris, &r, &cap, [0.0, 0.0], 10.0);
        assert_eq!((n, out), (0, r.clone()));
        // The cap (skin − min thickness) wins over the cone.
        let mut low_cap = cap.clone();
        low_cap[pit] = 45.0;
        let (out, _) = limit_pits(&pos, &tris, &r, &low_cap, [0.0, 0.0], 1.0);
        assert_eq!(out[pit], 45.0);
    }

    #[test]
    fn bad_inputs_are_rejected() {
        let mesh = jittered_grid(4, 4);
        assert!(harmonic_fill(&mesh, &[0.0; 3], &[true; 3]).is_err());
        let mut vals = vec![1.0; 16];
        vals[0] = f64::NAN;
        assert!(harmonic_fill(&mesh, &vals, &[true; 16]).unwrap_err().to_string().contains("vertex 0"));
        let mut m = mesh.clone();
        m.positions[5] = m.positions[6];
        assert!(harmonic_fill(&m, &[1.0; 16], &[false; 16]).unwrap_err().to_string().contains("zero-length"));
    }
}
