//! Automatic cephalometric landmarks on a CT and its range scan: the soft-tissue and bony
//! mid-sagittal profiles, read as a surgeon reads a lateral cephalogram.
//!
//! The midline is the angle of the nose tip (the face's most prominent point about the scan
//! axis). Walking the skin profile down from pronasale, its confirmed turning points are, in
//! order, subnasale, labrale superius, stomion, labrale inferius, the labiomental fold and soft
//! pogonion, then soft menton (`menton_soft`) where the profile turns under the chin; walking up: nasion and
//! glabella. A turn is confirmed only once the profile has come back by `min_prominence_mm`, so a
//! feature the scan cuts off is reported absent, never guessed. The bone profile is the first
//! sample at or above `bone_threshold_hu` behind the skin on the same rays: A point, the upper
//! incisal point (i_point: where the profile running down from subnasale breaks), B point, bony
//! pogonion (`pogonion_bone`), menton (bony, as the masks use it), bony nasion (`nasion_bone`). Written by hand: no crate finds cephalometric landmarks.

pub mod align;
mod picture;
pub mod pose;
mod pose_picture;
#[cfg(test)]
mod pose_tests;
mod profile;
#[cfg(test)]
mod tests;

pub use self::align::{align_volume, head_from_scanner};
pub use self::picture::write_profile_png;
pub use self::pose::{estimate_pose, estimate_pose_from, silhouette, HeadPose, HeadPoseParams, Silhouette};
pub use self::pose_picture::write_pose_png;
use self::profile::{
    bone_profile, deepest_below_chord, midline, nose_on_profile, skin_profile, turns, upper_hull, walk_step_mm, Turn,
};
use crate::decl::{Declared, Field};
use crate::error::{Error, Result};
use crate::{HeightField, Landmarks, Volume};
use serde::{Deserialize, Serialize};

/// Parameters of the `AutoLandmarks` node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AutoLandmarkParams {
    /// CT value at which bone (and enamel) starts, HU. Default 300.
    pub bone_threshold_hu: f64,
    /// Half-width of the band about the midline angle searched for the most anterior skin point
    /// per slice, degrees. Default 8 (steps over a nostril or a gap on the midline ray).
    pub midline_window_deg: f64,
    /// How far the profile must come back from a turning point before it counts, mm. Default 1.
    pub min_prominence_mm: f64,
    /// Deepest bone hit behind the skin that belongs to the facial profile, mm. Default 30.
    pub max_bone_depth_mm: f64,
    /// Where to write the picture of the profiles and the landmarks (PNG); none by default.
    pub picture_path: Option<std::path::PathBuf>,
}

impl Default for AutoLandmarkParams {
    fn default() -> Self {
        Self {
            bone_threshold_hu: 300.0,
            midline_window_deg: 8.0,
            min_prominence_mm: 1.0,
            max_bone_depth_mm: 30.0,
            picture_path: None,
        }
    }
}

impl Declared for AutoLandmarkParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::float("bone_threshold_hu", -1000.0, 4000.0, "HU", "CT value where bone starts"),
            Field::float("midline_window_deg", 0.5, 30.0, "deg", "band about the midline searched per slice"),
            Field::float("min_prominence_mm", 0.1, 20.0, "mm", "how far the profile comes back from a turning point"),
            Field::float("max_bone_depth_mm", 1.0, 100.0, "mm", "deepest bone hit behind the skin on the profile"),
            Field::out_file("picture_path", "PNG of the midline profiles with the landmarks, to check them").optional(),
        ]
    }
    fn validate(&self) -> Result<()> {
        if !self.bone_threshold_hu.is_finite() {
            return Err(Error::invalid("bone_threshold_hu must be finite"));
        }
        Ok(())
    }
}

/// One landmark as found (or not).
#[derive(Clone, Debug, PartialEq)]
pub struct FoundLandmark {
    /// Name, as the plan, masks and response tables use it.
    pub name: &'static str,
    /// Position, mm (LPS); `None` when absent.
    pub position_mm: Option<[f64; 3]>,
    /// 0..1: how clearly the profile shows it (prominence of the turn, or 0.5 for a fallback).
    pub confidence: f64,
    /// How it was found, or why it is absent.
    pub rule: String,
}

