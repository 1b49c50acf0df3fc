//! Texture masks over the unrolled (φ, z) grid of a height field (THESIS §10, §18.3).

use crate::phantom::{HeadModel, PhantomParams, BSSO_Y_MM, GENIOPLASTY_Z_MM, LE_FORT_I_Z_MM};
use crate::{Error, HeightField, Result};
use std::path::Path;

/// Names of the masks [`phantom_masks`] returns, in order.
pub const PHANTOM_MASK_NAMES: [&str; 5] = ["rigid", "not_attached", "le_fort_i", "bsso", "genioplasty"];

/// Upper-jaw bone behind this coronal plane (mm, y) is not part of the Le Fort I segment
/// (pterygoid plates, skull base): the cut runs through the pterygomaxillary junction.
const LE_FORT_I_POSTERIOR_Y_MM: f64 = -30.0;
/// A skull sample belongs to a bone when that bone's signed distance is below this (mm)
/// somewhere on the first [`PROBE_DEPTH_MM`] of the ray inside the sample.
const NEAR_BONE_MM: f64 = 1.5;
/// Half-width (mm, |x| about the chin midline) of the genioplasty segment: the cut runs below
/// the mental foramina, which lie about 22 mm either side of the midline.
const GENIOPLASTY_HALF_WIDTH_MM: f64 = 22.0;
/// How deep below the skull sample the ray is probed for bone and teeth (mm).
const PROBE_DEPTH_MM: f64 = 3.0;

fn save_png(img: image::DynamicImage, path: &Path) -> Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    }
    img.save(path).map_err(|e| Error::format(path, format!("cannot write PNG: {e}")))
}

/// Writes r(φ, z) as an 8-bit grey PNG (`n_phi` wide, `n_z` high, highest z on top) for painting
/// masks over it: the valid radius range maps to 1..=255 (nearer the axis darker), NaN to 0.
/// Returns the (min, max) radius in mm.
pub fn write_heightfield_png8(hf: &HeightField, path: impl AsRef<Path>) -> Result<(f64, f64)> {
    check_grid(hf)?;
    let (lo, hi) = hf
        .r_mm
        .iter()
        .filter(|r| r.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| (a.min(r), b.max(r)));
    if !lo.is_finite() {
        return Err(Error::invalid("height field has no finite sample to draw"));
    }
    let scale = if hi > lo { 254.0 / (hi - lo) } else { 0.0 };
    let img = image::GrayImage::from_fn(hf.n_phi as u32, hf.n_z as u32, |x, y| {
        let r = hf.r(x as usize, hf.n_z - 1 - y as usize);
        image::Luma([if r.is_finite() { 1 + ((r - lo) * scale).round() as u8 } else { 0 }])
    });
    save_png(image::DynamicImage::ImageLuma8(img), path.as_ref())?;
    Ok((lo, hi))
}

/// Writes a mask (index `a + n_phi·s`) as an 8-bit grey PNG: white inside, black outside,
/// `n_phi` wide and `n_z` high with the highest z on top.
pub fn write_mask_png(mask: &[bool], n_phi: usize, n_z: usize, path: impl AsRef<Path>) -> Result<()> {
    if mask.len() != n_phi * n_z || n_phi == 0 || n_z == 0 {
        return Err(Error::invalid(format!("mask has {} samples for a {n_phi} × {n_z} grid", mask.len())));
    }
    let img = image::GrayImage::from_fn(n_phi as u32, n_z as u32, |x, y| {
        image::Luma([if mask[x as usize + n_phi * (n_z - 1 - y as usize)] { 255 } else { 0 }])
    });
    save_png(image::DynamicImage::ImageLuma8(img), path.as_ref())
}

