//! Node parameters: declared specs (kind, range, unit, default, doc) and validated values.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// What values a parameter accepts: the domain crate's field kinds. Ranges are never clamped.
pub use faceflow_nodes::decl::FieldKind as ParamKind;
use faceflow_nodes::decl::{Bound, Field};

/// A number for messages: plain when moderate, scientific when huge or tiny.
fn num(x: f64) -> String {
    if x != 0.0 && (x.abs() >= 1e7 || x.abs() < 1e-4) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// `[a, b]`, `(a, b]`, … for a float range.
pub(crate) fn interval(min: Bound, max: Bound) -> String {
    let (l, r) = (if min.is_open() { "(" } else { "[" }, if max.is_open() { ")" } else { "]" });
    format!("{l}{}, {}{r}", num(min.value()), num(max.value()))
}

fn quoted(c: &[&str]) -> String {
    c.iter().map(|s| format!("\"{s}\"")).collect::<Vec<_>>().join(", ")
}

/// Human description of the accepted values.
pub fn describe(kind: &ParamKind) -> String {
    match kind {
        ParamKind::Float { min, max } if min.value() <= -1e300 && max.value() >= 1e300 => "any finite float".into(),
        ParamKind::Float { min, max } => format!("float in {}", interval(*min, *max)),
        ParamKind::Int { min, max } => format!("integer in [{min}, {max}]"),
        ParamKind::Bool => "bool".into(),
        ParamKind::Str => "string".into(),
        ParamKind::Choice(c) => format!("one of {}", quoted(c)),
        ParamKind::InFile => "input path (relative to the graph file)".into(),
        ParamKind::OutFile => "output path (relative to the graph file)".into(),
        ParamKind::Floats { len, min, max } => format!("[float; {len}], each in [{}, {}]", num(*min), num(*max)),
        ParamKind::Ints { len, min, max } => format!("[integer; {len}], each in [{min}, {max}]"),
        ParamKind::Strs(None) => "list of strings".into(),
        ParamKind::Strs(Some(c)) => format!("list of strings, each one of {}", quoted(c)),
        ParamKind::Record { type_name, .. } => format!("{type_name} record (inline RON or include(\"file.ron\"))"),
    }
}

/// Machine-readable form of what a parameter accepts (for `faceflow nodes --json`).
pub fn accepts_json(kind: &ParamKind) -> serde_json::Value {
    use serde_json::json;
    let bound = |b: Bound| json!({"value": b.value(), "open": b.is_open()});
    match kind {
        ParamKind::Float { min, max } => json!({"type": "float", "min": bound(*min), "max": bound(*max)}),
        ParamKind::Int { min, max } => json!({"type": "integer", "min": min, "max": max}),
        ParamKind::Bool => json!({"type": "bool"}),
        ParamKind::Str => json!({"type": "string"}),
        ParamKind::Choice(c) => json!({"type": "choice", "choices": c}),
        ParamKind::InFile => json!({"type": "input_path"}),
        ParamKind::OutFile => json!({"type": "output_path"}),
        ParamKind::Floats { len, min, max } => json!({"type": "floats", "len": len, "min": min, "max": max}),
        ParamKind::Ints { len, min, max } => json!({"type": "integers", "len": len, "min": min, "max": max}),
        ParamKind::Strs(c) => json!({"type": "strings", "choices": c}),
        ParamKind::Record { type_name, schema, .. } => {
            json!({"type": "record", "record": type_name, "schema": schema()})
        }
    }
}

/// A declared parameter: a domain field plus its default as an engine value.
#[derive(Clone, Debug)]
pub struct ParamSpec {
    /// Name as written in the graph file.
    pub name: &'static str,
    /// Accepted values.
    pub kind: ParamKind,
    /// Default when omitted; `None` makes the parameter required.
    pub default: Option<PValue>,
    /// Unit ("mm", "HU", "Pa", "rad", "" when dimensionless).
    pub unit: &'static str,
    /// One-line documentation.
    pub doc: &'static str,
}

impl ParamSpec {
    /// The spec of a domain field, with the default read from the struct's `Default` (as JSON).
    pub fn from_field(f: &Field, default: Option<&serde_json::Value>) -> Self {
        let default = if f.required {
            None
        } else if f.optional && default.is_none_or(|d| d.is_null()) {
            Some(PValue::None)
        } else {
            default.and_then(|d| PValue::from_json(&f.kind, d))
        };
        Self { name: f.name, kind: f.kind.clone(), default, unit: f.unit, doc: f.doc }
    }
    /// A float parameter with a default (for hand-written test nodes).
    pub fn float(name: &'static str, default: f64, min: f64, max: f64, unit: &'static str, doc: &'static str) -> Self {
        Self::from_field(&Field::float(name, min, max, unit, doc), Some(&serde_json::json!(default)))
    }
}

/// A validated parameter value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum PValue {
    /// A float.
    Float(f64),
    /// An integer.
    Int(i64),
    /// A bool.
    Bool(bool),
    /// A string or choice.
    Str(String),
    /// A path resolved against the graph file's folder.
    Path(PathBuf),
    /// A float array.
    Floats(Vec<f64>),
    /// An integer array.
    Ints(Vec<i64>),
    /// A string list.
    Strs(Vec<String>),
    /// Canonical JSON text of a record (re-serialised, so comments and layout do not matter).
    Record(String),
    /// An optional parameter left out.
    None,
}

