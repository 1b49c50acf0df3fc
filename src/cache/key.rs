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
/// Key = blake3(kind, implementation version, canonical params, record-row locations, hashes of referenced files,
/// (input port, upstream content hash) pairs). Seeds are ordinary parameters.
pub fn node_key(node: &GraphNode, input_hashes: &[Hash]) -> Hash {
    let spec = node.node.spec();
    let mut h = blake3::Hasher::new();
    h.update(b"faceflow-key-v1\0");
    h.update(spec.kind.as_bytes());
    h.update(&[0]);
    h.update(&spec.version.to_le_bytes());
    h.update(&params_bytes(&node.params));
    // Row locations only where a record has list rows, so other keys stay as they were.
    for (item, at) in &node.record_items {
        h.update(item.as_bytes());
        h.update(&[0]);
        h.update(at.as_bytes());
        h.update(&[0]);
    }
    for (name, fh) in &node.file_hashes {
        h.update(name.as_bytes());
        h.update(fh);
    }
    for (e, ih) in node.inputs.iter().zip(input_hashes) {
        h.update(e.port.as_bytes());
        h.update(&[0]);
        h.update(ih);
    }
    *h.finalize().as_bytes()
}
