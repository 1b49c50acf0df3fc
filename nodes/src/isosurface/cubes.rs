//! Marching cubes (Lorensen & Cline 1987) with a case table generated from one rule per cube
//! face, in parallel over slabs of z-layers.
//!
//! The classic 256-case table resolves an ambiguous face (diagonal corners inside) differently
//! in a case and its complement, so neighbouring cubes can disagree and leave holes. Here the
//! table is built, not typed: on every face the contour segments cut off the *inside* corners
//! (the rule depends only on that face's four signs, so both cubes sharing it agree), the
//! segments are chained into loops around the cube and each loop is fanned into triangles.
//! The result is watertight on closed objects and edge-manifold, with the triangle counts of
//! marching cubes (a loop of n cut edges gives n − 2 triangles). Interior ambiguities (the
//! tunnel cases of the 33-case variant) take the separated reading.

use super::grid::{corner_offset, finish, region, Region, Sample};
use super::IsoParams;
use crate::error::Result;
use crate::{TriMesh, Volume, VoxelData};
use rayon::prelude::*;
use std::sync::OnceLock;

/// Edge `e` joins cube corners `EDGES[e]` (corner q at `(q & 1, q >> 1 & 1, q >> 2 & 1)`); edges
/// 0–3 run along x, 4–7 along y, 8–11 along z.
pub(super) const EDGES: [[u8; 2]; 12] =
    [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]];
/// The six faces, corners in cyclic order.
const FACES: [[u8; 4]; 6] = [[0, 2, 6, 4], [1, 3, 7, 5], [0, 1, 5, 4], [2, 3, 7, 6], [0, 1, 3, 2], [4, 5, 7, 6]];

/// Triangles (as cube edges, counter-clockwise seen from outside) per inside-corner mask.
pub(super) type CaseTable = Vec<Vec<[u8; 3]>>;

fn case_table() -> &'static CaseTable {
    static TABLE: OnceLock<CaseTable> = OnceLock::new();
    TABLE.get_or_init(|| (0..=255u8).map(triangulate_case).collect())
}

/// The generated case table (for the unit tests).
#[cfg(test)]
pub(super) fn case_table_for_tests() -> &'static CaseTable {
    case_table()
}

fn edge_between(a: u8, b: u8) -> usize {
    let (lo, hi) = (a.min(b), a.max(b));
    EDGES.iter().position(|e| e[0] == lo && e[1] == hi).expect("face corners are cube edges")
}

/// Doubled position of a cube corner (integers, so that edge midpoints stay exact).
fn corner2(q: u8) -> [i64; 3] {
    corner_offset(q).map(|x| 2 * x)
}

