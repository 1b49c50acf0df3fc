//! `faceflow run`, `validate`, `explain` and `watch`.

use faceflow::cache::DiskCache;
use faceflow::catalog::Catalog;
use faceflow::exec::{explain, graph_id, Engine, NodeOutcome, RunOptions, RunReport};
use faceflow::graph::{load, Graph, LoadError};
use faceflow::viewer::{Target, Viewer};
use std::path::{Path, PathBuf};

/// Loads a graph, printing every diagnostic with its snippet on failure.
pub fn load_or_report(path: &Path, catalog: &Catalog) -> Option<Graph> {
    match load(path, catalog) {
        Ok(g) => Some(g),
        Err(LoadError::Invalid(diags, sources)) => {
            for d in &diags {
                eprintln!("{}", d.render(&sources));
            }
            eprintln!("{}: {} error(s); nothing was run", path.display(), diags.len());
            None
        }
        Err(e) => {
            eprintln!("error: {e}");
            None
        }
    }
}

/// Opens the disk cache, or explains why it runs from memory only.
pub fn open_cache(dir: &Path, disabled: bool) -> Option<DiskCache> {
    if disabled {
        return None;
    }
    match DiskCache::open(dir) {
        Ok(c) => Some(c),
        Err(e) => {
            // Policy: an unusable cache folder never stops a run; results stay in memory.
            eprintln!("warning: {e}; running with the in-memory cache only");
            None
        }
    }
}

/// Options shared by `run` and `watch`.
pub struct RunArgs {
    /// The graph file.
    pub file: PathBuf,
    /// Worker slots.
    pub jobs: usize,
    /// Viewer target.
    pub rerun: Option<Target>,
    /// Cache folder.
    pub cache_dir: PathBuf,
    /// Memory only.
    pub no_cache: bool,
    /// Print the plan before running.
    pub explain: bool,
    /// Write the report as JSON here.
    pub report_json: Option<PathBuf>,
    /// Largest accepted volume output, in voxels.
    pub max_voxels: Option<u64>,
    /// Write the HTML run report here (overrides the graph's `report:`).
    pub report: Option<PathBuf>,
}

fn print_report(r: &RunReport) {
    let ran = r.outcomes.iter().filter(|(_, o)| matches!(o, NodeOutcome::Ran { .. })).count();
    let cached = r.outcomes.iter().filter(|(_, o)| matches!(o, NodeOutcome::Cached)).count();
    let failed: Vec<_> = r.failures();
    let blocked = r.outcomes.iter().filter(|(_, o)| matches!(o, NodeOutcome::Blocked(_))).count();
    eprintln!(
        "faceflow: {} node(s): {ran} ran, {cached} cached, {} failed, {blocked} blocked ({:.3} s)",
        r.outcomes.len(),
        failed.len(),
        r.secs
    );
    for (n, e) in failed {
        eprintln!("  error in node `{n}`: {e}");
    }
}

fn report_json(r: &RunReport) -> serde_json::Value {
    serde_json::json!({
        "secs": r.secs,
        "ok": r.ok(),
        "nodes": r.outcomes.iter().map(|(n, o)| {
            let (status, detail) = match o {
                NodeOutcome::Cached => ("cached", serde_json::Value::Null),
                NodeOutcome::Ran { secs } => ("ran", serde_json::json!(secs)),
                NodeOutcome::Failed(e) => ("failed", serde_json::json!(e)),
                NodeOutcome::Blocked(b) => ("blocked", serde_json::json!(b)),
            };
            serde_json::json!({ "node": n, "status": status, "detail": detail })
        }).collect::<Vec<_>>(),
    })
}

/// Runs a loaded graph once with an engine; returns the report.
pub fn run_once(engine: &mut Engine, graph: &Graph, args: &RunArgs, viewer: Option<&Viewer>, run_no: i64) -> RunReport {
    if args.explain {
        print_plan(graph, engine);
    }
    if let Some(v) = viewer {
        v.set_run(run_no);
    }
    let (tx, rx) = crossbeam::channel::bounded(1024);
    let opts = RunOptions { jobs: args.jobs, load_cached_outputs: viewer.is_some(), max_voxels: args.max_voxels };
    let report = std::thread::scope(|s| {
        s.spawn(|| super::progress::consume(rx, viewer, false));
        engine.run(graph, &opts, &tx)
    });
    print_report(&report);
    if let Some(p) = args.report.as_ref().or(graph.report.as_ref()) {
        match faceflow::report::write(graph, &report, engine, p) {
            Ok(bytes) => eprintln!("faceflow: report written to {} ({} kB)", p.display(), bytes.div_ceil(1024)),
            Err(e) => eprintln!("error: the run report was not written: {e}"),
        }
    }
    if let Some(p) = &args.report_json {
        if let Err(e) = std::fs::write(p, serde_json::to_vec_pretty(&report_json(&report)).expect("json")) {
            eprintln!("warning: cannot write the report: {e} ({})", p.display());
        }
    }
    report
}

