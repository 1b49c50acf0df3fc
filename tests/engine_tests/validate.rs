//! `faceflow validate`: every error at once, each at its file:line:col.

use super::common::{faceflow_in, fixture, shared_data, shared_data_candidates, text};
use faceflow::catalog::Catalog;
use faceflow::graph::{load, LoadError};

fn fixtures_dir() -> std::path::PathBuf {
    fixture("")
}

/// Headlines (`file:line:col: node `x`: message`) of a graph that must fail to load.
fn headlines(path: &std::path::Path) -> Vec<String> {
    match load(path, &Catalog::standard()) {
        Ok(_) => panic!("{} should not validate", path.display()),
        Err(LoadError::Invalid(diags, sources)) => diags.iter().map(|d| d.headline(&sources)).collect(),
        Err(e) => panic!("unexpected error: {e}"),
    }
}

const FIVE_ERRORS: [&str; 5] = [
    "five_errors.ron:6:24: node `typo`: unknown node kind `Constnt`",
    "five_errors.ron:7:51: node `sum`: unknown parameter `bee` for Math",
    "five_errors.ron:8:50: node `wait`: parameter `millis`: `millis` = 9999999 is outside [0, 600000]",
    "five_errors.ron:9:64: node `table`: input `values` refers to `nowhere`, which is not a node in this graph",
    "five_errors.ron:10:48: node `wrong`: port type mismatch: input `a` takes Scalar, but `rows.table` gives Table",
];

#[test]
fn validate_prints_all_five_errors_at_their_line_and_column_and_exits_non_zero() {
    let out = faceflow_in(&fixtures_dir(), &["validate", "five_errors.ron"]);
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(1), "stdout:\n{stdout}\nstderr:\n{stderr}");
    for h in FIVE_ERRORS {
        assert!(stderr.contains(h), "missing `{h}` in:\n{stderr}");
    }
    assert!(stderr.contains("five_errors.ron: 5 error(s); nothing was run"), "{stderr}");
    // Typo-level mistakes come with a suggestion.
    assert!(stderr.contains("did you mean `Constant`?"), "{stderr}");
    assert!(stderr.contains("did you mean `b`?"), "{stderr}");
}

#[test]
fn the_library_reports_exactly_the_five_errors_in_file_order() {
    let got = headlines(&fixture("five_errors.ron"));
    assert_eq!(got.len(), 5, "{got:#?}");
    for (g, want) in got.iter().zip(FIVE_ERRORS) {
        assert!(g.contains(want), "`{g}` should contain `{want}`");
    }
}

#[test]
fn validate_of_a_correct_graph_exits_zero() {
    let out = faceflow_in(&fixtures_dir(), &["validate", "diamond.ron"]);
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{stderr}");
    assert!(stdout.contains("diamond.ron: ok (11 nodes)"), "{stdout}");
}

#[test]
fn validate_checks_every_file_and_fails_if_any_is_wrong() {
    let out = faceflow_in(&fixtures_dir(), &["validate", "diamond.ron", "cycle.ron"]);
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(1), "stderr:\n{stderr}");
    assert!(stdout.contains("diamond.ron: ok"), "{stdout}");
    assert!(stderr.contains("cycle.ron:6:9:"), "{stderr}");
}

#[test]
fn a_syntax_error_is_reported_at_its_line_and_column() {
    let out = faceflow_in(&fixtures_dir(), &["validate", "syntax_error.ron"]);
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("syntax_error.ron:5:34: syntax error"), "{stderr}");
}

#[test]
fn a_cycle_error_names_the_whole_cycle() {
    let out = faceflow_in(&fixtures_dir(), &["validate", "cycle.ron"]);
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cycle.ron:6:9: node `a`: cycle: a → b → c → a"), "{stderr}");
    assert_eq!(headlines(&fixture("cycle.ron")).len(), 1);
}

