//! A picture to check the head pose: the face's side silhouette as the scanner holds it (face to
//! the left, superior up), the profile points the estimate used in red, and the facial line it
//! made vertical in blue — a nodded or raised head shows the line leaning.

use std::path::Path;

use super::picture::dot;
use super::pose::{HeadPose, Silhouette};
use crate::error::Result;
use crate::render::{write_png, RgbImage};

/// Pixels per mm of the picture.
const PX_PER_MM: f64 = 2.0;

/// Writes the pose picture of a CT's side silhouette `sil` and its `pose` to `path` (PNG).
pub fn write_pose_png(sil: &Silhouette, pose: &HeadPose, path: &Path) -> Result<()> {
    let (mut a_lo, mut a_hi, mut z_lo, mut z_hi) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for q in &sil.points {
        (a_lo, a_hi, z_lo, z_hi) = (a_lo.min(q[0]), a_hi.max(q[0]), z_lo.min(q[1]), z_hi.max(q[1]));
    }
    let margin = 10.0;
    let (w, h) = (((a_hi - a_lo + 2.0 * margin) * PX_PER_MM) as u32, ((z_hi - z_lo + 2.0 * margin) * PX_PER_MM) as u32);
    let mut img = RgbImage::from_pixel(w.max(1), h.max(1), image::Rgb([255, 255, 255]));
    // Anterior (a = −y) to the left, superior up.
    let px = |a: f64, z: f64| (((a_hi + margin - a) * PX_PER_MM) as i64, ((z_hi + margin - z) * PX_PER_MM) as i64);
    for q in &sil.points {
        dot(&mut img, px(q[0], q[1]), 0, [170, 170, 170]);
    }
    let side = |x: [f64; 3]| (-x[1], x[2]);
    let top = pose.points.iter().find(|(n, _)| *n == "nasion").or(pose.points.first()).map(|(_, x)| side(*x));
    let chin = pose.points.iter().find(|(n, _)| *n == "pogonion").map(|(_, x)| side(*x));
    if let (Some(t), Some(c)) = (top, chin) {
        let n = 200;
        for i in 0..=n {
            let f = i as f64 / n as f64;
            dot(&mut img, px(c.0 + f * (t.0 - c.0), c.1 + f * (t.1 - c.1)), 1, [30, 90, 220]);
        }
    }
    for (_, x) in &pose.points {
        let (a, z) = side(*x);
        dot(&mut img, px(a, z), 4, [220, 30, 30]);
    }
    write_png(&img, path)
}
