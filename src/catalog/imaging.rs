//! Imaging nodes: CT input and output, the head phantom, histogram, segmentation,
//! iso-surfaces and the simulated cylindrical range scan (thesis ch. 2, §5.2–5.3.5).

use super::fn_node::{checked, create_parent_dir, FnNode};
use super::Catalog;
use crate::node::{outputs, Ctx, NodeError, NodeSpec, Outputs, PortSpec};
use crate::param::{ParamKind, ParamSpec};
use crate::port::{Data, PortType as T, Scalar};
use faceflow_nodes::segmentation::{self as seg, TissueTable, TrainingBox};
use faceflow_nodes::{isosurface, phantom, rangescan, volume_io, Cell, Table, Volume};

pub(super) fn register(c: &mut Catalog) {
    c.register(FnNode::new(phantom_spec(), run_phantom));
    c.register(FnNode::new(read_volume_spec(), run_read_volume));
    c.register(FnNode::new(write_volume_spec(), run_write_volume));
    c.register(FnNode::new(histogram_spec(), run_histogram));
    c.register(FnNode::new(segment_spec(), run_segment));
    c.register(FnNode::new(iso_spec(), run_iso));
    c.register(FnNode::new(range_scan_spec(), run_range_scan).with_check(check_range_scan));
    c.register(FnNode::new(range_image_spec(), run_range_image).with_check(check_range_image));
}

fn spec(
    kind: &'static str,
    doc: &'static str,
    inputs: Vec<PortSpec>,
    outputs: Vec<PortSpec>,
    params: Vec<ParamSpec>,
) -> NodeSpec {
    NodeSpec::new(kind, "imaging", doc, inputs, outputs, params)
}

fn phantom_spec() -> NodeSpec {
    let d = phantom::PhantomParams::default();
    let mut s = spec(
        "HeadPhantom",
        "Procedural CT head phantom (the embedded default input): skull vault, orbits, nasal cavity, maxilla and mandible with teeth, condyles, skin/fat/muscle layers with realistic HU, and deformities to correct. Deterministic from `seed`. Emits the CT (HU), its ground-truth labels and named landmarks (nasion, subnasale, pogonion, i_point, molar_17/27, exocanthions, tragi, condyles, …).",
        vec![],
        vec![
            PortSpec::new("ct", T::Volume, "CT in HU (i16), LPS, mm"),
            PortSpec::new("labels", T::LabelVolume, "ground-truth tissue labels"),
            PortSpec::new("landmarks", T::Landmarks, "named skin and bone landmarks (mm)"),
        ],
        vec![
            ParamSpec::ints("dims", d.dims.map(|x| x as i64), 8, 256, "voxels", "grid size along x, y, z"),
            ParamSpec::floats("spacing_mm", d.spacing_mm, 0.05, 10.0, "mm", "voxel spacing along x, y, z"),
            ParamSpec::int("seed", d.seed as i64, 0, i64::MAX, "", "seed for noise and metal streaks"),
            ParamSpec::float("noise_hu", d.noise_hu, 0.0, 500.0, "HU", "Gaussian noise standard deviation (0 = off)"),
            ParamSpec::bool("metal_artifacts", d.metal_artifacts, "metal fillings with streak artefacts at the teeth"),
            ParamSpec::float("mandibular_retrusion_mm", d.mandibular_retrusion_mm, -10.0, 20.0, "mm", "mandible set back (class II deformity)"),
            ParamSpec::float("maxillary_retrusion_mm", d.maxillary_retrusion_mm, -10.0, 15.0, "mm", "maxilla set back (class III deformity)"),
            ParamSpec::float("short_face_mm", d.short_face_mm, -10.0, 12.0, "mm", "lower face height reduced by this much"),
            ParamSpec::float("chin_deviation_mm", d.chin_deviation_mm, -15.0, 15.0, "mm", "chin shifted towards patient left (breaks symmetry)"),
        ],
    );
    s.weight = 2;
    // 2: cheilion and zygion landmarks (the default muscle set needs them).
    s.version = 2;
    s
}

