//! Painted mask PNGs read onto a scan's (φ, z) grid (`MaskFromPng`): the pixels a surgeon paints
//! are the samples the mask holds, and a PNG of the wrong size is refused naming the node.

use super::common::run_graph;
use faceflow::catalog::Catalog;
use faceflow::exec::Engine;
use faceflow::graph::load;
use faceflow::port::{hex, Data};

fn graph(dir: &std::path::Path, png: &str) -> std::path::PathBuf {
    let g = dir.join("g.ron");
    std::fs::write(
        &g,
        format!(
            r#"Graph(version: 1, nodes: {{
            "phantom": (kind: "HeadPhantom", params: {{ dims: [40, 46, 50], spacing_mm: [4.8, 4.8, 4.8] }}),
            "scan": (kind: "RangeScan", inputs: {{ volume: "phantom.ct" }}, params: {{ n_angles: 16, phi_min_deg: -90.0, phi_max_deg: 90.0 }}),
            "paint": (kind: "MaskFromPng", inputs: {{ grid: "scan.face" }}, params: {{ path: "{png}" }}),
        }})"#
        ),
    )
    .unwrap();
    g
}

#[test]
fn a_painted_png_becomes_a_mask_on_the_scan_grid_and_a_wrong_size_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // The grid is 16 angles × 50 slices; paint the samples with a + s·16 divisible by 7.
    let (n_phi, n_z) = (16usize, 50usize);
    let painted: Vec<bool> = (0..n_phi * n_z).map(|i| i % 7 == 0).collect();
    faceflow_nodes::surgery::write_mask_png(&painted, n_phi, n_z, dir.path().join("m.png")).unwrap();
    let mut engine = Engine::new(None);
    let (r, _) = run_graph(&load(&graph(dir.path(), "m.png"), &Catalog::standard()).unwrap(), &mut engine, 2);
    assert!(r.ok(), "{:?}", r.failures());
    let Data::HeightField(m) = &*engine.memory.value(&hex(&r.hashes["paint"]["mask"])).unwrap() else {
        panic!("not a height field")
    };
    assert_eq!((m.n_phi, m.n_z), (n_phi, n_z));
    let read: Vec<bool> = m.r_mm.iter().map(|&v| v == 1.0).collect();
    assert_eq!(read, painted, "every painted pixel, and only those, is inside");
    assert!(m.r_mm.iter().all(|&v| v == 0.0 || v == 1.0));

    faceflow_nodes::surgery::write_mask_png(&painted[..n_phi * 10], n_phi, 10, dir.path().join("small.png")).unwrap();
    let (r, _) = run_graph(&load(&graph(dir.path(), "small.png"), &Catalog::standard()).unwrap(), &mut engine, 2);
    let failures = r.failures();
    assert_eq!(failures.len(), 1, "{failures:?}");
    assert!(
        failures[0].0 == "paint" && failures[0].1.contains("16 × 10 pixels but the height-field grid is 16 × 50"),
        "{failures:?}"
    );
}
