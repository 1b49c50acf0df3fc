//! Tests: synthetic volumes with known classes, analytic E/ν checks, validation, real headsq.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::types::{LabelVolume, Volume, VoxelData};

/// Four nested regions on a 48×40×24 grid (1 mm): air outside, fat slab, muscle box, bone core,
/// with Gaussian noise of `sigma_hu`. Returns the CT and the ground-truth labels (0..=3).
fn synthetic(sigma_hu: f64) -> (Volume, LabelVolume) {
    let dims = [48, 40, 24];
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut ct = Vec::new();
    let mut truth = Vec::new();
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let inside = |m: usize| {
                    i >= m && i < dims[0] - m && j >= m && j < dims[1] - m && k >= m / 2 && k < dims[2] - m / 2
                };
                let (label, hu) = if inside(14) {
                    (3u8, 1000.0)
                } else if inside(9) {
                    (2, 50.0)
                } else if inside(4) {
                    (1, -100.0)
                } else {
                    (0, -1000.0)
                };
                // Box–Muller normal noise.
                let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-12), rng.random());
                let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                ct.push((hu + sigma_hu * z).round() as i16);
                truth.push(label);
            }
        }
    }
    let names = vec![(0, "air".into()), (1, "fat".into()), (2, "muscle".into()), (3, "bone".into())];
    (
        Volume { dims, spacing_mm: [1.0; 3], origin_mm: [0.0; 3], data: VoxelData::I16(ct) },
        LabelVolume { dims, spacing_mm: [1.0; 3], origin_mm: [0.0; 3], labels: truth, names },
    )
}

fn synthetic_table() -> TissueTable {
    TissueTable::from_ron_str(
        r#"(tissues: [
            (name: "air", label: 0, role: Ignored),
            (name: "fat", label: 1, role: Deformable, youngs_modulus_pa: Some(1000.0), poisson_ratio: Some(0.40)),
            (name: "muscle", label: 2, role: Deformable, youngs_modulus_pa: Some(3000.0), poisson_ratio: Some(0.48)),
            (name: "bone", label: 3, role: Rigid),
        ])"#,
    )
    .unwrap()
}

fn tb(tissue: &str, min: [f64; 3], max: [f64; 3]) -> TrainingBox {
    TrainingBox { tissue: tissue.into(), min, max, in_mm: false }
}

fn synthetic_boxes() -> Vec<TrainingBox> {
    vec![
        tb("air", [0.0, 0.0, 0.0], [2.0, 39.0, 23.0]),
        tb("fat", [5.0, 5.0, 3.0], [7.0, 30.0, 20.0]),
        tb("muscle", [10.0, 10.0, 6.0], [12.0, 28.0, 17.0]),
        tb("bone", [20.0, 16.0, 8.0], [26.0, 22.0, 14.0]),
    ]
}

#[test]
fn synthetic_classes_are_recovered_with_dice_above_099() {
    let (ct, truth) = synthetic(25.0);
    let params = SegmentationParams { training_boxes: synthetic_boxes(), ..Default::default() };
    let seg = segment(&ct, &synthetic_table(), None, None, &params).unwrap();
    for l in 0..4u8 {
        let d = dice(&seg.labels, &truth, &[l], &[l]).unwrap();
        assert!(d > 0.99, "label {l}: Dice {d}");
    }
    let c: Vec<f64> = seg.classes.iter().map(|c| c.centroid_hu).collect();
    for (got, want) in c.iter().zip([-1000.0, -100.0, 50.0, 1000.0]) {
        // Mean of ≥ 500 samples with σ = 25: standard error ≈ 1 HU.
        assert!((got - want).abs() < 5.0, "centroids {c:?}");
    }
    assert!(seg.empty_tissues.is_empty());
    assert_eq!(seg.labels.name_of(2), Some("muscle"));
}

