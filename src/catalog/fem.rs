//! FEM nodes (thesis ch. 3–4): prism shells, prescribed displacements, and the elastic solve
//! with a factorisation cache, so changing only prescribed values re-solves without
//! re-assembling or re-factorising.

use super::fn_node::{checked, finite_transform, FnNode};
use super::Catalog;
use crate::node::{outputs, Ctx, NodeError, NodeSpec, Outputs, PortSpec};
use crate::param::{PValue, ParamKind, ParamSpec};
use crate::port::{Data, PortType as T};
use faceflow_nodes::fem::elasticity::{ElasticModel, ElasticSolver, ElasticityParams, Formulation};
use faceflow_nodes::fem::prism_mesh::PrismMesh;
use faceflow_nodes::fem::quality::{describe, ensure_no_inverted_prisms, inverted_prisms, worst_prism};
use faceflow_nodes::fem::scan_prisms::{average_materials, prisms_from_heightfields, ScanPrismParams};
use faceflow_nodes::fem::shell::{bottom_and_top_nodes, cylinder_shell, CylinderShellParams};
use faceflow_nodes::{Cell, HeightField, Landmarks, Prescribed, Table, Transform, TriMesh, VectorField, Volume};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

pub(super) fn register(c: &mut Catalog) {
    c.register(FnNode::new(shell_spec(), run_shell).with_check(check_shell));
    c.register(FnNode::new(prescribe_spec(), run_prescribe).with_check(check_prescribe));
    c.register(FnNode::new(merge_spec(), run_merge));
    c.register(FnNode::new(scan_prisms_spec(), run_scan_prisms));
    c.register(FnNode::new(sample_spec(), run_sample));
    c.register(FnNode::new(solve_spec(), run_solve).with_check(check_solve));
}

fn spec(
    kind: &'static str,
    doc: &'static str,
    inputs: Vec<PortSpec>,
    outputs: Vec<PortSpec>,
    params: Vec<ParamSpec>,
) -> NodeSpec {
    NodeSpec { version: 2, ..NodeSpec::new(kind, "fem", doc, inputs, outputs, params) }
}

fn shell_spec() -> NodeSpec {
    let d = CylinderShellParams::default();
    spec(
        "CylinderShell",
        "Prisms between two coaxial cylinders (axis z), bottom faces on the inner (skull) side: the Lamé verification geometry and a stand-in tissue layer.",
        vec![],
        vec![PortSpec::new("mesh", T::PrismMesh, "the prism mesh")],
        vec![
            ParamSpec::float("r_inner_mm", d.r_inner_mm, 1e-3, 1e4, "mm", "inner radius"),
            ParamSpec::float("r_outer_mm", d.r_outer_mm, 1e-3, 1e4, "mm", "outer radius"),
            ParamSpec::float("height_mm", d.height_mm, 1e-3, 1e4, "mm", "height"),
            ParamSpec::int("n_phi", d.n_phi as i64, 3, 100_000, "", "angular divisions"),
            ParamSpec::int("n_layers", d.n_layers as i64, 1, 1000, "", "radial prism layers"),
            ParamSpec::int("n_z", d.n_z as i64, 1, 10_000, "", "axial divisions"),
            ParamSpec::float("youngs_modulus_pa", d.youngs_modulus_pa, 1e-6, 1e12, "Pa", "Young's modulus"),
            ParamSpec::float("poisson_ratio", d.poisson_ratio, 0.0, 0.5, "", "Poisson's ratio (0.5 = incompressible: use the mixed formulation)"),
        ],
    )
}

fn check_shell(p: &crate::param::Params) -> Vec<(&'static str, String)> {
    match (p.f64("r_inner_mm"), p.f64("r_outer_mm")) {
        (Ok(a), Ok(b)) if b <= a => vec![("r_outer_mm", format!("must exceed r_inner_mm ({a})"))],
        _ => vec![],
    }
}

