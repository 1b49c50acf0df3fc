//! Tests of the evaluation measures against analytic answers.

use super::*;
use crate::{HeightField, TriMesh};
use std::collections::HashMap;
use std::f64::consts::{PI, TAU};

/// A height field with radius `r(φ, z)` on `n_phi × n_z` samples.
fn field(n_phi: usize, n_z: usize, phi0: f64, dphi: f64, z0: f64, dz: f64, r: impl Fn(f64, f64) -> f64) -> HeightField {
    let mut h = HeightField {
        n_phi,
        n_z,
        phi0_rad: phi0,
        dphi_rad: dphi,
        z0_mm: z0,
        dz_mm: dz,
        axis_xy_mm: [1.5, -2.0],
        r_mm: vec![],
    };
    for s in 0..n_z {
        for a in 0..n_phi {
            h.r_mm.push(r(h.phi(a), h.z(s)));
        }
    }
    h
}

/// Full circle of 360 angles, z from 0 to 40 mm in 41 slices.
fn full(r: impl Fn(f64, f64) -> f64) -> HeightField {
    field(360, 41, -PI, TAU / 360.0, 0.0, 1.0, r)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn coaxial_cylinders_give_the_exact_shell_volume() {
    let (pred, post) = (full(|_, _| 50.0), full(|_, _| 53.0));
    let v = error_volume(&pred, &post).unwrap();
    let exact = PI * (53.0f64.powi(2) - 50.0f64.powi(2)) * 40.0;
    assert!(rel(v.volume_mm3, exact) < 1e-12, "{} vs {exact}", v.volume_mm3);
    assert!(rel(v.signed_volume_mm3, exact) < 1e-12);
    assert_eq!(v.cells, 360 * 40);
    assert_eq!(v.samples, 360 * 41);
    assert!(rel(v.area_mm2, TAU * 50.0 * 40.0) < 1e-12);
    assert!(rel(v.mean_thickness_mm(), exact / (TAU * 50.0 * 40.0)) < 1e-12);
    for x in [v.mean_abs_mm, v.median_abs_mm, v.p95_abs_mm, v.max_abs_mm, v.rms_mm, v.mean_signed_mm] {
        assert!((x - 3.0).abs() < 1e-12);
    }
    assert_eq!((v.within_1mm, v.within_2mm), (0.0, 0.0));
    // Swapping the roles flips the sign only.
    let w = error_volume(&post, &pred).unwrap();
    assert!(rel(w.volume_mm3, exact) < 1e-12 && rel(-w.signed_volume_mm3, exact) < 1e-12);
    assert!((w.mean_signed_mm + 3.0).abs() < 1e-12);
}

#[test]
fn a_sector_without_seam_counts_only_its_span() {
    // 91 angles over 90°: 90 cells, no wrap-around.
    let (dphi, z) = (PI / 180.0, 40.0 / 17.0);
    let pred = field(91, 18, -PI / 4.0, dphi, 5.0, z, |_, _| 50.0);
    let post = field(91, 18, -PI / 4.0, dphi, 5.0, z, |_, _| 48.0);
    let v = error_volume(&pred, &post).unwrap();
    let exact = 0.5 * (50.0f64.powi(2) - 48.0f64.powi(2)) * (PI / 2.0) * 40.0;
    assert!(rel(v.volume_mm3, exact) < 1e-12);
    assert!(rel(-v.signed_volume_mm3, exact) < 1e-12);
}

#[test]
fn crossing_surfaces_sum_absolute_volumes() {
    // ρ' = 50, ρ'' = 50 + t with t = 0.1·(z − 20.3): the surfaces cross at z = 20.3 inside a
    // cell (dz = 40/39 mm). With dz·dt = 10 mm per unit t,
    // V = 2π·½·10·(∫_a^0 −(100t + t²) dt + ∫_0^b (100t + t²) dt), a = −2.03, b = 1.97.
    let dz = 40.0 / 39.0;
    let pred = field(360, 40, 0.0, TAU / 360.0, 0.0, dz, |_, _| 50.0);
    let post = field(360, 40, 0.0, TAU / 360.0, 0.0, dz, |_, z| 50.0 + 0.1 * (z - 20.3));
    let v = error_volume(&pred, &post).unwrap();
    let (a, b) = (-2.03f64, 1.97f64);
    let prim = |t: f64| 50.0 * t * t + t.powi(3) / 3.0;
    let exact = TAU * 0.5 * 10.0 * (prim(a) + prim(b));
    let exact_signed = TAU * 0.5 * 10.0 * (prim(b) - prim(a));
    assert!(rel(v.volume_mm3, exact) < 1e-5, "{} vs {exact}", v.volume_mm3);
    assert!(rel(v.signed_volume_mm3, exact_signed) < 1e-9, "{} vs {exact_signed}", v.signed_volume_mm3);
    // The one-point closed form without splitting would lose the cancelling part of the
    // crossing cell; the split keeps the error far below it.
    assert!(v.volume_mm3 > v.signed_volume_mm3.abs());
}

#[test]
fn distance_statistics_and_shares() {
    // e = 0.1·s mm on slice s = 0..=40, the same count per slice.
    let pred = full(|_, _| 60.0);
    let post = full(|_, z| 60.0 + 0.1 * z);
    let v = error_volume(&pred, &post).unwrap();
    assert!((v.mean_abs_mm - 2.0).abs() < 1e-9);
    assert!((v.median_abs_mm - 2.0).abs() < 1e-9);
    assert!((v.max_abs_mm - 4.0).abs() < 1e-9);
    assert!((v.within_1mm - 11.0 / 41.0).abs() < 1e-12, "{}", v.within_1mm);
    assert!((v.within_2mm - 21.0 / 41.0).abs() < 1e-12);
    // p95 over 41 equally filled levels: position 0.95·(N − 1) in the sorted list.
    let n = 360 * 41;
    let x = 0.95 * (n - 1) as f64;
    let level = |i: usize| (i / 360) as f64 * 0.1;
    let want = level(x.floor() as usize) + x.fract() * (level(x.floor() as usize + 1) - level(x.floor() as usize));
    assert!((v.p95_abs_mm - want).abs() < 1e-9, "{} vs {want}", v.p95_abs_mm);
    let rms = ((0..=40).map(|s| (0.1 * s as f64).powi(2)).sum::<f64>() / 41.0).sqrt();
    assert!((v.rms_mm - rms).abs() < 1e-9);
    // Volume: ∫ ½((60 + t)² − 60²) over the shell, t = 0.1 z, exact for linear ρ''.
    let exact = TAU * 0.5 * (60.0 * 0.1 * 40.0f64.powi(2) + 0.01 * 40.0f64.powi(3) / 3.0);
    assert!(rel(v.volume_mm3, exact) < 1e-12);
}

#[test]
fn missing_samples_are_skipped() {
    let pred = full(|_, _| 50.0);
    let post = full(|_, z| if z > 20.0 { f64::NAN } else { 53.0 });
    let v = error_volume(&pred, &post).unwrap();
    let exact = PI * (53.0f64.powi(2) - 50.0f64.powi(2)) * 20.0;
    assert!(rel(v.volume_mm3, exact) < 1e-12);
    assert_eq!(v.samples, 360 * 21);
    assert_eq!(v.cells, 360 * 20);
}

#[test]
fn disjoint_or_mismatched_fields_are_rejected() {
    let pred = full(|_, z| if z < 20.0 { 50.0 } else { f64::NAN });
    let post = full(|_, z| if z < 20.0 { f64::NAN } else { 50.0 });
    let e = error_volume(&pred, &post).unwrap_err().to_string();
    assert!(e.contains("do not overlap"), "{e}");
    assert!(error_map(&pred, &post, &ErrorMapParams::default()).unwrap_err().to_string().contains("do not overlap"));

    let a = full(|_, _| 50.0);
    let b = field(180, 41, -PI, TAU / 180.0, 0.0, 1.0, |_, _| 50.0);
    let e = error_volume(&a, &b).unwrap_err().to_string();
    assert!(e.contains("n_phi 360 vs 180") && e.contains("dphi_rad"), "{e}");
    let mut c = a.clone();
    c.axis_xy_mm[1] += 0.5;
    c.z0_mm = 1.0;
    let e = error_volume(&a, &c).unwrap_err().to_string();
    assert!(e.contains("axis_y_mm") && e.contains("z0_mm") && !e.contains("n_phi"), "{e}");
    let mut d = a.clone();
    d.r_mm.pop();
    assert!(error_volume(&a, &d).unwrap_err().to_string().contains("samples for its"));
}

#[test]
fn error_colours_follow_the_thesis() {
    assert_eq!(error_color(0.0, 3.0), [0, 0, 255]);
    assert_eq!(error_color(3.0, 3.0), [255, 0, 0]);
    assert_eq!(error_color(7.0, 3.0), [255, 0, 0]);
    assert_eq!(error_color(-4.0, 3.0), [0, 255, 0]);
    assert_eq!(error_color(1.5, 3.0), [128, 0, 128]);
    assert_eq!(error_color(-1.5, 3.0), [0, 128, 128]);
    assert_eq!(error_color(f64::NAN, 3.0), [0, 0, 0]);
    assert!(ErrorMapParams { saturation_mm: 0.0, ..Default::default() }.validate().is_err());
}

#[test]
fn error_map_image_and_mesh() {
    // e = z/10 − 2 mm: green at the bottom, blue in the middle, red at the top; one hole.
    let pred = full(|_, _| 50.0);
    let mut post = full(|_, z| 48.0 + 0.1 * z);
    post.r_mm[7 + 360 * 3] = f64::NAN;
    let p = ErrorMapParams::default();
    let (mesh, map) = error_mesh(&pred, &post, &p).unwrap();
    let img = map.to_image();
    assert_eq!((img.width(), img.height()), (360, 41));
    assert_eq!(img.get_pixel(0, 0).0, error_color(2.0, 3.0), "top row = highest z");
    assert_eq!(img.get_pixel(0, 40).0, error_color(-2.0, 3.0));
    assert_eq!(img.get_pixel(0, 20).0, [0, 0, 255]);
    assert_eq!(img.get_pixel(7, 40 - 3).0, [0, 0, 0]);
    // The mesh is the prediction's, seam closed (361 columns), every vertex coloured.
    assert_eq!(mesh.n_vertices(), 361 * 41);
    mesh.sanity_check().unwrap();
    let colors = mesh.colors.as_ref().unwrap();
    let err = &mesh.attributes["error_mm"];
    let chart = mesh.chart.as_ref().unwrap();
    let mut black = 0;
    for i in 0..mesh.n_vertices() {
        let z = chart[i][1];
        if err[i].is_nan() {
            black += 1;
            assert_eq!(colors[i], [0, 0, 0]);
            assert!((z - 3.0).abs() < 1e-9);
        } else {
            assert!((err[i] - (0.1 * z - 2.0)).abs() < 1e-9);
            assert_eq!(colors[i], error_color(err[i], 3.0));
        }
    }
    assert_eq!(black, 1);
    let (red, green, near, n) = map.shares();
    assert_eq!(n, 360 * 41 - 1);
    assert_eq!((red, green), (0.0, 0.0));
    assert!(near > 0.0);
    let dir = std::env::temp_dir().join(format!("faceflow-errmap-{}", std::process::id()));
    let path = dir.join("map.png");
    map.write_png(&path).unwrap();
    assert!(path.exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// Icosphere of radius `r` about `c`, `levels` subdivisions (vertices on the sphere).
pub(super) fn icosphere(c: [f64; 3], r: f64, levels: usize) -> TriMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<[f64; 3]> = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let unit = |p: [f64; 3]| {
        let l = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        p.map(|x| x / l)
    };
    v = v.into_iter().map(unit).collect();
    for _ in 0..levels {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut nf = vec![];
        for tri in &f {
            let mut m = [0u32; 3];
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                m[k] = *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    let (p, q) = (v[a as usize], v[b as usize]);
                    v.push(unit([(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0, (p[2] + q[2]) / 2.0]));
                    v.len() as u32 - 1
                });
            }
            nf.extend([[tri[0], m[0], m[2]], [tri[1], m[1], m[0]], [tri[2], m[2], m[1]], m]);
        }
        f = nf;
    }
    TriMesh::new(v.into_iter().map(|p| [c[0] + r * p[0], c[1] + r * p[1], c[2] + r * p[2]]).collect(), f)
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn sphere_section_through_the_centre_is_a_great_circle() {
    let (c, r) = ([1.0, 2.0, 3.0], 30.0);
    let mesh = icosphere(c, r, 4);
    // Longest edge of the mesh bounds the chord error: sagitta of a chord of length ℓ.
    let lmax = mesh
        .triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
        .map(|(a, b)| dist(mesh.positions[a as usize], mesh.positions[b as usize]))
        .fold(0.0, f64::max);
    let sagitta = r - (r * r - lmax * lmax / 4.0).sqrt();
    // The x-plane contains icosahedron vertices (sections through vertices); the oblique one not.
    for normal in [[1.0, 0.0, 0.0], [1.0, 1.0, 1.0], [0.3, -0.2, 0.9]] {
        let lines = plane_section(&mesh, &Plane { point_mm: c, normal }).unwrap();
        assert_eq!(lines.len(), 1, "{normal:?}");
        let l = &lines[0];
        assert!(l.closed && l.points.len() > 50);
        let plane = Plane { point_mm: c, normal };
        for p in &l.points {
            let d = dist(*p, c);
            assert!(d <= r + 1e-9 && d >= r - sagitta - 1e-9, "{d} (sagitta {sagitta})");
            assert!(plane.signed_distance(*p).unwrap().abs() < 1e-9);
        }
        let len = l.length_mm();
        assert!(rel(len, TAU * r) < 0.01 && len < TAU * r, "{len} vs {}", TAU * r);
    }
    // An off-centre plane: a small circle of radius √(R² − h²).
    let h = 0.6 * r;
    let lines = plane_section(&mesh, &Plane { point_mm: [c[0] + h, c[1], c[2]], normal: [2.0, 0.0, 0.0] }).unwrap();
    assert_eq!(lines.len(), 1);
    assert!(rel(lines[0].length_mm(), TAU * (r * r - h * h).sqrt()) < 0.01);
}

#[test]
fn a_plane_that_misses_is_an_error() {
    let mesh = icosphere([0.0; 3], 10.0, 2);
    let e = plane_section(&mesh, &Plane { point_mm: [25.0, 0.0, 0.0], normal: [1.0, 0.0, 0.0] }).unwrap_err();
    assert!(e.to_string().contains("misses the mesh"), "{e}");
    let e = plane_section(&mesh, &Plane { point_mm: [0.0; 3], normal: [0.0; 3] }).unwrap_err();
    assert!(e.to_string().contains("non-zero"), "{e}");
    assert!(plane_section(&TriMesh::default(), &Plane::default()).unwrap_err().to_string().contains("empty"));
}

#[test]
fn open_surfaces_give_open_polylines() {
    // A 90° cylinder sector of radius 40 about the z axis, cut at z = 10.3: an arc of length 40·π/2
    // (up to the chord error of 1° steps).
    let mut hf = field(91, 21, -PI / 4.0, PI / 180.0, 0.0, 1.0, |_, _| 40.0);
    hf.axis_xy_mm = [0.0, 0.0];
    let mesh = crate::rangescan::heightfield_to_mesh(&hf, &Default::default()).unwrap();
    let lines = plane_section(&mesh, &Plane { point_mm: [0.0, 0.0, 10.3], normal: [0.0, 0.0, 1.0] }).unwrap();
    assert_eq!(lines.len(), 1);
    assert!(!lines[0].closed);
    // One point per grid column and one per cell diagonal.
    assert_eq!(lines[0].points.len(), 91 + 90);
    assert!(rel(lines[0].length_mm(), 40.0 * PI / 2.0) < 1e-4);
    // Mid-sagittal cut of the same sector: the vertical line at φ = 0 (a grid column, so a
    // section through vertices), 20 mm long.
    let lines = plane_section(&mesh, &Plane::default()).unwrap();
    assert_eq!(lines.len(), 1);
    assert!(!lines[0].closed);
    assert!((lines[0].length_mm() - 20.0).abs() < 1e-9, "{}", lines[0].length_mm());
}

#[test]
fn plane_basis_puts_anterior_left_and_superior_up() {
    let (h, v) = Plane::default().basis().unwrap();
    assert_eq!((h, v), ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]));
    let (h, v) = Plane { point_mm: [0.0; 3], normal: [0.0, 0.0, 1.0] }.basis().unwrap();
    assert_eq!(v, [0.0, -1.0, 0.0]);
    assert!(h.iter().zip([-1.0, 0.0, 0.0]).all(|(a, b)| (a - b).abs() < 1e-12));
}

