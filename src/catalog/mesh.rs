//! Mesh nodes: file input and output, decimation (thesis §5.3.1), surface distances.

use super::helpers::{checked, create_parent_dir};
use crate::node::{outputs, Ctx, NodeError, Outputs};
use crate::port::{Data, Scalar};
use faceflow_nodes::decimate::{self, DecimateNodeParams};
use faceflow_nodes::decl::NoParams;
use faceflow_nodes::derivatives as d;
use faceflow_nodes::fem::prism_mesh::PrismMesh;
use faceflow_nodes::mesh_io::{self, ReadMeshParams, WriteMeshParams, WriteModelParams};
use faceflow_nodes::mesh_ops::{self, CropMeshParams};
use faceflow_nodes::{Cell, Table, TriMesh};
use faceflow_nodes::{Prescribed, VectorField};

pub(super) fn run_crop(ctx: &Ctx<'_>, p: &CropMeshParams) -> Result<Outputs, NodeError> {
    let mesh: &TriMesh = ctx.input("mesh")?;
    let ((lo, hi), absent) = checked(p.slab(ctx.input_opt::<faceflow_nodes::Landmarks>("landmarks")?))?;
    for name in absent {
        let w = format!(
            "note: landmark `{name}` lies outside the scanned field: that side of the domain is the scan's edge"
        );
        (ctx.progress)(0.0, &w);
    }
    let out = checked(mesh_ops::crop_z(mesh, lo, hi))?;
    Ok(outputs([("mesh", Data::TriMesh(out))]))
}

pub(super) fn run_read(_: &Ctx<'_>, p: &ReadMeshParams) -> Result<Outputs, NodeError> {
    let m = checked(p.read())?;
    Ok(outputs([("mesh", Data::TriMesh(m))]))
}

pub(super) fn run_write(ctx: &Ctx<'_>, p: &WriteMeshParams) -> Result<Outputs, NodeError> {
    let m: &TriMesh = ctx.input("mesh")?;
    create_parent_dir(&p.path)?;
    checked(mesh_io::write_mesh_with(&p.path, m, p.chart_data))?;
    Ok(outputs([("triangles", Data::Scalar(Scalar { value: m.n_triangles() as f64, unit: "triangles".into() }))]))
}

pub(super) fn run_write_model(ctx: &Ctx<'_>, p: &WriteModelParams) -> Result<Outputs, NodeError> {
    let mesh: &PrismMesh = ctx.input("mesh")?;
    let prescribed = ctx.input_opt::<Prescribed>("prescribed")?;
    let (components, sources) = prescribed.map_or((&[][..], &[][..]), |p| (&p.components[..], &p.sources[..]));
    let displacement = ctx.input_opt::<VectorField>("displacement")?;
    create_parent_dir(&p.path)?;
    let counts = checked(mesh_io::write_vtu_as(
        &p.path,
        mesh,
        components,
        sources,
        displacement.map(|d| &d.vectors_mm[..]),
        p.encoding,
    ))?;
    if counts.pyramids + counts.tetrahedra > 0 {
        (ctx.progress)(
            1.0,
            &format!(
                "note: {} collapsed prisms written as {} pyramids and {} tetrahedra",
                counts.pyramids + counts.tetrahedra,
                counts.pyramids,
                counts.tetrahedra
            ),
        );
    }
    let cells = counts.wedges + counts.pyramids + counts.tetrahedra;
    Ok(outputs([("cells", Data::Scalar(Scalar { value: cells as f64, unit: "cells".into() }))]))
}

pub(super) fn run_decimate(ctx: &Ctx<'_>, p: &DecimateNodeParams) -> Result<Outputs, NodeError> {
    let dp = p.decimate();
    let input: &TriMesh = ctx.input("mesh")?;
    let out = checked(decimate::decimate(input, &dp))?;
    if out.n_split_vertices > 0 {
        let w = format!(
            "warning: the input mesh had non-manifold vertices (pieces touching at one point); split into {} extra vertices before decimating",
            out.n_split_vertices
        );
        (ctx.progress)(0.0, &w);
    }
    let hausdorff = checked(mesh_ops::hausdorff_distance(input, &out.mesh))?;
    let rms = checked(mesh_ops::mesh_distance(input, &out.mesh))?.rms_mm;
    let mut q = Table::new(&["measure", "value"]);
    q.push(vec![Cell::Text("hausdorff_mm".into()), Cell::Num(hausdorff)]);
    q.push(vec![Cell::Text("rms_mm".into()), Cell::Num(rms)]);
    q.push(vec![Cell::Text("split_nonmanifold_vertices".into()), Cell::Num(out.n_split_vertices as f64)]);
    for (i, c) in mesh_ops::min_angle_histogram(&out.mesh, 12).iter().enumerate() {
        q.push(vec![Cell::Text(format!("min_angle_{}_{}_deg", i * 5, i * 5 + 5)), Cell::Num(*c as f64)]);
    }
    let stats = out.stats_table();
    Ok(outputs([("mesh", Data::TriMesh(out.mesh)), ("iterations", Data::Table(stats)), ("quality", Data::Table(q))]))
}

pub(super) fn run_distance(ctx: &Ctx<'_>, _: &NoParams) -> Result<Outputs, NodeError> {
    let a: &TriMesh = ctx.input("a")?;
    let b: &TriMesh = ctx.input("b")?;
    let d = checked(mesh_ops::mesh_distance(a, b))?;
    let mut t = Table::new(&["measure", "value_mm"]);
    for (k, v) in [("max", d.max_mm), ("mean", d.mean_mm), ("rms", d.rms_mm)] {
        t.push(vec![Cell::Text(k.into()), Cell::Num(v)]);
    }
    let mut m = a.clone();
    m.attributes.insert("distance_mm".into(), d.distances_mm.clone());
    Ok(outputs([("stats", Data::Table(t)), ("mesh", Data::TriMesh(m))]))
}

pub(super) fn run_derivatives(ctx: &Ctx<'_>, p: &d::GridDerivativeParams) -> Result<Outputs, NodeError> {
    let mesh: &TriMesh = ctx.input("mesh")?;
    let derivs = match ctx.input_opt::<faceflow_nodes::HeightField>("height_field")? {
        Some(hf) => {
            let g = checked(d::heightfield_derivatives(hf, p))?;
            checked(d::mesh_derivatives_from_heightfield(mesh, hf, &g))?
        }
        None => checked(d::one_ring_derivatives(mesh, &d::OneRingParams::default()))?,
    };
    let mut out = mesh.clone();
    checked(derivs.attach_to(&mut out))?;
    Ok(outputs([("mesh", Data::TriMesh(out))]))
}