fn run_shell(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let p = &ctx.params;
    let sp = CylinderShellParams {
        r_inner_mm: p.f64("r_inner_mm")?,
        r_outer_mm: p.f64("r_outer_mm")?,
        height_mm: p.f64("height_mm")?,
        n_phi: p.usize("n_phi")?,
        n_layers: p.usize("n_layers")?,
        n_z: p.usize("n_z")?,
        youngs_modulus_pa: p.f64("youngs_modulus_pa")?,
        poisson_ratio: p.f64("poisson_ratio")?,
    };
    Ok(outputs([("mesh", Data::PrismMesh(checked(cylinder_shell(&sp))?))]))
}

fn prescribe_spec() -> NodeSpec {
    spec(
        "Prescribe",
        "Prescribed displacements on a node set: `select` = bottom (skull side), top (skin side) or all nodes; `mode` = fixed (0), vector (`vector_mm`), radial (`radial_mm` away from the z axis) or transform (u = T·x − x from the `transform` input, the bone move of a surgical plan). `components` picks x, y, z.",
        vec![PortSpec::new("mesh", T::PrismMesh, "the prism mesh"), PortSpec::optional("transform", T::Transform, "rigid bone move (mode transform)")],
        vec![PortSpec::new("prescribed", T::Prescribed, "the prescribed components")],
        vec![
            ParamSpec::choice("select", "bottom", &["bottom", "top", "all"], "which nodes"),
            ParamSpec::choice("mode", "fixed", &["fixed", "vector", "radial", "transform"], "how the displacement is given"),
            ParamSpec::floats("vector_mm", [0.0; 3], -1e4, 1e4, "mm", "displacement for mode vector"),
            ParamSpec::float("radial_mm", 0.0, -1e4, 1e4, "mm", "radial displacement for mode radial"),
            ParamSpec { name: "components", kind: ParamKind::Strs(None), default: Some(PValue::Strs(vec!["x".into(), "y".into(), "z".into()])), unit: "", doc: "components to prescribe: any of \"x\", \"y\", \"z\"" },
            ParamSpec::floats("box_min_mm", [-1e4; 3], -1e4, 1e4, "mm", "only nodes inside this box (lower corner), e.g. an osteotomy region"),
            ParamSpec::floats("box_max_mm", [1e4; 3], -1e4, 1e4, "mm", "upper corner of the region box"),
        ],
    )
}

fn check_prescribe(p: &crate::param::Params) -> Vec<(&'static str, String)> {
    let mut out = vec![];
    if let Ok(c) = p.strs("components") {
        if c.is_empty() || c.iter().any(|s| !matches!(s.as_str(), "x" | "y" | "z")) {
            out.push(("components", format!("{c:?}: give a non-empty list of \"x\", \"y\", \"z\"")));
        }
    }
    out
}

