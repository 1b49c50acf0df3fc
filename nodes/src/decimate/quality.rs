//! Mesh checks used to validate decimation: manifoldness, chart orientation, triangle angles,
//! and vertex-sampled surface distances.

use super::retriangulate::orient2;
use crate::{Error, Result, TriMesh};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Checks that the mesh is an oriented 2-manifold (with boundary): no repeated index in a
/// triangle, every edge in at most two triangles with opposite directions, and every vertex's
/// star a single fan.
pub fn check_manifold(mesh: &TriMesh) -> Result<()> {
    mesh.sanity_check().map_err(Error::invalid)?;
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
            return Err(Error::invalid(format!("triangle {t} {tri:?} repeats a vertex")));
        }
        for k in 0..3 {
            let e = (tri[k], tri[(k + 1) % 3]);
            if edges.insert(e, t as u32).is_some() {
                return Err(Error::invalid(format!(
                    "directed edge {e:?} occurs twice (triangle {t}): non-manifold or inconsistently oriented"
                )));
            }
        }
    }
    let mut fans: Vec<Vec<(u32, u32)>> = vec![vec![]; mesh.n_vertices()];
    for tri in &mesh.triangles {
        for k in 0..3 {
            fans[tri[k] as usize].push((tri[(k + 1) % 3], tri[(k + 2) % 3]));
        }
    }
    for (v, f) in fans.iter().enumerate() {
        if f.is_empty() {
            continue;
        }
        // One fan: following a → b visits every star edge from one start.
        let start = f.iter().find(|e| !f.iter().any(|g| g.1 == e.0)).unwrap_or(&f[0]);
        let mut cur = *start;
        let mut seen = 1;
        while let Some(n) = f.iter().find(|e| e.0 == cur.1) {
            if n == start {
                break;
            }
            cur = *n;
            seen += 1;
            if seen > f.len() {
                break;
            }
        }
        if seen != f.len() {
            return Err(Error::invalid(format!(
                "vertex {v} has a star of {} triangles that is not a single fan (non-manifold vertex)",
                f.len()
            )));
        }
    }
    Ok(())
}

/// Triangle orientation counts in the (ρ̄φ, z) chart.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChartOrientation {
    /// Triangles counter-clockwise in the chart.
    pub n_ccw: usize,
    /// Triangles clockwise in the chart.
    pub n_cw: usize,
    /// Triangles of (numerically) zero chart area.
    pub n_degenerate: usize,
}

impl ChartOrientation {
    /// Triangles whose winding disagrees with the majority, plus degenerate ones.
    pub fn n_flipped(&self) -> usize {
        self.n_ccw.min(self.n_cw) + self.n_degenerate
    }
}

/// Counts triangle windings in the chart (φ scaled by `phi_scale_mm`, Δφ wrapped per triangle).
pub fn chart_orientation(mesh: &TriMesh, phi_scale_mm: f64) -> Result<ChartOrientation> {
    let chart = mesh.chart.as_ref().ok_or_else(|| Error::invalid("mesh has no (φ, z) chart"))?;
    let mut o = ChartOrientation { n_ccw: 0, n_cw: 0, n_degenerate: 0 };
    for t in &mesh.triangles {
        let p = super::retriangulate::local_chart(chart, phi_scale_mm, t[0], t);
        let a = orient2(p[0], p[1], p[2]);
        let l2 = (0..3)
            .map(|k| (p[k][0] - p[(k + 1) % 3][0]).powi(2) + (p[k][1] - p[(k + 1) % 3][1]).powi(2))
            .fold(0.0, f64::max);
        if a.abs() <= 1e-12 * l2 {
            o.n_degenerate += 1;
        } else if a > 0.0 {
            o.n_ccw += 1;
        } else {
            o.n_cw += 1;
        }
    }
    Ok(o)
}

/// Smallest interior angle (degrees, 3-D) of each triangle.
pub fn min_angles_deg(mesh: &TriMesh) -> Vec<f64> {
    mesh.triangles
        .iter()
        .map(|t| {
            let p = t.map(|i| mesh.positions[i as usize]);
            (0..3)
                .map(|k| {
                    let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
                    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                    super::criteria::angle_between(u, v).unwrap_or(0.0).to_degrees()
                })
                .fold(180.0, f64::min)
        })
        .collect()
}

/// Histogram of [`min_angles_deg`] in `n_bins` equal bins over [0°, 60°].
pub fn min_angle_histogram(mesh: &TriMesh, n_bins: usize) -> Vec<usize> {
    let n_bins = n_bins.max(1);
    let mut h = vec![0; n_bins];
    for a in min_angles_deg(mesh) {
        h[((a / 60.0 * n_bins as f64) as usize).min(n_bins - 1)] += 1;
    }
    h
}

