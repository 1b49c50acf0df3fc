//! Reliability round 2 (issue 15): a regression test per item, named after it, on the engine
//! and CLI as a hostile or careless user would drive them.

use super::common::{copy_fixture, engine, executed, faceflow_in, load_graph, run_graph, text};
use faceflow::cache::DiskCache;
use faceflow::catalog::Catalog;
use faceflow::exec::{NodeOutcome, RunOptions};
use std::path::Path;

/// A small graph: a 16³ phantom written as `out_path` (a writer node with an output file).
fn phantom_writer(dir: &Path, out_path: &str) -> std::path::PathBuf {
    let g = dir.join("writer.ron");
    std::fs::write(
        &g,
        format!(
            r#"Graph(version: 1, nodes: {{
    "ph": (kind: "HeadPhantom", params: (dims: [16, 16, 16], spacing_mm: [10.0, 10.0, 10.0])),
    "write": (kind: "WriteVolume", params: (path: "{out_path}"), inputs: {{ "volume": "ph.ct" }}),
}})"#
        ),
    )
    .unwrap();
    g
}

fn fails_with(dir: &Path, args: &[&str], needle: &str) {
    let out = faceflow_in(dir, args);
    let (o, e) = text(&out);
    assert!(!out.status.success(), "expected failure for {args:?}\n{o}{e}");
    assert!(e.contains(needle) || o.contains(needle), "`{needle}` not in the output of {args:?}:\n{o}{e}");
}

#[test]
fn item_1_cache_gc_and_clear_never_delete_outside_the_cache() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let victim = dir.path().join("precious");
    std::fs::create_dir_all(&victim).unwrap();
    std::fs::write(victim.join("thesis.txt"), "keep me").unwrap();
    DiskCache::open(&cache).unwrap();
    // A symlinked `tmp/` and `blobs/ab`, and a foreign file among the entries.
    std::fs::remove_dir(cache.join("tmp")).unwrap();
    std::os::unix::fs::symlink(&victim, cache.join("tmp")).unwrap();
    std::os::unix::fs::symlink(&victim, cache.join("blobs").join("ab")).unwrap();
    std::fs::create_dir_all(cache.join("entries").join("cd")).unwrap();
    std::fs::write(cache.join("entries").join("cd").join("notes.txt"), "mine").unwrap();
    for action in ["gc", "clear", "stats"] {
        let out = faceflow_in(dir.path(), &["cache", action, "--cache-dir", "cache"]);
        assert!(out.status.success(), "{action}: {}", text(&out).1);
    }
    assert_eq!(std::fs::read_to_string(victim.join("thesis.txt")).unwrap(), "keep me");
    assert!(cache.join("entries").join("cd").join("notes.txt").exists(), "a foreign file was deleted");
    // A folder that is not a cache is refused, not cleared.
    let home = dir.path().join("home");
    std::fs::create_dir_all(home.join("entries")).unwrap();
    std::fs::write(home.join("entries").join("x"), "x").unwrap();
    std::fs::write(home.join("notes.txt"), "x").unwrap();
    fails_with(dir.path(), &["cache", "clear", "--cache-dir", "home"], "is not a Faceflow cache");
    assert!(home.join("entries").join("x").exists() && home.join("notes.txt").exists());
    phantom_writer(dir.path(), "out/v.nii");
    let out = faceflow_in(dir.path(), &["run", "writer.ron", "--cache-dir", "home"]);
    let (_, e) = text(&out);
    assert!(out.status.success() && e.contains("is not a Faceflow cache"), "{e}");
    assert!(!home.join(faceflow::cache::MARKER).exists() && !home.join("blobs").exists(), "the folder was claimed");
}

#[test]
fn a_cache_folder_a_run_was_killed_in_before_its_marker_is_an_empty_cache() {
    // What a run killed between creating the folder and writing the marker leaves.
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("cache")).unwrap();
    for action in ["stats", "gc", "clear"] {
        let out = faceflow_in(dir.path(), &["cache", action, "--cache-dir", "cache"]);
        assert!(out.status.success(), "{action}: {}", text(&out).1);
    }
    let out = faceflow_in(dir.path(), &["cache", "stats", "--cache-dir", "cache"]);
    assert!(text(&out).0.contains("0 entries, 0 blobs"), "{}", text(&out).0);
}

