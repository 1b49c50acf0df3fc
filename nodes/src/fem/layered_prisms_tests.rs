//! Tests of the layered prism mesher: counts, smoothing, conformity, volume, Lamé, patch test.

use std::collections::{BTreeMap, VecDeque};

use super::*;
use crate::fem::elasticity::{
    displacement_element_matrix, prescribe_nodes, solve_elasticity, ElasticityParams, Formulation, Moduli,
    PrescribedComponent,
};
use crate::fem::scan_prisms::average_materials;
use crate::fem::shell::bottom_and_top_nodes;
use crate::{Volume, VoxelData};

type Surfaces = (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<[u32; 3]>);

/// Skin and skull on cylinders about z: vertex `j + n_phi·l` at angle `span·j/n_phi` (closed
/// circle) or `span·j/(n_phi − 1)` (open arc), height `height·l/n_z`. Triangles CCW from outside.
fn cylinders(
    n_phi: usize,
    n_z: usize,
    height: f64,
    closed: bool,
    r_skull: impl Fn(f64, f64) -> f64,
    r_skin: impl Fn(f64, f64) -> f64,
) -> Surfaces {
    let span = if closed { 2.0 * std::f64::consts::PI } else { 2.0 };
    let (mut skin, mut skull) = (vec![], vec![]);
    for l in 0..=n_z {
        for j in 0..n_phi {
            let phi = span * j as f64 / if closed { n_phi } else { n_phi - 1 } as f64;
            let z = height * l as f64 / n_z as f64;
            let at = |r: f64| [r * phi.cos(), r * phi.sin(), z];
            skull.push(at(r_skull(phi, z)));
            skin.push(at(r_skin(phi, z)));
        }
    }
    let id = |j: usize, l: usize| (j % n_phi + n_phi * l) as u32;
    let mut tris = vec![];
    for l in 0..n_z {
        for j in 0..if closed { n_phi } else { n_phi - 1 } {
            tris.push([id(j, l), id(j + 1, l), id(j + 1, l + 1)]);
            tris.push([id(j, l), id(j + 1, l + 1), id(j, l + 1)]);
        }
    }
    (skin, skull, tris)
}

