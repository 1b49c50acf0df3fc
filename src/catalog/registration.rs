//! Registration nodes (thesis §5.3.2–5.3.3): landmarks, least-squares affine, Procrustes, ICP,
//! applying transforms, and the template-skull volume warp.

use super::helpers::checked;
use super::Catalog;
use crate::node::{outputs, Ctx, Kind, NodeError, Outputs, PortSpec};
use crate::port::{Data, PortType as T};
use faceflow_nodes::decl::NoParams;
use faceflow_nodes::landmarks_io::{self, ReadLandmarksParams};
use faceflow_nodes::registration::{self as reg, FitParams, IcpRefineParams, RigidMoveParams, WarpVolumeParams};
use faceflow_nodes::{Cell, Landmarks, Table, Transform, TriMesh, Volume};

pub(super) fn register(c: &mut Catalog) {
    c.register(Kind::new(
        "ReadLandmarks",
        "registration",
        "Reads landmarks from RON/JSON, 3D Slicer markups (.mrk.json) or .fcsv (RAS converted to LPS), optionally keeping only named ones.",
        vec![],
        vec![PortSpec::new("landmarks", T::Landmarks, "the landmarks (mm, LPS)")],
        run_read,
    ));
    c.register(Kind::new(
        "RegisterLandmarks",
        "registration",
        "Fits `target_from_source` to paired landmarks: `rigid` (Procrustes/Kabsch with the det = −1 reflection fix), `similarity` (plus one uniform scale) or `affine` (12-parameter least squares by SVD, §5.3.2.2; needs ≥ 4 non-coplanar pairs, ≥ 7 advised). Outputs the transform and per-landmark residuals.",
        vec![PortSpec::new("source", T::Landmarks, "moving landmarks"), PortSpec::new("target", T::Landmarks, "fixed landmarks")],
        vec![
            PortSpec::new("transform", T::Transform, "target_from_source"),
            PortSpec::new("residuals", T::Table, "per-landmark residual in mm"),
        ],
        run_register,
    ));
    c.register(
        Kind::new(
            "IcpRefine",
            "registration",
            "Point-to-plane ICP of `source` onto `target`, starting from an optional initial transform (e.g. a RegisterLandmarks fit on landmarks of unaltered regions); pairs farther than `outlier_distance_mm` are rejected. `mask` restricts the source vertices that take part to boxes on the (φ, z) chart — the regions surgery did not change (thesis §8.1.1): `(keep: [(phi_deg: (-90, 90), z_mm: (-20, 120))], drop: [(phi_deg: (-30, 30), z_mm: (-120, -25))])` uses the keep boxes (all when empty) minus the drop boxes; φ is in degrees (0 = anterior, +x = patient left), z in mm, taken from the source mesh's chart (range-scan meshes) or about the vertical axis through `axis_xy_mm`. `mask_attribute` names a per-vertex attribute (> 0.5 = take part) instead. Outputs the refined transform, the RMS history and a stats table.",
            vec![
                PortSpec::new("source", T::TriMesh, "moving mesh"),
                PortSpec::new("target", T::TriMesh, "fixed mesh"),
                PortSpec::optional("initial", T::Transform, "starting target_from_source (identity if absent)"),
            ],
            vec![
                PortSpec::new("transform", T::Transform, "refined target_from_source"),
                PortSpec::new("history", T::Table, "RMS per iteration"),
                PortSpec::new("stats", T::Table, "iterations, converged, final RMS (mm), pairs, masked-in vertices, mean correction of the initial transform (mm)"),
            ],
            run_icp,
        )
        .version(2),
    );
    c.register(Kind::new(
        "TransformMesh",
        "registration",
        "Moves a mesh (positions, and normals by the inverse transpose; winding reversed for reflections) and optionally landmarks by a transform.",
        vec![
            PortSpec::new("transform", T::Transform, "target_from_source"),
            PortSpec::new("mesh", T::TriMesh, "mesh in source space"),
            PortSpec::optional("landmarks", T::Landmarks, "landmarks in source space"),
        ],
        vec![
            PortSpec::new("mesh", T::TriMesh, "mesh in target space"),
            PortSpec::new("landmarks", T::Landmarks, "landmarks in target space (empty if none)"),
        ],
        run_apply,
    ));
    c.register(
        Kind::new(
            "WarpVolume",
            "registration",
            "Resamples `volume` into the grid of `reference` through `transform` (reference_from_volume) with trilinear interpolation — the template-skull warp of §5.3.3.",
            vec![
                PortSpec::new("volume", T::Volume, "the volume to warp (e.g. a template CT)"),
                PortSpec::new("transform", T::Transform, "target_from_source, e.g. from face landmarks"),
                PortSpec::optional("reference", T::Volume, "grid to resample onto (default: the source grid)"),
            ],
            vec![PortSpec::new("volume", T::Volume, "the warped volume")],
            run_warp,
        )
        .weight(2),
    );
    c.register(Kind::new(
        "RigidMove",
        "registration",
        "A bone move as a rigid transform: rotations about x, y, z (degrees, applied in that order) about `center_mm`, then a translation. In LPS, −y is anterior (an advancement), +z superior.",
        vec![],
        vec![PortSpec::new("transform", T::Transform, "moved_from_original")],
        run_rigid,
    ));
}

