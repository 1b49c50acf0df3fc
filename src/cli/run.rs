//! `faceflow run`, `validate`, `explain` and `watch`.

use faceflow::cache::DiskCache;
use faceflow::catalog::Catalog;
use faceflow::exec::{explain_with_memo, graph_id, Engine, NodeOutcome, RunOptions, RunReport};
use faceflow::graph::{load_with, Graph, LoadError, LoadOptions, Override};
use faceflow::viewer::{Target, Viewer};
use std::path::{Path, PathBuf};

/// Loads a graph, printing every diagnostic with its snippet on failure.
pub fn load_or_report(path: &Path, catalog: &Catalog, load: &LoadArgs) -> Option<Graph> {
    load_or_report_files(path, catalog, load).ok()
}

/// How the command line loads a graph: `--set` overrides and the path policy's folders.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct LoadArgs {
    /// Override a parameter: NODE.PARAM=RON_VALUE (repeatable), validated like the file's own
    /// value, e.g. --set 'solve.poisson_ratio=0.45' --set 'plan.plan=include("my_plan.ron")'.
    #[arg(long = "set", value_name = "NODE.PARAM=VALUE")]
    pub set: Vec<Override>,
    /// Let the graph read and write inside DIR too (repeatable; also FACEFLOW_ALLOW_PATH,
    /// `:`-separated). Without it, only the graph's folder and the working directory.
    #[arg(long = "allow-path", value_name = "DIR")]
    pub allow_path: Vec<PathBuf>,
}

/// [`load_or_report`] that, on failure, returns the files the graph reached (for `watch`).
fn load_or_report_files(path: &Path, catalog: &Catalog, load: &LoadArgs) -> Result<Graph, Vec<PathBuf>> {
    let opts = LoadOptions { overrides: load.set.clone(), allow: Some(allowed_folders(path, &load.allow_path)) };
    match load_with(path, catalog, &opts) {
        Ok(g) => Ok(g),
        Err(LoadError::Invalid(diags, sources)) => {
            for d in &diags {
                eprintln!("{}", d.render(&sources));
            }
            eprintln!("{}: {} error(s); nothing was run", escape(&path.display().to_string()), diags.len());
            Err(sources.paths().map(Path::to_path_buf).collect())
        }
        Err(e) => {
            eprintln!("error: {e}");
            Err(vec![path.to_path_buf()])
        }
    }
}

/// The path policy's folders: the graph's own folder, the working directory, each
/// `--allow-path`, and each folder in `FACEFLOW_ALLOW_PATH` (`:`-separated).
fn allowed_folders(graph: &Path, extra_dirs: &[PathBuf]) -> Vec<PathBuf> {
    let own = graph.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut dirs = vec![own.to_path_buf(), PathBuf::from(".")];
    dirs.extend(extra_dirs.iter().cloned());
    if let Some(extra) = std::env::var_os("FACEFLOW_ALLOW_PATH") {
        dirs.extend(std::env::split_paths(&extra).filter(|p| !p.as_os_str().is_empty()));
    }
    dirs
}