fn run_prescribe(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let mesh: &PrismMesh = ctx.input("mesh")?;
    let p = &ctx.params;
    let (bottom, top) = bottom_and_top_nodes(mesh);
    let (lo, hi) = (p.floats::<3>("box_min_mm")?, p.floats::<3>("box_max_mm")?);
    let inside = |n: &u32| {
        let x = mesh.nodes[*n as usize];
        (0..3).all(|c| x[c] >= lo[c] && x[c] <= hi[c])
    };
    let nodes: Vec<u32> = match p.str("select")? {
        "bottom" => bottom,
        "top" => top,
        _ => (0..mesh.nodes.len() as u32).collect(),
    }
    .into_iter()
    .filter(inside)
    .collect();
    if nodes.is_empty() {
        return Err(NodeError::Other(format!(
            "no {} node lies in the box {lo:?}..{hi:?} mm: check the region against the mesh",
            p.str("select")?
        )));
    }
    let comps: Vec<u8> = p
        .strs("components")?
        .iter()
        .map(|c| match c.as_str() {
            "x" => 0,
            "y" => 1,
            _ => 2,
        })
        .collect();
    let mode = p.str("mode")?;
    let transform = ctx.input_opt::<Transform>("transform")?.map(|t| finite_transform(t, "transform")).transpose()?;
    if mode == "transform" && transform.is_none() {
        return Err(NodeError::Other("mode `transform` needs the `transform` input connected".into()));
    }
    let vector = p.floats::<3>("vector_mm")?;
    let radial = p.f64("radial_mm")?;
    let mut out = Prescribed::default();
    for &n in &nodes {
        let x = mesh.nodes[n as usize];
        let u = match mode {
            "fixed" => [0.0; 3],
            "vector" => vector,
            "radial" => {
                let r = x[0].hypot(x[1]);
                if r == 0.0 {
                    return Err(NodeError::Other(format!("node {n} lies on the z axis: radial direction undefined")));
                }
                [radial * x[0] / r, radial * x[1] / r, 0.0]
            }
            _ => {
                let y = transform.expect("checked above").apply(x);
                [y[0] - x[0], y[1] - x[1], y[2] - x[2]]
            }
        };
        for &c in &comps {
            out.components.push((n, c, u[c as usize]));
        }
    }
    out.components.sort_by_key(|&(n, c, _)| (n, c));
    let mut ids: Vec<u32> = nodes.to_vec();
    ids.sort_unstable();
    ids.dedup();
    let from_plan = transform.and_then(|t| t.label.as_ref()).map(|l| format!(", {l}")).unwrap_or_default();
    out.sources.push((
        format!("node `{}` ({} {}{from_plan})", ctx.node, ctx.params.str("mode")?, ctx.params.str("select")?),
        ids,
    ));
    Ok(outputs([("prescribed", Data::Prescribed(out))]))
}

fn merge_spec() -> NodeSpec {
    spec(
        "MergePrescribed",
        "Combines prescribed-displacement sets; where two prescribe the same component, the later input (b over a, c over b) wins.",
        vec![
            PortSpec::new("a", T::Prescribed, "first set"),
            PortSpec::new("b", T::Prescribed, "second set"),
            PortSpec::optional("c", T::Prescribed, "third set"),
        ],
        vec![PortSpec::new("prescribed", T::Prescribed, "the union")],
        vec![],
    )
}

fn run_merge(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let mut out: Prescribed = ctx.input::<Prescribed>("a")?.clone();
    out.merge(ctx.input("b")?);
    if let Some(c) = ctx.input_opt::<Prescribed>("c")? {
        out.merge(c);
    }
    Ok(outputs([("prescribed", Data::Prescribed(out))]))
}

fn solve_spec() -> NodeSpec {
    NodeSpec {
        weight: 2,
        ..spec(
            "SolveElastic",
            "Linear elasticity on the prism mesh with prescribed displacements (§3.4, §4.3): `mixed` is the u–p formulation (P6 displacement, element pressure) valid up to ν = 0.5; `displacement` the displacement-only form for ν ≤ 0.49. Assembles into faer and factorises (Cholesky or LU); the factorisation is kept in memory keyed by (mesh, prescribed node set, formulation), so a change of prescribed values only re-solves. Outputs nodal displacements, the deformed skin surface and solve statistics.",
            vec![PortSpec::new("mesh", T::PrismMesh, "the prism mesh"), PortSpec::new("prescribed", T::Prescribed, "Dirichlet conditions")],
            vec![
                PortSpec::new("displacement", T::VectorField, "displacement per node (mm)"),
                PortSpec::new("skin", T::TriMesh, "deformed skin-side surface with attribute displacement_mm"),
                PortSpec::new("stats", T::Table, "DOFs, times, residuals, volume change, factorisation reuse"),
            ],
            vec![
                ParamSpec::choice("formulation", "mixed", &["mixed", "displacement"], "u–p mixed or displacement-only"),
                ParamSpec::choice("solver", "direct", &["direct", "pcg"], "sparse direct, or Jacobi PCG (displacement only)"),
                ParamSpec::float("poisson_ratio", -1.0, -1.0, 0.5, "", "ν for every prism, overriding the mesh's (−1 keeps the segmentation's values); 0.5 needs `mixed`"),
                ParamSpec::int("max_inverted_prisms", 0, 0, 1_000_000, "prisms", "how many prisms may invert under the solution before the solve is refused (0: none); the count is always in `stats`"),
            ],
        )
    }
}

