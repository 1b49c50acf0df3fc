use super::*;
use crate::fem::plate::{assemble_plate_membrane, structured_square_mesh, PlateMembraneParams, SurfaceMesh};
use crate::rangescan::{heightfield_to_mesh, HeightFieldMeshParams};
use crate::segmentation::TissueTable;
use crate::{HeightField, TriMesh, Volume, VoxelData};

/// A cylinder patch: skin at radius `r_skin`, skull at `r_skull`, φ ∈ [−0.6, 0.6] (13 rays),
/// z ∈ [0, 60] mm (11 slices), axis at the origin.
fn patch(r_skin: f64, r_skull: f64) -> (TriMesh, TriMesh) {
    let hf = |r: f64| HeightField {
        n_phi: 13,
        n_z: 11,
        phi0_rad: -0.6,
        dphi_rad: 0.1,
        z0_mm: 0.0,
        dz_mm: 6.0,
        axis_xy_mm: [0.0, 0.0],
        r_mm: vec![r; 13 * 11],
    };
    let p = HeightFieldMeshParams::default();
    (heightfield_to_mesh(&hf(r_skin), &p).unwrap(), heightfield_to_mesh(&hf(r_skull), &p).unwrap())
}

/// `c(i)` along x on a 40 × 12 × 12 grid of 0.8 mm voxels.
fn layered(c: impl Fn(usize) -> f32) -> Volume {
    let dims = [40, 12, 12];
    let data = (0..dims[0] * dims[1] * dims[2]).map(|i| c(i % dims[0])).collect();
    Volume { dims, spacing_mm: [0.8; 3], origin_mm: [0.0; 3], data: VoxelData::F32(data) }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn a_layered_medium_gives_the_analytic_series_stiffness() {
    let (c1, c2) = (0.12f32 as f64, 0.04f32 as f64);
    let vol = layered(|i| if i < 20 { 0.12 } else { 0.04 });
    let h = 0.8;
    // Trilinear c is constant c1 up to voxel centre 19, linear to c2 at centre 20, then c2.
    let series = |xa: f64, xb: f64| (19.0 - xa) / c1 + (c2 / c1).ln() / (c2 - c1) + (xb - 20.0) / c2;
    let (xa, xb) = (3.3, 31.7);
    let axial = series_compliance(&vol, [xa * h, 5.0 * h, 5.0 * h], [xb * h, 5.0 * h, 5.0 * h], 0.5);
    let exact = h * series(xa, xb);
    let err_axial = rel(axial.compliance_mm3_per_n, exact);
    // An oblique spring crosses the same layers: the integral scales with its length.
    let (a, b) = ([xa * h, 2.2 * h, 1.4 * h], [xb * h, 9.1 * h, 8.3 * h]);
    let len = (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt();
    let oblique = series_compliance(&vol, a, b, 0.5);
    let err_oblique = rel(oblique.compliance_mm3_per_n, exact * len / ((xb - xa) * h));
    eprintln!("series stiffness rel. error: axial {err_axial:.2e}, oblique {err_oblique:.2e}");
    assert!(err_axial < 1e-6 && err_oblique < 1e-6, "{err_axial} {err_oblique}");
    assert!(rel(axial.soft_length_mm, (xb - xa) * h) < 1e-12);
    // Sharp slabs in the series formula differ only by the one-voxel trilinear transition.
    let sharp = h * ((19.5 - xa) / c1 + (xb - 19.5) / c2);
    assert!(rel(axial.compliance_mm3_per_n, sharp) < 0.02);
}

#[test]
fn bone_adds_no_compliance_air_is_skipped_and_an_all_bone_spring_is_rigid() {
    // Air (0) below voxel 5, soft 0.1 MPa on 5..20, bone (+∞) from 20.
    let vol = layered(|i| match i {
        0..=4 => 0.0,
        5..=19 => 0.1,
        _ => f32::INFINITY,
    });
    let (h, c) = (0.8, 0.1f32 as f64);
    let at = |x: f64| [x * h, 5.0 * h, 5.0 * h];
    let s = series_compliance(&vol, at(2.0), at(30.0), 0.5);
    // Class interfaces sit where the trilinear indicator is ½: voxel coordinates 4.5 and 19.5.
    assert!(rel(s.compliance_mm3_per_n, 15.0 * h / c) < 1e-9, "{s:?}");
    assert!(rel(s.skipped_length_mm, 2.5 * h) < 1e-9 && rel(s.rigid_length_mm, 10.5 * h) < 1e-9, "{s:?}");
    let in_bone = series_compliance(&vol, at(22.0), at(28.0), 0.5);
    assert_eq!((in_bone.compliance_mm3_per_n, in_bone.soft_length_mm), (0.0, 0.0));
    // Thesis §9.4: 1/c = 0 ⇒ c = ∞, applied as the rigid penalty stiffness.
    let tri = vec![[0, 1, 2]];
    let skin = TriMesh::new(vec![at(22.0), at(10.0), [22.0 * h, 7.0 * h, 5.0 * h]], tri.clone());
    let skull = TriMesh::new(vec![at(28.0), at(30.0), [28.0 * h, 7.0 * h, 5.0 * h]], tri);
    let p = SpringParams { strut_springs: false, ..Default::default() };
    let m = build_spring_mesh(&skin, &skull, &vol, &p).unwrap();
    assert_eq!(m.springs[0].stiffness_n_per_mm3, p.rigid_stiffness_n_per_mm3);
    assert!(rel(m.springs[1].stiffness_n_per_mm3, c / (9.5 * h)) < 1e-9);
}

#[test]
fn strut_count_is_the_sum_of_one_ring_sizes_and_no_bone_springs_are_zero() {
    let (skin, mut skull) = patch(60.0, 50.0);
    let rings = one_rings(skin.n_vertices(), &skin.triangles);
    let mut no_bone = vec![0.0; skull.n_vertices()];
    no_bone[40] = 1.0;
    skull.attributes.insert(NO_BONE_ATTRIBUTE.into(), no_bone);
    let m = build_spring_mesh_uniform(&skin, &skull, 0.1, &SpringParams::default()).unwrap();
    assert_eq!(m.counts(), (skin.n_vertices(), rings.iter().map(Vec::len).sum()));
    assert_eq!(rings[6 + 13 * 5].len(), 6, "interior vertex of the diagonal-split grid");
    for s in &m.springs {
        let expect = if s.skull == 40 { 0.0 } else { 0.1 / s.rest_length_mm };
        assert!((s.stiffness_n_per_mm3 - expect).abs() < 1e-15, "{s:?}");
        assert!(s.rest_length_mm >= 10.0 - 1e-12);
    }
}

#[test]
fn stiffness_volume_interpolates_table_5_5_between_class_centroids() {
    let table = TissueTable::thesis_default();
    let knots = stiffness_knots(&table, None, 1e-3).unwrap();
    // Thesis centroids (HU): air −821, muscle 222 (120), fat 266 (124), bone 1706, metal 3126.
    let hu: Vec<i16> = vec![-1000, 222, 244, 266, 600, 2000];
    let ct = Volume { dims: [6, 1, 1], spacing_mm: [1.0; 3], origin_mm: [0.0; 3], data: VoxelData::I16(hu) };
    let v = stiffness_volume_from_ct(&ct, &knots).unwrap();
    let VoxelData::F32(c) = v.data else { panic!("stiffness volume must be F32") };
    let expect = [0.0, 0.120, 0.122, 0.124, 0.124, f64::INFINITY];
    for (got, want) in c.iter().zip(expect) {
        assert!(*got as f64 == want || rel(*got as f64, want) < 1e-6, "{c:?}");
    }
}

fn flat_pair(skin_y: f64) -> (TriMesh, TriMesh) {
    let (uv, tris) = structured_square_mesh(2, 20.0);
    let at = |y: f64| uv.iter().map(|p| [p[0], y, p[1]]).collect::<Vec<_>>();
    (TriMesh::new(at(skin_y), tris.clone()), TriMesh::new(at(-50.0), tris))
}

#[test]
fn uniform_bone_translation_along_the_main_springs_gives_c_delta_per_vertex() {
    let (skin, skull) = flat_pair(-60.0);
    let p = SpringParams { strut_springs: false, ..Default::default() };
    let m = build_spring_mesh_uniform(&skin, &skull, 0.1, &p).unwrap();
    let c = 0.1 / 10.0;
    for delta in [[0.0, -1.5, 0.0], [0.0, 2.0, 0.0]] {
        let f = spring_forces(&m, &vec![[0.0; 3]; 9], &vec![delta; 9], 1.0).unwrap();
        for fi in &f {
            for k in 0..3 {
                assert!((fi[k] - c * delta[k]).abs() < 1e-14, "{fi:?} vs c·δ = {:?}", delta.map(|d| c * d));
            }
        }
    }
}

#[test]
fn the_load_vector_integrates_the_linearly_interpolated_traction() {
    let (uv, triangles) = structured_square_mesh(3, 12.0);
    let nt = triangles.len();
    let mesh =
        SurfaceMesh { nodes_uv: uv.clone(), triangles, alpha: vec![[1.0, 0.0, 1.0]; nt], beta: vec![[1.0; 3]; nt] };
    let params = PlateMembraneParams::default();
    let (_, dofs) = assemble_plate_membrane(&mesh, &params).unwrap();
    let l = load_interpolation(&mesh, &dofs, &params).unwrap();
    // A linear traction field f = (1 + u, 2 − v, u v) at the nodes.
    let f: Vec<[f64; 3]> = uv.iter().map(|p| [1.0 + p[0], 2.0 - p[1], p[0] * p[1]]).collect();
    let loads = surface_loads(&l, &f);
    // Value DOFs of N9* sum to one, so Σ_value F = ∫ Σ N3_i f_i = Σ_t A_t mean(f over t).
    for c in 0..3 {
        let total: f64 = (0..uv.len()).map(|v| loads[c][3 * v]).sum();
        let exact: f64 = mesh
            .triangles
            .iter()
            .map(|t| {
                let (a, b, d) = (uv[t[0] as usize], uv[t[1] as usize], uv[t[2] as usize]);
                let area = 0.5 * ((b[0] - a[0]) * (d[1] - a[1]) - (d[0] - a[0]) * (b[1] - a[1]));
                area * t.iter().map(|&i| f[i as usize][c]).sum::<f64>() / 3.0
            })
            .sum();
        assert!(rel(total, exact) < 1e-10, "component {c}: {total} vs {exact}");
    }
}

fn soft_patch_params() -> (AlphaBeta, BivariateParams) {
    let (skin, _) = patch(60.0, 50.0);
    (AlphaBeta::uniform(skin.n_triangles(), 1.0, 20.0), BivariateParams { tolerance: 1e-12, ..Default::default() })
}

#[test]
fn a_uniform_bone_translation_translates_the_whole_skin() {
    let (skin, skull) = patch(60.0, 50.0);
    let m = build_spring_mesh_uniform(&skin, &skull, 0.1, &SpringParams::default()).unwrap();
    let (ab, p) = soft_patch_params();
    let delta = [0.7, -1.2, 0.4];
    let s = solve_bivariate(&skin, &m, &vec![delta; skull.n_vertices()], &ab, &[], &p).unwrap();
    let err = s.displacement_mm.iter().flat_map(|u| (0..3).map(move |k| (u[k] - delta[k]).abs())).fold(0.0, f64::max);
    eprintln!("uniform translation: max error {err:.2e} mm, residuals {:?}", s.residual_history);
    assert!(err < 1e-8, "{err}");
    assert!(s.forces.max_traction_n_per_mm2 < 1e-9);
}

/// Skull vertices within one ray and one slice of (φ = 0, z = 30 mm) move `delta_mm` anteriorly.
fn local_move(skull: &TriMesh, delta_mm: f64) -> Vec<[f64; 3]> {
    let chart = skull.chart.as_ref().unwrap();
    chart
        .iter()
        .map(|[phi, z]| if phi.abs() < 0.15 && (z - 30.0).abs() < 7.0 { [0.0, -delta_mm, 0.0] } else { [0.0; 3] })
        .collect()
}

fn vertex_at(mesh: &TriMesh, phi: f64, z: f64) -> usize {
    let chart = mesh.chart.as_ref().unwrap();
    (0..chart.len()).find(|&i| (chart[i][0] - phi).abs() < 1e-9 && (chart[i][1] - z).abs() < 1e-9).unwrap()
}

#[test]
fn the_residual_history_decreases_monotonically_to_the_tolerance_on_a_curved_patch() {
    let (skin, skull) = patch(60.0, 50.0);
    let m = build_spring_mesh_uniform(&skin, &skull, 0.1, &SpringParams::default()).unwrap();
    let (ab, p) = soft_patch_params();
    let mut last = None;
    for tangent in [Tangent::Current, Tangent::Rest] {
        let p = BivariateParams { tangent, ..p.clone() };
        let s = solve_bivariate(&skin, &m, &local_move(&skull, 4.0), &ab, &[], &p).unwrap();
        eprintln!(
            "local 4 mm move, {tangent:?} tangent: {} iterations, residuals {:?}",
            s.iterations, s.residual_history
        );
        assert!(s.iterations >= 2, "the spring directions make the problem non-linear");
        assert!(s.residual_history.windows(2).all(|w| w[1] < w[0]), "{:?}", s.residual_history);
        assert!(*s.residual_history.last().unwrap() <= p.tolerance);
        // Both tangents converge to the same equilibrium.
        if let Some(prev) = last.replace(s.displacement_mm.clone()) {
            let d = s.displacement_mm.iter().zip(&prev).flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()));
            assert!(d.fold(0.0, f64::max) < 1e-9);
        }
    }
}

