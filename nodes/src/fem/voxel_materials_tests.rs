//! Scan conversion against analytic answers: constant blocks, a plane between two materials,
//! voxel counts against volume within the surface-layer bound, conforming meshes with collapsed
//! prisms counted once, rigid voxels skipped, mismatched grids refused.
//!
//! **Surface-layer bound.** For a convex region R (volume V, surface area A, total edge length L)
//! and voxel cells of volume v and diagonal t, the number N of centres in R differs from V/v only
//! through cells that meet ∂R, each by at most one. Those cells are disjoint and lie within t of
//! ∂R, whose t-neighbourhood has volume ≤ 2At + (π/2)Lt² + (4π/3)t³ (Steiner's formula outside,
//! V − At inside), so |N − V/v| ≤ B = that volume / v.

use super::*;
use crate::fem::layered_prisms::{layered_prisms_with_counts, LayeredPrismParams};
use crate::fem::p6::PrismValues;
use crate::fem::quadrature::PrismRule;
use crate::VoxelData;
use std::f64::consts::PI;

pub(super) fn grid(dims: [usize; 3], spacing_mm: [f64; 3], origin_mm: [f64; 3], f: impl Fn([f64; 3]) -> f32) -> Volume {
    let mut v = Volume { dims, spacing_mm, origin_mm, data: VoxelData::F32(vec![]) };
    let mut d = Vec::with_capacity(v.n_voxels());
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                d.push(f(v.world_mm([i as f64, j as f64, k as f64])));
            }
        }
    }
    v.data = VoxelData::F32(d);
    v
}

fn mesh_of(prisms: &[[[f64; 3]; 6]]) -> PrismMesh {
    let mut m = PrismMesh::default();
    for x in prisms {
        // Repeated positions share one node: the mesh's collapsed edges.
        let mut ids = [0u32; 6];
        for (i, p) in x.iter().enumerate() {
            ids[i] = match (0..i).find(|&j| x[j] == *p) {
                Some(j) => ids[j],
                None => {
                    m.nodes.push(*p);
                    m.nodes.len() as u32 - 1
                }
            };
        }
        m.prisms.push(ids);
    }
    m.youngs_modulus_pa = vec![3000.0; prisms.len()];
    m.poisson_ratio = vec![0.45; prisms.len()];
    m
}

/// Volume and centroid of the P6 map (the rule is exact for both: det J is of degree 1 in the
/// triangle, 2 in ζ).
pub(super) fn volume_centroid(x: &[[f64; 3]; 6]) -> (f64, [f64; 3]) {
    let pv = PrismValues::new(x, &PrismRule::new(2, 2).unwrap()).unwrap();
    let mut c = [0.0; 3];
    for (n, w) in pv.values.iter().zip(&pv.jxw) {
        for a in 0..6 {
            for d in 0..3 {
                c[d] += w * n[a] * x[a][d];
            }
        }
    }
    let v = pv.volume();
    (v, c.map(|s| s / v))
}

fn tri_area(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    0.5 * norm(cross(sub(b, a), sub(c, a)))
}

/// Surface area and edge length of a prism with planar faces (collapsed edges give 0).
fn area_edges(x: &[[f64; 3]; 6]) -> (f64, f64) {
    let mut a = tri_area(x[0], x[1], x[2]) + tri_area(x[3], x[4], x[5]);
    let mut l = 0.0;
    for i in 0..3 {
        let j = (i + 1) % 3;
        a += tri_area(x[i], x[j], x[j + 3]) + tri_area(x[i], x[j + 3], x[i + 3]);
        l += norm(sub(x[j], x[i])) + norm(sub(x[j + 3], x[i + 3])) + norm(sub(x[i + 3], x[i]));
    }
    (a, l)
}

/// Centres of `g` inside a convex prism with planar faces, by its face planes: an inside test
/// independent of the P6 inversion. A centre on a face plane (within 1e-9 mm) counts iff the tie
/// direction points inwards, the module's rule in world terms.
fn halfspace_count(x: &[[f64; 3]; 6], g: &Volume) -> usize {
    let faces: [&[usize]; 5] = [&[0, 1, 2], &[3, 4, 5], &[0, 1, 4, 3], &[1, 2, 5, 4], &[2, 0, 3, 5]];
    let inner = volume_centroid(x).1;
    let mut planes = vec![];
    for f in faces {
        let mut pts: Vec<[f64; 3]> = vec![];
        for &i in f {
            if !pts.contains(&x[i]) {
                pts.push(x[i]);
            }
        }
        if pts.len() >= 3 {
            let n = cross(sub(pts[1], pts[0]), sub(pts[2], pts[0]));
            let s = dot(n, sub(inner, pts[0])).signum() / norm(n);
            planes.push((pts[0], n.map(|v| v * s)));
        }
    }
    (0..g.n_voxels())
        .filter(|&i| {
            let p = g.world_mm([
                (i % g.dims[0]) as f64,
                ((i / g.dims[0]) % g.dims[1]) as f64,
                (i / (g.dims[0] * g.dims[1])) as f64,
            ]);
            planes.iter().all(|(q, n)| {
                let d = dot(*n, sub(p, *q));
                d > 1e-9 || (d >= -1e-9 && dot(*n, TIE_DIRECTION) > 0.0)
            })
        })
        .count()
}

