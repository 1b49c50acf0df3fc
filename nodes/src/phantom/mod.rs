//! Procedural CT head phantom: the default input of the surgery-simulation pipeline.
//!
//! [`head_phantom`] voxelises an analytic adult head built from signed-distance primitives
//! (ellipsoids, superellipsoids, round cones, capsules, swept rounded rectangles, extruded
//! polygons; smooth unions and subtractions) and returns the CT in HU, its ground-truth tissue
//! labels and named landmarks. Anatomy: cranial vault with diploë and skull base, brain with
//! ventricles, orbits open behind the eyes (orbital fat, globes with lenses), nasal cavity with
//! septum and nasal bones, maxillary sinuses, pharynx, zygomas and arches, maxilla with palate
//! and upper alveolus, 28 teeth (enamel, dentine, roots), mandible (symphysis with chin, body,
//! rami, coronoids, condyles in glenoid fossae), cervical spine, and a skin envelope with scalp,
//! brows, closed eyelids, nose (cartilage, nostrils), lips, cheeks, chin, ears and neck. Soft
//! tissue is layered by depth below the skin: 2.5 mm skin, 2.5–6.5 mm fat, then muscle.
//!
//! Frame: mm in patient LPS (+x left, +y posterior, +z superior) with the origin at the volume
//! centre, so `origin_mm = −(dims − 1)/2 · spacing_mm`. The face looks along −y; a cylindrical
//! range scan about the z axis sees forehead, eyes, nose, lips and chin as a height field.
//!
//! Maxilla (below a Le Fort I cut at z ≈ −33 mm), mandible (teeth 2 mm apart, condyles 4 mm
//! from the fossae) and the chin (below the lower incisor apices, z < −94 mm) are separate or
//! separable bone structures; see the test `mandible_and_maxilla_are_separate_bone_components`.
//!
//! Landmarks ([`REQUIRED_LANDMARKS`]): on the skin `glabella`, `nasion`, `pronasale`,
//! `subnasale`, `labrale_superius`, `labrale_inferius`, `pogonion`, `exocanthion_r/l`,
//! `tragus_r/l`; on hard tissue `i_point` (upper incisal point), `molar_17`/`molar_27` (centre
//! of the occlusal surface), `condyle_r/l` (top of the condyle), `gonion_r/l`, `pogonion_bone`,
//! `menton`. Suffix `_r` is the patient's right (−x). All follow the deformities.
//!
//! The anatomy is exactly mirror symmetric about x = 0 unless `chin_deviation_mm ≠ 0`; the seed
//! only drives noise and streak artefacts. See also: [`PhantomParams`] for the deformities.

mod anatomy;
mod artifacts;
mod dentition;
mod landmarks;
mod mandible;
mod params;
pub mod preview;
mod sdf;
mod skin;
mod skull;
#[cfg(test)]
mod tests;

use rayon::prelude::*;

pub use self::anatomy::{label, HeadModel, Tissue};
pub use self::params::{PhantomParams, MAX_DIM};

use crate::{Error, LabelVolume, Landmarks, Result, Volume, VoxelData};

/// Height (mm) of a horizontal Le Fort I cut in the undeformed phantom: above the upper tooth
/// apices (canine apex at z ≈ −38 mm), through the maxillary sinuses and nasal cavity.
pub const LE_FORT_I_Z_MM: f64 = -33.0;
/// Coronal plane (mm, y) of a bilateral sagittal split in the undeformed phantom: behind the
/// lower second molars (y ≈ −44 mm) and in front of the rami's anterior border at the occlusal level.
pub const BSSO_Y_MM: f64 = -24.0;
/// Height (mm) of a horizontal genioplasty cut in the undeformed phantom: below the lower
/// incisor and canine apices (z ≥ −93 mm) and above menton (z ≈ −111 mm).
pub const GENIOPLASTY_Z_MM: f64 = -97.0;

/// Landmarks every phantom carries (more may be present).
pub const REQUIRED_LANDMARKS: [&str; 20] = [
    "nasion",
    "subnasale",
    "pogonion",
    "pronasale",
    "i_point",
    "molar_17",
    "molar_27",
    "exocanthion_r",
    "exocanthion_l",
    "tragus_r",
    "tragus_l",
    "condyle_r",
    "condyle_l",
    "pogonion_bone",
    "menton",
    "gonion_r",
    "gonion_l",
    "glabella",
    "labrale_superius",
    "labrale_inferius",
];