#[test]
fn a_local_bone_move_gives_a_smooth_bump_that_decays_away_from_the_region() {
    let (skin, skull) = patch(60.0, 50.0);
    let m = build_spring_mesh_uniform(&skin, &skull, 0.1, &SpringParams::default()).unwrap();
    let (ab, p) = soft_patch_params();
    let s = solve_bivariate(&skin, &m, &local_move(&skull, 3.0), &ab, &[], &p).unwrap();
    let forward = |phi: f64, z: f64| -s.displacement_mm[vertex_at(&skin, phi, z)][1];
    let centre = forward(0.0, 30.0) / 3.0;
    eprintln!("skin above the moved bone follows by {centre:.4}");
    assert!(centre > 0.0 && centre <= 1.0, "{centre}");
    let row: Vec<f64> = (1..=6).map(|k| forward(0.1 * k as f64, 30.0)).collect();
    let col: Vec<f64> = (0..=5).map(|k| forward(0.0, 30.0 + 6.0 * k as f64)).collect();
    eprintln!("bump along φ {row:?}, along z {col:?}");
    assert!(row.windows(2).all(|w| w[1] < w[0]) && col.windows(2).all(|w| w[1] < w[0]), "{row:?} {col:?}");
    assert!(row[5].abs() < 0.1 * forward(0.0, 30.0) && col[5].abs() < 0.1 * forward(0.0, 30.0));
}

