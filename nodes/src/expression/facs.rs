//! FACS action units (Table 7.1, §19.5) as muscle activations (arrow ① of Fig. 7.17).
//!
//! Action units are keyed by **name** (the thesis's Table 7.1 numbers are shifted by one from
//! AU19 on); `number` is the standard FACS number. The default table holds the units whose
//! muscles the default set models ([`super::default_set`]), the eye region included: AU5 upper
//! lid raiser (levator palpebrae), AU6 cheek raiser and AU7 lid tightener (orbicularis oculi,
//! orbital and palpebral rings). The skin over the eye stands in for the lids: the model has no
//! separate lid or fissure. AU26/27 are jaw rotations (§19.4), not muscles. Files: `FacsTable(action_units: [(name, number, muscles: {"m": a}, jaw_deg)])`.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

use super::muscles::{MuscleSet, MUSCLES_DOC};
use crate::decl::{Declared, Field};
use crate::{Error, Result};

/// One action unit: activations `a_j ∈ [0, 1]` of named muscles, plus an optional jaw opening.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ActionUnit {
    /// Unique snake_case name, e.g. `lip_corner_puller`.
    pub name: String,
    /// Standard FACS number (1..=99), e.g. 12.
    pub number: u32,
    /// Muscle name → activation in [0, 1].
    #[serde(default)]
    pub muscles: BTreeMap<String, f64>,
    /// Jaw rotation about the condylar axis in degrees, [0, 45]; 0 = none. Positive opens.
    #[serde(default)]
    pub jaw_deg: f64,
}

/// A set of action units with unique names and numbers.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FacsTable {
    /// The action units.
    pub action_units: Vec<ActionUnit>,
}

impl FacsTable {
    /// Rejects bad names, activations outside [0, 1], jaw angles outside [0, 45]°, empty units
    /// and duplicate names or numbers.
    pub fn validate(&self) -> Result<()> {
        let (mut names, mut numbers) = (std::collections::BTreeSet::new(), std::collections::BTreeSet::new());
        for au in &self.action_units {
            let n = &au.name;
            if n.is_empty() || !n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(Error::invalid(format!("action unit name `{n}` must be non-empty snake_case")));
            }
            if !(1..=99).contains(&au.number) {
                return Err(Error::invalid(format!("action unit `{n}`: number {} must be in 1..=99", au.number)));
            }
            if let Some((m, a)) = au.muscles.iter().find(|(_, a)| !(**a >= 0.0 && **a <= 1.0)) {
                return Err(Error::invalid(format!("action unit `{n}`: activation {a} of `{m}` must be in [0, 1]")));
            }
            if !(au.jaw_deg >= 0.0 && au.jaw_deg <= 45.0) {
                return Err(Error::invalid(format!("action unit `{n}`: jaw_deg {} must be in [0, 45]", au.jaw_deg)));
            }
            if au.muscles.is_empty() && au.jaw_deg == 0.0 {
                return Err(Error::invalid(format!("action unit `{n}` activates no muscle and no jaw rotation")));
            }
            if !names.insert(n.as_str()) || !numbers.insert(au.number) {
                return Err(Error::invalid(format!("action unit `{n}` (AU{}) is defined twice", au.number)));
            }
        }
        Ok(())
    }

    /// Checks that every activated muscle is in `set`.
    pub fn check_muscles(&self, set: &MuscleSet) -> Result<()> {
        for au in &self.action_units {
            if let Some(m) = au.muscles.keys().find(|m| set.get(m).is_none()) {
                return Err(Error::invalid(format!(
                    "action unit `{}` activates muscle `{m}`, which the muscle set does not define",
                    au.name
                )));
            }
        }
        Ok(())
    }

    /// The unit called `name`.
    pub fn get(&self, name: &str) -> Option<&ActionUnit> {
        self.action_units.iter().find(|a| a.name == name)
    }

    /// The unit with standard FACS number `number`.
    pub fn by_number(&self, number: u32) -> Option<&ActionUnit> {
        self.action_units.iter().find(|a| a.number == number)
    }
}

