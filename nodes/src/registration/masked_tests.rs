//! Registration of a post-operative surface to a prediction (thesis §8.1.1): Procrustes on
//! landmarks of unaltered regions, then ICP restricted to those regions by a chart mask.

use super::*;
use crate::rangescan::{heightfield_to_mesh, HeightFieldMeshParams};
use crate::{HeightField, Landmarks, TriMesh};
use nalgebra::{Matrix4, Rotation3, Vector3};

/// A synthetic face on a cylinder about the z axis: r = 80 mm plus a nose, two brow ridges
/// (which pin every rigid motion), and, when `chin_mm` ≠ 0, a chin bump (the operated region).
fn face(chin_mm: f64) -> TriMesh {
    let bump = |phi: f64, z: f64, p0: f64, z0: f64, s_phi: f64, s_z: f64, h: f64| {
        h * (-((phi - p0) / s_phi).powi(2) - ((z - z0) / s_z).powi(2)).exp()
    };
    let (n_phi, n_z) = (121, 91);
    let mut hf = HeightField {
        n_phi,
        n_z,
        phi0_rad: -60f64.to_radians(),
        dphi_rad: 1f64.to_radians(),
        z0_mm: -60.0,
        dz_mm: 1.5,
        axis_xy_mm: [0.0, 0.0],
        r_mm: vec![],
    };
    for s in 0..n_z {
        for a in 0..n_phi {
            let (phi, z) = (hf.phi(a), hf.z(s));
            hf.r_mm.push(
                80.0 + bump(phi, z, 0.0, 10.0, 0.12, 14.0, 15.0)
                    + bump(phi, z, -0.35, 35.0, 0.25, 6.0, 5.0)
                    + bump(phi, z, 0.45, 38.0, 0.2, 5.0, 4.0)
                    + bump(phi, z, 0.05, -45.0, 0.3, 10.0, chin_mm),
            );
        }
    }
    heightfield_to_mesh(&hf, &HeightFieldMeshParams::default()).unwrap()
}

fn motion(axis_angle: [f64; 3], t: [f64; 3]) -> Transform {
    let r = Rotation3::new(Vector3::from(axis_angle));
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(r.matrix());
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&Vector3::from(t));
    Transform::from_matrix(&m)
}

/// Largest vertex distance between two equally indexed point lists, over the `keep` ones.
fn max_dist(a: &[[f64; 3]], b: &[[f64; 3]], keep: &[bool]) -> f64 {
    a.iter()
        .zip(b)
        .zip(keep)
        .filter(|(_, &k)| k)
        .map(|((p, q), _)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
        .fold(0.0, f64::max)
}

/// Landmarks at vertices of the unaltered regions (nose tip, brows, forehead, cheeks) and at
/// the chin, which surgery moved.
fn landmarks(mesh: &TriMesh) -> Landmarks {
    let mut l = Landmarks::default();
    // Vertex index = a + n_phi·s on the 121 × 91 grid.
    for (name, a, s) in [
        ("pronasale", 60, 47),
        ("brow_r", 40, 63),
        ("brow_l", 86, 65),
        ("forehead", 60, 85),
        ("cheek_r", 20, 40),
        ("chin", 63, 10),
    ] {
        l.set(name, mesh.positions[a + 121 * s]);
    }
    l
}

#[test]
fn procrustes_then_masked_icp_restore_a_known_rigid_motion() {
    let pred = face(0.0);
    let post_true = face(4.0); // the chin came out 4 mm more than predicted
    let scan_from_true = motion([0.10, -0.25, 0.15], [12.0, -30.0, 7.5]); // the post-op scanner's frame
    let post_scan = transform_mesh(&scan_from_true, &post_true).unwrap();
    let unaltered: Vec<String> = ["pronasale", "brow_r", "brow_l", "forehead", "cheek_r"].map(String::from).to_vec();

    // Step 1: Procrustes on the unaltered landmarks restores the motion to rounding.
    let fp = FitParams { method: FitMethod::Rigid, names: unaltered.clone(), ..Default::default() };
    let reg = register_landmarks(&landmarks(&post_scan), &landmarks(&pred), &fp).unwrap();
    let back = transform_points(&reg.target_from_source, &post_scan.positions);
    let all = vec![true; back.len()];
    let err_lm = max_dist(&back, &post_true.positions, &all);
    eprintln!("Procrustes: landmark RMS {:.2e} mm, max vertex error {err_lm:.2e} mm", reg.rms_mm);
    assert!(err_lm < 1e-9, "landmark step leaves {err_lm} mm");
    // With the moved chin landmark included, the fit is biased.
    let with_chin = FitParams { names: vec![], ..fp.clone() };
    let biased = register_landmarks(&landmarks(&post_scan), &landmarks(&pred), &with_chin).unwrap();
    assert!(
        max_dist(&transform_points(&biased.target_from_source, &post_scan.positions), &post_true.positions, &all) > 0.1
    );

    // Step 2: masked ICP from a perturbed start (1.1°, 1.7 mm off) recovers it again.
    let mask = ChartMask {
        keep: vec![ChartBox { phi_deg: (-60.0, 60.0), z_mm: (-10.0, 80.0) }],
        drop: vec![ChartBox { phi_deg: (-20.0, 20.0), z_mm: (-60.0, -25.0) }],
    };
    let keep = mask.vertices(&post_scan, [0.0, 0.0]).unwrap(); // the scan's own chart
    let start = Transform::from_matrix(
        &(motion([0.012, -0.015, 0.01], [1.0, -1.2, 0.6]).to_matrix() * reg.target_from_source.to_matrix()),
    );
    let ip = IcpParams { outlier_distance_mm: 8.0, max_iterations: 100, ..Default::default() };
    let icp = icp_point_to_plane(&post_scan, &pred, &start, Some(&keep), &ip).unwrap();
    let back = transform_points(&icp.target_from_source, &post_scan.positions);
    let err_icp = max_dist(&back, &post_true.positions, &all);
    eprintln!(
        "masked ICP: {} iterations, converged {}, RMS {:.2e} mm, max vertex error {err_icp:.2e} mm",
        icp.iterations, icp.converged, icp.rms_mm
    );
    assert!(icp.converged);
    assert!(err_icp < 1e-3, "masked ICP leaves {err_icp} mm");
    // Unmasked, the 4 mm chin pulls the fit away.
    let free = icp_point_to_plane(&post_scan, &pred, &start, None, &ip).unwrap();
    let err_free =
        max_dist(&transform_points(&free.target_from_source, &post_scan.positions), &post_true.positions, &all);
    eprintln!("unmasked ICP: max vertex error {err_free:.2e} mm");
    assert!(err_free > 10.0 * err_icp.max(1e-4), "unmasked {err_free} vs masked {err_icp}");
}

#[test]
fn a_landmark_missing_on_one_side_is_named() {
    let pred = face(0.0);
    let mut post = landmarks(&pred);
    post.points.retain(|l| l.name != "brow_l");
    let fp = FitParams {
        names: ["pronasale", "brow_r", "brow_l", "forehead"].map(String::from).to_vec(),
        ..Default::default()
    };
    let e = register_landmarks(&post, &landmarks(&pred), &fp).unwrap_err().to_string();
    assert!(e.contains("source landmarks") && e.contains("'brow_l' missing"), "{e}");
}
