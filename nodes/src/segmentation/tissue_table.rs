//! The tissue table: segmentation classes with their material parameters (RON file).
//!
//! The default is the thesis's Table 5.5 (spec §9.2), see [`TissueTable::thesis_default`] and
//! [`DEFAULT_TISSUE_TABLE_RON`].

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// How a tissue enters the mechanical model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub enum TissueRole {
    /// Soft tissue: gets interpolated E and ν, enters prism averages and spring sums.
    Deformable,
    /// Bone or metal: rigid (prescribed displacements / rigid spring ends); excluded from averages.
    Rigid,
    /// "Don't care" (air): excluded from averages and spring sums.
    Ignored,
}

/// One segmentation class.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Tissue {
    /// Unique name, referenced by training regions (e.g. "fat").
    pub name: String,
    /// Unique label value written to the label volume (0 = air/background by convention).
    pub label: u8,
    /// Mechanical role.
    pub role: TissueRole,
    /// Class centroid in HU used when no training region is given for this tissue.
    #[serde(default)]
    pub centroid_hu: Option<f64>,
    /// Young's modulus in Pa; required for `Deformable`, > 0.
    #[serde(default)]
    pub youngs_modulus_pa: Option<f64>,
    /// Poisson's ratio; required for `Deformable`, in (0, 0.5).
    #[serde(default)]
    pub poisson_ratio: Option<f64>,
    /// Spring stiffness of the bivariate model (unit not recoverable from the thesis); > 0.
    /// `None` for rigid (∞) and ignored tissues.
    #[serde(default)]
    pub spring_stiffness: Option<f64>,
}

/// The list of tissues used by segmentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TissueTable {
    /// Tissues, any order.
    pub tissues: Vec<Tissue>,
}

/// The thesis's Table 5.5 as a RON tissue table (the engine writes it to `graphs/tissues.ron`).
pub const DEFAULT_TISSUE_TABLE_RON: &str = r#"// Tissue table: segmentation classes and material parameters (Faceflow).
//
// Source: Koch 2001, Table 5.5 "material values from CT and assigned parameters" (spec §9.2).
// Fields:
//   name               unique name, used by training regions
//   label              value in the label volume (0 = air/background)
//   role               Deformable | Rigid (bone, metal) | Ignored ("d.c.", air)
//   centroid_hu        class centroid in HU, used when no training region is given.
//                      Table 5.5 prints scanner intensities (air 203, fat 1290, muscle 1246,
//                      bone 2730, metal 4150); stored here as HU = intensity - 1024. These suit
//                      the thesis's scanner only: give training regions for soft tissue.
//   youngs_modulus_pa  E in Pa. The thesis prints 140 without a unit; with prescribed bone
//                      displacements only ratios of E matter.
//   poisson_ratio      nu, 0 < nu < 0.5
//   spring_stiffness   bivariate-model spring stiffness (unit not given); none = infinite/d.c.
// Bone and metal E is printed "0" (likely an OCR rendering of infinity): they are rigid here.
// The thesis names a skin class but its row is not recoverable, so it is not listed.
(
    tissues: [
        (name: "air", label: 0, role: Ignored, centroid_hu: Some(-821.0)),
        (name: "fat", label: 1, role: Deformable, centroid_hu: Some(266.0),
            youngs_modulus_pa: Some(140.0), poisson_ratio: Some(0.45), spring_stiffness: Some(124.0)),
        (name: "muscle", label: 2, role: Deformable, centroid_hu: Some(222.0),
            youngs_modulus_pa: Some(140.0), poisson_ratio: Some(0.45), spring_stiffness: Some(120.0)),
        (name: "bone", label: 3, role: Rigid, centroid_hu: Some(1706.0)),
        (name: "metal", label: 4, role: Rigid, centroid_hu: Some(3126.0)),
    ],
)
"#;