/// Skull on z ≈ 0, skin on z ≈ 1 over an `n × n` grid of the unit square, both perturbed.
fn block(n: usize) -> Surfaces {
    let (mut skin, mut skull) = (vec![], vec![]);
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f64 / n as f64, j as f64 / n as f64);
            skull.push([x, y, 0.05 * (3.0 * x).sin() * y]);
            skin.push([x + 0.03 * y, y - 0.02 * x, 1.0 + 0.1 * (2.0 * y).cos() * x]);
        }
    }
    let id = |i: usize, j: usize| (i + (n + 1) * j) as u32;
    let mut tris = vec![];
    for j in 0..n {
        for i in 0..n {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (skin, skull, tris)
}

fn uniform(n_layers: u32) -> LayeredPrismParams {
    LayeredPrismParams { n_layers, min_thickness_mm: 0.0, ..Default::default() }
}

fn volume(mesh: &PrismMesh) -> f64 {
    let rule = PrismRule::new(2, 2).unwrap();
    mesh.prisms.iter().map(|p| PrismValues::new(&p.map(|i| mesh.nodes[i as usize]), &rule).unwrap().volume()).sum()
}

#[test]
fn params_reject_out_of_range_values() {
    let p = LayeredPrismParams::default();
    assert!(p.validate().is_ok());
    for bad in [
        LayeredPrismParams { n_layers: 0, ..p.clone() },
        LayeredPrismParams { n_layers: 17, ..p.clone() },
        LayeredPrismParams { max_layers: 65, ..p.clone() },
        LayeredPrismParams { h_min_mm: 0.0, ..p.clone() },
        LayeredPrismParams { h_min_mm: 5.0, ..p.clone() },
        LayeredPrismParams { h_max_mm: 3.0, ..p.clone() },
        LayeredPrismParams { min_thickness_mm: -1.0, ..p.clone() },
        LayeredPrismParams { poisson_ratio: 0.6, ..p.clone() },
        LayeredPrismParams { youngs_modulus_pa: f64::NAN, ..p.clone() },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
    }
}

#[test]
fn adaptive_counts_follow_the_height_limits() {
    let p = LayeredPrismParams { mode: LayerMode::Adaptive, ..Default::default() };
    // h = 2 / 4 / 6 mm: d = 1 → [1, 1]; 10 → [2, 5], round 2.5 = 3; 30 → [5, 15], 7.5 → 8;
    // 11 → [2, 5], 2.75 → 3; 3 → [1, 1], 0.75 → 1.
    assert_eq!(layer_counts(&[1.0, 10.0, 30.0, 11.0, 3.0], &p).unwrap(), vec![1, 3, 8, 3, 1]);
    // h_target outside [h_min, h_max]-implied limits is clamped: d = 12 with target 1 → n_max = 6.
    let q = LayeredPrismParams { h_min_mm: 1.0, h_target_mm: 1.0, h_max_mm: 2.0, max_layers: 8, ..p.clone() };
    assert_eq!(layer_counts(&[12.0, 6.0], &q).unwrap(), vec![8, 6]);
    assert!(layer_counts(&[20.0], &q).is_err(), "needs 10 layers > max_layers 8");
    assert!(layer_counts(&[0.5], &p).is_err(), "thinner than min_thickness_mm");
    assert!(layer_counts(&[f64::NAN], &p).is_err());
    assert_eq!(layer_counts(&[0.5, 30.0], &uniform(3)).unwrap(), vec![3, 3]);
}

/// Independent reference: smoothing by raising is `n(v) = max_u (n₀(u) − dist(u, v))`.
fn raised_by_distance(counts: &[u32], triangles: &[[u32; 3]]) -> Vec<u32> {
    let n = counts.len();
    let mut adj = vec![vec![]; n];
    for t in triangles {
        for i in 0..3 {
            adj[t[i] as usize].push(t[(i + 1) % 3] as usize);
            adj[t[(i + 1) % 3] as usize].push(t[i] as usize);
        }
    }
    let mut out = counts.to_vec();
    for u in 0..n {
        let mut dist = vec![usize::MAX; n];
        dist[u] = 0;
        let mut q = VecDeque::from([u]);
        while let Some(a) = q.pop_front() {
            for &b in &adj[a] {
                if dist[b] == usize::MAX {
                    dist[b] = dist[a] + 1;
                    q.push_back(b);
                }
            }
        }
        for v in 0..n {
            if dist[v] != usize::MAX {
                out[v] = out[v].max(counts[u].saturating_sub(dist[v] as u32));
            }
        }
    }
    out
}

#[test]
fn smoothing_limits_neighbour_differences_to_one_by_raising_only() {
    let (_, _, tris) = block(6);
    let mut counts = vec![1u32; 49];
    counts[3 + 7 * 3] = 6; // a spike in the middle
    counts[0] = 4; // and one in a corner
    let original = counts.clone();
    let (passes, raised) = smooth_layer_counts(&mut counts, &tris).unwrap();
    assert!(passes >= 1);
    for t in &tris {
        for i in 0..3 {
            let (a, b) = (counts[t[i] as usize], counts[t[(i + 1) % 3] as usize]);
            assert!(a.abs_diff(b) <= 1, "edge {t:?}: {a} vs {b}");
        }
    }
    assert_eq!(counts, raised_by_distance(&original, &tris));
    assert_eq!(raised, counts.iter().zip(&original).filter(|(a, b)| a != b).count());
    assert!(raised > 8);
    // Already smooth counts are a fixed point.
    let again = counts.clone();
    assert_eq!(smooth_layer_counts(&mut counts, &tris).unwrap(), (0, 0));
    assert_eq!(counts, again);
}

/// Faces as sorted node sets: prism sides with one collapsed edge become triangles; faces with
/// fewer than three distinct nodes (zero area) are dropped. Returns face → number of prisms.
fn face_counts(mesh: &PrismMesh) -> BTreeMap<Vec<u32>, usize> {
    let mut faces = BTreeMap::new();
    for p in &mesh.prisms {
        let mut list = vec![vec![p[0], p[1], p[2]], vec![p[3], p[4], p[5]]];
        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
            list.push(vec![p[i], p[j], p[j + 3], p[i + 3]]);
        }
        for mut f in list {
            f.sort_unstable();
            f.dedup();
            if f.len() >= 3 {
                *faces.entry(f).or_insert(0) += 1;
            }
        }
    }
    faces
}

