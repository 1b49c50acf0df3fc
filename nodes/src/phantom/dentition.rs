//! Dental arches and teeth (crowns with enamel, roots, optional amalgam fillings).
//!
//! Teeth are laid out along a Catmull–Rom arch curve for the patient's left half (x ≥ 0) and
//! mirrored by evaluating at |x|, which keeps the phantom exactly symmetric. Each tooth has a
//! local frame: `u` along the arch (distal positive), `v` along the curve's left normal
//! (lingual positive) and `z` vertical.

use super::sdf::{self, Polyline2, V3};

/// Upper occlusal plane (incisal edges and cusp tips of the upper teeth), mm.
pub(crate) const Z_OCC_UPPER: f64 = -65.0;
/// Lower occlusal plane, 2 mm below the upper one (teeth slightly apart, so that maxilla and
/// mandible remain separate structures).
pub(crate) const Z_OCC_LOWER: f64 = -67.0;

/// Upper arch through the crown centres (left half, from the midline to behind 27).
pub(crate) const UPPER_ARCH: [[f64; 2]; 8] = [
    [0.0, -86.0],
    [8.0, -84.0],
    [14.0, -79.0],
    [19.0, -71.0],
    [22.0, -63.0],
    [24.5, -55.0],
    [26.5, -45.0],
    [28.0, -35.0],
];
/// Lower arch through the crown centres (left half).
pub(crate) const LOWER_ARCH: [[f64; 2]; 8] = [
    [0.0, -83.0],
    [7.5, -81.0],
    [13.0, -76.0],
    [17.5, -68.5],
    [20.5, -60.5],
    [23.0, -52.5],
    [25.0, -42.5],
    [26.5, -32.5],
];

/// Mesiodistal width, buccolingual depth, crown height, root length, root radius (mm) and
/// root count for tooth positions 1..=7 (central incisor .. second molar).
const UPPER_SIZES: [(f64, f64, f64, f64, f64, usize); 7] = [
    (8.6, 7.0, 10.5, 13.0, 2.8, 1),
    (6.6, 6.2, 9.0, 13.0, 2.4, 1),
    (7.6, 8.0, 10.0, 17.0, 3.0, 1),
    (7.0, 9.0, 8.0, 14.0, 2.8, 1),
    (6.8, 9.0, 7.5, 14.0, 2.8, 1),
    (10.2, 11.0, 7.0, 13.0, 2.4, 2),
    (9.2, 10.5, 6.8, 12.0, 2.3, 2),
];
const LOWER_SIZES: [(f64, f64, f64, f64, f64, usize); 7] = [
    (5.6, 6.0, 9.0, 12.5, 2.3, 1),
    (6.0, 6.2, 9.0, 13.5, 2.4, 1),
    (7.0, 7.6, 10.0, 16.0, 2.8, 1),
    (7.0, 7.8, 8.2, 14.0, 2.7, 1),
    (7.2, 8.2, 7.8, 14.5, 2.7, 1),
    (11.2, 10.5, 7.5, 13.0, 2.4, 2),
    (10.6, 10.0, 7.0, 13.0, 2.3, 2),
];

/// Enamel layer thickness on crowns (mm).
const ENAMEL_MM: f64 = 1.2;

/// One tooth of the left half.
#[derive(Clone, Debug)]
pub(crate) struct Tooth {
    /// FDI number of the left-side tooth (21..27 upper, 31..37 lower).
    pub fdi: u8,
    /// Crown centre in the plane (x ≥ 0).
    pub centre: [f64; 2],
    /// Unit tangent along the arch (distal).
    pub tangent: [f64; 2],
    /// Unit lingual normal (left normal of the tangent).
    pub lingual: [f64; 2],
    half_width: f64,
    half_depth: f64,
    crown_h: f64,
    root_len: f64,
    root_r: f64,
    n_roots: usize,
    upper: bool,
    incisor: bool,
    /// Labial crown tilt: tangent of the long axis' inclination (crown labial, root lingual).
    tilt: f64,
    /// Occlusal level (mm).
    pub z_occ: f64,
    filling: bool,
}

