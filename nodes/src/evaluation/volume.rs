//! Global error volume between two height fields (THESIS §20.5, thesis §8.1.2).
//!
//! # The formula
//!
//! Both surfaces are height fields ρ(φ, z) about one axis. The region between them is
//! {(ρ, φ, z) : ρ between ρ'(φ, z) and ρ''(φ, z)}, and in cylindrical coordinates
//! dV = ρ dρ dφ dz, so its volume is exactly
//!
//! ```text
//! V = ∫∫ ½ |ρ''(φ, z)² − ρ'(φ, z)²| dφ dz.
//! ```
//!
//! The thesis's "parallelepipeds" are the cells spanned by four neighbouring samples
//! (a, s), (a+1, s), (a+1, s+1), (a, s+1) of both fields, with radial side edges. Inside a cell
//! each ρ is taken bilinear in (φ, z) (the natural interpolant of a height field), so the
//! integrand is ½·d·σ with d = ρ'' − ρ' and σ = ρ'' + ρ' both bilinear: a polynomial of degree
//! 2 in each of φ and z. The 2 × 2 Gauss–Legendre rule integrates it **exactly**, which gives
//! the cell's signed volume. Where d has one sign at all four corners it has that sign in the
//! whole cell (bilinear interpolation is a convex combination of the corners), so the absolute
//! volume is the absolute signed volume, again exactly. Only cells where the surfaces cross
//! (corner signs differ) are split recursively into quarters (the bilinear functions restricted
//! to a quarter are bilinear again) down to 1/32 of the cell, and the remaining straddling
//! sub-cells use the Gauss rule on |d|·σ. The thesis's small-cell closed form
//! ½|ρ''² − ρ'²|·Δφ·Δz (cell average) is the one-point version of the same integral.
//!
//! Consequences: coaxial cylinders give π(R₂² − R₁²)·H to rounding, whatever the grid; a full
//! circle (n_phi·Δφ = 2π) includes the cells across the seam; cells with a NaN corner in either
//! field are skipped.

use crate::error::{Error, Result};
use crate::HeightField;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// The global error volume and the statistics of the radial distances e = ρ_post − ρ_pred.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorVolume {
    /// Σ over cells of the absolute volume between the surfaces, mm³.
    pub volume_mm3: f64,
    /// Signed volume, mm³: positive where the post-operative surface lies outside the prediction.
    pub signed_volume_mm3: f64,
    /// Cells (four neighbouring samples valid in both fields) that contributed.
    pub cells: usize,
    /// Area of the compared region on the prediction's height field, ∫∫ ρ' dφ dz over the cells, mm².
    pub area_mm2: f64,
    /// Samples valid in both fields, over which the distance statistics are taken.
    pub samples: usize,
    /// Mean of |e|, mm.
    pub mean_abs_mm: f64,
    /// Median of |e|, mm.
    pub median_abs_mm: f64,
    /// 95th percentile of |e| (linear interpolation between order statistics), mm.
    pub p95_abs_mm: f64,
    /// Largest |e|, mm.
    pub max_abs_mm: f64,
    /// Root mean square of e, mm.
    pub rms_mm: f64,
    /// Mean signed e, mm.
    pub mean_signed_mm: f64,
    /// Share of samples with |e| ≤ 1 mm, in [0, 1].
    pub within_1mm: f64,
    /// Share of samples with |e| ≤ 2 mm, in [0, 1].
    pub within_2mm: f64,
}

impl ErrorVolume {
    /// Mean thickness of the error shell, volume / area (mm).
    pub fn mean_thickness_mm(&self) -> f64 {
        self.volume_mm3 / self.area_mm2
    }
    /// `(name, value)` pairs, names with unit suffixes, in a fixed order (for tables; twelve rows,
    /// so the CLI prints them; `cells` and `mean_signed_mm` are left to the struct).
    pub fn rows(&self) -> Vec<(&'static str, f64)> {
        vec![
            ("error_volume_mm3", self.volume_mm3),
            ("signed_volume_mm3", self.signed_volume_mm3),
            ("area_mm2", self.area_mm2),
            ("mean_thickness_mm", self.mean_thickness_mm()),
            ("samples", self.samples as f64),
            ("mean_abs_mm", self.mean_abs_mm),
            ("median_abs_mm", self.median_abs_mm),
            ("p95_abs_mm", self.p95_abs_mm),
            ("max_abs_mm", self.max_abs_mm),
            ("rms_mm", self.rms_mm),
            ("share_within_1mm", self.within_1mm),
            ("share_within_2mm", self.within_2mm),
        ]
    }
}

