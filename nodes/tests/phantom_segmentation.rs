//! Segmenting the procedural phantom's CT recovers its ground-truth anatomy (Dice ≥ 0.95).

use faceflow_nodes::phantom::{head_phantom, PhantomParams};
use faceflow_nodes::segmentation::{dice, segment, SegmentationParams, TissueTable};

const TISSUES: &str = include_str!("../../graphs/tissues_phantom.ron");

#[test]
fn segmenting_the_noisy_phantom_matches_its_ground_truth_for_bone_and_soft_tissue() {
    // 2 mm voxels cover the same 192 × 222 × 240 mm head as the 1.2 mm default.
    let p = PhantomParams { dims: [96, 111, 120], spacing_mm: [2.0; 3], noise_hu: 20.0, seed: 3, ..Default::default() };
    let ph = head_phantom(&p).unwrap();
    let table = TissueTable::from_ron_str(TISSUES).unwrap();
    let s = segment(&ph.ct, &table, None, None, &SegmentationParams::default()).unwrap();
    // Phantom labels: 1 skin, 2 fat, 3 muscle, 4 cortical, 5 cancellous, 6 teeth, 7 brain,
    // 8 eye, 9 cartilage, 10 metal. Segmentation: 1 fat, 2 muscle, 3 bone, 4 metal.
    let bone = dice(&ph.labels, &s.labels, &[4, 5, 6, 10], &[3, 4]).unwrap();
    let soft = dice(&ph.labels, &s.labels, &[1, 2, 3, 7, 8, 9], &[1, 2]).unwrap();
    eprintln!("Dice bone {bone:.4}, soft tissue {soft:.4}");
    assert!(bone >= 0.95, "bone Dice {bone}");
    assert!(soft >= 0.95, "soft-tissue Dice {soft}");
}
