//! The spring-stiffness volume c(x) (Table 5.5) and the series line integral (eqs. 5.13–5.14).
//!
//! Voxel convention of a stiffness [`Volume`] (`F32`, values in N/mm² = MPa, a 1D tissue modulus):
//!
//! | value | meaning |
//! |---|---|
//! | `0 < c < RIGID_THRESHOLD_MPA` | soft tissue with modulus `c` |
//! | `c ≥ RIGID_THRESHOLD_MPA` (written as `+∞`) | bone or metal: rigid, contributes no compliance |
//! | `c ≤ 0` | air / "don't care": skipped |
//!
//! With c(x) a modulus, `1/c_k = ∫ dx / c(x)` (mm³/N) makes `c_k` a foundation stiffness in
//! N/mm³: the traction (N/mm² of skin) per mm of spring stretch. A uniform column of length ℓ
//! gives `c_k = c / ℓ`.

use crate::decl::{Declared, Field};
use crate::segmentation::{Segmentation, TissueRole, TissueTable, DEFAULT_TISSUE_TABLE_RON};
use crate::{Error, Result, Volume, VoxelData};
use serde::{Deserialize, Serialize};

/// Stiffness values at or above this (MPa) mark rigid voxels (bone, metal).
pub const RIGID_THRESHOLD_MPA: f32 = 1e20;

/// A knot of the intensity → spring-stiffness map: one tissue class.
#[derive(Clone, Debug, PartialEq)]
pub struct StiffnessKnot {
    /// Class centroid, HU.
    pub centroid_hu: f64,
    /// Role of the class (rigid → +∞, ignored → 0, deformable → `stiffness_mpa`).
    pub role: TissueRole,
    /// Soft-tissue modulus c at the centroid, MPa (deformable classes only).
    pub stiffness_mpa: f64,
}

/// Parameters of the spring-stiffness volume: the tissue table and the unit of its
/// `spring_stiffness` column.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringStiffnessParams {
    /// Tissue table with a spring_stiffness column. Default [`DEFAULT_TISSUE_TABLE_RON`] (Table 5.5).
    pub tissues: TissueTable,
    /// MPa per unit of the table's spring_stiffness. Default 1e-3 (kPa).
    pub mpa_per_unit: f64,
}

impl Default for SpringStiffnessParams {
    fn default() -> Self {
        Self {
            tissues: ron::from_str(DEFAULT_TISSUE_TABLE_RON).expect("the default tissue table parses"),
            mpa_per_unit: 1e-3,
        }
    }
}

impl Declared for SpringStiffnessParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::record::<TissueTable>(
                "tissues",
                "TissueTable",
                "tissue table with a spring_stiffness column (Table 5.5 by default); usually include(\"tissues.ron\")",
            ),
            Field::float(
                "mpa_per_unit",
                1e-12,
                1e6,
                "MPa",
                "MPa per unit of the table's spring_stiffness (the thesis prints 124 and 120 without a unit; 1e-3 reads them as kPa)",
            ),
        ]
    }
}

/// Knots from a tissue table's `spring_stiffness` column (Table 5.5), with class centroids taken
/// from a segmentation run when given (trained centroids), else from the table's `centroid_hu`.
/// `mpa_per_unit` converts the table's unit-less values to MPa: the thesis prints 124 (fat) and
/// 120 (muscle) without a unit; `1e-3` reads them as kPa.
pub fn stiffness_knots(
    table: &TissueTable,
    segmentation: Option<&Segmentation>,
    mpa_per_unit: f64,
) -> Result<Vec<StiffnessKnot>> {
    table.validate()?;
    if !(mpa_per_unit > 0.0 && mpa_per_unit.is_finite()) {
        return Err(Error::invalid(format!("mpa_per_unit must be > 0 and finite, got {mpa_per_unit}")));
    }
    let mut knots = Vec::new();
    for t in &table.tissues {
        let trained = segmentation.and_then(|s| s.classes.iter().find(|c| c.name == t.name)).map(|c| c.centroid_hu);
        let centroid_hu = trained.or(t.centroid_hu).ok_or_else(|| {
            Error::invalid(format!("tissue '{}' has no centroid: give centroid_hu or a segmentation", t.name))
        })?;
        let stiffness_mpa = match t.role {
            TissueRole::Deformable => {
                t.spring_stiffness.ok_or_else(|| {
                    Error::invalid(format!(
                        "deformable tissue '{}' has no spring_stiffness; add it to the tissue table (Table 5.5)",
                        t.name
                    ))
                })? * mpa_per_unit
            }
            TissueRole::Rigid => f64::INFINITY,
            TissueRole::Ignored => 0.0,
        };
        if t.role == TissueRole::Deformable && !(stiffness_mpa > 0.0 && stiffness_mpa.is_finite()) {
            return Err(Error::invalid(format!("tissue '{}': spring_stiffness must be > 0", t.name)));
        }
        knots.push(StiffnessKnot { centroid_hu, role: t.role, stiffness_mpa });
    }
    knots.sort_by(|a, b| a.centroid_hu.total_cmp(&b.centroid_hu));
    Ok(knots)
}

