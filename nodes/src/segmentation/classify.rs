//! Training-region segmentation and intensity → (E, ν) mapping (thesis §5.3.5, spec §9.1–9.2).
//!
//! 1. **Centroids.** Each tissue's centroid is the mean HU over its training voxels (boxes in
//!    voxel or mm coordinates, and/or a training mask); a tissue without training voxels uses
//!    its table `centroid_hu`. Training regions take precedence over table values.
//! 2. **Classification.** Classes are sorted by centroid; the threshold between neighbours is
//!    the midpoint of their centroids (nearest centroid in 1D), or, with
//!    `thresholds_at_histogram_minima`, the deepest histogram minimum strictly between them
//!    (midpoint when there is none). Voxel v gets class k when `t_{k−1} ≤ v < t_k`.
//! 3. **Material.** E and ν are a piecewise-linear function of HU with knots at the centroids of
//!    the *deformable* tissues, clamped to the end values outside the knot range
//!    ([`material_at`]). Voxels labelled with a rigid or ignored tissue (air, bone, metal) get
//!    E = 0 Pa and ν = 0 — the marker for "excluded from prism averages and spring sums" —
//!    unless `interpolate_excluded` is set, in which case every voxel gets the interpolated value.

use serde::{Deserialize, Serialize};

use super::histogram::Histogram;
use super::tissue_table::{TissueRole, TissueTable};
use crate::error::{Error, Result};
use crate::types::{LabelVolume, Volume, VoxelData};

/// An axis-aligned training box for one tissue (inclusive bounds).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrainingBox {
    /// Name of the tissue in the tissue table.
    pub tissue: String,
    /// Lower corner: voxel indices, or mm (LPS) when `in_mm`.
    pub min: [f64; 3],
    /// Upper corner (inclusive): voxel indices, or mm (LPS) when `in_mm`.
    pub max: [f64; 3],
    /// Corners are world positions in mm instead of voxel indices. Default false.
    #[serde(default)]
    pub in_mm: bool,
}

/// Parameters of [`segment`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SegmentationParams {
    /// Training boxes (any number per tissue; voxels of overlapping boxes count once). Default [].
    pub training_boxes: Vec<TrainingBox>,
    /// Put thresholds at histogram minima between centroids (needs the histogram input).
    /// Default false (midpoints).
    pub thresholds_at_histogram_minima: bool,
    /// Smallest allowed distance between two centroids, in HU. Default 1; range > 0.
    pub min_centroid_separation_hu: f64,
    /// Give rigid/ignored voxels the interpolated E, ν too instead of 0. Default false.
    pub interpolate_excluded: bool,
}

impl Default for SegmentationParams {
    fn default() -> Self {
        Self {
            training_boxes: Vec::new(),
            thresholds_at_histogram_minima: false,
            min_centroid_separation_hu: 1.0,
            interpolate_excluded: false,
        }
    }
}

impl SegmentationParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !(self.min_centroid_separation_hu.is_finite() && self.min_centroid_separation_hu > 0.0) {
            return Err(Error::invalid(format!(
                "segmentation.min_centroid_separation_hu must be > 0, got {}",
                self.min_centroid_separation_hu
            )));
        }
        for b in &self.training_boxes {
            if b.min.iter().chain(&b.max).any(|v| !v.is_finite()) || (0..3).any(|a| b.min[a] > b.max[a]) {
                return Err(Error::invalid(format!(
                    "training box for '{}' needs finite corners with min ≤ max, got {:?}..{:?}",
                    b.tissue, b.min, b.max
                )));
            }
        }
        Ok(())
    }
}

/// A knot of the intensity → material map.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaterialKnot {
    /// Centroid intensity in HU.
    pub centroid_hu: f64,
    /// Young's modulus at the centroid, Pa.
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio at the centroid.
    pub poisson_ratio: f64,
}

/// Per-class summary of a segmentation run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClassSummary {
    /// Tissue label.
    pub label: u8,
    /// Tissue name.
    pub name: String,
    /// Centroid used, HU.
    pub centroid_hu: f64,
    /// Number of training voxels (0 = centroid from the table).
    pub training_voxels: usize,
    /// Standard deviation of the training voxels, HU (0 without training).
    pub training_std_hu: f64,
    /// Voxels assigned to this class.
    pub voxel_count: usize,
}