#[test]
fn profile_plot_draws_each_set_in_its_colour() {
    let a = icosphere([0.0; 3], 30.0, 3);
    let b = icosphere([0.0, -5.0, 0.0], 25.0, 3);
    let la = plane_section(&a, &Plane::default()).unwrap();
    let lb = plane_section(&b, &Plane::default()).unwrap();
    let sets = [
        ProfileSet { label: "pre-op".into(), color: [30, 90, 220], lines: &la },
        ProfileSet { label: "post-op".into(), color: [220, 40, 40], lines: &lb },
    ];
    let img = plot_profiles(&sets, &Plane::default(), &ProfilePlotParams::default()).unwrap();
    assert_eq!(img.width(), 800);
    let count = |c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
    assert!(count([30, 90, 220]) > 500 && count([220, 40, 40]) > 500);
    // Equal aspect: the circle of radius 30 is as high as wide in pixels.
    let blue: Vec<(u32, u32)> =
        img.enumerate_pixels().filter(|(_, y, p)| p.0 == [30, 90, 220] && *y > 40).map(|(x, y, _)| (x, y)).collect();
    let (x0, x1) = (blue.iter().map(|p| p.0).min().unwrap(), blue.iter().map(|p| p.0).max().unwrap());
    let (y0, y1) = (blue.iter().map(|p| p.1).min().unwrap(), blue.iter().map(|p| p.1).max().unwrap());
    let (h, v) = Plane::default().basis().unwrap();
    let ext = |axis: [f64; 3]| {
        let c: Vec<f64> = la[0].points.iter().map(|p| p[0] * axis[0] + p[1] * axis[1] + p[2] * axis[2]).collect();
        c.iter().copied().fold(f64::NEG_INFINITY, f64::max) - c.iter().copied().fold(f64::INFINITY, f64::min)
    };
    let (px_ratio, mm_ratio) = ((x1 - x0) as f64 / (y1 - y0) as f64, ext(h) / ext(v));
    assert!((px_ratio - mm_ratio).abs() < 0.01, "{x0}..{x1} × {y0}..{y1}: {px_ratio} vs {mm_ratio}");
    assert!(plot_profiles(&[], &Plane::default(), &ProfilePlotParams::default()).is_err());
}

