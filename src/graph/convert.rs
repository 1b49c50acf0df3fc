//! Converting a parsed graph value into a parameter value: type, range, choices, paths and
//! records, each with a message that says what was expected.

use super::ron_span::{SValue, VKind};
use crate::param::{describe, interval, PValue, ParamKind, ParamSpec};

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
        let json = canon(record_text).map_err(|e| {
            let off = super::ron_span::offset_of(record_text, e.span.start.line, e.span.start.col);
            Inner::At(e.code.to_string(), off)
        })?;
        return Ok(PValue::Record(json.to_string()));
    }
    convert_plain(spec, v, base).map_err(Inner::Msg)
}

fn convert_plain(spec: &ParamSpec, v: &SValue, base: &std::path::Path) -> Result<PValue, String> {
    let want = || format!("expected {}, found {}", describe(&spec.kind), v.shape());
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
            let below = if min.is_open() { x <= min.value() } else { x < min.value() };
            let above = if max.is_open() { x >= max.value() } else { x > max.value() };
            if below || above {
                return Err(format!("`{}` = {x} is outside {} {}", spec.name, interval(*min, *max), spec.unit));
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
        ParamKind::InFile | ParamKind::OutFile => {
            let s = v.as_str().ok_or_else(want)?;
            let p = base.join(s);
            if matches!(spec.kind, ParamKind::InFile) && !p.exists() {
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
        ParamKind::Strs(choices) => {
            let VKind::List(items) = &v.kind else {
                return Err(want());
            };
            let list: Vec<String> =
                items.iter().map(|i| i.as_str().map(String::from).ok_or_else(want)).collect::<Result<_, _>>()?;
            if let (Some(c), Some(bad)) = (choices, list.iter().find(|s| !choices.unwrap_or(&[]).contains(&s.as_str())))
            {
                return Err(format!("`{bad}` is not one of {}", c.join(", ")));
            }
            Ok(PValue::Strs(list))
        }
        ParamKind::Record { .. } => unreachable!("records are converted by convert_inner"),
    }
}
