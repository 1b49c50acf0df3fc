//! Removing what is not the patient from a CT: head holders, the couch, cushions with a dense
//! shell, positioning devices. The body is the largest connected piece of tissue; an object
//! touching it (the head resting in a holder) is separated by an opening first — contacts
//! thinner than the opening radius are cut — and everything outside the body becomes air.

use serde::{Deserialize, Serialize};

use crate::decl::{Declared, Field};
use crate::error::{Error, Result};
use crate::types::{Volume, VoxelData};

/// Parameters of [`remove_objects`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CleanCtParams {
    /// Tissue starts here, HU: the body and any object are the voxels at or above it. Default −300.
    pub tissue_threshold_hu: f64,
    /// Contacts between the body and an object thinner than this are cut, mm (an opening of
    /// this radius). Default 0: only objects already apart from the body go — an opening also
    /// cuts thin anatomy (on cthead, 2 mm takes the nose off with the table), so set it only for
    /// a holder that touches the head, and check the result. Range [0, 20].
    pub opening_mm: f64,
    /// Value given to removed voxels, HU. Default −1000 (air).
    pub fill_hu: f64,
    /// Dense objects start here, HU: a piece at or above it whose surface meets the air around
    /// the patient over more than a quarter of it is an object (a head holder, a bite block,
    /// jewellery), bone is wrapped in soft tissue. Default 300. None: keep dense pieces.
    pub dense_threshold_hu: Option<f64>,
    /// Dense exposed pieces smaller than this stay, ml (a crown bared by parted lips). Default 2.
    pub min_object_ml: f64,
}

impl Default for CleanCtParams {
    fn default() -> Self {
        Self {
            tissue_threshold_hu: -300.0,
            opening_mm: 0.0,
            fill_hu: -1000.0,
            dense_threshold_hu: Some(300.0),
            min_object_ml: 2.0,
        }
    }
}

impl Declared for CleanCtParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::float("tissue_threshold_hu", -1000.0, 1000.0, "HU", "tissue starts here (body and objects)"),
            Field::float("opening_mm", 0.0, 20.0, "mm", "contacts thinner than this between body and object are cut"),
            Field::float("fill_hu", -2000.0, 4000.0, "HU", "value of removed voxels"),
            Field::float(
                "dense_threshold_hu",
                0.0,
                4000.0,
                "HU",
                "dense pieces bared to the outside air over a quarter of their surface are objects",
            )
            .optional(),
            Field::float("min_object_ml", 0.0, 1000.0, "ml", "smaller dense exposed pieces stay"),
        ]
    }
}

/// What [`remove_objects`] took away.
#[derive(Clone, Debug, PartialEq)]
pub struct CleanReport {
    /// Voxels set to `fill_hu`.
    pub removed_voxels: usize,
    /// Their volume, ml.
    pub removed_ml: f64,
    /// Separate pieces removed (after the opening).
    pub removed_pieces: usize,
    /// The body's tissue voxels kept.
    pub body_voxels: usize,
    /// Dense objects touching the body removed (holders, bite blocks), and their volume, ml.
    pub dense_objects: usize,
    /// Their volume, ml.
    pub dense_ml: f64,
}

