//! Tests of the C¹-skin prism model (P12 top layer, P6 below).

use super::c1_elasticity::*;
use super::elasticity::Moduli;
use super::elasticity_tests::annulus;
use super::prism_mesh::PrismMesh;

/// Two-layer block over `[0,1]²`: P6 layer below, P12 layer under the curved skin
/// `z = h(x, y) = 1 + 0.1x² + 0.05y`, chart `(u, v) = (x, y)`.
fn curved_block(n: usize, nu: f64) -> (PrismMesh, SkinChart) {
    let h = |x: f64, y: f64| 1.0 + 0.1 * x * x + 0.05 * y;
    let id = |i: usize, j: usize, k: usize| ((k * (n + 1) + j) * (n + 1) + i) as u32;
    let mut nodes = Vec::new();
    let mut tangents = Vec::new();
    for k in 0..=2 {
        for j in 0..=n {
            for i in 0..=n {
                let (x, y) = (i as f64 / n as f64, j as f64 / n as f64);
                let f = k as f64 / 2.0;
                nodes.push([x, y, f * h(x, y)]);
                tangents.push([[1.0, 0.0, f * 0.2 * x], [0.0, 1.0, f * 0.05]]);
            }
        }
    }
    let mut prisms = Vec::new();
    let mut top_uv = Vec::new();
    for k in 0..2 {
        for j in 0..n {
            for i in 0..n {
                for tri in [[(i, j), (i + 1, j), (i + 1, j + 1)], [(i, j), (i + 1, j + 1), (i, j + 1)]] {
                    let b = tri.map(|(a, c)| id(a, c, k));
                    let t = tri.map(|(a, c)| id(a, c, k + 1));
                    prisms.push([b[0], b[1], b[2], t[0], t[1], t[2]]);
                    top_uv.push(tri.map(|(a, c)| [a as f64 / n as f64, c as f64 / n as f64]));
                }
            }
        }
    }
    let np = prisms.len();
    (
        PrismMesh { nodes, prisms, youngs_modulus_pa: vec![5e3; np], poisson_ratio: vec![nu; np] },
        SkinChart { top_uv, tangents_mm: tangents },
    )
}

/// Global DOF vector of `u = A x + c` (values; chart derivatives `A ∂x/∂u`, `A ∂x/∂v` at skin nodes).
fn linear_field(mesh: &PrismMesh, chart: &SkinChart, layout: &C1DofLayout, a: &[[f64; 3]; 3], c: [f64; 3]) -> Vec<f64> {
    let mut u = vec![0.0; layout.n_u];
    let mul = |v: [f64; 3], i: usize| (0..3).map(|m| a[i][m] * v[m]).sum::<f64>();
    for (n, x) in mesh.nodes.iter().enumerate() {
        let n32 = n as u32;
        for i in 0..3 {
            u[layout.value_dof(n32, i)] = mul(*x, i) + c[i];
            for d in 1..=2 {
                if let Some(dof) = layout.derivative_dof(n32, i, d) {
                    u[dof] = mul(chart.tangents_mm[n][d - 1], i);
                }
            }
        }
    }
    u
}

#[test]
fn layout_classifies_skin_nodes_and_prism_kinds() {
    let (mesh, _) = curved_block(2, 0.3);
    let l = C1DofLayout::new(&mesh, C1Formulation::MixedNodalPressure).unwrap();
    let n_skin = (0..mesh.n_nodes() as u32).filter(|&n| l.is_skin(n)).count();
    assert_eq!(n_skin, 9);
    assert_eq!(l.prism_kind.iter().filter(|k| **k == PrismKind::P12).count(), 8);
    assert_eq!(l.n_u, 9 * 9 + 3 * 18);
    assert_eq!(l.n_dofs, l.n_u + 27);
}