#[test]
fn adaptive_mesh_is_conforming_with_skin_skull_and_sides_as_its_only_boundary() {
    // Open arc, thickness 12–30 mm with a steep bump: counts 3..8 with pyramids and tetrahedra.
    let (skin, skull, tris) = cylinders(
        24,
        6,
        60.0,
        false,
        |phi, z| 42.0 - 12.0 * (-((phi - 1.0) * 8.0).powi(2) - ((z - 30.0) / 12.0).powi(2)).exp(),
        |_, _| 60.0 + 0.0,
    );
    let p = LayeredPrismParams { mode: LayerMode::Adaptive, ..Default::default() };
    let lp = layered_prisms(&skin, &skull, &tris, &p).unwrap();
    assert!(lp.n_pyramids > 0 && lp.n_tetrahedra > 0, "{} {}", lp.n_pyramids, lp.n_tetrahedra);
    let (lo, hi) = (*lp.layers.iter().min().unwrap(), *lp.layers.iter().max().unwrap());
    assert!(lo >= 4 && hi > lo + 1, "{lo}..{hi}");
    let faces = face_counts(&lp.mesh);
    assert!(faces.values().all(|&c| c <= 2));
    let mut expected: Vec<Vec<u32>> = vec![];
    for t in &tris {
        for on_skin in [false, true] {
            let node = |v: u32| if on_skin { lp.skin_node(v as usize) } else { lp.skull_node(v as usize) };
            let mut f: Vec<u32> = t.iter().map(|&v| node(v)).collect();
            f.sort_unstable();
            expected.push(f);
        }
    }
    // Side boundary: the vertical strip above each boundary edge (a, b), tiled by max(n_a, n_b)
    // faces that use only the nodes of a and b and together use all of them.
    let mut edge_use = BTreeMap::new();
    for t in &tris {
        for i in 0..3 {
            let (a, b) = (t[i].min(t[(i + 1) % 3]), t[i].max(t[(i + 1) % 3]));
            *edge_use.entry((a, b)).or_insert(0) += 1;
        }
    }
    let mut once: Vec<Vec<u32>> = faces.iter().filter(|(_, &c)| c == 1).map(|(f, _)| f.clone()).collect();
    once.retain(|f| !expected.contains(f));
    assert_eq!(faces.iter().filter(|(_, &c)| c == 1).count() - once.len(), expected.len());
    let strip = |v: u32| lp.first_node[v as usize]..=lp.skin_node(v as usize);
    let mut n_side = 0;
    for (&(a, b), &uses) in &edge_use {
        if uses != 1 {
            continue;
        }
        let mine: Vec<&Vec<u32>> =
            once.iter().filter(|f| f.iter().all(|n| strip(a).contains(n) || strip(b).contains(n))).collect();
        assert_eq!(mine.len() as u32, lp.layers[a as usize].max(lp.layers[b as usize]), "edge ({a}, {b})");
        for n in strip(a).chain(strip(b)) {
            assert!(mine.iter().any(|f| f.contains(&n)), "edge ({a}, {b}): node {n} uncovered");
        }
        n_side += mine.len();
    }
    assert_eq!(n_side, once.len(), "once-used faces that are neither skin, skull nor side boundary");
}

