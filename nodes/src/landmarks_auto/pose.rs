//! Head pose: how far the head is nodded (pitched about the left–right axis) in the scanner, read
//! from the side silhouette of the face. Patients lie chin-down or chin-up in the gantry (a head
//! holder, a radiotherapy mask, a bite block); the landmark rules, the model's horizontal cuts and
//! the plan's "advance" all assume the head in an anatomical frame, so the CT is turned into it
//! first ([`super::align`]).
//!
//! The canonical frame makes the soft-tissue facial line nasion′–pogonion′ vertical (the clinical
//! profile analysis: a vertical through soft nasion, perpendicular to Frankfort horizontal, touches
//! soft pogonion). Without a forehead in the scan (a field of view starting at the orbits) the
//! line pronasale–pogonion′ (Ricketts' E-line) stands in, inclined by [`E_LINE_DEG`] to it.
//! Written by hand: no crate estimates head pose on CT.

use serde::{Deserialize, Serialize};

use crate::decl::{Declared, Field};
use crate::error::{Error, Result};
use crate::Volume;

/// The E-line's inclination to the facial line, degrees: in the triangle nasion′–pronasale–
/// pogonion′ the nasofacial angle is 30–40° and the nasomental angle 120–132° (Powell and
/// Humphreys, *Proportions of the aesthetic face*, 1984), leaving 180 − 36 − 126 ≈ 18° at pogonion′.
pub const E_LINE_DEG: f64 = 18.0;

/// How deep a concavity of the silhouette between two of its convex points must be to separate
/// features (the nasion and the mouth from the nose, the mouth from the chin), mm.
const POCKET_MM: f64 = 5.0;

/// How far behind the most anterior point the silhouette counts as face (the forehead, nose, lips
/// and chin of a nodded head lie within it; the top of the head and a holder behind it do not), mm.
const FACE_DEPTH_MM: f64 = 80.0;

/// The nose tip lies at most this far behind the face's most anterior point (a head nodded by 30°
/// brings the brow about 10 mm before it, a raised one the chin), mm.
const NOSE_BEHIND_FRONT_MM: f64 = 30.0;

/// A cut of the scan within this far behind a convex point runs through the face (the brow and the
/// nasal dorsum of a scan that starts at the orbits lie 10–20 mm behind the nose tip), mm.
const CUT_IN_FACE_MM: f64 = 25.0;

/// Soft pogonion lies this far from pronasale, mm (adults: 55–75 mm; the mouth, 25–40 mm, and a
/// bite block in it lie nearer; the larynx farther).
const CHIN_FROM_NOSE_MM: (f64, f64) = (40.0, 100.0);

/// Parameters of the `AlignHead` node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HeadPoseParams {
    /// The head's pitch in the scanner, degrees, positive nose-up (head tilted back); given, it
    /// replaces the estimate (0: keep the scanner's axes). Default none: estimated.
    pub pitch_deg: Option<f64>,
    /// CT value where the body starts, HU. Default −300.
    pub body_threshold_hu: f64,
    /// Half-width of the band about the body's mid-plane whose side silhouette is the profile, mm.
    /// Default 20 (the nose of a head turned by 10° stays inside).
    pub band_mm: f64,
    /// Shells up to this thick with air behind are not skin (a thermoplastic mask), mm. Default 3.
    pub max_shell_mm: f64,
    /// Largest pitch accepted from the estimate, degrees; points giving a larger one are not taken
    /// for a nose and a chin (the scanner's axes are kept, with a warning). Default 40.
    pub max_pitch_deg: f64,
    /// Where to write the picture of the side silhouette with the profile points and the facial
    /// line (PNG); none by default.
    pub picture_path: Option<std::path::PathBuf>,
}

impl Default for HeadPoseParams {
    fn default() -> Self {
        Self {
            pitch_deg: None,
            body_threshold_hu: -300.0,
            band_mm: 20.0,
            max_shell_mm: 3.0,
            max_pitch_deg: 40.0,
            picture_path: None,
        }
    }
}

