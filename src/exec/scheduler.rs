//! The scheduler: a ready queue in topological order feeding a crossbeam worker pool.
//!
//! The coordinator (the calling thread) owns all state. A node becomes ready when every
//! upstream node is done; its key is then computed from the upstream output hashes, so a
//! re-run node whose outputs hash as before leaves its descendants' keys unchanged (early
//! cutoff). Ready nodes are dispatched while the sum of running weights fits in `jobs` slots.
//! A failed node blocks its descendants; independent branches still finish.

use super::events::Event;
use super::manifest::{Manifest, NodeRecord};
use crate::cache::{node_key, DiskCache, Entry, MemoryCache, OutRecord};
use crate::graph::Graph;
use crate::node::{CachePolicy, Ctx};
use crate::port::{hex, unhex, Data, Hash};
use crossbeam::channel::{bounded, Sender};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Worker slots (threads); node weights are counted against it.
    pub jobs: usize,
    /// Load cached outputs even when nothing downstream needs them (a viewer wants to show them).
    pub load_cached_outputs: bool,
    /// Largest accepted Volume / LabelVolume output, in voxels (`--max-voxels`); `None`: no limit.
    /// A node whose output is larger fails with a clear error instead of feeding a huge grid on.
    pub max_voxels: Option<u64>,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            jobs: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(2),
            load_cached_outputs: false,
            max_voxels: None,
        }
    }
}

/// The voxel count of a volume-like value.
fn voxel_count(d: &Data) -> Option<u64> {
    match d {
        Data::Volume(v) => Some(v.dims.iter().map(|&n| n as u64).product()),
        Data::LabelVolume(v) => Some(v.dims.iter().map(|&n| n as u64).product()),
        _ => None,
    }
}

/// `5.9e6`-style count for error messages.
fn sci(n: u64) -> String {
    if n < 10_000 {
        return n.to_string();
    }
    let s = format!("{:.1e}", n as f64);
    s.replace(".0e", "e")
}

/// What happened to one node.
#[derive(Clone, Debug, PartialEq)]
pub enum NodeOutcome {
    /// Outputs came from the cache.
    Cached,
    /// It ran.
    Ran {
        /// Seconds.
        secs: f64,
    },
    /// It failed.
    Failed(String),
    /// An upstream node failed.
    Blocked(String),
}

/// The result of a run.
#[derive(Clone, Debug, Default)]
pub struct RunReport {
    /// Outcome per node name, in topological order.
    pub outcomes: Vec<(String, NodeOutcome)>,
    /// Output content hashes per node and port.
    pub hashes: BTreeMap<String, BTreeMap<String, Hash>>,
    /// Wall time of the whole run.
    pub secs: f64,
    /// Run statistics per node that ran (timings, reuse counters; never hashed).
    pub stats: BTreeMap<String, Vec<crate::node::RunStat>>,
}

impl RunReport {
    /// Names of nodes that ran, in execution-start order.
    pub fn executed(&self) -> Vec<&str> {
        self.outcomes.iter().filter(|(_, o)| matches!(o, NodeOutcome::Ran { .. })).map(|(n, _)| n.as_str()).collect()
    }
    /// Names of failed nodes with their errors.
    pub fn failures(&self) -> Vec<(&str, &str)> {
        self.outcomes
            .iter()
            .filter_map(|(n, o)| match o {
                NodeOutcome::Failed(e) => Some((n.as_str(), e.as_str())),
                _ => None,
            })
            .collect()
    }
    /// True when no node failed or was blocked.
    pub fn ok(&self) -> bool {
        self.outcomes.iter().all(|(_, o)| matches!(o, NodeOutcome::Cached | NodeOutcome::Ran { .. }))
    }
}

/// The engine: caches that persist across runs of one process (e.g. under `watch`).
pub struct Engine {
    /// Memory tier.
    pub memory: MemoryCache,
    /// Disk tier, if any.
    pub disk: Option<DiskCache>,
    /// Expensive non-port intermediates (factorisations), shared by the nodes of all runs.
    pub memo: Arc<super::Memo>,
}

#[derive(Clone)]
struct OutRef {
    port: String,
    hash: Hash,
    data: Option<Arc<Data>>,
}

enum State {
    Waiting,
    Running,
    Done(Vec<OutRef>),
    Failed,
    Blocked(String),
}

struct Job {
    idx: usize,
    key: Hash,
    inputs: BTreeMap<String, Arc<Data>>,
}

struct JobResult {
    idx: usize,
    key: Hash,
    secs: f64,
    stats: Vec<crate::node::RunStat>,
    result: Result<crate::node::Outputs, String>,
}

impl Engine {
    /// An engine with an optional disk cache.
    pub fn new(disk: Option<DiskCache>) -> Self {
        Self { memory: MemoryCache::default(), disk, memo: Arc::default() }
    }

