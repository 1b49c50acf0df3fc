//! One decision per node, used by both the scheduler and `explain`: take the cached outputs, or
//! run, and why.

use crate::cache::{Entry, WrittenFile};
use crate::graph::GraphNode;
use crate::node::CachePolicy;
use crate::param::{PValue, ParamKind};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// What the engine will do with a node whose key is known.
#[derive(Clone, Debug, PartialEq)]
pub enum Decision {
    /// Its outputs come from this cache entry.
    Cached(Entry),
    /// It runs, for these reasons.
    Run(Vec<String>),
}

/// Decides a node given the cache entry for its key (if any) and whether it is forced to run
/// (a corrupt upstream value was found). A node that wrote files is a hit only while every file
/// it wrote still has the content it wrote.
pub fn decide(gn: &GraphNode, entry: Option<Entry>, forced: bool) -> Decision {
    if gn.cache == CachePolicy::Always {
        return Decision::Run(vec!["cache policy Always: recomputed every run".into()]);
    }
    if forced {
        return Decision::Run(vec!["a cached value it depends on was corrupt".into()]);
    }
    let Some(entry) = entry else {
        return Decision::Run(vec![]);
    };
    let changed: Vec<String> = entry.written.iter().filter_map(file_changed).collect();
    if changed.is_empty() {
        Decision::Cached(entry)
    } else {
        Decision::Run(changed)
    }
}

fn file_changed(w: &WrittenFile) -> Option<String> {
    match crate::cache::hash_file(&w.path) {
        Ok(h) if crate::port::hex(&h) == w.hash => None,
        Ok(_) => Some(format!("{} changed on disk", w.path.display())),
        Err(_) => Some(format!("{} is missing", w.path.display())),
    }
}

/// The output paths a node's parameters name (files or folders).
pub fn output_paths(gn: &GraphNode) -> Vec<PathBuf> {
    let spec = gn.node.spec();
    spec.params
        .iter()
        .filter(|p| matches!(p.kind, ParamKind::OutFile))
        .filter_map(|p| match gn.params.0.get(p.name) {
            Some(PValue::Path(path)) => Some(crate::files::absolute(path)),
            _ => None,
        })
        .collect()
}

/// The files a node wrote during its run: under each output path (a file, its same-stem
/// companions such as `x.raw` beside `x.mhd`, or a folder's files), those modified since the
/// node started, with their content hashes.
pub fn written_files(gn: &GraphNode, since: SystemTime) -> Vec<WrittenFile> {
    // Coarse file-system clocks: a file written in the same tick as the start still counts.
    let since = since.checked_sub(std::time::Duration::from_millis(20)).unwrap_or(since);
    let mut found = vec![];
    for p in output_paths(gn) {
        if p.is_dir() {
            collect_dir(&p, 0, &mut found);
        } else if p.is_file() {
            found.push(p.clone());
            if let (Some(dir), Some(stem)) = (p.parent(), p.file_stem()) {
                for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
                    let q = e.path();
                    if q != p && q.file_stem() == Some(stem) && q.is_file() {
                        found.push(q);
                    }
                }
            }
        }
    }
    found.sort();
    found.dedup();
    found
        .into_iter()
        .filter(|f| modified_since(f, since))
        .filter_map(|f| {
            let h = crate::cache::hash_file(&f).ok()?;
            Some(WrittenFile { path: f, hash: crate::port::hex(&h) })
        })
        .collect()
}

fn modified_since(f: &Path, since: SystemTime) -> bool {
    std::fs::symlink_metadata(f).and_then(|m| m.modified()).is_ok_and(|t| t >= since)
}

/// Regular files under `dir`, a few levels deep, never following links.
fn collect_dir(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) {
    if depth > 4 || out.len() > 10_000 {
        return;
    }
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let Ok(ft) = e.file_type() else { continue };
        if ft.is_dir() {
            collect_dir(&e.path(), depth + 1, out);
        } else if ft.is_file() {
            out.push(e.path());
        }
    }
}