/// Output of [`segment`].
#[derive(Clone, Debug, PartialEq)]
pub struct Segmentation {
    /// Tissue label per voxel, names from the table.
    pub labels: LabelVolume,
    /// Young's modulus per voxel in Pa (`F32`); 0 for excluded voxels (see module doc).
    pub youngs_modulus_pa: Volume,
    /// Poisson's ratio per voxel (`F32`); 0 for excluded voxels.
    pub poisson_ratio: Volume,
    /// Classes sorted by centroid.
    pub classes: Vec<ClassSummary>,
    /// Thresholds between consecutive classes, HU (`classes.len() − 1` values).
    pub thresholds_hu: Vec<f64>,
    /// Knots of the material map (deformable tissues, by centroid).
    pub knots: Vec<MaterialKnot>,
    /// Names of tissues that received no voxel (a warning, not an error).
    pub empty_tissues: Vec<String>,
}

/// Piecewise-linear (E, ν) at intensity `hu` between knots sorted by centroid; clamped outside.
///
/// # Panics
/// If `knots` is empty (a programmer error: [`segment`] never builds an empty map).
pub fn material_at(knots: &[MaterialKnot], hu: f64) -> (f64, f64) {
    assert!(!knots.is_empty(), "material_at needs at least one knot");
    let first = knots[0];
    let last = knots[knots.len() - 1];
    if hu <= first.centroid_hu {
        return (first.youngs_modulus_pa, first.poisson_ratio);
    }
    if hu >= last.centroid_hu {
        return (last.youngs_modulus_pa, last.poisson_ratio);
    }
    let k = knots.partition_point(|kn| kn.centroid_hu <= hu).clamp(1, knots.len() - 1);
    let (a, b) = (knots[k - 1], knots[k]);
    let t = (hu - a.centroid_hu) / (b.centroid_hu - a.centroid_hu);
    (
        a.youngs_modulus_pa + t * (b.youngs_modulus_pa - a.youngs_modulus_pa),
        a.poisson_ratio + t * (b.poisson_ratio - a.poisson_ratio),
    )
}

/// Voxel indices inside a training box (clipped to the volume); empty when fully outside.
fn box_voxels(vol: &Volume, b: &TrainingBox) -> Vec<usize> {
    let (lo, hi) = if b.in_mm {
        let a = vol.voxel_of(b.min);
        let c = vol.voxel_of(b.max);
        (a, c)
    } else {
        (b.min, b.max)
    };
    let mut range = [(0usize, 0usize); 3];
    for a in 0..3 {
        let first = lo[a].ceil().max(0.0);
        let last = hi[a].floor().min(vol.dims[a] as f64 - 1.0);
        if first > last {
            return Vec::new();
        }
        range[a] = (first as usize, last as usize);
    }
    let mut out = Vec::new();
    for k in range[2].0..=range[2].1 {
        for j in range[1].0..=range[1].1 {
            for i in range[0].0..=range[0].1 {
                out.push(vol.index(i, j, k));
            }
        }
    }
    out
}

