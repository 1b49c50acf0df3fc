//! Faceflow's engine: graph files, port types, validation, the scheduler, the
//! content-addressed cache, Rerun logging, and the catalog that wraps each algorithm as a node.
//!
//! | module | holds |
//! |---|---|
//! | [`graph`] | the RON graph format, its span-keeping reader, validation, diagnostics |
//! | [`port`] | port types and the values that flow on edges (encoding, content hash) |
//! | [`param`] | parameter specs (kind, range, unit, default) and validated values |
//! | [`node`] | the node contract: spec + one `run` function |
//! | [`catalog`] | every node kind, wrapping `faceflow-nodes` algorithms |
//! | [`files`] | content hashes of the files a graph reads, path rules (a leaf module) |
//! | [`cache`] | memory and disk tiers, keys, atomic writes, gc |
//! | [`exec`] | scheduler, events, manifest and `explain` |
//! | [`viewer`] | Rerun logging of node outputs |
//! | [`report`] | the self-contained HTML report of a run |

pub mod cache;
pub mod catalog;
pub mod exec;
pub mod files;
pub mod graph;
pub mod node;
pub mod param;
pub mod port;
pub mod report;
pub mod viewer;