/// The surface-layer bound B of the module doc.
fn layer_bound(area: f64, edges: f64, h: [f64; 3]) -> f64 {
    let t = norm(h);
    (2.0 * area * t + 0.5 * PI * edges * t * t + 4.0 / 3.0 * PI * t.powi(3)) / (h[0] * h[1] * h[2])
}

/// A skewed frustum about `size` × 7 mm wide and 8 mm high (top = scaled `s`, shifted bottom:
/// planar trapezoid sides, convex).
fn frustum(o: [f64; 3], s: f64, size: f64) -> [[f64; 3]; 6] {
    let b = [[0.0, 0.0, 0.0], [7.3, 1.1, 0.4], [1.9, 6.2, -0.5]];
    let shift = [1.3, -0.8, 8.1];
    let mut x = [[0.0; 3]; 6];
    for i in 0..3 {
        x[i] = std::array::from_fn(|d| o[d] + size * b[i][d]);
        x[i + 3] = std::array::from_fn(|d| o[d] + size * (s * b[i][d] + shift[d]));
    }
    x
}

/// Collapses vertical edges `c` (top node = bottom node): a pyramid (one) or a tetrahedron (two).
/// Faces stay planar: the top triangle is a scaled copy about the collapsed node, lifted.
fn collapsed(o: [f64; 3], c: &[usize], size: f64) -> [[f64; 3]; 6] {
    let mut x = frustum(o, 1.0, size);
    let apex = x[c[0]];
    for i in (0..3).filter(|i| !c.contains(i)) {
        x[i + 3] = std::array::from_fn(|d| apex[d] + 0.8 * (x[i][d] - apex[d]));
        x[i + 3][2] += 7.0 * size;
    }
    for &i in c {
        x[i + 3] = x[i];
    }
    x
}

#[test]
fn a_prism_inside_a_constant_block_gets_exactly_that_value() {
    let inside = |p: [f64; 3]| p.iter().all(|v| v.abs() < 12.0);
    let (h, o) = ([0.7, 0.9, 1.1], [-15.3, -14.9, -15.2]);
    let e = grid([45, 35, 28], h, o, |p| if inside(p) { 1234.5 } else { 7.0 });
    let nu = grid([45, 35, 28], h, o, |p| if inside(p) { 0.375 } else { 0.1 });
    let o = [-5.0, -4.0, -6.0];
    let mut m = mesh_of(&[frustum(o, 0.7, 1.0), collapsed(o, &[1], 1.0), collapsed(o, &[0, 2], 1.0)]);
    let s = scan_convert_materials(&mut m, &e, &nu).unwrap();
    assert_eq!((s.prisms_by_voxels, s.voxels_soft), (3, s.voxels_inside), "{s:?}");
    assert!(m.youngs_modulus_pa.iter().all(|&v| v == 1234.5), "{:?}", m.youngs_modulus_pa);
    assert!(m.poisson_ratio.iter().all(|&v| v == 0.375), "{:?}", m.poisson_ratio);
}

/// Volume, boundary area and edge length of a right prism over a convex polygon in the plane.
fn extruded(poly: &[[f64; 2]], height: f64) -> (f64, f64, f64) {
    let n = poly.len();
    let (mut area, mut perim) = (0.0, 0.0);
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        area += 0.5 * (a[0] * b[1] - a[1] * b[0]);
        perim += (b[0] - a[0]).hypot(b[1] - a[1]);
    }
    (area * height, 2.0 * area + perim * height, 2.0 * perim + n as f64 * height)
}