/// The CT with every tissue voxel outside the body set to `fill_hu`: the body's core is the
/// largest 6-connected piece of the tissue mask eroded by `opening_mm` (a box), the body the
/// tissue within twice that of the core and connected to it; so a holder touching the head
/// through a contact thinner than the opening is cut off with it, and separate objects go.
pub fn remove_objects(vol: &Volume, p: &CleanCtParams) -> Result<(Volume, CleanReport)> {
    vol.sanity_check().map_err(Error::invalid)?;
    if !(0.0..=20.0).contains(&p.opening_mm) {
        return Err(Error::invalid(format!("opening_mm {} must be in [0, 20]", p.opening_mm)));
    }
    let dims = vol.dims;
    let n = dims[0] * dims[1] * dims[2];
    let tissue: Vec<bool> = (0..n).map(|i| vol.data.get_f64(i) >= p.tissue_threshold_hu).collect();
    let radius: [usize; 3] = std::array::from_fn(|a| (p.opening_mm / vol.spacing_mm[a]).round() as usize);
    let eroded = box_filter(&tissue, dims, radius, false);
    let (labels, sizes) = voxel_components(&eroded, dims);
    let Some(body) = (0..sizes.len()).max_by_key(|&c| sizes[c]) else {
        return Err(Error::invalid(format!(
            "no tissue (≥ {} HU) survives an opening of {} mm: nothing to call the body",
            p.tissue_threshold_hu, p.opening_mm
        )));
    };
    let core: Vec<bool> = labels.iter().map(|&l| l == body as u32 + 1).collect();
    // The body: the tissue near its core, connected. "Near" is twice the opening radius — a box
    // opening shaves a round surface by up to about that — so the skin stays and an object's
    // contact leaves at most a stub of about `opening_mm`.
    let near = box_filter(&core, dims, radius.map(|r| 2 * r), true);
    let keep: Vec<bool> = near.iter().zip(&tissue).map(|(g, t)| *g && *t).collect();
    let (kl, ks) = voxel_components(&keep, dims);
    let main = (0..ks.len()).max_by_key(|&c| ks[c]).map_or(0, |c| c as u32 + 1);
    let mut removed_tissue: Vec<bool> = (0..n).map(|i| tissue[i] && kl[i] != main).collect();
    let voxel_ml = vol.spacing_mm.iter().product::<f64>() / 1000.0;
    let (mut dense_objects, mut dense_voxels) = (0, 0);
    if let Some(thr) = p.dense_threshold_hu {
        let kept: Vec<bool> = (0..n).map(|i| tissue[i] && !removed_tissue[i]).collect();
        let objects;
        (objects, dense_objects) = exposed_dense_pieces(vol, &kept, thr, p.min_object_ml / voxel_ml);
        for (i, o) in objects.iter().enumerate() {
            if *o {
                removed_tissue[i] = true;
                dense_voxels += 1;
            }
        }
    }
    let out: Vec<f32> =
        (0..n).map(|i| if removed_tissue[i] { p.fill_hu as f32 } else { vol.data.get_f64(i) as f32 }).collect();
    let removed = removed_tissue.iter().filter(|r| **r).count();
    let removed_pieces = voxel_components(&removed_tissue, dims).1.len();
    let data = match &vol.data {
        VoxelData::I16(_) if p.fill_hu.fract() == 0.0 && p.fill_hu.abs() <= i16::MAX as f64 => {
            VoxelData::I16(out.iter().map(|&v| v as i16).collect())
        }
        _ => VoxelData::F32(out),
    };
    let report = CleanReport {
        removed_voxels: removed,
        removed_ml: removed as f64 * voxel_ml,
        removed_pieces,
        body_voxels: ks.get(main as usize - 1).copied().unwrap_or(0),
        dense_objects,
        dense_ml: dense_voxels as f64 * voxel_ml,
    };
    Ok((Volume { data, ..vol.clone() }, report))
}

/// How much of a dense piece's surface may meet the outside air for it to be anatomy: bone is
/// wrapped in soft tissue (teeth bared by parted lips are a few per cent of the skull's surface);
/// a holder meets the air on its whole outer side, about half its surface.
const MAX_EXPOSED_FRACTION: f64 = 0.25;

/// The dense (≥ `threshold` HU) pieces of `kept` (6-connected) of at least `min_voxels` whose
/// surface meets the air connected to the volume's border over more than
/// [`MAX_EXPOSED_FRACTION`] of its faces, and how many such pieces. (An object's partial-volume rim of lighter values stays:
/// a thin shell with air behind, which the range scan passes.)
fn exposed_dense_pieces(vol: &Volume, kept: &[bool], threshold: f64, min_voxels: f64) -> (Vec<bool>, usize) {
    let dims = vol.dims;
    let n = kept.len();
    let dense: Vec<bool> = (0..n).map(|i| kept[i] && vol.data.get_f64(i) >= threshold).collect();
    let air: Vec<bool> = kept.iter().map(|k| !k).collect();
    let (air_label, air_sizes) = voxel_components(&air, dims);
    let mut outside = vec![false; air_sizes.len() + 1];
    let on_border = |v: usize| {
        let (i, j, k) = (v % dims[0], (v / dims[0]) % dims[1], v / (dims[0] * dims[1]));
        i == 0 || j == 0 || k == 0 || i + 1 == dims[0] || j + 1 == dims[1] || k + 1 == dims[2]
    };
    for v in (0..n).filter(|&v| air[v] && on_border(v)) {
        outside[air_label[v] as usize] = true;
    }
    let out_air = |v: usize| air[v] && outside[air_label[v] as usize];
    let (label, sizes) = voxel_components(&dense, dims);
    let (mut faces, mut bare) = (vec![0usize; sizes.len() + 1], vec![0usize; sizes.len() + 1]);
    for v in (0..n).filter(|&v| dense[v]) {
        for w in neighbours(v, dims) {
            if !dense[w] {
                faces[label[v] as usize] += 1;
                bare[label[v] as usize] += usize::from(out_air(w));
            }
        }
    }
    let object: Vec<bool> = (0..=sizes.len())
        .map(|c| {
            c > 0 && sizes[c - 1] as f64 >= min_voxels && bare[c] as f64 > MAX_EXPOSED_FRACTION * faces[c].max(1) as f64
        })
        .collect();
    let pieces = object.iter().filter(|o| **o).count();
    ((0..n).map(|v| dense[v] && object[label[v] as usize]).collect(), pieces)
}

