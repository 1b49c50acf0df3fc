//! A model on a laser scan without CT (thesis §5.3.3, the template skull): orienting the
//! scan's winding outward from the cylinder axis (scanners write either way; the prism builder
//! needs the skin counter-clockwise seen from outside), and holding the skull-side nodes inside
//! a skull mask by their nearest (φ, z) grid sample, since a scan's vertices lie on no ray of
//! the template's range-scan grid.

use super::helpers::checked;
use super::Catalog;
use crate::node::{outputs, Ctx, Kind, NodeError, Outputs, PortSpec};
use crate::port::{Data, PortType as T, Scalar};
use faceflow_nodes::expression::scan_masks::{nodes_in_mask_nearest, HoldMaskedParams, NodeSide};
use faceflow_nodes::fem::prism_mesh::PrismMesh;
use faceflow_nodes::fem::shell::bottom_and_top_nodes;
use faceflow_nodes::mesh_ops::OrientOutwardParams;
use faceflow_nodes::surgery::mask_of_heightfield;
use faceflow_nodes::{mesh_ops, HeightField, Prescribed, TriMesh};

pub(super) fn register(c: &mut Catalog) {
    c.register(Kind::new(
        "OrientOutward",
        "mesh",
        "Reverses every triangle (and negates the normals) of a face mesh wound toward its vertical cylinder axis, judged by the area-weighted mean of n̂ · r̂ (normal against the horizontal direction from the axis): +1 for a cylinder wound outward, −1 inward. The axis comes from `grid` (e.g. a RangeScan height field) or `axis_xy_mm`. The decision is global, so a consistently wound scan stays consistent. E.g. a laser scan read from OBJ before ProjectToSkull and PrismsFromMeshes.",
        vec![
            PortSpec::new("mesh", T::TriMesh, "the face mesh (mm)"),
            PortSpec::optional("grid", T::HeightField, "height field whose cylinder axis to use (else `axis_xy_mm`)"),
        ],
        vec![
            PortSpec::new("mesh", T::TriMesh, "the mesh wound outward"),
            PortSpec::new("score", T::Scalar, "n̂ · r̂ of the input (area-weighted mean; < 0: it was flipped)"),
        ],
        run_orient,
    ));
    c.register(
        Kind::new(
            "HoldMasked",
            "fem",
            "Holds (u = 0) the skull-side (or skin-side) nodes of a prism mesh whose nearest (φ, z) sample of `skull`'s grid lies in `mask` (e.g. LandmarkMasks.rigid): PrescribeMasked for meshes not built on that grid, such as a laser scan projected onto a template CT (ProjectToSkull), whose vertices lie on no grid ray. Nodes off the grid are not held; `free_within_radius_mm` frees no-bone fallback points, and `z_min_mm`/`z_max_mm` limit the held nodes to a height slab.",
            vec![
                PortSpec::new("mesh", T::PrismMesh, "the prism mesh"),
                PortSpec::new("skull", T::HeightField, "the height field whose grid and axis the mask uses (RangeScan.skull)"),
                PortSpec::new("mask", T::HeightField, "mask on that grid (r > 0.5 inside), e.g. from LandmarkMasks"),
            ],
            vec![PortSpec::new("prescribed", T::Prescribed, "u = 0 on all three components of each held node")],
            run_hold,
        )
        .version(2),
    );
}

fn run_orient(ctx: &Ctx<'_>, p: &OrientOutwardParams) -> Result<Outputs, NodeError> {
    let mesh: &TriMesh = ctx.input("mesh")?;
    let axis = match ctx.input_opt::<HeightField>("grid")? {
        Some(g) => g.axis_xy_mm,
        None => p.axis_xy_mm,
    };
    let score = checked(mesh_ops::outward_score(mesh, axis))?;
    let (out, _) = checked(mesh_ops::orient_outward(mesh, axis))?;
    Ok(outputs([("mesh", Data::TriMesh(out)), ("score", Data::Scalar(Scalar { value: score, unit: String::new() }))]))
}

fn run_hold(ctx: &Ctx<'_>, p: &HoldMaskedParams) -> Result<Outputs, NodeError> {
    let mesh: &PrismMesh = ctx.input("mesh")?;
    let grid: &HeightField = ctx.input("skull")?;
    let mask = checked(mask_of_heightfield(ctx.input("mask")?, grid))?;
    let select = p.select.name();
    let (bottom, top) = bottom_and_top_nodes(mesh);
    let ids = if p.select == NodeSide::Top { top } else { bottom };
    let mut nodes = checked(nodes_in_mask_nearest(&mesh.nodes, &ids, grid, &mask))?;
    let (free_r, z_min, z_max) = (p.free_within_radius_mm, p.z_min_mm, p.z_max_mm);
    let [ax, ay] = grid.axis_xy_mm;
    nodes.retain(|&n| {
        let x = mesh.nodes[n as usize];
        (x[0] - ax).hypot(x[1] - ay) > free_r && x[2] >= z_min && x[2] <= z_max
    });
    if nodes.is_empty() {
        return Err(NodeError::Other(format!(
            "no {select} node of the mesh has its nearest grid sample in the mask ({} of {} samples set): check that mask, grid and mesh share one frame",
            mask.iter().filter(|&&b| b).count(),
            mask.len()
        )));
    }
    nodes.sort_unstable();
    nodes.dedup();
    let out = Prescribed {
        components: nodes.iter().flat_map(|&n| (0..3u8).map(move |c| (n, c, 0.0))).collect(),
        sources: vec![(p.label(), nodes)],
    };
    Ok(outputs([("prescribed", Data::Prescribed(out))]))
}
