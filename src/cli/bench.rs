//! `faceflow bench`: engine overheads on a synthetic graph, and the shipped pipeline's no-op re-run.

use faceflow::cache::DiskCache;
use faceflow::catalog::Catalog;
use faceflow::exec::{Engine, RunOptions};
use faceflow::graph::load;
use std::path::Path;
use std::time::Instant;

/// A layered graph of `n` cheap `Math` nodes: each adds the outputs of up to two earlier nodes.
pub fn synthetic_graph(n: usize) -> String {
    let mut s = String::from("Graph(version: 1, nodes: {\n  \"n0\": (kind: \"Constant\", params: { value: 1.0 }),\n");
    for i in 1..n {
        let a = (i - 1) / 2;
        if i % 3 == 0 && i >= 2 {
            s += &format!(
                "  \"n{i}\": (kind: \"Math\", inputs: {{ a: \"n{a}\", b: \"n{}\" }}, params: {{ op: \"add\" }}),\n",
                i - 2
            );
        } else {
            s += &format!(
                "  \"n{i}\": (kind: \"Math\", inputs: {{ a: \"n{a}\" }}, params: {{ op: \"add\", b: {i}.0 }}),\n"
            );
        }
    }
    s + "})\n"
}

/// `n` independent `Constant` nodes and a `n`-long chain of `Math` nodes: the shapes whose
/// scheduling was quadratic before the heap-based scheduler.
fn wide_and_chain(n: usize) -> (String, String) {
    let mut wide = String::from("Graph(version: 1, nodes: {\n");
    let mut chain =
        String::from("Graph(version: 1, nodes: {\n  \"c0\": (kind: \"Constant\", params: { value: 0.0 }),\n");
    for i in 0..n {
        wide += &format!("  \"w{i}\": (kind: \"Constant\", params: {{ value: {i}.0 }}),\n");
        if i > 0 {
            chain += &format!(
                "  \"c{i}\": (kind: \"Math\", inputs: {{ a: \"c{}\" }}, params: {{ op: \"add\", b: 1.0 }}),\n",
                i - 1
            );
        }
    }
    (wide + "})\n", chain + "})\n")
}

/// Load, cold run and cached re-run times of the 10k-node wide graph and chain.
fn bench_shapes(
    dir: &Path,
    catalog: &Catalog,
    opts: &RunOptions,
    tx: &crossbeam::channel::Sender<faceflow::exec::Event>,
) -> serde_json::Value {
    let (wide, chain) = wide_and_chain(10_000);
    let mut out = serde_json::Map::new();
    for (name, text) in [("wide_10k", wide), ("chain_10k", chain)] {
        let p = dir.join(format!("{name}.ron"));
        std::fs::write(&p, text).expect("write graph");
        let (g, load_s) = time(|| load(&p, catalog).expect("valid"));
        let cache = dir.join(format!("{name}-cache"));
        let (r1, cold_s) = time(|| Engine::new(Some(DiskCache::open(&cache).expect("cache"))).run(&g, opts, tx));
        let (r2, cached_s) = time(|| Engine::new(Some(DiskCache::open(&cache).expect("cache"))).run(&g, opts, tx));
        assert!(r1.ok() && r2.executed().is_empty(), "shape benchmark runs must behave");
        out.insert(
            name.into(),
            serde_json::json!({"load_validate_s": load_s, "cold_disk_run_s": cold_s, "cached_rerun_s": cached_s}),
        );
    }
    serde_json::Value::Object(out)
}

fn time<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t = Instant::now();
    let r = f();
    (r, t.elapsed().as_secs_f64())
}

