//! Mesh decimation by the thesis's modified Schroeder algorithm (thesis §5.3.1, Figs. 5.11–5.13,
//! Table 5.1; THESIS.md §7.2).
//!
//! **What.** Removes vertices of a range-scan mesh where the surface is locally flat, keeping
//! every surviving vertex's position, (φ, z) chart, uv, colour, normal and named attributes
//! (including the nodal derivatives of [`crate::derivatives`]).
//!
//! **How.** Each iteration:
//! 1. *Angle criterion.* For an interior vertex, $n_v$ = normalised area-weighted mean of the star's
//!    triangle normals $n_f$ and $d_b = \arccos\min_f n_v\cdot n_f$; candidate if $d_b < \theta_{max}$.
//!    A boundary vertex must also satisfy $d_a < \theta_{max}$, $d_a$ being the angle between the
//!    boundary edges $x_v - x_{prev}$ and $x_{next} - x_v$ (so domain corners stay).
//! 2. *Mark then remove.* Candidates are visited by increasing deviation; a vertex is marked only
//!    if none of its one-ring neighbours is marked, so no two neighbours go in one pass.
//! 3. *Re-triangulate.* Each marked vertex's hole (its one-ring polygon; for a boundary vertex the
//!    open fan closed by the chord prev–next) is filled by a constrained Delaunay triangulation
//!    (`spade`) in the chart $(\bar\rho\,\varphi, z)$, $\bar\rho$ making it roughly isotropic in mm.
//!    A removal is skipped (the vertex stays) when the hole polygon is not simple in the chart,
//!    when a new triangle would be flipped or degenerate in the chart, or when a new edge already
//!    exists elsewhere (which would make the mesh non-manifold).
//! 4. *Delaunay flips* (`delaunay_flips`, default on): Lawson flips of chart edges violating the
//!    empty-circumcircle test, seeded with the new holes' edges and propagating outwards,
//!    boundary edges fixed (flips that would fold a triangle or duplicate an edge are skipped).
//! 5. Repeat until `max_iterations` or an iteration removes nothing.
//!
//! *Target mode* (`target_vertex_count > 0`): marking stops once the target would be reached, and
//! when a pass removes nothing the threshold is multiplied by `relax_factor` (up to
//! `max_relaxed_angle_rad`). The target is best effort: decimation stops when the threshold is
//! at that limit and a pass removes nothing.
//!
//! **Differences from the thesis.** The thesis re-triangulates the *whole* remaining vertex set
//! by one Delaunay triangulation; this implementation fills each hole locally and then makes the
//! neighbourhood of the holes Delaunay by flips, leaving untouched input triangles alone (a scan
//! mesh that is not Delaunay in the chart would otherwise be rewritten everywhere), and stays
//! valid where the chart is not embedded (e.g. folds at the sides of a face scan). Vertex visiting order is unspecified in the thesis; counts match Table 5.1 only
//! approximately.
//!
//! **Warnings.** Needs a chart in which the input triangles are consistently oriented; holes
//! spanning the φ seam are handled by wrapping Δφ. Errors accumulate over iterations (each pass
//! measures the current mesh, as in Schroeder's original); check [`surface_distance`].
//!
//! See also: [`crate::derivatives`] (compute derivatives before decimating), [`check_manifold`],
//! [`chart_orientation`], [`surface_distance`], [`cylindrical_chart`].

mod criteria;
mod flips;
mod params;
mod quality;
mod retriangulate;
mod topology;

pub use self::params::DecimateNodeParams;
pub use self::quality::{
    chart_orientation, check_manifold, min_angle_histogram, min_angles_deg, point_triangle_distance_mm,
    surface_distance, vertex_to_surface_mm, ChartOrientation, SurfaceDistance,
};

