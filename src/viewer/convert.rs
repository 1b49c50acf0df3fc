//! Conversion of port values into Rerun archetypes.

use crate::port::Data;
use faceflow_nodes::{LabelVolume, Volume, VoxelData};
use rerun::datatypes::{ChannelDatatype, ImageFormat, TensorBuffer, TensorData};
use rerun::RecordingStream;

/// A distinct colour per label.
fn label_color(l: u8) -> rerun::Rgba32 {
    const P: [[u8; 3]; 12] = [
        [0, 0, 0],
        [230, 180, 160],
        [250, 220, 120],
        [200, 60, 60],
        [240, 240, 230],
        [200, 170, 120],
        [255, 255, 255],
        [160, 160, 220],
        [60, 120, 220],
        [120, 200, 200],
        [255, 0, 255],
        [100, 200, 100],
    ];
    let c = P[l as usize % P.len()];
    rerun::Rgba32::from_rgb(c[0], c[1], c[2])
}

/// Maps values to a blue (low) → white → red (high) ramp over their finite range.
fn ramp(values: &[f64]) -> impl Fn(&f64) -> rerun::Rgba32 {
    let (lo, hi) =
        values.iter().filter(|v| v.is_finite()).fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let span = (hi - lo).max(1e-12);
    move |v: &f64| {
        if !v.is_finite() {
            return rerun::Rgba32::from_rgb(0, 0, 0);
        }
        let t = ((v - lo) / span).clamp(0.0, 1.0);
        let (r, g, b) = if t < 0.5 { (2.0 * t, 2.0 * t, 1.0) } else { (1.0, 2.0 - 2.0 * t, 2.0 - 2.0 * t) };
        rerun::Rgba32::from_rgb((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8)
    }
}

pub(super) fn log_data(rec: &RecordingStream, path: &str, d: &Data) -> Result<(), String> {
    let e = |e: rerun::RecordingStreamError| e.to_string();
    match d {
        Data::Volume(v) => log_volume(rec, path, v).map_err(e),
        Data::LabelVolume(l) => log_labels(rec, path, l).map_err(e),
        Data::TriMesh(m) => {
            let pos: Vec<[f32; 3]> = m.positions.iter().map(|p| p.map(|x| x as f32)).collect();
            let normals = m.normals.clone().unwrap_or_else(|| m.compute_normals());
            let mut mesh = rerun::Mesh3D::new(pos)
                .with_triangle_indices(m.triangles.iter().map(|t| rerun::datatypes::UVec3D::from(*t)))
                .with_vertex_normals(normals.iter().map(|n| n.map(|x| x as f32)));
            if let Some(c) = &m.colors {
                mesh = mesh.with_vertex_colors(c.iter().map(|c| rerun::Rgba32::from_rgb(c[0], c[1], c[2])));
            } else if let Some((_, values)) = m.attributes.iter().find(|(k, _)| !k.starts_with("dpos_")) {
                // No colours: show the first scalar attribute (displacement, error) on a blue→red ramp.
                mesh = mesh.with_vertex_colors(values.iter().map(ramp(values)));
            }
            if let Some(uv) = &m.uv {
                mesh = mesh.with_vertex_texcoords(uv.iter().copied());
            }
            rec.log(path, &mesh).map_err(e)
        }
        Data::HeightField(h) => {
            let bytes: Vec<u8> =
                h.r_mm.iter().flat_map(|r| (if r.is_finite() { *r as f32 } else { 0.0 }).to_le_bytes()).collect();
            let img =
                rerun::DepthImage::new(bytes, ImageFormat::depth([h.n_phi as u32, h.n_z as u32], ChannelDatatype::F32))
                    .with_meter(1.0);
            rec.log(format!("{path}/r_mm"), &img).map_err(e)?;
            let mut pts = vec![];
            for s in 0..h.n_z {
                for a in 0..h.n_phi {
                    let r = h.r(a, s);
                    if r.is_finite() {
                        pts.push(h.point(h.phi(a), h.z(s), r).map(|x| x as f32));
                    }
                }
            }
            rec.log(format!("{path}/points"), &rerun::Points3D::new(pts).with_radii([0.4])).map_err(e)
        }
        Data::Landmarks(l) => {
            let pts: Vec<[f32; 3]> = l.points.iter().map(|p| p.position_mm.map(|x| x as f32)).collect();
            let labels: Vec<String> = l.points.iter().map(|p| p.name.clone()).collect();
            rec.log(path, &rerun::Points3D::new(pts).with_labels(labels).with_radii([1.5])).map_err(e)
        }
        Data::Transform(t) => {
            let m = t.matrix;
            let mat = [
                [m[0][0] as f32, m[1][0] as f32, m[2][0] as f32],
                [m[0][1] as f32, m[1][1] as f32, m[2][1] as f32],
                [m[0][2] as f32, m[1][2] as f32, m[2][2] as f32],
            ];
            let tr = rerun::Transform3D::from_translation_mat3x3([m[0][3] as f32, m[1][3] as f32, m[2][3] as f32], mat);
            rec.log(path, &tr).map_err(e)?;
            let text = m
                .iter()
                .map(|r| format!("{:>12.6} {:>12.6} {:>12.6} {:>12.6}", r[0], r[1], r[2], r[3]))
                .collect::<Vec<_>>()
                .join("\n");
            rec.log(format!("{path}/matrix"), &rerun::TextDocument::new(text)).map_err(e)
        }
        Data::Scalar(s) => rec.log(path, &rerun::Scalars::new([s.value])).map_err(e),
        Data::Table(t) => rec.log(path, &rerun::TextDocument::from_markdown(t.to_markdown())).map_err(e),
        Data::PrismMesh(m) => {
            let pos: Vec<[f32; 3]> = m.nodes.iter().map(|p| p.map(|x| x as f32)).collect();
            // Skull-side faces reversed so both surfaces face outward from the tissue.
            let tris = m.prisms.iter().flat_map(|p| [[p[0], p[2], p[1]], [p[3], p[4], p[5]]]);
            rec.log(path, &rerun::Mesh3D::new(pos).with_triangle_indices(tris.map(rerun::datatypes::UVec3D::from)))
                .map_err(e)
        }
        Data::Prescribed(p) => {
            let count = |c: u8| p.components.iter().filter(|x| x.1 == c).count();
            let text = format!("prescribed components: x {}, y {}, z {}", count(0), count(1), count(2));
            rec.log(path, &rerun::TextDocument::new(text)).map_err(e)
        }
        Data::VectorField(f) => {
            let origins: Vec<[f32; 3]> = f.positions_mm.iter().map(|p| p.map(|x| x as f32)).collect();
            let vectors: Vec<[f32; 3]> = f.vectors_mm.iter().map(|p| p.map(|x| x as f32)).collect();
            rec.log(path, &rerun::Arrows3D::from_vectors(vectors).with_origins(origins)).map_err(e)
        }
        Data::FieldBasis(b) => log_field_basis(rec, path, b).map_err(e),
        Data::SpringMesh(m) => log_springs(rec, path, m).map_err(e),
    }
}

/// The rest skin as a mesh, and each field as arrows at the vertices under `<path>/<name>`.
fn log_field_basis(
    rec: &RecordingStream,
    path: &str,
    b: &faceflow_nodes::expression::superpose::FieldBasis,
) -> Result<(), rerun::RecordingStreamError> {
    let pos: Vec<[f32; 3]> = b.rest_mm.iter().map(|p| p.map(|x| x as f32)).collect();
    rec.log(
        format!("{path}/rest"),
        &rerun::Mesh3D::new(pos.clone())
            .with_triangle_indices(b.triangles.iter().map(|t| rerun::datatypes::UVec3D::from(*t))),
    )?;
    for (k, name) in b.names.iter().enumerate() {
        let vectors: Vec<[f32; 3]> =
            b.field(k).chunks_exact(3).map(|c| [c[0] as f32, c[1] as f32, c[2] as f32]).collect();
        rec.log(format!("{path}/{name}"), &rerun::Arrows3D::from_vectors(vectors).with_origins(pos.clone()))?;
    }
    Ok(())
}

/// Every spring with stiffness > 0 as a two-point line strip, coloured by log10 of its stiffness.
fn log_springs(
    rec: &RecordingStream,
    path: &str,
    m: &faceflow_nodes::bivariate::SpringMesh,
) -> Result<(), rerun::RecordingStreamError> {
    let live: Vec<_> = m.springs.iter().filter(|s| s.stiffness_n_per_mm3 > 0.0).collect();
    let strips = live
        .iter()
        .map(|s| [m.skin_mm[s.skin as usize].map(|x| x as f32), m.skull_mm[s.skull as usize].map(|x| x as f32)]);
    let log_c: Vec<f64> = live.iter().map(|s| s.stiffness_n_per_mm3.log10()).collect();
    rec.log(path, &rerun::LineStrips3D::new(strips).with_colors(log_c.iter().map(ramp(&log_c))).with_radii([0.1]))
}

fn log_volume(rec: &RecordingStream, path: &str, v: &Volume) -> Result<(), rerun::RecordingStreamError> {
    let [nx, ny, nz] = v.dims;
    let shape = vec![nz as u64, ny as u64, nx as u64];
    let buffer = match &v.data {
        VoxelData::I16(d) => TensorBuffer::I16(d.clone().into()),
        VoxelData::F32(d) => TensorBuffer::F32(d.clone().into()),
    };
    rec.log(
        format!("{path}/tensor"),
        &rerun::Tensor::new(TensorData::new(shape, buffer)).with_dim_names(["z", "y", "x"]),
    )?;
    // Mid slices, windowed to the value range, for a quick look without slicing the tensor.
    let (lo, hi) = match &v.data {
        VoxelData::I16(_) => (-1000.0, 2000.0),
        VoxelData::F32(d) => d.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x as f64), b.max(x as f64))),
    };
    let scale = |x: f64| (((x - lo) / (hi - lo).max(1e-12)).clamp(0.0, 1.0) * 255.0) as u8;
    let axial: Vec<u8> =
        (0..ny).flat_map(|j| (0..nx).map(move |i| (i, j))).map(|(i, j)| scale(v.at(i, j, nz / 2))).collect();
    rec.log(format!("{path}/axial"), &rerun::Image::from_l8(axial, [nx as u32, ny as u32]))?;
    let sagittal: Vec<u8> =
        (0..nz).rev().flat_map(|k| (0..ny).map(move |j| (j, k))).map(|(j, k)| scale(v.at(nx / 2, j, k))).collect();
    rec.log(format!("{path}/sagittal"), &rerun::Image::from_l8(sagittal, [ny as u32, nz as u32]))?;
    let coronal: Vec<u8> =
        (0..nz).rev().flat_map(|k| (0..nx).map(move |i| (i, k))).map(|(i, k)| scale(v.at(i, ny / 2, k))).collect();
    rec.log(format!("{path}/coronal"), &rerun::Image::from_l8(coronal, [nx as u32, nz as u32]))
}

fn log_labels(rec: &RecordingStream, path: &str, l: &LabelVolume) -> Result<(), rerun::RecordingStreamError> {
    let ctx: Vec<(u16, &str, rerun::Rgba32)> =
        l.names.iter().map(|(v, n)| (*v as u16, n.as_str(), label_color(*v))).collect();
    rec.log_static(path, &rerun::AnnotationContext::new(ctx))?;
    let [nx, ny, nz] = l.dims;
    let axial: Vec<u8> = (0..ny * nx).map(|p| l.labels[p + nx * ny * (nz / 2)]).collect();
    rec.log(
        format!("{path}/axial"),
        &rerun::SegmentationImage::new(axial, ImageFormat::segmentation([nx as u32, ny as u32], ChannelDatatype::U8)),
    )?;
    let sagittal: Vec<u8> = (0..nz).rev().flat_map(|k| (0..ny).map(move |j| l.labels[l.index(nx / 2, j, k)])).collect();
    rec.log(
        format!("{path}/sagittal"),
        &rerun::SegmentationImage::new(
            sagittal,
            ImageFormat::segmentation([ny as u32, nz as u32], ChannelDatatype::U8),
        ),
    )
}
