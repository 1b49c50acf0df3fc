//! FEM benchmark, our side: the plane-strain Lamé problem (coaxial cylinders r_i = 1 mm,
//! r_o = 2 mm, inner radial displacement u_i = 0.01 mm prescribed, outer surface free, u_z = 0
//! everywhere) on the P6-prism annulus of the `fem` tests (one layer in z, prism triangles on the
//! cylinders, prisms extruded radially). For each mesh level, ν and formulation it reports DOFs,
//! non-zeros, assembly / Dirichlet elimination / factorisation / solve times (median of the
//! repeats after one untimed warm-up) and the max nodal error of u_r against u_r = A r + B/r,
//! relative to u_i.
//!
//! `cargo run -p faceflow-nodes --example bench_fem -- OUT [REPEATS]` writes `OUT/fem_ours.json`.
//!
//! Timings in the dev profile are meaningful: faceflow-nodes is compiled at opt-level 2 and faer
//! at 3 there.

use std::path::PathBuf;
use std::time::Instant;

use faceflow_nodes::fem::elasticity::{assemble_elasticity, n_dofs, ElasticityParams, Formulation};
use faceflow_nodes::fem::prism_mesh::PrismMesh;
use faceflow_nodes::fem::sparse::{DirichletSystem, Factorization, FactorizationKind};
use serde_json::json;

const RI: f64 = 1.0;
const RO: f64 = 2.0;
const UI: f64 = 0.01;
const H: f64 = 0.25;
const E_PA: f64 = 3000.0;
type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// The annulus of `fem::elasticity_tests`: `2·n_phi·n_r` prisms between r_i and r_o, one layer
/// of height H in z, bottom triangles on the inner side. Returns the mesh and inner nodes.
fn annulus(n_phi: usize, n_r: usize, nu: f64) -> (PrismMesh, Vec<u32>) {
    let id = |k: usize, j: usize, l: usize| ((k * n_phi + j % n_phi) * 2 + l) as u32;
    let mut nodes = Vec::new();
    for k in 0..=n_r {
        let r = RI + (RO - RI) * k as f64 / n_r as f64;
        for j in 0..n_phi {
            let phi = 2.0 * std::f64::consts::PI * j as f64 / n_phi as f64;
            for l in 0..2 {
                nodes.push([r * phi.cos(), r * phi.sin(), H * l as f64]);
            }
        }
    }
    let mut prisms = Vec::new();
    for k in 0..n_r {
        for j in 0..n_phi {
            for tri in [[(j, 0), (j + 1, 0), (j + 1, 1)], [(j, 0), (j + 1, 1), (j, 1)]] {
                let b = tri.map(|(a, l)| id(k, a, l));
                let t = tri.map(|(a, l)| id(k + 1, a, l));
                prisms.push([b[0], b[1], b[2], t[0], t[1], t[2]]);
            }
        }
    }
    let np = prisms.len();
    let inner = (0..2 * n_phi as u32).collect();
    (PrismMesh { nodes, prisms, youngs_modulus_pa: vec![E_PA; np], poisson_ratio: vec![nu; np] }, inner)
}

