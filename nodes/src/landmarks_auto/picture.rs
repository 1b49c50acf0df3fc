//! A picture to check the automatic landmarks: the mid-sagittal profiles as a lateral view (the
//! face looking left, as on a cephalogram), skin blue, bone grey, soft-tissue landmarks red,
//! bony ones green, absent ones not drawn.

use super::AutoLandmarks;
use crate::error::{Error, Result};
use crate::render::{write_png, RgbImage};
use crate::HeightField;
use std::path::Path;

/// Pixels per mm of the picture.
const PX_PER_MM: f64 = 4.0;

/// Writes the profile picture to `path` (PNG).
pub fn write_profile_png(auto: &AutoLandmarks, face: &HeightField, path: &Path) -> Result<()> {
    let finite = |v: f64| v.is_finite().then_some(v);
    let rs: Vec<f64> = auto.profiles.iter().flat_map(|&(_, r, b)| [finite(r), finite(b)]).flatten().collect();
    let zs: Vec<f64> = auto.profiles.iter().map(|p| p.0).collect();
    if rs.is_empty() || zs.is_empty() {
        return Err(Error::invalid("no profile to draw: the face height field has no skin on the midline"));
    }
    let (r_lo, r_hi) = rs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| (a.min(r), b.max(r)));
    let (z_lo, z_hi) = zs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| (a.min(z), b.max(z)));
    let margin = 10.0;
    let (w, h) = (((r_hi - r_lo + 2.0 * margin) * PX_PER_MM) as u32, ((z_hi - z_lo + 2.0 * margin) * PX_PER_MM) as u32);
    let mut img = RgbImage::from_pixel(w.max(1), h.max(1), image::Rgb([255, 255, 255]));
    // Anterior (larger r) to the left, superior up.
    let px = |r: f64, z: f64| -> (i64, i64) {
        (((r_hi + margin - r) * PX_PER_MM) as i64, ((z_hi + margin - z) * PX_PER_MM) as i64)
    };
    for &(z, r, b) in &auto.profiles {
        if r.is_finite() {
            dot(&mut img, px(r, z), 1, [40, 90, 220]);
        }
        if b.is_finite() {
            dot(&mut img, px(b, z), 1, [110, 110, 110]);
        }
    }
    for f in &auto.found {
        let Some(p) = f.position_mm else { continue };
        let (_, z, r) = face.chart_of(p);
        let bony = matches!(f.name, "i_point" | "a_point" | "b_point" | "pogonion_bone" | "menton" | "nasion_bone");
        dot(&mut img, px(r, z), 4, if bony { [20, 160, 40] } else { [220, 30, 30] });
    }
    write_png(&img, path)
}

/// A square of (2 `half` + 1)² pixels of colour `c` centred on `(x, y)`, clipped to the image.
pub(super) fn dot(img: &mut RgbImage, (x, y): (i64, i64), half: i64, c: [u8; 3]) {
    for dy in -half..=half {
        for dx in -half..=half {
            let (u, v) = (x + dx, y + dy);
            if u >= 0 && v >= 0 && (u as u32) < img.width() && (v as u32) < img.height() {
                img.put_pixel(u as u32, v as u32, image::Rgb(c));
            }
        }
    }
}
