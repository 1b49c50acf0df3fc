//! The predicted skin as a C¹ surface over the (φ, z) chart, subsampled to a dense mesh
//! (THESIS §4.4, §16, ch. 6).
//!
//! Each triangle of the input mesh carries the reduced-cubic C¹ interpolant N9*
//! ([`N9Star`](super::triangle_shape::N9Star), eq. 4.27) of the position: nine DOFs per
//! triangle, the value and the chart derivatives `∂x/∂φ`, `∂x/∂z` at its three vertices. N9* is C¹ in the chart across every
//! edge (its edge trace and cross-edge derivative depend only on the edge's two vertices) and
//! reproduces fields quadratic in (φ, z) exactly. A displacement `u` enters the same way: the
//! displaced surface is the interpolant of `x + u` with DOFs `∂x/∂φ + ∂u/∂φ`, `∂x/∂z + ∂u/∂z`.
//!
//! **Displacement derivatives.** `u` is given only at the vertices, so its chart derivatives are
//! estimated by a *quadratic* least-squares fit over each vertex's one-ring,
//! `u_k − u_0 = g_φ Δφ + g_z Δz + ½h_φφ Δφ² + h_φz Δφ Δz + ½h_zz Δz²`, with columns scaled to
//! unit norm and a condition check; too small or degenerate rings use the two-ring, then a linear
//! fit (`g_φ, g_z` only, as [`crate::derivatives::one_ring_derivatives`]). The quadratic fit is
//! exact for fields quadratic in the chart — in particular for a field linear in `x` on a surface
//! quadratic in the chart — and second-order accurate otherwise; the linear fit (or area-weighted
//! per-triangle gradients) would only be exact for fields affine in the chart.
//!
//! **Chart scale.** N9* is evaluated in the chart `(ρ̄φ, z)` ([`C1SubsampleParams::phi_scale_mm`],
//! default the median |∂x/∂φ| / |∂x/∂z|), where chart triangles have about their physical shape;
//! see [`phi_scale_mm_per_rad`] for why. Triangles clockwise in the chart are evaluated in
//! reversed local order; where the chart folds (a triangle of the minority orientation) the
//! surface over the chart folds too and is not C¹ there.
//!
//! **Subdivision.** Every triangle is split into `level²` sub-triangles on the regular
//! barycentric lattice `(i, j)/level`. Input vertices keep their index, edge lattice points are
//! shared by the triangles on the edge, so the output is watertight wherever the input is:
//! `V' = V + E·(L − 1) + T·(L − 1)(L − 2)/2` vertices and `T·L²` triangles.
//!
//! **Output.** positions (mm), chart (φ rad, z mm; a triangle crossing the φ seam of a wrapped
//! chart is unwrapped locally and its points are wrapped back into `[φ_min, φ_min + 2π)`),
//! `uv` = chart normalised over the input chart's bounding box (clamped to [0, 1], which only
//! acts in the seam gap of a wrapped chart), unit normals `±∂x/∂φ × ∂x/∂z` oriented like the
//! triangles, the derivatives of the output surface as [`DPOS_DPHI_ATTRS`] / [`DPOS_DZ_ATTRS`]
//! attributes (so it can be subsampled again), and `displacement_mm` = |u| when a displacement
//! is given. Other attributes, colours and the input normals are not carried.

mod chart_fit;
mod interpolant;

pub use self::interpolant::phi_scale_mm_per_rad;

#[cfg(test)]
use self::chart_fit::field_chart_derivatives;
use self::chart_fit::ChartOperator;
use self::interpolant::{cross, norm, NodalField, TriangleInterpolant};
use crate::derivatives::{MeshDerivatives, DPOS_DPHI_ATTRS, DPOS_DZ_ATTRS};
use crate::{Error, Result, TriMesh};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::f64::consts::TAU;