use self::criteria::{boundary_deviation_rad, normal_deviation_rad, star_normal, within_angle};
use self::retriangulate::{local_chart, triangulate_polygon};
use self::topology::DynMesh;
use crate::{Cell, Error, Result, Table, TriMesh};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Parameters of [`decimate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DecimateParams {
    /// Angular threshold θ_max for $d_b$ (and $d_a$ on the boundary), rad. Default π/200
    /// (the thesis's Table 5.1), valid (0, π/2).
    pub max_angle_rad: f64,
    /// Maximum number of mark-and-remove passes. Default 30, valid 1..=100000.
    pub max_iterations: usize,
    /// Allow removing boundary vertices (thesis Table 5.1 implies yes). Default true.
    pub remove_boundary: bool,
    /// Stop once at most this many vertices remain; 0 disables target mode. Default 0.
    pub target_vertex_count: usize,
    /// Target mode: factor applied to the threshold when a pass removes nothing. Default 1.5,
    /// valid > 1.
    pub relax_factor: f64,
    /// Target mode: largest threshold relaxation may reach, rad. Default π/4, valid
    /// [max_angle_rad, π/2].
    pub max_relaxed_angle_rad: f64,
    /// After each pass, flip chart edges around the re-triangulated holes that violate the
    /// Delaunay condition (propagating outwards), towards the thesis's Delaunay triangulation of
    /// the remaining vertices; untouched parts of the input mesh are never flipped. Default true.
    pub delaunay_flips: bool,
    /// Scale ρ̄ (mm) of φ in the re-triangulation chart (ρ̄φ, z); 0 = estimate from the mesh's
    /// edges. Default 0, valid ≥ 0.
    pub phi_scale_mm: f64,
}

impl Default for DecimateParams {
    fn default() -> Self {
        Self {
            max_angle_rad: PI / 200.0,
            max_iterations: 30,
            remove_boundary: true,
            target_vertex_count: 0,
            relax_factor: 1.5,
            max_relaxed_angle_rad: PI / 4.0,
            delaunay_flips: true,
            phi_scale_mm: 0.0,
        }
    }
}

impl DecimateParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::invalid(m));
        if !(self.max_angle_rad > 0.0 && self.max_angle_rad < PI / 2.0) {
            return bad(format!("max_angle_rad must lie in (0, π/2), got {}", self.max_angle_rad));
        }
        if !(1..=100_000).contains(&self.max_iterations) {
            return bad(format!("max_iterations must be in 1..=100000, got {}", self.max_iterations));
        }
        if !(self.relax_factor > 1.0 && self.relax_factor.is_finite()) {
            return bad(format!("relax_factor must be > 1, got {}", self.relax_factor));
        }
        if !(self.max_relaxed_angle_rad >= self.max_angle_rad && self.max_relaxed_angle_rad <= PI / 2.0) {
            return bad(format!(
                "max_relaxed_angle_rad must lie in [max_angle_rad, π/2], got {}",
                self.max_relaxed_angle_rad
            ));
        }
        if !(self.phi_scale_mm >= 0.0 && self.phi_scale_mm.is_finite()) {
            return bad(format!("phi_scale_mm must be ≥ 0 (0 = auto), got {}", self.phi_scale_mm));
        }
        Ok(())
    }
}

/// Counts after one pass (row 1 is the input, as in Table 5.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecimationStats {
    /// 1 = input mesh; k = after k − 1 passes.
    pub iteration: usize,
    /// Vertices in the mesh.
    pub n_vertices: usize,
    /// Triangles in the mesh.
    pub n_triangles: usize,
    /// Vertices that passed the criterion in this pass (0 for row 1).
    pub n_candidates: usize,
    /// Vertices marked in this pass (independent set).
    pub n_marked: usize,
    /// Vertices removed in this pass (marked minus skipped removals).
    pub n_removed: usize,
    /// Delaunay edge flips after this pass.
    pub n_flips: usize,
    /// Threshold used in this pass (rad).
    pub angle_threshold_rad: f64,
}

/// Result of [`decimate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecimateOutput {
    /// The decimated mesh (surviving vertices keep all per-vertex data).
    pub mesh: TriMesh,
    /// Input-vertex index of each output vertex.
    pub kept_vertices: Vec<u32>,
    /// Per-pass counts, starting with the input (Table 5.1 layout).
    pub stats: Vec<DecimationStats>,
    /// The φ scale ρ̄ (mm) used for the re-triangulation chart.
    pub phi_scale_mm: f64,
    /// Copies added by splitting the input's non-manifold vertices (0 for a manifold input).
    pub n_split_vertices: usize,
}

impl DecimateOutput {
    /// The stats as a [`Table`]: iteration, n_vertices, n_triangles, n_candidates, n_marked,
    /// n_removed, angle_threshold_rad.
    pub fn stats_table(&self) -> Table {
        let mut t = Table::new(&[
            "iteration",
            "n_vertices",
            "n_triangles",
            "n_candidates",
            "n_marked",
            "n_removed",
            "n_flips",
            "angle_threshold_rad",
        ]);
        for s in &self.stats {
            t.push(vec![
                Cell::Num(s.iteration as f64),
                Cell::Num(s.n_vertices as f64),
                Cell::Num(s.n_triangles as f64),
                Cell::Num(s.n_candidates as f64),
                Cell::Num(s.n_marked as f64),
                Cell::Num(s.n_removed as f64),
                Cell::Num(s.n_flips as f64),
                Cell::Num(s.angle_threshold_rad),
            ]);
        }
        t
    }
}

/// Chart (φ rad, z mm) of points about a vertical axis through `axis_xy_mm`, with
/// φ = atan2(dx, −dy) as in [`crate::HeightField::chart_of`] (φ = 0 towards −y, the face).
pub fn cylindrical_chart(positions: &[[f64; 3]], axis_xy_mm: [f64; 2]) -> Vec<[f64; 2]> {
    positions.iter().map(|p| [(p[0] - axis_xy_mm[0]).atan2(-(p[1] - axis_xy_mm[1])), p[2]]).collect()
}

/// Least-squares ρ̄ with $|e|^2 \approx \bar\rho^2\Delta\varphi^2 + \Delta z^2$ over all edges.
fn estimate_phi_scale_mm(mesh: &TriMesh, chart: &[[f64; 2]]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            let p = local_chart(chart, 1.0, a as u32, &[b as u32])[0];
            let (dphi, dz) = (p[0], chart[b][1] - chart[a][1]);
            let l2: f64 = (0..3).map(|c| (mesh.positions[a][c] - mesh.positions[b][c]).powi(2)).sum();
            num += dphi * dphi * (l2 - dz * dz);
            den += dphi.powi(4);
        }
    }
    let r2 = if den > 0.0 { num / den } else { 0.0 };
    if r2 > 0.0 && r2.is_finite() {
        r2.sqrt()
    } else {
        1.0
    }
}

