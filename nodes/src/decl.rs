//! Parameter declarations: each algorithm's params struct carries a plain-data table of its
//! fields (name, unit, range, choices, doc, file role) next to its serde derive and `Default`.
//!
//! The table is the one place a parameter is declared. Defaults are not repeated in it: they
//! are read from the struct's `Default` value, so the two cannot drift. The engine turns the
//! table into graph validation, `faceflow nodes` listings and cache keys; this crate knows
//! nothing of the engine.

use serde::de::DeserializeOwned;
use serde::Serialize;

/// One end of a numeric range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// The value itself is accepted (`[a, …` or `…, b]`).
    Closed(f64),
    /// The value itself is refused (`(a, …` or `…, b)`), e.g. λ ∈ (0, 1).
    Open(f64),
}

impl Bound {
    /// The limit value.
    pub fn value(self) -> f64 {
        match self {
            Bound::Closed(v) | Bound::Open(v) => v,
        }
    }
    /// Whether the limit itself is excluded.
    pub fn is_open(self) -> bool {
        matches!(self, Bound::Open(_))
    }
}

/// What a field accepts.
#[derive(Clone, Debug)]
pub enum FieldKind {
    /// A float within `[min, max]` (either end may be open).
    Float {
        /// Lower limit.
        min: Bound,
        /// Upper limit.
        max: Bound,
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
    /// One of a fixed set of names (a serde enum or a string field).
    Choice(&'static [&'static str]),
    /// A file or folder the node reads; its content, not its name, is part of the cache key.
    InFile,
    /// A file or folder the node writes.
    OutFile,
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
    /// A list of strings; with choices, each must be one of them.
    Strs(Option<&'static [&'static str]>),
    /// A structured record (a plan, a tissue table) written inline in RON or `include`d.
    Record {
        /// Name of the Rust type, for docs.
        type_name: &'static str,
        /// Parses the RON text into the record type and returns its canonical JSON form.
        canon: fn(&str) -> Result<serde_json::Value, ron::error::SpannedError>,
        /// The record type's JSON schema (draft 2020-12), for tools that write records.
        schema: fn() -> serde_json::Value,
    },
}

/// One declared field of a params struct.
#[derive(Clone, Debug)]
pub struct Field {
    /// Name as written in graph files (the serde field name).
    pub name: &'static str,
    /// Accepted values.
    pub kind: FieldKind,
    /// Unit ("mm", "HU", "Pa", "" when dimensionless).
    pub unit: &'static str,
    /// One-line documentation.
    pub doc: &'static str,
    /// Whether the graph must give it (no meaningful default).
    pub required: bool,
    /// Whether it may be left out, meaning "none" (an `Option` field).
    pub optional: bool,
}

impl Field {
    fn new(name: &'static str, kind: FieldKind, unit: &'static str, doc: &'static str) -> Self {
        Self { name, kind, unit, doc, required: false, optional: false }
    }
    /// A float in the closed range `[min, max]`.
    pub fn float(name: &'static str, min: f64, max: f64, unit: &'static str, doc: &'static str) -> Self {
        Self::new(name, FieldKind::Float { min: Bound::Closed(min), max: Bound::Closed(max) }, unit, doc)
    }
    /// A float with explicit bounds, e.g. `Bound::Open(0.0), Bound::Open(1.0)` for (0, 1).
    pub fn float_in(name: &'static str, min: Bound, max: Bound, unit: &'static str, doc: &'static str) -> Self {
        Self::new(name, FieldKind::Float { min, max }, unit, doc)
    }
    /// An integer in `[min, max]`.
    pub fn int(name: &'static str, min: i64, max: i64, unit: &'static str, doc: &'static str) -> Self {
        Self::new(name, FieldKind::Int { min, max }, unit, doc)
    }
    /// A bool.
    pub fn bool(name: &'static str, doc: &'static str) -> Self {
        Self::new(name, FieldKind::Bool, "", doc)
    }
    /// Any string.
    pub fn string(name: &'static str, doc: &'static str) -> Self {
        Self::new(name, FieldKind::Str, "", doc)
    }
    /// One of `choices`.
    pub fn choice(name: &'static str, choices: &'static [&'static str], doc: &'static str) -> Self {
        Self::new(name, FieldKind::Choice(choices), "", doc)
    }
    /// A file or folder to read (required unless `.optional()`).
    pub fn in_file(name: &'static str, doc: &'static str) -> Self {
        Self { required: true, ..Self::new(name, FieldKind::InFile, "", doc) }
    }
    /// A file or folder to write; its default is the struct's default path.
    pub fn out_file(name: &'static str, doc: &'static str) -> Self {
        Self::new(name, FieldKind::OutFile, "", doc)
    }
    /// Exactly `len` floats in `[min, max]`.
    pub fn floats(name: &'static str, len: usize, min: f64, max: f64, unit: &'static str, doc: &'static str) -> Self {
        Self::new(name, FieldKind::Floats { len, min, max }, unit, doc)
    }
    /// Exactly `len` integers in `[min, max]`.
    pub fn ints(name: &'static str, len: usize, min: i64, max: i64, unit: &'static str, doc: &'static str) -> Self {
        Self::new(name, FieldKind::Ints { len, min, max }, unit, doc)
    }
    /// A list of strings.
    pub fn strs(name: &'static str, doc: &'static str) -> Self {
        Self::new(name, FieldKind::Strs(None), "", doc)
    }
    /// A list of strings, each one of `choices`.
    pub fn strs_of(name: &'static str, choices: &'static [&'static str], doc: &'static str) -> Self {
        Self::new(name, FieldKind::Strs(Some(choices)), "", doc)
    }
    /// A record of type `T`, written inline in RON or `include("file.ron")`d.
    pub fn record<T: DeserializeOwned + Serialize + schemars::JsonSchema>(
        name: &'static str,
        type_name: &'static str,
        doc: &'static str,
    ) -> Self {
        Self::new(name, FieldKind::Record { type_name, canon: canon_record::<T>, schema: record_schema::<T> }, "", doc)
    }
    /// Makes the field required: the graph must give it.
    pub fn required(mut self) -> Self {
        self.required = true;
        self
    }
    /// Makes the field optional: left out, it is "none" (the struct field is an `Option`).
    pub fn optional(mut self) -> Self {
        self.optional = true;
        self.required = false;
        self
    }
}

/// Parses RON text as `T` and returns `T`'s canonical JSON (comments and layout gone).
pub fn canon_record<T: DeserializeOwned + Serialize>(
    text: &str,
) -> Result<serde_json::Value, ron::error::SpannedError> {
    let v: T = ron::from_str(text)?;
    serde_json::to_value(&v).map_err(|e| ron::error::SpannedError {
        code: ron::Error::Message(e.to_string()),
        span: ron::error::Span {
            start: ron::error::Position { line: 1, col: 1 },
            end: ron::error::Position { line: 1, col: 1 },
        },
    })
}

/// The JSON schema of a record type.
pub fn record_schema<T: schemars::JsonSchema>() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(T)).unwrap_or(serde_json::Value::Null)
}

