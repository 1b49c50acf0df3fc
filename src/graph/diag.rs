//! Graph diagnostics: an error at a place in a source file, rendered with a snippet by miette.

use super::ron_span::{line_col, Span};
use std::path::{Path, PathBuf};

/// The source files a graph was read from (the graph and its includes).
#[derive(Clone, Debug, Default)]
pub struct SourceMap {
    files: Vec<(PathBuf, String)>,
}

/// Index of a file in a [`SourceMap`].
pub type FileId = usize;

impl SourceMap {
    /// Adds a file's text and returns its id.
    pub fn add(&mut self, path: &Path, text: String) -> FileId {
        self.files.push((path.to_path_buf(), text));
        self.files.len() - 1
    }
    /// The path of a file.
    pub fn path(&self, id: FileId) -> &Path {
        &self.files[id].0
    }
    /// The text of a file.
    pub fn text(&self, id: FileId) -> &str {
        &self.files[id].1
    }
    /// All file paths.
    pub fn paths(&self) -> impl Iterator<Item = &Path> {
        self.files.iter().map(|(p, _)| p.as_path())
    }
}

/// One validation error.
#[derive(Clone, Debug, PartialEq)]
pub struct Diag {
    /// File the span refers to.
    pub file: FileId,
    /// Byte range of the offending text.
    pub span: Span,
    /// The node concerned, if any.
    pub node: Option<String>,
    /// What is wrong.
    pub message: String,
    /// How to fix it.
    pub help: Option<String>,
}

impl Diag {
    /// A diagnostic without help text.
    pub fn new(file: FileId, span: Span, node: Option<&str>, message: impl Into<String>) -> Self {
        Self { file, span, node: node.map(String::from), message: message.into(), help: None }
    }
    /// Adds help text.
    pub fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
    /// 1-based line and column of the start.
    pub fn line_col(&self, sources: &SourceMap) -> (usize, usize) {
        line_col(sources.text(self.file), self.span.start)
    }
    /// `file:line:col: node `x`: message` on one line.
    pub fn headline(&self, sources: &SourceMap) -> String {
        let (l, c) = self.line_col(sources);
        let node = self.node.as_ref().map(|n| format!("node `{n}`: ")).unwrap_or_default();
        format!("{}:{l}:{c}: {node}{}", sources.path(self.file).display(), self.message)
    }
    /// Renders with a source snippet (miette's graphical handler, no colours when not a terminal).
    pub fn render(&self, sources: &SourceMap) -> String {
        let src = miette::NamedSource::new(
            sources.path(self.file).display().to_string(),
            sources.text(self.file).to_string(),
        );
        let len = self.span.end.saturating_sub(self.span.start).max(1);
        let report = Rendered {
            headline: self.headline(sources),
            src,
            span: (self.span.start, len).into(),
            label: self.message.clone(),
            help: self.help.clone(),
        };
        let mut out = String::new();
        let handler =
            miette::GraphicalReportHandler::new_themed(if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
                miette::GraphicalTheme::unicode()
            } else {
                miette::GraphicalTheme::unicode_nocolor()
            });
        if handler.render_report(&mut out, &report).is_err() {
            return report.headline;
        }
        out
    }
}

#[derive(Debug, thiserror::Error, miette::Diagnostic)]
#[error("{headline}")]
struct Rendered {
    headline: String,
    #[source_code]
    src: miette::NamedSource<String>,
    #[label("{label}")]
    span: miette::SourceSpan,
    label: String,
    #[help]
    help: Option<String>,
}

/// The closest candidate by edit distance, if close enough to be a likely typo.
pub fn suggest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| (levenshtein(&word.to_lowercase(), &c.to_lowercase()), c))
        .filter(|(d, c)| *d <= 2.max(c.len() / 3))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            cur.push((prev[j] + usize::from(ca != *cb)).min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}
