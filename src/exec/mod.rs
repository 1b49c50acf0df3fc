//! Running a validated graph: cache lookups, a parallel scheduler, and the run report.

pub mod events;
mod manifest;
mod memo;
mod scheduler;

pub use events::Event;
pub use manifest::{explain, graph_id, Manifest, NodeRecord, Plan, PlanLine};
pub use memo::Memo;
pub use scheduler::{Engine, NodeOutcome, RunOptions, RunReport};
