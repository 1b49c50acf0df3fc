//! `faceflow bench-surgery`: the time of each stage of the surgery pipeline on its default
//! mesh, the what-if re-run after a plan edit, and the plan-basis evaluation; writes JSON.
//!
//! The graph's folder is copied to a temporary one so the plan can be edited without touching
//! the user's files. Runs use one in-memory engine and no disk cache: the cold run times real
//! computation, and the what-if run shows what a surgeon editing the plan in `watch` mode waits
//! for (the factorisation of SolveElastic is kept in memory by the node, §5 of the README).

use faceflow::catalog::Catalog;
use faceflow::exec::{Engine, Event, NodeOutcome, RunOptions};
use faceflow::graph::load;
use faceflow::port::Data;
use std::path::{Path, PathBuf};

/// A plan edit: the first occurrence of `from` in `file` (relative to the graph's folder)
/// becomes `to`.
pub struct PlanEdit {
    /// File to edit, relative to the graph's folder.
    pub file: PathBuf,
    /// Text to replace.
    pub from: String,
    /// Replacement.
    pub to: String,
}

impl PlanEdit {
    /// Makes the edit in the copy of the graph's folder at `dir`.
    fn apply_in(&self, dir: &Path) -> Result<(), String> {
        let plan = dir.join(&self.file);
        let text = std::fs::read_to_string(&plan).map_err(|e| format!("cannot read {}: {e}", plan.display()))?;
        if !text.contains(&self.from) {
            return Err(format!("`{}` does not occur in {}", self.from, plan.display()));
        }
        std::fs::write(&plan, text.replacen(&self.from, &self.to, 1)).map_err(|e| format!("{}: {e}", plan.display()))
    }
}

fn copy_dir(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for e in std::fs::read_dir(from)? {
        let e = e?;
        let target = to.join(e.file_name());
        if e.file_type()?.is_dir() {
            copy_dir(&e.path(), &target)?;
        } else {
            std::fs::copy(e.path(), target)?;
        }
    }
    Ok(())
}