/// Checks that two height fields sample the same (φ, z) grid about the same axis: equal
/// `n_phi`, `n_z`, and `phi0`, `dphi` (to 1e-9 rad), `z0`, `dz`, axis (to 1e-6 mm); each
/// field's sample count must match its grid. The error names every field that differs.
pub fn check_same_chart(a: &HeightField, b: &HeightField) -> Result<()> {
    for (name, h) in [("first", a), ("second", b)] {
        if h.r_mm.len() != h.n_phi * h.n_z {
            return Err(Error::invalid(format!(
                "{name} height field has {} samples for its {} × {} grid",
                h.r_mm.len(),
                h.n_phi,
                h.n_z
            )));
        }
    }
    let mut diffs = vec![];
    if a.n_phi != b.n_phi {
        diffs.push(format!("n_phi {} vs {}", a.n_phi, b.n_phi));
    }
    if a.n_z != b.n_z {
        diffs.push(format!("n_z {} vs {}", a.n_z, b.n_z));
    }
    let reals = [
        ("phi0_rad", a.phi0_rad, b.phi0_rad, 1e-9),
        ("dphi_rad", a.dphi_rad, b.dphi_rad, 1e-9),
        ("z0_mm", a.z0_mm, b.z0_mm, 1e-6),
        ("dz_mm", a.dz_mm, b.dz_mm, 1e-6),
        ("axis_x_mm", a.axis_xy_mm[0], b.axis_xy_mm[0], 1e-6),
        ("axis_y_mm", a.axis_xy_mm[1], b.axis_xy_mm[1], 1e-6),
    ];
    for (name, x, y, tol) in reals {
        // Written so that NaN counts as different.
        let same = (x - y).abs() <= tol;
        if !same {
            diffs.push(format!("{name} {x} vs {y}"));
        }
    }
    if diffs.is_empty() {
        Ok(())
    } else {
        Err(Error::invalid(format!(
            "the height fields are not on one (φ, z) chart ({}); scan both with the same parameters and \
             cylinder axis, or resample one onto the other's grid",
            diffs.join(", ")
        )))
    }
}

/// True when the grid closes around the axis (n_phi·|Δφ| = 2π), as in `heightfield_to_mesh`.
pub(super) fn is_full_circle(h: &HeightField) -> bool {
    h.n_phi > 2 && ((h.n_phi as f64 * h.dphi_rad).abs() - TAU).abs() < 1e-9
}

/// 2-point Gauss–Legendre nodes on [0, 1].
const GAUSS: [f64; 2] = [0.5 - 0.288_675_134_594_812_9, 0.5 + 0.288_675_134_594_812_9];

/// Bilinear interpolation of corner values `c` = [(0,0), (1,0), (1,1), (0,1)] at (u, v).
#[inline]
fn bilinear(c: &[f64; 4], u: f64, v: f64) -> f64 {
    (1.0 - v) * ((1.0 - u) * c[0] + u * c[1]) + v * ((1.0 - u) * c[3] + u * c[2])
}

/// Splits corner values into those of the four quarter cells.
fn quarters(c: &[f64; 4]) -> [[f64; 4]; 4] {
    let m = |u, v| bilinear(c, u, v);
    let (b, r, t, l, mid) = (m(0.5, 0.0), m(1.0, 0.5), m(0.5, 1.0), m(0.0, 0.5), m(0.5, 0.5));
    [[c[0], b, mid, l], [b, c[1], r, mid], [mid, r, c[2], t], [l, mid, t, c[3]]]
}

