//! The head model: implicit bones, cavities, organs and the skin envelope, and the per-point
//! tissue classification.
//!
//! Coordinates are mm in patient LPS with the origin at the volume centre (+x left, +y
//! posterior, +z superior). Bilateral structures are modelled on the left (x ≥ 0) and
//! evaluated at |x|, so the undeformed head is exactly mirror symmetric.
//!
//! Two deformation frames implement the deformities: the *upper* frame (everything except the
//! mandibular group) is displaced below the Le Fort I level by the maxillary retrusion and the
//! short-face shift; the *mandibular* frame (mandible, lower teeth, lower lip, chin, neck) is
//! displaced in the body and chin by the mandibular retrusion, chin deviation and short-face
//! shift while rami and condyles stay in the joint. Each structure is evaluated at the pulled-back
//! point `p − D(p)`; the displacement fields are smooth with gradients below 1, so the map stays
//! one-to-one.

use super::dentition::{Dentition, ToothTissue};
use super::mandible::Mandible;
use super::params::PhantomParams;
use super::sdf::{self, Polyline2, V3};

/// Tissue labels of the phantom.
pub mod label {
    /// Air (outside the body and in airways/sinuses).
    pub const AIR: u8 = 0;
    /// Skin (outer ~2.5 mm of the soft tissue).
    pub const SKIN: u8 = 1;
    /// Subcutaneous and orbital fat.
    pub const FAT: u8 = 2;
    /// Muscle and other deep soft tissue (tongue, neck).
    pub const MUSCLE: u8 = 3;
    /// Cortical bone.
    pub const CORTICAL: u8 = 4;
    /// Cancellous bone / marrow.
    pub const CANCELLOUS: u8 = 5;
    /// Teeth (enamel and dentine).
    pub const TEETH: u8 = 6;
    /// Brain and spinal cord.
    pub const BRAIN: u8 = 7;
    /// Eye globe.
    pub const EYE: u8 = 8;
    /// Cartilage (nose, septum, ears).
    pub const CARTILAGE: u8 = 9;
    /// Metal (amalgam fillings).
    pub const METAL: u8 = 10;
}

/// Skin layer thickness (mm).
pub(crate) const SKIN_MM: f64 = 2.5;
/// Outer cortex thickness of bones (mm).
const CORTEX_MM: f64 = 2.2;

/// Cranial vault centre and outer / inner semi-axes (mm).
pub(crate) const VAULT_C: V3 = [0.0, 6.0, 30.0];
pub(crate) const VAULT_OUT: V3 = [70.0, 86.0, 76.0];
pub(crate) const VAULT_IN: V3 = [63.0, 79.0, 69.0];

/// Eye globe centre (left) and radius (mm).
pub(crate) const EYE_C: V3 = [32.0, -60.0, 1.0];
pub(crate) const EYE_R: f64 = 12.0;
/// Posterior end of the orbital cavity (mm, y).
pub(crate) const ORBIT_APEX_Y: f64 = -25.0;

/// Tissue and intensity at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tissue {
    /// Label (see [`label`]).
    pub label: u8,
    /// CT value in HU before noise and artefacts.
    pub hu: f32,
}

impl Tissue {
    #[inline]
    fn new(label: u8, hu: f32) -> Self {
        Tissue { label, hu }
    }
}

/// The deformable analytic head.
#[derive(Clone, Debug)]
pub struct HeadModel {
    teeth: Dentition,
    mandible: Mandible,
    pub(super) upper_arch: Polyline2,
    pub(super) upper_lip: Polyline2,
    pub(super) lower_lip: Polyline2,
    mand_retrusion_mm: f64,
    max_retrusion_mm: f64,
    short_face_mm: f64,
    chin_dev_mm: f64,
}

/// Which deformation frame a structure belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Frame {
    /// Cranium, midface, maxilla, upper teeth, nose, upper lip.
    Upper,
    /// Mandible, lower teeth, lower lip, chin, neck.
    Mandible,
}

fn parabola(y0: f64, k: f64, x_max: f64) -> Polyline2 {
    let n = 14;
    let mut pts = Vec::with_capacity(n + 2);
    for i in -1..=n as i32 {
        let x = x_max * i as f64 / n as f64;
        pts.push([x, y0 + k * x * x]);
    }
    let mut pl = Polyline2::new(pts);
    pl.set_midline_start();
    pl
}

