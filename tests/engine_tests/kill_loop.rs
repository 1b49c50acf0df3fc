//! The kill-and-rerun loop over a shipped pipeline: `faceflow run` is SIGKILLed at ≥ 50 seeded
//! random moments spread over the duration of an uninterrupted run. After every kill the cache
//! is consistent (each entry's blobs exist and hash to their names, no temp file counts as an
//! entry, `faceflow cache stats` agrees); every later run takes each node finished before from
//! the cache; each completed run's output hashes equal those of the uninterrupted reference run.
//!
//! Kills share one cache until a run outlives its kill moment (a "round" completes); the next
//! round starts from an empty cache, so early moments (loading, the first nodes) keep being hit.

use super::common::{faceflow, load_graph};
use super::kill::assert_cache_consistent;
use faceflow::cache::DiskCache;
use faceflow::exec::{Engine, RunOptions};
use faceflow::node::CachePolicy;
use faceflow::port::{hex, Data};
use faceflow_nodes::{Cell, Table};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

/// Output hash per `node.port`.
type Hashes = BTreeMap<String, String>;

/// What a loop did, for the report in docs/reliability.md.
#[derive(Debug, Default)]
struct LoopSummary {
    reference_s: f64,
    kills: usize,
    /// Kills whose run had not finished any node yet (loading, caching, the first node).
    kills_before_any_node: usize,
    /// Runs that finished before their kill moment (one per round), plus the final one.
    completions: usize,
    /// (Later run, node) pairs where a node finished before a kill came from the cache.
    reused_after_kill: usize,
    /// Kill moments per tenth of the reference duration.
    deciles: [usize; 10],
}

/// A seeded xorshift64 generator: uniform in [0, 1).
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Copies the shipped `graphs/` folder (graphs, included tables, plans, landmark files) so that
/// the writer nodes write under the temp folder (`../out/`), not into the repository.
fn copy_graphs(dest: &Path) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("graphs");
    let to = dest.join("graphs");
    let mut stack = vec![(src, to.clone())];
    while let Some((from, into)) = stack.pop() {
        std::fs::create_dir_all(&into).unwrap();
        for e in std::fs::read_dir(&from).unwrap() {
            let p = e.unwrap().path();
            let target = into.join(p.file_name().unwrap());
            if p.is_dir() {
                stack.push((p, target));
            } else {
                std::fs::copy(&p, &target).unwrap();
            }
        }
    }
    to
}

/// Every node's output hashes, read through a fresh engine that must take all of them from the
/// cache (nothing runs).
fn cached_hashes(graph: &Path, cache: &Path) -> Hashes {
    let mut engine = Engine::new(Some(DiskCache::open(cache).expect("open cache")));
    let (tx, _rx) = crossbeam::channel::unbounded();
    let g = load_graph(graph);
    let report = engine.run(&g, &RunOptions { jobs: 1, ..Default::default() }, &tx);
    assert!(report.ok(), "{:?}", report.outcomes);
    let stored = stored_nodes(graph);
    let executed: Vec<&str> = report.executed().into_iter().filter(|n| stored.contains(*n)).collect();
    assert!(executed.is_empty(), "after a completed run every stored node is cached: {executed:?}");
    let mut out = Hashes::new();
    for (node, ports) in &report.hashes {
        for (port, h) in ports {
            out.insert(format!("{node}.{port}"), hex(h));
        }
    }
    out
}

/// The nodes whose results go to the disk cache (policy `Default`; `Always` and `NeverStore`
/// nodes run again in every process by design).
fn stored_nodes(graph: &Path) -> BTreeSet<String> {
    load_graph(graph).nodes.iter().filter(|n| n.cache == CachePolicy::Default).map(|n| n.name.clone()).collect()
}

