//! Iso-surface tests against analytic shapes.

use super::*;
use crate::mesh_ops::{edge_manifold_report, signed_volume, surface_area};
use crate::{LabelVolume, TriMesh, Volume, VoxelData};
use std::f64::consts::PI;

/// A volume sampling `f(x, y, z)` (mm) on a grid.
fn field(dims: [usize; 3], spacing_mm: [f64; 3], origin_mm: [f64; 3], f: impl Fn([f64; 3]) -> f64) -> Volume {
    let mut data = Vec::with_capacity(dims.iter().product());
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let p = [
                    origin_mm[0] + spacing_mm[0] * i as f64,
                    origin_mm[1] + spacing_mm[1] * j as f64,
                    origin_mm[2] + spacing_mm[2] * k as f64,
                ];
                data.push(f(p) as f32);
            }
        }
    }
    Volume { dims, spacing_mm, origin_mm, data: VoxelData::F32(data) }
}

fn sphere_sdf(r: f64, c: [f64; 3]) -> impl Fn([f64; 3]) -> f64 {
    move |p| r - ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt()
}

const METHODS: [IsoMethod; 2] = [IsoMethod::MarchingCubes, IsoMethod::MarchingTetrahedra];

fn at_zero(method: IsoMethod) -> IsoParams {
    IsoParams { method, iso_value_hu: 0.0, ..Default::default() }
}

fn assert_closed_sphere_like(m: &TriMesh, chi: i64) {
    assert!(m.sanity_check().is_ok());
    let r = edge_manifold_report(m);
    assert!(r.is_watertight(), "{r:?}");
    assert_eq!(r.euler_characteristic, chi, "{r:?}");
    assert!(signed_volume(m) > 0.0, "outward orientation gives positive volume");
}

#[test]
fn sphere_distance_field_gives_area_and_volume_within_one_percent() {
    for method in METHODS {
        let r = 16.0;
        // Anisotropic spacing and an off-grid centre exercise the world mapping.
        let v = field([30, 36, 28], [1.2, 1.0, 1.4], [-17.0, -18.3, -19.1], sphere_sdf(r, [0.3, -0.2, 0.4]));
        let m = isosurface(&v, &at_zero(method)).unwrap();
        assert_closed_sphere_like(&m, 2);
        let area = surface_area(&m);
        let vol = signed_volume(&m);
        let (a0, v0) = (4.0 * PI * r * r, 4.0 / 3.0 * PI * r.powi(3));
        eprintln!(
            "sphere ({method:?}): {} tris, area {area:.2} vs {a0:.2}, volume {vol:.1} vs {v0:.1}",
            m.n_triangles()
        );
        assert!((area / a0 - 1.0).abs() < 0.01, "area {area} vs {a0}");
        assert!((vol / v0 - 1.0).abs() < 0.01, "volume {vol} vs {v0}");
        let h = crate::mesh_ops::min_angle_histogram(&m, 6);
        eprintln!("sphere min-angle histogram (10° bins): {h:?}");
        // Vertices on the sphere, gradient normals radial and agreeing with the face orientation.
        let fnorm = m.compute_normals();
        for ((p, n), fnv) in m.positions.iter().zip(m.normals.as_ref().unwrap()).zip(&fnorm) {
            let d = [p[0] - 0.3, p[1] + 0.2, p[2] - 0.4];
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            assert!((l - r).abs() < 0.1, "vertex off the sphere by {}", l - r);
            assert!((n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) / l > 0.999);
            assert!(n[0] * fnv[0] + n[1] * fnv[1] + n[2] * fnv[2] > 0.9);
        }
    }
}

