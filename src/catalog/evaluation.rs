//! Evaluation nodes (thesis §8.1): global error volume, signed error map, profile lines.

use super::helpers::checked;
use super::Catalog;
use crate::node::{outputs, Ctx, Kind, NodeError, Outputs, PortSpec};
use crate::port::{Data, PortType as T};
use faceflow_nodes::decl::NoParams;
use faceflow_nodes::evaluation::{self as ev, ErrorMapParams, ProfileLinesParams, ProfileSet};
use faceflow_nodes::{Cell, HeightField, Table, TriMesh};

pub(super) fn register(c: &mut Catalog) {
    c.register(Kind::new(
        "ErrorVolume",
        "evaluation",
        "Global error volume between the predicted and post-operative height fields on one (φ, z) grid (thesis §8.1.2): per cell of four neighbouring samples, the volume between the surfaces, ∫∫ ½|ρ''² − ρ'²| dφ dz with ρ bilinear in the cell (integrated exactly; cells where the surfaces cross are refined), summed; cells with a missing sample are skipped. Also the signed volume (positive = post-op outside the prediction) and the statistics of the radial distance e = ρ'' − ρ': mean, median, 95th percentile and maximum of |e|, RMS, and the shares within 1 and 2 mm. Fails when the grids differ or no sample is valid in both.",
        vec![
            PortSpec::new("predicted", T::HeightField, "the prediction ρ'(φ, z)"),
            PortSpec::new("post", T::HeightField, "the post-operative surface ρ''(φ, z) on the same grid"),
        ],
        vec![PortSpec::new("stats", T::Table, "error volume (mm³), area (mm²), distance statistics (mm), shares")],
        run_volume,
    ));
    c.register(Kind::new(
        "ErrorMap",
        "evaluation",
        "Signed radial error map (thesis §8.1.2, Fig. 8.1b): e = ρ_post − ρ_pred per (φ, z) sample; red where the post-operative surface lies in front of the prediction (e > 0), green behind it, blue where they agree, linear up to `saturation_mm` and saturated beyond, black where either field has no sample. Writes the map as a PNG (n_phi × n_z, highest z on top) and outputs the prediction's height-field mesh with the map as vertex colours and an `error_mm` attribute.",
        vec![
            PortSpec::new("predicted", T::HeightField, "the prediction ρ'(φ, z)"),
            PortSpec::new("post", T::HeightField, "the post-operative surface ρ''(φ, z) on the same grid"),
        ],
        vec![
            PortSpec::new("mesh", T::TriMesh, "the prediction's mesh, coloured by the error, attribute error_mm"),
            PortSpec::new("stats", T::Table, "samples, min/max/mean e (mm), shares saturated red, saturated green, near zero"),
        ],
        run_map,
    ));
    c.register(
        Kind::new(
            "ProfileLines",
            "evaluation",
            "Profile lines (thesis §8.1.1, Fig. 8.1a): intersects up to three meshes with a plane (default the mid-sagittal plane x = 0), chains the crossing points of the triangle edges into polylines, and plots them with equal aspect in one PNG with a mm grid: input a blue (pre-operative), b green (predicted), c red (post-operative), as in the thesis. The plot's horizontal axis is +z projected onto the plane crossed with the normal (for x = 0: y, anterior on the left), its vertical axis +z projected onto the plane. Fails when the plane misses a connected mesh.",
            vec![
                PortSpec::new("a", T::TriMesh, "first mesh (blue; the pre-operative surface)"),
                PortSpec::optional("b", T::TriMesh, "second mesh (green; the prediction)"),
                PortSpec::optional("c", T::TriMesh, "third mesh (red; the post-operative surface)"),
            ],
            vec![
                PortSpec::new("lines", T::Table, "per input and polyline: points, closed, length (mm), extent in the plot axes (mm)"),
                PortSpec::new("ribbons", T::TriMesh, "the profile lines as thin ribbons (0.8 mm across the plane) in their colours, for Rerun"),
            ],
            run_profile,
        )
        .version(2),
    );
    c.register(Kind::new(
        "MeshToHeightField",
        "evaluation",
        "Scan conversion (thesis §8.1.2, step 2): rasterises a mesh into the (φ, z) grid and cylinder axis of `grid` (its radii are ignored), with ρ interpolated linearly inside each triangle and the largest ρ kept where triangles overlap; uncovered samples are NaN. Brings a registered post-operative scan or a predicted mesh onto the grid of the other height field for ErrorVolume and ErrorMap.",
        vec![
            PortSpec::new("mesh", T::TriMesh, "the surface (mm), in the frame of `grid`"),
            PortSpec::new("grid", T::HeightField, "height field whose grid and axis to use"),
        ],
        vec![PortSpec::new("height_field", T::HeightField, "ρ(φ, z) of the mesh on that grid")],
        run_scan_convert,
    ));
}

