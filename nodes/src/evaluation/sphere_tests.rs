//! Error volume between concentric spheres, against the analytic shell-sector volume.

use super::tests::icosphere;
use super::*;
use crate::HeightField;
use std::f64::consts::PI;

/// Cylindrical height field of a sphere of radius `r` centred on the axis at height `zc`:
/// ρ(φ, z) = √(r² − (z − zc)²), on 181 angles over [−90°, 90°] and z from zc − 30 to zc + 30.
fn sphere_field(r: f64, zc: f64) -> HeightField {
    let (n_phi, n_z) = (181, 61);
    let mut h = HeightField {
        n_phi,
        n_z,
        phi0_rad: -PI / 2.0,
        dphi_rad: PI / 180.0,
        z0_mm: zc - 30.0,
        dz_mm: 1.0,
        axis_xy_mm: [2.0, -3.0],
        r_mm: vec![],
    };
    for s in 0..n_z {
        let dz = h.z(s) - zc;
        h.r_mm.extend(std::iter::repeat_n((r * r - dz * dz).sqrt(), n_phi));
    }
    h
}

/// In cylindrical coordinates the region between the spheres over φ ∈ [φ₀, φ₁], z ∈ [z₀, z₁]
/// (|z| < R₁) is ∫∫ ½(ρ₂² − ρ₁²) dφ dz = ½ Δφ (R₂² − R₁²) H: the z² terms cancel.
fn analytic(r1: f64, r2: f64) -> f64 {
    0.5 * PI * (r2 * r2 - r1 * r1) * 60.0
}

#[test]
fn concentric_spheres_give_the_analytic_sector_volume() {
    let (r1, r2) = (40.0, 43.0);
    let v = error_volume(&sphere_field(r1, 5.0), &sphere_field(r2, 5.0)).unwrap();
    let exact = analytic(r1, r2);
    let rel = (v.volume_mm3 - exact).abs() / exact;
    eprintln!("sampled spheres: {:.3} mm³ vs {exact:.3} mm³ (rel {rel:.2e})", v.volume_mm3);
    assert!(rel < 1e-3, "{} vs {exact}", v.volume_mm3);
    assert!((v.signed_volume_mm3 - v.volume_mm3).abs() < 1e-9 * exact);
    // Radial gaps √(R₂² − z²) − √(R₁² − z²) grow from 3 mm at the equator to 4.348 mm at |z| = 30.
    let gap_max = (r2 * r2 - 900.0f64).sqrt() - (r1 * r1 - 900.0f64).sqrt();
    assert!((v.max_abs_mm - gap_max).abs() < 1e-9 && v.mean_abs_mm > 3.0 && v.within_2mm == 0.0, "{v:?}");
}

#[test]
fn scan_converted_icospheres_give_the_analytic_sector_volume() {
    // Mesh spheres (level-5 icospheres, chord error ≈ 0.04 mm) brought onto the grids by scan
    // conversion: their inscribed polyhedra shrink both radii by the same factor, so the
    // volume is off by about twice the relative chord error.
    let (r1, r2, c) = (40.0, 43.0, [2.0, -3.0, 5.0]);
    let grid = sphere_field(1.0e3, 5.0);
    let pred = heightfield_from_mesh(&icosphere(c, r1, 5), &grid).unwrap();
    let post = heightfield_from_mesh(&icosphere(c, r2, 5), &grid).unwrap();
    let v = error_volume(&pred, &post).unwrap();
    let exact = analytic(r1, r2);
    let rel = (v.volume_mm3 - exact).abs() / exact;
    eprintln!("icospheres: {:.3} mm³ vs {exact:.3} mm³ (rel {rel:.2e})", v.volume_mm3);
    assert!(rel < 0.01, "{} vs {exact}", v.volume_mm3);
}

#[test]
fn spheres_that_do_not_overlap_on_the_grid_are_rejected() {
    let grid = sphere_field(1.0e3, 5.0);
    let a = heightfield_from_mesh(&icosphere([2.0, -3.0, 5.0], 40.0, 3), &grid).unwrap();
    // A sphere far above the grid covers no sample at all.
    let e = heightfield_from_mesh(&icosphere([2.0, -3.0, 200.0], 40.0, 3), &grid).unwrap_err();
    assert!(e.to_string().contains("covers no sample"), "{e}");
    // Two caps on disjoint z ranges of one grid share no sample.
    let mut low = a.clone();
    let mut high = a;
    for s in 0..low.n_z {
        for k in 0..low.n_phi {
            let i = k + low.n_phi * s;
            if s < 30 {
                high.r_mm[i] = f64::NAN;
            } else {
                low.r_mm[i] = f64::NAN;
            }
        }
    }
    assert!(error_volume(&low, &high).unwrap_err().to_string().contains("do not overlap"));
}
