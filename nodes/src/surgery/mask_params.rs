//! Parameters of the mask nodes: height-field images to paint on, the phantom's default masks,
//! painted masks read back, and the prescribed displacements of the nodes inside a mask.

use crate::decl::{Declared, Field};
use crate::phantom::PhantomParams;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Grey levels of a height-field image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeightFieldPngStyle {
    /// The radius range mapped to 1..=255 (NaN = 0), [`write_heightfield_png8`](super::write_heightfield_png8).
    #[default]
    Depth,
    /// A Lambert-lit relief.
    Shaded,
}

/// Where the face (and skull) height-field images go and how they are drawn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeightFieldPngParams {
    /// The face image.
    pub face_path: PathBuf,
    /// The skull image (written when a skull is given).
    pub skull_path: PathBuf,
    /// Grey levels.
    pub style: HeightFieldPngStyle,
}

impl Default for HeightFieldPngParams {
    fn default() -> Self {
        Self {
            face_path: PathBuf::from("../out/face_r8.png"),
            skull_path: PathBuf::from("../out/skull_r8.png"),
            style: HeightFieldPngStyle::Depth,
        }
    }
}

impl Declared for HeightFieldPngParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::out_file("face_path", "face image"),
            Field::out_file("skull_path", "skull image (when `skull` is connected)"),
            Field::choice("style", &["depth", "shaded"], "grey levels: radius, or shaded relief"),
        ]
    }
}

/// The folder for the phantom's mask PNGs and the phantom's deformity parameters (as on the
/// phantom itself; the rest of [`PhantomParams`] keeps its defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhantomMasksParams {
    /// Folder for the mask PNGs.
    pub out_dir: PathBuf,
    /// [`PhantomParams::mandibular_retrusion_mm`].
    pub mandibular_retrusion_mm: f64,
    /// [`PhantomParams::maxillary_retrusion_mm`].
    pub maxillary_retrusion_mm: f64,
    /// [`PhantomParams::short_face_mm`].
    pub short_face_mm: f64,
    /// [`PhantomParams::chin_deviation_mm`].
    pub chin_deviation_mm: f64,
}

impl Default for PhantomMasksParams {
    fn default() -> Self {
        let d = PhantomParams::default();
        Self {
            out_dir: PathBuf::from("masks"),
            mandibular_retrusion_mm: d.mandibular_retrusion_mm,
            maxillary_retrusion_mm: d.maxillary_retrusion_mm,
            short_face_mm: d.short_face_mm,
            chin_deviation_mm: d.chin_deviation_mm,
        }
    }
}

impl PhantomMasksParams {
    /// The phantom these masks are of: the deformity parameters, the rest default.
    pub fn phantom(&self) -> PhantomParams {
        PhantomParams {
            mandibular_retrusion_mm: self.mandibular_retrusion_mm,
            maxillary_retrusion_mm: self.maxillary_retrusion_mm,
            short_face_mm: self.short_face_mm,
            chin_deviation_mm: self.chin_deviation_mm,
            ..Default::default()
        }
    }
}

impl Declared for PhantomMasksParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::out_file("out_dir", "folder for the mask PNGs"),
            Field::float("mandibular_retrusion_mm", -10.0, 20.0, "mm", "as on HeadPhantom"),
            Field::float("maxillary_retrusion_mm", -10.0, 15.0, "mm", "as on HeadPhantom"),
            Field::float("short_face_mm", -10.0, 12.0, "mm", "as on HeadPhantom"),
            Field::float("chin_deviation_mm", -15.0, 15.0, "mm", "as on HeadPhantom"),
        ]
    }
}

/// The displacement given to the nodes inside a mask.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MaskMode {
    /// u = 0.
    #[default]
    Fixed,
    /// u = T·x − x for a rigid bone move T.
    Transform,
}

impl MaskMode {
    /// The declared name.
    pub fn name(self) -> &'static str {
        match self {
            MaskMode::Fixed => "fixed",
            MaskMode::Transform => "transform",
        }
    }
}

/// Which side of a prism mesh a mask selects nodes on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MaskSelect {
    /// The skull-side (bottom) nodes.
    #[default]
    Bottom,
    /// The skin-side (top) nodes.
    Top,
}

impl MaskSelect {
    /// The declared name.
    pub fn name(self) -> &'static str {
        match self {
            MaskSelect::Bottom => "bottom",
            MaskSelect::Top => "top",
        }
    }
}

/// Prescribed displacements on the prism-mesh nodes inside a skull mask: the mask (a painted PNG,
/// or else a mask given on the grid), the displacement, the side, and the free bands.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrescribeMaskedParams {
    /// A painted mask PNG, `n_phi × n_z`; `None` = the mask comes on the grid instead.
    pub mask: Option<PathBuf>,
    /// Zero displacement, or a rigid move's.
    pub mode: MaskMode,
    /// Skull-side or skin-side nodes.
    pub select: MaskSelect,
    /// Erode the mask by this many grid samples (4-neighbourhood) first.
    pub erode_samples: usize,
    /// Nodes this close to the axis (mm) stay free; 0 = none.
    pub free_within_radius_mm: f64,
}

impl PrescribeMaskedParams {
    /// How the prescribed set is named in messages: mode and side, e.g. `fixed bottom`.
    pub fn label(&self) -> String {
        format!("{} {}", self.mode.name(), self.select.name())
    }
}

impl Declared for PrescribeMaskedParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::in_file("mask", "painted mask PNG, n_phi × n_z (omit to use the `mask` input)").optional(),
            Field::choice("mode", &["fixed", "transform"], "zero displacement, or the transform's"),
            Field::choice("select", &["bottom", "top"], "skull-side or skin-side nodes"),
            Field::int(
                "erode_samples",
                0,
                32,
                "samples",
                "shrink the mask by this many grid samples (4-neighbourhood) first: a free band along the cut, where bone segments part and the tissue over the osteotomy is not held",
            ),
            Field::float(
                "free_within_radius_mm",
                0.0,
                500.0,
                "mm",
                "leave nodes this close to the axis free (e.g. just above PrismsFromScan's no-bone fallback radius); on a ProjectToSkull mesh connect `projected_skull` instead",
            ),
        ]
    }
}

/// A painted mask PNG to read onto a height field's grid.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaskFromPngParams {
    /// The PNG, `n_phi × n_z` pixels.
    pub path: PathBuf,
}

impl Declared for MaskFromPngParams {
    fn fields() -> Vec<Field> {
        vec![Field::in_file("path", "the painted PNG, n_phi × n_z pixels (grey, RGB or RGBA)")]
    }
}
