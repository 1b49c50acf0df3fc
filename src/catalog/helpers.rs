//! Small helpers shared by catalog entries: domain errors, output folders, input checks.

use crate::node::NodeError;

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