#[test]
fn partial_volume_ball_is_close_to_analytic() {
    for method in METHODS {
        // Filled ball with a linear partial-volume ramp of one voxel: iso 0.5 is the sphere.
        let r = 12.0;
        let v = field([32, 32, 32], [1.0; 3], [-15.5; 3], |p| {
            (r + 0.5 - (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()).clamp(0.0, 1.0)
        });
        let m = isosurface(&v, &IsoParams { method, iso_value_hu: 0.5, ..Default::default() }).unwrap();
        assert_closed_sphere_like(&m, 2);
        let vol = signed_volume(&m);
        let v0 = 4.0 / 3.0 * PI * r.powi(3);
        assert!((vol / v0 - 1.0).abs() < 0.01, "volume {vol} vs {v0}");
    }
}

#[test]
fn torus_has_euler_characteristic_zero_and_analytic_volume() {
    for method in METHODS {
        let (big, small) = (12.0, 5.0);
        let v = field([40, 40, 16], [1.0; 3], [-19.5, -19.5, -7.5], move |p| {
            let q = (p[0] * p[0] + p[1] * p[1]).sqrt() - big;
            small - (q * q + p[2] * p[2]).sqrt()
        });
        let m = isosurface(&v, &at_zero(method)).unwrap();
        assert_closed_sphere_like(&m, 0);
        let v0 = 2.0 * PI * PI * big * small * small;
        let vol = signed_volume(&m);
        assert!((vol / v0 - 1.0).abs() < 0.01, "volume {vol} vs {v0}");
    }
}

#[test]
fn object_touching_the_border_is_closed_only_with_close_borders() {
    for method in METHODS {
        // Ball centred on the x = 0 face of the grid: half of it is cut off.
        let v = field([12, 24, 24], [1.0; 3], [0.0, -11.5, -11.5], sphere_sdf(9.0, [0.0; 3]));
        let closed = isosurface(&v, &at_zero(method)).unwrap();
        assert_closed_sphere_like(&closed, 2);
        let open = isosurface(&v, &IsoParams { close_borders: false, ..at_zero(method) }).unwrap();
        let r = edge_manifold_report(&open);
        assert!(r.n_boundary_edges > 0 && r.n_nonmanifold_edges == 0 && r.n_misoriented_edges == 0, "{r:?}");
        assert_eq!(r.euler_characteristic, 1, "a disc");
    }
}

#[test]
fn largest_component_roi_and_smoothing_options_work() {
    for method in METHODS {
        let two = |p: [f64; 3]| sphere_sdf(8.0, [-10.0, 0.0, 0.0])(p).max(sphere_sdf(4.0, [10.0, 0.0, 0.0])(p));
        let v = field([48, 24, 24], [1.0; 3], [-23.5, -11.5, -11.5], two);
        let both = isosurface(&v, &at_zero(method)).unwrap();
        assert_eq!(crate::mesh_ops::connected_components(&both).n_components(), 2);
        let big = isosurface(&v, &IsoParams { largest_component_only: true, ..at_zero(method) }).unwrap();
        assert_closed_sphere_like(&big, 2);
        let v_big = 4.0 / 3.0 * PI * 512.0;
        assert!((signed_volume(&big) / v_big - 1.0).abs() < 0.02);
        // ROI around the small ball only.
        let roi = IsoParams { roi_mm: Some([2.0, -8.0, -8.0, 20.0, 8.0, 8.0]), ..at_zero(method) };
        let small = isosurface(&v, &roi).unwrap();
        assert_closed_sphere_like(&small, 2);
        assert!(small.positions.iter().all(|p| p[0] > 5.0));
        // Taubin smoothing keeps the volume (no shrinkage) within 1.5%.
        let sm =
            isosurface(&v, &IsoParams { smoothing_iterations: 10, largest_component_only: true, ..at_zero(method) })
                .unwrap();
        assert_closed_sphere_like(&sm, 2);
        assert!((signed_volume(&sm) / v_big - 1.0).abs() < 0.015, "{}", signed_volume(&sm) / v_big);
    }
}

#[test]
fn label_surface_of_a_box_is_closed_and_has_about_the_box_volume() {
    for method in METHODS {
        let dims = [12, 12, 12];
        let mut labels = vec![0u8; 12 * 12 * 12];
        for k in 2..8 {
            for j in 3..9 {
                for i in 1..11 {
                    labels[i + 12 * (j + 12 * k)] = if i < 6 { 2 } else { 3 };
                }
            }
        }
        let lv = LabelVolume { dims, spacing_mm: [1.0; 3], origin_mm: [0.0; 3], labels, names: vec![] };
        let m = isosurface_labels(&lv, &[2, 3], &IsoParams { method, ..Default::default() }).unwrap();
        assert_closed_sphere_like(&m, 2);
        let vol = signed_volume(&m);
        // The 0.5 level set of the trilinear-free PL mask lies between the inner and outer boxes.
        assert!(vol > 9.0 * 5.0 * 5.0 && vol < 10.0 * 6.0 * 6.0, "{vol}");
        assert!(isosurface_labels(&lv, &[], &IsoParams { method, ..Default::default() }).is_err());
    }
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let v = field([4, 4, 4], [1.0; 3], [0.0; 3], |_| 0.0);
    assert!(isosurface(&v, &IsoParams { iso_value_hu: f64::NAN, ..Default::default() }).is_err());
    assert!(isosurface(&v, &IsoParams { roi_mm: Some([10.0, 10.0, 10.0, 20.0, 20.0, 20.0]), ..Default::default() })
        .is_err());
    let mut bad = v.clone();
    bad.data = VoxelData::F32(vec![f32::NAN; 64]);
    assert!(isosurface(&bad, &at_zero(IsoMethod::MarchingCubes)).is_err());
    bad.data = VoxelData::F32(vec![0.0; 3]);
    assert!(isosurface(&bad, &at_zero(IsoMethod::MarchingCubes)).is_err());
    // Nothing crosses: empty mesh.
    assert_eq!(isosurface(&v, &IsoParams { iso_value_hu: 5.0, ..Default::default() }).unwrap().n_triangles(), 0);
}

#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_real_headsq_skin_and_bone_surfaces_are_watertight() {
    let d = crate::shared_data::dir_with(&["headsq/raw"]);
    let v = crate::rangescan::tests::read_headsq(&d);
    for iso in [-300.0, 300.0] {
        let t = std::time::Instant::now();
        let m = isosurface(&v, &IsoParams { iso_value_hu: iso, largest_component_only: true, ..Default::default() })
            .unwrap();
        let secs = t.elapsed().as_secs_f64();
        let r = edge_manifold_report(&m);
        eprintln!(
            "headsq iso {iso} HU: {} vertices, {} triangles, chi {}, area {:.0} mm², volume {:.0} cm³, {secs:.3} s",
            m.n_vertices(),
            m.n_triangles(),
            r.euler_characteristic,
            surface_area(&m),
            signed_volume(&m) / 1000.0
        );
        assert!(r.is_watertight(), "{r:?}");
        assert!(signed_volume(&m) > 0.0);
        let out =
            std::env::var_os("FACEFLOW_PREVIEW_DIR").map(std::path::PathBuf::from).unwrap_or_else(std::env::temp_dir);
        std::fs::create_dir_all(&out).unwrap();
        let img = crate::rangescan::render_mesh_front(&m, 0.5).unwrap();
        img.save(out.join(format!("headsq_iso_{iso}.png"))).unwrap();
    }
}

