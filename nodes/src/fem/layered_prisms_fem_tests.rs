//! Elasticity on layered prism meshes: the collapsed tetrahedron, the patch test through
//! transitions, the Lamé cylinder layer study, and material averaging in collapsed prisms.

use super::tests::{block, cylinders, uniform};
use super::*;
use crate::fem::elasticity::{
    displacement_element_matrix, prescribe_nodes, solve_elasticity, ElasticityParams, Formulation, Moduli,
    PrescribedComponent,
};
use crate::fem::voxel_materials::scan_convert_materials;
use crate::{Volume, VoxelData};

#[test]
fn a_doubly_collapsed_prism_is_exactly_the_linear_tetrahedron() {
    let (a0, a1, b, c) = ([0.1, 0.0, 0.0], [0.0, 0.2, 1.3], [1.2, 0.1, 0.3], [0.2, 1.1, 0.4]);
    let x = [a0, b, c, a1, b, c];
    let rule = PrismRule::new(2, 2).unwrap();
    let k = displacement_element_matrix(&x, 5000.0, 0.3, &rule).unwrap();
    // Condense the 6 local nodes onto the 4 distinct ones (what assembly does).
    let map = [0usize, 2, 3, 1, 2, 3];
    let mut kc = [[0.0; 12]; 12];
    for a in 0..6 {
        for bb in 0..6 {
            for i in 0..3 {
                for j in 0..3 {
                    kc[3 * map[a] + i][3 * map[bb] + j] += k[(3 * a + i) * 18 + 3 * bb + j];
                }
            }
        }
    }
    // Linear tetrahedron (a0, a1, b, c): constant barycentric gradients g_i, K = V·BᵀCB.
    let pts = [a0, a1, b, c];
    let e = [sub(pts[1], pts[0]), sub(pts[2], pts[0]), sub(pts[3], pts[0])];
    let vol6 = dot(e[0], cross(e[1], e[2]));
    let mut g = [[0.0; 3]; 4];
    g[1] = cross(e[1], e[2]).map(|v| v / vol6);
    g[2] = cross(e[2], e[0]).map(|v| v / vol6);
    g[3] = cross(e[0], e[1]).map(|v| v / vol6);
    g[0] = [0, 1, 2].map(|d| -(g[1][d] + g[2][d] + g[3][d]));
    let m = Moduli::new(5000.0, 0.3);
    let (lam, mu, v) = (m.lame_lambda_mpa, m.shear_mpa, vol6 / 6.0);
    let mut max_err: f64 = 0.0;
    for a in 0..4 {
        for bb in 0..4 {
            for i in 0..3 {
                for j in 0..3 {
                    let mut t = lam * g[a][i] * g[bb][j] + mu * g[a][j] * g[bb][i];
                    if i == j {
                        t += mu * dot(g[a], g[bb]);
                    }
                    max_err = max_err.max((v * t - kc[3 * a + i][3 * bb + j]).abs());
                }
            }
        }
    }
    assert!(vol6 > 0.0 && max_err < 1e-12 * kc[0][0].abs(), "{max_err}");
    assert!((PrismValues::new(&x, &rule).unwrap().volume() - v).abs() < 1e-14);
}

