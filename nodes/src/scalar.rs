//! Scalar utilities behind the engine's general-purpose nodes: constants, arithmetic, a delay.

use crate::decl::{Declared, Field};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// A fixed number with a unit.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstantParams {
    /// The number.
    pub value: f64,
    /// Its unit, e.g. "mm".
    pub unit: String,
}

impl Declared for ConstantParams {
    fn fields() -> Vec<Field> {
        vec![Field::float("value", -1e300, 1e300, "", "the number"), Field::string("unit", "its unit, e.g. \"mm\"")]
    }
}

/// A binary operation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MathOp {
    /// a + b
    #[default]
    Add,
    /// a − b
    Sub,
    /// a × b
    Mul,
    /// a ÷ b (b = 0 is an error)
    Div,
    /// min(a, b)
    Min,
    /// max(a, b)
    Max,
}

/// Parameters of `a op b`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MathParams {
    /// The operation.
    pub op: MathOp,
    /// Right operand when no `b` input is connected.
    pub b: f64,
}

impl Declared for MathParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::choice("op", &["add", "sub", "mul", "div", "min", "max"], "the operation"),
            Field::float("b", -1e300, 1e300, "", "right operand when `b` is not connected"),
        ]
    }
}

/// `a op b`; division by zero is refused rather than giving ±∞.
pub fn apply(op: MathOp, a: f64, b: f64) -> Result<f64> {
    Ok(match op {
        MathOp::Add => a + b,
        MathOp::Sub => a - b,
        MathOp::Mul => a * b,
        MathOp::Div if b == 0.0 => return Err(Error::invalid("division by zero: input `b` is 0")),
        MathOp::Div => a / b,
        MathOp::Min => a.min(b),
        MathOp::Max => a.max(b),
    })
}

/// How long a delay node waits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DelayParams {
    /// Milliseconds.
    pub millis: u64,
}

impl Default for DelayParams {
    fn default() -> Self {
        Self { millis: 100 }
    }
}

impl Declared for DelayParams {
    fn fields() -> Vec<Field> {
        vec![Field::int("millis", 0, 600_000, "ms", "how long to wait")]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_and_division_by_zero() {
        assert_eq!(apply(MathOp::Sub, 5.0, 2.0).unwrap(), 3.0);
        assert_eq!(apply(MathOp::Max, -1.0, 2.0).unwrap(), 2.0);
        assert!(apply(MathOp::Div, 1.0, 0.0).unwrap_err().to_string().contains("division by zero"));
    }

    #[test]
    fn op_names_match_the_declared_choices() {
        let crate::decl::FieldKind::Choice(names) = MathParams::fields()[0].kind.clone() else { panic!("choice") };
        for n in names {
            let op: MathOp = serde_json::from_value(serde_json::json!(n)).expect("each choice is a variant");
            assert_eq!(serde_json::to_value(op).unwrap(), serde_json::json!(n));
        }
    }
}
