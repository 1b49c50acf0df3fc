use super::*;
use crate::registration::test_obj::fran_face;
use std::collections::HashSet;

const R_MM: f64 = 100.0;
const BUMP: (f64, f64, f64, f64) = (8.0, 6.0, 35.0, 10.0); // amplitude, sigma, x0, z0 (mm)

/// A cylinder-sector scan mesh of the plane y = −R (r = R/cos φ) with one Gaussian bump pushed
/// radially outwards around (x0, z0). Triangles are counter-clockwise in (φ, z).
fn sector_mesh(n_phi: usize, n_z: usize) -> TriMesh {
    let (a, s, x0, z0) = BUMP;
    let mut pos = vec![];
    let mut chart = vec![];
    for j in 0..n_z {
        for i in 0..n_phi {
            let phi = -0.6 + 1.2 * i as f64 / (n_phi - 1) as f64;
            let z = -40.0 + 80.0 * j as f64 / (n_z - 1) as f64;
            let x_plane = R_MM * phi.tan();
            let b = a * (-((x_plane - x0).powi(2) + (z - z0).powi(2)) / (2.0 * s * s)).exp();
            let r = R_MM / phi.cos() + b;
            pos.push([r * phi.sin(), -r * phi.cos(), z]);
            chart.push([phi, z]);
        }
    }
    let mut tris = vec![];
    let w = n_phi as u32;
    for j in 0..n_z as u32 - 1 {
        for i in 0..w - 1 {
            let v = i + w * j;
            tris.push([v, v + 1, v + w + 1]);
            tris.push([v, v + w + 1, v + w]);
        }
    }
    let mut m = TriMesh::new(pos, tris);
    m.chart = Some(chart);
    m
}

fn in_flat(p: [f64; 3]) -> bool {
    p[0] < -5.0
}

fn in_bump(p: [f64; 3]) -> bool {
    let (_, s, x0, z0) = BUMP;
    ((p[0] - x0).powi(2) + (p[2] - z0).powi(2)).sqrt() < s
}

#[test]
fn decimation_collapses_flat_regions_keeps_curved_ones_and_stays_valid() {
    let mesh = sector_mesh(61, 61);
    let out = decimate(&mesh, &DecimateParams::default()).unwrap();
    eprintln!("{}", out.stats_table().to_markdown());
    let m = &out.mesh;
    check_manifold(m).unwrap();
    let o = chart_orientation(m, out.phi_scale_mm).unwrap();
    assert_eq!(o.n_flipped(), 0, "{o:?}");
    for w in out.stats.windows(2) {
        assert!(w[1].n_vertices <= w[0].n_vertices);
        assert_eq!(w[0].n_vertices - w[1].n_vertices, w[1].n_removed);
    }
    let count = |mm: &TriMesh, f: fn([f64; 3]) -> bool| mm.positions.iter().filter(|p| f(**p)).count();
    let (flat0, flat1) = (count(&mesh, in_flat), count(m, in_flat));
    let (bump0, bump1) = (count(&mesh, in_bump), count(m, in_bump));
    eprintln!("flat region {flat0} -> {flat1}, bump {bump0} -> {bump1}, ρ̄ = {:.2} mm", out.phi_scale_mm);
    assert!((flat1 as f64) < 0.1 * flat0 as f64, "flat region kept {flat1} of {flat0}");
    assert!((bump1 as f64) > 0.9 * bump0 as f64, "bump kept only {bump1} of {bump0}");
    let d = surface_distance(m, &mesh);
    let hist = min_angle_histogram(m, 12);
    eprintln!(
        "distance {d:?}\nmin-angle histogram (5° bins) before {:?}\nafter {hist:?}",
        min_angle_histogram(&mesh, 12)
    );
    // Only (nearly) flat vertices go: each removal moves the surface by at most ~θ·edge, and the
    // plane region is exactly flat, so the deviation stays far below the 2 mm grid step.
    assert!(d.hausdorff_mm < 0.25, "{d:?}");
    assert!(d.rms_b_to_a_mm < 0.05, "{d:?}");
}