impl PValue {
    /// The engine value of a JSON default, or `None` where it does not fit the kind (a
    /// declaration bug, caught by the catalog test).
    pub fn from_json(kind: &ParamKind, v: &serde_json::Value) -> Option<PValue> {
        use serde_json::Value as J;
        Some(match (kind, v) {
            (_, J::Null) => PValue::None,
            (ParamKind::Float { .. }, J::Number(n)) => PValue::Float(n.as_f64()?),
            (ParamKind::Int { .. }, J::Number(n)) => PValue::Int(n.as_i64()?),
            (ParamKind::Bool, J::Bool(b)) => PValue::Bool(*b),
            (ParamKind::Str | ParamKind::Choice(_), J::String(s)) => PValue::Str(s.clone()),
            (ParamKind::InFile | ParamKind::OutFile, J::String(s)) => PValue::Str(s.clone()),
            (ParamKind::Floats { .. }, J::Array(a)) => {
                PValue::Floats(a.iter().map(|x| x.as_f64()).collect::<Option<_>>()?)
            }
            (ParamKind::Ints { .. }, J::Array(a)) => PValue::Ints(a.iter().map(|x| x.as_i64()).collect::<Option<_>>()?),
            (ParamKind::Strs(_), J::Array(a)) => {
                PValue::Strs(a.iter().map(|x| x.as_str().map(String::from)).collect::<Option<_>>()?)
            }
            (ParamKind::Record { .. }, v) => PValue::Record(v.to_string()),
            _ => return None,
        })
    }
    /// The JSON form the typed params struct is deserialised from.
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::json;
        match self {
            PValue::Float(v) => json!(v),
            PValue::Int(v) => json!(v),
            PValue::Bool(v) => json!(v),
            PValue::Str(s) => json!(s),
            PValue::Path(p) => json!(p.to_string_lossy()),
            PValue::Floats(v) => json!(v),
            PValue::Ints(v) => json!(v),
            PValue::Strs(v) => json!(v),
            PValue::Record(r) => serde_json::from_str(r).unwrap_or(serde_json::Value::Null),
            PValue::None => serde_json::Value::Null,
        }
    }
    /// Compact text for explanations ("parameter x changed: 1 → 2").
    pub fn display(&self) -> String {
        match self {
            PValue::Float(v) => format!("{v}"),
            PValue::Int(v) => format!("{v}"),
            PValue::Bool(v) => format!("{v}"),
            PValue::Str(s) => format!("\"{s}\""),
            PValue::Path(p) => format!("\"{}\"", p.display()),
            PValue::Floats(v) => format!("{v:?}"),
            PValue::Ints(v) => format!("{v:?}"),
            PValue::Strs(v) => format!("{v:?}"),
            PValue::None => "none".into(),
            PValue::Record(r) => {
                if r.len() > 60 {
                    format!("{}…", &r[..r.char_indices().nth(60).map(|(i, _)| i).unwrap_or(r.len())])
                } else {
                    r.clone()
                }
            }
        }
    }
}

/// A node's validated parameters, by name (sorted, so hashing is canonical).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Params(pub BTreeMap<String, PValue>);

/// A parameter lookup that failed inside a node: a catalog bug, reported as a node error.
#[derive(Debug, thiserror::Error)]
#[error("parameter `{0}` is missing or has the wrong type (catalog bug)")]
pub struct ParamAccessError(pub String);

impl Params {
    fn get(&self, name: &str) -> Result<&PValue, ParamAccessError> {
        self.0.get(name).ok_or_else(|| ParamAccessError(name.into()))
    }
    /// A float parameter (integers written for floats are accepted at validation).
    pub fn f64(&self, name: &str) -> Result<f64, ParamAccessError> {
        match self.get(name)? {
            PValue::Float(v) => Ok(*v),
            _ => Err(ParamAccessError(name.into())),
        }
    }
    /// An integer parameter.
    pub fn i64(&self, name: &str) -> Result<i64, ParamAccessError> {
        match self.get(name)? {
            PValue::Int(v) => Ok(*v),
            _ => Err(ParamAccessError(name.into())),
        }
    }
    /// A non-negative integer parameter as usize.
    pub fn usize(&self, name: &str) -> Result<usize, ParamAccessError> {
        usize::try_from(self.i64(name)?).map_err(|_| ParamAccessError(name.into()))
    }
    /// A bool parameter.
    pub fn bool(&self, name: &str) -> Result<bool, ParamAccessError> {
        match self.get(name)? {
            PValue::Bool(v) => Ok(*v),
            _ => Err(ParamAccessError(name.into())),
        }
    }
    /// A string or choice parameter.
    pub fn str(&self, name: &str) -> Result<&str, ParamAccessError> {
        match self.get(name)? {
            PValue::Str(v) => Ok(v),
            _ => Err(ParamAccessError(name.into())),
        }
    }
    /// A path parameter (already resolved against the graph folder).
    pub fn path(&self, name: &str) -> Result<&std::path::Path, ParamAccessError> {
        match self.get(name)? {
            PValue::Path(v) => Ok(v),
            _ => Err(ParamAccessError(name.into())),
        }
    }
    /// A fixed-length float array.
    pub fn floats<const N: usize>(&self, name: &str) -> Result<[f64; N], ParamAccessError> {
        match self.get(name)? {
            PValue::Floats(v) if v.len() == N => Ok(std::array::from_fn(|i| v[i])),
            _ => Err(ParamAccessError(name.into())),
        }
    }
    /// A fixed-length integer array.
    pub fn ints<const N: usize>(&self, name: &str) -> Result<[i64; N], ParamAccessError> {
        match self.get(name)? {
            PValue::Ints(v) if v.len() == N => Ok(std::array::from_fn(|i| v[i])),
            _ => Err(ParamAccessError(name.into())),
        }
    }
    /// A string list.
    pub fn strs(&self, name: &str) -> Result<&[String], ParamAccessError> {
        match self.get(name)? {
            PValue::Strs(v) => Ok(v),
            _ => Err(ParamAccessError(name.into())),
        }
    }
}