#[test]
fn scan_conversion_recovers_cylinders_and_spheres() {
    // A 360-angle cylinder mesh onto a 100-angle grid with other z samples: ρ is interpolated
    // linearly in (φ, z), so a cylinder comes back exactly wherever it covers the grid.
    let mut src = full(|_, _| 50.0);
    src.axis_xy_mm = [0.0, 0.0];
    let mesh = crate::rangescan::heightfield_to_mesh(&src, &Default::default()).unwrap();
    let mut grid = field(100, 30, 0.1, TAU / 100.0, -5.0, 1.7, |_, _| 0.0);
    grid.axis_xy_mm = [0.0, 0.0];
    let hf = heightfield_from_mesh(&mesh, &grid).unwrap();
    for s in 0..grid.n_z {
        for a in 0..grid.n_phi {
            let (z, r) = (grid.z(s), hf.r(a, s));
            if (0.0..=40.0).contains(&z) {
                assert!((r - 50.0).abs() < 1e-9, "({a}, {s}): {r}");
            } else {
                assert!(r.is_nan(), "({a}, {s}) at z {z}: {r}");
            }
        }
    }
    // The same cylinder against itself through scan conversion: no error volume.
    let back = heightfield_from_mesh(&mesh, &HeightField { axis_xy_mm: [0.0, 0.0], ..full(|_, _| 0.0) }).unwrap();
    let v = error_volume(&src, &back).unwrap();
    assert!(v.volume_mm3 < 1e-6 && v.samples == 360 * 41, "{v:?}");

    // A closed sphere about a point of the axis: the outer (largest-ρ) layer is the sphere,
    // ρ = √(R² − z²), within the chord error of the mesh.
    let (c, rr) = ([3.0, -4.0, 10.0], 30.0);
    let sphere = icosphere(c, rr, 4);
    let mut g = field(180, 50, -PI, TAU / 180.0, c[2] - 24.5, 1.0, |_, _| 0.0);
    g.axis_xy_mm = [c[0], c[1]];
    let hf = heightfield_from_mesh(&sphere, &g).unwrap();
    for s in 0..g.n_z {
        let want = (rr * rr - (g.z(s) - c[2]).powi(2)).sqrt();
        for a in 0..g.n_phi {
            let r = hf.r(a, s);
            assert!(r <= want + 1e-9 && r > want - 0.15, "({a}, {s}): {r} vs {want}");
        }
    }
    let mut off = g.clone();
    off.z0_mm = 500.0;
    assert!(heightfield_from_mesh(&sphere, &off).unwrap_err().to_string().contains("covers no sample"));
}

