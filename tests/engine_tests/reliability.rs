//! Reliability: concurrent runs on one cache, an unusable cache folder, the voxel limit, and the
//! inputs the fuzzers found (each kept as a regression under `tests/fixtures/fuzz-regressions/`).
//! See docs/reliability.md.

use super::common::{faceflow, fixture, load_graph, outcomes, text};
use super::kill::assert_cache_consistent;
use faceflow::cache::DiskCache;
use faceflow::exec::{Engine, NodeOutcome, RunOptions};
use faceflow::port::{hex, Data};
use std::path::Path;
use std::process::Stdio;

const CHAIN: [&str; 7] = ["source", "step1", "step2", "step3", "step4", "step5", "step6"];

/// Two `faceflow run` processes on one graph and one cache folder at the same time: both finish
/// with the right values, and the cache verifies afterwards (lock-free; duplicate work at most).
#[test]
fn two_concurrent_runs_on_one_cache_both_succeed_and_leave_it_consistent() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let graph = fixture("chain.ron");
    let spawn = |report: &Path| {
        faceflow()
            .args(["run", graph.to_str().unwrap(), "--jobs", "1", "--cache-dir"])
            .arg(&cache)
            .arg("--report-json")
            .arg(report)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn faceflow")
    };
    let reports = [dir.path().join("a.json"), dir.path().join("b.json")];
    let children: Vec<_> = reports.iter().map(|r| spawn(r)).collect();
    for (child, report) in children.into_iter().zip(&reports) {
        let out = child.wait_with_output().unwrap();
        let (_, err) = text(&out);
        assert!(out.status.success(), "{err}");
        assert!(!err.contains("warning"), "{err}");
        // The last node's value, whether it ran here or came from the other run's entry.
        assert!(
            err.contains("ran      step6") && err.contains("value: Scalar 3 mm") || err.contains("cached   step6"),
            "{err}"
        );
        let json: serde_json::Value = serde_json::from_slice(&std::fs::read(report).unwrap()).unwrap();
        assert_eq!(json["ok"], true, "{json}");
        assert_eq!(json["nodes"].as_array().unwrap().len(), CHAIN.len());
    }
    assert_eq!(assert_cache_consistent(&cache), CHAIN.len());
    // A third run takes everything from the cache, and the stored value is right.
    let mut engine = Engine::new(Some(DiskCache::open(&cache).unwrap()));
    let (tx, _rx) = crossbeam::channel::unbounded();
    let report = engine.run(&load_graph(&graph), &RunOptions { jobs: 1, ..Default::default() }, &tx);
    assert!(report.executed().is_empty(), "{:?}", report.outcomes);
    let h = report.hashes["step6"]["value"];
    match engine.disk.as_ref().unwrap().read_blob(&hex(&h)).unwrap() {
        Data::Scalar(s) => assert_eq!(s.value, 3.0),
        other => panic!("step6 stored {:?}", other.port_type()),
    }
}

fn tiny_graph(dir: &Path) -> std::path::PathBuf {
    let g = dir.join("tiny.ron");
    std::fs::write(
        &g,
        r#"Graph(version: 1, nodes: {
            "a": (kind: "Constant", params: (value: 2.5, unit: "mm")),
            "b": (kind: "Delay", params: (millis: 0), inputs: { "input": "a" }),
        })"#,
    )
    .unwrap();
    g
}

/// Policy: an unusable cache folder never stops a run. A path below a regular file can never be
/// created (root included): the run warns, keeps results in memory and succeeds.
#[test]
fn a_cache_folder_that_cannot_be_created_warns_and_runs_from_memory() {
    let dir = tempfile::tempdir().unwrap();
    let g = tiny_graph(dir.path());
    std::fs::write(dir.path().join("plainfile"), b"not a folder").unwrap();
    let out = faceflow()
        .current_dir(dir.path())
        .args(["run", "tiny.ron", "--cache-dir", "plainfile/cache"])
        .output()
        .unwrap();
    let (_, err) = text(&out);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("warning: cache I/O failed: Not a directory")
            && err.contains("plainfile/cache")
            && err.contains("running with the in-memory cache only"),
        "{err}"
    );
    assert!(err.contains("2 ran, 0 cached, 0 failed"), "{err}");
    assert!(g.exists());
}

