//! Registration nodes (thesis §5.3.2–5.3.3): landmarks, least-squares affine, Procrustes, ICP,
//! applying transforms, and the template-skull volume warp.

use super::fn_node::{checked, FnNode};
use super::Catalog;
use crate::node::{outputs, Ctx, NodeError, NodeSpec, Outputs, PortSpec};
use crate::param::{PValue, ParamKind, ParamSpec, Params};
use crate::port::{Data, PortType as T};
use faceflow_nodes::registration::{self as reg, ChartMask, FitMethod, FitParams, IcpParams};
use faceflow_nodes::{landmarks_io, Cell, Landmarks, Table, Transform, TriMesh, Volume};

pub(super) fn register(c: &mut Catalog) {
    c.register(FnNode::new(read_spec(), run_read));
    c.register(FnNode::new(register_spec(), run_register));
    c.register(FnNode::new(icp_spec(), run_icp).with_check(check_icp));
    c.register(FnNode::new(apply_spec(), run_apply));
    c.register(FnNode::new(warp_spec(), run_warp));
    c.register(FnNode::new(rigid_spec(), run_rigid));
}

fn spec(
    kind: &'static str,
    doc: &'static str,
    inputs: Vec<PortSpec>,
    outputs: Vec<PortSpec>,
    params: Vec<ParamSpec>,
) -> NodeSpec {
    NodeSpec::new(kind, "registration", doc, inputs, outputs, params)
}

fn read_spec() -> NodeSpec {
    spec(
        "ReadLandmarks",
        "Reads landmarks from RON/JSON, 3D Slicer markups (.mrk.json) or .fcsv (RAS converted to LPS), optionally keeping only named ones.",
        vec![],
        vec![PortSpec::new("landmarks", T::Landmarks, "the landmarks (mm, LPS)")],
        vec![
            ParamSpec::path("path", "landmark file"),
            ParamSpec { name: "names", kind: ParamKind::Strs(None), default: Some(PValue::Strs(vec![])), unit: "", doc: "keep only these (empty = all)" },
        ],
    )
}

