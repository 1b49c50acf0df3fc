//! Round trips, malformed input and the real fran_cut scan.

use super::*;
use crate::error::Error;
use crate::TriMesh;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("faceflow-mesh-io-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Two triangles with every kind of per-vertex data.
fn rich_mesh() -> TriMesh {
    let mut m = TriMesh::new(
        vec![[0.0, 0.0, 0.0], [1.5, 0.0, -2.25], [0.1, 1.0 / 3.0, 0.0], [1e-7, 2.0, 1e5]],
        vec![[0, 1, 2], [2, 1, 3]],
    );
    m.normals = Some(m.compute_normals());
    m.uv = Some(vec![[0.0, 0.0], [1.0, 0.0], [0.25, 1.0], [0.125, 0.5]]);
    m.colors = Some(vec![[255, 0, 0], [0, 255, 0], [0, 0, 255], [17, 34, 51]]);
    m.chart = Some(vec![[-1.0, 0.0], [0.5, 1.0], [0.0, 2.0], [3.0, -4.0]]);
    m.attributes.insert("error_mm".into(), vec![0.5, -1.0, 2.0, 0.0]);
    m
}

fn is_format_error(r: crate::Result<impl std::fmt::Debug>, needle: &str) {
    match r {
        Err(Error::Format { msg, path }) => {
            assert!(msg.contains(needle), "message '{msg}' lacks '{needle}'");
            assert!(!path.as_os_str().is_empty());
        }
        other => panic!("expected a format error containing '{needle}', got {other:?}"),
    }
}

#[test]
fn ply_round_trips_everything_in_ascii_and_binary() {
    let m = rich_mesh();
    for (fmt, name) in [(PlyFormat::Ascii, "a.ply"), (PlyFormat::BinaryLittleEndian, "b.ply")] {
        let p = tmp(name);
        write_ply(&p, &m, fmt).unwrap();
        assert_eq!(read_mesh(&p).unwrap(), m, "{fmt:?}");
    }
}

#[test]
fn obj_round_trips_positions_uv_normals_colours_and_mtllib() {
    let mut m = rich_mesh();
    m.chart = None;
    m.attributes.clear();
    let p = tmp("a.obj");
    write_obj(&p, &m, Some("skin.mtl")).unwrap();
    let (r, info) = read_obj(&p).unwrap();
    assert_eq!(info.mtllib, vec!["skin.mtl"]);
    assert_eq!(info.n_split_vertices, 0);
    assert_eq!(
        (r.positions.clone(), r.triangles.clone(), r.uv.clone(), r.normals.clone()),
        (m.positions.clone(), m.triangles.clone(), m.uv.clone(), m.normals.clone())
    );
    assert_eq!(r.colors, m.colors);
}

#[test]
fn stl_round_trips_in_both_encodings_and_welds() {
    let m =
        TriMesh::new(rich_mesh().positions.iter().map(|p| p.map(|x| x as f32 as f64)).collect(), rich_mesh().triangles);
    for (ascii, name) in [(true, "a.stl"), (false, "b.stl")] {
        let p = tmp(name);
        write_stl(&p, &m, ascii).unwrap();
        let r = read_mesh(&p).unwrap();
        assert_eq!(r, m, "ascii = {ascii}");
    }
}

#[test]
fn obj_reads_negative_indices_polygons_and_splits_vertices_with_two_uvs() {
    let src =
        b"mtllib x.mtl\nusemtl skin\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n\
f -4/1 -3/2 -2/3 -1/4\nf 1/5 3/3 4/4\nl 1 2\n";
    let (m, info) = obj_from_bytes(src, Path::new("mem.obj")).unwrap();
    assert_eq!(m.n_triangles(), 3);
    assert_eq!(info.n_polygons_triangulated, 1);
    assert_eq!(info.n_split_vertices, 1, "v1 is used with vt1 and vt5");
    assert_eq!(info.n_ignored_lines, 1);
    assert_eq!(info.materials, vec!["skin"]);
    assert_eq!(m.n_vertices(), 5);
    assert_eq!(m.triangles[2], [4, 2, 3]);
    assert_eq!(m.uv.as_ref().unwrap()[4], [0.5, 0.5]);
}

#[test]
fn malformed_files_are_format_errors() {
    let p = Path::new("bad.ply");
    let head = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    let mut good = head.as_bytes().to_vec();
    for v in [0.0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        good.extend(v.to_le_bytes());
    }
    good.push(3);
    for i in [0i32, 1, 2] {
        good.extend(i.to_le_bytes());
    }
    assert_eq!(ply_from_bytes(&good, p).unwrap().n_triangles(), 1);
    is_format_error(ply_from_bytes(&good[..good.len() - 2], p), "truncated");
    let mut oob = good.clone();
    let n = oob.len();
    oob[n - 4..].copy_from_slice(&7i32.to_le_bytes());
    is_format_error(ply_from_bytes(&oob, p), "outside 0..3");
    let mut nan = good.clone();
    nan[head.len()..head.len() + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    is_format_error(ply_from_bytes(&nan, p), "non-finite");
    let huge = head.replace("vertex 3", "vertex 4000000000");
    is_format_error(ply_from_bytes(huge.as_bytes(), p), "too short");
    is_format_error(
        ply_from_bytes(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n", p),
        "x, y, z",
    );
    is_format_error(ply_from_bytes(b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n", p), "end of ASCII");
    is_format_error(ply_from_bytes(b"PK\x03\x04", p), "not a PLY");

    let o = Path::new("bad.obj");
    is_format_error(obj_from_bytes(b"v 0 0 0\nf 1 2 3\n", o), "out of range");
    is_format_error(obj_from_bytes(b"v 0 0 nan\n", o), "finite");
    is_format_error(obj_from_bytes(b"v 0 0 0\nv 1 0 0\nf 1 2\n", o), "at least 3");
    is_format_error(obj_from_bytes(b"v 0 0 x\n", o), "not a number");
    is_format_error(obj_from_bytes(b"v 0 0 0\nf 0 1 1\n", o), "out of range");

    let s = Path::new("bad.stl");
    let mut bin = vec![0u8; 80];
    bin.extend(2u32.to_le_bytes());
    bin.extend([0u8; 60]);
    is_format_error(stl_from_bytes(&bin, s), "truncated");
    is_format_error(stl_from_bytes(b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n", s), "ends inside");
    is_format_error(stl_from_bytes(b"abc", s), "not an STL");
    is_format_error(read_mesh("mesh.vtk"), "unknown mesh extension");
    assert!(matches!(read_mesh(tmp("missing.ply")), Err(Error::Io { .. })));
}

#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_real_fran_cut_obj_reads_with_its_texture_coordinates() {
    let (m, info) = read_obj(crate::shared_data::path("fran_face/fran_cut_mm.obj")).unwrap();
    eprintln!(
        "fran_cut: {} vertices ({} split), {} triangles, mtllib {:?}",
        m.n_vertices(),
        info.n_split_vertices,
        m.n_triangles(),
        info.mtllib
    );
    assert_eq!(info.n_positions, 2205);
    assert_eq!(m.n_vertices(), 2205 + info.n_split_vertices);
    assert_eq!(m.n_triangles(), 4224);
    assert_eq!(info.mtllib, vec!["fran_cut.mtl"]);
    let uv = m.uv.as_ref().expect("texture coordinates");
    assert!(uv.iter().all(|t| (0.0..=1.0).contains(&t[0]) && (0.0..=1.0).contains(&t[1])));
    // Same mesh through every writer.
    for name in ["fran.ply", "fran.obj"] {
        let p = tmp(name);
        write_mesh(&p, &m).unwrap();
        let r = read_mesh(&p).unwrap();
        assert_eq!((r.positions.len(), &r.triangles, &r.uv), (m.positions.len(), &m.triangles, &m.uv));
    }
    let p = tmp("fran.stl");
    write_mesh(&p, &m).unwrap();
    assert_eq!(read_mesh(&p).unwrap().n_triangles(), 4224);
}

#[test]
fn mutated_files_never_panic() {
    use rand::{Rng, SeedableRng};
    let m = rich_mesh();
    let mut seeds: Vec<(Vec<u8>, &str)> = vec![];
    for (name, f) in [("f.ply", 0), ("g.ply", 1), ("f.obj", 2), ("f.stl", 3), ("g.stl", 4)] {
        let p = tmp(name);
        match f {
            0 => write_ply(&p, &m, PlyFormat::Ascii).unwrap(),
            1 => write_ply(&p, &m, PlyFormat::BinaryLittleEndian).unwrap(),
            2 => write_obj(&p, &m, Some("a.mtl")).unwrap(),
            3 => write_stl(&p, &m, true).unwrap(),
            _ => write_stl(&p, &m, false).unwrap(),
        }
        seeds.push((std::fs::read(&p).unwrap(), name));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for _ in 0..3000 {
        let (src, name) = &seeds[rng.random_range(0..seeds.len())];
        let mut b = src.clone();
        match rng.random_range(0..3) {
            0 => b.truncate(rng.random_range(0..b.len())),
            1 => {
                for _ in 0..rng.random_range(1..8) {
                    let i = rng.random_range(0..b.len());
                    b[i] = rng.random();
                }
            }
            _ => {
                let i = rng.random_range(0..b.len());
                let digit = b"0123456789-."[rng.random_range(0..12)];
                b.insert(i, digit);
            }
        }
        let p = Path::new(name);
        let _ = match &name[2..] {
            "ply" => ply_from_bytes(&b, p).map(|_| ()),
            "obj" => obj_from_bytes(&b, p).map(|_| ()),
            _ => stl_from_bytes(&b, p).map(|_| ()),
        };
    }
}

#[test]
fn a_lean_ply_leaves_out_the_chart_and_its_derivatives_only() {
    let mut m = TriMesh::new(vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], vec![[0, 1, 2]]);
    m.chart = Some(vec![[0.0, 0.0], [0.1, 0.0], [0.0, 1.0]]);
    for name in crate::derivatives::DPOS_DPHI_ATTRS.iter().chain(&crate::derivatives::DPOS_DZ_ATTRS) {
        m.attributes.insert(name.to_string(), vec![1.0; 3]);
    }
    m.attributes.insert("displacement_mm".into(), vec![0.5, 1.5, 2.5]);
    let (lean, full) = (tmp("lean.ply"), tmp("full.ply"));
    write_mesh_with(&lean, &m, false).unwrap();
    write_mesh_with(&full, &m, true).unwrap();
    let (l, f) = (read_mesh(&lean).unwrap(), read_mesh(&full).unwrap());
    assert_eq!(l.positions, m.positions);
    assert!(l.chart.is_none());
    assert_eq!(l.attributes.keys().collect::<Vec<_>>(), vec!["displacement_mm"]);
    assert_eq!(l.attributes["displacement_mm"], m.attributes["displacement_mm"]);
    assert_eq!(f.chart, m.chart);
    assert_eq!(f.attributes, m.attributes);
}