fn check_solve(p: &crate::param::Params) -> Vec<(&'static str, String)> {
    let mut out = vec![];
    if let (Ok("mixed"), Ok("pcg")) = (p.str("formulation"), p.str("solver")) {
        out.push(("solver", "PCG needs an SPD system: use formulation \"displacement\" or solver \"direct\"".into()));
    }
    if let (Ok("displacement"), Ok(nu)) = (p.str("formulation"), p.f64("poisson_ratio")) {
        if nu > 0.49 {
            out.push((
                "poisson_ratio",
                format!("ν = {nu} locks the displacement-only form (ν ≤ 0.49); use formulation \"mixed\""),
            ));
        }
    }
    if let Ok(nu) = p.f64("poisson_ratio") {
        if nu < 0.0 && nu != -1.0 {
            out.push(("poisson_ratio", format!("ν = {nu}: give a value in [0, 0.5], or −1 to keep the mesh's")));
        }
    }
    out
}

/// One model slot: filled by the first node that needs it; a second node needing the same model
/// at the same time (SolveElastic and PlanBasis run in parallel) waits on the slot's lock
/// instead of factorising it again.
type ModelSlot = Arc<Mutex<Option<Arc<ElasticModel>>>>;
type ModelCache = Mutex<Vec<([u8; 32], ModelSlot)>>;

/// Factorised models, most recent last; a few are kept so what-if re-solves are instant.
fn model_cache() -> &'static ModelCache {
    static CACHE: OnceLock<ModelCache> = OnceLock::new();
    CACHE.get_or_init(|| Mutex::new(Vec::new()))
}

/// Refuses NaN or infinite prescribed displacements before assembly (the solve would return NaN
/// everywhere), naming the first offending mesh nodes and components.
fn check_prescribed_finite(pres: &Prescribed) -> Result<(), NodeError> {
    let bad: Vec<&(u32, u8, f64)> = pres.components.iter().filter(|c| !c.2.is_finite()).collect();
    if bad.is_empty() {
        return Ok(());
    }
    let shown: Vec<String> = bad
        .iter()
        .take(5)
        .map(|&&(n, c, v)| format!("node {n} {} = {v}", ["x", "y", "z"][usize::from(c.min(2))]))
        .collect();
    Err(NodeError::Other(format!(
        "{} prescribed displacement(s) are not finite ({}{}): check the node that made them (its transform or displacement)",
        bad.len(),
        shown.join(", "),
        if bad.len() > shown.len() { ", …" } else { "" }
    )))
}

/// The solve's element parameters from a node's `formulation` ("mixed" or "displacement") and
/// `solver` ("direct" or "pcg") parameters.
pub(super) fn elastic_params(formulation: &str, solver: &str) -> ElasticityParams {
    ElasticityParams {
        formulation: if formulation == "mixed" {
            Formulation::MixedConstantPressure
        } else {
            Formulation::Displacement
        },
        solver: if solver == "pcg" { ElasticSolver::Pcg } else { ElasticSolver::Direct },
        ..Default::default()
    }
}

/// The mesh with every prism's ν replaced when a node's `poisson_ratio` is ≥ 0.
pub(super) fn mesh_with_poisson(nu: f64, mesh: &PrismMesh) -> Result<std::borrow::Cow<'_, PrismMesh>, NodeError> {
    Ok(if nu >= 0.0 {
        std::borrow::Cow::Owned(PrismMesh { poisson_ratio: vec![nu; mesh.prisms.len()], ..mesh.clone() })
    } else {
        std::borrow::Cow::Borrowed(mesh)
    })
}

