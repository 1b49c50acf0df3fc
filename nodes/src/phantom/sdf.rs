//! Signed-distance-like implicit primitives (mm; negative inside).
//!
//! Most functions are exact Euclidean distances (capsule, round cone, box, polygon); the
//! ellipsoid and superellipsoid are first-order approximations that are exact on the surface
//! and close to the true distance within a few mm of it, which is all the tissue layering needs.
//! Formulas follow Quílez, "distance functions" (iquilezles.org/articles/distfunctions).

/// A 3-vector in mm.
pub(crate) type V3 = [f64; 3];

/// A large value returned for culled primitives ("far outside").
pub(crate) const FAR: f64 = 1.0e3;

#[inline]
pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub(crate) fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline]
pub(crate) fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
#[inline]
pub(crate) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub(crate) fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
/// `a` scaled to unit length; `a` must be non-zero (callers pass constant directions).
#[inline]
pub(crate) fn unit(a: V3) -> V3 {
    let n = norm(a);
    debug_assert!(n > 0.0, "unit() of a zero vector");
    scale(a, 1.0 / n)
}

/// Linear interpolation `a + t (b − a)`.
#[inline]
pub(crate) fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + (b - a) * t
}

/// Smooth step from 0 at `e0` to 1 at `e1` (either order), C¹.
#[inline]
pub(crate) fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Polynomial smooth minimum with blend radius `k` mm (exact `min` when |a − b| ≥ k).
#[inline]
pub(crate) fn smin(a: f64, b: f64, k: f64) -> f64 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// Ellipsoid with semi-axes `r` centred at `c` (approximate distance, exact on the surface).
#[inline]
pub(crate) fn ellipsoid(p: V3, c: V3, r: V3) -> f64 {
    let q = sub(p, c);
    let k0 = norm([q[0] / r[0], q[1] / r[1], q[2] / r[2]]);
    let k1 = norm([q[0] / (r[0] * r[0]), q[1] / (r[1] * r[1]), q[2] / (r[2] * r[2])]);
    if k1 < 1e-12 {
        // At the centre: the distance is the smallest semi-axis.
        return -r[0].min(r[1]).min(r[2]);
    }
    k0 * (k0 - 1.0) / k1
}

/// Superellipsoid `(|x|/a)^e + (|y|/b)^e + (|z|/c)^e = 1` (exponent `e` ≥ 2 flattens the faces).
///
/// The value is `(F^{1/e} − 1) · min(r)`, a distance estimate that is exact on the surface and
/// within ~20 % a few mm away, which is what tissue-layer thickness needs.
#[inline]
pub(crate) fn superellipsoid(p: V3, c: V3, r: V3, e: f64) -> f64 {
    let q = sub(p, c);
    let f = (q[0].abs() / r[0]).powf(e) + (q[1].abs() / r[1]).powf(e) + (q[2].abs() / r[2]).powf(e);
    (f.powf(1.0 / e) - 1.0) * r[0].min(r[1]).min(r[2])
}

/// Sphere of radius `r` at `c`.
#[inline]
pub(crate) fn sphere(p: V3, c: V3, r: f64) -> f64 {
    norm(sub(p, c)) - r
}

/// Capsule (segment `a`–`b`, radius `r`).
#[inline]
pub(crate) fn capsule(p: V3, a: V3, b: V3, r: f64) -> f64 {
    let pa = sub(p, a);
    let ba = sub(b, a);
    let h = (dot(pa, ba) / dot(ba, ba)).clamp(0.0, 1.0);
    norm(sub(pa, scale(ba, h))) - r
}