fn run_read(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let all = checked(landmarks_io::read_landmarks(ctx.params.path("path")?))?;
    let names = ctx.params.strs("names")?;
    let l = if names.is_empty() { all } else { pick(&all, names)? };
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

fn register_spec() -> NodeSpec {
    spec(
        "RegisterLandmarks",
        "Fits `target_from_source` to paired landmarks: `rigid` (Procrustes/Kabsch with the det = −1 reflection fix), `similarity` (plus one uniform scale) or `affine` (12-parameter least squares by SVD, §5.3.2.2; needs ≥ 4 non-coplanar pairs, ≥ 7 advised). Outputs the transform and per-landmark residuals.",
        vec![PortSpec::new("source", T::Landmarks, "moving landmarks"), PortSpec::new("target", T::Landmarks, "fixed landmarks")],
        vec![PortSpec::new("transform", T::Transform, "target_from_source"), PortSpec::new("residuals", T::Table, "per-landmark residual in mm")],
        vec![
            ParamSpec::choice("method", "rigid", &["rigid", "similarity", "affine"], "transform family"),
            ParamSpec { name: "names", kind: ParamKind::Strs(None), default: Some(PValue::Strs(vec![])), unit: "", doc: "landmarks to pair (empty = every name in both)" },
            ParamSpec::float("min_spread_ratio", 1e-3, 0.0, 1.0, "", "reject nearly collinear/coplanar sets below this singular-value ratio"),
        ],
    )
}

fn run_register(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let src: &Landmarks = ctx.input("source")?;
    let tgt: &Landmarks = ctx.input("target")?;
    let method = match ctx.params.str("method")? {
        "rigid" => FitMethod::Rigid,
        "similarity" => FitMethod::Similarity,
        _ => FitMethod::Affine,
    };
    let names: Vec<String> = ctx.params.strs("names")?.to_vec();
    let fp = FitParams { method, names: names.clone(), min_spread_ratio: ctx.params.f64("min_spread_ratio")? };
    let r = checked(reg::register_landmarks(src, tgt, &fp))?;
    let used: Vec<String> = if names.is_empty() {
        src.points.iter().filter(|l| tgt.get(&l.name).is_some()).map(|l| l.name.clone()).collect()
    } else {
        names
    };
    let mut t = r.residual_table(&used);
    t.push(vec![Cell::Text("rms".into()), Cell::Num(r.rms_mm)]);
    for w in &r.warnings {
        (ctx.progress)(1.0, w);
    }
    Ok(outputs([("transform", Data::Transform(r.target_from_source)), ("residuals", Data::Table(t))]))
}

fn icp_spec() -> NodeSpec {
    let d = IcpParams::default();
    let mut s = spec(
        "IcpRefine",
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
        vec![
            ParamSpec::int("max_iterations", d.max_iterations as i64, 1, 10_000, "", "iteration limit"),
            ParamSpec::float("tolerance_mm", d.tolerance_mm, 0.0, 10.0, "mm", "stop when the RMS changes less than this"),
            ParamSpec::float("outlier_distance_mm", d.outlier_distance_mm, 0.0, 1e4, "mm", "reject pairs farther apart (0 = off)"),
            ParamSpec {
                name: "mask",
                kind: ParamKind::Record { type_name: "ChartMask", canon: crate::param::canon_ron::<ChartMask> },
                default: Some(PValue::Record(ron::to_string(&ChartMask::default()).expect("serialisable"))),
                unit: "",
                doc: "source vertices that take part: (keep: [(phi_deg: (min, max), z_mm: (min, max))], drop: [...]); empty = all",
            },
            ParamSpec::floats("axis_xy_mm", [0.0, 0.0], -1e4, 1e4, "mm", "cylinder axis for φ when the source mesh has no chart"),
            ParamSpec::string("mask_attribute", "", "per-vertex attribute of the source selecting vertices (> 0.5); empty = use `mask`"),
        ],
    );
    s.version = 2;
    s
}

fn check_icp(p: &Params) -> Vec<(&'static str, String)> {
    let mut errs = vec![];
    match p.record::<ChartMask>("mask") {
        Ok(m) => {
            if let Err(e) = m.validate() {
                errs.push(("mask", e.to_string()));
            }
            if !m.is_all() && p.str("mask_attribute").is_ok_and(|a| !a.is_empty()) {
                errs.push(("mask_attribute", "give either `mask` boxes or `mask_attribute`, not both".to_string()));
            }
        }
        Err(e) => errs.push(("mask", e.to_string())),
    }
    errs
}

/// The source vertices that take part in ICP, or `None` for all.
fn icp_mask(ctx: &Ctx<'_>, source: &TriMesh) -> Result<Option<Vec<bool>>, NodeError> {
    let attr = ctx.params.str("mask_attribute")?;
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
    let m: ChartMask = ctx.params.record("mask")?;
    if m.is_all() {
        return Ok(None);
    }
    Ok(Some(checked(m.vertices(source, ctx.params.floats::<2>("axis_xy_mm")?))?))
}

fn run_icp(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let ip = IcpParams {
        max_iterations: ctx.params.usize("max_iterations")?,
        tolerance_mm: ctx.params.f64("tolerance_mm")?,
        outlier_distance_mm: ctx.params.f64("outlier_distance_mm")?,
        ..Default::default()
    };
    let source: &TriMesh = ctx.input("source")?;
    let init = ctx.input_opt::<Transform>("initial")?.cloned().unwrap_or_default();
    let mask = icp_mask(ctx, source)?;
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

fn apply_spec() -> NodeSpec {
    spec(
        "TransformMesh",
        "Moves a mesh (positions, and normals by the inverse transpose; winding reversed for reflections) and optionally landmarks by a transform.",
        vec![
            PortSpec::new("transform", T::Transform, "target_from_source"),
            PortSpec::new("mesh", T::TriMesh, "mesh in source space"),
            PortSpec::optional("landmarks", T::Landmarks, "landmarks in source space"),
        ],
        vec![PortSpec::new("mesh", T::TriMesh, "mesh in target space"), PortSpec::new("landmarks", T::Landmarks, "landmarks in target space (empty if none)")],
        vec![],
    )
}

fn run_apply(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let t: &Transform = ctx.input("transform")?;
    let m = checked(reg::transform_mesh(t, ctx.input::<TriMesh>("mesh")?))?;
    let l = ctx.input_opt::<Landmarks>("landmarks")?.map(|l| reg::transform_landmarks(t, l)).unwrap_or_default();
    Ok(outputs([("mesh", Data::TriMesh(m)), ("landmarks", Data::Landmarks(l))]))
}

fn warp_spec() -> NodeSpec {
    let mut s = spec(
        "WarpVolume",
        "Resamples `volume` into the grid of `reference` through `transform` (reference_from_volume) with trilinear interpolation — the template-skull warp of §5.3.3.",
        vec![
            PortSpec::new("volume", T::Volume, "the volume to warp (e.g. a template CT)"),
            PortSpec::new("transform", T::Transform, "target_from_source, e.g. from face landmarks"),
            PortSpec::optional("reference", T::Volume, "grid to resample onto (default: the source grid)"),
        ],
        vec![PortSpec::new("volume", T::Volume, "the warped volume")],
        vec![ParamSpec::float("fill_hu", -1000.0, -1e5, 1e5, "HU", "value outside the source")],
    );
    s.weight = 2;
    s
}

fn run_warp(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let v: &Volume = ctx.input("volume")?;
    let grid = ctx.input_opt::<Volume>("reference")?.unwrap_or(v);
    let w = checked(reg::warp_volume(
        v,
        ctx.input("transform")?,
        (grid.dims, grid.spacing_mm, grid.origin_mm),
        ctx.params.f64("fill_hu")?,
    ))?;
    Ok(outputs([("volume", Data::Volume(w))]))
}

fn rigid_spec() -> NodeSpec {
    spec(
        "RigidMove",
        "A bone move as a rigid transform: rotations about x, y, z (degrees, applied in that order) about `center_mm`, then a translation. In LPS, −y is anterior (an advancement), +z superior.",
        vec![],
        vec![PortSpec::new("transform", T::Transform, "moved_from_original")],
        vec![
            ParamSpec::floats("translation_mm", [0.0; 3], -200.0, 200.0, "mm", "translation (x left, y posterior, z superior)"),
            ParamSpec::floats("rotation_deg", [0.0; 3], -180.0, 180.0, "deg", "rotations about x, y, z"),
            ParamSpec::floats("center_mm", [0.0; 3], -1e4, 1e4, "mm", "centre of rotation"),
        ],
    )
}

fn run_rigid(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    use faceflow_nodes::external::nalgebra::{Matrix4, Rotation3, Vector3};
    let t = ctx.params.floats::<3>("translation_mm")?;
    let r = ctx.params.floats::<3>("rotation_deg")?.map(f64::to_radians);
    let c = Vector3::from(ctx.params.floats::<3>("center_mm")?);
    let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), r[2])
        * Rotation3::from_axis_angle(&Vector3::y_axis(), r[1])
        * Rotation3::from_axis_angle(&Vector3::x_axis(), r[0]);
    let m = Matrix4::new_translation(&(Vector3::from(t) + c)) * rot.to_homogeneous() * Matrix4::new_translation(&-c);
    Ok(outputs([("transform", Data::Transform(Transform::from_matrix(&m)))]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn icp_params(mask: &str, attr: &str) -> Params {
        let mut p = Params::default();
        p.0.insert("mask".into(), PValue::Record(mask.into()));
        p.0.insert("mask_attribute".into(), PValue::Str(attr.into()));
        p
    }

    #[test]
    fn icp_mask_parameters_are_checked_before_the_run() {
        let spec = icp_spec();
        let default = spec.params.iter().find(|p| p.name == "mask").unwrap().default.clone().unwrap();
        let PValue::Record(text) = default else { panic!() };
        assert!(check_icp(&icp_params(&text, "")).is_empty());
        let boxed = "(keep:[(phi_deg:(-90.0,90.0),z_mm:(-15.0,120.0))],drop:[])";
        assert!(check_icp(&icp_params(boxed, "")).is_empty());
        let reversed = "(keep:[(phi_deg:(90.0,-90.0),z_mm:(-15.0,120.0))],drop:[])";
        assert_eq!(check_icp(&icp_params(reversed, ""))[0].0, "mask");
        assert_eq!(check_icp(&icp_params(boxed, "unaltered"))[0].0, "mask_attribute");
    }
}