/// What a point inside a tooth is made of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum ToothTissue {
    /// Crown surface layer.
    Enamel,
    /// Crown core and roots.
    Dentine,
    /// Amalgam filling.
    Metal,
}

impl Tooth {
    /// Local coordinates (u, v, z − z_occ) of a point given with x ≥ 0.
    #[inline]
    fn local(&self, p: V3) -> V3 {
        let d = [p[0] - self.centre[0], p[1] - self.centre[1]];
        [
            d[0] * self.tangent[0] + d[1] * self.tangent[1],
            d[0] * self.lingual[0] + d[1] * self.lingual[1],
            p[2] - self.z_occ,
        ]
    }

    /// Crown distance; `h` is the height above (upper: below) the occlusal level.
    #[inline]
    fn crown(&self, q: V3, h: f64) -> f64 {
        // Incisors and canines taper to an incisal edge.
        let t = (h / self.crown_h).clamp(0.0, 1.0);
        let hd = if self.incisor { self.half_depth * sdf::lerp(0.45, 1.0, t.sqrt()) } else { self.half_depth };
        let r = if self.incisor { 1.0 } else { 1.8 };
        sdf::round_box([q[0], q[1], h - self.crown_h * 0.5], [0.0; 3], [self.half_width, hd, self.crown_h * 0.5], r)
    }

    #[inline]
    fn roots(&self, q: V3, h: f64) -> f64 {
        let a_h = self.crown_h - 1.0;
        let b_h = self.crown_h + self.root_len;
        let mut d = sdf::FAR;
        let offs: &[f64] = if self.n_roots == 2 { &[-0.24, 0.24] } else { &[0.0] };
        for &o in offs {
            let u0 = o * self.half_width * 2.0;
            // Roots converge slightly towards the apex.
            d = d.min(sdf::round_cone([q[0], q[1], h], [u0, 0.0, a_h], [u0 * 0.6, 0.0, b_h], self.root_r, 0.9));
        }
        d
    }

    /// Signed distance to this tooth and the tissue at `p` (x ≥ 0), if inside.
    #[inline]
    pub fn eval(&self, p: V3) -> (f64, Option<ToothTissue>) {
        let mut q = self.local(p);
        // Height measured from the occlusal plane towards the root.
        let h = if self.upper { q[2] } else { -q[2] };
        // Shear about the cemento-enamel junction: crown labial (−v), root lingual (+v).
        q[1] -= self.tilt * (h - self.crown_h);
        let crown = self.crown(q, h);
        let roots = self.roots(q, h);
        let d = crown.min(roots);
        if d > 0.0 {
            return (d, None);
        }
        if self.filling {
            let f =
                sdf::ellipsoid([q[0], q[1], h], [0.0, 0.0, 1.0], [self.half_width * 0.55, self.half_depth * 0.45, 2.0]);
            if f < 0.0 {
                return (d, Some(ToothTissue::Metal));
            }
        }
        if crown < 0.0 && crown > -ENAMEL_MM && h < self.crown_h - 0.5 {
            (d, Some(ToothTissue::Enamel))
        } else {
            (d, Some(ToothTissue::Dentine))
        }
    }

    /// Position (x ≥ 0) of the centre of the occlusal surface / incisal edge, on the tooth.
    pub fn occlusal_point(&self) -> V3 {
        let s = -self.tilt * self.crown_h;
        [self.centre[0] + s * self.lingual[0], self.centre[1] + s * self.lingual[1], self.z_occ]
    }

    /// Filling centre (x ≥ 0), if this tooth has one.
    pub fn filling_centre(&self) -> Option<V3> {
        let dz = if self.upper { 1.0 } else { -1.0 };
        let o = self.occlusal_point();
        self.filling.then_some([o[0], o[1], o[2] + dz])
    }