/// The factorised model for (mesh, prescribed DOF set, parameters), from the in-memory cache
/// when an earlier SolveElastic or PlanBasis built it; returns it, whether it was reused, and
/// the seconds spent. `sources` (the prescribed sets, if the caller has them) are listed when
/// the set leaves a rigid-body motion free.
pub(super) fn factorised_model(
    ctx: &Ctx<'_>,
    mesh: &PrismMesh,
    dofs: &[(u32, u8)],
    params: &ElasticityParams,
    sources: &[(String, Vec<u32>)],
) -> Result<(Arc<ElasticModel>, bool, f64), NodeError> {
    check_rigid_modes_fixed(mesh, dofs, sources)?;
    let key = {
        let mut h = blake3::Hasher::new();
        h.update(&bincode::serialize(mesh).expect("mesh serialises"));
        h.update(&bincode::serialize(dofs).expect("dofs serialise"));
        h.update(&bincode::serialize(params).expect("params serialise"));
        *h.finalize().as_bytes()
    };
    let t0 = Instant::now();
    let slot = {
        let mut c = model_cache().lock().expect("model cache lock");
        match c.iter().find(|(k, _)| *k == key) {
            Some((_, slot)) => slot.clone(),
            None => {
                let slot = ModelSlot::default();
                c.push((key, slot.clone()));
                if c.len() > 4 {
                    c.remove(0);
                }
                slot
            }
        }
    };
    let mut guard = slot.lock().expect("model slot lock");
    let reused = guard.is_some();
    let model = match &*guard {
        Some(m) => m.clone(),
        None => {
            checked(ensure_no_inverted_prisms(mesh, None))?;
            (ctx.progress)(0.1, "assembling and factorising");
            let m = Arc::new(checked(ElasticModel::new(mesh, dofs, params))?);
            *guard = Some(m.clone());
            m
        }
    };
    drop(guard);
    Ok((model, reused, t0.elapsed().as_secs_f64()))
}

fn run_solve(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let input_mesh: &PrismMesh = ctx.input("mesh")?;
    let mesh = mesh_with_poisson(ctx.params.f64("poisson_ratio")?, input_mesh)?;
    let mesh: &PrismMesh = &mesh;
    let pres: &Prescribed = ctx.input("prescribed")?;
    let params = elastic_params(ctx.params.str("formulation")?, ctx.params.str("solver").unwrap_or("direct"));
    if pres.components.is_empty() {
        return Err(NodeError::Other(
            "no prescribed displacements: the system is singular (rigid-body motion is free); fix some nodes".into(),
        ));
    }
    check_prescribed_finite(pres)?;
    let dofs: Vec<(u32, u8)> = pres.components.iter().map(|&(n, c, _)| (n, c)).collect();
    let values: Vec<f64> = pres.components.iter().map(|c| c.2).collect();
    let (model, reused, factor_s) = factorised_model(ctx, mesh, &dofs, &params, &pres.sources)?;
    (ctx.progress)(0.8, "solving");
    let t1 = Instant::now();
    let sol = checked(model.solve(&values))?;
    let solve_s = t1.elapsed().as_secs_f64();
    let n_inverted = check_not_inverted(mesh, pres, &sol.displacement_mm, ctx.params.usize("max_inverted_prisms")?)?;
    let field = VectorField { positions_mm: mesh.nodes.clone(), vectors_mm: sol.displacement_mm.clone() };
    let skin = deformed_top(mesh, &sol.displacement_mm);
    let mut t = Table::new(&["measure", "value"]);
    let n_p = if params.formulation == Formulation::MixedConstantPressure { mesh.prisms.len() } else { 0 };
    for (k, v) in [
        ("n_dofs", (3 * mesh.nodes.len() + n_p) as f64),
        ("n_prescribed", dofs.len() as f64),
        ("factorisation_reused", f64::from(u8::from(reused))),
        ("assemble_factorise_s", if reused { 0.0 } else { factor_s }),
        ("solve_s", solve_s),
        ("residual_u", sol.residual_u),
        ("residual_p", sol.residual_p),
        ("relative_volume_change", sol.relative_volume_change()),
        ("inverted_prisms", n_inverted as f64),
    ] {
        t.push(vec![Cell::Text(k.into()), Cell::Num(v)]);
    }
    Ok(outputs([("displacement", Data::VectorField(field)), ("skin", Data::TriMesh(skin)), ("stats", Data::Table(t))]))
}

