use super::*;
use crate::HeightField;

fn r_of(phi: f64, z: f64) -> f64 {
    100.0 + 5.0 * (3.0 * phi).sin() * (0.05 * z).cos()
}

fn pos(phi: f64, z: f64) -> [f64; 3] {
    let r = r_of(phi, z);
    [2.0 + r * phi.sin(), -3.0 - r * phi.cos(), z]
}

/// Independent reference: derivative of the analytic position by a fine central difference.
fn ref_derivs(phi: f64, z: f64) -> ([f64; 3], [f64; 3]) {
    let h = 1e-5;
    let (a, b) = (pos(phi + h, z), pos(phi - h, z));
    let (c, d) = (pos(phi, z + h), pos(phi, z - h));
    ([0, 1, 2].map(|k| (a[k] - b[k]) / (2.0 * h)), [0, 1, 2].map(|k| (c[k] - d[k]) / (2.0 * h)))
}

fn field(n_phi: usize, n_z: usize, dphi: f64, dz: f64) -> HeightField {
    let mut hf = HeightField {
        n_phi,
        n_z,
        phi0_rad: -0.5,
        dphi_rad: dphi,
        z0_mm: -20.0,
        dz_mm: dz,
        axis_xy_mm: [2.0, -3.0],
        r_mm: vec![],
    };
    hf.r_mm = (0..n_z).flat_map(|s| (0..n_phi).map(move |a| (a, s))).map(|(a, s)| r_of(hf.phi(a), hf.z(s))).collect();
    hf
}

fn max_interior_error(hf: &HeightField, d: &HeightFieldDerivatives) -> f64 {
    let mut e: f64 = 0.0;
    for s in 1..hf.n_z - 1 {
        for a in 1..hf.n_phi - 1 {
            let (du, dv) = ref_derivs(hf.phi(a), hf.z(s));
            let i = a + hf.n_phi * s;
            for k in 0..3 {
                e = e.max((d.dpos_dphi_mm_per_rad[i][k] - du[k]).abs());
                e = e.max((d.dpos_dz[i][k] - dv[k]).abs());
            }
        }
    }
    e
}

#[test]
fn central_differences_on_the_grid_are_second_order() {
    let coarse = field(41, 41, 0.025, 1.0);
    let fine = field(81, 81, 0.0125, 0.5);
    let p = GridDerivativeParams::default();
    let ec = max_interior_error(&coarse, &heightfield_derivatives(&coarse, &p).unwrap());
    let ef = max_interior_error(&fine, &heightfield_derivatives(&fine, &p).unwrap());
    // Leading term r·φ-error: A k³ h²/6 = 5·27·0.025²/6 ≈ 0.014 mm/rad.
    assert!(ec < 0.02, "coarse error {ec}");
    assert!(ec / ef > 3.5, "order check: {ec} / {ef}");
}

#[test]
fn borders_void_samples_and_the_seam_are_handled() {
    let mut hf = field(20, 10, 0.05, 1.0);
    hf.r_mm[5 + 20 * 5] = f64::NAN;
    let d = heightfield_derivatives(&hf, &GridDerivativeParams::default()).unwrap();
    // One-sided next to the void: finite and first-order accurate.
    let i = 6 + 20 * 5;
    let expect = (hf.r(7, 5) - hf.r(6, 5)) / 0.05;
    assert!((d.dr_dphi_mm_per_rad[i] - expect).abs() < 1e-12);
    assert!(d.dr_dphi_mm_per_rad[5 + 20 * 5].is_nan());
    assert!(d.dr_dphi_mm_per_rad[0].is_finite() && d.dr_dz[20 * 9].is_finite());
    assert!(heightfield_derivatives(&hf, &GridDerivativeParams { wrap_phi: true }).is_err());
    // A closed cylinder of constant radius: eq. 4.63 exactly, also across the seam.
    let n = 64;
    let cyl = HeightField {
        n_phi: n,
        n_z: 3,
        phi0_rad: 0.0,
        dphi_rad: std::f64::consts::TAU / n as f64,
        z0_mm: 0.0,
        dz_mm: 1.0,
        axis_xy_mm: [0.0, 0.0],
        r_mm: vec![80.0; 3 * n],
    };
    let d = heightfield_derivatives(&cyl, &GridDerivativeParams { wrap_phi: true }).unwrap();
    for a in [0, 17, n - 1] {
        let phi = cyl.phi(a);
        let du = d.dpos_dphi_mm_per_rad[a + n];
        assert!((du[0] - 80.0 * phi.cos()).abs() < 1e-12 && (du[1] - 80.0 * phi.sin()).abs() < 1e-12);
        assert_eq!(d.dpos_dz[a + n], [0.0, 0.0, 1.0]);
    }
}