/// Analytic plane-strain coefficients (A, B) of u_r = A r + B / r.
fn exact(nu: f64) -> (f64, f64) {
    let a = UI / (RI + RO * RO / ((1.0 - 2.0 * nu) * RI));
    (a, a * RO * RO / (1.0 - 2.0 * nu))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn run_case(n_phi: usize, n_r: usize, nu: f64, formulation: Formulation, repeats: usize) -> Res<serde_json::Value> {
    let (mesh, inner) = annulus(n_phi, n_r, nu);
    let params = ElasticityParams { formulation, ..Default::default() };
    let mut dofs = Vec::new();
    let mut values = Vec::new();
    for n in 0..mesh.n_nodes() {
        dofs.push(3 * n + 2);
        values.push(0.0);
    }
    for &n in &inner {
        let p = mesh.nodes[n as usize];
        let r = p[0].hypot(p[1]);
        dofs.extend([3 * n as usize, 3 * n as usize + 1]);
        values.extend([UI * p[0] / r, UI * p[1] / r]);
    }
    let kind = match formulation {
        Formulation::Displacement => FactorizationKind::Cholesky,
        Formulation::MixedConstantPressure => FactorizationKind::Lu,
    };
    let (mut t_asm, mut t_bc, mut t_fact, mut t_solve) = (vec![], vec![], vec![], vec![]);
    let (mut nnz, mut nnz_ff, mut n_free, mut err) = (0, 0, 0, 0.0_f64);
    // The first run is an untimed warm-up, as for the peer.
    for _ in 0..=repeats {
        let t = Instant::now();
        let k = assemble_elasticity(&mesh, &params)?;
        t_asm.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let sys = DirichletSystem::new(&k, &dofs)?;
        t_bc.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let f = Factorization::new(sys.k_ff(), kind)?;
        t_fact.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let rhs = sys.reduced_rhs(&[], &values)?;
        let u_f = f.solve(&rhs)?;
        let u = sys.expand(&u_f, &values);
        t_solve.push(t.elapsed().as_secs_f64());
        nnz = k.val().len();
        nnz_ff = sys.k_ff().val().len();
        n_free = sys.free_dofs().len();
        let (a, b) = exact(nu);
        err = mesh
            .nodes
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let r = p[0].hypot(p[1]);
                let ur = (u[3 * i] * p[0] + u[3 * i + 1] * p[1]) / r;
                (ur - (a * r + b / r)).abs() / UI
            })
            .fold(0.0, f64::max);
    }
    let m = |v: Vec<f64>| median(v[1..].to_vec());
    let (a, f, s, bc) = (m(t_asm), m(t_fact), m(t_solve), m(t_bc));
    Ok(json!({
        "n_phi": n_phi, "n_r": n_r, "nu": nu,
        "formulation": format!("{formulation:?}"),
        "element": match formulation {
            Formulation::Displacement => "P6 prism, displacement",
            Formulation::MixedConstantPressure => "P6 prism + constant pressure (mixed u-p)",
        },
        "factorisation": format!("{kind:?}"),
        "n_prisms": mesh.n_prisms(),
        "n_nodes": mesh.n_nodes(),
        "n_dofs": n_dofs(&mesh, formulation),
        "n_free_dofs": n_free,
        "nnz_k": nnz,
        "nnz_k_ff": nnz_ff,
        "assembly_s": a,
        "dirichlet_s": bc,
        "factorisation_s": f,
        "solve_s": s,
        "total_s": a + bc + f + s,
        "max_rel_error_ur": err,
    }))
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(args.first().ok_or("usage: bench_fem OUT [REPEATS]")?);
    let repeats: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(3);
    std::fs::create_dir_all(&out)?;
    let mut rows = Vec::new();
    // The last level is the ~30,000-prism shell (2 · 300 · 50 = 30,000 prisms).
    for (n_phi, n_r) in [(32, 4), (64, 8), (128, 16), (300, 50)] {
        for nu in [0.3, 0.49] {
            for formulation in [Formulation::Displacement, Formulation::MixedConstantPressure] {
                let row = run_case(n_phi, n_r, nu, formulation, repeats)?;
                eprintln!("{row}");
                rows.push(row);
            }
        }
    }
    let v = json!({
        "tool": "faceflow fem (faer sparse Cholesky / LU)",
        "build": "cargo dev profile (faceflow-nodes opt-level 2, faer opt-level 3)",
        "threads": rayon::current_num_threads(),
        "problem": {
            "r_inner_mm": RI, "r_outer_mm": RO, "u_inner_mm": UI, "height_mm": H, "youngs_modulus_pa": E_PA,
            "plane_strain": "one prism layer, u_z = 0 at every node",
            "error": "max over nodes |u_r - (A r + B/r)| / u_i",
        },
        "repeats": repeats,
        "rows": rows,
    });
    let text = serde_json::to_string_pretty(&v)?;
    std::fs::write(out.join("fem_ours.json"), &text)?;
    println!("{text}");
    Ok(())
}
