//! Marching-tetrahedra extraction with welded vertices and gradient normals.

use super::IsoParams;
use crate::error::{Error, Result};
use crate::mesh_ops::{largest_component, taubin_smooth_in_place};
use crate::{LabelVolume, TriMesh, Volume, VoxelData};
use std::sync::OnceLock;

/// Corner `q` of a voxel cube is at offset `(q & 1, (q >> 1) & 1, (q >> 2) & 1)`.
fn corner_offset(q: u8) -> [i64; 3] {
    [(q & 1) as i64, ((q >> 1) & 1) as i64, ((q >> 2) & 1) as i64]
}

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

/// The grid actually triangulated: ROI crop plus optional one-voxel padding.
struct Grid {
    n: [usize; 3],
    /// Voxel index of grid point (0, 0, 0) (may be −1 with padding).
    first_voxel: [i64; 3],
    f: Vec<f64>,
}

impl Grid {
    #[inline]
    fn idx(&self, a: usize, b: usize, c: usize) -> usize {
        a + self.n[0] * (b + self.n[1] * c)
    }
}

fn build_grid(vol: &Volume, p: &IsoParams) -> Result<Grid> {
    vol.sanity_check().map_err(Error::invalid)?;
    let mut lo = [0i64; 3];
    let mut hi = vol.dims.map(|d| d as i64 - 1);
    if let Some(r) = p.roi_mm {
        for k in 0..3 {
            let a = ((r[k] - vol.origin_mm[k]) / vol.spacing_mm[k]).ceil() as i64;
            let b = ((r[k + 3] - vol.origin_mm[k]) / vol.spacing_mm[k]).floor() as i64;
            lo[k] = lo[k].max(a);
            hi[k] = hi[k].min(b);
        }
    }
    let pad = i64::from(p.close_borders);
    let mut n = [0usize; 3];
    for k in 0..3 {
        let len = hi[k] - lo[k] + 1;
        if len < 1 || len + 2 * pad < 2 {
            return Err(Error::invalid(format!(
                "iso-surface region has {len} voxel(s) along axis {k} (roi_mm {:?}, dims {:?}); \
                 it needs at least 2, or 1 with close_borders",
                p.roi_mm, vol.dims
            )));
        }
        n[k] = (len + 2 * pad) as usize;
    }
    let mut vmin = f64::INFINITY;
    let mut vmax = f64::NEG_INFINITY;
    for z in lo[2]..=hi[2] {
        for y in lo[1]..=hi[1] {
            for x in lo[0]..=hi[0] {
                let v = vol.at(x as usize, y as usize, z as usize);
                if !v.is_finite() {
                    return Err(Error::invalid(format!(
                        "volume sample at voxel ({x}, {y}, {z}) is {v}; replace non-finite values first"
                    )));
                }
                vmin = vmin.min(v);
                vmax = vmax.max(v);
            }
        }
    }
    let iso = p.iso_value_hu;
    // Padding value: the darkest sample, or one "contrast" below iso if everything is inside.
    let pad_value = if vmin < iso { vmin } else { iso - (vmax - iso).max(1.0) };
    let first_voxel = [lo[0] - pad, lo[1] - pad, lo[2] - pad];
    let mut f = vec![pad_value; n[0] * n[1] * n[2]];
    for c in 0..n[2] {
        for b in 0..n[1] {
            for a in 0..n[0] {
                let v = [a as i64 + first_voxel[0], b as i64 + first_voxel[1], c as i64 + first_voxel[2]];
                if (0..3).all(|k| v[k] >= lo[k] && v[k] <= hi[k]) {
                    f[a + n[0] * (b + n[1] * c)] = vol.at(v[0] as usize, v[1] as usize, v[2] as usize);
                }
            }
        }
    }
    Ok(Grid { n, first_voxel, f })
}

/// Extracts the iso-surface `value = p.iso_value_hu` of `vol` (see the [module docs](super)).
///
/// Returns a welded, outward-oriented mesh (positions in mm) with unit vertex normals. Errors on
/// invalid params, an inconsistent volume, non-finite samples or an ROI with too few voxels. An
/// iso value that no voxel crosses gives an empty mesh (not an error).
pub fn isosurface(vol: &Volume, p: &IsoParams) -> Result<TriMesh> {
    p.validate()?;
    let g = build_grid(vol, p)?;
    let iso = p.iso_value_hu;
    let table = cut_table();
    let n = g.n;
    let world = |a: i64, b: i64, c: i64| {
        vol.world_mm([(a + g.first_voxel[0]) as f64, (b + g.first_voxel[1]) as f64, (c + g.first_voxel[2]) as f64])
    };
    let grad = |a: usize, b: usize, c: usize| {
        let mut out = [0.0; 3];
        let ijk = [a, b, c];
        for k in 0..3 {
            let (mut m, mut p1) = (ijk, ijk);
            m[k] = ijk[k].saturating_sub(1);
            p1[k] = (ijk[k] + 1).min(n[k] - 1);
            let h = (p1[k] - m[k]) as f64 * vol.spacing_mm[k];
            out[k] = (g.f[g.idx(p1[0], p1[1], p1[2])] - g.f[g.idx(m[0], m[1], m[2])]) / h;
        }
        out
    };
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
                    val[q as usize] = g.f[g.idx(a + o[0] as usize, b + o[1] as usize, c + o[2] as usize)];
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
                            let pu = world(ua as i64, ub as i64, uc as i64);
                            let pv = world(a as i64 + ov[0], b as i64 + ov[1], c as i64 + ov[2]);
                            let gu = grad(ua, ub, uc);
                            let gv = grad(a + ov[0] as usize, b + ov[1] as usize, c + ov[2] as usize);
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
    let mut mesh = TriMesh::new(positions, triangles);
    // Gradient normals; where the gradient vanishes, the area-weighted mesh normal.
    let fallback = mesh.compute_normals();
    for (nv, fb) in normals.iter_mut().zip(&fallback) {
        let l = (nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]).sqrt();
        *nv = if l > 1e-12 { [nv[0] / l, nv[1] / l, nv[2] / l] } else { *fb };
    }
    mesh.normals = Some(normals);
    if p.largest_component_only {
        mesh = largest_component(&mesh);
    }
    if p.smoothing_iterations > 0 {
        taubin_smooth_in_place(&mut mesh, &p.taubin())?;
    }
    Ok(mesh)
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