fn run_phantom(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let p = &ctx.params;
    let params = phantom::PhantomParams {
        dims: p.ints::<3>("dims")?.map(|x| x as usize),
        spacing_mm: p.floats::<3>("spacing_mm")?,
        seed: p.i64("seed")? as u64,
        noise_hu: p.f64("noise_hu")?,
        metal_artifacts: p.bool("metal_artifacts")?,
        mandibular_retrusion_mm: p.f64("mandibular_retrusion_mm")?,
        maxillary_retrusion_mm: p.f64("maxillary_retrusion_mm")?,
        short_face_mm: p.f64("short_face_mm")?,
        chin_deviation_mm: p.f64("chin_deviation_mm")?,
    };
    (ctx.progress)(0.05, "voxelising");
    let ph = checked(phantom::head_phantom(&params))?;
    Ok(outputs([
        ("ct", Data::Volume(ph.ct)),
        ("labels", Data::LabelVolume(ph.labels)),
        ("landmarks", Data::Landmarks(ph.landmarks)),
    ]))
}

fn read_volume_spec() -> NodeSpec {
    let d = volume_io::RawParams::default();
    spec(
        "ReadVolume",
        "Reads a CT volume: NIfTI (.nii, .nii.gz), MetaImage (.mhd/.mha), a DICOM series folder (sorted by ImagePositionPatient, rescaled to HU), or raw slices described by the raw_* parameters. Output is LPS in mm; `flip` mirrors voxel axes for files whose header disagrees with the anatomy.",
        vec![],
        vec![PortSpec::new("volume", T::Volume, "the volume (HU for CT)")],
        vec![
            ParamSpec::path("path", "file or folder to read"),
            ParamSpec::ints("raw_dims", d.dims.map(|x| x as i64), 1, 4096, "voxels", "raw only: grid size"),
            ParamSpec::floats("raw_spacing_mm", d.spacing_mm, 1e-3, 100.0, "mm", "raw only: voxel spacing"),
            ParamSpec::choice("raw_dtype", "i16le", &["i16le", "i16be", "u16le", "u16be", "u8", "f32le", "f32be"], "raw only: sample type"),
            ParamSpec::float("raw_offset_hu", d.offset_hu, -1e5, 1e5, "HU", "raw only: added to every sample (−1024 for scanner values)"),
            ParamSpec::bool("raw_flip_z", true, "raw only: slice 1 is the top of the head"),
            ParamSpec { name: "flip", kind: ParamKind::Strs(None), default: Some(crate::param::PValue::Strs(vec![])), unit: "", doc: "axes to mirror after reading: any of \"x\", \"y\", \"z\"" },
        ],
    )
}

fn run_read_volume(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let p = &ctx.params;
    let path = p.path("path")?;
    let dtype: volume_io::RawDtype =
        ron::from_str(p.str("raw_dtype")?).map_err(|e| NodeError::Other(format!("raw_dtype: {e}")))?;
    let hint = volume_io::RawParams {
        dims: p.ints::<3>("raw_dims")?.map(|x| x as usize),
        spacing_mm: p.floats::<3>("raw_spacing_mm")?,
        dtype,
        offset_hu: p.f64("raw_offset_hu")?,
        flip_axes: [false, false, p.bool("raw_flip_z")?],
        ..Default::default()
    };
    let mut v = checked(volume_io::read_volume(path, Some(&hint)))?;
    let flip = p.strs("flip")?;
    if !flip.is_empty() {
        let mut axes = [false; 3];
        for f in flip {
            match f.as_str() {
                "x" => axes[0] = true,
                "y" => axes[1] = true,
                "z" => axes[2] = true,
                other => return Err(NodeError::Other(format!("flip: `{other}` is not x, y or z"))),
            }
        }
        v = checked(volume_io::flip_volume_axes(&v, axes))?;
    }
    Ok(outputs([("volume", Data::Volume(v))]))
}

fn write_volume_spec() -> NodeSpec {
    spec(
        "WriteVolume",
        "Writes a volume as NIfTI-1 (.nii or .nii.gz; RAS affine converted from LPS) or MetaImage (.mhd/.mha). Outputs the number of voxels written.",
        vec![PortSpec::new("volume", T::Volume, "the volume")],
        vec![PortSpec::new("voxels", T::Scalar, "voxels written")],
        vec![ParamSpec::out_path("path", "out/volume.nii.gz", "output file; the extension picks the format")],
    )
}