#[test]
fn item_2_outputs_that_overwrite_inputs_or_each_other_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    copy_fixture(dir.path(), "diamond.ron");
    fails_with(dir.path(), &["run", "diamond.ron", "--no-cache", "--report-json", "diamond.ron"], "reads");
    fails_with(dir.path(), &["run", "diamond.ron", "--no-cache", "--rerun", "save=./diamond.ron"], "reads");
    assert!(std::fs::read_to_string(dir.path().join("diamond.ron")).unwrap().contains("Graph("), "graph intact");
    // A writer aimed at the file a reader reads, and two writers on one file.
    std::fs::create_dir_all(dir.path().join("out")).unwrap();
    std::fs::write(dir.path().join("out/in.nii"), b"x").unwrap();
    let g = dir.path().join("clash.ron");
    std::fs::write(
        &g,
        r#"Graph(version: 1, nodes: {
    "ph": (kind: "HeadPhantom", params: (dims: [8, 8, 8])),
    "read": (kind: "ReadVolume", params: (path: "out/in.nii")),
    "a": (kind: "WriteVolume", params: (path: "out/in.nii"), inputs: { "volume": "ph.ct" }),
    "b": (kind: "WriteVolume", params: (path: "out/m.nii"), inputs: { "volume": "ph.ct" }),
    "c": (kind: "WriteVolume", params: (path: "./out/../out/m.nii"), inputs: { "volume": "ph.ct" }),
})"#,
    )
    .unwrap();
    let out = faceflow_in(dir.path(), &["validate", "clash.ron"]);
    let (_, e) = text(&out);
    assert!(!out.status.success());
    assert!(e.contains("also read by this graph"), "{e}");
    assert!(e.contains("also written by `b.path`"), "{e}");
    // A MetaImage header whose data file is an input.
    std::fs::write(dir.path().join("out/v.raw"), b"x").unwrap();
    std::fs::write(
        &g,
        r#"Graph(version: 1, nodes: {
    "ph": (kind: "HeadPhantom", params: (dims: [8, 8, 8])),
    "hist": (kind: "ReadLandmarks", params: (path: "out/v.raw")),
    "w": (kind: "WriteVolume", params: (path: "out/v.mhd"), inputs: { "volume": "ph.ct" }),
})"#,
    )
    .unwrap();
    let (_, e) = text(&faceflow_in(dir.path(), &["validate", "clash.ron"]));
    assert!(e.contains("v.raw") && e.contains("also read by this graph"), "{e}");
}

#[test]
fn item_3_a_failed_cache_write_leaves_no_temp_file() {
    let dir = tempfile::tempdir().unwrap();
    let cache = DiskCache::open(&dir.path().join("cache")).unwrap();
    // The destination is a folder, so the rename fails after the temp file was written.
    let dest = dir.path().join("cache").join("runs").join("taken");
    std::fs::create_dir_all(dest.join("inside")).unwrap();
    assert!(cache.write_atomic(&dest, b"data").is_err());
    assert_eq!(std::fs::read_dir(dir.path().join("cache/tmp")).unwrap().count(), 0, "temp file left behind");
    // Maintenance never writes: it works where a probe write would fail.
    let s = DiskCache::open_existing(&dir.path().join("cache")).unwrap().stats();
    assert_eq!(s.tmp_files, 0);
}

#[test]
fn item_4_companion_files_are_in_the_key() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("v.mhd"),
        "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementSpacing = 1 1 1\nElementType = MET_SHORT\nElementDataFile = v.raw\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("v.raw"), [0u8; 16]).unwrap();
    let g = dir.path().join("read.ron");
    std::fs::write(&g, r#"Graph(version: 1, nodes: { "read": (kind: "ReadVolume", params: (path: "v.mhd")) })"#)
        .unwrap();
    let cache = dir.path().join("cache");
    let (r, _) = run_graph(&load_graph(&g), &mut engine(&cache), 1);
    assert!(r.ok(), "{:?}", r.outcomes);
    std::fs::write(dir.path().join("v.raw"), [1u8; 16]).unwrap();
    let (r2, _) = run_graph(&load_graph(&g), &mut engine(&cache), 1);
    assert_eq!(executed(&r2).len(), 1, "editing v.raw behind v.mhd must re-read it");
    assert_ne!(r.hashes["read"]["volume"], r2.hashes["read"]["volume"]);
}

