//! General-purpose nodes: constants, arithmetic, tables, and a delay used to exercise the scheduler.

use super::Catalog;
use crate::node::{outputs, Ctx, Kind, NodeError, Outputs, PortSpec};
use crate::port::{Data, PortType as T, Scalar};
use faceflow_nodes::decl::NoParams;
use faceflow_nodes::scalar::{self, ConstantParams, DelayParams, MathParams};
use faceflow_nodes::{Cell, Table};

pub(super) fn register(c: &mut Catalog) {
    c.register(Kind::new(
        "Constant",
        "util",
        "Emits one number with a unit, e.g. a movement in mm shared by several nodes.",
        vec![],
        vec![PortSpec::new("value", T::Scalar, "the number")],
        run_constant,
    ));
    c.register(Kind::new(
        "Math",
        "util",
        "Computes `a op b` (b defaults to the parameter `b` when unconnected). Division by zero is an error.",
        vec![
            PortSpec::new("a", T::Scalar, "left operand"),
            PortSpec::optional("b", T::Scalar, "right operand (else the `b` parameter)"),
        ],
        vec![PortSpec::new("value", T::Scalar, "the result, in a's unit")],
        run_math,
    ));
    c.register(Kind::new(
        "Delay",
        "util",
        "Waits `millis` ms (reporting progress) and then passes its input through unchanged. For testing the scheduler, progress display and crash safety.",
        vec![PortSpec::new("input", T::Scalar, "passed through")],
        vec![PortSpec::new("value", T::Scalar, "the input, unchanged")],
        run_delay,
    ));
    c.register(Kind::new(
        "CollectScalars",
        "util",
        "Collects scalars into a table with columns (input, value, unit), one row per item of the repeatable `values` input (`values: [\"a\", \"b.value\"]`), in the listed order; `input` is the item's position.",
        vec![PortSpec::repeated("values", T::Scalar, "the scalars, in order")],
        vec![PortSpec::new("table", T::Table, "one row per connected input")],
        run_collect,
    )
    .version(2));
}

fn run_constant(_: &Ctx<'_>, p: &ConstantParams) -> Result<Outputs, NodeError> {
    Ok(outputs([("value", Data::Scalar(Scalar { value: p.value, unit: p.unit.clone() }))]))
}

fn run_math(ctx: &Ctx<'_>, p: &MathParams) -> Result<Outputs, NodeError> {
    let a: &Scalar = ctx.input("a")?;
    let b = ctx.input_opt::<Scalar>("b")?.map_or(p.b, |s| s.value);
    let value = scalar::apply(p.op, a.value, b)?;
    Ok(outputs([("value", Data::Scalar(Scalar { value, unit: a.unit.clone() }))]))
}

fn run_delay(ctx: &Ctx<'_>, p: &DelayParams) -> Result<Outputs, NodeError> {
    let steps = 20u64;
    for s in 0..steps {
        std::thread::sleep(std::time::Duration::from_millis(p.millis / steps));
        (ctx.progress)((s + 1) as f64 / steps as f64, "waiting");
    }
    let v: &Scalar = ctx.input("input")?;
    Ok(outputs([("value", Data::Scalar(v.clone()))]))
}

fn run_collect(ctx: &Ctx<'_>, _: &NoParams) -> Result<Outputs, NodeError> {
    let mut t = Table::new(&["input", "value", "unit"]);
    for (i, s) in ctx.inputs_of::<Scalar>("values")?.into_iter().enumerate() {
        t.push(vec![Cell::Text(format!("values[{i}]")), Cell::Num(s.value), Cell::Text(s.unit.clone())]);
    }
    Ok(outputs([("table", Data::Table(t))]))
}
