//! A corrupted cache blob is detected, its producer recomputed, and the results are unchanged.

use super::common::{copy_fixture, edit, executed, run};
use super::kill::assert_cache_consistent;
use faceflow::exec::{Event, RunReport};
use faceflow::port::hex;
use std::path::{Path, PathBuf};

/// Blob file of a node's output in a finished run.
fn blob_of(cache: &Path, r: &RunReport, node: &str, port: &str) -> PathBuf {
    let h = hex(&r.hashes[node][port]);
    cache.join("blobs").join(&h[..2]).join(h)
}

/// Runs the diamond graph, damages the blob of `victim` with `damage`, applies `downstream_edit`
/// so that a consumer of that blob must run, and returns the run after the damage together with
/// its events; the results are checked against the same edited graph's run on a clean cache.
fn corrupt_and_rerun(
    victim: &str,
    damage: impl FnOnce(&Path),
    downstream_edit: (&str, &str),
) -> (RunReport, Vec<Event>) {
    let dir = tempfile::tempdir().unwrap();
    let graph = copy_fixture(dir.path(), "diamond.ron");
    let cache = dir.path().join("cache");
    let (first, _) = run(&graph, &cache, 2);
    assert!(first.ok());
    damage(&blob_of(&cache, &first, victim, "value"));
    edit(&graph, downstream_edit.0, downstream_edit.1);
    let (after, events) = run(&graph, &cache, 2);
    assert!(after.ok(), "{:?}", after.outcomes);

    let clean_dir = tempfile::tempdir().unwrap();
    let clean_graph = copy_fixture(clean_dir.path(), "diamond.ron");
    edit(&clean_graph, downstream_edit.0, downstream_edit.1);
    let (reference, _) = run(&clean_graph, &clean_dir.path().join("cache"), 2);
    assert!(reference.ok());
    assert_eq!(after.hashes, reference.hashes, "results differ from a clean run");
    assert_cache_consistent(&cache);
    (after, events)
}

fn warnings(events: &[Event]) -> Vec<String> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Warning { message } => Some(message.clone()),
            _ => None,
        })
        .collect()
}

const RATIO_EDIT: (&str, &str) = (r#"params: (op: "div")"#, r#"params: (op: "sub")"#);

#[test]
fn a_flipped_byte_in_a_mid_graph_blob_is_detected_and_its_producer_recomputed() {
    let (after, events) = corrupt_and_rerun(
        "offset",
        |blob| {
            let mut bytes = std::fs::read(blob).unwrap();
            let mid = bytes.len() / 2;
            bytes[mid] ^= 0xff;
            std::fs::write(blob, bytes).unwrap();
        },
        RATIO_EDIT,
    );
    let w = warnings(&events);
    assert!(w.iter().any(|m| m.contains("`offset`") && m.contains("corrupt")), "no warning names `offset`: {w:?}");
    let ran = executed(&after);
    for n in ["offset", "ratio", "table"] {
        assert!(ran.contains(n), "`{n}` should have run: {ran:?}");
    }
    // Only the corrupted value's producer is recomputed, not its own inputs.
    for n in ["five", "capped", "slow_b", "slow_a"] {
        assert!(!ran.contains(n), "`{n}` should have come from the cache: {ran:?}");
    }
}

#[test]
fn a_truncated_blob_is_treated_as_missing_and_its_producer_recomputed() {
    let (after, _) = corrupt_and_rerun(
        "offset",
        |blob| {
            let bytes = std::fs::read(blob).unwrap();
            std::fs::write(blob, &bytes[..bytes.len() / 2]).unwrap();
        },
        RATIO_EDIT,
    );
    let ran = executed(&after);
    for n in ["offset", "ratio", "table"] {
        assert!(ran.contains(n), "`{n}` should have run: {ran:?}");
    }
    assert!(!ran.contains("slow_b"), "{ran:?}");
}

#[test]
fn a_corrupt_blob_shared_by_several_nodes_is_recomputed_back_to_its_first_producer() {
    // `five`, `capped` and `slow_b` all output 5 mm: one blob. `offset` needs it.
    let (after, events) = corrupt_and_rerun(
        "slow_b",
        |blob| {
            let mut bytes = std::fs::read(blob).unwrap();
            bytes[0] ^= 0x01;
            std::fs::write(blob, bytes).unwrap();
        },
        ("b: 3.0", "b: 4.0"),
    );
    assert!(!warnings(&events).is_empty());
    let ran = executed(&after);
    for n in ["slow_b", "offset", "ratio", "table"] {
        assert!(ran.contains(n), "`{n}` should have run: {ran:?}");
    }
}