#[test]
fn patch_test_reproduces_linear_fields_through_collapsed_prisms() {
    let (skin, skull, tris) = block(4);
    // 1 + ⌊(i + j)/2⌋: columns (1, 1, 2) are tetrahedra, (1, 2, 2) pyramids.
    let counts: Vec<u32> = (0..25).map(|v| 1 + ((v % 5 + v / 5) / 2) as u32).collect();
    let lp = layered_prisms_with_counts(&skin, &skull, &tris, counts, &uniform(1)).unwrap();
    assert!(lp.n_pyramids > 0 && lp.n_tetrahedra > 0);
    let a = [[0.010, -0.004, 0.007], [0.003, 0.012, -0.006], [-0.005, 0.002, 0.009]];
    let c = [0.1, -0.2, 0.05];
    let field =
        |p: [f64; 3]| -> [f64; 3] { std::array::from_fn(|i| c[i] + (0..3).map(|j| a[i][j] * p[j]).sum::<f64>()) };
    let on_rim = |v: usize| [v % 5, v / 5].iter().any(|&c| c == 0 || c == 4);
    let mut fixed: Vec<u32> = (0..25).filter(|&v| on_rim(v)).flat_map(|v| strip_nodes(&lp, v)).collect();
    fixed.extend((0..25).flat_map(|v| [lp.skull_node(v), lp.skin_node(v)]));
    fixed.sort_unstable();
    fixed.dedup();
    let free_touching_collapsed = lp
        .mesh
        .prisms
        .iter()
        .filter(|p| (0..3).any(|i| p[i] == p[i + 3]))
        .any(|p| p.iter().any(|n| fixed.binary_search(n).is_err()));
    assert!(free_touching_collapsed, "the test must exercise collapsed prisms at free nodes");
    let disp: Vec<[f64; 3]> = fixed.iter().map(|&i| field(lp.mesh.nodes[i as usize])).collect();
    let pres = prescribe_nodes(&fixed, &disp).unwrap();
    for (formulation, nu) in [(Formulation::Displacement, 0.3), (Formulation::MixedConstantPressure, 0.4999)] {
        let mut mesh = lp.mesh.clone();
        mesh.poisson_ratio.iter_mut().for_each(|v| *v = nu);
        let sol = solve_elasticity(&mesh, &pres, &ElasticityParams { formulation, ..Default::default() }).unwrap();
        for (i, u) in sol.displacement_mm.iter().enumerate() {
            let e = field(mesh.nodes[i]);
            assert!((0..3).all(|d| (u[d] - e[d]).abs() < 1e-9), "{formulation:?} node {i}: {u:?} vs {e:?}");
        }
        let tr = a[0][0] + a[1][1] + a[2][2];
        for (dv, v) in sol.volume_change_mm3.iter().zip(&sol.volume_mm3) {
            assert!((dv / v - tr).abs() < 1e-9);
        }
    }
}

fn strip_nodes(lp: &LayeredPrisms, v: usize) -> impl Iterator<Item = u32> {
    lp.first_node[v]..=lp.skin_node(v)
}

/// Plane-strain Lamé cylinder r ∈ [1, 2] mm with `u_r(1) = 0.01` mm prescribed on the skull
/// side. Returns (max |u_r − exact| / u_i over all nodes, |ΔV|/V).
fn lame(lp: &LayeredPrisms, nu: f64, formulation: Formulation) -> (f64, f64) {
    let (ui, ri, ro) = (0.01, 1.0, 2.0);
    let (a, b) = if nu == 0.5 {
        (0.0, ui * ri)
    } else {
        let a = ui / (ri + ro * ro / ((1.0 - 2.0 * nu) * ri));
        (a, a * ro * ro / (1.0 - 2.0 * nu))
    };
    let mut mesh = lp.mesh.clone();
    mesh.poisson_ratio.iter_mut().for_each(|v| *v = nu);
    let mut pres: Vec<PrescribedComponent> =
        (0..mesh.n_nodes() as u32).map(|n| PrescribedComponent { node: n, component: 2, value_mm: 0.0 }).collect();
    for v in 0..lp.layers.len() {
        let n = lp.skull_node(v);
        let p = mesh.nodes[n as usize];
        let r = p[0].hypot(p[1]);
        for c in 0..2 {
            pres.push(PrescribedComponent { node: n, component: c as u8, value_mm: ui * p[c] / r });
        }
    }
    let sol = solve_elasticity(&mesh, &pres, &ElasticityParams { formulation, ..Default::default() }).unwrap();
    let mut err = 0.0_f64;
    for (p, u) in mesh.nodes.iter().zip(&sol.displacement_mm) {
        let r = p[0].hypot(p[1]);
        err = err.max(((u[0] * p[0] + u[1] * p[1]) / r - (a * r + b / r)).abs() / ui);
    }
    (err, sol.relative_volume_change())
}

