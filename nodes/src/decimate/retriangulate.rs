//! Constrained Delaunay re-triangulation of a removed vertex's hole in the (ρ̄φ, z) chart.

use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
use std::f64::consts::{PI, TAU};

/// Signed doubled area of a 2-D triangle.
pub(super) fn orient2(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

fn wrap(d: f64) -> f64 {
    let mut d = d;
    while d > PI {
        d -= TAU;
    }
    while d <= -PI {
        d += TAU;
    }
    d
}

/// Planar coordinates (ρ̄·Δφ, z) of `ids` relative to φ of `centre`, Δφ wrapped across the seam.
pub(super) fn local_chart(chart: &[[f64; 2]], phi_scale_mm: f64, centre: u32, ids: &[u32]) -> Vec<[f64; 2]> {
    let phi0 = chart[centre as usize][0];
    ids.iter()
        .map(|&i| {
            let c = chart[i as usize];
            [phi_scale_mm * wrap(c[0] - phi0), c[1]]
        })
        .collect()
}

fn inside(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut odd = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                odd = !odd;
            }
        }
    }
    odd
}

/// Triangulates the simple polygon `poly` (vertex order = the mesh's winding `sign`) by a
/// constrained Delaunay triangulation with the polygon edges as constraints, keeping the faces
/// inside. Returns local index triples wound like the mesh (same sign of [`orient2`]), or `None`
/// when the polygon is not simple, has coincident vertices, or yields a degenerate triangle.
pub(super) fn triangulate_polygon(poly: &[[f64; 2]], sign: f64) -> Option<Vec<[usize; 3]>> {
    let k = poly.len();
    if k < 3 || poly.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
        return None;
    }
    let area2: f64 = (0..k)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % k]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum();
    if area2 * sign <= 0.0 {
        return None;
    }
    if k == 3 {
        return Some(vec![[0, 1, 2]]);
    }
    let pts: Vec<Point2<f64>> = poly.iter().map(|p| Point2::new(p[0], p[1])).collect();
    let edges: Vec<[usize; 2]> = (0..k).map(|i| [i, (i + 1) % k]).collect();
    let result = std::panic::catch_unwind(|| {
        let mut conflict = false;
        let cdt =
            ConstrainedDelaunayTriangulation::<Point2<f64>>::try_bulk_load_cdt(pts, edges, |_| conflict = true).ok()?;
        if conflict || cdt.num_vertices() != k || cdt.num_constraints() != k {
            return None;
        }
        let mut out = vec![];
        for f in cdt.inner_faces() {
            let vs = f.vertices().map(|v| v.fix().index());
            let c = [0, 1].map(|d| vs.iter().map(|&i| poly[i][d]).sum::<f64>() / 3.0);
            if inside(poly, c) {
                out.push(vs);
            }
        }
        Some(out)
    })
    .ok()??;
    if result.len() != k - 2 {
        return None;
    }
    let scale = area2.abs();
    let mut tris = Vec::with_capacity(result.len());
    for mut t in result {
        let mut o = orient2(poly[t[0]], poly[t[1]], poly[t[2]]);
        if o * sign < 0.0 {
            t.swap(1, 2);
            o = -o;
        }
        if o * sign <= 1e-12 * scale {
            return None;
        }
        tris.push(t);
    }
    Some(tris)
}
