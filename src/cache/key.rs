//! Cache keys: blake3 over everything a node's output can depend on.

use crate::graph::GraphNode;
use crate::param::Params;
use crate::port::Hash;

/// Canonical bytes of a parameter set (sorted by name, bincode-encoded).
pub fn params_bytes(p: &Params) -> Vec<u8> {
    bincode::serialize(p).expect("params serialise")
}

/// The key of a node given its upstream output hashes, in the order of `node.inputs`.
///
/// Key = blake3(kind, implementation version, canonical typed params (input files as content
/// hashes, output paths absolute), (input port, upstream content hash) pairs). Seeds are
/// ordinary parameters. The node's name, the graph's location and where a plan row is written
/// are not in it.
pub fn node_key(node: &GraphNode, input_hashes: &[Hash]) -> Hash {
    let spec = node.node.spec();
    let mut h = blake3::Hasher::new();
    // v3: numeric arrays encoded in bulk (nodes/src/types/pod.rs), so v2 blobs do not decode.
    h.update(b"faceflow-key-v3\0");
    h.update(spec.kind.as_bytes());
    h.update(&[0]);
    h.update(&spec.version.to_le_bytes());
    if node.key_params.is_empty() {
        // Hand-written nodes without a typed declaration.
        h.update(&params_bytes(&node.params));
        for (name, fh) in &node.file_hashes {
            h.update(name.as_bytes());
            h.update(fh);
        }
    } else {
        h.update(&node.key_params);
    }
    for (e, ih) in node.inputs.iter().zip(input_hashes) {
        h.update(e.port.as_bytes());
        h.update(&[0]);
        h.update(ih);
    }
    *h.finalize().as_bytes()
}
