//! `volume_io::read_volume` on arbitrary bytes; the first byte picks the format (by file name).
#![no_main]
use faceflow_nodes::volume_io::{read_volume, RawDtype, RawParams};
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

fn dir() -> &'static PathBuf {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("faceflow-fuzz-volume-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&sel, bytes)) = data.split_first() else { return };
    let names = ["v.nii", "v.nii.gz", "v.mha", "v.dcm", "v.raw"];
    let name = names[sel as usize % names.len()];
    let path = dir().join(name);
    std::fs::write(&path, bytes).unwrap();
    let hint = RawParams { dims: [4, 4, 2], dtype: RawDtype::I16le, ..RawParams::default() };
    let _ = read_volume(&path, if name == "v.raw" { Some(&hint) } else { None });
    let _ = std::fs::remove_file(&path);
});
