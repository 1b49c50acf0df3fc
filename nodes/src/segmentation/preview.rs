//! PNG previews of label volumes over CT (for eyeballing segmentations).

use std::path::Path;

use crate::error::{Error, Result};
use crate::types::{LabelVolume, Volume};

/// Colour of a label (0 = transparent).
fn palette(label: u8) -> [u8; 3] {
    const P: [[u8; 3]; 8] = [
        [0, 0, 0],
        [255, 210, 60],  // 1 yellow (fat)
        [220, 40, 40],   // 2 red (muscle)
        [240, 240, 240], // 3 white (bone)
        [40, 120, 255],  // 4 blue (metal)
        [60, 200, 80],   // 5 green
        [200, 80, 220],  // 6 magenta
        [0, 210, 210],   // 7 cyan
    ];
    P[label as usize % P.len()]
}

/// Writes axial slice `k` as PNG: CT grey (window −1000..1500 HU) blended 50 % with label colours.
///
/// Image column = voxel i (patient right on the left, radiological view), image row = voxel j
/// (anterior at the top). Label 0 is shown as plain CT. Each voxel becomes `scale × scale`
/// pixels (1..=16).
pub fn write_label_preview_png(ct: &Volume, labels: &LabelVolume, k: usize, scale: u32, path: &Path) -> Result<()> {
    if !(1..=16).contains(&scale) {
        return Err(Error::invalid(format!("preview: scale must be in 1..=16, got {scale}")));
    }
    ct.sanity_check().map_err(Error::InvalidInput)?;
    if labels.dims != ct.dims || labels.labels.len() != ct.n_voxels() {
        return Err(Error::invalid(format!("preview: label dims {:?} differ from CT dims {:?}", labels.dims, ct.dims)));
    }
    if k >= ct.dims[2] {
        return Err(Error::invalid(format!("preview: slice {k} is outside 0..{}", ct.dims[2])));
    }
    let [nx, ny, _] = ct.dims;
    let mut img = image::RgbImage::new(nx as u32 * scale, ny as u32 * scale);
    for j in 0..ny {
        for i in 0..nx {
            let idx = ct.index(i, j, k);
            let g = ((ct.data.get_f64(idx) + 1000.0) / 2500.0 * 255.0).clamp(0.0, 255.0);
            let l = labels.labels[idx];
            let px = if l == 0 {
                [g as u8; 3]
            } else {
                let c = palette(l);
                std::array::from_fn(|ch| (0.5 * g + 0.5 * c[ch] as f64) as u8)
            };
            for dy in 0..scale {
                for dx in 0..scale {
                    img.put_pixel(i as u32 * scale + dx, j as u32 * scale + dy, image::Rgb(px));
                }
            }
        }
    }
    img.save(path).map_err(|e| Error::format(path, format!("cannot write PNG: {e}")))
}
