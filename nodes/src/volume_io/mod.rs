//! Volume readers and writers: NIfTI-1, MetaImage, DICOM series, headerless raw.
//!
//! Every reader returns a [`Volume`] in the crate's convention: LPS world frame in mm (+x patient
//! left, +y posterior, +z superior), axis-aligned grid with positive `spacing_mm`, `origin_mm` =
//! centre of voxel (0, 0, 0), x fastest. Files whose axes point elsewhere are re-indexed
//! (permutation and mirroring, never resampling); oblique grids are rejected. Integer data whose
//! scaled values are integers in i16 range stay [`VoxelData::I16`](crate::VoxelData::I16) (CT in HU); everything else
//! becomes [`VoxelData::F32`](crate::VoxelData::F32). NaN or infinite voxels are a [`Error::Format`].
//!
//! | format | read | write | orientation handling |
//! |---|---|---|---|
//! | NIfTI-1 `.nii`, `.nii.gz`, `.hdr`/`.img` | [`read_nifti`] (crate `nifti`) | [`write_nifti`] | RAS affine → LPS: x and y negated (see [`nifti_io`]) |
//! | MetaImage `.mhd`/`.mha` (+ `.raw`/`.zraw`) | [`read_metaimage`] | [`write_metaimage`] | already LPS; TransformMatrix applied |
//! | DICOM series folder | [`read_dicom_series_dir`], [`read_dicom_series`] | — | IOP/IPP (LPS); sorted by position along the normal |
//! | raw (one file, or numbered slice files) | [`read_raw`], [`read_raw_slices`] | [`write_raw`] | file order, then [`RawParams::flip_axes`] |
//!
//! [`read_volume`] dispatches on the path. Errors name the file last.
//!
//! Data note (checked by the tests against DICOM positions): the shared `headsq_hu.nii.gz` and
//! `cthead_hu.nii.gz` carry a naive diagonal RAS affine on data stored in the raw slice order, so
//! read per the NIfTI standard they come out mirrored in x, y and z relative to the DICOM
//! series: `nifti[i, j, k] = dicom[nx−1−i, ny−1−j, nz−1−k]`. Use [`flip_volume_axes`] with
//! `[true, true, true]` to correct them.

pub mod ct_kit;
mod dicom_assemble;
pub mod dicom_kit;
pub mod dicom_series;
pub mod metaimage;
pub mod nifti_io;
pub mod orient;
mod params;
pub mod raw;
mod resample;
pub(crate) mod samples;

#[cfg(test)]
mod dicom_folder_tests;
#[cfg(test)]
pub(crate) mod tests;

use std::path::Path;

pub use self::dicom_series::{
    is_dicom_file, read_dicom_series, read_dicom_series_dir, read_dicom_series_dir_with, read_dicom_series_with,
    DicomReadOptions,
};
pub use self::metaimage::{read_metaimage, write_metaimage};
pub use self::nifti_io::{read_nifti, write_nifti};
pub use self::orient::flip_volume_axes;
pub use self::params::{Axis, ReadVolumeParams, UnevenSlices, WriteVolumeParams};
pub use self::raw::{numbered_slice_files, read_raw, read_raw_slices, write_raw, RawDtype, RawParams};
pub use self::resample::{resample, ResampleParams};
use crate::error::{Error, Result};
use crate::types::Volume;

/// Reads a volume, choosing the format from the path.
///
/// * a folder: a DICOM series if it holds DICOM files, else numbered raw slice files
///   (`hint` required, see [`numbered_slice_files`]);
/// * `.nii`, `.nii.gz`, `.hdr`, `.img` (reads the sibling `.hdr`): NIfTI;
/// * `.mhd`, `.mha`: MetaImage;
/// * a file with the DICOM magic: a single-slice volume;
/// * any other file: raw, which needs `hint`.
pub fn read_volume(path: &Path, hint: Option<&RawParams>) -> Result<Volume> {
    read_volume_with(path, hint, &DicomReadOptions::default()).map(|(v, _)| v)
}

/// As [`read_volume`], with the DICOM reader's options, and its notes on what it chose or
/// corrected ([`read_dicom_series_with`]); other formats have no notes.
pub fn read_volume_with(
    path: &Path,
    hint: Option<&RawParams>,
    dicom: &DicomReadOptions,
) -> Result<(Volume, Vec<String>)> {
    let plain = |v: Result<Volume>| v.map(|v| (v, vec![]));
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        let has_dicom = std::fs::read_dir(path)
            .map_err(|e| Error::io(path, e))?
            .filter_map(|e| e.ok())
            .any(|e| e.path().is_file() && is_dicom_file(&e.path()));
        if has_dicom {
            return read_dicom_series_dir_with(path, dicom);
        }
        let Some(params) = hint else {
            return Err(Error::format(
                path,
                "folder holds no DICOM files; for raw slice files pass RawParams (dims, spacing, dtype)",
            ));
        };
        return plain(read_raw_slices(&numbered_slice_files(path)?, params));
    }
    let name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    let ends = |s: &str| name.ends_with(s);
    if ends(".nii") || ends(".nii.gz") || ends(".hdr") || ends(".hdr.gz") {
        return plain(read_nifti(path));
    }
    if ends(".img") || ends(".img.gz") {
        // NIfTI pair: the header file carries the geometry.
        let s = path.to_string_lossy();
        let cut = s.len() - if ends(".img") { 4 } else { 7 };
        return plain(read_nifti(Path::new(&format!("{}.hdr", &s[..cut]))));
    }
    if ends(".mhd") || ends(".mha") {
        return plain(read_metaimage(path));
    }
    if is_dicom_file(path) {
        return read_dicom_series_with(&[path.to_path_buf()], dicom);
    }
    match hint {
        Some(params) => plain(read_raw(path, params)),
        None => Err(Error::format(
            path,
            "unknown volume format (expected .nii, .nii.gz, .mhd, .mha, DICOM); for raw data pass RawParams",
        )),
    }
}
