//! `--rerun save=PATH` writes a recording with every output under `/<node>/<port>` and a text
//! log per node under `/<node>/log`; read back with Rerun's own decoder.

use super::common::{copy_fixture, faceflow_in, text};
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use std::collections::BTreeSet;
use std::path::Path;

/// Entity paths of every chunk in an .rrd file.
fn entity_paths(rrd: &Path) -> BTreeSet<String> {
    let file = std::fs::File::open(rrd).expect("open rrd");
    let mut paths = BTreeSet::new();
    for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        if let LogMsg::ArrowMsg(_, arrow) = msg.expect("decodable message") {
            let chunk = Chunk::from_arrow_msg(&arrow).expect("a chunk");
            paths.insert(chunk.entity_path().to_string());
        }
    }
    paths
}

#[test]
fn a_saved_recording_holds_each_output_and_log_under_its_node_path() {
    let dir = tempfile::tempdir().unwrap();
    copy_fixture(dir.path(), "diamond.ron");
    let run = |rrd: &str| {
        let out = faceflow_in(
            dir.path(),
            &["run", "diamond.ron", "--jobs", "2", "--cache-dir", "cache", "--rerun", &format!("save={rrd}")],
        );
        let (_, stderr) = text(&out);
        assert!(out.status.success(), "{stderr}");
        entity_paths(&dir.path().join(rrd))
    };
    let want = [
        "/five/value",
        "/scaled/value",
        "/ratio/value",
        "/side_sq/value",
        "/table/table",
        "/five/log",
        "/ratio/log",
        "/table/log",
    ];
    let first = run("first.rrd");
    for p in want {
        assert!(first.contains(p), "`{p}` missing from {first:?}");
    }
    // A fully cached run still logs every output (loaded from the cache for the viewer).
    let second = run("second.rrd");
    for p in want {
        assert!(second.contains(p), "`{p}` missing from the cached run's {second:?}");
    }
}

/// The view coordinates logged at `/` in an .rrd file.
fn root_view_coordinates(rrd: &Path) -> Vec<rerun::components::ViewCoordinates> {
    let file = std::fs::File::open(rrd).expect("open rrd");
    let mut found = vec![];
    for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        if let LogMsg::ArrowMsg(_, arrow) = msg.expect("decodable message") {
            let chunk = Chunk::from_arrow_msg(&arrow).expect("a chunk");
            if chunk.entity_path().to_string() != "/" {
                continue;
            }
            let descs: Vec<_> = chunk.component_descriptors().cloned().collect();
            for d in descs.iter().filter(|d| d.component.as_str().contains("ViewCoordinates")) {
                found.extend(
                    chunk.iter_component::<rerun::components::ViewCoordinates>(d.component).flat_map(|v| v.to_vec()),
                );
            }
        }
    }
    found
}

#[test]
fn recordings_declare_lps_view_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    copy_fixture(dir.path(), "diamond.ron");
    let out = faceflow_in(dir.path(), &["run", "diamond.ron", "--no-cache", "--rerun", "save=v.rrd"]);
    assert!(out.status.success(), "{}", text(&out).1);
    let vc = root_view_coordinates(&dir.path().join("v.rrd"));
    use rerun::components::ViewCoordinates as VC;
    // LPS: x = patient left, y = posterior (back), z = superior (up); not the mirrored RBU.
    assert_eq!(vc, vec![VC::LBU], "logged: {vc:?}");
    assert_ne!(VC::LBU, VC::RBU);
}