impl Declared for HeadPoseParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::float("pitch_deg", -60.0, 60.0, "deg", "the head's pitch, nose-up positive (default: estimated)")
                .optional(),
            Field::float("body_threshold_hu", -900.0, 200.0, "HU", "CT value where the body starts"),
            Field::float(
                "band_mm",
                2.0,
                80.0,
                "mm",
                "half-width of the mid-plane band whose silhouette is the profile",
            ),
            Field::float("max_shell_mm", 0.0, 10.0, "mm", "thinner shells with air behind are not skin (a mask)"),
            Field::float("max_pitch_deg", 1.0, 60.0, "deg", "largest estimated pitch accepted"),
            Field::out_file("picture_path", "PNG of the side silhouette with the profile points and the facial line")
                .optional(),
        ]
    }
}

/// A named point of the profile, mm (LPS).
pub type ProfilePoint = (&'static str, [f64; 3]);

/// The estimated (or given) pose.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadPose {
    /// Pitch in the scanner, degrees, nose-up positive.
    pub pitch_deg: f64,
    /// The turning centre (the nose tip where found), mm (LPS).
    pub centre_mm: [f64; 3],
    /// The profile points the estimate used, in the scanner (LPS, mm): pronasale, nasion′ (if the
    /// forehead is in the scan), pogonion′.
    pub points: Vec<ProfilePoint>,
    /// How the pitch was found.
    pub rule: String,
    /// Whether it was read off the profile (not given, not the scanner's axes for want of a profile).
    pub estimated: bool,
}

/// The side silhouette of the face: points (anterior a = −y, z) in mm of the body within the
/// mid-plane band, from its front back as far as tissue continues; whether each lies on the scan's
/// first or last slice (a cut, not skin); and the band's mid x.
pub struct Silhouette {
    /// The points, (anterior mm, z mm).
    pub(super) points: Vec<[f64; 2]>,
    /// Per point: skin, or a cut of the scan.
    pub(super) on_cut: Vec<Cut>,
    /// The band's mid x, mm.
    pub(super) x_mid: f64,
}

/// The body's mid-plane x: the mean x of the voxels at or above `threshold`.
fn mid_x(vol: &Volume, threshold: f64) -> Option<f64> {
    let [nx, ny, nz] = vol.dims;
    let (mut sum, mut n) = (0.0, 0usize);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                if vol.at(i, j, k) >= threshold {
                    sum += i as f64;
                    n += 1;
                }
            }
        }
    }
    (n > 0).then(|| vol.origin_mm[0] + vol.spacing_mm[0] * sum / n as f64)
}

/// The side silhouette of the face in `vol` that [`estimate_pose_from`] reads and the pose
/// picture draws.
pub fn silhouette(vol: &Volume, p: &HeadPoseParams) -> Result<Silhouette> {
    vol.sanity_check().map_err(Error::invalid)?;
    let thr = p.body_threshold_hu;
    let x_mid = mid_x(vol, thr)
        .ok_or_else(|| Error::invalid(format!("no voxel reaches the body threshold {thr} HU: is it a CT in HU?")))?;
    let [nx, ny, nz] = vol.dims;
    let [dx, dy, dz] = vol.spacing_mm;
    let band: Vec<usize> = (0..nx).filter(|&i| (vol.origin_mm[0] + dx * i as f64 - x_mid).abs() <= p.band_mm).collect();
    // A run of tissue longer than the shell limit starts the skin (LPS: j = 0 is anterior).
    let run = (p.max_shell_mm / dy).floor() as usize + 1;
    let body = |i: usize, j: usize, k: usize| vol.at(i, j, k) >= thr;
    let depth = (FACE_DEPTH_MM / dy).ceil() as usize;
    // The side view (j, k) of the band from its skin back as far as tissue continues.
    let fronts: Vec<Option<usize>> = (0..nz)
        .map(|k| {
            band.iter().filter_map(|&i| (0..ny).find(|&j| j + run <= ny && (j..j + run).all(|jj| body(i, jj, k)))).min()
        })
        .collect();
    // A box that cut the face off: the most anterior row is shared by slices over more of z than a
    // nose tip spans (its frontmost row covers a few mm even on 3 mm voxels).
    let j_min = fronts.iter().flatten().copied().min().unwrap_or(0);
    let flat = fronts.iter().filter(|f| **f == Some(j_min)).count() as f64 * dz > FLAT_FRONT_MM;
    let front_row = if flat { j_min } else { 0 };
    let mut side = vec![false; ny * nz];
    for (k, front) in fronts.iter().enumerate() {
        let Some(f) = *front else { continue };
        for j in f..(f + depth).min(ny) {
            if !band.iter().any(|&i| body(i, j, k)) {
                break;
            }
            side[j + ny * k] = true;
        }
    }
    let side = disc_opening(&side, [ny, nz], [THIN_MM / 2.0 / dy, THIN_MM / 2.0 / dz]);
    let (mut points, mut on_cut) = (vec![], vec![]);
    for k in 0..nz {
        for j in 0..ny {
            if side[j + ny * k] {
                points.push([-(vol.origin_mm[1] + dy * j as f64), vol.origin_mm[2] + dz * k as f64]);
                // On the first or last slice, or within the opening's reach of the front of the
                // field of view (a nose the reconstruction box cuts off): a cut, not skin.
                let near = |n: usize, step: f64| n as f64 * step < 0.5 * THIN_MM;
                on_cut.push(if j < front_row || near(j - front_row, dy) {
                    Cut::Front
                } else if k == 0 || k + 1 == nz {
                    Cut::Slice
                } else {
                    Cut::None
                });
            }
        }
    }
    if points.is_empty() {
        return Err(Error::invalid("the mid-plane band holds no body tissue thicker than the shell limit"));
    }
    Ok(Silhouette { points, on_cut, x_mid })
}

