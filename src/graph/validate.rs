//! Loading a graph file and validating the whole graph before anything runs.
//!
//! Every problem is collected (not just the first): syntax, schema version, unknown kinds,
//! unknown / missing / ill-typed / out-of-range parameters, unknown ports, dangling inputs, port
//! type mismatches and cycles (the whole cycle is named, found with `tarjan_scc`).

use super::convert::convert;
use super::diag::{suggest, Diag, FileId, SourceMap};
use super::ron_span::{line_col, parse, SValue, Span, VKind};
use crate::catalog::Catalog;
use crate::node::{CachePolicy, Node};
use crate::param::{describe, PValue, ParamKind, Params};
use crate::port::Hash;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A connection into a node's input port.
#[derive(Clone, Debug, PartialEq)]
pub struct Edge {
    /// The input port on this node: its name, or `name[i]` for item `i` of a repeatable port
    /// (the key under which the node finds the value).
    pub port: String,
    /// The item's position for a repeatable port.
    pub index: Option<usize>,
    /// Index of the upstream node.
    pub from: usize,
    /// The upstream node's output port.
    pub from_port: String,
}

/// A validated node.
#[derive(Clone)]
pub struct GraphNode {
    /// Name in the graph file.
    pub name: String,
    /// The node kind.
    pub node: Arc<dyn Node>,
    /// Validated parameters with defaults filled in.
    pub params: Params,
    /// Input connections, sorted by port.
    pub inputs: Vec<Edge>,
    /// Cache policy (the file's `cache:` or the kind's default).
    pub cache: CachePolicy,
    /// Content hashes of the files named by input-file parameters (companion files included).
    pub file_hashes: Vec<(String, Hash)>,
    /// Where each list item of a record parameter is written: `"plan.moves[1]"` →
    /// `"graphs/plan_phantom.ron:14:9"`, for messages naming a plan row. Not in the cache key:
    /// only error messages, which are never cached, may quote it.
    pub record_items: BTreeMap<String, String>,
    /// The typed parameters the node runs on.
    pub typed: crate::node::TypedParams,
    /// Canonical bytes of the typed parameters with input files replaced by their content
    /// hashes and output paths made absolute: the parameter part of the cache key.
    pub key_params: Vec<u8>,
    /// Where the node is declared.
    pub span: (FileId, Span),
}

impl std::fmt::Debug for GraphNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GraphNode").field("name", &self.name).field("kind", &self.node.spec().kind).finish()
    }
}

/// A validated graph, ready to schedule.
#[derive(Clone, Debug)]
pub struct Graph {
    /// The graph file.
    pub path: PathBuf,
    /// Its folder; relative paths resolve against it.
    pub dir: PathBuf,
    /// Nodes in file order.
    pub nodes: Vec<GraphNode>,
    /// A topological order (indices into `nodes`), ties broken by file order.
    pub order: Vec<usize>,
    /// The graph file and its includes.
    pub sources: SourceMap,
    /// Every file the graph depends on (graph, includes, path parameters), for `watch`.
    pub files: Vec<PathBuf>,
    /// The optional top-level `report: "file.html"` (resolved against the graph's folder).
    pub report: Option<PathBuf>,
    /// Every output path the nodes write (resolved as a write would reach it).
    pub outputs: Vec<PathBuf>,
}

impl Graph {
    /// Why the run may not write a file of its own (a recording, a report) at `p`: it is the
    /// graph, one of its includes or inputs, or a node's output.
    pub fn refuse_overwrite(&self, p: &Path, what: &str) -> Result<(), String> {
        let t = write_target(p);
        if self.files.iter().any(|f| write_target(f) == t) {
            return Err(format!("{what} `{}` is a file this graph reads; choose another path", p.display()));
        }
        if self.outputs.contains(&t) {
            return Err(format!(
                "{what} `{}` is also written by a node of this graph; choose another path",
                p.display()
            ));
        }
        Ok(())
    }
}

impl Graph {
    /// Index of a node by name.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.nodes.iter().position(|n| n.name == name)
    }
    /// Indices of `i`'s descendants (not including `i`).
    pub fn descendants(&self, i: usize) -> Vec<usize> {
        let mut children: Vec<Vec<usize>> = vec![vec![]; self.nodes.len()];
        for (j, m) in self.nodes.iter().enumerate() {
            for e in &m.inputs {
                children[e.from].push(j);
            }
        }
        let mut out = vec![];
        let mut stack = vec![i];
        let mut seen = vec![false; self.nodes.len()];
        while let Some(n) = stack.pop() {
            for &j in &children[n] {
                if !seen[j] {
                    seen[j] = true;
                    out.push(j);
                    stack.push(j);
                }
            }
        }
        out.sort_unstable();
        out
    }
}

/// Why a graph could not be loaded.
#[derive(Debug)]
pub enum LoadError {
    /// The graph file could not be read.
    Io(PathBuf, std::io::Error),
    /// The graph has errors.
    Invalid(Vec<Diag>, SourceMap),
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadError::Io(p, e) => write!(f, "cannot read graph file: {e} (file: {})", p.display()),
            LoadError::Invalid(diags, sources) => {
                for d in diags {
                    writeln!(f, "{}", d.headline(sources))?;
                }
                write!(f, "{} error(s)", diags.len())
            }
        }
    }
}

impl std::error::Error for LoadError {}