    fn lookup(&self, key: &Hash) -> Option<Entry> {
        if let Some(e) = self.memory.entry(key) {
            return Some(e.clone());
        }
        self.disk.as_ref().and_then(|d| d.entry(key))
    }

    /// A value by content hash, from memory or the disk tier (for the run report, which needs
    /// cached nodes' outputs too).
    pub fn value(&mut self, hash: &Hash) -> Result<Arc<Data>, String> {
        self.load(hash)
    }

    fn load(&mut self, hash: &Hash) -> Result<Arc<Data>, String> {
        let h = hex(hash);
        if let Some(v) = self.memory.value(&h) {
            return Ok(v);
        }
        let disk = self.disk.as_ref().ok_or("value is not in memory and there is no disk cache")?;
        let v = Arc::new(disk.read_blob(&h).map_err(|e| e.to_string())?);
        self.memory.put_value(h, v.clone());
        Ok(v)
    }

    /// Runs a graph, sending events on `events`.
    pub fn run(&mut self, graph: &Graph, opts: &RunOptions, events: &Sender<Event>) -> RunReport {
        let t0 = Instant::now();
        let n = graph.nodes.len();
        let jobs = opts.jobs.max(1);
        let _ = events.send(Event::RunStart { n_nodes: n });
        let prev = self.disk.as_ref().map(|d| Manifest::read(d, graph)).unwrap_or_default();
        let mut manifest = Manifest::default();
        let mut state: Vec<State> = (0..n).map(|_| State::Waiting).collect();
        let mut force = vec![false; n];
        let mut looked_up: Vec<Option<Hash>> = vec![None; n];
        let mut outcome: Vec<Option<NodeOutcome>> = vec![None; n];
        let mut started: Vec<usize> = vec![];
        let (job_tx, job_rx) = bounded::<Job>(jobs);
        let (res_tx, res_rx) = bounded::<JobResult>(jobs);
        let mut used = 0usize;
        let mut running = 0usize;
        let mut stats: BTreeMap<String, Vec<crate::node::RunStat>> = BTreeMap::new();
        let memo = self.memo.clone();

        std::thread::scope(|scope| {
            for _ in 0..jobs {
                let job_rx = job_rx.clone();
                let res_tx = res_tx.clone();
                let events = events.clone();
                let memo = memo.clone();
                scope.spawn(move || {
                    for job in job_rx.iter() {
                        let gn = &graph.nodes[job.idx];
                        let name = gn.name.clone();
                        let progress = |fraction: f64, message: &str| {
                            let _ = events.try_send(Event::Progress {
                                node: name.clone(),
                                fraction,
                                message: message.into(),
                            });
                        };
                        let node_stats = std::sync::Mutex::new(vec![]);
                        let ctx = Ctx {
                            node: &gn.name,
                            params: &gn.params,
                            typed: gn.typed.as_ref(),
                            inputs: &job.inputs,
                            graph_dir: &graph.dir,
                            progress: &progress,
                            record_items: &gn.record_items,
                            memo: &memo,
                            stats: &node_stats,
                        };
                        let t = Instant::now();
                        // A panicking node must not take the run down: report it as that node's failure.
                        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| gn.node.run(&ctx)))
                            .unwrap_or_else(|p| {
                                let msg = p
                                    .downcast_ref::<String>()
                                    .cloned()
                                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
                                Err(crate::node::NodeError::Other(format!(
                                    "internal error (panic): {}",
                                    msg.unwrap_or_default()
                                )))
                            })
                            .map_err(|e| e.to_string());
                        let _ = res_tx.send(JobResult {
                            idx: job.idx,
                            key: job.key,
                            secs: t.elapsed().as_secs_f64(),
                            stats: node_stats.into_inner().unwrap_or_default(),
                            result,
                        });
                    }
                });
            }
            drop(res_tx);

            loop {
                // Resolve everything that can be resolved without computing.
                let mut progressed = true;
                while progressed {
                    progressed = false;
                    for &i in &graph.order {
                        if !matches!(state[i], State::Waiting) {
                            continue;
                        }
                        let gn = &graph.nodes[i];
                        let mut hashes = vec![];
                        let mut ready = true;
                        for e in &gn.inputs {
                            match &state[e.from] {
                                State::Done(outs) => hashes
                                    .push(outs.iter().find(|o| o.port == e.from_port).expect("validated port").hash),
                                State::Failed => {
                                    state[i] = State::Blocked(graph.nodes[e.from].name.clone());
                                    ready = false;
                                    break;
                                }
                                State::Blocked(by) => {
                                    state[i] = State::Blocked(by.clone());
                                    ready = false;
                                    break;
                                }
                                _ => {
                                    ready = false;
                                    break;
                                }
                            }
                        }
                        if let State::Blocked(by) = &state[i] {
                            let _ = events.send(Event::Blocked { node: gn.name.clone(), by: by.clone() });
                            outcome[i] = Some(NodeOutcome::Blocked(by.clone()));
                            progressed = true;
                            continue;
                        }
                        if !ready {
                            continue;
                        }
                        // Key and cache lookup happen once; a node that must run then waits for slots,
                        // re-checking only the memory tier (an identical node may have just finished).
                        let key = match looked_up[i] {
                            Some(k)
                                if gn.cache == CachePolicy::Always || force[i] || self.memory.entry(&k).is_none() =>
                            {
                                k
                            }
                            _ => {
                                let key = node_key(gn, &hashes);
                                manifest.nodes.insert(gn.name.clone(), NodeRecord::new(gn, &key, &hashes));
                                if gn.cache != CachePolicy::Always && !force[i] && written_files_exist(gn) {
                                    if let Some(entry) = self.lookup(&key) {
                                        let mut outs: Vec<OutRef> = entry
                                            .outputs
                                            .iter()
                                            .map(|o| OutRef {
                                                port: o.port.clone(),
                                                hash: unhex(&o.hash).unwrap_or([0; 32]),
                                                data: None,
                                            })
                                            .collect();
                                        let mut loaded = vec![];
                                        if opts.load_cached_outputs {
                                            for o in &mut outs {
                                                if let Ok(d) = self.load(&o.hash) {
                                                    loaded.push((o.port.clone(), d.clone()));
                                                    o.data = Some(d);
                                                }
                                            }
                                        }
                                        self.memory.put_entry(key, entry);
                                        let _ = events.send(Event::Cached { node: gn.name.clone(), outputs: loaded });
                                        outcome[i] = Some(NodeOutcome::Cached);
                                        state[i] = State::Done(outs);
                                        progressed = true;
                                        continue;
                                    }
                                }
                                looked_up[i] = Some(key);
                                key
                            }
                        };
                        // Must run: fits in the worker slots?
                        let w = (gn.node.spec().weight as usize).clamp(1, jobs);
                        if used + w > jobs {
                            continue;
                        }
                        // Gather inputs; a corrupt cached upstream value sends that node back to run.
                        let mut inputs = BTreeMap::new();
                        let mut corrupt = None;
                        for e in &gn.inputs {
                            let State::Done(outs) = &state[e.from] else { unreachable!("checked ready") };
                            let o = outs.iter().find(|o| o.port == e.from_port).expect("validated port").clone();
                            let d = match o.data {
                                Some(d) => d,
                                None => match self.load(&o.hash) {
                                    Ok(d) => d,
                                    Err(msg) => {
                                        corrupt = Some((e.from, msg));
                                        break;
                                    }
                                },
                            };
                            inputs.insert(e.port.clone(), d);
                        }
                        if let Some((up, msg)) = corrupt {
                            let up_name = graph.nodes[up].name.clone();
                            let _ = events
                                .send(Event::Warning { message: format!("node `{up_name}`: {msg}; recomputing it") });
                            if let Some(rec) = manifest.nodes.get(&up_name) {
                                if let Some(k) = unhex(&rec.key) {
                                    self.memory.remove_entry(&k);
                                    if let Some(d) = &self.disk {
                                        d.remove_entry(&k);
                                    }
                                }
                            }
                            force[up] = true;
                            looked_up[up] = None;
                            // This node's key depends on the value about to be recomputed.
                            looked_up[i] = None;
                            state[up] = State::Waiting;
                            outcome[up] = None;
                            progressed = true;
                            continue;
                        }
                        used += w;
                        running += 1;
                        started.push(i);
                        let _ = events.send(Event::Start { node: gn.name.clone(), kind: gn.node.spec().kind.into() });
                        state[i] = State::Running;
                        job_tx.send(Job { idx: i, key, inputs }).expect("workers alive while the scope runs");
                        progressed = true;
                    }
                }
                if running == 0 {
                    break;
                }
                let r = res_rx.recv().expect("a worker holds a sender while jobs are running");
                running -= 1;
                let gn = &graph.nodes[r.idx];
                used -= (gn.node.spec().weight as usize).clamp(1, jobs);
                if !r.stats.is_empty() {
                    stats.insert(gn.name.clone(), r.stats);
                }
                match r.result {
                    Ok(outs) => match self.finish(graph, r.idx, &r.key, outs, r.secs, &prev, opts, events) {
                        Ok(refs) => {
                            outcome[r.idx] = Some(NodeOutcome::Ran { secs: r.secs });
                            state[r.idx] = State::Done(refs);
                        }
                        Err(e) => {
                            let _ = events.send(Event::Failed { node: gn.name.clone(), error: e.clone() });
                            outcome[r.idx] = Some(NodeOutcome::Failed(e));
                            state[r.idx] = State::Failed;
                        }
                    },
                    Err(e) => {
                        let _ = events.send(Event::Failed { node: gn.name.clone(), error: e.clone() });
                        outcome[r.idx] = Some(NodeOutcome::Failed(e));
                        state[r.idx] = State::Failed;
                    }
                }
            }
            drop(job_tx);
        });

        let mut report = RunReport { secs: t0.elapsed().as_secs_f64(), stats, ..Default::default() };
        // Executed nodes in start order first, so tests can read execution order; others in topo order.
        let mut order: Vec<usize> = started.clone();
        order.extend(graph.order.iter().copied().filter(|i| !started.contains(i)));
        for i in order {
            let name = graph.nodes[i].name.clone();
            if let State::Done(outs) = &state[i] {
                report.hashes.insert(name.clone(), outs.iter().map(|o| (o.port.clone(), o.hash)).collect());
                if let Some(rec) = manifest.nodes.get_mut(&name) {
                    rec.outputs = outs.iter().map(|o| (o.port.clone(), hex(&o.hash))).collect();
                }
            }
            if let Some(o) = outcome[i].clone() {
                report.outcomes.push((name, o));
            }
        }
        if let Some(d) = &self.disk {
            if let Err(e) = manifest.merge_into(prev, graph).write(d, graph) {
                let _ = events.send(Event::Warning { message: format!("could not record the run manifest: {e}") });
            }
        }
        let _ = events.send(Event::RunEnd);
        report
    }

    /// Validates, hashes and stores a node's outputs.
    #[allow(clippy::too_many_arguments)]
    fn finish(
        &mut self,
        graph: &Graph,
        idx: usize,
        key: &Hash,
        outs: crate::node::Outputs,
        secs: f64,
        prev: &Manifest,
        opts: &RunOptions,
        events: &Sender<Event>,
    ) -> Result<Vec<OutRef>, String> {
        let gn = &graph.nodes[idx];
        let spec = gn.node.spec();
        for o in &spec.outputs {
            match outs.get(o.name) {
                None => return Err(format!("node produced no `{}` output (catalog bug)", o.name)),
                Some(d) if d.port_type() != o.ty => {
                    return Err(format!(
                        "output `{}` is {} but is declared {} (catalog bug)",
                        o.name,
                        d.port_type(),
                        o.ty
                    ))
                }
                _ => {}
            }
        }
        if let Some(limit) = opts.max_voxels {
            for (port, d) in &outs {
                if let Some(n) = voxel_count(d).filter(|&n| n > limit) {
                    return Err(format!(
                        "output `{port}` has {} voxels, above the limit {} (--max-voxels / FACEFLOW_MAX_VOXELS)",
                        sci(n),
                        sci(limit)
                    ));
                }
            }
        }
        let mut refs = vec![];
        let mut records = vec![];
        let mut event_outs = vec![];
        let mut blobs = vec![];
        for (port, data) in outs {
            let bytes = data.encode();
            let h = *blake3::hash(&bytes).as_bytes();
            let d = Arc::new(data);
            self.memory.put_value(hex(&h), d.clone());
            records.push(OutRecord { port: port.clone(), ty: d.port_type(), hash: hex(&h), size: bytes.len() as u64 });
            event_outs.push((port.clone(), d.clone()));
            refs.push(OutRef { port, hash: h, data: Some(d) });
            blobs.push((hex(&h), bytes));
        }
        let entry = Entry {
            kind: spec.kind.into(),
            version: spec.version,
            node: gn.name.clone(),
            outputs: records,
            run_secs: secs,
            created_unix: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0),
        };
        if gn.cache == CachePolicy::Default {
            if let Some(disk) = &self.disk {
                let stored =
                    blobs.iter().try_for_each(|(h, b)| disk.put_blob(h, b)).and_then(|_| disk.put_entry(key, &entry));
                if let Err(e) = stored {
                    let _ =
                        events.send(Event::Warning { message: format!("node `{}`: not cached on disk: {e}", gn.name) });
                }
            }
        }
        if gn.cache != CachePolicy::Always {
            self.memory.put_entry(*key, entry);
        }
        let unchanged = prev
            .nodes
            .get(&gn.name)
            .is_some_and(|r| refs.iter().all(|o| r.outputs.get(&o.port).is_some_and(|h| *h == hex(&o.hash))));
        let _ = events.send(Event::End { node: gn.name.clone(), secs, outputs: event_outs, unchanged });
        Ok(refs)
    }
}

/// A node that writes files is only a cache hit while the files it wrote are still there.
fn written_files_exist(gn: &crate::graph::GraphNode) -> bool {
    gn.node
        .spec()
        .params
        .iter()
        .filter(|p| matches!(p.kind, crate::param::ParamKind::OutFile))
        .all(|p| gn.params.path(p.name).map(|path| path.exists()).unwrap_or(true))
}
