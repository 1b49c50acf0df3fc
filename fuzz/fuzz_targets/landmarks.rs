//! Landmark parsers: Slicer markups JSON, Slicer FCSV, our RON / JSON form, then the checks.
#![no_main]
use faceflow_nodes::landmarks_io::{check_landmarks, parse_fcsv, parse_slicer_markups_json};
use faceflow_nodes::Landmarks;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let parsed = [
        parse_slicer_markups_json(text),
        parse_fcsv(text),
        ron::from_str::<Landmarks>(text).map_err(|e| e.to_string()),
        serde_json::from_str::<Landmarks>(text).map_err(|e| e.to_string()),
    ];
    for lm in parsed.iter().flatten() {
        let _ = check_landmarks(lm);
    }
});
