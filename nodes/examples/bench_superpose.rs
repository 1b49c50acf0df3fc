//! Benchmark of the expression pipeline (§19.8) at 30,000 skin vertices × 20 action units:
//! the precompute (assemble and factorise a one-layer prism model with 30,000 skin vertices,
//! then one multi-RHS solve for 20 muscles) and the per-frame superposition of those 20 fields,
//! the blocked flat kernel against a naive `Vec<Vec<[f64; 3]>>` loop measured in the same run.
//! Prints JSON. `cargo run -p faceflow-nodes --release --example bench_superpose`.

use faceflow_nodes::expression::force::SkinSurface;
use faceflow_nodes::expression::muscles::{Muscle, MuscleKind};
use faceflow_nodes::expression::superpose::{superpose_into, superpose_naive};
use faceflow_nodes::fem::elasticity::{ElasticModel, ElasticityParams, Formulation};
use faceflow_nodes::fem::shell::{bottom_and_top_nodes, cylinder_shell, CylinderShellParams};
use std::time::Instant;

fn main() {
    let (k, frames) = (20usize, 200usize);
    // The precompute: a 60–75 mm tissue shell, 300 × 100 skin vertices over 200 mm, one layer,
    // the skull side held; 20 linear muscles spread over the front, pulling toward the skull.
    let t0 = Instant::now();
    let mesh = cylinder_shell(&CylinderShellParams {
        r_inner_mm: 60.0,
        r_outer_mm: 75.0,
        height_mm: 200.0,
        n_phi: 300,
        n_layers: 1,
        n_z: 100,
        youngs_modulus_pa: 3000.0,
        poisson_ratio: 0.45,
    })
    .expect("valid shell");
    let (bottom, _) = bottom_and_top_nodes(&mesh);
    let held: Vec<(u32, u8)> = bottom.iter().flat_map(|&b| (0..3).map(move |c| (b, c))).collect();
    let skin = SkinSurface::of_prisms(&mesh).expect("skin");
    let n = skin.positions_mm.len();
    let mesh_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let params = ElasticityParams { formulation: Formulation::Displacement, ..Default::default() };
    let model = ElasticModel::new(&mesh, &held, &params).expect("factorises");
    let factorise_s = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let muscles: Vec<Muscle> = (0..k)
        .map(|j| {
            let phi = -1.2 + 2.4 * (j % 10) as f64 / 9.0;
            let z = if j < 10 { 40.0 } else { -40.0 };
            let at = |r: f64, dz: f64| [r * phi.sin(), -r * phi.cos(), z + dz];
            Muscle {
                name: format!("m{j}"),
                kind: MuscleKind::Linear,
                skull_mm: at(61.0, 25.0),
                skin_mm: at(75.0, -15.0),
                width_mm: 12.0,
                shape_k: 1.0,
                stress_pa: 40.0,
            }
        })
        .collect();
    let forces: Vec<Vec<[f64; 3]>> = muscles
        .iter()
        .map(|m| skin.scatter(&skin.muscle_forces_n(m).expect("forces"), mesh.nodes.len()).expect("scatter"))
        .collect();
    let zeros = vec![0.0; held.len()];
    let cases: Vec<(&[f64], &[[f64; 3]])> = forces.iter().map(|f| (&zeros[..], &f[..])).collect();
    let solutions = model.solve_many_with_forces(&cases).expect("solves");
    let solve_s = t2.elapsed().as_secs_f64();
    let rest: Vec<[f64; 3]> = skin.positions_mm.clone();
    let fields: Vec<Vec<[f64; 3]>> =
        solutions.iter().map(|s| skin.nodes.iter().map(|&v| s.displacement_mm[v as usize]).collect()).collect();
    let max_u = fields.iter().flatten().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    let flat_rest: Vec<f64> = rest.iter().flatten().copied().collect();
    let flat: Vec<f64> = fields.iter().flatten().flatten().copied().collect();
    let mut out = vec![0.0; 3 * n];
    let weights = |f: usize| -> Vec<f64> { (0..k).map(|j| 0.5 + 0.4 * ((f + j) as f64).sin()).collect() };

    // Best and median of per-frame times, after a warm-up frame.
    let time = |run: &mut dyn FnMut(usize)| -> (f64, f64) {
        run(0);
        let mut t: Vec<f64> = (1..=frames)
            .map(|f| {
                let t0 = Instant::now();
                run(f);
                t0.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        t.sort_by(f64::total_cmp);
        (t[0], t[t.len() / 2])
    };
    let mut check = 0.0;
    let (fast_min, fast_med) = time(&mut |f| {
        superpose_into(&flat_rest, &flat, &weights(f), &mut out).expect("sizes fit");
        check += out[7];
    });
    let (naive_min, naive_med) = time(&mut |f| {
        let r = superpose_naive(&rest, &fields, &weights(f));
        check += r[2][1];
    });
    let naive = superpose_naive(&rest, &fields, &weights(3));
    superpose_into(&flat_rest, &flat, &weights(3), &mut out).expect("sizes fit");
    let max_diff =
        out.chunks(3).zip(&naive).flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs())).fold(0.0, f64::max);
    println!(
        "{{\"vertices\": {n}, \"action_units\": {k}, \"dofs\": {}, \"precompute_mesh_s\": {mesh_s:.3}, \"precompute_factorise_s\": {factorise_s:.3}, \"precompute_solve_20_s\": {solve_s:.3}, \"max_field_mm\": {max_u:.4}, \"frames\": {frames}, \"threads\": {}, \"kernel_ms_min\": {fast_min:.4}, \"kernel_ms_median\": {fast_med:.4}, \"naive_ms_min\": {naive_min:.4}, \"naive_ms_median\": {naive_med:.4}, \"speedup_median\": {:.2}, \"max_abs_diff\": {max_diff:e}, \"checksum\": {check:.3}}}",
        3 * mesh.nodes.len(),
        rayon::current_num_threads(),
        naive_med / fast_med
    );
}
