//! Node life-cycle events, sent on a channel to the CLI and the viewer.

use crate::port::Data;
use std::sync::Arc;

/// Something that happened during a run.
#[derive(Clone, Debug)]
pub enum Event {
    /// The run begins with this many nodes.
    RunStart {
        /// Node count.
        n_nodes: usize,
    },
    /// A node's outputs came from the cache.
    Cached {
        /// Node name.
        node: String,
        /// Outputs, when loaded (only if a viewer asked for them).
        outputs: Vec<(String, Arc<Data>)>,
    },
    /// A node started computing.
    Start {
        /// Node name.
        node: String,
        /// Node kind.
        kind: String,
    },
    /// A node reports progress.
    Progress {
        /// Node name.
        node: String,
        /// Fraction done in [0, 1].
        fraction: f64,
        /// Short message.
        message: String,
    },
    /// A node finished.
    End {
        /// Node name.
        node: String,
        /// Wall time in seconds.
        secs: f64,
        /// Its outputs.
        outputs: Vec<(String, Arc<Data>)>,
        /// True when every output hash equals the previous run's (descendants are cut off).
        unchanged: bool,
    },
    /// A node failed.
    Failed {
        /// Node name.
        node: String,
        /// The error.
        error: String,
    },
    /// A node did not run because an upstream node failed.
    Blocked {
        /// Node name.
        node: String,
        /// The failed upstream node.
        by: String,
    },
    /// A warning (e.g. the disk cache could not be written).
    Warning {
        /// Text.
        message: String,
    },
    /// The run is over.
    RunEnd,
}