#[test]
fn skull_and_skin_nodes_stay_bottom_and_top_only_with_collapsed_skull_edges() {
    // Counts 1 and 2: every transition column has L = 2 and stalls at layer 0, on the skull.
    let (skin, skull, tris) = cylinders(16, 2, 10.0, true, |_, _| 60.0, |_, _| 70.0);
    let counts: Vec<u32> = (0..skin.len()).map(|v| 1 + u32::from(v % 16 < 8)).collect();
    let lp = layered_prisms_with_counts(&skin, &skull, &tris, counts, &uniform(2)).unwrap();
    assert!(lp.n_pyramids + lp.n_tetrahedra > 0);
    assert!(lp.prism_layer.iter().zip(&lp.mesh.prisms).all(|(&l, p)| l == 0 || (0..3).all(|i| p[i] != p[i + 3])));
    let (bottom, top) = bottom_and_top_nodes(&lp.mesh);
    let skull_nodes: Vec<u32> = (0..skin.len()).map(|v| lp.skull_node(v)).collect();
    let skin_nodes: Vec<u32> = (0..skin.len()).map(|v| lp.skin_node(v)).collect();
    assert_eq!(bottom, skull_nodes);
    assert_eq!(top, skin_nodes);
}

#[test]
fn volume_is_the_polygonal_annulus_and_layering_does_not_change_it() {
    let (n_phi, h, ri, ro) = (64, 10.0, 60.0, 75.0);
    let (skin, skull, tris) = cylinders(n_phi, 2, h, true, |_, _| ri, |_, _| ro);
    let counts: Vec<u32> = (0..skin.len()).map(|v| [1, 2, 4, 3][(v % n_phi) / 16]).collect();
    let lp = layered_prisms_with_counts(&skin, &skull, &tris, counts, &uniform(1)).unwrap();
    assert!(lp.smoothing_passes > 0 && lp.n_pyramids > 0 && lp.n_tetrahedra > 0);
    let single = layered_prisms(&skin, &skull, &tris, &uniform(1)).unwrap();
    let (v_layered, v_single) = (volume(&lp.mesh), volume(&single.mesh));
    // Vertices on the circles span regular polygons, and the rule integrates the cubic det J
    // exactly: V = h · (n/2) sin(2π/n) (r_o² − r_i²) to round-off.
    let theta = 2.0 * std::f64::consts::PI / n_phi as f64;
    let v_polygon = h * 0.5 * n_phi as f64 * theta.sin() * (ro * ro - ri * ri);
    assert!((v_layered - v_polygon).abs() < 1e-9 * v_polygon, "{v_layered} vs {v_polygon}");
    // Against the true cylinders the only error is the chord error 1 − sin θ/θ ∈ [θ²/6 − θ⁴/120, θ²/6].
    let v_exact = h * std::f64::consts::PI * (ro * ro - ri * ri);
    let rel = (v_exact - v_layered) / v_exact;
    assert!(rel <= theta * theta / 6.0 && rel >= theta * theta / 6.0 - theta.powi(4) / 120.0, "{rel}");
    assert!((v_layered - v_single).abs() < 1e-9 * v_single);
    // Varying thickness: interior faces differ between layerings, but the boundary strips are
    // planar (z = const or φ = const), so the covered volume is the same.
    let (skin, skull, tris) =
        cylinders(20, 5, 40.0, false, |phi, z| 45.0 + 6.0 * (2.0 * phi).sin() + 0.1 * z, |phi, _| 62.0 + phi);
    let p = LayeredPrismParams { mode: LayerMode::Adaptive, h_min_mm: 1.0, h_target_mm: 1.5, ..Default::default() };
    let adaptive = layered_prisms(&skin, &skull, &tris, &p).unwrap();
    assert!(adaptive.n_pyramids > 0);
    let single = volume(&layered_prisms(&skin, &skull, &tris, &uniform(1)).unwrap().mesh);
    assert!((volume(&adaptive.mesh) - single).abs() < 1e-9 * single);
}

