use super::*;
use crate::fem::p6::PrismValues;
use crate::fem::quadrature::PrismRule;
use crate::fem::shell::{bottom_and_top_nodes, cylinder_shell, CylinderShellParams};

fn single(nodes: Vec<[f64; 3]>, prism: [u32; 6]) -> PrismMesh {
    PrismMesh { nodes, prisms: vec![prism], youngs_modulus_pa: vec![3000.0], poisson_ratio: vec![0.45] }
}

fn unit_nodes() -> Vec<[f64; 3]> {
    vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]
}

fn mirrored(m: &PrismMesh) -> PrismMesh {
    let mut m = m.clone();
    for p in &mut m.nodes {
        p[0] = -p[0];
    }
    m
}

#[test]
fn det_j_is_linear_in_the_triangle_coordinates_as_the_edge_formula_says() {
    let x = [[0.0, 0.0, 0.0], [2.0, 0.1, 0.0], [0.2, 1.0, 0.3], [0.3, 0.1, 1.5], [2.4, 0.5, 2.0], [0.1, 1.3, 1.1]];
    for at in [[0.2, 0.3, 0.1], [0.6, 0.1, 0.7], [0.05, 0.05, 0.95]] {
        let t = 1.0 - at[0] - at[1];
        let by_edges = at[0] * edge_det(&x, 0, at[2]) + at[1] * edge_det(&x, 1, at[2]) + t * edge_det(&x, 2, at[2]);
        assert!((det_j(&x, at) - by_edges).abs() < 1e-12, "{at:?}");
    }
    // Volume against the quadrature of |det J| in p6 (exact: det J is degree 1 × 2).
    let rule = PrismRule::new(2, 2).unwrap();
    let pv = PrismValues::new(&x, &rule).unwrap();
    assert!((prism_volume_mm3(&x) - pv.volume()).abs() < 1e-13);
}

#[test]
fn a_valid_shell_has_no_inverted_or_degenerate_prisms() {
    let mesh = cylinder_shell(&CylinderShellParams { n_phi: 32, n_layers: 2, n_z: 2, ..Default::default() }).unwrap();
    assert!(inverted_prisms(&mesh, None).unwrap().is_empty());
    assert!(inverted_prisms(&mesh, Some(&vec![[0.3, -0.2, 0.1]; mesh.n_nodes()])).unwrap().is_empty());
    assert!(degenerate_prisms(&mesh, 1.0).unwrap().is_empty());
    assert!(ensure_no_inverted_prisms(&mesh, None).is_ok());
}

#[test]
fn pushing_a_skin_node_through_its_prisms_flags_exactly_those_prisms() {
    let p = CylinderShellParams { n_phi: 32, n_layers: 3, n_z: 3, ..Default::default() };
    let mesh = cylinder_shell(&p).unwrap();
    let (_, outer) = bottom_and_top_nodes(&mesh);
    // An outer node in the middle of the height: 6 top-layer prisms use it.
    let node = *outer.iter().find(|&&i| (mesh.nodes[i as usize][2] - p.height_mm / 3.0).abs() < 1e-9).unwrap();
    let x = mesh.nodes[node as usize];
    let r = x[0].hypot(x[1]);
    let push = 1.5 * (p.r_outer_mm - p.r_inner_mm) / p.n_layers as f64;
    let mut u = vec![[0.0; 3]; mesh.n_nodes()];
    u[node as usize] = [-push * x[0] / r, -push * x[1] / r, 0.0];
    let flagged = inverted_prisms(&mesh, Some(&u)).unwrap();
    let got: Vec<usize> = flagged.iter().map(|f| f.prism).collect();
    let expected: Vec<usize> = (0..mesh.n_prisms()).filter(|&e| mesh.prisms[e].contains(&node)).collect();
    assert_eq!(expected.len(), 6);
    assert_eq!(got, expected);
    assert!(flagged.iter().all(|f| f.min_det_j < 0.0 && f.displaced));
    let msg = describe(&flagged, 2);
    eprintln!("{msg}");
    assert!(msg.starts_with("6 prisms invert under the displacement: prism "), "{msg}");
    assert!(msg.ends_with("; and 4 more"), "{msg}");
    let err = ensure_no_inverted_prisms(&mesh, Some(&u)).unwrap_err().to_string();
    assert!(err.contains(&format!("prism {}", expected[0])), "{err}");
    // A push of half the layer thickness keeps every prism valid.
    u[node as usize] = u[node as usize].map(|c| c / 3.0);
    assert!(inverted_prisms(&mesh, Some(&u)).unwrap().is_empty());
}

