//! graphs/patient.ron on a real CT: from the scan to a predicted face with automatic landmarks
//! and masks, no file of the patient's but the CT.

use super::common::{copy_shipped_graph, edit, load_graph, measure, output_of, run_graph, shared_data};
use faceflow::exec::Engine;
use faceflow::port::Data;
use faceflow_nodes::Cell;

/// cthead with the shipped combined plan (Le Fort I 5 mm, BSSO 8 mm, genioplasty 4 mm more):
/// no folded prism in the default single linear solve, the domain trimmed where no bone lies
/// behind it, and the soft chin following the bony chin (12 mm) at a ratio within 0.8–1.1
/// (measured 0.98; the 1:1 soft-to-hard chin ratio of mandibular advancement is the usual
/// clinical figure, and a fold or a free flap would give far less or far more).
#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_patient_graph_predicts_cthead_with_no_folded_prism() {
    let data = shared_data(&["cthead/cthead_hu.nii.gz"]);
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("data")).unwrap();
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("graphs");
    std::fs::copy(src.join("data/no_landmarks.ron"), dir.path().join("data/no_landmarks.ron")).unwrap();
    let g = copy_shipped_graph(dir.path(), "patient.ron", &["tissues_phantom.ron", "plan_patient.ron"]);
    edit(&g, "../../shared/data/cthead/cthead_hu.nii.gz", &data.join("cthead/cthead_hu.nii.gz").display().to_string());
    let mut e = Engine::new(None);
    let (r, _) = run_graph(&load_graph(&g), &mut e, 2);
    assert!(r.ok(), "{:?}", r.failures());
    let Data::Table(stats) = &*output_of(&e, &r, "solve", "stats") else { panic!("solve stats") };
    assert_eq!(measure(stats, "inverted_prisms"), 0.0);
    assert_eq!(measure(stats, "increments"), 1.0, "the plan solves in one linear step");
    let Data::Table(project) = &*output_of(&e, &r, "project", "stats") else { panic!("project stats") };
    assert!(measure(project, "trimmed_edge_triangles") > 0.0, "the unbacked edge under the jaw is trimmed");
    let Data::Table(t) = &*output_of(&e, &r, "response", "table") else { panic!("response") };
    let uy = |name: &str| {
        let row =
            t.rows.iter().find(|row| matches!(&row[0], Cell::Text(n) if n == name)).unwrap_or_else(|| panic!("{name}"));
        match row[2] {
            Cell::Num(v) => v,
            _ => panic!("uy of {name}"),
        }
    };
    // Anterior is −y; the bony chin moves 8 + 4 = 12 mm.
    let chin = -uy("pogonion") / 12.0;
    assert!((0.8..=1.1).contains(&chin), "soft/hard chin ratio {chin:.2}");
    // The upper lip rides on the maxilla (5 mm), the lower lip on the mandible (8 mm).
    let (upper, lower) = (-uy("labrale_superius"), -uy("labrale_inferius"));
    assert!(upper > 0.0 && upper < lower, "upper lip {upper:.2} mm, lower lip {lower:.2} mm");
    assert!(dir.path().join("out/patient/face_predicted.ply").is_file());
    assert!(dir.path().join("out/patient/landmarks.png").is_file());
}

/// headsq (VTK's quarter-resolution head, orbits to neck), whose reconstructed field of view cuts
/// the nose off flat at its front: the head pose is not estimated there (the scanner's axes kept,
/// with a warning), pronasale is reported absent with that reason instead of being put on the
/// cut, and the shipped combined plan still solves fold-free with the soft chin following the
/// bony chin (measured 0.85 of its 12 mm; the bound is the cthead test's 0.8–1.1).
#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_patient_graph_predicts_headsq_whose_field_of_view_cuts_the_nose() {
    use faceflow::exec::Event;
    let data = shared_data(&["headsq/dicom"]);
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("data")).unwrap();
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("graphs");
    std::fs::copy(src.join("data/no_landmarks.ron"), dir.path().join("data/no_landmarks.ron")).unwrap();
    let g = copy_shipped_graph(dir.path(), "patient.ron", &["tissues_phantom.ron", "plan_patient.ron"]);
    let path = data.join("headsq/dicom").display().to_string();
    edit(
        &g,
        "\"../../shared/data/cthead/cthead_hu.nii.gz\", flip: [\"x\", \"y\", \"z\"]",
        &format!("{path:?}, flip: []"),
    );
    let mut e = Engine::new(None);
    let (r, events) = run_graph(&load_graph(&g), &mut e, 2);
    assert!(r.ok(), "{:?}", r.failures());
    let warned = events.iter().any(|ev| {
        matches!(ev, Event::Progress { node, message, .. } if node == "align" && message.starts_with("warning:") && message.contains("not estimated"))
    });
    assert!(warned, "the pose is not estimated on a cut-off nose, and says so");
    let Data::Table(lm) = &*output_of(&e, &r, "landmarks", "table") else { panic!("landmarks") };
    let prn = lm.rows.iter().find(|row| matches!(&row[0], Cell::Text(n) if n == "pronasale")).unwrap();
    assert!(matches!(&prn[1], Cell::Text(s) if s == "absent"), "{prn:?}");
    assert!(matches!(&prn[6], Cell::Text(s) if s.contains("field of view")), "{prn:?}");
    let Data::Table(stats) = &*output_of(&e, &r, "solve", "stats") else { panic!("solve stats") };
    assert_eq!(measure(stats, "inverted_prisms"), 0.0);
    let Data::Table(t) = &*output_of(&e, &r, "response", "table") else { panic!("response") };
    let row = t.rows.iter().find(|row| matches!(&row[0], Cell::Text(n) if n == "pogonion")).unwrap();
    let Cell::Num(uy) = row[2] else { panic!("uy") };
    let chin = -uy / 12.0;
    assert!((0.8..=1.1).contains(&chin), "soft/hard chin ratio {chin:.2}");
}