/// Landmarks that lie on the skin surface; the others lie on bone or teeth.
pub const SKIN_LANDMARKS: [&str; 11] = [
    "nasion",
    "subnasale",
    "pogonion",
    "pronasale",
    "exocanthion_r",
    "exocanthion_l",
    "tragus_r",
    "tragus_l",
    "glabella",
    "labrale_superius",
    "labrale_inferius",
];

/// A generated phantom.
#[derive(Clone, Debug, PartialEq)]
pub struct Phantom {
    /// CT volume, `VoxelData::I16` in HU (air −1000).
    pub ct: Volume,
    /// Ground-truth tissue labels on the same grid (see [`label_names`]).
    pub labels: LabelVolume,
    /// Named landmarks in mm (same frame as the volumes).
    pub landmarks: Landmarks,
}

/// Label value → tissue name, sorted by value.
pub fn label_names() -> Vec<(u8, String)> {
    [
        (label::AIR, "air"),
        (label::SKIN, "skin"),
        (label::FAT, "fat"),
        (label::MUSCLE, "muscle"),
        (label::CORTICAL, "cortical_bone"),
        (label::CANCELLOUS, "cancellous_bone"),
        (label::TEETH, "teeth"),
        (label::BRAIN, "brain"),
        (label::EYE, "eye"),
        (label::CARTILAGE, "cartilage"),
        (label::METAL, "metal"),
    ]
    .into_iter()
    .map(|(l, n)| (l, n.to_string()))
    .collect()
}

/// Tissue label at one point (mm, phantom frame) without voxelising: analytic ground truth.
pub fn classify_point(p: &PhantomParams, x_mm: [f64; 3]) -> Result<u8> {
    p.validate()?;
    Ok(HeadModel::new(p).tissue(x_mm).label)
}

/// Voxel-centre coordinate (mm) of index `i` on an axis with `n` voxels: exact mirror pairs.
#[inline]
fn axis_mm(i: usize, n: usize, spacing_mm: f64) -> f64 {
    (i as f64 - (n - 1) as f64 * 0.5) * spacing_mm
}

/// Generates the head phantom: CT (HU), labels and landmarks.
///
/// Deterministic: the same parameters give bit-identical output regardless of thread count
/// (noise uses one ChaCha8 stream per axial slice). Cost is ~1 µs per voxel per core.
pub fn head_phantom(p: &PhantomParams) -> Result<Phantom> {
    p.validate()?;
    let model = HeadModel::new(p);
    let [nx, ny, nz] = p.dims;
    let sp = p.spacing_mm;
    let n_slice = nx * ny;
    let mut labels = vec![0u8; n_slice * nz];
    let mut hu = vec![0i16; n_slice * nz];
    let streaks = p.metal_artifacts.then(|| artifacts::Streaks::new(anatomy::filling_centres(&model), p.seed));
    let xs: Vec<f64> = (0..nx).map(|i| axis_mm(i, nx, sp[0])).collect();
    labels.par_chunks_mut(n_slice).zip(hu.par_chunks_mut(n_slice)).enumerate().for_each(|(k, (ls, hs))| {
        let z = axis_mm(k, nz, sp[2]);
        let streak = streaks.as_ref().filter(|s| s.touches_slice(z));
        let mut noise = (p.noise_hu > 0.0).then(|| artifacts::SliceNoise::new(p.seed, k));
        for j in 0..ny {
            let y = axis_mm(j, ny, sp[1]);
            for (i, &x) in xs.iter().enumerate() {
                let t = model.tissue([x, y, z]);
                let mut v = t.hu as f64;
                if let Some(s) = streak {
                    v += s.offset_hu(x, y, z);
                }
                if let Some(g) = noise.as_mut() {
                    v += p.noise_hu * g.normal();
                }
                let idx = i + nx * j;
                ls[idx] = t.label;
                hs[idx] = v.round().clamp(i16::MIN as f64, i16::MAX as f64) as i16;
            }
        }
    });
    let landmarks = landmarks::compute(&model);
    for name in REQUIRED_LANDMARKS {
        if landmarks.get(name).is_none() {
            return Err(Error::Numerical(format!(
                "phantom landmark '{name}' could not be located on the model surface; \
                 reduce the deformity parameters"
            )));
        }
    }
    let origin_mm = [axis_mm(0, nx, sp[0]), axis_mm(0, ny, sp[1]), axis_mm(0, nz, sp[2])];
    Ok(Phantom {
        ct: Volume { dims: p.dims, spacing_mm: sp, origin_mm, data: VoxelData::I16(hu) },
        labels: LabelVolume { dims: p.dims, spacing_mm: sp, origin_mm, labels, names: label_names() },
        landmarks,
    })
}
