//! `rangescan::read_range_image` on arbitrary bytes as a PNG (first byte even) or raw f32 file.
#![no_main]
use faceflow_nodes::rangescan::{read_range_image, RangeImageParams};
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

fn dir() -> &'static PathBuf {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("faceflow-fuzz-range-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&sel, bytes)) = data.split_first() else { return };
    let png = sel % 2 == 0;
    let path = dir().join(if png { "r.png" } else { "r.f32" });
    std::fs::write(&path, bytes).unwrap();
    let p =
        RangeImageParams { raw_n_phi: if png { 0 } else { 1 + (sel as usize >> 1) }, ..RangeImageParams::default() };
    let _ = read_range_image(&path, &p);
    let _ = std::fs::remove_file(&path);
});
