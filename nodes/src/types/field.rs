//! Per-node vector fields (displacements in mm) and prescribed displacement sets.

use serde::{Deserialize, Serialize};

/// One vector per point, e.g. nodal displacements of a prism mesh.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VectorField {
    /// Where each vector sits, mm.
    pub positions_mm: Vec<[f64; 3]>,
    /// The vectors, mm.
    pub vectors_mm: Vec<[f64; 3]>,
}

/// Prescribed displacement components on mesh nodes (Dirichlet conditions).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Prescribed {
    /// (node, component 0..=2, value in mm), sorted by (node, component), unique.
    pub components: Vec<(u32, u8, f64)>,
}

impl Prescribed {
    /// Merges `other` into `self`; `other` wins where both prescribe the same component.
    pub fn merge(&mut self, other: &Prescribed) {
        let mut map: std::collections::BTreeMap<(u32, u8), f64> =
            self.components.iter().map(|&(n, c, v)| ((n, c), v)).collect();
        for &(n, c, v) in &other.components {
            map.insert((n, c), v);
        }
        self.components = map.into_iter().map(|((n, c), v)| (n, c, v)).collect();
    }
}
