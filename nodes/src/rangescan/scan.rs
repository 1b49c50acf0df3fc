//! Ray casting of the simulated cylindrical range scan.

use super::canny::canny_edges;
use super::RangeScanParams;
use crate::error::{Error, Result};
use crate::{HeightField, Volume};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Face and skull height fields on one (φ, z) grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RangeScan {
    /// Skin radius r(φ, z) in mm; NaN where the ray met no tissue.
    pub face: HeightField,
    /// Skull radius r(φ, z) in mm; `min(min_radius_mm, face)` where no bone was met, NaN where
    /// there is no face sample.
    pub skull: HeightField,
    /// Per sample (same layout): the skull radius is the `min_radius_mm` fallback.
    pub no_bone: Vec<bool>,
    /// Skin samples taken at the first tissue crossing because no edge lay within
    /// `max_edge_gap_px` of it ([`RangeScanParams::max_edge_gap_px`]).
    pub n_edge_fallback: usize,
}

/// One slice's rays: skin radii, skull radii, no-bone flags, skin samples at the first crossing.
type SliceRays = (Vec<f64>, Vec<f64>, Vec<bool>, usize);

/// Slice indices to scan, ascending in z.
fn slices(vol: &Volume, p: &RangeScanParams) -> Result<Vec<usize>> {
    let ks: Vec<usize> = (0..vol.dims[2])
        .filter(|&k| {
            let z = vol.origin_mm[2] + vol.spacing_mm[2] * k as f64;
            p.z_min_mm.is_none_or(|a| z >= a - 1e-9) && p.z_max_mm.is_none_or(|b| z <= b + 1e-9)
        })
        .collect();
    let ks: Vec<usize> = ks.into_iter().step_by(p.slice_step).collect();
    if ks.is_empty() {
        return Err(Error::invalid(format!(
            "no slice lies in z range [{:?}, {:?}] mm (volume z from {} mm, {} slices of {} mm)",
            p.z_min_mm, p.z_max_mm, vol.origin_mm[2], vol.dims[2], vol.spacing_mm[2]
        )));
    }
    Ok(ks)
}

/// Centroid (x, y) in mm of the voxels ≥ `skin_threshold_hu` in the middle third of `ks`.
fn default_axis(vol: &Volume, ks: &[usize], thr: f64) -> Result<[f64; 2]> {
    let n = ks.len();
    centroid_xy(vol, &ks[n / 3..(2 * n).div_ceil(3).max(n / 3 + 1)], thr)
}

/// Centroid (x, y) in mm of the voxels ≥ `thr` HU in the slices with z in [`z_lo`, `z_hi`] mm: an
/// axis placed by anatomy (e.g. the face from the chin to the nose tip) rather than by how much of
/// the head the scan holds.
pub fn tissue_centroid_xy(vol: &Volume, z_lo: f64, z_hi: f64, thr: f64) -> Result<[f64; 2]> {
    let ks: Vec<usize> = (0..vol.dims[2])
        .filter(|&k| (z_lo..=z_hi).contains(&(vol.origin_mm[2] + vol.spacing_mm[2] * k as f64)))
        .collect();
    centroid_xy(vol, &ks, thr)
}

fn centroid_xy(vol: &Volume, mid: &[usize], thr: f64) -> Result<[f64; 2]> {
    let (mut sx, mut sy, mut c) = (0.0, 0.0, 0usize);
    for &k in mid {
        for j in 0..vol.dims[1] {
            for i in 0..vol.dims[0] {
                if vol.at(i, j, k) >= thr {
                    let w = vol.world_mm([i as f64, j as f64, k as f64]);
                    sx += w[0];
                    sy += w[1];
                    c += 1;
                }
            }
        }
    }
    if c == 0 {
        return Err(Error::invalid(format!(
            "no voxel ≥ skin_threshold_hu {thr} in the slices that place the axis, so it cannot be placed; \
             lower the threshold or set axis_xy_mm"
        )));
    }
    Ok([sx / c as f64, sy / c as f64])
}

/// One slice's image and edge maps.
struct Slice {
    w: usize,
    h: usize,
    img: Vec<f64>,
    skin_edge: Vec<bool>,
    bone_edge: Vec<bool>,
}

