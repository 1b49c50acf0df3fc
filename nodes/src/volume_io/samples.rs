//! Decoding stored samples (any integer or float type, either byte order) into [`VoxelData`].

use std::path::Path;

use crate::error::{Error, Result};
use crate::types::VoxelData;

/// Stored sample types found in NIfTI, MetaImage, DICOM and raw files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum SampleType {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    F32,
    F64,
}

impl SampleType {
    /// Bytes per sample.
    pub(crate) fn size(self) -> usize {
        match self {
            SampleType::U8 | SampleType::I8 => 1,
            SampleType::U16 | SampleType::I16 => 2,
            SampleType::U32 | SampleType::I32 | SampleType::F32 => 4,
            SampleType::F64 => 8,
        }
    }
    fn is_float(self) -> bool {
        matches!(self, SampleType::F32 | SampleType::F64)
    }
}

/// Number of bytes `n_samples` samples of `ty` take, or a format error on overflow.
pub(crate) fn byte_len(n_samples: usize, ty: SampleType, path: &Path) -> Result<usize> {
    n_samples
        .checked_mul(ty.size())
        .ok_or_else(|| Error::format(path, format!("volume of {n_samples} samples is too large")))
}

/// Product of dims with overflow and zero checks.
pub(crate) fn n_voxels_checked(dims: [usize; 3], path: &Path) -> Result<usize> {
    if dims.contains(&0) {
        return Err(Error::format(path, format!("volume has an empty dimension {dims:?}")));
    }
    dims.iter()
        .try_fold(1usize, |acc, &d| acc.checked_mul(d))
        .filter(|&n| n <= MAX_VOXELS)
        .ok_or_else(|| Error::format(path, format!("dims {dims:?} exceed the supported {MAX_VOXELS} voxels")))
}

/// Upper bound on voxels per volume (2^31): guards allocations against corrupt headers.
pub(crate) const MAX_VOXELS: usize = 1 << 31;

fn decode_one(b: &[u8], ty: SampleType, big_endian: bool) -> f64 {
    macro_rules! num {
        ($t:ty, $n:expr) => {{
            let mut a = [0u8; $n];
            a.copy_from_slice(&b[..$n]);
            if big_endian {
                <$t>::from_be_bytes(a) as f64
            } else {
                <$t>::from_le_bytes(a) as f64
            }
        }};
    }
    match ty {
        SampleType::U8 => b[0] as f64,
        SampleType::I8 => b[0] as i8 as f64,
        SampleType::U16 => num!(u16, 2),
        SampleType::I16 => num!(i16, 2),
        SampleType::U32 => num!(u32, 4),
        SampleType::I32 => num!(i32, 4),
        SampleType::F32 => num!(f32, 4),
        SampleType::F64 => num!(f64, 8),
    }
}

/// Decodes `n` samples, applies `value = stored · slope + intercept`, and picks the storage:
/// `I16` when the stored type is an integer and every value is an integer in i16 range (CT in HU),
/// `F32` otherwise. Non-finite values are a format error naming the first bad voxel.
pub(crate) fn decode_samples(
    bytes: &[u8],
    n: usize,
    ty: SampleType,
    big_endian: bool,
    slope: f64,
    intercept: f64,
    path: &Path,
) -> Result<VoxelData> {
    let need = byte_len(n, ty, path)?;
    if bytes.len() < need {
        return Err(Error::format(
            path,
            format!("truncated voxel data: {} bytes present, {need} needed for {n} samples of {ty:?}", bytes.len()),
        ));
    }
    if !(slope.is_finite() && intercept.is_finite()) || slope == 0.0 {
        return Err(Error::format(path, format!("invalid rescale slope {slope} / intercept {intercept}")));
    }
    let s = ty.size();
    let integral_map = !ty.is_float() && slope.fract() == 0.0 && intercept.fract() == 0.0;
    if integral_map {
        let mut out = Vec::with_capacity(n);
        let mut fits = true;
        for c in bytes[..need].chunks_exact(s) {
            let v = decode_one(c, ty, big_endian) * slope + intercept;
            if v < i16::MIN as f64 || v > i16::MAX as f64 {
                fits = false;
                break;
            }
            out.push(v as i16);
        }
        if fits {
            return Ok(VoxelData::I16(out));
        }
    }
    let mut out = Vec::with_capacity(n);
    for (idx, c) in bytes[..need].chunks_exact(s).enumerate() {
        let v = decode_one(c, ty, big_endian) * slope + intercept;
        let v32 = v as f32;
        if !v32.is_finite() {
            return Err(Error::format(
                path,
                format!("voxel {idx} is not finite ({v}); NaN/inf voxels are not allowed"),
            ));
        }
        out.push(v32);
    }
    Ok(VoxelData::F32(out))
}

/// Picks the storage for already-scaled values: `I16` when all are integers in i16 range.
pub(crate) fn f32_to_voxels(values: Vec<f32>) -> VoxelData {
    let fits = values.iter().all(|&v| v.fract() == 0.0 && v >= i16::MIN as f32 && v <= i16::MAX as f32);
    if fits {
        VoxelData::I16(values.into_iter().map(|v| v as i16).collect())
    } else {
        VoxelData::F32(values)
    }
}
