//! The scheduler: a ready queue in topological order feeding a crossbeam worker pool.
//!
//! The coordinator (the calling thread) owns all state. A node becomes ready when every
//! upstream node is resolved; its key is then computed from the upstream output hashes, so a
//! re-run node whose outputs hash as before leaves its descendants' keys unchanged (early
//! cutoff). [`decide`] says whether it is cached or runs; nodes that run are dispatched while
//! the sum of running weights fits in `jobs` slots. A failed node blocks its descendants;
//! independent branches still finish. Each node is resolved once, through counters and heaps,
//! so scheduling costs O((n + e) log n).

use super::decide::{decide, written_files, Decision};
use super::events::Event;
use super::manifest::{Manifest, NodeRecord};
use super::memo::{Memo, MemoUse};
use crate::cache::{node_key, DiskCache, Entry, MemoryCache, OutRecord};
use crate::graph::Graph;
use crate::node::{CachePolicy, Ctx, RunStat};
use crate::port::{hex, unhex, Data, Hash};
use crossbeam::channel::{bounded, Receiver, Sender};
use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};
use std::sync::{Arc, Mutex};
use std::time::{Instant, SystemTime};

/// Most worker threads a run starts, whatever `--jobs` asks for.
pub const MAX_JOBS: usize = 256;

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Worker slots (threads, at most [`MAX_JOBS`]); node weights are counted against it.
    pub jobs: usize,
    /// Load cached outputs even when nothing downstream needs them (a viewer wants to show them).
    pub load_cached_outputs: bool,
    /// Largest accepted Volume / LabelVolume output, in voxels (`--max-voxels`); `None`: no limit.
    /// It bounds what a node hands on, computed or cached: a node whose output is larger fails
    /// with a clear error instead of feeding a huge grid on.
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

fn voxel_limit_error(port: &str, n: u64, limit: u64) -> String {
    format!(
        "output `{port}` has {} voxels, above the limit {} (--max-voxels / FACEFLOW_MAX_VOXELS)",
        sci(n),
        sci(limit)
    )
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
    /// Outcome per node name: nodes that ran in start order, then the others in topological order.
    pub outcomes: Vec<(String, NodeOutcome)>,
    /// Output content hashes per node and port.
    pub hashes: BTreeMap<String, BTreeMap<String, Hash>>,
    /// Wall time of the whole run.
    pub secs: f64,
    /// Run statistics per node that ran (timings, reuse counters; never hashed).
    pub stats: BTreeMap<String, Vec<RunStat>>,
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
    pub memo: Arc<Memo>,
}

#[derive(Clone)]
struct OutRef {
    port: String,
    hash: Hash,
    data: Option<Arc<Data>>,
}

enum State {
    /// Waiting for upstream nodes.
    Waiting,
    /// Must run; queued for a worker slot.
    Queued,
    Running,
    Done(Vec<OutRef>),
    Failed,
    Blocked(String),
}

struct Job {
    idx: usize,
    key: Hash,
    inputs: BTreeMap<String, Arc<Data>>,
    /// Inputs only on disk: (port, upstream node, hash), read and decoded by the worker.
    to_load: Vec<(String, usize, Hash)>,
}

struct JobResult {
    idx: usize,
    key: Hash,
    secs: f64,
    started: SystemTime,
    stats: Vec<RunStat>,
    memo_keys: Vec<Hash>,
    result: Result<Vec<Prepared>, String>,
    /// Why the outputs were not stored on disk, if they were not.
    disk_error: Option<String>,
    /// Values the worker read from disk, for the memory tier.
    loaded: Vec<(Hash, Arc<Data>)>,
    /// An upstream value that could not be read (upstream node, why): the node did not run.
    corrupt: Option<(usize, String)>,
}

/// One validated output, encoded and hashed on the worker (so a large value does not hold up
/// the coordinator, which dispatches the other nodes meanwhile).
struct Prepared {
    port: String,
    data: Data,
    hash: Hash,
    size: u64,
}

