//! Homogeneous 4×4 transforms in mm, named `target_from_source`.

use nalgebra::{Matrix4, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// An affine map `target_from_source` acting on column vectors (x, y, z, 1) in mm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Row-major 4×4 matrix; the last row is (0, 0, 0, 1).
    pub matrix: [[f64; 4]; 4],
    /// Where the transform came from, for error messages (e.g. the plan rows behind a bone
    /// segment's move and their file lines); `None` for computed transforms. (No
    /// `skip_serializing_if`: the cache stores values with bincode, which needs every field.)
    #[serde(default)]
    pub label: Option<String>,
}

impl Default for Transform {
    fn default() -> Self {
        Self::identity()
    }
}

impl Transform {
    /// The identity.
    pub fn identity() -> Self {
        Self::from_matrix(&Matrix4::identity())
    }
    /// From a nalgebra matrix.
    pub fn from_matrix(m: &Matrix4<f64>) -> Self {
        let mut matrix = [[0.0; 4]; 4];
        for (r, row) in matrix.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = m[(r, c)];
            }
        }
        Self { matrix, label: None }
    }
    /// As a nalgebra matrix.
    pub fn to_matrix(&self) -> Matrix4<f64> {
        Matrix4::from_fn(|r, c| self.matrix[r][c])
    }
    /// A pure translation by `t` mm.
    pub fn translation(t: [f64; 3]) -> Self {
        Self::from_matrix(&Matrix4::new_translation(&Vector3::from(t)))
    }
    /// Applies the map to a point.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let q = self.to_matrix().transform_point(&Point3::from(p));
        [q.x, q.y, q.z]
    }
    /// `self ∘ other`: first `other`, then `self`.
    pub fn compose(&self, other: &Transform) -> Transform {
        Self::from_matrix(&(self.to_matrix() * other.to_matrix()))
    }
    /// The inverse, if the linear part is invertible.
    pub fn inverse(&self) -> Option<Transform> {
        self.to_matrix().try_inverse().map(|m| Self::from_matrix(&m))
    }
}
