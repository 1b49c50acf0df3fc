//! Decimation benchmark, our side, plus the shared distance measurement for all tools.
//!
//! * `bench_decimate OUT prepare` builds the two input meshes — the procedural phantom's face
//!   height-field mesh (range scan φ −100..100°; at θ = π/200 and to a 10,000-vertex target) and
//!   the real fran_cut face scan with a cylindrical chart (θ = π/20) — decimates each with the
//!   thesis's modified Schroeder algorithm (median of 3 wall times after one untimed warm-up), and
//!   writes `OUT/decimate/<case>_input.ply`, `<case>_ours.ply` and `OUT/decimate_cases.json`
//!   (our vertex count is the peers' target).
//! * `bench_decimate OUT measure` reads every `OUT/decimate/<case>_<tool>.ply` (the peers write
//!   theirs in between) and measures each against its input with one routine for all tools:
//!   exact point-to-triangle distances ([`mesh_distance`]) from every input vertex to the
//!   decimated surface and from every decimated vertex to the input surface; Hausdorff is the max
//!   of both, RMS is over the input vertices. Writes `OUT/decimate_distances.json`.
//!
//! Timings in the dev profile are meaningful: faceflow-nodes is compiled at opt-level 2 there.

use std::path::{Path, PathBuf};
use std::time::Instant;

use faceflow_nodes::decimate::{check_manifold, cylindrical_chart, decimate, DecimateParams};
use faceflow_nodes::mesh_io::{read_mesh, write_mesh};
use faceflow_nodes::mesh_ops::{mesh_distance, submesh, surface_area};
use faceflow_nodes::phantom::{head_phantom, PhantomParams};
use faceflow_nodes::rangescan::{heightfield_to_mesh, range_scan, HeightFieldMeshParams, RangeScanParams};
use faceflow_nodes::TriMesh;
use serde_json::{json, Value};

const FRAN: &str = "../shared/data/fran_face/fran_cut_mm.obj";
const REPEATS: usize = 3;
/// Output file suffixes: ours, then the peers of `benches/peers/decimate_peers.py`.
const TOOLS: &[&str] = &["ours", "vtk_decimatepro", "fast_simplification"];
type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Drops vertices no triangle uses (the height-field mesh has some next to NaN samples).
fn used_only(mesh: &TriMesh) -> TriMesh {
    submesh(mesh, &vec![true; mesh.n_triangles()])
}

fn phantom_face() -> Res<TriMesh> {
    let ph = head_phantom(&PhantomParams { dims: [96, 112, 120], spacing_mm: [2.0; 3], ..Default::default() })?;
    let scan = range_scan(&ph.ct, &RangeScanParams { phi_min_deg: -100.0, phi_max_deg: 100.0, ..Default::default() })?;
    Ok(used_only(&heightfield_to_mesh(&scan.face, &HeightFieldMeshParams::default())?))
}

/// fran_cut rotated into LPS (its file has y up, face along +z), chart about the centroid axis.
fn fran_face() -> Res<TriMesh> {
    let mut m = read_mesh(FRAN)?;
    for p in &mut m.positions {
        *p = [p[0], -p[2], p[1]];
    }
    let m = used_only(&m);
    let n = m.n_vertices() as f64;
    let c = m.positions.iter().fold([0.0; 2], |s, p| [s[0] + p[0] / n, s[1] + p[1] / n]);
    let mut m = TriMesh::new(m.positions, m.triangles);
    m.chart = Some(cylindrical_chart(&m.positions, c));
    Ok(m)
}

