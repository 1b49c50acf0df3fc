//! A small RON reader that keeps byte spans on every value.
//!
//! The `ron` crate reports positions only for syntax errors; graph validation needs the position
//! of every node, parameter and input to point at the offending text, so graph files are read
//! with this span-keeping parser. Typed parameter records (tissue tables, plans) are still
//! deserialised by `ron` itself from the exact source slice, with `deny_unknown_fields`.

use std::ops::Range;

/// A byte range in one source file.
pub type Span = Range<usize>;

/// A value with the span of its source text.
#[derive(Clone, Debug, PartialEq)]
pub struct SValue {
    /// The value.
    pub kind: VKind,
    /// Byte range of the value's text.
    pub span: Span,
}

/// The RON value shapes a graph file may use.
#[derive(Clone, Debug, PartialEq)]
pub enum VKind {
    /// `true` / `false`.
    Bool(bool),
    /// An integer literal.
    Int(i64),
    /// A float literal.
    Float(f64),
    /// A string literal.
    Str(String),
    /// A bare identifier: a unit enum variant such as `Default` or `None`.
    Ident(String),
    /// `[a, b, ...]`.
    List(Vec<SValue>),
    /// `{ key: value, ... }`.
    Map(Vec<(SValue, SValue)>),
    /// `Name(field: value, ...)` or `(field: value, ...)`.
    Struct(Option<String>, Vec<(String, Span, SValue)>),
    /// `Name(a, b)` or `(a, b)`.
    Tuple(Option<String>, Vec<SValue>),
}

impl SValue {
    /// Short name of the value's shape, for error messages.
    pub fn shape(&self) -> &'static str {
        match &self.kind {
            VKind::Bool(_) => "a bool",
            VKind::Int(_) => "an integer",
            VKind::Float(_) => "a float",
            VKind::Str(_) => "a string",
            VKind::Ident(_) => "an identifier",
            VKind::List(_) => "a list",
            VKind::Map(_) => "a map",
            VKind::Struct(..) => "a struct",
            VKind::Tuple(..) => "a tuple",
        }
    }
    /// The string content, if this is a string literal.
    pub fn as_str(&self) -> Option<&str> {
        match &self.kind {
            VKind::Str(s) => Some(s),
            _ => None,
        }
    }
}

/// A syntax error at a byte offset.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntaxError {
    /// What was expected or found.
    pub message: String,
    /// Where.
    pub span: Span,
}

/// Parses one RON value (with surrounding whitespace and comments) from `src`.
pub fn parse(src: &str) -> Result<SValue, SyntaxError> {
    let mut p = Parser { src, bytes: src.as_bytes(), pos: 0, depth: 0 };
    p.skip_ws()?;
    // RON allows a leading `#![enable(...)]` attribute; skip it.
    while p.peek() == Some(b'#') {
        while let Some(c) = p.peek() {
            p.pos += 1;
            if c == b']' {
                break;
            }
        }
        p.skip_ws()?;
    }
    let v = p.value()?;
    p.skip_ws()?;
    if p.pos < p.bytes.len() {
        return Err(p.err_here("unexpected text after the value"));
    }
    Ok(v)
}

/// Deepest nesting of lists, maps and tuples accepted; real graphs nest four or five levels,
/// and the limit keeps a hostile file from overflowing the stack.
pub const MAX_DEPTH: usize = 128;

struct Parser<'a> {
    src: &'a str,
    bytes: &'a [u8],
    pos: usize,
    depth: usize,
}