#[test]
fn item_7_max_voxels_holds_for_cached_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let g = phantom_writer(dir.path(), "out/v.nii");
    let cache = dir.path().join("cache");
    let (r, _) = run_graph(&load_graph(&g), &mut engine(&cache), 1);
    assert!(r.ok());
    let (tx, _rx) = crossbeam::channel::unbounded();
    let opts = RunOptions { jobs: 1, max_voxels: Some(1000), ..Default::default() };
    let r2 = engine(&cache).run(&load_graph(&g), &opts, &tx);
    let ph = r2.outcomes.iter().find(|(n, _)| n == "ph").map(|(_, o)| o.clone()).unwrap();
    assert!(matches!(&ph, NodeOutcome::Failed(e) if e.contains("above the limit")), "{ph:?}");
}

#[test]
fn item_8_deep_nesting_is_an_error_not_a_stack_overflow() {
    let dir = tempfile::tempdir().unwrap();
    let deep =
        format!("Graph(version: 1, nodes: {{ \"c\": (kind: \"Constant\", params: (value: {})) }})", "[".repeat(20_000));
    std::fs::write(dir.path().join("deep.ron"), deep).unwrap();
    fails_with(dir.path(), &["validate", "deep.ron"], "nested more than 128 levels");
}

#[test]
fn item_9_special_files_are_refused_without_hanging() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("zero.ron"),
        r#"Graph(version: 1, nodes: { "p": (kind: "Constant", params: (value: include("/dev/zero"))) })"#,
    )
    .unwrap();
    fails_with(dir.path(), &["validate", "zero.ron", "--allow-path", "/dev"], "not a regular file");
    let fifo = dir.path().join("pipe");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    std::fs::write(
        dir.path().join("fifo.ron"),
        r#"Graph(version: 1, nodes: { "r": (kind: "ReadVolume", params: (path: "pipe")) })"#,
    )
    .unwrap();
    fails_with(dir.path(), &["validate", "fifo.ron"], "not a regular file");
    let loops = dir.path().join("loops");
    std::fs::create_dir_all(loops.join("a")).unwrap();
    std::os::unix::fs::symlink(loops.join("a"), loops.join("a").join("b")).unwrap();
    std::os::unix::fs::symlink(&loops, loops.join("a").join("c")).unwrap();
    std::fs::write(
        dir.path().join("loops.ron"),
        r#"Graph(version: 1, nodes: { "r": (kind: "ReadVolume", params: (path: "loops")) })"#,
    )
    .unwrap();
    fails_with(dir.path(), &["validate", "loops.ron"], "loop");
}

#[test]
fn item_10_absurd_job_counts_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    copy_fixture(dir.path(), "diamond.ron");
    for jobs in ["100000", "1e6", "0"] {
        fails_with(dir.path(), &["run", "diamond.ron", "--no-cache", "--jobs", jobs], "from 1 to 256");
    }
}

#[test]
fn item_11_a_wide_graph_of_two_thousand_nodes_runs_and_reruns_cached() {
    // The scaling itself is measured by `faceflow bench` (10k-node wide graph); this checks that
    // the heap-based scheduler resolves every node of a wide graph exactly once.
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::from("Graph(version: 1, nodes: {\n");
    for i in 0..2000 {
        text.push_str(&format!("\"c{i}\": (kind: \"Constant\", params: (value: {i}.0)),\n"));
    }
    text.push_str("})");
    let g = dir.path().join("wide.ron");
    std::fs::write(&g, text).unwrap();
    let cache = dir.path().join("cache");
    let (r, _) = run_graph(&load_graph(&g), &mut engine(&cache), 2);
    assert_eq!((r.outcomes.len(), executed(&r).len()), (2000, 2000));
    let (r2, _) = run_graph(&load_graph(&g), &mut engine(&cache), 2);
    assert_eq!((r2.outcomes.len(), executed(&r2).len()), (2000, 0));
}