#[test]
fn a_doubly_collapsed_prism_is_exactly_the_linear_tetrahedron() {
    let (a0, a1, b, c) = ([0.1, 0.0, 0.0], [0.0, 0.2, 1.3], [1.2, 0.1, 0.3], [0.2, 1.1, 0.4]);
    let x = [a0, b, c, a1, b, c];
    let rule = PrismRule::new(2, 2).unwrap();
    let k = displacement_element_matrix(&x, 5000.0, 0.3, &rule).unwrap();
    // Condense the 6 local nodes onto the 4 distinct ones (what assembly does).
    let map = [0usize, 2, 3, 1, 2, 3];
    let mut kc = [[0.0; 12]; 12];
    for a in 0..6 {
        for bb in 0..6 {
            for i in 0..3 {
                for j in 0..3 {
                    kc[3 * map[a] + i][3 * map[bb] + j] += k[(3 * a + i) * 18 + 3 * bb + j];
                }
            }
        }
    }
    // Linear tetrahedron (a0, a1, b, c): constant barycentric gradients g_i, K = V·BᵀCB.
    let pts = [a0, a1, b, c];
    let e = [sub(pts[1], pts[0]), sub(pts[2], pts[0]), sub(pts[3], pts[0])];
    let vol6 = dot(e[0], cross(e[1], e[2]));
    let mut g = [[0.0; 3]; 4];
    g[1] = cross(e[1], e[2]).map(|v| v / vol6);
    g[2] = cross(e[2], e[0]).map(|v| v / vol6);
    g[3] = cross(e[0], e[1]).map(|v| v / vol6);
    g[0] = [0, 1, 2].map(|d| -(g[1][d] + g[2][d] + g[3][d]));
    let m = Moduli::new(5000.0, 0.3);
    let (lam, mu, v) = (m.lame_lambda_mpa, m.shear_mpa, vol6 / 6.0);
    let mut max_err: f64 = 0.0;
    for a in 0..4 {
        for bb in 0..4 {
            for i in 0..3 {
                for j in 0..3 {
                    let mut t = lam * g[a][i] * g[bb][j] + mu * g[a][j] * g[bb][i];
                    if i == j {
                        t += mu * dot(g[a], g[bb]);
                    }
                    max_err = max_err.max((v * t - kc[3 * a + i][3 * bb + j]).abs());
                }
            }
        }
    }
    assert!(vol6 > 0.0 && max_err < 1e-12 * kc[0][0].abs(), "{max_err}");
    assert!((PrismValues::new(&x, &rule).unwrap().volume() - v).abs() < 1e-14);
}

#[test]
fn patch_test_reproduces_linear_fields_through_collapsed_prisms() {
    let (skin, skull, tris) = block(4);
    // 1 + ⌊(i + j)/2⌋: columns (1, 1, 2) are tetrahedra, (1, 2, 2) pyramids.
    let counts: Vec<u32> = (0..25).map(|v| 1 + ((v % 5 + v / 5) / 2) as u32).collect();
    let lp = layered_prisms_with_counts(&skin, &skull, &tris, counts, &uniform(1)).unwrap();
    assert!(lp.n_pyramids > 0 && lp.n_tetrahedra > 0);
    let a = [[0.010, -0.004, 0.007], [0.003, 0.012, -0.006], [-0.005, 0.002, 0.009]];
    let c = [0.1, -0.2, 0.05];
    let field =
        |p: [f64; 3]| -> [f64; 3] { std::array::from_fn(|i| c[i] + (0..3).map(|j| a[i][j] * p[j]).sum::<f64>()) };
    let on_rim = |v: usize| [v % 5, v / 5].iter().any(|&c| c == 0 || c == 4);
    let mut fixed: Vec<u32> = (0..25).filter(|&v| on_rim(v)).flat_map(|v| strip_nodes(&lp, v)).collect();
    fixed.extend((0..25).flat_map(|v| [lp.skull_node(v), lp.skin_node(v)]));
    fixed.sort_unstable();
    fixed.dedup();
    let free_touching_collapsed = lp
        .mesh
        .prisms
        .iter()
        .filter(|p| (0..3).any(|i| p[i] == p[i + 3]))
        .any(|p| p.iter().any(|n| fixed.binary_search(n).is_err()));
    assert!(free_touching_collapsed, "the test must exercise collapsed prisms at free nodes");
    let disp: Vec<[f64; 3]> = fixed.iter().map(|&i| field(lp.mesh.nodes[i as usize])).collect();
    let pres = prescribe_nodes(&fixed, &disp).unwrap();
    for (formulation, nu) in [(Formulation::Displacement, 0.3), (Formulation::MixedConstantPressure, 0.4999)] {
        let mut mesh = lp.mesh.clone();
        mesh.poisson_ratio.iter_mut().for_each(|v| *v = nu);
        let sol = solve_elasticity(&mesh, &pres, &ElasticityParams { formulation, ..Default::default() }).unwrap();
        for (i, u) in sol.displacement_mm.iter().enumerate() {
            let e = field(mesh.nodes[i]);
            assert!((0..3).all(|d| (u[d] - e[d]).abs() < 1e-9), "{formulation:?} node {i}: {u:?} vs {e:?}");
        }
        let tr = a[0][0] + a[1][1] + a[2][2];
        for (dv, v) in sol.volume_change_mm3.iter().zip(&sol.volume_mm3) {
            assert!((dv / v - tr).abs() < 1e-9);
        }
    }
}

