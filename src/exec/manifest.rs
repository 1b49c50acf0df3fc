//! The last-run manifest and `explain`: what will run and why, without running anything.

use super::decide::{decide, Decision};
use crate::cache::{node_key, DiskCache};
use crate::graph::{Graph, GraphNode};
use crate::port::{hex, unhex, Hash};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What the last run saw of one node.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NodeRecord {
    /// Cache key, hex.
    pub key: String,
    /// Kind.
    pub kind: String,
    /// Implementation version.
    pub version: u32,
    /// Parameters as displayed text.
    pub params: BTreeMap<String, String>,
    /// Input hashes by port, hex.
    pub inputs: BTreeMap<String, String>,
    /// Referenced-file hashes by parameter, hex.
    pub files: BTreeMap<String, String>,
    /// Output hashes by port, hex.
    pub outputs: BTreeMap<String, String>,
    /// Memo keys (factorisations) the node used when it last ran, hex.
    #[serde(default)]
    pub memo: Vec<String>,
}

impl NodeRecord {
    /// The record of a node about to be looked up or run.
    pub fn new(gn: &GraphNode, key: &Hash, input_hashes: &[Hash]) -> Self {
        let spec = gn.node.spec();
        Self {
            key: hex(key),
            kind: spec.kind.into(),
            version: spec.version,
            params: gn.params.0.iter().map(|(k, v)| (k.clone(), v.display())).collect(),
            inputs: gn.inputs.iter().zip(input_hashes).map(|(e, h)| (e.port.clone(), hex(h))).collect(),
            files: gn.file_hashes.iter().map(|(k, h)| (k.clone(), hex(h))).collect(),
            outputs: BTreeMap::new(),
            memo: vec![],
        }
    }
}

/// Per-node records of a graph's last run.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Manifest {
    /// Records by node name.
    pub nodes: BTreeMap<String, NodeRecord>,
}

/// A stable id for a graph file (its canonical path), used for the manifest and recording ids.
pub fn graph_id(graph: &Graph) -> String {
    let canon = std::fs::canonicalize(&graph.path).unwrap_or_else(|_| graph.path.clone());
    let stem = graph.path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    format!("{stem}-{}", &hex(blake3::hash(canon.to_string_lossy().as_bytes()).as_bytes())[..16])
}

impl Manifest {
    /// Reads a graph's manifest (empty when absent or unreadable).
    pub fn read(disk: &DiskCache, graph: &Graph) -> Manifest {
        std::fs::read(disk.manifest_path(&graph_id(graph)))
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok())
            .unwrap_or_default()
    }
    /// Keeps previous records for nodes this run did not reach (failed or blocked upstream).
    pub fn merge_into(mut self, prev: Manifest, graph: &Graph) -> Manifest {
        for gn in &graph.nodes {
            if !self.nodes.contains_key(&gn.name) {
                if let Some(r) = prev.nodes.get(&gn.name) {
                    self.nodes.insert(gn.name.clone(), r.clone());
                }
            }
        }
        self
    }
    /// Writes the manifest atomically.
    pub fn write(&self, disk: &DiskCache, graph: &Graph) -> Result<(), crate::cache::CacheError> {
        disk.write_atomic(&disk.manifest_path(&graph_id(graph)), &serde_json::to_vec_pretty(self).expect("serialises"))
    }
}

/// One line of an explanation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanLine {
    /// Node name.
    pub node: String,
    /// True when the node will come from the cache.
    pub cached: bool,
    /// Why it will run (empty when cached).
    pub reasons: Vec<String>,
}

/// The explanation of a whole graph, in topological order.
pub type Plan = Vec<PlanLine>;

/// Says per node whether the next run takes it from the cache or runs it, and why: the same
/// [`decide`] the scheduler uses, on the same keys.
pub fn explain(graph: &Graph, disk: Option<&DiskCache>, memory: Option<&crate::cache::MemoryCache>) -> Plan {
    explain_with_memo(graph, disk, memory, None)
}