fn run_read(_: &Ctx<'_>, p: &ReadLandmarksParams) -> Result<Outputs, NodeError> {
    let all = checked(landmarks_io::read_landmarks(&p.path))?;
    let l = if p.names.is_empty() { all } else { pick(&all, &p.names)? };
    Ok(outputs([("landmarks", Data::Landmarks(l))]))
}

fn pick(all: &Landmarks, names: &[String]) -> Result<Landmarks, NodeError> {
    let mut out = Landmarks::default();
    for n in names {
        let p = all.get(n).ok_or_else(|| {
            NodeError::Other(format!(
                "landmark `{n}` is missing from the input set (it has: {}); add it or drop it from `names`",
                all.names().join(", ")
            ))
        })?;
        out.set(n, p);
    }
    Ok(out)
}

fn run_register(ctx: &Ctx<'_>, fp: &FitParams) -> Result<Outputs, NodeError> {
    let src: &Landmarks = ctx.input("source")?;
    let tgt: &Landmarks = ctx.input("target")?;
    let r = checked(reg::register_landmarks(src, tgt, fp))?;
    let used: Vec<String> = if fp.names.is_empty() {
        src.points.iter().filter(|l| tgt.get(&l.name).is_some()).map(|l| l.name.clone()).collect()
    } else {
        fp.names.clone()
    };
    let mut t = r.residual_table(&used);
    t.push(vec![Cell::Text("rms".into()), Cell::Num(r.rms_mm)]);
    for w in &r.warnings {
        (ctx.progress)(1.0, w);
    }
    Ok(outputs([("transform", Data::Transform(r.target_from_source)), ("residuals", Data::Table(t))]))
}

/// The source vertices that take part in ICP, or `None` for all.
fn icp_mask(p: &IcpRefineParams, source: &TriMesh) -> Result<Option<Vec<bool>>, NodeError> {
    let attr = p.mask_attribute.as_str();
    if !attr.is_empty() {
        let a = source.attributes.get(attr).ok_or_else(|| {
            let have: Vec<&str> = source.attributes.keys().map(String::as_str).collect();
            NodeError::Other(format!(
                "mask_attribute `{attr}` is not an attribute of the source mesh (it has: {})",
                if have.is_empty() { "none".to_string() } else { have.join(", ") }
            ))
        })?;
        return Ok(Some(a.iter().map(|&v| v > 0.5).collect()));
    }
    if p.mask.is_all() {
        return Ok(None);
    }
    Ok(Some(checked(p.mask.vertices(source, p.axis_xy_mm))?))
}

fn run_icp(ctx: &Ctx<'_>, p: &IcpRefineParams) -> Result<Outputs, NodeError> {
    let ip = p.icp();
    let source: &TriMesh = ctx.input("source")?;
    let init = ctx.input_opt::<Transform>("initial")?.cloned().unwrap_or_default();
    let mask = icp_mask(p, source)?;
    let r = checked(reg::icp_point_to_plane(source, ctx.input("target")?, &init, mask.as_deref(), &ip))?;
    let mut t = Table::new(&["iteration", "rms_mm"]);
    for (i, v) in r.rms_history_mm.iter().enumerate() {
        t.push(vec![Cell::Num(i as f64), Cell::Num(*v)]);
    }
    let active = mask.as_ref().map_or(source.n_vertices(), |m| m.iter().filter(|&&b| b).count());
    // How far ICP moved the participating vertices away from the initial transform.
    let (a, b) = (
        reg::transform_points(&init, &source.positions),
        reg::transform_points(&r.target_from_source, &source.positions),
    );
    let moved: Vec<f64> = (0..a.len())
        .filter(|&i| mask.as_ref().is_none_or(|m| m[i]))
        .map(|i| ((a[i][0] - b[i][0]).powi(2) + (a[i][1] - b[i][1]).powi(2) + (a[i][2] - b[i][2]).powi(2)).sqrt())
        .collect();
    let mean_moved = moved.iter().sum::<f64>() / moved.len().max(1) as f64;
    let mut st = Table::new(&["measure", "value"]);
    for (k, v) in [
        ("iterations", r.iterations as f64),
        ("converged", if r.converged { 1.0 } else { 0.0 }),
        ("rms_mm", r.rms_mm),
        ("pairs", r.n_pairs as f64),
        ("masked_in_vertices", active as f64),
        ("source_vertices", source.n_vertices() as f64),
        ("mean_correction_mm", mean_moved),
    ] {
        st.push(vec![Cell::Text(k.into()), Cell::Num(v)]);
    }
    Ok(outputs([
        ("transform", Data::Transform(r.target_from_source)),
        ("history", Data::Table(t)),
        ("stats", Data::Table(st)),
    ]))
}