impl TissueTable {
    /// Table 5.5 of the thesis (see [`DEFAULT_TISSUE_TABLE_RON`] for the provenance of each value).
    pub fn thesis_default() -> Self {
        let t = |name: &str, label, role, c: f64, mat: Option<(f64, f64, f64)>| Tissue {
            name: name.into(),
            label,
            role,
            centroid_hu: Some(c),
            youngs_modulus_pa: mat.map(|m| m.0),
            poisson_ratio: mat.map(|m| m.1),
            spring_stiffness: mat.map(|m| m.2),
        };
        // Table 5.5 intensities minus the 1024 scanner offset.
        TissueTable {
            tissues: vec![
                t("air", 0, TissueRole::Ignored, 203.0 - 1024.0, None),
                t("fat", 1, TissueRole::Deformable, 1290.0 - 1024.0, Some((140.0, 0.45, 124.0))),
                t("muscle", 2, TissueRole::Deformable, 1246.0 - 1024.0, Some((140.0, 0.45, 120.0))),
                t("bone", 3, TissueRole::Rigid, 2730.0 - 1024.0, None),
                t("metal", 4, TissueRole::Rigid, 4150.0 - 1024.0, None),
            ],
        }
    }

    /// Parses and validates a RON tissue table.
    pub fn from_ron_str(text: &str) -> Result<Self> {
        let t: TissueTable =
            ron::from_str(text).map_err(|e| Error::invalid(format!("tissue table is not valid RON: {e}")))?;
        t.validate()?;
        Ok(t)
    }

    /// Pretty RON text of this table (without the explanatory comments).
    pub fn to_ron_string(&self) -> Result<String> {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .map_err(|e| Error::invalid(format!("cannot serialise tissue table: {e}")))
    }

    /// The tissue with this name.
    pub fn by_name(&self, name: &str) -> Option<&Tissue> {
        self.tissues.iter().find(|t| t.name == name)
    }

    /// The tissue with this label.
    pub fn by_label(&self, label: u8) -> Option<&Tissue> {
        self.tissues.iter().find(|t| t.label == label)
    }

    /// Labels of the deformable tissues (those that get E and ν), increasing.
    pub fn deformable_labels(&self) -> Vec<u8> {
        let mut l: Vec<u8> =
            self.tissues.iter().filter(|t| t.role == TissueRole::Deformable).map(|t| t.label).collect();
        l.sort_unstable();
        l
    }

    /// Checks unique names and labels, and material values for deformable tissues.
    pub fn validate(&self) -> Result<()> {
        if self.tissues.is_empty() {
            return Err(Error::invalid("tissue table is empty; list at least two tissues"));
        }
        for (i, t) in self.tissues.iter().enumerate() {
            if t.name.trim().is_empty() {
                return Err(Error::invalid(format!("tissue #{i} has an empty name")));
            }
            if let Some(o) = self.tissues[..i].iter().find(|o| o.name == t.name || o.label == t.label) {
                return Err(Error::invalid(format!(
                    "tissues '{}' and '{}' share a name or label ({}); names and labels must be unique",
                    o.name, t.name, t.label
                )));
            }
            let finite = |v: Option<f64>| v.is_none_or(f64::is_finite);
            if !(finite(t.centroid_hu) && finite(t.youngs_modulus_pa) && finite(t.poisson_ratio)) {
                return Err(Error::invalid(format!("tissue '{}' has a non-finite value", t.name)));
            }
            if let Some(k) = t.spring_stiffness {
                if !(k.is_finite() && k > 0.0) {
                    return Err(Error::invalid(format!("tissue '{}': spring_stiffness must be > 0, got {k}", t.name)));
                }
            }
            if t.role == TissueRole::Deformable {
                match (t.youngs_modulus_pa, t.poisson_ratio) {
                    (Some(e), Some(nu)) if e > 0.0 && nu > 0.0 && nu < 0.5 => {}
                    (e, nu) => {
                        return Err(Error::invalid(format!(
                            "deformable tissue '{}' needs youngs_modulus_pa > 0 and 0 < poisson_ratio < 0.5, got {e:?} / {nu:?}",
                            t.name
                        )))
                    }
                }
            }
        }
        Ok(())
    }
}