/// Parses and validates a FACS table.
pub fn parse_facs(text: &str) -> Result<FacsTable> {
    let t: FacsTable = ron::from_str(text).map_err(|e| {
        Error::invalid(format!(
            "FACS table does not parse: {e} (expected FacsTable(action_units: [(name, number, muscles, jaw_deg)]))"
        ))
    })?;
    t.validate()?;
    Ok(t)
}

fn bilateral(base: &str) -> Vec<(String, f64)> {
    vec![(format!("{base}_l"), 1.0), (format!("{base}_r"), 1.0)]
}

/// The default action units over the default muscle set (Table 7.1, standard FACS numbers).
pub fn default_facs() -> FacsTable {
    let mut aus = vec![];
    let mut add = |name: &str, number: u32, muscles: Vec<(String, f64)>, jaw_deg: f64| {
        aus.push(ActionUnit { name: name.into(), number, muscles: muscles.into_iter().collect(), jaw_deg })
    };
    add("inner_brow_raiser", 1, bilateral("frontalis_medial"), 0.0);
    add("outer_brow_raiser", 2, bilateral("frontalis_lateral"), 0.0);
    let mut lowerer = bilateral("corrugator");
    lowerer.push(("procerus".into(), 1.0)); // depressor glabellae
    add("brow_lowerer", 4, lowerer, 0.0);
    add("upper_lid_raiser", 5, bilateral("levator_palpebrae"), 0.0);
    add("cheek_raiser", 6, bilateral("orbicularis_oculi_orbital"), 0.0);
    add("lid_tightener", 7, bilateral("orbicularis_oculi_palpebral"), 0.0);
    add("nose_wrinkler", 9, bilateral("levator_labii_alaeque_nasi"), 0.0);
    add("upper_lip_raiser", 10, bilateral("levator_labii_superioris"), 0.0);
    add("nasolabial_deepener", 11, bilateral("zygomaticus_minor"), 0.0);
    add("lip_corner_puller", 12, bilateral("zygomaticus_major"), 0.0);
    add("cheek_puffer", 13, bilateral("levator_anguli_oris"), 0.0); // caninus
    add("dimpler", 14, bilateral("buccinator"), 0.0);
    add("lip_corner_depressor", 15, bilateral("depressor_anguli_oris"), 0.0); // triangularis
    add("lower_lip_depressor", 16, bilateral("depressor_labii_inferioris"), 0.0);
    add("chin_raiser", 17, vec![("mentalis".into(), 1.0)], 0.0);
    add("lip_stretcher", 20, bilateral("risorius"), 0.0);
    add("lip_tightener", 23, vec![("orbicularis_oris".into(), 1.0)], 0.0);
    add("jaw_drop", 26, vec![], 5.0);
    add("mouth_stretch", 27, vec![], 12.0);
    FacsTable { action_units: aus }
}

/// Doc of the `facs` field of the finite-element action-unit basis.
const FACS_DOC: &str = "action units FacsTable(action_units: [(name, number, muscles: {muscle: activation 0..1}, jaw_deg 0..45)]); default: Table 7.1 over the default muscles, with jaw_drop (AU26, 5°) and mouth_stretch (AU27, 12°)";

/// Parameters of the finite-element action-unit basis (one field per unit of `facs`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionUnitBasisParams {
    /// The muscle set; empty means the phantom's default muscles from the landmarks.
    pub muscles: MuscleSet,
    /// The action units. Default [`default_facs`].
    pub facs: FacsTable,
    /// "displacement" (Cholesky, ν < 0.5) or "mixed" (u–p, LU, up to ν = 0.5).
    pub formulation: String,
}

impl Default for ActionUnitBasisParams {
    fn default() -> Self {
        Self { muscles: MuscleSet::default(), facs: default_facs(), formulation: "displacement".into() }
    }
}

impl Declared for ActionUnitBasisParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::record::<MuscleSet>("muscles", "MuscleSet", MUSCLES_DOC),
            Field::record::<FacsTable>("facs", "FacsTable", FACS_DOC),
            Field::choice(
                "formulation",
                &["displacement", "mixed"],
                "displacement-only (Cholesky, ν < 0.5) or mixed u–p (LU, up to ν = 0.5)",
            ),
        ]
    }
}
