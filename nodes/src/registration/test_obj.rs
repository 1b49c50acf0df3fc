//! Test-only helpers: a minimal OBJ reader and the fran_face data path.

use crate::TriMesh;

/// Directory of the shared real data, or `None` (tests then skip with a message).
pub(crate) fn data_dir() -> Option<std::path::PathBuf> {
    let a = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data"));
    let b = std::path::PathBuf::from("/work/shared/data");
    [a, b].into_iter().find(|p| p.is_dir())
}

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

/// The fran_cut face scan in mm, if the shared data is present.
pub(crate) fn fran_face() -> Option<TriMesh> {
    let p = data_dir()?.join("fran_face/fran_cut_mm.obj");
    if !p.is_file() {
        eprintln!("skipping: {} not found", p.display());
        return None;
    }
    Some(read_obj(&p))
}