impl Parser<'_> {
    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.pos).copied()
    }

    fn err_here(&self, msg: &str) -> SyntaxError {
        let end = (self.pos + 1).min(self.bytes.len()).max(self.pos);
        SyntaxError { message: msg.to_string(), span: self.pos..end }
    }

    fn skip_ws(&mut self) -> Result<(), SyntaxError> {
        loop {
            match self.peek() {
                Some(c) if c.is_ascii_whitespace() => self.pos += 1,
                Some(b'/') if self.bytes.get(self.pos + 1) == Some(&b'/') => {
                    while let Some(c) = self.peek() {
                        if c == b'\n' {
                            break;
                        }
                        self.pos += 1;
                    }
                }
                Some(b'/') if self.bytes.get(self.pos + 1) == Some(&b'*') => {
                    let start = self.pos;
                    self.pos += 2;
                    let mut depth = 1;
                    while depth > 0 {
                        match (self.peek(), self.bytes.get(self.pos + 1)) {
                            (None, _) => {
                                return Err(SyntaxError {
                                    message: "unterminated block comment".into(),
                                    span: start..start + 2,
                                })
                            }
                            (Some(b'*'), Some(b'/')) => {
                                depth -= 1;
                                self.pos += 2;
                            }
                            (Some(b'/'), Some(b'*')) => {
                                depth += 1;
                                self.pos += 2;
                            }
                            _ => self.pos += 1,
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    fn expect(&mut self, c: u8, what: &str) -> Result<(), SyntaxError> {
        self.skip_ws()?;
        if self.peek() == Some(c) {
            self.pos += 1;
            Ok(())
        } else {
            Err(self.err_here(&format!("expected {what}")))
        }
    }

    fn value(&mut self) -> Result<SValue, SyntaxError> {
        if self.depth >= MAX_DEPTH {
            return Err(self.err_here(&format!("values nested more than {MAX_DEPTH} levels deep")));
        }
        self.depth += 1;
        let v = self.value_inner();
        self.depth -= 1;
        v
    }

    fn value_inner(&mut self) -> Result<SValue, SyntaxError> {
        self.skip_ws()?;
        let start = self.pos;
        let kind = match self.peek() {
            None => return Err(self.err_here("expected a value, found the end of the file")),
            Some(b'"') => VKind::Str(self.string()?),
            Some(b'r') if matches!(self.bytes.get(self.pos + 1), Some(b'"') | Some(b'#')) => {
                VKind::Str(self.raw_string()?)
            }
            Some(b'[') => {
                self.pos += 1;
                let mut items = vec![];
                loop {
                    self.skip_ws()?;
                    if self.peek() == Some(b']') {
                        self.pos += 1;
                        break;
                    }
                    items.push(self.value()?);
                    self.skip_ws()?;
                    match self.peek() {
                        Some(b',') => self.pos += 1,
                        Some(b']') => {}
                        _ => return Err(self.err_here("expected `,` or `]` in a list")),
                    }
                }
                VKind::List(items)
            }
            Some(b'{') => {
                self.pos += 1;
                let mut entries = vec![];
                loop {
                    self.skip_ws()?;
                    if self.peek() == Some(b'}') {
                        self.pos += 1;
                        break;
                    }
                    let k = self.map_key()?;
                    self.expect(b':', "`:` after a map key")?;
                    let v = self.value()?;
                    entries.push((k, v));
                    self.skip_ws()?;
                    match self.peek() {
                        Some(b',') => self.pos += 1,
                        Some(b'}') => {}
                        _ => return Err(self.err_here("expected `,` or `}` in a map")),
                    }
                }
                VKind::Map(entries)
            }
            Some(b'(') => self.paren(None)?,
            Some(c) if c == b'-' || c == b'+' || c == b'.' || c.is_ascii_digit() => self.number()?,
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => {
                let id = self.ident();
                match id.as_str() {
                    "true" => VKind::Bool(true),
                    "false" => VKind::Bool(false),
                    "inf" => VKind::Float(f64::INFINITY),
                    "NaN" => VKind::Float(f64::NAN),
                    _ => {
                        let save = self.pos;
                        self.skip_ws()?;
                        if self.peek() == Some(b'(') {
                            self.paren(Some(id))?
                        } else {
                            self.pos = save;
                            VKind::Ident(id)
                        }
                    }
                }
            }
            Some(_) => return Err(self.err_here("expected a value")),
        };
        Ok(SValue { kind, span: start..self.pos })
    }

    /// Map keys are values; bare identifiers are accepted as string keys for convenience.
    fn map_key(&mut self) -> Result<SValue, SyntaxError> {
        self.skip_ws()?;
        let start = self.pos;
        if matches!(self.peek(), Some(c) if c.is_ascii_alphabetic() || c == b'_') {
            let id = self.ident();
            return Ok(SValue { kind: VKind::Str(id), span: start..self.pos });
        }
        self.value()
    }

    fn paren(&mut self, name: Option<String>) -> Result<VKind, SyntaxError> {
        self.expect(b'(', "`(`")?;
        self.skip_ws()?;
        // A struct when the first item is `ident :` (but not `::`).
        let save = self.pos;
        let is_struct = if matches!(self.peek(), Some(c) if c.is_ascii_alphabetic() || c == b'_') {
            self.ident();
            self.skip_ws()?;
            let r = self.peek() == Some(b':');
            self.pos = save;
            r
        } else {
            self.peek() == Some(b')') && name.is_none()
        };
        if is_struct {
            let mut fields = vec![];
            loop {
                self.skip_ws()?;
                if self.peek() == Some(b')') {
                    self.pos += 1;
                    break;
                }
                let fstart = self.pos;
                if !matches!(self.peek(), Some(c) if c.is_ascii_alphabetic() || c == b'_') {
                    return Err(self.err_here("expected a field name"));
                }
                let f = self.ident();
                let fspan = fstart..self.pos;
                self.expect(b':', "`:` after a field name")?;
                let v = self.value()?;
                fields.push((f, fspan, v));
                self.skip_ws()?;
                match self.peek() {
                    Some(b',') => self.pos += 1,
                    Some(b')') => {}
                    _ => return Err(self.err_here("expected `,` or `)` after a field")),
                }
            }
            Ok(VKind::Struct(name, fields))
        } else {
            let mut items = vec![];
            loop {
                self.skip_ws()?;
                if self.peek() == Some(b')') {
                    self.pos += 1;
                    break;
                }
                items.push(self.value()?);
                self.skip_ws()?;
                match self.peek() {
                    Some(b',') => self.pos += 1,
                    Some(b')') => {}
                    _ => return Err(self.err_here("expected `,` or `)` in a tuple")),
                }
            }
            Ok(VKind::Tuple(name, items))
        }
    }

    fn ident(&mut self) -> String {
        let start = self.pos;
        while matches!(self.peek(), Some(c) if c.is_ascii_alphanumeric() || c == b'_') {
            self.pos += 1;
        }
        self.src[start..self.pos].to_string()
    }

    fn number(&mut self) -> Result<VKind, SyntaxError> {
        let start = self.pos;
        if matches!(self.peek(), Some(b'-') | Some(b'+')) {
            self.pos += 1;
        }
        if self.src[self.pos..].starts_with("inf") {
            self.pos += 3;
            let neg = self.bytes[start] == b'-';
            return Ok(VKind::Float(if neg { f64::NEG_INFINITY } else { f64::INFINITY }));
        }
        let mut is_float = false;
        while let Some(c) = self.peek() {
            match c {
                b'0'..=b'9' | b'_' => {}
                b'.' => is_float = true,
                b'e' | b'E' => {
                    is_float = true;
                    if matches!(self.bytes.get(self.pos + 1), Some(b'-') | Some(b'+')) {
                        self.pos += 1;
                    }
                }
                _ => break,
            }
            self.pos += 1;
        }
        let text: String = self.src[start..self.pos].chars().filter(|&c| c != '_').collect();
        let span = start..self.pos;
        if is_float {
            text.parse::<f64>()
                .map(VKind::Float)
                .map_err(|_| SyntaxError { message: format!("`{text}` is not a number"), span })
        } else {
            text.parse::<i64>()
                .map(VKind::Int)
                .map_err(|_| SyntaxError { message: format!("`{text}` is not an integer (or is out of range)"), span })
        }
    }

    fn string(&mut self) -> Result<String, SyntaxError> {
        let start = self.pos;
        self.pos += 1;
        let mut out = String::new();
        loop {
            let rest = &self.src[self.pos..];
            let Some(c) = rest.chars().next() else {
                return Err(SyntaxError { message: "unterminated string".into(), span: start..start + 1 });
            };
            self.pos += c.len_utf8();
            match c {
                '"' => return Ok(out),
                '\\' => {
                    let Some(e) = self.src[self.pos..].chars().next() else {
                        return Err(SyntaxError { message: "unterminated string".into(), span: start..start + 1 });
                    };
                    self.pos += e.len_utf8();
                    match e {
                        'n' => out.push('\n'),
                        't' => out.push('\t'),
                        'r' => out.push('\r'),
                        '0' => out.push('\0'),
                        '\\' => out.push('\\'),
                        '"' => out.push('"'),
                        '\'' => out.push('\''),
                        _ => {
                            return Err(SyntaxError {
                                message: format!("unknown escape `\\{e}` in a string"),
                                span: self.pos - 2..self.pos,
                            })
                        }
                    }
                }
                c => out.push(c),
            }
        }
    }

    fn raw_string(&mut self) -> Result<String, SyntaxError> {
        let start = self.pos;
        self.pos += 1;
        let mut hashes = 0;
        while self.peek() == Some(b'#') {
            hashes += 1;
            self.pos += 1;
        }
        if self.peek() != Some(b'"') {
            return Err(self.err_here("expected `\"` to open a raw string"));
        }
        self.pos += 1;
        let close = format!("\"{}", "#".repeat(hashes));
        match self.src[self.pos..].find(&close) {
            Some(i) => {
                let s = self.src[self.pos..self.pos + i].to_string();
                self.pos += i + close.len();
                Ok(s)
            }
            None => Err(SyntaxError { message: "unterminated raw string".into(), span: start..start + 1 }),
        }
    }
}

/// 1-based (line, column) of a byte offset; columns count characters.
pub fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = &src[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map(|l| l.chars().count()).unwrap_or(0) + 1;
    (line, col)
}

/// Byte offset of a 1-based (line, column) position.
pub fn offset_of(src: &str, line: usize, col: usize) -> usize {
    let mut off = 0;
    for (i, l) in src.split_inclusive('\n').enumerate() {
        if i + 1 == line {
            return off + l.char_indices().nth(col.saturating_sub(1)).map(|(b, _)| b).unwrap_or(l.len());
        }
        off += l.len();
    }
    src.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_graph_like_document_with_comments() {
        let src = r#"// head
        Graph(version: 1, /* c */ nodes: { "a": (kind: "K", params: { x: 1.5, y: [1, 2], z: Some(3) }) })"#;
        let v = parse(src).unwrap();
        let VKind::Struct(Some(name), fields) = &v.kind else { panic!("not a struct: {v:?}") };
        assert_eq!(name, "Graph");
        assert_eq!(fields[0].0, "version");
        assert_eq!(fields[0].2.kind, VKind::Int(1));
        assert_eq!(&src[fields[1].2.span.clone()][..1], "{");
    }

    #[test]
    fn reports_the_position_of_a_syntax_error() {
        let src = "(\n  a: 1,\n  b: ]\n)";
        let e = parse(src).unwrap_err();
        assert_eq!(line_col(src, e.span.start), (3, 6));
    }

    #[test]
    fn line_col_and_offset_round_trip() {
        let src = "ab\ncdé\nf";
        for off in [0, 1, 3, 5, 8] {
            let (l, c) = line_col(src, off);
            assert_eq!(offset_of(src, l, c), off);
        }
    }

    #[test]
    fn numbers_strings_and_idents() {
        let v = parse(r#"[-1, 2.5e3, "q\"x", r"raw", None, true, 1_000]"#).unwrap();
        let VKind::List(items) = v.kind else { panic!() };
        let kinds: Vec<VKind> = items.into_iter().map(|i| i.kind).collect();
        assert_eq!(
            kinds,
            vec![
                VKind::Int(-1),
                VKind::Float(2500.0),
                VKind::Str("q\"x".into()),
                VKind::Str("raw".into()),
                VKind::Ident("None".into()),
                VKind::Bool(true),
                VKind::Int(1000)
            ]
        );
    }
}
