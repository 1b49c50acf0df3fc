use super::test_obj::fran_face;
use super::*;
use crate::{TriMesh, Volume, VoxelData};
use nalgebra::{Matrix4, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rigid(axis_angle: [f64; 3], t: [f64; 3]) -> Transform {
    let r = Rotation3::new(Vector3::from(axis_angle));
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(r.matrix());
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&Vector3::from(t));
    Transform::from_matrix(&m)
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    // Box–Muller.
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

fn rms_between(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let s: f64 = a.iter().zip(b).map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>()).sum();
    (s / a.len() as f64).sqrt()
}

/// First-order prediction of the vertex RMS error of a rigid fit: parameters (ω, t) have
/// covariance σ²(Σ JᵢᵀJᵢ)⁻¹ with Jᵢ = [−[aᵢ]×, I] at the centred landmarks; a vertex's squared
/// error is tr(Jₓ Cov Jₓᵀ).
fn predicted_rigid_rms(landmarks: &[[f64; 3]], vertices: &[[f64; 3]], sigma: f64) -> f64 {
    let n = landmarks.len() as f64;
    let c = landmarks.iter().fold([0.0; 3], |s, p| [s[0] + p[0] / n, s[1] + p[1] / n, s[2] + p[2] / n]);
    let jac = |p: &[f64; 3]| {
        let a = Vector3::new(p[0] - c[0], p[1] - c[1], p[2] - c[2]);
        let mut j = nalgebra::Matrix3x6::<f64>::zeros();
        j.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-a.cross_matrix()));
        j.fixed_view_mut::<3, 3>(0, 3).copy_from(&nalgebra::Matrix3::identity());
        j
    };
    let info = landmarks.iter().fold(nalgebra::Matrix6::zeros(), |s, p| s + jac(p).transpose() * jac(p));
    let cov = info.try_inverse().unwrap() * sigma * sigma;
    let ms = vertices.iter().map(|x| (jac(x) * cov * jac(x).transpose()).trace()).sum::<f64>() / vertices.len() as f64;
    ms.sqrt()
}

/// Rigid motion of the real face with Gaussian landmark noise of 0.5 mm RMS length
/// (σ = 0.5/√3 mm per coordinate) on N = 250 random vertices. The first-order predicted vertex
/// RMS (see `predicted_rigid_rms`, ≈ √(5σ²/N) for well-spread landmarks) is asserted below
/// 0.05 mm; the error is a 6-dof Gaussian quantity, so exceeding twice its RMS is a ~10⁻³ event.
/// Five seeds.
#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_procrustes_recovers_a_rigid_motion_of_the_face_under_landmark_noise() {
    let face = fran_face();
    let truth = rigid([0.3, -0.2, 0.5], [40.0, -25.0, 12.0]);
    let moved = transform_points(&truth, &face.positions);
    let sigma = 0.5 / 3f64.sqrt();
    for seed in 0..5u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = 250;
        let ids: Vec<usize> = (0..n).map(|_| rng.random_range(0..face.n_vertices())).collect();
        let src: Vec<[f64; 3]> = ids.iter().map(|&i| face.positions[i]).collect();
        let tgt: Vec<[f64; 3]> = ids.iter().map(|&i| moved[i].map(|c| c + sigma * gauss(&mut rng))).collect();
        let reg = fit_rigid(&src, &tgt, false, 1e-3).unwrap();
        let fitted = transform_points(&reg.target_from_source, &face.positions);
        let rms = rms_between(&fitted, &moved);
        let predicted = predicted_rigid_rms(&src, &face.positions, sigma);
        eprintln!(
            "seed {seed}: vertex RMS {rms:.4} mm (predicted {predicted:.4}), landmark residual RMS {:.3} mm",
            reg.rms_mm
        );
        assert!(predicted < 0.05, "predicted {predicted}");
        assert!(rms < 0.1, "seed {seed}: RMS {rms} mm");
        assert!(!reg.reflection_corrected);
        assert_eq!(reg.residuals_mm.len(), n);
        let det = reg.target_from_source.to_matrix().fixed_view::<3, 3>(0, 0).determinant();
        assert!((det - 1.0).abs() < 1e-12);
    }
}

#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_affine_fit_recovers_a_known_affine_exactly() {
    let face = fran_face();
    let truth = Transform {
        matrix: [[1.1, 0.05, -0.02, 12.0], [-0.03, 0.92, 0.1, -7.5], [0.04, -0.06, 1.05, 30.0], [0.0, 0.0, 0.0, 1.0]],
        label: None,
    };
    let ids = [0usize, 100, 333, 500, 777, 900, 1200, 1500, 1800, 2000, 2100, 2204];
    let src: Vec<[f64; 3]> = ids.iter().map(|&i| face.positions[i]).collect();
    let tgt = transform_points(&truth, &src);
    let reg = fit_affine(&src, &tgt, 1e-3).unwrap();
    for r in 0..4 {
        for c in 0..4 {
            let d = (reg.target_from_source.matrix[r][c] - truth.matrix[r][c]).abs();
            assert!(d < 1e-9, "entry ({r},{c}) off by {d}");
        }
    }
    assert!(reg.max_residual_mm < 1e-9);
    assert!(reg.warnings.is_empty(), "{:?}", reg.warnings);
}