/// Decimates `mesh` (which must carry a (φ, z) chart) by the modified Schroeder algorithm; see
/// the module docs. The output is validated to be manifold with no flipped chart triangles
/// beyond those already in the input.
pub fn decimate(mesh: &TriMesh, params: &DecimateParams) -> Result<DecimateOutput> {
    params.validate()?;
    mesh.sanity_check().map_err(Error::invalid)?;
    if mesh.chart.is_none() {
        return Err(Error::invalid(
            "decimation needs the mesh's (φ, z) chart; set TriMesh::chart (e.g. with cylindrical_chart)",
        ));
    }
    // Pieces touching at one vertex (next to missing scan samples) are split apart first; a
    // non-manifold edge or an inconsistent orientation is refused.
    let (repaired, source_vertex) = match check_manifold(mesh) {
        Ok(()) => (None, None),
        Err(first) => {
            let (m, src) = crate::mesh_ops::split_nonmanifold_vertices(mesh);
            check_manifold(&m).map_err(|_| Error::invalid(format!("decimation input: {first}")))?;
            (Some(m), Some(src))
        }
    };
    let n_input = mesh.n_vertices();
    let mesh = repaired.as_ref().unwrap_or(mesh);
    let chart: &[[f64; 2]] = mesh.chart.as_deref().unwrap_or_default();
    let phi_scale = if params.phi_scale_mm > 0.0 { params.phi_scale_mm } else { estimate_phi_scale_mm(mesh, chart) };
    let orient_in = chart_orientation(mesh, phi_scale)?;
    let sign = if orient_in.n_ccw >= orient_in.n_cw { 1.0 } else { -1.0 };
    let pos = &mesh.positions;
    let n = mesh.n_vertices();
    let mut dm = DynMesh::new(n, &mesh.triangles);
    let isolated_in: Vec<bool> = (0..n).map(|v| dm.vtris[v].is_empty()).collect();
    let mut alive: Vec<bool> = isolated_in.iter().map(|i| !i).collect();
    let isolated = isolated_in.iter().filter(|i| **i).count();
    let mut n_alive = n - isolated;
    let mut n_tris = mesh.n_triangles();
    let mut theta = params.max_angle_rad;
    let target = params.target_vertex_count;
    let mut stats = vec![DecimationStats {
        iteration: 1,
        n_vertices: n,
        n_triangles: n_tris,
        n_candidates: 0,
        n_marked: 0,
        n_removed: 0,
        n_flips: 0,
        angle_threshold_rad: theta,
    }];
    // Each vertex's deviation (None: never a candidate as its star stands), recomputed only
    // where a removal or a flip changed the star.
    let deviation = |dm: &DynMesh, v: u32| -> Option<f64> {
        let ring = dm.ring(v)?;
        let db = normal_deviation_rad(dm, pos, v)?;
        if !ring.boundary {
            return Some(db);
        }
        if !params.remove_boundary || ring.verts.len() < 3 {
            return None;
        }
        Some(db.max(boundary_deviation_rad(pos, v, &ring)?))
    };
    // Past the thesis's threshold: the threshold at which a vertex's removal was refused (its
    // star unchanged since), so that the passes before the next relaxation do not plan it again.
    let mut refused_at = vec![f64::NAN; n];
    let mut dev: Vec<Option<f64>> =
        (0..n as u32).map(|v| if alive[v as usize] { deviation(&dm, v) } else { None }).collect();
    for it in 0..params.max_iterations {
        if target > 0 && n_alive + isolated <= target {
            break;
        }
        let mut touched = dm.take_touched();
        touched.sort_unstable();
        touched.dedup();
        for v in touched {
            if alive[v as usize] {
                dev[v as usize] = deviation(&dm, v);
                refused_at[v as usize] = f64::NAN;
            }
        }
        // 1. Candidates with their deviation.
        let mut cands: Vec<(f64, u32)> = (0..n as u32)
            .filter(|&v| alive[v as usize])
            .filter(|&v| refused_at[v as usize] != theta)
            .filter_map(|v| dev[v as usize].filter(|&d| d < theta).map(|d| (d, v)))
            .collect();
        cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        // 2. Independent set.
        let budget = if target > 0 { (n_alive + isolated).saturating_sub(target) } else { usize::MAX };
        let mut marked = vec![false; n];
        let mut order = vec![];
        for &(_, v) in &cands {
            if order.len() >= budget {
                break;
            }
            // The one-ring's vertices are those of the star's triangles.
            if dm.vtris[v as usize].iter().any(|&t| dm.tris[t as usize].iter().any(|&w| marked[w as usize])) {
                continue;
            }
            marked[v as usize] = true;
            order.push(v);
        }
        // 3. Remove and re-triangulate each hole.
        let mut removed = 0;
        let mut seeds = vec![];
        // At the thesis's threshold its criterion stands as published; once target mode
        // relaxes it, the fill must also keep to the star's plane (see `plan_removal`).
        let fill_limit = (theta > params.max_angle_rad).then_some(theta);
        for &v in &order {
            let planned = plan_removal(&dm, chart, phi_scale, sign, v, pos, fill_limit);
            if planned.is_none() && fill_limit.is_some() {
                refused_at[v as usize] = theta;
            }
            if let Some(new_tris) = planned {
                for t in &new_tris {
                    seeds.extend((0..3).map(|k| (t[k], t[(k + 1) % 3])));
                }
                n_tris = n_tris + new_tris.len() - dm.vtris[v as usize].len();
                dm.replace_star(v, &new_tris);
                alive[v as usize] = false;
                dev[v as usize] = None;
                removed += 1;
            }
        }
        n_alive -= removed;
        let n_flips = if params.delaunay_flips && removed > 0 {
            flips::delaunay_flips(&mut dm, chart, phi_scale, sign, seeds)
        } else {
            0
        };
        stats.push(DecimationStats {
            iteration: it + 2,
            n_vertices: n_alive + isolated,
            n_triangles: n_tris,
            n_candidates: cands.len(),
            n_marked: order.len(),
            n_removed: removed,
            n_flips,
            angle_threshold_rad: theta,
        });
        if removed == 0 {
            if target > 0 && theta < params.max_relaxed_angle_rad {
                theta = (theta * params.relax_factor).min(params.max_relaxed_angle_rad);
                continue;
            }
            break;
        }
    }
    // Isolated input vertices (no triangle) are never candidates and are kept as they were.
    let keep: Vec<bool> = (0..n).map(|v| alive[v] || isolated_in[v]).collect();
    let out = compact(mesh, &dm, &keep);
    check_manifold(&out.0).map_err(|e| Error::Numerical(format!("decimation broke manifoldness (a bug): {e}")))?;
    let orient_out = chart_orientation(&out.0, phi_scale)?;
    let flipped_out = if sign > 0.0 { orient_out.n_cw } else { orient_out.n_ccw } + orient_out.n_degenerate;
    let flipped_in = if sign > 0.0 { orient_in.n_cw } else { orient_in.n_ccw } + orient_in.n_degenerate;
    if flipped_out > flipped_in {
        return Err(Error::Numerical(format!(
            "decimation produced {flipped_out} flipped chart triangles (input had {flipped_in}); this is a bug"
        )));
    }
    let n_split_vertices = source_vertex.as_ref().map_or(0, |s| s.len() - n_input);
    let kept_vertices = match &source_vertex {
        Some(src) => out.1.iter().map(|&v| src[v as usize] as u32).collect(),
        None => out.1,
    };
    Ok(DecimateOutput { mesh: out.0, kept_vertices, stats, phi_scale_mm: phi_scale, n_split_vertices })
}

