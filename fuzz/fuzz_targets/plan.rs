//! Surgical plans: RON text → `SurgicalPlan` → `plan_transforms`, both with the landmarks of the
//! procedural phantom (as `graphs/surgery.ron` runs it) and with every referenced name set to the
//! origin (as the catalog's validation checks a plan before the run). An accepted plan must give
//! one finite rigid transform per region.
#![no_main]
use faceflow_nodes::phantom::{head_phantom, PhantomParams};
use faceflow_nodes::surgery::{plan_transforms, SurgicalPlan, STANDARD_REGIONS};
use faceflow_nodes::Landmarks;
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fn phantom_landmarks() -> &'static Landmarks {
    static L: OnceLock<Landmarks> = OnceLock::new();
    L.get_or_init(|| {
        let p = PhantomParams { dims: [8, 8, 8], spacing_mm: [10.0; 3], ..PhantomParams::default() };
        head_phantom(&p).expect("the phantom builds").landmarks
    })
}

fn check(plan: &SurgicalPlan, landmarks: &Landmarks) {
    if let Ok(ts) = plan_transforms(plan, landmarks) {
        assert_eq!(ts.len(), STANDARD_REGIONS.len());
        for (region, t) in &ts {
            assert!(t.matrix.iter().flatten().all(|v| v.is_finite()), "plan accepted with a non-finite {region}: {t:?}");
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(plan) = ron::from_str::<SurgicalPlan>(text) else { return };
    check(&plan, phantom_landmarks());
    let mut zero = Landmarks::default();
    for m in &plan.moves {
        zero.set(&m.reference, [0.0; 3]);
    }
    check(&plan, &zero);
});
