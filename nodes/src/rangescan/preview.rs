//! Preview images of height fields and meshes (for eyes, not for measurement).

use crate::error::{Error, Result};
use crate::{HeightField, TriMesh};
use std::path::Path;

fn save(img: image::DynamicImage, path: &Path) -> Result<()> {
    img.save(path).map_err(|e| match e {
        image::ImageError::IoError(io) => Error::io(path, io),
        other => Error::format(path, other.to_string()),
    })
}

/// Writes r(φ, z) as a 16-bit grey PNG (`n_phi` wide, `n_z` high, highest z at the top):
/// the valid radius range maps to 1..=65535, NaN to 0. Returns the (min, max) radius in mm.
pub fn write_heightfield_png16(hf: &HeightField, path: impl AsRef<Path>) -> Result<(f64, f64)> {
    let (lo, hi) = hf
        .r_mm
        .iter()
        .filter(|r| r.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| (a.min(r), b.max(r)));
    if !lo.is_finite() {
        return Err(Error::invalid("height field has no finite sample to draw"));
    }
    let scale = if hi > lo { 65534.0 / (hi - lo) } else { 0.0 };
    let img = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(hf.n_phi as u32, hf.n_z as u32, |x, y| {
        let r = hf.r(x as usize, hf.n_z - 1 - y as usize);
        image::Luma([if r.is_finite() { 1 + ((r - lo) * scale).round() as u16 } else { 0 }])
    });
    save(image::DynamicImage::ImageLuma16(img), path.as_ref())?;
    Ok((lo, hi))
}

/// Writes the height field as an unrolled relief (`n_phi × n_z`, highest z on top): Lambert
/// shading of the surface normal with a light from outside, slightly above and to the left.
pub fn write_shaded_heightfield_png(hf: &HeightField, path: impl AsRef<Path>) -> Result<()> {
    let (na, nz) = (hf.n_phi, hf.n_z);
    let pt = |a: usize, s: usize| {
        let r = hf.r(a, s);
        r.is_finite().then(|| hf.point(hf.phi(a), hf.z(s), r))
    };
    let img = image::ImageBuffer::<image::Luma<u8>, Vec<u8>>::from_fn(na as u32, nz as u32, |x, y| {
        let (a, s) = (x as usize, nz - 1 - y as usize);
        let (Some(c), true) = (pt(a, s), na > 1 && nz > 1) else {
            return image::Luma([0]);
        };
        let nb = |da: isize, ds: isize| {
            let (aa, ss) = (a as isize + da, s as isize + ds);
            if aa < 0 || ss < 0 || aa >= na as isize || ss >= nz as isize {
                return None;
            }
            pt(aa as usize, ss as usize)
        };
        let tphi = match (nb(1, 0), nb(-1, 0)) {
            (Some(p), Some(q)) => [p[0] - q[0], p[1] - q[1], p[2] - q[2]],
            (Some(p), None) => [p[0] - c[0], p[1] - c[1], p[2] - c[2]],
            (None, Some(q)) => [c[0] - q[0], c[1] - q[1], c[2] - q[2]],
            _ => return image::Luma([128]),
        };
        let tz = match (nb(0, 1), nb(0, -1)) {
            (Some(p), Some(q)) => [p[0] - q[0], p[1] - q[1], p[2] - q[2]],
            (Some(p), None) => [p[0] - c[0], p[1] - c[1], p[2] - c[2]],
            (None, Some(q)) => [c[0] - q[0], c[1] - q[1], c[2] - q[2]],
            _ => return image::Luma([128]),
        };
        let mut n =
            [tphi[1] * tz[2] - tphi[2] * tz[1], tphi[2] * tz[0] - tphi[0] * tz[2], tphi[0] * tz[1] - tphi[1] * tz[0]];
        if (hf.dphi_rad > 0.0) != (hf.dz_mm > 0.0) {
            n = n.map(|v| -v);
        }
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-12);
        let phi = hf.phi(a);
        let (er, ephi) = ([phi.sin(), -phi.cos(), 0.0], [phi.cos(), phi.sin(), 0.0]);
        let light = [0.8 * er[0] - 0.3 * ephi[0], 0.8 * er[1] - 0.3 * ephi[1], 0.5];
        let ll = (light[0] * light[0] + light[1] * light[1] + light[2] * light[2]).sqrt();
        let d = (n[0] * light[0] + n[1] * light[1] + n[2] * light[2]) / (l * ll);
        image::Luma([(30.0 + 225.0 * d.max(0.0)) as u8])
    });
    save(image::DynamicImage::ImageLuma8(img), path.as_ref())
}

/// Orthographic front view of a mesh looking along +y (patient left, +x, on the image right as
/// in a frontal photograph; +z up), `px_mm` mm per pixel, z-buffered Lambert shading with a
/// head-on light. Returns an 8-bit grey image.
pub fn render_mesh_front(mesh: &TriMesh, px_mm: f64) -> Result<image::GrayImage> {
    let Some((lo, hi)) = mesh.bounds() else {
        return Err(Error::invalid("cannot render an empty mesh"));
    };
    if !(px_mm > 0.0 && px_mm.is_finite()) {
        return Err(Error::invalid(format!("px_mm must be positive, got {px_mm}")));
    }
    let w = (((hi[0] - lo[0]) / px_mm).ceil() as usize + 3).min(4096);
    let h = (((hi[2] - lo[2]) / px_mm).ceil() as usize + 3).min(4096);
    let mut depth = vec![f64::INFINITY; w * h];
    let mut img = image::GrayImage::new(w as u32, h as u32);
    for t in &mesh.triangles {
        let p = t.map(|i| mesh.positions[i as usize]);
        let u = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
        let v = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
        let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
        let nl = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if nl == 0.0 {
            continue;
        }
        // Facing the viewer at −y: n_y < 0; back faces are drawn dark.
        let shade = (-n[1] / nl).max(0.0);
        let s = p.map(|q| [(q[0] - lo[0]) / px_mm + 1.0, (hi[2] - q[2]) / px_mm + 1.0, q[1]]);
        let (xmin, xmax) =
            (s.iter().map(|q| q[0]).fold(f64::INFINITY, f64::min), s.iter().map(|q| q[0]).fold(0.0, f64::max));
        let (ymin, ymax) =
            (s.iter().map(|q| q[1]).fold(f64::INFINITY, f64::min), s.iter().map(|q| q[1]).fold(0.0, f64::max));
        let area = (s[1][0] - s[0][0]) * (s[2][1] - s[0][1]) - (s[2][0] - s[0][0]) * (s[1][1] - s[0][1]);
        if area == 0.0 {
            continue;
        }
        for y in (ymin.floor().max(0.0) as usize)..=(ymax.ceil() as usize).min(h - 1) {
            for x in (xmin.floor().max(0.0) as usize)..=(xmax.ceil() as usize).min(w - 1) {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let e = |a: [f64; 3], b: [f64; 3]| ((b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0])) / area;
                let (w0, w1, w2) = (e(s[1], s[2]), e(s[2], s[0]), e(s[0], s[1]));
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let d = w0 * s[0][2] + w1 * s[1][2] + w2 * s[2][2];
                let k = x + w * y;
                if d < depth[k] {
                    depth[k] = d;
                    img.put_pixel(x as u32, y as u32, image::Luma([(40.0 + 215.0 * shade) as u8]));
                }
            }
        }
    }
    Ok(img)
}