impl HeadModel {
    /// Builds the model for `p` (parameters assumed validated).
    pub fn new(p: &PhantomParams) -> Self {
        let teeth = Dentition::new(p.metal_artifacts);
        let upper_arch = teeth.upper_arch.clone();
        HeadModel {
            teeth,
            mandible: Mandible::new(),
            upper_arch,
            upper_lip: parabola(-95.5, 0.026, 25.0),
            lower_lip: parabola(-93.0, 0.028, 24.0),
            mand_retrusion_mm: p.mandibular_retrusion_mm,
            max_retrusion_mm: p.maxillary_retrusion_mm,
            short_face_mm: p.short_face_mm,
            chin_dev_mm: p.chin_deviation_mm,
        }
    }

    /// Displacement (mm) of the given frame at world point `p`.
    #[inline]
    pub(crate) fn displacement(&self, frame: Frame, p: V3) -> V3 {
        let [_, y, z] = p;
        match frame {
            Frame::Upper => {
                // Ramps are wide enough that the pull-back stays one-to-one at the range
                // limits (see `deformation_fields_are_one_to_one_at_the_range_limits`).
                let w = sdf::smoothstep(-24.0, -50.0, z)
                    * sdf::smoothstep(-2.0, -40.0, y)
                    * (1.0 - sdf::smoothstep(-72.0, -100.0, z));
                [0.0, self.max_retrusion_mm * w, self.short_face_mm * w]
            }
            Frame::Mandible => {
                let wb = sdf::smoothstep(-6.0, -40.0, y) * sdf::smoothstep(-45.0, -62.0, z);
                let wz = sdf::smoothstep(-22.0, -58.0, z);
                [self.chin_dev_mm * wb, self.mand_retrusion_mm * wb, self.short_face_mm * wz]
            }
        }
    }

    /// Pulls a world point back into the undeformed frame (x mirrored to ≥ 0).
    #[inline]
    pub(crate) fn pull_back(&self, frame: Frame, p: V3) -> V3 {
        let q = sdf::sub(p, self.displacement(frame, p));
        [q[0].abs(), q[1], q[2]]
    }

    /// Pushes an undeformed point (any sign of x) forward into the world (fixed-point iteration).
    pub(crate) fn push_forward(&self, frame: Frame, q: V3) -> V3 {
        let mut p = q;
        for _ in 0..40 {
            p = sdf::add(q, self.displacement(frame, p));
        }
        p
    }

    /// Skin envelope at world point `p` (negative inside the body).
    #[inline]
    pub fn skin_sdf(&self, p: V3) -> f64 {
        let qu = self.pull_back(Frame::Upper, p);
        let qm = self.pull_back(Frame::Mandible, p);
        let mandible = self.mandible.sdf(qm);
        self.skin_from(qu, qm, mandible)
    }

    #[inline]
    fn skin_from(&self, qu: V3, qm: V3, mandible: f64) -> f64 {
        let s = sdf::smin(self.upper_skin(qu), self.lower_skin(qm, mandible), 6.0);
        s.max(-Self::nostril(qu))
    }

    /// Signed distance to the mandible at world point `p`.
    pub fn mandible_sdf(&self, p: V3) -> f64 {
        self.mandible.sdf(self.pull_back(Frame::Mandible, p))
    }

    /// Signed distance to the upper-frame bones at world point `p`.
    pub fn upper_bone_sdf(&self, p: V3) -> f64 {
        self.upper_bone(self.pull_back(Frame::Upper, p))
    }

    /// The dentition (left half, undeformed).
    pub(crate) fn dentition(&self) -> &Dentition {
        &self.teeth
    }

    /// True when world point `p` is inside a tooth of the upper (`true`) or lower arch.
    pub fn in_tooth(&self, p: V3, upper: bool) -> bool {
        let frame = if upper { Frame::Upper } else { Frame::Mandible };
        self.teeth.eval(self.pull_back(frame, p), upper).is_some()
    }

