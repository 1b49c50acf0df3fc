//! MetaImage (`.mhd` + `.raw`/`.zraw`, or single-file `.mha`) reading and writing.
//!
//! MetaImage (ITK) world coordinates are LPS in mm, the same as [`Volume`]. `Offset` (aliases
//! `Position`, `Origin`) is the centre of voxel (0, 0, 0); `TransformMatrix` (aliases
//! `Rotation`, `Orientation`) holds the direction cosines of the file axes, first triple =
//! direction of axis 0 (ITK's convention); axis-aligned matrices with flips/permutations are
//! re-indexed to an LPS grid, oblique ones rejected.
//!
//! Supported keys: `ObjectType = Image`, `NDims` 2 or 3, `DimSize`, `ElementSpacing` (or
//! `ElementSize`), `Offset`, `TransformMatrix`, `ElementType` (`MET_UCHAR`, `MET_CHAR`,
//! `MET_USHORT`, `MET_SHORT`, `MET_UINT`, `MET_INT`, `MET_FLOAT`, `MET_DOUBLE`),
//! `ElementNumberOfChannels` = 1, `ElementByteOrderMSB` / `BinaryDataByteOrderMSB`,
//! `CompressedData` (zlib), `HeaderSize` (−1: data at the end of the file), `ElementDataFile`
//! (`LOCAL`, a path relative to the header, or `LIST` followed by one file per slice).
//! Unknown keys are ignored, as ITK does.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use super::orient::reorient_to_lps;
use super::samples::{byte_len, decode_samples, n_voxels_checked, SampleType};
use crate::error::{Error, Result};
use crate::types::{Volume, VoxelData};

/// Largest MetaImage header (text part) accepted, in bytes.
const MAX_HEADER_BYTES: usize = 1 << 20;

