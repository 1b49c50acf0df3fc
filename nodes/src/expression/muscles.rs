//! The muscle file: one central fibre per muscle (§19.1, §19.2) in RON.
//!
//! ```ron
//! MuscleSet(
//!     muscles: [
//!         (
//!             name: "zygomaticus_major_l",      // unique, snake_case; suffix _l / _r = patient side
//!             kind: Linear,                     // or Sphincter(semi_axes_mm: (26.0, 12.0))
//!             skull_mm: (52.0, -48.0, -20.0),   // m^b: attachment on the skull (origin), mm LPS
//!             skin_mm: (24.0, -80.0, -63.0),    // m^s: attachment at the facial surface, mm LPS
//!             width_mm: 10.0,                   // ω: latitudinal support, mm, > 0
//!             shape_k: 1.0,                     // k: longitudinal shape constant (eq. 7.8), > 0
//!             stress_pa: 40.0,                  // peak surface traction at activation 1, Pa, ≥ 0
//!         ),
//!     ],
//! )
//! ```
//!
//! A **linear** muscle pulls the skin within its zone of influence (longitudinal position
//! `ε ∈ (0, 1)` between the attachments, latitudinal distance `γ < ω`) toward the skull
//! attachment, eqs. 7.1–7.9. A **sphincter** (impl. choice after Waters 1987; the thesis has only
//! linear muscles) is an ellipse centred at `skin_mm` in the plane normal to
//! `skin_mm − skull_mm`, with semi-axes `semi_axes_mm` (first along the patient's left–right axis
//! projected into that plane); it pulls skin toward the centre, weighted by `Θ(e)` of the
//! elliptical radius `e` and by `Ψ` of the distance from the plane with width `ω`.
//! The traction is `stress_pa · Θ · Ψ` (Pa); nodal forces follow by integration over the skin
//! ([`crate::expression::force`]).

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::decl::{Declared, Field};
use crate::{Error, Result};

/// Largest accepted coordinate magnitude (mm) and width/semi-axis (mm).
const MAX_MM: f64 = 1e4;
/// Largest accepted peak traction (Pa): far above muscle stresses (~3·10⁵ Pa).
const MAX_STRESS_PA: f64 = 1e7;

/// How a muscle pulls.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub enum MuscleKind {
    /// A linear muscle: one central fibre from the skull to the skin attachment (eqs. 7.1–7.9).
    Linear,
    /// A sphincter (orbicularis oris, oculi): an ellipse pulling toward its centre.
    Sphincter {
        /// Semi-axes (mm, > 0): first along the left–right axis, second across it.
        semi_axes_mm: [f64; 2],
    },
}

/// One muscle's central fibre and constants.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Muscle {
    /// Unique name (e.g. `zygomaticus_major_l`; `_l` = patient left, +x).
    pub name: String,
    /// Linear or sphincter.
    pub kind: MuscleKind,
    /// Skull attachment `m^b` (mm, LPS); for a sphincter it sets the depth axis.
    pub skull_mm: [f64; 3],
    /// Skin attachment `m^s` (mm, LPS); for a sphincter the ellipse centre.
    pub skin_mm: [f64; 3],
    /// Width `ω` (mm, in (0, 10⁴]): latitudinal support of the raised cosine Ψ (eq. 7.9).
    pub width_mm: f64,
    /// Longitudinal shape constant `k` (dimensionless, in (0, 100]): `Θ(ε) = sin(πε)^k` (eq. 7.8,
    /// reconstructed); k > 1 narrows, k < 1 widens the weight.
    pub shape_k: f64,
    /// Peak surface traction at activation 1 (Pa, in [0, 10⁷]), where Θ = Ψ = 1.
    pub stress_pa: f64,
}

/// A set of muscles with unique names.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MuscleSet {
    /// The muscles, in file order.
    pub muscles: Vec<Muscle>,
}