#[test]
fn one_pass_removes_an_independent_set_and_keeps_attributes() {
    let mut mesh = sector_mesh(21, 21);
    let n = mesh.n_vertices();
    mesh.uv = Some((0..n).map(|i| [i as f32, 0.5]).collect());
    mesh.colors = Some((0..n).map(|i| [(i % 256) as u8, 1, 2]).collect());
    mesh.attributes.insert("id".into(), (0..n).map(|i| i as f64).collect());
    let out = decimate(&mesh, &DecimateParams { max_iterations: 1, ..Default::default() }).unwrap();
    let kept: HashSet<u32> = out.kept_vertices.iter().copied().collect();
    assert!(out.stats[1].n_removed > 50);
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            assert!(kept.contains(&a) || kept.contains(&b), "neighbours {a} and {b} both removed");
        }
    }
    let m = &out.mesh;
    for (new, &old) in out.kept_vertices.iter().enumerate() {
        assert_eq!(m.attributes["id"][new], old as f64);
        assert_eq!(m.uv.as_ref().unwrap()[new][0], old as f32);
        assert_eq!(m.chart.as_ref().unwrap()[new], mesh.chart.as_ref().unwrap()[old as usize]);
        assert_eq!(m.positions[new], mesh.positions[old as usize]);
    }
}

#[test]
fn target_mode_reaches_the_requested_vertex_count_by_relaxing_the_threshold() {
    let mesh = sector_mesh(41, 41);
    let p = DecimateParams { target_vertex_count: 100, max_iterations: 200, ..Default::default() };
    let out = decimate(&mesh, &p).unwrap();
    eprintln!("{}", out.stats_table().to_markdown());
    let nv = out.mesh.n_vertices();
    assert!((90..=100).contains(&nv), "{nv} vertices");
    assert!(out.stats.last().unwrap().angle_threshold_rad > p.max_angle_rad);
    check_manifold(&out.mesh).unwrap();
    assert_eq!(chart_orientation(&out.mesh, out.phi_scale_mm).unwrap().n_flipped(), 0);
}

/// Edges whose two triangles' normals are more than 90° apart (folds of the surface).
fn folded_edges(m: &TriMesh) -> usize {
    let normal = |t: [u32; 3]| {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let (u, w) = ([0, 1, 2].map(|k| b[k] - a[k]), [0, 1, 2].map(|k| c[k] - a[k]));
        [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]]
    };
    let mut by_edge: std::collections::HashMap<(u32, u32), Vec<usize>> = Default::default();
    for (i, t) in m.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            by_edge.entry((a.min(b), a.max(b))).or_default().push(i);
        }
    }
    by_edge
        .values()
        .filter(|ts| {
            ts.len() == 2 && {
                let (p, q) = (normal(m.triangles[ts[0]]), normal(m.triangles[ts[1]]));
                p[0] * q[0] + p[1] * q[1] + p[2] * q[2] < 0.0
            }
        })
        .count()
}

#[test]
fn a_high_reduction_of_the_phantom_face_keeps_its_area_and_does_not_fold_it() {
    // The phantom's face scan (as benches/peers decimates it) to 10,000 vertices: the relaxed
    // threshold admits the scan's steps and creases, where a fill made in the chart alone
    // zigzagged (area +19 %, 5,221 edges folded past 90°, before the fill check).
    use crate::phantom::{head_phantom, PhantomParams};
    use crate::rangescan::{heightfield_to_mesh, range_scan, HeightFieldMeshParams, RangeScanParams};
    let ph = head_phantom(&PhantomParams { dims: [96, 112, 120], spacing_mm: [2.0; 3], ..Default::default() }).unwrap();
    let scan =
        range_scan(&ph.ct, &RangeScanParams { phi_min_deg: -100.0, phi_max_deg: 100.0, ..Default::default() }).unwrap();
    let full = heightfield_to_mesh(&scan.face, &HeightFieldMeshParams::default()).unwrap();
    let mesh = crate::mesh_ops::submesh(&full, &vec![true; full.n_triangles()]);
    let area = crate::mesh_ops::surface_area;
    let p = DecimateParams { target_vertex_count: 10_000, max_iterations: 500, ..Default::default() };
    let out = decimate(&mesh, &p).unwrap();
    let ratio = area(&out.mesh) / area(&mesh);
    let (folded_in, folded_out) = (folded_edges(&mesh), folded_edges(&out.mesh));
    eprintln!(
        "{} → {} vertices, area ratio {ratio:.4}, edges folded past 90°: {folded_out} (input {folded_in})",
        mesh.n_vertices(),
        out.mesh.n_vertices()
    );
    assert!(out.mesh.n_vertices() <= 10_500, "{} vertices", out.mesh.n_vertices());
    assert!((ratio - 1.0).abs() < 0.02, "area ratio {ratio}");
    // The scan's own steps fold some edges; decimation may merge or keep them, not multiply them.
    assert!(folded_out <= 3 * folded_in, "{folded_out} folded edges (input {folded_in})");
    check_manifold(&out.mesh).unwrap();
}

