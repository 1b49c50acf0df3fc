//! Moving points, landmarks, meshes and volumes by a [`Transform`].

use crate::decl::{Declared, Field};
use crate::{Error, Landmarks, Result, Transform, TriMesh, Volume, VoxelData};
use nalgebra::{Matrix4, Rotation3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Each point mapped by `target_from_source`.
pub fn transform_points(target_from_source: &Transform, points_mm: &[[f64; 3]]) -> Vec<[f64; 3]> {
    points_mm.iter().map(|p| target_from_source.apply(*p)).collect()
}

/// Landmarks with every position mapped; names and order are kept.
pub fn transform_landmarks(target_from_source: &Transform, landmarks: &Landmarks) -> Landmarks {
    let mut out = landmarks.clone();
    for l in &mut out.points {
        l.position_mm = target_from_source.apply(l.position_mm);
    }
    out
}

/// The mesh with positions mapped and normals mapped by the inverse transpose of the linear part
/// (then renormalised). A reflecting map (det < 0) also reverses triangle winding so triangles
/// stay counter-clockwise from outside. The chart, uv, colours and attributes are unchanged.
pub fn transform_mesh(target_from_source: &Transform, mesh: &TriMesh) -> Result<TriMesh> {
    let m = target_from_source.to_matrix();
    let lin = m.fixed_view::<3, 3>(0, 0).into_owned();
    let det = lin.determinant();
    if !(det.is_finite() && det.abs() > 1e-300) {
        return Err(Error::invalid(format!(
            "cannot move a mesh by a singular transform (det = {det:e}); check the registration"
        )));
    }
    let normal_map = lin.try_inverse().ok_or_else(|| Error::invalid("transform is not invertible"))?.transpose();
    let mut out = mesh.clone();
    out.positions = transform_points(target_from_source, &mesh.positions);
    if let Some(ns) = &mut out.normals {
        for n in ns.iter_mut() {
            let v = normal_map * Vector3::from(*n);
            let l = v.norm();
            *n = if l > 0.0 { (v / l).into() } else { *n };
        }
    }
    if det < 0.0 {
        for t in &mut out.triangles {
            t.swap(1, 2);
        }
    }
    Ok(out)
}

/// Resamples `src` onto a target grid: $V'(x) = V(M^{-1}x)$ with $M$ = `target_from_src`,
/// trilinear interpolation, and `fill_hu` where $M^{-1}x$ falls outside `src` (thesis §5.3.3,
/// template skull). `target_grid` is (dims, spacing_mm, origin_mm) of the output, LPS,
/// x fastest. Output samples keep the source type (i16 samples are rounded and clamped).
pub fn warp_volume(
    src: &Volume,
    target_from_src: &Transform,
    target_grid: ([usize; 3], [f64; 3], [f64; 3]),
    fill_hu: f64,
) -> Result<Volume> {
    src.sanity_check().map_err(|e| Error::invalid(format!("warp_volume source: {e}")))?;
    let (dims, spacing_mm, origin_mm) = target_grid;
    let mut out = Volume { dims, spacing_mm, origin_mm, data: VoxelData::F32(vec![]) };
    let n: usize = dims.iter().product();
    out.data = VoxelData::F32(vec![0.0; n]);
    out.sanity_check().map_err(|e| Error::invalid(format!("warp_volume target grid: {e}")))?;
    if !fill_hu.is_finite() {
        return Err(Error::invalid("warp_volume fill_hu must be finite"));
    }
    let src_from_target = target_from_src
        .inverse()
        .ok_or_else(|| Error::invalid("warp_volume: the transform is singular, so the volume cannot be resampled"))?;
    let mi = src_from_target.to_matrix();
    let plane = dims[0] * dims[1];
    let mut values = vec![0f64; n];
    values.par_chunks_mut(plane).enumerate().for_each(|(k, slab)| {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let x = out.world_mm([i as f64, j as f64, k as f64]);
                let p = mi.transform_point(&nalgebra::Point3::from(x));
                slab[i + dims[0] * j] = src.sample_mm([p.x, p.y, p.z]).unwrap_or(fill_hu);
            }
        }
    });
    out.data = match src.data {
        VoxelData::I16(_) => {
            VoxelData::I16(values.iter().map(|v| v.round().clamp(i16::MIN as f64, i16::MAX as f64) as i16).collect())
        }
        VoxelData::F32(_) => VoxelData::F32(values.iter().map(|&v| v as f32).collect()),
    };
    Ok(out)
}

