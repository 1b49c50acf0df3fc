//! Running a validated graph: cache lookups, a parallel scheduler, and the run report.

mod decide;
pub mod events;
mod manifest;
mod memo;
mod scheduler;

pub use decide::{decide, Decision};
pub use events::Event;
pub use manifest::{explain, explain_with_memo, graph_id, Manifest, NodeRecord, Plan, PlanLine};
pub use memo::{Memo, MemoUse};
pub use scheduler::{Engine, NodeOutcome, RunOptions, RunReport};