/// Attribute holding |u| (mm) on the output of [`subsample_c1`] when a displacement is given.
pub const DISPLACEMENT_ATTR: &str = "displacement_mm";

/// Parameters of [`subsample_c1`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct C1SubsampleParams {
    /// Subdivisions per triangle edge; each triangle becomes `level²` sub-triangles. Default 4,
    /// valid 1..=16 (1 re-evaluates the input vertices only).
    pub level: usize,
    /// Scale ρ̄ (mm/rad) of φ in the interpolation chart (ρ̄φ, z), as in
    /// [`crate::decimate::DecimateParams::phi_scale_mm`]; 0 = the median of |∂x/∂φ| / |∂x/∂z|
    /// over the vertices ([`phi_scale_mm_per_rad`]). Default 0, valid ≥ 0.
    pub phi_scale_mm: f64,
}

impl Default for C1SubsampleParams {
    fn default() -> Self {
        Self { level: 4, phi_scale_mm: 0.0 }
    }
}

impl crate::decl::Declared for C1SubsampleParams {
    fn fields() -> Vec<crate::decl::Field> {
        use crate::decl::Field;
        vec![
            Field::int("level", 1, 16, "", "subdivisions per triangle edge (level² sub-triangles)"),
            Field::float("phi_scale_mm", 0.0, 1e4, "mm/rad", "scale of φ in the interpolation chart (0 = automatic)"),
        ]
    }
}

impl C1SubsampleParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !(1..=16).contains(&self.level) {
            return Err(Error::invalid(format!(
                "C¹ subsampling level must be in 1..=16, got {}; 4 gives 16 sub-triangles per triangle",
                self.level
            )));
        }
        if !(self.phi_scale_mm >= 0.0 && self.phi_scale_mm.is_finite()) {
            return Err(Error::invalid(format!("phi_scale_mm must be ≥ 0 (0 = auto), got {}", self.phi_scale_mm)));
        }
        Ok(())
    }
}

/// The interpolant at one lattice point of one triangle.
#[derive(Clone, Copy, Default)]
struct LatticeValue {
    x: [f64; 3],
    xp: [f64; 3],
    xz: [f64; 3],
    normal: [f64; 3],
    u: Option<[f64; 3]>,
}

/// Per-output-vertex accumulators (sums over the triangles sharing it).
struct Accum {
    pos: Vec<[f64; 3]>,
    d_phi: Vec<[f64; 3]>,
    d_z: Vec<[f64; 3]>,
    normal: Vec<[f64; 3]>,
    disp: Vec<[f64; 3]>,
    count: Vec<u32>,
    chart: Vec<[f64; 2]>,
}

/// Evaluates the C¹ interpolant of `mesh` (displaced by `displacement_mm`, per vertex, if given)
/// at `level²` sub-triangles per triangle; see the module doc for what the output carries.
///
/// Needs `mesh.chart` and the position derivatives as attributes ([`MeshDerivatives`]).
pub fn subsample_c1(mesh: &TriMesh, displacement_mm: Option<&[[f64; 3]]>, p: &C1SubsampleParams) -> Result<TriMesh> {
    C1Plan::new(mesh, p)?.evaluate(mesh, displacement_mm)
}

/// The part of [`subsample_c1`] that does not depend on the displacement: the output's vertex
/// numbering, triangles and chart, and the N9* jets at every lattice point. The interpolant is
/// linear in the nodal DOFs, so with a plan a new displacement costs one weighted sum per
/// output vertex (keep the plan while the mesh stays, e.g. in a what-if loop).
pub struct C1Plan {
    n: usize,
    per_tri: usize,
    /// Output vertex of each lattice point, triangle by triangle.
    ids: Vec<u32>,
    /// Value and chart derivatives of the nine N9* shape functions at each lattice point.
    jets: Vec<[[f64; 3]; 9]>,
    /// Per input triangle: the mesh vertex of each local vertex, and whether the local order
    /// is the mesh's with vertices 1 and 2 swapped.
    locals: Vec<([usize; 3], bool)>,
    triangles: Vec<[u32; 3]>,
    chart: Vec<[f64; 2]>,
    base: NodalField,
    phi_scale: f64,
    lo: [f64; 2],
    hi: [f64; 2],
    /// The displacement's chart-derivative estimator, built by the first evaluation with one.
    operator: std::sync::OnceLock<std::result::Result<ChartOperator, String>>,
}

