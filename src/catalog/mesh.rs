//! Mesh nodes: file input and output, decimation (thesis §5.3.1), surface distances.

use super::fn_node::{checked, create_parent_dir, FnNode};
use super::Catalog;
use crate::node::{outputs, Ctx, NodeError, NodeSpec, Outputs, PortSpec};
use crate::param::ParamSpec;
use crate::port::{Data, PortType as T, Scalar};
use faceflow_nodes::{decimate, mesh_io, mesh_ops, Cell, Table, TriMesh};

pub(super) fn register(c: &mut Catalog) {
    c.register(FnNode::new(read_spec(), run_read));
    c.register(FnNode::new(write_spec(), run_write));
    c.register(FnNode::new(decimate_spec(), run_decimate));
    c.register(FnNode::new(distance_spec(), run_distance));
    c.register(FnNode::new(derivatives_spec(), run_derivatives));
    c.register(FnNode::new(crop_spec(), run_crop).with_check(check_crop));
}

fn crop_spec() -> NodeSpec {
    spec(
        "CropMesh",
        "Keeps the triangles whose vertices all lie in the slab z_min_mm ≤ z ≤ z_max_mm (LPS, mm) and drops unused vertices, carrying normals, chart, uv, colours and attributes: e.g. the face model's domain above the neck, where radial rays below the mandible find no bone.",
        vec![PortSpec::new("mesh", T::TriMesh, "the mesh")],
        vec![PortSpec::new("mesh", T::TriMesh, "the cropped mesh")],
        vec![
            ParamSpec::float("z_min_mm", -1e4, -1e4, 1e4, "mm", "lowest z kept"),
            ParamSpec::float("z_max_mm", 1e4, -1e4, 1e4, "mm", "highest z kept"),
        ],
    )
}

fn check_crop(p: &crate::param::Params) -> Vec<(&'static str, String)> {
    match (p.f64("z_min_mm"), p.f64("z_max_mm")) {
        (Ok(lo), Ok(hi)) if lo >= hi => vec![("z_max_mm", format!("z_max_mm = {hi} must exceed z_min_mm = {lo}"))],
        _ => vec![],
    }
}

fn run_crop(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let mesh: &TriMesh = ctx.input("mesh")?;
    let out =
        checked(faceflow_nodes::mesh_ops::crop_z(mesh, ctx.params.f64("z_min_mm")?, ctx.params.f64("z_max_mm")?))?;
    Ok(outputs([("mesh", Data::TriMesh(out))]))
}

fn spec(
    kind: &'static str,
    doc: &'static str,
    inputs: Vec<PortSpec>,
    outputs: Vec<PortSpec>,
    params: Vec<ParamSpec>,
) -> NodeSpec {
    NodeSpec::new(kind, "mesh", doc, inputs, outputs, params)
}

fn read_spec() -> NodeSpec {
    spec(
        "ReadMesh",
        "Reads a triangle mesh from PLY (ASCII or binary), OBJ (with texture coordinates) or STL (ASCII or binary, welded). Optionally converts a mesh whose y axis points up and face looks along +z (as scanners write) into LPS.",
        vec![],
        vec![PortSpec::new("mesh", T::TriMesh, "the mesh (mm)")],
        vec![
            ParamSpec::path("path", "the mesh file"),
            ParamSpec::float("scale", 1.0, 1e-6, 1e6, "", "multiply coordinates (1000 for files in metres)"),
            ParamSpec::bool("y_up_to_lps", false, "map (x, y, z) → (x, −z, y): y-up, +z-facing scans to LPS"),
        ],
    )
}

fn run_read(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let mut m = checked(mesh_io::read_mesh(ctx.params.path("path")?))?;
    let s = ctx.params.f64("scale")?;
    let rot = ctx.params.bool("y_up_to_lps")?;
    let map = |p: [f64; 3]| if rot { [p[0] * s, -p[2] * s, p[1] * s] } else { p.map(|x| x * s) };
    m.positions = m.positions.iter().map(|p| map(*p)).collect();
    if let Some(n) = &mut m.normals {
        *n = n.iter().map(|v| if rot { [v[0], -v[2], v[1]] } else { *v }).collect();
    }
    Ok(outputs([("mesh", Data::TriMesh(m))]))
}

fn write_spec() -> NodeSpec {
    spec(
        "WriteMesh",
        "Writes a mesh as PLY (binary, with normals, colours, uv, chart and attributes), OBJ or STL; the extension picks the format.",
        vec![PortSpec::new("mesh", T::TriMesh, "the mesh")],
        vec![PortSpec::new("triangles", T::Scalar, "triangles written")],
        vec![ParamSpec::out_path("path", "out/mesh.ply", "output file")],
    )
}

