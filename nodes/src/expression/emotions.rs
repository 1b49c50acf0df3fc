//! Base emotions as weighted action units (Table 7.2, §19.6; arrow ② of Fig. 7.17).
//!
//! Percentages per standard FACS action unit. Table 7.2 is only partly recoverable: Fear is
//! high-confidence; Disgust and Sadness medium; Surprise, Anger and Happiness are the spec's
//! *probable* readings (low confidence; Happiness leaves out the two unplaced 10 % entries).
//! It is data, not code: load another table with [`parse_emotions`].
//! Files: `EmotionTable(emotions: [(name, action_units: {"au_name": percent})])`.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

use super::facs::FacsTable;
use crate::{Error, Result};

/// One base emotion: action-unit name → activation in percent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Emotion {
    /// Unique name, e.g. `happiness`.
    pub name: String,
    /// Action-unit name → percent in [0, 100].
    pub action_units: BTreeMap<String, f64>,
}

/// A set of base emotions with unique names.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EmotionTable {
    /// The emotions.
    pub emotions: Vec<Emotion>,
}

/// Action-unit weights of an emotion, split by whether the basis has the unit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EmotionWeights {
    /// (action-unit name, weight = percent/100 · intensity) for units the basis holds.
    pub weights: Vec<(String, f64)>,
    /// Units the emotion uses that the basis lacks (skipped).
    pub missing: Vec<String>,
}

impl EmotionTable {
    /// Rejects empty or duplicate names and percentages outside [0, 100].
    pub fn validate(&self) -> Result<()> {
        let mut seen = std::collections::BTreeSet::new();
        for e in &self.emotions {
            if e.name.is_empty() || !seen.insert(e.name.as_str()) {
                return Err(Error::invalid(format!("emotion name `{}` is empty or defined twice", e.name)));
            }
            if let Some((au, p)) = e.action_units.iter().find(|(_, p)| !(**p >= 0.0 && **p <= 100.0)) {
                return Err(Error::invalid(format!("emotion `{}`: {au} at {p} % must be in [0, 100]", e.name)));
            }
        }
        Ok(())
    }

    /// The emotion called `name`.
    pub fn get(&self, name: &str) -> Option<&Emotion> {
        self.emotions.iter().find(|e| e.name == name)
    }

    /// Names in order.
    pub fn names(&self) -> Vec<&str> {
        self.emotions.iter().map(|e| e.name.as_str()).collect()
    }
}

impl Emotion {
    /// Weights `pct/100 · intensity` of the units in `available` (the basis names), and the rest.
    pub fn weights(&self, available: &[String], intensity: f64) -> EmotionWeights {
        let mut out = EmotionWeights::default();
        for (au, pct) in &self.action_units {
            if available.iter().any(|a| a == au) {
                out.weights.push((au.clone(), pct / 100.0 * intensity));
            } else {
                out.missing.push(au.clone());
            }
        }
        out
    }
}

/// Parses and validates an emotion table.
pub fn parse_emotions(text: &str) -> Result<EmotionTable> {
    let t: EmotionTable = ron::from_str(text).map_err(|e| {
        Error::invalid(format!(
            "emotion table does not parse: {e} (expected EmotionTable(emotions: [(name, action_units: {{...}})]))"
        ))
    })?;
    t.validate()?;
    Ok(t)
}

/// The AU names of a FACS table keyed by standard number (for reading Table 7.2's columns).
fn name_of(facs: &FacsTable, number: u32, fallback: &str) -> String {
    facs.by_number(number).map_or_else(|| fallback.to_string(), |a| a.name.clone())
}

/// Table 7.2 (standard FACS columns) over the default FACS names.
pub fn default_emotions() -> EmotionTable {
    let facs = super::facs::default_facs();
    // Eye-region units the default FACS table lacks keep their FACS names.
    let extra = [(5, "upper_lid_raiser"), (6, "cheek_raiser"), (7, "lid_tightener")];
    let au = |n: u32| {
        let fallback = extra.iter().find(|e| e.0 == n).map_or("unknown", |e| e.1);
        name_of(&facs, n, fallback)
    };
    let rows: [(&str, &[(u32, f64)]); 6] = [
        ("surprise", &[(1, 40.0), (2, 30.0), (5, 60.0), (26, 60.0)]),
        ("fear", &[(1, 50.0), (2, 10.0), (4, 80.0), (5, 60.0), (15, 30.0), (20, 10.0), (26, 30.0)]),
        ("anger", &[(2, 30.0), (4, 60.0), (7, 50.0), (9, 20.0), (10, 10.0), (12, 15.0), (15, 30.0)]),
        ("disgust", &[(2, 60.0), (4, 40.0), (9, 20.0), (15, 60.0), (17, 30.0)]),
        ("sadness", &[(1, 40.0), (4, 50.0), (15, 40.0), (23, 20.0)]),
        ("happiness", &[(6, 65.0), (12, 70.0)]),
    ];
    EmotionTable {
        emotions: rows
            .iter()
            .map(|(name, aus)| Emotion {
                name: name.to_string(),
                action_units: aus.iter().map(|&(n, p)| (au(n), p)).collect(),
            })
            .collect(),
    }
}
