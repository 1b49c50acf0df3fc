//! Windowed PNG previews of volume slices (for eyeballing phantoms and test failures).

use std::path::Path;

use crate::{Error, Result, Volume};

/// Slice orientation of a preview.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SliceAxis {
    /// Constant z; patient right on the image left, anterior at the top.
    Axial,
    /// Constant x; anterior on the left, superior at the top.
    Sagittal,
    /// Constant y; patient right on the left, superior at the top.
    Coronal,
}

/// Writes slice `index` of `vol` as an 8-bit grey PNG, mapping `[lo_hu, hi_hu]` to black–white
/// and enlarging each voxel to `zoom` × `zoom` pixels (1..=8).
pub fn write_slice_png(
    vol: &Volume,
    axis: SliceAxis,
    index: usize,
    lo_hu: f64,
    hi_hu: f64,
    zoom: usize,
    path: &Path,
) -> Result<()> {
    if !(1..=8).contains(&zoom) {
        return Err(Error::invalid(format!("preview zoom {zoom} is out of range; use 1..=8")));
    }
    let [nx, ny, nz] = vol.dims;
    let limit = match axis {
        SliceAxis::Axial => nz,
        SliceAxis::Sagittal => nx,
        SliceAxis::Coronal => ny,
    };
    if index >= limit {
        return Err(Error::invalid(format!(
            "preview slice {index} is outside the volume ({limit} slices along {axis:?})"
        )));
    }
    if hi_hu.partial_cmp(&lo_hu) != Some(std::cmp::Ordering::Greater) {
        return Err(Error::invalid(format!("preview window [{lo_hu}, {hi_hu}] HU is empty; pass lo_hu < hi_hu")));
    }
    let (w, h) = match axis {
        SliceAxis::Axial => (nx, ny),
        SliceAxis::Sagittal => (ny, nz),
        SliceAxis::Coronal => (nx, nz),
    };
    let mut img = image::GrayImage::new((w * zoom) as u32, (h * zoom) as u32);
    for r in 0..h {
        for c in 0..w {
            let v = match axis {
                SliceAxis::Axial => vol.at(c, r, index),
                SliceAxis::Sagittal => vol.at(index, c, nz - 1 - r),
                SliceAxis::Coronal => vol.at(c, index, nz - 1 - r),
            };
            let g = ((v - lo_hu) / (hi_hu - lo_hu) * 255.0).clamp(0.0, 255.0) as u8;
            for dr in 0..zoom {
                for dc in 0..zoom {
                    let (px, py) = ((c * zoom + dc) as u32, (r * zoom + dr) as u32);
                    img.put_pixel(px, py, image::Luma([g]));
                }
            }
        }
    }
    img.save(path).map_err(|e| match e {
        image::ImageError::IoError(io) => Error::io(path, io),
        other => Error::io(path, std::io::Error::other(other.to_string())),
    })
}