/// Checks a node's outputs against its declaration and the voxel limit, encodes and hashes
/// them, and writes their blobs to the disk tier when the node's policy caches there.
fn prepare(
    gn: &crate::graph::GraphNode,
    outs: crate::node::Outputs,
    max_voxels: Option<u64>,
    disk: Option<&DiskCache>,
) -> (Result<Vec<Prepared>, String>, Option<String>) {
    let spec = gn.node.spec();
    for o in &spec.outputs {
        match outs.get(o.name) {
            None => return (Err(format!("node produced no `{}` output (catalog bug)", o.name)), None),
            Some(d) if d.port_type() != o.ty => {
                let msg = format!("output `{}` is {} but is declared {} (catalog bug)", o.name, d.port_type(), o.ty);
                return (Err(msg), None);
            }
            _ => {}
        }
    }
    if let Some(limit) = max_voxels {
        for (port, d) in &outs {
            if let Some(n) = voxel_count(d).filter(|&n| n > limit) {
                return (Err(voxel_limit_error(port, n, limit)), None);
            }
        }
    }
    let mut prepared = vec![];
    let mut disk_error = None;
    for (port, data) in outs {
        let bytes = data.encode();
        let hash = *blake3::hash(&bytes).as_bytes();
        if let Some(disk) = disk.filter(|_| gn.cache == CachePolicy::Default && disk_error.is_none()) {
            if let Err(e) = disk.put_blob(&hex(&hash), &bytes) {
                disk_error = Some(e.to_string());
            }
        }
        prepared.push(Prepared { port, data, hash, size: bytes.len() as u64 });
    }
    (Ok(prepared), disk_error)
}

/// Runs one job on a worker thread; a panicking node becomes that node's failure.
fn work(
    graph: &Graph,
    job: Job,
    events: &Sender<Event>,
    memo: &Memo,
    max_voxels: Option<u64>,
    disk: Option<&DiskCache>,
) -> JobResult {
    let gn = &graph.nodes[job.idx];
    let mut job = job;
    let mut loaded = vec![];
    for (port, up, hash) in std::mem::take(&mut job.to_load) {
        let read = disk
            .ok_or_else(|| "value is not in memory and there is no disk cache".to_string())
            .and_then(|d| d.read_blob(&hex(&hash)).map_err(|e| e.to_string()));
        match read {
            Ok(v) => {
                let v = Arc::new(v);
                loaded.push((hash, v.clone()));
                job.inputs.insert(port, v);
            }
            Err(why) => {
                return JobResult {
                    idx: job.idx,
                    key: job.key,
                    secs: 0.0,
                    started: SystemTime::now(),
                    stats: vec![],
                    memo_keys: vec![],
                    result: Err(why.clone()),
                    disk_error: None,
                    loaded,
                    corrupt: Some((up, why)),
                }
            }
        }
    }
    let progress = |fraction: f64, message: &str| {
        let _ = events.try_send(Event::Progress { node: gn.name.clone(), fraction, message: message.into() });
    };
    let (stats, used) = (Mutex::new(vec![]), Mutex::new(vec![]));
    let ctx = Ctx {
        node: &gn.name,
        params: &gn.params,
        typed: gn.typed.as_ref(),
        inputs: &job.inputs,
        graph_dir: &graph.dir,
        progress: &progress,
        record_items: &gn.record_items,
        memo: MemoUse { memo, used: &used },
        stats: &stats,
    };
    let (t, started) = (Instant::now(), SystemTime::now());
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| gn.node.run(&ctx)))
        .unwrap_or_else(|p| {
            let msg = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
            Err(crate::node::NodeError::Other(format!("internal error (panic): {}", msg.unwrap_or_default())))
        })
        .map_err(|e| e.to_string());
    let secs = t.elapsed().as_secs_f64();
    let (result, disk_error) = match result {
        Ok(outs) => prepare(gn, outs, max_voxels, disk),
        Err(e) => (Err(e), None),
    };
    JobResult {
        idx: job.idx,
        key: job.key,
        secs,
        started,
        stats: stats.into_inner().unwrap_or_default(),
        memo_keys: used.into_inner().unwrap_or_default(),
        result,
        disk_error,
        loaded,
        corrupt: None,
    }
}

