//! Imaging nodes: CT input and output, the head phantom, histogram, segmentation,
//! iso-surfaces and the simulated cylindrical range scan (thesis ch. 2, §5.2–5.3.5).

use super::helpers::{checked, create_parent_dir};
use crate::node::{outputs, Ctx, NodeError, Outputs};
use crate::port::{Data, Scalar};
use faceflow_nodes::isosurface::IsoSurfaceParams;
use faceflow_nodes::landmarks_auto::{self, HeadPoseParams};
use faceflow_nodes::phantom::PhantomParams;
use faceflow_nodes::rangescan::{RangeScanNodeParams, ReadRangeImageParams};
use faceflow_nodes::segmentation::{self as seg, HistogramParams, SegmentParams};
use faceflow_nodes::volume_io::{ReadVolumeParams, ResampleParams, WriteVolumeParams};
use faceflow_nodes::{isosurface, phantom, rangescan, volume_io, Cell, Landmarks, Table, Volume};

pub(super) fn run_phantom(ctx: &Ctx<'_>, p: &PhantomParams) -> Result<Outputs, NodeError> {
    (ctx.progress)(0.05, "voxelising");
    let ph = checked(phantom::head_phantom(p))?;
    Ok(outputs([
        ("ct", Data::Volume(ph.ct)),
        ("labels", Data::LabelVolume(ph.labels)),
        ("landmarks", Data::Landmarks(ph.landmarks)),
    ]))
}

pub(super) fn run_read_volume(ctx: &Ctx<'_>, p: &ReadVolumeParams) -> Result<Outputs, NodeError> {
    let (v, notes) = checked(p.read_noted())?;
    for n in notes {
        (ctx.progress)(0.0, &format!("note: {n}"));
    }
    Ok(outputs([("volume", Data::Volume(v))]))
}

pub(super) fn run_resample(ctx: &Ctx<'_>, p: &ResampleParams) -> Result<Outputs, NodeError> {
    let v: &Volume = ctx.input("volume")?;
    Ok(outputs([("volume", Data::Volume(checked(volume_io::resample(v, p))?))]))
}

pub(super) fn run_align_head(ctx: &Ctx<'_>, p: &HeadPoseParams) -> Result<Outputs, NodeError> {
    let v: &Volume = ctx.input("volume")?;
    (ctx.progress)(0.05, "estimating the head's pitch");
    let silhouette = checked(landmarks_auto::silhouette(v, p))?;
    let pose = checked(landmarks_auto::estimate_pose_from(v, &silhouette, p))?;
    let level = if pose.estimated || p.pitch_deg.is_some() { "note" } else { "warning" };
    (ctx.progress)(0.3, &format!("{level}: head pitch {:.1}° (nose-up positive), {}", pose.pitch_deg, pose.rule));
    if let Some(path) = &p.picture_path {
        create_parent_dir(path)?;
        checked(landmarks_auto::write_pose_png(&silhouette, &pose, path))?;
    }
    let (aligned, fwd) = checked(landmarks_auto::align_volume(v, &pose))?;
    let mut t = Table::new(&["measure", "value", "x_mm", "y_mm", "z_mm"]);
    let nan = || Cell::Num(f64::NAN);
    t.push(vec![Cell::Text("pitch_deg".into()), Cell::Num(pose.pitch_deg), nan(), nan(), nan()]);
    t.push(vec![Cell::Text("rule".into()), Cell::Text(pose.rule.clone()), nan(), nan(), nan()]);
    t.push(vec![
        Cell::Text("centre".into()),
        Cell::Text("turned about".into()),
        Cell::Num(pose.centre_mm[0]),
        Cell::Num(pose.centre_mm[1]),
        Cell::Num(pose.centre_mm[2]),
    ]);
    for (name, x) in &pose.points {
        t.push(vec![
            Cell::Text((*name).into()),
            Cell::Text("profile point".into()),
            Cell::Num(x[0]),
            Cell::Num(x[1]),
            Cell::Num(x[2]),
        ]);
    }
    ctx.stat("pitch_deg", pose.pitch_deg, "deg");
    let mut profile = Landmarks::default();
    for (name, x) in &pose.points {
        profile.set(name, fwd.apply(*x));
    }
    Ok(outputs([
        ("volume", Data::Volume(aligned)),
        ("head_from_scanner", Data::Transform(fwd)),
        ("pose", Data::Table(t)),
        ("profile", Data::Landmarks(profile)),
    ]))
}