    /// True for upper teeth.
    pub fn is_upper(&self) -> bool {
        self.upper
    }
}

/// All teeth of the left half plus the arch curves.
#[derive(Clone, Debug)]
pub(crate) struct Dentition {
    /// Upper arch curve (left half).
    pub upper_arch: Polyline2,
    /// Upper teeth 21..27.
    pub upper: Vec<Tooth>,
    /// Lower teeth 31..37.
    pub lower: Vec<Tooth>,
}

fn lay_out(arch: &Polyline2, sizes: &[(f64, f64, f64, f64, f64, usize); 7], upper: bool, fill: bool) -> Vec<Tooth> {
    let mut s = 0.0;
    let mut out = Vec::with_capacity(7);
    for (i, &(w, dp, ch, rl, rr, nr)) in sizes.iter().enumerate() {
        let centre_s = s + w * 0.5;
        s += w;
        let (c, mut t) = arch.at(centre_s);
        if i == 0 {
            // Central incisors face straight forward so they meet flush at the midline.
            t = arch.at(0.0).1;
        }
        // Central incisors overlap the midline slightly so the i-point lies on enamel.
        let half_width = if i == 0 { w * 0.5 + 0.35 } else { w * 0.5 - 0.15 };
        out.push(Tooth {
            fdi: if upper { 21 + i as u8 } else { 31 + i as u8 },
            centre: c,
            tangent: t,
            lingual: [-t[1], t[0]],
            half_width,
            half_depth: dp * 0.5,
            crown_h: ch,
            root_len: rl,
            root_r: rr,
            n_roots: nr,
            upper,
            incisor: i < 3,
            tilt: match (upper, i) {
                (true, 0 | 1) => 0.36,
                (true, 2) => 0.18,
                (false, 0 | 1) => 0.27,
                (false, 2) => 0.12,
                _ => 0.0,
            },
            z_occ: if upper { Z_OCC_UPPER } else { Z_OCC_LOWER },
            filling: fill && i == 5,
        });
    }
    out
}

impl Dentition {
    /// Builds both arches; `fillings` puts amalgam in the first molars (16, 26, 36, 46).
    pub fn new(fillings: bool) -> Self {
        let upper_arch = Polyline2::catmull_rom(&UPPER_ARCH, 8);
        let lower_arch = Polyline2::catmull_rom(&LOWER_ARCH, 8);
        let upper = lay_out(&upper_arch, &UPPER_SIZES, true, fillings);
        let lower = lay_out(&lower_arch, &LOWER_SIZES, false, fillings);
        Dentition { upper_arch, upper, lower }
    }

    /// Tissue of the upper (`upper = true`) or lower teeth at `p` (x ≥ 0).
    #[inline]
    pub fn eval(&self, p: V3, upper: bool) -> Option<ToothTissue> {
        let (teeth, zlo, zhi) = if upper {
            (&self.upper, Z_OCC_UPPER - 1.0, Z_OCC_UPPER + 30.0)
        } else {
            (&self.lower, Z_OCC_LOWER - 30.0, Z_OCC_LOWER + 1.0)
        };
        if p[2] < zlo || p[2] > zhi || p[1] < -95.0 || p[1] > -20.0 || p[0] > 36.0 {
            return None;
        }
        for t in teeth {
            let dx = p[0] - t.centre[0];
            let dy = p[1] - t.centre[1];
            if dx * dx + dy * dy > 64.0 {
                continue;
            }
            if let (_, Some(tissue)) = t.eval(p) {
                return Some(tissue);
            }
        }
        None
    }

    /// Tooth with FDI number `fdi` of the left half (21..27, 31..37).
    pub fn tooth(&self, fdi: u8) -> Option<&Tooth> {
        self.upper.iter().chain(self.lower.iter()).find(|t| t.fdi == fdi)
    }
}
