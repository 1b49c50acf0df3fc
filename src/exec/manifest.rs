//! The last-run manifest and `explain`: what will run and why, without running anything.

use crate::cache::{node_key, params_bytes, DiskCache};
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

/// Says per node whether the next run takes it from the cache or runs it, and why.
pub fn explain(graph: &Graph, disk: Option<&DiskCache>, memory: Option<&crate::cache::MemoryCache>) -> Plan {
    let prev = disk.map(|d| Manifest::read(d, graph)).unwrap_or_default();
    let mut known: Vec<Option<BTreeMap<String, Hash>>> = vec![None; graph.nodes.len()];
    let mut plan = vec![];
    for &i in &graph.order {
        let gn = &graph.nodes[i];
        let spec = gn.node.spec();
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
            if gn.cache == crate::node::CachePolicy::Always {
                reasons.push("cache policy Always: recomputed every run".into());
            } else if let Some(e) = entry {
                known[i] = Some(e.outputs.iter().filter_map(|o| Some((o.port.clone(), unhex(&o.hash)?))).collect());
                plan.push(PlanLine { node: gn.name.clone(), cached: true, reasons });
                continue;
            }
            if reasons.is_empty() {
                reasons = why_changed(gn, &hashes, prev.nodes.get(&gn.name), &key);
            }
        }
        let _ = params_bytes; // keys cover params; explanations compare displayed values
        let _ = spec;
        plan.push(PlanLine { node: gn.name.clone(), cached: false, reasons });
    }
    plan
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