/// [`explain`] that also says whether a node that runs finds its factorisation in `memo`.
pub fn explain_with_memo(
    graph: &Graph,
    disk: Option<&DiskCache>,
    memory: Option<&crate::cache::MemoryCache>,
    memo: Option<&super::Memo>,
) -> Plan {
    let prev = disk.map(|d| Manifest::read(d, graph)).unwrap_or_default();
    let mut known: Vec<Option<BTreeMap<String, Hash>>> = vec![None; graph.nodes.len()];
    let mut plan = vec![];
    for &i in &graph.order {
        let gn = &graph.nodes[i];
        let mut reasons = vec![];
        let mut hashes = vec![];
        for e in &gn.inputs {
            match known[e.from].as_ref().and_then(|m| m.get(&e.from_port)) {
                Some(h) => hashes.push(*h),
                None => reasons
                    .push(format!("upstream `{}` will run (unless its output is unchanged)", graph.nodes[e.from].name)),
            }
        }
        reasons.dedup();
        if reasons.is_empty() {
            let key = node_key(gn, &hashes);
            let entry = memory.and_then(|m| m.entry(&key).cloned()).or_else(|| disk.and_then(|d| d.entry(&key)));
            let had_entry = entry.is_some();
            match decide(gn, entry, false) {
                Decision::Cached(e) => {
                    known[i] = Some(e.outputs.iter().filter_map(|o| Some((o.port.clone(), unhex(&o.hash)?))).collect());
                    plan.push(PlanLine { node: gn.name.clone(), cached: true, reasons });
                    continue;
                }
                Decision::Run(r) if r.is_empty() && !had_entry => {
                    reasons = why_changed(gn, &hashes, prev.nodes.get(&gn.name), &key)
                }
                Decision::Run(r) => reasons = r,
            }
        }
        if let Some(note) = prev.nodes.get(&gn.name).and_then(|r| factorisation_note(r, memo)) {
            reasons.push(note);
        }
        plan.push(PlanLine { node: gn.name.clone(), cached: false, reasons });
    }
    plan
}

/// For a node that used a factorisation last time: whether this run finds it in memory.
fn factorisation_note(rec: &NodeRecord, memo: Option<&super::Memo>) -> Option<String> {
    if rec.memo.is_empty() {
        return None;
    }
    let held = memo.is_some_and(|m| rec.memo.iter().filter_map(|k| unhex(k)).all(|k| m.contains(&k)));
    Some(if held {
        "re-solves only (its factorisation is held in memory: a fraction of a second)".into()
    } else {
        "will factorise again (the factorisation is not in this process's memory: tens of seconds on a surgery model)"
            .into()
    })
}

fn why_changed(gn: &GraphNode, hashes: &[Hash], prev: Option<&NodeRecord>, key: &Hash) -> Vec<String> {
    let Some(prev) = prev else {
        return vec!["never run before".into()];
    };
    let now = NodeRecord::new(gn, key, hashes);
    let mut r = vec![];
    if prev.kind != now.kind {
        r.push(format!("kind changed ({} → {})", prev.kind, now.kind));
    }
    if prev.version != now.version {
        r.push(format!("implementation version changed ({} → {})", prev.version, now.version));
    }
    for (k, v) in &now.params {
        match prev.params.get(k) {
            Some(p) if p == v => {}
            Some(p) => r.push(format!("parameter `{k}` changed ({p} → {v})")),
            None => r.push(format!("parameter `{k}` added ({v})")),
        }
    }
    for k in prev.params.keys().filter(|k| !now.params.contains_key(*k)) {
        r.push(format!("parameter `{k}` removed"));
    }
    for (k, v) in &now.files {
        if prev.files.get(k) != Some(v) {
            r.push(format!("file of parameter `{k}` changed"));
        }
    }
    for (k, v) in &now.inputs {
        if prev.inputs.get(k) != Some(v) {
            r.push(format!("input `{k}` changed"));
        }
    }
    if r.is_empty() {
        r.push(if prev.key == now.key {
            "cache entry missing (cleared, evicted or never stored)".into()
        } else {
            "cache key changed".into()
        });
    }
    r
}