/// Runs the benchmark and writes JSON to `out`.
pub fn bench(out: &Path, n: usize, shipped: &Path, catalog: &Catalog) -> i32 {
    let dir = std::env::temp_dir().join(format!("faceflow-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let gpath = dir.join("synthetic.ron");
    std::fs::write(&gpath, synthetic_graph(n)).expect("write graph");
    let (graph, load_s) = time(|| load(&gpath, catalog).expect("synthetic graph is valid"));
    let (tx, rx) = crossbeam::channel::bounded(4096);
    let drain = std::thread::spawn(move || for _ in rx.iter() {});
    let opts = RunOptions { jobs: 2, load_cached_outputs: false, ..Default::default() };

    // Baseline: the same node computations called directly, in topological order, no engine.
    let (_, direct_s) = time(|| {
        let mut values: Vec<Option<std::sync::Arc<faceflow::port::Data>>> = vec![None; graph.nodes.len()];
        for &i in &graph.order {
            let gn = &graph.nodes[i];
            let inputs = gn.inputs.iter().map(|e| (e.port.clone(), values[e.from].clone().expect("topo"))).collect();
            let (memo, used, stats) = (faceflow::exec::Memo::default(), Default::default(), Default::default());
            let ctx = faceflow::node::Ctx {
                node: &gn.name,
                params: &gn.params,
                typed: gn.typed.as_ref(),
                inputs: &inputs,
                graph_dir: &graph.dir,
                progress: &|_, _| {},
                record_items: &gn.record_items,
                memo: faceflow::exec::MemoUse { memo: &memo, used: &used },
                stats: &stats,
            };
            let o = gn.node.run(&ctx).expect("math runs");
            values[i] = o.into_values().next().map(std::sync::Arc::new);
        }
    });
    let mut mem = Engine::new(None);
    let (r1, cold_mem_s) = time(|| mem.run(&graph, &opts, &tx));
    let (r2, warm_mem_s) = time(|| mem.run(&graph, &opts, &tx));
    let disk = DiskCache::open(&dir.join("cache")).expect("cache");
    let mut eng = Engine::new(Some(disk.clone()));
    let (_, cold_disk_s) = time(|| eng.run(&graph, &opts, &tx));
    let mut fresh = Engine::new(Some(disk));
    let (r4, warm_disk_s) = time(|| fresh.run(&graph, &opts, &tx));
    assert!(r1.ok() && r2.executed().is_empty() && r4.executed().is_empty(), "bench runs must behave");

    let shapes = bench_shapes(&dir, catalog, &opts, &tx);

    // The shipped pipeline: warm its cache, then time load + validate + a no-op run.
    let shipped_v = if shipped.exists() {
        let cache_dir = dir.join("shipped-cache");
        let g = load(shipped, catalog).expect("shipped graph is valid");
        let mut e = Engine::new(Some(DiskCache::open(&cache_dir).expect("cache")));
        let (first, first_s) = time(|| e.run(&g, &opts, &tx));
        let (noop, noop_s) = time(|| {
            let g = load(shipped, catalog).expect("valid");
            let mut e = Engine::new(Some(DiskCache::open(&cache_dir).expect("cache")));
            e.run(&g, &opts, &tx)
        });
        serde_json::json!({
            "graph": shipped.display().to_string(), "nodes": g.nodes.len(), "ok": first.ok(),
            "first_run_s": first_s, "noop_rerun_s": noop_s, "noop_executed": noop.executed().len(),
        })
    } else {
        serde_json::Value::Null
    };
    drop(tx);
    let _ = drain.join();
    let per = |s: f64| s / n as f64 * 1e6;
    let v = serde_json::json!({
        "machine": { "cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0), "jobs": opts.jobs },
        "synthetic": {
            "nodes": n, "load_validate_s": load_s,
            "direct_compute_s": direct_s,
            "cold_memory_run_s": cold_mem_s, "scheduling_overhead_us_per_node": per(cold_mem_s - direct_s),
            "overhead_ratio_vs_direct": cold_mem_s / direct_s.max(1e-12),
            "noop_memory_run_s": warm_mem_s, "memory_lookup_us_per_node": per(warm_mem_s),
            "cold_disk_run_s": cold_disk_s, "disk_store_us_per_node": per(cold_disk_s - cold_mem_s),
            "noop_disk_run_s": warm_disk_s, "disk_lookup_us_per_node": per(warm_disk_s),
        },
        "shapes": shapes,
        "shipped": shipped_v,
    });
    let _ = std::fs::remove_dir_all(&dir);
    let text = serde_json::to_string_pretty(&v).expect("json");
    println!("{text}");
    if let Err(e) = std::fs::write(out, text) {
        eprintln!("error: cannot write {}: {e}", out.display());
        return 2;
    }
    0
}