#[test]
fn stiffer_springs_make_the_skin_follow_the_bone_more_closely() {
    let (skin, skull) = patch(60.0, 50.0);
    let (ab, p) = soft_patch_params();
    let bone = local_move(&skull, 3.0);
    let centre = vertex_at(&skin, 0.0, 30.0);
    let gaps: Vec<f64> = [0.02, 0.1, 0.5, 2.5]
        .iter()
        .map(|&c| {
            let m = build_spring_mesh_uniform(&skin, &skull, c, &SpringParams::default()).unwrap();
            let s = solve_bivariate(&skin, &m, &bone, &ab, &[], &p).unwrap();
            (s.displacement_mm[centre][1] + 3.0).abs()
        })
        .collect();
    eprintln!("|u − δ| at the centre for c = 0.02, 0.1, 0.5, 2.5 MPa: {gaps:?}");
    assert!(gaps.windows(2).all(|w| w[1] < w[0]), "{gaps:?}");
}

#[test]
fn main_springs_alone_cannot_hold_the_skin_and_say_so() {
    let (skin, skull) = patch(60.0, 50.0);
    let p = SpringParams { strut_springs: false, ..Default::default() };
    let m = build_spring_mesh_uniform(&skin, &skull, 0.1, &p).unwrap();
    let (ab, bp) = soft_patch_params();
    // Radial springs do not resist sliding along the cylinder axis, and neither does the plate.
    let e =
        solve_bivariate(&skin, &m, &vec![[0.0, 0.0, 2.0]; skull.n_vertices()], &ab, &[], &bp).unwrap_err().to_string();
    assert!(e.contains("singular") || e.contains("diverged") || e.contains("did not converge"), "{e}");
}

