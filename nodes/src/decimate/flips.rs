//! Lawson edge flips towards the Delaunay triangulation of the chart (ρ̄φ, z).
//!
//! The thesis re-triangulates the whole remaining vertex set by Delaunay in the chart after
//! each pass; flipping every interior edge that violates the empty-circumcircle condition until
//! none does reaches that triangulation (constrained by the mesh boundary, whose edges are never
//! flipped) while staying manifold and orientation-preserving.

use super::retriangulate::{local_chart, orient2};
use super::topology::DynMesh;

/// > 0 when `d` lies inside the circle through `a, b, c` (counter-clockwise).
fn in_circle(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> f64 {
    let (adx, ady) = (a[0] - d[0], a[1] - d[1]);
    let (bdx, bdy) = (b[0] - d[0], b[1] - d[1]);
    let (cdx, cdy) = (c[0] - d[0], c[1] - d[1]);
    let (ad, bd, cd) = (adx * adx + ady * ady, bdx * bdx + bdy * bdy, cdx * cdx + cdy * cdy);
    adx * (bdy * cd - bd * cdy) - ady * (bdx * cd - bd * cdx) + ad * (bdx * cdy - bdy * cdx)
}

/// Alive triangles having the edge {a, b}.
fn edge_triangles(dm: &DynMesh, a: u32, b: u32) -> Vec<usize> {
    dm.vtris[a as usize].iter().map(|&t| t as usize).filter(|&t| dm.tris[t].contains(&b)).collect()
}

/// Lawson flips starting from the `seeds` edges (those of freshly re-triangulated holes) and
/// propagating to the outer edges of each flipped quad; returns the number of flips. `sign` is
/// the mesh's winding in the chart (+1 counter-clockwise). Edges with one triangle (boundary)
/// are never flipped.
pub(super) fn delaunay_flips(
    dm: &mut DynMesh,
    chart: &[[f64; 2]],
    phi_scale: f64,
    sign: f64,
    seeds: Vec<(u32, u32)>,
) -> usize {
    let mut stack = seeds;
    let budget = 100 * stack.len() + 100;
    let mut flips = 0;
    while let Some((x, y)) = stack.pop() {
        if flips >= budget {
            break;
        }
        let ts = edge_triangles(dm, x, y);
        if ts.len() != 2 {
            continue;
        }
        let (t1, t2) = (ts[0], ts[1]);
        let (tri1, tri2) = (dm.tris[t1], dm.tris[t2]);
        // Orient so tri1 = (a, b, c) with edge a → b, tri2 = (b, a, d).
        let Some(p) = (0..3).find(|&k| {
            let (u, v) = (tri1[k], tri1[(k + 1) % 3]);
            (u == x && v == y) || (u == y && v == x)
        }) else {
            continue;
        };
        let (a, b, c) = (tri1[p], tri1[(p + 1) % 3], tri1[(p + 2) % 3]);
        let Some(d) = tri2.iter().copied().find(|&v| v != a && v != b) else {
            continue;
        };
        let q = local_chart(chart, phi_scale, a, &[a, b, c, d]);
        // Work in counter-clockwise terms regardless of the mesh's winding.
        let f = |u: [f64; 2]| [u[0], sign * u[1]];
        let (pa, pb, pc, pd) = (f(q[0]), f(q[1]), f(q[2]), f(q[3]));
        if in_circle(pa, pb, pc, pd) <= 1e-12 * in_circle_scale(pa, pb, pc, pd) {
            continue;
        }
        // New triangles (c, a, d) and (d, b, c) must both be proper (convex quad).
        let scale = (0..2).map(|k| (pa[k] - pb[k]).abs()).fold(0.0, f64::max).powi(2);
        if orient2(pc, pa, pd) <= 1e-12 * scale || orient2(pd, pb, pc) <= 1e-12 * scale {
            continue;
        }
        if dm.has_edge(c, d) {
            continue;
        }
        dm.flip(t1, t2, [c, a, d], [d, b, c]);
        flips += 1;
        stack.extend([(a, c), (c, b), (b, d), (d, a)]);
    }
    flips
}

/// Size⁴ of the quad, so the in-circle tolerance is scale-free.
fn in_circle_scale(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> f64 {
    let l = [a, b, c].iter().flat_map(|p| [(p[0] - d[0]).abs(), (p[1] - d[1]).abs()]).fold(0.0, f64::max).max(1e-300);
    l.powi(4)
}
