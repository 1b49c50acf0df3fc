//! Honest cache keys (issue 14): keys cover what a node reads and nothing else; files a node
//! wrote are restored when changed; `--set` and `--report-json` for scripts.

use super::common::{copy_fixture, edit, engine, executed, faceflow_in, load_graph, names, run_graph, text};
use std::path::Path;

fn writer_graph(dir: &Path) -> std::path::PathBuf {
    let g = dir.join("writer.ron");
    std::fs::write(
        &g,
        r#"Graph(version: 1, nodes: {
    "ph": (kind: "HeadPhantom", params: (dims: [16, 16, 16], spacing_mm: [10.0, 10.0, 10.0])),
    "write": (kind: "WriteVolume", params: (path: "out/v.nii"), inputs: { "volume": "ph.ct" }),
    "count": (kind: "Math", params: (op: "add", b: 1.0), inputs: { "a": "write.voxels" }),
})"#,
    )
    .unwrap();
    g
}

#[test]
fn renaming_a_node_reruns_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let g = copy_fixture(dir.path(), "diamond.ron");
    let cache = dir.path().join("cache");
    let (first, _) = run_graph(&load_graph(&g), &mut engine(&cache), 2);
    assert!(first.ok());
    let text = std::fs::read_to_string(&g).unwrap().replace("\"five\"", "\"five_mm\"");
    std::fs::write(&g, text).unwrap();
    let (second, _) = run_graph(&load_graph(&g), &mut engine(&cache), 2);
    assert!(second.ok());
    assert_eq!(executed(&second), names(&[]), "a renamed node and its descendants keep their keys");
    assert_eq!(first.hashes["table"], second.hashes["table"]);
}

#[test]
fn the_same_graph_from_another_working_directory_reruns_nothing() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("sub")).unwrap();
    writer_graph(dir.path());
    let out = faceflow_in(dir.path(), &["run", "writer.ron", "--cache-dir", "cache"]);
    assert!(out.status.success(), "{}", text(&out).1);
    let out = faceflow_in(&dir.path().join("sub"), &["run", "../writer.ron", "--cache-dir", "../cache"]);
    let (_, e) = text(&out);
    assert!(out.status.success(), "{e}");
    assert!(e.contains("0 ran, 3 cached"), "{e}");
}

#[test]
fn an_overwritten_or_deleted_output_file_is_restored_and_explain_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let g = writer_graph(dir.path());
    let cache = dir.path().join("cache");
    let (first, _) = run_graph(&load_graph(&g), &mut engine(&cache), 1);
    assert!(first.ok());
    let file = dir.path().join("out/v.nii");
    let written = std::fs::read(&file).unwrap();
    std::fs::write(&file, b"edited by hand").unwrap();
    let (o, _) = text(&faceflow_in(dir.path(), &["explain", "writer.ron", "--cache-dir", "cache"]));
    assert!(o.contains("will run  write") && o.contains("v.nii changed on disk"), "{o}");
    let (second, _) = run_graph(&load_graph(&g), &mut engine(&cache), 1);
    assert_eq!(executed(&second), names(&["write"]), "only the writer runs; its outputs are unchanged");
    assert_eq!(std::fs::read(&file).unwrap(), written, "the file is restored");
    std::fs::remove_file(&file).unwrap();
    let (third, _) = run_graph(&load_graph(&g), &mut engine(&cache), 1);
    assert_eq!(executed(&third), names(&["write"]));
    assert_eq!(std::fs::read(&file).unwrap(), written);
    let (fourth, _) = run_graph(&load_graph(&g), &mut engine(&cache), 1);
    assert_eq!(executed(&fourth), names(&[]), "an intact file is a cache hit");
}

#[test]
fn set_overrides_a_parameter_and_report_json_carries_values() {
    let dir = tempfile::tempdir().unwrap();
    copy_fixture(dir.path(), "diamond.ron");
    let out = faceflow_in(
        dir.path(),
        &[
            "run",
            "diamond.ron",
            "--no-cache",
            "--set",
            "two.value=3",
            "--set",
            "side.unit=\"mm\"",
            "--report-json",
            "r.json",
        ],
    );
    assert!(out.status.success(), "{}", text(&out).1);
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("r.json")).unwrap()).unwrap();
    let node = |n: &str| json["nodes"].as_array().unwrap().iter().find(|x| x["node"] == n).unwrap().clone();
    assert_eq!(node("scaled")["outputs"]["value"]["value"], 15.0, "five × two with two set to 3");
    assert_eq!(node("side")["outputs"]["value"]["unit"], "mm");
    let table = &node("table")["outputs"]["table"];
    assert_eq!(table["columns"], serde_json::json!(["input", "value", "unit"]));
    assert_eq!(table["rows"][1][1], 49.0);
}