fn strip_nodes(lp: &LayeredPrisms, v: usize) -> impl Iterator<Item = u32> {
    lp.first_node[v]..=lp.skin_node(v)
}

/// Plane-strain Lamé cylinder r ∈ [1, 2] mm with `u_r(1) = 0.01` mm prescribed on the skull
/// side. Returns (max |u_r − exact| / u_i over all nodes, |ΔV|/V).
fn lame(lp: &LayeredPrisms, nu: f64, formulation: Formulation) -> (f64, f64) {
    lame_q(lp, nu, formulation, 2, 2)
}

fn lame_q(lp: &LayeredPrisms, nu: f64, formulation: Formulation, tq: usize, zq: usize) -> (f64, f64) {
    let (ui, ri, ro) = (0.01, 1.0, 2.0);
    let (a, b) = if nu == 0.5 {
        (0.0, ui * ri)
    } else {
        let a = ui / (ri + ro * ro / ((1.0 - 2.0 * nu) * ri));
        (a, a * ro * ro / (1.0 - 2.0 * nu))
    };
    let mut mesh = lp.mesh.clone();
    mesh.poisson_ratio.iter_mut().for_each(|v| *v = nu);
    let mut pres: Vec<PrescribedComponent> =
        (0..mesh.n_nodes() as u32).map(|n| PrescribedComponent { node: n, component: 2, value_mm: 0.0 }).collect();
    for v in 0..lp.layers.len() {
        let n = lp.skull_node(v);
        let p = mesh.nodes[n as usize];
        let r = p[0].hypot(p[1]);
        for c in 0..2 {
            pres.push(PrescribedComponent { node: n, component: c as u8, value_mm: ui * p[c] / r });
        }
    }
    let params = ElasticityParams {
        formulation,
        triangle_quadrature_degree: tq,
        thickness_gauss_points: zq,
        ..Default::default()
    };
    let sol = solve_elasticity(&mesh, &pres, &params).unwrap();
    let mut err = 0.0_f64;
    let mut worst = [0.0; 3];
    for (p, u) in mesh.nodes.iter().zip(&sol.displacement_mm) {
        let r = p[0].hypot(p[1]);
        let e = ((u[0] * p[0] + u[1] * p[1]) / r - (a * r + b / r)).abs() / ui;
        if e > err {
            worst = *p;
        }
        err = err.max(e);
    }
    if std::env::var("LAME_WHERE").is_ok() {
        eprintln!(
            "   worst at r={:.3} phi={:.1}deg z={}",
            worst[0].hypot(worst[1]),
            worst[1].atan2(worst[0]).to_degrees(),
            worst[2]
        );
    }
    (err, sol.relative_volume_change())
}

/// Uniform 1-, 2-, 4-layer and an adaptive (2..4, with transitions) mesh of the Lamé cylinder.
fn lame_meshes(n_phi: usize) -> Vec<(String, LayeredPrisms)> {
    lame_meshes_scaled(n_phi, 1)
}

