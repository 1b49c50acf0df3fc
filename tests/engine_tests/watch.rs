//! `faceflow watch` keeps watching every file it ever resolved, and recovers when a broken
//! include is fixed.

use std::io::{BufRead, BufReader};
use std::process::Stdio;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Waits for a stderr line containing `needle`, for at most `secs`.
fn wait_for(rx: &mpsc::Receiver<String>, needle: &str, secs: u64, seen: &mut Vec<String>) {
    let end = Instant::now() + Duration::from_secs(secs);
    while Instant::now() < end {
        if let Ok(line) = rx.recv_timeout(Duration::from_millis(100)) {
            let hit = line.contains(needle);
            seen.push(line);
            if hit {
                return;
            }
        }
    }
    panic!("no `{needle}` within {secs} s; watch printed:\n{}", seen.join("\n"));
}

#[test]
fn watch_recovers_after_an_included_file_had_a_syntax_error() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("v.ron"), "5.0").unwrap();
    std::fs::write(
        dir.path().join("g.ron"),
        r#"Graph(version: 1, nodes: { "c": (kind: "Constant", params: (value: include("v.ron"))) })"#,
    )
    .unwrap();
    let mut child = super::common::faceflow()
        .current_dir(dir.path())
        .args(["watch", "g.ron", "--no-cache"])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut seen = vec![];
    wait_for(&rx, "watching", 30, &mut seen);
    std::fs::write(dir.path().join("v.ron"), "5.0 oops (").unwrap();
    wait_for(&rx, "error(s)", 30, &mut seen);
    wait_for(&rx, "watching", 30, &mut seen);
    std::fs::write(dir.path().join("v.ron"), "7.0").unwrap();
    wait_for(&rx, "Scalar 7", 30, &mut seen);
    let _ = child.kill();
    let _ = child.wait();
}
