//! The size limits a node checks before it allocates: one family, documented in
//! `docs/reliability.md`, so an absurd parameter is a clear error, never an abort on a
//! terabyte allocation. Volumes have their own run-time limit, `--max-voxels`.

use crate::error::{Error, Result};

/// Most nodes a generated mesh may have (20 million: about 0.5 GB of coordinates, far above
/// any surgery model, whose prism meshes have 10⁴–10⁶ nodes).
pub const MAX_MESH_NODES: u64 = 20_000_000;

/// Refuses a mesh of `nodes` nodes (computed in u64 from the parameters, before allocating).
pub fn check_mesh_nodes(nodes: u64, what: &str) -> Result<()> {
    if nodes > MAX_MESH_NODES {
        return Err(Error::invalid(format!(
            "{what} would have {nodes} nodes, above the limit of {MAX_MESH_NODES}; use fewer divisions"
        )));
    }
    Ok(())
}
