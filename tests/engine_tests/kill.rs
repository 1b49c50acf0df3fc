//! kill -9 in the middle of a run leaves a consistent cache: finished nodes are reused,
//! every blob matches its name and every entry points at existing blobs.

use super::common::{faceflow, fixture};
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::Stdio;

const CHAIN: [&str; 7] = ["source", "step1", "step2", "step3", "step4", "step5", "step6"];

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        // A run killed right after creating the cache folder has not made `blobs` or `entries`
        // yet: nothing there to be inconsistent.
        let listing = match std::fs::read_dir(&d) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && d == dir => continue,
            r => r.unwrap(),
        };
        for e in listing {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out
}

/// Every blob hashes to its name (in its two-letter folder); every entry parses and references
/// blobs that exist with the recorded size. Returns the entry count.
pub fn assert_cache_consistent(cache: &Path) -> usize {
    for b in files_under(&cache.join("blobs")) {
        let name = b.file_name().unwrap().to_string_lossy().into_owned();
        let bytes = std::fs::read(&b).unwrap();
        assert_eq!(blake3::hash(&bytes).to_hex().as_str(), name, "blob {}", b.display());
        let folder = b.parent().unwrap().file_name().unwrap().to_string_lossy();
        assert_eq!(folder, &name[..2], "blob {} is in the wrong folder", b.display());
    }
    let entries = files_under(&cache.join("entries"));
    for e in &entries {
        assert_eq!(e.extension().and_then(|x| x.to_str()), Some("json"), "{}", e.display());
        let entry: faceflow::cache::Entry = serde_json::from_slice(&std::fs::read(e).unwrap())
            .unwrap_or_else(|err| panic!("entry {} does not parse: {err}", e.display()));
        for o in &entry.outputs {
            let blob = cache.join("blobs").join(&o.hash[..2]).join(&o.hash);
            let len = std::fs::metadata(&blob)
                .unwrap_or_else(|_| panic!("entry {} references missing blob {}", e.display(), o.hash))
                .len();
            assert_eq!(len, o.size, "blob {} has the wrong size", o.hash);
        }
    }
    entries.len()
}

/// Runs the chain, SIGKILLs it once `k` slow nodes have reported finishing, then re-runs.
fn kill_after(k: usize) {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let graph = fixture("chain.ron");
    let mut child = faceflow()
        .args(["run", graph.to_str().unwrap(), "--jobs", "1", "--cache-dir"])
        .arg(&cache)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn faceflow");
    let stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut finished = vec![];
    let mut log = vec![];
    for line in stderr.lines() {
        let line = line.unwrap();
        log.push(line.clone());
        if let Some(rest) = line.trim_start().strip_prefix("ran ") {
            let node = rest.split_whitespace().next().unwrap().to_string();
            if node.starts_with("step") {
                finished.push(node);
            }
            if finished.len() == k {
                break;
            }
        }
    }
    assert_eq!(finished.len(), k, "the run ended early:\n{}", log.join("\n"));
    child.kill().expect("SIGKILL");
    let status = child.wait().unwrap();
    assert!(!status.success(), "the run should have been killed");

    // What the killed run left behind is consistent.
    let entries = assert_cache_consistent(&cache);
    assert!(entries > k, "at least source and {k} step(s) are stored; found {entries} entries");

    let report = dir.path().join("report.json");
    let out = faceflow()
        .args(["run", graph.to_str().unwrap(), "--jobs", "1", "--cache-dir"])
        .arg(&cache)
        .arg("--report-json")
        .arg(&report)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(json["ok"], true);
    let status = |n: &str| -> String {
        json["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["node"] == n)
            .unwrap_or_else(|| panic!("`{n}` missing from {json}"))["status"]
            .as_str()
            .unwrap()
            .to_string()
    };
    for n in &finished {
        assert_eq!(status(n), "cached", "`{n}` had finished before the kill");
    }
    // Along the chain: a prefix comes from the cache, the rest runs.
    let statuses: Vec<String> = CHAIN.iter().map(|n| status(n)).collect();
    let n_cached = statuses.iter().take_while(|s| *s == "cached").count();
    assert!(n_cached > k, "{statuses:?}");
    assert!(statuses[n_cached..].iter().all(|s| s == "ran"), "{statuses:?}");
    assert_eq!(assert_cache_consistent(&cache), CHAIN.len());
}

#[test]
fn a_run_killed_after_one_node_resumes_from_the_cache() {
    kill_after(1);
}

#[test]
fn a_run_killed_after_two_nodes_resumes_from_the_cache() {
    kill_after(2);
}

#[test]
fn a_run_killed_after_four_nodes_resumes_from_the_cache() {
    kill_after(4);
}