/// Spring-stiffness volume (MPa, `F32`) from a CT (HU): each voxel goes to the class of the
/// nearest centroid (thresholds at the midpoints, as [`segment`](crate::segmentation::segment)
/// without a histogram); rigid classes get `+∞`, ignored ones 0, and soft voxels the
/// piecewise-linear interpolation of the deformable knots' stiffness (clamped outside, §9.2).
pub fn stiffness_volume_from_ct(ct: &Volume, knots: &[StiffnessKnot]) -> Result<Volume> {
    ct.sanity_check().map_err(Error::InvalidInput)?;
    let soft: Vec<&StiffnessKnot> = knots.iter().filter(|k| k.role == TissueRole::Deformable).collect();
    if soft.is_empty() {
        return Err(Error::invalid("no deformable tissue among the stiffness knots; springs would have no compliance"));
    }
    if knots.windows(2).any(|w| !(w[0].centroid_hu < w[1].centroid_hu)) {
        return Err(Error::invalid(
            "stiffness knots must have distinct centroids sorted ascending (use stiffness_knots)",
        ));
    }
    let thresholds: Vec<f64> = knots.windows(2).map(|w| 0.5 * (w[0].centroid_hu + w[1].centroid_hu)).collect();
    let interp = |hu: f64| -> f64 {
        let k = soft.partition_point(|kn| kn.centroid_hu <= hu);
        if k == 0 {
            return soft[0].stiffness_mpa;
        }
        if k == soft.len() {
            return soft[k - 1].stiffness_mpa;
        }
        let (a, b) = (soft[k - 1], soft[k]);
        let t = (hu - a.centroid_hu) / (b.centroid_hu - a.centroid_hu);
        a.stiffness_mpa + t * (b.stiffness_mpa - a.stiffness_mpa)
    };
    let data: Vec<f32> = (0..ct.n_voxels())
        .map(|i| {
            let hu = ct.data.get_f64(i);
            let class = &knots[thresholds.partition_point(|&t| t <= hu)];
            match class.role {
                TissueRole::Rigid => f32::INFINITY,
                TissueRole::Ignored => 0.0,
                TissueRole::Deformable => interp(hu) as f32,
            }
        })
        .collect();
    Ok(Volume { dims: ct.dims, spacing_mm: ct.spacing_mm, origin_mm: ct.origin_mm, data: VoxelData::F32(data) })
}

/// What one point of the stiffness volume is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Sample {
    Soft(f64),
    Rigid,
    Air,
}

/// Trilinear classification: the class with the largest trilinear weight wins (ties: soft, then
/// rigid), so bone and air interfaces sit at the 0.5 level of their indicator; a soft point gets
/// the trilinear mean of its soft corners. Outside the grid is air (no tissue known).
fn sample(vol: &Volume, p: [f64; 3]) -> Sample {
    let v = vol.voxel_of(p);
    let mut i0 = [0usize; 3];
    let mut t = [0f64; 3];
    for a in 0..3 {
        if !(v[a] >= 0.0 && v[a] <= (vol.dims[a] - 1) as f64) {
            return Sample::Air;
        }
        let f = v[a].floor().min((vol.dims[a].max(2) - 2) as f64);
        i0[a] = f as usize;
        t[a] = v[a] - f;
    }
    let (mut w_soft, mut w_rigid, mut w_air, mut wc) = (0.0, 0.0, 0.0, 0.0);
    for c in 0..8 {
        let d = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
        let idx: [usize; 3] = std::array::from_fn(|a| (i0[a] + d[a]).min(vol.dims[a] - 1));
        let w: f64 = (0..3).map(|a| if d[a] == 1 { t[a] } else { 1.0 - t[a] }).product();
        if w == 0.0 {
            continue;
        }
        let c_mpa = vol.at(idx[0], idx[1], idx[2]);
        if c_mpa >= RIGID_THRESHOLD_MPA as f64 {
            w_rigid += w;
        } else if c_mpa > 0.0 {
            w_soft += w;
            wc += w * c_mpa;
        } else {
            w_air += w;
        }
    }
    if w_soft > 0.0 && w_soft >= w_rigid && w_soft >= w_air {
        Sample::Soft(wc / w_soft)
    } else if w_rigid >= w_air {
        Sample::Rigid
    } else {
        Sample::Air
    }
}

