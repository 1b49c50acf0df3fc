//! Unit tests of the expression module: fall-off values, mirror symmetry, load integration, FACS
//! and emotion tables, jaw rotation, the superposition kernel and FEM linearity under loads.

use super::default_set::{mirror_muscle, phantom_muscles};
use super::emotions::default_emotions;
use super::facs::default_facs;
use super::force::{raised_cosine, LongitudinalWeight, SinePower, SkinSurface};
use super::jaw::JawRotation;
use super::muscles::{parse_muscles, Muscle, MuscleKind, MuscleSet};
use super::superpose::{superpose_into, superpose_naive, FieldBasis};
use crate::fem::elasticity::{ElasticModel, ElasticityParams, Formulation, Moduli};
use crate::fem::shell::{bottom_and_top_nodes, cylinder_shell, CylinderShellParams};
use crate::phantom::{head_phantom, PhantomParams};
use std::f64::consts::PI;

fn linear(name: &str, skull: [f64; 3], skin: [f64; 3], width: f64) -> Muscle {
    Muscle {
        name: name.into(),
        kind: MuscleKind::Linear,
        skull_mm: skull,
        skin_mm: skin,
        width_mm: width,
        shape_k: 1.0,
        stress_pa: 40.0,
    }
}

/// A bumpy surface y = f(x², z) on a grid exactly symmetric about x = 0 (x = (i − n/2)·h).
fn symmetric_surface(n: usize, h: f64) -> SkinSurface {
    let mut positions = vec![];
    for j in 0..=n {
        for i in 0..=n {
            let x = (i as f64 - n as f64 / 2.0) * h;
            let z = (j as f64 - n as f64 / 2.0) * h;
            positions.push([x, -80.0 + 0.004 * x * x + 3.0 * (0.05 * z).sin(), z]);
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut triangles = vec![];
    for j in 0..n {
        for i in 0..n {
            // Split each cell along the diagonal that mirrors onto its mirror cell's diagonal.
            if (i < n / 2) == (j % 2 == 0) {
                triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            } else {
                triangles.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
                triangles.push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    }
    SkinSurface { nodes: vec![], positions_mm: positions, triangles }
}

#[test]
fn raised_cosine_and_sine_power_take_their_analytic_values() {
    // Spec §25.6: Ψ(0) = 1, Ψ(ω/2) = 0.5, Ψ(ω) = 0, Ψ = 0 beyond ω.
    assert_eq!(raised_cosine(0.0, 8.0), 1.0);
    assert!((raised_cosine(4.0, 8.0) - 0.5).abs() < 1e-15);
    assert_eq!(raised_cosine(8.0, 8.0), 0.0);
    assert_eq!(raised_cosine(9.0, 8.0), 0.0);
    let t = SinePower;
    assert!((t.weight(0.5, 1.0) - 1.0).abs() < 1e-15);
    assert_eq!(t.weight(0.0, 1.0), 0.0);
    assert_eq!(t.weight(1.0, 1.0), 0.0);
    assert_eq!(t.weight(-0.1, 1.0), 0.0);
    for e in [0.1, 0.3, 0.77] {
        // k = 2 is the legible fragment ½(sin(2πε − π/2) + 1) of eq. 7.8.
        assert!((t.weight(e, 2.0) - 0.5 * ((2.0 * PI * e - PI / 2.0).sin() + 1.0)).abs() < 1e-14);
        // k > 1 narrows: smaller weight off the peak.
        assert!(t.weight(e, 3.0) < t.weight(e, 1.0));
    }
}

#[test]
fn traction_at_analytic_points_of_a_flat_skin() {
    // Flat skin in the plane y = 0 (normal ±y); fibre along +z from (0, 0, 0) to (0, 0, 40).
    let s = symmetric_surface(40, 1.0);
    let flat = SkinSurface { positions_mm: s.positions_mm.iter().map(|p| [p[0], 0.0, p[2] + 20.0]).collect(), ..s };
    let m = linear("m", [0.0, 0.0, 0.0], [0.0, 0.0, 40.0], 6.0);
    let t = flat.traction_pa(&m, &SinePower).unwrap();
    for (p, v) in flat.positions_mm.iter().zip(&t) {
        let (eps, gamma) = (p[2] / 40.0, p[0].abs());
        let expect = if eps > 0.0 && eps < 1.0 && gamma < 6.0 {
            -40.0 * (PI * eps).sin() * 0.5 * ((PI * gamma / 6.0).cos() + 1.0)
        } else {
            0.0
        };
        assert!(v[0].abs() < 1e-12 && v[1].abs() < 1e-12, "traction off the fibre direction at {p:?}: {v:?}");
        assert!((v[2] - expect).abs() < 1e-12, "at {p:?}: {} vs {expect}", v[2]);
    }
    // (x = 3, z = 10): ε = 1/4, γ = ω/2 → −40 · sin(π/4) · 0.5.
    let k = flat.positions_mm.iter().position(|p| p[0] == 3.0 && p[2] == 10.0).unwrap();
    assert!((t[k][2] + 40.0 * (PI / 4.0).sin() * 0.5).abs() < 1e-12);
}

#[test]
fn consistent_nodal_forces_integrate_the_traction() {
    let s = symmetric_surface(10, 2.0);
    let flat = SkinSurface { positions_mm: s.positions_mm.iter().map(|p| [p[0], 0.0, p[2]]).collect(), ..s };
    // Linear traction t = (0, 0, a + b x): ∫ over the 20 × 20 mm square = a · 400 mm² (x odd).
    let t: Vec<[f64; 3]> = flat.positions_mm.iter().map(|p| [0.0, 0.0, 5.0 + 0.3 * p[0]]).collect();
    let f = flat.nodal_forces_n(&t).unwrap();
    let total: f64 = f.iter().map(|v| v[2]).sum();
    assert!((total - 5.0 * 400.0 * 1e-6).abs() < 1e-15, "{total}");
    let moment: f64 = f.iter().zip(&flat.positions_mm).map(|(v, p)| v[2] * p[0]).sum();
    // ∫ x (a + b x) dA = b ∫ x² dA = 0.3 · 20 · (2 · 10³ / 3); exact for linear fields.
    assert!((moment - 0.3 * 20.0 * 2000.0 / 3.0 * 1e-6).abs() < 1e-13, "{moment}");
}

#[test]
fn mirror_muscles_on_a_mirror_symmetric_mesh_give_mirrored_forces() {
    let s = symmetric_surface(40, 2.5);
    let n = 41;
    let mirror_of = |k: usize| (k / n) * n + (n - 1 - k % n);
    let muscles = [
        linear("zm_l", [40.0, -50.0, -10.0], [15.0, -82.0, -35.0], 10.0),
        // A midline muscle is its own mirror image.
        linear("procerus", [0.0, -60.0, 10.0], [0.0, -82.0, 30.0], 8.0),
        Muscle {
            name: "oo".into(),
            kind: MuscleKind::Sphincter { semi_axes_mm: [22.0, 10.0] },
            skull_mm: [0.0, -50.0, -20.0],
            skin_mm: [0.0, -80.0, -20.0],
            width_mm: 12.0,
            shape_k: 1.0,
            stress_pa: 40.0,
        },
    ];
    for m in &muscles {
        let r = mirror_muscle(m, 0.0, "mirror");
        let fl = s.muscle_forces_n(m).unwrap();
        let fr = s.muscle_forces_n(&r).unwrap();
        let scale = fl.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
        assert!(scale > 0.0, "{} loads nothing", m.name);
        let loaded = fl.iter().filter(|v| v.iter().any(|x| *x != 0.0)).count();
        assert!(loaded > 20, "{} loads only {loaded} vertices", m.name);
        for k in 0..fl.len() {
            let (a, b) = (fl[k], fr[mirror_of(k)]);
            let err = (a[0] + b[0]).abs().max((a[1] - b[1]).abs()).max((a[2] - b[2]).abs());
            assert!(err <= 1e-12 * scale, "{}: vertex {k}: {a:?} vs mirrored {b:?}", m.name);
        }
    }
}

fn phantom_landmarks() -> crate::Landmarks {
    let p = PhantomParams { dims: [16, 16, 16], spacing_mm: [10.0; 3], ..Default::default() };
    head_phantom(&p).unwrap().landmarks
}

#[test]
fn default_set_is_mirror_symmetric_and_round_trips_through_ron() {
    let lm = phantom_landmarks();
    for side in ['l', 'r'] {
        let ch = lm.get(&format!("cheilion_{side}")).unwrap();
        let zy = lm.get(&format!("zygion_{side}")).unwrap();
        let s = if side == 'l' { 1.0 } else { -1.0 };
        // Mouth corner about 24 mm lateral, between the lips; zygion on the arch (x ≈ 62 mm).
        assert!((s * ch[0] - 24.0).abs() < 1e-9 && ch[1] < -70.0 && ch[2] < -55.0 && ch[2] > -70.0, "{ch:?}");
        assert!(s * zy[0] > 55.0 && s * zy[0] < 70.0, "{zy:?}");
    }
    let set = phantom_muscles(&lm).unwrap();
    assert_eq!(set.muscles.len(), 33);
    for m in set.muscles.iter().filter(|m| m.name.ends_with("_l")) {
        let r = set.get(&format!("{}_r", m.name.trim_end_matches("_l"))).unwrap();
        assert_eq!(mirror_muscle(m, 0.0, &r.name), *r);
    }
    let back = parse_muscles(&set.to_ron()).unwrap();
    assert_eq!(back, set);
    // The shipped file is this set.
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/../graphs/muscles_phantom.ron");
    if std::env::var_os("FACEFLOW_WRITE_MUSCLES").is_some() {
        std::fs::write(
            shipped,
            format!(
                "// Default phantom muscles (nodes/src/expression/default_set.rs); edit freely.\n{}\n",
                set.to_ron()
            ),
        )
        .unwrap();
    }
    assert_eq!(super::muscles::read_muscles(shipped).unwrap(), set, "regenerate with FACEFLOW_WRITE_MUSCLES=1");
}

#[test]
fn muscle_files_reject_bad_values_duplicates_and_unknown_fields() {
    let good = "MuscleSet(muscles: [(name: \"a\", kind: Linear, skull_mm: (0.0, 0.0, 0.0), skin_mm: (0.0, 0.0, 10.0), width_mm: 5.0, shape_k: 1.0, stress_pa: 10.0)])";
    assert_eq!(parse_muscles(good).unwrap().muscles.len(), 1);
    let cases = [
        (good.replace("width_mm: 5.0", "width_mm: 0.0"), "width_mm"),
        (good.replace("shape_k: 1.0", "shape_k: -1.0"), "shape_k"),
        (good.replace("stress_pa: 10.0", "stress_pa: -1.0"), "stress_pa"),
        (good.replace("(0.0, 0.0, 10.0)", "(0.0, 0.0, 0.0)"), "coincide"),
        (good.replace("shape_k: 1.0,", "shape_k: 1.0, colour: 3,"), "colour"),
        (good.replace("\"a\"", "\"A b\""), "snake_case"),
        (good.replace("Linear", "Sphincter(semi_axes_mm: (0.0, 3.0))"), "semi_axes_mm"),
    ];
    for (text, needle) in cases {
        let e = parse_muscles(&text).unwrap_err().to_string();
        assert!(e.contains(needle), "{needle}: {e}");
    }
    let m: MuscleSet = parse_muscles(good).unwrap();
    let twice = MuscleSet { muscles: vec![m.muscles[0].clone(), m.muscles[0].clone()] };
    assert!(twice.validate().unwrap_err().to_string().contains("defined twice"));
}

#[test]
fn facs_and_emotion_tables_hold_the_thesis_content() {
    let facs = default_facs();
    facs.validate().unwrap();
    let au = |n| facs.by_number(n).unwrap();
    let has = |n, m: &str| au(n).muscles.contains_key(m);
    assert_eq!(au(12).name, "lip_corner_puller");
    assert!(has(12, "zygomaticus_major_l") && has(12, "zygomaticus_major_r") && au(12).muscles.len() == 2);
    assert!(has(1, "frontalis_medial_l") && has(2, "frontalis_lateral_r"));
    assert!(has(4, "corrugator_l") && has(4, "procerus"));
    assert!(has(15, "depressor_anguli_oris_l") && has(16, "depressor_labii_inferioris_r") && has(17, "mentalis"));
    assert!(has(20, "risorius_l") && has(14, "buccinator_r") && has(23, "orbicularis_oris"));
    assert!(au(26).jaw_deg > 0.0 && au(26).muscles.is_empty());
    assert!(
        has(5, "levator_palpebrae_l")
            && has(6, "orbicularis_oculi_orbital_r")
            && has(7, "orbicularis_oculi_palpebral_l")
    );
    facs.check_muscles(&phantom_muscles(&phantom_landmarks()).unwrap()).unwrap();

    let emo = default_emotions();
    emo.validate().unwrap();
    assert_eq!(emo.names(), ["surprise", "fear", "anger", "disgust", "sadness", "happiness"]);
    // Fear, the high-confidence row: AU1 50, AU2 10, AU4 80, AU5 60, AU15 30, AU20 10, AU26 30.
    let fear = &emo.get("fear").unwrap().action_units;
    let expect = [
        ("inner_brow_raiser", 50.0),
        ("outer_brow_raiser", 10.0),
        ("brow_lowerer", 80.0),
        ("upper_lid_raiser", 60.0),
        ("lip_corner_depressor", 30.0),
        ("lip_stretcher", 10.0),
        ("jaw_drop", 30.0),
    ];
    assert_eq!(fear.len(), expect.len());
    for (k, v) in expect {
        assert_eq!(fear[k], v, "{k}");
    }
    let names: Vec<String> = facs.action_units.iter().map(|a| a.name.clone()).collect();
    let w = emo.get("fear").unwrap().weights(&names, 2.0);
    // Every unit of Table 7.2 is in the default table now (AU5–7 included).
    assert!(w.missing.is_empty(), "{:?}", w.missing);
    assert!(w.weights.contains(&("brow_lowerer".into(), 1.6)) && w.weights.contains(&("upper_lid_raiser".into(), 1.2)));
    for e in emo.names() {
        assert!(emo.get(e).unwrap().weights(&names, 1.0).missing.is_empty(), "{e} lacks units");
    }
    let without_eyes: Vec<String> = names.iter().filter(|n| !n.contains("lid")).cloned().collect();
    assert_eq!(emo.get("fear").unwrap().weights(&without_eyes, 1.0).missing, ["upper_lid_raiser"]);
}

#[test]
fn jaw_rotation_opens_the_mouth_by_the_angle() {
    let (cl, cr) = ([50.0, 4.0, -12.0], [-50.0, 4.0, -12.0]);
    let theta = 10f64.to_radians();
    let j = JawRotation::new(cl, cr, theta).unwrap();
    let chin = [0.0, -95.0, -100.0];
    let u = j.displacements_mm(&[chin, cl, cr]);
    let lever = ((chin[1] - 4.0f64).powi(2) + (chin[2] + 12.0f64).powi(2)).sqrt();
    let mag = (u[0][0].powi(2) + u[0][1].powi(2) + u[0][2].powi(2)).sqrt();
    assert!((mag - 2.0 * (theta / 2.0).sin() * lever).abs() < 1e-9, "{mag}");
    assert!(u[0][2] < 0.0 && u[0][1] > 0.0, "chin moves down and back: {:?}", u[0]);
    assert!(u[1].iter().chain(&u[2]).all(|x| x.abs() < 1e-12), "the condyles stay");
    assert!(JawRotation::new(cl, cl, theta).is_err());
    assert!(JawRotation::new(cl, cr, 1.0).is_err());
}

/// A deterministic pseudo-random sequence in [−1, 1).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

#[test]
fn the_blocked_kernel_equals_the_naive_sum() {
    let (n, k) = (5003, 7);
    let mut s = 1;
    let rest: Vec<[f64; 3]> = (0..n).map(|_| [lcg(&mut s), lcg(&mut s), lcg(&mut s)]).collect();
    let fields: Vec<Vec<[f64; 3]>> =
        (0..k).map(|_| (0..n).map(|_| [lcg(&mut s), lcg(&mut s), lcg(&mut s)]).collect()).collect();
    let mut w: Vec<f64> = (0..k).map(|_| lcg(&mut s)).collect();
    w[3] = 0.0;
    let naive = superpose_naive(&rest, &fields, &w);
    let flat_rest: Vec<f64> = rest.iter().flatten().copied().collect();
    let flat: Vec<f64> = fields.iter().flatten().flatten().copied().collect();
    let mut out = vec![0.0; 3 * n];
    superpose_into(&flat_rest, &flat, &w, &mut out).unwrap();
    for (a, b) in out.chunks(3).zip(&naive) {
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() < 1e-14, "{} vs {}", a[c], b[c]);
        }
    }
    let basis = FieldBasis {
        names: (0..k).map(|i| format!("f{i}")).collect(),
        rest_mm: rest,
        displacements_mm: flat,
        ..Default::default()
    };
    basis.validate().unwrap();
    assert!(basis.weight_vector(&[("nope".into(), 1.0)]).unwrap_err().to_string().contains("f0, f1"));
    assert!(superpose_into(&flat_rest, &basis.displacements_mm[1..], &w, &mut out).is_err());
}

#[test]
fn loaded_solves_are_linear_and_match_lame_under_outer_pressure() {
    // Plane strain (u_z = 0 everywhere), inner surface fixed, pressure p on the outer surface:
    // u(r) = A (r − r_i²/r), A = −p / (2(λ + G) + 2G r_i²/r_o²).
    let sp = CylinderShellParams { n_phi: 96, n_layers: 6, n_z: 1, poisson_ratio: 0.3, ..Default::default() };
    let mesh = cylinder_shell(&sp).unwrap();
    let (inner, _) = bottom_and_top_nodes(&mesh);
    let mut pres: Vec<(u32, u8)> = inner.iter().flat_map(|&n| (0..2).map(move |c| (n, c))).collect();
    pres.extend((0..mesh.nodes.len() as u32).map(|n| (n, 2)));
    pres.sort_unstable();
    let params = ElasticityParams { formulation: Formulation::Displacement, ..Default::default() };
    let model = ElasticModel::new(&mesh, &pres, &params).unwrap();
    let zeros = vec![0.0; pres.len()];
    let skin = SkinSurface::of_prisms(&mesh).unwrap();
    let p_pa = 10.0;
    let t: Vec<[f64; 3]> = skin
        .positions_mm
        .iter()
        .map(|x| {
            let r = x[0].hypot(x[1]);
            [-p_pa * x[0] / r, -p_pa * x[1] / r, 0.0]
        })
        .collect();
    let f = skin.scatter(&skin.nodal_forces_n(&t).unwrap(), mesh.nodes.len()).unwrap();
    let sol = model.solve_with_forces(&zeros, &f).unwrap();
    let m = Moduli::new(sp.youngs_modulus_pa, sp.poisson_ratio);
    let (ri, ro) = (sp.r_inner_mm, sp.r_outer_mm);
    let a = -p_pa * 1e-6 / (2.0 * (m.lame_lambda_mpa + m.shear_mpa) + 2.0 * m.shear_mpa * ri * ri / (ro * ro));
    let exact_o = a * (ro - ri * ri / ro);
    let err = mesh
        .nodes
        .iter()
        .zip(&sol.displacement_mm)
        .map(|(x, u)| {
            let r = x[0].hypot(x[1]);
            ((u[0] * x[0] + u[1] * x[1]) / r - a * (r - ri * ri / r)).abs()
        })
        .fold(0.0, f64::max);
    assert!(err < 0.01 * exact_o.abs(), "Lamé: max error {err} mm vs u(r_o) = {exact_o} mm");

    // Linearity: solve(f1 + f2) = solve(f1) + solve(f2), in one multi-RHS call.
    let mut s = 7;
    let f2: Vec<[f64; 3]> = (0..mesh.nodes.len()).map(|_| [lcg(&mut s) * 1e-4, lcg(&mut s) * 1e-4, 0.0]).collect();
    let sum: Vec<[f64; 3]> = f.iter().zip(&f2).map(|(a, b)| [a[0] + b[0], a[1] + b[1], a[2] + b[2]]).collect();
    let sols = model.solve_many_with_forces(&[(&zeros, &f), (&zeros, &f2), (&zeros, &sum)]).unwrap();
    let scale = sols[2].displacement_mm.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    for n in 0..mesh.nodes.len() {
        for c in 0..3 {
            let d = sols[0].displacement_mm[n][c] + sols[1].displacement_mm[n][c] - sols[2].displacement_mm[n][c];
            assert!(d.abs() <= 1e-9 * scale, "node {n}: {d}");
        }
    }
    assert!(model.solve_with_forces(&zeros, &f[1..]).is_err());
}

#[test]
fn mirror_muscles_on_a_mirrored_prism_mesh_give_mirrored_displacements() {
    // The shell's cell diagonals all run one way, so it is not mirror symmetric itself; its
    // mirror image M' (x → −x, prism corners 1↔2 and 4↔5 swapped to keep the orientation) is.
    // Muscle L on M and its mirror R on M' must then give mirrored fields to solver round-off.
    let sp = CylinderShellParams {
        n_phi: 64,
        n_layers: 2,
        n_z: 6,
        height_mm: 60.0,
        youngs_modulus_pa: 140.0,
        ..Default::default()
    };
    let mesh = cylinder_shell(&sp).unwrap();
    let mut mirrored = mesh.clone();
    for p in &mut mirrored.nodes {
        p[0] = -p[0];
    }
    for pr in &mut mirrored.prisms {
        pr.swap(1, 2);
        pr.swap(4, 5);
    }
    let m = linear("pull_l", [30.0, -55.0, 45.0], [12.0, -76.0, 20.0], 10.0);
    let r = mirror_muscle(&m, 0.0, "pull_r");
    let params = ElasticityParams { formulation: Formulation::Displacement, ..Default::default() };
    let solve = |mesh: &crate::fem::prism_mesh::PrismMesh, muscle: &Muscle| {
        let (bottom, _) = bottom_and_top_nodes(mesh);
        let pres: Vec<(u32, u8)> = bottom.iter().flat_map(|&n| (0..3).map(move |c| (n, c))).collect();
        let model = ElasticModel::new(mesh, &pres, &params).unwrap();
        let skin = SkinSurface::of_prisms(mesh).unwrap();
        let f = skin.scatter(&skin.muscle_forces_n(muscle).unwrap(), mesh.nodes.len()).unwrap();
        model.solve_with_forces(&vec![0.0; pres.len()], &f).unwrap().displacement_mm
    };
    let (ul, ur) = (solve(&mesh, &m), solve(&mirrored, &r));
    let scale = ul.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(scale > 1e-3, "the muscle barely moves the skin: {scale} mm");
    let err = ul
        .iter()
        .zip(&ur)
        .map(|(a, b)| (a[0] + b[0]).abs().max((a[1] - b[1]).abs()).max((a[2] - b[2]).abs()))
        .fold(0.0, f64::max);
    assert!(err <= 1e-9 * scale, "mirror error {err} mm of max {scale} mm");
}

#[test]
fn superpose_params_refuse_non_finite_weights_and_unknown_emotions() {
    use super::superpose::SuperposeParams;
    use crate::decl::Declared;
    let ok = SuperposeParams { emotion: "happiness".into(), ..Default::default() };
    assert!(ok.validate().is_ok());
    let err = |p: SuperposeParams| p.validate().unwrap_err().to_string();
    let nan = SuperposeParams { weights: [("smile".to_string(), f64::NAN)].into(), ..Default::default() };
    assert!(err(nan).contains("`weights`: weight of `smile` is NaN"));
    let unknown = SuperposeParams { emotion: "boredom".into(), ..Default::default() };
    let msg = err(unknown);
    assert!(msg.contains("`emotion`") && msg.contains("boredom") && msg.contains("happiness"), "{msg}");
    let mut table = default_emotions();
    table.emotions.push(table.emotions[0].clone());
    let msg = err(SuperposeParams { emotions: table, ..Default::default() });
    assert!(msg.contains("`emotions`") && msg.contains("defined twice"), "{msg}");
}

#[test]
fn expression_params_defaults_are_the_tables_and_survive_the_record_round_trip() {
    use super::facs::ActionUnitBasisParams;
    use super::superpose::ExpressionGridParams;
    use crate::decl::canon_record;
    let d = ActionUnitBasisParams::default();
    assert_eq!((d.muscles.muscles.len(), &d.facs, d.formulation.as_str()), (0, &default_facs(), "displacement"));
    // RON → canonical JSON → struct, as the engine reads records.
    let facs = canon_record::<super::facs::FacsTable>(&ron::to_string(&default_facs()).unwrap()).unwrap();
    let p: ActionUnitBasisParams = serde_json::from_value(
        serde_json::json!({ "muscles": { "muscles": [] }, "facs": facs, "formulation": "displacement" }),
    )
    .unwrap();
    assert_eq!(p, d);
    let set = "MuscleSet(muscles: [(name: \"m\", kind: Sphincter(semi_axes_mm: (20.0, 10.0)), skull_mm: (0.0, -50.0, 0.0), skin_mm: (0.0, -80.0, 0.0), width_mm: 8.0, shape_k: 1.0, stress_pa: 30.0)])";
    let json = canon_record::<MuscleSet>(set).unwrap();
    assert_eq!(serde_json::from_value::<MuscleSet>(json).unwrap(), parse_muscles(set).unwrap());
    let g = ExpressionGridParams::default();
    assert_eq!((g.width_px, g.columns, g.view.as_str(), g.texture.is_none()), (320, 3, "front", true));
}
