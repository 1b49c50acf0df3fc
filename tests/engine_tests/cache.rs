//! The content-addressed cache: what re-runs after an edit, early cutoff, and `explain`.

use super::common::{cached, copy_fixture, edit, executed, faceflow_in, load_graph, names, run, text};
use faceflow::cache::DiskCache;
use faceflow::exec::{explain, Event};

const ALL: [&str; 11] =
    ["five", "two", "scaled", "capped", "slow_a", "slow_b", "offset", "ratio", "side", "side_sq", "table"];

/// A temp folder with an editable copy of the diamond graph and a cache that has seen one run.
fn warmed() -> (tempfile::TempDir, std::path::PathBuf, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let graph = copy_fixture(dir.path(), "diamond.ron");
    let cache = dir.path().join("cache");
    let (first, _) = run(&graph, &cache, 2);
    assert!(first.ok(), "{:?}", first.outcomes);
    assert_eq!(executed(&first), names(&ALL));
    (dir, graph, cache)
}

#[test]
fn a_first_run_executes_every_node_and_a_second_run_none() {
    let (_dir, graph, cache) = warmed();
    let (second, events) = run(&graph, &cache, 2);
    assert!(second.ok());
    assert!(executed(&second).is_empty(), "{:?}", second.executed());
    assert_eq!(cached(&second), names(&ALL));
    assert!(!events.iter().any(|e| matches!(e, Event::Start { .. })));
}

#[test]
fn editing_a_mid_graph_parameter_reruns_exactly_that_node_and_its_descendants() {
    let (_dir, graph, cache) = warmed();
    edit(&graph, r#""scaled": (kind: "Math", params: (op: "mul")"#, r#""scaled": (kind: "Math", params: (op: "add")"#);
    let g = load_graph(&graph);
    let scaled = g.index_of("scaled").unwrap();
    let mut expected = names(&["scaled"]);
    expected.extend(g.descendants(scaled).into_iter().map(|i| g.nodes[i].name.clone()));
    assert_eq!(expected, names(&["scaled", "slow_a", "ratio", "table"]));
    let (third, _) = run(&graph, &cache, 2);
    assert!(third.ok());
    assert_eq!(executed(&third), expected);
    // Execution starts in dependency order.
    assert_eq!(third.executed(), ["scaled", "slow_a", "ratio", "table"]);
}

#[test]
fn editing_an_unrelated_branch_reruns_only_that_branch() {
    let (_dir, graph, cache) = warmed();
    edit(&graph, "value: 7.0", "value: 8.0");
    let (r, _) = run(&graph, &cache, 2);
    assert!(r.ok());
    assert_eq!(executed(&r), names(&["side", "side_sq", "table"]));
    // The slow branches were not touched.
    assert!(cached(&r).is_superset(&names(&["slow_a", "slow_b", "ratio"])));
}

#[test]
fn a_rerun_whose_output_is_bit_identical_does_not_rerun_its_descendants() {
    let (_dir, graph, cache) = warmed();
    // max(5, 1) = max(5, 0.5) = 5: `capped` must re-run, but its output hash stays the same.
    edit(&graph, r#"(op: "max", b: 1.0)"#, r#"(op: "max", b: 0.5)"#);
    let (r, events) = run(&graph, &cache, 2);
    assert!(r.ok());
    assert_eq!(executed(&r), names(&["capped"]));
    let unchanged = events.iter().find_map(|e| match e {
        Event::End { node, unchanged, .. } if node == "capped" => Some(*unchanged),
        _ => None,
    });
    assert_eq!(unchanged, Some(true), "the End event flags the cutoff");
    // And the next run needs nothing at all.
    let (again, _) = run(&graph, &cache, 2);
    assert!(executed(&again).is_empty(), "{:?}", again.executed());
}

#[test]
fn explain_names_the_changed_parameter_and_the_nodes_that_follow_it() {
    let (dir, graph, cache) = warmed();
    let disk = DiskCache::open(&cache).unwrap();
    let plan = explain(&load_graph(&graph), Some(&disk), None);
    assert!(plan.iter().all(|l| l.cached), "{plan:#?}");

    edit(&graph, r#"(op: "max", b: 1.0)"#, r#"(op: "max", b: 0.5)"#);
    let plan = explain(&load_graph(&graph), Some(&disk), None);
    let line = |n: &str| plan.iter().find(|l| l.node == n).unwrap().clone();
    assert!(line("five").cached);
    assert!(line("scaled").cached);
    assert!(line("slow_a").cached);
    let capped = line("capped");
    assert!(!capped.cached);
    assert_eq!(capped.reasons, ["parameter `b` changed (1 → 0.5)"]);
    let slow_b = line("slow_b");
    assert!(!slow_b.cached);
    assert!(slow_b.reasons[0].contains("upstream `capped` will run"), "{slow_b:?}");

    // The CLI prints the same plan.
    let out = faceflow_in(dir.path(), &["explain", "diamond.ron", "--cache-dir", cache.to_str().unwrap()]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("cached    five"), "{stdout}");
    assert!(stdout.contains("will run  capped: parameter `b` changed (1 → 0.5)"), "{stdout}");
    assert!(stdout.contains("will run  slow_b: upstream `capped` will run"), "{stdout}");
}

#[test]
fn explain_of_a_graph_never_run_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let graph = copy_fixture(dir.path(), "diamond.ron");
    let disk = DiskCache::open(&dir.path().join("cache")).unwrap();
    let plan = explain(&load_graph(&graph), Some(&disk), None);
    let five = plan.iter().find(|l| l.node == "five").unwrap();
    assert!(!five.cached);
    assert_eq!(five.reasons, ["never run before"]);
}

#[test]
fn the_cli_reuses_the_cache_across_processes() {
    let dir = tempfile::tempdir().unwrap();
    copy_fixture(dir.path(), "diamond.ron");
    let args = ["run", "diamond.ron", "--jobs", "2", "--cache-dir", "cache"];
    let first = faceflow_in(dir.path(), &args);
    let (_, stderr) = text(&first);
    assert!(first.status.success(), "{stderr}");
    assert!(stderr.contains("11 node(s): 11 ran, 0 cached"), "{stderr}");
    let second = faceflow_in(dir.path(), &args);
    let (_, stderr) = text(&second);
    assert!(second.status.success(), "{stderr}");
    assert!(stderr.contains("11 node(s): 0 ran, 11 cached"), "{stderr}");
}

#[test]
fn two_nodes_with_the_same_kind_parameters_and_inputs_share_one_result() {
    let dir = tempfile::tempdir().unwrap();
    let graph = dir.path().join("twins.ron");
    std::fs::write(
        &graph,
        r#"Graph(
    version: 1,
    nodes: {
        "source": (kind: "Constant", params: (value: 1.0)),
        "left": (kind: "Delay", params: (millis: 10), inputs: { "input": "source" }),
        "right": (kind: "Delay", params: (millis: 10), inputs: { "input": "source" }),
    },
)
"#,
    )
    .unwrap();
    // One job: `left` finishes before `right` is looked up, so `right` is a cache hit.
    let (r, _) = run(&graph, &dir.path().join("cache"), 1);
    assert!(r.ok());
    assert_eq!(executed(&r), names(&["source", "left"]));
    assert_eq!(cached(&r), names(&["right"]));
    assert_eq!(r.hashes["left"], r.hashes["right"]);
}