#[test]
fn bad_inputs_are_rejected() {
    let mut mesh = sector_mesh(5, 5);
    assert!(decimate(&mesh, &DecimateParams { max_angle_rad: 0.0, ..Default::default() }).is_err());
    assert!(decimate(&mesh, &DecimateParams { relax_factor: 1.0, ..Default::default() }).is_err());
    mesh.chart = None;
    let e = decimate(&mesh, &DecimateParams::default()).unwrap_err().to_string();
    assert!(e.contains("chart"), "{e}");
    let bad = TriMesh::new(vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], vec![[0, 1, 2], [0, 1, 2]]);
    assert!(check_manifold(&bad).is_err());
}

#[test]
fn point_triangle_distance_matches_regions() {
    let (a, b, c) = ([0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]);
    let d = |p| point_triangle_distance_mm(p, a, b, c);
    assert!((d([0.5, 0.5, 3.0]) - 3.0).abs() < 1e-12);
    assert!((d([-1.0, -1.0, 0.0]) - 2f64.sqrt()).abs() < 1e-12);
    assert!((d([3.0, 3.0, 0.0]) - (2.0 * 2f64.sqrt())).abs() < 1e-12);
    assert!((d([1.0, -2.0, 0.0]) - 2.0).abs() < 1e-12);
}

/// The fran_cut scan rotated into LPS (its file has y up and the face looking along +z); panics
/// naming the path when the shared data is missing.
fn fran_lps() -> TriMesh {
    let mut m = fran_face();
    for p in &mut m.positions {
        *p = [p[0], -p[2], p[1]];
    }
    let n = m.n_vertices() as f64;
    let c = m.positions.iter().fold([0.0; 2], |s, p| [s[0] + p[0] / n, s[1] + p[1] / n]);
    m.chart = Some(cylindrical_chart(&m.positions, c));
    m
}

#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_the_real_face_decimates_validly() {
    let face = fran_lps();
    let o = chart_orientation(&face, 100.0).unwrap();
    eprintln!("fran chart orientation at input: {o:?}");
    let out = decimate(&face, &DecimateParams::default()).unwrap();
    eprintln!("fran_cut, θ = π/200:\n{}", out.stats_table().to_markdown());
    check_manifold(&out.mesh).unwrap();
    let o2 = chart_orientation(&out.mesh, out.phi_scale_mm).unwrap();
    assert!(o2.n_flipped() <= o.n_flipped());
    let d = surface_distance(&out.mesh, &face);
    eprintln!(
        "ρ̄ = {:.1} mm; distance {d:?}; min-angle hist {:?}",
        out.phi_scale_mm,
        min_angle_histogram(&out.mesh, 12)
    );
    assert!(out.mesh.n_vertices() < face.n_vertices());
    let p = DecimateParams { max_angle_rad: PI / 20.0, ..Default::default() };
    let out = decimate(&face, &p).unwrap();
    let d = surface_distance(&out.mesh, &face);
    eprintln!("fran_cut, θ = π/20:\n{}\ndistance {d:?}", out.stats_table().to_markdown());
    check_manifold(&out.mesh).unwrap();
    let p = DecimateParams { target_vertex_count: 1000, max_iterations: 500, ..Default::default() };
    let out = decimate(&face, &p).unwrap();
    let d = surface_distance(&out.mesh, &face);
    let last = out.stats.last().unwrap();
    eprintln!(
        "fran_cut, target 1000: {} vertices, {} triangles after {} passes, final θ = {:.4} rad; distance {d:?}",
        out.mesh.n_vertices(),
        out.mesh.n_triangles(),
        out.stats.len() - 1,
        last.angle_threshold_rad
    );
    // Best effort: at θ = π/4 a few removals are still refused by the validity checks.
    assert!(out.mesh.n_vertices() <= 1010);
    check_manifold(&out.mesh).unwrap();
    assert!(chart_orientation(&out.mesh, out.phi_scale_mm).unwrap().n_flipped() <= o.n_flipped());
}