/// A flat front spanning more of z than this is the edge of the reconstructed field of view, mm.
pub(super) const FLAT_FRONT_MM: f64 = 40.0;

/// Objects thinner than this standing out of the side view are not anatomy (a radiotherapy bite
/// block sticking out of the mouth is about 10 mm tall; the nose is 30 mm tall, and the opening
/// takes 0.4 × half this off a right-angled tip), mm.
pub(super) const THIN_MM: f64 = 14.0;

/// Morphological opening of the 2-D mask `m` (`dims` = [n0, n1], n0 fastest) by an ellipse of
/// radii `r` (in samples): what no such disc inside the mask covers is removed.
fn disc_opening(m: &[bool], dims: [usize; 2], r: [f64; 2]) -> Vec<bool> {
    let (h0, h1) = (r[0].floor() as isize, r[1].floor() as isize);
    let offsets: Vec<(isize, isize)> = (-h1..=h1)
        .flat_map(|b| (-h0..=h0).map(move |a| (a, b)))
        .filter(|&(a, b)| (a as f64 / r[0].max(1e-9)).powi(2) + (b as f64 / r[1].max(1e-9)).powi(2) <= 1.0)
        .collect();
    // Beyond the first and last slice the tissue goes on (the scan's cut is no edge of it), so the
    // disc does not round the face off there; beyond the grid's front is air.
    let at = |v: &[bool], a: isize, b: isize| {
        let b = b.clamp(0, dims[1] as isize - 1) as usize;
        a >= 0 && (a as usize) < dims[0] && v[a as usize + dims[0] * b]
    };
    let filter = |v: &[bool], all: bool| -> Vec<bool> {
        (0..dims[0] * dims[1])
            .map(|n| {
                let (a, b) = ((n % dims[0]) as isize, (n / dims[0]) as isize);
                if all {
                    offsets.iter().all(|&(da, db)| at(v, a + da, b + db))
                } else {
                    offsets.iter().any(|&(da, db)| at(v, a + da, b + db))
                }
            })
            .collect()
    };
    filter(&filter(m, true), false)
}

/// Where a silhouette point lies: on the face, or on a cut of the scan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Cut {
    /// Skin (or tissue behind it).
    None,
    /// The scan's first or last slice: the field of view starts or stops there.
    Slice,
    /// The front of the reconstructed field of view: what stands out further is cut off.
    Front,
}

/// Turns (a, z) by `theta` radians: a′ = a cos θ − z sin θ, z′ = a sin θ + z cos θ.
fn turn(p: [f64; 2], theta: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [p[0] * c - p[1] * s, p[0] * s + p[1] * c]
}

