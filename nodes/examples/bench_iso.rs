//! Iso-surface benchmark, our side: marching tetrahedra on the real CT head at bone (300 HU) and
//! skin (−300 HU). Prints JSON (median wall time of 3 runs after one untimed warm-up, triangle/vertex
//! counts, surface area) and writes it to `OUT/iso_ours.json`; the peers (scikit-image, VTK) are run by
//! `benches/peers/run_all.sh` on the same volume.
//!
//! `cargo run -p faceflow-nodes --example bench_iso -- OUT [VOLUME]`
//!
//! Timings in the dev profile are meaningful: faceflow-nodes is compiled at opt-level 2 there.

use std::path::PathBuf;
use std::time::Instant;

use faceflow_nodes::isosurface::{isosurface, IsoParams};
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
    let mut cases = Vec::new();
    for iso in [300.0, -300.0] {
        // No border padding: scikit-image and VTK do not close surfaces at the volume border.
        let p = IsoParams { iso_value_hu: iso, close_borders: false, ..Default::default() };
        isosurface(&vol, &p)?; // untimed warm-up, as for every peer
        let mut times = Vec::new();
        let mut mesh = None;
        for _ in 0..REPEATS {
            let t = Instant::now();
            let m = isosurface(&vol, &p)?;
            times.push(t.elapsed().as_secs_f64());
            mesh = Some(m);
        }
        let mesh = mesh.expect("REPEATS > 0");
        let padded = isosurface(&vol, &IsoParams { iso_value_hu: iso, ..Default::default() })?;
        let report = edge_manifold_report(&mesh);
        cases.push(json!({
            "iso_hu": iso,
            "method": "marching tetrahedra (Freudenthal, 6 tets/cube), welded vertices, normals",
            "times_s": times,
            "median_s": median(times.clone()),
            "n_vertices": mesh.n_vertices(),
            "n_triangles": mesh.n_triangles(),
            "area_mm2": surface_area(&mesh),
            "watertight": report.is_watertight(),
            "closed_borders_n_triangles": padded.n_triangles(),
            "closed_borders_area_mm2": surface_area(&padded),
        }));
    }
    let result = json!({
        "tool": "faceflow isosurface",
        "build": "cargo dev profile (faceflow-nodes opt-level 2)",
        "threads": 1,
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
