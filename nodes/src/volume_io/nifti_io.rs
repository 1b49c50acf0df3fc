//! NIfTI-1 reading (via the `nifti` crate) and writing (single-file `.nii` / `.nii.gz`).
//!
//! # Orientation
//! NIfTI world coordinates are RAS+ (+x right, +y anterior, +z superior) in mm; [`Volume`] is
//! LPS (+x left, +y posterior, +z superior). Reading: the voxel→RAS affine is taken from the
//! sform when `sform_code > 0`, else from the qform (quaternion, `qfac = pixdim[0]`) when
//! `qform_code > 0`, else nibabel's ANALYZE base affine (x flipped, the grid centred on the
//! origin). Header quirks are read as nibabel reads them after its load-time fixes: voxel sizes
//! are |pixdim| (0 → 1), and qfac is −1 only when pixdim[0] is −1. Voxel sizes outside
//! [1e-4, 1000] mm are refused. `tests/engine_tests/nifti_nibabel.rs` checks every voxel of
//! generated awkward headers against nibabel's affine. The RAS affine is turned into LPS by negating its x and y
//! rows, and the grid is re-indexed (axis permutation and flips, no resampling) so that it is
//! LPS-aligned with positive spacing. Writing does the inverse: the affine stored is
//! `diag(−sx, −sy, sz)` with translation `(−ox, −oy, oz)`, in both sform and qform
//! (quaternion b = c = 0, d = 1, i.e. a 180° turn about z), codes 1 (scanner anatomical).
//!
//! # Units
//! Spatial units from `xyzt_units` (m, mm, µm) are converted to mm; "unknown" is read as mm.
//! Values are `stored · scl_slope + scl_inter` (no scaling when `scl_slope` is 0); for CT they
//! are expected in HU.

use std::io::Write;
use std::path::Path;

use nifti::{NiftiHeader, NiftiObject, NiftiType, NiftiVolume, ReaderOptions};

use super::orient::reorient_to_lps;
use super::samples::{decode_samples, n_voxels_checked, SampleType};
use crate::error::{Error, Result};
use crate::types::{Volume, VoxelData};

/// Most a deflate stream can expand (its format caps the ratio near 1032:1).
const MAX_GZIP_RATIO: u128 = 1100;

/// Refuses a header whose declared data cannot be in the file (a fuzz find: a 468-byte file
/// declaring gigabytes made the reader allocate them), before any voxel buffer is allocated.
fn check_declared_size(path: &Path) -> Result<()> {
    let hdr =
        NiftiHeader::from_file(path).map_err(|e| Error::format(path, format!("cannot read NIfTI header: {e}")))?;
    let ndim = (hdr.dim[0].max(1) as usize).min(7);
    let voxels: u128 = hdr.dim[1..=ndim].iter().map(|&d| u128::from(d.max(1))).product();
    let need = voxels * (hdr.bitpix / 8).max(1) as u128;
    let name = path.to_string_lossy().to_ascii_lowercase();
    let data = if name.ends_with(".hdr") { path.with_extension("img") } else { path.to_path_buf() };
    let have = u128::from(std::fs::metadata(&data).map_err(|e| Error::io(&data, e))?.len());
    let gz = data.to_string_lossy().to_ascii_lowercase().ends_with(".gz");
    // A single .nii keeps its voxels after vox_offset; a .hdr's data file starts at 0.
    let offset = if gz || data != path { 0 } else { hdr.vox_offset.max(0.0) as u128 };
    let limit = if gz { have * MAX_GZIP_RATIO } else { have.saturating_sub(offset) };
    if need > limit {
        return Err(Error::format(
            path,
            format!(
                "NIfTI header declares {:?} voxels of {} bits = {need} bytes, but {} holds only {limit} bytes of data{}: truncated or corrupt",
                &hdr.dim[1..=ndim],
                hdr.bitpix,
                data.display(),
                if gz { " (at most, compressed)" } else { "" }
            ),
        ));
    }
    Ok(())
}

