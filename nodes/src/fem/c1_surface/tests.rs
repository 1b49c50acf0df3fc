use super::interpolant::{cross, wrap_dphi};
use super::*;

use crate::fem::plate::EdgeTable;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

type Surface = fn(f64, f64) -> [[f64; 3]; 3];

/// A surface quadratic in (φ, z), with its exact chart derivatives.
fn quadratic(phi: f64, z: f64) -> [[f64; 3]; 3] {
    [
        [
            2.0 + 70.0 * phi - 3.0 * phi * phi + 0.01 * z * phi,
            -85.0 + 35.0 * phi * phi + 0.004 * z * z,
            z + 0.5 * phi * z,
        ],
        [70.0 - 6.0 * phi + 0.01 * z, 70.0 * phi, 0.5 * z],
        [0.01 * phi, 0.008 * z, 1.0 + 0.5 * phi],
    ]
}

/// A bumpy cylinder (not polynomial), radius 100 mm, with exact chart derivatives.
fn bumpy(phi: f64, z: f64) -> [[f64; 3]; 3] {
    let r = 100.0 + 5.0 * (3.0 * phi).sin() * (0.05 * z).cos();
    let rp = 15.0 * (3.0 * phi).cos() * (0.05 * z).cos();
    let rz = -0.25 * (3.0 * phi).sin() * (0.05 * z).sin();
    let (s, c) = phi.sin_cos();
    [[r * s, -r * c, z], [rp * s + r * c, -rp * c + r * s, 0.0], [rz * s, -rz * c, 1.0]]
}

/// A jittered (φ, z) grid mesh, CCW in the chart, on `surf`, with exact derivatives attached.
fn grid_mesh(n_phi: usize, n_z: usize, jitter: f64, surf: Surface, seed: u64) -> TriMesh {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (dp, dz) = (1.2 / (n_phi - 1) as f64, 60.0 / (n_z - 1) as f64);
    let mut chart = vec![];
    for s in 0..n_z {
        for a in 0..n_phi {
            let inner = a > 0 && s > 0 && a + 1 < n_phi && s + 1 < n_z;
            let (jp, jz) = if inner && jitter > 0.0 {
                (rng.random_range(-jitter..jitter), rng.random_range(-jitter..jitter))
            } else {
                (0.0, 0.0)
            };
            chart.push([-0.6 + (a as f64 + jp) * dp, -30.0 + (s as f64 + jz) * dz]);
        }
    }
    let id = |a: usize, s: usize| (a + n_phi * s) as u32;
    let mut tris = vec![];
    for s in 0..n_z - 1 {
        for a in 0..n_phi - 1 {
            tris.push([id(a, s), id(a + 1, s), id(a + 1, s + 1)]);
            tris.push([id(a, s), id(a + 1, s + 1), id(a, s + 1)]);
        }
    }
    with_surface(chart, tris, surf)
}

fn with_surface(chart: Vec<[f64; 2]>, tris: Vec<[u32; 3]>, surf: Surface) -> TriMesh {
    let e: Vec<[[f64; 3]; 3]> = chart.iter().map(|c| surf(c[0], c[1])).collect();
    let mut m = TriMesh::new(e.iter().map(|x| x[0]).collect(), tris);
    m.chart = Some(chart);
    MeshDerivatives {
        dpos_dphi_mm_per_rad: e.iter().map(|x| x[1]).collect(),
        dpos_dz: e.iter().map(|x| x[2]).collect(),
    }
    .attach_to(&mut m)
    .unwrap();
    m
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]])
}

fn unit_normal(e: [[f64; 3]; 3]) -> [f64; 3] {
    let n = cross(e[1], e[2]);
    n.map(|x| x / norm(n))
}

