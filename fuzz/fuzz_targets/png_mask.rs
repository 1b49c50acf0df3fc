//! Painted skull masks: `surgery::read_mask_png` on arbitrary bytes (as a temp file),
//! with the grid size the PNG header declares (so a well-formed image reaches the pixel loop),
//! then `render::read_image` (reference pictures) on the same file.
#![no_main]
use faceflow_nodes::render::read_image;
use faceflow_nodes::surgery::read_mask_png;
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

fn dir() -> &'static PathBuf {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("faceflow-fuzz-png-mask-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    })
}

/// Width and height from the IHDR chunk (bytes 16..24, big-endian), when there is one.
fn header_dims(b: &[u8]) -> (usize, usize) {
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]) as usize;
    if b.len() >= 24 {
        (be(16), be(20))
    } else {
        (1, 1)
    }
}

fuzz_target!(|data: &[u8]| {
    let path = dir().join("mask.png");
    std::fs::write(&path, data).unwrap();
    let (w, h) = header_dims(data);
    if let Ok(mask) = read_mask_png(&path, w, h) {
        assert_eq!(mask.len(), w * h);
    }
    let _ = read_mask_png(&path, w.wrapping_add(1), h);
    let _ = read_image(&path);
    let _ = std::fs::remove_file(&path);
});