#[test]
fn item_13_minor_edges() {
    let dir = tempfile::tempdir().unwrap();
    copy_fixture(dir.path(), "diamond.ron");
    // A report that cannot be written exits non-zero.
    std::fs::write(dir.path().join("blocker"), "a file").unwrap();
    let out = faceflow_in(dir.path(), &["run", "diamond.ron", "--no-cache", "--report-json", "blocker/r.json"]);
    assert!(!out.status.success(), "{}", text(&out).1);
    // Control characters in node names are escaped in the output.
    std::fs::write(
        dir.path().join("ansi.ron"),
        "Graph(version: 1, nodes: { \"a\u{1b}[31mred\r\": (kind: \"Constant\", params: (value: 1.0)) })",
    )
    .unwrap();
    let out = faceflow_in(dir.path(), &["run", "ansi.ron", "--no-cache"]);
    let (_, e) = text(&out);
    assert!(out.status.success(), "{e}");
    assert!(!e.contains('\u{1b}') && !e.contains('\r'), "raw escapes printed: {e:?}");
    // `kind` twice is refused; a UTF-8 BOM is accepted; an empty FACEFLOW_CACHE is the default.
    std::fs::write(
        dir.path().join("twice.ron"),
        r#"Graph(version: 1, nodes: { "a": (kind: "Constant", kind: "Math", params: (value: 1.0)) })"#,
    )
    .unwrap();
    fails_with(dir.path(), &["validate", "twice.ron"], "`kind` is given twice");
    let bom = format!("\u{feff}{}", std::fs::read_to_string(dir.path().join("diamond.ron")).unwrap());
    std::fs::write(dir.path().join("bom.ron"), bom).unwrap();
    assert!(faceflow_in(dir.path(), &["validate", "bom.ron"]).status.success());
    let out = super::common::faceflow()
        .current_dir(dir.path())
        .env("FACEFLOW_CACHE", "")
        .args(["run", "diamond.ron"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out).1);
    assert!(dir.path().join(".faceflow/cache").join(faceflow::cache::MARKER).is_file());
}

#[test]
fn item_13_explain_after_an_output_file_was_deleted_says_it_will_run() {
    let dir = tempfile::tempdir().unwrap();
    phantom_writer(dir.path(), "out/v.nii");
    let out = faceflow_in(dir.path(), &["run", "writer.ron", "--cache-dir", "cache"]);
    assert!(out.status.success(), "{}", text(&out).1);
    std::fs::remove_file(dir.path().join("out/v.nii")).unwrap();
    let (o, _) = text(&faceflow_in(dir.path(), &["explain", "writer.ron", "--cache-dir", "cache"]));
    assert!(o.contains("will run  write") && o.contains("v.nii is missing"), "{o}");
    assert!(o.contains("cached    ph"), "{o}");
    let _ = Catalog::standard();
}

#[test]
fn item_12_paths_outside_the_graph_folder_and_working_directory_are_refused_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("case");
    let outside = dir.path().join("elsewhere");
    std::fs::create_dir_all(&case).unwrap();
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::write(outside.join("secret.ron"), "first line of a secret").unwrap();
    std::fs::write(
        case.join("g.ron"),
        r#"Graph(version: 1, nodes: { "p": (kind: "Constant", params: (value: include("../elsewhere/secret.ron"))) })"#,
    )
    .unwrap();
    let out = faceflow_in(&case, &["validate", "g.ron"]);
    let (o, e) = text(&out);
    assert!(!out.status.success());
    assert!(e.contains("is outside the folders this graph may use"), "{e}");
    assert!(!e.contains("secret") || !e.contains("first line"), "content echoed: {o}{e}");
    // Allowed explicitly, the include is read (and then fails as a number, quoting it).
    let out = faceflow_in(&case, &["validate", "g.ron", "--allow-path", "../elsewhere"]);
    let (_, e) = text(&out);
    assert!(!e.contains("is outside the folders"), "{e}");
    // An output outside is refused as well, before anything is written.
    std::fs::write(
        case.join("w.ron"),
        r#"Graph(version: 1, nodes: {
    "ph": (kind: "HeadPhantom", params: (dims: [8, 8, 8])),
    "w": (kind: "WriteVolume", params: (path: "../elsewhere/v.nii"), inputs: { "volume": "ph.ct" }),
})"#,
    )
    .unwrap();
    let out = faceflow_in(&case, &["run", "w.ron", "--no-cache"]);
    assert!(!out.status.success() && text(&out).1.contains("is outside the folders"));
    assert!(!outside.join("v.nii").exists());
}

#[test]
fn item_10_absurd_mesh_sizes_and_repeated_components_are_refused_at_validation() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("huge.ron"),
        r#"Graph(version: 1, nodes: {
    "shell": (kind: "CylinderShell", params: (n_phi: 100000, n_layers: 1000, n_z: 10000)),
})"#,
    )
    .unwrap();
    fails_with(dir.path(), &["validate", "huge.ron"], "above the limit of 20000000");
    let many = vec!["\"x\""; 1000].join(", ");
    std::fs::write(
        dir.path().join("comps.ron"),
        format!(
            r#"Graph(version: 1, nodes: {{
    "shell": (kind: "CylinderShell"),
    "p": (kind: "Prescribe", params: (components: [{many}]), inputs: {{ mesh: "shell" }}),
}})"#
        ),
    )
    .unwrap();
    fails_with(dir.path(), &["validate", "comps.ron"], "twice");
}