#[test]
fn subsampled_points_lie_on_a_surface_quadratic_in_the_chart() {
    let mesh = grid_mesh(7, 6, 0.2, quadratic, 1);
    let out = subsample_c1(&mesh, None, &C1SubsampleParams::default()).unwrap();
    let d = MeshDerivatives::from_attributes(&out).unwrap();
    let (mut e_pos, mut e_der, mut e_n) = (0.0_f64, 0.0_f64, 0.0_f64);
    for (i, c) in out.chart.as_ref().unwrap().iter().enumerate() {
        let ex = quadratic(c[0], c[1]);
        e_pos = e_pos.max(dist(out.positions[i], ex[0]));
        e_der = e_der.max(dist(d.dpos_dphi_mm_per_rad[i], ex[1])).max(dist(d.dpos_dz[i], ex[2]));
        e_n = e_n.max(dist(out.normals.as_ref().unwrap()[i], unit_normal(ex)));
    }
    assert!(e_pos < 1e-10 && e_der < 1e-10 && e_n < 1e-10, "position {e_pos:e}, derivative {e_der:e}, normal {e_n:e}");
    // The same mesh listed clockwise in the chart: same points, normals turned with the triangles.
    let mut flipped = mesh.clone();
    for t in &mut flipped.triangles {
        t.swap(1, 2);
    }
    let back = subsample_c1(&flipped, None, &C1SubsampleParams::default()).unwrap();
    assert_eq!(back.n_vertices(), out.n_vertices());
    for (i, c) in back.chart.as_ref().unwrap().iter().enumerate() {
        let ex = quadratic(c[0], c[1]);
        assert!(dist(back.positions[i], ex[0]) < 1e-10);
        assert!(dist(back.normals.as_ref().unwrap()[i], unit_normal(ex).map(|x| -x)) < 1e-10);
    }
}

#[test]
fn a_field_linear_in_x_displaces_the_subsampled_surface_by_exactly_that_field() {
    let mesh = grid_mesh(7, 6, 0.25, quadratic, 2);
    let a = [[0.01, -0.02, 0.005], [0.03, 0.0, -0.01], [-0.015, 0.02, 0.01]];
    let b = [1.0, -2.0, 0.5];
    let field =
        |x: [f64; 3]| -> [f64; 3] { std::array::from_fn(|r| b[r] + (0..3).map(|c| a[r][c] * x[c]).sum::<f64>()) };
    let u: Vec<[f64; 3]> = mesh.positions.iter().map(|x| field(*x)).collect();
    let p = C1SubsampleParams { level: 5, ..Default::default() };
    let orig = subsample_c1(&mesh, None, &p).unwrap();
    let moved = subsample_c1(&mesh, Some(&u), &p).unwrap();
    let mags = &moved.attributes[DISPLACEMENT_ATTR];
    let mut err = 0.0_f64;
    let mut err_mag = 0.0_f64;
    for (i, y) in orig.positions.iter().enumerate() {
        let f = field(*y);
        err = err.max(dist(moved.positions[i], [y[0] + f[0], y[1] + f[1], y[2] + f[2]]));
        err_mag = err_mag.max((mags[i] - norm(f)).abs());
    }
    eprintln!("linear displacement: max deviation {err:.2e} mm, |u| attribute {err_mag:.2e} mm");
    assert!(err < 1e-9 && err_mag < 1e-9, "{err:e}, {err_mag:e}");
    assert!(!orig.attributes.contains_key(DISPLACEMENT_ATTR));
}

#[test]
fn displacement_chart_derivatives_are_exact_for_chart_quadratic_fields_up_to_the_boundary() {
    let mesh = grid_mesh(6, 5, 0.25, quadratic, 3);
    let chart = mesh.chart.clone().unwrap();
    let u: Vec<[f64; 3]> = chart.iter().map(|c| quadratic(c[0], c[1])[0].map(|x| 0.01 * x)).collect();
    let d = field_chart_derivatives(&mesh, &chart, &u).unwrap();
    for (i, c) in chart.iter().enumerate() {
        let ex = quadratic(c[0], c[1]);
        assert!(dist(d.d_phi[i], ex[1].map(|x| 0.01 * x)) < 1e-9, "vertex {i}");
        assert!(dist(d.d_z[i], ex[2].map(|x| 0.01 * x)) < 1e-9, "vertex {i}");
    }
}

