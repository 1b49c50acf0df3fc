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
const SKIN_MM: f64 = 2.5;
/// Outer cortex thickness of bones (mm).
const CORTEX_MM: f64 = 2.2;

/// Cranial vault centre and outer / inner semi-axes (mm).
const VAULT_C: V3 = [0.0, 6.0, 30.0];
const VAULT_OUT: V3 = [70.0, 86.0, 76.0];
const VAULT_IN: V3 = [63.0, 79.0, 69.0];
/// Scalp thickness over the vault (mm).
const SCALP_MM: f64 = 6.0;

/// Eye globe centre (left) and radius (mm).
pub(crate) const EYE_C: V3 = [32.0, -60.0, 1.0];
pub(crate) const EYE_R: f64 = 12.0;
/// Posterior end of the orbital cavity (mm, y).
pub(crate) const ORBIT_APEX_Y: f64 = -25.0;

/// Nose body outline in (y, z): root, tip, columella base, alar base.
const NOSE_BODY: [[f64; 2]; 5] = [
    [-81.0, 6.0],
    [-104.0, -24.0],
    [-93.0, -38.0],
    [-80.0, -40.0],
    [-76.0, 4.0],
];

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
    upper_arch: Polyline2,
    upper_lip: Polyline2,
    lower_lip: Polyline2,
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
                [
                    self.chin_dev_mm * wb,
                    self.mand_retrusion_mm * wb,
                    self.short_face_mm * wz,
                ]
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

    // ---------------------------------------------------------------- upper skeleton

    /// Height of the skull-base plate's mid-surface at `y` (mm).
    #[inline]
    fn base_z(y: f64) -> f64 {
        17.0 - 27.0 * sdf::smoothstep(-45.0, 5.0, y) - 8.0 * sdf::smoothstep(5.0, 35.0, y)
    }

    /// Cranial cavity (brain space) distance at `q`.
    #[inline]
    fn cranial_cavity(q: V3) -> f64 {
        sdf::ellipsoid(q, VAULT_C, VAULT_IN).max(Self::base_z(q[1]) + 4.0 - q[2])
    }

    #[inline]
    fn orbit(q: V3) -> f64 {
        let [x, y, z] = q;
        if y > ORBIT_APEX_Y + 3.0 || !(-25.0..=25.0).contains(&z) || !(8.0..=56.0).contains(&x) {
            return sdf::FAR;
        }
        let t = ((y + 75.0) / (ORBIT_APEX_Y + 75.0)).clamp(0.0, 1.0);
        let rx = sdf::lerp(19.0, 12.0, t);
        let rz = sdf::lerp(16.0, 10.0, t);
        let e = 2.6;
        let f = ((x - EYE_C[0]).abs() / rx).powf(e) + ((z - EYE_C[2]).abs() / rz).powf(e);
        let cross = (f.powf(1.0 / e) - 1.0) * rx.min(rz);
        cross.max(y - ORBIT_APEX_Y)
    }

    #[inline]
    fn nasal_cavity(q: V3) -> f64 {
        let [x, y, z] = q;
        if x > 20.0 || !(-45.0..=12.0).contains(&z) || y > -8.0 {
            return sdf::FAR;
        }
        let t = ((9.0 - z) / 50.0).clamp(0.0, 1.0);
        let hw = sdf::lerp(5.0, 13.0, t);
        (x - hw)
            .max(-41.0 - z)
            .max(z - 9.0)
            .max(-90.0 - y)
            .max(y + 12.0)
    }

    #[inline]
    fn sinus(q: V3) -> f64 {
        if q[0] < 10.0 || q[2] > -15.0 || q[2] < -43.0 {
            return sdf::FAR;
        }
        sdf::ellipsoid(q, [24.5, -55.0, -29.0], [11.0, 18.0, 10.0])
    }

    #[inline]
    fn pharynx(q: V3) -> f64 {
        let [x, y, z] = q;
        if x > 16.0 || !(-115.0..=-10.0).contains(&z) || !(-22.0..=12.0).contains(&y) {
            return sdf::FAR;
        }
        let s = [x * 0.55, y, z];
        let naso = sdf::capsule(q, [0.0, -14.0, -31.0], [0.0, -3.0, -26.0], 5.5);
        sdf::capsule(s, [0.0, 0.0, -24.0], [0.0, 1.0, -106.0], 5.5).min(naso)
    }

    /// Inferior and middle nasal conchae (mucosa-covered), attached to the lateral walls.
    #[inline]
    fn turbinates(q: V3) -> f64 {
        let inferior = sdf::capsule(q, [11.5, -74.0, -33.0], [11.5, -22.0, -30.0], 4.5);
        let middle = sdf::capsule(q, [8.5, -66.0, -15.0], [8.5, -28.0, -12.0], 3.2);
        inferior.min(middle)
    }

    /// Air spaces inside the head (nasal cavity, maxillary sinuses, pharynx).
    #[inline]
    fn airway(&self, q: V3) -> f64 {
        let nasal = Self::nasal_cavity(q).max(-86.0 - q[1]);
        nasal.min(Self::sinus(q)).min(Self::pharynx(q))
    }

    #[inline]
    fn upper_alveolus(&self, q: V3) -> f64 {
        let [x, y, z] = q;
        if !(-62.0..=-30.0).contains(&z) {
            return sdf::FAR;
        }
        let Some(hit) = self.upper_arch.closest([x, y], 12.0) else {
            return sdf::FAR;
        };
        let s = hit.arc;
        let z_crest = sdf::table(s, &[(0.0, -55.5), (30.0, -56.0), (45.0, -57.5)]);
        let z_top = -37.0;
        let ht = sdf::table(s, &[(0.0, 5.6), (20.0, 6.5), (40.0, 7.5)]);
        let n = Polyline2::signed_offset(&hit);
        sdf::round_rect(
            n,
            z - 0.5 * (z_crest + z_top),
            ht,
            0.5 * (z_top - z_crest),
            2.0,
        )
    }

    /// Signed distance to the bones of the upper frame (cranium, midface, maxilla, spine) at
    /// `q` (x ≥ 0, undeformed).
    #[inline]
    pub(crate) fn upper_bone(&self, q: V3) -> f64 {
        let [x, y, z] = q;
        let fy = Self::base_z(y);
        // Cranium: outer ellipsoid above the base's lower surface minus the cranial cavity.
        let mut d = sdf::ellipsoid(q, VAULT_C, VAULT_OUT)
            .max(fy - 4.0 - z)
            .max(-Self::cranial_cavity(q));
        // Foramen magnum.
        let fm = ((x).hypot(y - 28.0) - 15.0).max(z - fy - 8.0);
        d = d.max(-fm);
        if z < 30.0 && y < 30.0 {
            // Midface block, brow ridge, zygomas, arches, temporal bones, palate, alveolus.
            let mut face = sdf::FAR;
            if y < -10.0 && z > -50.0 {
                face = sdf::superellipsoid(q, [0.0, -48.0, -12.0], [50.0, 31.0, 30.0], 3.0);
                face = sdf::smin(
                    face,
                    sdf::ellipsoid(q, [0.0, -64.0, 17.0], [46.0, 17.0, 7.5]),
                    5.0,
                );
                face = sdf::smin(
                    face,
                    sdf::ellipsoid(q, [49.0, -60.0, -12.0], [9.0, 11.0, 12.0]),
                    4.0,
                );
            }
            if x > 40.0 && z > -30.0 && z < 10.0 {
                face = face
                    .min(sdf::capsule(
                        q,
                        [52.0, -55.0, -13.0],
                        [61.0, -3.0, -9.0],
                        3.8,
                    ))
                    .min(sdf::ellipsoid(q, [57.0, 12.0, -5.0], [11.0, 16.0, 11.0]));
            }
            if z < -30.0 && y < -15.0 {
                let pal = ((x / 24.0).hypot((y + 54.0) / 30.0) - 1.0) * 24.0;
                face = face
                    .min(pal.max((z + 43.5).abs() - 3.5))
                    .min(self.upper_alveolus(q));
            }
            d = d.min(face);
            // Cavities.
            let glenoid = if x > 30.0 && y > -12.0 && y < 20.0 && z < 0.0 && z > -35.0 {
                sdf::ellipsoid(q, [50.0, 4.0, -17.0], [14.5, 9.5, 9.5])
            } else {
                sdf::FAR
            };
            let cav = Self::orbit(q)
                .min(Self::nasal_cavity(q))
                .min(Self::sinus(q))
                .min(glenoid);
            d = d.max(-cav);
            // Nasal bones and anterior nasal spine.
            if x < 14.0 && y < -8.0 && z < 16.0 && z > -48.0 {
                let nasal_bones =
                    sdf::round_cone(q, [0.0, -78.5, 11.0], [0.0, -88.0, -12.0], 4.5, 2.5);
                let ans = sdf::capsule(q, [0.0, -80.0, -40.0], [0.0, -91.0, -39.5], 1.8);
                d = d.min(nasal_bones).min(ans);
            }
        }
        if y > 0.0 && z < -22.0 && x < 28.0 {
            d = d.min(Self::spine(q));
        }
        d
    }

    /// Cervical vertebrae C1–C5 (bodies, arches, spinous processes).
    #[inline]
    fn spine(q: V3) -> f64 {
        let [x, y, z] = q;
        let mut d = sdf::FAR;
        for k in 0..5 {
            let zc = -36.0 - 17.0 * k as f64;
            if (z - zc).abs() > 16.0 {
                continue;
            }
            let hh = if k == 0 { 4.5 } else { 6.5 };
            let body = if k == 0 {
                sdf::FAR
            } else {
                sdf::extrude(x.hypot(y - 16.0) - 8.5, z - zc, hh - 1.0) - 1.0
            };
            let r = x.hypot(y - 31.0);
            let ring = sdf::extrude((r - 9.5).abs() - 2.2, z - zc, hh - 2.5).max(20.0 - y);
            let lat = sdf::capsule(q, [8.0, 22.0, zc], [24.0, 24.0, zc], 3.0);
            let spinous = sdf::capsule(q, [0.0, 40.0, zc], [0.0, 50.0, zc - 6.0], 3.0);
            d = d.min(body).min(ring).min(spinous).min(lat);
        }
        d
    }

    // ---------------------------------------------------------------- soft tissue

    #[inline]
    fn nose(q: V3) -> f64 {
        let [x, y, z] = q;
        if x > 26.0 || y > -70.0 || !(-50.0..=14.0).contains(&z) {
            return sdf::FAR;
        }
        let dorsum = sdf::round_cone(q, [0.0, -82.0, 8.0], [0.0, -106.5, -25.0], 3.8, 7.0);
        let columella = sdf::round_cone(q, [0.0, -106.5, -25.0], [0.0, -93.0, -39.0], 7.0, 4.2);
        let alae = sdf::ellipsoid(q, [12.5, -94.0, -34.0], [8.0, 9.0, 7.0]);
        // Solid body between dorsum, columella and face, widening towards the base.
        let hw = sdf::lerp(4.0, 13.0, ((8.0 - z) / 46.0).clamp(0.0, 1.0));
        let body = sdf::extrude(sdf::polygon([y, z], &NOSE_BODY) + 2.0, x, hw - 2.0) - 2.0;
        let n = sdf::smin(sdf::smin(dorsum, columella, 3.0), body, 4.0);
        sdf::smin(n, alae, 5.0)
    }

    #[inline]
    fn nostril(q: V3) -> f64 {
        if q[0] > 14.0 || q[2] > -30.0 || q[2] < -50.0 || q[1] > -85.0 {
            return sdf::FAR;
        }
        sdf::ellipsoid(q, [6.0, -100.0, -42.0], [3.2, 6.0, 3.8])
    }

    #[inline]
    fn ear(q: V3) -> f64 {
        if q[0] < 50.0 || q[2] > 30.0 || q[2] < -45.0 || q[1] < -15.0 || q[1] > 45.0 {
            return sdf::FAR;
        }
        let auricle = sdf::ellipsoid(q, [70.0, 17.0, -6.0], [7.0, 12.0, 27.0]);
        let tragus = sdf::sphere(q, [68.5, 1.0, -10.0], 5.0);
        sdf::smin(auricle, tragus, 3.0)
    }

    #[inline]
    fn lip(curve: &Polyline2, q: V3, zc: f64) -> f64 {
        if (q[2] - zc).abs() > 12.0 || q[1] > -60.0 {
            return sdf::FAR;
        }
        let Some(hit) = curve.closest([q[0], q[1]], 10.0) else {
            return sdf::FAR;
        };
        let r = sdf::table(hit.arc, &[(0.0, 6.3), (16.0, 5.6), (30.0, 3.0)]);
        hit.dist.hypot(q[2] - zc) - r
    }

    /// Skin-envelope parts of the upper frame at `q` (x ≥ 0, undeformed).
    #[inline]
    fn upper_skin(&self, q: V3) -> f64 {
        let r = [
            VAULT_OUT[0] + SCALP_MM,
            VAULT_OUT[1] + SCALP_MM,
            VAULT_OUT[2] + SCALP_MM,
        ];
        let mut s = sdf::ellipsoid(q, VAULT_C, r);
        if q[1] < 0.0 && q[2] < 40.0 && q[2] > -80.0 {
            // Face mask with eye sockets, refilled by the closed eyelids.
            let mut face = sdf::superellipsoid(q, [0.0, -52.0, -16.0], [60.0, 36.0, 38.0], 2.5);
            let socket = {
                // Centred lateral of the globe: the lateral canthus lies well behind the cornea.
                let f = (((q[0] - EYE_C[0] - 3.0) / 18.5).powi(2)
                    + ((q[2] - EYE_C[2]) / 12.5).powi(2))
                .sqrt();
                ((f - 1.0) * 12.5).max(q[1] - EYE_C[1])
            };
            face = -sdf::smin(-face, socket, 5.0);
            let brow = sdf::ellipsoid(q, [0.0, -66.0, 17.0], [47.0, 22.5, 9.5]);
            let cheek = sdf::ellipsoid(q, [44.0, -46.0, -34.0], [19.0, 32.0, 24.0]);
            let upper_lip_body = sdf::ellipsoid(q, [0.0, -79.0, -49.0], [27.0, 18.0, 12.0]);
            let lids = sdf::sphere(q, EYE_C, EYE_R + SKIN_MM);
            face = sdf::smin(face, brow, 6.0);
            face = sdf::smin(face, lids, 3.0);
            face = sdf::smin(face, cheek, 8.0);
            face = sdf::smin(face, Self::nose(q), 4.0);
            face = sdf::smin(face, upper_lip_body, 5.0);
            face = sdf::smin(face, Self::lip(&self.upper_lip, q, -55.0), 4.0);
            s = sdf::smin(s, face, 6.0);
        }
        sdf::smin(s, Self::ear(q), 3.0)
    }

    /// Skin-envelope parts of the mandibular frame at `q` (x ≥ 0, undeformed).
    #[inline]
    fn lower_skin(&self, q: V3, mandible: f64) -> f64 {
        let mut s = mandible - 9.5;
        // Masseter over the ramus.
        s = sdf::smin(
            s,
            sdf::ellipsoid(q, [49.0, -14.0, -58.0], [11.0, 22.0, 30.0]),
            8.0,
        );
        s = sdf::smin(s, Self::lip(&self.lower_lip, q, -70.5), 4.0);
        s = sdf::smin(
            s,
            sdf::ellipsoid(q, [0.0, -93.0, -100.0], [16.0, 12.5, 12.0]),
            5.0,
        );
        s = sdf::smin(
            s,
            sdf::ellipsoid(q, [0.0, -77.0, -79.0], [25.0, 17.0, 12.0]),
            5.0,
        );
        // Lower-face filler between the jaws under the cheeks.
        s = sdf::smin(
            s,
            sdf::ellipsoid(q, [0.0, -35.0, -64.0], [55.0, 50.0, 30.0]),
            8.0,
        );
        let neck = (((q[0] / 52.0).hypot((q[1] - 14.0) / 50.0) - 1.0) * 50.0).max(q[2] + 20.0);
        sdf::smin(s, neck, 14.0)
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
        let tooth = self
            .teeth
            .eval(qu, true)
            .or_else(|| self.teeth.eval(qm, false));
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
                return if qu[1] < -50.0 {
                    Tissue::new(CARTILAGE, 110.0)
                } else {
                    Tissue::new(CANCELLOUS, 450.0)
                };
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
        if qu[1] > 0.0
            && qu[0] < 8.0
            && sdf::capsule(qu, [0.0, 28.0, -10.0], [0.0, 31.0, -140.0], 5.5) < 0.0
        {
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
        let fat_mm = sdf::table(
            p[2],
            &[
                (-200.0, 5.0),
                (-60.0, 6.5),
                (-20.0, 6.5),
                (10.0, 3.0),
                (25.0, 2.5),
            ],
        );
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
            let frame = if t.is_upper() {
                Frame::Upper
            } else {
                Frame::Mandible
            };
            for sx in [1.0, -1.0] {
                out.push(m.push_forward(frame, [c[0] * sx, c[1], c[2]]));
            }
        }
    }
    out
}