/// The 6-neighbours of voxel `v` inside the grid.
fn neighbours(v: usize, dims: [usize; 3]) -> impl Iterator<Item = usize> {
    let (i, j, k) = (v % dims[0], (v / dims[0]) % dims[1], v / (dims[0] * dims[1]));
    let (sx, sy) = (1, dims[0]);
    let sz = dims[0] * dims[1];
    [
        (i > 0).then(|| v - sx),
        (i + 1 < dims[0]).then(|| v + sx),
        (j > 0).then(|| v - sy),
        (j + 1 < dims[1]).then(|| v + sy),
        (k > 0).then(|| v - sz),
        (k + 1 < dims[2]).then(|| v + sz),
    ]
    .into_iter()
    .flatten()
}

/// Separable box erosion (`dilate` false: all within the box) or dilation (any within it).
fn box_filter(m: &[bool], dims: [usize; 3], r: [usize; 3], dilate: bool) -> Vec<bool> {
    let mut cur = m.to_vec();
    let strides = [1, dims[0], dims[0] * dims[1]];
    for axis in 0..3 {
        if r[axis] == 0 {
            continue;
        }
        let (len, st) = (dims[axis], strides[axis]);
        let mut next = cur.clone();
        for base in 0..cur.len() {
            // Visit each line once, from its first voxel.
            if (base / st) % len != 0 {
                continue;
            }
            // Running count of set voxels in the window.
            let at = |k: usize| cur[base + k * st];
            let mut count = 0usize;
            for k in 0..=r[axis].min(len - 1) {
                count += at(k) as usize;
            }
            for k in 0..len {
                let lo = k.saturating_sub(r[axis]);
                let hi = (k + r[axis]).min(len - 1);
                let width = hi - lo + 1;
                next[base + k * st] = if dilate { count > 0 } else { count == width && width == 2 * r[axis] + 1 };
                // Slide: drop lo (if it leaves), add hi + 1.
                if k >= r[axis] {
                    count -= at(k - r[axis]) as usize;
                }
                if k + r[axis] + 1 < len {
                    count += at(k + r[axis] + 1) as usize;
                }
            }
        }
        cur = next;
    }
    cur
}