/// The clinical-quirk kit: cthead written as DICOM series the ways scanners and exports write
/// them (a missing slice, a tilted gantry, feet first, a scout beside the CT, a loose meta
/// header), each read by patient.ron to a fold-free prediction with the reader's note saying
/// what it corrected, and the soft chin within 0.8–1.1 of the bony chin as on the NIfTI.
#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_patient_graph_reads_every_dicom_quirk_of_the_kit_to_a_prediction() {
    use faceflow::exec::Event;
    use faceflow_nodes::volume_io::dicom_kit::{write_dicom_series, DicomQuirks};
    let data = shared_data(&["cthead/cthead_hu.nii.gz"]);
    // cthead's header is mirrored on all three axes; the kit writes the anatomy right.
    let ct = faceflow_nodes::volume_io::read_volume(&data.join("cthead/cthead_hu.nii.gz"), None).unwrap();
    let ct = faceflow_nodes::volume_io::flip_volume_axes(&ct, [true, true, true]).unwrap();
    let variants: Vec<(&str, Vec<DicomQuirks>, &str)> = vec![
        ("gap", vec![DicomQuirks { drop_slices: vec![40, 41], ..Default::default() }], "uneven slice positions"),
        ("tilt", vec![DicomQuirks { drift_mm_per_slice: [0.0, 0.08], ..Default::default() }], "gantry tilt"),
        ("ffs", vec![DicomQuirks { feet_first: true, ..Default::default() }], ""),
        (
            "two_series",
            vec![
                DicomQuirks::default(),
                DicomQuirks {
                    series_uid: "1.2.3.4.5.6.7".into(),
                    z_range_mm: Some([100.0, 106.0]),
                    ..Default::default()
                },
            ],
            "read the largest",
        ),
        (
            "loose_meta",
            vec![DicomQuirks {
                overlong_meta_values: true,
                missing_meta_elements: true,
                padded_values: true,
                ..Default::default()
            }],
            "meta header outside the standard",
        ),
    ];
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("graphs");
    for (name, series, note) in variants {
        let dir = tempfile::tempdir().unwrap();
        let dcm = dir.path().join("dicom");
        for (n, q) in series.iter().enumerate() {
            write_dicom_series(&ct, &dcm, &format!("s{n}_"), q).unwrap();
        }
        std::fs::create_dir(dir.path().join("data")).unwrap();
        std::fs::copy(src.join("data/no_landmarks.ron"), dir.path().join("data/no_landmarks.ron")).unwrap();
        let g = copy_shipped_graph(dir.path(), "patient.ron", &["tissues_phantom.ron", "plan_patient.ron"]);
        edit(&g, "\"../../shared/data/cthead/cthead_hu.nii.gz\", flip: [\"x\", \"y\", \"z\"]", "\"dicom\", flip: []");
        let mut e = Engine::new(None);
        let (r, events) = run_graph(&load_graph(&g), &mut e, 2);
        assert!(r.ok(), "{name}: {:?}", r.failures());
        let notes: Vec<&str> = events
            .iter()
            .filter_map(|ev| match ev {
                Event::Progress { node, message, .. } if node == "ct" && message.starts_with("note:") => {
                    Some(message.as_str())
                }
                _ => None,
            })
            .collect();
        if note.is_empty() {
            assert!(notes.is_empty(), "{name}: {notes:?}");
        } else {
            assert!(notes.iter().any(|m| m.contains(note)), "{name}: notes {notes:?} lack `{note}`");
        }
        let Data::Table(stats) = &*output_of(&e, &r, "solve", "stats") else { panic!("solve stats") };
        assert_eq!(measure(stats, "inverted_prisms"), 0.0, "{name}");
        let Data::Table(t) = &*output_of(&e, &r, "response", "table") else { panic!("response") };
        let row = t.rows.iter().find(|row| matches!(&row[0], Cell::Text(n) if n == "pogonion")).unwrap();
        let Cell::Num(uy) = row[2] else { panic!("uy") };
        let chin = -uy / 12.0;
        eprintln!("{name}: soft/hard chin {chin:.3}, notes {notes:?}");
        assert!((0.8..=1.1).contains(&chin), "{name}: soft/hard chin ratio {chin:.2}");
    }
}

