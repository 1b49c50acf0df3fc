//! Ground-truth landmarks, found on the analytic surfaces of the deformed model.
//!
//! Skin landmarks are profile extremes of the skin envelope (nasion = deepest point between
//! glabella and nose, pronasale = most anterior nose point, subnasale = deepest point between
//! nose and upper lip, pogonion = most anterior chin point) or ray exits (exocanthia, tragi).
//! Bony landmarks are surface points of the mandible or teeth. Each is located by marching a
//! ray and bisecting the surface crossing to 1 µm, so it lies on the surface to well within a
//! voxel.

use super::anatomy::{Frame, HeadModel, EYE_C};
use super::dentition::Z_OCC_UPPER;
use super::mandible::{CONDYLE_C, GONION_CORNER};
use super::sdf::{self, V3};
use crate::Landmarks;

/// Marches from `start` along unit `dir` until `inside(p)` changes from `from_inside` and
/// returns the bisected crossing, or `None` within `max_mm`.
fn crossing(inside: &dyn Fn(V3) -> bool, start: V3, dir: V3, max_mm: f64, from_inside: bool) -> Option<V3> {
    let step = 0.25;
    let mut t0 = 0.0;
    if inside(start) != from_inside {
        return None;
    }
    let n = (max_mm / step) as usize;
    for i in 1..=n {
        let t1 = i as f64 * step;
        if inside(sdf::add(start, sdf::scale(dir, t1))) != from_inside {
            let (mut a, mut b) = (t0, t1);
            for _ in 0..40 {
                let m = 0.5 * (a + b);
                if inside(sdf::add(start, sdf::scale(dir, m))) == from_inside {
                    a = m;
                } else {
                    b = m;
                }
            }
            return Some(sdf::add(start, sdf::scale(dir, 0.5 * (a + b))));
        }
        t0 = t1;
    }
    None
}

/// Front-most surface point along +y at (x, z), starting at y = −150 mm.
fn front(inside: &dyn Fn(V3) -> bool, x: f64, z: f64) -> Option<V3> {
    crossing(inside, [x, -150.0, z], [0.0, 1.0, 0.0], 150.0, false)
}

/// Profile extreme over z ∈ [z0, z1] (step 0.25 mm): most anterior (`anterior`) or most
/// posterior front point.
fn profile_extreme(inside: &dyn Fn(V3) -> bool, x: f64, z0: f64, z1: f64, anterior: bool) -> Option<V3> {
    let (lo, hi) = (z0.min(z1), z0.max(z1));
    let n = ((hi - lo) / 0.25).ceil() as usize;
    let mut best: Option<V3> = None;
    for i in 0..=n {
        let z = lo + (hi - lo) * i as f64 / n.max(1) as f64;
        if let Some(p) = front(inside, x, z) {
            let better = match best {
                None => true,
                Some(b) => {
                    if anterior {
                        p[1] < b[1]
                    } else {
                        p[1] > b[1]
                    }
                }
            };
            if better {
                best = Some(p);
            }
        }
    }
    best
}

