//! Headerless ("raw") volumes: one file, or one file per slice, described by [`RawParams`].
//!
//! Samples are read in file order (x fastest, then y, then slice) onto an LPS grid:
//! file column → +x (patient left), file row → +y (posterior), file slice → +z (superior),
//! then mirrored along the axes named in [`RawParams::flip_axes`]. Example: the VTK headsq
//! `quarter.1 … quarter.93` and the CThead `CThead.1 … CThead.113` slices run from the top of
//! the head down, so they need `flip_axes: [false, false, true]` for +z to be superior.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::orient::flip_volume_axes;
use super::samples::{byte_len, decode_samples, n_voxels_checked, SampleType};
use crate::error::{Error, Result};
use crate::types::Volume;

/// Sample encoding of a raw file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RawDtype {
    /// Signed 16-bit, little endian.
    I16le,
    /// Signed 16-bit, big endian ("Mac byte order", e.g. CThead).
    I16be,
    /// Unsigned 16-bit, little endian.
    U16le,
    /// Unsigned 16-bit, big endian.
    U16be,
    /// Unsigned 8-bit.
    U8,
    /// 32-bit float, little endian.
    F32le,
    /// 32-bit float, big endian.
    F32be,
}

impl RawDtype {
    fn sample(self) -> (SampleType, bool) {
        match self {
            RawDtype::I16le => (SampleType::I16, false),
            RawDtype::I16be => (SampleType::I16, true),
            RawDtype::U16le => (SampleType::U16, false),
            RawDtype::U16be => (SampleType::U16, true),
            RawDtype::U8 => (SampleType::U8, false),
            RawDtype::F32le => (SampleType::F32, false),
            RawDtype::F32be => (SampleType::F32, true),
        }
    }
}

/// Geometry and encoding of a headerless volume.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawParams {
    /// Voxels along x, y, z (z = number of slices). Default [64, 64, 93] (headsq); each ≥ 1.
    pub dims: [usize; 3],
    /// Voxel spacing in mm along x, y, z. Default [3.2, 3.2, 1.5]; each > 0 and finite.
    pub spacing_mm: [f64; 3],
    /// Centre of voxel (0, 0, 0) in mm (LPS), after flips. Default [0, 0, 0]; finite.
    pub origin_mm: [f64; 3],
    /// Sample encoding. Default `i16le`.
    pub dtype: RawDtype,
    /// Added to every sample after reading, in HU (e.g. −1024 for "HU + 1024" data). Default
    /// −1024; finite.
    pub offset_hu: f64,
    /// Bytes skipped at the start of each file (single file or each slice file). Default 0.
    pub header_bytes: u64,
    /// Mirror the voxel order along x, y, z after reading (see module doc). Default
    /// [false, false, false].
    pub flip_axes: [bool; 3],
}

impl Default for RawParams {
    fn default() -> Self {
        Self {
            dims: [64, 64, 93],
            spacing_mm: [3.2, 3.2, 1.5],
            origin_mm: [0.0; 3],
            dtype: RawDtype::I16le,
            offset_hu: -1024.0,
            header_bytes: 0,
            flip_axes: [false; 3],
        }
    }
}

impl RawParams {
    /// Rejects empty dims, non-positive spacing and non-finite values.
    pub fn validate(&self) -> Result<()> {
        if self.dims.contains(&0) {
            return Err(Error::invalid(format!("raw.dims must be ≥ 1 each, got {:?}", self.dims)));
        }
        if self.spacing_mm.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(Error::invalid(format!(
                "raw.spacing_mm must be positive and finite, got {:?}",
                self.spacing_mm
            )));
        }
        if self.origin_mm.iter().any(|o| !o.is_finite()) || !self.offset_hu.is_finite() {
            return Err(Error::invalid("raw.origin_mm and raw.offset_hu must be finite"));
        }
        Ok(())
    }
}

/// Reads one headerless file holding the whole volume.
///
/// The file must hold at least `header_bytes + nx·ny·nz·sample size` bytes; extra trailing bytes
/// are an error too (they usually mean wrong dims).
pub fn read_raw(path: &Path, params: &RawParams) -> Result<Volume> {
    params.validate()?;
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let (ty, be) = params.dtype.sample();
    let n = n_voxels_checked(params.dims, path)?;
    let payload = payload(&bytes, params.header_bytes, byte_len(n, ty, path)?, path)?;
    let data = decode_samples(payload, n, ty, be, 1.0, params.offset_hu, path)?;
    finish(data, params, path)
}