/// Reads, parses and validates a graph file against the catalog.
pub fn load(path: &Path, catalog: &Catalog) -> Result<Graph, LoadError> {
    let text = read_source(path).map_err(|e| LoadError::Io(path.to_path_buf(), e))?;
    load_str(path, text, catalog)
}

/// Parses and validates graph text as if it had been read from `path` (which need not exist:
/// it names the file in diagnostics, and `include(...)` and path parameters resolve against its
/// folder). Used by the fuzz targets and by tools that hold a graph in memory.
pub fn load_str(path: &Path, text: String, catalog: &Catalog) -> Result<Graph, LoadError> {
    load_str_with(path, text, catalog, &LoadOptions::default())
}

/// One `--set NODE.PARAM=RON_VALUE` override.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// Node name.
    pub node: String,
    /// Parameter name.
    pub param: String,
    /// The value, as RON text (`include("plan.ron")` works, relative to the working directory).
    pub value: String,
}

impl std::str::FromStr for Override {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (target, value) = s
            .split_once('=')
            .ok_or_else(|| format!("`--set {s}`: expected NODE.PARAM=VALUE, e.g. ct.path=\"scan/\""))?;
        let (node, param) = target
            .trim()
            .split_once('.')
            .ok_or_else(|| format!("`--set {s}`: expected NODE.PARAM before `=`, e.g. solve.poisson_ratio=0.45"))?;
        if node.is_empty() || param.is_empty() {
            return Err(format!("`--set {s}`: the node and the parameter names must not be empty"));
        }
        Ok(Override { node: node.into(), param: param.into(), value: value.into() })
    }
}

/// How a graph is loaded from the command line.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// `--set` overrides, each checked exactly like a value written in the file.
    pub overrides: Vec<Override>,
    /// The path policy: when set, every include and every file parameter must resolve inside
    /// one of these folders (the CLI passes the graph's folder, the working directory and each
    /// `--allow-path`); anything else is refused at validation, and its content is never read.
    pub allow: Option<Vec<PathBuf>>,
}

/// Reads a graph file and validates it with `--set` overrides and the path policy applied.
pub fn load_with(path: &Path, catalog: &Catalog, opts: &LoadOptions) -> Result<Graph, LoadError> {
    let text = read_source(path).map_err(|e| LoadError::Io(path.to_path_buf(), e))?;
    load_str_with(path, text, catalog, opts)
}

/// [`load_str`] with load options.
pub fn load_str_with(path: &Path, text: String, catalog: &Catalog, opts: &LoadOptions) -> Result<Graph, LoadError> {
    let overrides = &opts.overrides;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let text = text.strip_prefix('\u{feff}').map(str::to_string).unwrap_or(text);
    let mut sources = SourceMap::default();
    let file = sources.add(path, text);
    let mut v = Validator {
        catalog,
        sources,
        diags: vec![],
        dir: dir.clone(),
        files: vec![path.to_path_buf()],
        report: None,
        overrides: vec![],
        outputs: vec![],
        allow: opts.allow.as_ref().map(|dirs| dirs.iter().map(|d| write_target(d)).collect()),
    };
    v.add_overrides(overrides);
    let nodes = v.graph(file);
    v.unused_overrides();
    v.check_outputs();
    let order = v.order(&nodes);
    if !v.diags.is_empty() {
        v.diags.sort_by_key(|d| (d.file, d.span.start));
        return Err(LoadError::Invalid(v.diags, v.sources));
    }
    let outputs = v.outputs.iter().map(|o| write_target(&o.0)).collect();
    Ok(Graph {
        path: path.to_path_buf(),
        dir,
        nodes,
        order,
        sources: v.sources,
        files: v.files,
        report: v.report,
        outputs,
    })
}

struct Validator<'a> {
    catalog: &'a Catalog,
    sources: SourceMap,
    diags: Vec<Diag>,
    dir: PathBuf,
    files: Vec<PathBuf>,
    report: Option<PathBuf>,
    /// `--set` values: node, parameter, the value's own source file, its parse, whether used.
    overrides: Vec<(String, String, FileId, Option<SValue>, bool)>,
    /// Output paths: path, where it is given, node, parameter.
    outputs: Vec<(PathBuf, FileId, Span, String, &'static str)>,
    /// Folders paths must resolve inside (the path policy), if any.
    allow: Option<Vec<PathBuf>>,
}

/// Largest graph or included file read (a larger one, or `/dev/zero`, is refused).
pub const MAX_SOURCE_BYTES: u64 = 16 << 20;

/// Reads a graph source: a regular file of at most [`MAX_SOURCE_BYTES`], as UTF-8 (a leading
/// byte-order mark is dropped).
pub fn read_source(path: &Path) -> std::io::Result<String> {
    use std::io::Read;
    let f = crate::files::open_regular(path)?;
    let mut bytes = vec![];
    f.take(MAX_SOURCE_BYTES + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_SOURCE_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {} MiB; a graph or plan file is text of a few kB", MAX_SOURCE_BYTES >> 20),
        ));
    }
    let text = String::from_utf8(bytes)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, format!("not UTF-8 text: {e}")))?;
    Ok(text.strip_prefix('\u{feff}').map(str::to_string).unwrap_or(text))
}

/// The path a write to `p` would reach: links in its existing folders resolved, `..` removed.
fn write_target(p: &Path) -> PathBuf {
    let abs = crate::files::absolute(p);
    if let Ok(c) = std::fs::canonicalize(&abs) {
        return c;
    }
    match (abs.parent().and_then(|d| std::fs::canonicalize(d).ok()), abs.file_name()) {
        (Some(d), Some(n)) => d.join(n),
        _ => abs,
    }
}