/// Reads a MetaImage volume (`.mhd` or `.mha`) into an LPS volume.
pub fn read_metaimage(path: &Path) -> Result<Volume> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    // Parse "key = value" lines up to and including ElementDataFile.
    let mut pos = 0usize;
    let mut keys: Vec<(String, String)> = Vec::new();
    let mut list_files: Vec<String> = Vec::new();
    let mut data_file: Option<String> = None;
    while pos < bytes.len() {
        if pos > MAX_HEADER_BYTES {
            return Err(Error::format(path, "MetaImage header too long (no ElementDataFile line)"));
        }
        let end = bytes[pos..].iter().position(|&b| b == b'\n').map_or(bytes.len(), |e| pos + e);
        let line = std::str::from_utf8(&bytes[pos..end])
            .map_err(|_| Error::format(path, format!("MetaImage header is not text at byte {pos}")))?
            .trim();
        pos = (end + 1).min(bytes.len());
        if line.is_empty() {
            continue;
        }
        let Some((k, v)) = line.split_once('=') else {
            return Err(Error::format(path, format!("MetaImage header line '{line}' has no '='")));
        };
        let (k, v) = (k.trim().to_string(), v.trim().to_string());
        if k.eq_ignore_ascii_case("ElementDataFile") {
            if v.eq_ignore_ascii_case("LIST") || v.to_ascii_uppercase().starts_with("LIST ") {
                // One file name per remaining non-empty line.
                let rest = std::str::from_utf8(&bytes[pos..])
                    .map_err(|_| Error::format(path, "MetaImage LIST of files is not text"))?;
                list_files = rest.lines().map(str::trim).filter(|l| !l.is_empty()).map(String::from).collect();
                pos = bytes.len();
            }
            data_file = Some(v);
            break;
        }
        keys.push((k, v));
    }
    let Some(data_file) = data_file else {
        return Err(Error::format(path, "MetaImage header has no ElementDataFile line; is this a MetaImage file?"));
    };
    let get = |name: &str| keys.iter().find(|(k, _)| k.eq_ignore_ascii_case(name)).map(|(_, v)| v.as_str());
    let get_any = |names: &[&str]| names.iter().find_map(|n| get(n));
    let nums = |s: &str, what: &str| -> Result<Vec<f64>> {
        s.split_whitespace()
            .map(|t| {
                t.parse::<f64>().map_err(|_| Error::format(path, format!("MetaImage {what}: '{t}' is not a number")))
            })
            .collect()
    };
    let boolean = |name: &str| get(name).is_some_and(|v| v.eq_ignore_ascii_case("true") || v == "1");

    if let Some(ot) = get("ObjectType") {
        if !ot.eq_ignore_ascii_case("Image") {
            return Err(Error::format(path, format!("MetaImage ObjectType '{ot}' is not Image")));
        }
    }
    let ndims: usize = get("NDims")
        .ok_or_else(|| Error::format(path, "MetaImage header lacks NDims"))?
        .parse()
        .map_err(|_| Error::format(path, "MetaImage NDims is not an integer"))?;
    if !(2..=3).contains(&ndims) {
        return Err(Error::format(path, format!("MetaImage NDims = {ndims}; only 2D and 3D images are supported")));
    }
    let dim_vals =
        nums(get("DimSize").ok_or_else(|| Error::format(path, "MetaImage header lacks DimSize"))?, "DimSize")?;
    if dim_vals.len() != ndims || dim_vals.iter().any(|&d| !(d >= 1.0 && d.fract() == 0.0 && d < 1e9)) {
        return Err(Error::format(path, format!("MetaImage DimSize {dim_vals:?} must be {ndims} positive integers")));
    }
    let dims: [usize; 3] = std::array::from_fn(|a| if a < ndims { dim_vals[a] as usize } else { 1 });
    let n = n_voxels_checked(dims, path)?;
    let vec3 = |names: &[&str], default: f64| -> Result<[f64; 3]> {
        match get_any(names) {
            None => Ok([default; 3]),
            Some(s) => {
                let v = nums(s, names[0])?;
                if v.len() < ndims {
                    return Err(Error::format(path, format!("MetaImage {} needs {ndims} values, got {v:?}", names[0])));
                }
                Ok(std::array::from_fn(|a| if a < ndims { v[a] } else { default }))
            }
        }
    };
    let spacing = vec3(&["ElementSpacing", "ElementSize"], 1.0)?;
    let offset = vec3(&["Offset", "Position", "Origin"], 0.0)?;
    let mut dir = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    if let Some(s) = get_any(&["TransformMatrix", "Rotation", "Orientation"]) {
        let m = nums(s, "TransformMatrix")?;
        if m.len() != ndims * ndims {
            return Err(Error::format(
                path,
                format!("MetaImage TransformMatrix needs {} values, got {}", ndims * ndims, m.len()),
            ));
        }
        for a in 0..ndims {
            for w in 0..ndims {
                dir[a][w] = m[a * ndims + w];
            }
        }
    }
    let et = get("ElementType").ok_or_else(|| Error::format(path, "MetaImage header lacks ElementType"))?;
    let ty = match et.to_ascii_uppercase().as_str() {
        "MET_UCHAR" => SampleType::U8,
        "MET_CHAR" => SampleType::I8,
        "MET_USHORT" => SampleType::U16,
        "MET_SHORT" => SampleType::I16,
        "MET_UINT" | "MET_ULONG" => SampleType::U32,
        "MET_INT" | "MET_LONG" => SampleType::I32,
        "MET_FLOAT" => SampleType::F32,
        "MET_DOUBLE" => SampleType::F64,
        other => return Err(Error::format(path, format!("unsupported MetaImage ElementType {other}"))),
    };
    if let Some(ch) = get("ElementNumberOfChannels") {
        if ch.trim() != "1" {
            return Err(Error::format(path, format!("MetaImage has {ch} channels; only scalar images are supported")));
        }
    }
    let big_endian = boolean("ElementByteOrderMSB") || boolean("BinaryDataByteOrderMSB");
    let compressed = boolean("CompressedData");
    let need = byte_len(n, ty, path)?;
    let header_size: i64 = match get("HeaderSize") {
        None => 0,
        Some(s) => {
            s.parse().map_err(|_| Error::format(path, format!("MetaImage HeaderSize '{s}' is not an integer")))?
        }
    };
    let dir_of_header = path.parent().unwrap_or(Path::new("."));
    let raw: Vec<u8> = if data_file.eq_ignore_ascii_case("LOCAL") {
        slice_payload(&bytes[pos..], header_size, need, compressed, path)?
    } else if !list_files.is_empty() {
        let per_slice = need / dims[2];
        if list_files.len() != dims[2] {
            return Err(Error::format(
                path,
                format!("MetaImage LIST names {} files but DimSize has {} slices", list_files.len(), dims[2]),
            ));
        }
        let mut all = Vec::with_capacity(need);
        for f in &list_files {
            let p = dir_of_header.join(f);
            let b = std::fs::read(&p).map_err(|e| Error::io(&p, e))?;
            all.extend(slice_payload(&b, header_size, per_slice, compressed, &p)?);
        }
        all
    } else if data_file.contains('%') {
        return Err(Error::format(path, format!("MetaImage file pattern '{data_file}' is not supported; use LIST")));
    } else {
        let p: PathBuf = dir_of_header.join(&data_file);
        let b = std::fs::read(&p).map_err(|e| Error::io(&p, e))?;
        slice_payload(&b, header_size, need, compressed, &p)?
    };
    let data = decode_samples(&raw, n, ty, big_endian, 1.0, 0.0, path)?;
    reorient_to_lps(data, dims, dir, spacing, offset, path)
}

