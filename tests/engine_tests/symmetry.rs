//! Mirror symmetry of the shipped expressions graph: the phantom is symmetric about its
//! midsagittal plane, the scan grid about φ = 0 (odd n_angles) and the prism mesh under
//! `mirror_diagonals`, and the default muscles are mirror images; so every bilateral action unit
//! must move mirrored skin vertices by mirrored displacements.

use super::common::{copy_shipped_graph, run_graph};
use faceflow::catalog::Catalog;
use faceflow::exec::Engine;
use faceflow::graph::load;
use faceflow::port::{hex, Data};

#[test]
fn bilateral_action_units_on_the_symmetric_phantom_are_mirror_symmetric() {
    let dir = tempfile::tempdir().unwrap();
    let g = copy_shipped_graph(dir.path(), "expressions.ron", &["tissues_phantom.ron", "muscles_phantom.ron"]);
    let mut engine = Engine::new(None);
    let (r, _) = run_graph(&load(&g, &Catalog::standard()).unwrap(), &mut engine, 2);
    assert!(r.ok(), "{:?}", r.failures());
    let h = r.hashes["basis"]["basis"];
    let Data::FieldBasis(b) = &*engine.memory.value(&hex(&h)).unwrap() else { panic!("not a basis") };

    // Mirror partner of every skin vertex: the vertex at (−x, y, z), to 1e-6 mm.
    let key = |p: [f64; 3]| [(p[0] * 1e4).round() as i64, (p[1] * 1e4).round() as i64, (p[2] * 1e4).round() as i64];
    let index: std::collections::HashMap<[i64; 3], usize> =
        b.rest_mm.iter().enumerate().map(|(i, p)| (key(*p), i)).collect();
    let partner: Vec<Option<usize>> = b.rest_mm.iter().map(|p| index.get(&key([-p[0], p[1], p[2]])).copied()).collect();
    let paired = partner.iter().filter(|p| p.is_some()).count();
    eprintln!("{paired} of {} skin vertices have a mirror partner", b.n_vertices());
    assert_eq!(paired, b.n_vertices(), "the symmetric scan grid must pair every vertex");

    let mut worst = 0.0f64;
    // Every action unit of the default FACS table: bilateral pairs, midline muscles (procerus,
    // mentalis, orbicularis oris) and the jaw rotation.
    for (k, au) in b.names.iter().enumerate() {
        let f = b.field(k);
        let max = f.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let mut err = 0.0f64;
        for (i, j) in partner.iter().enumerate() {
            let j = j.expect("paired");
            let (a, m) = (&f[3 * i..3 * i + 3], &f[3 * j..3 * j + 3]);
            err = err.max((a[0] + m[0]).abs()).max((a[1] - m[1]).abs()).max((a[2] - m[2]).abs());
        }
        eprintln!("{au}: mirror error {err:.3e} mm of max {max:.3} mm");
        assert!(max > 0.01, "{au} barely moves the skin");
        worst = worst.max(err / max);
    }
    // Round-off of the scan (sin of ±φ, trilinear sampling at ±x) and of the sparse LU (measured
    // ≤ 1e-13 relative): far below the 2–19 % a one-diagonal triangulation gave.
    assert!(worst < 1e-6, "mirror asymmetry {worst:e} of the field maximum");
}