/// Largest angle (rad) between the normals of the two sides at the lattice points of every
/// interior edge: for the C¹ interpolant and for the flat (N3) triangles.
fn normal_jumps(mesh: &TriMesh, level: usize) -> (f64, f64) {
    let chart = mesh.chart.as_ref().unwrap();
    let d = MeshDerivatives::from_attributes(mesh).unwrap();
    let field = NodalField { value: mesh.positions.clone(), d_phi: d.dpos_dphi_mm_per_rad, d_z: d.dpos_dz };
    let scale = phi_scale_mm_per_rad(&field.d_phi, &field.d_z);
    let angle = |a: [f64; 3], b: [f64; 3]| norm(cross(a, b)).atan2(a.iter().zip(&b).map(|(x, y)| x * y).sum());
    let flat = |t: usize| {
        let [a, b, c] = mesh.triangles[t].map(|i| mesh.positions[i as usize]);
        let n = cross([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
        n.map(|x| x / norm(n))
    };
    let (mut c1, mut c0) = (0.0_f64, 0.0_f64);
    for (edge, [(ta, _), (tb, _)]) in EdgeTable::new(&mesh.triangles).interior_edges() {
        c0 = c0.max(angle(flat(ta), flat(tb)));
        for step in 0..=level {
            let s = step as f64 / level as f64;
            let normals = [ta, tb].map(|t| {
                let ti = TriangleInterpolant::new(t, mesh.triangles[t], chart, scale).unwrap();
                let rst: [f64; 3] = std::array::from_fn(|k| {
                    let v = ti.local[k] as u32;
                    if v == edge[0] {
                        1.0 - s
                    } else if v == edge[1] {
                        s
                    } else {
                        0.0
                    }
                });
                let [_, xp, xz] = ti.eval(&field, rst);
                super::oriented_normal(xp, xz, ti.swapped)
            });
            c1 = c1.max(angle(normals[0], normals[1]));
        }
    }
    (c1, c0)
}

#[test]
fn normals_are_continuous_across_interior_edges_unlike_the_flat_triangles() {
    let mesh = grid_mesh(9, 8, 0.2, bumpy, 4);
    let (c1, c0) = normal_jumps(&mesh, 4);
    eprintln!("normal jump across edges: C¹ (N9*) {c1:.2e} rad, C⁰ (flat N3) {c0:.2e} rad");
    assert!(c1 < 1e-10, "C¹ jump {c1:e}");
    assert!(c0 > 1e-2, "flat triangles of this mesh should kink ({c0:e})");
}

/// Max distance to the true surface at the level-4 lattice points: (C¹, flat).
fn interpolation_errors(mesh: &TriMesh, surf: Surface) -> (f64, f64) {
    let chart = mesh.chart.as_ref().unwrap();
    let d = MeshDerivatives::from_attributes(mesh).unwrap();
    let field = NodalField { value: mesh.positions.clone(), d_phi: d.dpos_dphi_mm_per_rad, d_z: d.dpos_dz };
    let scale = phi_scale_mm_per_rad(&field.d_phi, &field.d_z);
    let level = 4;
    let (mut e1, mut e0) = (0.0_f64, 0.0_f64);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let ti = TriangleInterpolant::new(t, *tri, chart, scale).unwrap();
        for i in 0..=level {
            for j in 0..=level - i {
                let rst = [(level - i - j) as f64 / level as f64, i as f64 / level as f64, j as f64 / level as f64];
                let c = ti.chart_point(rst);
                let ex = surf(c[0], c[1])[0];
                let flat: [f64; 3] =
                    std::array::from_fn(|q| (0..3).map(|k| rst[k] * mesh.positions[ti.local[k]][q]).sum());
                e1 = e1.max(dist(ti.eval(&field, rst)[0], ex));
                e0 = e0.max(dist(flat, ex));
            }
        }
    }
    (e1, e0)
}

#[test]
fn the_c1_surface_converges_to_the_true_surface_an_order_faster_than_the_flat_triangles() {
    let (c1, c0) = interpolation_errors(&grid_mesh(9, 8, 0.1, bumpy, 5), bumpy);
    let (f1, f0) = interpolation_errors(&grid_mesh(17, 15, 0.1, bumpy, 5), bumpy);
    eprintln!(
        "max distance to the true surface: h = 0.15 rad (jittered 10 %): C¹ {c1:.4} mm, flat {c0:.4} mm; h/2: C¹ {f1:.5} mm, \
         flat {f0:.4} mm (ratios {:.1}, {:.1})",
        c1 / f1,
        c0 / f0
    );
    assert!(c1 < 0.05 * c0 && f1 < 0.02 * f0);
    assert!(c1 / f1 > 6.0 && (3.0..5.0).contains(&(c0 / f0)), "orders: {} {}", c1 / f1, c0 / f0);
}

#[test]
fn vertex_and_triangle_counts_follow_the_lattice_formula_without_duplicates() {
    let mesh = grid_mesh(5, 4, 0.2, bumpy, 6);
    let (v, t) = (mesh.n_vertices(), mesh.n_triangles());
    let edges = EdgeTable::new(&mesh.triangles);
    let boundary_in = edges.boundary_edges().count();
    for level in [1, 2, 3, 4, 7] {
        let out = subsample_c1(&mesh, None, &C1SubsampleParams { level, ..Default::default() }).unwrap();
        assert_eq!(out.n_vertices(), v + edges.len() * (level - 1) + t * (level - 1) * (level.max(2) - 2) / 2);
        assert_eq!(out.n_triangles(), t * level * level);
        let mut keys: Vec<[i64; 3]> = out.positions.iter().map(|p| p.map(|x| (x * 1e6).round() as i64)).collect();
        keys.sort_unstable();
        keys.dedup();
        assert_eq!(keys.len(), out.n_vertices(), "level {level}: duplicate vertices");
        let out_edges = EdgeTable::new(&out.triangles);
        assert_eq!(out_edges.boundary_edges().count(), level * boundary_in, "level {level}: not watertight");
        assert!(out.uv.as_ref().unwrap().iter().flatten().all(|x| (0.0..=1.0).contains(x)));
    }
}

#[test]
fn a_closed_cylinder_with_a_wrapped_chart_stays_watertight_across_the_seam() {
    let (n_phi, n_z) = (24, 4);
    let mut chart = vec![];
    for s in 0..n_z {
        for a in 0..n_phi {
            // φ in (−π, π]: the seam lies between a = 11 and a = 12.
            chart.push([wrap_dphi(TAU * (a as f64 + 0.5) / n_phi as f64, 0.0), -30.0 + 20.0 * s as f64]);
        }
    }
    let id = |a: usize, s: usize| ((a % n_phi) + n_phi * s) as u32;
    let mut tris = vec![];
    for s in 0..n_z - 1 {
        for a in 0..n_phi {
            tris.push([id(a, s), id(a + 1, s), id(a + 1, s + 1)]);
            tris.push([id(a, s), id(a + 1, s + 1), id(a, s + 1)]);
        }
    }
    let mesh = with_surface(chart, tris, bumpy);
    let out = subsample_c1(&mesh, None, &C1SubsampleParams { level: 3, ..Default::default() }).unwrap();
    let out_edges = EdgeTable::new(&out.triangles);
    assert_eq!(out_edges.boundary_edges().count(), 2 * n_phi * 3, "only the top and bottom rims are open");
    let (c1, _) = normal_jumps(&mesh, 3);
    assert!(c1 < 1e-10, "C¹ across the seam too: {c1:e}");
    let lo = mesh.chart.as_ref().unwrap().iter().map(|c| c[0]).fold(f64::INFINITY, f64::min);
    for (i, c) in out.chart.as_ref().unwrap().iter().enumerate() {
        assert!(c[0] >= lo - 1e-12 && c[0] < lo + TAU, "vertex {i}: φ = {}", c[0]);
        let ex = bumpy(c[0], c[1])[0];
        assert!(dist(out.positions[i], ex) < 1.0, "vertex {i} strays {}", dist(out.positions[i], ex));
    }
    let n = out.normals.as_ref().unwrap();
    for (i, p) in out.positions.iter().enumerate() {
        assert!(n[i][0] * p[0] + n[i][1] * p[1] > 0.0, "vertex {i}: normal points inwards");
    }
}

#[test]
fn missing_inputs_and_bad_levels_are_clear_errors() {
    let mesh = grid_mesh(4, 4, 0.0, quadratic, 7);
    let p = C1SubsampleParams::default();
    let mut no_chart = mesh.clone();
    no_chart.chart = None;
    let e = subsample_c1(&no_chart, None, &p).unwrap_err().to_string();
    assert!(e.contains("chart"), "{e}");
    let mut no_derivs = mesh.clone();
    no_derivs.attributes.remove(DPOS_DZ_ATTRS[1]);
    let e = subsample_c1(&no_derivs, None, &p).unwrap_err().to_string();
    assert!(e.contains("derivatives") && e.contains("attach_to"), "{e}");
    for level in [0, 17] {
        let e = subsample_c1(&mesh, None, &C1SubsampleParams { level, ..p.clone() }).unwrap_err().to_string();
        assert!(e.contains("1..=16"), "{e}");
    }
    let e = subsample_c1(&mesh, Some(&[[0.0; 3]; 3]), &p).unwrap_err().to_string();
    assert!(e.contains("one per vertex"), "{e}");
    let mut collapsed = mesh.clone();
    collapsed.chart.as_mut().unwrap()[5] = collapsed.chart.as_ref().unwrap()[6];
    let e = subsample_c1(&collapsed, None, &p).unwrap_err().to_string();
    assert!(e.contains("triangle") && e.contains("chart"), "{e}");
    let e = subsample_c1(&mesh, None, &C1SubsampleParams { phi_scale_mm: -1.0, ..p.clone() }).unwrap_err().to_string();
    assert!(e.contains("phi_scale_mm"), "{e}");
    assert!(ron::from_str::<C1SubsampleParams>("(levels: 3)").is_err());
    assert_eq!(ron::from_str::<C1SubsampleParams>("()").unwrap(), p);
}

#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_the_real_face_scan_subsamples_watertight_with_continuous_normals() {
    use crate::derivatives::{one_ring_derivatives, OneRingParams};
    let mut face = crate::registration::test_obj::fran_face();
    // File: y up, face along +z; into LPS (face along −y), chart about the centroid's vertical axis.
    for p in &mut face.positions {
        *p = [p[0], -p[2], p[1]];
    }
    let n = face.n_vertices() as f64;
    let c = face.positions.iter().fold([0.0; 2], |s, p| [s[0] + p[0] / n, s[1] + p[1] / n]);
    face.chart = Some(crate::decimate::cylindrical_chart(&face.positions, c));
    one_ring_derivatives(&face, &OneRingParams::default()).unwrap().attach_to(&mut face).unwrap();
    let level = 3;
    let out = subsample_c1(&face, None, &C1SubsampleParams { level, ..Default::default() }).unwrap();
    let edges = EdgeTable::new(&face.triangles);
    assert_eq!(out.n_triangles(), face.n_triangles() * level * level);
    assert_eq!(
        out.n_vertices(),
        face.n_vertices() + edges.len() * (level - 1) + face.n_triangles() * (level - 1) * (level - 2) / 2
    );
    let boundary_in = edges.boundary_edges().count();
    assert_eq!(EdgeTable::new(&out.triangles).boundary_edges().count(), level * boundary_in);
    // Normal jumps over edges whose two triangles have the same chart orientation (a chart fold
    // cannot be C¹ over the chart).
    let chart = face.chart.as_ref().unwrap();
    let flipped = |t: usize| {
        let ti = TriangleInterpolant::new(t, face.triangles[t], chart, 1.0).unwrap();
        ti.swapped
    };
    let n_flipped = (0..face.n_triangles()).filter(|&t| flipped(t)).count();
    let majority = 2 * n_flipped > face.n_triangles();
    let mut same = face.clone();
    same.triangles = (0..face.n_triangles()).filter(|&t| flipped(t) == majority).map(|t| face.triangles[t]).collect();
    let (c1, c0) = normal_jumps(&same, level);
    eprintln!(
        "fran_cut ({} triangles, {n_flipped} clockwise in the chart): over edges between the majority's triangles C¹ normal jump {c1:.2e} rad, flat {c0:.2e} rad; \
         output {} vertices",
        face.n_triangles(),
        out.n_vertices()
    );
    assert!(c1 < 1e-8 && c0 > 0.1, "{c1:e} vs {c0:e}");
}