#[test]
fn a_too_small_iteration_limit_reports_the_residual_history() {
    let (skin, skull) = patch(60.0, 50.0);
    let m = build_spring_mesh_uniform(&skin, &skull, 0.1, &SpringParams::default()).unwrap();
    let (ab, mut p) = soft_patch_params();
    p.max_iterations = 1;
    let e = solve_bivariate(&skin, &m, &local_move(&skull, 4.0), &ab, &[], &p).unwrap_err().to_string();
    assert!(e.contains("did not converge in 1 iterations") && e.contains("[1.0,"), "{e}");
}

#[test]
fn alpha_and_beta_follow_the_masks_at_triangle_centroids() {
    let (skin, _) = patch(60.0, 50.0);
    let grid = HeightField {
        n_phi: 13,
        n_z: 11,
        phi0_rad: -0.6,
        dphi_rad: 0.1,
        z0_mm: 0.0,
        dz_mm: 6.0,
        axis_xy_mm: [0.0; 2],
        r_mm: vec![1.0; 143],
    };
    let left: Vec<bool> = (0..143).map(|i| grid.phi(i % 13) > 0.05).collect();
    let grey = vec![0.5; 143];
    let p = AlphaBetaMaskParams::default();
    let chart = skin.chart.as_ref().unwrap();
    let ab = alpha_beta_from_masks(chart, &skin.triangles, &grid, Some(&grey_of(&left)), Some(&grey), &p).unwrap();
    for (t, tri) in skin.triangles.iter().enumerate() {
        let phi = tri.iter().map(|&v| chart[v as usize][0]).sum::<f64>() / 3.0;
        let a = ((phi + 0.6) / 0.1).round();
        let inside = -0.6 + 0.1 * a > 0.05;
        assert_eq!(ab.alpha[t], if inside { p.alpha_in_mask } else { p.alpha });
        assert!((ab.beta[t] - 0.5 * (p.beta + p.beta_in_mask)).abs() < 1e-15);
    }
    assert!(alpha_beta_from_masks(chart, &skin.triangles, &grid, Some(&[2.0; 143]), None, &p).is_err());
}