/// Reads a NIfTI-1 file (`.nii`, `.nii.gz`, or `.hdr`/`.img` pair) into an LPS volume.
///
/// 3D scalar volumes only (a 4D file with a single time point is accepted). Supported data
/// types: uint8, int8, int16, uint16, int32, uint32, float32, float64.
pub fn read_nifti(path: &Path) -> Result<Volume> {
    check_declared_size(path)?;
    let obj =
        ReaderOptions::new().read_file(path).map_err(|e| Error::format(path, format!("cannot read NIfTI: {e}")))?;
    let hdr = obj.header().clone();
    let vol = obj.into_volume();
    let dim = hdr.dim;
    let ndim = dim[0] as usize;
    if !(1..=7).contains(&ndim) {
        return Err(Error::format(path, format!("NIfTI dim[0] = {} is not in 1..=7", dim[0])));
    }
    if ndim > 3 && dim[4..=ndim].iter().any(|&d| d > 1) {
        return Err(Error::format(
            path,
            format!("NIfTI has {ndim} dimensions {:?}; only 3D scalar volumes are supported", &dim[1..=ndim]),
        ));
    }
    let dims: [usize; 3] = std::array::from_fn(|a| if a < ndim { dim[a + 1] as usize } else { 1 });
    let n = n_voxels_checked(dims, path)?;
    let ty = match vol.data_type() {
        NiftiType::Uint8 => SampleType::U8,
        NiftiType::Int8 => SampleType::I8,
        NiftiType::Int16 => SampleType::I16,
        NiftiType::Uint16 => SampleType::U16,
        NiftiType::Int32 => SampleType::I32,
        NiftiType::Uint32 => SampleType::U32,
        NiftiType::Float32 => SampleType::F32,
        NiftiType::Float64 => SampleType::F64,
        other => {
            return Err(Error::format(
                path,
                format!("unsupported NIfTI datatype {other:?}; convert to int16 or float32"),
            ))
        }
    };
    let big_endian = matches!(hdr.endianness, nifti::Endianness::Big);
    let (slope, inter) = if hdr.scl_slope == 0.0 || !hdr.scl_slope.is_finite() {
        (1.0, 0.0)
    } else {
        (hdr.scl_slope as f64, hdr.scl_inter as f64)
    };
    let data = decode_samples(vol.raw_data(), n, ty, big_endian, slope, inter, path)?;
    let (dir, spacing, p0) = affine_lps(&hdr, path)?;
    reorient_to_lps(data, dims, dir, spacing, p0, path)
}

/// Per-file-axis LPS direction, step scale (mm), and LPS position of voxel 0.
type GridGeometry = ([[f64; 3]; 3], [f64; 3], [f64; 3]);

/// Voxel→LPS mapping from the header: per-file-axis direction, step length in mm, voxel-0 position.
/// Smallest and largest voxel size accepted (mm): beyond them the header is corrupt.
const MIN_VOXEL_MM: f64 = 1e-4;
const MAX_VOXEL_MM: f64 = 1000.0;

/// |pixdim[1..=3]|, with 0 read as 1, as nibabel's load-time header checks fix them.
fn voxel_sizes(hdr: &NiftiHeader) -> [f64; 3] {
    std::array::from_fn(|a| match (hdr.pixdim[a + 1] as f64).abs() {
        0.0 => 1.0,
        v => v,
    })
}

