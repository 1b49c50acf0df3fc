//! The mid-sagittal profiles the automatic landmarks are read from: the skin's most anterior
//! radius per slice near the midline, and the bone's first hit behind it.

use super::pose::{profile_features, Cut, FLAT_FRONT_MM, THIN_MM};
use crate::{HeightField, Volume};

/// One slice of the midline skin profile.
#[derive(Clone, Copy, Debug)]
pub(super) struct SkinSample {
    /// Radius from the scan axis, mm (median of three slices; NaN where the scan has no skin).
    pub r: f64,
    /// Angle of that sample, rad.
    pub phi: f64,
}

/// The midline angle: the φ of the most anterior skin point (the nose tip, the face's most
/// prominent point about a head-centred axis), averaged over the slices within 6 mm of it.
pub(super) fn midline(face: &HeightField, max_off_deg: f64) -> Option<(f64, usize)> {
    let in_front = |a: usize| face.phi(a).abs() <= max_off_deg.to_radians();
    let mut best: Option<(f64, usize, usize)> = None;
    for s in 0..face.n_z {
        for a in (0..face.n_phi).filter(|&a| in_front(a)) {
            let r = face.r(a, s);
            if r.is_finite() && best.is_none_or(|b| r > b.0) {
                best = Some((r, a, s));
            }
        }
    }
    let (_, a0, s0) = best?;
    let near = |s: usize| (face.z(s) - face.z(s0)).abs() <= 6.0;
    let phis: Vec<f64> = (0..face.n_z)
        .filter(|&s| near(s))
        .filter_map(|s| {
            let window = (0..face.n_phi).filter(|&a| (face.phi(a) - face.phi(a0)).abs() <= 20f64.to_radians());
            window.filter(|&a| face.r(a, s).is_finite()).max_by(|&x, &y| face.r(x, s).total_cmp(&face.r(y, s)))
        })
        .map(|a| face.phi(a))
        .collect();
    Some((phis.iter().sum::<f64>() / phis.len() as f64, s0))
}

/// The skin profile: per slice, the largest radius within `window_deg` of `phi_m`, then a median
/// over three slices (a single spiking ray does not make or hide an extremum).
pub(super) fn skin_profile(face: &HeightField, phi_m: f64, window_deg: f64) -> Vec<SkinSample> {
    let raw: Vec<SkinSample> = (0..face.n_z)
        .map(|s| {
            let best = (0..face.n_phi)
                .filter(|&a| (face.phi(a) - phi_m).abs() <= window_deg.to_radians() && face.r(a, s).is_finite())
                .max_by(|&x, &y| face.r(x, s).total_cmp(&face.r(y, s)));
            // Placed on the midline itself: within the narrow window the largest radius is the
            // profile's, and its angle only the grid's.
            best.map_or(SkinSample { r: f64::NAN, phi: phi_m }, |a| SkinSample { r: face.r(a, s), phi: phi_m })
        })
        .collect();
    (0..raw.len())
        .map(|s| {
            let mut v: Vec<f64> = (s.saturating_sub(1)..=(s + 1).min(raw.len() - 1))
                .map(|k| raw[k].r)
                .filter(|r| r.is_finite())
                .collect();
            if !raw[s].r.is_finite() || v.is_empty() {
                return raw[s];
            }
            v.sort_by(f64::total_cmp);
            SkinSample { r: v[v.len() / 2], phi: raw[s].phi }
        })
        .collect()
}

/// A turning point of a profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Turn {
    /// Slice index.
    pub s: usize,
    /// True for a maximum (most anterior), false for a minimum.
    pub max: bool,
    /// How far the profile came back from it before the next turn was taken, mm.
    pub prominence: f64,
}