/// Refuses a solution under which prisms invert (a bone move larger than the tissue can follow
/// in a linear model, or a mask that reaches the skin side), naming the prescribed sets behind
/// the inverted prisms' nodes.
fn check_not_inverted(mesh: &PrismMesh, pres: &Prescribed, u: &[[f64; 3]], allowed: usize) -> Result<usize, NodeError> {
    let bad = checked(inverted_prisms(mesh, Some(u)))?;
    if bad.len() <= allowed {
        return Ok(bad.len());
    }
    let mut nodes: Vec<u32> = bad.iter().flat_map(|p| p.nodes).collect();
    nodes.sort_unstable();
    nodes.dedup();
    let blame: Vec<String> =
        pres.sources_of(&nodes).into_iter().map(|(s, k)| format!("{s} prescribes {k} of their nodes")).collect();
    let behind = if blame.is_empty() { "no named prescribed set touches them".to_string() } else { blame.join("; ") };
    let (worst, c) = worst_prism(mesh, &bad).expect("non-empty");
    Err(NodeError::Other(format!(
        "{} ({allowed} allowed by max_inverted_prisms). The worst, prism {worst}, sits at ({:.1}, {:.1}, {:.1}) mm. Prescribed moves behind them: {behind}. Reduce that move in the plan (or split it), or check its mask",
        describe(&bad, 5),
        c[0],
        c[1],
        c[2]
    )))
}

/// The skin-side faces (prism tops on no prism's bottom) moved by the displacement.
pub(super) fn deformed_top(mesh: &PrismMesh, u: &[[f64; 3]]) -> TriMesh {
    let (_, top) = bottom_and_top_nodes(mesh);
    let mut index = vec![u32::MAX; mesh.nodes.len()];
    for (k, &n) in top.iter().enumerate() {
        index[n as usize] = k as u32;
    }
    let positions = top.iter().map(|&n| {
        let (x, d) = (mesh.nodes[n as usize], u[n as usize]);
        [x[0] + d[0], x[1] + d[1], x[2] + d[2]]
    });
    let triangles = mesh
        .prisms
        .iter()
        .filter(|p| p[3..].iter().all(|&n| index[n as usize] != u32::MAX))
        .map(|p| [index[p[3] as usize], index[p[4] as usize], index[p[5] as usize]])
        .collect();
    let mut m = TriMesh::new(positions.collect(), triangles);
    let mag = top.iter().map(|&n| {
        let d = u[n as usize];
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
    });
    m.attributes.insert("displacement_mm".into(), mag.collect());
    m
}

fn scan_prisms_spec() -> NodeSpec {
    let d = ScanPrismParams::default();
    let mut s = spec(
        "PrismsFromScan",
        "The trivariate model's mesh (§5.3.4.2): the face and skull height fields of one RangeScan share their (φ, z) grid, so each grid cell gives two skin triangles above two skull triangles; the tissue between is split into `n_layers` prism layers. With E and ν volumes from Segment, each prism gets the mean E and ν of the soft voxels whose centres lie inside it (3D scan conversion, §9.3; rigid voxels skipped; a prism smaller than a voxel falls back to 7 sample points).",
        vec![
            PortSpec::new("face", T::HeightField, "skin radius r(φ, z)"),
            PortSpec::new("skull", T::HeightField, "skull radius on the same grid"),
            PortSpec::optional("youngs_modulus", T::Volume, "E per voxel (Pa), from Segment"),
            PortSpec::optional("poisson_ratio", T::Volume, "ν per voxel, from Segment"),
        ],
        vec![PortSpec::new("mesh", T::PrismMesh, "the prism mesh"), PortSpec::new("summary", T::Table, "prism count, prisms with measured material")],
        vec![
            ParamSpec::int("n_layers", d.n_layers as i64, 1, 16, "", "uniform prism layers between skull and skin"),
            ParamSpec::float("min_thickness_mm", d.min_thickness_mm, 0.0, 100.0, "mm", "leave out cells with thinner tissue"),
            ParamSpec::float("youngs_modulus_pa", d.youngs_modulus_pa, 1e-6, 1e12, "Pa", "E where no material volume or soft sample is available"),
            ParamSpec::float("poisson_ratio", d.poisson_ratio, 0.0, 0.5, "", "ν likewise"),
            ParamSpec::bool("mirror_diagonals", d.mirror_diagonals, "split cells left and right of the middle φ column along mirrored diagonals, so a symmetric head gives a mirror-symmetric mesh (needs an odd n_angles)"),
        ],
    );
    // 3: materials by voxel scan conversion instead of 7 sample points.
    s.version = 3;
    s
}

