//! Mesh nodes: file input and output, decimation (thesis §5.3.1), surface distances.

use super::helpers::{checked, create_parent_dir};
use super::Catalog;
use crate::node::{outputs, Ctx, Kind, NodeError, Outputs, PortSpec};
use crate::port::{Data, PortType as T, Scalar};
use faceflow_nodes::decimate::{self, DecimateNodeParams};
use faceflow_nodes::decl::NoParams;
use faceflow_nodes::derivatives as d;
use faceflow_nodes::mesh_io::{self, ReadMeshParams, WriteMeshParams};
use faceflow_nodes::mesh_ops::{self, CropMeshParams};
use faceflow_nodes::{Cell, Table, TriMesh};

pub(super) fn register(c: &mut Catalog) {
    c.register(Kind::new(
        "ReadMesh",
        "mesh",
        "Reads a triangle mesh from PLY (ASCII or binary), OBJ (with texture coordinates) or STL (ASCII or binary, welded). Optionally converts a mesh whose y axis points up and face looks along +z (as scanners write) into LPS.",
        vec![],
        vec![PortSpec::new("mesh", T::TriMesh, "the mesh (mm)")],
        run_read,
    ));
    c.register(Kind::new(
        "WriteMesh",
        "mesh",
        "Writes a mesh as PLY (binary, with normals, colours, uv, chart and attributes), OBJ or STL; the extension picks the format.",
        vec![PortSpec::new("mesh", T::TriMesh, "the mesh")],
        vec![PortSpec::new("triangles", T::Scalar, "triangles written")],
        run_write,
    ));
    c.register(Kind::new(
        "Decimate",
        "mesh",
        "The thesis's modified Schroeder decimation (§5.3.1): vertices whose normal deviates less than `max_angle_rad` from every surrounding triangle normal (and boundary vertices on straight boundaries) are marked, no two neighbours per pass, removed, and each hole is re-triangulated by constrained Delaunay (spade) in the (φ, z) chart; repeated until nothing goes. Needs a mesh with a chart (from RangeScan). Outputs the per-iteration table (Table 5.1).",
        vec![PortSpec::new("mesh", T::TriMesh, "mesh with a (φ, z) chart")],
        vec![
            PortSpec::new("mesh", T::TriMesh, "the decimated mesh (chart and attributes kept)"),
            PortSpec::new("iterations", T::Table, "vertex and triangle counts per iteration"),
            PortSpec::new("quality", T::Table, "Hausdorff and RMS distance to the input, min-angle histogram"),
        ],
        run_decimate,
    ));
    c.register(Kind::new(
        "SurfaceDistance",
        "mesh",
        "Distances from the vertices of `a` to the surface of `b` (exact point-to-triangle on a uniform grid): max, mean and RMS, and `a` with an `distance_mm` attribute.",
        vec![PortSpec::new("a", T::TriMesh, "measured mesh"), PortSpec::new("b", T::TriMesh, "reference mesh")],
        vec![
            PortSpec::new("stats", T::Table, "max, mean, rms in mm"),
            PortSpec::new("mesh", T::TriMesh, "`a` with attribute distance_mm"),
        ],
        run_distance,
    ));
    c.register(Kind::new(
        "NodalDerivatives",
        "mesh",
        "Estimates ∂x/∂φ and ∂x/∂z at every vertex for the C¹ elements (§4.4): central differences on the scan grid when the `height_field` the mesh came from is connected (use it before decimation: decimation keeps the attributes), else least squares over each vertex's one-ring in the (φ, z) chart. Stores them as vertex attributes dpos_dphi_*_mm_per_rad and dpos_dz_*.",
        vec![
            PortSpec::new("mesh", T::TriMesh, "mesh with a (φ, z) chart"),
            PortSpec::optional("height_field", T::HeightField, "the grid the mesh was made from"),
        ],
        vec![PortSpec::new("mesh", T::TriMesh, "the mesh with derivative attributes")],
        run_derivatives,
    ));
    c.register(Kind::new(
        "CropMesh",
        "mesh",
        "Keeps the triangles whose vertices all lie in the slab z_min_mm ≤ z ≤ z_max_mm (LPS, mm) and drops unused vertices, carrying normals, chart, uv, colours and attributes: e.g. the face model's domain above the neck, where radial rays below the mandible find no bone.",
        vec![PortSpec::new("mesh", T::TriMesh, "the mesh")],
        vec![PortSpec::new("mesh", T::TriMesh, "the cropped mesh")],
        run_crop,
    ));
}

fn run_crop(ctx: &Ctx<'_>, p: &CropMeshParams) -> Result<Outputs, NodeError> {
    let mesh: &TriMesh = ctx.input("mesh")?;
    let out = checked(mesh_ops::crop_z(mesh, p.z_min_mm, p.z_max_mm))?;
    Ok(outputs([("mesh", Data::TriMesh(out))]))
}

fn run_read(_: &Ctx<'_>, p: &ReadMeshParams) -> Result<Outputs, NodeError> {
    let m = checked(p.read())?;
    Ok(outputs([("mesh", Data::TriMesh(m))]))
}

fn run_write(ctx: &Ctx<'_>, p: &WriteMeshParams) -> Result<Outputs, NodeError> {
    let m: &TriMesh = ctx.input("mesh")?;
    create_parent_dir(&p.path)?;
    checked(mesh_io::write_mesh(&p.path, m))?;
    Ok(outputs([("triangles", Data::Scalar(Scalar { value: m.n_triangles() as f64, unit: "triangles".into() }))]))
}

fn run_decimate(ctx: &Ctx<'_>, p: &DecimateNodeParams) -> Result<Outputs, NodeError> {
    let dp = p.decimate();
    let input: &TriMesh = ctx.input("mesh")?;
    let out = checked(decimate::decimate(input, &dp))?;
    let hausdorff = checked(mesh_ops::hausdorff_distance(input, &out.mesh))?;
    let rms = checked(mesh_ops::mesh_distance(input, &out.mesh))?.rms_mm;
    let mut q = Table::new(&["measure", "value"]);
    q.push(vec![Cell::Text("hausdorff_mm".into()), Cell::Num(hausdorff)]);
    q.push(vec![Cell::Text("rms_mm".into()), Cell::Num(rms)]);
    for (i, c) in mesh_ops::min_angle_histogram(&out.mesh, 12).iter().enumerate() {
        q.push(vec![Cell::Text(format!("min_angle_{}_{}_deg", i * 5, i * 5 + 5)), Cell::Num(*c as f64)]);
    }
    let stats = out.stats_table();
    Ok(outputs([("mesh", Data::TriMesh(out.mesh)), ("iterations", Data::Table(stats)), ("quality", Data::Table(q))]))
}

fn run_distance(ctx: &Ctx<'_>, _: &NoParams) -> Result<Outputs, NodeError> {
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

fn run_derivatives(ctx: &Ctx<'_>, p: &d::GridDerivativeParams) -> Result<Outputs, NodeError> {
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