/// The landmarks found, in a fixed order (present and absent), and the profiles behind them
/// for the picture: `(z, skin r, bone r)` per slice.
pub struct AutoLandmarks {
    /// Every landmark this node knows, found or absent.
    pub found: Vec<FoundLandmark>,
    /// The profiles: per slice z (mm), skin radius and bone radius (NaN where none), mm.
    pub profiles: Vec<(f64, f64, f64)>,
}

impl AutoLandmarks {
    /// The present landmarks as a landmark set.
    pub fn landmarks(&self) -> Landmarks {
        let mut l = Landmarks::default();
        for f in &self.found {
            if let Some(p) = f.position_mm {
                l.set(f.name, p);
            }
        }
        l
    }
}

/// Half-width of the rays about the midline whose most anterior bone hit is the bone profile,
/// degrees: about 6 mm either side at the incisors, wider than the embrasure between them.
const BONE_WINDOW_DEG: f64 = 4.0;

/// How far below the nose tip nasion and subnasale lie at least, mm: nasal tip projection is
/// 15–30 mm in adults, so a dip shallower than this next to the tip is on the nose.
const NOSE_DEPTH_MM: f64 = 5.0;

/// Where bony pogonion lies below the upper incisal point, mm: below the lower incisors' crowns and
/// their alveolus (about 20 mm) and above the lower border (symphysis height 30–35 mm).
const CHIN_BELOW_INCISORS_MM: (f64, f64) = (15.0, 40.0);

/// The longest stretch of z over which a nose tip's profile stays within 0.5 mm of its front, mm
/// (a rounded tip of 6 mm radius: 5 mm; longer is a cut).
const MAX_TIP_PLATEAU_MM: f64 = 20.0;

/// Landmarks lateral to the midline that this node does not find (reported absent, so a plan
/// that needs one says so instead of using a guess).
const NOT_ON_THE_MIDLINE: [&str; 4] = ["gonion_r", "gonion_l", "condylion_r", "condylion_l"];