/// Reads a painted mask: a grey or RGB(A) PNG `n_phi` wide and `n_z` high (highest z on top),
/// as written by [`write_heightfield_png8`]. A pixel is inside when its luminance, weighted by
/// its alpha, exceeds one half (THESIS §10.1: `mask > 0.5`), so white paint on black (or on a
/// transparent layer) marks the region. Returns one flag per sample, index `a + n_phi·s`.
pub fn read_mask_png(path: impl AsRef<Path>, n_phi: usize, n_z: usize) -> Result<Vec<bool>> {
    let path = path.as_ref();
    let img = image::open(path).map_err(|e| match e {
        image::ImageError::IoError(io) => Error::io(path, io),
        e => Error::format(path, format!("cannot read the mask PNG: {e}")),
    })?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    if (w, h) != (n_phi, n_z) {
        return Err(Error::format(
            path,
            format!(
                "mask `{}` is {w} × {h} pixels but the height-field grid is {n_phi} × {n_z} (n_phi wide × n_z high); \
                 paint on the image HeightFieldPng writes for this scan",
                path.display()
            ),
        ));
    }
    let la = img.to_luma_alpha16();
    let mut mask = vec![false; n_phi * n_z];
    for (x, y, p) in la.enumerate_pixels() {
        let v = f64::from(p.0[0]) / 65535.0 * f64::from(p.0[1]) / 65535.0;
        mask[x as usize + n_phi * (n_z - 1 - y as usize)] = v > 0.5;
    }
    Ok(mask)
}

fn check_grid(hf: &HeightField) -> Result<()> {
    if hf.n_phi == 0 || hf.n_z == 0 || hf.r_mm.len() != hf.n_phi * hf.n_z {
        return Err(Error::invalid(format!(
            "height field has {} samples for a {} × {} grid",
            hf.r_mm.len(),
            hf.n_phi,
            hf.n_z
        )));
    }
    if !(hf.dphi_rad.is_finite() && hf.dphi_rad != 0.0 && hf.dz_mm.is_finite() && hf.dz_mm != 0.0) {
        return Err(Error::invalid("height field grid steps must be finite and non-zero"));
    }
    Ok(())
}

/// A mask carried on the height-field port type: the grid of `grid` with r = 1 inside and 0
/// outside (so a viewer shows it as a depth image).
pub fn mask_heightfield(grid: &HeightField, mask: &[bool]) -> Result<HeightField> {
    check_grid(grid)?;
    if mask.len() != grid.r_mm.len() {
        return Err(Error::invalid(format!(
            "mask has {} samples for a {} × {} grid",
            mask.len(),
            grid.n_phi,
            grid.n_z
        )));
    }
    Ok(HeightField { r_mm: mask.iter().map(|&m| f64::from(u8::from(m))).collect(), ..grid.clone() })
}

/// The mask a [`mask_heightfield`] carries (r > 0.5 inside), checked against `grid`.
pub fn mask_of_heightfield(mask: &HeightField, grid: &HeightField) -> Result<Vec<bool>> {
    let same = mask.n_phi == grid.n_phi
        && mask.n_z == grid.n_z
        && mask.phi0_rad == grid.phi0_rad
        && mask.dphi_rad == grid.dphi_rad
        && mask.z0_mm == grid.z0_mm
        && mask.dz_mm == grid.dz_mm
        && mask.axis_xy_mm == grid.axis_xy_mm;
    if !same || mask.r_mm.len() != grid.r_mm.len() {
        return Err(Error::invalid(format!(
            "the mask's grid ({} × {}, φ0 {:.4} rad, z0 {:.2} mm) is not the height field's ({} × {}, φ0 {:.4} rad, z0 {:.2} mm): \
             compute the mask from the same RangeScan",
            mask.n_phi, mask.n_z, mask.phi0_rad, mask.z0_mm, grid.n_phi, grid.n_z, grid.phi0_rad, grid.z0_mm
        )));
    }
    Ok(mask.r_mm.iter().map(|&r| r > 0.5).collect())
}

