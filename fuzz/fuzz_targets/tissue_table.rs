//! `TissueTable::from_ron_str` (parse + validation of the segmentation tissue table).
#![no_main]
use faceflow_nodes::segmentation::TissueTable;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = TissueTable::from_ron_str(text);
    }
});