/// Files a writer creates beside the one it is given (a MetaImage header's data file).
fn written_companions(p: &Path) -> Vec<PathBuf> {
    match p.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("mhd") => vec![p.with_extension("raw"), p.with_extension("zraw")],
        _ => vec![],
    }
}

/// A node as declared, before its inputs are resolved.
struct Decl {
    name: String,
    name_span: Span,
    node: Option<Arc<dyn Node>>,
    params: Params,
    inputs: Vec<(String, Span, String, Span, Option<usize>)>,
    cache: CachePolicy,
    file_hashes: Vec<(String, Hash)>,
    record_items: BTreeMap<String, String>,
    typed: Option<crate::node::TypedParams>,
    key_params: Vec<u8>,
}

impl Validator<'_> {
    fn err(&mut self, file: FileId, span: Span, node: Option<&str>, msg: impl Into<String>) -> &mut Diag {
        self.diags.push(Diag::new(file, span, node, msg));
        self.diags.last_mut().expect("just pushed")
    }

    /// The path policy's verdict on `p`: `None` when allowed, else the refusal (which never
    /// quotes the file's content).
    fn outside_policy(&self, p: &Path) -> Option<String> {
        let allow = self.allow.as_ref()?;
        let t = write_target(p);
        if allow.iter().any(|d| t.starts_with(d)) {
            return None;
        }
        Some(format!(
            "`{}` is outside the folders this graph may use (its own folder, the working directory and each --allow-path DIR); add --allow-path for the folder that holds it",
            t.display()
        ))
    }

    /// Refuses an output that would overwrite an input (the graph, an include, a file a node
    /// reads, or a companion of one) or that another output also writes.
    fn check_outputs(&mut self) {
        let mut inputs: Vec<PathBuf> = vec![];
        for f in &self.files {
            inputs.push(write_target(f));
            inputs.extend(faceflow_nodes::companions::companion_files(f).iter().map(|c| write_target(c)));
        }
        let mut seen: Vec<(PathBuf, String)> = vec![];
        let outputs = std::mem::take(&mut self.outputs);
        for (p, file, span, node, param) in &outputs {
            let mut targets = vec![write_target(p)];
            targets.extend(written_companions(p).iter().map(|c| write_target(c)));
            for t in targets {
                if inputs.contains(&t) {
                    self.err(*file, span.clone(), Some(node), format!(
                        "parameter `{param}`: the output `{}` is also read by this graph (the graph file, an include or an input); writing it would overwrite it",
                        t.display()
                    ));
                } else if let Some((_, other)) = seen.iter().find(|(q, _)| *q == t) {
                    self.err(
                        *file,
                        span.clone(),
                        Some(node),
                        format!(
                        "parameter `{param}`: `{}` is also written by {other}; two writers would overwrite each other",
                        t.display()
                    ),
                    );
                } else {
                    seen.push((t, format!("`{node}.{param}`")));
                }
            }
        }
        self.outputs = outputs;
    }

    fn add_overrides(&mut self, overrides: &[Override]) {
        for o in overrides {
            // Each value is its own source, named after the option, so errors point into it.
            let id = self.sources.add(Path::new(&format!("--set {}.{}", o.node, o.param)), o.value.clone());
            let parsed = match parse(self.sources.text(id)) {
                Ok(v) => Some(v),
                Err(e) => {
                    self.err(id, e.span, Some(&o.node), format!("syntax error in `--set` value: {}", e.message));
                    None
                }
            };
            self.overrides.push((o.node.clone(), o.param.clone(), id, parsed, false));
        }
    }

    fn unused_overrides(&mut self) {
        let unused: Vec<(String, FileId)> =
            self.overrides.iter().filter(|o| !o.4).map(|o| (o.0.clone(), o.2)).collect();
        for (node, id) in unused {
            let len = self.sources.text(id).len();
            self.err(id, 0..len, Some(&node), format!("`--set`: the graph has no node `{node}`"));
        }
    }

    /// This node's `--set` values as parameter entries (marked used).
    fn overrides_for(&mut self, node: &str) -> Vec<(FileId, String, Span, SValue)> {
        let mut out = vec![];
        for o in self.overrides.iter_mut().filter(|o| o.0 == node) {
            o.4 = true;
            if let Some(v) = &o.3 {
                out.push((o.2, o.1.clone(), v.span.clone(), v.clone()));
            }
        }
        out
    }

    fn graph(&mut self, file: FileId) -> Vec<GraphNode> {
        let root = match parse(self.sources.text(file)) {
            Ok(v) => v,
            Err(e) => {
                self.err(file, e.span, None, format!("syntax error: {}", e.message));
                return vec![];
            }
        };
        let VKind::Struct(name, fields) = &root.kind else {
            self.err(file, root.span.clone(), None, "a graph file holds one `Graph(version: 1, nodes: { ... })`")
                .help = Some("see the README's graph-file section for a complete example".into());
            return vec![];
        };
        if let Some(n) = name {
            if n != "Graph" {
                self.err(
                    file,
                    root.span.start..root.span.start + n.len(),
                    None,
                    format!("expected `Graph(...)`, found `{n}(...)`"),
                );
            }
        }
        let mut version = None;
        let mut nodes_v = None;
        let mut given: Vec<&str> = vec![];
        for (f, fspan, val) in fields {
            if given.contains(&f.as_str()) {
                self.err(file, fspan.clone(), None, format!("graph field `{f}` is given twice"));
                continue;
            }
            given.push(f.as_str());
            match f.as_str() {
                "version" => version = Some(val),
                "nodes" => nodes_v = Some(val),
                "description" => {}
                "report" => match val.as_str() {
                    Some(rel) => match crate::files::check_report_path(&self.dir.join(rel)) {
                        Ok(()) => self.report = Some(self.dir.join(rel)),
                        Err(msg) => {
                            self.err(file, val.span.clone(), None, format!("`report`: {msg}"));
                        }
                    },
                    None => {
                        self.err(
                            file,
                            val.span.clone(),
                            None,
                            "`report` is a path string such as \"../out/report.html\"",
                        );
                    }
                },
                other => {
                    let hint = suggest(other, ["version", "nodes", "description", "report"]);
                    let d = self.err(file, fspan.clone(), None, format!("unknown graph field `{other}`"));
                    d.help =
                        Some(hint.map_or("fields are `version`, `nodes`, `description` and `report`".into(), |h| {
                            format!("did you mean `{h}`?")
                        }));
                }
            }
        }
        match version.map(|v| &v.kind) {
            Some(VKind::Int(super::SCHEMA_VERSION)) => {}
            Some(_) => {
                let span = version.expect("matched Some").span.clone();
                self.err(
                    file,
                    span,
                    None,
                    format!("unsupported graph schema version; this build reads version {}", super::SCHEMA_VERSION),
                );
            }
            None => {
                self.err(
                    file,
                    root.span.start..root.span.start + 1,
                    None,
                    "missing `version: 1` (the graph schema version)",
                );
            }
        }
        let Some(nodes_v) = nodes_v else {
            self.err(file, root.span.start..root.span.start + 1, None, "missing `nodes: { ... }`");
            return vec![];
        };
        let VKind::Map(entries) = &nodes_v.kind else {
            self.err(
                file,
                nodes_v.span.clone(),
                None,
                format!("`nodes` must be a map from node name to node, found {}", nodes_v.shape()),
            );
            return vec![];
        };
        let mut decls: Vec<Decl> = vec![];
        for (k, val) in entries {
            let Some(name) = k.as_str() else {
                self.err(file, k.span.clone(), None, "node names are strings");
                continue;
            };
            if let Some(prev) = decls.iter().find(|d| d.name == name) {
                let (l, c) = line_col(self.sources.text(file), prev.name_span.start);
                self.err(
                    file,
                    k.span.clone(),
                    Some(name),
                    format!("duplicate node name (first declared at line {l}:{c})"),
                );
                continue;
            }
            if name.is_empty() || name.contains(['.', '/']) {
                self.err(file, k.span.clone(), Some(name), "node names must be non-empty and contain no `.` or `/`");
            }
            decls.push(self.node(file, name, k.span.clone(), val));
        }
        self.link(file, decls)
    }

    fn node(&mut self, file: FileId, name: &str, name_span: Span, val: &SValue) -> Decl {
        let mut decl = Decl {
            name: name.to_string(),
            name_span: name_span.clone(),
            node: None,
            params: Params::default(),
            inputs: vec![],
            cache: CachePolicy::Default,
            file_hashes: vec![],
            record_items: BTreeMap::new(),
            typed: None,
            key_params: vec![],
        };
        let VKind::Struct(_, fields) = &val.kind else {
            self.err(
                file,
                val.span.clone(),
                Some(name),
                format!("a node is `(kind: \"...\", params: {{...}}, inputs: {{...}})`, found {}", val.shape()),
            );
            return decl;
        };
        let mut kind = None;
        let mut params = None;
        let mut cache = None;
        let mut given: Vec<&str> = vec![];
        for (f, fspan, v) in fields {
            if given.contains(&f.as_str()) {
                self.err(file, fspan.clone(), Some(name), format!("node field `{f}` is given twice"));
                continue;
            }
            given.push(f.as_str());
            match f.as_str() {
                "kind" => kind = Some(v),
                "params" => params = Some(v),
                "inputs" => {
                    if let VKind::Map(entries) = &v.kind {
                        for (k, t) in entries {
                            match (k.as_str(), t.as_str(), &t.kind) {
                                (Some(port), Some(target), _) => {
                                    decl.inputs.push((port.into(), k.span.clone(), target.into(), t.span.clone(), None))
                                }
                                // A repeatable port takes a list: `parts: ["a", "b.mesh"]`.
                                (Some(port), None, VKind::List(items))
                                    if items.iter().all(|i| i.as_str().is_some()) =>
                                {
                                    for (i, item) in items.iter().enumerate() {
                                        let target = item.as_str().expect("checked").to_string();
                                        decl.inputs.push((
                                            port.into(),
                                            k.span.clone(),
                                            target,
                                            item.span.clone(),
                                            Some(i),
                                        ));
                                    }
                                    if items.is_empty() {
                                        self.err(
                                            file,
                                            t.span.clone(),
                                            Some(name),
                                            format!(
                                                "input `{port}`: an empty list connects nothing; leave the port out"
                                            ),
                                        );
                                    }
                                }
                                _ => {
                                    self.err(
                                        file,
                                        t.span.clone(),
                                        Some(name),
                                        "inputs map a port name to \"node\" or \"node.port\" (a repeatable port to a list of them)",
                                    );
                                }
                            }
                        }
                    } else {
                        self.err(
                            file,
                            v.span.clone(),
                            Some(name),
                            format!("`inputs` must be a map, found {}", v.shape()),
                        );
                    }
                }
                "cache" => cache = Some(v),
                other => {
                    let hint = suggest(other, ["kind", "params", "inputs", "cache"]);
                    self.err(file, fspan.clone(), Some(name), format!("unknown node field `{other}`")).help =
                        Some(hint.map_or("node fields are `kind`, `params`, `inputs` and `cache`".into(), |h| {
                            format!("did you mean `{h}`?")
                        }));
                }
            }
        }
        let Some(kind) = kind else {
            self.err(file, name_span, Some(name), "missing `kind: \"...\"`");
            return decl;
        };
        let Some(kind_name) = kind.as_str() else {
            self.err(file, kind.span.clone(), Some(name), "`kind` is a string such as \"IsoSurface\"");
            return decl;
        };
        let Some(node) = self.catalog.get(kind_name) else {
            let hint = suggest(kind_name, self.catalog.kinds());
            self.err(file, kind.span.clone(), Some(name), format!("unknown node kind `{kind_name}`")).help =
                Some(hint.map_or("`faceflow nodes` lists every kind".into(), |h| format!("did you mean `{h}`?")));
            return decl;
        };
        decl.cache = node.spec().cache;
        if let Some(c) = cache {
            match &c.kind {
                VKind::Ident(s) if s == "Default" => decl.cache = CachePolicy::Default,
                VKind::Ident(s) if s == "Always" => decl.cache = CachePolicy::Always,
                VKind::Ident(s) if s == "NeverStore" => decl.cache = CachePolicy::NeverStore,
                _ => {
                    self.err(file, c.span.clone(), Some(name), "`cache` is one of Default, Always, NeverStore");
                }
            }
        }
        self.params(file, name, &name_span, &node, params, &mut decl);
        decl.node = Some(node);
        decl
    }

    fn params(
        &mut self,
        file: FileId,
        name: &str,
        name_span: &Span,
        node: &Arc<dyn Node>,
        given: Option<&SValue>,
        decl: &mut Decl,
    ) {
        let spec = node.spec();
        let errors_before = self.diags.len();
        let mut values: BTreeMap<String, PValue> = BTreeMap::new();
        let mut seen: HashMap<String, (FileId, Span)> = HashMap::new();
        let mut item_spans: HashMap<String, (FileId, Span)> = HashMap::new();
        let mut entries: Vec<(FileId, String, Span, SValue)> = match given.map(|g| &g.kind) {
            None => vec![],
            Some(VKind::Map(e)) => {
                e.iter().filter_map(|(k, v)| Some((file, k.as_str()?.to_string(), k.span.clone(), v.clone()))).collect()
            }
            Some(VKind::Struct(None, f)) => {
                f.iter().map(|(n, sp, v)| (file, n.clone(), sp.clone(), v.clone())).collect()
            }
            Some(_) => {
                let g = given.expect("matched Some");
                self.err(file, g.span.clone(), Some(name), format!("`params` must be a map, found {}", g.shape()));
                vec![]
            }
        };
        // A `--set` replaces the file's value of that parameter (or adds it).
        for o in self.overrides_for(name) {
            entries.retain(|e| e.1 != o.1);
            entries.push(o);
        }
        for (file, pname, pspan, pval) in entries {
            if seen.insert(pname.clone(), (file, pspan.clone())).is_some() {
                self.err(file, pspan, Some(name), format!("parameter `{pname}` is given twice"));
                continue;
            }
            let Some(ps) = spec.params.iter().find(|p| p.name == pname) else {
                let hint = suggest(&pname, spec.params.iter().map(|p| p.name));
                let all: Vec<&str> = spec.params.iter().map(|p| p.name).collect();
                self.err(file, pspan, Some(name), format!("unknown parameter `{pname}` for {}", spec.kind)).help =
                    Some(match hint {
                        Some(h) => format!("did you mean `{h}`?"),
                        None if all.is_empty() => format!("{} takes no parameters", spec.kind),
                        None => format!("{} takes: {}", spec.kind, all.join(", ")),
                    });
                continue;
            };
            // `include("file.ron")` substitutes the value read from another file.
            let (vfile, value) = match &pval.kind {
                VKind::Tuple(Some(f), items) if f == "include" => match self.include(file, name, &pval, items) {
                    Some(x) => x,
                    None => continue,
                },
                _ => (file, pval.clone()),
            };
            if matches!(ps.kind, ParamKind::Record { .. }) {
                for (item, span) in record_list_items(&value) {
                    let (l, c) = line_col(self.sources.text(vfile), span.start);
                    let at = format!("{}:{l}:{c}", self.sources.path(vfile).display());
                    decl.record_items.insert(format!("{pname}.{item}"), at);
                    item_spans.insert(format!("{pname}.{item}"), (vfile, span));
                }
            }
            let text = self.sources.text(vfile)[value.span.clone()].to_string();
            let base = self.sources.path(vfile).parent().map(Path::to_path_buf).unwrap_or_else(|| self.dir.clone());
            // The policy comes before anything looks at the file, even whether it exists.
            if let (ParamKind::InFile | ParamKind::OutFile, Some(rel)) = (&ps.kind, value.as_str()) {
                if let Some(msg) = self.outside_policy(&base.join(rel)) {
                    self.err(vfile, value.span.clone(), Some(name), format!("parameter `{pname}`: {msg}"));
                    continue;
                }
            }
            match convert(ps, &value, &text, &base) {
                Ok(pv) => {
                    if let (ParamKind::InFile, PValue::Path(p)) = (&ps.kind, &pv) {
                        match crate::files::hash_path(p) {
                            Ok(h) => decl.file_hashes.push((pname.clone(), h)),
                            Err(e) => {
                                self.err(
                                    vfile,
                                    value.span.clone(),
                                    Some(name),
                                    format!("cannot read `{}`: {e}", p.display()),
                                );
                            }
                        }
                        self.files.push(p.clone());
                    }
                    if let (ParamKind::OutFile, PValue::Path(p)) = (&ps.kind, &pv) {
                        self.outputs.push((p.clone(), vfile, value.span.clone(), name.to_string(), ps.name));
                    }
                    values.insert(pname, pv);
                }
                Err(e) => {
                    let span = match e.offset_in_value {
                        Some(off) => value.span.start + off..value.span.start + off + 1,
                        None => value.span.clone(),
                    };
                    self.err(vfile, span, Some(name), format!("parameter `{pname}`: {}", e.message)).help =
                        Some(format!("`{pname}`: {} — {}", describe(&ps.kind), ps.doc));
                }
            }
        }
        for ps in &spec.params {
            if values.contains_key(ps.name) || seen.contains_key(ps.name) {
                continue;
            }
            match &ps.default {
                Some(PValue::Str(s)) if matches!(ps.kind, ParamKind::OutFile) => {
                    let p = self.dir.join(s);
                    if let Some(msg) = self.outside_policy(&p) {
                        let at = format!("default of parameter `{}`: {msg}", ps.name);
                        self.err(file, name_span.clone(), Some(name), at);
                        continue;
                    }
                    self.outputs.push((p.clone(), file, name_span.clone(), name.to_string(), ps.name));
                    values.insert(ps.name.into(), PValue::Path(p));
                }
                Some(d) => {
                    values.insert(ps.name.into(), d.clone());
                }
                None => {
                    self.err(
                        file,
                        name_span.clone(),
                        Some(name),
                        format!("missing required parameter `{}` ({})", ps.name, describe(&ps.kind)),
                    )
                    .help = Some(ps.doc.to_string());
                }
            }
        }
        decl.params = Params(values);
        // Cross-field validation only makes sense once every parameter is individually valid.
        if self.diags.len() != errors_before {
            return;
        }
        let json: serde_json::Map<String, serde_json::Value> =
            decl.params.0.iter().map(|(k, v)| (k.clone(), v.to_json())).collect();
        match node.load_params(&decl.params, serde_json::Value::Object(json)) {
            Ok((typed, canonical)) => {
                decl.key_params = key_bytes(spec, canonical, &decl.file_hashes);
                decl.typed = Some(typed);
            }
            Err(msg) => {
                // The message goes to the parameter it names (`name`), or into a record row when
                // it carries an `@field[i]` marker, whose file:line:col then replaces the marker.
                let pname = spec.params.iter().map(|p| p.name).find(|n| msg.contains(&format!("`{n}`")));
                let at = pname.and_then(|n| seen.get(n).cloned()).unwrap_or_else(|| (file, name_span.clone()));
                let (mut at, mut placed, mut msg) = (at, false, msg);
                for (item, loc) in &decl.record_items {
                    let marker = format!("@{}", item.split_once('.').map_or(item.as_str(), |(_, rest)| rest));
                    while let Some(pos) = msg.find(&marker) {
                        if !placed {
                            (at, placed) = (item_spans[item].clone(), true);
                        }
                        msg.replace_range(pos..pos + marker.len(), loc);
                    }
                }
                let text = match pname {
                    Some(n) if !msg.contains(&format!("parameter `{n}`")) => {
                        let bare = msg.strip_prefix(&format!("`{n}`: ")).unwrap_or(&msg);
                        format!("parameter `{n}`: {bare}")
                    }
                    _ => msg,
                };
                self.err(at.0, at.1, Some(name), text);
            }
        }
    }

    fn include(&mut self, file: FileId, node: &str, at: &SValue, items: &[SValue]) -> Option<(FileId, SValue)> {
        let [arg] = items else {
            self.err(file, at.span.clone(), Some(node), "include takes one path: include(\"file.ron\")");
            return None;
        };
        let Some(rel) = arg.as_str() else {
            self.err(file, arg.span.clone(), Some(node), "include takes a string path");
            return None;
        };
        let base = self.sources.path(file).parent().map(Path::to_path_buf).unwrap_or_default();
        let path = base.join(rel);
        if let Some(msg) = self.outside_policy(&path) {
            self.err(file, arg.span.clone(), Some(node), format!("cannot include: {msg}"));
            return None;
        }
        let text = match read_source(&path) {
            Ok(t) => t,
            Err(e) => {
                self.err(
                    file,
                    arg.span.clone(),
                    Some(node),
                    format!("cannot read included file: {e} ({})", path.display()),
                );
                return None;
            }
        };
        self.files.push(path.clone());
        let id = self.sources.add(&path, text);
        match parse(self.sources.text(id)) {
            Ok(v) => Some((id, v)),
            Err(e) => {
                self.err(id, e.span, Some(node), format!("syntax error in included file: {}", e.message));
                None
            }
        }
    }

    fn link(&mut self, file: FileId, decls: Vec<Decl>) -> Vec<GraphNode> {
        let index: HashMap<&str, usize> = decls.iter().enumerate().map(|(i, d)| (d.name.as_str(), i)).collect();
        let mut out = vec![];
        for d in &decls {
            let Some(node) = &d.node else { continue };
            let spec = node.spec();
            let mut edges = vec![];
            for (port, pspan, target, tspan, item) in &d.inputs {
                let Some(ip) = spec.inputs.iter().find(|p| p.name == port) else {
                    let hint = suggest(port, spec.inputs.iter().map(|p| p.name));
                    let all: Vec<&str> = spec.inputs.iter().map(|p| p.name).collect();
                    self.err(
                        file,
                        pspan.clone(),
                        Some(&d.name),
                        format!("unknown input port `{port}` on {}", spec.kind),
                    )
                    .help = Some(hint.map_or(format!("inputs of {}: {}", spec.kind, all.join(", ")), |h| {
                        format!("did you mean `{h}`?")
                    }));
                    continue;
                };
                let (tnode, tport) = match target.split_once('.') {
                    Some((n, p)) => (n, Some(p)),
                    None => (target.as_str(), None),
                };
                let Some(&from) = index.get(tnode) else {
                    let hint = suggest(tnode, decls.iter().map(|d| d.name.as_str()));
                    self.err(
                        file,
                        tspan.clone(),
                        Some(&d.name),
                        format!("input `{port}` refers to `{tnode}`, which is not a node in this graph"),
                    )
                    .help =
                        Some(hint.map_or("connect it to a declared node as \"node\" or \"node.port\"".into(), |h| {
                            format!("did you mean `{h}`?")
                        }));
                    continue;
                };
                let Some(up) = &decls[from].node else {
                    continue;
                };
                let outs = &up.spec().outputs;
                let op = match tport {
                    Some(p) => match outs.iter().find(|o| o.name == p) {
                        Some(o) => o,
                        None => {
                            let all: Vec<&str> = outs.iter().map(|o| o.name).collect();
                            self.err(
                                file,
                                tspan.clone(),
                                Some(&d.name),
                                format!("`{tnode}` ({}) has no output `{p}`", up.spec().kind),
                            )
                            .help = Some(format!("outputs of {}: {}", up.spec().kind, all.join(", ")));
                            continue;
                        }
                    },
                    // A bare node name picks its only output, or its only output of the input's type.
                    None => {
                        match (outs.as_slice(), outs.iter().filter(|o| o.ty == ip.ty).collect::<Vec<_>>().as_slice()) {
                            ([o], _) => o,
                            (_, [o]) => *o,
                            _ => {
                                let all: Vec<&str> = outs.iter().map(|o| o.name).collect();
                                let compatible: Vec<&str> =
                                    outs.iter().filter(|o| o.ty == ip.ty).map(|o| o.name).collect();
                                self.err(
                                    file,
                                    tspan.clone(),
                                    Some(&d.name),
                                    format!(
                                        "`{tnode}` has several outputs ({}); name one as \"{tnode}.port\"",
                                        all.join(", ")
                                    ),
                                )
                                .help = Some(format!("outputs of type {}: {}", ip.ty, compatible.join(", ")));
                                continue;
                            }
                        }
                    }
                };
                if op.ty != ip.ty {
                    self.err(
                        file,
                        tspan.clone(),
                        Some(&d.name),
                        format!(
                            "port type mismatch: input `{port}` takes {}, but `{tnode}.{}` gives {}",
                            ip.ty, op.name, op.ty
                        ),
                    );
                    continue;
                }
                if item.is_some() && !ip.repeat {
                    self.err(
                        file,
                        tspan.clone(),
                        Some(&d.name),
                        format!("input `{port}` takes one connection, not a list"),
                    );
                    continue;
                }
                let key = match item {
                    Some(i) => format!("{port}[{i}]"),
                    None if ip.repeat => format!("{port}[0]"),
                    None => port.clone(),
                };
                edges.push(Edge {
                    port: key,
                    index: item.or(ip.repeat.then_some(0)),
                    from,
                    from_port: op.name.to_string(),
                });
            }
            for ip in &spec.inputs {
                if !ip.optional && !d.inputs.iter().any(|(p, ..)| p == ip.name) {
                    self.err(
                        file,
                        d.name_span.clone(),
                        Some(&d.name),
                        format!("required input `{}` ({}) is not connected", ip.name, ip.ty),
                    )
                    .help = Some(format!("add `inputs: {{ {}: \"some_node.port\" }}`: {}", ip.name, ip.doc));
                }
            }
            // By port name, then item position (`parts[2]` before `parts[10]`).
            edges.sort_by(|a, b| {
                let base = |e: &Edge| e.port.split('[').next().unwrap_or_default().to_string();
                (base(a), a.index).cmp(&(base(b), b.index))
            });
            out.push((d, edges));
        }
        // Nodes whose kind is unknown are dropped; remap indices so cycles among the rest are still found.
        let remap: Vec<Option<usize>> = {
            let mut next = 0;
            decls
                .iter()
                .map(|d| {
                    d.node.as_ref().map(|_| {
                        next += 1;
                        next - 1
                    })
                })
                .collect()
        };
        out.into_iter()
            .map(|(d, inputs)| GraphNode {
                name: d.name.clone(),
                node: d.node.clone().expect("only declared kinds reach here"),
                params: d.params.clone(),
                inputs: inputs.into_iter().filter_map(|e| Some(Edge { from: remap[e.from]?, ..e })).collect(),
                cache: d.cache,
                file_hashes: d.file_hashes.clone(),
                record_items: d.record_items.clone(),
                typed: d.typed.clone().unwrap_or_else(|| Arc::new(())),
                key_params: d.key_params.clone(),
                span: (file, d.name_span.clone()),
            })
            .collect()
    }

    fn order(&mut self, nodes: &[GraphNode]) -> Vec<usize> {
        use petgraph::graph::DiGraph;
        let mut g = DiGraph::<usize, ()>::new();
        let ix: Vec<_> = (0..nodes.len()).map(|i| g.add_node(i)).collect();
        for (i, n) in nodes.iter().enumerate() {
            for e in &n.inputs {
                g.add_edge(ix[e.from], ix[i], ());
            }
        }
        let mut cyclic = false;
        for scc in petgraph::algo::tarjan_scc(&g) {
            let self_loop = scc.len() == 1 && g.contains_edge(scc[0], scc[0]);
            if scc.len() > 1 || self_loop {
                cyclic = true;
                let mut members: Vec<usize> = scc.iter().map(|&x| g[x]).collect();
                members.sort_unstable();
                let cycle = cycle_path(nodes, &members);
                let first = &nodes[cycle[0]];
                let names: Vec<&str> =
                    cycle.iter().chain(std::iter::once(&cycle[0])).map(|&i| nodes[i].name.as_str()).collect();
                self.err(
                    first.span.0,
                    first.span.1.clone(),
                    Some(&first.name),
                    format!("cycle: {}", names.join(" → ")),
                )
                .help = Some("a graph must be acyclic: remove one of these connections".into());
            }
        }
        if cyclic {
            return vec![];
        }
        // Kahn's algorithm with a min-heap on file index keeps the order deterministic.
        let mut indeg: Vec<usize> = nodes.iter().map(|n| n.inputs.len()).collect();
        let mut children: Vec<Vec<usize>> = vec![vec![]; nodes.len()];
        for (j, n) in nodes.iter().enumerate() {
            for e in &n.inputs {
                children[e.from].push(j);
            }
        }
        let mut heap: std::collections::BinaryHeap<std::cmp::Reverse<usize>> =
            (0..nodes.len()).filter(|&i| indeg[i] == 0).map(std::cmp::Reverse).collect();
        let mut order = vec![];
        while let Some(std::cmp::Reverse(i)) = heap.pop() {
            order.push(i);
            for &j in &children[i] {
                indeg[j] -= 1;
                if indeg[j] == 0 {
                    heap.push(std::cmp::Reverse(j));
                }
            }
        }
        order
    }
}

