//! Reliability round 2, item 6: NIfTI headers are read exactly as nibabel reads them (qfac,
//! sform/qform precedence, negative and zero pixdims, no orientation), voxel by voxel.
//! Needs Python with nibabel and numpy (`pip install nibabel numpy`; `.ci/run` installs them).

use faceflow_nodes::volume_io::read_volume;
use std::path::Path;

#[test]
fn item_6_nifti_voxel_positions_match_nibabels_affine_on_generated_headers() {
    let dir = tempfile::tempdir().unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/nifti_cases.py");
    let out = std::process::Command::new("python3").arg(&script).arg(dir.path()).output().expect("run python3");
    assert!(
        out.status.success(),
        "the nibabel case generator failed (needs `pip install nibabel numpy`):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cases: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("cases.json")).unwrap()).unwrap();
    let cases = cases.as_array().unwrap();
    assert!(cases.len() >= 10);
    for case in cases {
        let file = dir.path().join(case["file"].as_str().unwrap());
        let v = read_volume(&file, None).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let a: Vec<Vec<f64>> = serde_json::from_value(case["affine_ras"].clone()).unwrap();
        let shape: Vec<usize> = serde_json::from_value(case["shape"].clone()).unwrap();
        for k in 0..shape[2] {
            for j in 0..shape[1] {
                for i in 0..shape[0] {
                    let value = (i + shape[0] * (j + shape[1] * k)) as f64;
                    let ijk = [i as f64, j as f64, k as f64];
                    let ras: [f64; 3] =
                        std::array::from_fn(|r| (0..3).map(|c| a[r][c] * ijk[c]).sum::<f64>() + a[r][3]);
                    let lps = [-ras[0], -ras[1], ras[2]];
                    let idx: [f64; 3] = std::array::from_fn(|d| (lps[d] - v.origin_mm[d]) / v.spacing_mm[d]);
                    let r: [usize; 3] = std::array::from_fn(|d| idx[d].round() as usize);
                    for d in 0..3 {
                        assert!(
                            (idx[d] - idx[d].round()).abs() < 1e-4 && r[d] < v.dims[d],
                            "{}: voxel {ijk:?} lands at {idx:?}",
                            file.display()
                        );
                    }
                    assert_eq!(
                        v.at(r[0], r[1], r[2]),
                        value,
                        "{}: voxel {ijk:?} (nibabel LPS {lps:?})",
                        file.display()
                    );
                }
            }
        }
    }
}

#[test]
fn item_6_absurd_nifti_spacings_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let v = faceflow_nodes::Volume {
        dims: [2, 2, 2],
        spacing_mm: [1.0, 1.0, 1.0],
        origin_mm: [0.0; 3],
        data: faceflow_nodes::VoxelData::I16(vec![0; 8]),
    };
    let p = dir.path().join("v.nii");
    faceflow_nodes::volume_io::write_nifti(&v, &p).unwrap();
    let mut bytes = std::fs::read(&p).unwrap();
    // pixdim[1] (offset 80) = 1e30 mm, and both codes 0 so that pixdim is what is read.
    bytes[80..84].copy_from_slice(&1e30f32.to_le_bytes());
    bytes[252..254].copy_from_slice(&0i16.to_le_bytes());
    bytes[254..256].copy_from_slice(&0i16.to_le_bytes());
    std::fs::write(&p, &bytes).unwrap();
    let e = read_volume(&p, None).unwrap_err().to_string();
    assert!(e.contains("voxel size along axis 0") && e.contains("corrupt"), "{e}");
}