/// Segments `vol` into the table's tissues and maps intensities to E and ν (see module doc).
///
/// `mask`: optional training mask on the same grid; its `names` link mask labels to tissue names
/// (unnamed labels, such as 0, are not training voxels). `histogram`: needed only with
/// `thresholds_at_histogram_minima`.
pub fn segment(
    vol: &Volume,
    table: &TissueTable,
    mask: Option<&LabelVolume>,
    histogram: Option<&Histogram>,
    params: &SegmentationParams,
) -> Result<Segmentation> {
    params.validate()?;
    table.validate()?;
    vol.sanity_check().map_err(Error::InvalidInput)?;
    if let VoxelData::F32(v) = &vol.data {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(Error::invalid(format!("voxel {i} is not finite ({}); segmentation needs finite HU", v[i])));
        }
    }
    if table.tissues.len() < 2 {
        return Err(Error::invalid("segmentation needs at least two tissues in the table"));
    }
    // 1. Training voxels per tissue.
    let mut training: Vec<Vec<usize>> = vec![Vec::new(); table.tissues.len()];
    let tissue_index = |name: &str| {
        table.tissues.iter().position(|t| t.name == name).ok_or_else(|| {
            let names: Vec<&str> = table.tissues.iter().map(|t| t.name.as_str()).collect();
            Error::invalid(format!("training region names tissue '{name}', which is not in the table {names:?}"))
        })
    };
    for b in &params.training_boxes {
        let t = tissue_index(&b.tissue)?;
        let v = box_voxels(vol, b);
        if v.is_empty() {
            return Err(Error::invalid(format!(
                "training box for '{}' ({:?}..{:?}{}) holds no voxel of the {:?} volume; move it inside",
                b.tissue,
                b.min,
                b.max,
                if b.in_mm { " mm" } else { " voxels" },
                vol.dims
            )));
        }
        training[t].extend(v);
    }
    if let Some(m) = mask {
        if m.dims != vol.dims || m.labels.len() != vol.n_voxels() {
            return Err(Error::invalid(format!(
                "training mask has dims {:?} ({} labels) but the volume has {:?}; resample the mask",
                m.dims,
                m.labels.len(),
                vol.dims
            )));
        }
        for (mask_label, name) in &m.names {
            let t = tissue_index(name)?;
            let before = training[t].len();
            training[t].extend(m.labels.iter().enumerate().filter(|(_, l)| **l == *mask_label).map(|(i, _)| i));
            if training[t].len() == before {
                return Err(Error::invalid(format!(
                    "training mask label {mask_label} ('{name}') marks no voxel; paint it or drop the name"
                )));
            }
        }
    }
    // 2. Centroids.
    struct Class {
        tissue: usize,
        centroid_hu: f64,
        n_train: usize,
        std_hu: f64,
    }
    let mut classes = Vec::new();
    for (t, tissue) in table.tissues.iter().enumerate() {
        let idx = &mut training[t];
        if idx.is_empty() {
            let c = tissue.centroid_hu.ok_or_else(|| {
                Error::invalid(format!(
                    "tissue '{}' has no training region and no centroid_hu; add either, or remove the tissue",
                    tissue.name
                ))
            })?;
            classes.push(Class { tissue: t, centroid_hu: c, n_train: 0, std_hu: 0.0 });
        } else {
            idx.sort_unstable();
            idx.dedup();
            let n = idx.len() as f64;
            let mean = idx.iter().map(|&i| vol.data.get_f64(i)).sum::<f64>() / n;
            let var = idx.iter().map(|&i| (vol.data.get_f64(i) - mean).powi(2)).sum::<f64>() / n;
            classes.push(Class { tissue: t, centroid_hu: mean, n_train: idx.len(), std_hu: var.sqrt() });
        }
    }
    classes.sort_by(|a, b| a.centroid_hu.total_cmp(&b.centroid_hu));
    for w in classes.windows(2) {
        if w[1].centroid_hu - w[0].centroid_hu < params.min_centroid_separation_hu {
            return Err(Error::invalid(format!(
                "centroids of '{}' ({:.1} HU) and '{}' ({:.1} HU) overlap (closer than {} HU); \
                 use distinct training regions or merge the tissues",
                table.tissues[w[0].tissue].name,
                w[0].centroid_hu,
                table.tissues[w[1].tissue].name,
                w[1].centroid_hu,
                params.min_centroid_separation_hu
            )));
        }
    }
    // 3. Thresholds.
    if params.thresholds_at_histogram_minima && histogram.is_none() {
        return Err(Error::invalid(
            "thresholds_at_histogram_minima is set but no histogram was given; connect the histogram node",
        ));
    }
    let thresholds: Vec<f64> = classes
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0].centroid_hu, w[1].centroid_hu);
            let mid = 0.5 * (a + b);
            match histogram.filter(|_| params.thresholds_at_histogram_minima) {
                Some(h) => h
                    .minima_hu
                    .iter()
                    .copied()
                    .filter(|&m| m > a && m < b)
                    .min_by(|&x, &y| h.smoothed_at(x).total_cmp(&h.smoothed_at(y)))
                    .unwrap_or(mid),
                None => mid,
            }
        })
        .collect();
    // 4. Classify and map.
    let knots: Vec<MaterialKnot> = classes
        .iter()
        .filter_map(|c| {
            let t = &table.tissues[c.tissue];
            match (t.role, t.youngs_modulus_pa, t.poisson_ratio) {
                (TissueRole::Deformable, Some(e), Some(nu)) => {
                    Some(MaterialKnot { centroid_hu: c.centroid_hu, youngs_modulus_pa: e, poisson_ratio: nu })
                }
                _ => None,
            }
        })
        .collect();
    if knots.is_empty() {
        return Err(Error::invalid("the tissue table has no deformable tissue; E and ν cannot be assigned"));
    }
    let class_label: Vec<u8> = classes.iter().map(|c| table.tissues[c.tissue].label).collect();
    let class_excluded: Vec<bool> = classes
        .iter()
        .map(|c| table.tissues[c.tissue].role != TissueRole::Deformable && !params.interpolate_excluded)
        .collect();
    let n = vol.n_voxels();
    let mut labels = Vec::with_capacity(n);
    let mut e_vol = Vec::with_capacity(n);
    let mut nu_vol = Vec::with_capacity(n);
    let mut counts = vec![0usize; classes.len()];
    for idx in 0..n {
        let v = vol.data.get_f64(idx);
        let k = thresholds.partition_point(|&t| t <= v);
        counts[k] += 1;
        labels.push(class_label[k]);
        if class_excluded[k] {
            e_vol.push(0.0f32);
            nu_vol.push(0.0f32);
        } else {
            let (e, nu) = material_at(&knots, v);
            e_vol.push(e as f32);
            nu_vol.push(nu as f32);
        }
    }
    if counts.iter().filter(|&&c| c > 0).count() < 2 {
        let k = counts.iter().position(|&c| c > 0).unwrap_or(0);
        return Err(Error::invalid(format!(
            "all voxels fall into one class ('{}'); check the centroids {:?} HU against the volume's intensities",
            table.tissues[classes[k].tissue].name,
            classes.iter().map(|c| c.centroid_hu).collect::<Vec<_>>()
        )));
    }
    let mut names: Vec<(u8, String)> = table.tissues.iter().map(|t| (t.label, t.name.clone())).collect();
    names.sort();
    let summaries: Vec<ClassSummary> = classes
        .iter()
        .zip(&counts)
        .map(|(c, &count)| ClassSummary {
            label: table.tissues[c.tissue].label,
            name: table.tissues[c.tissue].name.clone(),
            centroid_hu: c.centroid_hu,
            training_voxels: c.n_train,
            training_std_hu: c.std_hu,
            voxel_count: count,
        })
        .collect();
    let empty_tissues = summaries.iter().filter(|s| s.voxel_count == 0).map(|s| s.name.clone()).collect();
    let grid = |data| Volume { dims: vol.dims, spacing_mm: vol.spacing_mm, origin_mm: vol.origin_mm, data };
    Ok(Segmentation {
        labels: LabelVolume { dims: vol.dims, spacing_mm: vol.spacing_mm, origin_mm: vol.origin_mm, labels, names },
        youngs_modulus_pa: grid(VoxelData::F32(e_vol)),
        poisson_ratio: grid(VoxelData::F32(nu_vol)),
        classes: summaries,
        thresholds_hu: thresholds,
        knots,
        empty_tissues,
    })
}

/// Dice overlap `2|A∩B| / (|A| + |B|)` of the voxel sets `A = {a ∈ label_set_a}` and
/// `B = {b ∈ label_set_b}`; 1 when both sets are empty. Grids must have equal dims.
pub fn dice(a: &LabelVolume, b: &LabelVolume, label_set_a: &[u8], label_set_b: &[u8]) -> Result<f64> {
    if a.dims != b.dims || a.labels.len() != b.labels.len() {
        return Err(Error::invalid(format!("dice needs equal grids, got {:?} and {:?}", a.dims, b.dims)));
    }
    let (mut na, mut nb, mut both) = (0usize, 0usize, 0usize);
    for (la, lb) in a.labels.iter().zip(&b.labels) {
        let ia = label_set_a.contains(la);
        let ib = label_set_b.contains(lb);
        na += ia as usize;
        nb += ib as usize;
        both += (ia && ib) as usize;
    }
    if na + nb == 0 {
        return Ok(1.0);
    }
    Ok(2.0 * both as f64 / (na + nb) as f64)
}
