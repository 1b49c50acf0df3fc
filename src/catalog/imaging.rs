//! Imaging nodes: CT input and output, the head phantom, histogram, segmentation,
//! iso-surfaces and the simulated cylindrical range scan (thesis ch. 2, §5.2–5.3.5).

use super::helpers::{checked, create_parent_dir};
use super::Catalog;
use crate::node::{outputs, Ctx, Kind, NodeError, Outputs, PortSpec};
use crate::port::{Data, PortType as T, Scalar};
use faceflow_nodes::isosurface::IsoSurfaceParams;
use faceflow_nodes::phantom::PhantomParams;
use faceflow_nodes::rangescan::{RangeScanNodeParams, ReadRangeImageParams};
use faceflow_nodes::segmentation::{self as seg, HistogramParams, SegmentParams};
use faceflow_nodes::volume_io::{ReadVolumeParams, WriteVolumeParams};
use faceflow_nodes::{isosurface, phantom, rangescan, volume_io, Cell, Table, Volume};

pub(super) fn register(c: &mut Catalog) {
    c.register(
        Kind::new(
            "HeadPhantom",
            "imaging",
            "Procedural CT head phantom (the embedded default input): skull vault, orbits, nasal cavity, maxilla and mandible with teeth, condyles, skin/fat/muscle layers with realistic HU, and deformities to correct. Deterministic from `seed`. Emits the CT (HU), its ground-truth labels and named landmarks (nasion, subnasale, pogonion, i_point, molar_17/27, exocanthions, tragi, condyles, …).",
            vec![],
            vec![
                PortSpec::new("ct", T::Volume, "CT in HU (i16), LPS, mm"),
                PortSpec::new("labels", T::LabelVolume, "ground-truth tissue labels"),
                PortSpec::new("landmarks", T::Landmarks, "named skin and bone landmarks (mm)"),
            ],
            run_phantom,
        )
        .weight(2)
        // 2: cheilion and zygion landmarks (the default muscle set needs them).
        .version(2),
    );
    c.register(Kind::new(
        "ReadVolume",
        "imaging",
        "Reads a CT volume: NIfTI (.nii, .nii.gz), MetaImage (.mhd/.mha), a DICOM series folder (sorted by ImagePositionPatient, rescaled to HU), or raw slices described by the raw_* parameters. Output is LPS in mm; `flip` mirrors voxel axes for files whose header disagrees with the anatomy.",
        vec![],
        vec![PortSpec::new("volume", T::Volume, "the volume (HU for CT)")],
        run_read_volume,
    ));
    c.register(Kind::new(
        "WriteVolume",
        "imaging",
        "Writes a volume as NIfTI-1 (.nii or .nii.gz; RAS affine converted from LPS) or MetaImage (.mhd/.mha). Outputs the number of voxels written.",
        vec![PortSpec::new("volume", T::Volume, "the volume")],
        vec![PortSpec::new("voxels", T::Scalar, "voxels written")],
        run_write_volume,
    ));
    c.register(Kind::new(
        "Histogram",
        "imaging",
        "Intensity histogram with its maxima and minima found automatically on a Gaussian-smoothed histogram (§5.3.5.1). Outputs one row per bin and a table of extrema.",
        vec![PortSpec::new("volume", T::Volume, "the CT")],
        vec![
            PortSpec::new("bins", T::Table, "bin centre (HU), count, smoothed count"),
            PortSpec::new("extrema", T::Table, "kind (max/min) and HU of each extremum"),
        ],
        run_histogram,
    ));
    c.register(Kind::new(
        "Segment",
        "imaging",
        "Threshold segmentation of §5.3.5: tissue centroids from training boxes (or the table's centroid_hu), each voxel to the nearest centroid, E and ν interpolated linearly in HU between deformable tissues' centroids. Outputs labels, E (Pa) and ν volumes and a class summary.",
        vec![PortSpec::new("volume", T::Volume, "the CT (HU)")],
        vec![
            PortSpec::new("labels", T::LabelVolume, "tissue label per voxel"),
            PortSpec::new("youngs_modulus", T::Volume, "E per voxel in Pa (0 = rigid/ignored)"),
            PortSpec::new("poisson_ratio", T::Volume, "ν per voxel"),
            PortSpec::new("classes", T::Table, "per tissue: centroid, voxel count"),
        ],
        run_segment,
    ));
    c.register(Kind::new(
        "IsoSurface",
        "imaging",
        "Iso-surface by marching tetrahedra (six per voxel, no ambiguous cases): welded, outward-oriented, watertight on closed volumes, with gradient normals; optional largest component and Taubin smoothing (the local smoothing of Fig. 5.7). Use −300 HU for skin, 300 HU for bone.",
        vec![PortSpec::new("volume", T::Volume, "scalar volume")],
        vec![PortSpec::new("mesh", T::TriMesh, "the surface (mm)")],
        run_iso,
    ));
    c.register(Kind::new(
        "RangeScan",
        "imaging",
        "Simulated cylindrical range scan (§5.2.2): per axial slice, Canny edges and rays from the cylinder axis; the first edge from outside is skin, continuing inward the first bone edge is skull, with a minimum-radius fallback where there is no bone (orbits). Outputs both height fields on one (φ, z) grid and their meshes, which carry the (φ, z) chart and texture coordinates.",
        vec![PortSpec::new("volume", T::Volume, "the CT (HU)")],
        vec![
            PortSpec::new("face", T::HeightField, "skin radius r(φ, z), mm"),
            PortSpec::new("skull", T::HeightField, "skull radius r(φ, z), mm"),
            PortSpec::new("face_mesh", T::TriMesh, "skin mesh with chart and uv"),
            PortSpec::new("skull_mesh", T::TriMesh, "skull mesh with chart and uv"),
        ],
        run_range_scan,
    ));
    c.register(Kind::new(
        "ReadRangeImage",
        "imaging",
        "Imports a cylindrical laser range image r(φ, z): a 16-bit grey PNG (0 = no sample, 1..65535 linear over [r_min_mm, r_max_mm], top row = highest z) or raw little-endian f32 radii. Outputs the height field and its mesh with the (φ, z) chart and uv; an optional texture PNG colours the vertices.",
        vec![],
        vec![
            PortSpec::new("height_field", T::HeightField, "r(φ, z) in mm"),
            PortSpec::new("mesh", T::TriMesh, "surface with chart, uv and colours"),
        ],
        run_range_image,
    ));
}