#[test]
fn histogram_maxima_sit_at_the_class_intensities_and_minima_between() {
    let (ct, _) = synthetic(25.0);
    let p = HistogramParams { bins: 260, range_hu: [-1100.0, 1500.0], smoothing_sigma_bins: 1.5, ..Default::default() };
    let h = histogram(&ct, &p).unwrap();
    assert_eq!(h.maxima_hu.len(), 4, "maxima {:?}", h.maxima_hu);
    for (m, want) in h.maxima_hu.iter().zip([-1000.0, -100.0, 50.0, 1000.0]) {
        assert!((m - want).abs() <= 15.0, "maxima {:?}", h.maxima_hu);
    }
    assert_eq!(h.minima_hu.len(), 3);
    for (w, m) in h.maxima_hu.windows(2).zip(&h.minima_hu) {
        assert!(w[0] < *m && *m < w[1]);
    }
    assert_eq!(h.counts.iter().sum::<u64>() + h.n_below + h.n_above, ct.n_voxels() as u64);
    // Thresholds at histogram minima: each lies on a detected minimum.
    let params = SegmentationParams {
        training_boxes: synthetic_boxes(),
        thresholds_at_histogram_minima: true,
        ..Default::default()
    };
    let seg = segment(&ct, &synthetic_table(), None, Some(&h), &params).unwrap();
    assert_eq!(seg.thresholds_hu, h.minima_hu);
    assert!(segment(&ct, &synthetic_table(), None, None, &params).is_err());
}

#[test]
fn youngs_modulus_and_poisson_ratio_are_exactly_linear_between_centroids() {
    let (ct, _) = synthetic(40.0);
    let params = SegmentationParams { training_boxes: synthetic_boxes(), ..Default::default() };
    let seg = segment(&ct, &synthetic_table(), None, None, &params).unwrap();
    let (cf, cm) = (seg.knots[0].centroid_hu, seg.knots[1].centroid_hu);
    let VoxelData::F32(e) = &seg.youngs_modulus_pa.data else { panic!() };
    let VoxelData::F32(nu) = &seg.poisson_ratio.data else { panic!() };
    let mut n_between = 0;
    for idx in 0..ct.n_voxels() {
        let v = ct.data.get_f64(idx);
        let label = seg.labels.labels[idx];
        let (we, wnu) = if label == 0 || label == 3 {
            (0.0, 0.0) // excluded: air and bone
        } else if v <= cf {
            (1000.0, 0.40)
        } else if v >= cm {
            (3000.0, 0.48)
        } else {
            n_between += 1;
            let t = (v - cf) / (cm - cf);
            (1000.0 + t * 2000.0, 0.40 + t * 0.08)
        };
        // f32 storage: relative error ≤ 2^-24.
        assert!((e[idx] as f64 - we).abs() <= 1e-6 * we.max(1.0), "E at {idx}: {} vs {we}", e[idx]);
        assert!((nu[idx] as f64 - wnu).abs() <= 1e-7, "nu at {idx}");
    }
    assert!(n_between > 1000);
    // Pure function: clamped at both ends, linear between.
    let k = [
        MaterialKnot { centroid_hu: 0.0, youngs_modulus_pa: 10.0, poisson_ratio: 0.3 },
        MaterialKnot { centroid_hu: 100.0, youngs_modulus_pa: 30.0, poisson_ratio: 0.4 },
        MaterialKnot { centroid_hu: 300.0, youngs_modulus_pa: 20.0, poisson_ratio: 0.45 },
    ];
    for (hu, e, nu) in [(-50.0, 10.0, 0.3), (25.0, 15.0, 0.325), (200.0, 25.0, 0.425), (900.0, 20.0, 0.45)] {
        let (ge, gnu) = material_at(&k, hu);
        approx::assert_relative_eq!(ge, e, max_relative = 1e-14);
        approx::assert_relative_eq!(gnu, nu, max_relative = 1e-14);
    }
    // interpolate_excluded gives bone voxels the clamped end value.
    let p2 = SegmentationParams { interpolate_excluded: true, ..params };
    let s2 = segment(&ct, &synthetic_table(), None, None, &p2).unwrap();
    let bone = ct.index(24, 20, 12);
    assert_eq!(s2.youngs_modulus_pa.data.get_f64(bone), 3000.0);
}

#[test]
fn training_mask_and_mm_boxes_give_the_same_centroids_as_voxel_boxes() {
    let (ct, truth) = synthetic(25.0);
    // Ground truth as training mask (names link labels to tissues).
    let seg = segment(&ct, &synthetic_table(), Some(&truth), None, &SegmentationParams::default()).unwrap();
    assert!(dice(&seg.labels, &truth, &[2], &[2]).unwrap() > 0.99);
    let mm = Volume { origin_mm: [-10.0, 5.0, 2.0], spacing_mm: [0.5, 1.0, 2.0], ..ct.clone() };
    let vox = vec![tb("air", [0.0, 0.0, 0.0], [2.0, 39.0, 23.0]), tb("bone", [20.0, 16.0, 8.0], [26.0, 22.0, 14.0])];
    let in_mm: Vec<TrainingBox> = vox
        .iter()
        .map(|b| TrainingBox { min: mm.world_mm(b.min), max: mm.world_mm(b.max), in_mm: true, ..b.clone() })
        .collect();
    let t = synthetic_table();
    let with = |boxes: Vec<TrainingBox>| {
        segment(&mm, &t, Some(&truth), None, &SegmentationParams { training_boxes: boxes, ..Default::default() })
            .unwrap()
            .classes
    };
    assert_eq!(with(vox), with(in_mm));
}

