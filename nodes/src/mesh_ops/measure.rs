//! Mesh measures: area, enclosed volume, triangle angles, chart flips.

use crate::TriMesh;

#[inline]
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub(crate) fn cross(u: [f64; 3], v: [f64; 3]) -> [f64; 3] {
    [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
}
#[inline]
pub(crate) fn dot(u: [f64; 3], v: [f64; 3]) -> f64 {
    u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
}
#[inline]
pub(crate) fn norm(u: [f64; 3]) -> f64 {
    dot(u, u).sqrt()
}

fn corners(mesh: &TriMesh, t: &[u32; 3]) -> [[f64; 3]; 3] {
    t.map(|i| mesh.positions[i as usize])
}

/// Total surface area in mm².
pub fn surface_area(mesh: &TriMesh) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = corners(mesh, t);
            0.5 * norm(cross(sub(b, a), sub(c, a)))
        })
        .sum()
}

/// Enclosed volume in mm³ by the divergence theorem, V = Σ a·(b×c)/6; positive for a closed,
/// outward-oriented (counter-clockwise from outside) mesh. Meaningless for open meshes.
pub fn signed_volume(mesh: &TriMesh) -> f64 {
    // Relative to the bounding-box centre to limit cancellation far from the origin.
    let Some((lo, hi)) = mesh.bounds() else {
        return 0.0;
    };
    let o = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])];
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = corners(mesh, t).map(|p| sub(p, o));
            dot(a, cross(b, c)) / 6.0
        })
        .sum()
}

/// Smallest interior angle (degrees) of each triangle; 0 for degenerate triangles.
pub fn triangle_min_angles_deg(mesh: &TriMesh) -> Vec<f64> {
    mesh.triangles
        .iter()
        .map(|t| {
            let p = corners(mesh, t);
            let mut best = 180.0f64;
            for k in 0..3 {
                let u = sub(p[(k + 1) % 3], p[k]);
                let v = sub(p[(k + 2) % 3], p[k]);
                let (nu, nv) = (norm(u), norm(v));
                if nu == 0.0 || nv == 0.0 {
                    return 0.0;
                }
                let ang = norm(cross(u, v)).atan2(dot(u, v)).to_degrees();
                best = best.min(ang);
            }
            best
        })
        .collect()
}

/// Histogram of triangle minimum angles over [0°, 60°] in `n_bins` equal bins (the maximum of
/// the minimum angle is 60°, reached by equilateral triangles; 60° itself goes in the last bin).
///
/// # Panics
/// If `n_bins == 0`.
#[track_caller]
pub fn min_angle_histogram(mesh: &TriMesh, n_bins: usize) -> Vec<usize> {
    assert!(n_bins > 0, "min_angle_histogram needs at least one bin");
    let mut h = vec![0usize; n_bins];
    for a in triangle_min_angles_deg(mesh) {
        let b = ((a / 60.0 * n_bins as f64) as usize).min(n_bins - 1);
        h[b] += 1;
    }
    h
}

/// Indices of triangles whose signed area in the 2D chart `coords` (one (u, v) per vertex) is
/// ≤ `min_area` (use 0 to find flipped and degenerate triangles); the mesh convention is
/// counter-clockwise in the chart.
///
/// # Panics
/// If `coords.len() != mesh.n_vertices()`.
#[track_caller]
pub fn chart_flipped_triangles(mesh: &TriMesh, coords: &[[f64; 2]], min_area: f64) -> Vec<usize> {
    assert_eq!(coords.len(), mesh.n_vertices(), "one chart coordinate per vertex");
    mesh.triangles
        .iter()
        .enumerate()
        .filter(|(_, t)| {
            let [a, b, c] = t.map(|i| coords[i as usize]);
            let area2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            0.5 * area2 <= min_area
        })
        .map(|(i, _)| i)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> TriMesh {
        // Unit cube [0,2]^3, outward CCW.
        let p: Vec<[f64; 3]> =
            (0..8).map(|i| [2.0 * (i & 1) as f64, 2.0 * ((i >> 1) & 1) as f64, 2.0 * ((i >> 2) & 1) as f64]).collect();
        let quads = [
            [0, 2, 3, 1], // z = 0, normal −z
            [4, 5, 7, 6], // z = 2
            [0, 1, 5, 4], // y = 0
            [2, 6, 7, 3], // y = 2
            [0, 4, 6, 2], // x = 0
            [1, 3, 7, 5], // x = 2
        ];
        let mut t = vec![];
        for q in quads {
            t.push([q[0], q[1], q[2]]);
            t.push([q[0], q[2], q[3]]);
        }
        TriMesh::new(p, t)
    }

    #[test]
    fn cube_area_volume_and_angles_are_exact() {
        let m = cube();
        assert!((surface_area(&m) - 24.0).abs() < 1e-12);
        assert!((signed_volume(&m) - 8.0).abs() < 1e-12);
        let r = super::super::edge_manifold_report(&m);
        assert!(r.is_watertight() && r.euler_characteristic == 2, "{r:?}");
        for a in triangle_min_angles_deg(&m) {
            assert!((a - 45.0).abs() < 1e-9);
        }
        assert_eq!(min_angle_histogram(&m, 4), vec![0, 0, 0, 12]);
    }

    #[test]
    fn chart_flip_is_found() {
        let m = TriMesh::new(vec![[0.0; 3]; 4], vec![[0, 1, 2], [0, 2, 3]]);
        let uv = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [2.0, 0.0]];
        assert_eq!(chart_flipped_triangles(&m, &uv, 0.0), vec![1]);
    }
}
