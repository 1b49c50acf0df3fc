//! Graph files: the RON format, its span-keeping reader, validation and diagnostics.

mod convert;
pub mod diag;
pub mod ron_span;
pub mod validate;

pub use convert::{convert, ConvertError};
pub use diag::{Diag, SourceMap};
pub use validate::{
    load, load_str, load_str_with, load_with, Edge, Graph, GraphNode, LoadError, LoadOptions, Override,
};

/// The graph-file schema version this build reads.
pub const SCHEMA_VERSION: i64 = 1;