/// Prints what the next run will do, per node.
pub fn print_plan(graph: &Graph, engine: &Engine) {
    for line in explain(graph, engine.disk.as_ref(), Some(&engine.memory)) {
        if line.cached {
            println!("cached    {}", line.node);
        } else {
            println!("will run  {}: {}", line.node, line.reasons.join("; "));
        }
    }
}

/// `faceflow run`.
pub fn run(args: RunArgs, catalog: &Catalog) -> i32 {
    if let Some(Err(e)) = args.report.as_deref().map(faceflow::report::check_path) {
        eprintln!("error: --report: {e}; nothing was run");
        return 2;
    }
    let Some(graph) = load_or_report(&args.file, catalog) else { return 2 };
    let mut engine = Engine::new(open_cache(&args.cache_dir, args.no_cache));
    let viewer = match &args.rerun {
        None => None,
        Some(t) => match Viewer::open(t, &graph_id(&graph)) {
            Ok(v) => Some(v),
            Err(e) => {
                eprintln!("error: {e}");
                return 2;
            }
        },
    };
    let r = run_once(&mut engine, &graph, &args, viewer.as_ref(), 0);
    i32::from(!r.ok())
}

/// `faceflow validate`: every error of every file, non-zero exit if any.
pub fn validate(files: &[PathBuf], catalog: &Catalog) -> i32 {
    let mut bad = 0;
    for f in files {
        match load_or_report(f, catalog) {
            Some(g) => println!("{}: ok ({} nodes)", f.display(), g.nodes.len()),
            None => bad += 1,
        }
    }
    i32::from(bad > 0)
}

/// `faceflow watch`: re-runs whenever the graph or a file it references is saved.
pub fn watch(args: RunArgs, catalog: &Catalog) -> i32 {
    use notify::{RecursiveMode, Watcher};
    let mut engine = Engine::new(open_cache(&args.cache_dir, args.no_cache));
    let (tx, rx) = std::sync::mpsc::channel::<Vec<PathBuf>>();
    // Folders are watched, not files: editors that save by rename would otherwise drop the watch.
    let mut watcher = match notify::recommended_watcher(move |e: notify::Result<notify::Event>| {
        if let Ok(e) = e {
            if e.kind.is_modify() || e.kind.is_create() {
                let _ = tx.send(e.paths);
            }
        }
    }) {
        Ok(w) => w,
        Err(e) => {
            eprintln!("error: cannot watch files: {e}");
            return 2;
        }
    };
    let mut viewer: Option<Viewer> = None;
    let mut watched: Vec<PathBuf> = vec![];
    for run_no in 0.. {
        let graph = load_or_report(&args.file, catalog);
        let mut files = vec![args.file.clone()];
        if let Some(g) = &graph {
            files = g.files.clone();
            if viewer.is_none() {
                if let Some(t) = &args.rerun {
                    viewer = Viewer::open(t, &graph_id(g)).map_err(|e| eprintln!("warning: {e}")).ok();
                }
            }
            run_once(&mut engine, g, &args, viewer.as_ref(), run_no);
        }
        for d in &watched {
            let _ = watcher.unwatch(d);
        }
        watched.clear();
        let canon = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
        let files: Vec<PathBuf> = files.iter().map(|f| canon(f)).collect();
        let mut dirs: Vec<PathBuf> = files.iter().filter_map(|f| f.parent().map(Path::to_path_buf)).collect();
        dirs.sort();
        dirs.dedup();
        for d in dirs {
            if watcher.watch(&d, RecursiveMode::NonRecursive).is_ok() {
                watched.push(d);
            }
        }
        eprintln!("faceflow: watching {} file(s); save one to re-run (Ctrl-C to stop)", files.len());
        loop {
            let Ok(paths) = rx.recv() else { return 0 };
            if paths.iter().any(|p| files.contains(&canon(p))) {
                break;
            }
        }
        // Editors save in bursts: wait for quiet before re-running.
        std::thread::sleep(std::time::Duration::from_millis(200));
        while rx.try_recv().is_ok() {}
    }
    0
}