fn run_write_volume(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let v: &Volume = ctx.input("volume")?;
    let path = ctx.params.path("path")?;
    create_parent_dir(path)?;
    let name = path.to_string_lossy();
    if name.ends_with(".mhd") || name.ends_with(".mha") {
        checked(volume_io::write_metaimage(v, path, false))?;
    } else {
        checked(volume_io::write_nifti(v, path))?;
    }
    Ok(outputs([("voxels", Data::Scalar(Scalar { value: v.n_voxels() as f64, unit: "voxels".into() }))]))
}

fn histogram_spec() -> NodeSpec {
    let d = seg::HistogramParams::default();
    spec(
        "Histogram",
        "Intensity histogram with its maxima and minima found automatically on a Gaussian-smoothed histogram (§5.3.5.1). Outputs one row per bin and a table of extrema.",
        vec![PortSpec::new("volume", T::Volume, "the CT")],
        vec![
            PortSpec::new("bins", T::Table, "bin centre (HU), count, smoothed count"),
            PortSpec::new("extrema", T::Table, "kind (max/min) and HU of each extremum"),
        ],
        vec![
            ParamSpec::int("bins", d.bins as i64, 2, 100_000, "", "number of bins"),
            ParamSpec::floats("range_hu", d.range_hu, -1e5, 1e5, "HU", "histogram range [lo, hi]"),
            ParamSpec::float("smoothing_sigma_bins", d.smoothing_sigma_bins, 0.0, 100.0, "bins", "Gaussian smoothing before peak search"),
            ParamSpec::float("min_prominence_ratio", d.min_prominence_ratio, 1.0, 1e6, "", "peak / separating valley ratio for a peak to count"),
        ],
    )
}

fn run_histogram(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let p = &ctx.params;
    let hp = seg::HistogramParams {
        bins: p.usize("bins")?,
        range_hu: p.floats::<2>("range_hu")?,
        smoothing_sigma_bins: p.f64("smoothing_sigma_bins")?,
        min_prominence_ratio: p.f64("min_prominence_ratio")?,
    };
    let h = checked(seg::histogram(ctx.input("volume")?, &hp))?;
    let mut bins = Table::new(&["hu", "count", "smoothed"]);
    for b in 0..h.counts.len() {
        bins.push(vec![Cell::Num(h.bin_center_hu(b)), Cell::Num(h.counts[b] as f64), Cell::Num(h.smoothed_counts[b])]);
    }
    let mut ext = Table::new(&["kind", "hu"]);
    for m in &h.maxima_hu {
        ext.push(vec![Cell::Text("max".into()), Cell::Num(*m)]);
    }
    for m in &h.minima_hu {
        ext.push(vec![Cell::Text("min".into()), Cell::Num(*m)]);
    }
    Ok(outputs([("bins", Data::Table(bins)), ("extrema", Data::Table(ext))]))
}

fn segment_spec() -> NodeSpec {
    spec(
        "Segment",
        "Threshold segmentation of §5.3.5: tissue centroids from training boxes (or the table's centroid_hu), each voxel to the nearest centroid, E and ν interpolated linearly in HU between deformable tissues' centroids. Outputs labels, E (Pa) and ν volumes and a class summary.",
        vec![PortSpec::new("volume", T::Volume, "the CT (HU)")],
        vec![
            PortSpec::new("labels", T::LabelVolume, "tissue label per voxel"),
            PortSpec::new("youngs_modulus", T::Volume, "E per voxel in Pa (0 = rigid/ignored)"),
            PortSpec::new("poisson_ratio", T::Volume, "ν per voxel"),
            PortSpec::new("classes", T::Table, "per tissue: centroid, voxel count"),
        ],
        vec![
            ParamSpec {
                name: "tissues",
                kind: ParamKind::Record { type_name: "TissueTable", canon: crate::param::canon_ron::<TissueTable> },
                default: Some(crate::param::PValue::Record(crate::param::canon_ron::<TissueTable>(seg::DEFAULT_TISSUE_TABLE_RON).expect("the default tissue table parses").to_string())),
                unit: "",
                doc: "tissue table (Table 5.5 by default); usually include(\"tissues.ron\")",
            },
            ParamSpec {
                name: "training_boxes",
                kind: ParamKind::Record { type_name: "[TrainingBox]", canon: crate::param::canon_ron::<Vec<TrainingBox>> },
                default: Some(crate::param::PValue::Record("[]".into())),
                unit: "",
                doc: "training regions: [(tissue: \"fat\", min: (..), max: (..), in_mm: true)]",
            },
            ParamSpec::bool("thresholds_at_histogram_minima", false, "put class boundaries at histogram minima instead of midway"),
        ],
    )
}