/// Round cone: sphere of radius `ra` at `a` swept to radius `rb` at `b` (exact distance).
#[inline]
pub(crate) fn round_cone(p: V3, a: V3, b: V3, ra: f64, rb: f64) -> f64 {
    let ba = sub(b, a);
    let l2 = dot(ba, ba);
    let rr = ra - rb;
    let a2 = l2 - rr * rr;
    let il2 = 1.0 / l2;
    let pa = sub(p, a);
    let y = dot(pa, ba);
    let z = y - l2;
    let xv = sub(scale(pa, l2), scale(ba, y));
    let x2 = dot(xv, xv);
    let y2 = y * y * l2;
    let z2 = z * z * l2;
    let k = rr.signum() * rr * rr * x2;
    if z.signum() * a2 * z2 > k {
        return (x2 + z2).sqrt() * il2 - rb;
    }
    if y.signum() * a2 * y2 < k {
        return (x2 + y2).sqrt() * il2 - ra;
    }
    ((x2 * a2 * il2).sqrt() + y * rr) * il2 - ra
}

/// Axis-aligned box with half extents `h` and edge rounding `r` (exact distance).
#[inline]
pub(crate) fn round_box(p: V3, c: V3, h: V3, r: f64) -> f64 {
    let q = sub(p, c);
    let d = [q[0].abs() - h[0] + r, q[1].abs() - h[1] + r, q[2].abs() - h[2] + r];
    let outside = norm([d[0].max(0.0), d[1].max(0.0), d[2].max(0.0)]);
    outside + d[0].max(d[1]).max(d[2]).min(0.0) - r
}

/// 2-D rounded rectangle centred at the origin, half extents `hx`, `hy`, rounding `r`.
#[inline]
pub(crate) fn round_rect(px: f64, py: f64, hx: f64, hy: f64, r: f64) -> f64 {
    let r = r.min(hx).min(hy);
    let dx = px.abs() - hx + r;
    let dy = py.abs() - hy + r;
    (dx.max(0.0).hypot(dy.max(0.0))) + dx.max(dy).min(0.0) - r
}

/// 2-D signed distance to a closed polygon (vertices in order, either winding).
pub(crate) fn polygon(p: [f64; 2], v: &[[f64; 2]]) -> f64 {
    let n = v.len();
    let dd = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
    let mut d = dd(p, v[0]);
    let mut s = 1.0;
    let mut j = n - 1;
    for i in 0..n {
        let e = [v[j][0] - v[i][0], v[j][1] - v[i][1]];
        let w = [p[0] - v[i][0], p[1] - v[i][1]];
        let t = ((w[0] * e[0] + w[1] * e[1]) / (e[0] * e[0] + e[1] * e[1])).clamp(0.0, 1.0);
        let b = [w[0] - e[0] * t, w[1] - e[1] * t];
        d = d.min(b[0] * b[0] + b[1] * b[1]);
        let c1 = p[1] >= v[i][1];
        let c2 = p[1] < v[j][1];
        let c3 = e[0] * w[1] > e[1] * w[0];
        if (c1 && c2 && c3) || (!c1 && !c2 && !c3) {
            s = -s;
        }
        j = i;
    }
    s * d.sqrt()
}

/// Extrudes a 2-D distance `d2` over a slab of half thickness `h` (distance `dz` from its mid-plane).
#[inline]
pub(crate) fn extrude(d2: f64, dz: f64, h: f64) -> f64 {
    let wx = d2;
    let wy = dz.abs() - h;
    wx.max(wy).min(0.0) + wx.max(0.0).hypot(wy.max(0.0))
}

/// A planar polyline in (x, y) with cumulative arc length, for sweeping cross-sections.
#[derive(Clone, Debug)]
pub(crate) struct Polyline2 {
    pts: Vec<[f64; 2]>,
    cum: Vec<f64>,
    bbox: ([f64; 2], [f64; 2]),
    /// Arc length of the midline point (arc lengths are reported relative to it).
    arc0: f64,
}

/// Closest-point query result on a [`Polyline2`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct CurveHit {
    /// Distance in the plane (mm).
    pub dist: f64,
    /// Arc length at the closest point (mm from the first vertex).
    pub arc: f64,
    /// Signed offset along the left normal of the tangent (mm).
    pub side: f64,
}

