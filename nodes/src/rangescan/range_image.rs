//! Import of cylindrical range images (a laser scanner's r(φ, z)) as height fields.
//!
//! Two encodings: a 16-bit grey PNG (0 = no sample, 1..=65535 spanning `[r_min_mm, r_max_mm]`
//! linearly — the encoding [`super::write_heightfield_png16`] writes, top row = highest z), or raw
//! little-endian f32 radii in mm (`n_phi × n_z`, angle fastest, first row = lowest z, NaN = none).

use crate::decl::{Declared, Field};
use crate::{Error, HeightField, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How to place a range image on the cylinder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RangeImageParams {
    /// Radius of PNG value 1, mm. Default 0; any finite value below `r_max_mm`.
    pub r_min_mm: f64,
    /// Radius of PNG value 65535, mm. Default 200; above `r_min_mm`.
    pub r_max_mm: f64,
    /// Angle of the first column, degrees (0 = facing −y). Default −180.
    pub phi0_deg: f64,
    /// Angle covered by all columns, degrees, in (0, 360]. Default 360 (a full turn, endpoint excluded).
    pub phi_span_deg: f64,
    /// z of the lowest row, mm. Default 0.
    pub z0_mm: f64,
    /// Row spacing, mm, > 0. Default 1.
    pub dz_mm: f64,
    /// Cylinder axis (x, y), mm. Default (0, 0).
    pub axis_xy_mm: [f64; 2],
    /// Raw files only: columns (angles) per row. Default 0 (required for raw).
    pub raw_n_phi: usize,
}

impl Default for RangeImageParams {
    fn default() -> Self {
        Self {
            r_min_mm: 0.0,
            r_max_mm: 200.0,
            phi0_deg: -180.0,
            phi_span_deg: 360.0,
            z0_mm: 0.0,
            dz_mm: 1.0,
            axis_xy_mm: [0.0, 0.0],
            raw_n_phi: 0,
        }
    }
}

/// The range-image reader node's parameters: the file, its placement on the cylinder
/// ([`RangeImageParams`], its fields flattened into the node's) and an optional texture.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReadRangeImageParams {
    /// The range image (16-bit PNG or raw f32).
    pub path: PathBuf,
    /// Where the image lies on the cylinder.
    #[serde(flatten)]
    pub placement: RangeImageParams,
    /// Texture image colouring the mesh's vertices through their uv; `None` = no colours.
    pub texture: Option<PathBuf>,
}

impl Declared for ReadRangeImageParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::in_file("path", "range image (.png 16-bit, or raw f32)"),
            Field::float("r_min_mm", -1e4, 1e4, "mm", "radius of PNG value 1"),
            Field::float("r_max_mm", -1e4, 1e4, "mm", "radius of PNG value 65535"),
            Field::float("phi0_deg", -360.0, 360.0, "deg", "angle of the first column (0 = facing −y)"),
            Field::float("phi_span_deg", 1e-3, 360.0, "deg", "angle covered by the columns"),
            Field::float("z0_mm", -1e4, 1e4, "mm", "z of the lowest row"),
            Field::float("dz_mm", 1e-4, 100.0, "mm", "row spacing"),
            Field::floats("axis_xy_mm", 2, -1e4, 1e4, "mm", "cylinder axis position"),
            Field::int("raw_n_phi", 0, 1 << 20, "", "raw files: columns per row"),
            Field::in_file("texture", "optional texture PNG relative to the graph (left out = none)").optional(),
        ]
    }

    fn validate(&self) -> Result<()> {
        let p = &self.placement;
        if p.r_max_mm <= p.r_min_mm {
            return Err(Error::invalid(format!("`r_max_mm` must exceed r_min_mm ({})", p.r_min_mm)));
        }
        Ok(())
    }
}