fn run_scan_prisms(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let p = &ctx.params;
    let sp = ScanPrismParams {
        n_layers: p.usize("n_layers")?,
        min_thickness_mm: p.f64("min_thickness_mm")?,
        youngs_modulus_pa: p.f64("youngs_modulus_pa")?,
        poisson_ratio: p.f64("poisson_ratio")?,
        mirror_diagonals: p.bool("mirror_diagonals")?,
    };
    let mut mesh =
        checked(prisms_from_heightfields(ctx.input::<HeightField>("face")?, ctx.input::<HeightField>("skull")?, &sp))?;
    let measured = match (ctx.input_opt::<Volume>("youngs_modulus")?, ctx.input_opt::<Volume>("poisson_ratio")?) {
        (Some(e), Some(nu)) => checked(average_materials(&mut mesh, e, nu))?,
        (None, None) => 0,
        _ => return Err(NodeError::Other("connect both `youngs_modulus` and `poisson_ratio`, or neither".into())),
    };
    let mut t = Table::new(&["measure", "value"]);
    t.push(vec![Cell::Text("prisms".into()), Cell::Num(mesh.prisms.len() as f64)]);
    t.push(vec![Cell::Text("nodes".into()), Cell::Num(mesh.nodes.len() as f64)]);
    t.push(vec![Cell::Text("prisms_with_measured_material".into()), Cell::Num(measured as f64)]);
    Ok(outputs([("mesh", Data::PrismMesh(mesh)), ("summary", Data::Table(t))]))
}

fn sample_spec() -> NodeSpec {
    spec(
        "SampleField",
        "Reads a displacement field at landmarks (nearest field point): the soft-tissue response at pogonion, subnasale, …, and its ratio to a reference bone move.",
        vec![PortSpec::new("field", T::VectorField, "e.g. SolveElastic.displacement"), PortSpec::new("landmarks", T::Landmarks, "where to read it")],
        vec![PortSpec::new("table", T::Table, "per landmark: displacement, magnitude, ratio, distance to the sampled point")],
        vec![
            ParamSpec { name: "names", kind: ParamKind::Strs(None), default: Some(PValue::Strs(vec![])), unit: "", doc: "landmarks to read (empty = all)" },
            ParamSpec::float("reference_mm", 0.0, 0.0, 1e4, "mm", "bone move the ratio column divides by (0 = no ratio)"),
        ],
    )
}

