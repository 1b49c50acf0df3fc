//! Graph files: the RON format, its span-keeping reader, validation and diagnostics.

pub mod diag;
pub mod ron_span;
pub mod validate;

pub use diag::{Diag, SourceMap};
pub use validate::{load, load_str, Edge, Graph, GraphNode, LoadError};

/// The graph-file schema version this build reads.
pub const SCHEMA_VERSION: i64 = 1;
