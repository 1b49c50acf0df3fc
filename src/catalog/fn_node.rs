//! A node made of a spec and a plain function — how most catalog entries are written.

use crate::node::{Ctx, Node, NodeError, NodeSpec, Outputs};
use crate::param::Params;

/// A node kind defined by its spec, a run function and an optional cross-parameter check.
pub struct FnNode {
    /// The spec.
    pub spec: NodeSpec,
    /// The computation.
    pub run: fn(&Ctx<'_>) -> Result<Outputs, NodeError>,
    /// Cross-parameter checks.
    pub check: fn(&Params) -> Vec<(&'static str, String)>,
}

impl FnNode {
    /// A node without cross-parameter checks.
    pub fn new(spec: NodeSpec, run: fn(&Ctx<'_>) -> Result<Outputs, NodeError>) -> Self {
        Self { spec, run, check: |_| vec![] }
    }
    /// Adds a cross-parameter check.
    pub fn with_check(mut self, check: fn(&Params) -> Vec<(&'static str, String)>) -> Self {
        self.check = check;
        self
    }
}

impl Node for FnNode {
    fn spec(&self) -> &NodeSpec {
        &self.spec
    }
    fn load_params(
        &self,
        params: &Params,
        json: serde_json::Value,
    ) -> Result<(crate::node::TypedParams, serde_json::Value), String> {
        match (self.check)(params).into_iter().next() {
            Some((p, msg)) => Err(format!("`{p}`: {msg}")),
            None => Ok((std::sync::Arc::new(()), json)),
        }
    }
    fn run(&self, ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
        (self.run)(ctx)
    }
}

/// Converts a domain `validate()` failure on a params struct into a node error.
pub fn checked<T>(r: faceflow_nodes::Result<T>) -> Result<T, NodeError> {
    r.map_err(NodeError::Domain)
}

/// Creates the folder an output file goes into (writer nodes' paths may name new folders).
pub fn create_parent_dir(path: &std::path::Path) -> Result<(), NodeError> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| faceflow_nodes::Error::io(parent, e))?;
    }
    Ok(())
}

/// Refuses a transform input with a NaN or infinite entry (it would make every displacement
/// derived from it NaN), naming the input port.
pub fn finite_transform<'t>(
    t: &'t faceflow_nodes::Transform,
    port: &str,
) -> Result<&'t faceflow_nodes::Transform, NodeError> {
    if t.matrix.iter().flatten().all(|v| v.is_finite()) {
        return Ok(t);
    }
    Err(NodeError::Other(format!(
        "the `{port}` input has a non-finite entry ({:?}): check the node that computed it",
        t.matrix
    )))
}