/// Finds the landmarks on the CT `ct` and its range scan `face` (RangeScan.face).
pub fn auto_landmarks(face: &HeightField, ct: &Volume, p: &AutoLandmarkParams) -> Result<AutoLandmarks> {
    p.validate()?;
    if face.n_phi == 0 || face.n_z < 3 || face.r_mm.len() != face.n_phi * face.n_z {
        return Err(Error::invalid(format!(
            "face height field is {} × {} with {} samples: need at least 3 slices and one sample per (φ, z)",
            face.n_phi,
            face.n_z,
            face.r_mm.len()
        )));
    }
    ct.sanity_check().map_err(|e| Error::invalid(format!("CT volume: {e}")))?;
    let (phi_m, s_prn) = midline(face, 45.0).ok_or_else(|| {
        Error::invalid("the face height field has no skin sample within 45° of the front (φ = 0): is it a face scan?")
    })?;
    let skin = skin_profile(face, phi_m, p.midline_window_deg);
    let r: Vec<f64> = skin.iter().map(|s| s.r).collect();
    let bone = bone_profile(face, ct, &skin, p.bone_threshold_hu, p.max_bone_depth_mm, BONE_WINDOW_DEG);
    let at = |s: usize, rr: f64| face.point(skin[s].phi, face.z(s), rr);
    let mut found = vec![];
    let mut put = |name: &'static str, hit: Option<([f64; 3], f64)>, rule: &str| {
        found.push(FoundLandmark {
            name,
            position_mm: hit.map(|h| h.0),
            confidence: hit.map_or(0.0, |h| h.1),
            rule: rule.to_string(),
        });
    };
    let conf = |t: &Turn| (t.prominence / (3.0 * p.min_prominence_mm)).min(1.0);
    let skin_turn = |t: Option<&Turn>| t.map(|t| (at(t.s, r[t.s]), conf(t)));
    let absent = "absent: the scan ends before the profile confirms it";

    // The nose tip: the most anterior slice of the (smoothed) profile near the nose the head-pose
    // rule finds (a bite block standing out of the mouth can be more anterior), else near the raw
    // maximum; and the middle of the plateau within 0.5 mm of it (a flat tip has no single most
    // anterior row).
    let (seed, reach_mm) = match nose_on_profile(face, &r) {
        Some(s) => (s, 0.5 * pose::THIN_MM),
        None => (s_prn, 10.0),
    };
    let s_top = (0..face.n_z)
        .filter(|&s| r[s].is_finite() && (face.z(s) - face.z(seed)).abs() <= reach_mm)
        .max_by(|&a, &b| r[a].total_cmp(&r[b]))
        .unwrap_or(seed);
    let on_tip = |s: usize| r[s].is_finite() && r[s] >= r[s_top] - 0.5;
    let (mut lo, mut hi) = (s_top, s_top);
    while lo > 0 && on_tip(lo - 1) {
        lo -= 1;
    }
    while hi + 1 < face.n_z && on_tip(hi + 1) {
        hi += 1;
    }
    let s_prn = (lo + hi) / 2;
    // A "tip" flat over more of z than a nose is the front of the field of view cutting it off.
    let plateau_mm = (hi - lo) as f64 * face.dz_mm.abs();
    if plateau_mm > MAX_TIP_PLATEAU_MM {
        let why = format!(
            "absent: the front of the field of view cuts the nose off (the profile is flat at its front over {plateau_mm:.0} mm)"
        );
        put("pronasale", None, &why);
    } else {
        put("pronasale", Some((at(s_prn, r[s_prn]), 1.0)), "most anterior skin point of the nose (sets the midline)");
    }
    let down = turns(&r, s_prn, -1, p.min_prominence_mm, NOSE_DEPTH_MM);
    for (k, name) in ["subnasale", "labrale_superius", "stomion", "labrale_inferius"].iter().enumerate() {
        let t = down.get(k);
        put(name, skin_turn(t), if t.is_some() { "turn of the skin profile below pronasale" } else { absent });
    }
    // The chin and the forehead as the profile's anterior envelope (its upper convex hull over
    // z) sees them: a weak chin or a receding forehead has no turn of its own, but is where a
    // ruler laid on the face from the nose touches it. The envelope's end slices are the scan's
    // edges, not anatomy.
    let hull = upper_hull(face, &r);
    let inner = |s: &&usize| Some(**s) != hull.first().copied() && Some(**s) != hull.last().copied();
    let gap = (3.0 / face.dz_mm.abs()).ceil() as usize;
    let s_li = down.get(3).map(|t| t.s);
    let s_pog = s_li.and_then(|li| hull.iter().filter(inner).filter(|&&h| h + gap <= li).max().copied());
    let fold = s_li.zip(s_pog).and_then(|(li, pog)| deepest_below_chord(face, &r, pog, li));
    put(
        "labiomental_fold",
        fold.map(|(s, d)| (at(s, r[s]), (d / (3.0 * p.min_prominence_mm)).min(1.0))),
        if fold.is_some() { "deepest skin below the line labrale inferius – pogonion" } else { absent },
    );
    put(
        "pogonion",
        s_pog.map(|s| (at(s, r[s]), 1.0)),
        if s_pog.is_some() { "the chin on the profile's anterior envelope" } else { absent },
    );
    // The forehead: the first envelope vertex above the nose that is off the nose (the tip's
    // plateau has envelope vertices of its own).
    let s_fore = hull.iter().filter(inner).filter(|&&h| h > s_prn && r[h] <= r[s_prn] - NOSE_DEPTH_MM).min().copied();
    let nasion =
        s_fore.and_then(|f| deepest_below_chord(face, &r, s_prn, f)).filter(|&(_, d)| d >= p.min_prominence_mm);
    put(
        "nasion",
        nasion.map(|(s, d)| (at(s, r[s]), (d / (3.0 * p.min_prominence_mm)).min(1.0))),
        if nasion.is_some() {
            "deepest skin below the line pronasale – forehead (the profile's anterior envelope)"
        } else {
            "absent: the scan ends below the forehead"
        },
    );
    // Glabella: the forehead's most anterior point above nasion, where it stands out by the
    // prominence (a receding forehead has none).
    let glabella = nasion.zip(s_fore).and_then(|((n, _), f)| {
        let g = (n + 1..=f).filter(|&s| r[s].is_finite()).max_by(|&a, &b| r[a].total_cmp(&r[b]))?;
        (r[g] >= r[n] + p.min_prominence_mm && g != f).then_some(g)
    });
    put(
        "glabella",
        glabella.map(|s| (at(s, r[s]), 0.8)),
        if glabella.is_some() {
            "most anterior skin between nasion and the forehead"
        } else {
            "absent: no forehead prominence above nasion"
        },
    );
    // Soft menton: below soft pogonion, where the profile turns under the chin (descends faster
    // than 2 mm of radius per mm of height).
    let s_me = s_pog.and_then(|s0| {
        (1..=s0).rev().find(|&s| r[s].is_finite() && r[s - 1].is_finite() && (r[s] - r[s - 1]) > 2.0 * face.dz_mm)
    });
    put(
        "menton_soft",
        s_me.map(|s| (at(s, r[s]), 0.5)),
        if s_me.is_some() { "the skin profile turns under the chin" } else { absent },
    );

    // Bone. The bite is where the bone profile breaks near stomion (a missed slice, or a step
    // larger than a slice: from the upper incisor edge back to the lower incisors or into the
    // mouth); the widest break within 8 mm of stomion has the incisal point just above it.
    let dz = face.dz_mm.abs();
    let jump = dz.max(1.5);
    let continuous =
        |a: usize, b: usize| bone[a].is_finite() && bone[b].is_finite() && (bone[a] - bone[b]).abs() <= jump;
    let s_sn = down.first().map(|t| t.s);
    let s_sto = down.get(2).map(|t| t.s);
    let reach = (8.0 / dz).ceil() as usize;
    let ip = s_sto.and_then(|sto| {
        let lo = sto.saturating_sub(reach).max(1);
        let hi = (sto + reach).min(face.n_z - 1);
        // The widest break (into the mouth: a missed slice counts as the widest), the lowest of equals.
        let width = |s: usize| if bone[s - 1].is_finite() { (bone[s] - bone[s - 1]).abs() } else { f64::INFINITY };
        (lo..=hi).filter(|&s| bone[s].is_finite() && !continuous(s, s - 1)).fold(None, |best: Option<usize>, s| {
            match best {
                Some(b) if width(b) >= width(s) => Some(b),
                _ => Some(s),
            }
        })
    });
    put(
        "i_point",
        ip.map(|s| (at(s, bone[s]), 1.0)),
        if ip.is_some() {
            "above the bone profile's widest break within 8 mm of stomion (the upper incisor edge over the bite)"
        } else {
            "absent: no stomion, or no break in the bone profile near it"
        },
    );
    let deepest = |lo: usize, hi: usize| -> Option<usize> {
        (lo..=hi).filter(|&s| bone[s].is_finite()).min_by(|&a, &b| bone[a].total_cmp(&bone[b]))
    };
    let a_point = ip.zip(s_sn).and_then(|(ip, sn)| deepest(ip, sn));
    put("a_point", a_point.map(|s| (at(s, bone[s]), 0.8)), "deepest bone between subnasale and the incisal point");
    // The bony chin: the most anterior bone below the soft labiomental fold (above it the lower
    // incisors can stand further forward).
    let s_fold = fold.map(|(s, _)| s);
    let most_anterior =
        |lo: usize, hi: usize| (lo..=hi).filter(|&s| bone[s].is_finite()).max_by(|&a, &b| bone[a].total_cmp(&bone[b]));
    let by_fold = ip.zip(s_fold).and_then(|(ip, f)| most_anterior(0, f.min(ip.saturating_sub(1))));
    // Without a fold on the skin (a lip pressed flat by a mask or held open by a bite block) the
    // symphysis itself: below the lower incisors' crowns and alveolus, within the chin's height.
    let slices = |mm: f64| (mm / dz).round() as usize;
    // Only where the scan holds the chin's whole height: a cut through the symphysis is no chin.
    let by_incisors = || {
        let ip = ip?;
        let hi = ip.checked_sub(slices(CHIN_BELOW_INCISORS_MM.0))?;
        let lo = ip.checked_sub(slices(CHIN_BELOW_INCISORS_MM.1)).filter(|&lo| lo > 0)?;
        most_anterior(lo, hi).filter(|&s| s > lo)
    };
    let (pog_bone, pog_rule, pog_conf) = match by_fold {
        Some(s) => (Some(s), "most anterior bone below the labiomental fold".to_string(), 1.0),
        None => match by_incisors() {
            Some(s) => (
                Some(s),
                format!(
                    "no labiomental fold on the skin: most anterior bone {}–{} mm below the incisal point",
                    CHIN_BELOW_INCISORS_MM.0, CHIN_BELOW_INCISORS_MM.1
                ),
                0.5,
            ),
            None => (None, "absent: no chin on the profile".to_string(), 0.0),
        },
    };
    put("pogonion_bone", pog_bone.map(|s| (at(s, bone[s]), pog_conf)), &pog_rule);
    let b_point = ip.zip(pog_bone).and_then(|(ip, pog)| deepest(pog, ip.saturating_sub(1)));
    put("b_point", b_point.map(|s| (at(s, bone[s]), 0.8)), "deepest bone between the lower incisors and pogonion");
    // Menton: the lowest bone of the symphysis (the run of the profile down from the bony chin),
    // unless the run reaches the scan's last slice (cut off).
    let next_down = |s: usize| -> Option<usize> {
        if s > 0 && continuous(s, s - 1) {
            Some(s - 1)
        } else if s > 1 && bone[s - 1].is_nan() && continuous(s, s - 2) {
            Some(s - 2)
        } else {
            None
        }
    };
    let menton_bone = pog_bone
        .map(|mut s| {
            while let Some(n) = next_down(s) {
                s = n;
            }
            s
        })
        .filter(|&e| e > 0);
    let lowest_bone = |s: usize| -> [f64; 3] {
        let (phi, z0) = (skin[s].phi, face.z(s));
        let step = walk_step_mm(ct);
        let mut best = at(s, bone[s]);
        let mut rho = bone[s] - 20.0;
        while rho <= bone[s] + 1.0 {
            let mut z = z0 - 3.0 * dz;
            while z <= z0 {
                let x = face.point(phi, z, rho);
                if ct.sample_mm(x).is_some_and(|v| v >= p.bone_threshold_hu) {
                    if z < best[2] {
                        best = x;
                    }
                    break;
                }
                z += step;
            }
            rho += 0.5;
        }
        best
    };
    put(
        "menton",
        menton_bone.map(|s| (lowest_bone(s), 0.8)),
        if menton_bone.is_some() {
            "lowest bone of the symphysis below the profile's last slice on it"
        } else {
            "absent: the scan ends at or above the lower border of the chin"
        },
    );
    let n_bone = nasion.and_then(|(ns, _)| deepest(ns.saturating_sub(reach), (ns + reach).min(face.n_z - 1)));
    put("nasion_bone", n_bone.map(|s| (at(s, bone[s]), 0.8)), "deepest bone within 8 mm of soft nasion");
    for name in NOT_ON_THE_MIDLINE {
        put(name, None, "absent: off the midline, not found by this node (give it in the landmark file)");
    }
    let profiles = (0..face.n_z).map(|s| (face.z(s), r[s], bone[s])).collect();
    Ok(AutoLandmarks { found, profiles })
}
