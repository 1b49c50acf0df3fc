//! The upper skeleton and its cavities: cranial vault with diploë and skull base, orbits,
//! nasal cavity, maxillary sinuses, pharynx, midface block, zygomas and arches, temporal bones
//! with glenoid fossae, palate, upper alveolus, nasal bones and cervical spine.
//!
//! All functions take undeformed points of the upper frame with x ≥ 0.

use super::anatomy::{HeadModel, EYE_C, ORBIT_APEX_Y, VAULT_C, VAULT_IN, VAULT_OUT};
use super::sdf::{self, Polyline2, V3};

impl HeadModel {
    /// Height of the skull-base plate's mid-surface at `y` (mm).
    #[inline]
    pub(super) fn base_z(y: f64) -> f64 {
        17.0 - 27.0 * sdf::smoothstep(-45.0, 5.0, y) - 8.0 * sdf::smoothstep(5.0, 35.0, y)
    }

    /// Cranial cavity (brain space) distance at `q`.
    #[inline]
    pub(super) fn cranial_cavity(q: V3) -> f64 {
        sdf::ellipsoid(q, VAULT_C, VAULT_IN).max(Self::base_z(q[1]) + 4.0 - q[2])
    }

    #[inline]
    pub(super) fn orbit(q: V3) -> f64 {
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
    pub(super) fn nasal_cavity(q: V3) -> f64 {
        let [x, y, z] = q;
        if x > 20.0 || !(-45.0..=12.0).contains(&z) || y > -8.0 {
            return sdf::FAR;
        }
        let t = ((9.0 - z) / 50.0).clamp(0.0, 1.0);
        let hw = sdf::lerp(5.0, 13.0, t);
        (x - hw).max(-41.0 - z).max(z - 9.0).max(-90.0 - y).max(y + 12.0)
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
    pub(super) fn turbinates(q: V3) -> f64 {
        let inferior = sdf::capsule(q, [11.5, -74.0, -33.0], [11.5, -22.0, -30.0], 4.5);
        let middle = sdf::capsule(q, [8.5, -66.0, -15.0], [8.5, -28.0, -12.0], 3.2);
        inferior.min(middle)
    }

    /// Air spaces inside the head (nasal cavity, maxillary sinuses, pharynx).
    #[inline]
    pub(super) fn airway(&self, q: V3) -> f64 {
        let nasal = Self::nasal_cavity(q).max(-86.0 - q[1]);
        nasal.min(Self::sinus(q)).min(Self::pharynx(q))
    }

    #[inline]
    pub(super) fn upper_alveolus(&self, q: V3) -> f64 {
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
        sdf::round_rect(n, z - 0.5 * (z_crest + z_top), ht, 0.5 * (z_top - z_crest), 2.0)
    }

    /// Signed distance to the bones of the upper frame (cranium, midface, maxilla, spine) at
    /// `q` (x ≥ 0, undeformed).
    #[inline]
    pub(crate) fn upper_bone(&self, q: V3) -> f64 {
        let [x, y, z] = q;
        let fy = Self::base_z(y);
        // Cranium: outer ellipsoid above the base's lower surface minus the cranial cavity.
        let mut d = sdf::ellipsoid(q, VAULT_C, VAULT_OUT).max(fy - 4.0 - z).max(-Self::cranial_cavity(q));
        // Foramen magnum.
        let fm = ((x).hypot(y - 28.0) - 15.0).max(z - fy - 8.0);
        d = d.max(-fm);
        if z < 30.0 && y < 30.0 {
            // Midface block, brow ridge, zygomas, arches, temporal bones, palate, alveolus.
            let mut face = sdf::FAR;
            if y < -10.0 && z > -50.0 {
                face = sdf::superellipsoid(q, [0.0, -48.0, -12.0], [50.0, 31.0, 30.0], 3.0);
                face = sdf::smin(face, sdf::ellipsoid(q, [0.0, -64.0, 17.0], [46.0, 17.0, 7.5]), 5.0);
                face = sdf::smin(face, sdf::ellipsoid(q, [49.0, -60.0, -12.0], [9.0, 11.0, 12.0]), 4.0);
            }
            if x > 40.0 && z > -30.0 && z < 10.0 {
                face = face.min(sdf::capsule(q, [52.0, -55.0, -13.0], [61.0, -3.0, -9.0], 3.8)).min(sdf::ellipsoid(
                    q,
                    [57.0, 12.0, -5.0],
                    [11.0, 16.0, 11.0],
                ));
            }
            if z < -30.0 && y < -15.0 {
                let pal = ((x / 24.0).hypot((y + 54.0) / 30.0) - 1.0) * 24.0;
                face = face.min(pal.max((z + 43.5).abs() - 3.5)).min(self.upper_alveolus(q));
            }
            d = d.min(face);
            // Cavities.
            let glenoid = if x > 30.0 && y > -12.0 && y < 20.0 && z < 0.0 && z > -35.0 {
                sdf::ellipsoid(q, [50.0, 4.0, -17.0], [14.5, 9.5, 9.5])
            } else {
                sdf::FAR
            };
            let cav = Self::orbit(q).min(Self::nasal_cavity(q)).min(Self::sinus(q)).min(glenoid);
            d = d.max(-cav);
            // Nasal bones and anterior nasal spine.
            if x < 14.0 && y < -8.0 && z < 16.0 && z > -48.0 {
                let nasal_bones = sdf::round_cone(q, [0.0, -78.5, 11.0], [0.0, -88.0, -12.0], 4.5, 2.5);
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
    pub(super) fn spine(q: V3) -> f64 {
        let [x, y, z] = q;
        let mut d = sdf::FAR;
        for k in 0..5 {
            let zc = -36.0 - 17.0 * k as f64;
            if (z - zc).abs() > 16.0 {
                continue;
            }
            let hh = if k == 0 { 4.5 } else { 6.5 };
            let body = if k == 0 { sdf::FAR } else { sdf::extrude(x.hypot(y - 16.0) - 8.5, z - zc, hh - 1.0) - 1.0 };
            let r = x.hypot(y - 31.0);
            let ring = sdf::extrude((r - 9.5).abs() - 2.2, z - zc, hh - 2.5).max(20.0 - y);
            let lat = sdf::capsule(q, [8.0, 22.0, zc], [24.0, 24.0, zc], 3.0);
            let spinous = sdf::capsule(q, [0.0, 40.0, zc], [0.0, 50.0, zc - 6.0], 3.0);
            d = d.min(body).min(ring).min(spinous).min(lat);
        }
        d
    }
}