/// Alternating minima and maxima of `r` walking from `start` in direction `dir` (±1), the first
/// one a minimum at least `first_depth` below `r[start]` (the nose stands proud of nasion and
/// subnasale: wiggles on the nose are not them), each confirmed only once the profile has come
/// back by `prominence` mm: a feature cut off by the end of the scan is never reported. NaN
/// slices are stepped over.
pub(super) fn turns(r: &[f64], start: usize, dir: isize, prominence: f64, first_depth: f64) -> Vec<Turn> {
    let mut out = vec![];
    let (mut cur, mut want_min) = (start, true);
    let mut s = start as isize;
    loop {
        s += dir;
        if s < 0 || s as usize >= r.len() {
            break;
        }
        let (i, v) = (s as usize, r[s as usize]);
        if !v.is_finite() {
            continue;
        }
        if want_min {
            if v < r[cur] {
                cur = i;
            } else if v > r[cur] + prominence {
                if out.is_empty() && r[start] - r[cur] < first_depth {
                    // Still on the nose: look for the first minimum further on.
                    cur = i;
                    continue;
                }
                out.push(Turn { s: cur, max: false, prominence: v - r[cur] });
                (cur, want_min) = (i, false);
            }
        } else if v > r[cur] {
            cur = i;
        } else if v < r[cur] - prominence {
            out.push(Turn { s: cur, max: true, prominence: r[cur] - v });
            (cur, want_min) = (i, true);
        }
    }
    // A later sample may still grow the prominence of the last confirmed turn; the first
    // confirmation is enough to call it one.
    out
}

/// The upper convex hull of the profile over z (slice indices, ascending): the anterior envelope
/// a ruler laid on the face touches.
pub(super) fn upper_hull(face: &HeightField, r: &[f64]) -> Vec<usize> {
    let mut hull: Vec<usize> = vec![];
    let cross = |o: usize, a: usize, b: usize| {
        let (zo, za, zb) = (face.z(o), face.z(a), face.z(b));
        (za - zo) * (r[b] - r[o]) - (r[a] - r[o]) * (zb - zo)
    };
    let mut order: Vec<usize> = (0..r.len()).filter(|&s| r[s].is_finite()).collect();
    if face.dz_mm < 0.0 {
        order.reverse();
    }
    for s in order {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], s) >= 0.0 {
            hull.pop();
        }
        hull.push(s);
    }
    hull.sort_unstable();
    hull
}

/// The slice between `a` and `b` lying deepest below the chord from `a` to `b`, and that depth
/// (mm, radial); `None` when none lies below it.
pub(super) fn deepest_below_chord(face: &HeightField, r: &[f64], a: usize, b: usize) -> Option<(usize, f64)> {
    let (lo, hi) = (a.min(b), a.max(b));
    let (z0, z1) = (face.z(lo), face.z(hi));
    (lo + 1..hi)
        .filter(|&s| r[s].is_finite())
        .map(|s| {
            let t = (face.z(s) - z0) / (z1 - z0);
            (s, r[lo] + t * (r[hi] - r[lo]) - r[s])
        })
        .filter(|&(_, d)| d > 0.0)
        .max_by(|x, y| x.1.total_cmp(&y.1))
}

/// The step of every walk through the CT: a quarter of its finest voxel spacing, mm.
pub(super) fn walk_step_mm(ct: &Volume) -> f64 {
    0.25 * ct.spacing_mm.iter().copied().fold(f64::INFINITY, f64::min)
}

/// The bone profile: per slice, the most anterior first hit of a CT sample at or above
/// `threshold_hu` on the rays within `window_deg` of the midline, each walked inward from 3 mm
/// outside the skin (incisors can stand in front of a lip gap) to `max_depth_mm` behind it. The
/// window steps over the embrasure between the central incisors, which the midline ray itself
/// passes through. NaN where no ray hits (the nasal aperture, below the chin).
pub(super) fn bone_profile(
    face: &HeightField,
    ct: &Volume,
    skin: &[SkinSample],
    threshold_hu: f64,
    max_depth_mm: f64,
    window_deg: f64,
) -> Vec<f64> {
    let step = walk_step_mm(ct);
    let first_hit = |phi: f64, z: f64, r: f64| -> Option<f64> {
        let mut prev: Option<(f64, f64)> = None;
        let mut d = -3.0;
        while d <= max_depth_mm && r - d > 0.0 {
            let rr = r - d;
            if let Some(v) = ct.sample_mm(face.point(phi, z, rr)) {
                if v >= threshold_hu {
                    // Linear interpolation of the crossing between the last two samples.
                    return Some(match prev {
                        Some((rp, vp)) if vp < threshold_hu => rp + (rr - rp) * (threshold_hu - vp) / (v - vp),
                        _ => rr,
                    });
                }
                prev = Some((rr, v));
            }
            d += step;
        }
        None
    };
    let n_side = (window_deg.to_radians() / face.dphi_rad.abs()).floor() as i64;
    (0..face.n_z)
        .map(|s| {
            let SkinSample { r, phi } = skin[s];
            if !r.is_finite() {
                return f64::NAN;
            }
            (-n_side..=n_side)
                .filter_map(|k| first_hit(phi + k as f64 * face.dphi_rad, face.z(s), r))
                .fold(f64::NAN, f64::max)
        })
        .collect()
}

