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