/// The value of a table with its wall-clock rows (`measure` ending in `_s`, e.g. `solve_s`) left
/// out: they differ between any two runs.
fn without_timings(d: &Data) -> Option<Table> {
    let Data::Table(t) = d else { return None };
    let timing = |r: &Vec<Cell>| matches!(r.first(), Some(Cell::Text(m)) if m.ends_with("_s"));
    Some(Table { columns: t.columns.clone(), rows: t.rows.iter().filter(|r| !timing(r)).cloned().collect() })
}

/// Every output equals the reference: the same hash, or a table that differs in timings only.
fn assert_same_outputs(reference: (&Hashes, &Path), got: (&Hashes, &Path)) {
    assert_eq!(reference.0.keys().collect::<Vec<_>>(), got.0.keys().collect::<Vec<_>>());
    for (port, h) in reference.0 {
        let g = &got.0[port];
        if g == h {
            continue;
        }
        let read = |cache: &Path, hash: &str| DiskCache::open(cache).unwrap().read_blob(hash).unwrap();
        let (a, b) = (read(reference.1, h), read(got.1, g));
        match (without_timings(&a), without_timings(&b)) {
            (Some(a), Some(b)) if a == b => {}
            _ => panic!("`{port}` differs from the uninterrupted run ({h} vs {g})"),
        }
    }
}

/// Node names on the run log's lines that start with `word` (`start`, `ran`, `cached`).
fn logged(log: &str, word: &str) -> BTreeSet<String> {
    log.lines()
        .filter_map(|l| l.trim_start().strip_prefix(word)?.strip_prefix(' '))
        .filter_map(|rest| rest.split_whitespace().next().map(String::from))
        .collect()
}

/// `faceflow cache stats` succeeds and counts exactly the valid entries (temp files apart).
fn assert_stats_agree(cache: &Path, entries: usize) {
    let out = faceflow().args(["cache", "stats", "--cache-dir"]).arg(cache).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "cache stats failed: {}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains(&format!(": {entries} entries,")), "stats disagree with {entries} entries: {stdout}");
}

/// Starts `faceflow run` on `graph` and `cache`, its log going to `log`.
fn spawn_run(graph: &Path, cache: &Path, log: &Path) -> std::process::Child {
    faceflow()
        .args(["run", graph.to_str().unwrap(), "--jobs", "2", "--cache-dir"])
        .arg(cache)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(log).unwrap())
        .spawn()
        .expect("spawn faceflow")
}