impl C1Plan {
    /// Validates `mesh` and `p` and builds the plan.
    pub fn new(mesh: &TriMesh, p: &C1SubsampleParams) -> Result<Self> {
        p.validate()?;
        mesh.sanity_check().map_err(|e| Error::invalid(format!("C¹ subsampling input mesh: {e}")))?;
        if mesh.triangles.is_empty() {
            return Err(Error::invalid("C¹ subsampling needs a mesh with at least one triangle"));
        }
        let chart = mesh.chart.as_deref().ok_or_else(|| {
            Error::invalid("C¹ subsampling needs the mesh's (φ, z) chart; build the mesh from a height field or set it")
        })?;
        if let Some(i) = chart.iter().position(|c| !(c[0].is_finite() && c[1].is_finite())) {
            return Err(Error::invalid(format!("chart of vertex {i} is not finite: {:?}", chart[i])));
        }
        let derivs = MeshDerivatives::from_attributes(mesh).ok_or_else(|| {
            Error::invalid(format!(
                "C¹ subsampling needs the nodal chart derivatives ∂x/∂φ, ∂x/∂z as attributes {DPOS_DPHI_ATTRS:?} and \
                 {DPOS_DZ_ATTRS:?}; compute them with derivatives::one_ring_derivatives or \
                 mesh_derivatives_from_heightfield and store them with MeshDerivatives::attach_to"
            ))
        })?;
        let n = mesh.n_vertices();
        let base =
            NodalField { value: mesh.positions.clone(), d_phi: derivs.dpos_dphi_mm_per_rad, d_z: derivs.dpos_dz };
        // From the undisplaced surface, so that the interpolant stays linear in the displacement.
        let phi_scale =
            if p.phi_scale_mm > 0.0 { p.phi_scale_mm } else { phi_scale_mm_per_rad(&base.d_phi, &base.d_z) };
        if let Some(i) = (0..n).find(|&i| base.d_phi[i].iter().chain(&base.d_z[i]).any(|x| !x.is_finite())) {
            return Err(Error::invalid(format!("vertex {i} has a non-finite chart derivative")));
        }
        let (lo, hi) = chart.iter().fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), c| {
            ([lo[0].min(c[0]), lo[1].min(c[1])], [hi[0].max(c[0]), hi[1].max(c[1])])
        });
        if !(hi[0] > lo[0] && hi[1] > lo[1]) {
            return Err(Error::invalid(format!(
                "the chart spans no area (φ in [{}, {}], z in [{}, {}])",
                lo[0], hi[0], lo[1], hi[1]
            )));
        }
        let l = p.level;
        let per_tri = (l + 1) * (l + 2) / 2;
        let (ids, m) = lattice_ids(mesh, l);
        // The jets and chart points, triangles in parallel, straight into their slots.
        let n_tri = mesh.n_triangles();
        let mut jets = vec![[[0.0; 3]; 9]; n_tri * per_tri];
        let mut points = vec![[0.0; 2]; n_tri * per_tri];
        let locals: Vec<([usize; 3], bool)> = jets
            .par_chunks_mut(per_tri)
            .zip(points.par_chunks_mut(per_tri))
            .enumerate()
            .map(|(t, (jets, points))| {
                let ti = TriangleInterpolant::new(t, mesh.triangles[t], chart, phi_scale)?;
                let mut q = 0;
                for i in 0..=l {
                    for j in 0..=(l - i) {
                        let bary = [(l - i - j) as f64 / l as f64, i as f64 / l as f64, j as f64 / l as f64];
                        let rst = if ti.swapped { [bary[0], bary[2], bary[1]] } else { bary };
                        jets[q] = ti.jets(rst).map(|j| [j.v, j.du, j.dv]);
                        let mut cp = ti.chart_point(rst);
                        if ti.unwrapped {
                            cp[0] = lo[0] + (cp[0] - lo[0]).rem_euclid(TAU);
                        }
                        points[q] = cp;
                        q += 1;
                    }
                }
                Ok((ti.local, ti.swapped))
            })
            .collect::<Result<_>>()?;
        let mut plan = C1Plan {
            n,
            per_tri,
            jets,
            locals,
            triangles: Vec::with_capacity(n_tri * l * l),
            chart: chart.iter().copied().chain(std::iter::repeat_n([f64::NAN; 2], m - n)).collect(),
            ids,
            base,
            phi_scale,
            lo,
            hi,
            operator: std::sync::OnceLock::new(),
        };
        let at = |i: usize, j: usize| lattice_index(l, i, j);
        let mut charted = vec![false; m];
        for t in 0..n_tri {
            let lat = &plan.ids[t * per_tri..(t + 1) * per_tri];
            // An output vertex's chart point is the first triangle's that reaches it.
            for (&id, cp) in lat.iter().zip(&points[t * per_tri..(t + 1) * per_tri]) {
                let k = id as usize;
                if k >= n && !charted[k] {
                    plan.chart[k] = *cp;
                    charted[k] = true;
                }
            }
            for i in 0..l {
                for j in 0..(l - i) {
                    plan.triangles.push([lat[at(i, j)], lat[at(i + 1, j)], lat[at(i, j + 1)]]);
                    if i + j + 1 < l {
                        plan.triangles.push([lat[at(i + 1, j)], lat[at(i + 1, j + 1)], lat[at(i, j + 1)]]);
                    }
                }
            }
        }
        Ok(plan)
    }

    /// The subsampled surface of `mesh` (the mesh the plan was built from) displaced by
    /// `displacement_mm` (per vertex), or undisplaced.
    pub fn evaluate(&self, mesh: &TriMesh, displacement_mm: Option<&[[f64; 3]]>) -> Result<TriMesh> {
        let n = self.n;
        if mesh.n_vertices() != n || mesh.n_triangles() != self.locals.len() {
            return Err(Error::invalid(format!(
                "C¹ plan built for {n} vertices and {} triangles, asked for a mesh of {} and {}",
                self.locals.len(),
                mesh.n_vertices(),
                mesh.n_triangles()
            )));
        }
        let chart = mesh.chart.as_deref().unwrap_or_default();
        let disp = match displacement_mm {
            None => None,
            Some(u) => {
                if u.len() != n {
                    return Err(Error::invalid(format!(
                        "displacement has {} vectors for a mesh of {n} vertices; give one per vertex",
                        u.len()
                    )));
                }
                if let Some(i) = u.iter().position(|d| d.iter().any(|x| !x.is_finite())) {
                    return Err(Error::invalid(format!("displacement of vertex {i} is not finite: {:?}", u[i])));
                }
                let op = self.operator.get_or_init(|| {
                    ChartOperator::new(mesh, chart).map_err(|e| match e {
                        Error::Numerical(m) => m,
                        other => other.to_string(),
                    })
                });
                Some(op.as_ref().map_err(|e| Error::Numerical(e.clone()))?.apply(u))
            }
        };
        let mut field = self.base.clone();
        if let Some(d) = &disp {
            for i in 0..n {
                for c in 0..3 {
                    field.value[i][c] += d.value[i][c];
                    field.d_phi[i][c] += d.d_phi[i][c];
                    field.d_z[i][c] += d.d_z[i][c];
                }
            }
        }
        let m = self.chart.len();
        let mut acc = Accum {
            pos: vec![[0.0; 3]; m],
            d_phi: vec![[0.0; 3]; m],
            d_z: vec![[0.0; 3]; m],
            normal: vec![[0.0; 3]; m],
            disp: vec![[0.0; 3]; m],
            count: vec![0; m],
            chart: self.chart.clone(),
        };
        // Weighted sums per lattice point, triangles in parallel (in blocks, to bound memory),
        // then summed per output vertex in triangle order (the same sums on any thread count).
        const BLOCK: usize = 4096;
        let (n_tri, per_tri) = (self.locals.len(), self.per_tri);
        let mut values = vec![LatticeValue::default(); BLOCK * per_tri];
        for start in (0..n_tri).step_by(BLOCK) {
            let end = (start + BLOCK).min(n_tri);
            let vals = &mut values[..(end - start) * per_tri];
            vals.par_chunks_mut(per_tri).enumerate().for_each(|(dt, out)| {
                let t = start + dt;
                let (local, swapped) = self.locals[t];
                for (q, v) in out.iter_mut().enumerate() {
                    let jets = &self.jets[t * per_tri + q];
                    let [x, xp, xz] = combine(jets, local, self.phi_scale, &field);
                    let u = disp.as_ref().map(|d| combine(jets, local, self.phi_scale, d)[0]);
                    *v = LatticeValue { x, xp, xz, normal: oriented_normal(xp, xz, swapped), u };
                }
            });
            for (&id, v) in self.ids[start * per_tri..end * per_tri].iter().zip(vals.iter()) {
                let k = id as usize;
                for (dst, src) in
                    [(&mut acc.pos, v.x), (&mut acc.d_phi, v.xp), (&mut acc.d_z, v.xz), (&mut acc.normal, v.normal)]
                {
                    for c in 0..3 {
                        dst[k][c] += src[c];
                    }
                }
                if let Some(u) = v.u {
                    for c in 0..3 {
                        acc.disp[k][c] += u[c];
                    }
                }
                acc.count[k] += 1;
            }
        }
        finish(acc, self.triangles.clone(), &field, disp.as_ref(), self.lo, self.hi)
    }
}