#[test]
fn a_plane_between_two_materials_gives_the_volume_weighted_mean() {
    // Right triangle (0,0), (L,0), (0,L) × [0, H] in a frame turned by θ about z; the material
    // plane is x' = c in that frame, so the volume fraction behind it is 1 − ((L − c)/L)².
    let (l, height, c, theta) = (48.0, 30.0, 17.3_f64, 0.37_f64);
    let (ct, st) = (theta.cos(), theta.sin());
    let o = [3.1, -2.7, 1.9];
    let world = |p: [f64; 3]| [o[0] + ct * p[0] - st * p[1], o[1] + st * p[0] + ct * p[1], o[2] + p[2]];
    let local = |p: [f64; 3]| [ct * (p[0] - o[0]) + st * (p[1] - o[1]), -st * (p[0] - o[0]) + ct * (p[1] - o[1])];
    let corners = [[0.0, 0.0], [l, 0.0], [0.0, l]];
    let x: [[f64; 3]; 6] =
        std::array::from_fn(|i| world([corners[i % 3][0], corners[i % 3][1], height * (i / 3) as f64]));
    let (e1, e2, nu1, nu2) = (1000.0, 4000.0, 0.25, 0.5);
    let (h, go) = ([0.4, 0.45, 0.5], [-15.17, -3.31, 1.23]);
    let dims = [160, 150, 64];
    let e = grid(dims, h, go, |p| if local(p)[0] < c { e1 as f32 } else { e2 as f32 });
    let nu = grid(dims, h, go, |p| if local(p)[0] < c { nu1 as f32 } else { nu2 as f32 });
    let mut m = mesh_of(&[x]);
    let s = scan_convert_materials(&mut m, &e, &nu).unwrap();

    // Independent discrete answer: the centres inside this right prism, by half-plane tests.
    let (mut n1, mut n2) = (0usize, 0usize);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let p = e.world_mm([i as f64, j as f64, k as f64]);
                let q = local(p);
                if p[2] > o[2] && p[2] < o[2] + height && q[0] > 0.0 && q[1] > 0.0 && q[0] + q[1] < l {
                    *(if q[0] < c { &mut n1 } else { &mut n2 }) += 1;
                }
            }
        }
    }
    let n = (n1 + n2) as f64;
    assert_eq!(s.voxels_soft, n1 + n2);
    assert!((m.youngs_modulus_pa[0] - (n1 as f64 * e1 + n2 as f64 * e2) / n).abs() < 1e-9 * e2);

    // Analytic answer within the surface-layer bound.
    let f1 = 1.0 - ((l - c) / l).powi(2);
    let (v1, a1, l1) = extruded(&[[0.0, 0.0], [c, 0.0], [c, l - c], [0.0, l]], height);
    let (v2, a2, l2) = extruded(&[[c, 0.0], [l, 0.0], [c, l - c]], height);
    assert!((v1 / (v1 + v2) - f1).abs() < 1e-12);
    // n_k = V_k/v + ε_k with |ε_k| ≤ B_k, so |n_1/N − V_1/V| = |ε_1 V_2 − ε_2 V_1| / (N V).
    let (b1, b2) = (layer_bound(a1, l1, h), layer_bound(a2, l2, h));
    let df = (b1 * v2 + b2 * v1) / (n * (v1 + v2));
    let (ee, enu) = (f1 * e1 + (1.0 - f1) * e2, f1 * nu1 + (1.0 - f1) * nu2);
    let (err_e, err_nu) = ((m.youngs_modulus_pa[0] - ee).abs(), (m.poisson_ratio[0] - enu).abs());
    eprintln!(
        "{n} voxels; E {:.3} vs {ee:.3} Pa (error {err_e:.3}, bound {:.1}); ν error {err_nu:.2e}",
        m.youngs_modulus_pa[0],
        df * (e2 - e1)
    );
    assert!(df < 0.5, "{s:?}, {df}");
    assert!(err_e <= df * (e2 - e1) && err_nu <= df * (nu2 - nu1) + 1e-7);
}

#[test]
fn voxel_counts_match_volume_within_the_surface_layer() {
    // The bound is ≈ 2·diag·area/volume of the count: fine voxels keep it meaningful.
    let h = [0.17, 0.19, 0.18];
    let g = grid([160, 140, 156], h, [-1.11, -3.07, -1.53], |_| 1.0);
    let o = [0.2, 0.1, 0.3];
    for (name, x) in [
        ("frustum", frustum(o, 0.75, 3.0)),
        ("pyramid", collapsed(o, &[2], 3.0)),
        ("tetrahedron", collapsed(o, &[0, 1], 3.0)),
        ("tetrahedron", collapsed(o, &[1, 2], 3.0)),
    ] {
        let n = voxels_in_prism(&x, &g).len();
        assert_eq!(n, halfspace_count(&x, &g), "{name}: the face planes disagree");
        let n = n as f64;
        let (vol, _) = volume_centroid(&x);
        let (a, l) = area_edges(&x);
        let (expect, bound) = (vol / (h[0] * h[1] * h[2]), layer_bound(a, l, h));
        eprintln!("{name}: {n} voxels, V/v = {expect:.1}, bound ±{bound:.1}");
        assert!((n - expect).abs() <= bound && bound < 0.6 * expect, "{name}: {n} vs {expect} ± {bound}");
    }
}