impl Slice {
    fn new(vol: &Volume, k: usize, p: &RangeScanParams) -> Self {
        let (w, h) = (vol.dims[0], vol.dims[1]);
        let img: Vec<f64> = (0..w * h).map(|i| vol.at(i % w, i / w, k)).collect();
        let sp = [vol.spacing_mm[0], vol.spacing_mm[1]];
        let window = |win: [f64; 2]| img.iter().map(|v| v.clamp(win[0], win[1])).collect::<Vec<_>>();
        let edges =
            |win| canny_edges(&window(win), w, h, sp, p.canny_sigma_px, p.canny_low_hu_per_mm, p.canny_high_hu_per_mm);
        Slice { w, h, skin_edge: edges(p.skin_window_hu), bone_edge: edges(p.bone_window_hu), img }
    }
    /// Bilinear sample at pixel coordinates; `None` outside the pixel-centre hull.
    fn sample(&self, u: f64, v: f64) -> Option<f64> {
        if !(u >= 0.0 && v >= 0.0 && u <= (self.w - 1) as f64 && v <= (self.h - 1) as f64) {
            return None;
        }
        let (i, j) =
            ((u.floor() as usize).min(self.w.saturating_sub(2)), (v.floor() as usize).min(self.h.saturating_sub(2)));
        let (fu, fv) = (u - i as f64, v - j as f64);
        let g = |a: usize, b: usize| self.img[(a).min(self.w - 1) + self.w * (b).min(self.h - 1)];
        Some(
            (1.0 - fu) * (1.0 - fv) * g(i, j)
                + fu * (1.0 - fv) * g(i + 1, j)
                + (1.0 - fu) * fv * g(i, j + 1)
                + fu * fv * g(i + 1, j + 1),
        )
    }
    fn edge_near(&self, edges: &[bool], u: f64, v: f64, reach: usize) -> bool {
        let (ci, cj) = (u.round() as isize, v.round() as isize);
        let r = reach as isize;
        for j in cj - r..=cj + r {
            for i in ci - r..=ci + r {
                if i >= 0
                    && j >= 0
                    && (i as usize) < self.w
                    && (j as usize) < self.h
                    && edges[i as usize + self.w * j as usize]
                {
                    return true;
                }
            }
        }
        false
    }
}

