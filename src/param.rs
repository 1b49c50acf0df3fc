//! Node parameters: declared specs (kind, range, unit, default, doc) and validated values.

use crate::graph::ron_span::{SValue, VKind};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// What values a parameter accepts. Ranges are inclusive; values outside are rejected, never clamped.
#[derive(Clone, Debug)]
pub enum ParamKind {
    /// A float in `[min, max]`.
    Float {
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// An integer in `[min, max]`.
    Int {
        /// Smallest accepted value.
        min: i64,
        /// Largest accepted value.
        max: i64,
    },
    /// `true` or `false`.
    Bool,
    /// Any string.
    Str,
    /// One of a fixed set of strings.
    Choice(&'static [&'static str]),
    /// An input file or folder, relative to the graph file; its content is part of the cache key.
    Path,
    /// An output file written by the node, relative to the graph file.
    OutPath,
    /// Exactly `len` floats, each in `[min, max]`.
    Floats {
        /// Required length.
        len: usize,
        /// Smallest accepted element.
        min: f64,
        /// Largest accepted element.
        max: f64,
    },
    /// Exactly `len` integers, each in `[min, max]`.
    Ints {
        /// Required length.
        len: usize,
        /// Smallest accepted element.
        min: i64,
        /// Largest accepted element.
        max: i64,
    },
    /// A list of strings.
    Strs,
    /// A structured record (a tissue table, a surgical plan) written inline in RON or
    /// `include("file.ron")`d; checked by deserialising into the node's serde type.
    Record {
        /// Name of the Rust type, for docs.
        type_name: &'static str,
        /// Deserialises the RON text into the node's type and re-serialises it canonically
        /// (so comments and layout do not change the cache key); ron's error on failure.
        canon: fn(&str) -> Result<String, ron::error::SpannedError>,
    },
}

/// A number for messages: plain when moderate, scientific when huge or tiny.
fn num(x: f64) -> String {
    if x != 0.0 && (x.abs() >= 1e7 || x.abs() < 1e-4) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

impl ParamKind {
    /// Human description of the accepted values.
    pub fn describe(&self) -> String {
        match self {
            ParamKind::Float { min, max } if *min <= -1e300 && *max >= 1e300 => "any finite float".into(),
            ParamKind::Float { min, max } => format!("float in [{}, {}]", num(*min), num(*max)),
            ParamKind::Int { min, max } => format!("integer in [{min}, {max}]"),
            ParamKind::Bool => "bool".into(),
            ParamKind::Str => "string".into(),
            ParamKind::Choice(c) => {
                format!("one of {}", c.iter().map(|s| format!("\"{s}\"")).collect::<Vec<_>>().join(", "))
            }
            ParamKind::Path => "input path (relative to the graph file)".into(),
            ParamKind::OutPath => "output path (relative to the graph file)".into(),
            ParamKind::Floats { len, min, max } => {
                format!("[float; {len}], each in [{min}, {max}]")
            }
            ParamKind::Ints { len, min, max } => {
                format!("[integer; {len}], each in [{min}, {max}]")
            }
            ParamKind::Strs => "list of strings".into(),
            ParamKind::Record { type_name, .. } => {
                format!("{type_name} record (inline RON or include(\"file.ron\"))")
            }
        }
    }
}

/// A declared parameter.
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
    /// A float parameter with a default.
    pub fn float(name: &'static str, default: f64, min: f64, max: f64, unit: &'static str, doc: &'static str) -> Self {
        Self { name, kind: ParamKind::Float { min, max }, default: Some(PValue::Float(default)), unit, doc }
    }
    /// An integer parameter with a default.
    pub fn int(name: &'static str, default: i64, min: i64, max: i64, unit: &'static str, doc: &'static str) -> Self {
        Self { name, kind: ParamKind::Int { min, max }, default: Some(PValue::Int(default)), unit, doc }
    }
    /// A bool parameter with a default.
    pub fn bool(name: &'static str, default: bool, doc: &'static str) -> Self {
        Self { name, kind: ParamKind::Bool, default: Some(PValue::Bool(default)), unit: "", doc }
    }
    /// A choice parameter with a default.
    pub fn choice(
        name: &'static str,
        default: &'static str,
        options: &'static [&'static str],
        doc: &'static str,
    ) -> Self {
        Self { name, kind: ParamKind::Choice(options), default: Some(PValue::Str(default.into())), unit: "", doc }
    }
    /// A string parameter with a default.
    pub fn string(name: &'static str, default: &str, doc: &'static str) -> Self {
        Self { name, kind: ParamKind::Str, default: Some(PValue::Str(default.into())), unit: "", doc }
    }
    /// A required input path.
    pub fn path(name: &'static str, doc: &'static str) -> Self {
        Self { name, kind: ParamKind::Path, default: None, unit: "", doc }
    }
    /// An output path with a default.
    pub fn out_path(name: &'static str, default: &str, doc: &'static str) -> Self {
        Self { name, kind: ParamKind::OutPath, default: Some(PValue::Str(default.into())), unit: "", doc }
    }
    /// A fixed-length float array with a default.
    pub fn floats<const N: usize>(
        name: &'static str,
        default: [f64; N],
        min: f64,
        max: f64,
        unit: &'static str,
        doc: &'static str,
    ) -> Self {
        Self {
            name,
            kind: ParamKind::Floats { len: N, min, max },
            default: Some(PValue::Floats(default.to_vec())),
            unit,
            doc,
        }
    }
    /// A fixed-length integer array with a default.
    pub fn ints<const N: usize>(
        name: &'static str,
        default: [i64; N],
        min: i64,
        max: i64,
        unit: &'static str,
        doc: &'static str,
    ) -> Self {
        Self {
            name,
            kind: ParamKind::Ints { len: N, min, max },
            default: Some(PValue::Ints(default.to_vec())),
            unit,
            doc,
        }
    }
    /// Makes the parameter required (no default).
    pub fn required(mut self) -> Self {
        self.default = None;
        self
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
    /// Canonical RON text of a record (re-serialised, so comments and layout do not matter).
    Record(String),
}