/// Runs `graph` (a file under `graphs/`) uninterrupted once, then kills `kills` runs; see the
/// module doc. Panics on any inconsistency.
fn kill_loop(graph_name: &str, kills: usize, seed: u64) -> LoopSummary {
    let dir = tempfile::tempdir().unwrap();
    let graph = copy_graphs(dir.path()).join(graph_name);
    let log = dir.path().join("run.log");
    let mut s = LoopSummary::default();

    let ref_cache = dir.path().join("reference");
    let t0 = Instant::now();
    let status = spawn_run(&graph, &ref_cache, &log).wait().unwrap();
    s.reference_s = t0.elapsed().as_secs_f64();
    assert!(status.success(), "the reference run failed:\n{}", std::fs::read_to_string(&log).unwrap());
    let reference = cached_hashes(&graph, &ref_cache);
    let nodes = load_graph(&graph).nodes.len();
    let stored = stored_nodes(&graph);

    let cache = dir.path().join("cache");
    let mut rng = Rng(seed);
    // Nodes finished (reported `ran`) in the current round, before some kill.
    let mut finished: BTreeSet<String> = BTreeSet::new();
    let check_completed = |s: &mut LoopSummary, text: &str, finished: &BTreeSet<String>| {
        let cached = logged(text, "cached");
        assert!(finished.is_subset(&cached), "finished nodes not reused: {finished:?}, cached {cached:?}\n{text}");
        s.completions += 1;
        assert_same_outputs((&reference, &ref_cache), (&cached_hashes(&graph, &cache), &cache));
    };
    while s.kills < kills {
        let moment = rng.next_f64();
        let deadline = Duration::from_secs_f64(moment * s.reference_s);
        let fresh = !cache.exists();
        let mut child = spawn_run(&graph, &cache, &log);
        let started = Instant::now();
        let exited = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break Some(status);
            }
            if started.elapsed() >= deadline {
                break None;
            }
            std::thread::sleep(Duration::from_millis(2));
        };
        let text = std::fs::read_to_string(&log).unwrap();
        // Nothing finished before is started again, whether this run is killed or completes.
        let started_nodes = logged(&text, "start");
        assert!(finished.is_disjoint(&started_nodes), "re-ran finished nodes {finished:?}:\n{text}");
        s.reused_after_kill += finished.intersection(&logged(&text, "cached")).count();
        if let Some(status) = exited {
            assert!(status.success(), "a run failed:\n{text}");
            if fresh {
                // A whole run was faster than the reference (load varies): spread later moments
                // over the shorter duration, so that they still land inside runs.
                s.reference_s = s.reference_s.min(started.elapsed().as_secs_f64());
            }
            check_completed(&mut s, &text, &finished);
            finished.clear();
            std::fs::remove_dir_all(&cache).unwrap();
            continue;
        }
        child.kill().expect("SIGKILL");
        child.wait().unwrap();
        // What the log shows finished before the kill: a `ran` line follows the node's store.
        let text = std::fs::read_to_string(&log).unwrap();
        let ran: BTreeSet<String> = logged(&text, "ran").intersection(&stored).cloned().collect();
        s.kills += 1;
        s.deciles[((moment * 10.0) as usize).min(9)] += 1;
        if ran.is_empty() && finished.is_empty() {
            s.kills_before_any_node += 1;
        }
        finished.extend(ran);
        if cache.exists() {
            let entries = assert_cache_consistent(&cache);
            assert!(entries >= finished.len(), "{entries} entries for {} finished nodes", finished.len());
            assert_stats_agree(&cache, entries);
        } else {
            assert!(finished.is_empty(), "nodes finished without a cache folder");
        }
    }
    // The final, clean completion.
    let status = spawn_run(&graph, &cache, &log).wait().unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(status.success(), "the final run failed:\n{text}");
    assert!(finished.is_disjoint(&logged(&text, "start")), "re-ran finished nodes {finished:?}:\n{text}");
    s.reused_after_kill += finished.len();
    check_completed(&mut s, &text, &finished);
    assert_eq!(assert_cache_consistent(&cache), stored.len(), "one entry per stored node after completion");
    eprintln!("kill loop over {graph_name} ({nodes} nodes): {s:?}");
    s
}

/// CI: 50 kills over `graphs/lame.ron` (the Lamé verification: 5 nodes, the FEM solve dominating).
#[test]
fn fifty_random_kills_of_the_lame_pipeline_leave_the_cache_consistent_and_lose_nothing() {
    let s = kill_loop("lame.ron", 50, 0x5EED_F1CE);
    assert_eq!(s.kills, 50);
    assert!(s.deciles.iter().filter(|&&n| n > 0).count() >= 7, "kill moments not spread: {:?}", s.deciles);
    assert!(s.reused_after_kill > 0, "no kill ever left a finished node to reuse: {s:?}");
}

/// The same loop over the whole surgery pipeline (phantom CT → segmentation → scan → prisms →
/// plan → FEM → outputs); each uninterrupted run takes about 25 s, so the loop takes a while.
#[test]
#[ignore = "slow: about 50 × 25 s; run with `cargo test --test engine surgery_pipeline -- --ignored`"]
fn fifty_random_kills_of_the_surgery_pipeline_leave_the_cache_consistent_and_lose_nothing() {
    let s = kill_loop("surgery.ron", 50, 0x5EED_5EED);
    assert_eq!(s.kills, 50);
    assert!(s.reused_after_kill > 0, "no kill ever left a finished node to reuse: {s:?}");
}
