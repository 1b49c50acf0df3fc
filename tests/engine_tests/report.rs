//! The per-run HTML report: written after every run (also a fully cached one), standalone
//! (images as data URIs), with timings and statistics; bad report paths are clear errors.

use super::common::{faceflow_in, fixture, text};
use std::path::{Path, PathBuf};

/// Copies the report fixture graph into a fresh folder; returns (folder, graph path).
fn setup() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let graph = dir.path().join("graph.ron");
    std::fs::copy(fixture("report/graph.ron"), &graph).unwrap();
    (dir, graph)
}

fn run_in(dir: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["run", "graph.ron", "--cache-dir", "cache", "-j", "2"];
    args.extend_from_slice(extra);
    let o = faceflow_in(dir, &args);
    let (out, err) = text(&o);
    assert!(o.status.success(), "run failed:\n{out}\n{err}");
    o
}

/// Decodes standard base64 (for checking the inlined images).
fn unbase64(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=').collect();
    let mut out = vec![];
    for chunk in bytes.chunks(4) {
        let n = chunk.iter().enumerate().fold(0u32, |n, (i, &c)| n | (u32::from(val(c)) << (18 - 6 * i)));
        out.extend_from_slice(&n.to_be_bytes()[1..chunk.len()]);
    }
    out
}

/// The inlined PNGs of a report.
fn images(html: &str) -> Vec<Vec<u8>> {
    html.split("src=\"data:image/png;base64,").skip(1).map(|s| unbase64(&s[..s.find('"').unwrap()])).collect()
}

/// Number of timing rows with this status.
fn status_count(html: &str, status: &str) -> usize {
    html.matches(&format!("class=\"{status}\">{status}</td>")).count()
}

#[test]
fn report_is_standalone_and_rewritten_on_a_cached_rerun() {
    let (dir, _graph) = setup();
    let o = run_in(dir.path(), &[]);
    let report = dir.path().join("out/report.html");
    assert!(text(&o).1.contains("report written to"), "{}", text(&o).1);
    let html = std::fs::read_to_string(&report).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    // Self-contained: the two PNGs the run wrote are inlined, nothing is linked.
    let imgs = images(&html);
    assert_eq!(imgs.len(), 2, "error map and profile plot");
    for (img, name) in imgs.iter().zip(["error_map.png", "profiles.png"]) {
        assert_eq!(&img[..8], b"\x89PNG\r\n\x1a\n");
        assert_eq!(img, &std::fs::read(dir.path().join("out").join(name)).unwrap(), "{name} inlined byte for byte");
    }
    for linked in ["src=\"http", "src=\"file", "href=\"", "<link", "<script"] {
        assert!(!html.contains(linked), "report links `{linked}`");
    }
    // Timings, statistics, plan, materials and inputs.
    assert_eq!(status_count(&html, "ran"), 10, "every node ran once");
    for needle in [
        "<h2>Timings</h2>",
        "error_volume_mm3",
        "median_abs_mm",
        "p95_abs_mm",
        "share_within_1mm",
        "share_within_2mm",
        "bilateral sagittal split",
        "pogonion_bone",
        "<td>fat</td>",
        "register.residuals",
        "register.transform",
        "blake3",
        "faceflow 0.",
    ] {
        assert!(html.contains(needle), "report lacks `{needle}`");
    }
    let first = std::fs::metadata(&report).unwrap().modified().unwrap();

    // A fully cached re-run writes the report again, listing every node as cached.
    std::thread::sleep(std::time::Duration::from_millis(20));
    run_in(dir.path(), &[]);
    let again = std::fs::read_to_string(&report).unwrap();
    assert!(std::fs::metadata(&report).unwrap().modified().unwrap() > first, "report rewritten");
    assert_eq!(status_count(&again, "cached"), 10);
    assert_eq!(status_count(&again, "ran"), 0);
    assert_eq!(images(&again).len(), 2);
    assert!(again.contains("error_volume_mm3"), "cached tables are loaded from the cache");
    // No temporary file is left beside it.
    let names: Vec<String> = std::fs::read_dir(dir.path().join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");

    // --report overrides the graph's field.
    run_in(dir.path(), &["--report", "elsewhere/r.html"]);
    assert!(dir.path().join("elsewhere/r.html").is_file());
}

#[test]
fn bad_report_paths_are_clear_errors() {
    let (dir, graph) = setup();
    let original = std::fs::read_to_string(&graph).unwrap();
    let cases = [
        ("report: \"out/report.txt\"", "ending in `.html`"),
        ("report: 5", "`report` is a path string"),
        ("report: \"graph.ron/report.html\"", "is a file"),
    ];
    for (field, want) in cases {
        std::fs::write(&graph, original.replace("report: \"out/report.html\"", field)).unwrap();
        let o = faceflow_in(dir.path(), &["validate", "graph.ron"]);
        let err = text(&o).1;
        assert!(!o.status.success(), "{field}: accepted");
        assert!(err.contains(want) && err.contains("graph.ron:6:"), "{field}: {err}");
    }
    std::fs::write(&graph, original.replace("report: \"out/report.html\"", "reprot: \"a.html\"")).unwrap();
    let err = text(&faceflow_in(dir.path(), &["validate", "graph.ron"])).1;
    assert!(err.contains("did you mean `report`"), "{err}");

    std::fs::write(&graph, &original).unwrap();
    std::fs::create_dir(dir.path().join("folder.html")).unwrap();
    let o = faceflow_in(dir.path(), &["run", "graph.ron", "--cache-dir", "cache", "--report", "folder.html"]);
    let err = text(&o).1;
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--report") && err.contains("is a folder") && err.contains("nothing was run"), "{err}");
}

#[test]
#[ignore = "runs the whole surgery graph (about a minute in the dev profile)"]
fn the_surgery_graph_writes_its_report() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("report.html");
    let o = faceflow_in(
        root,
        &["run", "graphs/surgery.ron", "--cache-dir", ".faceflow/cache", "--report", report.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let html = std::fs::read_to_string(&report).unwrap();
    for needle in
        ["error_map.png", "profiles.png", "before.png", "after.png", "error_volume_mm3", "Le Fort I", "formulation"]
    {
        assert!(html.contains(needle), "report lacks `{needle}`");
    }
    assert!(images(&html).len() >= 6);
}