impl PValue {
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
    /// A record parameter deserialised into its serde type.
    pub fn record<T: serde::de::DeserializeOwned>(&self, name: &str) -> Result<T, ParamAccessError> {
        match self.get(name)? {
            PValue::Record(text) => ron::from_str(text).map_err(|e| ParamAccessError(format!("{name}: {e}"))),
            _ => Err(ParamAccessError(name.into())),
        }
    }
}

/// Converts a parsed value into a parameter value, or explains why it does not fit.
///
/// `record_text` is the exact source text of the value (for records); `base` the graph folder.
pub fn convert(
    spec: &ParamSpec,
    v: &SValue,
    record_text: &str,
    base: &std::path::Path,
) -> Result<PValue, ConvertError> {
    convert_inner(spec, v, record_text, base).map_err(|e| match e {
        Inner::Msg(message) => ConvertError { message, offset_in_value: None },
        Inner::At(message, off) => ConvertError { message, offset_in_value: Some(off) },
    })
}

/// Why a value does not fit its parameter; records also say where inside the value.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvertError {
    /// What is wrong.
    pub message: String,
    /// Byte offset inside the value's text (records only).
    pub offset_in_value: Option<usize>,
}

enum Inner {
    Msg(String),
    At(String, usize),
}

impl From<String> for Inner {
    fn from(s: String) -> Self {
        Inner::Msg(s)
    }
}

fn convert_inner(spec: &ParamSpec, v: &SValue, record_text: &str, base: &std::path::Path) -> Result<PValue, Inner> {
    if let ParamKind::Record { canon, .. } = &spec.kind {
        let text = canon(record_text).map_err(|e| {
            let off = crate::graph::ron_span::offset_of(record_text, e.span.start.line, e.span.start.col);
            Inner::At(e.code.to_string(), off)
        })?;
        return Ok(PValue::Record(text));
    }
    convert_plain(spec, v, base).map_err(Inner::Msg)
}