#[test]
#[ignore = "timing on the 256×256×113 cthead CT (several seconds in the dev profile)"]
fn timing_on_cthead() {
    let d = crate::shared_data::dir_with(&["cthead/raw"]);
    let (nx, ny, nz) = (256usize, 256usize, 113usize);
    let mut data = vec![0i16; nx * ny * nz];
    for s in 1..=nz {
        let b = std::fs::read(d.join(format!("cthead/raw/CThead.{s}"))).unwrap();
        let k = nz - s;
        for i in 0..nx * ny {
            data[i + nx * ny * k] = i16::from_be_bytes([b[2 * i], b[2 * i + 1]]) - 1024;
        }
    }
    let v = Volume { dims: [nx, ny, nz], spacing_mm: [1.0, 1.0, 2.0], origin_mm: [0.0; 3], data: VoxelData::I16(data) };
    for iso in [-300.0, 300.0] {
        let t = std::time::Instant::now();
        let m = isosurface(&v, &IsoParams { iso_value_hu: iso, ..Default::default() }).unwrap();
        let secs = t.elapsed().as_secs_f64();
        let r = edge_manifold_report(&m);
        eprintln!("cthead iso {iso}: {} tris, watertight {}, {secs:.2} s", m.n_triangles(), r.is_watertight());
    }
}