fn run_scan_convert(ctx: &Ctx<'_>, _: &NoParams) -> Result<Outputs, NodeError> {
    let hf = checked(ev::heightfield_from_mesh(ctx.input("mesh")?, ctx.input("grid")?))?;
    Ok(outputs([("height_field", Data::HeightField(hf))]))
}

fn measure_table(rows: &[(&str, f64)]) -> Table {
    let mut t = Table::new(&["measure", "value"]);
    for (k, v) in rows {
        t.push(vec![Cell::Text(k.to_string()), Cell::Num(*v)]);
    }
    t
}

fn run_volume(ctx: &Ctx<'_>, _: &NoParams) -> Result<Outputs, NodeError> {
    let pred: &HeightField = ctx.input("predicted")?;
    let post: &HeightField = ctx.input("post")?;
    let v = checked(ev::error_volume(pred, post))?;
    Ok(outputs([("stats", Data::Table(measure_table(&v.rows())))]))
}

fn run_map(ctx: &Ctx<'_>, p: &ErrorMapParams) -> Result<Outputs, NodeError> {
    let pred: &HeightField = ctx.input("predicted")?;
    let post: &HeightField = ctx.input("post")?;
    let (mesh, map) = checked(ev::error_mesh(pred, post, p))?;
    checked(map.write_png(&p.path))?;
    let e: Vec<f64> = map.error_mm.iter().copied().filter(|x| x.is_finite()).collect();
    let (red, green, near, n) = map.shares();
    let t = measure_table(&[
        ("samples", n as f64),
        ("min_mm", e.iter().copied().fold(f64::INFINITY, f64::min)),
        ("max_mm", e.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
        ("mean_mm", e.iter().sum::<f64>() / n as f64),
        ("saturation_mm", p.saturation_mm),
        ("share_saturated_red", red),
        ("share_saturated_green", green),
        ("share_near_zero", near),
    ]);
    Ok(outputs([("mesh", Data::TriMesh(mesh)), ("stats", Data::Table(t))]))
}

const PORTS: [&str; 3] = ["a", "b", "c"];
/// Thesis colours: blue pre-operative, green predicted, red post-operative.
const COLORS: [[u8; 3]; 3] = [[30, 90, 220], [20, 150, 60], [210, 40, 40]];

fn run_profile(ctx: &Ctx<'_>, p: &ProfileLinesParams) -> Result<Outputs, NodeError> {
    let plane = p.plane();
    let (h, v) = checked(plane.basis())?;
    let labels = &p.labels;
    let mut sections = vec![];
    for (i, port) in PORTS.iter().enumerate() {
        let Some(mesh) = ctx.input_opt::<TriMesh>(port)? else { continue };
        let lines = ev::plane_section(mesh, &plane).map_err(|e| NodeError::Other(format!("input `{port}`: {e}")))?;
        let label = labels.get(i).cloned().unwrap_or_else(|| port.to_string());
        sections.push((i, *port, label, lines));
    }
    let sets: Vec<ProfileSet<'_>> = sections
        .iter()
        .map(|(i, _, label, lines)| ProfileSet { label: label.clone(), color: COLORS[*i], lines })
        .collect();
    let ribbon_sets: Vec<(&[ev::Polyline], [u8; 3])> =
        sections.iter().map(|(i, _, _, l)| (l.as_slice(), COLORS[*i])).collect();
    let ribbons = ev::profile_ribbons(&ribbon_sets, checked(plane.unit_normal())?, 0.8);
    let img = checked(ev::plot_profiles(&sets, &plane, &p.plot()))?;
    checked(faceflow_nodes::render::write_png(&img, &p.path))?;
    let mut t = Table::new(&[
        "input",
        "polyline",
        "points",
        "closed",
        "length_mm",
        "h_min_mm",
        "h_max_mm",
        "v_min_mm",
        "v_max_mm",
    ]);
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    for (_, port, label, lines) in &sections {
        for (k, l) in lines.iter().enumerate() {
            let range = |ax: [f64; 3]| {
                l.points
                    .iter()
                    .map(|q| dot(*q, ax))
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)))
            };
            let ((h0, h1), (v0, v1)) = (range(h), range(v));
            t.push(vec![
                Cell::Text(format!("{port} ({label})")),
                Cell::Num(k as f64),
                Cell::Num(l.points.len() as f64),
                Cell::Num(if l.closed { 1.0 } else { 0.0 }),
                Cell::Num(l.length_mm()),
                Cell::Num(h0),
                Cell::Num(h1),
                Cell::Num(v0),
                Cell::Num(v1),
            ]);
        }
    }
    Ok(outputs([("lines", Data::Table(t)), ("ribbons", Data::TriMesh(ribbons))]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use faceflow_nodes::decl::Declared;

    fn cylinder(r: f64) -> HeightField {
        let (n_phi, n_z) = (90, 21);
        HeightField {
            n_phi,
            n_z,
            phi0_rad: -std::f64::consts::PI,
            dphi_rad: std::f64::consts::TAU / n_phi as f64,
            z0_mm: -10.0,
            dz_mm: 1.0,
            axis_xy_mm: [0.0, 0.0],
            r_mm: vec![r; n_phi * n_z],
        }
    }

    /// Runs `run` with the typed parameters `p` (which must pass their own validation).
    fn run_node<P: Declared>(
        run: fn(&Ctx<'_>, &P) -> Result<Outputs, NodeError>,
        p: &P,
        inputs: &[(&str, Data)],
    ) -> Result<Outputs, NodeError> {
        p.validate().expect("valid parameters");
        let inputs = inputs.iter().map(|(k, v)| (k.to_string(), std::sync::Arc::new(v.clone()))).collect();
        let ctx = Ctx {
            node: "n",
            params: &Default::default(),
            inputs: &inputs,
            graph_dir: std::path::Path::new("."),
            progress: &|_, _| {},
            record_items: &Default::default(),
            memo: crate::exec::MemoUse { memo: &Default::default(), used: &Default::default() },
            stats: &Default::default(),
            typed: p,
        };
        run(&ctx, p)
    }

    fn table(o: &Outputs, port: &str) -> Table {
        match &o[port] {
            Data::Table(t) => t.clone(),
            _ => panic!("{port} is not a table"),
        }
    }

    fn measure(t: &Table, name: &str) -> f64 {
        let row = t.rows.iter().find(|r| r[0] == Cell::Text(name.into())).unwrap();
        match row[1] {
            Cell::Num(v) => v,
            _ => panic!(),
        }
    }

    #[test]
    fn nodes_measure_coaxial_cylinders_and_write_their_pictures() {
        let dir = tempfile::tempdir().unwrap();
        let (pred, post) = (Data::HeightField(cylinder(50.0)), Data::HeightField(cylinder(52.0)));
        let o = run_node(run_volume, &NoParams {}, &[("predicted", pred.clone()), ("post", post.clone())]).unwrap();
        let t = table(&o, "stats");
        let exact = std::f64::consts::PI * (52.0f64.powi(2) - 50.0f64.powi(2)) * 20.0;
        assert!((measure(&t, "error_volume_mm3") - exact).abs() < 1e-9 * exact);
        assert_eq!(measure(&t, "median_abs_mm"), 2.0);

        let png = dir.path().join("map.png");
        let p = ErrorMapParams { path: png.clone(), ..Default::default() };
        let o = run_node(run_map, &p, &[("predicted", pred.clone()), ("post", post.clone())]).unwrap();
        assert!(png.exists());
        let Data::TriMesh(m) = &o["mesh"] else { panic!() };
        assert!(m.colors.as_ref().unwrap().iter().all(|c| *c == [170, 0, 85]), "2 of 3 mm towards red");
        assert_eq!(m.attributes["error_mm"].len(), m.n_vertices());

        // Open tube cut by x = 0: one vertical line in front and one behind, 20 mm each.
        let mp = faceflow_nodes::rangescan::HeightFieldMeshParams::default();
        let tube = |r| Data::TriMesh(faceflow_nodes::rangescan::heightfield_to_mesh(&cylinder(r), &mp).unwrap());
        let png = dir.path().join("profiles.png");
        let p = ProfileLinesParams { path: png.clone(), ..Default::default() };
        let o = run_node(run_profile, &p, &[("a", tube(50.0)), ("c", tube(52.0))]).unwrap();
        assert!(png.exists());
        let t = table(&o, "lines");
        assert_eq!(t.rows.len(), 4, "{}", t.to_markdown());
        assert!(t.rows.iter().all(|r| matches!(r[4], Cell::Num(l) if (l - 20.0).abs() < 1e-9)));

        let bad = HeightField { n_z: 20, r_mm: vec![52.0; 90 * 20], ..cylinder(52.0) };
        let e = run_node(run_volume, &NoParams {}, &[("predicted", pred), ("post", Data::HeightField(bad))]);
        assert!(e.unwrap_err().to_string().contains("n_z 21 vs 20"));
    }
}
