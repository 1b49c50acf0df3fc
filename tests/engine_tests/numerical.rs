//! Numerical faults reaching the FEM nodes: NaN or infinite transforms and prescribed
//! displacements are refused before assembly, naming the offending input, mesh nodes and
//! components; a plan whose moves overflow is refused when the graph is checked.
//! (Non-finite mesh nodes: `a_nan_node_in_a_prism_mesh_…` in reliability.rs; non-finite voxels,
//! mesh vertices and landmark positions are format errors of the readers.)

use super::common::{load_with, outcomes, run_graph};
use faceflow::catalog::Catalog;
use faceflow::exec::{Engine, NodeOutcome};
use faceflow::node::{outputs, CachePolicy, Ctx, Node, NodeError, NodeSpec, Outputs, PortSpec};
use faceflow::port::{Data, PortType};
use faceflow_nodes::{Prescribed, Transform};
use std::path::Path;

/// A test source of bad numbers: a transform with a NaN translation and a prescribed set with a
/// NaN and an infinite value.
struct BadNumbers(NodeSpec);

impl BadNumbers {
    fn new() -> Self {
        BadNumbers(NodeSpec {
            kind: "BadNumbers",
            category: "test",
            doc: "Emits a NaN transform and non-finite prescribed displacements.",
            version: 1,
            inputs: vec![],
            outputs: vec![
                PortSpec::new("transform", PortType::Transform, "NaN translation in x"),
                PortSpec::new("prescribed", PortType::Prescribed, "node 0 x = NaN, node 1 z = inf"),
            ],
            params: vec![],
            weight: 1,
            cache: CachePolicy::Default,
        })
    }
}

impl Node for BadNumbers {
    fn spec(&self) -> &NodeSpec {
        &self.0
    }
    fn run(&self, _ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
        let mut t = Transform::identity();
        t.matrix[0][3] = f64::NAN;
        let p = Prescribed { components: vec![(0, 0, f64::NAN), (1, 2, f64::INFINITY)], ..Default::default() };
        Ok(outputs([("transform", Data::Transform(t)), ("prescribed", Data::Prescribed(p))]))
    }
}

fn failure(text: &str, node: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.ron");
    std::fs::write(&path, text).unwrap();
    let mut catalog = Catalog::standard();
    catalog.register(BadNumbers::new());
    let (report, _) = run_graph(&load_with(&path, &catalog), &mut Engine::new(None), 1);
    match outcomes(&report).remove(node) {
        Some(NodeOutcome::Failed(e)) => e,
        other => panic!("`{node}` should fail, got {other:?}"),
    }
}

const SHELL: &str = r#""shell": (kind: "CylinderShell", params: { n_phi: 8, n_layers: 1 }),
    "bad": (kind: "BadNumbers"),
    "fixed": (kind: "Prescribe", inputs: { mesh: "shell" }, params: { select: "all" }),"#;

/// Prescribe (mode transform) refuses a NaN transform input instead of emitting NaN displacements.
#[test]
fn a_nan_transform_is_refused_by_prescribe() {
    let g = format!(
        r#"Graph(version: 1, nodes: {{ {SHELL}
        "moved": (kind: "Prescribe", inputs: {{ mesh: "shell", transform: "bad.transform" }}, params: {{ mode: "transform" }}),
    }})"#
    );
    let e = failure(&g, "moved");
    assert!(e.starts_with("the `transform` input has a non-finite entry ([[1.0, 0.0, 0.0, NaN]"), "{e}");
    assert!(e.contains("check the node that computed it"), "{e}");
}

/// SolveElastic refuses non-finite prescribed values before assembling, naming nodes and components.
#[test]
fn non_finite_prescribed_displacements_are_refused_before_assembly() {
    let g = format!(
        r#"Graph(version: 1, nodes: {{ {SHELL}
        "bcs": (kind: "MergePrescribed", inputs: {{ sets: ["fixed", "bad.prescribed"] }}),
        "solve": (kind: "SolveElastic", inputs: {{ mesh: "shell", prescribed: "bcs" }}),
    }})"#
    );
    let e = failure(&g, "solve");
    assert_eq!(
        e,
        "2 prescribed displacement(s) are not finite (node 0 x = NaN, node 1 z = inf): check the node that made them (its transform or displacement)"
    );
}

/// Two 1e308 mm moves of one region are each finite but compose to an infinite translation:
/// the plan is refused when the graph is checked, before anything runs.
#[test]
fn a_plan_whose_moves_overflow_is_refused_at_validation() {
    let g = r#"Graph(version: 1, nodes: {
        "lm": (kind: "HeadPhantom", params: { dims: [8, 8, 8], spacing_mm: [10.0, 10.0, 10.0] }),
        "plan": (kind: "SurgicalPlan", inputs: { landmarks: "lm.landmarks" }, params: { plan: (moves: [
            (region: "bsso", reference: "pogonion_bone", movement_mm: 1e308, direction: "anterior"),
            (region: "bsso", reference: "pogonion_bone", movement_mm: 1e308, direction: "anterior"),
        ]) }),
    })"#;
    let Err(err) = faceflow::graph::load_str(Path::new("/nonexistent/plan.ron"), g.into(), &Catalog::standard()) else {
        panic!("the graph must not load");
    };
    let err = err.to_string();
    assert!(err.contains("plan: the transform of region `bsso` is not finite"), "{err}");
}

/// NaN and infinite float parameters (RON reads `NaN` and `inf`) are refused at validation.
#[test]
fn nan_and_inf_parameters_are_refused_at_validation() {
    let g = r#"Graph(version: 1, nodes: {
        "shell": (kind: "CylinderShell", params: { n_phi: 16, n_layers: 1 }),
        "a": (kind: "Prescribe", inputs: { mesh: "shell" }, params: { mode: "radial", radial_mm: NaN }),
        "b": (kind: "Prescribe", inputs: { mesh: "shell" }, params: { mode: "vector", vector_mm: [inf, 0.0, 0.0] }),
    })"#;
    let Err(err) = faceflow::graph::load_str(Path::new("/nonexistent/nan.ron"), g.into(), &Catalog::standard()) else {
        panic!("the graph must not load");
    };
    let err = err.to_string();
    assert!(err.contains("`radial_mm` must be finite, got NaN"), "{err}");
    assert!(err.contains("element inf of `vector_mm` is outside [-10000, 10000] mm"), "{err}");
}