/// Surfaces over a `n × n` grid of `size` mm: skull `z = skull(x, y)`, skin displaced by `skin`.
fn block_mesh(
    n: usize,
    size: f64,
    skull: impl Fn(f64, f64) -> [f64; 3],
    skin: impl Fn(f64, f64) -> [f64; 3],
) -> PrismMesh {
    let (mut top, mut bottom, mut tris) = (vec![], vec![], vec![]);
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (size * i as f64 / n as f64, size * j as f64 / n as f64);
            bottom.push(skull(x, y));
            top.push(skin(x, y));
        }
    }
    let id = |i: usize, j: usize| (i + (n + 1) * j) as u32;
    for j in 0..n {
        for i in 0..n {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    // 1 + ⌊(i + j)/2⌋ layers (1..=n + 1): pyramids and tetrahedra along the transitions.
    let counts = (0..(n + 1) * (n + 1)).map(|v| 1 + ((v % (n + 1) + v / (n + 1)) / 2) as u32).collect();
    let p = LayeredPrismParams { min_thickness_mm: 0.0, ..Default::default() };
    let lp = layered_prisms_with_counts(&top, &bottom, &tris, counts, &p).unwrap();
    assert!(lp.n_pyramids > 0 && lp.n_tetrahedra > 0);
    lp.mesh
}

/// How many prisms claim each voxel centre of `g`.
fn claims_per_voxel(m: &PrismMesh, g: &Volume) -> Vec<u32> {
    let mut count = vec![0u32; g.n_voxels()];
    for pr in &m.prisms {
        for i in voxels_in_prism(&pr.map(|n| m.nodes[n as usize]), g) {
            count[i] += 1;
        }
    }
    count
}

#[test]
fn a_conforming_mesh_with_collapsed_prisms_claims_each_voxel_centre_once() {
    // Flat box [0, 4]² × [0, 2] mm, nodes on integers and layer heights 2/k, a 0.25 mm grid from 0:
    // many centres lie exactly on faces, edges and nodes, where only the tie rule decides.
    let m = block_mesh(4, 4.0, |x, y| [x, y, 0.0], |x, y| [x, y, 2.0]);
    let g = grid([21, 21, 13], [0.25; 3], [-0.5, -0.5, -0.5], |_| 1.0);
    let count = claims_per_voxel(&m, &g);
    let (mut interior, mut twice) = (0, 0);
    for k in 0..13 {
        for j in 0..21 {
            for i in 0..21 {
                let p = g.world_mm([i as f64, j as f64, k as f64]);
                let c = count[g.index(i, j, k)];
                let strictly_inside = p[0] > 0.0 && p[0] < 4.0 && p[1] > 0.0 && p[1] < 4.0 && p[2] > 0.0 && p[2] < 2.0;
                let outside = p[0] < 0.0 || p[0] > 4.0 || p[1] < 0.0 || p[1] > 4.0 || p[2] < 0.0 || p[2] > 2.0;
                twice += (c > 1) as usize;
                if strictly_inside {
                    assert_eq!(c, 1, "centre {p:?} claimed {c} times");
                    interior += 1;
                } else if outside {
                    assert_eq!(c, 0, "centre {p:?} outside the mesh claimed");
                }
            }
        }
    }
    assert_eq!((interior, twice), (15 * 15 * 7, 0));

    // Curved skull, skin sheared and waved (non-planar shared faces), an unaligned grid: no centre
    // is claimed twice, and the total is the mesh volume within the surface-layer bound.
    let m = block_mesh(
        5,
        10.0,
        |x, y| [x, y, 0.5 * (0.3 * x).sin() * y / 10.0],
        |x, y| [x + 0.3 * y, y - 0.2 * x, 6.0 + (0.2 * y).cos() * x / 10.0],
    );
    let h = [0.19, 0.21, 0.2];
    let g = grid([80, 68, 42], h, [-1.03, -3.01, -0.52], |_| 1.0);
    let count = claims_per_voxel(&m, &g);
    let total: u32 = count.iter().sum();
    let max = count.iter().copied().max().unwrap();
    let vol: f64 = m.prisms.iter().map(|pr| volume_centroid(&pr.map(|n| m.nodes[n as usize])).0).sum();
    // The union is close to a convex block: its bounding faces' area and edges enter the bound.
    let corners = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
    let (mut area, mut edges) = (0.0, 0.0);
    for i in 0..4 {
        let (a, b) = (corners[i], corners[(i + 1) % 4]);
        let q = [a, b].map(|c| [[c[0], c[1], -0.5], [c[0] + 0.3 * c[1], c[1] - 0.2 * c[0], 7.0]]);
        area += tri_area(q[0][0], q[1][0], q[1][1]) + tri_area(q[0][0], q[1][1], q[0][1]);
        edges += norm(sub(q[1][0], q[0][0])) + norm(sub(q[1][1], q[0][1])) + norm(sub(q[0][1], q[0][0]));
    }
    area += 2.0 * 100.0 * 1.1;
    let (expect, bound) = (vol / (h[0] * h[1] * h[2]), layer_bound(area, edges, h));
    eprintln!("curved mesh: {total} claims, V/v = {expect:.1} ± {bound:.1}, max claims per centre {max}");
    assert_eq!(max, 1);
    assert!((total as f64 - expect).abs() <= bound, "{total} vs {expect} ± {bound}");
}

#[test]
fn rigid_and_invalid_voxels_are_skipped_and_small_prisms_fall_back_to_samples() {
    let (dims, h, o) = ([40, 40, 30], [1.0; 3], [-20.0, -20.0, -15.0]);
    // x < 0: rigid (E = 0); 0 ≤ x < 0.5: NaN; else soft E = 500, ν = 0.7 (clamped to 0.5).
    let e = grid(dims, h, o, |p| {
        if p[0] < 0.0 {
            0.0
        } else if p[0] < 0.5 {
            f32::NAN
        } else {
            500.0
        }
    });
    let nu = grid(dims, h, o, |p| if p[0] < 0.0 { 0.0 } else { 0.7 });
    let straddles = frustum([-4.0, -3.0, -5.0], 0.8, 1.0);
    let rigid = frustum([-16.0, -3.0, -5.0], 0.8, 1.0);
    // Smaller than a voxel and between centres: no centre inside.
    let tiny: [[f64; 3]; 6] = std::array::from_fn(|i| {
        let b = [[5.2, 5.2, 5.2], [5.6, 5.2, 5.2], [5.2, 5.6, 5.2]][i % 3];
        [b[0], b[1], b[2] + 0.4 * (i / 3) as f64]
    });
    let mut m = mesh_of(&[straddles, rigid, tiny]);
    let s = scan_convert_materials(&mut m, &e, &nu).unwrap();
    let straddle_voxels = voxels_in_prism(&straddles, &e);
    let soft = straddle_voxels.iter().filter(|&&i| e.data.get_f64(i) > 0.0).count();
    assert!(soft > 0 && soft < straddle_voxels.len());
    assert_eq!((s.prisms_by_voxels, s.prisms_by_samples, s.prisms_unchanged, s.voxels_soft), (1, 1, 1, soft), "{s:?}");
    assert_eq!((m.youngs_modulus_pa[0], m.poisson_ratio[0]), (500.0, 0.5));
    assert_eq!((m.youngs_modulus_pa[1], m.poisson_ratio[1]), (3000.0, 0.45));
    assert_eq!((m.youngs_modulus_pa[2], m.poisson_ratio[2]), (500.0, 0.5));
    assert_eq!(average_materials(&mut m, &e, &nu).unwrap(), 2);
}

#[test]
fn mismatched_grids_and_bad_meshes_are_refused() {
    let g = grid([10, 10, 10], [1.0; 3], [0.0; 3], |_| 100.0);
    let mut m = mesh_of(&[frustum([1.0; 3], 0.5, 0.5)]);
    for other in [
        Volume { dims: [10, 10, 9], data: VoxelData::F32(vec![0.4; 900]), ..g.clone() },
        Volume { spacing_mm: [1.0, 1.0, 1.1], ..g.clone() },
        Volume { origin_mm: [0.0, 0.5, 0.0], ..g.clone() },
        Volume { data: VoxelData::F32(vec![0.4; 999]), ..g.clone() },
    ] {
        let err = scan_convert_materials(&mut m, &g, &other).unwrap_err().to_string();
        assert!(err.contains("grid") || err.contains("samples"), "{err}");
    }
    m.prisms[0][5] = 99;
    assert!(average_materials(&mut m, &g, &g).is_err());
}