#[test]
fn parameters_are_validated() {
    assert!(SpringParams { max_step_voxels: 0.7, ..Default::default() }.validate().is_err());
    assert!(SpringParams { rigid_stiffness_n_per_mm3: 0.0, ..Default::default() }.validate().is_err());
    assert!(BivariateParams { relaxation: 1.5, ..Default::default() }.validate().is_err());
    assert!(BivariateParams { tolerance: 0.0, ..Default::default() }.validate().is_err());
    assert!(AlphaBetaMaskParams { alpha: -1.0, ..Default::default() }.validate().is_err());
    assert!(SpringParams::default().validate().is_ok() && BivariateParams::default().validate().is_ok());
}

#[test]
fn load_steps_with_the_full_tangent_reach_the_one_shot_equilibrium_in_few_newton_steps() {
    // Thesis α, β; 10 mm of tissue, the centre bone moved 12 mm towards the skin, past the skin
    // end of its springs if the skin stayed put.
    let (skin, skull) = patch(60.0, 50.0);
    let m = build_spring_mesh_uniform(&skin, &skull, 0.1, &SpringParams::default()).unwrap();
    let ab = AlphaBeta::uniform(skin.n_triangles(), 0.01, 0.02);
    let bone = local_move(&skull, 12.0);
    let once =
        solve_bivariate(&skin, &m, &bone, &ab, &[], &BivariateParams { max_iterations: 60, ..Default::default() })
            .unwrap();
    let p = BivariateParams { tangent: Tangent::Full, load_steps: 6, ..Default::default() };
    let s = solve_bivariate(&skin, &m, &bone, &ab, &[], &p).unwrap();
    eprintln!(
        "at once, current tangent: {} iterations; 6 load steps, full tangent: {} iterations, residuals {:?}",
        once.iterations, s.iterations, s.residual_history
    );
    for step in 1..=6 {
        let h: Vec<f64> =
            s.residual_history.iter().zip(&s.history_step).filter(|(_, &k)| k == step).map(|(r, _)| *r).collect();
        assert!(h.windows(2).all(|w| w[1] < w[0]) && *h.last().unwrap() <= p.tolerance, "step {step}: {h:?}");
        // Quadratic convergence: the tolerance within a few Newton steps of each increment.
        assert!(h.len() <= 7, "step {step}: {h:?}");
    }
    assert!(s.iterations < once.iterations);
    let centre = vertex_at(&skin, 0.0, 30.0);
    let (fwd_once, fwd_steps) = (-once.displacement_mm[centre][1], -s.displacement_mm[centre][1]);
    let (turned_once, turned_steps) =
        (turned_over_springs(&m, &once.displacement_mm, &bone), turned_over_springs(&m, &s.displacement_mm, &bone));
    eprintln!(
        "centre skin forward: at once {fwd_once:.3} mm ({turned_once} springs turned over), in steps {fwd_steps:.3} mm ({turned_steps})"
    );
    // In steps the skin is pushed ahead of the bone: forward by the move less the compression of
    // its (now shorter) main spring.
    assert!(fwd_steps > 10.0 && fwd_steps < 12.0, "{fwd_steps}");
    // At once the iteration settles on the other equilibrium of eq. 6.1: the bone has passed
    // through the skin, whose turned-over springs hold it behind its rest position.
    assert!(fwd_once < 0.0 && turned_once > turned_steps, "{fwd_once} {turned_once}");
}