/// The clinical-quirk kit's objects and fields of view on cthead, each through patient.ron: a
/// dense cradle (500 HU, above bone's threshold) pressed on the back of the head with its wings to
/// the ears and a couch under it; metal fillings in both upper molars with their streaks; a field
/// of view that stops at the occlusal plane (a Le Fort I plan: the mandible is not scanned); one
/// that starts on the nasal dorsum 15 mm above the tip, and one 4 mm above it (no nasion, no
/// forehead: the pose from the E-line). Each runs to a fold-free prediction with the
/// response filled; the cradle is removed (CleanCt's dense objects, within 5 % of its volume) and
/// the soft chin follows the bony chin within the cthead test's 0.8–1.1 where the chin is scanned.
#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_patient_graph_runs_the_object_and_field_of_view_variants_of_cthead() {
    use faceflow_nodes::volume_io::ct_kit::{add_couch, add_head_holder, add_metal};
    use faceflow_nodes::volume_io::{flip_volume_axes, read_volume, resample, write_nifti, ResampleParams};
    let data = shared_data(&["cthead/cthead_hu.nii.gz"]);
    let ct = flip_volume_axes(&read_volume(&data.join("cthead/cthead_hu.nii.gz"), None).unwrap(), [true; 3]).unwrap();
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("graphs");
    let bone = faceflow_nodes::landmarks_io::read_landmarks(&src.join("data/cthead_bone.landmarks.ron")).unwrap();
    let skin = faceflow_nodes::landmarks_io::read_landmarks(&src.join("data/cthead.landmarks.ron")).unwrap();
    let ip = bone.get("i_point").unwrap();
    let prn = skin.get("pronasale").unwrap();
    let voxel_ml = ct.spacing_mm.iter().product::<f64>() / 1000.0;
    let (held, n_holder) = add_head_holder(&ct, 6.0, 100.0, 500.0);
    let (held, _) = add_couch(&held, 15.0, 10.0, 200.0);
    let molars = [[ip[0] - 22.0, ip[1] + 28.0, ip[2] + 3.0], [ip[0] + 22.0, ip[1] + 28.0, ip[2] + 3.0]];
    let crop = |lo: Option<f64>, hi: Option<f64>| {
        resample(&ct, &ResampleParams { z_min_mm: lo, z_max_mm: hi, ..Default::default() }).unwrap()
    };
    let le_fort_only = "(moves: [(region: \"le_fort_i\", osteotomy: \"Le Fort I\", reference: \"i_point\", movement_mm: 5.0, direction: \"anterior\")], explicit: [])";
    let variants: Vec<(&str, faceflow_nodes::Volume, Option<&str>)> = vec![
        ("holder_and_couch", held, None),
        ("metal", add_metal(&ct, &molars, 2.0, 500.0), None),
        ("fov_to_the_occlusal_plane", crop(Some(ip[2] - 4.0), None), Some(le_fort_only)),
        ("fov_from_the_nasal_dorsum", crop(None, Some(prn[2] + 15.0)), None),
        ("fov_from_the_nose_tip", crop(None, Some(prn[2] + 4.0)), None),
    ];
    for (name, vol, plan) in variants {
        let dir = tempfile::tempdir().unwrap();
        write_nifti(&vol, &dir.path().join("ct.nii.gz")).unwrap();
        std::fs::create_dir(dir.path().join("data")).unwrap();
        std::fs::copy(src.join("data/no_landmarks.ron"), dir.path().join("data/no_landmarks.ron")).unwrap();
        let g = copy_shipped_graph(dir.path(), "patient.ron", &["tissues_phantom.ron", "plan_patient.ron"]);
        edit(
            &g,
            "\"../../shared/data/cthead/cthead_hu.nii.gz\", flip: [\"x\", \"y\", \"z\"]",
            "\"ct.nii.gz\", flip: []",
        );
        if let Some(plan) = plan {
            std::fs::write(dir.path().join("plan_patient.ron"), plan).unwrap();
        }
        let mut e = Engine::new(None);
        let (r, _) = run_graph(&load_graph(&g), &mut e, 2);
        assert!(r.ok(), "{name}: {:?}", r.failures());
        let Data::Table(stats) = &*output_of(&e, &r, "solve", "stats") else { panic!("solve stats") };
        assert_eq!(measure(stats, "inverted_prisms"), 0.0, "{name}");
        let Data::Table(clean) = &*output_of(&e, &r, "clean", "stats") else { panic!("clean stats") };
        if name == "holder_and_couch" {
            let holder_ml = n_holder as f64 * voxel_ml;
            let got = measure(clean, "dense_ml");
            assert!(
                (got - holder_ml).abs() <= 0.05 * holder_ml,
                "{name}: removed {got:.1} ml of the {holder_ml:.1} ml cradle"
            );
        }
        let Data::Table(t) = &*output_of(&e, &r, "response", "table") else { panic!("response") };
        let uy = |n: &str| {
            t.rows.iter().find(|row| matches!(&row[0], Cell::Text(x) if x == n)).map(|row| match row[2] {
                Cell::Num(v) => v,
                _ => f64::NAN,
            })
        };
        assert!(uy("subnasale").is_some_and(|v| v < 0.0), "{name}: subnasale moves forward with the maxilla");
        if plan.is_none() {
            let chin = -uy("pogonion").expect("pogonion") / 12.0;
            eprintln!("{name}: soft/hard chin {chin:.3}");
            assert!((0.8..=1.1).contains(&chin), "{name}: soft/hard chin ratio {chin:.2}");
        }
    }
}

