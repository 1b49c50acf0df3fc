//! A failing node blocks only its descendants; fixing it re-runs just what had not finished.

use super::common::{cached, copy_fixture, edit, executed, faceflow_in, names, outcomes, run, text};
use faceflow::exec::{Event, NodeOutcome};

#[test]
fn a_failing_node_blocks_its_descendants_while_an_independent_sibling_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let graph = copy_fixture(dir.path(), "failing.ron");
    let (r, events) = run(&graph, &dir.path().join("cache"), 2);
    assert!(!r.ok());
    let o = outcomes(&r);
    assert!(matches!(&o["broken"], NodeOutcome::Failed(e) if e.contains("division by zero")), "{:?}", o["broken"]);
    assert_eq!(o["after"], NodeOutcome::Blocked("broken".into()));
    assert_eq!(o["last"], NodeOutcome::Blocked("broken".into()));
    assert_eq!(executed(&r), names(&["five", "sibling", "sibling_out"]));
    let failures = r.failures();
    assert_eq!(failures.len(), 1);
    assert_eq!(failures[0].0, "broken");
    // Blocked nodes never start; the sibling branch ends.
    assert!(!events.iter().any(|e| matches!(e, Event::Start { node, .. } if node == "after" || node == "last")));
    assert!(events.iter().any(|e| matches!(e, Event::Blocked { node, by } if node == "last" && by == "broken")));
    assert!(events.iter().any(|e| matches!(e, Event::End { node, .. } if node == "sibling_out")));
    assert!(r.hashes.contains_key("sibling_out"));
    assert!(!r.hashes.contains_key("after"));
}

#[test]
fn the_cli_exits_non_zero_and_names_the_failed_node() {
    let dir = tempfile::tempdir().unwrap();
    copy_fixture(dir.path(), "failing.ron");
    let out = faceflow_in(dir.path(), &["run", "failing.ron", "--cache-dir", "cache"]);
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("error in node `broken`: invalid input: division by zero"), "{stderr}");
    assert!(stderr.contains("1 failed, 2 blocked"), "{stderr}");
    assert!(stderr.contains("blocked  last (upstream `broken` failed)"), "{stderr}");
}

#[test]
fn after_fixing_the_parameter_the_failed_node_reruns_while_completed_nodes_stay_cached() {
    let dir = tempfile::tempdir().unwrap();
    let graph = copy_fixture(dir.path(), "failing.ron");
    let cache = dir.path().join("cache");
    let (first, _) = run(&graph, &cache, 2);
    assert!(!first.ok());
    // Failures are not cached: an unchanged graph fails again, without re-running the rest.
    let (again, _) = run(&graph, &cache, 2);
    assert!(executed(&again).is_empty(), "{:?}", again.executed());
    assert_eq!(again.failures().len(), 1);
    assert_eq!(again.failures()[0].0, "broken");
    edit(&graph, "b: 0.0", "b: 2.0");
    let (fixed, _) = run(&graph, &cache, 2);
    assert!(fixed.ok(), "{:?}", fixed.outcomes);
    assert_eq!(executed(&fixed), names(&["broken", "after", "last"]));
    assert_eq!(cached(&fixed), names(&["five", "sibling", "sibling_out"]));
}
