//! Re-indexing voxel grids so that they are axis-aligned with LPS and have positive spacing.
//!
//! Files store a grid whose axes point along arbitrary world directions (NIfTI affines, DICOM
//! ImageOrientationPatient, MetaImage TransformMatrix). [`Volume`] needs +i = +x (patient
//! left), +j = +y (posterior), +k = +z (superior). When each file axis points (within
//! [`AXIS_TOLERANCE`]) along a world axis, the grid is a signed permutation of an LPS grid and
//! can be re-indexed exactly, without resampling. Oblique grids are rejected.

use std::path::Path;

use crate::error::{Error, Result};
use crate::types::{Volume, VoxelData};

/// Largest off-axis component (of a unit axis direction) still treated as axis-aligned.
pub const AXIS_TOLERANCE: f64 = 1e-3;

/// Builds an LPS [`Volume`] from file-order samples.
///
/// `dir_lps[a]` is the LPS world direction of file axis `a` (need not be unit length: its norm
/// times `spacing_mm[a]` is the step), `p0_lps_mm` the world position of file voxel (0, 0, 0).
pub(crate) fn reorient_to_lps(
    data: VoxelData,
    dims: [usize; 3],
    dir_lps: [[f64; 3]; 3],
    spacing_mm: [f64; 3],
    p0_lps_mm: [f64; 3],
    path: &Path,
) -> Result<Volume> {
    let mut world_axis = [0usize; 3];
    let mut flip = [false; 3];
    let mut step = [0f64; 3];
    for a in 0..3 {
        let d = dir_lps[a];
        let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(Error::format(path, format!("orientation of file axis {a} is degenerate: {d:?}")));
        }
        let u = [d[0] / norm, d[1] / norm, d[2] / norm];
        let w = (0..3).max_by(|&x, &y| u[x].abs().total_cmp(&u[y].abs())).unwrap_or(0);
        let off_axis = (0..3).filter(|&x| x != w).map(|x| u[x].abs()).fold(0.0, f64::max);
        if off_axis > AXIS_TOLERANCE {
            return Err(Error::format(
                path,
                format!(
                    "file axis {a} is oblique (direction {u:?} in LPS); only axis-aligned grids are \
                     supported: resample the volume to an axis-aligned grid first"
                ),
            ));
        }
        world_axis[a] = w;
        flip[a] = u[w] < 0.0;
        step[a] = norm * spacing_mm[a];
        if !(step[a].is_finite() && step[a] > 0.0) {
            return Err(Error::format(
                path,
                format!("voxel spacing along file axis {a} must be positive, got {}", step[a]),
            ));
        }
    }
    if world_axis[0] == world_axis[1] || world_axis[1] == world_axis[2] || world_axis[0] == world_axis[2] {
        return Err(Error::format(
            path,
            format!("file axes map onto the same world axis ({world_axis:?}); orientation is singular"),
        ));
    }
    let mut out_dims = [0usize; 3];
    let mut out_spacing = [0f64; 3];
    let mut origin = p0_lps_mm;
    for a in 0..3 {
        let w = world_axis[a];
        out_dims[w] = dims[a];
        out_spacing[w] = step[a];
        if flip[a] {
            origin[w] -= step[a] * (dims[a] - 1) as f64;
        }
    }
    if origin.iter().any(|o| !o.is_finite()) {
        return Err(Error::format(path, format!("volume origin is not finite: {origin:?}")));
    }
    let identity = world_axis == [0, 1, 2] && flip == [false; 3];
    let data = if identity {
        data
    } else {
        // out voxel o ↔ file voxel f with f[a] = o[w(a)] (or its mirror when flipped).
        let map = |o: [usize; 3]| -> usize {
            let mut f = [0usize; 3];
            for a in 0..3 {
                let x = o[world_axis[a]];
                f[a] = if flip[a] { dims[a] - 1 - x } else { x };
            }
            f[0] + dims[0] * (f[1] + dims[1] * f[2])
        };
        match data {
            VoxelData::I16(v) => VoxelData::I16(permute(&v, out_dims, map)),
            VoxelData::F32(v) => VoxelData::F32(permute(&v, out_dims, map)),
        }
    };
    let vol = Volume { dims: out_dims, spacing_mm: out_spacing, origin_mm: origin, data };
    vol.sanity_check().map_err(|m| Error::format(path, m))?;
    Ok(vol)
}

fn permute<T: Copy>(src: &[T], out_dims: [usize; 3], map: impl Fn([usize; 3]) -> usize) -> Vec<T> {
    let mut out = Vec::with_capacity(src.len());
    for k in 0..out_dims[2] {
        for j in 0..out_dims[1] {
            for i in 0..out_dims[0] {
                out.push(src[map([i, j, k])]);
            }
        }
    }
    out
}

/// Mirrors the voxel order along the chosen axes, keeping `dims`, `spacing_mm` and `origin_mm`.
///
/// This relabels anatomy (voxel `i` becomes voxel `n − 1 − i`); use it to correct files whose
/// orientation metadata is wrong, not to change coordinate conventions.
pub fn flip_volume_axes(vol: &Volume, flip: [bool; 3]) -> Result<Volume> {
    vol.sanity_check().map_err(Error::InvalidInput)?;
    let d = vol.dims;
    let map = |o: [usize; 3]| -> usize {
        let f: [usize; 3] = std::array::from_fn(|a| if flip[a] { d[a] - 1 - o[a] } else { o[a] });
        f[0] + d[0] * (f[1] + d[1] * f[2])
    };
    let data = match &vol.data {
        VoxelData::I16(v) => VoxelData::I16(permute(v, d, map)),
        VoxelData::F32(v) => VoxelData::F32(permute(v, d, map)),
    };
    Ok(Volume { dims: vol.dims, spacing_mm: vol.spacing_mm, origin_mm: vol.origin_mm, data })
}