/// Orders an SCC's members along one cycle, starting from the smallest index.
fn cycle_path(nodes: &[GraphNode], members: &[usize]) -> Vec<usize> {
    let start = members[0];
    let mut path = vec![start];
    let mut cur = start;
    // Follow downstream edges within the SCC until we return to start.
    for _ in 0..members.len() {
        let next = members
            .iter()
            .copied()
            .find(|&m| nodes[m].inputs.iter().any(|e| e.from == cur) && (m == start || !path.contains(&m)));
        match next {
            Some(n) if n == start => break,
            Some(n) => {
                path.push(n);
                cur = n;
            }
            None => break,
        }
    }
    path
}

/// The items of the lists directly inside a record value (`moves[0]`, `explicit[2]`, …) with
/// their spans: the rows a message may want to point at.
fn record_list_items(v: &SValue) -> Vec<(String, Span)> {
    let fields: Vec<(&str, &SValue)> = match &v.kind {
        VKind::Struct(_, f) => f.iter().map(|(k, _, v)| (k.as_str(), v)).collect(),
        VKind::Map(e) => e.iter().filter_map(|(k, v)| Some((k.as_str()?, v))).collect(),
        _ => vec![],
    };
    let mut out = vec![];
    for (field, value) in fields {
        if let VKind::List(items) = &value.kind {
            out.extend(items.iter().enumerate().map(|(i, it)| (format!("{field}[{i}]"), it.span.clone())));
        }
    }
    out
}

/// The parameter part of a cache key: the canonical typed parameters, with each input file
/// replaced by its content hash (its name and folder do not matter) and each output path made
/// absolute (the same file written from any working directory is the same output).
fn key_bytes(spec: &crate::node::NodeSpec, canonical: serde_json::Value, files: &[(String, Hash)]) -> Vec<u8> {
    let mut v = canonical;
    if let serde_json::Value::Object(m) = &mut v {
        for ps in &spec.params {
            let Some(slot) = m.get_mut(ps.name) else { continue };
            match ps.kind {
                ParamKind::InFile if !slot.is_null() => {
                    let h = files.iter().find(|(n, _)| n == ps.name).map(|(_, h)| crate::port::hex(h));
                    *slot = serde_json::json!({ "blake3": h });
                }
                ParamKind::OutFile => {
                    if let Some(s) = slot.as_str() {
                        *slot = serde_json::json!(crate::files::absolute(Path::new(s)).to_string_lossy());
                    }
                }
                _ => {}
            }
        }
    }
    serde_json::to_vec(&v).expect("JSON values serialise")
}
