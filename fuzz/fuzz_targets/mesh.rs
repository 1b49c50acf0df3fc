//! The in-memory mesh readers: PLY (ASCII / binary), OBJ and STL (ASCII / binary).
#![no_main]
use faceflow_nodes::mesh_io::{obj_from_bytes, ply_from_bytes, stl_from_bytes};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let _ = ply_from_bytes(data, Path::new("fuzz.ply"));
    let _ = obj_from_bytes(data, Path::new("fuzz.obj"));
    let _ = stl_from_bytes(data, Path::new("fuzz.stl"));
});