#[test]
fn invalid_inputs_give_clear_errors() {
    let (ct, _) = synthetic(10.0);
    let t = synthetic_table();
    let p = |boxes| SegmentationParams { training_boxes: boxes, ..Default::default() };
    let msg = |r: crate::Result<Segmentation>| r.err().map(|e| e.to_string()).unwrap_or_default();
    // Box outside the volume.
    let mut b = synthetic_boxes();
    b[1] = tb("fat", [100.0, 0.0, 0.0], [120.0, 5.0, 5.0]);
    assert!(msg(segment(&ct, &t, None, None, &p(b))).contains("holds no voxel"));
    // Unknown tissue.
    let mut b = synthetic_boxes();
    b[0].tissue = "skin".into();
    assert!(msg(segment(&ct, &t, None, None, &p(b))).contains("not in the table"));
    // Missing centroid (no training for fat, no centroid_hu).
    assert!(msg(segment(&ct, &t, None, None, &p(synthetic_boxes()[..1].to_vec()))).contains("no training region"));
    // Overlapping centroids: fat and muscle trained on the same box.
    let mut b = synthetic_boxes();
    b[1] = b[2].clone();
    b[1].tissue = "fat".into();
    assert!(msg(segment(&ct, &t, None, None, &p(b))).contains("overlap"));
    // All voxels in one class.
    let mut far = TissueTable::thesis_default();
    for (tissue, c) in far.tissues.iter_mut().zip([5000.0, 6000.0, 7000.0, 8000.0, 9000.0]) {
        tissue.centroid_hu = Some(c);
    }
    assert!(msg(segment(&ct, &far, None, None, &SegmentationParams::default())).contains("one class"));
    // NaN voxel.
    let mut nan = Volume { data: VoxelData::F32(vec![0.0; ct.n_voxels()]), ..ct.clone() };
    if let VoxelData::F32(v) = &mut nan.data {
        v[5] = f32::NAN;
    }
    assert!(msg(segment(&nan, &t, None, None, &p(synthetic_boxes()))).contains("voxel 5"));
    assert!(histogram(&nan, &HistogramParams::default()).is_err());
    // Bad params.
    assert!(HistogramParams { bins: 1, ..Default::default() }.validate().is_err());
    assert!(HistogramParams { min_prominence_ratio: 0.5, ..Default::default() }.validate().is_err());
    assert!(SegmentationParams { min_centroid_separation_hu: 0.0, ..Default::default() }.validate().is_err());
    // Empty class is reported, not an error: a 5th tissue whose centroid no voxel is nearest to.
    let mut t5 = t.clone();
    t5.tissues.push(Tissue {
        name: "metal".into(),
        label: 4,
        role: TissueRole::Rigid,
        centroid_hu: Some(3000.0),
        youngs_modulus_pa: None,
        poisson_ratio: None,
        spring_stiffness: None,
    });
    let s = segment(&ct, &t5, None, None, &p(synthetic_boxes())).unwrap();
    assert_eq!(s.empty_tissues, ["metal"]);
}

#[test]
fn default_tissue_table_ron_is_table_5_5() {
    let parsed = TissueTable::from_ron_str(DEFAULT_TISSUE_TABLE_RON).unwrap();
    let t = TissueTable::thesis_default();
    assert_eq!(parsed, t);
    let fat = t.by_name("fat").unwrap();
    assert_eq!((fat.centroid_hu, fat.youngs_modulus_pa, fat.poisson_ratio), (Some(266.0), Some(140.0), Some(0.45)));
    assert_eq!(t.by_name("muscle").unwrap().spring_stiffness, Some(120.0));
    assert_eq!(t.by_name("bone").unwrap().role, TissueRole::Rigid);
    assert_eq!(t.deformable_labels(), [1, 2]);
    assert_eq!(TissueTable::from_ron_str(&t.to_ron_string().unwrap()).unwrap(), t);
    // deny_unknown_fields, duplicate labels, bad ν.
    assert!(TissueTable::from_ron_str("(tissues: [(name: \"a\", label: 0, role: Ignored, colour: 3)])").is_err());
    assert!(TissueTable::from_ron_str(
        "(tissues: [(name: \"a\", label: 0, role: Ignored), (name: \"b\", label: 0, role: Ignored)])"
    )
    .is_err());
    assert!(TissueTable::from_ron_str(
        "(tissues: [(name: \"a\", label: 1, role: Deformable, youngs_modulus_pa: Some(1.0), poisson_ratio: Some(0.5))])"
    )
    .is_err());
}