impl RangeImageParams {
    /// Rejects inconsistent placements.
    pub fn validate(&self) -> Result<()> {
        let finite = [self.r_min_mm, self.r_max_mm, self.phi0_deg, self.z0_mm, self.axis_xy_mm[0], self.axis_xy_mm[1]];
        if finite.iter().any(|v| !v.is_finite()) {
            return Err(Error::invalid("range image placement values must be finite"));
        }
        if self.r_max_mm <= self.r_min_mm {
            return Err(Error::invalid(format!(
                "r_max_mm ({}) must exceed r_min_mm ({})",
                self.r_max_mm, self.r_min_mm
            )));
        }
        if !(self.phi_span_deg > 0.0 && self.phi_span_deg <= 360.0) {
            return Err(Error::invalid(format!("phi_span_deg must be in (0, 360], got {}", self.phi_span_deg)));
        }
        if !(self.dz_mm > 0.0 && self.dz_mm.is_finite()) {
            return Err(Error::invalid(format!("dz_mm must be positive, got {}", self.dz_mm)));
        }
        Ok(())
    }

    fn grid(&self, n_phi: usize, n_z: usize, r_mm: Vec<f64>) -> HeightField {
        let full = (self.phi_span_deg - 360.0).abs() < 1e-9;
        let steps = if full || n_phi < 2 { n_phi.max(1) } else { n_phi - 1 };
        HeightField {
            n_phi,
            n_z,
            phi0_rad: self.phi0_deg.to_radians(),
            dphi_rad: self.phi_span_deg.to_radians() / steps as f64,
            z0_mm: self.z0_mm,
            dz_mm: self.dz_mm,
            axis_xy_mm: self.axis_xy_mm,
            r_mm,
        }
    }
}

