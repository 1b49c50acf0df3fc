//! The domain crate knows nothing of the engine: no viewer, graph or scheduler dependencies.

use std::process::Command;

/// `cargo tree -p faceflow-nodes -e normal --prefix none` plus `extra`: one crate name per line.
fn tree(extra: &[&str]) -> Vec<String> {
    let out = Command::new(env!("CARGO"))
        .args(["tree", "-p", "faceflow-nodes", "-e", "normal", "--prefix", "none"])
        .args(extra)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run cargo tree");
    assert!(out.status.success(), "cargo tree failed: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(text.starts_with("faceflow-nodes "), "{text}");
    text.lines().filter_map(|l| l.split_whitespace().next()).map(String::from).collect()
}

#[test]
fn faceflow_nodes_does_not_depend_on_rerun_or_petgraph_at_any_depth() {
    for name in tree(&[]) {
        assert!(
            name != "rerun" && !name.starts_with("re_") && name != "petgraph",
            "faceflow-nodes depends (perhaps indirectly) on `{name}`"
        );
    }
}

#[test]
fn faceflow_nodes_does_not_depend_on_crossbeam_itself() {
    // faer pulls in `crossbeam` for its own thread pool, so only direct dependencies are checked.
    let direct = tree(&["--depth", "1"]);
    assert!(direct.len() > 1, "{direct:?}");
    for name in direct {
        assert!(
            !name.starts_with("crossbeam") && name != "rerun" && name != "petgraph",
            "faceflow-nodes depends directly on `{name}`"
        );
    }
}

/// Rust source files under `dir`, recursively.
fn sources(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = vec![];
    for e in std::fs::read_dir(dir).expect("read src dir").flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(sources(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
    out
}

#[test]
fn graph_and_param_do_not_name_report_exec_or_cache() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = sources(&root.join("graph"));
    files.push(root.join("param.rs"));
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        for module in ["report", "exec", "cache"] {
            for form in [format!("crate::{module}"), format!("super::super::{module}")] {
                assert!(!text.contains(&form), "{} names `{form}`: graph and param sit below it", f.display());
            }
        }
    }
}