fn run_write(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let m: &TriMesh = ctx.input("mesh")?;
    let path = ctx.params.path("path")?;
    create_parent_dir(path)?;
    checked(mesh_io::write_mesh(path, m))?;
    Ok(outputs([("triangles", Data::Scalar(Scalar { value: m.n_triangles() as f64, unit: "triangles".into() }))]))
}

fn decimate_spec() -> NodeSpec {
    let d = decimate::DecimateParams::default();
    spec(
        "Decimate",
        "The thesis's modified Schroeder decimation (§5.3.1): vertices whose normal deviates less than `max_angle_rad` from every surrounding triangle normal (and boundary vertices on straight boundaries) are marked, no two neighbours per pass, removed, and each hole is re-triangulated by constrained Delaunay (spade) in the (φ, z) chart; repeated until nothing goes. Needs a mesh with a chart (from RangeScan). Outputs the per-iteration table (Table 5.1).",
        vec![PortSpec::new("mesh", T::TriMesh, "mesh with a (φ, z) chart")],
        vec![
            PortSpec::new("mesh", T::TriMesh, "the decimated mesh (chart and attributes kept)"),
            PortSpec::new("iterations", T::Table, "vertex and triangle counts per iteration"),
            PortSpec::new("quality", T::Table, "Hausdorff and RMS distance to the input, min-angle histogram"),
        ],
        vec![
            ParamSpec::float("max_angle_rad", d.max_angle_rad, 0.0, std::f64::consts::FRAC_PI_2, "rad", "angle criterion (thesis: π/200)"),
            ParamSpec::int("max_iterations", d.max_iterations as i64, 1, 1000, "", "iteration limit"),
            ParamSpec::bool("remove_boundary", d.remove_boundary, "also remove vertices on straight boundary runs"),
            ParamSpec::int("target_vertex_count", d.target_vertex_count as i64, 0, i64::MAX, "", "relax the angle until this many vertices remain (0 = off)"),
        ],
    )
}

fn run_decimate(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let p = &ctx.params;
    let dp = decimate::DecimateParams {
        max_angle_rad: p.f64("max_angle_rad")?,
        max_iterations: p.usize("max_iterations")?,
        remove_boundary: p.bool("remove_boundary")?,
        target_vertex_count: p.usize("target_vertex_count")?,
        ..Default::default()
    };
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

fn distance_spec() -> NodeSpec {
    spec(
        "SurfaceDistance",
        "Distances from the vertices of `a` to the surface of `b` (exact point-to-triangle on a uniform grid): max, mean and RMS, and `a` with an `distance_mm` attribute.",
        vec![PortSpec::new("a", T::TriMesh, "measured mesh"), PortSpec::new("b", T::TriMesh, "reference mesh")],
        vec![PortSpec::new("stats", T::Table, "max, mean, rms in mm"), PortSpec::new("mesh", T::TriMesh, "`a` with attribute distance_mm")],
        vec![],
    )
}

fn run_distance(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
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

fn derivatives_spec() -> NodeSpec {
    spec(
        "NodalDerivatives",
        "Estimates ∂x/∂φ and ∂x/∂z at every vertex for the C¹ elements (§4.4): central differences on the scan grid when the `height_field` the mesh came from is connected (use it before decimation: decimation keeps the attributes), else least squares over each vertex's one-ring in the (φ, z) chart. Stores them as vertex attributes dpos_dphi_*_mm_per_rad and dpos_dz_*.",
        vec![PortSpec::new("mesh", T::TriMesh, "mesh with a (φ, z) chart"), PortSpec::optional("height_field", T::HeightField, "the grid the mesh was made from")],
        vec![PortSpec::new("mesh", T::TriMesh, "the mesh with derivative attributes")],
        vec![ParamSpec::bool("wrap_phi", false, "grid only: the height field closes around 2π")],
    )
}

fn run_derivatives(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    use faceflow_nodes::derivatives as d;
    let mesh: &TriMesh = ctx.input("mesh")?;
    let derivs = match ctx.input_opt::<faceflow_nodes::HeightField>("height_field")? {
        Some(hf) => {
            let g = checked(d::heightfield_derivatives(
                hf,
                &d::GridDerivativeParams { wrap_phi: ctx.params.bool("wrap_phi")? },
            ))?;
            checked(d::mesh_derivatives_from_heightfield(mesh, hf, &g))?
        }
        None => checked(d::one_ring_derivatives(mesh, &d::OneRingParams::default()))?,
    };
    let mut out = mesh.clone();
    checked(derivs.attach_to(&mut out))?;
    Ok(outputs([("mesh", Data::TriMesh(out))]))
}