/// `∫₀¹ dt / (c0 + t (c1 − c0))`: exact for c linear along the piece.
fn inverse_log_mean(c0: f64, c1: f64) -> f64 {
    let r = c1 / c0 - 1.0;
    if r.abs() < 1e-4 {
        (1.0 - r / 2.0 + r * r / 3.0 - r * r * r / 4.0) / c0
    } else {
        (c1 / c0).ln() / (c1 - c0)
    }
}

/// The series sum of one spring (eq. 5.14).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SeriesIntegral {
    /// `Σ l_h / c_h` over soft segments, mm³/N.
    pub compliance_mm3_per_n: f64,
    /// Length through soft tissue, mm.
    pub soft_length_mm: f64,
    /// Length through rigid voxels (contributes 0), mm.
    pub rigid_length_mm: f64,
    /// Length through air or outside the volume (skipped), mm.
    pub skipped_length_mm: f64,
}

/// Integrates `1/c` along the segment `a → b` (eq. 5.13). The segment is cut at every voxel-centre
/// plane (where the trilinear interpolant kinks) and into pieces of at most `max_step_voxels` of
/// the smallest spacing; on a soft piece c is taken linear between its ends and integrated
/// exactly (exact for axis-parallel springs); a class change inside a piece is located by
/// bisection. Rigid pieces contribute 0 (c = ∞), air pieces are skipped.
pub fn series_compliance(vol: &Volume, a: [f64; 3], b: [f64; 3], max_step_voxels: f64) -> SeriesIntegral {
    let d: [f64; 3] = std::array::from_fn(|i| b[i] - a[i]);
    let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut out = SeriesIntegral::default();
    if len == 0.0 {
        return out;
    }
    let h = vol.spacing_mm.iter().copied().fold(f64::INFINITY, f64::min);
    let n = (len / (max_step_voxels * h)).ceil().max(1.0) as usize;
    let mut ts: Vec<f64> = (0..=n).map(|k| k as f64 / n as f64).collect();
    let (va, vb) = (vol.voxel_of(a), vol.voxel_of(b));
    for ax in 0..3 {
        let dv = vb[ax] - va[ax];
        if dv.abs() > 1e-12 {
            let (lo, hi) = (va[ax].min(vb[ax]), va[ax].max(vb[ax]));
            let mut k = lo.floor() + 1.0;
            while k < hi {
                ts.push((k - va[ax]) / dv);
                k += 1.0;
            }
        }
    }
    ts.sort_by(f64::total_cmp);
    ts.dedup_by(|x, y| (*x - *y).abs() < 1e-13);
    let at = |t: f64| std::array::from_fn(|i| a[i] + t * d[i]);
    let same = |x: Sample, y: Sample| std::mem::discriminant(&x) == std::mem::discriminant(&y);
    let mut add = |s0: Sample, s1: Sample, l: f64| match (s0, s1) {
        (Sample::Soft(c0), Sample::Soft(c1)) => {
            out.compliance_mm3_per_n += l * inverse_log_mean(c0, c1);
            out.soft_length_mm += l;
        }
        (Sample::Soft(c), _) | (_, Sample::Soft(c)) => {
            out.compliance_mm3_per_n += l / c;
            out.soft_length_mm += l;
        }
        (Sample::Rigid, _) => out.rigid_length_mm += l,
        (Sample::Air, _) => out.skipped_length_mm += l,
    };
    let mut s0 = sample(vol, a);
    for w in ts.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let s1 = sample(vol, at(t1));
        if same(s0, s1) {
            add(s0, s1, (t1 - t0) * len);
        } else {
            // One class change inside a piece of ≤ half a voxel is assumed.
            let (mut lo, mut hi) = (t0, t1);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if same(sample(vol, at(mid)), s0) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            add(s0, s0, (lo - t0) * len);
            add(s1, s1, (t1 - lo) * len);
        }
        s0 = s1;
    }
    out
}
