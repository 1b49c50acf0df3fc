//! `faceflow`: run, validate, explain and watch surgery-simulation graphs.

mod cli;

use clap::{Parser, Subcommand};
use faceflow::catalog::Catalog;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "faceflow", version, about = "Data-flow engine for cranio-maxillofacial surgery simulation")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(clap::Args, Clone)]
struct Common {
    /// Worker slots (heavy nodes take several), 1 to 256.
    #[arg(long, short = 'j', default_value_t = default_jobs(), value_parser = jobs_in_range)]
    jobs: usize,
    #[command(flatten)]
    load: cli::run::LoadArgs,
    /// Stream outputs to Rerun: spawn | connect[=ADDR] | save=PATH.
    #[arg(long)]
    rerun: Option<faceflow::viewer::Target>,
    /// Cache folder.
    #[arg(long, env = "FACEFLOW_CACHE", default_value = ".faceflow/cache", value_parser = non_empty_path)]
    cache_dir: PathBuf,
    /// Keep results in memory only.
    #[arg(long)]
    no_cache: bool,
    /// Print, per node, cached or will run and why, before running.
    #[arg(long)]
    explain: bool,
    /// Write a JSON run report here.
    #[arg(long)]
    report_json: Option<PathBuf>,
    /// Write the self-contained HTML run report here (overrides the graph's `report:` field).
    #[arg(long)]
    report: Option<PathBuf>,
    /// Fail a node whose Volume / LabelVolume output has more voxels than this (instead of running
    /// out of memory further down).
    #[arg(long, env = "FACEFLOW_MAX_VOXELS")]
    max_voxels: Option<u64>,
}

fn default_jobs() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(2).min(256)
}

/// `--jobs`: 1 to 256 worker slots (a huge count would start that many threads).
fn jobs_in_range(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n @ 1..=256) => Ok(n),
        _ => Err(format!("`{s}` is not a worker count from 1 to 256")),
    }
}

/// A cache folder; an empty `FACEFLOW_CACHE=` means the default, not the working directory.
fn non_empty_path(s: &str) -> Result<PathBuf, String> {
    Ok(PathBuf::from(if s.trim().is_empty() { ".faceflow/cache" } else { s }))
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a graph, re-using cached results.
    Run {
        /// The graph file (.ron).
        file: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Check graph files and list every error; exits non-zero if any.
    Validate {
        /// Graph files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        #[command(flatten)]
        load: cli::run::LoadArgs,
    },
    /// Say per node whether the next run takes it from the cache or runs it, and why.
    Explain {
        /// The graph file.
        file: PathBuf,
        /// Cache folder.
        #[arg(long, env = "FACEFLOW_CACHE", default_value = ".faceflow/cache", value_parser = non_empty_path)]
        cache_dir: PathBuf,
        #[command(flatten)]
        load: cli::run::LoadArgs,
    },
    /// List node kinds with ports, parameters, defaults and docs.
    Nodes {
        /// Only this kind.
        kind: Option<String>,
        /// JSON output.
        #[arg(long)]
        json: bool,
    },
    /// Inspect or clean the cache.
    Cache {
        /// stats | gc | clear
        #[arg(value_parser = ["stats", "gc", "clear"])]
        action: String,
        /// Cache folder.
        #[arg(long, env = "FACEFLOW_CACHE", default_value = ".faceflow/cache", value_parser = non_empty_path)]
        cache_dir: PathBuf,
        /// With gc: keep at most this many MiB of blobs (oldest entries go first).
        #[arg(long)]
        max_mb: Option<u64>,
    },
    /// Re-run whenever the graph or any file it references is saved.
    Watch {
        /// The graph file.
        file: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Measure scheduling overhead, cache lookup cost and no-op re-run time; writes JSON.
    Bench {
        /// Output JSON file.
        #[arg(long, default_value = "bench-engine.json")]
        out: PathBuf,
        /// Nodes in the synthetic graph.
        #[arg(long, default_value_t = 1000)]
        nodes: usize,
        /// Shipped graph whose no-op re-run is timed.
        #[arg(long, default_value = "graphs/surgery.ron")]
        graph: PathBuf,
    },
    /// Time each stage of the surgery pipeline, the what-if re-run after a plan edit and the
    /// plan-basis evaluation; writes JSON.
    BenchSurgery {
        /// Output JSON file.
        #[arg(long, default_value = "bench-surgery.json")]
        out: PathBuf,
        /// The surgery graph.
        #[arg(long, default_value = "graphs/surgery.ron")]
        graph: PathBuf,
        /// Plan file to edit for the what-if run, relative to the graph's folder.
        #[arg(long, default_value = "plan_phantom.ron")]
        plan: PathBuf,
        /// Text in the plan file to replace.
        #[arg(long, default_value = "movement_mm: 6.0")]
        from: String,
        /// Replacement text.
        #[arg(long, default_value = "movement_mm: 7.0")]
        to: String,
        /// Worker threads.
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        /// Also run the model study: a variant is `name|from=>to|from=>to…`, text edits of the
        /// graph file (repeatable); `--study-default` runs the shipped comparison instead.
        #[arg(long)]
        variant: Vec<String>,
        /// Run the shipped study: mixed ν = 0.5, displacement-only ν = 0.49 and ν = 0.45, and
        /// 1, 2 and 4 prism layers.
        #[arg(long)]
        study_default: bool,
    },
}

fn run_args(file: PathBuf, c: Common) -> cli::run::RunArgs {
    cli::run::RunArgs {
        file,
        jobs: c.jobs.max(1),
        rerun: c.rerun,
        cache_dir: c.cache_dir,
        no_cache: c.no_cache,
        explain: c.explain,
        report_json: c.report_json,
        max_voxels: c.max_voxels,
        report: c.report,
        load: c.load,
    }
}

fn main() {
    let cli = Cli::parse();
    let catalog = Catalog::standard();
    let code = match cli.cmd {
        Cmd::Run { file, common } => cli::run::run(run_args(file, common), &catalog),
        Cmd::Validate { files, load } => cli::run::validate(&files, &catalog, &load),
        Cmd::Explain { file, cache_dir, load } => match cli::run::load_or_report(&file, &catalog, &load) {
            None => 2,
            Some(g) => {
                let engine = faceflow::exec::Engine::new(cli::run::open_cache(&cache_dir, false));
                cli::run::print_plan(&g, &engine);
                0
            }
        },
        Cmd::Nodes { kind, json } => cli::show::nodes(&catalog, json, kind.as_deref()),
        Cmd::Cache { action, cache_dir, max_mb } => cli::show::cache(&cache_dir, &action, max_mb),
        Cmd::Watch { file, common } => cli::run::watch(run_args(file, common), &catalog),
        Cmd::Bench { out, nodes, graph } => cli::bench::bench(&out, nodes, &graph, &catalog),
        Cmd::BenchSurgery { out, graph, plan, from, to, jobs, variant, study_default } => {
            let edit = cli::bench_surgery::PlanEdit { file: plan, from, to };
            let mut variants = cli::bench_surgery::parse_variants(&variant);
            if study_default {
                variants.extend(cli::bench_surgery::default_study());
            }
            cli::bench_surgery::bench_surgery(&out, &graph, &edit, &variants, jobs.max(1), &catalog)
        }
    };
    std::process::exit(code);
}
