//! The modified Schroeder removal criteria (thesis §5.3.1, Fig. 5.12).

use super::topology::{DynMesh, Ring};

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(u: [f64; 3], v: [f64; 3]) -> [f64; 3] {
    [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
}

fn dot(u: [f64; 3], v: [f64; 3]) -> f64 {
    u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
}

fn norm(u: [f64; 3]) -> f64 {
    dot(u, u).sqrt()
}

/// Angle between two vectors in [0, π]; `None` if either is zero.
pub(super) fn angle_between(u: [f64; 3], v: [f64; 3]) -> Option<f64> {
    let (a, b) = (norm(u), norm(v));
    if a == 0.0 || b == 0.0 {
        return None;
    }
    Some((dot(u, v) / (a * b)).clamp(-1.0, 1.0).acos())
}

/// Unit normal of triangle `t` (positions `pos`), `None` when degenerate.
pub(super) fn unit_normal(pos: &[[f64; 3]], t: [u32; 3]) -> Option<[f64; 3]> {
    let [a, b, c] = t.map(|i| pos[i as usize]);
    let n = cross(sub(b, a), sub(c, a));
    let l = norm(n);
    (l > 0.0).then(|| [n[0] / l, n[1] / l, n[2] / l])
}

/// $n_v$: the normalised area-weighted mean of the star's triangle normals.
pub(super) fn star_normal(mesh: &DynMesh, pos: &[[f64; 3]], v: u32) -> Option<[f64; 3]> {
    let mut sum = [0.0; 3];
    for &t in &mesh.vtris[v as usize] {
        let [a, b, c] = mesh.tris[t as usize].map(|i| pos[i as usize]);
        let n = cross(sub(b, a), sub(c, a));
        (0..3).for_each(|k| sum[k] += n[k]);
    }
    let l = norm(sum);
    (l > 0.0).then(|| [sum[0] / l, sum[1] / l, sum[2] / l])
}

/// Whether every triangle of `tris` is within `theta` of the direction `n` (unit).
pub(super) fn within_angle(pos: &[[f64; 3]], tris: &[[u32; 3]], n: [f64; 3], theta: f64) -> bool {
    let min_cos = theta.cos();
    tris.iter().all(|&t| unit_normal(pos, t).is_some_and(|m| dot(m, n) >= min_cos))
}

/// $d_b(v) = \arccos\min_f n_v\cdot n_f$ with $n_v$ the area-weighted mean of the star's unit
/// triangle normals $n_f$; `None` if a star triangle is degenerate.
pub(super) fn normal_deviation_rad(mesh: &DynMesh, pos: &[[f64; 3]], v: u32) -> Option<f64> {
    let mut normals = vec![];
    let mut sum = [0.0; 3];
    for &t in &mesh.vtris[v as usize] {
        let [a, b, c] = mesh.tris[t as usize].map(|i| pos[i as usize]);
        let n = cross(sub(b, a), sub(c, a));
        let l = norm(n);
        if l == 0.0 {
            return None;
        }
        for k in 0..3 {
            sum[k] += n[k];
        }
        normals.push([n[0] / l, n[1] / l, n[2] / l]);
    }
    let l = norm(sum);
    if l == 0.0 {
        return None;
    }
    let nv = [sum[0] / l, sum[1] / l, sum[2] / l];
    let min_dot = normals.iter().map(|n| dot(nv, *n)).fold(1.0f64, f64::min);
    Some(min_dot.clamp(-1.0, 1.0).acos())
}

/// $d_a(v)$ = angle between $x_v - x_{prev}$ and $x_{next} - x_v$ along the boundary.
pub(super) fn boundary_deviation_rad(pos: &[[f64; 3]], v: u32, ring: &Ring) -> Option<f64> {
    let next = pos[ring.verts[0] as usize];
    let prev = pos[*ring.verts.last()? as usize];
    let x = pos[v as usize];
    angle_between(sub(x, prev), sub(next, x))
}