fn affine_lps(hdr: &NiftiHeader, path: &Path) -> Result<GridGeometry> {
    let unit_mm = match hdr.xyzt_units & 0x07 {
        0 | 2 => 1.0,
        1 => 1000.0,
        3 => 1e-3,
        u => return Err(Error::format(path, format!("unknown NIfTI spatial unit code {u}"))),
    };
    // Columns of the RAS affine (one per file axis) and translation.
    let (cols_ras, t_ras): ([[f64; 3]; 3], [f64; 3]) = if hdr.sform_code > 0 {
        let r = [hdr.srow_x, hdr.srow_y, hdr.srow_z];
        (std::array::from_fn(|a| std::array::from_fn(|w| r[w][a] as f64)), std::array::from_fn(|w| r[w][3] as f64))
    } else if hdr.qform_code > 0 {
        let (b, c, d) = (hdr.quatern_b as f64, hdr.quatern_c as f64, hdr.quatern_d as f64);
        let aa = 1.0 - (b * b + c * c + d * d);
        let (a, b, c, d) = if aa < 1e-7 {
            let s = (b * b + c * c + d * d).sqrt();
            if s == 0.0 {
                return Err(Error::format(path, "NIfTI qform quaternion is zero"));
            }
            (0.0, b / s, c / s, d / s)
        } else {
            (aa.sqrt(), b, c, d)
        };
        let r = [
            [a * a + b * b - c * c - d * d, 2.0 * (b * c - a * d), 2.0 * (b * d + a * c)],
            [2.0 * (b * c + a * d), a * a + c * c - b * b - d * d, 2.0 * (c * d - a * b)],
            [2.0 * (b * d - a * c), 2.0 * (c * d + a * b), a * a + d * d - c * c - b * b],
        ];
        // As nibabel loads: qfac is −1 only when pixdim[0] is exactly −1 (0 and other values
        // are fixed to 1), and the voxel sizes are |pixdim| (a negative one is not a flip).
        let qfac = if hdr.pixdim[0] == -1.0 { -1.0 } else { 1.0 };
        let px = voxel_sizes(hdr);
        let px = [px[0], px[1], qfac * px[2]];
        (
            std::array::from_fn(|a| std::array::from_fn(|w| r[w][a] * px[a])),
            [hdr.quatern_x as f64, hdr.quatern_y as f64, hdr.quatern_z as f64],
        )
    } else {
        // No orientation (ANALYZE 7.5): nibabel's base affine, x flipped (radiological
        // convention) and the grid centred on the origin.
        let px = voxel_sizes(hdr);
        let z = [-px[0], px[1], px[2]];
        let cols = std::array::from_fn(|a| std::array::from_fn(|w| if w == a { z[a] } else { 0.0 }));
        let t = std::array::from_fn(|a| -((hdr.dim[a + 1].max(1) - 1) as f64) / 2.0 * z[a]);
        (cols, t)
    };
    for (a, col) in cols_ras.iter().enumerate() {
        let size = col.iter().map(|v| v * v).sum::<f64>().sqrt() * unit_mm;
        if !size.is_finite() || !(MIN_VOXEL_MM..=MAX_VOXEL_MM).contains(&size) {
            return Err(Error::format(
                path,
                format!(
                    "NIfTI voxel size along axis {a} is {size:e} mm: outside [{MIN_VOXEL_MM}, {MAX_VOXEL_MM}] mm, so the header is corrupt or not in mm"
                ),
            ));
        }
    }
    let to_lps = |v: [f64; 3]| [-v[0] * unit_mm, -v[1] * unit_mm, v[2] * unit_mm];
    let dir = std::array::from_fn(|a| to_lps(cols_ras[a]));
    Ok((dir, [1.0; 3], to_lps(t_ras)))
}