fn grid_mesh(hf: &HeightField, jitter: f64) -> TriMesh {
    let mut pos = vec![];
    let mut chart = vec![];
    for s in 0..hf.n_z {
        for a in 0..hf.n_phi {
            // Deterministic jitter so the mesh is unstructured in the chart.
            let (ja, js) = if a > 0 && s > 0 && a + 1 < hf.n_phi && s + 1 < hf.n_z {
                (((a * 7 + s * 13) % 11) as f64 / 11.0 - 0.5, ((a * 5 + s * 3) % 7) as f64 / 7.0 - 0.5)
            } else {
                (0.0, 0.0)
            };
            let (phi, z) = (hf.phi(a) + jitter * ja * hf.dphi_rad, hf.z(s) + jitter * js * hf.dz_mm);
            pos.push(pos_fn(phi, z));
            chart.push([phi, z]);
        }
    }
    let mut tris = vec![];
    let w = hf.n_phi as u32;
    for s in 0..hf.n_z as u32 - 1 {
        for a in 0..w - 1 {
            let i = a + w * s;
            tris.push([i, i + 1, i + w + 1]);
            tris.push([i, i + w + 1, i + w]);
        }
    }
    let mut m = TriMesh::new(pos, tris);
    m.chart = Some(chart);
    m
}

fn pos_fn(phi: f64, z: f64) -> [f64; 3] {
    pos(phi, z)
}

#[test]
fn one_ring_least_squares_is_exact_for_affine_charts_and_first_order_otherwise() {
    let hf = field(30, 30, 0.03, 1.0);
    let mut mesh = grid_mesh(&hf, 0.6);
    // Affine in the chart: x = a + B (φ, z) — recovered to rounding.
    let chart = mesh.chart.clone().unwrap();
    mesh.positions =
        chart.iter().map(|c| [1.0 + 50.0 * c[0] + 0.2 * c[1], -2.0 * c[0] + c[1], 3.0 + 0.5 * c[1]]).collect();
    for refit in [false, true] {
        let d = one_ring_derivatives(&mesh, &OneRingParams { refit_center: refit, ..Default::default() }).unwrap();
        for v in 0..mesh.n_vertices() {
            let (du, dv) = (d.dpos_dphi_mm_per_rad[v], d.dpos_dz[v]);
            assert!((du[0] - 50.0).abs() < 1e-8 && (du[1] + 2.0).abs() < 1e-8 && du[2].abs() < 1e-8, "{v}: {du:?}");
            assert!((dv[0] - 0.2).abs() < 1e-9 && (dv[1] - 1.0).abs() < 1e-9 && (dv[2] - 0.5).abs() < 1e-9);
        }
    }
    // Curved surface: error shrinks about linearly with the mesh size.
    let err = |h: f64, n: usize| {
        let hf = field(n, n, 0.03 * h, h);
        let mesh = grid_mesh(&hf, 0.6);
        let d = one_ring_derivatives(&mesh, &OneRingParams::default()).unwrap();
        let chart = mesh.chart.as_ref().unwrap();
        let mut e: f64 = 0.0;
        for (c, dv) in chart.iter().zip(&d.dpos_dphi_mm_per_rad) {
            let (du, _) = ref_derivs(c[0], c[1]);
            e = e.max((0..3).map(|k| (dv[k] - du[k]).abs()).fold(0.0, f64::max));
        }
        e
    };
    let (e1, e2) = (err(1.0, 21), err(0.5, 41));
    eprintln!("one-ring max |∂x/∂φ| error: h = 1: {e1:.4} mm/rad, h = 0.5: {e2:.4} mm/rad");
    assert!(e1 < 3.0 && e2 < e1 * 0.6, "{e1} {e2}");
}

#[test]
fn grid_derivatives_map_onto_the_scan_mesh_and_round_trip_through_attributes() {
    let hf = field(12, 9, 0.05, 2.0);
    let mut mesh = grid_mesh(&hf, 0.0);
    let d = heightfield_derivatives(&hf, &GridDerivativeParams::default()).unwrap();
    let md = mesh_derivatives_from_heightfield(&mesh, &hf, &d).unwrap();
    md.attach_to(&mut mesh).unwrap();
    assert_eq!(MeshDerivatives::from_attributes(&mesh).unwrap(), md);
    mesh.chart.as_mut().unwrap()[3][0] += 0.01;
    assert!(mesh_derivatives_from_heightfield(&mesh, &hf, &d).is_err());
}
