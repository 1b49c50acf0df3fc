//! The trivariate model's mesh from the decimated face (thesis §5.3.4.2): the face vertices
//! projected radially onto the CT's bone, and prism layers between the two surfaces, uniform or
//! adaptive to the tissue thickness.

use super::helpers::checked;
use super::Catalog;
use crate::node::{outputs, Ctx, Kind, NodeError, Outputs, PortSpec};
use crate::port::{Data, PortType as T};
use faceflow_nodes::fem::c1_surface::{subsample_c1, C1SubsampleParams};
use faceflow_nodes::fem::layered_prisms::{layered_prisms_from_meshes, LayeredPrismParams};
use faceflow_nodes::fem::scan_prisms::{scan_convert_materials, MaterialStats};
use faceflow_nodes::surgery::project::{project_to_skull, ProjectParams};
use faceflow_nodes::{Cell, HeightField, Table, TriMesh, Volume};

pub(super) fn register(c: &mut Catalog) {
    c.register(Kind::new(
        "ProjectToSkull",
        "fem",
        "Radial projection of the (decimated) face onto the skull (§5.3.4): from each face vertex the ray toward the cylinder axis is walked through the CT in steps of `step_voxels` with trilinear sampling, and the first crossing of `bone_threshold_hu` is refined by bisection. Where no bone is met before `min_radius_mm` (orbits, nasal cavity, under the mandible) the vertex is flagged `no_bone` and, with `fallback` = `interpolate` (default), gets the harmonic interpolant of the bone-hit skull radii around it over the mesh (mean-value weights, one sparse LU solve; a smooth skull surface across the hole instead of a cliff down to `min_radius_mm`, whose sliver prisms fold), kept within [`min_radius_mm`, skin − `min_thickness_mm`]; `min_radius` puts it at `min_radius_mm`. Bone nearer the skin than `min_thickness_mm` is pushed inward to that depth. The skull mesh has the face's triangles (topologically identical), chart and the attributes tissue_thickness_mm and no_bone.",
        vec![
            PortSpec::new("mesh", T::TriMesh, "the face mesh (e.g. Decimate.mesh)"),
            PortSpec::new("volume", T::Volume, "the CT (HU)"),
            PortSpec::new("grid", T::HeightField, "a height field of the same scan, for the cylinder axis (RangeScan.face)"),
        ],
        vec![
            PortSpec::new("skull", T::TriMesh, "the skull surface under the face, same triangles"),
            PortSpec::new("stats", T::Table, "vertices, no-bone, thickened, filled and fill-clamped counts, thickness range"),
        ],
        run_project,
    ));
    // 2: materials by voxel scan conversion instead of 7 sample points.
    c.register(
        Kind::new(
            "PrismsFromMeshes",
            "fem",
            "The trivariate model's prisms (§5.3.4.2) between a face mesh and its projected skull (ProjectToSkull): each vertical edge skull → skin is split into `n_layers` equal parts (`uniform`), or adaptively into about thickness / `h_target_mm` parts within [thickness / `h_max_mm`, thickness / `h_min_mm`] (`adaptive`, after Motsch), with neighbouring counts raised until they differ by at most one. Where a column's edges have different counts the transition is made crack-free by collapsed prisms (pyramids and tetrahedra, one layer per column, chosen from the column's layer count only), so neighbouring columns share every side face exactly. With E and ν volumes from Segment each prism gets the mean E and ν of the soft voxels whose centres lie inside it (3D scan conversion, §9.3; rigid voxels skipped; a prism smaller than a voxel falls back to 7 sample points).",
            vec![
                PortSpec::new("face", T::TriMesh, "skin surface (top)"),
                PortSpec::new("skull", T::TriMesh, "skull surface (bottom), same triangles"),
                PortSpec::optional("youngs_modulus", T::Volume, "E per voxel (Pa), from Segment"),
                PortSpec::optional("poisson_ratio", T::Volume, "ν per voxel, from Segment"),
            ],
            vec![
                PortSpec::new("mesh", T::PrismMesh, "the prism mesh"),
                PortSpec::new("stats", T::Table, "prisms, nodes, layer counts, transitions, material samples"),
            ],
            run_layers,
        )
        .version(2),
    );
    c.register(Kind::new(
        "SubsampleC1",
        "fem",
        "The predicted face as the C¹ skin surface (§4.4, §16, ch. 6), subsampled to a dense mesh: each triangle of the face mesh carries the reduced-cubic interpolant N9* of the position over the (φ, z) chart, with the nodal derivatives from NodalDerivatives (carried through Decimate); the displacement of the face vertices (from the solve's field, matched by position) enters with chart derivatives from a quadratic one-ring fit. Each triangle becomes `level`² sub-triangles; the output carries chart, texture coordinates (the chart normalised to [0, 1]²), normals and displacement_mm.",
        vec![
            PortSpec::new("mesh", T::TriMesh, "the face mesh with chart and nodal derivatives (the FE mesh's skin)"),
            PortSpec::optional("field", T::VectorField, "displacement per prism node (SolveElastic.displacement)"),
        ],
        vec![PortSpec::new("mesh", T::TriMesh, "the dense C¹ surface")],
        run_c1,
    ));
}

fn run_project(ctx: &Ctx<'_>, pp: &ProjectParams) -> Result<Outputs, NodeError> {
    let face: &TriMesh = ctx.input("mesh")?;
    let ct: &Volume = ctx.input("volume")?;
    let grid: &HeightField = ctx.input("grid")?;
    let out = checked(project_to_skull(face, ct, grid.axis_xy_mm, pp))?;
    let thick = out.mesh.attributes.get("tissue_thickness_mm").cloned().unwrap_or_default();
    let (lo, hi) = thick.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| (a.min(t), b.max(t)));
    let mut t = Table::new(&["measure", "value"]);
    for (k, v) in [
        ("vertices", out.mesh.n_vertices() as f64),
        ("no_bone", out.n_no_bone as f64),
        ("thickened", out.n_thickened as f64),
        ("filled", out.n_filled as f64),
        ("fill_clamped", out.n_fill_clamped as f64),
        ("lifted", out.n_lifted as f64),
        ("min_thickness_mm", lo),
        ("max_thickness_mm", hi),
    ] {
        t.push(vec![Cell::Text(k.into()), Cell::Num(v)]);
    }
    Ok(outputs([("skull", Data::TriMesh(out.mesh)), ("stats", Data::Table(t))]))
}

fn run_layers(ctx: &Ctx<'_>, lp: &LayeredPrismParams) -> Result<Outputs, NodeError> {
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

fn run_c1(ctx: &Ctx<'_>, p: &C1SubsampleParams) -> Result<Outputs, NodeError> {
    let face: &TriMesh = ctx.input("mesh")?;
    let u = match ctx.input_opt::<faceflow_nodes::VectorField>("field")? {
        Some(f) => Some(field_at_vertices(face, f)?),
        None => None,
    };
    let dense = checked(subsample_c1(face, u.as_deref(), p))?;
    Ok(outputs([("mesh", Data::TriMesh(dense))]))
}