/// The grid sample `(a, s)` whose ray a world point lies on (nearest sample in φ and z), or
/// `None` when the point is outside the grid or farther than a quarter step from every ray.
pub fn grid_sample_of(grid: &HeightField, p: [f64; 3]) -> Option<(usize, usize)> {
    let (phi, z, _) = grid.chart_of(p);
    let full = (grid.n_phi as f64 * grid.dphi_rad).abs() >= std::f64::consts::TAU - 1e-9;
    let mut ta = (phi - grid.phi0_rad) / grid.dphi_rad;
    let n = grid.n_phi as f64;
    if full {
        ta = ta.rem_euclid(n);
    } else {
        // atan2 is in (−π, π]; a grid may start below −π.
        let period = std::f64::consts::TAU / grid.dphi_rad.abs();
        for k in [-1.0, 1.0] {
            if !(-0.5..n - 0.5).contains(&ta) && (-0.5..n - 0.5).contains(&(ta + k * period)) {
                ta += k * period;
            }
        }
    }
    let ts = (z - grid.z0_mm) / grid.dz_mm;
    let (ra, rs) = (ta.round(), ts.round());
    if (ta - ra).abs() > 0.25 || (ts - rs).abs() > 0.25 {
        return None;
    }
    let a = if full { (ra as usize) % grid.n_phi } else { ra as usize };
    (ra >= 0.0 && rs >= 0.0 && a < grid.n_phi && (rs as usize) < grid.n_z).then_some((a, rs as usize))
}

/// The nodes among `ids` (positions `nodes`) whose grid sample is in `mask`: the §10.1 lookup
/// for meshes built on the grid (PrismsFromScan). A node that lies on no ray of the grid is an
/// error naming it, since the mask cannot say anything about it.
pub fn nodes_in_mask(nodes: &[[f64; 3]], ids: &[u32], grid: &HeightField, mask: &[bool]) -> Result<Vec<u32>> {
    check_grid(grid)?;
    if mask.len() != grid.n_phi * grid.n_z {
        return Err(Error::invalid(format!(
            "mask has {} samples for a {} × {} grid",
            mask.len(),
            grid.n_phi,
            grid.n_z
        )));
    }
    let mut out = vec![];
    for &n in ids {
        let p = *nodes
            .get(n as usize)
            .ok_or_else(|| Error::invalid(format!("node {n} is past the {} nodes", nodes.len())))?;
        let (a, s) = grid_sample_of(grid, p).ok_or_else(|| {
            let (phi, z, _) = grid.chart_of(p);
            Error::invalid(format!(
                "node {n} at {p:?} mm (φ = {phi:.4} rad, z = {z:.2} mm) lies on no ray of the {} × {} height-field grid: \
                 build the mesh from the same RangeScan (PrismsFromScan)",
                grid.n_phi, grid.n_z
            ))
        })?;
        if mask[a + grid.n_phi * s] {
            out.push(n);
        }
    }
    Ok(out)
}

/// z (mm) of the upper incisal point: the lowest upper-incisor point on the midline.
fn i_point_z(m: &HeadModel) -> Result<f64> {
    let mut best: Option<f64> = None;
    for iy in 0..=120 {
        let y = -110.0 + 0.25 * iy as f64;
        for iz in 0..=240 {
            let z = -90.0 + 0.25 * iz as f64;
            if m.in_tooth([0.0, y, z], true) {
                best = Some(best.map_or(z, |b: f64| b.min(z)));
                break;
            }
        }
    }
    best.ok_or_else(|| Error::Numerical("the phantom's upper incisors were not found on the midline".into()))
}