impl Polyline2 {
    /// Catmull–Rom spline through `ctrl`, sampled `per_seg` points per control interval.
    ///
    /// The first control point must lie on the midline x = 0: its neighbour is mirrored so the
    /// curve crosses the midline perpendicularly, and the sampled curve starts one sample
    /// before it (at x < 0), so that points with x ≥ 0 always project onto the curve's interior.
    pub fn catmull_rom(ctrl: &[[f64; 2]], per_seg: usize) -> Self {
        let n = ctrl.len();
        let mut pts = Vec::with_capacity(n * per_seg + 2);
        let mirror = [-ctrl[1][0], ctrl[1][1]];
        for i in 0..n - 1 {
            let p0 = if i == 0 { mirror } else { ctrl[i - 1] };
            let p1 = ctrl[i];
            let p2 = ctrl[i + 1];
            let p3 = ctrl[(i + 2).min(n - 1)];
            for s in 0..per_seg {
                let t = s as f64 / per_seg as f64;
                let t2 = t * t;
                let t3 = t2 * t;
                let f = |a: f64, b: f64, c: f64, d: f64| {
                    0.5 * (2.0 * b
                        + (-a + c) * t
                        + (2.0 * a - 5.0 * b + 4.0 * c - d) * t2
                        + (-a + 3.0 * b - 3.0 * c + d) * t3)
                };
                pts.push([f(p0[0], p1[0], p2[0], p3[0]), f(p0[1], p1[1], p2[1], p3[1])]);
            }
        }
        pts.push(ctrl[n - 1]);
        // Prepend the mirror image of the first sample after the midline point.
        let first = [-pts[1][0], pts[1][1]];
        pts.insert(0, first);
        let mut pl = Self::new(pts);
        pl.arc0 = pl.cum[1];
        pl
    }