/// Reads a volume stored as one headerless file per slice, in the given order (first = slice 0).
pub fn read_raw_slices(paths: &[PathBuf], params: &RawParams) -> Result<Volume> {
    params.validate()?;
    let first = paths.first().cloned().unwrap_or_default();
    if paths.len() != params.dims[2] {
        return Err(Error::invalid(format!(
            "raw.dims[2] = {} slices but {} slice files were given (first: {})",
            params.dims[2],
            paths.len(),
            first.display()
        )));
    }
    let (ty, be) = params.dtype.sample();
    let per_slice = n_voxels_checked([params.dims[0], params.dims[1], 1], &first)?;
    let n = n_voxels_checked(params.dims, &first)?;
    let need = byte_len(per_slice, ty, &first)?;
    byte_len(n, ty, &first)?;
    let mut all = Vec::new();
    for p in paths {
        let bytes = std::fs::read(p).map_err(|e| Error::io(p, e))?;
        all.extend_from_slice(payload(&bytes, params.header_bytes, need, p)?);
    }
    let data = decode_samples(&all, n, ty, be, 1.0, params.offset_hu, &first)?;
    finish(data, params, &first)
}

/// Files of `dir` that end in a slice number (`name.17`, `slice017.raw`, `IM17`), sorted by that
/// number (numerically, so 2 < 10). All numbered files must share one prefix.
pub fn numbered_slice_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut found: Vec<(String, u64, PathBuf)> = Vec::new();
    for entry in rd {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let p = entry.path();
        if !p.is_file() {
            continue;
        }
        let name = entry.file_name().to_string_lossy().into_owned();
        // Strip a trailing ".raw"-like extension only if the number is not the extension.
        let (prefix, num) = split_slice_number(&name);
        if let Some(num) = num {
            found.push((prefix, num, p));
        }
    }
    if found.is_empty() {
        return Err(Error::format(dir, "folder holds no numbered slice files (like name.1, name.2, …)"));
    }
    let prefix = found[0].0.clone();
    if let Some(other) = found.iter().find(|f| f.0 != prefix) {
        return Err(Error::format(
            dir,
            format!("folder mixes slice series '{prefix}…' and '{}…'; keep one series per folder", other.0),
        ));
    }
    found.sort_by_key(|f| f.1);
    if let Some(w) = found.windows(2).find(|w| w[0].1 == w[1].1) {
        return Err(Error::format(dir, format!("two slice files carry number {}", w[0].1)));
    }
    Ok(found.into_iter().map(|f| f.2).collect())
}

/// Splits `quarter.12` → ("quarter.", 12), `slice012.raw` → ("slice.raw", 12); no digits → None.
fn split_slice_number(name: &str) -> (String, Option<u64>) {
    let (base, ext) = match name.rsplit_once('.') {
        Some((b, e)) if !e.is_empty() && !e.bytes().all(|c| c.is_ascii_digit()) => (b, format!(".{e}")),
        _ => (name, String::new()),
    };
    let digits = base.bytes().rev().take_while(|c| c.is_ascii_digit()).count();
    if digits == 0 || digits > 18 {
        return (name.to_string(), None);
    }
    let (pre, num) = base.split_at(base.len() - digits);
    (format!("{pre}{ext}"), num.parse().ok())
}

fn payload<'a>(bytes: &'a [u8], header: u64, need: usize, path: &Path) -> Result<&'a [u8]> {
    let start = usize::try_from(header).unwrap_or(usize::MAX);
    let expected = start.saturating_add(need);
    if bytes.len() != expected {
        return Err(Error::format(
            path,
            format!(
                "raw file has {} bytes but header_bytes + samples need {expected}; check dims and dtype",
                bytes.len()
            ),
        ));
    }
    Ok(&bytes[start..])
}

fn finish(data: crate::types::VoxelData, params: &RawParams, path: &Path) -> Result<Volume> {
    let vol = Volume { dims: params.dims, spacing_mm: params.spacing_mm, origin_mm: params.origin_mm, data };
    vol.sanity_check().map_err(|m| Error::format(path, m))?;
    if params.flip_axes.iter().any(|&f| f) {
        flip_volume_axes(&vol, params.flip_axes)
    } else {
        Ok(vol)
    }
}

/// Writes the samples of `vol` headerless, little endian (`i16le` or `f32le`), x fastest.
pub fn write_raw(vol: &Volume, path: &Path) -> Result<RawParams> {
    vol.sanity_check().map_err(Error::InvalidInput)?;
    let (dtype, body): (RawDtype, Vec<u8>) = match &vol.data {
        crate::types::VoxelData::I16(v) => (RawDtype::I16le, v.iter().flat_map(|x| x.to_le_bytes()).collect()),
        crate::types::VoxelData::F32(v) => (RawDtype::F32le, v.iter().flat_map(|x| x.to_le_bytes()).collect()),
    };
    std::fs::write(path, body).map_err(|e| Error::io(path, e))?;
    Ok(RawParams {
        dims: vol.dims,
        spacing_mm: vol.spacing_mm,
        origin_mm: vol.origin_mm,
        dtype,
        offset_hu: 0.0,
        header_bytes: 0,
        flip_axes: [false; 3],
    })
}