/// Default masks of the procedural phantom (THESIS §10.4, §18.3), one flag per skull sample,
/// decided from the phantom's analytic anatomy at the skull point `hf.point(φ, z, r)` and along
/// the first 3 mm of the ray below it:
///
/// * `not_attached` — the sample hits a tooth (upper or lower arch), widened by one grid sample:
///   the lips and cheeks lie on the teeth without being attached;
/// * `le_fort_i` — upper-jaw bone below [`LE_FORT_I_Z_MM`] and in front of y = −30 mm;
/// * `bsso` — mandible in front of [`BSSO_Y_MM`] and below the occlusal plane (upper incisal
///   point z − 1 mm), chin included (chin ⊂ mandible, §18.3);
/// * `genioplasty` — the part of `bsso` below [`GENIOPLASTY_Z_MM`] (shifted up by the
///   short-face deformity, which lifts the chin) and within 22 mm of the chin midline;
/// * `rigid` — every other sample with a finite skull radius: cranium, upper face above the
///   Le Fort I level, rami and posterior regions, and the no-bone fallback samples.
///
/// `rigid`, `not_attached`, `le_fort_i` and `bsso` partition the finite samples; `genioplasty`
/// ⊂ `bsso`. The cut levels are the undeformed phantom's constants in world coordinates; the
/// deformities move the bones (the mandible with a retrusion) but not the cut planes.
pub fn phantom_masks(skull: &HeightField, params: &PhantomParams) -> Result<Vec<(String, Vec<bool>)>> {
    params.validate()?;
    check_grid(skull)?;
    let m = HeadModel::new(params);
    let occlusal_z = i_point_z(&m)? - 1.0;
    let genio_z = GENIOPLASTY_Z_MM + params.short_face_mm;
    let (na, nz) = (skull.n_phi, skull.n_z);
    let n = na * nz;
    let mut tooth = vec![false; n];
    let mut le_fort = vec![false; n];
    let mut bsso = vec![false; n];
    let mut finite = vec![false; n];
    for s in 0..nz {
        for a in 0..na {
            let r = skull.r(a, s);
            let i = a + na * s;
            if !r.is_finite() {
                continue;
            }
            finite[i] = true;
            let (phi, z) = (skull.phi(a), skull.z(s));
            let (mut dm, mut du, mut t) = (f64::INFINITY, f64::INFINITY, false);
            for k in 0..=6 {
                let q = skull.point(phi, z, (r - 0.5 * k as f64 * PROBE_DEPTH_MM / 3.0).max(0.0));
                dm = dm.min(m.mandible_sdf(q));
                du = du.min(m.upper_bone_sdf(q));
                t |= m.in_tooth(q, true) || m.in_tooth(q, false);
            }
            let p = skull.point(phi, z, r);
            if t {
                tooth[i] = true;
            } else if dm < NEAR_BONE_MM && dm <= du {
                bsso[i] = p[1] < BSSO_Y_MM && z < occlusal_z;
            } else if du < NEAR_BONE_MM {
                le_fort[i] = z < LE_FORT_I_Z_MM && p[1] < LE_FORT_I_POSTERIOR_Y_MM;
            }
        }
    }
    // Widen the teeth by one sample (4-neighbourhood): the lip band.
    let mut not_attached = tooth.clone();
    for i in (0..n).filter(|&i| tooth[i]) {
        for j in grid_neighbours(i, na, nz) {
            not_attached[j] |= finite[j];
        }
    }
    for i in 0..n {
        if not_attached[i] {
            le_fort[i] = false;
            bsso[i] = false;
        }
    }
    let genioplasty: Vec<bool> = (0..n)
        .map(|i| {
            let p = skull.point(skull.phi(i % na), skull.z(i / na), skull.r_mm[i]);
            bsso[i] && p[2] < genio_z && (p[0] - params.chin_deviation_mm).abs() < GENIOPLASTY_HALF_WIDTH_MM
        })
        .collect();
    let rigid: Vec<bool> = (0..n).map(|i| finite[i] && !(not_attached[i] || le_fort[i] || bsso[i])).collect();
    Ok(vec![
        ("rigid".into(), rigid),
        ("not_attached".into(), not_attached),
        ("le_fort_i".into(), le_fort),
        ("bsso".into(), bsso),
        ("genioplasty".into(), genioplasty),
    ])
}

/// The 4-neighbours inside an `n_phi × n_z` grid of sample `i = a + n_phi·s` (no wrap-around).
pub fn grid_neighbours(i: usize, n_phi: usize, n_z: usize) -> impl Iterator<Item = usize> {
    let (a, s) = (i % n_phi, i / n_phi);
    [
        (a > 0).then(|| i - 1),
        (a + 1 < n_phi).then(|| i + 1),
        (s > 0).then(|| i - n_phi),
        (s + 1 < n_z).then(|| i + n_phi),
    ]
    .into_iter()
    .flatten()
}

/// The mask shrunk by `n` samples: a sample stays set only if every sample within `n`
/// 4-neighbour steps inside the grid is set (the grid's border does not erode it).
pub fn erode_mask(mut mask: Vec<bool>, n_phi: usize, n_z: usize, n: usize) -> Vec<bool> {
    for _ in 0..n {
        let prev = mask.clone();
        for i in (0..mask.len()).filter(|&i| prev[i]) {
            mask[i] = grid_neighbours(i, n_phi, n_z).all(|j| prev[j]);
        }
    }
    mask
}
