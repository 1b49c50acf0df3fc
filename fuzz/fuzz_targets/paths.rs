//! Include and path-parameter resolution under the path policy: a small real folder tree with
//! files, links (one looping) and a FIFO-free set of names, and graph text whose `include(...)`
//! and `path:` values come from the input. Loading must give diagnostics, never a panic, a hang,
//! or a read outside the allowed folder.
#![no_main]
use faceflow::graph::{load_str_with, LoadOptions};
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

/// `root/case/` (allowed) with a graph folder, a data file and links; `root/secret` outside.
fn root() -> &'static PathBuf {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("faceflow-fuzz-paths-{}", std::process::id()));
        let case = d.join("case");
        std::fs::create_dir_all(case.join("sub")).unwrap();
        std::fs::write(case.join("plan.ron"), "(moves: [], explicit: [])").unwrap();
        std::fs::write(case.join("sub").join("v.ron"), "5.0").unwrap();
        std::fs::write(d.join("secret"), "top secret").unwrap();
        let _ = std::os::unix::fs::symlink(d.join("secret"), case.join("leak"));
        let _ = std::os::unix::fs::symlink(case.join("sub"), case.join("sub").join("again"));
        d
    })
}

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let mut parts = text.splitn(2, '\n');
    let (a, b) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    let esc = |s: &str| s.replace('\\', "\\\\").replace('"', "\\\"");
    let graph = format!(
        r#"Graph(version: 1, nodes: {{
    "c": (kind: "Constant", params: (value: include("{}"))),
    "r": (kind: "ReadVolume", params: (path: "{}")),
}})"#,
        esc(a),
        esc(b)
    );
    let case = root().join("case");
    let opts = LoadOptions { overrides: vec![], allow: Some(vec![case.clone()]) };
    let catalog = faceflow::catalog::Catalog::standard();
    if let Err(e) = load_str_with(&case.join("g.ron"), graph, &catalog, &opts) {
        // The file outside the allowed folder is never read, so its content never appears.
        assert!(!e.to_string().contains("top secret"), "{e}");
    }
});
