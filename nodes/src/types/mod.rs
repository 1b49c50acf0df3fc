//! Vocabulary types shared by every algorithm (units: mm, HU, Pa).

mod field;
mod heightfield;
mod landmarks;
mod mesh;
pub mod pod;
mod table;
mod transform;
mod volume;

pub use self::field::{Prescribed, VectorField};
pub use self::heightfield::HeightField;
pub use self::landmarks::{Landmark, Landmarks};
pub use self::mesh::TriMesh;
pub use self::table::{Cell, Table};
pub use self::transform::Transform;
pub use self::volume::{LabelVolume, Volume, VoxelData};
