//! Iso-surface extraction from voxel volumes (THESIS §3.3): the face (air/skin threshold) and
//! skull (bone threshold) surfaces.
//!
//! **Default: marching cubes** with a face-consistent case table generated in code (see
//! `cubes.rs`): watertight and edge-manifold, with marching cubes' triangle counts, parallel
//! over slabs of z-layers (the output does not depend on the number of threads).
//!
//! **Option: marching tetrahedra** on the Freudenthal (Kuhn) decomposition of every voxel cube
//! into six tetrahedra around the main diagonal. Each tetrahedron is cut by the zero set of the
//! linear interpolant of its four corner values, so the output is the exact level set of one
//! continuous piecewise-linear field. That makes it topologically consistent (no ambiguous
//! faces, unlike the Lorensen–Cline tables, which need the asymptotic decider or the
//! 33-case variant to avoid holes), watertight on closed objects and edge-manifold by
//! construction, with no 256-case table to get wrong. The cost is about twice as many
//! triangles as marching cubes, some of them thin (run Taubin smoothing or decimation after).
//! Output vertices are welded: one per cut lattice edge (axis, face-diagonal or body-diagonal).
//!
//! Orientation: triangles are counter-clockwise seen from outside, where *inside* is
//! `value ≥ iso_value_hu`; vertex normals point outwards (−∇f interpolated along the cut edge).
//!
//! See also: [`crate::mesh_ops`] (components, smoothing, checks), [`crate::rangescan`] (the
//! thesis's manifold alternative for face and skull).

mod cubes;
mod extract;
mod grid;
mod params;

pub use self::extract::{isosurface, isosurface_labels};
pub use self::params::{IsoMethod, IsoParams, IsoSurfaceParams};

#[cfg(test)]
mod tests;