/// The coordinator's state for one run.
struct Run<'g> {
    graph: &'g Graph,
    opts: &'g RunOptions,
    events: &'g Sender<Event>,
    jobs: usize,
    prev: Manifest,
    manifest: Manifest,
    state: Vec<State>,
    outcome: Vec<Option<NodeOutcome>>,
    /// Position of each node in the topological order (the queues' priority).
    rank: Vec<usize>,
    /// Downstream nodes of each node (deduplicated).
    children: Vec<Vec<usize>>,
    /// Upstream nodes not yet resolved, per node.
    pending: Vec<usize>,
    ready: BinaryHeap<Reverse<(usize, usize)>>,
    /// Nodes that must run, by weight, each a heap on rank.
    queued: BTreeMap<usize, BinaryHeap<Reverse<(usize, usize)>>>,
    keys: Vec<Option<Hash>>,
    force: Vec<bool>,
    /// Whether a node was resolved before (a corrupt value sends it back to run once more).
    resolved: Vec<bool>,
    /// Children waiting for a node's recomputation.
    rewait: Vec<Vec<usize>>,
    started: Vec<usize>,
    stats: BTreeMap<String, Vec<RunStat>>,
    used: usize,
    running: usize,
}

impl<'g> Run<'g> {
    fn new(graph: &'g Graph, opts: &'g RunOptions, events: &'g Sender<Event>, prev: Manifest) -> Self {
        let n = graph.nodes.len();
        let mut rank = vec![0; n];
        for (pos, &i) in graph.order.iter().enumerate() {
            rank[i] = pos;
        }
        let mut children = vec![vec![]; n];
        let mut pending = vec![0; n];
        for (i, gn) in graph.nodes.iter().enumerate() {
            let mut ups: Vec<usize> = gn.inputs.iter().map(|e| e.from).collect();
            ups.sort_unstable();
            ups.dedup();
            pending[i] = ups.len();
            for u in ups {
                children[u].push(i);
            }
        }
        let ready = (0..n).filter(|&i| pending[i] == 0).map(|i| Reverse((rank[i], i))).collect();
        Self {
            graph,
            opts,
            events,
            jobs: opts.jobs.clamp(1, MAX_JOBS),
            prev,
            manifest: Manifest::default(),
            state: (0..n).map(|_| State::Waiting).collect(),
            outcome: vec![None; n],
            rank,
            children,
            pending,
            ready,
            queued: BTreeMap::new(),
            keys: vec![None; n],
            force: vec![false; n],
            resolved: vec![false; n],
            rewait: vec![vec![]; n],
            started: vec![],
            stats: BTreeMap::new(),
            used: 0,
            running: 0,
        }
    }

    fn weight(&self, i: usize) -> usize {
        (self.graph.nodes[i].node.spec().weight as usize).clamp(1, self.jobs)
    }

    /// Marks `i` resolved (done, failed or blocked) and readies children whose upstreams all are.
    fn resolve(&mut self, i: usize) {
        let waiting = if std::mem::replace(&mut self.resolved[i], true) {
            std::mem::take(&mut self.rewait[i])
        } else {
            self.children[i].clone()
        };
        for c in waiting {
            self.pending[c] -= 1;
            if self.pending[c] == 0 {
                self.ready.push(Reverse((self.rank[c], c)));
            }
        }
    }

    fn set_outcome(&mut self, i: usize, state: State, outcome: NodeOutcome) {
        self.state[i] = state;
        self.outcome[i] = Some(outcome);
        self.resolve(i);
    }

    /// The output hashes `i`'s inputs come from, or the failed upstream that blocks it.
    fn input_hashes(&self, i: usize) -> Result<Vec<Hash>, String> {
        let gn = &self.graph.nodes[i];
        let mut hashes = vec![];
        for e in &gn.inputs {
            match &self.state[e.from] {
                State::Done(outs) => {
                    hashes.push(outs.iter().find(|o| o.port == e.from_port).expect("validated port").hash)
                }
                State::Blocked(by) => return Err(by.clone()),
                _ => return Err(self.graph.nodes[e.from].name.clone()),
            }
        }
        Ok(hashes)
    }

