//! The CT turned into the head's frame: the pitch of [`super::pose`] undone about the left–right
//! axis through the nose tip, resampled trilinearly on the input's spacing. Only the slices the
//! scan covers over the whole face survive (the face from 5 mm before the nose tip to
//! [`FACE_DEPTH_MM`] behind it): beyond them a turned slice would leave the scanned volume at the
//! front and show air where tissue is, a false skin. Behind the face the turned grid may leave the
//! scan; those samples are air.

use rayon::prelude::*;

use super::pose::HeadPose;
use crate::error::{Error, Result};
use crate::volume_io::samples::f32_to_voxels;
use crate::{Transform, Volume};

/// The depth of the face behind the nose tip that the turned volume keeps whole, mm.
const FACE_DEPTH_MM: f64 = 100.0;

/// CT value of the samples outside the scan, HU (air).
const AIR_HU: f32 = -1000.0;

/// The map from the scanner's frame to the head's: the pitch undone about `pose.centre_mm`.
pub fn head_from_scanner(pose: &HeadPose) -> Transform {
    // Undoing a nose-up pitch turns the face down by it: with θ = −pitch, in (y, z) about the
    // centre y′ = c·y + s·z, z′ = −s·y + c·z (anterior is −y in LPS; θ > 0 lifts the front).
    let (s, c) = (-pose.pitch_deg).to_radians().sin_cos();
    let o = pose.centre_mm;
    let m = [[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]];
    let mut t = [[0.0; 4]; 4];
    for r in 0..3 {
        t[r][..3].copy_from_slice(&m[r]);
        t[r][3] = o[r] - (0..3).map(|k| m[r][k] * o[k]).sum::<f64>();
    }
    t[3][3] = 1.0;
    Transform { matrix: t, label: Some(format!("head from scanner: pitch {:.1}° undone", pose.pitch_deg)) }
}

/// `vol` resampled in the head's frame of `pose`, and the map from the scanner to that frame.
pub fn align_volume(vol: &Volume, pose: &HeadPose) -> Result<(Volume, Transform)> {
    vol.sanity_check().map_err(Error::invalid)?;
    let fwd = head_from_scanner(pose);
    if pose.pitch_deg == 0.0 {
        return Ok((vol.clone(), fwd));
    }
    let back = fwd.inverse().expect("a rotation is invertible");
    let sp = vol.spacing_mm;
    let lo: [f64; 3] = vol.origin_mm;
    let hi: [f64; 3] = std::array::from_fn(|a| lo[a] + sp[a] * (vol.dims[a] - 1) as f64);
    // The turned grid's y range: every corner of the scan in the head's frame.
    let corners: Vec<[f64; 3]> = (0..8)
        .map(|n| std::array::from_fn(|a| if n >> a & 1 == 0 { lo[a] } else { hi[a] }))
        .map(|p| fwd.apply(p))
        .collect();
    let y_range = corners.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |r, p| (r.0.min(p[1]), r.1.max(p[1])));
    // The z′ range over which the face's band of y′ maps inside the scan's z at both band ends.
    let (s, c) = (-pose.pitch_deg).to_radians().sin_cos();
    let o = pose.centre_mm;
    let (mut z_lo, mut z_hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for y in [o[1] - 5.0, o[1] + FACE_DEPTH_MM] {
        // Scanner z of (y′, z′) = o_z + s·(y′ − o_y) + c·(z′ − o_z).
        let base = o[2] + s * (y - o[1]);
        z_lo = z_lo.max(o[2] + (lo[2] - base) / c);
        z_hi = z_hi.min(o[2] + (hi[2] - base) / c);
    }
    if z_hi - z_lo < 2.0 * sp[2] {
        return Err(Error::invalid(format!(
            "turned by the head's pitch of {:.1}°, no slice of the face stays inside the scan's z range [{:.1}, {:.1}] mm",
            pose.pitch_deg, lo[2], hi[2]
        )));
    }
    let count = |a: f64, b: f64, step: f64| ((b - a) / step + 1e-9).floor() as usize + 1;
    let dims = [vol.dims[0], count(y_range.0, y_range.1, sp[1]), count(z_lo, z_hi, sp[2])];
    let origin = [lo[0], y_range.0, z_lo];
    crate::volume_io::samples::n_voxels_checked(dims, std::path::Path::new("head-aligned volume"))?;
    let plane = dims[0] * dims[1];
    let mut out = vec![AIR_HU; plane * dims[2]];
    out.par_chunks_mut(plane).enumerate().for_each(|(k, slab)| {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let p = [origin[0] + sp[0] * i as f64, origin[1] + sp[1] * j as f64, origin[2] + sp[2] * k as f64];
                if let Some(v) = vol.sample_mm(back.apply(p)) {
                    slab[i + dims[0] * j] = v as f32;
                }
            }
        }
    });
    Ok((Volume { dims, spacing_mm: sp, origin_mm: origin, data: f32_to_voxels(out) }, fwd))
}
