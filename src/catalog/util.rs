//! General-purpose nodes: constants, arithmetic, tables, and a delay used to exercise the scheduler.

use super::Catalog;
use crate::node::{outputs, CachePolicy, Ctx, Node, NodeError, NodeSpec, Outputs, PortSpec};
use crate::param::ParamSpec;
use crate::port::{Data, PortType, Scalar};
use faceflow_nodes::{Cell, Table};

pub(super) fn register(c: &mut Catalog) {
    c.register(Constant(spec_constant()));
    c.register(Math(spec_math()));
    c.register(Delay(spec_delay()));
    c.register(CollectScalars(spec_collect()));
}

/// Emits a fixed scalar.
struct Constant(NodeSpec);

fn spec_constant() -> NodeSpec {
    NodeSpec {
        kind: "Constant",
        category: "util",
        doc: "Emits one number with a unit, e.g. a movement in mm shared by several nodes.",
        version: 1,
        inputs: vec![],
        outputs: vec![PortSpec::new("value", PortType::Scalar, "the number")],
        params: vec![
            ParamSpec::float("value", 0.0, -1e300, 1e300, "", "the number"),
            ParamSpec::string("unit", "", "its unit, e.g. \"mm\""),
        ],
        weight: 1,
        cache: CachePolicy::Default,
    }
}

impl Node for Constant {
    fn spec(&self) -> &NodeSpec {
        &self.0
    }
    fn run(&self, ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
        let value = ctx.params.f64("value")?;
        Ok(outputs([("value", Data::Scalar(Scalar { value, unit: ctx.params.str("unit")?.into() }))]))
    }
}

/// Binary arithmetic on scalars.
struct Math(NodeSpec);

fn spec_math() -> NodeSpec {
    NodeSpec {
        kind: "Math",
        category: "util",
        doc: "Computes `a op b` (b defaults to the parameter `b` when unconnected). Division by zero is an error.",
        version: 1,
        inputs: vec![
            PortSpec::new("a", PortType::Scalar, "left operand"),
            PortSpec::optional("b", PortType::Scalar, "right operand (else the `b` parameter)"),
        ],
        outputs: vec![PortSpec::new("value", PortType::Scalar, "the result, in a's unit")],
        params: vec![
            ParamSpec::choice("op", "add", &["add", "sub", "mul", "div", "min", "max"], "the operation"),
            ParamSpec::float("b", 0.0, -1e300, 1e300, "", "right operand when `b` is not connected"),
        ],
        weight: 1,
        cache: CachePolicy::Default,
    }
}

impl Node for Math {
    fn spec(&self) -> &NodeSpec {
        &self.0
    }
    fn run(&self, ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
        let a: &Scalar = ctx.input("a")?;
        let b = match ctx.input_opt::<Scalar>("b")? {
            Some(s) => s.value,
            None => ctx.params.f64("b")?,
        };
        let v = match ctx.params.str("op")? {
            "add" => a.value + b,
            "sub" => a.value - b,
            "mul" => a.value * b,
            "div" if b == 0.0 => return Err(NodeError::Other("division by zero: input `b` is 0".into())),
            "div" => a.value / b,
            "min" => a.value.min(b),
            _ => a.value.max(b),
        };
        Ok(outputs([("value", Data::Scalar(Scalar { value: v, unit: a.unit.clone() }))]))
    }
}

/// Passes a scalar through after a delay; used to test scheduling, progress and kill-safety.
struct Delay(NodeSpec);

fn spec_delay() -> NodeSpec {
    NodeSpec {
        kind: "Delay",
        category: "util",
        doc: "Waits `millis` ms (reporting progress) and then passes its input through unchanged. For testing the scheduler, progress display and crash safety.",
        version: 1,
        inputs: vec![PortSpec::new("input", PortType::Scalar, "passed through")],
        outputs: vec![PortSpec::new("value", PortType::Scalar, "the input, unchanged")],
        params: vec![
            ParamSpec::int("millis", 100, 0, 600_000, "ms", "how long to wait"),
        ],
        weight: 1,
        cache: CachePolicy::Default,
    }
}

impl Node for Delay {
    fn spec(&self) -> &NodeSpec {
        &self.0
    }
    fn run(&self, ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
        let total = ctx.params.usize("millis")? as u64;
        let steps = 20u64;
        for s in 0..steps {
            std::thread::sleep(std::time::Duration::from_millis(total / steps));
            (ctx.progress)((s + 1) as f64 / steps as f64, "waiting");
        }
        let v: &Scalar = ctx.input("input")?;
        Ok(outputs([("value", Data::Scalar(v.clone()))]))
    }
}

/// Gathers up to four scalars into a table.
struct CollectScalars(NodeSpec);

fn spec_collect() -> NodeSpec {
    NodeSpec {
        kind: "CollectScalars",
        category: "util",
        doc: "Collects connected scalars into a table with columns (name, value, unit).",
        version: 1,
        inputs: vec![
            PortSpec::new("a", PortType::Scalar, "first value"),
            PortSpec::optional("b", PortType::Scalar, "second value"),
            PortSpec::optional("c", PortType::Scalar, "third value"),
            PortSpec::optional("d", PortType::Scalar, "fourth value"),
        ],
        outputs: vec![PortSpec::new("table", PortType::Table, "one row per connected input")],
        params: vec![],
        weight: 1,
        cache: CachePolicy::Default,
    }
}

impl Node for CollectScalars {
    fn spec(&self) -> &NodeSpec {
        &self.0
    }
    fn run(&self, ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
        let mut t = Table::new(&["input", "value", "unit"]);
        for port in ["a", "b", "c", "d"] {
            if let Some(s) = ctx.input_opt::<Scalar>(port)? {
                t.push(vec![Cell::Text(port.into()), Cell::Num(s.value), Cell::Text(s.unit.clone())]);
            }
        }
        Ok(outputs([("table", Data::Table(t))]))
    }
}
