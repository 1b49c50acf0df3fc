//! Point-to-mesh distances with a uniform-grid acceleration, and mesh-to-mesh distance statistics.

use super::measure::{dot, sub};
use crate::error::{Error, Result};
use crate::TriMesh;

/// Closest point to `p` on triangle (a, b, c) (Ericson, "Real-Time Collision Detection", §5.1.5).
pub fn closest_point_on_triangle(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let lerp = |o: [f64; 3], d: [f64; 3], t: f64| [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return lerp(a, ab, d1 / (d1 - d3));
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return lerp(a, ac, d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return lerp(b, sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = va + vb + vc;
    if denom == 0.0 {
        // Degenerate (collinear) triangle: best of the three edges' closest points.
        let mut best = a;
        let mut bd = f64::INFINITY;
        for (o, e) in [(a, b), (b, c), (c, a)] {
            let d = sub(e, o);
            let l2 = dot(d, d);
            let t = if l2 > 0.0 { (dot(sub(p, o), d) / l2).clamp(0.0, 1.0) } else { 0.0 };
            let q = lerp(o, d, t);
            let dq = dot(sub(p, q), sub(p, q));
            if dq < bd {
                bd = dq;
                best = q;
            }
        }
        return best;
    }
    let v = vb / denom;
    let w = vc / denom;
    [a[0] + ab[0] * v + ac[0] * w, a[1] + ab[1] * v + ac[1] * w, a[2] + ab[2] * v + ac[2] * w]
}

/// A uniform grid over a mesh's triangles for closest-point queries.
#[derive(Clone, Debug)]
pub struct TriangleGrid<'a> {
    mesh: &'a TriMesh,
    lo: [f64; 3],
    cell_mm: [f64; 3],
    n: [usize; 3],
    /// CSR: triangles of cell `c` are `tris[start[c]..start[c + 1]]`.
    start: Vec<usize>,
    tris: Vec<u32>,
}

impl<'a> TriangleGrid<'a> {
    /// Builds the grid (about two triangles per cell); fails on an empty or invalid mesh.
    pub fn new(mesh: &'a TriMesh) -> Result<Self> {
        mesh.sanity_check().map_err(Error::invalid)?;
        let Some((lo, hi)) = mesh.bounds().filter(|_| mesh.n_triangles() > 0) else {
            return Err(Error::invalid("distance queries need a mesh with at least one triangle"));
        };
        let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let maxe = ext.iter().cloned().fold(0.0, f64::max).max(1e-9);
        // Cell edge h so that the box holds about n_tri / 2 cells (capped at 128 per axis).
        let vol: f64 = ext.iter().map(|e| e.max(maxe * 1e-3)).product();
        let h = (vol / (mesh.n_triangles() as f64 / 2.0).max(1.0)).cbrt();
        let mut n = [1usize; 3];
        let mut cell_mm = [1.0; 3];
        for k in 0..3 {
            n[k] = ((ext[k] / h).ceil() as usize).clamp(1, 128);
            cell_mm[k] = (ext[k] / n[k] as f64).max(maxe * 1e-6);
        }
        let cell_range = |t: &[u32; 3]| {
            let mut r = [[0usize; 2]; 3];
            for (k, rk) in r.iter_mut().enumerate() {
                let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
                for &v in t {
                    let x = mesh.positions[v as usize][k];
                    a = a.min(x);
                    b = b.max(x);
                }
                let f = |x: f64| (((x - lo[k]) / cell_mm[k]).floor().max(0.0) as usize).min(n[k] - 1);
                *rk = [f(a), f(b)];
            }
            r
        };
        let ncell = n[0] * n[1] * n[2];
        let mut count = vec![0usize; ncell + 1];
        for pass in 0..2 {
            let mut tris = vec![0u32; if pass == 1 { count[ncell] } else { 0 }];
            let mut fill = count.clone();
            for (ti, t) in mesh.triangles.iter().enumerate() {
                let r = cell_range(t);
                for z in r[2][0]..=r[2][1] {
                    for y in r[1][0]..=r[1][1] {
                        for x in r[0][0]..=r[0][1] {
                            let c = x + n[0] * (y + n[1] * z);
                            if pass == 0 {
                                count[c + 1] += 1;
                            } else {
                                tris[fill[c]] = ti as u32;
                                fill[c] += 1;
                            }
                        }
                    }
                }
            }
            if pass == 0 {
                for c in 0..ncell {
                    count[c + 1] += count[c];
                }
            } else {
                return Ok(Self { mesh, lo, cell_mm, n, start: count, tris });
            }
        }
        unreachable!("the loop returns in its second pass")
    }

    /// Closest point on the mesh to `p`: (distance in mm, triangle index, point).
    pub fn closest_point(&self, p: [f64; 3]) -> (f64, usize, [f64; 3]) {
        let mut c = [0isize; 3];
        for k in 0..3 {
            c[k] = (((p[k] - self.lo[k]) / self.cell_mm[k]).floor() as isize).clamp(0, self.n[k] as isize - 1);
        }
        let mut best = (f64::INFINITY, usize::MAX, p);
        let max_r = *self.n.iter().max().unwrap_or(&1) as isize;
        for r in 0..=max_r {
            let lo = [c[0] - r, c[1] - r, c[2] - r];
            let hi = [c[0] + r, c[1] + r, c[2] + r];
            for z in lo[2].max(0)..=hi[2].min(self.n[2] as isize - 1) {
                for y in lo[1].max(0)..=hi[1].min(self.n[1] as isize - 1) {
                    for x in lo[0].max(0)..=hi[0].min(self.n[0] as isize - 1) {
                        let shell = (x - c[0]).abs().max((y - c[1]).abs()).max((z - c[2]).abs());
                        if shell != r {
                            continue;
                        }
                        let cell = x as usize + self.n[0] * (y as usize + self.n[1] * z as usize);
                        for &ti in &self.tris[self.start[cell]..self.start[cell + 1]] {
                            let [a, b, cc] = self.mesh.triangles[ti as usize].map(|i| self.mesh.positions[i as usize]);
                            let q = closest_point_on_triangle(p, a, b, cc);
                            let d = dot(sub(p, q), sub(p, q)).sqrt();
                            if d < best.0 {
                                best = (d, ti as usize, q);
                            }
                        }
                    }
                }
            }
            // Lower bound on the distance to any cell outside the visited box.
            let mut bound = f64::INFINITY;
            for k in 0..3 {
                if lo[k] > 0 {
                    bound = bound.min(p[k] - (self.lo[k] + lo[k] as f64 * self.cell_mm[k]));
                }
                if hi[k] < self.n[k] as isize - 1 {
                    bound = bound.min(self.lo[k] + (hi[k] + 1) as f64 * self.cell_mm[k] - p[k]);
                }
            }
            if best.0 <= bound {
                break;
            }
        }
        best
    }
}

/// One-sided distance statistics from the vertices of one mesh to the surface of another.
#[derive(Clone, Debug, PartialEq)]
pub struct DistanceStats {
    /// Distance of each `from` vertex to the `to` surface, in mm.
    pub distances_mm: Vec<f64>,
    /// Largest distance (one-sided Hausdorff, vertex-sampled), mm.
    pub max_mm: f64,
    /// Mean distance, mm.
    pub mean_mm: f64,
    /// Root-mean-square distance, mm.
    pub rms_mm: f64,
}

/// Distances from every vertex of `from` to the closest point on the triangles of `to`.
pub fn mesh_distance(from: &TriMesh, to: &TriMesh) -> Result<DistanceStats> {
    use rayon::prelude::*;
    from.sanity_check().map_err(Error::invalid)?;
    if from.n_vertices() == 0 {
        return Err(Error::invalid("mesh_distance: the 'from' mesh has no vertices"));
    }
    let grid = TriangleGrid::new(to)?;
    let d: Vec<f64> = from.positions.par_iter().map(|&p| grid.closest_point(p).0).collect();
    let n = d.len() as f64;
    Ok(DistanceStats {
        max_mm: d.iter().cloned().fold(0.0, f64::max),
        mean_mm: d.iter().sum::<f64>() / n,
        rms_mm: (d.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
        distances_mm: d,
    })
}

/// Symmetric vertex-sampled Hausdorff distance max(d(a→b), d(b→a)) in mm.
pub fn hausdorff_distance(a: &TriMesh, b: &TriMesh) -> Result<f64> {
    Ok(mesh_distance(a, b)?.max_mm.max(mesh_distance(b, a)?.max_mm))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn closest_point_regions_are_right() {
        let (a, b, c) = ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let close = |p: [f64; 3], q: [f64; 3]| (0..3).all(|k| (p[k] - q[k]).abs() < 1e-12);
        assert!(close(closest_point_on_triangle([0.2, 0.2, 5.0], a, b, c), [0.2, 0.2, 0.0]));
        assert_eq!(closest_point_on_triangle([-1.0, -1.0, 0.0], a, b, c), a);
        assert!(close(closest_point_on_triangle([0.5, -2.0, 1.0], a, b, c), [0.5, 0.0, 0.0]));
        let q = closest_point_on_triangle([1.0, 1.0, 0.0], a, b, c);
        assert!((q[0] - 0.5).abs() < 1e-12 && (q[1] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn grid_query_matches_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let pos: Vec<[f64; 3]> = (0..300)
            .map(|_| [rng.random_range(0.0..10.0), rng.random_range(0.0..5.0), rng.random_range(0.0..1.0)])
            .collect();
        let tri: Vec<[u32; 3]> = (0..100).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
        let m = TriMesh::new(pos, tri);
        let g = TriangleGrid::new(&m).unwrap();
        for _ in 0..200 {
            let p = [rng.random_range(-5.0..15.0), rng.random_range(-5.0..10.0), rng.random_range(-3.0..4.0)];
            let brute = m
                .triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| m.positions[i as usize]);
                    let q = closest_point_on_triangle(p, a, b, c);
                    dot(sub(p, q), sub(p, q)).sqrt()
                })
                .fold(f64::INFINITY, f64::min);
            assert!((g.closest_point(p).0 - brute).abs() < 1e-12);
        }
    }

    #[test]
    fn shifted_plane_distance_is_the_shift() {
        let a = TriMesh::new(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]],
            vec![[0, 1, 3], [0, 3, 2]],
        );
        let mut b = a.clone();
        b.positions.iter_mut().for_each(|p| p[2] += 0.25);
        let s = mesh_distance(&a, &b).unwrap();
        assert!((s.max_mm - 0.25).abs() < 1e-12 && (s.rms_mm - 0.25).abs() < 1e-12);
        assert!((hausdorff_distance(&a, &b).unwrap() - 0.25).abs() < 1e-12);
    }
}