fn triangulate_case(case: u8) -> Vec<[u8; 3]> {
    let inside = |q: u8| case >> q & 1 == 1;
    // Each cut edge's two neighbours along the contour: one per face holding it.
    let mut links: [Vec<usize>; 12] = Default::default();
    for f in FACES {
        let side = |i: usize| edge_between(f[i % 4], f[(i + 1) % 4]);
        let cut: Vec<usize> = (0..4).filter(|&i| inside(f[i]) != inside(f[(i + 1) % 4])).collect();
        let mut link = |a: usize, b: usize| {
            links[a].push(b);
            links[b].push(a);
        };
        match cut.len() {
            2 => link(side(cut[0]), side(cut[1])),
            // Ambiguous face: each segment cuts off one inside corner (the two sides at it).
            4 => (0..4).filter(|&k| inside(f[k])).for_each(|k| link(side(k + 3), side(k))),
            _ => {}
        }
    }
    let mut seen = [false; 12];
    let mut triangles = vec![];
    for start in 0..12 {
        if seen[start] || links[start].is_empty() {
            continue;
        }
        let mut lp = vec![start];
        seen[start] = true;
        let (mut prev, mut cur) = (start, links[start][0]);
        while cur != start {
            lp.push(cur);
            seen[cur] = true;
            let step = if links[cur][0] != prev { links[cur][0] } else { links[cur][1] };
            prev = cur;
            cur = step;
        }
        // Orientation: the loop's Newell normal must point from its inside corners outwards.
        let mid = |e: usize| {
            let (a, b) = (corner2(EDGES[e][0]), corner2(EDGES[e][1]));
            [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
        };
        let mut normal = [0i64; 3];
        let mut outward = [0i64; 3];
        for (i, &e) in lp.iter().enumerate() {
            let (p, q) = (mid(e), mid(lp[(i + 1) % lp.len()]));
            normal[0] += p[1] * q[2] - p[2] * q[1];
            normal[1] += p[2] * q[0] - p[0] * q[2];
            normal[2] += p[0] * q[1] - p[1] * q[0];
            let [u, v] = EDGES[e];
            let (inn, out) = if inside(u) { (corner2(u), corner2(v)) } else { (corner2(v), corner2(u)) };
            (0..3).for_each(|k| outward[k] += out[k] - inn[k]);
        }
        let s: i64 = (0..3).map(|k| normal[k] * outward[k]).sum();
        debug_assert!(s != 0, "case {case}: a contour loop with no orientation");
        if s < 0 {
            lp.reverse();
        }
        for i in 1..lp.len() - 1 {
            triangles.push([lp[0] as u8, lp[i] as u8, lp[i + 1] as u8]);
        }
    }
    triangles
}

/// One slab's output, vertices numbered locally.
struct Slab {
    positions: Vec<[f64; 3]>,
    normals: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
    /// Vertex ids on the slab's bottom lattice layer (x, y, z slot per point).
    bottom: Vec<u32>,
    /// Vertex ids on its top lattice layer.
    top: Vec<u32>,
}

const NONE: u32 = u32::MAX;

/// Extracts the iso-surface by marching cubes (see the module docs); same contract as
/// [`isosurface`](super::isosurface).
pub(super) fn marching_cubes(vol: &Volume, p: &IsoParams) -> Result<TriMesh> {
    let r = region(vol, p)?;
    let iso = p.iso_value_hu;
    match &vol.data {
        VoxelData::I16(d) => {
            // Integer samples: v ≥ iso exactly when v ≥ ⌈iso⌉ (a comparison that vectorises).
            let t = iso.ceil();
            let mask = if t > f64::from(i16::MAX) {
                r.inside_mask(d, |_| false)
            } else {
                let t = t.max(f64::from(i16::MIN)) as i16;
                r.inside_mask(d, move |v| v >= t)
            };
            march(vol, d, &r, &mask, p)
        }
        VoxelData::F32(d) => {
            let mask = r.inside_mask(d, move |v| f64::from(v) >= iso);
            march(vol, d, &r, &mask, p)
        }
    }
}

fn march<T: Sample>(vol: &Volume, data: &[T], r: &Region, mask: &[u8], p: &IsoParams) -> Result<TriMesh> {
    let layers = r.n[2] - 1;
    let n_slabs = rayon::current_num_threads().clamp(1, layers);
    let bounds: Vec<(usize, usize)> =
        (0..n_slabs).map(|s| (s * layers / n_slabs, (s + 1) * layers / n_slabs)).collect();
    let job = Job { vol, data, r, mask, iso: p.iso_value_hu };
    let slabs: Vec<Slab> = bounds.par_iter().map(|&(c0, c1)| job.slab(c0, c1)).collect();
    // Weld: a slab's bottom-layer vertices are the slab below's top-layer ones. The vertices
    // come out in the order a single pass would make them, whatever the number of slabs.
    let total: usize = slabs.iter().map(|s| s.positions.len()).sum();
    let n_tris: usize = slabs.iter().map(|s| s.triangles.len()).sum();
    let mut slabs = slabs.into_iter();
    // The first slab's numbering is the global one.
    let first = slabs.next().expect("at least one slab");
    let (mut positions, mut normals, mut triangles) = (first.positions, first.normals, first.triangles);
    positions.reserve(total - positions.len());
    normals.reserve(total - normals.len());
    triangles.reserve(n_tris - triangles.len());
    let mut below_top: Vec<u32> = first.top;
    for s in slabs {
        let mut global = vec![NONE; s.positions.len()];
        for (k, &local) in s.bottom.iter().enumerate() {
            if local != NONE && k % 3 != 2 && below_top[k] != NONE {
                global[local as usize] = below_top[k];
            }
        }
        for (local, id) in global.iter_mut().enumerate() {
            if *id == NONE {
                *id = positions.len() as u32;
                positions.push(s.positions[local]);
                normals.push(s.normals[local]);
            }
        }
        triangles.extend(s.triangles.iter().map(|t| t.map(|v| global[v as usize])));
        below_top = s.top.iter().map(|&l| if l == NONE { NONE } else { global[l as usize] }).collect();
    }
    finish(positions, normals, triangles, p)
}

/// What every slab reads.
struct Job<'a, T> {
    vol: &'a Volume,
    data: &'a [T],
    r: &'a Region,
    mask: &'a [u8],
    iso: f64,
}