/// Writes `vol` as single-file NIfTI-1; `.nii.gz` (by file name) is gzip-compressed.
///
/// `I16` volumes are stored as int16, `F32` as float32, little endian, `vox_offset` 352, units mm.
pub fn write_nifti(vol: &Volume, path: &Path) -> Result<()> {
    vol.sanity_check().map_err(Error::InvalidInput)?;
    let (datatype, bitpix): (i16, i16) = match vol.data {
        VoxelData::I16(_) => (4, 16),
        VoxelData::F32(_) => (16, 32),
    };
    if vol.dims.iter().any(|&d| d > i16::MAX as usize) {
        return Err(Error::invalid(format!("NIfTI-1 stores dims as int16; {:?} is too large", vol.dims)));
    }
    let [sx, sy, sz] = vol.spacing_mm;
    let [ox, oy, oz] = vol.origin_mm;
    let mut h = Vec::with_capacity(352);
    let i32le = |h: &mut Vec<u8>, v: i32| h.extend_from_slice(&v.to_le_bytes());
    let i16le = |h: &mut Vec<u8>, v: i16| h.extend_from_slice(&v.to_le_bytes());
    let f32le = |h: &mut Vec<u8>, v: f64| h.extend_from_slice(&(v as f32).to_le_bytes());
    i32le(&mut h, 348); // sizeof_hdr
    h.extend_from_slice(&[0u8; 10 + 18]); // data_type, db_name
    i32le(&mut h, 0); // extents
    i16le(&mut h, 0); // session_error
    h.push(b'r'); // regular
    h.push(0); // dim_info
    for d in [3, vol.dims[0], vol.dims[1], vol.dims[2], 1, 1, 1, 1] {
        i16le(&mut h, d as i16);
    }
    for _ in 0..3 {
        f32le(&mut h, 0.0); // intent_p1..3
    }
    i16le(&mut h, 0); // intent_code
    i16le(&mut h, datatype);
    i16le(&mut h, bitpix);
    i16le(&mut h, 0); // slice_start
    for p in [1.0, sx, sy, sz, 1.0, 1.0, 1.0, 1.0] {
        f32le(&mut h, p); // pixdim (pixdim[0] = qfac = 1)
    }
    f32le(&mut h, 352.0); // vox_offset
    f32le(&mut h, 1.0); // scl_slope
    f32le(&mut h, 0.0); // scl_inter
    i16le(&mut h, 0); // slice_end
    h.push(0); // slice_code
    h.push(2); // xyzt_units: mm
    for _ in 0..4 {
        f32le(&mut h, 0.0); // cal_max, cal_min, slice_duration, toffset
    }
    i32le(&mut h, 0); // glmax
    i32le(&mut h, 0); // glmin
    let mut descrip = [0u8; 80];
    descrip[..8].copy_from_slice(b"faceflow");
    h.extend_from_slice(&descrip);
    h.extend_from_slice(&[0u8; 24]); // aux_file
    i16le(&mut h, 1); // qform_code
    i16le(&mut h, 1); // sform_code
    for q in [0.0, 0.0, 1.0, -ox, -oy, oz] {
        f32le(&mut h, q); // quatern_b, c, d, qoffset_x, y, z
    }
    for row in [[-sx, 0.0, 0.0, -ox], [0.0, -sy, 0.0, -oy], [0.0, 0.0, sz, oz]] {
        for v in row {
            f32le(&mut h, v);
        }
    }
    h.extend_from_slice(&[0u8; 16]); // intent_name
    h.extend_from_slice(b"n+1\0");
    debug_assert_eq!(h.len(), 348);
    h.extend_from_slice(&[0u8; 4]); // no extensions
    let mut body = Vec::with_capacity(vol.data.len() * (bitpix as usize / 8));
    match &vol.data {
        VoxelData::I16(v) => v.iter().for_each(|x| body.extend_from_slice(&x.to_le_bytes())),
        VoxelData::F32(v) => v.iter().for_each(|x| body.extend_from_slice(&x.to_le_bytes())),
    }
    let gz = path.to_string_lossy().to_ascii_lowercase().ends_with(".gz");
    let file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let mut w = std::io::BufWriter::new(file);
    let res = if gz {
        let mut enc = flate2::write::GzEncoder::new(w, flate2::Compression::default());
        enc.write_all(&h).and_then(|_| enc.write_all(&body)).and_then(|_| enc.finish().and_then(|mut w| w.flush()))
    } else {
        w.write_all(&h).and_then(|_| w.write_all(&body)).and_then(|_| w.flush())
    };
    res.map_err(|e| Error::io(path, e))
}