/// New triangles (global ids) filling `v`'s hole, or `None` if removal must be skipped.
///
/// The hole is filled in the chart, which knows nothing of depth: where the ring's vertices lie
/// at different depths (a terraced or creased scan) a chart triangulation can zigzag between
/// them (at a 10,000-vertex target on the phantom face the area grew 19 %, with 5,221 edges
/// folded past 90°). With `fill_limit` (target mode, past the thesis's threshold) the fill
/// must also pass the criterion itself: every new triangle within `fill_limit` of the removed
/// star's normal, or the vertex stays. (Choosing instead the fill that best keeps the star's
/// plane, by dynamic programming over the polygon, still zigzagged: each triangle may lean
/// `fill_limit` the other way from its neighbour.)
fn plan_removal(
    dm: &DynMesh,
    chart: &[[f64; 2]],
    phi_scale: f64,
    sign: f64,
    v: u32,
    pos: &[[f64; 3]],
    fill_limit: Option<f64>,
) -> Option<Vec<[u32; 3]>> {
    let ring = dm.ring(v)?;
    let ids = &ring.verts;
    let poly = local_chart(chart, phi_scale, v, ids);
    let k = ids.len();
    // Polygon edges already exist, except the boundary chord last → first.
    let is_ring_edge = |a: usize, b: usize| {
        let d = (a + k - b) % k;
        (d == 1 || d == k - 1) && !(ring.boundary && ((a == 0 && b == k - 1) || (a == k - 1 && b == 0)))
    };
    let edges_free = |local: &[[usize; 3]]| {
        local.iter().all(|t| {
            (0..3).all(|e| {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                is_ring_edge(a, b) || !dm.has_edge(ids[a], ids[b])
            })
        })
    };
    let local = triangulate_polygon(&poly, sign).filter(|l| edges_free(l))?;
    let new: Vec<[u32; 3]> = local.iter().map(|t| t.map(|i| ids[i])).collect();
    if new.iter().any(|t| dm.has_triangle(*t)) {
        return None;
    }
    match fill_limit {
        Some(theta) => within_angle(pos, &new, star_normal(dm, pos, v)?, theta).then_some(new),
        None => Some(new),
    }
}