    /// Decides every ready node: blocked, cached, or queued to run.
    fn settle_ready(&mut self, engine: &mut Engine) {
        while let Some(Reverse((_, i))) = self.ready.pop() {
            let gn = &self.graph.nodes[i];
            let hashes = match self.input_hashes(i) {
                Ok(h) => h,
                Err(by) => {
                    let _ = self.events.send(Event::Blocked { node: gn.name.clone(), by: by.clone() });
                    self.set_outcome(i, State::Blocked(by.clone()), NodeOutcome::Blocked(by));
                    continue;
                }
            };
            let key = node_key(gn, &hashes);
            let mut rec = NodeRecord::new(gn, &key, &hashes);
            rec.memo = self.prev.nodes.get(&gn.name).map(|r| r.memo.clone()).unwrap_or_default();
            self.manifest.nodes.insert(gn.name.clone(), rec);
            self.keys[i] = Some(key);
            match decide(gn, engine.lookup(&key), self.force[i]) {
                Decision::Cached(entry) => self.take_cached(engine, i, key, entry),
                Decision::Run(_) => {
                    self.state[i] = State::Queued;
                    let w = self.weight(i);
                    self.queued.entry(w).or_default().push(Reverse((self.rank[i], i)));
                }
            }
        }
    }

    fn take_cached(&mut self, engine: &mut Engine, i: usize, key: Hash, entry: Entry) {
        let gn = &self.graph.nodes[i];
        if let Some(limit) = self.opts.max_voxels {
            if let Some(o) = entry.outputs.iter().find(|o| o.voxels.is_some_and(|n| n > limit)) {
                let e = voxel_limit_error(&o.port, o.voxels.unwrap_or(0), limit);
                let _ = self.events.send(Event::Failed { node: gn.name.clone(), error: e.clone() });
                self.set_outcome(i, State::Failed, NodeOutcome::Failed(e));
                return;
            }
        }
        let mut outs: Vec<OutRef> = entry
            .outputs
            .iter()
            .map(|o| OutRef { port: o.port.clone(), hash: unhex(&o.hash).unwrap_or([0; 32]), data: None })
            .collect();
        let mut loaded = vec![];
        if self.opts.load_cached_outputs {
            for o in &mut outs {
                if let Ok(d) = engine.load(&o.hash) {
                    loaded.push((o.port.clone(), d.clone()));
                    o.data = Some(d);
                }
            }
        }
        engine.memory.put_entry(key, entry);
        let _ = self.events.send(Event::Cached { node: gn.name.clone(), outputs: loaded });
        self.set_outcome(i, State::Done(outs), NodeOutcome::Cached);
    }

    /// The next queued node that fits in the free slots: the lowest rank among the heads of the
    /// weight classes that fit.
    fn next_fitting(&mut self) -> Option<usize> {
        let free = self.jobs - self.used;
        let w = self
            .queued
            .range(..=free)
            .filter_map(|(w, h)| h.peek().map(|Reverse((r, _))| (*r, *w)))
            .min()
            .map(|(_, w)| w)?;
        let heap = self.queued.get_mut(&w)?;
        let Reverse((_, i)) = heap.pop()?;
        if heap.is_empty() {
            self.queued.remove(&w);
        }
        Some(i)
    }

    /// Sends queued nodes to workers while slots allow. A corrupt cached upstream value sends
    /// that upstream node back to run first.
    fn dispatch(&mut self, engine: &mut Engine, job_tx: &Sender<Job>) {
        while let Some(i) = self.next_fitting() {
            let key = self.keys[i].expect("decided nodes have keys");
            // An identical node (same key) may have finished while this one waited for a slot.
            if !self.force[i] {
                if let Decision::Cached(e) = decide(&self.graph.nodes[i], engine.memory.entry(&key).cloned(), false) {
                    self.take_cached(engine, i, key, e);
                    self.settle_ready(engine);
                    continue;
                }
            }
            match self.gather_inputs(engine, i) {
                Ok((inputs, to_load)) => {
                    let gn = &self.graph.nodes[i];
                    self.used += self.weight(i);
                    self.running += 1;
                    self.started.push(i);
                    let _ = self.events.send(Event::Start { node: gn.name.clone(), kind: gn.node.spec().kind.into() });
                    self.state[i] = State::Running;
                    job_tx.send(Job { idx: i, key, inputs, to_load }).expect("workers alive while the scope runs");
                }
                Err((up, msg)) => self.recompute_corrupt(engine, i, up, &msg),
            }
        }
    }