/// Distance (mm) from `p` to the triangle (a, b, c) (Ericson, Real-Time Collision Detection §5.1.5).
pub fn point_triangle_distance_mm(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let sub = |x: [f64; 3], y: [f64; 3]| [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
    let dot = |x: [f64; 3], y: [f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
    let at = |s: [f64; 3], v: f64, w: f64, e1: [f64; 3], e2: [f64; 3]| {
        [s[0] + v * e1[0] + w * e2[0], s[1] + v * e1[1] + w * e2[1], s[2] + v * e1[2] + w * e2[2]]
    };
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    let q = if d1 <= 0.0 && d2 <= 0.0 {
        a
    } else {
        let bp = sub(p, b);
        let (d3, d4) = (dot(ab, bp), dot(ac, bp));
        if d3 >= 0.0 && d4 <= d3 {
            b
        } else {
            let vc = d1 * d4 - d3 * d2;
            if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
                at(a, d1 / (d1 - d3), 0.0, ab, ac)
            } else {
                let cp = sub(p, c);
                let (d5, d6) = (dot(ab, cp), dot(ac, cp));
                if d6 >= 0.0 && d5 <= d6 {
                    c
                } else {
                    let vb = d5 * d2 - d1 * d6;
                    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
                        at(a, 0.0, d2 / (d2 - d6), ab, ac)
                    } else {
                        let va = d3 * d6 - d5 * d4;
                        if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
                            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
                            let bc = sub(c, b);
                            [b[0] + w * bc[0], b[1] + w * bc[1], b[2] + w * bc[2]]
                        } else {
                            let den = 1.0 / (va + vb + vc);
                            at(a, vb * den, vc * den, ab, ac)
                        }
                    }
                }
            }
        }
    };
    let d = sub(p, q);
    dot(d, d).sqrt()
}

/// Vertex-sampled distances between two surfaces (mm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceDistance {
    /// max(max_a_to_b_mm, max_b_to_a_mm): symmetric Hausdorff distance sampled at vertices.
    pub hausdorff_mm: f64,
    /// Largest distance of a vertex of `a` to surface `b`.
    pub max_a_to_b_mm: f64,
    /// Largest distance of a vertex of `b` to surface `a`.
    pub max_b_to_a_mm: f64,
    /// RMS distance of the vertices of `a` to surface `b`.
    pub rms_a_to_b_mm: f64,
    /// RMS distance of the vertices of `b` to surface `a`.
    pub rms_b_to_a_mm: f64,
}

/// Per-vertex distance (mm) from each vertex of `points` to the surface `mesh` (exact, with
/// bounding-box pruning; O(n·m) worst case).
pub fn vertex_to_surface_mm(points: &[[f64; 3]], mesh: &TriMesh) -> Vec<f64> {
    // (a, b, c, bbox lo, bbox hi) per triangle.
    type Tri = ([f64; 3], [f64; 3], [f64; 3], [f64; 3], [f64; 3]);
    let tris: Vec<Tri> = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            let lo = [0, 1, 2].map(|k| a[k].min(b[k]).min(c[k]));
            let hi = [0, 1, 2].map(|k| a[k].max(b[k]).max(c[k]));
            (a, b, c, lo, hi)
        })
        .collect();
    points
        .par_iter()
        .map(|&p| {
            let mut best = f64::INFINITY;
            for (a, b, c, lo, hi) in &tris {
                let mut box2 = 0.0;
                for k in 0..3 {
                    let d = (lo[k] - p[k]).max(0.0).max(p[k] - hi[k]);
                    box2 += d * d;
                }
                if box2 >= best * best {
                    continue;
                }
                best = best.min(point_triangle_distance_mm(p, *a, *b, *c));
            }
            best
        })
        .collect()
}

/// Symmetric vertex-sampled Hausdorff and RMS distances between two meshes.
pub fn surface_distance(a: &TriMesh, b: &TriMesh) -> SurfaceDistance {
    let ab = vertex_to_surface_mm(&a.positions, b);
    let ba = vertex_to_surface_mm(&b.positions, a);
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
    let max = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
    SurfaceDistance {
        hausdorff_mm: max(&ab).max(max(&ba)),
        max_a_to_b_mm: max(&ab),
        max_b_to_a_mm: max(&ba),
        rms_a_to_b_mm: rms(&ab),
        rms_b_to_a_mm: rms(&ba),
    }
}