fn prepare(out: &Path) -> Res<()> {
    let dir = out.join("decimate");
    std::fs::create_dir_all(&dir)?;
    let face = phantom_face()?;
    let cases: Vec<(&str, TriMesh, DecimateParams, &str)> = vec![
        ("phantom_face", face.clone(), DecimateParams::default(), "θ_max = π/200 (thesis Table 5.1)"),
        (
            "phantom_face_10k",
            face,
            DecimateParams { target_vertex_count: 10_000, max_iterations: 500, ..Default::default() },
            "target 10,000 vertices (θ relaxed ×1.5 up to π/4)",
        ),
        (
            "fran_face",
            fran_face()?,
            DecimateParams { max_angle_rad: std::f64::consts::PI / 20.0, ..Default::default() },
            "θ_max = π/20",
        ),
    ];
    let mut rows = Vec::new();
    for (name, mesh, params, setting) in cases {
        decimate(&mesh, &params)?; // untimed warm-up, as for every peer
        let mut times = Vec::new();
        let mut res = None;
        for _ in 0..REPEATS {
            let t = Instant::now();
            let r = decimate(&mesh, &params)?;
            times.push(t.elapsed().as_secs_f64());
            res = Some(r);
        }
        let res = res.expect("REPEATS > 0");
        check_manifold(&res.mesh)?;
        let plain = |m: &TriMesh| TriMesh::new(m.positions.clone(), m.triangles.clone());
        let input_ply = dir.join(format!("{name}_input.ply"));
        write_mesh(&input_ply, &plain(&mesh))?;
        write_mesh(dir.join(format!("{name}_ours.ply")), &plain(&res.mesh))?;
        let n_out = used_only(&res.mesh).n_vertices();
        rows.push(json!({
            "case": name,
            "input_ply": input_ply.display().to_string(),
            "n_vertices_in": mesh.n_vertices(),
            "n_triangles_in": mesh.n_triangles(),
            "target_vertex_count": n_out,
            "target_reduction": 1.0 - n_out as f64 / mesh.n_vertices() as f64,
            "ours": {
                "tool": "faceflow decimate (modified Schroeder, vertex removal + chart CDT + Delaunay flips)",
                "setting": setting,
                "times_s": times,
                "median_s": median(times.clone()),
                "n_passes": res.stats.len() - 1,
                "n_vertices": n_out,
                "n_triangles": res.mesh.n_triangles(),
            },
        }));
    }
    let v = json!({ "build": "cargo dev profile (faceflow-nodes opt-level 2)", "threads": 1, "cases": rows });
    let text = serde_json::to_string_pretty(&v)?;
    std::fs::write(out.join("decimate_cases.json"), &text)?;
    println!("{text}");
    Ok(())
}

fn measure(out: &Path) -> Res<()> {
    let dir = out.join("decimate");
    let cases: Value = serde_json::from_str(&std::fs::read_to_string(out.join("decimate_cases.json"))?)?;
    let mut rows = Vec::new();
    for case in cases["cases"].as_array().ok_or("no cases")? {
        let name = case["case"].as_str().ok_or("case name")?;
        let input = read_mesh(dir.join(format!("{name}_input.ply")))?;
        for tool in TOOLS {
            let f = dir.join(format!("{name}_{tool}.ply"));
            if !f.exists() {
                continue;
            }
            let m = used_only(&read_mesh(&f)?);
            let t = Instant::now();
            let in_to_dec = mesh_distance(&input, &m)?;
            let dec_to_in = mesh_distance(&m, &input)?;
            rows.push(json!({
                "case": name,
                "tool": *tool,
                "n_vertices": m.n_vertices(),
                "n_triangles": m.n_triangles(),
                "manifold": check_manifold(&m).is_ok(),
                "area_ratio": surface_area(&m) / surface_area(&input),
                "hausdorff_mm": in_to_dec.max_mm.max(dec_to_in.max_mm),
                "max_input_to_decimated_mm": in_to_dec.max_mm,
                "max_decimated_to_input_mm": dec_to_in.max_mm,
                "rms_input_to_decimated_mm": in_to_dec.rms_mm,
                "mean_input_to_decimated_mm": in_to_dec.mean_mm,
                "measure_s": t.elapsed().as_secs_f64(),
            }));
        }
    }
    let v = json!({
        "method": "faceflow mesh_ops::mesh_distance (exact point-to-triangle) both ways, vertex-sampled; \
                   same routine for every tool's output",
        "rows": rows,
    });
    let text = serde_json::to_string_pretty(&v)?;
    std::fs::write(out.join("decimate_distances.json"), &text)?;
    println!("{text}");
    Ok(())
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: bench_decimate OUT prepare|measure";
    let out = PathBuf::from(args.first().ok_or(usage)?);
    match args.get(1).map(String::as_str) {
        Some("prepare") => prepare(&out),
        Some("measure") => measure(&out),
        _ => Err(usage.into()),
    }
}