/// The `need` payload bytes of a data file: skips `HeaderSize` (−1: take the tail), inflates zlib.
fn slice_payload(b: &[u8], header_size: i64, need: usize, compressed: bool, path: &Path) -> Result<Vec<u8>> {
    if compressed {
        let mut out = Vec::new();
        let src = if header_size > 0 { b.get(header_size as usize..).unwrap_or(&[]) } else { b };
        flate2::read::ZlibDecoder::new(src)
            .take(need as u64 + 1)
            .read_to_end(&mut out)
            .map_err(|e| Error::format(path, format!("corrupt zlib data: {e}")))?;
        if out.len() != need {
            return Err(Error::format(path, format!("decompressed data has {} bytes, expected {need}", out.len())));
        }
        return Ok(out);
    }
    let start = if header_size < 0 { b.len().checked_sub(need) } else { Some(header_size as usize) };
    match start.and_then(|s| b.get(s..s.checked_add(need)?)) {
        Some(s) => Ok(s.to_vec()),
        None => Err(Error::format(
            path,
            format!("truncated data file: {} bytes, need {need} after a {header_size}-byte header", b.len()),
        )),
    }
}

/// Writes `vol` as MetaImage: `.mha` puts the data inline (`LOCAL`); `.mhd` writes a sidecar
/// `<stem>.raw`, or `<stem>.zraw` (zlib) when `compress` is true.
pub fn write_metaimage(vol: &Volume, path: &Path, compress: bool) -> Result<()> {
    vol.sanity_check().map_err(Error::InvalidInput)?;
    let lower = path.to_string_lossy().to_ascii_lowercase();
    let local = lower.ends_with(".mha");
    if !local && !lower.ends_with(".mhd") {
        return Err(Error::invalid(format!("MetaImage file name must end in .mhd or .mha: {}", path.display())));
    }
    let (et, mut body) = match &vol.data {
        VoxelData::I16(v) => ("MET_SHORT", v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>()),
        VoxelData::F32(v) => ("MET_FLOAT", v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>()),
    };
    if compress {
        let mut enc = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        enc.write_all(&body).map_err(|e| Error::io(path, e))?;
        body = enc.finish().map_err(|e| Error::io(path, e))?;
    }
    let f = |a: [f64; 3]| format!("{} {} {}", a[0], a[1], a[2]);
    let [nx, ny, nz] = vol.dims;
    let data_name = if local {
        "LOCAL".to_string()
    } else {
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        format!("{stem}.{}", if compress { "zraw" } else { "raw" })
    };
    let mut hdr = format!(
        "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n\
         CompressedData = {}\n{}TransformMatrix = 1 0 0 0 1 0 0 0 1\nOffset = {}\n\
         CenterOfRotation = 0 0 0\nAnatomicalOrientation = RAI\nElementSpacing = {}\n\
         DimSize = {nx} {ny} {nz}\nElementType = {et}\nElementDataFile = {data_name}\n",
        if compress { "True" } else { "False" },
        if compress { format!("CompressedDataSize = {}\n", body.len()) } else { String::new() },
        f(vol.origin_mm),
        f(vol.spacing_mm),
    );
    if local {
        let mut all = std::mem::take(&mut hdr).into_bytes();
        all.extend_from_slice(&body);
        std::fs::write(path, all).map_err(|e| Error::io(path, e))
    } else {
        let data_path = path.with_file_name(&data_name);
        std::fs::write(&data_path, &body).map_err(|e| Error::io(&data_path, e))?;
        std::fs::write(path, hdr).map_err(|e| Error::io(path, e))
    }
}
