//! Iso-surface benchmark, our side: marching cubes (all cores and one) and marching tetrahedra on the real CT head at bone (300 HU) and
//! skin (−300 HU). Prints JSON (median wall time of 3 runs after one untimed warm-up, triangle/vertex
//! counts, surface area) and writes it to `OUT/iso_ours.json`; the peers (scikit-image, VTK) are run by
//! `benches/peers/run_all.sh` on the same volume.
//!
//! `cargo run -p faceflow-nodes --example bench_iso -- OUT [VOLUME]`
//!
//! Timings in the dev profile are meaningful: faceflow-nodes is compiled at opt-level 2 there.

use std::path::PathBuf;
use std::time::Instant;

use faceflow_nodes::isosurface::{isosurface, IsoMethod, IsoParams};
use faceflow_nodes::mesh_ops::{edge_manifold_report, surface_area};
use faceflow_nodes::volume_io::read_volume;
use serde_json::json;

const DEFAULT_VOLUME: &str = "../shared/data/cthead/cthead_hu.nii.gz";
const REPEATS: usize = 3;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(args.first().ok_or("usage: bench_iso OUT [VOLUME]")?);
    std::fs::create_dir_all(&out)?;
    let vol_path = PathBuf::from(args.get(1).map(String::as_str).unwrap_or(DEFAULT_VOLUME));
    let t = Instant::now();
    let vol = read_volume(&vol_path, None)?;
    let read_s = t.elapsed().as_secs_f64();
    // Ours: marching cubes (the default) on all cores and on one, and marching tetrahedra.
    let variants = [
        (IsoMethod::MarchingCubes, 0, "marching cubes (face-consistent generated table), welded, normals"),
        (IsoMethod::MarchingCubes, 1, "marching cubes (face-consistent generated table), welded, normals"),
        (IsoMethod::MarchingTetrahedra, 1, "marching tetrahedra (Freudenthal, 6 tets/cube), welded, normals"),
    ];
    let mut cases = Vec::new();
    for (method, threads, what) in variants {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
        for iso in [300.0, -300.0] {
            // No border padding: scikit-image and VTK do not close surfaces at the volume border.
            let p = IsoParams { method, iso_value_hu: iso, close_borders: false, ..Default::default() };
            let (times, mesh) = pool.install(|| -> Result<_, faceflow_nodes::Error> {
                isosurface(&vol, &p)?; // untimed warm-up, as for every peer
                let mut times = Vec::new();
                let mut mesh = None;
                for _ in 0..REPEATS {
                    let t = Instant::now();
                    let m = isosurface(&vol, &p)?;
                    times.push(t.elapsed().as_secs_f64());
                    mesh = Some(m);
                }
                Ok((times, mesh.expect("REPEATS > 0")))
            })?;
            let padded = isosurface(&vol, &IsoParams { method, iso_value_hu: iso, ..Default::default() })?;
            let report = edge_manifold_report(&mesh);
            let closed = edge_manifold_report(&padded);
            cases.push(json!({
                "iso_hu": iso,
                "method": what,
                "default": method == IsoMethod::default(),
                "threads": pool.current_num_threads(),
                "times_s": times,
                "median_s": median(times.clone()),
                "n_vertices": mesh.n_vertices(),
                "n_triangles": mesh.n_triangles(),
                "area_mm2": surface_area(&mesh),
                "nonmanifold_edges": report.n_nonmanifold_edges,
                "closed_borders_watertight": closed.is_watertight(),
                "closed_borders_n_triangles": padded.n_triangles(),
                "closed_borders_area_mm2": surface_area(&padded),
            }));
        }
    }
    let result = json!({
        "tool": "faceflow isosurface",
        "build": "cargo dev profile (faceflow-nodes opt-level 2)",
        "volume": vol_path.display().to_string(),
        "dims": vol.dims,
        "spacing_mm": vol.spacing_mm,
        "read_s": read_s,
        "repeats": REPEATS,
        "cases": cases,
    });
    let text = serde_json::to_string_pretty(&result)?;
    std::fs::write(out.join("iso_ours.json"), &text)?;
    println!("{text}");
    Ok(())
}