    /// Tissue at world point `p` (mm).
    #[inline]
    pub fn tissue(&self, p: V3) -> Tissue {
        use label::*;
        let qu = self.pull_back(Frame::Upper, p);
        let qm = self.pull_back(Frame::Mandible, p);
        let mandible = self.mandible.sdf(qm);
        let skin = self.skin_from(qu, qm, mandible);
        if skin > 0.0 {
            return Tissue::new(AIR, -1000.0);
        }
        // Teeth first: they sit inside the alveolar bone.
        let tooth = self.teeth.eval(qu, true).or_else(|| self.teeth.eval(qm, false));
        if let Some(t) = tooth {
            return match t {
                ToothTissue::Enamel => Tissue::new(TEETH, 2500.0),
                ToothTissue::Dentine => Tissue::new(TEETH, 2000.0),
                ToothTissue::Metal => Tissue::new(METAL, 6000.0),
            };
        }
        if mandible < 0.0 {
            return Self::bone(mandible, 1550.0);
        }
        let bone = self.upper_bone(qu);
        if bone < 0.0 {
            return Self::bone(bone, 1600.0);
        }
        if Self::nasal_cavity(qu) < 0.0 {
            // Septum: cartilage in front, a thin bony plate (vomer) behind, shown with the
            // partial-volume intensity of a 1 mm plate, so labelled cancellous.
            if qu[0] < 1.0 {
                return if qu[1] < -50.0 { Tissue::new(CARTILAGE, 110.0) } else { Tissue::new(CANCELLOUS, 450.0) };
            }
            if Self::turbinates(qu) < 0.0 {
                return Tissue::new(MUSCLE, 40.0);
            }
        }
        if self.airway(qu) < 0.0 {
            return Tissue::new(AIR, -1000.0);
        }
        let eye = sdf::sphere(qu, EYE_C, EYE_R);
        if eye < 0.0 {
            let lens = sdf::ellipsoid(qu, [EYE_C[0], EYE_C[1] - 9.0, EYE_C[2]], [4.5, 2.0, 4.5]);
            return Tissue::new(EYE, if lens < 0.0 { 90.0 } else { 12.0 });
        }
        if Self::cranial_cavity(qu) < 0.0 {
            let ventricle = sdf::ellipsoid(qu, [8.0, 4.0, 46.0], [5.0, 20.0, 7.0]);
            return Tissue::new(BRAIN, if ventricle < 0.0 { 8.0 } else { 32.0 });
        }
        if qu[1] > 0.0 && qu[0] < 8.0 && sdf::capsule(qu, [0.0, 28.0, -10.0], [0.0, 31.0, -140.0], 5.5) < 0.0 {
            return Tissue::new(BRAIN, 32.0);
        }
        if Self::orbit(qu) < 0.0 && qu[1] > -74.0 {
            return Tissue::new(FAT, -90.0);
        }
        let depth = -skin;
        if Self::nose(qu) < -SKIN_MM && qu[1] < -86.0 && depth > SKIN_MM {
            return Tissue::new(CARTILAGE, 110.0);
        }
        if Self::ear(qu) < -1.5 && depth > 1.5 {
            return Tissue::new(CARTILAGE, 110.0);
        }
        if depth < SKIN_MM {
            return Tissue::new(SKIN, 55.0);
        }
        let fat_mm = sdf::table(p[2], &[(-200.0, 5.0), (-60.0, 6.5), (-20.0, 6.5), (10.0, 3.0), (25.0, 2.5)]);
        if depth < SKIN_MM + fat_mm {
            return Tissue::new(FAT, -95.0);
        }
        Tissue::new(MUSCLE, 45.0)
    }

    #[inline]
    fn bone(d: f64, cortical_hu: f32) -> Tissue {
        if d > -CORTEX_MM {
            Tissue::new(label::CORTICAL, cortical_hu)
        } else {
            Tissue::new(label::CANCELLOUS, 400.0)
        }
    }
}

/// Filling centres in world coordinates (both sides), empty without fillings.
pub(crate) fn filling_centres(m: &HeadModel) -> Vec<V3> {
    let mut out = Vec::new();
    for t in m.dentition().upper.iter().chain(m.dentition().lower.iter()) {
        if let Some(c) = t.filling_centre() {
            let frame = if t.is_upper() { Frame::Upper } else { Frame::Mandible };
            for sx in [1.0, -1.0] {
                out.push(m.push_forward(frame, [c[0] * sx, c[1], c[2]]));
            }
        }
    }
    out
}