/// The front envelope of the silhouette turned by `theta`: per z′ bin of `bin_mm`, the most
/// anterior a′; ascending z′, empty bins left out. Each entry is (z′, a′), with whether that
/// point lies on the scan's cut.
pub(super) fn envelope(sil: &Silhouette, theta: f64, bin_mm: f64) -> (Vec<[f64; 2]>, Vec<Cut>) {
    let turned: Vec<[f64; 2]> = sil.points.iter().map(|&p| turn(p, theta)).collect();
    let z_lo = turned.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let mut bins: Vec<(f64, Cut)> = vec![];
    for (p, &cut) in turned.iter().zip(&sil.on_cut) {
        let b = ((p[1] - z_lo) / bin_mm) as usize;
        if bins.len() <= b {
            bins.resize(b + 1, (f64::NEG_INFINITY, Cut::None));
        }
        if p[0] > bins[b].0 {
            bins[b] = (p[0], cut);
        }
    }
    bins.iter()
        .enumerate()
        .filter(|(_, (a, _))| a.is_finite())
        .map(|(b, &(a, cut))| ([z_lo + (b as f64 + 0.5) * bin_mm, a], cut))
        .unzip()
}

/// The upper (anterior) convex hull of points (z, a) in ascending z: their indices.
pub(super) fn upper_hull_za(z: &[f64], a: &[f64]) -> Vec<usize> {
    let mut hull: Vec<usize> = vec![];
    let cross = |o: usize, p: usize, q: usize| (z[p] - z[o]) * (a[q] - a[o]) - (a[p] - a[o]) * (z[q] - z[o]);
    for s in 0..z.len() {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], s) >= 0.0 {
            hull.pop();
        }
        hull.push(s);
    }
    hull
}

/// Hull vertices closer than this along the hull are one feature (a flat nose tip or chin has
/// several), mm.
const SAME_FEATURE_MM: f64 = 10.0;

/// The hull with each run of vertices within [`SAME_FEATURE_MM`] of its first replaced by its most
/// anterior vertex; the chain's two ends are kept as they are (they are the run's edges).
fn merged(env: &[[f64; 2]], hull: &[usize]) -> Vec<usize> {
    let Some((&first, rest)) = hull.split_first() else { return vec![] };
    let Some((&last, inner)) = rest.split_last() else { return vec![first] };
    let mut out = vec![first];
    let mut group: Vec<usize> = vec![];
    let dist = |x: usize, y: usize| (env[x][0] - env[y][0]).hypot(env[x][1] - env[y][1]);
    let flush = |group: &mut Vec<usize>, out: &mut Vec<usize>| {
        if let Some(&best) = group.iter().max_by(|&&x, &&y| env[x][1].total_cmp(&env[y][1])) {
            out.push(best);
        }
        group.clear();
    };
    for &v in inner {
        if group.first().is_some_and(|&g| dist(g, v) > SAME_FEATURE_MM) {
            flush(&mut group, &mut out);
        }
        group.push(v);
    }
    flush(&mut group, &mut out);
    out.push(last);
    out
}

/// The deepest point between hull vertices `lo` < `hi` below their chord, measured
/// perpendicular to it (mm), and its index.
fn pocket(env: &[[f64; 2]], lo: usize, hi: usize) -> (f64, usize) {
    let (p, q) = (env[lo], env[hi]);
    let (dz, da) = (q[0] - p[0], q[1] - p[1]);
    let len = dz.hypot(da).max(1e-12);
    (lo..=hi).map(|s| ((dz * (env[s][1] - p[1]) - da * (env[s][0] - p[0])) / -len, s)).fold((0.0, lo), |best, x| {
        if x.0 > best.0 {
            x
        } else {
            best
        }
    })
}

/// Features of one envelope: indices of pronasale, nasion′ (if the forehead is scanned) and
/// pogonion′.
#[derive(Debug)]
pub(super) struct ProfileFeatures {
    pub nose: usize,
    pub nasion: Option<usize>,
    pub chin: usize,
}