/// Uniform 1-, 2-, 4-layer and an adaptive (2..4, with transitions) mesh of the Lamé cylinder.
fn lame_meshes(n_phi: usize) -> Vec<(String, LayeredPrisms)> {
    lame_meshes_scaled(n_phi, 1)
}

/// As [`lame_meshes`] with every count multiplied by `k`; only the adaptive mesh for `k > 1`.
fn lame_meshes_scaled(n_phi: usize, k: u32) -> Vec<(String, LayeredPrisms)> {
    let (skin, skull, tris) = cylinders(n_phi, 1, 0.25, true, |_, _| 1.0, |_, _| 2.0);
    let uniform_counts: &[u32] = if k == 1 { &[1, 2, 4, 8] } else { &[] };
    let mut out: Vec<(String, LayeredPrisms)> = uniform_counts
        .iter()
        .map(|&n| (format!("uniform {n}"), layered_prisms(&skin, &skull, &tris, &uniform(n)).unwrap()))
        .collect();
    // Four sectors 2, 4, 2, 3 layers: the 2 → 4 jumps need smoothing.
    let counts: Vec<u32> = (0..skin.len()).map(|v| k * [2, 4, 2, 3][4 * (v % n_phi) / n_phi]).collect();
    let name = format!("adaptive {}..{}", 2 * k, 4 * k);
    out.push((name, layered_prisms_with_counts(&skin, &skull, &tris, counts, &uniform(1)).unwrap()));
    out
}

#[test]
fn lame_cylinder_converges_with_layers_and_transitions_stay_within_a_percent() {
    let meshes = lame_meshes(32);
    let adaptive = &meshes[4].1;
    assert!(adaptive.smoothing_passes > 0 && adaptive.n_pyramids > 0 && adaptive.n_tetrahedra > 0);
    // Uniform layers: the max nodal error falls ≈ h² (measured ×3.1 per halving for 1 → 2 → 4).
    let e: Vec<f64> = meshes.iter().map(|(_, m)| lame(m, 0.3, Formulation::Displacement).0).collect();
    eprintln!(
        "Lamé ν = 0.3 displacement: uniform 1/2/4/8 = {:.3e} {:.3e} {:.3e} {:.3e}, adaptive 2..4 = {:.3e}",
        e[0], e[1], e[2], e[3], e[4]
    );
    assert!(e[0] > 2.5 * e[1] && e[1] > 2.5 * e[2] && e[2] > 2.0 * e[3], "{e:?}");
    // Compressible: the transitions pollute a little; the adaptive mesh (2 layers at its coarsest)
    // stays within 25 % of the uniform 2-layer error (measured +10 %).
    assert!(e[4] < 1.25 * e[1], "{e:?}");
    // Near incompressibility the pyramids and tetrahedra, one pressure each (the P1/P0 pairing,
    // over-constrained on tetrahedra), dominate: ≈ 1 % of u_i where uniform meshes reach 1e-5,
    // falling only ≈ 1.6–1.9× when all counts double (see the ignored table). Volume is still
    // conserved element by element at ν = 0.5.
    for nu in [0.45, 0.49, 0.5] {
        let (e, dv) = lame(adaptive, nu, Formulation::MixedConstantPressure);
        eprintln!("Lamé ν = {nu} mixed, adaptive 2..4: {e:.3e}, |ΔV|/V = {dv:.3e}");
        assert!(e < 1.5e-2, "ν = {nu}: {e}");
        if nu == 0.5 {
            assert!(dv < 1e-10, "{dv}");
        }
    }
}