/// A scan that stops at the upper teeth (the phantom cut 8 mm below its upper incisal point):
/// patient.ron takes a Le Fort I plan to a fold-free prediction with the domain running to the
/// scan's lower edge (held there), and refuses a plan that moves the mandible, saying it is
/// outside the scan.
#[test]
fn a_scan_without_the_chin_takes_a_le_fort_plan_and_refuses_a_mandible_move() {
    use faceflow_nodes::volume_io::{resample, write_nifti, ResampleParams};
    let ph = faceflow_nodes::phantom::head_phantom(&Default::default()).unwrap();
    let ip = ph.landmarks.get("i_point").unwrap();
    let cut = resample(&ph.ct, &ResampleParams { z_min_mm: Some(ip[2] - 8.0), ..Default::default() }).unwrap();
    let dir = tempfile::tempdir().unwrap();
    write_nifti(&cut, &dir.path().join("short.nii.gz")).unwrap();
    std::fs::create_dir(dir.path().join("data")).unwrap();
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("graphs");
    std::fs::copy(src.join("data/no_landmarks.ron"), dir.path().join("data/no_landmarks.ron")).unwrap();
    let g = copy_shipped_graph(dir.path(), "patient.ron", &["tissues_phantom.ron"]);
    edit(
        &g,
        "\"../../shared/data/cthead/cthead_hu.nii.gz\", flip: [\"x\", \"y\", \"z\"]",
        "\"short.nii.gz\", flip: []",
    );
    let le_fort = r#"(moves: [(region: "le_fort_i", osteotomy: "Le Fort I", reference: "i_point", movement_mm: 5.0, direction: "anterior")], explicit: [])"#;
    let bsso = r#"(moves: [(region: "bsso", osteotomy: "bilateral sagittal split", reference: "pogonion_bone", movement_mm: 5.0, direction: "anterior")], explicit: [])"#;
    std::fs::write(dir.path().join("plan_patient.ron"), le_fort).unwrap();
    let mut e = Engine::new(None);
    let (r, _) = run_graph(&load_graph(&g), &mut e, 2);
    assert!(r.ok(), "{:?}", r.failures());
    let Data::Table(stats) = &*output_of(&e, &r, "solve", "stats") else { panic!("solve stats") };
    assert_eq!(measure(stats, "inverted_prisms"), 0.0);
    // The scan's lower end cuts the lip: held by default, and the stats say so.
    let Data::Table(cut) = &*output_of(&e, &r, "scan_cut", "stats") else { panic!("scan_cut stats") };
    assert_eq!(measure(cut, "held"), 1.0);
    assert!(measure(cut, "cut_nodes") > 0.0, "the domain reaches the scan's lower end");
    let Data::Table(t) = &*output_of(&e, &r, "response", "table") else { panic!("response") };
    let landmarks: Vec<String> =
        t.rows.iter().filter_map(|row| if let Cell::Text(n) = &row[0] { Some(n.clone()) } else { None }).collect();
    assert!(
        landmarks.contains(&"subnasale".to_string()) && !landmarks.contains(&"pogonion".to_string()),
        "{landmarks:?}"
    );
    std::fs::write(dir.path().join("plan_patient.ron"), bsso).unwrap();
    let (r, _) = run_graph(&load_graph(&g), &mut e, 2);
    let failures = r.failures();
    let plan = failures.iter().find(|f| f.0 == "plan").unwrap_or_else(|| panic!("{failures:?}"));
    assert!(plan.1.contains("the mandible this move needs is outside the scanned field"), "{}", plan.1);
}