#[test]
fn a_bad_set_is_an_error_that_names_the_set() {
    let dir = tempfile::tempdir().unwrap();
    copy_fixture(dir.path(), "diamond.ron");
    for (set, needle) in [
        ("two.value=\"x\"", "--set two.value"),
        ("two.valu=1", "unknown parameter `valu`"),
        ("nosuch.value=1", "no node `nosuch`"),
        ("two.value=[1,", "--set two.value"),
        ("novalue", "NODE.PARAM=VALUE"),
    ] {
        let out = faceflow_in(dir.path(), &["run", "diamond.ron", "--no-cache", "--set", set]);
        let (o, e) = text(&out);
        assert!(!out.status.success(), "{set}: {o}{e}");
        assert!(e.contains(needle), "{set}: `{needle}` not in {e}");
    }
}

#[test]
fn editing_a_graph_comment_reruns_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let g = copy_fixture(dir.path(), "diamond.ron");
    let cache = dir.path().join("cache");
    let (first, _) = run_graph(&load_graph(&g), &mut engine(&cache), 2);
    assert!(first.ok());
    edit(&g, "Graph(", "// a note\nGraph(");
    let (second, _) = run_graph(&load_graph(&g), &mut engine(&cache), 2);
    assert_eq!(executed(&second), names(&[]));
}

/// The front of the shipped surgery pipeline, small: the phantom, its range scan, the default
/// masks (a folder of PNGs) and the shipped plan (included from `plan_phantom.ron`).
fn plan_and_masks_graph(dir: &Path) -> std::path::PathBuf {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("graphs/plan_phantom.ron");
    std::fs::copy(shipped, dir.join("plan_phantom.ron")).unwrap();
    let g = dir.join("front.ron");
    std::fs::write(
        &g,
        r#"Graph(version: 1, nodes: {
    "phantom": (kind: "HeadPhantom", params: { dims: [64, 72, 80], spacing_mm: [3.0, 3.0, 3.0], mandibular_retrusion_mm: 6.0 }),
    "scan": (kind: "RangeScan", inputs: { volume: "phantom.ct" }, params: { n_angles: 64, phi_min_deg: -100.0, phi_max_deg: 100.0, min_radius_mm: 30.0 }),
    "masks": (kind: "PhantomMasks", inputs: { skull: "scan.skull" }, params: { out_dir: "out/masks", mandibular_retrusion_mm: 6.0 }),
    "plan": (kind: "SurgicalPlan", inputs: { landmarks: "phantom.landmarks" }, params: { plan: include("plan_phantom.ron") }),
})"#,
    )
    .unwrap();
    g
}

#[test]
fn a_comment_line_in_the_shipped_plan_reruns_nothing_and_a_deleted_mask_png_comes_back() {
    let dir = tempfile::tempdir().unwrap();
    let g = plan_and_masks_graph(dir.path());
    let cache = dir.path().join("cache");
    let (first, _) = run_graph(&load_graph(&g), &mut engine(&cache), 2);
    assert!(first.ok(), "{:?}", first.failures());
    // A comment line above the moves shifts every row's line number: nothing re-runs.
    let plan = dir.path().join("plan_phantom.ron");
    let text = std::fs::read_to_string(&plan).unwrap();
    std::fs::write(&plan, format!("// reviewed by the surgeon\n{text}")).unwrap();
    let (second, _) = run_graph(&load_graph(&g), &mut engine(&cache), 2);
    assert_eq!(executed(&second), names(&[]), "a comment re-ran nodes");
    // A deleted mask PNG is written again by the node that wrote it, and only by it.
    let png = dir.path().join("out/masks/bsso.png");
    let bytes = std::fs::read(&png).unwrap();
    std::fs::remove_file(&png).unwrap();
    let (o, _) = text_of(&faceflow_in(dir.path(), &["explain", "front.ron", "--cache-dir", "cache"]));
    assert!(o.contains("will run  masks") && o.contains("bsso.png is missing"), "{o}");
    let (third, _) = run_graph(&load_graph(&g), &mut engine(&cache), 2);
    assert_eq!(executed(&third), names(&["masks"]));
    assert_eq!(std::fs::read(&png).unwrap(), bytes);
}

fn text_of(o: &std::process::Output) -> (String, String) {
    text(o)
}

