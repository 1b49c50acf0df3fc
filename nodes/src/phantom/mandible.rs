//! The mandible: body and symphysis swept along a curve, chin, rami, coronoid processes,
//! condylar necks and condyles (left half; evaluated at |x|).
//!
//! The body is a rounded rectangle in the (lateral offset, z) plane swept along a Catmull–Rom
//! curve under the lower dental arch; its height, lingual/buccal thickness and symphyseal lean
//! are tabulated against arc length from the midline. The ramus is a polygon in the (y, z)
//! plane extruded over a plate of ~7 mm.

use super::sdf::{self, Polyline2, V3};

/// Body curve through the centre of the mandibular body (left half), from the symphysis to the
/// gonial angle.
const BODY_CURVE: [[f64; 2]; 11] = [
    [0.0, -83.5],
    [7.5, -81.5],
    [13.0, -76.5],
    [17.5, -69.0],
    [20.5, -61.0],
    [23.5, -52.0],
    [26.5, -42.0],
    [30.0, -31.0],
    [35.0, -19.0],
    [41.0, -9.0],
    [47.0, 1.0],
];

/// Condyle centre (left), mm.
pub(crate) const CONDYLE_C: V3 = [50.0, 4.0, -17.0];
/// Condyle semi-axes (mediolateral, anteroposterior, vertical), mm.
pub(crate) const CONDYLE_R: V3 = [10.0, 5.5, 5.5];
/// Gonial angle corner used to place the gonion landmark (left), mm.
pub(crate) const GONION_CORNER: V3 = [48.0, 5.0, -97.0];

/// Ramus outline in (y, z), counter-clockwise seen from the left.
const RAMUS: [[f64; 2]; 10] = [
    [5.0, -97.0],
    [9.0, -62.0],
    [7.0, -30.0],
    [-1.0, -30.0],
    [-7.0, -44.0],
    [-15.0, -40.0],
    [-20.0, -29.0],
    [-25.0, -40.0],
    [-23.0, -70.0],
    [-12.0, -96.0],
];

/// Mandible geometry.
#[derive(Clone, Debug)]
pub(crate) struct Mandible {
    body: Polyline2,
}

impl Mandible {
    /// Builds the body curve.
    pub fn new() -> Self {
        Mandible { body: Polyline2::catmull_rom(&BODY_CURVE, 8) }
    }

    /// Signed distance (mm) to the mandible at `q` (x ≥ 0, mandible frame).
    #[inline]
    pub fn sdf(&self, q: V3) -> f64 {
        let [x, y, z] = q;
        if !(-125.0..=0.0).contains(&z) || !(-105.0..=25.0).contains(&y) || x > 66.0 {
            return sdf::FAR;
        }
        let mut d = sdf::FAR;
        if z < -60.0 {
            if let Some(hit) = self.body.closest([x, y], 12.0) {
                d = self.body_section(hit, z);
            }
            // Mental protuberance (chin).
            d = sdf::smin(d, sdf::ellipsoid(q, [0.0, -86.5, -101.0], [15.0, 7.0, 8.5]), 4.0);
        }
        if x > 36.0 {
            d = sdf::smin(d, self.ramus(q), 5.0);
        }
        d
    }

    #[inline]
    fn body_section(&self, hit: sdf::CurveHit, z: f64) -> f64 {
        let s = hit.arc;
        let z_top = sdf::table(s, &[(0.0, -77.5), (40.0, -76.5), (62.0, -74.0), (80.0, -70.0)]);
        let z_bot = sdf::table(s, &[(0.0, -111.0), (20.0, -108.0), (45.0, -102.0), (75.0, -99.0), (110.0, -97.0)]);
        let f = ((z - z_bot) / (z_top - z_bot)).clamp(0.0, 1.0);
        let ht_top = sdf::table(s, &[(0.0, 4.6), (15.0, 4.8), (35.0, 5.6), (55.0, 6.2), (75.0, 5.0), (110.0, 4.0)]);
        let ht_bot = sdf::table(s, &[(0.0, 7.0), (25.0, 6.5), (55.0, 6.5), (75.0, 5.0), (110.0, 4.2)]);
        let ht = sdf::lerp(ht_bot, ht_top, f);
        // The symphysis leans: its base lies labial (negative offset) of the alveolar part.
        let lean = sdf::table(s, &[(0.0, 2.5), (20.0, 1.2), (40.0, 0.0)]) * (1.0 - f);
        let n = Polyline2::signed_offset(&hit) + lean;
        let zc = 0.5 * (z_top + z_bot);
        let hh = 0.5 * (z_top - z_bot);
        sdf::round_rect(n, z - zc, ht, hh, 3.0)
    }

    #[inline]
    fn ramus(&self, q: V3) -> f64 {
        let [x, y, z] = q;
        let t = ((z + 97.0) / 70.0).clamp(0.0, 1.0);
        let xc = sdf::lerp(47.0, 49.5, t);
        let half = sdf::lerp(3.8, 3.0, t);
        let plate = sdf::extrude(sdf::polygon([y, z], &RAMUS) - 1.5, x - xc, half - 1.0) - 1.0;
        let neck = sdf::capsule(q, [49.5, 3.0, -31.0], [50.0, 4.0, -20.0], 4.5);
        let head = sdf::ellipsoid(q, CONDYLE_C, CONDYLE_R);
        sdf::smin(sdf::smin(plate, neck, 3.0), head, 3.0)
    }
}