    /// A node's inputs: those in memory, and those the worker is to read from disk.
    #[allow(clippy::type_complexity)]
    fn gather_inputs(
        &self,
        engine: &mut Engine,
        i: usize,
    ) -> Result<(BTreeMap<String, Arc<Data>>, Vec<(String, usize, Hash)>), (usize, String)> {
        let mut inputs = BTreeMap::new();
        let mut to_load = vec![];
        for e in &self.graph.nodes[i].inputs {
            let State::Done(outs) = &self.state[e.from] else { unreachable!("queued nodes have resolved inputs") };
            let o = outs.iter().find(|o| o.port == e.from_port).expect("validated port");
            match o.data.clone().or_else(|| engine.memory.value(&hex(&o.hash))) {
                Some(d) => {
                    inputs.insert(e.port.clone(), d);
                }
                None if engine.disk.is_some() => to_load.push((e.port.clone(), e.from, o.hash)),
                None => return Err((e.from, "value is not in memory and there is no disk cache".into())),
            }
        }
        Ok((inputs, to_load))
    }

    fn recompute_corrupt(&mut self, engine: &mut Engine, i: usize, up: usize, msg: &str) {
        let up_name = self.graph.nodes[up].name.clone();
        let _ = self.events.send(Event::Warning { message: format!("node `{up_name}`: {msg}; recomputing it") });
        if let Some(k) = self.keys[up] {
            engine.memory.remove_entry(&k);
            if let Some(d) = &engine.disk {
                d.remove_entry(&k);
            }
        }
        // `i` waits for the recomputed value; its key is computed again once it is there.
        self.state[i] = State::Waiting;
        self.pending[i] += 1;
        self.rewait[up].push(i);
        if !matches!(self.state[up], State::Queued | State::Running) {
            self.force[up] = true;
            self.outcome[up] = None;
            self.state[up] = State::Queued;
            let w = self.weight(up);
            self.queued.entry(w).or_default().push(Reverse((self.rank[up], up)));
        }
    }

    /// Takes one finished job: stores its outputs, or records its failure.
    fn complete(&mut self, engine: &mut Engine, r: JobResult) {
        self.running -= 1;
        self.used -= self.weight(r.idx);
        for (h, v) in r.loaded {
            engine.memory.put_value(hex(&h), v);
        }
        if let Some((up, msg)) = r.corrupt {
            // It did not run: it starts again once the upstream value is recomputed.
            if let Some(k) = self.started.iter().rposition(|&x| x == r.idx) {
                self.started.remove(k);
            }
            self.state[r.idx] = State::Queued;
            self.recompute_corrupt(engine, r.idx, up, &msg);
            return;
        }
        let name = self.graph.nodes[r.idx].name.clone();
        if !r.stats.is_empty() {
            self.stats.insert(name.clone(), r.stats);
        }
        if let Some(rec) = self.manifest.nodes.get_mut(&name) {
            rec.memo = r.memo_keys.iter().map(hex).collect();
        }
        let disk_error = r.disk_error;
        let stored = r.result.map(|outs| self.store(engine, r.idx, &r.key, outs, r.secs, r.started, disk_error));
        match stored {
            Ok(refs) => self.set_outcome(r.idx, State::Done(refs), NodeOutcome::Ran { secs: r.secs }),
            Err(e) => {
                let _ = self.events.send(Event::Failed { node: name, error: e.clone() });
                self.set_outcome(r.idx, State::Failed, NodeOutcome::Failed(e));
            }
        }
    }

