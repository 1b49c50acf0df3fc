//! Parallelism: independent branches overlap; node weights keep heavy nodes apart.

use super::common::{end_of, fixture, load_graph, load_with, run_graph, start_of};
use faceflow::catalog::Catalog;
use faceflow::exec::Engine;
use faceflow::node::{outputs, CachePolicy, Ctx, Node, NodeError, NodeSpec, Outputs, PortSpec};
use faceflow::param::ParamSpec;
use faceflow::port::{Data, PortType, Scalar};

#[test]
fn two_independent_branches_overlap_with_two_jobs() {
    let g = load_graph(&fixture("parallel.ron"));
    let (r, events) = run_graph(&g, &mut Engine::new(None), 2);
    assert!(r.ok());
    let first_end = end_of(&events, "left").min(end_of(&events, "right"));
    assert!(start_of(&events, "left") < first_end, "{events:#?}");
    assert!(start_of(&events, "right") < first_end, "{events:#?}");
}

#[test]
fn with_one_job_nodes_run_one_at_a_time() {
    let g = load_graph(&fixture("parallel.ron"));
    let (r, events) = run_graph(&g, &mut Engine::new(None), 1);
    assert!(r.ok());
    assert!(end_of(&events, "left") < start_of(&events, "right"), "{events:#?}");
}

/// A test node that takes two worker slots.
struct Heavy(NodeSpec);

impl Heavy {
    fn new() -> Self {
        Heavy(NodeSpec {
            kind: "Heavy",
            category: "test",
            doc: "A heavy test node: takes two worker slots.",
            version: 1,
            inputs: vec![],
            outputs: vec![PortSpec::new("value", PortType::Scalar, "a number")],
            params: vec![ParamSpec::float("value", 0.0, -1e9, 1e9, "", "the output")],
            weight: 2,
            cache: CachePolicy::Default,
        })
    }
}

impl Node for Heavy {
    fn spec(&self) -> &NodeSpec {
        &self.0
    }
    fn run(&self, ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
        std::thread::sleep(std::time::Duration::from_millis(20));
        Ok(outputs([("value", Data::Scalar(Scalar { value: ctx.params.f64("value")?, unit: String::new() }))]))
    }
}

fn heavy_graph(dir: &std::path::Path) -> faceflow::graph::Graph {
    let mut catalog = Catalog::standard();
    catalog.register(Heavy::new());
    let path = dir.join("heavy.ron");
    std::fs::write(
        &path,
        r#"Graph(
    version: 1,
    nodes: {
        "h1": (kind: "Heavy", params: (value: 1.0)),
        "h2": (kind: "Heavy", params: (value: 2.0)),
        "sum": (kind: "Math", inputs: { "a": "h1", "b": "h2" }),
    },
)
"#,
    )
    .unwrap();
    load_with(&path, &catalog)
}

#[test]
fn two_nodes_of_weight_two_never_overlap_with_two_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let g = heavy_graph(dir.path());
    let (r, events) = run_graph(&g, &mut Engine::new(None), 2);
    assert!(r.ok(), "{:?}", r.outcomes);
    let (s1, e1) = (start_of(&events, "h1"), end_of(&events, "h1"));
    let (s2, e2) = (start_of(&events, "h2"), end_of(&events, "h2"));
    assert!(e1 < s2 || e2 < s1, "h1 and h2 overlapped: {events:#?}");
}

#[test]
fn two_nodes_of_weight_two_overlap_with_four_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let g = heavy_graph(dir.path());
    let (r, events) = run_graph(&g, &mut Engine::new(None), 4);
    assert!(r.ok(), "{:?}", r.outcomes);
    let first_end = end_of(&events, "h1").min(end_of(&events, "h2"));
    assert!(start_of(&events, "h1") < first_end, "{events:#?}");
    assert!(start_of(&events, "h2") < first_end, "{events:#?}");
}

#[test]
fn a_node_heavier_than_all_slots_still_runs_with_one_job() {
    let dir = tempfile::tempdir().unwrap();
    let g = heavy_graph(dir.path());
    let (r, _) = run_graph(&g, &mut Engine::new(None), 1);
    assert!(r.ok(), "{:?}", r.outcomes);
    assert_eq!(r.executed().len(), 3);
}