impl Muscle {
    /// Rejects non-finite or out-of-range values and degenerate fibres.
    pub fn validate(&self) -> Result<()> {
        let n = &self.name;
        if n.is_empty() || !n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(Error::invalid(format!("muscle name `{n}` must be non-empty snake_case (letters, digits, _)")));
        }
        for (what, p) in [("skull_mm", self.skull_mm), ("skin_mm", self.skin_mm)] {
            if p.iter().any(|x| !(x.is_finite() && x.abs() <= MAX_MM)) {
                return Err(Error::invalid(format!(
                    "muscle `{n}`: {what} {p:?} must be finite and within ±{MAX_MM} mm"
                )));
            }
        }
        let len = super::v3::norm(super::v3::sub(self.skin_mm, self.skull_mm));
        if !(len > 1e-3) {
            return Err(Error::invalid(format!(
                "muscle `{n}`: skull and skin attachments coincide ({len} mm apart); separate them"
            )));
        }
        if !(self.width_mm > 0.0 && self.width_mm <= MAX_MM) {
            return Err(Error::invalid(format!("muscle `{n}`: width_mm {} must be in (0, {MAX_MM}]", self.width_mm)));
        }
        if !(self.shape_k > 0.0 && self.shape_k <= 100.0) {
            return Err(Error::invalid(format!("muscle `{n}`: shape_k {} must be in (0, 100]", self.shape_k)));
        }
        if !(self.stress_pa >= 0.0 && self.stress_pa <= MAX_STRESS_PA) {
            return Err(Error::invalid(format!(
                "muscle `{n}`: stress_pa {} must be in [0, {MAX_STRESS_PA}]",
                self.stress_pa
            )));
        }
        if let MuscleKind::Sphincter { semi_axes_mm } = self.kind {
            if semi_axes_mm.iter().any(|a| !(*a > 0.0 && *a <= MAX_MM)) {
                return Err(Error::invalid(format!(
                    "muscle `{n}`: sphincter semi_axes_mm {semi_axes_mm:?} must each be in (0, {MAX_MM}]"
                )));
            }
        }
        Ok(())
    }
}

impl MuscleSet {
    /// Validates every muscle and rejects duplicate names.
    pub fn validate(&self) -> Result<()> {
        let mut seen = std::collections::BTreeSet::new();
        for m in &self.muscles {
            m.validate()?;
            if !seen.insert(m.name.as_str()) {
                return Err(Error::invalid(format!("muscle `{}` is defined twice; names must be unique", m.name)));
            }
        }
        Ok(())
    }

    /// The muscle called `name`.
    pub fn get(&self, name: &str) -> Option<&Muscle> {
        self.muscles.iter().find(|m| m.name == name)
    }

    /// Pretty RON text of the set (what [`parse_muscles`] reads).
    pub fn to_ron(&self) -> String {
        let cfg = ron::ser::PrettyConfig::new().depth_limit(3).struct_names(true);
        ron::ser::to_string_pretty(self, cfg).expect("muscle sets serialise")
    }
}

/// Parses and validates a muscle file's text.
pub fn parse_muscles(text: &str) -> Result<MuscleSet> {
    let set: MuscleSet = ron::from_str(text).map_err(|e| {
        Error::invalid(format!(
            "muscle file does not parse: {e} (expected MuscleSet(muscles: [(name, kind, skull_mm, skin_mm, width_mm, shape_k, stress_pa)]))"
        ))
    })?;
    set.validate()?;
    Ok(set)
}

/// Reads and validates a muscle file.
pub fn read_muscles(path: impl AsRef<Path>) -> Result<MuscleSet> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_muscles(&text).map_err(|e| Error::format(path, e.to_string()))
}

/// Parameters of the muscle-set node: the set (empty = the phantom's default set, placed from
/// landmarks by the caller) and where to also write it as a RON muscle file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MusclesParams {
    /// The muscle set; empty means the phantom's default muscles from the landmarks.
    pub muscles: MuscleSet,
    /// Also write the set here as a RON muscle file (`None` = don't).
    pub path: Option<std::path::PathBuf>,
}

/// Doc of the `muscles` field shared by the nodes that take a muscle set.
pub const MUSCLES_DOC: &str = "muscle file MuscleSet(muscles: [(name, kind, skull_mm, skin_mm, width_mm, shape_k, stress_pa)]) (mm, Pa), usually include(\"muscles_phantom.ron\"); default empty = the phantom's default 33 muscles placed from the `landmarks` input";

impl Declared for MusclesParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::record::<MuscleSet>("muscles", "MuscleSet", MUSCLES_DOC),
            Field::out_file(
                "path",
                "also write the set as a RON muscle file here, relative to the graph (left out = don't)",
            )
            .optional(),
        ]
    }
}
