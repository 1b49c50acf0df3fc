//! Picking landmark positions by name.

use crate::{Error, Landmarks, Result};

/// Positions of the landmarks called `names`, in that order.
pub fn pick_points(landmarks: &Landmarks, names: &[String]) -> Result<Vec<[f64; 3]>> {
    names
        .iter()
        .map(|n| {
            landmarks.get(n).ok_or_else(|| {
                Error::invalid(format!(
                    "landmark '{n}' missing from the set (have: {}); add it or drop it from the names list",
                    landmarks.names().join(", ")
                ))
            })
        })
        .collect()
}

/// Corresponding point lists from two landmark sets.
#[derive(Clone, Debug, PartialEq)]
pub struct PairedPoints {
    /// Landmark names, one per pair.
    pub names: Vec<String>,
    /// Positions in the source set (mm).
    pub source_mm: Vec<[f64; 3]>,
    /// Positions in the target set (mm).
    pub target_mm: Vec<[f64; 3]>,
}

/// Pairs landmarks by name; an empty `names` means every name present in both sets, in
/// source order.
pub fn paired_points(source: &Landmarks, target: &Landmarks, names: &[String]) -> Result<PairedPoints> {
    let names: Vec<String> = if names.is_empty() {
        source.points.iter().filter(|l| target.get(&l.name).is_some()).map(|l| l.name.clone()).collect()
    } else {
        names.to_vec()
    };
    let source_mm = pick_points(source, &names).map_err(|e| Error::invalid(format!("source landmarks: {e}")))?;
    let target_mm = pick_points(target, &names).map_err(|e| Error::invalid(format!("target landmarks: {e}")))?;
    Ok(PairedPoints { names, source_mm, target_mm })
}
