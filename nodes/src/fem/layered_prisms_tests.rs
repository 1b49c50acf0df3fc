//! Tests of the layered prism mesher: parameters, counts, smoothing, conformity, boundary nodes, volume.

use std::collections::{BTreeMap, VecDeque};

use super::*;
use crate::fem::shell::bottom_and_top_nodes;

pub(super) type Surfaces = (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<[u32; 3]>);

/// Skin and skull on cylinders about z: vertex `j + n_phi·l` at angle `span·j/n_phi` (closed
/// circle) or `span·j/(n_phi − 1)` (open arc), height `height·l/n_z`. Triangles CCW from outside.
pub(super) fn cylinders(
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
pub(super) fn block(n: usize) -> Surfaces {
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

pub(super) fn uniform(n_layers: u32) -> LayeredPrismParams {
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

#[test]
fn the_declaration_refuses_what_the_catalog_check_refused() {
    use crate::decl::{Declared, FieldKind};
    assert!(Declared::validate(&LayeredPrismParams::default()).is_ok());
    let t = LayeredPrismParams { h_target_mm: 7.0, ..Default::default() };
    let e = Declared::validate(&t).unwrap_err().to_string();
    assert!(e.contains("`h_target_mm`") && e.contains("2 ≤ 7 ≤ 6"), "{e}");
    let n = LayeredPrismParams { n_layers: 9, max_layers: 8, ..Default::default() };
    let e = Declared::validate(&n).unwrap_err().to_string();
    assert!(e.contains("`n_layers` = 9 exceeds max_layers = 8"), "{e}");
    let FieldKind::Choice(names) = LayeredPrismParams::fields()[0].kind.clone() else { panic!("choice") };
    for name in names {
        let m: LayerMode = serde_json::from_value(serde_json::json!(name)).expect("a layer mode");
        assert_eq!(serde_json::to_value(m).unwrap(), serde_json::json!(name));
    }
    assert_eq!(crate::decl::defaults::<LayeredPrismParams>()["mode"], "uniform");
}