/// Reads a range image (`.png` 16-bit grey, or raw f32 otherwise) into a height field.
pub fn read_range_image(path: &Path, p: &RangeImageParams) -> Result<HeightField> {
    p.validate()?;
    let is_png = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if is_png {
        let img = image::open(path).map_err(|e| match e {
            image::ImageError::IoError(io) => Error::io(path, io),
            other => Error::format(path, format!("not a readable PNG: {other}")),
        })?;
        let image::DynamicImage::ImageLuma16(g) = img else {
            return Err(Error::format(path, "range images must be 16-bit greyscale PNGs"));
        };
        let (w, h) = (g.width() as usize, g.height() as usize);
        if w < 2 || h < 2 {
            return Err(Error::format(path, format!("range image is {w}×{h}; need at least 2×2")));
        }
        let scale = (p.r_max_mm - p.r_min_mm) / 65534.0;
        let mut r = vec![f64::NAN; w * h];
        for s in 0..h {
            for a in 0..w {
                let v = g.get_pixel(a as u32, (h - 1 - s) as u32)[0];
                if v > 0 {
                    r[a + w * s] = p.r_min_mm + (v - 1) as f64 * scale;
                }
            }
        }
        Ok(p.grid(w, h, r))
    } else {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let n_phi = p.raw_n_phi;
        if n_phi < 2 {
            return Err(Error::invalid("raw range images need raw_n_phi ≥ 2 (columns per row)"));
        }
        if bytes.len() % (4 * n_phi) != 0 || bytes.len() < 8 * n_phi {
            return Err(Error::format(
                path,
                format!("{} bytes is not a whole number (≥ 2) of rows of {n_phi} f32 radii", bytes.len()),
            ));
        }
        let r: Vec<f64> = bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64).collect();
        if let Some(i) = r.iter().position(|v| v.is_infinite() || (v.is_finite() && *v < 0.0)) {
            return Err(Error::format(path, format!("sample {i} is {} mm: radii must be ≥ 0 (NaN = none)", r[i])));
        }
        let n_z = r.len() / n_phi;
        Ok(p.grid(n_phi, n_z, r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field() -> HeightField {
        let (n_phi, n_z) = (32, 10);
        let r = (0..n_phi * n_z).map(|i| if i == 5 { f64::NAN } else { 80.0 + (i % 7) as f64 * 1.5 }).collect();
        HeightField {
            n_phi,
            n_z,
            phi0_rad: -std::f64::consts::PI,
            dphi_rad: 2.0 * std::f64::consts::PI / n_phi as f64,
            z0_mm: -20.0,
            dz_mm: 2.0,
            axis_xy_mm: [1.0, -2.0],
            r_mm: r,
        }
    }

    #[test]
    fn png_round_trip_is_within_one_quantisation_step() {
        let hf = field();
        let path = std::env::temp_dir().join(format!("ff-range-{}.png", std::process::id()));
        let (lo, hi) = super::super::write_heightfield_png16(&hf, &path).unwrap();
        let p = RangeImageParams {
            r_min_mm: lo,
            r_max_mm: hi,
            z0_mm: -20.0,
            dz_mm: 2.0,
            axis_xy_mm: [1.0, -2.0],
            ..Default::default()
        };
        let back = read_range_image(&path, &p).unwrap();
        let _ = std::fs::remove_file(&path);
        assert_eq!((back.n_phi, back.n_z), (hf.n_phi, hf.n_z));
        assert!((back.dphi_rad - hf.dphi_rad).abs() < 1e-12 && (back.phi0_rad - hf.phi0_rad).abs() < 1e-12);
        let step = (hi - lo) / 65534.0;
        for (a, b) in hf.r_mm.iter().zip(&back.r_mm) {
            assert_eq!(a.is_nan(), b.is_nan());
            if a.is_finite() {
                assert!((a - b).abs() <= step, "{a} vs {b}");
            }
        }
    }

    #[test]
    fn raw_round_trip_is_exact_for_f32_values_and_bad_sizes_are_rejected() {
        let hf = field();
        let path = std::env::temp_dir().join(format!("ff-range-{}.raw", std::process::id()));
        let bytes: Vec<u8> = hf.r_mm.iter().flat_map(|r| (*r as f32).to_le_bytes()).collect();
        std::fs::write(&path, &bytes).unwrap();
        let p = RangeImageParams { raw_n_phi: hf.n_phi, ..Default::default() };
        let back = read_range_image(&path, &p).unwrap();
        assert_eq!(back.n_z, hf.n_z);
        assert!(back.r_mm.iter().zip(&hf.r_mm).all(|(a, b)| (a.is_nan() && b.is_nan()) || a == b));
        std::fs::write(&path, &bytes[..bytes.len() - 3]).unwrap();
        let e = read_range_image(&path, &p).unwrap_err().to_string();
        assert!(e.contains("not a whole number"), "{e}");
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn eight_bit_pngs_and_bad_placements_are_rejected() {
        let path = std::env::temp_dir().join(format!("ff-range8-{}.png", std::process::id()));
        image::GrayImage::new(4, 4).save(&path).unwrap();
        let e = read_range_image(&path, &RangeImageParams::default()).unwrap_err().to_string();
        assert!(e.contains("16-bit"), "{e}");
        let _ = std::fs::remove_file(&path);
        let bad = RangeImageParams { r_min_mm: 10.0, r_max_mm: 5.0, ..Default::default() };
        assert!(bad.validate().is_err());
    }
}

#[cfg(test)]
mod decl_tests {
    use super::*;

    #[test]
    fn declared_fields_are_the_serde_fields() {
        let mut keys: Vec<String> = crate::decl::defaults::<ReadRangeImageParams>().keys().cloned().collect();
        let mut names: Vec<String> = ReadRangeImageParams::fields().iter().map(|f| f.name.to_string()).collect();
        keys.sort();
        names.sort();
        assert_eq!(keys, names);
        assert_eq!(ReadRangeImageParams::default().placement, RangeImageParams::default());
        // The engine's path: the flat JSON object of every field back into the struct.
        let flat = serde_json::Value::Object(crate::decl::defaults::<ReadRangeImageParams>());
        assert_eq!(serde_json::from_value::<ReadRangeImageParams>(flat).unwrap(), ReadRangeImageParams::default());
        let texture = ReadRangeImageParams::fields().pop().unwrap();
        assert!(texture.optional && !texture.required);
        assert_eq!(crate::decl::defaults::<ReadRangeImageParams>()["texture"], serde_json::Value::Null);
    }

    #[test]
    fn radii_must_increase_and_the_message_names_r_max_mm() {
        assert!(ReadRangeImageParams::default().validate().is_ok());
        for hi in [0.0, -5.0] {
            let e = ReadRangeImageParams {
                placement: RangeImageParams { r_max_mm: hi, ..Default::default() },
                ..Default::default()
            }
            .validate()
            .unwrap_err()
            .to_string();
            assert!(e.contains("`r_max_mm` must exceed r_min_mm (0)"), "{e}");
            assert!(!e.contains("`r_min_mm`"), "{e}");
        }
    }
}