#[test]
fn a_cycle_is_still_found_beside_a_node_of_unknown_kind() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("both.ron");
    std::fs::write(
        &path,
        r#"Graph(
    version: 1,
    nodes: {
        "ghost": (kind: "Nope"),
        "a": (kind: "Math", inputs: { "a": "b" }),
        "b": (kind: "Math", inputs: { "a": "a" }),
        "c": (kind: "Math", inputs: { "a": "ghost" }),
    },
)
"#,
    )
    .unwrap();
    let got = headlines(&path);
    assert_eq!(got.len(), 2, "{got:#?}");
    assert!(got[0].contains("both.ron:4:25: node `ghost`: unknown node kind `Nope`"), "{got:#?}");
    assert!(got[1].contains("both.ron:5:9: node `a`: cycle: a → b → a"), "{got:#?}");
}

#[test]
fn run_refuses_an_invalid_graph_without_running_anything() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let out = faceflow_in(&fixtures_dir(), &["run", "five_errors.ron", "--cache-dir", cache.to_str().unwrap()]);
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("nothing was run"), "{stderr}");
    assert!(!stderr.contains("  ran "), "{stderr}");
}

/// The shipped pipelines in graphs/ (files that start a `Graph(`, not the included parameter
/// files), split by whether they read the shared data (`../../shared/data/…` paths).
fn shipped_graphs() -> (Vec<std::path::PathBuf>, Vec<std::path::PathBuf>) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("graphs");
    let (mut plain, mut with_data) = (vec![], vec![]);
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "ron") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        if text.lines().any(|l| l.trim_start().starts_with("Graph(")) {
            let bucket = if text.contains("shared/data") { &mut with_data } else { &mut plain };
            bucket.push(p);
        }
    }
    plain.sort();
    with_data.sort();
    (plain, with_data)
}

fn assert_validates(p: &std::path::Path) {
    if let Err(err) = load(p, &Catalog::standard()) {
        panic!("{} does not validate: {err}", p.display());
    }
}

/// Every pipeline shipped in graphs/ that needs no shared data validates, so a node or parameter
/// rename cannot silently break one (those reading the data: the `shared_data_` test below).
#[test]
fn every_shipped_graph_validates() {
    let (plain, _) = shipped_graphs();
    for p in &plain {
        assert_validates(p);
    }
    assert!(plain.len() >= 4, "only {} graphs found: {plain:?}", plain.len());
}

/// Every shipped pipeline that reads ../shared/data validates against the real files (input
/// paths must exist). With the data beside the repository the graphs validate in place; with
/// only the `/work/shared/data` fallback, graphs/ is copied and its `../../shared/data` paths
/// made absolute. Fails naming the missing files when neither holds them.
#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_every_shipped_graph_reading_the_data_validates() {
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("graphs");
    let (_, with_data) = shipped_graphs();
    assert!(with_data.len() >= 4, "only {} graphs read the shared data: {with_data:?}", with_data.len());
    // The data files they read, e.g. `cthead/cthead_hu.nii.gz`.
    let mut rels: Vec<String> = vec![];
    for p in &with_data {
        let text = std::fs::read_to_string(p).unwrap();
        for piece in text.split("../../shared/data/").skip(1) {
            rels.push(piece.split('"').next().unwrap().to_string());
        }
    }
    rels.sort();
    rels.dedup();
    let data = shared_data(&rels.iter().map(String::as_str).collect::<Vec<_>>());
    if data == shared_data_candidates()[0] {
        with_data.iter().for_each(|p| assert_validates(p));
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    for sub in ["", "data"] {
        std::fs::create_dir_all(tmp.path().join(sub)).unwrap();
        for e in std::fs::read_dir(src.join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, tmp.path().join(sub).join(p.file_name().unwrap())).unwrap();
            }
        }
    }
    let abs = format!("{}/", data.display());
    for p in &with_data {
        let copy = tmp.path().join(p.file_name().unwrap());
        let text = std::fs::read_to_string(&copy).unwrap().replace("../../shared/data/", &abs);
        std::fs::write(&copy, text).unwrap();
        assert_validates(&copy);
    }
}