/// Prints the table, then asserts what it shows (measured values in the comments):
/// - uniform layers at n_phi = 64, every case with ν < 0.5: the error falls at ≥ 1.5 per layer
///   doubling for 1 → 2 → 4 (measured 1.65–1.89; the radial h² rate, below 2 because the fixed
///   circumferential error is not refined; 4 → 8 flattens towards that floor, at n_phi = 32 to
///   1.24, and is not asserted);
/// - adaptive meshes, displacement form: the pyramids and tetrahedra lock, the ν = 0.49 error
///   is ≥ 3× the ν = 0.3 one (measured 5.8–9.6×), and the mixed form at ν = 0.49 is ≥ 2× better
///   (measured 3.6–6.4×);
/// - adaptive meshes, mixed form at ν ≥ 0.49: the transitions (one pressure per element)
///   dominate, the error is ≥ 50× the uniform 4-layer one (measured 140–1650×) and falls only
///   1.2–2.8× when all counts double (measured 1.41–2.16, below the 4× of second order);
/// - ν = 0.5 mixed: |ΔV|/V < 1e-15 on every mesh (measured ≤ 1.6e-18).
#[test]
#[ignore = "layer convergence table (~10 s); run with --ignored --nocapture"]
fn lame_layer_convergence_table() {
    use Formulation::{Displacement, MixedConstantPressure};
    // (n_phi, ν, formulation, mesh name) → (max|Δu_r|/u_i, |ΔV|/V).
    let mut table = vec![];
    for n_phi in [32, 64] {
        let mut meshes = lame_meshes(n_phi);
        meshes.extend(lame_meshes_scaled(n_phi, 2));
        for (nu, formulation) in [
            (0.3, Displacement),
            (0.45, Displacement),
            (0.49, Displacement),
            (0.45, MixedConstantPressure),
            (0.49, MixedConstantPressure),
            (0.5, MixedConstantPressure),
        ] {
            for (name, m) in &meshes {
                let (e, dv) = lame(m, nu, formulation);
                eprintln!(
                    "n_phi={n_phi} ν={nu:<5} {formulation:?} {name:<13}: max|Δu_r|/u_i = {e:.3e}, |ΔV|/V = {dv:.3e}"
                );
                table.push((n_phi, nu, formulation, name.clone(), (e, dv)));
            }
        }
    }
    let at = |n_phi: usize, nu: f64, f: Formulation, name: &str| {
        table.iter().find(|r| r.0 == n_phi && r.1 == nu && r.2 == f && r.3 == name).unwrap().4
    };
    let err = |n_phi, nu, f, name| at(n_phi, nu, f, name).0;
    for (nu, f) in [(0.3, Displacement), (0.45, Displacement), (0.49, Displacement)]
        .into_iter()
        .chain([(0.45, MixedConstantPressure), (0.49, MixedConstantPressure)])
    {
        let e: Vec<f64> = ["uniform 1", "uniform 2", "uniform 4"].map(|m| err(64, nu, f, m)).to_vec();
        let rates: Vec<f64> = e.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        assert!(rates.iter().all(|&r| r >= 1.5), "n_phi=64 ν={nu} {f:?}: layer rates {rates:?} ({e:?})");
    }
    for n_phi in [32, 64] {
        for adaptive in ["adaptive 2..4", "adaptive 4..8"] {
            let (soft, hard) = (err(n_phi, 0.3, Displacement, adaptive), err(n_phi, 0.49, Displacement, adaptive));
            assert!(hard >= 3.0 * soft, "n_phi={n_phi} {adaptive}: displacement ν=0.49 {hard} vs ν=0.3 {soft}");
            let mixed = err(n_phi, 0.49, MixedConstantPressure, adaptive);
            assert!(hard >= 2.0 * mixed, "n_phi={n_phi} {adaptive}: ν=0.49 displacement {hard} vs mixed {mixed}");
        }
        for nu in [0.49, 0.5] {
            let uniform = err(n_phi, nu, MixedConstantPressure, "uniform 4");
            let (coarse, fine) = (
                err(n_phi, nu, MixedConstantPressure, "adaptive 2..4"),
                err(n_phi, nu, MixedConstantPressure, "adaptive 4..8"),
            );
            assert!(coarse >= 50.0 * uniform, "n_phi={n_phi} ν={nu}: adaptive {coarse} vs uniform 4 {uniform}");
            let ratio = coarse / fine;
            assert!((1.2..=2.8).contains(&ratio), "n_phi={n_phi} ν={nu}: adaptive 2..4 → 4..8 falls {ratio}×");
        }
    }
    for r in table.iter().filter(|r| r.1 == 0.5) {
        assert!(r.4 .1 < 1e-15, "n_phi={} {}: |ΔV|/V = {}", r.0, r.3, r.4 .1);
    }
}