/// A read-only cache folder: without root the run warns and falls back to memory; as root (CI
/// containers) chmod does not stop writes, so the cache simply works. Either way the run succeeds.
#[test]
fn a_read_only_cache_folder_never_fails_the_run() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    tiny_graph(dir.path());
    let cache = dir.path().join("ro");
    for sub in ["", "entries", "blobs", "runs", "tmp"] {
        std::fs::create_dir_all(cache.join(sub)).unwrap();
    }
    for sub in ["entries", "blobs", "runs", "tmp", ""] {
        std::fs::set_permissions(cache.join(sub), std::fs::Permissions::from_mode(0o555)).unwrap();
    }
    let writable = std::fs::write(cache.join("tmp").join("probe"), b"x").is_ok();
    let out = faceflow().current_dir(dir.path()).args(["run", "tiny.ron", "--cache-dir", "ro"]).output().unwrap();
    for sub in ["", "entries", "blobs", "runs", "tmp"] {
        std::fs::set_permissions(cache.join(sub), std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let (_, err) = text(&out);
    assert!(out.status.success(), "{err}");
    if writable {
        assert!(!err.contains("warning"), "running as root: the cache is usable\n{err}");
    } else {
        assert!(
            err.contains("warning: cache I/O failed: Permission denied")
                && err.contains("running with the in-memory cache only"),
            "{err}"
        );
    }
}

fn phantom_graph(dir: &Path) -> std::path::PathBuf {
    let g = dir.join("phantom.ron");
    std::fs::write(
        &g,
        r#"Graph(version: 1, nodes: {
            "phantom": (kind: "HeadPhantom", params: { dims: [16, 16, 20], spacing_mm: [10.0, 10.0, 10.0] }),
            "after": (kind: "Constant", params: (value: 1.0)),
        })"#,
    )
    .unwrap();
    g
}

/// `max_voxels`: a node whose Volume / LabelVolume output is larger fails with a clear error and
/// blocks nothing else; at or above the size the run succeeds.
#[test]
fn a_volume_above_max_voxels_fails_its_node_with_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let graph = load_graph(&phantom_graph(dir.path()));
    let (tx, _rx) = crossbeam::channel::unbounded();
    let opts = RunOptions { jobs: 2, max_voxels: Some(1000), ..Default::default() };
    let report = Engine::new(None).run(&graph, &opts, &tx);
    let o = outcomes(&report);
    match &o["phantom"] {
        NodeOutcome::Failed(e) => {
            assert_eq!(e, "output `ct` has 5120 voxels, above the limit 1000 (--max-voxels / FACEFLOW_MAX_VOXELS)")
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(o["after"], NodeOutcome::Ran { .. }));
    let opts = RunOptions { jobs: 2, max_voxels: Some(5120), ..Default::default() };
    assert!(Engine::new(None).run(&graph, &opts, &tx).ok());
}

/// The CLI flag and its environment variable.
#[test]
fn max_voxels_is_honoured_from_the_flag_and_the_environment() {
    let dir = tempfile::tempdir().unwrap();
    phantom_graph(dir.path());
    let out = faceflow()
        .current_dir(dir.path())
        .args(["run", "phantom.ron", "--no-cache", "--max-voxels", "4000"])
        .output()
        .unwrap();
    let (_, err) = text(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("error in node `phantom`: output `ct` has 5120 voxels, above the limit 4000"), "{err}");
    let out = faceflow()
        .current_dir(dir.path())
        .env("FACEFLOW_MAX_VOXELS", "100")
        .args(["run", "phantom.ron", "--no-cache"])
        .output()
        .unwrap();
    let (_, err) = text(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("above the limit 100 (--max-voxels"), "{err}");
}

