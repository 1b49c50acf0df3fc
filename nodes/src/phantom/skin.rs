//! The skin envelope: scalp, face mask with eye sockets and closed eyelids, brows, cheeks,
//! nose (body, dorsum, columella, alae, nostrils), lips, chin pad, masseters, ears and neck.
//!
//! The envelope is a smooth union of parts of the upper frame and of the mandibular frame, so
//! soft tissue follows the deformities. Functions take undeformed points with x ≥ 0.

use super::anatomy::{HeadModel, EYE_C, EYE_R, SKIN_MM, VAULT_C, VAULT_OUT};
use super::sdf::{self, Polyline2, V3};

/// Scalp thickness over the vault (mm).
const SCALP_MM: f64 = 6.0;

/// Nose body outline in (y, z): root, tip, columella base, alar base.
const NOSE_BODY: [[f64; 2]; 5] = [[-81.0, 6.0], [-104.0, -24.0], [-93.0, -38.0], [-80.0, -40.0], [-76.0, 4.0]];

impl HeadModel {
    #[inline]
    pub(super) fn nose(q: V3) -> f64 {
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
    pub(super) fn nostril(q: V3) -> f64 {
        if q[0] > 14.0 || q[2] > -30.0 || q[2] < -50.0 || q[1] > -85.0 {
            return sdf::FAR;
        }
        sdf::ellipsoid(q, [6.0, -100.0, -42.0], [3.2, 6.0, 3.8])
    }

    #[inline]
    pub(super) fn ear(q: V3) -> f64 {
        if q[0] < 50.0 || q[2] > 30.0 || q[2] < -45.0 || q[1] < -15.0 || q[1] > 45.0 {
            return sdf::FAR;
        }
        let auricle = sdf::ellipsoid(q, [70.0, 17.0, -6.0], [7.0, 12.0, 27.0]);
        let tragus = sdf::sphere(q, [68.5, 1.0, -10.0], 5.0);
        sdf::smin(auricle, tragus, 3.0)
    }

    #[inline]
    pub(super) fn lip(curve: &Polyline2, q: V3, zc: f64) -> f64 {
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
    pub(super) fn upper_skin(&self, q: V3) -> f64 {
        let r = [VAULT_OUT[0] + SCALP_MM, VAULT_OUT[1] + SCALP_MM, VAULT_OUT[2] + SCALP_MM];
        let mut s = sdf::ellipsoid(q, VAULT_C, r);
        if q[1] < 0.0 && q[2] < 40.0 && q[2] > -80.0 {
            // Face mask with eye sockets, refilled by the closed eyelids.
            let mut face = sdf::superellipsoid(q, [0.0, -52.0, -16.0], [60.0, 36.0, 38.0], 2.5);
            let socket = {
                // Centred lateral of the globe: the lateral canthus lies well behind the cornea.
                let f = (((q[0] - EYE_C[0] - 3.0) / 18.5).powi(2) + ((q[2] - EYE_C[2]) / 12.5).powi(2)).sqrt();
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
    pub(super) fn lower_skin(&self, q: V3, mandible: f64) -> f64 {
        let mut s = mandible - 9.5;
        // Masseter over the ramus.
        s = sdf::smin(s, sdf::ellipsoid(q, [49.0, -14.0, -58.0], [11.0, 22.0, 30.0]), 8.0);
        s = sdf::smin(s, Self::lip(&self.lower_lip, q, -70.5), 4.0);
        s = sdf::smin(s, sdf::ellipsoid(q, [0.0, -93.0, -100.0], [16.0, 12.5, 12.0]), 5.0);
        s = sdf::smin(s, sdf::ellipsoid(q, [0.0, -77.0, -79.0], [25.0, 17.0, 12.0]), 5.0);
        // Lower-face filler between the jaws under the cheeks.
        s = sdf::smin(s, sdf::ellipsoid(q, [0.0, -35.0, -64.0], [55.0, 50.0, 30.0]), 8.0);
        let neck = (((q[0] / 52.0).hypot((q[1] - 14.0) / 50.0) - 1.0) * 50.0).max(q[2] + 20.0);
        sdf::smin(s, neck, 14.0)
    }
}