/// Runs the simulated cylindrical range scan (see the [module docs](super)).
///
/// Errors on invalid params, an inconsistent volume, an empty z range, or a volume with no
/// tissue to place the default axis.
pub fn range_scan(vol: &Volume, p: &RangeScanParams) -> Result<RangeScan> {
    p.validate()?;
    vol.sanity_check().map_err(Error::invalid)?;
    if vol.dims[0] < 2 || vol.dims[1] < 2 {
        return Err(Error::invalid(format!("range scan needs slices of at least 2×2 pixels, got {:?}", vol.dims)));
    }
    let ks = slices(vol, p)?;
    let axis = match p.axis_xy_mm {
        Some(a) => a,
        None => default_axis(vol, &ks, p.skin_threshold_hu)?,
    };
    let n_phi = p.n_angles;
    let phi0 = p.phi_min_deg.to_radians();
    let dphi = p.dphi_rad();
    let (sx, sy) = (vol.spacing_mm[0], vol.spacing_mm[1]);
    let dr = p.ray_step_px * sx.min(sy);
    let max_gap = p.max_edge_gap_px * sx.min(sy);
    let max_shell = p.max_shell_mm;
    // Farthest in-plane corner of the image from the axis.
    let (x0, y0) = (vol.origin_mm[0], vol.origin_mm[1]);
    let (x1, y1) = (x0 + sx * (vol.dims[0] - 1) as f64, y0 + sy * (vol.dims[1] - 1) as f64);
    let r_max = [(x0, y0), (x0, y1), (x1, y0), (x1, y1)]
        .iter()
        .map(|&(x, y)| (x - axis[0]).hypot(y - axis[1]))
        .fold(0.0, f64::max);
    if !(axis[0] >= x0 && axis[0] <= x1 && axis[1] >= y0 && axis[1] <= y1) {
        return Err(Error::invalid(format!(
            "cylinder axis ({}, {}) mm lies outside the slice extent x [{x0}, {x1}], y [{y0}, {y1}] mm; \
             set axis_xy_mm inside the head",
            axis[0], axis[1]
        )));
    }
    let rows: Vec<SliceRays> = ks
        .par_iter()
        .map(|&k| {
            let s = Slice::new(vol, k, p);
            let mut face = vec![f64::NAN; n_phi];
            let mut skull = vec![f64::NAN; n_phi];
            let mut no_bone = vec![false; n_phi];
            let mut n_fallback = 0;
            for a in 0..n_phi {
                let phi = phi0 + a as f64 * dphi;
                let (dx, dy) = (phi.sin(), -phi.cos());
                let pix = |r: f64| ((axis[0] + r * dx - x0) / sx, (axis[1] + r * dy - y0) / sy);
                // Tissue at most `max_shell_mm` thick with air behind it (at least a millimetre,
                // so a noisy sample does not count) is a shell in front of the skin: a
                // radiotherapy mask, a cap, an ear's rim. `r` is the first sample inside it.
                let shell_at = |r: f64, thr: f64| {
                    if max_shell <= 0.0 {
                        return false;
                    }
                    let val = |r: f64| {
                        let (u, v) = pix(r);
                        s.sample(u, v)
                    };
                    let n_in = (max_shell / dr).ceil() as usize;
                    let n_gap = (1.0 / dr).ceil().max(1.0) as usize;
                    let Some(exit) = (1..=n_in).find(|&k| val(r - k as f64 * dr).is_some_and(|v| v < thr)) else {
                        return false;
                    };
                    (exit..exit + n_gap).all(|k| val(r - k as f64 * dr).is_some_and(|v| v < thr))
                };
                // March inward from `r_from` to `r_to`: the first upward crossing of `thr`, and the
                // first one that lies on an edge (refined by interpolation); shells are passed
                // through when `skip_shells`.
                let march = |r_from: f64, r_to: f64, thr: f64, edges: &[bool], skip_shells: bool| {
                    let (mut first, mut prev): (Option<f64>, Option<(f64, f64)>) = (None, None);
                    let n = ((r_from - r_to.max(0.0)) / dr).floor().max(0.0) as usize;
                    for step in 0..=n {
                        let r = r_from - step as f64 * dr;
                        let (u, v) = pix(r);
                        let Some(val) = s.sample(u, v) else {
                            prev = None;
                            continue;
                        };
                        if let Some((rp, vp)) = prev {
                            if vp < thr && val >= thr && !(skip_shells && shell_at(r, thr)) {
                                let rc = rp - (thr - vp) / (val - vp) * (rp - r);
                                first.get_or_insert(rc);
                                let (uc, vc) = pix(rc);
                                if s.edge_near(edges, uc, vc, p.edge_search_px) {
                                    return (first, Some(rc));
                                }
                            }
                        }
                        prev = Some((r, val));
                    }
                    (first, None)
                };
                let (first, on_edge) = march(r_max, 0.0, p.skin_threshold_hu, &s.skin_edge, true);
                // A ray that misses the skin's edge would take a deeper one (inside the mouth or
                // the nose) for skin: a spike. The first tissue crossing is the skin then.
                let skin = match (first, on_edge) {
                    (Some(f), Some(e)) if max_gap > 0.0 && f - e > max_gap => {
                        n_fallback += 1;
                        Some(f)
                    }
                    (Some(f), None) if max_gap > 0.0 => {
                        n_fallback += 1;
                        Some(f)
                    }
                    (_, e) => e,
                };
                let Some(skin) = skin else { continue };
                face[a] = skin;
                let (_, bone) = march(skin, p.min_radius_mm, p.bone_threshold_hu, &s.bone_edge, false);
                match bone {
                    Some(b) if b >= p.min_radius_mm => skull[a] = b,
                    _ => {
                        skull[a] = p.min_radius_mm.min(skin);
                        no_bone[a] = true;
                    }
                }
            }
            (face, skull, no_bone, n_fallback)
        })
        .collect();
    let hf = |r_mm: Vec<f64>| HeightField {
        n_phi,
        n_z: ks.len(),
        phi0_rad: phi0,
        dphi_rad: dphi,
        z0_mm: vol.origin_mm[2] + vol.spacing_mm[2] * ks[0] as f64,
        dz_mm: vol.spacing_mm[2] * p.slice_step as f64,
        axis_xy_mm: axis,
        r_mm,
    };
    let mut face = Vec::with_capacity(n_phi * ks.len());
    let mut skull = Vec::with_capacity(n_phi * ks.len());
    let mut no_bone = Vec::with_capacity(n_phi * ks.len());
    let mut n_edge_fallback = 0;
    for (f, s, n, nf) in rows {
        face.extend(f);
        skull.extend(s);
        no_bone.extend(n);
        n_edge_fallback += nf;
    }
    Ok(RangeScan { face: hf(face), skull: hf(skull), no_bone, n_edge_fallback })
}
