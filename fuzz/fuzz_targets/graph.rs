//! The graph loader: span-keeping RON parse + whole-graph validation, on arbitrary text.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data).into_owned();
    let _ = faceflow::graph::ron_span::parse(&text);
    // A virtual path in a folder that does not exist: includes and path parameters fail cleanly.
    let catalog = faceflow::catalog::Catalog::standard();
    let _ = faceflow::graph::load_str(Path::new("/nonexistent-faceflow-fuzz/graph.ron"), text, &catalog);
});
