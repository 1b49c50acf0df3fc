//! The N9* interpolant of a vector field on one chart triangle.

use super::super::barycentric::ParamTriangle;
use super::super::jet::Jet2;
use super::super::triangle_shape::N9Star;
use crate::{Error, Result};
use std::f64::consts::{PI, TAU};

/// Chart offset φ_a − φ_b wrapped to (−π, π].
pub(super) fn wrap_dphi(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    if d > PI {
        d - TAU
    } else {
        d
    }
}

/// Value and chart derivatives of a vector field at the mesh vertices (the N9* DOFs).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct NodalField {
    pub value: Vec<[f64; 3]>,
    pub d_phi: Vec<[f64; 3]>,
    pub d_z: Vec<[f64; 3]>,
}

/// The N9* interpolant on one mesh triangle, in a local vertex order that is CCW in the chart.
#[derive(Clone, Debug)]
pub(super) struct TriangleInterpolant {
    star: N9Star,
    /// Mesh vertex of local vertex `k`.
    pub local: [usize; 3],
    /// Whether the local order swaps mesh vertices 1 and 2 (the chart triangle was clockwise).
    pub swapped: bool,
    /// Whether φ had to be unwrapped across the seam.
    pub unwrapped: bool,
    /// The interpolation chart is `(phi_scale · φ, z)` (see [`phi_scale_mm_per_rad`]).
    pub phi_scale: f64,
}

impl TriangleInterpolant {
    /// Builds the interpolant of triangle `t` in the chart `(phi_scale · φ, z)`.
    pub fn new(t: usize, tri: [u32; 3], chart: &[[f64; 2]], phi_scale: f64) -> Result<Self> {
        let c0 = chart[tri[0] as usize];
        let mut unwrapped = false;
        let uv: [[f64; 2]; 3] = tri.map(|i| {
            let c = chart[i as usize];
            let phi = c0[0] + wrap_dphi(c[0], c0[0]);
            unwrapped |= (phi - c[0]).abs() > PI;
            [phi_scale * phi, c[1]]
        });
        let twice_area = (uv[1][0] - uv[0][0]) * (uv[2][1] - uv[0][1]) - (uv[2][0] - uv[0][0]) * (uv[1][1] - uv[0][1]);
        let swapped = twice_area < 0.0;
        let order = if swapped { [0, 2, 1] } else { [0, 1, 2] };
        let pt = ParamTriangle::new(order.map(|k| uv[k])).map_err(|e| {
            Error::invalid(format!(
                "triangle {t} {tri:?} has no usable (φ, z) chart triangle ({e}); remove zero-area chart triangles \
                 (e.g. decimate with a chart-flip check) before C¹ subsampling"
            ))
        })?;
        Ok(Self { star: N9Star::new(pt), local: order.map(|k| tri[k] as usize), swapped, unwrapped, phi_scale })
    }

    /// The chart point (φ unwrapped, z) of local barycentric coordinates.
    pub fn chart_point(&self, rst: [f64; 3]) -> [f64; 2] {
        let [u, z] = self.star.triangle.point(rst);
        [u / self.phi_scale, z]
    }

    /// `(x, ∂x/∂φ, ∂x/∂z)` of `field` at local barycentric coordinates `rst`.
    #[cfg(test)]
    pub fn eval(&self, field: &NodalField, rst: [f64; 3]) -> [[f64; 3]; 3] {
        super::combine(&self.star.eval(rst).map(|j| [j.v, j.du, j.dv]), self.local, self.phi_scale, field)
    }

    /// The nine N9* jets at local barycentric coordinates `rst`.
    pub fn jets(&self, rst: [f64; 3]) -> [Jet2; 9] {
        self.star.eval(rst)
    }
}

/// Scale of φ in the interpolation chart `(s·φ, z)`: the median over vertices of
/// `|∂x/∂φ| / |∂x/∂z|` (≈ the cylinder radius), 1 where no vertex gives a ratio.
///
/// N9* is not affine-invariant: in the raw chart (rad against mm) a face triangle with equal
/// physical sides is a needle of aspect ≈ r ≈ 50–100, and there a jitter of 0.1 % of a cell
/// triples the interpolation error, 1 % makes it 15× (measured on a bumpy cylinder).
/// Scaling φ keeps the surface C¹ and quadratic reproduction exact (both are invariant under a linear change of chart) and makes the chart triangles close to the
/// physical ones.
pub fn phi_scale_mm_per_rad(d_phi: &[[f64; 3]], d_z: &[[f64; 3]]) -> f64 {
    let mut r: Vec<f64> =
        d_phi.iter().zip(d_z).map(|(p, z)| norm(*p) / norm(*z)).filter(|x| x.is_finite() && *x > 0.0).collect();
    if r.is_empty() {
        return 1.0;
    }
    let mid = r.len() / 2;
    *r.select_nth_unstable_by(mid, f64::total_cmp).1
}

pub(super) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

pub(super) fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}