/// ∫∫ over the unit square of ½·d·σ (signed) and of ½·|d|·σ (absolute), for bilinear d and σ
/// given by their corners. Exact for the signed part; exact for the absolute part unless d
/// changes sign, where the square is refined down to `depth` levels.
fn cell_integrals(d: &[f64; 4], s: &[f64; 4], depth: u32) -> (f64, f64) {
    let mut signed = 0.0;
    let mut abs_gauss = 0.0;
    for u in GAUSS {
        for v in GAUSS {
            let g = 0.5 * bilinear(d, u, v) * bilinear(s, u, v);
            signed += 0.25 * g;
            abs_gauss += 0.25 * g.abs();
        }
    }
    let all_pos = d.iter().all(|&x| x >= 0.0);
    let all_neg = d.iter().all(|&x| x <= 0.0);
    if all_pos || all_neg {
        return (signed, signed.abs());
    }
    if depth == 0 {
        return (signed, abs_gauss);
    }
    let (dq, sq) = (quarters(d), quarters(s));
    let abs: f64 = (0..4).map(|k| cell_integrals(&dq[k], &sq[k], depth - 1).1).sum::<f64>() * 0.25;
    (signed, abs)
}

/// Refinement levels for cells where the surfaces cross (1/32 of the cell edge).
const CROSSING_DEPTH: u32 = 5;

/// Linear-interpolated percentile `q` ∈ [0, 1] of sorted values.
pub(super) fn percentile(sorted: &[f64], q: f64) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    let x = q * (n - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    if i + 1 < n {
        sorted[i] + f * (sorted[i + 1] - sorted[i])
    } else {
        sorted[n - 1]
    }
}

/// The global error volume between the prediction `predicted` (ρ') and the post-operative
/// surface `post` (ρ''), on one (φ, z) chart, and the statistics of e = ρ'' − ρ' over the
/// samples valid in both. See the module documentation for the exact formula.
///
/// Errors: the fields are not on one chart ([`check_same_chart`]), or no sample is valid in
/// both (the surfaces do not overlap on the grid).
pub fn error_volume(predicted: &HeightField, post: &HeightField) -> Result<ErrorVolume> {
    check_same_chart(predicted, post)?;
    let (na, nz) = (predicted.n_phi, predicted.n_z);
    let mut errors: Vec<f64> = predicted
        .r_mm
        .iter()
        .zip(&post.r_mm)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| b - a)
        .collect();
    if errors.is_empty() {
        return Err(Error::invalid(
            "the predicted and post-operative height fields do not overlap: no (φ, z) sample is valid in both",
        ));
    }
    let cols = if is_full_circle(predicted) { na } else { na.saturating_sub(1) };
    let cell_area = predicted.dphi_rad.abs() * predicted.dz_mm.abs();
    let (mut vol, mut signed, mut area, mut cells) = (0.0, 0.0, 0.0, 0usize);
    for s in 0..nz.saturating_sub(1) {
        for a in 0..cols {
            let a1 = (a + 1) % na;
            let idx = [(a, s), (a1, s), (a1, s + 1), (a, s + 1)];
            let p = idx.map(|(i, j)| predicted.r(i, j));
            let q = idx.map(|(i, j)| post.r(i, j));
            if p.iter().chain(&q).any(|r| !r.is_finite()) {
                continue;
            }
            let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2], q[3] - p[3]];
            let sum = [q[0] + p[0], q[1] + p[1], q[2] + p[2], q[3] + p[3]];
            let (sv, av) = cell_integrals(&d, &sum, CROSSING_DEPTH);
            signed += sv * cell_area;
            vol += av * cell_area;
            area += 0.25 * p.iter().sum::<f64>() * cell_area;
            cells += 1;
        }
    }
    let n = errors.len() as f64;
    let mean_signed = errors.iter().sum::<f64>() / n;
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
    for e in &mut errors {
        *e = e.abs();
    }
    errors.sort_by(f64::total_cmp);
    let share = |t: f64| errors.partition_point(|&e| e <= t) as f64 / n;
    Ok(ErrorVolume {
        volume_mm3: vol,
        signed_volume_mm3: signed,
        cells,
        area_mm2: area,
        samples: errors.len(),
        mean_abs_mm: errors.iter().sum::<f64>() / n,
        median_abs_mm: percentile(&errors, 0.5),
        p95_abs_mm: percentile(&errors, 0.95),
        max_abs_mm: *errors.last().expect("non-empty"),
        rms_mm: rms,
        mean_signed_mm: mean_signed,
        within_1mm: share(1.0),
        within_2mm: share(2.0),
    })
}