fn convert_plain(spec: &ParamSpec, v: &SValue, base: &std::path::Path) -> Result<PValue, String> {
    let want = || format!("expected {}, found {}", spec.kind.describe(), v.shape());
    match &spec.kind {
        ParamKind::Float { min, max } => {
            let x = match v.kind {
                VKind::Float(x) => x,
                VKind::Int(i) => i as f64,
                _ => return Err(want()),
            };
            if !x.is_finite() {
                return Err(format!("`{}` must be finite, got {x}", spec.name));
            }
            if x < *min || x > *max {
                return Err(format!("`{}` = {x} is outside [{min}, {max}] {}", spec.name, spec.unit));
            }
            Ok(PValue::Float(x))
        }
        ParamKind::Int { min, max } => match v.kind {
            VKind::Int(i) if i < *min || i > *max => {
                Err(format!("`{}` = {i} is outside [{min}, {max}] {}", spec.name, spec.unit))
            }
            VKind::Int(i) => Ok(PValue::Int(i)),
            _ => Err(want()),
        },
        ParamKind::Bool => match v.kind {
            VKind::Bool(b) => Ok(PValue::Bool(b)),
            _ => Err(want()),
        },
        ParamKind::Str => v.as_str().map(|s| PValue::Str(s.into())).ok_or_else(want),
        ParamKind::Choice(options) => {
            let s = v.as_str().ok_or_else(want)?;
            if options.contains(&s) {
                Ok(PValue::Str(s.into()))
            } else {
                Err(format!("`{s}` is not one of {}", options.join(", ")))
            }
        }
        ParamKind::Path | ParamKind::OutPath => {
            let s = v.as_str().ok_or_else(want)?;
            let p = base.join(s);
            if matches!(spec.kind, ParamKind::Path) && !p.exists() {
                return Err(format!("file `{s}` does not exist (looked for {})", p.display()));
            }
            Ok(PValue::Path(p))
        }
        ParamKind::Floats { len, min, max } => {
            let VKind::List(items) = &v.kind else {
                return Err(want());
            };
            if items.len() != *len {
                return Err(format!("expected {len} numbers, found {}", items.len()));
            }
            let mut out = Vec::with_capacity(*len);
            for it in items {
                let x = match it.kind {
                    VKind::Float(x) => x,
                    VKind::Int(i) => i as f64,
                    _ => return Err(want()),
                };
                if !x.is_finite() || x < *min || x > *max {
                    return Err(format!("element {x} of `{}` is outside [{min}, {max}] {}", spec.name, spec.unit));
                }
                out.push(x);
            }
            Ok(PValue::Floats(out))
        }
        ParamKind::Ints { len, min, max } => {
            let VKind::List(items) = &v.kind else {
                return Err(want());
            };
            if items.len() != *len {
                return Err(format!("expected {len} integers, found {}", items.len()));
            }
            let mut out = Vec::with_capacity(*len);
            for it in items {
                let VKind::Int(i) = it.kind else {
                    return Err(want());
                };
                if i < *min || i > *max {
                    return Err(format!("element {i} of `{}` is outside [{min}, {max}] {}", spec.name, spec.unit));
                }
                out.push(i);
            }
            Ok(PValue::Ints(out))
        }
        ParamKind::Strs => {
            let VKind::List(items) = &v.kind else {
                return Err(want());
            };
            items
                .iter()
                .map(|i| i.as_str().map(String::from).ok_or_else(want))
                .collect::<Result<_, _>>()
                .map(PValue::Strs)
        }
        ParamKind::Record { .. } => unreachable!("records are converted by convert_inner"),
    }
}

/// The `canon` function of a [`ParamKind::Record`] for a serde type `T`.
pub fn canon_ron<T: serde::de::DeserializeOwned + Serialize>(text: &str) -> Result<String, ron::error::SpannedError> {
    let v: T = ron::from_str(text)?;
    ron::to_string(&v).map_err(|code| ron::error::SpannedError {
        code,
        span: ron::error::Span {
            start: ron::error::Position { line: 1, col: 1 },
            end: ron::error::Position { line: 1, col: 1 },
        },
    })
}
