//! `faceflow nodes` and `faceflow cache`.

use faceflow::cache::DiskCache;
use faceflow::catalog::Catalog;
use faceflow::param::{accepts_json, describe, PValue, ParamSpec};

fn default_text(p: &ParamSpec) -> String {
    match &p.default {
        None => "(required)".into(),
        Some(PValue::Str(s)) => format!("\"{s}\""),
        Some(v) => v.display(),
    }
}

/// Every kind with its ports, parameters, defaults and doc, as text or JSON.
pub fn nodes(catalog: &Catalog, json: bool, only: Option<&str>) -> i32 {
    let list: Vec<_> = catalog.nodes().filter(|n| only.is_none_or(|k| n.spec().kind == k)).collect();
    if list.is_empty() {
        eprintln!("error: no node kind `{}`", only.unwrap_or_default());
        return 2;
    }
    if json {
        let v: Vec<_> = list
            .iter()
            .map(|n| {
                let s = n.spec();
                serde_json::json!({
                    "kind": s.kind, "category": s.category, "doc": s.doc, "version": s.version, "weight": s.weight,
                    "cache": format!("{:?}", s.cache),
                    "inputs": s.inputs.iter().map(|p| serde_json::json!({"name": p.name, "type": p.ty.name(), "optional": p.optional, "doc": p.doc})).collect::<Vec<_>>(),
                    "outputs": s.outputs.iter().map(|p| serde_json::json!({"name": p.name, "type": p.ty.name(), "view": p.ty.rerun_view(), "doc": p.doc})).collect::<Vec<_>>(),
                    "params": s.params.iter().map(|p| serde_json::json!({
                        "name": p.name, "accepts": accepts_json(&p.kind), "describe": describe(&p.kind),
                        "required": p.default.is_none(), "default": p.default.as_ref().map(PValue::to_json),
                        "unit": p.unit, "doc": p.doc})).collect::<Vec<_>>(),
                })
            })
            .collect();
        return print_out(&(serde_json::to_string_pretty(&v).expect("json") + "\n"));
    }
    let mut out = String::new();
    for n in list {
        use std::fmt::Write;
        let s = n.spec();
        let _ = writeln!(out, "{} [{}] v{} (weight {})\n  {}", s.kind, s.category, s.version, s.weight, s.doc);
        for p in &s.inputs {
            let opt = if p.optional { " (optional)" } else { "" };
            let _ = writeln!(out, "  in   {:<16} {:<12}{opt} {}", p.name, p.ty.name(), p.doc);
        }
        for p in &s.outputs {
            let _ = writeln!(out, "  out  {:<16} {:<12} {}", p.name, p.ty.name(), p.doc);
        }
        for p in &s.params {
            let unit = if p.unit.is_empty() { String::new() } else { format!(" [{}]", p.unit) };
            let _ =
                writeln!(out, "  param {:<15} {} = {}{unit}: {}", p.name, describe(&p.kind), default_text(p), p.doc);
        }
        out.push('\n');
    }
    print_out(&out)
}

/// Writes to stdout; a closed pipe (`faceflow nodes | head`) ends quietly instead of panicking.
fn print_out(text: &str) -> i32 {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Ok(()) => 0,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => 0,
        Err(e) => {
            eprintln!("error: cannot write the listing: {e}");
            2
        }
    }
}

/// `faceflow cache stats|gc|clear`.
pub fn cache(dir: &std::path::Path, action: &str, max_mb: Option<u64>) -> i32 {
    let cache = match DiskCache::open_existing(dir) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    match action {
        "stats" => {
            let s = cache.stats();
            println!(
                "cache {}: {} entries, {} blobs, {:.1} MiB, {} leftover temp files",
                dir.display(),
                s.entries,
                s.blobs,
                s.blob_bytes as f64 / 1048576.0,
                s.tmp_files
            );
        }
        "gc" => {
            let (entries, bytes) = cache.gc(max_mb.map(|m| m * 1024 * 1024));
            println!("gc: removed {entries} entries, freed {:.1} MiB", bytes as f64 / 1048576.0);
        }
        _ => {
            if let Err(e) = cache.clear() {
                eprintln!("error: {e}");
                return 2;
            }
            println!("cache {} cleared", dir.display());
        }
    }
    0
}
