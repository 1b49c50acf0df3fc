//! The node contract: a node declares its ports and parameters as data and computes outputs
//! from inputs in one function. Caching, validation and scheduling are the engine's job.

use crate::param::{ParamAccessError, ParamSpec, Params};
use crate::port::{Data, FromData, PortType};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

/// A declared input or output port.
#[derive(Clone, Debug)]
pub struct PortSpec {
    /// Port name, as referenced by `node.port`.
    pub name: &'static str,
    /// Type carried.
    pub ty: PortType,
    /// Whether an input may be left unconnected (outputs are always produced).
    pub optional: bool,
    /// One-line documentation.
    pub doc: &'static str,
}

impl PortSpec {
    /// A required input or an output.
    pub const fn new(name: &'static str, ty: PortType, doc: &'static str) -> Self {
        Self { name, ty, optional: false, doc }
    }
    /// An optional input.
    pub const fn optional(name: &'static str, ty: PortType, doc: &'static str) -> Self {
        Self { name, ty, optional: true, doc }
    }
}

/// Whether a node's outputs go to the cache.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum CachePolicy {
    /// Memory and disk cache.
    #[default]
    Default,
    /// Always recompute (side effects such as writing files); descendants still get early cutoff.
    Always,
    /// Compute when needed but never write to disk (huge, cheap outputs).
    NeverStore,
}

/// Static description of a node kind.
#[derive(Clone, Debug)]
pub struct NodeSpec {
    /// Kind name used in graph files, e.g. "IsoSurface".
    pub kind: &'static str,
    /// Category for listings ("imaging", "fem", "util", ...).
    pub category: &'static str,
    /// One-paragraph documentation: what, how, which paper.
    pub doc: &'static str,
    /// Implementation version; bump when outputs change for the same inputs.
    pub version: u32,
    /// Input ports.
    pub inputs: Vec<PortSpec>,
    /// Output ports.
    pub outputs: Vec<PortSpec>,
    /// Parameters.
    pub params: Vec<ParamSpec>,
    /// Resource weight in worker slots (1 = light; heavy solves use more so they do not oversubscribe).
    pub weight: u32,
    /// Default cache policy.
    pub cache: CachePolicy,
}

impl NodeSpec {
    /// A kind at implementation version 1, weight 1 and the default cache policy; adjust those
    /// fields with struct update syntax (`NodeSpec { version: 2, ..NodeSpec::new(…) }`).
    pub fn new(
        kind: &'static str,
        category: &'static str,
        doc: &'static str,
        inputs: Vec<PortSpec>,
        outputs: Vec<PortSpec>,
        params: Vec<ParamSpec>,
    ) -> Self {
        Self { kind, category, doc, version: 1, inputs, outputs, params, weight: 1, cache: CachePolicy::Default }
    }
}

/// A failure inside a node's computation.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The domain algorithm rejected its input or failed.
    #[error(transparent)]
    Domain(#[from] faceflow_nodes::Error),
    /// A parameter could not be read (a catalog bug).
    #[error(transparent)]
    Param(#[from] ParamAccessError),
    /// An input was missing or had the wrong type (a catalog or engine bug).
    #[error("input `{0}` is missing or has the wrong type")]
    Input(String),
    /// Anything else, with a message.
    #[error("{0}")]
    Other(String),
}

/// Everything a node sees while it runs.
pub struct Ctx<'a> {
    /// The node's name in the graph.
    pub node: &'a str,
    /// Validated parameters (defaults filled in).
    pub params: &'a Params,
    /// Connected inputs by port name.
    pub inputs: &'a BTreeMap<String, Arc<Data>>,
    /// Folder of the graph file (paths are already resolved; this is for outputs' defaults).
    pub graph_dir: &'a Path,
    /// Reports progress in [0, 1] with a short message.
    pub progress: &'a (dyn Fn(f64, &str) + Sync),
    /// Where record-parameter rows are written (`"plan.moves[1]"` → `"plan.ron:14:9"`).
    pub record_items: &'a BTreeMap<String, String>,
}

impl Ctx<'_> {
    /// The file:line:col of a record parameter's row, e.g. `locate("plan", "moves", 1)`.
    pub fn locate(&self, param: &str, field: &str, index: usize) -> Option<String> {
        self.record_items.get(&format!("{param}.{field}[{index}]")).cloned()
    }
    /// A required input of type `T`.
    pub fn input<T: FromData>(&self, port: &str) -> Result<&T, NodeError> {
        self.inputs.get(port).and_then(|d| T::from_data(d)).ok_or_else(|| NodeError::Input(port.into()))
    }
    /// An optional input of type `T`.
    pub fn input_opt<T: FromData>(&self, port: &str) -> Result<Option<&T>, NodeError> {
        match self.inputs.get(port) {
            None => Ok(None),
            Some(d) => T::from_data(d).map(Some).ok_or_else(|| NodeError::Input(port.into())),
        }
    }
}

/// Outputs by port name.
pub type Outputs = BTreeMap<String, Data>;

/// A node kind: its spec and its computation.
pub trait Node: Send + Sync {
    /// The static description.
    fn spec(&self) -> &NodeSpec;
    /// Cross-parameter checks beyond each parameter's own range: `(parameter, message)` pairs.
    fn check(&self, _params: &Params) -> Vec<(&'static str, String)> {
        vec![]
    }
    /// Computes the outputs. Must be a pure function of parameters, inputs and referenced files.
    fn run(&self, ctx: &Ctx<'_>) -> Result<Outputs, NodeError>;
}

/// Builds an [`Outputs`] map from `(port, data)` pairs.
pub fn outputs<const N: usize>(pairs: [(&str, Data); N]) -> Outputs {
    pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
}