fn run_apply(ctx: &Ctx<'_>, _: &NoParams) -> Result<Outputs, NodeError> {
    let t: &Transform = ctx.input("transform")?;
    let m = checked(reg::transform_mesh(t, ctx.input::<TriMesh>("mesh")?))?;
    let l = ctx.input_opt::<Landmarks>("landmarks")?.map(|l| reg::transform_landmarks(t, l)).unwrap_or_default();
    Ok(outputs([("mesh", Data::TriMesh(m)), ("landmarks", Data::Landmarks(l))]))
}

fn run_warp(ctx: &Ctx<'_>, p: &WarpVolumeParams) -> Result<Outputs, NodeError> {
    let v: &Volume = ctx.input("volume")?;
    let grid = ctx.input_opt::<Volume>("reference")?.unwrap_or(v);
    let w =
        checked(reg::warp_volume(v, ctx.input("transform")?, (grid.dims, grid.spacing_mm, grid.origin_mm), p.fill_hu))?;
    Ok(outputs([("volume", Data::Volume(w))]))
}

fn run_rigid(_: &Ctx<'_>, p: &RigidMoveParams) -> Result<Outputs, NodeError> {
    Ok(outputs([("transform", Data::Transform(p.transform()))]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::param::{PValue, Params};

    /// The kind's parameters as the graph loader hands them over: every default, plus `set`.
    fn load(kind: &str, set: &[(&str, serde_json::Value)]) -> Result<serde_json::Value, String> {
        let mut c = Catalog::default();
        register(&mut c);
        let node = c.get(kind).unwrap();
        let mut json: serde_json::Map<String, serde_json::Value> = node
            .spec()
            .params
            .iter()
            .map(|p| (p.name.to_string(), p.default.as_ref().map_or(serde_json::Value::Null, PValue::to_json)))
            .collect();
        for (k, v) in set {
            json.insert(k.to_string(), v.clone());
        }
        node.load_params(&Params::default(), serde_json::Value::Object(json)).map(|(_, canonical)| canonical)
    }

    #[test]
    fn icp_mask_parameters_are_checked_before_the_run() {
        let d = load("IcpRefine", &[]).unwrap();
        assert_eq!(d["mask"], serde_json::json!({ "keep": [], "drop": [] }));
        let boxed = serde_json::json!({ "keep": [{ "phi_deg": [-90.0, 90.0], "z_mm": [-15.0, 120.0] }], "drop": [] });
        assert!(load("IcpRefine", &[("mask", boxed.clone())]).is_ok());
        let reversed =
            serde_json::json!({ "keep": [{ "phi_deg": [90.0, -90.0], "z_mm": [-15.0, 120.0] }], "drop": [] });
        assert!(load("IcpRefine", &[("mask", reversed)]).unwrap_err().starts_with("`mask`"));
        let both = load("IcpRefine", &[("mask", boxed), ("mask_attribute", serde_json::json!("unaltered"))]);
        assert!(both.unwrap_err().starts_with("`mask_attribute`"));
    }

    #[test]
    fn register_landmarks_methods_load_by_their_declared_names() {
        for m in ["rigid", "similarity", "affine"] {
            assert_eq!(load("RegisterLandmarks", &[("method", serde_json::json!(m))]).unwrap()["method"], m);
        }
        assert!(load("RegisterLandmarks", &[("method", serde_json::json!("Rigid"))]).is_err());
    }
}