#[test]
fn editing_a_texture_png_rerenders() {
    let dir = tempfile::tempdir().unwrap();
    // A 16-bit range image (a half cylinder of radius 80 mm) and a texture.
    let (w, h) = (32u32, 24u32);
    let range = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(w, h, |_, _| image::Luma([40000u16]));
    range.save(dir.path().join("range.png")).unwrap();
    let tex = |c: u8| image::RgbImage::from_fn(8, 8, move |_, _| image::Rgb([c, 100, 50]));
    tex(200).save(dir.path().join("skin.png")).unwrap();
    std::fs::write(
        dir.path().join("tex.ron"),
        r#"Graph(version: 1, nodes: {
    "scan": (kind: "ReadRangeImage", params: { path: "range.png", r_min_mm: 60.0, r_max_mm: 100.0, phi0_deg: -90.0, phi_span_deg: 180.0, z0_mm: 0.0, dz_mm: 2.0 }),
    "render": (kind: "RenderPng", inputs: { a: "scan.mesh" }, params: { path: "out/face.png", texture: "skin.png", width_px: 64 }),
})"#,
    )
    .unwrap();
    let g = dir.path().join("tex.ron");
    let cache = dir.path().join("cache");
    let (first, _) = run_graph(&load_graph(&g), &mut engine(&cache), 1);
    assert!(first.ok(), "{:?}", first.failures());
    let before = std::fs::read(dir.path().join("out/face.png")).unwrap();
    tex(30).save(dir.path().join("skin.png")).unwrap();
    let (second, _) = run_graph(&load_graph(&g), &mut engine(&cache), 1);
    assert_eq!(executed(&second), names(&["render"]), "a new texture must re-render, nothing else");
    assert_ne!(std::fs::read(dir.path().join("out/face.png")).unwrap(), before);
}

#[test]
fn nodes_json_lists_typed_ranges_defaults_and_record_schemas() {
    let dir = tempfile::tempdir().unwrap();
    let out = faceflow_in(dir.path(), &["nodes", "--json"]);
    assert!(out.status.success());
    let kinds: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let kind =
        |k: &str| kinds.as_array().unwrap().iter().find(|x| x["kind"] == k).unwrap_or_else(|| panic!("{k}")).clone();
    let param = |k: &str, p: &str| {
        kind(k)["params"]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["name"] == p)
            .unwrap_or_else(|| panic!("{k}.{p}"))
            .clone()
    };
    // Ranges, choices and defaults are JSON values, not prose.
    let millis = param("Delay", "millis");
    assert_eq!(millis["accepts"]["min"], 0);
    assert_eq!(millis["accepts"]["max"], 600000);
    assert_eq!(millis["default"], 100);
    assert_eq!(millis["unit"], "ms");
    let op = param("Math", "op");
    assert_eq!(op["accepts"]["choices"], serde_json::json!(["add", "sub", "mul", "div", "min", "max"]));
    assert_eq!(op["default"], "add");
    let spacing = param("HeadPhantom", "spacing_mm");
    assert_eq!(spacing["accepts"]["len"], 3);
    assert_eq!(param("ReadVolume", "path")["required"], true);
    // Record parameters carry a JSON schema of their type.
    let plan = param("SurgicalPlan", "plan");
    let schema = &plan["accepts"]["schema"];
    assert_eq!(schema["properties"]["moves"]["type"], "array", "{schema}");
    let defs = &schema["$defs"];
    assert_eq!(defs["PlanMove"]["properties"]["movement_mm"]["type"], "number", "{schema}");
    for (k, p) in [("Segment", "tissues"), ("Muscles", "muscles"), ("ActionUnitBasis", "facs")] {
        assert!(param(k, p)["accepts"]["schema"].is_object(), "{k}.{p} has no schema");
    }
}

#[test]
fn a_hand_edited_face_predicted_ply_is_restored() {
    let dir = tempfile::tempdir().unwrap();
    let range =
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(16, 12, |x, _| image::Luma([30000 + 500 * x as u16]));
    range.save(dir.path().join("range.png")).unwrap();
    std::fs::write(
        dir.path().join("face.ron"),
        r#"Graph(version: 1, nodes: {
    "scan": (kind: "ReadRangeImage", params: { path: "range.png", r_min_mm: 60.0, r_max_mm: 100.0, phi0_deg: -90.0, phi_span_deg: 180.0, z0_mm: 0.0, dz_mm: 2.0 }),
    "write_face": (kind: "WriteMesh", inputs: { mesh: "scan.mesh" }, params: { path: "out/face_predicted.ply" }),
})"#,
    )
    .unwrap();
    let g = dir.path().join("face.ron");
    let cache = dir.path().join("cache");
    let (first, _) = run_graph(&load_graph(&g), &mut engine(&cache), 1);
    assert!(first.ok(), "{:?}", first.failures());
    let ply = dir.path().join("out/face_predicted.ply");
    let written = std::fs::read(&ply).unwrap();
    std::fs::write(&ply, b"ply\nformat ascii 1.0\nend_header\n").unwrap();
    let (o, _) = text(&faceflow_in(dir.path(), &["explain", "face.ron", "--cache-dir", "cache"]));
    assert!(o.contains("will run  write_face") && o.contains("face_predicted.ply changed on disk"), "{o}");
    assert!(o.contains("cached    scan"), "{o}");
    let (second, _) = run_graph(&load_graph(&g), &mut engine(&cache), 1);
    assert_eq!(executed(&second), names(&["write_face"]));
    assert_eq!(std::fs::read(&ply).unwrap(), written, "the PLY is restored");
}