#[test]
#[ignore = "needs ../shared/data"]
fn shared_data_real_headsq_histogram_has_air_soft_tissue_peaks_and_a_bone_tail() {
    let data = crate::shared_data::dir_with(&["headsq/dicom"]);
    let ct = crate::volume_io::read_volume(&data.join("headsq/dicom"), None).unwrap();
    let h = histogram(&ct, &HistogramParams::default()).unwrap();
    eprintln!("headsq maxima {:?} minima {:?}", h.maxima_hu, h.minima_hu);
    let air = h.maxima_hu.iter().copied().find(|&m| m < -900.0);
    let soft = h.maxima_hu.iter().copied().find(|&m| (-100.0..=150.0).contains(&m));
    assert!(air.is_some() && soft.is_some(), "maxima {:?}", h.maxima_hu);
    let above_1000: u64 = (0..h.counts.len()).filter(|&b| h.bin_center_hu(b) > 1000.0).map(|b| h.counts[b]).sum();
    assert!(above_1000 > 100, "bone tail has {above_1000} voxels");
    // Segment with histogram-derived centroids and write a preview.
    let mut table = TissueTable::from_ron_str(
        r#"(tissues: [
            (name: "air", label: 0, role: Ignored),
            (name: "soft", label: 2, role: Deformable, youngs_modulus_pa: Some(140.0), poisson_ratio: Some(0.45)),
            (name: "bone", label: 3, role: Rigid, centroid_hu: Some(1000.0)),
        ])"#,
    )
    .unwrap();
    table.tissues[0].centroid_hu = air;
    table.tissues[1].centroid_hu = soft;
    let params = SegmentationParams { thresholds_at_histogram_minima: true, ..Default::default() };
    let seg = segment(&ct, &table, None, Some(&h), &params).unwrap();
    eprintln!("thresholds {:?}, classes {:?}", seg.thresholds_hu, seg.classes);
    for c in &seg.classes {
        assert!(c.voxel_count > 1000, "{c:?}");
    }
    let dir = std::env::var_os("FACEFLOW_PREVIEW_DIR").map(std::path::PathBuf::from).unwrap_or_else(std::env::temp_dir);
    let k = ct.dims[2] * 2 / 3;
    let path = dir.join("faceflow_headsq_labels.png");
    write_label_preview_png(&ct, &seg.labels, k, 6, &path).unwrap();
    eprintln!("preview: {}", path.display());
}

#[test]
#[ignore = "prints timings on the 7.4 M-voxel cthead, asserts nothing; run with --ignored --nocapture"]
fn timing_cthead_read_histogram_segment() {
    let data = crate::shared_data::dir_with(&["cthead/cthead_hu.nii.gz"]);
    let t0 = std::time::Instant::now();
    let ct = crate::volume_io::read_volume(&data.join("cthead/cthead_hu.nii.gz"), None).unwrap();
    let t1 = std::time::Instant::now();
    let h = histogram(&ct, &HistogramParams::default()).unwrap();
    let t2 = std::time::Instant::now();
    let mut table = TissueTable::thesis_default();
    table.tissues.retain(|t| t.name != "fat" && t.name != "metal");
    table.tissues[1].centroid_hu = Some(40.0);
    let seg = segment(&ct, &table, None, Some(&h), &SegmentationParams::default()).unwrap();
    let t3 = std::time::Instant::now();
    eprintln!(
        "cthead: read {:?}, histogram {:?}, segment {:?}; maxima {:?}; classes {:?}",
        t1 - t0,
        t2 - t1,
        t3 - t2,
        h.maxima_hu,
        seg.classes.iter().map(|c| (c.name.clone(), c.voxel_count)).collect::<Vec<_>>()
    );
}