fn run_segment(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let p = &ctx.params;
    let table: TissueTable = p.record("tissues")?;
    let boxes: Vec<TrainingBox> = p.record("training_boxes")?;
    let vol: &Volume = ctx.input("volume")?;
    let use_minima = p.bool("thresholds_at_histogram_minima")?;
    let hist = if use_minima { Some(checked(seg::histogram(vol, &seg::HistogramParams::default()))?) } else { None };
    let sp = seg::SegmentationParams {
        training_boxes: boxes,
        thresholds_at_histogram_minima: use_minima,
        ..Default::default()
    };
    let s = checked(seg::segment(vol, &table, None, hist.as_ref(), &sp))?;
    let mut classes = Table::new(&["tissue", "centroid_hu", "voxels"]);
    for c in &s.classes {
        classes.push(vec![Cell::Text(c.name.clone()), Cell::Num(c.centroid_hu), Cell::Num(c.voxel_count as f64)]);
    }
    Ok(outputs([
        ("labels", Data::LabelVolume(s.labels)),
        ("youngs_modulus", Data::Volume(s.youngs_modulus_pa)),
        ("poisson_ratio", Data::Volume(s.poisson_ratio)),
        ("classes", Data::Table(classes)),
    ]))
}

fn iso_spec() -> NodeSpec {
    let d = isosurface::IsoParams::default();
    spec(
        "IsoSurface",
        "Iso-surface by marching tetrahedra (six per voxel, no ambiguous cases): welded, outward-oriented, watertight on closed volumes, with gradient normals; optional largest component and Taubin smoothing (the local smoothing of Fig. 5.7). Use −300 HU for skin, 300 HU for bone.",
        vec![PortSpec::new("volume", T::Volume, "scalar volume")],
        vec![PortSpec::new("mesh", T::TriMesh, "the surface (mm)")],
        vec![
            ParamSpec::float("iso_value_hu", d.iso_value_hu, -1e5, 1e5, "HU", "threshold; inside is value ≥ iso"),
            ParamSpec::bool("close_borders", d.close_borders, "close surfaces cut by the volume border"),
            ParamSpec::bool("largest_component_only", d.largest_component_only, "keep only the largest connected piece"),
            ParamSpec::int("smoothing_iterations", d.smoothing_iterations as i64, 0, 1000, "", "Taubin λ/μ iterations (0 = off)"),
            ParamSpec::float("smoothing_lambda", d.smoothing_lambda, 0.0, 1.0, "", "Taubin λ"),
            ParamSpec::float("smoothing_pass_band", d.smoothing_pass_band, 0.001, 1.0, "", "Taubin pass band k_PB"),
        ],
    )
}

fn run_iso(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let p = &ctx.params;
    let ip = isosurface::IsoParams {
        iso_value_hu: p.f64("iso_value_hu")?,
        close_borders: p.bool("close_borders")?,
        largest_component_only: p.bool("largest_component_only")?,
        smoothing_iterations: p.usize("smoothing_iterations")?,
        smoothing_lambda: p.f64("smoothing_lambda")?,
        smoothing_pass_band: p.f64("smoothing_pass_band")?,
        roi_mm: None,
    };
    let m = checked(isosurface::isosurface(ctx.input("volume")?, &ip))?;
    Ok(outputs([("mesh", Data::TriMesh(m))]))
}

