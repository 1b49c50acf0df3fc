//! Muscle, FACS and emotion files: parse, validate, and compute forces on a small skin patch.
#![no_main]
use faceflow_nodes::expression::emotions::parse_emotions;
use faceflow_nodes::expression::facs::parse_facs;
use faceflow_nodes::expression::force::SkinSurface;
use faceflow_nodes::expression::muscles::parse_muscles;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(set) = parse_muscles(text) {
        let skin = SkinSurface {
            nodes: vec![],
            positions_mm: vec![[0.0, -80.0, 0.0], [10.0, -80.0, 0.0], [0.0, -80.0, 10.0], [10.0, -78.0, 10.0]],
            triangles: vec![[0, 1, 2], [1, 3, 2]],
        };
        for m in set.muscles.iter().take(64) {
            let f = skin.muscle_forces_n(m).expect("a validated muscle always has forces");
            assert!(f.iter().flatten().all(|x| x.is_finite()), "non-finite force from {m:?}");
        }
    }
    let _ = parse_facs(text);
    let _ = parse_emotions(text);
});
