//! A DICOM series folder of several files from one input: the input is split at 0xFF 0x00 0xFF
//! into up to six files (named so that each can land at any slice position), and the folder is
//! read as one series. Damaged, missing or duplicated slices must give errors, never a panic or
//! a silently shortened volume.
#![no_main]
use faceflow_nodes::volume_io::read_volume;
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

fn dir() -> &'static PathBuf {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| std::env::temp_dir().join(format!("faceflow-fuzz-dicom-{}", std::process::id())))
}

fuzz_target!(|data: &[u8]| {
    let d = dir();
    let _ = std::fs::remove_dir_all(d);
    std::fs::create_dir_all(d).unwrap();
    let mut files = vec![];
    let mut start = 0;
    let mut i = 0;
    while i + 3 <= data.len() && files.len() < 5 {
        if data[i..i + 3] == [0xFF, 0x00, 0xFF] {
            files.push(&data[start..i]);
            start = i + 3;
            i += 3;
        } else {
            i += 1;
        }
    }
    files.push(&data[start..]);
    for (n, bytes) in files.iter().enumerate() {
        std::fs::write(d.join(format!("slice{n:02}.dcm")), bytes).unwrap();
    }
    if let Ok(v) = read_volume(d, None) {
        // A volume from a folder never has more slices than files.
        assert!(v.dims[2] <= files.len(), "{} slices from {} files", v.dims[2], files.len());
    }
});