/// A plan edit followed by `faceflow run` in a new process: the graph's folder copied, run cold
/// once with a disk cache (a process of its own), the plan edited, and the second process
/// timed from spawn to exit (start-up, cache reads, the re-run nodes, the report). Returns the
/// wall times and the nodes the second process ran.
fn new_process(src_dir: &Path, graph_name: &std::ffi::OsStr, edit: &PlanEdit) -> Result<serde_json::Value, String> {
    let tmp = std::env::temp_dir().join(format!("faceflow-bench-process-{}", std::process::id()));
    let work = tmp.join("graphs");
    let _ = std::fs::remove_dir_all(&tmp);
    copy_dir(src_dir, &work).map_err(|e| format!("cannot copy {} to {}: {e}", src_dir.display(), work.display()))?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the faceflow executable: {e}"))?;
    let run = |report: &Path| -> Result<f64, String> {
        let t = std::time::Instant::now();
        let o = std::process::Command::new(&exe)
            .arg("run")
            .arg(work.join(graph_name))
            .arg("--cache-dir")
            .arg(tmp.join("cache"))
            .arg("--report-json")
            .arg(report)
            .current_dir(&tmp)
            .output()
            .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
        let secs = t.elapsed().as_secs_f64();
        if !o.status.success() {
            let err = String::from_utf8_lossy(&o.stderr);
            return Err(format!(
                "`faceflow run` failed: {}",
                err.lines().rev().take(5).collect::<Vec<_>>().join(" / ")
            ));
        }
        Ok(secs)
    };
    eprintln!("bench-surgery: cold run in a process of its own, with a disk cache …");
    let cold = run(&tmp.join("cold.json"))?;
    edit.apply_in(&work)?;
    eprintln!("bench-surgery: the plan edited, `faceflow run` in a new process …");
    let what_if = run(&tmp.join("what_if.json"))?;
    let report: serde_json::Value = std::fs::read_to_string(tmp.join("what_if.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .ok_or("the new process wrote no readable --report-json")?;
    let ran: Vec<serde_json::Value> = report["nodes"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter(|n| n["status"] == "ran")
                .map(|n| serde_json::json!({ "node": n["node"], "secs": n["detail"] }))
                .collect()
        })
        .unwrap_or_default();
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(serde_json::json!({ "cold_s": cold, "what_if_s": what_if, "ran": ran }))
}

fn cell_json(c: &faceflow_nodes::Cell) -> serde_json::Value {
    match c {
        faceflow_nodes::Cell::Num(x) => serde_json::json!(x),
        faceflow_nodes::Cell::Text(t) => serde_json::json!(t),
    }
}

/// A model variant of the study: text replacements in the copied graph file.
pub struct Variant {
    /// Short name, e.g. "displacement ν = 0.49".
    pub name: String,
    /// (from, to) replacements, each of which must occur in the graph file.
    pub edits: Vec<(String, String)>,
}

/// Runs each variant of the graph in one engine (upstream nodes stay cached) and collects
/// its response and solver tables: the mixed against displacement-only comparison and the
/// layer study of the surgery model.
fn study(
    engine: &mut Engine,
    graph: &Path,
    variants: &[Variant],
    catalog: &Catalog,
    jobs: usize,
) -> Result<serde_json::Value, String> {
    let original = std::fs::read_to_string(graph).map_err(|e| format!("{}: {e}", graph.display()))?;
    let mut rows = vec![];
    for v in variants {
        let mut text = original.clone();
        for (from, to) in &v.edits {
            if !text.contains(from.as_str()) {
                return Err(format!("variant `{}`: `{from}` does not occur in {}", v.name, graph.display()));
            }
            text = text.replacen(from.as_str(), to, 1);
        }
        let path = graph.with_file_name(format!("study-{}.ron", rows.len()));
        std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("bench-surgery: study variant `{}` …", v.name);
        let t = run_once(engine, &path, catalog, jobs)?;
        rows.push(serde_json::json!({
            "variant": v.name, "wall_s": t.secs, "failures": t.failures,
            "solver": t.tables.iter().filter(|(k, _)| k.ends_with(".stats")).map(|(k, v)| (k.clone(), v.clone())).collect::<serde_json::Map<_, _>>(),
            "response": t.tables.iter().filter(|(k, _)| k.starts_with("response.")).map(|(k, v)| (k.clone(), v.clone())).collect::<serde_json::Map<_, _>>(),
        }));
    }
    Ok(serde_json::Value::Array(rows))
}

/// Per-node (kind, seconds) of the nodes that ran, plus the tables they output.
struct Timed {
    secs: f64,
    /// The first solve's (or basis prediction's) mesh and prescribed inputs, as the run made them.
    solve_inputs: Option<(std::sync::Arc<Data>, std::sync::Arc<Data>)>,
    nodes: Vec<serde_json::Value>,
    tables: serde_json::Map<String, serde_json::Value>,
    failures: Vec<String>,
}

fn run_once(engine: &mut Engine, graph_path: &Path, catalog: &Catalog, jobs: usize) -> Result<Timed, String> {
    let graph = load(graph_path, catalog).map_err(|e| format!("{}: {e}", graph_path.display()))?;
    let kinds: std::collections::BTreeMap<String, String> =
        graph.nodes.iter().map(|n| (n.name.clone(), n.node.spec().kind.to_string())).collect();
    // "node.port" of the mesh and prescribed inputs of the first solve, or of the basis
    // prediction with its load-step fallback connected.
    let wanted: Vec<String> = graph
        .nodes
        .iter()
        .filter(|n| ["SolveElastic", "ApplyPlanBasis"].contains(&n.node.spec().kind))
        .find(|n| ["mesh", "prescribed"].iter().all(|p| n.inputs.iter().any(|e| e.port == *p)))
        .map(|n| {
            ["mesh", "prescribed"]
                .iter()
                .filter_map(|p| n.inputs.iter().find(|e| e.port == *p))
                .map(|e| format!("{}.{}", graph.nodes[e.from].name, e.from_port))
                .collect()
        })
        .unwrap_or_default();
    let (tx, rx) = crossbeam::channel::unbounded();
    let collector = std::thread::spawn(move || {
        let mut tables = serde_json::Map::new();
        let mut kept = std::collections::BTreeMap::new();
        for ev in rx.iter() {
            if let Event::End { node, outputs, .. } = ev {
                for (port, d) in outputs {
                    let key = format!("{node}.{port}");
                    if wanted.contains(&key) {
                        kept.insert(wanted.iter().position(|w| *w == key).unwrap_or(0), d.clone());
                    }
                    if let Data::Table(t) = &*d {
                        let rows: Vec<serde_json::Value> = t
                            .rows
                            .iter()
                            .map(|r| serde_json::Value::Array(r.iter().map(cell_json).collect()))
                            .collect();
                        tables.insert(
                            format!("{node}.{port}"),
                            serde_json::json!({ "columns": t.columns, "rows": rows }),
                        );
                    }
                }
            }
        }
        (tables, kept)
    });
    let opts = RunOptions { jobs, load_cached_outputs: false, ..Default::default() };
    let report = engine.run(&graph, &opts, &tx);
    drop(tx);
    let (tables, mut kept) = collector.join().map_err(|_| "event collector panicked".to_string())?;
    let solve_inputs = kept.remove(&0).zip(kept.remove(&1));
    let mut nodes = vec![];
    let mut failures = vec![];
    for (name, o) in &report.outcomes {
        match o {
            NodeOutcome::Ran { secs } => {
                nodes.push(serde_json::json!({ "node": name, "kind": kinds[name], "secs": secs }))
            }
            NodeOutcome::Failed(e) | NodeOutcome::Blocked(e) => failures.push(format!("{name}: {e}")),
            NodeOutcome::Cached => {}
        }
    }
    Ok(Timed { secs: report.secs, solve_inputs, nodes, tables, failures })
}

/// Runs the benchmark and writes JSON to `out`; returns the process exit code.
pub fn bench_surgery(
    out: &Path,
    graph: &Path,
    edit: &PlanEdit,
    variants: &[Variant],
    jobs: usize,
    catalog: &Catalog,
) -> i32 {
    match bench_inner(out, graph, edit, variants, jobs, catalog) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: bench-surgery: {e}");
            2
        }
    }
}