/// Every input the fuzzers crashed a reader with (named `<target>-<what>`) now gives an error or a
/// value, never a panic.
#[test]
fn fuzz_regressions_give_errors_not_panics() {
    use faceflow_nodes::mesh_io::{obj_from_bytes, ply_from_bytes, stl_from_bytes};
    let dir = fixture("fuzz-regressions");
    let tmp = tempfile::tempdir().unwrap();
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.ends_with(".md") {
            continue;
        }
        let bytes = std::fs::read(&p).unwrap();
        let target = name.split('-').next().unwrap();
        let result = std::panic::catch_unwind(|| match target {
            "mesh" => {
                let _ = ply_from_bytes(&bytes, Path::new("f.ply"));
                let _ = obj_from_bytes(&bytes, Path::new("f.obj"));
                let _ = stl_from_bytes(&bytes, Path::new("f.stl"));
            }
            "volume" => {
                // As in fuzz/fuzz_targets/volume.rs: the first byte picks the file name.
                let names = ["v.nii", "v.nii.gz", "v.mha", "v.dcm", "v.raw"];
                let (sel, rest) = bytes.split_first().unwrap();
                let f = tmp.path().join(names[*sel as usize % names.len()]);
                std::fs::write(&f, rest).unwrap();
                let hint = faceflow_nodes::volume_io::RawParams {
                    dims: [4, 4, 2],
                    dtype: faceflow_nodes::volume_io::RawDtype::I16le,
                    ..Default::default()
                };
                let _ = faceflow_nodes::volume_io::read_volume(&f, Some(&hint));
            }
            "graph" => {
                let text = String::from_utf8_lossy(&bytes).into_owned();
                let catalog = faceflow::catalog::Catalog::standard();
                let _ = faceflow::graph::load_str(Path::new("/nonexistent/graph.ron"), text, &catalog);
            }
            "tissue_table" => {
                let _ = faceflow_nodes::segmentation::TissueTable::from_ron_str(&String::from_utf8_lossy(&bytes));
            }
            "landmarks" => {
                let t = String::from_utf8_lossy(&bytes);
                let _ = faceflow_nodes::landmarks_io::parse_fcsv(&t);
                let _ = faceflow_nodes::landmarks_io::parse_slicer_markups_json(&t);
            }
            "range_image" => {
                let (sel, rest) = bytes.split_first().unwrap();
                let png = sel % 2 == 0;
                let f = tmp.path().join(if png { "r.png" } else { "r.f32" });
                std::fs::write(&f, rest).unwrap();
                let p = faceflow_nodes::rangescan::RangeImageParams {
                    raw_n_phi: if png { 0 } else { 1 + (*sel as usize >> 1) },
                    ..Default::default()
                };
                let _ = faceflow_nodes::rangescan::read_range_image(&f, &p);
            }
            "png_mask" => {
                // As in fuzz/fuzz_targets/png_mask.rs: the grid size is the one the header declares.
                let f = tmp.path().join("mask.png");
                std::fs::write(&f, &bytes).unwrap();
                let be =
                    |i: usize| bytes.get(i..i + 4).map_or(1, |b| u32::from_be_bytes(b.try_into().unwrap()) as usize);
                let _ = faceflow_nodes::surgery::read_mask_png(&f, be(16), be(20));
                let _ = faceflow_nodes::render::read_image(&f);
            }
            "plan" => {
                // As in fuzz/fuzz_targets/plan.rs: an accepted plan gives finite transforms.
                let Ok(plan) = ron::from_str::<faceflow_nodes::surgery::SurgicalPlan>(&String::from_utf8_lossy(&bytes))
                else {
                    return;
                };
                let mut lm = faceflow_nodes::Landmarks::default();
                for m in &plan.moves {
                    lm.set(&m.reference, [0.0; 3]);
                }
                if let Ok(ts) = faceflow_nodes::surgery::plan_transforms(&plan, &lm) {
                    assert!(ts.iter().all(|(_, t)| t.matrix.iter().flatten().all(|v| v.is_finite())), "{ts:?}");
                }
            }
            other => panic!("unknown fuzz target prefix `{other}` in {name}"),
        });
        assert!(result.is_ok(), "{name} panics again");
        n += 1;
    }
    assert!(n > 0, "no regression inputs in {}", dir.display());
}