pub(super) fn run_clean(ctx: &Ctx<'_>, p: &seg::CleanCtParams) -> Result<Outputs, NodeError> {
    let v: &Volume = ctx.input("volume")?;
    let (clean, r) = checked(seg::remove_objects(v, p))?;
    if r.removed_voxels > 0 {
        let w = format!(
            "note: removed {} piece(s) outside the body, {} voxels ({:.1} ml): holders, couch, devices",
            r.removed_pieces, r.removed_voxels, r.removed_ml
        );
        (ctx.progress)(0.0, &w);
    }
    if r.dense_objects > 0 {
        let w = format!(
            "note: of them {} dense object(s) touching the body, {:.1} ml, bared to the outside air over more than a \
             quarter of their surface (a head holder, a bite block; bone is wrapped in soft tissue)",
            r.dense_objects, r.dense_ml
        );
        (ctx.progress)(0.0, &w);
    }
    let mut t = Table::new(&["measure", "value"]);
    for (k, v) in [
        ("removed_voxels", r.removed_voxels as f64),
        ("removed_ml", r.removed_ml),
        ("removed_pieces", r.removed_pieces as f64),
        ("body_voxels", r.body_voxels as f64),
        ("dense_objects", r.dense_objects as f64),
        ("dense_ml", r.dense_ml),
    ] {
        t.push(vec![Cell::Text(k.into()), Cell::Num(v)]);
    }
    Ok(outputs([("volume", Data::Volume(clean)), ("stats", Data::Table(t))]))
}

pub(super) fn run_write_volume(ctx: &Ctx<'_>, p: &WriteVolumeParams) -> Result<Outputs, NodeError> {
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

pub(super) fn run_histogram(ctx: &Ctx<'_>, hp: &HistogramParams) -> Result<Outputs, NodeError> {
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

pub(super) fn run_segment(ctx: &Ctx<'_>, p: &SegmentParams) -> Result<Outputs, NodeError> {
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

pub(super) fn run_iso(ctx: &Ctx<'_>, p: &IsoSurfaceParams) -> Result<Outputs, NodeError> {
    let m = checked(isosurface::isosurface(ctx.input("volume")?, &p.iso()))?;
    Ok(outputs([("mesh", Data::TriMesh(m))]))
}

/// The slices that place the range scan's axis, from below to above the nose tip, mm: the mid-face
/// from the upper lip to the orbits (on a whole head about the middle third of the slices, which
/// the masks' angles were drawn for), whatever else the scan holds.
const AXIS_SLICES_ABOUT_NOSE_MM: (f64, f64) = (30.0, 40.0);

pub(super) fn run_range_scan(ctx: &Ctx<'_>, p: &RangeScanNodeParams) -> Result<Outputs, NodeError> {
    let vol: &Volume = ctx.input("volume")?;
    let mut sp = p.scan();
    if let (None, Some(prn)) = (p.axis_xy_mm, ctx.input_opt::<Landmarks>("profile")?.and_then(|l| l.get("pronasale"))) {
        let ((below, above), z) = (AXIS_SLICES_ABOUT_NOSE_MM, prn[2]);
        sp.axis_xy_mm = Some(checked(rangescan::tissue_centroid_xy(vol, z - below, z + above, p.skin_threshold_hu))?);
    }
    let scan = checked(rangescan::range_scan(vol, &sp))?;
    let (face, n_spikes) =
        if p.spike_mm > 0.0 { checked(rangescan::reject_spikes(&scan.face, p.spike_mm))? } else { (scan.face, 0) };
    let n_face = face.r_mm.iter().filter(|r| r.is_finite()).count();
    let mut stats = Table::new(&["measure", "value"]);
    for (k, v) in [
        ("samples", face.r_mm.len() as f64),
        ("skin_samples", n_face as f64),
        ("no_bone_samples", scan.no_bone.iter().filter(|b| **b).count() as f64),
        ("skin_at_first_crossing", scan.n_edge_fallback as f64),
        ("spikes_replaced", n_spikes as f64),
        ("axis_x_mm", face.axis_xy_mm[0]),
        ("axis_y_mm", face.axis_xy_mm[1]),
        ("z_min_mm", face.z0_mm),
        ("z_max_mm", face.z0_mm + face.dz_mm * (face.n_z.max(1) - 1) as f64),
    ] {
        stats.push(vec![Cell::Text(k.into()), Cell::Num(v)]);
    }
    if n_spikes > 0 {
        let w = format!("note: {n_spikes} skin sample(s) of {n_face} were spikes (more than {} mm below or above the rays beside them in their slice) and took those rays' median", p.spike_mm);
        (ctx.progress)(0.0, &w);
    }
    let (face, skull) = match p.smoothing() {
        Some(sp) => (
            checked(rangescan::smooth_heightfield(&face, None, &sp))?,
            checked(rangescan::smooth_heightfield(&scan.skull, None, &sp))?,
        ),
        None => (face, scan.skull),
    };
    let mp = rangescan::HeightFieldMeshParams::default();
    let face_mesh = checked(rangescan::heightfield_to_mesh(&face, &mp))?;
    let skull_mesh = checked(rangescan::heightfield_to_mesh(&skull, &mp))?;
    Ok(outputs([
        ("face", Data::HeightField(face)),
        ("skull", Data::HeightField(skull)),
        ("face_mesh", Data::TriMesh(face_mesh)),
        ("skull_mesh", Data::TriMesh(skull_mesh)),
        ("stats", Data::Table(stats)),
    ]))
}

pub(super) fn run_range_image(_: &Ctx<'_>, p: &ReadRangeImageParams) -> Result<Outputs, NodeError> {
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