/// A bone move as a rigid transform: rotations about x, y, z (degrees, applied in that order)
/// about `center_mm`, then a translation.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidMoveParams {
    /// Translation (x left, y posterior, z superior), mm. Default 0.
    pub translation_mm: [f64; 3],
    /// Rotations about x, y, z, degrees. Default 0.
    pub rotation_deg: [f64; 3],
    /// Centre of rotation, mm. Default the origin.
    pub center_mm: [f64; 3],
}

impl Declared for RigidMoveParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::floats("translation_mm", 3, -200.0, 200.0, "mm", "translation (x left, y posterior, z superior)"),
            Field::floats("rotation_deg", 3, -180.0, 180.0, "deg", "rotations about x, y, z"),
            Field::floats("center_mm", 3, -1e4, 1e4, "mm", "centre of rotation"),
        ]
    }
}

impl RigidMoveParams {
    /// `moved_from_original`: x ↦ t + c + R_z R_y R_x (x − c).
    pub fn transform(&self) -> Transform {
        let r = self.rotation_deg.map(f64::to_radians);
        let c = Vector3::from(self.center_mm);
        let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), r[2])
            * Rotation3::from_axis_angle(&Vector3::y_axis(), r[1])
            * Rotation3::from_axis_angle(&Vector3::x_axis(), r[0]);
        let m = Matrix4::new_translation(&(Vector3::from(self.translation_mm) + c))
            * rot.to_homogeneous()
            * Matrix4::new_translation(&-c);
        Transform::from_matrix(&m)
    }
}

/// The volume warp's value outside the source grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WarpVolumeParams {
    /// Value of resampled points outside the source, HU. Default −1000 (air).
    pub fill_hu: f64,
}

impl Default for WarpVolumeParams {
    fn default() -> Self {
        Self { fill_hu: -1000.0 }
    }
}

impl Declared for WarpVolumeParams {
    fn fields() -> Vec<Field> {
        vec![Field::float("fill_hu", -1e5, 1e5, "HU", "value outside the source")]
    }
}

#[cfg(test)]
mod decl_tests {
    use super::*;

    #[test]
    fn declared_fields_are_the_serde_fields() {
        for (keys, names) in [
            (crate::decl::defaults::<RigidMoveParams>(), RigidMoveParams::fields()),
            (crate::decl::defaults::<WarpVolumeParams>(), WarpVolumeParams::fields()),
        ] {
            let mut k: Vec<String> = keys.keys().cloned().collect();
            let mut n: Vec<String> = names.iter().map(|f| f.name.to_string()).collect();
            k.sort();
            n.sort();
            assert_eq!(k, n);
        }
        assert_eq!(WarpVolumeParams::default().fill_hu, -1000.0);
    }

    #[test]
    fn rigid_move_rotates_about_its_centre_then_translates() {
        assert_eq!(RigidMoveParams::default().transform().apply([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]);
        let p = RigidMoveParams {
            translation_mm: [0.0, -5.0, 0.0],
            rotation_deg: [0.0, 0.0, 90.0],
            center_mm: [1.0, 0.0, 0.0],
        };
        let t = p.transform();
        // The centre only translates; (2, 0, 0) turns about it by 90° about z to (1, 1, 0).
        let c = t.apply([1.0, 0.0, 0.0]);
        let q = t.apply([2.0, 0.0, 0.0]);
        for (a, b) in c.iter().zip([1.0, -5.0, 0.0]) {
            assert!((a - b).abs() < 1e-12);
        }
        for (a, b) in q.iter().zip([1.0, -4.0, 0.0]) {
            assert!((a - b).abs() < 1e-12);
        }
    }
}
