//! Signed radial error map on the height field (THESIS §20.4, thesis §8.1.2, Fig. 8.1b).

use super::volume::check_same_chart;
use crate::decl::{Declared, Field};
use crate::error::{Error, Result};
use crate::rangescan::{heightfield_to_mesh, HeightFieldMeshParams};
use crate::{HeightField, TriMesh};
use image::RgbImage;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Parameters of [`error_map`] and [`error_mesh`], and where the map's PNG goes
/// ([`ErrorMap::write_png`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ErrorMapParams {
    /// |e| (mm) at and beyond which the colour is fully red or green. Default 3 mm.
    pub saturation_mm: f64,
    /// The PNG of the map on the (φ, z) grid (not used by [`error_map`] itself). Default
    /// `out/error_map.png`.
    pub path: PathBuf,
}

impl Default for ErrorMapParams {
    fn default() -> Self {
        Self { saturation_mm: 3.0, path: PathBuf::from("out/error_map.png") }
    }
}

impl Declared for ErrorMapParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::float("saturation_mm", 1e-3, 1e3, "mm", "|e| at which the colour is fully red or green"),
            Field::out_file("path", "PNG of the map on the (φ, z) grid"),
        ]
    }
    fn validate(&self) -> Result<()> {
        // The inherent check (an associated function of the type itself wins over the trait's).
        ErrorMapParams::validate(self)
    }
}

impl ErrorMapParams {
    /// The saturation must be finite and positive.
    pub fn validate(&self) -> Result<()> {
        if !(self.saturation_mm.is_finite() && self.saturation_mm > 0.0) {
            return Err(Error::invalid(format!("saturation_mm must be positive, got {}", self.saturation_mm)));
        }
        Ok(())
    }
}

/// Colour of a signed error e (mm), thesis (spec-2): s = min(|e|/d_max, 1),
/// colour = (1 − s)·blue + s·(red if e > 0 else green). NaN → black.
pub fn error_color(e_mm: f64, saturation_mm: f64) -> [u8; 3] {
    if !e_mm.is_finite() {
        return [0, 0, 0];
    }
    let s = (e_mm.abs() / saturation_mm).min(1.0);
    let hi = (255.0 * s).round() as u8;
    let blue = (255.0 * (1.0 - s)).round() as u8;
    if e_mm > 0.0 {
        [hi, 0, blue]
    } else {
        [0, hi, blue]
    }
}

/// Per-sample signed radial error e = ρ_post − ρ_pred (mm; positive = post-operative surface in
/// front of, i.e. outside, the prediction), NaN where either field has no sample. Errors when
/// the charts differ or no sample is valid in both.
pub fn signed_error(predicted: &HeightField, post: &HeightField) -> Result<Vec<f64>> {
    check_same_chart(predicted, post)?;
    let e: Vec<f64> = predicted
        .r_mm
        .iter()
        .zip(&post.r_mm)
        .map(|(a, b)| if a.is_finite() && b.is_finite() { b - a } else { f64::NAN })
        .collect();
    if !e.iter().any(|x| x.is_finite()) {
        return Err(Error::invalid(
            "the predicted and post-operative height fields do not overlap: no (φ, z) sample is valid in both",
        ));
    }
    Ok(e)
}

/// The error map on the common (φ, z) grid.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorMap {
    /// Angles.
    pub n_phi: usize,
    /// Slices.
    pub n_z: usize,
    /// e = ρ_post − ρ_pred per sample (angle fastest), NaN where undefined.
    pub error_mm: Vec<f64>,
    /// Colour per sample ([`error_color`]).
    pub colors: Vec<[u8; 3]>,
    /// The saturation used.
    pub saturation_mm: f64,
}

impl ErrorMap {
    /// The map as an `n_phi × n_z` image, slice `n_z − 1` on the top row (as
    /// `rangescan::write_heightfield_png16`), angle index growing to the right.
    pub fn to_image(&self) -> RgbImage {
        RgbImage::from_fn(self.n_phi as u32, self.n_z as u32, |x, y| {
            image::Rgb(self.colors[x as usize + self.n_phi * (self.n_z - 1 - y as usize)])
        })
    }
    /// Writes [`Self::to_image`] as PNG (creating the folder).
    pub fn write_png(&self, path: &Path) -> Result<()> {
        crate::render::write_png(&self.to_image(), path)
    }
    /// Shares of the defined samples that are saturated red (e ≥ d_max), saturated green
    /// (e ≤ −d_max), and near zero (|e| < d_max / 10), plus the defined count.
    pub fn shares(&self) -> (f64, f64, f64, usize) {
        let v: Vec<f64> = self.error_mm.iter().copied().filter(|e| e.is_finite()).collect();
        let n = v.len().max(1) as f64;
        let d = self.saturation_mm;
        let count = |f: &dyn Fn(f64) -> bool| v.iter().filter(|&&e| f(e)).count() as f64 / n;
        (count(&|e| e >= d), count(&|e| e <= -d), count(&|e| e.abs() < d / 10.0), v.len())
    }
}

/// The signed error map of `post` against `predicted` (§20.4).
pub fn error_map(predicted: &HeightField, post: &HeightField, p: &ErrorMapParams) -> Result<ErrorMap> {
    p.validate()?;
    let error_mm = signed_error(predicted, post)?;
    let colors = error_mm.iter().map(|&e| error_color(e, p.saturation_mm)).collect();
    Ok(ErrorMap { n_phi: predicted.n_phi, n_z: predicted.n_z, error_mm, colors, saturation_mm: p.saturation_mm })
}

/// The prediction's height-field mesh (`rangescan::heightfield_to_mesh`, seam closed on a full
/// circle) textured with the error map: vertex `colors` from [`error_color`] and an `error_mm`
/// attribute (NaN, drawn black, where the post-operative field has no sample). Vertices are
/// matched to samples through the mesh's (φ, z) chart.
pub fn error_mesh(predicted: &HeightField, post: &HeightField, p: &ErrorMapParams) -> Result<(TriMesh, ErrorMap)> {
    let map = error_map(predicted, post, p)?;
    let mut mesh = heightfield_to_mesh(predicted, &HeightFieldMeshParams::default())?;
    let chart = mesh.chart.as_ref().ok_or_else(|| Error::invalid("height-field mesh has no chart"))?;
    let (na, nz) = (predicted.n_phi as i64, predicted.n_z as i64);
    let mut err = Vec::with_capacity(chart.len());
    for &[phi, z] in chart {
        let a = ((phi - predicted.phi0_rad) / predicted.dphi_rad).round() as i64;
        let s = ((z - predicted.z0_mm) / predicted.dz_mm).round() as i64;
        if !(0..nz).contains(&s) {
            return Err(Error::invalid(format!("mesh vertex at z = {z} mm lies off the height-field grid")));
        }
        err.push(map.error_mm[(a.rem_euclid(na) + na * s) as usize]);
    }
    mesh.colors = Some(err.iter().map(|&e| error_color(e, p.saturation_mm)).collect());
    mesh.attributes.insert("error_mm".into(), err);
    Ok((mesh, map))
}
