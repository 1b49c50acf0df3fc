//! Engine integration tests: validation diagnostics, caching and early cutoff, failures,
//! parallelism and weights, kill -9 safety, cache corruption, Rerun recordings and layering.
//!
//! One test binary; the tests live in `tests/engine_tests/`, the graphs in `tests/fixtures/`.

#[path = "engine_tests/mod.rs"]
mod engine_tests;