/// 6-connected components of `m`: label per voxel (0 outside, 1.. inside) and sizes.
pub(crate) fn voxel_components(m: &[bool], dims: [usize; 3]) -> (Vec<u32>, Vec<usize>) {
    let mut label = vec![0u32; m.len()];
    let mut sizes = vec![];
    let mut stack = vec![];
    for seed in 0..m.len() {
        if !m[seed] || label[seed] != 0 {
            continue;
        }
        let id = sizes.len() as u32 + 1;
        label[seed] = id;
        stack.push(seed);
        let mut size = 0;
        while let Some(v) = stack.pop() {
            size += 1;
            for w in neighbours(v, dims) {
                if m[w] && label[w] == 0 {
                    label[w] = id;
                    stack.push(w);
                }
            }
        }
        sizes.push(size);
    }
    (label, sizes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 40 × 40 × 20 mm³ block: a "head" ball of radius 12 mm at (20, 18, 10), a "holder" slab
    /// behind it at y 34..38 touching the head through a 1-voxel bridge, and a separate "couch"
    /// bar at y 39 (1 mm voxels).
    fn scene() -> (Volume, Vec<bool>) {
        let dims = [40, 40, 20];
        let mut data = vec![-1000i16; 40 * 40 * 20];
        let mut head = vec![false; data.len()];
        for k in 0..20 {
            for j in 0..40 {
                for i in 0..40 {
                    let idx = i + 40 * (j + 40 * k);
                    let r = ((i as f64 - 20.0).powi(2) + (j as f64 - 18.0).powi(2) + (k as f64 - 10.0).powi(2)).sqrt();
                    if r <= 12.0 {
                        data[idx] = if r < 9.0 { 40 } else { 700 };
                        head[idx] = true;
                    } else if (34..38).contains(&j) && (8..32).contains(&i) {
                        data[idx] = 500;
                    } else if j == 39 {
                        data[idx] = 200;
                    }
                }
            }
        }
        // The bridge: a thin post from the head's back (y = 30) to the holder.
        for j in 30..34 {
            data[20 + 40 * (j + 40 * 10)] = 500;
        }
        (Volume { dims, spacing_mm: [1.0; 3], origin_mm: [0.0; 3], data: VoxelData::I16(data) }, head)
    }

    #[test]
    fn a_holder_touching_the_head_and_a_separate_couch_are_removed_and_the_head_is_kept() {
        let (v, head) = scene();
        let p = CleanCtParams { opening_mm: 4.0, dense_threshold_hu: None, ..Default::default() };
        let (c, rep) = remove_objects(&v, &p).unwrap();
        for (i, &h) in head.iter().enumerate() {
            let bridge = i % 40 == 20 && (i / 1600) == 10 && (30..33).contains(&((i / 40) % 40));
            if h || bridge {
                assert_eq!(c.data.get_f64(i), v.data.get_f64(i), "head voxel {i} changed");
            } else {
                assert_eq!(c.data.get_f64(i), -1000.0, "object voxel {i} left");
            }
        }
        let holder = 4 * 24 * 20;
        let couch = 40 * 20;
        // The bridge's stub within 2 × 4 mm of the head's core stays (y = 30, 31, 32).
        assert_eq!(rep.removed_voxels, holder + couch + 1, "holder, couch and the bridge's end");
        assert_eq!(rep.removed_pieces, 2);
        assert!((rep.removed_ml - rep.removed_voxels as f64 / 1000.0).abs() < 1e-12);
    }

    #[test]
    fn without_the_dense_test_a_touching_holder_stays_and_empty_tissue_is_refused() {
        let (v, _) = scene();
        let p = CleanCtParams { dense_threshold_hu: None, ..Default::default() };
        let (_, rep) = remove_objects(&v, &p).unwrap();
        assert_eq!(rep.removed_pieces, 1, "only the couch is apart from the head");
        let air = Volume { data: VoxelData::I16(vec![-1000; 8]), dims: [2, 2, 2], ..v };
        assert!(remove_objects(&air, &CleanCtParams::default()).unwrap_err().to_string().contains("no tissue"));
    }

    /// A skull (a 700 HU shell) wrapped in 3 mm of scalp, resting in a 500 HU cradle that touches
    /// the scalp over its whole inner side (no opening separates them), with a 1 ml dense bead
    /// bared beside the face (a crown between parted lips): the cradle goes, the skull, the scalp
    /// and the bead stay.
    #[test]
    fn a_dense_holder_pressed_on_the_scalp_goes_and_bone_and_a_small_bared_piece_stay() {
        let dims = [60, 60, 30];
        let (c0, c1) = (30.0, 28.0);
        let mut data = vec![-1000i16; dims[0] * dims[1] * dims[2]];
        let mut truth = vec![0u8; data.len()]; // 1 anatomy, 2 holder
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let idx = i + dims[0] * (j + dims[1] * k);
                    let r = (i as f64 - c0).hypot(j as f64 - c1);
                    if r <= 20.0 {
                        data[idx] = if r < 14.0 {
                            40
                        } else if r < 17.0 {
                            700
                        } else {
                            30
                        };
                        truth[idx] = 1;
                    } else if r <= 24.0 && (j as f64) > c1 + 4.0 {
                        data[idx] = 500;
                        truth[idx] = 2;
                    }
                }
            }
        }
        // The bead: 1 mm³ voxels, 10 × 10 × 10 = 1 ml, standing on the face's front (y = 8..10).
        for k in 10..20 {
            for j in 0..10 {
                for i in 25..35 {
                    let idx = i + dims[0] * (j + dims[1] * k);
                    if truth[idx] == 0 {
                        data[idx] = 900;
                        truth[idx] = 1;
                    }
                }
            }
        }
        let v = Volume { dims, spacing_mm: [1.0; 3], origin_mm: [0.0; 3], data: VoxelData::I16(data) };
        let (c, rep) = remove_objects(&v, &CleanCtParams::default()).unwrap();
        for (i, &t) in truth.iter().enumerate() {
            match t {
                1 => assert_eq!(c.data.get_f64(i), v.data.get_f64(i), "anatomy voxel {i} changed"),
                2 => assert_eq!(c.data.get_f64(i), -1000.0, "holder voxel {i} left"),
                _ => {}
            }
        }
        assert_eq!(rep.dense_objects, 1);
        let holder = truth.iter().filter(|&&t| t == 2).count() as f64 / 1000.0;
        assert!((rep.dense_ml - holder).abs() < 1e-9, "{} ml vs the cradle's {holder} ml", rep.dense_ml);
    }
}