#[test]
fn a_mirrored_landmark_set_gives_a_proper_rotation() {
    let src = vec![[0.0, 0.0, 0.0], [50.0, 0.0, 0.0], [0.0, 40.0, 0.0], [0.0, 0.0, 30.0], [20.0, 10.0, 5.0]];
    let truth = rigid([0.1, 0.2, 0.3], [1.0, 2.0, 3.0]);
    let tgt: Vec<[f64; 3]> = src.iter().map(|p| truth.apply([-p[0], p[1], p[2]])).collect();
    let reg = fit_rigid(&src, &tgt, false, 1e-3).unwrap();
    let m = reg.target_from_source.to_matrix();
    let r = m.fixed_view::<3, 3>(0, 0);
    assert!((r.determinant() - 1.0).abs() < 1e-12);
    assert!((r.transpose() * r - nalgebra::Matrix3::identity()).norm() < 1e-12);
    assert!(reg.reflection_corrected);
    assert!(!reg.warnings.is_empty());
}

#[test]
fn similarity_fit_recovers_a_uniform_scale() {
    let src = vec![[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 20.0, 0.0], [0.0, 0.0, 5.0]];
    let truth = rigid([0.0, 0.4, 0.0], [5.0, 0.0, 0.0]);
    let tgt: Vec<[f64; 3]> = src.iter().map(|p| truth.apply(p.map(|c| 1.25 * c))).collect();
    let reg = fit_rigid(&src, &tgt, true, 1e-3).unwrap();
    assert!((reg.scale - 1.25).abs() < 1e-12);
    assert!(reg.max_residual_mm < 1e-10);
}

#[test]
fn degenerate_landmarks_give_clear_errors() {
    let line: Vec<[f64; 3]> = (0..6).map(|i| [i as f64, 2.0 * i as f64, 0.5 * i as f64]).collect();
    let plane: Vec<[f64; 3]> = (0..8).map(|i| [(i % 3) as f64 * 10.0, (i / 3) as f64 * 7.0, 1.0]).collect();
    let e = fit_rigid(&line[..2], &line[..2], false, 1e-3).unwrap_err().to_string();
    assert!(e.contains("at least 3"), "{e}");
    let e = fit_rigid(&line, &line, false, 1e-3).unwrap_err().to_string();
    assert!(e.contains("collinear"), "{e}");
    let e = fit_affine(&plane[..3], &plane[..3], 1e-3).unwrap_err().to_string();
    assert!(e.contains("at least 4"), "{e}");
    let e = fit_affine(&plane, &plane, 1e-3).unwrap_err().to_string();
    assert!(e.contains("coplanar"), "{e}");
    let e = fit_affine(&line, &line, 1e-3).unwrap_err().to_string();
    assert!(e.contains("collinear"), "{e}");
    // Coplanar is fine for a rigid fit.
    assert!(fit_rigid(&plane, &plane, false, 1e-3).unwrap().rms_mm < 1e-12);
    let e = fit_rigid(&plane, &plane[..4], false, 1e-3).unwrap_err().to_string();
    assert!(e.contains("corresponding pairs"), "{e}");
    let bad = FitParams { min_spread_ratio: 0.0, ..Default::default() };
    assert!(bad.validate().is_err());
}

#[test]
fn register_landmarks_pairs_by_name_and_reports_residuals() {
    let mut a = Landmarks::default();
    let mut b = Landmarks::default();
    let truth = rigid([0.0, 0.0, 0.2], [3.0, 0.0, 0.0]);
    for (i, p) in [[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]].iter().enumerate() {
        a.set(&format!("l{i}"), *p);
        b.set(&format!("l{}", 3 - i), truth.apply([0.0, 0.0, 0.0]));
    }
    for (i, p) in [[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]].iter().enumerate() {
        b.set(&format!("l{i}"), truth.apply(*p));
    }
    let reg = register_landmarks(&a, &b, &FitParams::default()).unwrap();
    assert!(reg.rms_mm < 1e-12);
    let table = reg.residual_table(&a.names().iter().map(|s| s.to_string()).collect::<Vec<_>>());
    assert_eq!(table.rows.len(), 4);
}