#[test]
fn the_linearised_model_superposes_exactly_and_matches_the_linearised_solve() {
    let (skin, skull) = patch(60.0, 50.0);
    let m = build_spring_mesh_uniform(&skin, &skull, 0.1, &SpringParams::default()).unwrap();
    let (ab, p) = soft_patch_params();
    let lin = LinearBivariate::new(&skin, &m, &ab, &[], &p).unwrap();
    let nv = skin.n_vertices();
    // Two traction fields (N/mm²): a smooth forward pull and an upward one on the left half.
    let t1: Vec<[f64; 3]> =
        skin.positions.iter().map(|x| [0.0, -1e-3 * (-(x[2] - 30.0).powi(2) / 200.0).exp(), 0.0]).collect();
    let t2: Vec<[f64; 3]> = skin.positions.iter().map(|x| [0.0, 0.0, if x[0] > 0.0 { 5e-4 } else { 0.0 }]).collect();
    let sum: Vec<[f64; 3]> = t1
        .iter()
        .zip(&t2)
        .map(|(a, b)| [0.6 * a[0] + 0.3 * b[0], 0.6 * a[1] + 0.3 * b[1], 0.6 * a[2] + 0.3 * b[2]])
        .collect();
    let (u1, u2, us) =
        (lin.response(&t1, &[]).unwrap(), lin.response(&t2, &[]).unwrap(), lin.response(&sum, &[]).unwrap());
    let scale = us.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    let err = (0..nv)
        .flat_map(|v| (0..3).map(move |c| (v, c)))
        .map(|(v, c)| (0.6 * u1[v][c] + 0.3 * u2[v][c] - us[v][c]).abs())
        .fold(0.0, f64::max);
    eprintln!("superposition error {err:.2e} of max |u| {scale:.3e} mm");
    assert!(scale > 1e-3 && err <= 1e-9 * scale, "{err} vs {scale}");
    // A uniform bone move: the linearised springs carry the skin along exactly.
    let delta = [0.3, -0.5, 0.2];
    let ut = lin.response(&[], &vec![delta; skull.n_vertices()]).unwrap();
    assert!(ut.iter().flat_map(|u| (0..3).map(move |k| (u[k] - delta[k]).abs())).fold(0.0, f64::max) < 1e-9);
    // A local bone move: the same as solve_bivariate with linearised springs.
    let bone = local_move(&skull, 2.0);
    let direct =
        solve_bivariate(&skin, &m, &bone, &ab, &[], &BivariateParams { linearised_springs: true, ..p }).unwrap();
    let ub = lin.response(&[], &bone).unwrap();
    let d = ub.iter().zip(&direct.displacement_mm).flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()));
    assert!(d.fold(0.0, f64::max) < 1e-9);
    assert!(lin.response(&t1[1..], &[]).is_err());
}