/// The nose tip's slice on the skin profile by the head-pose rule (the highest convex point with
/// a concavity below it and one above it or the scan's top edge, a chin below it), on the profile
/// opened along z by [`THIN_MM`] so that a bite block or tube standing out of the mouth is not a
/// tip; `None` when the profile shows no such nose (then the most anterior point stands in).
pub(super) fn nose_on_profile(face: &HeightField, r: &[f64]) -> Option<usize> {
    let mut order: Vec<usize> = (0..r.len()).filter(|&s| r[s].is_finite()).collect();
    order.sort_by(|&a, &b| face.z(a).total_cmp(&face.z(b)));
    let dz = face.dz_mm.abs();
    // Opened by a disc of THIN_MM's diameter rolled under the profile (as the head pose's side
    // view is): features thinner than it go, broad ones keep their shape.
    let radius = 0.5 * THIN_MM;
    let half = (radius / dz).floor() as usize;
    let n = order.len();
    let z = |i: usize| face.z(order[i]);
    let cap = |i: usize, t: usize| (radius * radius - (z(i) - z(t)).powi(2)).max(0.0).sqrt();
    let window = |i: usize| i.saturating_sub(half)..(i + half + 1).min(n);
    let eroded: Vec<f64> =
        (0..n).map(|i| window(i).map(|t| r[order[t]] - cap(i, t)).fold(f64::INFINITY, f64::min)).collect();
    let env: Vec<[f64; 2]> =
        (0..n).map(|i| [z(i), window(i).map(|t| eroded[t] + cap(i, t)).fold(f64::NEG_INFINITY, f64::max)]).collect();
    let r_max = env.iter().map(|e| e[1]).fold(f64::NEG_INFINITY, f64::max);
    let flat = env.iter().filter(|e| e[1] >= r_max - 0.5).count() as f64 * dz > FLAT_FRONT_MM;
    let z_lo = env.first()?[0];
    let z_hi = env.last()?[0];
    let cut: Vec<Cut> = env
        .iter()
        .map(|e| {
            if flat && e[1] >= r_max - 0.5 {
                Cut::Front
            } else if e[0] - z_lo < 0.5 * THIN_MM || z_hi - e[0] < 0.5 * THIN_MM {
                Cut::Slice
            } else {
                Cut::None
            }
        })
        .collect();
    profile_features(&env, &cut).map(|f| order[f.nose])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turns_alternate_and_need_the_profile_to_come_back() {
        // Down from a peak at index 0: a dip at 3, a bump at 6, then the data ends rising, so the
        // dip at 9 is never confirmed.
        let r = [10.0, 8.0, 6.0, 5.0, 6.5, 7.5, 8.0, 7.0, 6.0, 4.0, 4.5];
        let t = turns(&r, 0, 1, 1.0, 0.0);
        assert_eq!(t.iter().map(|t| (t.s, t.max)).collect::<Vec<_>>(), vec![(3, false), (6, true)]);
        assert!((t[0].prominence - 1.5).abs() < 1e-12);
        // A wiggle below the prominence is not a turn; NaN slices are stepped over.
        let r = [10.0, 9.0, 9.4, f64::NAN, 8.0, 7.0, 9.5];
        let t = turns(&r, 0, 1, 1.0, 0.0);
        assert_eq!(t.iter().map(|t| (t.s, t.max)).collect::<Vec<_>>(), vec![(5, false)]);
        // A dip of 1.5 mm right below the start is on the nose when the first turn must lie 3 mm
        // deep: the first minimum is the later, deeper one.
        let r = [10.0, 8.5, 10.0, 9.0, 6.0, 5.0, 8.0];
        let t = turns(&r, 0, 1, 1.0, 3.0);
        assert_eq!(t.iter().map(|t| (t.s, t.max)).collect::<Vec<_>>(), vec![(5, false)]);
        // Walking the other way.
        let r = [5.0, 7.0, 6.0, 9.0];
        let t = turns(&r, 3, -1, 0.5, 0.0);
        assert_eq!(t.iter().map(|t| (t.s, t.max)).collect::<Vec<_>>(), vec![(2, false), (1, true)]);
    }
}