fn run_sample(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let f: &VectorField = ctx.input("field")?;
    let l: &Landmarks = ctx.input("landmarks")?;
    let names = ctx.params.strs("names")?;
    let reference = ctx.params.f64("reference_mm")?;
    if f.positions_mm.is_empty() {
        return Err(NodeError::Other("the field has no points".into()));
    }
    let mut t = Table::new(&["landmark", "ux_mm", "uy_mm", "uz_mm", "magnitude_mm", "ratio", "distance_mm"]);
    let wanted: Vec<&str> = if names.is_empty() { l.names() } else { names.iter().map(String::as_str).collect() };
    for name in wanted {
        let p = l.get(name).ok_or_else(|| {
            NodeError::Other(format!("landmark `{name}` is not in the input (it has: {})", l.names().join(", ")))
        })?;
        let (i, d2) = f
            .positions_mm
            .iter()
            .enumerate()
            .map(|(i, q)| (i, (0..3).map(|c| (q[c] - p[c]).powi(2)).sum::<f64>()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("non-empty");
        let u = f.vectors_mm[i];
        let m = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        let ratio = if reference > 0.0 { m / reference } else { f64::NAN };
        t.push(vec![
            Cell::Text(name.into()),
            Cell::Num(u[0]),
            Cell::Num(u[1]),
            Cell::Num(u[2]),
            Cell::Num(m),
            Cell::Num(ratio),
            Cell::Num(d2.sqrt()),
        ]);
    }
    Ok(outputs([("table", Data::Table(t))]))
}

/// Refuses prescribed sets that leave a rigid-body motion free: the LU of the mixed system does
/// not always notice the singularity and would return a displacement plus an arbitrary rigid motion.
///
/// Row (node n, component c) of C holds the c-component, at node n, of the six rigid modes
/// (three translations, three rotations about the mesh centroid); all six are fixed iff rank C = 6.
fn check_rigid_modes_fixed(
    mesh: &PrismMesh,
    dofs: &[(u32, u8)],
    sources: &[(String, Vec<u32>)],
) -> Result<(), NodeError> {
    use faceflow_nodes::external::nalgebra::{Matrix6, SymmetricEigen};
    let n = mesh.nodes.len().max(1) as f64;
    let centroid = mesh.nodes.iter().fold([0.0; 3], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n, a[2] + p[2] / n]);
    let scale =
        mesh.nodes.iter().map(|p| (0..3).map(|k| (p[k] - centroid[k]).abs()).fold(0.0, f64::max)).fold(1e-9, f64::max);
    let mut ctc = Matrix6::<f64>::zeros();
    for &(node, c) in dofs {
        let x = mesh.nodes[node as usize];
        let r = [(x[0] - centroid[0]) / scale, (x[1] - centroid[1]) / scale, (x[2] - centroid[2]) / scale];
        // Rotation about axis a moves x by e_a × r.
        let rot = [[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]];
        let mut row = [0.0; 6];
        row[c as usize] = 1.0;
        for (a, v) in rot.iter().enumerate() {
            row[3 + a] = v[c as usize];
        }
        for i in 0..6 {
            for j in 0..6 {
                ctc[(i, j)] += row[i] * row[j];
            }
        }
    }
    let eig = SymmetricEigen::new(ctc);
    let max = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
    let (k, min) =
        eig.eigenvalues.iter().copied().enumerate().fold((0, f64::MAX), |b, (i, v)| if v < b.1 { (i, v) } else { b });
    if min.is_nan() || min <= 1e-10 * max.max(1e-300) {
        let mode = eig.eigenvectors.column(k);
        let names = [
            "x translation",
            "y translation",
            "z translation",
            "rotation about x",
            "rotation about y",
            "rotation about z",
        ];
        let (dominant, _) =
            mode.iter().enumerate().fold((0, 0.0), |b, (i, v)| if v.abs() > b.1 { (i, v.abs()) } else { b });
        // The prescribed sets given (graph nodes and the plan rows behind them), so the user sees
        // which mask holds too little.
        let sets = if sources.is_empty() {
            String::new()
        } else {
            let sets: Vec<String> = sources.iter().map(|(s, n)| format!("{s} holds {} nodes", n.len())).collect();
            format!(". The prescribed sets: {}", sets.join("; "))
        };
        return Err(NodeError::Other(format!(
            "the prescribed displacements leave a rigid-body motion free (mostly {}): the system is under-constrained; fix more nodes or components (e.g. a rigid region){sets}",
            names[dominant]
        )));
    }
    Ok(())
}