#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_icp_recovers_a_small_rigid_perturbation_of_the_face() {
    let face = fran_face();
    let perturb = rigid([0.012, -0.008, 0.015], [1.0, -0.8, 0.6]);
    let moved = transform_mesh(&perturb, &face).unwrap();
    let res = icp_point_to_plane(&moved, &face, &Transform::identity(), None, &IcpParams::default()).unwrap();
    let back = transform_points(&res.target_from_source, &moved.positions);
    let rms = rms_between(&back, &face.positions);
    eprintln!(
        "ICP: {} iterations, converged {}, vertex RMS {rms:.2e} mm, history {:?}",
        res.iterations, res.converged, res.rms_history_mm
    );
    assert!(res.converged);
    assert!(rms < 1e-3, "RMS {rms} mm");
    // A mask restricting ICP to the left half still recovers the motion.
    let xs: Vec<f64> = face.positions.iter().map(|p| p[0]).collect();
    let mid = xs.iter().sum::<f64>() / xs.len() as f64;
    let mask: Vec<bool> = moved.positions.iter().map(|p| p[0] < mid).collect();
    let res = icp_point_to_plane(&moved, &face, &Transform::identity(), Some(&mask), &IcpParams::default()).unwrap();
    let back = transform_points(&res.target_from_source, &moved.positions);
    assert!(rms_between(&back, &face.positions) < 1e-3);
    assert!(res.residuals_mm.iter().zip(&mask).all(|(r, m)| *m || r.is_nan()));
}

#[test]
fn point_grid_matches_brute_force_nearest() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let pts: Vec<[f64; 3]> = (0..500)
        .map(|_| [rng.random::<f64>() * 100.0, rng.random::<f64>() * 30.0, rng.random::<f64>() * 5.0])
        .collect();
    let grid = PointGrid::new(&pts);
    for _ in 0..300 {
        let q =
            [rng.random::<f64>() * 140.0 - 20.0, rng.random::<f64>() * 50.0 - 10.0, rng.random::<f64>() * 20.0 - 7.0];
        let (bi, bd) = pts
            .iter()
            .enumerate()
            .map(|(i, p)| (i, (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        let (gi, gd) = grid.nearest(q, f64::INFINITY).unwrap();
        assert!(gi == bi || (gd - bd).abs() < 1e-12);
        assert_eq!(grid.nearest(q, bd * 0.999), None);
    }
}

#[test]
fn transform_mesh_keeps_normals_perpendicular_under_shear_and_flips_winding_on_reflection() {
    let mut mesh = TriMesh::new(vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], vec![[0, 1, 2]]);
    mesh.normals = Some(mesh.compute_normals());
    let shear = Transform {
        matrix: [[1.0, 0.7, 0.2, 0.0], [0.0, 1.0, 0.5, 0.0], [0.3, 0.0, 2.0, 0.0], [0.0, 0.0, 0.0, 1.0]],
        label: None,
    };
    let out = transform_mesh(&shear, &mesh).unwrap();
    let n = out.normals.as_ref().unwrap()[0];
    let expect = out.compute_normals()[0];
    assert!((0..3).all(|k| (n[k] - expect[k]).abs() < 1e-12), "{n:?} vs {expect:?}");
    let mirror = Transform {
        matrix: [[-1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]],
        label: None,
    };
    let out = transform_mesh(&mirror, &mesh).unwrap();
    let n = out.normals.as_ref().unwrap()[0];
    assert!((n[2] - out.compute_normals()[0][2]).abs() < 1e-12);
}

#[test]
fn warp_volume_samples_a_linear_field_exactly_and_fills_outside() {
    let dims = [20, 18, 16];
    let spacing = [1.5, 2.0, 2.5];
    let origin = [-10.0, 5.0, 0.0];
    let f = |p: [f64; 3]| 3.0 * p[0] - 2.0 * p[1] + 0.5 * p[2] + 7.0;
    let mut data = vec![0f32; dims.iter().product()];
    let mut src = Volume { dims, spacing_mm: spacing, origin_mm: origin, data: VoxelData::F32(vec![]) };
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                data[src.index(i, j, k)] = f(src.world_mm([i as f64, j as f64, k as f64])) as f32;
            }
        }
    }
    src.data = VoxelData::F32(data);
    let m = Transform {
        matrix: [[1.05, 0.03, 0.0, 2.0], [0.0, 0.97, 0.02, -1.0], [0.01, 0.0, 1.02, 1.5], [0.0, 0.0, 0.0, 1.0]],
        label: None,
    };
    let out = warp_volume(&src, &m, ([24, 20, 18], [1.4, 1.9, 2.4], [-12.0, 4.0, -1.0]), -1000.0).unwrap();
    let inv = m.inverse().unwrap();
    let (mut inside, mut outside) = (0, 0);
    for k in 0..18 {
        for j in 0..20 {
            for i in 0..24 {
                let x = out.world_mm([i as f64, j as f64, k as f64]);
                let v = out.at(i, j, k);
                match src.sample_mm(inv.apply(x)) {
                    Some(_) => {
                        inside += 1;
                        let e = f(inv.apply(x));
                        assert!((v - e).abs() < 1e-3 * e.abs().max(1.0), "{v} vs {e}");
                    }
                    None => {
                        outside += 1;
                        assert_eq!(v, -1000.0);
                    }
                }
            }
        }
    }
    assert!(inside > 1000 && outside > 100);
    assert!(warp_volume(&src, &Transform { matrix: [[0.0; 4]; 4], label: None }, (dims, spacing, origin), 0.0).is_err());
}

