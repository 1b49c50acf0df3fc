//! A plan edit followed by a new `faceflow run` of the shipped surgery graph (issue #17): only
//! the plan, its conditions, the basis evaluation and what shows the face re-run (the plan basis
//! comes from the disk cache), and the face written equals the direct solve's.

use super::common::{copy_shipped_graph, edit, faceflow_in, text};
use std::collections::BTreeSet;
use std::path::Path;

/// Names of the nodes a `--report-json` file says ran.
fn ran(report: &Path) -> BTreeSet<String> {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap();
    v["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|n| n["status"] == "ran")
        .map(|n| n["node"].as_str().unwrap().to_string())
        .collect()
}

#[test]
#[ignore = "slow: about a minute on 2 cores (CI runs it with --ignored slow_)"]
fn slow_a_plan_edit_in_a_new_process_reruns_only_the_plan_and_the_face_from_the_cached_basis() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let g = copy_shipped_graph(d, "surgery.ron", &["tissues_phantom.ron", "plan_phantom.ron"]);
    let run = |args: &[&str]| {
        let mut all = vec!["run", "surgery.ron", "--cache-dir", "cache"];
        all.extend(args);
        let o = faceflow_in(d, &all);
        assert!(o.status.success(), "{}", text(&o).1);
    };
    run(&[]);
    // The BSSO 6 → 7 mm: a new process.
    edit(&d.join("plan_phantom.ron"), "movement_mm: 6.0", "movement_mm: 7.0");
    run(&["--report-json", "what_if.json"]);
    let expected: BTreeSet<String> = [
        // the plan and the conditions it moves (the Le Fort I row did not change)
        "plan",
        "mandible",
        "chin",
        "bcs",
        // the prediction from the cached basis, and what reads it
        "what_if",
        "response",
        "predicted_face",
        "picture_after",
        "write_prediction",
        "smile",
        "picture_smile",
        "write_model",
        "clinical",
        "predicted_landmarks",
        "write_landmarks",
        // the evaluation against the post-operative surface
        "pred_hf",
        "post_icp",
        "post_registered",
        "post_hf",
        "error_map",
        "error_map_picture",
        "error_volume",
        "profiles",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    assert_eq!(ran(&d.join("what_if.json")), expected);
    // The same plan solved directly (a SolveElastic of `bcs`), its C¹ face (at the shipped
    // graph's level) written beside the basis's: the two faces agree to 1e-6 mm at every vertex.
    let bcs = r#""bcs": (kind: "MergePrescribed", inputs: { sets: ["fixed", "le_fort_i", "mandible", "chin"], mesh: "prisms" }, params: { cut_band_mm: 6.0 }),"#;
    edit(
        &g,
        bcs,
        &format!(
            r#"{bcs}
        "solve": (kind: "SolveElastic", inputs: {{ mesh: "prisms", prescribed: "bcs" }}, params: {{ formulation: "mixed", increments: 0 }}),
        "direct_face": (kind: "SubsampleC1", inputs: {{ mesh: "face_domain", field: "solve.displacement" }}, params: {{ level: 2 }}),
        "write_direct": (kind: "WriteMesh", inputs: {{ mesh: "direct_face" }}, params: {{ path: "out/face_direct.ply" }}),"#
        ),
    );
    run(&[]);
    let basis = faceflow_nodes::mesh_io::read_mesh(d.join("out/face_predicted.ply")).unwrap();
    let direct = faceflow_nodes::mesh_io::read_mesh(d.join("out/face_direct.ply")).unwrap();
    assert_eq!(basis.triangles, direct.triangles);
    let diff = basis
        .positions
        .iter()
        .zip(&direct.positions)
        .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()))
        .fold(0.0, f64::max);
    assert!(diff < 1e-6, "the basis face differs from the direct solve's by {diff} mm");
}