/// Text from a graph (node names, paths) made safe for a terminal: control characters such as
/// ANSI escapes and carriage returns are shown escaped, never interpreted.
pub fn escape(s: &str) -> String {
    s.chars().map(|c| if c.is_control() { c.escape_default().to_string() } else { c.to_string() }).collect()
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
    /// `--set` overrides and `--allow-path` folders.
    pub load: LoadArgs,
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

/// The run as JSON: per node its status, run statistics and the values of its Scalar and
/// Table outputs, so scripts read results without parsing the terminal.
pub fn report_json(r: &RunReport, engine: &mut Engine) -> serde_json::Value {
    use faceflow::port::Data;
    let mut nodes = vec![];
    for (n, o) in &r.outcomes {
        let (status, detail) = match o {
            NodeOutcome::Cached => ("cached", serde_json::Value::Null),
            NodeOutcome::Ran { secs } => ("ran", serde_json::json!(secs)),
            NodeOutcome::Failed(e) => ("failed", serde_json::json!(e)),
            NodeOutcome::Blocked(b) => ("blocked", serde_json::json!(b)),
        };
        let mut outputs = serde_json::Map::new();
        for (port, h) in r.hashes.get(n).into_iter().flatten() {
            match engine.value(h).as_deref() {
                Ok(Data::Scalar(s)) => {
                    outputs.insert(port.clone(), serde_json::json!({"value": s.value, "unit": s.unit}));
                }
                Ok(Data::Table(t)) => {
                    outputs.insert(port.clone(), table_json(t));
                }
                _ => {}
            }
        }
        nodes.push(serde_json::json!({
            "node": n, "status": status, "detail": detail, "outputs": outputs,
            "stats": r.stats.get(n).cloned().unwrap_or_default(),
        }));
    }
    serde_json::json!({ "secs": r.secs, "ok": r.ok(), "nodes": nodes })
}

/// A table as `{columns, rows}` with numbers as JSON numbers (NaN as null).
fn table_json(t: &faceflow_nodes::Table) -> serde_json::Value {
    let rows: Vec<Vec<serde_json::Value>> = t
        .rows
        .iter()
        .map(|row| {
            row.iter()
                .map(|c| match c {
                    faceflow_nodes::Cell::Num(x) => serde_json::json!(x),
                    faceflow_nodes::Cell::Text(s) => serde_json::json!(s),
                })
                .collect()
        })
        .collect();
    serde_json::json!({ "columns": t.columns, "rows": rows })
}

/// Runs a loaded graph once with an engine; returns the report.
/// Returns the report and whether every requested report file was written.
pub fn run_once(
    engine: &mut Engine,
    graph: &Graph,
    args: &RunArgs,
    viewer: Option<&Viewer>,
    run_no: i64,
) -> (RunReport, bool) {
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
    let mut reports_ok = true;
    if let Some(p) = args.report.as_ref().or(graph.report.as_ref()) {
        match faceflow::report::write(graph, &report, engine, p) {
            Ok(bytes) => eprintln!("faceflow: report written to {} ({} kB)", p.display(), bytes.div_ceil(1024)),
            Err(e) => {
                eprintln!("error: the run report was not written: {e}");
                reports_ok = false;
            }
        }
    }
    if let Some(p) = &args.report_json {
        let json = serde_json::to_vec_pretty(&report_json(&report, engine)).expect("json");
        if let Err(e) = std::fs::write(p, json) {
            eprintln!("error: cannot write the JSON report: {e} ({})", p.display());
            reports_ok = false;
        }
    }
    (report, reports_ok)
}

/// Prints what the next run will do, per node.
pub fn print_plan(graph: &Graph, engine: &Engine) {
    for line in explain_with_memo(graph, engine.disk.as_ref(), Some(&engine.memory), Some(&engine.memo)) {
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
    let Some(graph) = load_or_report(&args.file, catalog, &args.load) else { return 2 };
    if let Err(e) = refuse_overwrites(&graph, &args) {
        eprintln!("error: {e}; nothing was run");
        return 2;
    }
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
    let (r, reports_ok) = run_once(&mut engine, &graph, &args, viewer.as_ref(), 0);
    i32::from(!r.ok() || !reports_ok)
}

/// Refuses a recording or report path that would overwrite the graph, an input or an output.
fn refuse_overwrites(graph: &Graph, args: &RunArgs) -> Result<(), String> {
    if let Some(Target::Save(p)) = &args.rerun {
        graph.refuse_overwrite(p, "--rerun save=")?;
    }
    if let Some(p) = &args.report_json {
        graph.refuse_overwrite(p, "--report-json")?;
    }
    if let Some(p) = args.report.as_ref().or(graph.report.as_ref()) {
        graph.refuse_overwrite(p, "the report")?;
    }
    Ok(())
}

/// `faceflow validate`: every error of every file, non-zero exit if any.
pub fn validate(files: &[PathBuf], catalog: &Catalog, load: &LoadArgs) -> i32 {
    let mut bad = 0;
    for f in files {
        match load_or_report(f, catalog, load) {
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
    // Every file any load ever reached stays watched: an included plan with a syntax error is
    // not reached by that load, but saving it fixed must still re-run.
    let mut ever: Vec<PathBuf> = vec![args.file.clone()];
    for run_no in 0.. {
        let graph = load_or_report_files(&args.file, catalog, &args.load);
        let reached = match &graph {
            Ok(g) => g.files.clone(),
            Err(files) => files.clone(),
        };
        for f in reached {
            if !ever.contains(&f) {
                ever.push(f);
            }
        }
        let files = ever.clone();
        if let Ok(g) = &graph {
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
