//! Named anatomical landmarks (positions in mm).

use serde::{Deserialize, Serialize};

/// One named landmark.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Landmark {
    /// Name, e.g. "nasion", "pogonion", "i_point".
    pub name: String,
    /// Position in mm (patient LPS).
    pub position_mm: [f64; 3],
}

/// An ordered set of landmarks with unique names.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Landmarks {
    /// The landmarks in file order.
    pub points: Vec<Landmark>,
}

impl Landmarks {
    /// Position of the landmark called `name`.
    pub fn get(&self, name: &str) -> Option<[f64; 3]> {
        self.points.iter().find(|l| l.name == name).map(|l| l.position_mm)
    }
    /// Adds or replaces a landmark.
    pub fn set(&mut self, name: &str, position_mm: [f64; 3]) {
        match self.points.iter_mut().find(|l| l.name == name) {
            Some(l) => l.position_mm = position_mm,
            None => self.points.push(Landmark { name: name.to_string(), position_mm }),
        }
    }
    /// Names in order.
    pub fn names(&self) -> Vec<&str> {
        self.points.iter().map(|l| l.name.as_str()).collect()
    }
}