#[test]
fn materials_are_averaged_inside_collapsed_prisms() {
    let (skin, skull, tris) = cylinders(12, 3, 30.0, false, |phi, _| 40.0 + 4.0 * phi, |_, _| 60.0);
    let p = LayeredPrismParams { mode: LayerMode::Adaptive, ..Default::default() };
    let mut lp = layered_prisms(&skin, &skull, &tris, &p).unwrap();
    assert!(lp.n_pyramids > 0);
    // E linear in position, read at the voxel centres.
    let f = |q: [f64; 3]| 2000.0 + 10.0 * q[0] + 5.0 * q[1] + 20.0 * q[2];
    // The mesh's 10 mm z slices hold five 2 mm voxel layers; the z origin centres them in each
    // slice (1.001, 3.001, …, 9.001), so that the voxel mean is not shifted in z by up to ½ voxel
    // — the scan conversion's own resolution limit, which would hide the shift looked for below.
    let (dims, h, o) = ([95, 70, 18], 1.0, [-30.0, -5.0, -0.999]);
    let mut e = vec![0f32; dims[0] * dims[1] * dims[2]];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                e[i + dims[0] * (j + dims[1] * k)] =
                    f([o[0] + i as f64, o[1] + j as f64, o[2] + 2.0 * k as f64]) as f32;
            }
        }
    }
    let ev = Volume { dims, spacing_mm: [h, h, 2.0], origin_mm: o, data: VoxelData::F32(e) };
    let nu = Volume { data: VoxelData::F32(vec![0.4; dims[0] * dims[1] * dims[2]]), ..ev.clone() };
    let s = scan_convert_materials(&mut lp.mesh, &ev, &nu).unwrap();
    // Every prism, pyramids and tetrahedra included, holds voxel centres (they are ≈ 9 × 10 × 4 mm).
    assert_eq!(s.prisms_by_voxels, lp.mesh.n_prisms(), "{s:?}");
    let rule = PrismRule::new(2, 2).unwrap();
    let mut offset = 0.0;
    for (k, pr) in lp.mesh.prisms.iter().enumerate() {
        let x = pr.map(|n| lp.mesh.nodes[n as usize]);
        let got = lp.mesh.youngs_modulus_pa[k];
        // A P6 prism lies in the convex hull of its nodes, where the linear E is bracketed by
        // its node values: a centre claimed from outside the hull could break this.
        let fs = x.map(f);
        let (lo, hi) = fs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(got > lo && got < hi, "prism {k}: E = {got} outside the node range {lo}..{hi}");
        // E at the volume centroid (exact P6 quadrature): the continuous average of a linear E.
        let pv = PrismValues::new(&x, &rule).unwrap();
        let mut c = [0.0; 3];
        for (n, w) in pv.values.iter().zip(&pv.jxw) {
            for a in 0..6 {
                for d in 0..3 {
                    c[d] += w * n[a] * x[a][d] / pv.volume();
                }
            }
        }
        offset += (got - f(c)) / lp.mesh.n_prisms() as f64;
    }
    // Boundary voxels fall in or out with either sign, so the mean offset stays small; taking
    // voxel corners for centres (a half-voxel shift) would add 10·½ + 5·½ + 20·1 = 27.5 Pa.
    eprintln!("mean E offset from the centroid value: {offset:.3} Pa");
    assert!(offset.abs() < 3.0, "{offset}");
}