/// As [`lame_meshes`] with every count multiplied by `k`; only the adaptive mesh for `k > 1`.
fn lame_meshes_scaled(n_phi: usize, k: u32) -> Vec<(String, LayeredPrisms)> {
    let (skin, skull, tris) = cylinders(n_phi, 1, 0.25, true, |_, _| 1.0, |_, _| 2.0);
    let uniform_counts: &[u32] = if k == 1 { &[1, 2, 4, 8] } else { &[] };
    let mut out: Vec<(String, LayeredPrisms)> = uniform_counts
        .iter()
        .map(|&n| (format!("uniform {n}"), layered_prisms(&skin, &skull, &tris, &uniform(n)).unwrap()))
        .collect();
    // Four sectors 2, 4, 2, 3 layers: the 2 → 4 jumps need smoothing.
    let counts: Vec<u32> = (0..skin.len()).map(|v| k * [2, 4, 2, 3][4 * (v % n_phi) / n_phi]).collect();
    let name = format!("adaptive {}..{}", 2 * k, 4 * k);
    out.push((name, layered_prisms_with_counts(&skin, &skull, &tris, counts, &uniform(1)).unwrap()));
    out
}

#[test]
fn lame_cylinder_converges_with_layers_and_transitions_stay_within_a_percent() {
    let meshes = lame_meshes(32);
    let adaptive = &meshes[4].1;
    assert!(adaptive.smoothing_passes > 0 && adaptive.n_pyramids > 0 && adaptive.n_tetrahedra > 0);
    // Uniform layers: the max nodal error falls ≈ h² (measured ×3.1 per halving for 1 → 2 → 4).
    let e: Vec<f64> = meshes.iter().map(|(_, m)| lame(m, 0.3, Formulation::Displacement).0).collect();
    eprintln!(
        "Lamé ν = 0.3 displacement: uniform 1/2/4/8 = {:.3e} {:.3e} {:.3e} {:.3e}, adaptive 2..4 = {:.3e}",
        e[0], e[1], e[2], e[3], e[4]
    );
    assert!(e[0] > 2.5 * e[1] && e[1] > 2.5 * e[2] && e[2] > 2.0 * e[3], "{e:?}");
    // Compressible: the transitions pollute a little; the adaptive mesh (2 layers at its coarsest)
    // stays within 25 % of the uniform 2-layer error (measured +10 %).
    assert!(e[4] < 1.25 * e[1], "{e:?}");
    // Near incompressibility the pyramids and tetrahedra, one pressure each (the P1/P0 pairing,
    // over-constrained on tetrahedra), dominate: ≈ 1 % of u_i where uniform meshes reach 1e-5,
    // falling only ≈ 1.6–1.9× when all counts double (see the ignored table). Volume is still
    // conserved element by element at ν = 0.5.
    for nu in [0.45, 0.49, 0.5] {
        let (e, dv) = lame(adaptive, nu, Formulation::MixedConstantPressure);
        eprintln!("Lamé ν = {nu} mixed, adaptive 2..4: {e:.3e}, |ΔV|/V = {dv:.3e}");
        assert!(e < 1.5e-2, "ν = {nu}: {e}");
        if nu == 0.5 {
            assert!(dv < 1e-10, "{dv}");
        }
    }
}

#[test]
#[ignore = "layer convergence table (~10 s); run with --ignored --nocapture"]
fn lame_layer_convergence_table() {
    for n_phi in [32, 64] {
        let mut meshes = lame_meshes(n_phi);
        meshes.extend(lame_meshes_scaled(n_phi, 2));
        for (nu, formulation) in [
            (0.3, Formulation::Displacement),
            (0.45, Formulation::Displacement),
            (0.49, Formulation::Displacement),
            (0.45, Formulation::MixedConstantPressure),
            (0.49, Formulation::MixedConstantPressure),
            (0.5, Formulation::MixedConstantPressure),
        ] {
            for (name, m) in &meshes {
                let (e, dv) = lame(m, nu, formulation);
                eprintln!(
                    "n_phi={n_phi} ν={nu:<5} {formulation:?} {name:<13}: max|Δu_r|/u_i = {e:.3e}, |ΔV|/V = {dv:.3e}"
                );
            }
        }
    }
}

