//! Clinical quirks put into a CT, for tests: the objects and artefacts real head CTs carry that
//! the shared data lack — a head holder the head rests in, the couch under it, metal fillings
//! with their streaks. (The DICOM-level quirks are [`super::dicom_kit`]; a short field of view is
//! [`super::resample`] with a z range.)

use crate::types::{Volume, VoxelData};

/// The HU of a body voxel: the body starts at −300 HU.
const BODY_HU: f64 = -300.0;

/// Angle bins of a slice's outline.
const N_BINS: usize = 360;

/// `vol` with a dense cradle (`hu`, e.g. 500: carbon fibre and resin read above bone's 300 HU)
/// `thickness_mm` thick pressed on the back of the head in every slice: over the angles within
/// `half_angle_deg` of posterior (+y) about the slice's body centroid, from the body's outline
/// outward, so it touches the scalp everywhere it covers (no gap an opening could use). Returns
/// the volume and the cradle's voxel count.
pub fn add_head_holder(vol: &Volume, thickness_mm: f64, half_angle_deg: f64, hu: f64) -> (Volume, usize) {
    let [nx, ny, nz] = vol.dims;
    let mut out: Vec<f32> = (0..vol.n_voxels()).map(|i| vol.data.get_f64(i) as f32).collect();
    let mut n = 0;
    for k in 0..nz {
        let Some((c, outline)) = slice_outline(vol, k) else { continue };
        for j in 0..ny {
            for i in 0..nx {
                let idx = vol.index(i, j, k);
                if out[idx] as f64 >= BODY_HU {
                    continue;
                }
                let (dx, dy) = (vol.spacing_mm[0] * i as f64 - c[0], vol.spacing_mm[1] * j as f64 - c[1]);
                // Angle from posterior (+y), either way.
                let from_back = dx.atan2(dy).to_degrees().abs();
                let r = dx.hypot(dy);
                let r_out = outline[bin_of(dy.atan2(dx))];
                if from_back <= half_angle_deg && r > r_out && r <= r_out + thickness_mm {
                    out[idx] = hu as f32;
                    n += 1;
                }
            }
        }
    }
    (Volume { data: VoxelData::F32(out), ..vol.clone() }, n)
}

/// `vol` with a couch: a slab `thickness_mm` thick across the whole field, `gap_mm` behind the
/// most posterior tissue (holder included), at `hu`. Returns the volume and the slab's voxels.
pub fn add_couch(vol: &Volume, gap_mm: f64, thickness_mm: f64, hu: f64) -> (Volume, usize) {
    let [nx, ny, nz] = vol.dims;
    let back =
        (0..vol.n_voxels()).filter(|&i| vol.data.get_f64(i) >= BODY_HU).map(|i| (i / nx) % ny).max().unwrap_or(0);
    let y0 = back as f64 * vol.spacing_mm[1] + gap_mm;
    let mut out: Vec<f32> = (0..vol.n_voxels()).map(|i| vol.data.get_f64(i) as f32).collect();
    let mut n = 0;
    for j in 0..ny {
        let y = j as f64 * vol.spacing_mm[1];
        if y < y0 || y > y0 + thickness_mm {
            continue;
        }
        for k in 0..nz {
            for i in 0..nx {
                out[vol.index(i, j, k)] = hu as f32;
                n += 1;
            }
        }
    }
    (Volume { data: VoxelData::F32(out), ..vol.clone() }, n)
}

/// `vol` with metal fillings: a ball of `radius_mm` at 3000 HU at each of `centres_mm`, and in
/// the slices within 3 radii of it the streaks a filling throws, HU += `streak_hu` · cos(8θ) ·
/// exp(−d / 40 mm) at in-plane distance d and angle θ about it (bright and dark bands reaching
/// the lips and the skin).
pub fn add_metal(vol: &Volume, centres_mm: &[[f64; 3]], radius_mm: f64, streak_hu: f64) -> Volume {
    let [nx, ny, nz] = vol.dims;
    let mut out: Vec<f32> = (0..vol.n_voxels()).map(|i| vol.data.get_f64(i) as f32).collect();
    for &c in centres_mm {
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let p = vol.world_mm([i as f64, j as f64, k as f64]);
                    let (dx, dy, dz) = (p[0] - c[0], p[1] - c[1], p[2] - c[2]);
                    if dz.abs() > 3.0 * radius_mm {
                        continue;
                    }
                    let idx = vol.index(i, j, k);
                    let d = dx.hypot(dy);
                    if d.hypot(dz) <= radius_mm {
                        out[idx] = 3000.0;
                    } else if d > radius_mm {
                        let theta = dy.atan2(dx);
                        out[idx] += (streak_hu * (8.0 * theta).cos() * (-d / 40.0).exp()) as f32;
                    }
                }
            }
        }
    }
    Volume { data: VoxelData::F32(out), ..vol.clone() }
}