#[test]
fn an_unreachable_tolerance_stops_on_the_update_size_when_asked_and_fails_otherwise() {
    let (skin, skull) = patch(60.0, 50.0);
    let m = build_spring_mesh_uniform(&skin, &skull, 0.1, &SpringParams::default()).unwrap();
    let (ab, p) = soft_patch_params();
    let bone = local_move(&skull, 3.0);
    // 1e-18 of the first residual is below double round-off: only the update criterion ends it.
    let strict = BivariateParams { tolerance: 1e-18, max_iterations: 25, ..p.clone() };
    let e = solve_bivariate(&skin, &m, &bone, &ab, &[], &strict).unwrap_err().to_string();
    assert!(e.contains("did not converge"), "{e}");
    let floor = BivariateParams { step_tolerance_mm: 1e-9, ..strict };
    let s = solve_bivariate(&skin, &m, &bone, &ab, &[], &floor).unwrap();
    let reference = solve_bivariate(&skin, &m, &bone, &ab, &[], &p).unwrap();
    assert_eq!(s.stopped_on_update, vec![1]);
    // Linear convergence (current tangent): an update of 1e-9 mm leaves an error of that order.
    assert!(*s.residual_history.last().unwrap() < 1e-8, "{:?}", s.residual_history);
    let d = s
        .displacement_mm
        .iter()
        .zip(&reference.displacement_mm)
        .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()));
    assert!(d.fold(0.0, f64::max) < 1e-8);
}

#[test]
fn solve_params_refuse_too_few_rest_tangent_iterations_and_name_the_choices() {
    use crate::decl::{Declared, FieldKind};
    use crate::fem::plate::SurfaceElement;
    let ok = SolveBivariateParams::default();
    assert!(ok.validate().is_ok());
    assert_eq!((ok.tangent, ok.load_steps, ok.step_tolerance_mm), (Tangent::Full, 4, 1e-9));
    let rest = SolveBivariateParams { tangent: Tangent::Rest, max_iterations: 4, ..Default::default() };
    let msg = rest.validate().unwrap_err().to_string();
    assert!(msg.contains("`max_iterations` = 4 is too few"), "{msg}");
    // Linearised springs converge in one step; five iterations are enough otherwise.
    assert!(SolveBivariateParams { linearised_springs: true, ..rest.clone() }.validate().is_ok());
    assert!(SolveBivariateParams { max_iterations: 5, ..rest }.validate().is_ok());
    // The solver gets the node's values.
    let bp = SolveBivariateParams { element: SurfaceElement::N12, ..Default::default() }.solver_params();
    assert_eq!((bp.plate.element, bp.load_steps, bp.tangent), (SurfaceElement::N12, 4, Tangent::Full));

    let fields = SolveBivariateParams::fields();
    for field in ["element", "tangent"] {
        let f = fields.iter().find(|f| f.name == field).unwrap();
        let FieldKind::Choice(names) = f.kind.clone() else { panic!("{field} is a choice") };
        for n in names {
            let v = serde_json::json!(n);
            let back = match field {
                "element" => serde_json::to_value(serde_json::from_value::<SurfaceElement>(v).unwrap()),
                _ => serde_json::to_value(serde_json::from_value::<Tangent>(v).unwrap()),
            };
            assert_eq!(back.unwrap(), serde_json::json!(n));
        }
    }
}

#[test]
fn node_params_defaults_survive_the_record_round_trip() {
    use crate::decl::canon_record;
    use crate::segmentation::DEFAULT_TISSUE_TABLE_RON;
    // The engine builds the params from canonical JSON: the default tissue table read from its
    // RON text must give the struct's default.
    let tissues = canon_record::<TissueTable>(DEFAULT_TISSUE_TABLE_RON).unwrap();
    let p: SpringStiffnessParams =
        serde_json::from_value(serde_json::json!({ "tissues": tissues, "mpa_per_unit": 1e-3 })).unwrap();
    assert_eq!(p, SpringStiffnessParams::default());
    let d = SpringMeshParams::default();
    assert_eq!((d.modulus_mpa, d.spring_params()), (0.12, SpringParams::default()));
    let b = BivariateActionUnitBasisParams::default();
    assert_eq!((b.alpha, b.beta, b.solver_params()), (0.01, 0.02, BivariateParams::default()));
}