/// The headsq CT (64 × 64 × 93, 3.2 × 3.2 × 1.5 mm, ≈ HU) from its raw slices of the shared
/// data; panics naming the missing path.
fn headsq() -> Volume {
    let dir = crate::shared_data::path("headsq/raw");
    let mut data = Vec::with_capacity(64 * 64 * 93);
    for s in 1..=93 {
        let p = dir.join(format!("quarter.{s}"));
        let bytes = std::fs::read(&p).unwrap_or_else(|e| panic!("needs ../shared/data: {}: {e}", p.display()));
        data.extend(bytes.chunks_exact(2).map(|b| i16::from_le_bytes([b[0], b[1]]) - 1024));
    }
    Volume { dims: [64, 64, 93], spacing_mm: [3.2, 3.2, 1.5], origin_mm: [0.0; 3], data: VoxelData::I16(data) }
}

#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_warping_real_ct_by_a_whole_voxel_shift_reproduces_the_shifted_samples() {
    let ct = headsq();
    let shift = Transform::translation([2.0 * 3.2, -3.2, 3.0 * 1.5]);
    let out = warp_volume(&ct, &shift, (ct.dims, ct.spacing_mm, ct.origin_mm), -1024.0).unwrap();
    assert!(matches!(out.data, VoxelData::I16(_)));
    let mut checked = 0;
    for k in 4..92 {
        for j in 0..62 {
            for i in 3..64 {
                assert_eq!(out.at(i, j, k), ct.at(i - 2, j + 1, k - 3), "voxel ({i}, {j}, {k})");
                checked += 1;
            }
        }
    }
    assert_eq!(out.at(0, 10, 10), -1024.0);
    assert!(checked > 300_000);
    // Round trip through an affine and its inverse blurs no more than the worst case of
    // trilinear interpolation, a half-voxel shift along every axis and back.
    let grid = (ct.dims, ct.spacing_mm, ct.origin_mm);
    let round_trip_mad = |m: &Transform| {
        let fwd = warp_volume(&ct, m, grid, -1024.0).unwrap();
        let back = warp_volume(&fwd, &m.inverse().unwrap(), grid, -1024.0).unwrap();
        let (mut sum, mut n) = (0.0, 0);
        for k in 10..83 {
            for j in 10..54 {
                for i in 10..54 {
                    sum += (back.at(i, j, k) - ct.at(i, j, k)).abs();
                    n += 1;
                }
            }
        }
        sum / n as f64
    };
    let m = Transform {
        matrix: [[1.04, 0.02, 0.0, 3.0], [-0.02, 0.98, 0.03, -2.0], [0.0, -0.01, 1.02, 1.0], [0.0, 0.0, 0.0, 1.0]],
        label: None,
    };
    let mad = round_trip_mad(&m);
    let worst = round_trip_mad(&Transform::translation([1.6, 1.6, 0.75]));
    eprintln!("headsq round trip: affine mean |ΔHU| = {mad:.1}, half-voxel shift {worst:.1}");
    assert!(mad <= worst, "{mad} > {worst}");
}

#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_icp_rejects_far_outliers() {
    let face = fran_face();
    let perturb = rigid([0.01, 0.0, -0.01], [0.5, 0.5, -0.5]);
    let mut moved = transform_mesh(&perturb, &face).unwrap();
    // 200 stray points 150–200 mm in front of the face, > 25 mm from any vertex (no triangles).
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let n0 = moved.n_vertices();
    for _ in 0..200 {
        let p = face.positions[rng.random_range(0..n0)];
        moved.positions.push([p[0], p[1], p[2] + 150.0 + 50.0 * rng.random::<f64>()]);
    }
    let res = icp_point_to_plane(&moved, &face, &Transform::identity(), None, &IcpParams::default()).unwrap();
    assert!(res.converged);
    assert_eq!(res.n_pairs, n0);
    let back = transform_points(&res.target_from_source, &moved.positions[..n0]);
    assert!(rms_between(&back, &face.positions) < 1e-3);
}