/// Computes all landmarks of the (deformed) model.
pub(crate) fn compute(m: &HeadModel) -> Landmarks {
    let skin = |p: V3| m.skin_sdf(p) < 0.0;
    let mand = |p: V3| m.mandible_sdf(p) < 0.0;
    let upper_tooth = |p: V3| m.in_tooth(p, true);
    let up = |q: V3| m.push_forward(Frame::Upper, q);
    let lo = |q: V3| m.push_forward(Frame::Mandible, q);
    let mut lm = Landmarks::default();
    let mut put = |name: &str, p: Option<V3>| {
        if let Some(p) = p {
            lm.set(name, p);
        }
    };

    // Midline skin profile (upper face at x = 0; lower face at the chin's midline).
    let x_chin = lo([0.0, -100.0, -100.0])[0];
    let glabella = profile_extreme(&skin, 0.0, 10.0, 30.0, true);
    let prn = profile_extreme(&skin, 0.0, -37.0, -15.0, true);
    let z_gl = glabella.map_or(18.0, |p| p[2]);
    let z_prn = prn.map_or(-27.0, |p| p[2]);
    let nasion = profile_extreme(&skin, 0.0, z_prn + 8.0, z_gl, false);
    let z_ls0 = up([0.0, -101.0, -55.0])[2];
    let ls = profile_extreme(&skin, 0.0, z_ls0 - 5.0, z_ls0 + 5.0, true);
    let z_ls = ls.map_or(z_ls0, |p| p[2]);
    let sn = profile_extreme(&skin, 0.0, z_ls, z_prn - 4.0, false);
    let z_li0 = lo([0.0, -99.0, -71.0])[2];
    let li = profile_extreme(&skin, x_chin * 0.5, z_li0 - 5.0, z_li0 + 5.0, true);
    let z_pog0 = lo([0.0, -101.0, -101.0])[2];
    let pog = profile_extreme(&skin, x_chin, z_pog0 - 9.0, z_pog0 + 9.0, true);
    put("glabella", glabella);
    put("nasion", nasion);
    put("pronasale", prn);
    put("subnasale", sn);
    put("labrale_superius", ls);
    put("labrale_inferius", li);
    put("pogonion", pog);

    // Bony chin.
    put("pogonion_bone", profile_extreme(&mand, x_chin, z_pog0 - 9.0, z_pog0 + 9.0, true));
    let me0 = lo([0.0, -87.0, -111.0]);
    let mut menton: Option<V3> = None;
    for i in 0..=80 {
        let y = me0[1] - 10.0 + 0.25 * i as f64;
        if let Some(p) = crossing(&mand, [x_chin, y, me0[2] - 30.0], [0.0, 0.0, 1.0], 40.0, false) {
            if menton.is_none_or(|b| p[2] < b[2]) {
                menton = Some(p);
            }
        }
    }
    put("menton", menton);

    // Upper incisal point: lowest upper-incisor point on the midline.
    let c21 = m.dentition().tooth(21).map_or([4.3, -86.0, Z_OCC_UPPER], |t| t.occlusal_point());
    let ip0 = up([0.0, c21[1], Z_OCC_UPPER]);
    let mut ip: Option<V3> = None;
    for i in 0..=48 {
        let y = ip0[1] - 6.0 + 0.25 * i as f64;
        if let Some(p) = crossing(&upper_tooth, [0.0, y, ip0[2] - 8.0], [0.0, 0.0, 1.0], 16.0, false) {
            if ip.is_none_or(|b| p[2] < b[2]) {
                ip = Some(p);
            }
        }
    }
    put("i_point", ip);

    // Mouth corners and zygomatic arches (muscle attachments, nodes/src/expression/default_set.rs).
    let z_li = li.map_or(z_li0, |p| p[2]);
    let z_stomion = 0.5 * (z_ls + z_li);
    let upper_bone = |p: V3| m.upper_bone_sdf(p) < 0.0;
    for (sx, side) in [(-1.0, 'r'), (1.0, 'l')] {
        // Cheilion: the skin at the lateral end of the lip curves (x = 24 mm) at stomion height;
        // the lower frame's x shift (chin deviation) is averaged in.
        let x_ch = 0.5 * (up([24.0 * sx, -80.0, z_stomion])[0] + lo([24.0 * sx, -80.0, z_stomion])[0]);
        put(&format!("cheilion_{side}"), front(&skin, x_ch, z_stomion));
        // Zygion: most lateral point of the zygomatic arch, reached from outside along ∓x.
        put(&format!("zygion_{side}"), crossing(&upper_bone, [100.0 * sx, -20.0, -10.5], [-sx, 0.0, 0.0], 60.0, false));
    }

    for (sx, side) in [(-1.0, 'r'), (1.0, 'l')] {
        let quad = if sx < 0.0 { 17 } else { 27 };
        if let Some(t) = m.dentition().tooth(27) {
            let o = t.occlusal_point();
            let c = up([o[0] * sx, o[1], o[2]]);
            put(
                &format!("molar_{quad}"),
                crossing(&upper_tooth, [c[0], c[1], c[2] - 6.0], [0.0, 0.0, 1.0], 12.0, false),
            );
        }
        let cc = lo([CONDYLE_C[0] * sx, CONDYLE_C[1], CONDYLE_C[2]]);
        put(&format!("condyle_{side}"), crossing(&mand, [cc[0], cc[1], cc[2] + 20.0], [0.0, 0.0, -1.0], 25.0, false));
        let g = lo([GONION_CORNER[0] * sx, GONION_CORNER[1], GONION_CORNER[2]]);
        let gd = sdf::unit([0.0, 0.6, -0.8]);
        put(
            &format!("gonion_{side}"),
            crossing(&mand, sdf::add(g, sdf::scale(gd, 25.0)), sdf::scale(gd, -1.0), 40.0, false),
        );
        let eye = up([EYE_C[0] * sx, EYE_C[1], EYE_C[2]]);
        put(&format!("exocanthion_{side}"), crossing(&skin, eye, sdf::unit([0.82 * sx, -0.57, 0.0]), 40.0, true));
        put(&format!("tragus_{side}"), crossing(&skin, [0.0, 1.0, -10.0], [sx, 0.0, 0.0], 120.0, true));
    }
    lm
}