    /// Polyline through `pts` as given.
    pub fn new(pts: Vec<[f64; 2]>) -> Self {
        let mut cum = vec![0.0; pts.len()];
        for i in 1..pts.len() {
            cum[i] = cum[i - 1] + (pts[i][0] - pts[i - 1][0]).hypot(pts[i][1] - pts[i - 1][1]);
        }
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in &pts {
            for a in 0..2 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        Polyline2 { pts, cum, bbox: (lo, hi), arc0: 0.0 }
    }

    /// Measures arc length from the second vertex (which must lie on the midline x = 0).
    pub fn set_midline_start(&mut self) {
        self.arc0 = self.cum[1];
    }

    /// Point and unit tangent at arc length `s` from the midline point (clamped to the curve).
    pub fn at(&self, s: f64) -> ([f64; 2], [f64; 2]) {
        let s = (s + self.arc0).clamp(0.0, *self.cum.last().unwrap_or(&0.0));
        let mut i = match self.cum.binary_search_by(|c| c.partial_cmp(&s).unwrap_or(std::cmp::Ordering::Less)) {
            Ok(i) => i,
            Err(i) => i.saturating_sub(1),
        };
        i = i.min(self.pts.len() - 2);
        let (a, b) = (self.pts[i], self.pts[i + 1]);
        let l = (self.cum[i + 1] - self.cum[i]).max(1e-12);
        let t = ((s - self.cum[i]) / l).clamp(0.0, 1.0);
        let tan = [(b[0] - a[0]) / l, (b[1] - a[1]) / l];
        ([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t], tan)
    }

    /// Closest point on the curve to `p`, or `None` when `p` is farther than `cull` from its box.
    pub fn closest(&self, p: [f64; 2], cull: f64) -> Option<CurveHit> {
        let (lo, hi) = self.bbox;
        if p[0] < lo[0] - cull || p[0] > hi[0] + cull || p[1] < lo[1] - cull || p[1] > hi[1] + cull {
            return None;
        }
        let mut best = CurveHit { dist: f64::INFINITY, arc: 0.0, side: 0.0 };
        let mut best_d2 = f64::INFINITY;
        for i in 0..self.pts.len() - 1 {
            let (a, b) = (self.pts[i], self.pts[i + 1]);
            let e = [b[0] - a[0], b[1] - a[1]];
            let w = [p[0] - a[0], p[1] - a[1]];
            let l2 = e[0] * e[0] + e[1] * e[1];
            let t = ((w[0] * e[0] + w[1] * e[1]) / l2).clamp(0.0, 1.0);
            let d = [w[0] - e[0] * t, w[1] - e[1] * t];
            let d2 = d[0] * d[0] + d[1] * d[1];
            if d2 < best_d2 {
                best_d2 = d2;
                let l = l2.sqrt();
                best = CurveHit {
                    dist: 0.0,
                    arc: self.cum[i] + t * l - self.arc0,
                    // Left normal of tangent e is (−e_y, e_x).
                    side: (w[0] * -e[1] + w[1] * e[0]) / l,
                };
            }
        }
        best.dist = best_d2.sqrt();
        Some(best)
    }

    /// Signed lateral offset for sweeping: ±distance, with the sign of the left-normal side.
    ///
    /// Beyond the curve's end this is the distance to the end point, which rounds the end cap.
    pub fn signed_offset(hit: &CurveHit) -> f64 {
        if hit.side >= 0.0 {
            hit.dist
        } else {
            -hit.dist
        }
    }
}

/// Piecewise-linear table `(x, y)` with x ascending; clamps outside.
#[inline]
pub(crate) fn table(x: f64, t: &[(f64, f64)]) -> f64 {
    if x <= t[0].0 {
        return t[0].1;
    }
    for w in t.windows(2) {
        if x <= w[1].0 {
            let u = (x - w[0].0) / (w[1].0 - w[0].0);
            return lerp(w[0].1, w[1].1, u);
        }
    }
    t[t.len() - 1].1
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn exact_primitives_match_closed_form_distances() {
        assert_abs_diff_eq!(sphere([3.0, 4.0, 0.0], [0.0; 3], 1.0), 4.0, epsilon = 1e-12);
        assert_abs_diff_eq!(capsule([0.0, 2.0, 5.0], [0.0; 3], [0.0, 0.0, 10.0], 1.0), 1.0, epsilon = 1e-12);
        // Round cone with equal radii is a capsule.
        assert_abs_diff_eq!(round_cone([0.0, 3.0, 5.0], [0.0; 3], [0.0, 0.0, 10.0], 1.0, 1.0), 2.0, epsilon = 1e-9);
        assert_abs_diff_eq!(round_box([3.0, 0.0, 0.0], [0.0; 3], [1.0, 1.0, 1.0], 0.0), 2.0, epsilon = 1e-12);
        let sq = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert_abs_diff_eq!(polygon([1.0, 1.0], &sq), -1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(polygon([4.0, 1.0], &sq), 2.0, epsilon = 1e-12);
    }

    #[test]
    fn approximate_primitives_are_exact_on_their_surface() {
        let r = [30.0, 20.0, 10.0];
        for p in [[30.0, 0.0, 0.0], [0.0, 20.0, 0.0], [0.0, 0.0, -10.0]] {
            assert_abs_diff_eq!(ellipsoid(p, [0.0; 3], r), 0.0, epsilon = 1e-9);
            assert_abs_diff_eq!(superellipsoid(p, [0.0; 3], r, 3.0), 0.0, epsilon = 1e-9);
        }
        // Along a principal axis the ellipsoid estimate equals the true distance.
        assert_abs_diff_eq!(ellipsoid([35.0, 0.0, 0.0], [0.0; 3], r), 5.0, epsilon = 1e-9);
    }

    #[test]
    fn smooth_min_is_exact_away_from_the_blend() {
        assert_eq!(smin(1.0, 5.0, 2.0), 1.0);
        assert!(smin(1.0, 1.0, 2.0) < 1.0);
    }

    #[test]
    fn polyline_closest_point_reports_arc_length() {
        let pl = Polyline2::new(vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]);
        let h = pl.closest([12.0, 5.0], 100.0).unwrap();
        assert_abs_diff_eq!(h.dist, 2.0, epsilon = 1e-12);
        assert_abs_diff_eq!(h.arc, 15.0, epsilon = 1e-12);
    }
}