    /// Records a node's prepared outputs (and the files it wrote) in the caches.
    #[allow(clippy::too_many_arguments)]
    fn store(
        &self,
        engine: &mut Engine,
        idx: usize,
        key: &Hash,
        outs: Vec<Prepared>,
        secs: f64,
        started: SystemTime,
        disk_error: Option<String>,
    ) -> Vec<OutRef> {
        let gn = &self.graph.nodes[idx];
        let spec = gn.node.spec();
        let mut refs = vec![];
        let mut records = vec![];
        let mut event_outs = vec![];
        for Prepared { port, data, hash: h, size } in outs {
            let d = Arc::new(data);
            engine.memory.put_value(hex(&h), d.clone());
            records.push(OutRecord {
                port: port.clone(),
                ty: d.port_type(),
                hash: hex(&h),
                size,
                voxels: voxel_count(&d),
            });
            event_outs.push((port.clone(), d.clone()));
            refs.push(OutRef { port, hash: h, data: Some(d) });
        }
        let entry = Entry {
            kind: spec.kind.into(),
            version: spec.version,
            node: gn.name.clone(),
            outputs: records,
            run_secs: secs,
            created_unix: SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0),
            written: written_files(gn, started),
        };
        if gn.cache == CachePolicy::Default {
            if let Some(disk) = &engine.disk {
                let stored = match disk_error {
                    Some(e) => Err(e),
                    None => disk.put_entry(key, &entry).map_err(|e| e.to_string()),
                };
                if let Err(e) = stored {
                    let _ = self
                        .events
                        .send(Event::Warning { message: format!("node `{}`: not cached on disk: {e}", gn.name) });
                }
            }
        }
        if gn.cache != CachePolicy::Always {
            engine.memory.put_entry(*key, entry);
        }
        let unchanged = self
            .prev
            .nodes
            .get(&gn.name)
            .is_some_and(|r| refs.iter().all(|o| r.outputs.get(&o.port).is_some_and(|h| *h == hex(&o.hash))));
        let _ = self.events.send(Event::End { node: gn.name.clone(), secs, outputs: event_outs, unchanged });
        refs
    }

    /// The coordinator loop: settle what needs no computing, dispatch, wait for one result.
    fn drive(&mut self, engine: &mut Engine, job_tx: &Sender<Job>, res_rx: &Receiver<JobResult>) {
        loop {
            self.settle_ready(engine);
            self.dispatch(engine, job_tx);
            if self.running == 0 {
                // Nothing is running and nothing fits: every node is resolved.
                break;
            }
            let r = res_rx.recv().expect("a worker holds a sender while jobs are running");
            self.complete(engine, r);
        }
    }

    fn into_report(mut self, secs: f64) -> (RunReport, Manifest, Manifest) {
        let mut report = RunReport { secs, stats: std::mem::take(&mut self.stats), ..Default::default() };
        let mut is_started = vec![false; self.graph.nodes.len()];
        for &i in &self.started {
            is_started[i] = true;
        }
        // Executed nodes in start order first, so tests can read execution order; others in topo order.
        let mut order: Vec<usize> = self.started.clone();
        order.dedup();
        order.extend(self.graph.order.iter().copied().filter(|&i| !is_started[i]));
        for i in order {
            let name = self.graph.nodes[i].name.clone();
            if let State::Done(outs) = &self.state[i] {
                report.hashes.insert(name.clone(), outs.iter().map(|o| (o.port.clone(), o.hash)).collect());
                if let Some(rec) = self.manifest.nodes.get_mut(&name) {
                    rec.outputs = outs.iter().map(|o| (o.port.clone(), hex(&o.hash))).collect();
                }
            }
            if let Some(o) = self.outcome[i].take() {
                report.outcomes.push((name, o));
            }
        }
        (report, self.manifest, self.prev)
    }
}

impl Engine {
    /// An engine with an optional disk cache.
    pub fn new(disk: Option<DiskCache>) -> Self {
        Self { memory: MemoryCache::default(), disk, memo: Arc::default() }
    }

    pub(super) fn lookup(&self, key: &Hash) -> Option<Entry> {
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
        let _ = events.send(Event::RunStart { n_nodes: graph.nodes.len() });
        let prev = self.disk.as_ref().map(|d| Manifest::read(d, graph)).unwrap_or_default();
        let mut run = Run::new(graph, opts, events, prev);
        let workers = run.jobs.min(graph.nodes.len().max(1));
        let (job_tx, job_rx) = bounded::<Job>(workers);
        let (res_tx, res_rx) = bounded::<JobResult>(workers);
        let memo = self.memo.clone();
        let disk = self.disk.clone();
        std::thread::scope(|scope| {
            for _ in 0..workers {
                let (job_rx, res_tx, events, memo) = (job_rx.clone(), res_tx.clone(), events.clone(), memo.clone());
                let disk = disk.as_ref();
                scope.spawn(move || {
                    for job in job_rx.iter() {
                        let _ = res_tx.send(work(graph, job, &events, &memo, opts.max_voxels, disk));
                    }
                });
            }
            drop(res_tx);
            run.drive(self, &job_tx, &res_rx);
            drop(job_tx);
        });
        let (report, manifest, prev) = run.into_report(t0.elapsed().as_secs_f64());
        if let Some(d) = &self.disk {
            if let Err(e) = manifest.merge_into(prev, graph).write(d, graph) {
                let _ = events.send(Event::Warning { message: format!("could not record the run manifest: {e}") });
            }
        }
        let _ = events.send(Event::RunEnd);
        report
    }
}