/// A params struct with its declaration: the one place a node's parameters are defined.
pub trait Declared: Serialize + DeserializeOwned + Default + Clone + Send + Sync + 'static {
    /// The field table, in the order listings show it.
    fn fields() -> Vec<Field>;
    /// Cross-field checks beyond each field's own range; run when the graph is loaded.
    fn validate(&self) -> crate::Result<()> {
        Ok(())
    }
}

/// Parameters of a node that takes none.
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct NoParams {}

impl Declared for NoParams {
    fn fields() -> Vec<Field> {
        vec![]
    }
}

/// Checks that `P`'s field table names exactly its serde fields, once each (a declaration that
/// drifted from its struct is a bug, refused when the catalog is built).
pub fn check_declaration<P: Declared>() -> Result<(), String> {
    let mut fields: Vec<&str> = P::fields().iter().map(|f| f.name).collect();
    let mut keys: Vec<String> = defaults::<P>().keys().cloned().collect();
    fields.sort_unstable();
    keys.sort_unstable();
    if fields.windows(2).any(|w| w[0] == w[1]) {
        return Err(format!("{}: a field is declared twice: {fields:?}", std::any::type_name::<P>()));
    }
    if fields != keys.iter().map(String::as_str).collect::<Vec<_>>() {
        return Err(format!(
            "{}: declared fields {fields:?} are not the serde fields {keys:?}",
            std::any::type_name::<P>()
        ));
    }
    Ok(())
}

/// The default value of every field of `P`, as JSON, by field name.
pub fn defaults<P: Declared>() -> serde_json::Map<String, serde_json::Value> {
    match serde_json::to_value(P::default()) {
        Ok(serde_json::Value::Object(m)) => m,
        _ => serde_json::Map::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Debug, Serialize, serde::Deserialize)]
    struct Demo {
        lambda: f64,
        path: Option<std::path::PathBuf>,
    }
    impl Default for Demo {
        fn default() -> Self {
            Self { lambda: 0.5, path: None }
        }
    }
    impl Declared for Demo {
        fn fields() -> Vec<Field> {
            vec![
                Field::float_in("lambda", Bound::Open(0.0), Bound::Open(1.0), "", "smoothing factor"),
                Field::in_file("path", "a file").optional(),
            ]
        }
    }

    #[test]
    fn defaults_come_from_the_struct_default() {
        let d = defaults::<Demo>();
        assert_eq!(d["lambda"], serde_json::json!(0.5));
        assert_eq!(d["path"], serde_json::Value::Null);
        let f = Demo::fields();
        assert!(f[1].optional && !f[1].required);
        assert!(matches!(f[0].kind, FieldKind::Float { min: Bound::Open(_), .. }));
    }

    #[test]
    fn a_declaration_must_name_exactly_the_serde_fields() {
        assert_eq!(check_declaration::<Demo>(), Ok(()));
        #[derive(Clone, Debug, Default, Serialize, serde::Deserialize)]
        struct Drifted {
            a: f64,
            b: f64,
        }
        impl Declared for Drifted {
            fn fields() -> Vec<Field> {
                vec![Field::float("a", 0.0, 1.0, "", "a"), Field::float("c", 0.0, 1.0, "", "c")]
            }
        }
        assert!(check_declaration::<Drifted>().unwrap_err().contains("not the serde fields"));
    }

    #[test]
    fn record_fields_carry_their_json_schema() {
        let f = Field::record::<Vec<f64>>("xs", "[f64]", "numbers");
        let FieldKind::Record { schema, .. } = f.kind else { panic!("a record") };
        let s = schema();
        assert_eq!(s["type"], "array");
        assert_eq!(s["items"]["type"], "number");
    }

    #[test]
    fn records_canonicalise_to_json() {
        let a = canon_record::<Vec<f64>>("[1, 2.5, // c\n 3]").unwrap();
        assert_eq!(a, serde_json::json!([1.0, 2.5, 3.0]));
        assert!(canon_record::<Vec<f64>>("[1, ").is_err());
    }
}
