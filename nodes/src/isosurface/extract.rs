//! Marching-tetrahedra extraction with welded vertices and gradient normals.

use super::grid::{corner_offset, finish, lattice_grad, region};
use super::{IsoMethod, IsoParams};
use crate::error::{Error, Result};
use crate::{LabelVolume, TriMesh, Volume, VoxelData};
use std::sync::OnceLock;

/// The six Freudenthal tetrahedra: chains 0 ⊂ e_a ⊂ e_a + e_b ⊂ 7 over the axis permutations.
const TETS: [[u8; 4]; 6] = [[0, 1, 3, 7], [0, 1, 5, 7], [0, 2, 3, 7], [0, 2, 6, 7], [0, 4, 5, 7], [0, 4, 6, 7]];

/// Oriented cut polygon (3 or 4 cube-corner pairs) per tetrahedron and inside-case (bit i set
/// when tetrahedron vertex i is inside).
type CutTable = Vec<Vec<Vec<[u8; 2]>>>;

fn cut_table() -> &'static CutTable {
    static TABLE: OnceLock<CutTable> = OnceLock::new();
    TABLE.get_or_init(|| {
        let sum = |qs: &[u8]| {
            qs.iter().fold([0i64; 3], |acc, &q| {
                let o = corner_offset(q);
                [acc[0] + o[0], acc[1] + o[1], acc[2] + o[2]]
            })
        };
        let sub = |a: [i64; 3], b: [i64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let cross = |u: [i64; 3], v: [i64; 3]| {
            [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
        };
        let dot = |u: [i64; 3], v: [i64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
        TETS.iter()
            .map(|tet| {
                (0..16u8)
                    .map(|case| {
                        let inside: Vec<u8> = (0..4).filter(|i| case >> i & 1 == 1).map(|i| tet[i]).collect();
                        let outside: Vec<u8> = (0..4).filter(|i| case >> i & 1 == 0).map(|i| tet[i]).collect();
                        // Polygon vertices are edge midpoints (doubled: corner sums); the
                        // orientation sign is the same for any cut position along the edges.
                        let mut poly: Vec<[u8; 2]>;
                        let dir;
                        match inside.len() {
                            1 | 3 => {
                                let lone_inside = inside.len() == 1;
                                let (lone, others) =
                                    if lone_inside { (inside[0], &outside) } else { (outside[0], &inside) };
                                poly = others.iter().map(|&o| [lone, o]).collect();
                                let three_lone = sum(&[lone, lone, lone]);
                                dir = if lone_inside {
                                    sub(sum(others), three_lone)
                                } else {
                                    sub(three_lone, sum(others))
                                };
                            }
                            2 => {
                                let (a, b, c, d) = (inside[0], inside[1], outside[0], outside[1]);
                                poly = vec![[a, c], [a, d], [b, d], [b, c]];
                                dir = sub(sum(&[c, d]), sum(&[a, b]));
                            }
                            _ => return vec![],
                        }
                        let m: Vec<[i64; 3]> = poly.iter().map(|e| sum(e)).collect();
                        let last = m.len() - 1;
                        let n = cross(sub(m[1], m[0]), sub(m[last], m[0]));
                        let s = dot(n, dir);
                        debug_assert!(s != 0, "degenerate cut polygon in the tetra table");
                        if s < 0 {
                            poly.reverse();
                        }
                        poly
                    })
                    .collect()
            })
            .collect()
    })
}

/// Extracts the iso-surface `value = p.iso_value_hu` of `vol` (see the [module docs](super)).
///
/// Returns a welded, outward-oriented mesh (positions in mm) with unit vertex normals. Errors on
/// invalid params, an inconsistent volume, non-finite samples or an ROI with too few voxels. An
/// iso value that no voxel crosses gives an empty mesh (not an error).
pub fn isosurface(vol: &Volume, p: &IsoParams) -> Result<TriMesh> {
    p.validate()?;
    match p.method {
        IsoMethod::MarchingCubes => super::cubes::marching_cubes(vol, p),
        IsoMethod::MarchingTetrahedra => marching_tetrahedra(vol, p),
    }
}

/// Marching tetrahedra on the Freudenthal decomposition (see the [module docs](super)).
fn marching_tetrahedra(vol: &Volume, p: &IsoParams) -> Result<TriMesh> {
    let g = region(vol, p)?;
    let f = match &vol.data {
        VoxelData::I16(d) => g.dense(d),
        VoxelData::F32(d) => g.dense(d),
    };
    let n = g.n;
    let grad =
        |a: usize, b: usize, c: usize| lattice_grad(n, vol.spacing_mm, [a, b, c], |q| f[g.idx(q[0], q[1], q[2])]);
    let iso = p.iso_value_hu;
    let table = cut_table();
    let mut positions: Vec<[f64; 3]> = vec![];
    let mut normals: Vec<[f64; 3]> = vec![];
    let mut triangles: Vec<[u32; 3]> = vec![];
    // Welding: vertex id per (lower lattice corner, edge direction 1..=7), for lower corners
    // in the two z-layers a cube touches (rolling buffers instead of a hash map).
    let layer = n[0] * n[1] * 8;
    let mut ids_z0 = vec![u32::MAX; layer];
    let mut ids_z1 = vec![u32::MAX; layer];
    for c in 0..n[2] - 1 {
        if c > 0 {
            std::mem::swap(&mut ids_z0, &mut ids_z1);
            ids_z1.fill(u32::MAX);
        }
        for b in 0..n[1] - 1 {
            for a in 0..n[0] - 1 {
                let mut val = [0.0f64; 8];
                let mut mask = 0u8;
                for q in 0..8u8 {
                    let o = corner_offset(q);
                    val[q as usize] = f[g.idx(a + o[0] as usize, b + o[1] as usize, c + o[2] as usize)];
                    if val[q as usize] >= iso {
                        mask |= 1 << q;
                    }
                }
                if mask == 0 || mask == 255 {
                    continue;
                }
                for (t, tet) in TETS.iter().enumerate() {
                    let case = (0..4).fold(0usize, |acc, i| acc | (((mask >> tet[i]) & 1) as usize) << i);
                    let poly = &table[t][case];
                    if poly.is_empty() {
                        continue;
                    }
                    let mut ids = [0u32; 4];
                    for (slot, e) in poly.iter().enumerate() {
                        // Lower corner is the one with fewer bits (the chain is nested).
                        let (u, v) = if e[0].count_ones() < e[1].count_ones() { (e[0], e[1]) } else { (e[1], e[0]) };
                        let ou = corner_offset(u);
                        let (ua, ub, uc) = (a + ou[0] as usize, b + ou[1] as usize, c + ou[2] as usize);
                        let key = (ua + n[0] * ub) * 8 + (u ^ v) as usize;
                        let slot_id = if uc == c { &mut ids_z0[key] } else { &mut ids_z1[key] };
                        if *slot_id == u32::MAX {
                            let ov = corner_offset(v);
                            let (fu, fv) = (val[u as usize], val[v as usize]);
                            let t = (iso - fu) / (fv - fu);
                            let (va, vb, vc) = (a + ov[0] as usize, b + ov[1] as usize, c + ov[2] as usize);
                            let pu = g.world(vol, ua, ub, uc);
                            let pv = g.world(vol, va, vb, vc);
                            let gu = grad(ua, ub, uc);
                            let gv = grad(va, vb, vc);
                            let mut pos = [0.0; 3];
                            let mut nrm = [0.0; 3];
                            for k in 0..3 {
                                pos[k] = pu[k] + t * (pv[k] - pu[k]);
                                nrm[k] = -(gu[k] + t * (gv[k] - gu[k]));
                            }
                            positions.push(pos);
                            normals.push(nrm);
                            *slot_id = (positions.len() - 1) as u32;
                        }
                        ids[slot] = *slot_id;
                    }
                    if poly.len() == 3 {
                        triangles.push([ids[0], ids[1], ids[2]]);
                    } else {
                        // Split the quad along its shorter diagonal.
                        let d2 = |i: u32, j: u32| {
                            let (p, q) = (positions[i as usize], positions[j as usize]);
                            (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>()
                        };
                        if d2(ids[0], ids[2]) <= d2(ids[1], ids[3]) {
                            triangles.push([ids[0], ids[1], ids[2]]);
                            triangles.push([ids[0], ids[2], ids[3]]);
                        } else {
                            triangles.push([ids[1], ids[2], ids[3]]);
                            triangles.push([ids[1], ids[3], ids[0]]);
                        }
                    }
                }
            }
        }
    }
    finish(positions, normals, triangles, p)
}

/// Surface of the union of the labels in `label_set`: the 0/1 mask extracted at 0.5
/// (`p.iso_value_hu` is ignored). Binary masks give stair-stepped surfaces; set
/// `p.smoothing_iterations` (e.g. 10) to fair them.
pub fn isosurface_labels(labels: &LabelVolume, label_set: &[u8], p: &IsoParams) -> Result<TriMesh> {
    if label_set.is_empty() {
        return Err(Error::invalid("isosurface_labels needs at least one label value in label_set"));
    }
    if labels.labels.len() != labels.dims.iter().product::<usize>() {
        return Err(Error::invalid(format!(
            "label volume has {} labels for dims {:?}",
            labels.labels.len(),
            labels.dims
        )));
    }
    let mut in_set = [false; 256];
    for &l in label_set {
        in_set[l as usize] = true;
    }
    let mask = Volume {
        dims: labels.dims,
        spacing_mm: labels.spacing_mm,
        origin_mm: labels.origin_mm,
        data: VoxelData::F32(labels.labels.iter().map(|&l| if in_set[l as usize] { 1.0 } else { 0.0 }).collect()),
    };
    isosurface(&mask, &IsoParams { iso_value_hu: 0.5, ..p.clone() })
}