/// A NaN node position in a prism mesh (not reachable through the shipped readers, which drop
/// NaN samples) is refused by the FEM model with an error, for every formulation and solver.
#[test]
fn a_nan_node_in_a_prism_mesh_is_an_error_not_garbage() {
    use faceflow_nodes::fem::elasticity::{ElasticModel, ElasticSolver, ElasticityParams, Formulation};
    use faceflow_nodes::fem::shell::{cylinder_shell, CylinderShellParams};
    let mut mesh = cylinder_shell(&CylinderShellParams { n_phi: 8, n_layers: 1, ..Default::default() }).unwrap();
    mesh.nodes[5][0] = f64::NAN;
    let fixed: Vec<(u32, u8)> =
        (0..mesh.nodes.len() as u32).step_by(2).flat_map(|n| (0..3).map(move |c| (n, c))).collect();
    for (formulation, solver) in [
        (Formulation::MixedConstantPressure, ElasticSolver::Direct),
        (Formulation::Displacement, ElasticSolver::Direct),
        (Formulation::Displacement, ElasticSolver::Pcg),
    ] {
        let params = ElasticityParams { formulation, solver, ..Default::default() };
        let r = std::panic::catch_unwind(|| {
            ElasticModel::new(&mesh, &fixed, &params).and_then(|m| m.solve(&vec![0.1; fixed.len()]))
        });
        match r {
            Ok(Err(e)) => assert!(
                e.to_string().contains("node 5 has a non-finite coordinate [NaN, 60.0, 10.0]"),
                "{formulation:?}/{solver:?}: {e}"
            ),
            Ok(Ok(sol)) => panic!("{formulation:?}/{solver:?}: solved: {:?}", &sol.displacement_mm[..3]),
            Err(_) => panic!("{formulation:?}/{solver:?}: panicked"),
        }
    }
}

/// A corrupt DICOM header declaring a 3.4 GB element in a 1.4 KB file is refused before the
/// parser allocates the declared length (found by the `volume` fuzz target: malloc(3402287818)).
#[test]
fn a_dicom_element_longer_than_the_file_is_refused_before_allocating() {
    let bytes = std::fs::read(fixture("fuzz-regressions/volume-dicom-huge-element-length")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("huge.dcm");
    std::fs::write(&f, &bytes[1..]).unwrap();
    let err = faceflow_nodes::volume_io::read_volume(&f, None).unwrap_err().to_string();
    assert!(err.contains("element (CACA,CACA) at byte 790 declares"), "{err}");
    assert!(err.contains("(truncated or corrupt)"), "{err}");
}

/// A deterministic mutation smoke test of the graph loader (the `graph` libFuzzer target needs
/// the engine, rerun included, built with sanitizers): truncations, byte flips, deletions and
/// duplications of the shipped graphs and fixtures must give diagnostics, never a panic.
#[test]
fn mutated_graph_files_give_diagnostics_not_panics() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut seeds = vec![];
    for dir in [root.join("graphs"), root.join("tests/fixtures")] {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "ron") {
                seeds.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    let catalog = faceflow::catalog::Catalog::standard();
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut rand = move |n: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % n.max(1) as u64) as usize
    };
    const PUNCT: &[u8] = b"(){}[]:,\"'/*\\.-+0123456789eE_ \n\tinclude";
    let mut tried = 0;
    for round in 0..10_000 {
        let (path, bytes) = &seeds[round % seeds.len()];
        let mut b = bytes.clone();
        for _ in 0..1 + rand(4) {
            let i = rand(b.len());
            match rand(5) {
                0 => b.truncate(i),
                1 => {
                    let at = i.min(b.len().saturating_sub(1));
                    b[at] = PUNCT[rand(PUNCT.len())];
                }
                2 => {
                    let j = (i + 1 + rand(40)).min(b.len());
                    b.drain(i..j);
                }
                3 => {
                    let j = (i + 1 + rand(40)).min(b.len());
                    let chunk = b[i..j].to_vec();
                    let k = rand(b.len());
                    b.splice(k..k, chunk);
                }
                _ => b.insert(i, PUNCT[rand(PUNCT.len())]),
            }
            if b.is_empty() {
                break;
            }
        }
        let text = String::from_utf8_lossy(&b).into_owned();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let _ = faceflow::graph::ron_span::parse(&text);
            let _ = faceflow::graph::load_str(path, text.clone(), &catalog);
        }));
        assert!(r.is_ok(), "the loader panics on a mutation of {}:\n{text}", path.display());
        tried += 1;
    }
    assert_eq!(tried, 10_000);
}