fn run_phantom(ctx: &Ctx<'_>, p: &PhantomParams) -> Result<Outputs, NodeError> {
    (ctx.progress)(0.05, "voxelising");
    let ph = checked(phantom::head_phantom(p))?;
    Ok(outputs([
        ("ct", Data::Volume(ph.ct)),
        ("labels", Data::LabelVolume(ph.labels)),
        ("landmarks", Data::Landmarks(ph.landmarks)),
    ]))
}

fn run_read_volume(_: &Ctx<'_>, p: &ReadVolumeParams) -> Result<Outputs, NodeError> {
    let v = checked(p.read())?;
    Ok(outputs([("volume", Data::Volume(v))]))
}

fn run_write_volume(ctx: &Ctx<'_>, p: &WriteVolumeParams) -> Result<Outputs, NodeError> {
    let v: &Volume = ctx.input("volume")?;
    let path = p.path.as_path();
    create_parent_dir(path)?;
    let name = path.to_string_lossy();
    if name.ends_with(".mhd") || name.ends_with(".mha") {
        checked(volume_io::write_metaimage(v, path, false))?;
    } else {
        checked(volume_io::write_nifti(v, path))?;
    }
    Ok(outputs([("voxels", Data::Scalar(Scalar { value: v.n_voxels() as f64, unit: "voxels".into() }))]))
}

fn run_histogram(ctx: &Ctx<'_>, hp: &HistogramParams) -> Result<Outputs, NodeError> {
    let h = checked(seg::histogram(ctx.input("volume")?, hp))?;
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

fn run_segment(ctx: &Ctx<'_>, p: &SegmentParams) -> Result<Outputs, NodeError> {
    let vol: &Volume = ctx.input("volume")?;
    let use_minima = p.thresholds_at_histogram_minima;
    let hist = if use_minima { Some(checked(seg::histogram(vol, &HistogramParams::default()))?) } else { None };
    let s = checked(seg::segment(vol, &p.tissues, None, hist.as_ref(), &p.segmentation()))?;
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

fn run_iso(ctx: &Ctx<'_>, p: &IsoSurfaceParams) -> Result<Outputs, NodeError> {
    let m = checked(isosurface::isosurface(ctx.input("volume")?, &p.iso()))?;
    Ok(outputs([("mesh", Data::TriMesh(m))]))
}

fn run_range_scan(ctx: &Ctx<'_>, p: &RangeScanNodeParams) -> Result<Outputs, NodeError> {
    let scan = checked(rangescan::range_scan(ctx.input("volume")?, &p.scan()))?;
    let (face, skull) = match p.smoothing() {
        Some(sp) => (
            checked(rangescan::smooth_heightfield(&scan.face, None, &sp))?,
            checked(rangescan::smooth_heightfield(&scan.skull, None, &sp))?,
        ),
        None => (scan.face, scan.skull),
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

fn run_range_image(_: &Ctx<'_>, p: &ReadRangeImageParams) -> Result<Outputs, NodeError> {
    let hf = checked(rangescan::read_range_image(&p.path, &p.placement))?;
    let mut mesh = checked(rangescan::heightfield_to_mesh(&hf, &rangescan::HeightFieldMeshParams::default()))?;
    if let Some(path) = &p.texture {
        let img = image::open(path)
            .map_err(|e| faceflow_nodes::Error::format(path, format!("texture is not a readable image: {e}")))?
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