fn range_scan_spec() -> NodeSpec {
    let d = rangescan::RangeScanParams::default();
    spec(
        "RangeScan",
        "Simulated cylindrical range scan (§5.2.2): per axial slice, Canny edges and rays from the cylinder axis; the first edge from outside is skin, continuing inward the first bone edge is skull, with a minimum-radius fallback where there is no bone (orbits). Outputs both height fields on one (φ, z) grid and their meshes, which carry the (φ, z) chart and texture coordinates.",
        vec![PortSpec::new("volume", T::Volume, "the CT (HU)")],
        vec![
            PortSpec::new("face", T::HeightField, "skin radius r(φ, z), mm"),
            PortSpec::new("skull", T::HeightField, "skull radius r(φ, z), mm"),
            PortSpec::new("face_mesh", T::TriMesh, "skin mesh with chart and uv"),
            PortSpec::new("skull_mesh", T::TriMesh, "skull mesh with chart and uv"),
        ],
        vec![
            ParamSpec::int("n_angles", d.n_angles as i64, 8, 8192, "", "angles around the axis"),
            ParamSpec::float("phi_min_deg", d.phi_min_deg, -180.0, 180.0, "deg", "first angle (0 = straight ahead, −y)"),
            ParamSpec::float("phi_max_deg", d.phi_max_deg, -180.0, 180.0, "deg", "last angle"),
            ParamSpec::int("slice_step", d.slice_step as i64, 1, 64, "slices", "use every n-th slice"),
            ParamSpec::float("skin_threshold_hu", d.skin_threshold_hu, -1000.0, 1000.0, "HU", "air/skin threshold"),
            ParamSpec::float("bone_threshold_hu", d.bone_threshold_hu, -1000.0, 4000.0, "HU", "soft tissue/bone threshold"),
            ParamSpec::float("min_radius_mm", d.min_radius_mm, 0.0, 500.0, "mm", "skull radius where no bone is hit"),
            ParamSpec::float("canny_sigma_px", d.canny_sigma_px, 0.1, 10.0, "px", "Gaussian σ of the edge detector"),
            ParamSpec::int("smoothing_iterations", 0, 0, 100, "", "local smoothing passes on both height fields (§3.4)"),
        ],
    )
}

fn check_range_scan(p: &crate::param::Params) -> Vec<(&'static str, String)> {
    match (p.f64("phi_min_deg"), p.f64("phi_max_deg")) {
        (Ok(lo), Ok(hi)) if hi <= lo => vec![("phi_max_deg", format!("must be greater than phi_min_deg ({lo})"))],
        _ => vec![],
    }
}

fn run_range_scan(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let p = &ctx.params;
    let rp = rangescan::RangeScanParams {
        n_angles: p.usize("n_angles")?,
        phi_min_deg: p.f64("phi_min_deg")?,
        phi_max_deg: p.f64("phi_max_deg")?,
        slice_step: p.usize("slice_step")?,
        skin_threshold_hu: p.f64("skin_threshold_hu")?,
        bone_threshold_hu: p.f64("bone_threshold_hu")?,
        min_radius_mm: p.f64("min_radius_mm")?,
        canny_sigma_px: p.f64("canny_sigma_px")?,
        ..Default::default()
    };
    let scan = checked(rangescan::range_scan(ctx.input("volume")?, &rp))?;
    let iters = p.usize("smoothing_iterations")?;
    let (face, skull) = if iters > 0 {
        let sp = rangescan::HeightFieldSmoothParams { iterations: iters, ..Default::default() };
        (
            checked(rangescan::smooth_heightfield(&scan.face, None, &sp))?,
            checked(rangescan::smooth_heightfield(&scan.skull, None, &sp))?,
        )
    } else {
        (scan.face, scan.skull)
    };
    let mp = rangescan::HeightFieldMeshParams::default();
    let face_mesh = checked(rangescan::heightfield_to_mesh(&face, &mp))?;
    let skull_mesh = checked(rangescan::heightfield_to_mesh(&skull, &mp))?;
    Ok(outputs([
        ("face", Data::HeightField(face)),
        ("skull", Data::HeightField(skull)),
        ("face_mesh", Data::TriMesh(face_mesh)),
        ("skull_mesh", Data::TriMesh(skull_mesh)),
    ]))
}

