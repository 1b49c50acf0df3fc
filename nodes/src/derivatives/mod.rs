//! Nodal derivative estimation for the C¹ surface elements (thesis §4.4; THESIS.md §6).
//!
//! The C¹ elements carry, per skin node, the position $x$ and its parametric derivatives
//! $\partial x/\partial u$, $\partial x/\partial v$ with $(u, v) = (\varphi, z)$, the cylinder chart
//! ([`crate::TriMesh::chart`], φ in rad, z in mm). Two estimators:
//!
//! * [`heightfield_derivatives`]: central differences on the regular scan grid (eq. 4.64), used
//!   in production **before decimation**; surviving vertices keep theirs (store them on the mesh
//!   with [`MeshDerivatives::attach_to`], which [`crate::decimate`] carries along).
//! * [`one_ring_derivatives`]: least squares over each vertex's one-ring of an unstructured mesh
//!   (eq. 4.68–4.70).
//!
//! Units: $\partial x/\partial\varphi$ in mm/rad, $\partial x/\partial z$ dimensionless (mm/mm).

mod grid;
mod one_ring;

pub use self::grid::{
    heightfield_derivatives, mesh_derivatives_from_heightfield, GridDerivativeParams, HeightFieldDerivatives,
};
pub use self::one_ring::{one_ring_derivatives, OneRingParams};

use crate::{Error, Result, TriMesh};
use serde::{Deserialize, Serialize};

/// Attribute names for the x, y, z components of ∂x/∂φ (mm/rad) on a [`TriMesh`].
pub const DPOS_DPHI_ATTRS: [&str; 3] = ["dpos_dphi_x_mm_per_rad", "dpos_dphi_y_mm_per_rad", "dpos_dphi_z_mm_per_rad"];
/// Attribute names for the x, y, z components of ∂x/∂z (mm/mm) on a [`TriMesh`].
pub const DPOS_DZ_ATTRS: [&str; 3] = ["dpos_dz_x", "dpos_dz_y", "dpos_dz_z"];

/// Position derivatives with respect to the chart, one entry per mesh vertex.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeshDerivatives {
    /// ∂x/∂φ per vertex (mm/rad).
    pub dpos_dphi_mm_per_rad: Vec<[f64; 3]>,
    /// ∂x/∂z per vertex (mm/mm).
    pub dpos_dz: Vec<[f64; 3]>,
}

impl MeshDerivatives {
    /// Stores the six components as named per-vertex attributes ([`DPOS_DPHI_ATTRS`],
    /// [`DPOS_DZ_ATTRS`]) so they survive decimation.
    pub fn attach_to(&self, mesh: &mut TriMesh) -> Result<()> {
        let n = mesh.n_vertices();
        if self.dpos_dphi_mm_per_rad.len() != n || self.dpos_dz.len() != n {
            return Err(Error::invalid(format!(
                "derivatives have {} / {} entries for a mesh of {n} vertices",
                self.dpos_dphi_mm_per_rad.len(),
                self.dpos_dz.len()
            )));
        }
        for k in 0..3 {
            mesh.attributes.insert(DPOS_DPHI_ATTRS[k].into(), self.dpos_dphi_mm_per_rad.iter().map(|d| d[k]).collect());
            mesh.attributes.insert(DPOS_DZ_ATTRS[k].into(), self.dpos_dz.iter().map(|d| d[k]).collect());
        }
        Ok(())
    }

    /// Reads the derivatives back from a mesh's attributes; `None` if any of the six is absent.
    pub fn from_attributes(mesh: &TriMesh) -> Option<Self> {
        let get = |names: [&str; 3]| -> Option<Vec<[f64; 3]>> {
            let cols: Vec<&Vec<f64>> = names.iter().map(|n| mesh.attributes.get(*n)).collect::<Option<_>>()?;
            Some((0..cols[0].len()).map(|i| [cols[0][i], cols[1][i], cols[2][i]]).collect())
        };
        Some(Self { dpos_dphi_mm_per_rad: get(DPOS_DPHI_ATTRS)?, dpos_dz: get(DPOS_DZ_ATTRS)? })
    }
}

#[cfg(test)]
mod tests;