#[test]
fn profile_lines_and_error_map_parameters_keep_the_catalog_defaults_and_checks() {
    use crate::decl::{defaults, Declared};
    for (fields, d) in [
        (ProfileLinesParams::fields(), defaults::<ProfileLinesParams>()),
        (ErrorMapParams::fields(), defaults::<ErrorMapParams>()),
    ] {
        let mut names: Vec<&str> = fields.iter().map(|f| f.name).collect();
        names.sort_unstable();
        assert_eq!(names, d.keys().map(String::as_str).collect::<Vec<_>>());
    }
    let p = ProfileLinesParams::default();
    p.validate().unwrap();
    assert_eq!(p.plane(), Plane::default());
    assert_eq!(p.plot(), ProfilePlotParams::default());
    assert_eq!(p.labels, ["pre-op", "predicted", "post-op"]);
    assert_eq!(p.path, std::path::Path::new("out/profiles.png"));
    let e = ProfileLinesParams { normal: [0.0; 3], ..Default::default() }.validate().unwrap_err().to_string();
    assert!(e.contains("`normal`"), "{e}");
    let e = ProfileLinesParams { labels: vec!["a".into(); 4], ..Default::default() }.validate().unwrap_err();
    assert!(e.to_string().contains("`labels`: 4 labels for 3 inputs"), "{e}");
    let m = ErrorMapParams::default();
    assert_eq!((m.saturation_mm, m.path.as_path()), (3.0, std::path::Path::new("out/error_map.png")));
    assert!(Declared::validate(&ErrorMapParams { saturation_mm: -1.0, ..m }).is_err());
}
