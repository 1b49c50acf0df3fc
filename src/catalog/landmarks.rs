//! Automatic landmarks on a patient's CT and range scan, with the user's own overriding them.

use super::helpers::{checked, create_parent_dir};
use crate::node::{outputs, Ctx, NodeError, Outputs};
use crate::port::Data;
use faceflow_nodes::landmarks_auto::{auto_landmarks, write_profile_png, AutoLandmarkParams};
use faceflow_nodes::{Cell, HeightField, Landmarks, Table, Transform, Volume};

pub(super) fn run_auto_landmarks(ctx: &Ctx<'_>, p: &AutoLandmarkParams) -> Result<Outputs, NodeError> {
    let face: &HeightField = ctx.input("face")?;
    let ct: &Volume = ctx.input("volume")?;
    let to_head = ctx.input_opt::<Transform>("head_from_scanner")?;
    let overrides: Option<Landmarks> = ctx.input_opt::<Landmarks>("overrides")?.map(|o| {
        let mut o = o.clone();
        if let Some(t) = to_head {
            for l in &mut o.points {
                l.position_mm = t.apply(l.position_mm);
            }
        }
        o
    });
    let overrides = overrides.as_ref();
    let auto = checked(auto_landmarks(face, ct, p))?;
    if let Some(path) = &p.picture_path {
        create_parent_dir(path)?;
        checked(write_profile_png(&auto, face, path))?;
    }
    let mut landmarks = auto.landmarks();
    let mut t = Table::new(&["landmark", "status", "confidence", "x_mm", "y_mm", "z_mm", "how"]);
    let row = |t: &mut Table, name: &str, status: &str, conf: f64, x: Option<[f64; 3]>, how: &str| {
        let c = |k: usize| x.map_or(Cell::Num(f64::NAN), |x| Cell::Num(x[k]));
        t.push(vec![
            Cell::Text(name.into()),
            Cell::Text(status.into()),
            Cell::Num(conf),
            c(0),
            c(1),
            c(2),
            Cell::Text(how.into()),
        ]);
    };
    let given = |name: &str| overrides.and_then(|o| o.get(name));
    for f in &auto.found {
        match given(f.name) {
            Some(x) => row(&mut t, f.name, "override", 1.0, Some(x), "from the `overrides` landmarks"),
            None if f.position_mm.is_some() => row(&mut t, f.name, "found", f.confidence, f.position_mm, &f.rule),
            None => row(&mut t, f.name, "absent", 0.0, None, &f.rule),
        }
    }
    if let Some(o) = overrides {
        for l in &o.points {
            if !auto.found.iter().any(|f| f.name == l.name) {
                row(&mut t, &l.name, "override", 1.0, Some(l.position_mm), "from the `overrides` landmarks");
            }
            landmarks.set(&l.name, l.position_mm);
        }
    }
    let n_found = auto.found.iter().filter(|f| f.position_mm.is_some()).count();
    ctx.stat("landmarks_found", n_found as f64, "");
    Ok(outputs([("landmarks", Data::Landmarks(landmarks)), ("table", Data::Table(t))]))
}