#[test]
fn collapsed_prisms_are_accepted_and_their_mirror_images_are_flagged() {
    // Pyramid: edge 2 collapsed (node 2 on both triangles); volume 1/2 − 1/6.
    let pyramid = single(unit_nodes(), [0, 1, 2, 3, 4, 2]);
    let x = pyramid.prisms[0].map(|i| pyramid.nodes[i as usize]);
    assert!((prism_volume_mm3(&x) - 1.0 / 3.0).abs() < 1e-15);
    assert!(inverted_prisms(&pyramid, None).unwrap().is_empty());
    assert!(degenerate_prisms(&pyramid, 0.3).unwrap().is_empty());
    // det J is 0 on the collapsed edge itself, so a closed-prism check would have rejected it.
    assert_eq!(det_j(&x, [0.0, 0.0, 0.5]), 0.0);
    let flip = inverted_prisms(&mirrored(&pyramid), None).unwrap();
    assert_eq!(flip.len(), 1);
    assert!((flip[0].min_det_j + 1.0).abs() < 1e-12, "{flip:?}");
    // Tetrahedron: edges 1 and 2 collapsed; volume 1/6.
    let tet = single(unit_nodes(), [0, 1, 2, 3, 1, 2]);
    let xt = tet.prisms[0].map(|i| tet.nodes[i as usize]);
    assert!((prism_volume_mm3(&xt) - 1.0 / 6.0).abs() < 1e-15);
    assert!(inverted_prisms(&tet, None).unwrap().is_empty());
    assert_eq!(inverted_prisms(&mirrored(&tet), None).unwrap().len(), 1);
    assert_eq!(degenerate_prisms(&mirrored(&tet), 0.0).unwrap()[0].volume_mm3, -1.0 / 6.0);
    // All three edges collapsed: a flat triangle, det J ≡ 0.
    let flat = single(unit_nodes(), [0, 1, 2, 0, 1, 2]);
    assert_eq!(inverted_prisms(&flat, None).unwrap().len(), 1);
    assert_eq!(degenerate_prisms(&flat, 1e-9).unwrap().len(), 1);
}

#[test]
fn a_prism_inverted_only_near_one_corner_is_caught_by_the_edge_minimum() {
    // Top node 3 pushed just below the bottom plane: the interior samples stay positive.
    let mut nodes = unit_nodes();
    nodes[3] = [0.0, 0.0, -0.05];
    let m = single(nodes, [0, 1, 2, 3, 4, 5]);
    let x = m.prisms[0].map(|i| m.nodes[i as usize]);
    let sample_min = samples().iter().map(|&at| det_j(&x, at)).fold(f64::INFINITY, f64::min);
    assert!(sample_min > 0.0, "{sample_min}");
    let flagged = inverted_prisms(&m, None).unwrap();
    assert_eq!(flagged.len(), 1);
    assert!((flagged[0].min_det_j + 0.05).abs() < 1e-12, "{:?}", flagged[0]);
    assert_eq!(flagged[0].at, [1.0, 0.0, 0.0]);
}

#[test]
fn bad_inputs_are_rejected_and_an_empty_list_is_described() {
    let m = single(unit_nodes(), [0, 1, 2, 3, 4, 9]);
    assert!(inverted_prisms(&m, None).unwrap_err().to_string().contains("node 9"));
    let ok = single(unit_nodes(), [0, 1, 2, 3, 4, 5]);
    assert!(inverted_prisms(&ok, Some(&[[0.0; 3]; 2])).unwrap_err().to_string().contains("one per node"));
    assert!(degenerate_prisms(&ok, -1.0).is_err());
    let mut nan = ok.clone();
    nan.nodes[4][1] = f64::NAN;
    assert!(inverted_prisms(&nan, None).unwrap_err().to_string().contains("node 4"));
    let e = inverted_prisms(&ok, Some(&[[0.0, 0.0, f64::INFINITY]; 6])).unwrap_err().to_string();
    assert!(e.contains("not finite"), "{e}");
    assert!(degenerate_prisms(&ok, f64::NAN).is_err());
    assert_eq!(describe::<InvertedPrism>(&[], 3), "no prism has a quality problem");
    let one = describe(&degenerate_prisms(&ok, 1.0).unwrap(), 3);
    assert!(one.starts_with("1 prism has too small or negative volume: prism 0"), "{one}");
}
