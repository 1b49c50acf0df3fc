//! Test-only helpers: a minimal OBJ reader and the fran_face scan of the shared data.

use crate::TriMesh;

/// Reads `v` and `f` records (polygons fanned, `v/vt/vn` indices accepted) of an OBJ file.
pub(crate) fn read_obj(path: &std::path::Path) -> TriMesh {
    let text = std::fs::read_to_string(path).unwrap();
    let mut pos = vec![];
    let mut tris = vec![];
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f64> = it.take(3).map(|s| s.parse().unwrap()).collect();
                pos.push([c[0], c[1], c[2]]);
            }
            Some("f") => {
                let idx: Vec<u32> = it.map(|s| s.split('/').next().unwrap().parse::<u32>().unwrap() - 1).collect();
                for k in 1..idx.len() - 1 {
                    tris.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    TriMesh::new(pos, tris)
}

/// The fran_cut face scan in mm; panics naming the path when the shared data is missing
/// (its tests are `shared_data_…`, ignored outside CI).
pub(crate) fn fran_face() -> TriMesh {
    read_obj(&crate::shared_data::path("fran_face/fran_cut_mm.obj"))
}