/// Pronasale, nasion′ and pogonion′ on the front envelope `env` (ascending z′; `on_cut` marks the
/// bins on the scan's cut).
pub(super) fn profile_features(env: &[[f64; 2]], on_cut: &[Cut]) -> Option<ProfileFeatures> {
    let peak = (0..env.len()).max_by(|&x, &y| env[x][1].total_cmp(&env[y][1]))?;
    let near = |s: usize| env[s][1] >= env[peak][1] - FACE_DEPTH_MM;
    let (mut lo, mut hi) = (peak, peak);
    while lo > 0 && near(lo - 1) {
        lo -= 1;
    }
    while hi + 1 < env.len() && near(hi + 1) {
        hi += 1;
    }
    let face = &env[lo..=hi];
    let z: Vec<f64> = face.iter().map(|p| p[0]).collect();
    let a: Vec<f64> = face.iter().map(|p| p[1]).collect();
    let hull = merged(face, &upper_hull_za(&z, &a));
    if hull.len() < 3 {
        return None;
    }
    let depth = |v: usize| pocket(face, hull[v], hull[v + 1]);
    // The nose: the highest convex point with a concavity below it (the mouth) and one above it
    // (the nasion), or the scan's top edge right above it (a scan that starts at the orbits).
    let end = hull.len() - 1;
    // The scan's cut through the face above a nose with no concavity between: a scan that starts
    // below the forehead (a cut behind the face, over the top of the head, does not count).
    let cut_above = |v: usize| {
        let top = (hull[v]..face.len())
            .find(|&s| on_cut[s + lo] == Cut::Slice)
            .or((hi + 1 == env.len()).then_some(face.len() - 1));
        top.is_some_and(|t| face[t][1] >= face[hull[v]][1] - CUT_IN_FACE_MM && pocket(face, hull[v], t).0 < POCKET_MM)
    };
    // A cut of the kind `hit` within SAME_FEATURE_MM of bin `v`.
    let dist = |x: [f64; 2], y: [f64; 2]| (x[0] - y[0]).hypot(x[1] - y[1]);
    let cut_near = |v: usize, hit: &dyn Fn(Cut) -> bool| {
        (0..face.len()).any(|s| hit(on_cut[s + lo]) && dist(face[s], face[v]) <= SAME_FEATURE_MM)
    };
    let nose = (1..end).rev().find(|&v| {
        // A "tip" at the front of the field of view is where the box cut the nose off; the nose
        // stands near the front of the face in any pose within the search's range (a receding
        // forehead's convexity does not).
        let behind = face[peak - lo][1] - face[hull[v]][1];
        if on_cut[hull[v] + lo] != Cut::None || cut_near(hull[v], &|c| c == Cut::Front) || behind > NOSE_BEHIND_FRONT_MM
        {
            return false;
        }
        depth(v - 1).0 >= POCKET_MM && (depth(v).0 >= POCKET_MM || cut_above(v))
    })?;
    let nasion = (depth(nose).0 >= POCKET_MM).then(|| depth(nose).1 + lo);
    let tip = face[hull[nose]];
    // The chin: not where the scan's cut makes a corner (a scan that stops at the teeth).
    let chin = (1..nose).rev().find(|&u| {
        let d = dist(face[hull[u]], tip);
        d >= CHIN_FROM_NOSE_MM.0
            && d <= CHIN_FROM_NOSE_MM.1
            && depth(u).0 >= 0.6 * POCKET_MM
            && !cut_near(hull[u], &|c| c != Cut::None)
    })?;
    Some(ProfileFeatures { nose: hull[nose] + lo, nasion, chin: hull[chin] + lo })
}

/// The facial line's lean in an envelope, radians: positive when its top stands forward of the
/// canonical (nasion′–pogonion′ vertical; without nasion′, the E-line at [`E_LINE_DEG`]).
pub(super) fn lean(env: &[[f64; 2]], f: &ProfileFeatures) -> f64 {
    let chin = env[f.chin];
    let angle = |top: [f64; 2]| (top[1] - chin[1]).atan2(top[0] - chin[0]);
    match f.nasion {
        Some(n) => angle(env[n]),
        None => angle(env[f.nose]) - E_LINE_DEG.to_radians(),
    }
}

/// The head's pitch in `vol`: the turn that makes its facial line canonical, found by turning the
/// silhouette until the line's lean vanishes.
pub fn estimate_pose(vol: &Volume, p: &HeadPoseParams) -> Result<HeadPose> {
    estimate_pose_from(vol, &silhouette(vol, p)?, p)
}