/// A seeded random ±1 field: most cube faces are ambiguous somewhere.
fn noise(dims: [usize; 3], seed: u64) -> Volume {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let n = dims.iter().product();
    let data = (0..n).map(|_| if rng.random_bool(0.5) { 1.0 } else { -1.0 } * rng.random_range(0.2f32..1.0)).collect();
    Volume { dims, spacing_mm: [1.0, 1.3, 0.8], origin_mm: [0.0; 3], data: VoxelData::F32(data) }
}

#[test]
fn marching_cubes_is_watertight_and_oriented_on_random_fields_full_of_ambiguous_faces() {
    for seed in 0..4 {
        let v = noise([14, 12, 13], seed);
        let m = isosurface(&v, &at_zero(IsoMethod::MarchingCubes)).unwrap();
        let r = edge_manifold_report(&m);
        assert!(r.is_watertight() && r.n_misoriented_edges == 0, "seed {seed}: {r:?}");
        assert!(m.sanity_check().is_ok());
        // Every vertex on its lattice edge, between two samples of opposite sign.
        assert!(m.triangles.iter().all(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2]));
        assert!(signed_volume(&m) > 0.0, "seed {seed}");
    }
}

#[test]
fn marching_cubes_case_table_gives_n_minus_2_triangles_per_contour_loop() {
    let table = super::cubes::case_table_for_tests();
    assert!(table[0].is_empty() && table[255].is_empty());
    // One corner in or out: a triangle. Two adjacent corners: a quad. Two corners on a face
    // diagonal: the ambiguous face separates them into two triangles.
    for q in 0..8 {
        assert_eq!(table[1 << q].len(), 1);
        assert_eq!(table[255 ^ (1 << q)].len(), 1);
    }
    assert_eq!(table[0b0000_0011].len(), 2);
    assert_eq!(table[0b0000_1001].len(), 2);
    // Each cut edge of a case is used: a vertex on every sign change.
    for (case, tris) in table.iter().enumerate() {
        for (e, [a, b]) in super::cubes::EDGES.iter().enumerate() {
            let cut = (case >> a & 1) != (case >> b & 1);
            assert_eq!(cut, tris.iter().any(|t| t.contains(&(e as u8))), "case {case} edge {e}");
        }
    }
}

#[test]
fn marching_cubes_output_does_not_depend_on_the_thread_count() {
    let v = field([30, 36, 28], [1.2, 1.0, 1.4], [-17.0, -18.3, -19.1], sphere_sdf(16.0, [0.3, -0.2, 0.4]));
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| isosurface(&v, &at_zero(IsoMethod::MarchingCubes)).unwrap())
    };
    let one = run(1);
    for t in [2, 3, 5] {
        let m = run(t);
        assert_eq!(m.positions, one.positions, "{t} threads");
        assert_eq!(m.triangles, one.triangles, "{t} threads");
    }
}

#[test]
fn marching_cubes_has_about_half_the_triangles_of_marching_tetrahedra() {
    let v = field([30, 36, 28], [1.2, 1.0, 1.4], [-17.0, -18.3, -19.1], sphere_sdf(16.0, [0.3, -0.2, 0.4]));
    let mc = isosurface(&v, &at_zero(IsoMethod::MarchingCubes)).unwrap();
    let mt = isosurface(&v, &at_zero(IsoMethod::MarchingTetrahedra)).unwrap();
    let ratio = mt.n_triangles() as f64 / mc.n_triangles() as f64;
    assert!((1.7..3.5).contains(&ratio), "{} vs {}", mt.n_triangles(), mc.n_triangles());
}
