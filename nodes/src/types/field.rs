//! Per-node vector fields (displacements in mm) and prescribed displacement sets.

use serde::{Deserialize, Serialize};

/// One vector per point, e.g. nodal displacements of a prism mesh.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VectorField {
    /// Where each vector sits, mm.
    #[serde(with = "crate::types::pod::vec")]
    pub positions_mm: Vec<[f64; 3]>,
    /// The vectors, mm.
    #[serde(with = "crate::types::pod::vec")]
    pub vectors_mm: Vec<[f64; 3]>,
}

impl VectorField {
    /// The vector at the point nearest `q` (the first of equally near ones) and that distance, mm;
    /// `None` for an empty field.
    pub fn nearest(&self, q: [f64; 3]) -> Option<([f64; 3], f64)> {
        self.positions_mm
            .iter()
            .zip(&self.vectors_mm)
            .map(|(p, u)| (*u, (0..3).map(|c| (p[c] - q[c]).powi(2)).sum::<f64>()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(u, d2)| (u, d2.sqrt()))
    }
}

/// Prescribed displacement components on mesh nodes (Dirichlet conditions).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Prescribed {
    /// (node, component 0..=2, value in mm), sorted by (node, component), unique.
    pub components: Vec<(u32, u8, f64)>,
    /// Where the values came from: (source name, e.g. the graph node and its plan move; its
    /// nodes, sorted). Lets a failed solve name the bone move behind an inverted element.
    pub sources: Vec<(String, Vec<u32>)>,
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
        let overridden: std::collections::BTreeSet<u32> =
            other.sources.iter().flat_map(|(_, n)| n.iter().copied()).collect();
        for (_, nodes) in &mut self.sources {
            nodes.retain(|n| !overridden.contains(n));
        }
        self.sources.retain(|(_, n)| !n.is_empty());
        self.sources.extend(other.sources.iter().cloned());
    }

    /// Names of the sources that prescribe any of `nodes`, with how many of them each moves.
    pub fn sources_of(&self, nodes: &[u32]) -> Vec<(String, usize)> {
        self.sources
            .iter()
            .map(|(name, ns)| (name.clone(), nodes.iter().filter(|n| ns.binary_search(n).is_ok()).count()))
            .filter(|(_, k)| *k > 0)
            .collect()
    }
}
