use super::align::align_volume;
use super::pose::{estimate_pose, HeadPose, HeadPoseParams};
use crate::phantom::{head_phantom, PhantomParams};
use crate::{Volume, VoxelData};

fn phantom() -> Volume {
    let pp = PhantomParams { dims: [120, 170, 240], spacing_mm: [1.5; 3], ..Default::default() };
    head_phantom(&pp).unwrap().ct
}

/// `vol` with its head turned nose-up by `deg` about `centre`.
fn pitched(vol: &Volume, deg: f64, centre: [f64; 3]) -> Volume {
    // Undoing a pitch of −deg turns the head nose-up by deg.
    let pose = HeadPose { pitch_deg: -deg, centre_mm: centre, points: vec![], rule: String::new(), estimated: false };
    align_volume(vol, &pose).unwrap().0
}

/// The phantom nodded and raised by a known angle: the estimate moves by that angle within 2°
/// (each of the two estimates stops within 0.5° of its fixed point, and nasion′ or pogonion′ may
/// move by a 1.5 mm voxel over the 100 mm facial line, 0.9°), whatever the phantom's own line is.
#[test]
fn a_pitched_phantom_is_estimated_at_its_pitch() {
    let ct = phantom();
    let p = HeadPoseParams::default();
    let own = estimate_pose(&ct, &p).unwrap();
    assert!(own.points.iter().any(|(n, _)| *n == "nasion"), "{own:?}");
    for deg in [-20.0, 12.0, 25.0] {
        let got = estimate_pose(&pitched(&ct, deg, own.centre_mm), &p).unwrap_or_else(|e| panic!("{deg}°: {e}"));
        let moved = got.pitch_deg - own.pitch_deg;
        assert!((moved - deg).abs() < 2.0, "turned nose-up by {deg}°, estimate moved by {moved:.2}° ({got:?})");
    }
}

/// A scan that starts below the forehead falls back on the E-line; on the phantom its estimate
/// stays within 10° of the facial line's (the fallback rests on population angles, not on this face).
#[test]
fn without_a_forehead_the_e_line_stands_in() {
    let ct = phantom();
    let p = HeadPoseParams::default();
    let own = estimate_pose(&ct, &p).unwrap();
    let nasion_z = own.points.iter().find(|(n, _)| *n == "nasion").unwrap().1[2];
    let top = ((nasion_z - 8.0 - ct.origin_mm[2]) / ct.spacing_mm[2]) as usize;
    let plane = ct.dims[0] * ct.dims[1];
    let data: Vec<f32> = (0..plane * top).map(|n| ct.data.get_f64(n) as f32).collect();
    let cut = Volume { dims: [ct.dims[0], ct.dims[1], top], data: VoxelData::F32(data), ..ct.clone() };
    let got = estimate_pose(&cut, &p).unwrap();
    assert!(got.rule.contains("E-line"), "{got:?}");
    assert!((got.pitch_deg - own.pitch_deg).abs() < 10.0, "{got:?} vs {own:?}");
}

/// The turned volume samples the input where the head's frame maps back into it: a field linear in
/// y and z is reproduced to rounding, and slices whose face would leave the scan are dropped.
#[test]
fn the_aligned_volume_is_the_input_turned_about_the_nose() {
    let dims = [4, 80, 60];
    let mut data = vec![];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for _ in 0..dims[0] {
                data.push((3.0 * j as f64 + 5.0 * k as f64) as f32);
            }
        }
    }
    let vol = Volume { dims, spacing_mm: [1.0, 2.0, 2.0], origin_mm: [0.0, -20.0, 0.0], data: VoxelData::F32(data) };
    let pose = HeadPose {
        pitch_deg: 15.0,
        centre_mm: [1.5, -10.0, 60.0],
        points: vec![],
        rule: String::new(),
        estimated: false,
    };
    let (out, fwd) = align_volume(&vol, &pose).unwrap();
    let back = fwd.inverse().unwrap();
    let f = |p: [f64; 3]| 3.0 * (p[1] + 20.0) / 2.0 + 5.0 * p[2] / 2.0;
    let mut inside = 0;
    for k in 0..out.dims[2] {
        for j in 0..out.dims[1] {
            let p = out.world_mm([1.0, j as f64, k as f64]);
            let q = back.apply(p);
            if vol.sample_mm(q).is_some() {
                inside += 1;
                assert!((out.at(1, j, k) - f(q)).abs() < 1e-2, "({j}, {k})");
            }
            // Within the face's band (5 mm before the nose to 100 mm behind) every sample is scanned.
            if p[1] >= -15.0 && p[1] <= 90.0 {
                assert!(q[2] >= -1e-9 && q[2] <= 118.0 + 1e-9, "({j}, {k}) maps to z {}", q[2]);
            }
        }
    }
    assert!(inside > out.dims[1] * out.dims[2] / 2);
    // Undoing a nose-up pitch turns the face down: the scanner's vertical leans forward (−y) by it.
    let (a, b) = (fwd.apply([0.0, 0.0, 0.0]), fwd.apply([0.0, 0.0, 10.0]));
    let tilt = (a[1] - b[1]).atan2(b[2] - a[2]).to_degrees();
    assert!((tilt - 15.0).abs() < 1e-9, "{tilt}");
}

/// The pose picture: the phantom's silhouette drawn with its three profile points (red) and the
/// facial line (blue), as a PNG that decodes.
#[test]
fn the_pose_picture_shows_the_silhouette_the_points_and_the_line() {
    let ct = phantom();
    let p = HeadPoseParams::default();
    let pose = estimate_pose(&ct, &p).unwrap();
    let path = std::env::temp_dir().join(format!("faceflow_pose_picture_{}.png", std::process::id()));
    super::write_pose_png(&super::silhouette(&ct, &p).unwrap(), &pose, &path).unwrap();
    let img = image::open(&path).unwrap().to_rgb8();
    std::fs::remove_file(&path).unwrap();
    let count = |c: [u8; 3]| img.pixels().filter(|px| px.0 == c).count();
    assert!(count([220, 30, 30]) >= 3 * 81 - 20, "three 9 × 9 point marks");
    assert!(count([30, 90, 220]) > 100, "the facial line");
    assert!(count([170, 170, 170]) > 1000, "the silhouette");
}
