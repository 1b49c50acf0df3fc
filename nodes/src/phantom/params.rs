//! Parameters of the procedural head phantom.

use serde::{Deserialize, Serialize};

use crate::decl::{Declared, Field};
use crate::{Error, Result};

/// Largest grid size accepted along any axis.
pub const MAX_DIM: usize = 256;

/// Parameters of [`head_phantom`](super::head_phantom).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhantomParams {
    /// Grid size (x, y, z) in voxels. Default `[160, 184, 200]`; each in 8..=256.
    pub dims: [usize; 3],
    /// Voxel spacing (x, y, z) in mm. Default `[1.2, 1.2, 1.2]`; each in (0, 10].
    ///
    /// The default grid covers 192 × 221 × 240 mm, the whole head from vertex to upper neck.
    pub spacing_mm: [f64; 3],
    /// Seed of the noise and artefact generators. Default 1; any u64.
    ///
    /// The anatomy itself does not depend on the seed, so labels are identical across seeds.
    pub seed: u64,
    /// Standard deviation of additive Gaussian CT noise in HU. Default 0 (off); range [0, 500].
    pub noise_hu: f64,
    /// Adds metal fillings to the first molars and streak artefacts radiating from them in
    /// axial slices. Default false.
    pub metal_artifacts: bool,
    /// Posterior displacement of the mandibular body and chin in mm (full in front of y = −40 mm;
    /// rami and condyles stay in the joint; soft tissue follows). Default 0; range [−10, 20]
    /// (negative = prognathism).
    pub mandibular_retrusion_mm: f64,
    /// Posterior displacement of the maxilla below the Le Fort I level, with the upper teeth and
    /// upper lip, in mm (ramping in between z = −24 and −50 mm and y = −2 and −40 mm).
    /// Default 0; range [−10, 15] (negative = maxillary protrusion).
    pub maxillary_retrusion_mm: f64,
    /// Reduction of the lower face height in mm: the dento-alveolar maxilla, both dental arches
    /// and the mandibular body move up by this amount (vertical maxillary deficiency). Default 0;
    /// range [−10, 12] (negative = long face).
    pub short_face_mm: f64,
    /// Lateral deviation of the chin towards the patient's left (+x) in mm, breaking mirror
    /// symmetry. Default 0; range [−15, 15].
    pub chin_deviation_mm: f64,
}

impl Default for PhantomParams {
    fn default() -> Self {
        PhantomParams {
            dims: [160, 184, 200],
            spacing_mm: [1.2, 1.2, 1.2],
            seed: 1,
            noise_hu: 0.0,
            metal_artifacts: false,
            mandibular_retrusion_mm: 0.0,
            maxillary_retrusion_mm: 0.0,
            short_face_mm: 0.0,
            chin_deviation_mm: 0.0,
        }
    }
}

impl PhantomParams {
    /// Rejects out-of-range values with a message naming the field and its valid range.
    pub fn validate(&self) -> Result<()> {
        for (a, &n) in self.dims.iter().enumerate() {
            if !(8..=MAX_DIM).contains(&n) {
                return Err(Error::invalid(format!(
                    "phantom dims[{a}] = {n} is out of range; use 8..={MAX_DIM} voxels per axis \
                     (increase spacing_mm to cover the head with fewer voxels)"
                )));
            }
        }
        for (a, &s) in self.spacing_mm.iter().enumerate() {
            if !(s.is_finite() && s > 0.0 && s <= 10.0) {
                return Err(Error::invalid(format!(
                    "phantom spacing_mm[{a}] = {s} is out of range; use a finite value in (0, 10] mm"
                )));
            }
        }
        let ranged = [
            ("noise_hu", self.noise_hu, 0.0, 500.0),
            ("mandibular_retrusion_mm", self.mandibular_retrusion_mm, -10.0, 20.0),
            ("maxillary_retrusion_mm", self.maxillary_retrusion_mm, -10.0, 15.0),
            ("short_face_mm", self.short_face_mm, -10.0, 12.0),
            ("chin_deviation_mm", self.chin_deviation_mm, -15.0, 15.0),
        ];
        for (name, v, lo, hi) in ranged {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(Error::invalid(format!(
                    "phantom {name} = {v} is out of range; use a value in [{lo}, {hi}]"
                )));
            }
        }
        Ok(())
    }
}

impl Declared for PhantomParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::ints("dims", 3, 8, MAX_DIM as i64, "voxels", "grid size along x, y, z"),
            Field::floats("spacing_mm", 3, 0.05, 10.0, "mm", "voxel spacing along x, y, z"),
            Field::int("seed", 0, i64::MAX, "", "seed for noise and metal streaks"),
            Field::float("noise_hu", 0.0, 500.0, "HU", "Gaussian noise standard deviation (0 = off)"),
            Field::bool("metal_artifacts", "metal fillings with streak artefacts at the teeth"),
            Field::float("mandibular_retrusion_mm", -10.0, 20.0, "mm", "mandible set back (class II deformity)"),
            Field::float("maxillary_retrusion_mm", -10.0, 15.0, "mm", "maxilla set back (class III deformity)"),
            Field::float("short_face_mm", -10.0, 12.0, "mm", "lower face height reduced by this much"),
            Field::float("chin_deviation_mm", -15.0, 15.0, "mm", "chin shifted towards patient left (breaks symmetry)"),
        ]
    }
}

#[cfg(test)]
mod decl_tests {
    use super::*;

    #[test]
    fn declared_fields_are_the_serde_fields() {
        let names: Vec<&str> = PhantomParams::fields().iter().map(|f| f.name).collect();
        let mut keys: Vec<String> = crate::decl::defaults::<PhantomParams>().keys().cloned().collect();
        let mut sorted: Vec<String> = names.iter().map(|s| s.to_string()).collect();
        keys.sort();
        sorted.sort();
        assert_eq!(keys, sorted);
        assert_eq!(names[0], "dims");
    }
}