#[test]
fn rigid_motion_of_the_skull_moves_the_free_skin_rigidly_including_its_derivative_dofs() {
    let w = [[0.0, -0.02, 0.01], [0.02, 0.0, -0.03], [-0.01, 0.03, 0.0]];
    let c = [0.5, -0.2, 0.1];
    for (formulation, nu) in [
        (C1Formulation::Displacement, 0.45),
        (C1Formulation::MixedNodalPressure, 0.5),
        (C1Formulation::MixedElementPressure, 0.5),
    ] {
        let (mesh, chart) = curved_block(3, nu);
        let layout = C1DofLayout::new(&mesh, formulation).unwrap();
        let exact = linear_field(&mesh, &chart, &layout, &w, c);
        let bottom: Vec<u32> = (0..mesh.n_nodes() as u32).filter(|&n| mesh.nodes[n as usize][2] == 0.0).collect();
        let dofs: Vec<usize> =
            bottom.iter().flat_map(|&n| (0..3).map(move |i| (n, i))).map(|(n, i)| layout.value_dof(n, i)).collect();
        let values: Vec<f64> = dofs.iter().map(|&d| exact[d]).collect();
        let params = C1ElasticityParams { formulation, ..Default::default() };
        let sol = C1ElasticModel::new(&mesh, &chart, &dofs, &params).unwrap().solve(&values).unwrap();
        for (d, e) in exact.iter().enumerate() {
            assert!((sol.dofs[d] - e).abs() < 1e-10, "{formulation:?} dof {d}: {} vs {e}", sol.dofs[d]);
        }
        assert!(sol.pressure_mpa.iter().all(|p| p.abs() < 1e-10));
        assert!(sol.volume_change_mm3.abs() < 1e-12);
    }
}

#[test]
fn patch_test_linear_fields_are_exact_with_constant_nodal_pressure() {
    let a = [[0.01, 0.02, -0.03], [0.005, -0.01, 0.0], [0.02, 0.01, 0.015]];
    let c = [0.1, 0.0, -0.1];
    let tr = a[0][0] + a[1][1] + a[2][2];
    for (formulation, nu) in [
        (C1Formulation::Displacement, 0.3),
        (C1Formulation::MixedNodalPressure, 0.3),
        (C1Formulation::MixedNodalPressure, 0.49),
        (C1Formulation::MixedElementPressure, 0.4999),
    ] {
        let n = 3;
        let (mesh, chart) = curved_block(n, nu);
        let layout = C1DofLayout::new(&mesh, formulation).unwrap();
        let exact = linear_field(&mesh, &chart, &layout, &a, c);
        let on_boundary = |p: [f64; 3], node: u32| {
            p[0] == 0.0 || p[1] == 0.0 || p[0] == 1.0 || p[1] == 1.0 || p[2] == 0.0 || layout.is_skin(node)
        };
        let mut dofs = Vec::new();
        for (node, p) in mesh.nodes.iter().enumerate() {
            if on_boundary(*p, node as u32) {
                for i in 0..3 {
                    dofs.push(layout.value_dof(node as u32, i));
                    dofs.extend((1..=2).filter_map(|d| layout.derivative_dof(node as u32, i, d)));
                }
            }
        }
        let values: Vec<f64> = dofs.iter().map(|&d| exact[d]).collect();
        let params = C1ElasticityParams { formulation, ..Default::default() };
        let sol = C1ElasticModel::new(&mesh, &chart, &dofs, &params).unwrap().solve(&values).unwrap();
        for (d, e) in exact.iter().enumerate() {
            assert!((sol.dofs[d] - e).abs() < 1e-11, "{formulation:?} dof {d}");
        }
        let m = Moduli::new(5e3, nu);
        for p in &sol.pressure_mpa {
            assert!((p + tr / m.inverse_bulk_per_mpa).abs() < 1e-9, "pressure {p}");
        }
        assert!((sol.volume_change_mm3 / sol.volume_mm3 - tr).abs() < 1e-12);
    }
}

