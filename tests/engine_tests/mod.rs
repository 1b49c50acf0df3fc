//! The engine's acceptance tests, one module per concern.

mod cache;
mod common;
mod corruption;
mod expressions;
mod failures;
mod fem;
mod kill;
mod layering;
mod parallel;
mod recording;
mod reliability;
mod report;
mod validate;