/// Position of lattice point `(i, j)` (rows of `l + 1 − i` points) in a triangle's lattice.
fn lattice_index(l: usize, i: usize, j: usize) -> usize {
    i * (l + 1) - i * i.saturating_sub(1) / 2 + j
}

/// Output vertex ids of every lattice point: input vertices keep theirs, each input edge's
/// interior points are numbered once (consecutively, from the first triangle that reaches
/// it), then each triangle's interior points. Returns the ids and the output vertex count.
fn lattice_ids(mesh: &TriMesh, l: usize) -> (Vec<u32>, usize) {
    let per_tri = (l + 1) * (l + 2) / 2;
    let at = |i: usize, j: usize| lattice_index(l, i, j);
    let mut ids = vec![0u32; mesh.n_triangles() * per_tri];
    let mut edge_first: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.n_triangles() * 2);
    let mut next = mesh.n_vertices() as u32;
    // Step `k` of `l` from p towards q, numbered from the lower vertex id.
    let mut on_edge = |p: u32, q: u32, k: usize, next: &mut u32| {
        let (lo, hi, k) = if p < q { (p, q, k) } else { (q, p, l - k) };
        let base = *edge_first.entry((lo, hi)).or_insert_with(|| {
            let b = *next;
            *next += (l - 1) as u32;
            b
        });
        base + (k - 1) as u32
    };
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = *tri;
        for i in 0..=l {
            for j in 0..=(l - i) {
                ids[t * per_tri + at(i, j)] = match (i, j) {
                    (0, 0) => a,
                    (_, 0) if i == l => b,
                    (0, _) if j == l => c,
                    (_, 0) => on_edge(a, b, i, &mut next),
                    (0, _) => on_edge(a, c, j, &mut next),
                    _ if i + j == l => on_edge(b, c, j, &mut next),
                    _ => {
                        next += 1;
                        next - 1
                    }
                };
            }
        }
    }
    (ids, next as usize)
}