fn bench_inner(
    out: &Path,
    graph: &Path,
    edit: &PlanEdit,
    variants: &[Variant],
    jobs: usize,
    catalog: &Catalog,
) -> Result<(), String> {
    let src_dir = graph.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let tmp = std::env::temp_dir().join(format!("faceflow-bench-surgery-{}", std::process::id()));
    let work = tmp.join("graphs");
    let _ = std::fs::remove_dir_all(&tmp);
    copy_dir(src_dir, &work).map_err(|e| format!("cannot copy {} to {}: {e}", src_dir.display(), work.display()))?;
    let copied = work.join(graph.file_name().ok_or("the graph path has no file name")?);
    let mut engine = Engine::new(None);
    eprintln!("bench-surgery: cold run of {} …", graph.display());
    let cold = run_once(&mut engine, &copied, catalog, jobs)?;
    if !cold.failures.is_empty() {
        return Err(format!("the cold run failed: {}", cold.failures.join("; ")));
    }
    let solvers = match cold.solve_inputs.as_ref().map(|(m, p)| (&**m, &**p)) {
        Some((Data::PrismMesh(mesh), Data::Prescribed(pres))) => super::bench_solver::solver_bench(mesh, pres)?,
        _ => serde_json::Value::Null,
    };
    edit.apply_in(&work)?;
    eprintln!("bench-surgery: what-if run after `{}` → `{}` …", edit.from, edit.to);
    let what_if = run_once(&mut engine, &copied, catalog, jobs)?;
    let study = if variants.is_empty() {
        serde_json::Value::Null
    } else {
        study(&mut engine, &copied, variants, catalog, jobs)?
    };
    let _ = std::fs::remove_dir_all(&tmp);
    let process = new_process(src_dir, graph.file_name().ok_or("the graph path has no file name")?, edit)?;
    let solver_stats = |t: &Timed| {
        t.tables
            .iter()
            .filter(|(k, _)| k.ends_with(".stats"))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect::<serde_json::Map<_, _>>()
    };
    let v = serde_json::json!({
        "graph": graph.display().to_string(),
        "machine": { "cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0), "jobs": jobs },
        "cold": { "wall_s": cold.secs, "stages": cold.nodes, "solver": solver_stats(&cold) },
        "solvers": solvers,
        "what_if": {
            "edit": { "file": edit.file.display().to_string(), "from": edit.from, "to": edit.to },
            "wall_s": what_if.secs,
            "ratio_vs_cold": what_if.secs / cold.secs.max(1e-12),
            "executed": what_if.nodes,
            "failures": what_if.failures,
            "solver": solver_stats(&what_if),
            "tables": what_if.tables,
        },
        "study": study,
        "new_process": process,
    });
    let text = serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?;
    println!("{text}");
    if let Some(dir) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(out, text).map_err(|e| format!("cannot write {}: {e}", out.display()))
}

/// Parses `name|from=>to|from=>to…` variants (a malformed edit is skipped with a warning).
pub fn parse_variants(specs: &[String]) -> Vec<Variant> {
    specs
        .iter()
        .map(|spec| {
            let mut parts = spec.split('|');
            let name = parts.next().unwrap_or_default().to_string();
            let edits = parts
                .filter_map(|e| match e.split_once("=>") {
                    Some((a, b)) => Some((a.to_string(), b.to_string())),
                    None => {
                        eprintln!("warning: variant `{name}`: edit `{e}` has no `=>`; skipped");
                        None
                    }
                })
                .collect();
            Variant { name, edits }
        })
        .collect()
}

/// The shipped study of graphs/surgery.ron: the formulation and ν, and the prism layers, on the
/// plan basis that predicts the face. The variants that fold prisms under the study's 9 mm chin
/// move (near incompressibility and thin layers, in the free band over the sagittal splits, see
/// the README) let up to 1,000 fold so the comparison runs (and the load-step fallback does not);
/// the others allow none, as the shipped graph. Each reports its count.
pub fn default_study() -> Vec<Variant> {
    const BASIS: &str = r#"cut_band_mm: 6.0 },
        ),
        "what_if": ("#;
    const APPLY: &str = r#"references: ["i_point", "pogonion_bone", "pogonion_bone"] },"#;
    let v = |name: &str, basis: &str, allow: bool, more: &[(&str, &str)]| Variant {
        name: name.into(),
        edits: [
            (BASIS.to_string(), BASIS.replacen("cut_band_mm: 6.0", &format!("cut_band_mm: 6.0, {basis}"), 1)),
            (
                APPLY.to_string(),
                if allow {
                    APPLY.replacen(r#""pogonion_bone"] }"#, r#""pogonion_bone"], max_inverted_prisms: 1000 }"#, 1)
                } else {
                    APPLY.to_string()
                },
            ),
        ]
        .into_iter()
        .chain(more.iter().map(|(a, b)| (a.to_string(), b.to_string())))
        .collect(),
    };
    const LAYERS: &str = r#"mode: "uniform", n_layers: 2"#;
    vec![
        v("mixed, ν = 0.45 (segmentation), 2 layers", r#"formulation: "mixed""#, false, &[]),
        v("mixed, ν = 0.5", r#"formulation: "mixed", poisson_ratio: 0.5"#, true, &[]),
        v("displacement, ν = 0.49", r#"formulation: "displacement", poisson_ratio: 0.49"#, true, &[]),
        v("displacement, ν = 0.45 (segmentation)", r#"formulation: "displacement""#, false, &[]),
        v("mixed, 1 layer", r#"formulation: "mixed""#, false, &[(LAYERS, r#"mode: "uniform", n_layers: 1"#)]),
        v("mixed, 4 layers", r#"formulation: "mixed""#, true, &[(LAYERS, r#"mode: "uniform", n_layers: 4"#)]),
        v(
            "mixed, adaptive layers (h 2–6 mm, target 4, at most 12)",
            r#"formulation: "mixed""#,
            true,
            &[(LAYERS, r#"mode: "adaptive", n_layers: 2, max_layers: 12"#)],
        ),
    ]
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_edit_of_the_shipped_study_applies_to_the_shipped_surgery_graph() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("graphs/surgery.ron");
        let text = std::fs::read_to_string(&path).unwrap();
        for v in super::default_study() {
            for (from, _) in &v.edits {
                assert_eq!(text.matches(from.as_str()).count(), 1, "variant `{}`: `{from}` must occur once", v.name);
            }
        }
    }
}