/// [`estimate_pose`] on the silhouette `sil` of `vol` already taken.
pub fn estimate_pose_from(vol: &Volume, sil: &Silhouette, p: &HeadPoseParams) -> Result<HeadPose> {
    let bin = vol.spacing_mm[1].max(vol.spacing_mm[2]);
    // Envelope entries are (z′, a′); back to the scanner's (x, y = −a, z).
    let unrotate = |q: [f64; 2], theta: f64| {
        let s = turn([q[1], q[0]], -theta);
        [sil.x_mid, -s[0], s[1]]
    };
    let centre = vol.world_mm(std::array::from_fn(|a| 0.5 * (vol.dims[a] - 1) as f64));
    if let Some(pitch) = p.pitch_deg {
        return Ok(HeadPose {
            pitch_deg: pitch,
            centre_mm: [sil.x_mid, centre[1], centre[2]],
            points: vec![],
            rule: "given (`pitch_deg`)".into(),
            estimated: false,
        });
    }
    // Start from the scanner's axes, then from nodded and raised heads if the profile shows no
    // nose and chin there.
    let starts = [0.0, 15.0, -15.0, 30.0, -30.0];
    let mut implausible: Option<f64> = None;
    for start in starts {
        let mut theta = f64::to_radians(start);
        // The features of the last turn, in the scanner's frame: a turn that makes other points
        // of the face the nose or the chin has left the fixed point's basin, and stops there.
        let mut last: Option<(f64, Vec<ProfilePoint>)> = None;
        for _ in 0..12 {
            let (env, cut) = envelope(sil, theta, bin);
            let Some(f) = profile_features(&env, &cut) else { break };
            let mut points = vec![("pronasale", unrotate(env[f.nose], theta))];
            if let Some(n) = f.nasion {
                points.push(("nasion", unrotate(env[n], theta)));
            }
            points.push(("pogonion", unrotate(env[f.chin], theta)));
            let moved = |prev: &[(&str, [f64; 3])]| {
                prev.len() != points.len()
                    || prev
                        .iter()
                        .zip(&points)
                        .any(|(a, b)| (0..3).map(|k| (a.1[k] - b.1[k]).powi(2)).sum::<f64>() > SAME_FEATURE_MM.powi(2))
            };
            if last.as_ref().is_some_and(|(_, prev)| moved(prev)) {
                break;
            }
            let d = lean(&env, &f);
            theta += d;
            last = Some((theta, points));
            // Half a degree: the profile's landmarks move by whole bins, so the lean steps by a
            // few tenths of a degree near the fixed point.
            if d.abs() < 0.5f64.to_radians() {
                break;
            }
        }
        let Some((theta, points)) = last else { continue };
        // θ turns the profile into the canonical frame: a nose-up head needs a nose-down turn.
        let pitch_deg = -theta.to_degrees();
        if pitch_deg.abs() > p.max_pitch_deg {
            // Points that make a head this nodded are not a nose and a chin.
            implausible.get_or_insert(pitch_deg);
            continue;
        }
        let rule = if points.len() == 3 {
            "soft nasion′ above pogonion′ (the facial line vertical)".to_string()
        } else {
            format!("no forehead in the scan: the E-line pronasale–pogonion′ at {E_LINE_DEG}° to the vertical")
        };
        return Ok(HeadPose { pitch_deg, centre_mm: points[0].1, points, rule, estimated: true });
    }
    // No profile to read (the nose outside the field of view, a scan of the lower face only):
    // the scanner's axes, said as such.
    Ok(HeadPose {
        pitch_deg: 0.0,
        centre_mm: [sil.x_mid, centre[1], centre[2]],
        points: vec![],
        rule: match implausible {
            None => "not estimated: no nose with a chin below it on the face's side silhouette (cut off by the field \
                     of view?); the scanner's axes are kept — give `pitch_deg` if the head is nodded"
                .into(),
            Some(deg) => format!(
                "not estimated: the only nose and chin the silhouette shows would nod the head by {deg:.0}°, beyond \
                 max_pitch_deg = {}° (not a nose and a chin); the scanner's axes are kept — give `pitch_deg` if \
                 the head is nodded",
                p.max_pitch_deg
            ),
        },
        estimated: false,
    })
}