#[test]
fn materials_are_averaged_inside_collapsed_prisms() {
    let (skin, skull, tris) = cylinders(12, 3, 30.0, false, |phi, _| 40.0 + 4.0 * phi, |_, _| 60.0);
    let p = LayeredPrismParams { mode: LayerMode::Adaptive, ..Default::default() };
    let mut lp = layered_prisms(&skin, &skull, &tris, &p).unwrap();
    assert!(lp.n_pyramids > 0);
    // E linear in position (trilinear sampling reproduces it): the seven-point average is E at
    // the mean of the six local node positions, repeated ones included.
    let f = |q: [f64; 3]| 2000.0 + 10.0 * q[0] + 5.0 * q[1] + 20.0 * q[2];
    let (dims, h, o) = ([95, 70, 18], 1.0, [-30.0, -5.0, -2.0]);
    let mut e = vec![0f32; dims[0] * dims[1] * dims[2]];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                e[i + dims[0] * (j + dims[1] * k)] =
                    f([o[0] + i as f64, o[1] + j as f64, o[2] + 2.0 * k as f64]) as f32;
            }
        }
    }
    let ev = Volume { dims, spacing_mm: [h, h, 2.0], origin_mm: o, data: VoxelData::F32(e) };
    let nu = Volume { data: VoxelData::F32(vec![0.4; dims[0] * dims[1] * dims[2]]), ..ev.clone() };
    let measured = average_materials(&mut lp.mesh, &ev, &nu).unwrap();
    assert_eq!(measured, lp.mesh.n_prisms());
    for (k, pr) in lp.mesh.prisms.iter().enumerate() {
        let c = (0..3).map(|d| pr.iter().map(|&n| lp.mesh.nodes[n as usize][d]).sum::<f64>() / 6.0).collect::<Vec<_>>();
        let expect = f([c[0], c[1], c[2]]);
        assert!((lp.mesh.youngs_modulus_pa[k] - expect).abs() < 1e-5 * expect, "prism {k}");
    }
}

#[test]
fn bad_surfaces_and_collapsed_prisms_beyond_vertical_edges_are_rejected() {
    let (skin, skull, tris) = block(2);
    let p = uniform(2);
    assert!(layered_prisms(&skin, &skull[..8], &tris, &p).is_err());
    let reversed: Vec<[u32; 3]> = tris.iter().map(|t| [t[0], t[2], t[1]]).collect();
    assert!(layered_prisms(&skin, &skull, &reversed, &p).is_err(), "clockwise seen from the skin");
    assert!(layered_prisms(&skull, &skin, &tris, &p).is_err(), "skull outside the skin");
    let thin = LayeredPrismParams { min_thickness_mm: 2.0, ..p.clone() };
    assert!(layered_prisms(&skin, &skull, &tris, &thin).is_err());
    let (mut skin9, mut skull9) = (skin.clone(), skull.clone());
    skin9.push([5.0, 5.0, 1.0]);
    skull9.push([5.0, 5.0, 0.0]);
    assert!(layered_prisms(&skin9, &skull9, &tris, &p).is_err(), "vertex 9 unreferenced");
    assert!(layered_prisms_with_counts(&skin, &skull, &tris, vec![0; 9], &p).is_err());
    let face = TriMesh::new(skin.clone(), tris.clone());
    let other = TriMesh::new(skull.clone(), reversed);
    assert!(layered_prisms_from_meshes(&face, &other, &p).is_err());
    let ok = layered_prisms_from_meshes(&face, &TriMesh::new(skull, tris), &p).unwrap();
    let mut m = ok.mesh;
    let q = m.prisms[0];
    m.prisms[0] = [q[0], q[1], q[2], q[0], q[1], q[5]];
    assert!(m.validate().is_ok(), "two collapsed vertical edges are a tetrahedron");
    m.prisms[0] = [q[0], q[1], q[2], q[0], q[1], q[2]];
    assert!(m.validate().is_err(), "three collapsed edges have no volume");
    m.prisms[0] = [q[0], q[0], q[2], q[3], q[4], q[5]];
    assert!(m.validate().is_err(), "a repeat within the bottom face");
    m.prisms[0] = [q[0], q[1], q[2], q[3], q[0], q[5]];
    assert!(m.validate().is_err(), "a diagonal repeat");
}