/// `(x, ∂x/∂φ, ∂x/∂z)` of `field` at one lattice point from its nine jets (value, ∂/∂(sφ), ∂/∂z)
/// in the interpolation chart (s·φ, z): ∂/∂(sφ) = (1/s) ∂/∂φ.
fn combine(jets: &[[f64; 3]; 9], local: [usize; 3], s: f64, field: &NodalField) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for (k, &v) in local.iter().enumerate() {
        let dofs = [field.value[v], field.d_phi[v].map(|x| x / s), field.d_z[v]];
        for (d, dof) in dofs.iter().enumerate() {
            let [jv, ju, jz] = jets[3 * k + d];
            for c in 0..3 {
                out[0][c] += jv * dof[c];
                out[1][c] += ju * dof[c] * s;
                out[2][c] += jz * dof[c];
            }
        }
    }
    out
}

/// The unit normal `±∂x/∂φ × ∂x/∂z`, signed to agree with the mesh triangle's orientation.
fn oriented_normal(d_phi: [f64; 3], d_z: [f64; 3], swapped: bool) -> [f64; 3] {
    let n = cross(d_phi, d_z);
    let s = if swapped { -1.0 } else { 1.0 } / norm(n);
    n.map(|x| x * s)
}

/// Averages the accumulated values and assembles the output mesh.
fn finish(
    acc: Accum,
    triangles: Vec<[u32; 3]>,
    field: &NodalField,
    disp_field: Option<&NodalField>,
    lo: [f64; 2],
    hi: [f64; 2],
) -> Result<TriMesh> {
    let Accum { mut pos, mut d_phi, mut d_z, normal, mut disp, mut count, chart } = acc;
    // The interpolant reproduces its nodal DOFs; store them exactly (and for unused vertices).
    for i in 0..field.value.len() {
        pos[i] = field.value[i];
        d_phi[i] = field.d_phi[i];
        d_z[i] = field.d_z[i];
        if let Some(d) = disp_field {
            disp[i] = d.value[i];
        }
        count[i] = 1;
    }
    let mean = |v: &[[f64; 3]], i: usize| -> [f64; 3] {
        let c = f64::from(count[i].max(1));
        v[i].map(|x| x / c)
    };
    let m = count.len();
    let mut out = TriMesh::new((0..m).map(|i| mean(&pos, i)).collect(), triangles);
    let flat = if normal.iter().any(|v| norm(*v) <= 1e-12) { out.compute_normals() } else { vec![] };
    let normals = (0..m)
        .map(|i| {
            let v = normal[i];
            let l = norm(v);
            if l > 1e-12 {
                v.map(|x| x / l)
            } else {
                flat[i] // vanishing chart derivatives: fall back to the sub-triangles' normal
            }
        })
        .collect();
    out.normals = Some(normals);
    out.uv = Some(
        chart.iter().map(|c| [0, 1].map(|k| (((c[k] - lo[k]) / (hi[k] - lo[k])).clamp(0.0, 1.0)) as f32)).collect(),
    );
    out.chart = Some(chart);
    MeshDerivatives {
        dpos_dphi_mm_per_rad: (0..m).map(|i| mean(&d_phi, i)).collect(),
        dpos_dz: (0..m).map(|i| mean(&d_z, i)).collect(),
    }
    .attach_to(&mut out)?;
    if disp_field.is_some() {
        out.attributes.insert(DISPLACEMENT_ATTR.into(), (0..m).map(|i| norm(mean(&disp, i))).collect());
    }
    out.sanity_check().map_err(|e| Error::Numerical(format!("C¹ subsampling produced an invalid mesh: {e}")))?;
    Ok(out)
}

#[cfg(test)]
mod tests;