#[test]
fn lawson_flip_replaces_a_non_delaunay_diagonal() {
    // Convex quad a, d, b, c with the long diagonal a–b (thin triangles) → flipped to c–d.
    let chart = vec![[0.0, 0.0], [2.0, 0.0], [1.0, 0.2], [1.0, -0.2]];
    let mut dm = super::topology::DynMesh::new(4, &[[0, 1, 2], [1, 0, 3]]);
    let n = super::flips::delaunay_flips(&mut dm, &chart, 1.0, 1.0, vec![(0, 1)]);
    assert_eq!(n, 1);
    let tris: Vec<[u32; 3]> = dm.alive_triangles().collect();
    assert_eq!(tris, vec![[2, 0, 3], [3, 1, 2]]);
    assert!(!dm.has_edge(0, 1) && dm.has_edge(2, 3));
    // Already Delaunay: nothing happens; and the mirrored winding (sign −1) flips the same way.
    assert_eq!(super::flips::delaunay_flips(&mut dm, &chart, 1.0, 1.0, vec![(2, 3)]), 0);
    let mirrored: Vec<[f64; 2]> = chart.iter().map(|c| [c[0], -c[1]]).collect();
    let mut dm = super::topology::DynMesh::new(4, &[[0, 1, 2], [1, 0, 3]]);
    assert_eq!(super::flips::delaunay_flips(&mut dm, &mirrored, 1.0, -1.0, vec![(0, 1)]), 1);
}

/// Production order (THESIS §6.3): derivatives by central differences on the scan grid, then
/// decimation; surviving vertices carry their grid derivatives unchanged.
#[test]
fn grid_derivatives_survive_decimation() {
    use crate::derivatives::{
        heightfield_derivatives, mesh_derivatives_from_heightfield, GridDerivativeParams, MeshDerivatives,
    };
    let (n_phi, n_z) = (31, 31);
    let mut mesh = sector_mesh(n_phi, n_z);
    let hf = crate::HeightField {
        n_phi,
        n_z,
        phi0_rad: -0.6,
        dphi_rad: 1.2 / (n_phi - 1) as f64,
        z0_mm: -40.0,
        dz_mm: 80.0 / (n_z - 1) as f64,
        axis_xy_mm: [0.0, 0.0],
        r_mm: mesh.positions.iter().map(|p| (p[0] * p[0] + p[1] * p[1]).sqrt()).collect(),
    };
    let d = heightfield_derivatives(&hf, &GridDerivativeParams::default()).unwrap();
    let md = mesh_derivatives_from_heightfield(&mesh, &hf, &d).unwrap();
    md.attach_to(&mut mesh).unwrap();
    let out = decimate(&mesh, &DecimateParams::default()).unwrap();
    let kept = MeshDerivatives::from_attributes(&out.mesh).unwrap();
    assert!(out.mesh.n_vertices() < mesh.n_vertices() / 2);
    for (new, &old) in out.kept_vertices.iter().enumerate() {
        assert_eq!(kept.dpos_dphi_mm_per_rad[new], md.dpos_dphi_mm_per_rad[old as usize]);
        assert_eq!(kept.dpos_dz[new], md.dpos_dz[old as usize]);
    }
}

#[test]
fn a_pinched_scan_mesh_is_split_and_decimated_instead_of_refused() {
    // Two cells of the grid removed so that the cells around vertex (30, 30) form a bow-tie:
    // the four triangles of the upper-right and lower-left cells stay, the other two cells go.
    let mut mesh = sector_mesh(61, 61);
    let w = 61u32;
    let pinch = 30 + w * 30;
    let cell_of = |t: &[u32; 3]| (t.iter().map(|v| v % w).min().unwrap(), t.iter().map(|v| v / w).min().unwrap());
    // Remove every cell touching the pinch vertex except the lower-left (29, 29) and
    // upper-right (30, 30) ones; further cells around those two keep the pieces attached.
    mesh.triangles.retain(|t| {
        let (i, j) = cell_of(t);
        !(t.contains(&pinch) && ((i, j) == (30, 29) || (i, j) == (29, 30)))
    });
    assert!(check_manifold(&mesh).is_err(), "the test mesh must be non-manifold at the pinch");
    let out = decimate(&mesh, &DecimateParams::default()).unwrap();
    assert_eq!(out.n_split_vertices, 1);
    check_manifold(&out.mesh).unwrap();
    assert!(out.kept_vertices.iter().all(|&v| (v as usize) < mesh.n_vertices()));
    // The decimation still removed the flat parts.
    assert!(out.mesh.n_vertices() < mesh.n_vertices() / 2, "{}", out.mesh.n_vertices());
}

#[test]
fn a_non_manifold_edge_is_still_refused_with_the_cause() {
    let mut mesh = sector_mesh(11, 11);
    // A third triangle on edge (0, 1) in the same direction as an existing one.
    let extra = mesh.positions.len() as u32;
    mesh.positions.push([0.0, -150.0, -40.0]);
    mesh.chart.as_mut().unwrap().push([-0.6, -45.0]);
    mesh.triangles.push([0, 1, extra]);
    let err = decimate(&mesh, &DecimateParams::default()).unwrap_err().to_string();
    assert!(err.contains("decimation input") && err.contains("directed edge"), "{err}");
}
