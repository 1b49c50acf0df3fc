//! The trivariate model's mesh from the decimated face (thesis §5.3.4.2): the face vertices
//! projected radially onto the CT's bone, and prism layers between the two surfaces, uniform or
//! adaptive to the tissue thickness.

use super::helpers::checked;
use crate::node::{outputs, Ctx, NodeError, Outputs};
use crate::port::Data;
use faceflow_nodes::fem::c1_surface::{C1Plan, C1SubsampleParams};
use faceflow_nodes::fem::layered_prisms::{layered_prisms_from_meshes, LayeredPrismParams};
use faceflow_nodes::fem::scan_prisms::{scan_convert_materials, MaterialStats};
use faceflow_nodes::surgery::project::{project_to_skull, ProjectParams};
use faceflow_nodes::surgery::trim_unbacked_edge;
use faceflow_nodes::{Cell, HeightField, Table, TriMesh, Volume};

pub(super) fn run_project(ctx: &Ctx<'_>, pp: &ProjectParams) -> Result<Outputs, NodeError> {
    let face: &TriMesh = ctx.input("mesh")?;
    let ct: &Volume = ctx.input("volume")?;
    let grid: &HeightField = ctx.input("grid")?;
    let out = checked(project_to_skull(face, ct, grid.axis_xy_mm, pp))?;
    let mut t = Table::new(&["measure", "value"]);
    for (k, v) in out.summary() {
        t.push(vec![Cell::Text(k.into()), Cell::Num(v)]);
    }
    let (face, skull, trimmed) = if pp.trim_unbacked_edge_mm > 0.0 {
        let d = checked(trim_unbacked_edge(face, &out.mesh, pp.trim_unbacked_edge_mm))?;
        (d.face, d.skull, d.n_removed_triangles)
    } else {
        (face.clone(), out.mesh, 0)
    };
    t.push(vec![Cell::Text("trimmed_edge_triangles".into()), Cell::Num(trimmed as f64)]);
    Ok(outputs([("skull", Data::TriMesh(skull)), ("face", Data::TriMesh(face)), ("stats", Data::Table(t))]))
}

pub(super) fn run_layers(ctx: &Ctx<'_>, lp: &LayeredPrismParams) -> Result<Outputs, NodeError> {
    let face: &TriMesh = ctx.input("face")?;
    let skull: &TriMesh = ctx.input("skull")?;
    let mut built = checked(layered_prisms_from_meshes(face, skull, lp))?;
    let samples = match (ctx.input_opt::<Volume>("youngs_modulus")?, ctx.input_opt::<Volume>("poisson_ratio")?) {
        (Some(e), Some(nu)) => checked(scan_convert_materials(&mut built.mesh, e, nu))?,
        (None, None) => MaterialStats::default(),
        _ => return Err(NodeError::Other("connect both youngs_modulus and poisson_ratio, or neither".into())),
    };
    let (lo, hi) = built.layers.iter().fold((u32::MAX, 0), |(a, b), &n| (a.min(n), b.max(n)));
    let mut t = Table::new(&["measure", "value"]);
    for (k, v) in [
        ("prisms", built.mesh.prisms.len() as f64),
        ("nodes", built.mesh.nodes.len() as f64),
        ("min_layers", lo as f64),
        ("max_layers", hi as f64),
        ("smoothing_passes", built.smoothing_passes as f64),
        ("raised_vertices", built.n_raised as f64),
        ("pyramids", built.n_pyramids as f64),
        ("tetrahedra", built.n_tetrahedra as f64),
        ("prisms_material_by_voxels", samples.prisms_by_voxels as f64),
        ("prisms_material_by_samples", samples.prisms_by_samples as f64),
        ("mean_voxels_per_prism", samples.mean_voxels_per_prism),
    ] {
        t.push(vec![Cell::Text(k.into()), Cell::Num(v)]);
    }
    Ok(outputs([("mesh", Data::PrismMesh(built.mesh)), ("stats", Data::Table(t))]))
}

/// The field's vector at each face vertex, matched by exact position (the FE mesh's skin nodes
/// are the face vertices).
fn field_at_vertices(face: &TriMesh, field: &faceflow_nodes::VectorField) -> Result<Vec<[f64; 3]>, NodeError> {
    let key = |p: &[f64; 3]| [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()];
    let index: std::collections::HashMap<[u64; 3], usize> =
        field.positions_mm.iter().enumerate().map(|(i, p)| (key(p), i)).collect();
    face.positions
        .iter()
        .enumerate()
        .map(|(v, p)| {
            index.get(&key(p)).map(|&i| field.vectors_mm[i]).ok_or_else(|| {
                NodeError::Other(format!(
                    "face vertex {v} at {p:?} mm is not a node of the field: connect the face mesh the prism mesh was built from"
                ))
            })
        })
        .collect()
}

pub(super) fn run_c1(ctx: &Ctx<'_>, p: &C1SubsampleParams) -> Result<Outputs, NodeError> {
    let face: &TriMesh = ctx.input("mesh")?;
    let u = match ctx.input_opt::<faceflow_nodes::VectorField>("field")? {
        Some(f) => Some(field_at_vertices(face, f)?),
        None => None,
    };
    // The displacement-independent plan stays in the engine's memo: a what-if re-run with a
    // new displacement on the same face costs only the weighted sums.
    let key = {
        let mut h = blake3::Hasher::new();
        h.update(b"SubsampleC1 plan");
        h.update(&bincode::serialize(face).expect("mesh serialises"));
        h.update(&bincode::serialize(p).expect("params serialise"));
        *h.finalize().as_bytes()
    };
    let (plan, _) = ctx.memo.get_or_try_insert::<C1Plan, NodeError>(key, || checked(C1Plan::new(face, p)))?;
    let dense = checked(plan.evaluate(face, u.as_deref()))?;
    Ok(outputs([("mesh", Data::TriMesh(dense))]))
}
