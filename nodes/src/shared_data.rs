//! Test-only: the shared real data folder, `../shared/data` beside the repository (else the
//! absolute fallback `/work/shared/data`). Tests that read it are
//! `#[ignore = "needs ../shared/data"]` and named `shared_data_…`, so CI (which has the data)
//! runs exactly them with `cargo test --workspace -- --ignored shared_data_`; without the data
//! they fail with a message naming the missing path instead of passing silently.

use std::path::PathBuf;

/// The folders looked in, in order.
fn candidates() -> [PathBuf; 2] {
    [PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data")), PathBuf::from("/work/shared/data")]
}

/// `rel` (a file or folder under the data folder) in the first candidate that has it; panics
/// naming `rel` and the folders looked in when none does.
pub(crate) fn path(rel: &str) -> PathBuf {
    let c = candidates();
    c.iter().map(|d| d.join(rel)).find(|p| p.exists()).unwrap_or_else(|| {
        panic!("needs ../shared/data: {rel} not found (looked in {} and {})", c[0].display(), c[1].display())
    })
}

/// The data folder itself: the first candidate that has every one of `rels`; panics as [`path`].
pub(crate) fn dir_with(rels: &[&str]) -> PathBuf {
    let c = candidates();
    c.iter().find(|d| rels.iter().all(|r| d.join(r).exists())).cloned().unwrap_or_else(|| {
        panic!(
            "needs ../shared/data: {} not found (looked in {} and {})",
            rels.join(", "),
            c[0].display(),
            c[1].display()
        )
    })
}