/// The angle bin of `theta` (radians).
fn bin_of(theta: f64) -> usize {
    (((theta / std::f64::consts::TAU).rem_euclid(1.0)) * N_BINS as f64) as usize % N_BINS
}

/// Slice `k`'s body centroid (mm from the grid's corner) and its outline radius per angle bin
/// (the farthest body voxel in that direction); `None` for a slice without body.
fn slice_outline(vol: &Volume, k: usize) -> Option<([f64; 2], Vec<f64>)> {
    let [nx, ny, _] = vol.dims;
    let sp = vol.spacing_mm;
    let body: Vec<(f64, f64)> = (0..ny)
        .flat_map(|j| (0..nx).map(move |i| (i, j)))
        .filter(|&(i, j)| vol.at(i, j, k) >= BODY_HU)
        .map(|(i, j)| (sp[0] * i as f64, sp[1] * j as f64))
        .collect();
    if body.len() < 10 {
        return None;
    }
    let c = [
        body.iter().map(|p| p.0).sum::<f64>() / body.len() as f64,
        body.iter().map(|p| p.1).sum::<f64>() / body.len() as f64,
    ];
    let mut far = vec![0.0f64; N_BINS];
    for &(x, y) in &body {
        let b = bin_of((y - c[1]).atan2(x - c[0]));
        far[b] = far[b].max((x - c[0]).hypot(y - c[1]));
    }
    // A bin can hold only interior voxels (a 30 mm outline has one boundary voxel per 2°): the
    // outline is the farthest within 3° either side.
    let outline = (0..N_BINS).map(|b| (0..7).map(|d| far[(b + N_BINS + d - 3) % N_BINS]).fold(0.0, f64::max)).collect();
    Some((c, outline))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A soft-tissue cylinder of radius 30 mm (1 mm voxels) in air.
    fn head() -> Volume {
        let dims = [100, 100, 10];
        let data = (0..dims[0] * dims[1] * dims[2])
            .map(|n| {
                let (i, j) = ((n % 100) as f64, ((n / 100) % 100) as f64);
                if (i - 50.0).hypot(j - 45.0) <= 30.0 {
                    40.0
                } else {
                    -1000.0
                }
            })
            .collect();
        Volume { dims, spacing_mm: [1.0; 3], origin_mm: [0.0; 3], data: VoxelData::F32(data) }
    }

    #[test]
    fn the_holder_hugs_the_back_of_the_head_and_the_couch_lies_apart() {
        let v = head();
        let (h, n) = add_head_holder(&v, 5.0, 90.0, 500.0);
        // A half ring 5 mm thick outside r = 30: π (35² − 30²) / 2 ≈ 510 mm² per slice.
        let per_slice = n as f64 / 10.0;
        assert!((per_slice - 510.0).abs() < 40.0, "{per_slice}");
        // It touches the head right behind it (y = 45 + 31) and leaves the front bare.
        assert_eq!(h.at(50, 76, 2), 500.0);
        assert_eq!(h.at(50, 13, 2), -1000.0);
        let (c, m) = add_couch(&h, 10.0, 8.0, 200.0);
        assert!(m > 0);
        let back = (0..100).rev().find(|&j| h.at(50, j, 2) >= BODY_HU).unwrap();
        assert_eq!(c.at(50, back + 5, 2), -1000.0, "the gap");
        assert_eq!(c.at(50, back + 12, 2), 200.0, "the couch");
    }

    #[test]
    fn metal_is_a_dense_ball_with_streaks_that_fade() {
        let v = head();
        let m = add_metal(&v, &[[50.0, 45.0, 2.0]], 2.0, 500.0);
        assert_eq!(m.at(50, 45, 2), 3000.0);
        // Along θ = 0 (+x) the streak is bright, along θ = π/8 dark, weaker with distance.
        let bright = |d: usize| m.at(50 + d, 45, 2) - v.at(50 + d, 45, 2);
        assert!(bright(10) > 0.0 && bright(10) > bright(25), "{} {}", bright(10), bright(25));
        assert!((bright(10) - 500.0 * (-10.0f64 / 40.0).exp()).abs() < 1e-3);
        assert_eq!(m.at(50 + 10, 45, 9), v.at(60, 45, 9), "no streak 7 mm (over 3 radii) away");
    }
}