/// Output mesh of surviving vertices (with all per-vertex data) and their input indices.
fn compact(mesh: &TriMesh, dm: &DynMesh, keep: &[bool]) -> (TriMesh, Vec<u32>) {
    let n = mesh.n_vertices();
    let mut map = vec![u32::MAX; n];
    let mut kept = vec![];
    for v in (0..n).filter(|&v| keep[v]) {
        map[v] = kept.len() as u32;
        kept.push(v as u32);
    }
    fn sel<T: Copy>(v: &[T], kept: &[u32]) -> Vec<T> {
        kept.iter().map(|&i| v[i as usize]).collect()
    }
    let out = TriMesh {
        positions: sel(&mesh.positions, &kept),
        triangles: dm.alive_triangles().map(|t| t.map(|i| map[i as usize])).collect(),
        normals: mesh.normals.as_deref().map(|v| sel(v, &kept)),
        chart: mesh.chart.as_deref().map(|v| sel(v, &kept)),
        uv: mesh.uv.as_deref().map(|v| sel(v, &kept)),
        colors: mesh.colors.as_deref().map(|v| sel(v, &kept)),
        attributes: mesh.attributes.iter().map(|(k, a)| (k.clone(), sel(a, &kept))).collect(),
    };
    (out, kept)
}

#[cfg(test)]
mod tests;
