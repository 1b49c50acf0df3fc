//! Simulated cylindrical range scan of a CT volume (THESIS §3.2, thesis §5.2.2, Fig. 5.5).
//!
//! Per axial slice, Canny edges are found twice: on the slice clipped to a skin window (air/skin
//! edges) and clipped to a bone window (bone edges only, so the skin is never taken for bone).
//! Rays leave the cylinder axis at `n_angles` angles; marching inward from outside in sub-pixel
//! steps, the **skin** is the first crossing of `skin_threshold_hu` that lies on a skin edge
//! (refined by interpolating the crossing), and continuing inward the **skull** is the first
//! crossing of `bone_threshold_hu` on a bone edge; where no bone is found before
//! `min_radius_mm` (orbits, nasal cavity) the skull radius falls back to `min_radius_mm` and
//! `no_bone` is set. The result is two [`HeightField`](crate::HeightField)s on one (φ, z) grid,
//! so face and skull are registered by construction, plus [`heightfield_to_mesh`] for the
//! thesis's "trivial mesh" (§3.1) carrying the (φ, z) chart and texture coordinates, and
//! [`smooth_heightfield`] for the thesis's local smoothing (§3.4) of rough regions.
//!
//! The Canny detector is hand-written ([`canny_edges`]: Gaussian, Sobel, non-maximum
//! suppression, hysteresis) because `imageproc` works on 8-bit images and pulls a large
//! dependency tree; ours works on f64 HU with anisotropic pixel spacing.
//!
//! Known limits: cavities (nostrils, ears) and surfaces parallel to the rays are not
//! representable in a height field; a ray that starts inside tissue (object cut by the image
//! border) finds no skin (NaN).

mod canny;
mod mesh;
mod params;
mod preview;
mod range_image;
mod scan;
mod smooth;
mod spikes;

pub use self::canny::canny_edges;
pub use self::mesh::{heightfield_to_mesh, HeightFieldMeshParams};
pub use self::params::{RangeScanNodeParams, RangeScanParams};
pub use self::preview::{render_mesh_front, write_heightfield_png16, write_shaded_heightfield_png};
pub use self::range_image::{read_range_image, RangeImageParams, ReadRangeImageParams};
pub use self::scan::{range_scan, tissue_centroid_xy, RangeScan};
pub use self::smooth::{smooth_heightfield, HeightFieldSmoothParams};
pub use self::spikes::reject_spikes;

#[cfg(test)]
pub(crate) mod tests;