/// Plane-strain Lamé problem with P12 in the outer layer; returns (max |Δu_r|/u_i, |ΔV|/V).
fn lame_c1(n_phi: usize, n_r: usize, nu: f64, formulation: C1Formulation) -> (f64, f64) {
    let (ui, ri, ro) = (0.01, 1.0, 2.0);
    let (mesh, inner) = annulus(n_phi, n_r, nu);
    let two_pi = 2.0 * std::f64::consts::PI;
    let phi = |p: [f64; 3]| p[1].atan2(p[0]).rem_euclid(two_pi);
    let top_uv = mesh
        .prisms
        .iter()
        .map(|pr| {
            let f0 = phi(mesh.nodes[pr[3] as usize]);
            [3, 4, 5].map(|k| {
                let p = mesh.nodes[pr[k] as usize];
                let mut f = phi(p);
                if f < f0 - std::f64::consts::PI {
                    f += two_pi;
                }
                [f, p[2]]
            })
        })
        .collect();
    let tangents_mm = mesh
        .nodes
        .iter()
        .map(|p| {
            let f = phi(*p);
            [[-ro * f.sin(), ro * f.cos(), 0.0], [0.0, 0.0, 1.0]]
        })
        .collect();
    let chart = SkinChart { top_uv, tangents_mm };
    let layout = C1DofLayout::new(&mesh, formulation).unwrap();
    let mut dofs = Vec::new();
    let mut values = Vec::new();
    for n in 0..mesh.n_nodes() as u32 {
        dofs.push(layout.value_dof(n, 2));
        values.push(0.0);
        for d in 1..=2 {
            if let Some(dof) = layout.derivative_dof(n, 2, d) {
                dofs.push(dof);
                values.push(0.0);
            }
        }
    }
    for &n in &inner {
        let p = mesh.nodes[n as usize];
        let r = p[0].hypot(p[1]);
        for (c, v) in [(0, ui * p[0] / r), (1, ui * p[1] / r)] {
            dofs.push(layout.value_dof(n, c));
            values.push(v);
        }
    }
    let params = C1ElasticityParams { formulation, ..Default::default() };
    let sol = C1ElasticModel::new(&mesh, &chart, &dofs, &params).unwrap().solve(&values).unwrap();
    if n_r == 1 {
        let pmax = sol.pressure_mpa.iter().fold(0.0_f64, |m, p| m.max(p.abs()));
        eprintln!("  residuals u {:.2e} p {:.2e}, max |p| {pmax:.3e} MPa", sol.residual_u, sol.residual_p);
    }
    let (a, b) = if nu == 0.5 {
        (0.0, ui * ri)
    } else {
        let a = ui / (ri + ro * ro / ((1.0 - 2.0 * nu) * ri));
        (a, a * ro * ro / (1.0 - 2.0 * nu))
    };
    let mut err = 0.0_f64;
    for (p, u) in mesh.nodes.iter().zip(&sol.displacement_mm) {
        let r = p[0].hypot(p[1]);
        err = err.max(((u[0] * p[0] + u[1] * p[1]) / r - (a * r + b / r)).abs() / ui);
    }
    (err, (sol.volume_change_mm3 / sol.volume_mm3).abs())
}

#[test]
fn lame_cylinder_with_a_p12_skin_layer_matches_the_analytic_solution() {
    let (e, _) = lame_c1(32, 4, 0.3, C1Formulation::Displacement);
    assert!(e < 0.01, "displacement ν=0.3: {e}");
    let (e, dv) = lame_c1(32, 4, 0.5, C1Formulation::MixedElementPressure);
    assert!(e < 0.01 && dv < 1e-10, "mixed (element p) ν=0.5: {e} {dv}");
    // The thesis's nodal P6 pressure converges too, but more slowly (equal-order P6/P6 below the skin).
    let (e16, _) = lame_c1(16, 2, 0.5, C1Formulation::MixedNodalPressure);
    let (e32, dv) = lame_c1(32, 4, 0.5, C1Formulation::MixedNodalPressure);
    assert!(e32 < 0.12 && e32 < 0.5 * e16 && dv < 1e-10, "mixed (nodal p) ν=0.5: {e16} → {e32}");
}

