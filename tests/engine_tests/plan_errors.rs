//! Bad surgical plans name the plan file's line: an unknown region when the graph is checked,
//! an unknown landmark when the plan runs, and a move that inverts prisms or a set of masks that
//! leaves the system under-constrained at the solve (the plan row's label travels with its
//! transform into the prescribed sets).

use super::common::run_graph;
use faceflow::catalog::Catalog;
use faceflow::exec::Engine;
use faceflow::graph::load;
use std::path::Path;

/// Writes `plan.ron` (rows from line 3 on, one per line) and a graph around it; returns the graph path.
fn setup(dir: &Path, rows: &[&str], rest: &str) -> std::path::PathBuf {
    let plan = format!(
        "// a plan\n(moves: [\n{}\n])\n",
        rows.iter().map(|r| format!("        {r},")).collect::<Vec<_>>().join("\n")
    );
    std::fs::write(dir.join("plan.ron"), plan).unwrap();
    std::fs::write(
        dir.join("lm.landmarks.ron"),
        "(points: [(name: \"pogonion_bone\", position_mm: (0.0, -60.0, 5.0)), (name: \"i_point\", position_mm: (0.0, -60.0, 10.0))])",
    )
    .unwrap();
    let g = dir.join("g.ron");
    std::fs::write(
        &g,
        format!(
            r#"Graph(version: 1, nodes: {{
            "lm": (kind: "ReadLandmarks", params: {{ path: "lm.landmarks.ron" }}),
            "plan": (kind: "SurgicalPlan", inputs: {{ landmarks: "lm" }}, params: {{ plan: include("plan.ron") }}),
            "shell": (kind: "CylinderShell", params: {{ n_phi: 24, n_layers: 2, r_inner_mm: 60.0, r_outer_mm: 75.0 }}),
            {rest}
        }})"#
        ),
    )
    .unwrap();
    g
}

const BSSO: &str = r#"(region: "bsso", osteotomy: "sagittal split", reference: "pogonion_bone", movement_mm: 30.0, direction: "left")"#;

#[test]
fn an_unknown_region_is_refused_at_the_plan_files_line() {
    let dir = tempfile::tempdir().unwrap();
    let g = setup(dir.path(), &[BSSO, r#"(region: "maxilla", reference: "i_point", movement_mm: 2.0)"#], "");
    let Err(err) = load(&g, &Catalog::standard()) else { panic!("the graph must not load") };
    let err = err.to_string();
    eprintln!("{err}");
    // Row 1 is written on line 4, indented by 8: column 9.
    assert!(err.contains("plan.ron:4:9: node `plan`"), "the diagnostic must sit on the row: {err}");
    assert!(err.contains("plan move 1 (region `maxilla`") && err.contains("unknown region `maxilla`"), "{err}");
}

#[test]
fn an_unknown_landmark_names_the_plan_line_when_the_plan_runs() {
    let dir = tempfile::tempdir().unwrap();
    let g = setup(dir.path(), &[r#"(region: "bsso", reference: "b_point", movement_mm: 2.0)"#], "");
    let graph = load(&g, &Catalog::standard()).unwrap();
    let (r, _) = run_graph(&graph, &mut Engine::new(None), 1);
    let failures = r.failures();
    assert_eq!(failures.len(), 1, "{failures:?}");
    let msg = failures[0].1;
    eprintln!("{msg}");
    assert!(
        failures[0].0 == "plan" && msg.contains("plan.ron:3:9") && msg.contains("unknown landmark `b_point`"),
        "{msg}"
    );
}

/// The skull side of a 15 mm shell moved 30 mm sideways by the plan while the skin is held folds
/// prisms: the refusal names the prescribed set by its parameters, the plan row and its line.
#[test]
fn a_move_that_inverts_prisms_names_the_plan_line() {
    let dir = tempfile::tempdir().unwrap();
    let g = setup(
        dir.path(),
        &[BSSO],
        r#""skin": (kind: "Prescribe", inputs: { mesh: "shell" }, params: { select: "top", mode: "fixed" }),
            "bone": (kind: "Prescribe", inputs: { mesh: "shell", transform: "plan.bsso" }, params: { select: "bottom", mode: "transform" }),
            "bcs": (kind: "MergePrescribed", inputs: { sets: ["skin", "bone"] }),
            "solve": (kind: "SolveElastic", inputs: { mesh: "shell", prescribed: "bcs" }, params: { formulation: "displacement" }),"#,
    );
    let graph = load(&g, &Catalog::standard()).unwrap();
    let (r, _) = run_graph(&graph, &mut Engine::new(None), 1);
    let failures = r.failures();
    assert_eq!(failures.len(), 1, "{failures:?}");
    let msg = failures[0].1;
    eprintln!("{msg}");
    assert!(failures[0].0 == "solve" && msg.contains("invert"), "{msg}");
    assert!(
        msg.contains("Prescribe (transform bottom, `bsso` moved by plan move 0")
            && msg.contains("plan move 0 (region `bsso`, sagittal split, 30 mm left at `pogonion_bone`"),
        "{msg}"
    );
    assert!(msg.contains("plan.ron:3:9"), "the message must give the plan line: {msg}");
}

/// Prescribing only the x and y of the moved bone leaves the z translation free: refused before
/// factorising, listing the prescribed sets with the plan row behind the moved one.
#[test]
fn an_under_constrained_set_of_masks_names_the_sets_and_the_plan_line() {
    let dir = tempfile::tempdir().unwrap();
    let g = setup(
        dir.path(),
        &[r#"(region: "bsso", reference: "pogonion_bone", movement_mm: 2.0, direction: "anterior")"#],
        r#""bone": (kind: "Prescribe", inputs: { mesh: "shell", transform: "plan.bsso" }, params: { select: "bottom", mode: "transform", components: ["x", "y"] }),
            "solve": (kind: "SolveElastic", inputs: { mesh: "shell", prescribed: "bone" }, params: { formulation: "displacement" }),"#,
    );
    let graph = load(&g, &Catalog::standard()).unwrap();
    let (r, _) = run_graph(&graph, &mut Engine::new(None), 1);
    let failures = r.failures();
    assert_eq!(failures.len(), 1, "{failures:?}");
    let msg = failures[0].1;
    eprintln!("{msg}");
    assert!(msg.contains("under-constrained") && msg.contains("z translation"), "{msg}");
    assert!(
        msg.contains("Prescribe (transform bottom, x y, `bsso` moved by plan move 0") && msg.contains("plan.ron:3:9"),
        "the set is named by its parameters and plan row: {msg}"
    );
}