impl<T: Sample> Job<'_, T> {
    /// Marches the cubes of z-layers `c0..c1`.
    fn slab(&self, c0: usize, c1: usize) -> Slab {
        let table = case_table();
        let [n0, n1, _] = self.r.n;
        let (dy, dz) = (n0, n0 * n1);
        let m = self.mask;
        let mut out = Slab { positions: vec![], normals: vec![], triangles: vec![], bottom: vec![], top: vec![] };
        // Vertex id per (lattice point, axis) on the cube layer's lower and upper lattice layers.
        let mut lower = vec![NONE; n0 * n1 * 3];
        let mut upper = vec![NONE; n0 * n1 * 3];
        let mut grads = GradCache::new(n0 * n1);
        // Inside bits of the four x-parallel lattice lines through a row of cubes, per x.
        let mut col = vec![0u8; n0];
        for c in c0..c1 {
            for b in 0..n1 - 1 {
                let base = self.r.idx(0, b, c);
                let row = |o: usize| &m[base + o..base + o + n0];
                let (r0, r1, r2, r3) = (row(0), row(dy), row(dz), row(dy + dz));
                for ((((bits, &m0), &m1), &m2), &m3) in col.iter_mut().zip(r0).zip(r1).zip(r2).zip(r3) {
                    *bits = m0 | m1 << 1 | m2 << 2 | m3 << 3;
                }
                for a in 0..n0 - 1 {
                    let (l, r) = (col[a], col[a + 1]);
                    if l == r && (l == 0 || l == 15) {
                        continue;
                    }
                    // Corner q = x | 2y | 4z: the column's bit (y + 2z) at x = 0 or 1.
                    let spread = |m: u8| (m & 1) | (m & 2) << 1 | (m & 4) << 2 | (m & 8) << 3;
                    let case = spread(l) | spread(r) << 1;
                    let mut ids = [NONE; 12];
                    for tri in &table[case as usize] {
                        let mut t = [0u32; 3];
                        for (slot, &e) in tri.iter().enumerate() {
                            if ids[e as usize] == NONE {
                                ids[e as usize] =
                                    self.edge_vertex([a, b, c], e, &mut lower, &mut upper, &mut grads, &mut out);
                            }
                            t[slot] = ids[e as usize];
                        }
                        out.triangles.push(t);
                    }
                }
            }
            // The first slab's bottom layer is nobody's top: no copy needed.
            if c == c0 && c0 > 0 {
                out.bottom = lower.clone();
            }
            if c + 1 == c1 {
                out.top = upper.clone();
            } else {
                std::mem::swap(&mut lower, &mut upper);
                upper.fill(NONE);
            }
        }
        out
    }

    /// The vertex on cube edge `e` of the cube at `cube`, made on first use.
    #[allow(clippy::too_many_arguments)]
    fn edge_vertex(
        &self,
        cube: [usize; 3],
        e: u8,
        lower: &mut [u32],
        upper: &mut [u32],
        grads: &mut GradCache,
        out: &mut Slab,
    ) -> u32 {
        let [u, _] = EDGES[e as usize];
        let axis = (e / 4) as usize;
        let o = corner_offset(u).map(|x| x as usize);
        let pu = [cube[0] + o[0], cube[1] + o[1], cube[2] + o[2]];
        let key = (pu[0] + self.r.n[0] * pu[1]) * 3 + axis;
        let ids = if o[2] == 0 { lower } else { upper };
        if ids[key] != NONE {
            return ids[key];
        }
        let mut pv = pu;
        pv[axis] += 1;
        let (fu, fv) = (self.r.value(self.data, pu), self.r.value(self.data, pv));
        let t = (self.iso - fu) / (fv - fu);
        let h = self.vol.spacing_mm;
        let mut pos = self.r.world(self.vol, pu[0], pu[1], pu[2]);
        pos[axis] += t * h[axis];
        let n0 = self.r.n[0];
        let mut grad = |q: [usize; 3]| grads.get(q[0] + n0 * q[1], q[2], || self.r.grad(self.data, h, q));
        let (gu, gv) = (grad(pu), grad(pv));
        out.positions.push(pos);
        out.normals.push([0, 1, 2].map(|k| -(gu[k] + t * (gv[k] - gu[k]))));
        ids[key] = (out.positions.len() - 1) as u32;
        ids[key]
    }
}

/// Gradients of the lattice points of the two lattice layers a cube layer touches, each
/// computed once (a point serves up to six cut edges).
struct GradCache {
    value: [Vec<[f64; 3]>; 2],
    /// Layer + 1 whose gradient the slot holds (0: none).
    layer: [Vec<u32>; 2],
}

impl GradCache {
    fn new(per_layer: usize) -> Self {
        Self {
            value: [vec![[0.0; 3]; per_layer], vec![[0.0; 3]; per_layer]],
            layer: [vec![0; per_layer], vec![0; per_layer]],
        }
    }

    #[inline]
    fn get(&mut self, i: usize, layer: usize, compute: impl FnOnce() -> [f64; 3]) -> [f64; 3] {
        let slot = layer % 2;
        let tag = layer as u32 + 1;
        if self.layer[slot][i] != tag {
            self.value[slot][i] = compute();
            self.layer[slot][i] = tag;
        }
        self.value[slot][i]
    }
}