/// Prints the table, then asserts what it shows (measured rates in the comments):
/// - displacement and element-pressure forms converge at second order: both rates in
///   [1.8, 2.3], the finest within 2 ± 0.2 (measured 2.00–2.14 and 2.00–2.06);
/// - the thesis's nodal (P6/P6) pressure converges more slowly: finest rate in [1.4, 1.85]
///   (measured 1.61–1.68) and its finest error ≥ 1.5× the element pressure's (measured 2.3–35×);
/// - the mixed forms' ΔV/V: element pressure within 1 % of the exact 2A on the finest mesh
///   (measured ≤ 0.1 %), nodal within 10 % (measured ≤ 5 %), both zero at ν = 0.5;
/// - at ν = 0.4999 the displacement form locks in the volume, not in the displacement (its
///   error still falls at 2.14, 2.06): its ΔV/V is wrong by ≥ 50 % on every mesh (measured
///   5900 %, 1600 %, 400 %).
#[test]
#[ignore = "convergence study (~30 s); run with --ignored --nocapture for the table"]
fn lame_p12_convergence_table() {
    use C1Formulation::{Displacement, MixedElementPressure, MixedNodalPressure};
    let exact_dv = |nu: f64| if nu == 0.5 { 0.0 } else { 2.0 * 0.01 / (1.0 + 4.0 / (1.0 - 2.0 * nu)) };
    // (ν, formulation) → [(max|Δu_r|/u_i, |ΔV|/V)] over the three meshes.
    let mut table = vec![];
    for nu in [0.3, 0.45, 0.49, 0.4999, 0.5] {
        for formulation in [Displacement, MixedNodalPressure, MixedElementPressure] {
            if nu == 0.5 && formulation == Displacement {
                continue;
            }
            let mut last: Option<f64> = None;
            let mut rows = vec![];
            for (n_phi, n_r) in [(16, 2), (32, 4), (64, 8)] {
                let (e, dv) = lame_c1(n_phi, n_r, nu, formulation);
                let exact = exact_dv(nu);
                eprintln!("P12 ν={nu:<7} {formulation:?} n_phi={n_phi:<4} n_r={n_r:<3} max|Δu_r|/u_i={e:.3e} |ΔV|/V={dv:.3e} (exact {exact:.3e}) rate={:?}", last.map(|l| (l / e).log2()));
                last = Some(e);
                rows.push((e, dv));
            }
            table.push((nu, formulation, rows));
        }
    }
    let case = |nu: f64, f: C1Formulation| &table.iter().find(|(n, g, _)| *n == nu && *g == f).unwrap().2;
    for (nu, formulation, rows) in &table {
        let rates: Vec<f64> = rows.windows(2).map(|w| (w[0].0 / w[1].0).log2()).collect();
        let (exact, dv) = (exact_dv(*nu), rows[2].1);
        match formulation {
            Displacement | MixedElementPressure => {
                assert!(rates.iter().all(|r| (1.8..=2.3).contains(r)), "ν={nu} {formulation:?}: rates {rates:?}");
                assert!((rates[1] - 2.0).abs() < 0.2, "ν={nu} {formulation:?}: finest rate {}", rates[1]);
            }
            MixedNodalPressure => {
                assert!((1.4..=1.85).contains(&rates[1]), "ν={nu} nodal p: finest rate {}", rates[1]);
                let element = case(*nu, MixedElementPressure)[2].0;
                assert!(rows[2].0 >= 1.5 * element, "ν={nu}: nodal p {} vs element p {element}", rows[2].0);
            }
        }
        let tol = match formulation {
            Displacement => continue,
            MixedElementPressure => 0.01,
            MixedNodalPressure => 0.1,
        };
        if *nu == 0.5 {
            assert!(dv < 1e-15, "ν=0.5 {formulation:?}: |ΔV|/V = {dv}");
        } else {
            assert!((dv - exact).abs() < tol * exact, "ν={nu} {formulation:?}: |ΔV|/V = {dv}, exact {exact}");
        }
    }
    for (k, d) in case(0.4999, Displacement).iter().enumerate() {
        let exact = exact_dv(0.4999);
        assert!((d.1 - exact).abs() >= 0.5 * exact, "ν=0.4999 mesh {k}: displacement |ΔV|/V = {}", d.1);
    }
}

#[test]
#[ignore = "diagnostic: single-layer (all-P12) Lamé, isolates the P12/P6 pairing from the P6/P6 layers"]
fn lame_single_p12_layer_pressure_spaces() {
    for formulation in
        [C1Formulation::Displacement, C1Formulation::MixedNodalPressure, C1Formulation::MixedElementPressure]
    {
        for nu in [0.3, 0.49, 0.4999, 0.5] {
            if nu == 0.5 && formulation == C1Formulation::Displacement {
                continue;
            }
            for n_phi in [16, 32, 64] {
                let (e, dv) = lame_c1(n_phi, 1, nu, formulation);
                eprintln!("single layer {formulation:?} ν={nu} n_phi={n_phi}: max|Δu_r|/u_i={e:.3e} |ΔV|/V={dv:.3e}");
            }
        }
    }
}