fn range_image_spec() -> NodeSpec {
    let d = rangescan::RangeImageParams::default();
    spec(
        "ReadRangeImage",
        "Imports a cylindrical laser range image r(φ, z): a 16-bit grey PNG (0 = no sample, 1..65535 linear over [r_min_mm, r_max_mm], top row = highest z) or raw little-endian f32 radii. Outputs the height field and its mesh with the (φ, z) chart and uv; an optional texture PNG colours the vertices.",
        vec![],
        vec![PortSpec::new("height_field", T::HeightField, "r(φ, z) in mm"), PortSpec::new("mesh", T::TriMesh, "surface with chart, uv and colours")],
        vec![
            ParamSpec::path("path", "range image (.png 16-bit, or raw f32)"),
            ParamSpec::float("r_min_mm", d.r_min_mm, -1e4, 1e4, "mm", "radius of PNG value 1"),
            ParamSpec::float("r_max_mm", d.r_max_mm, -1e4, 1e4, "mm", "radius of PNG value 65535"),
            ParamSpec::float("phi0_deg", d.phi0_deg, -360.0, 360.0, "deg", "angle of the first column (0 = facing −y)"),
            ParamSpec::float("phi_span_deg", d.phi_span_deg, 1e-3, 360.0, "deg", "angle covered by the columns"),
            ParamSpec::float("z0_mm", d.z0_mm, -1e4, 1e4, "mm", "z of the lowest row"),
            ParamSpec::float("dz_mm", d.dz_mm, 1e-4, 100.0, "mm", "row spacing"),
            ParamSpec::floats("axis_xy_mm", d.axis_xy_mm, -1e4, 1e4, "mm", "cylinder axis position"),
            ParamSpec::int("raw_n_phi", 0, 0, 1 << 20, "", "raw files: columns per row"),
            ParamSpec::string("texture", "", "optional texture PNG relative to the graph (\"\" = none)"),
        ],
    )
}

fn check_range_image(p: &crate::param::Params) -> Vec<(&'static str, String)> {
    match (p.f64("r_min_mm"), p.f64("r_max_mm")) {
        (Ok(lo), Ok(hi)) if hi <= lo => vec![("r_max_mm", format!("must exceed r_min_mm ({lo})"))],
        _ => vec![],
    }
}

fn run_range_image(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let p = &ctx.params;
    let rp = rangescan::RangeImageParams {
        r_min_mm: p.f64("r_min_mm")?,
        r_max_mm: p.f64("r_max_mm")?,
        phi0_deg: p.f64("phi0_deg")?,
        phi_span_deg: p.f64("phi_span_deg")?,
        z0_mm: p.f64("z0_mm")?,
        dz_mm: p.f64("dz_mm")?,
        axis_xy_mm: p.floats::<2>("axis_xy_mm")?,
        raw_n_phi: p.usize("raw_n_phi")?,
    };
    let hf = checked(rangescan::read_range_image(p.path("path")?, &rp))?;
    let mut mesh = checked(rangescan::heightfield_to_mesh(&hf, &rangescan::HeightFieldMeshParams::default()))?;
    let tex = p.str("texture")?;
    if !tex.is_empty() {
        let path = ctx.graph_dir.join(tex);
        let img = image::open(&path)
            .map_err(|e| faceflow_nodes::Error::format(&path, format!("texture is not a readable image: {e}")))?
            .to_rgb8();
        let (w, h) = (img.width() as f32, img.height() as f32);
        if let Some(uv) = &mesh.uv {
            let colors = uv
                .iter()
                .map(|t| {
                    let x = ((t[0] * (w - 1.0)).round() as u32).min(img.width() - 1);
                    let y = (((1.0 - t[1]) * (h - 1.0)).round() as u32).min(img.height() - 1);
                    img.get_pixel(x, y).0
                })
                .collect();
            mesh.colors = Some(colors);
        }
    }
    Ok(outputs([("height_field", Data::HeightField(hf)), ("mesh", Data::TriMesh(mesh))]))
}
