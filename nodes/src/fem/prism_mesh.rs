//! The trivariate tissue mesh: one layer (or more) of 6-node prisms between skull and skin.
//!
//! ```text
//!   top (skin)      3 ───── 5          local node order of `prisms[e]`:
//!                   │ \   / │            0, 1, 2  bottom (skull) triangle
//!                   │  4    │            3, 4, 5  top (skin) triangle; node 3 + i lies above i
//!   bottom (skull)  0 ───── 2          reference coordinates (r, s, ζ): ζ = 0 bottom, ζ = 1 top
//!                     \   /            (the thesis's q = 1 − ζ, q = 0 at the skin)
//!                       1
//! ```
//!
//! A prism may have up to two collapsed vertical edges (`prisms[e][i] == prisms[e][i + 3]`): the
//! crack-free layer transitions of [`super::layered_prisms`]. P6 on such a prism is a pyramid
//! (one collapsed edge) or exactly the linear tetrahedron (two).
//!
//! Units: node positions in mm, Young's modulus in Pa (converted to MPa = N/mm² internally, so
//! stiffness is in N/mm, forces in N and pressures in MPa).

use crate::{Error, Result};

/// A prism mesh with per-prism isotropic material.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PrismMesh {
    /// Node positions in mm.
    #[serde(with = "crate::types::pod::vec")]
    pub nodes: Vec<[f64; 3]>,
    /// Prisms: `0..3` bottom (skull) triangle, `3..6` top (skin) triangle, `3 + i` above `i`
    /// (equal to `i` on a collapsed vertical edge).
    #[serde(with = "crate::types::pod::vec")]
    pub prisms: Vec<[u32; 6]>,
    /// Young's modulus per prism in Pa (> 0).
    #[serde(with = "crate::types::pod::vec")]
    pub youngs_modulus_pa: Vec<f64>,
    /// Poisson's ratio per prism, in [0, 0.5].
    #[serde(with = "crate::types::pod::vec")]
    pub poisson_ratio: Vec<f64>,
}

impl PrismMesh {
    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Number of prisms.
    pub fn n_prisms(&self) -> usize {
        self.prisms.len()
    }

    /// Checks sizes, indices, finiteness, material ranges, and that repeated nodes are at most two
    /// collapsed vertical edges.
    pub fn validate(&self) -> Result<()> {
        let Self { nodes, prisms, youngs_modulus_pa, poisson_ratio } = self;
        if prisms.is_empty() {
            return Err(Error::invalid("prism mesh has no prisms"));
        }
        if youngs_modulus_pa.len() != prisms.len() || poisson_ratio.len() != prisms.len() {
            return Err(Error::invalid(format!(
                "prism mesh has {} prisms but {} Young's moduli and {} Poisson ratios; give one of each per prism",
                prisms.len(),
                youngs_modulus_pa.len(),
                poisson_ratio.len()
            )));
        }
        if let Some(i) = nodes.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
            return Err(Error::invalid(format!("node {i} has a non-finite coordinate {:?}", nodes[i])));
        }
        for (e, p) in prisms.iter().enumerate() {
            if let Some(bad) = p.iter().find(|&&n| n as usize >= nodes.len()) {
                return Err(Error::invalid(format!(
                    "prism {e} references node {bad}, but the mesh has {} nodes",
                    nodes.len()
                )));
            }
            // A collapsed vertical edge (p[i] == p[i + 3]) is the layer-transition element of
            // `layered_prisms` (a pyramid, or a tetrahedron with two collapsed edges); any other
            // repeat would fold the prism onto itself.
            let mut collapsed = 0;
            for i in 0..6 {
                for j in i + 1..6 {
                    if p[i] == p[j] {
                        if j != i + 3 {
                            return Err(Error::invalid(format!(
                                "prism {e} repeats node {} at local positions {i} and {j}; only a vertical \
                                 edge (positions i and i + 3) may collapse",
                                p[i]
                            )));
                        }
                        collapsed += 1;
                    }
                }
            }
            if collapsed > 2 {
                return Err(Error::invalid(format!(
                    "prism {e} has all three vertical edges collapsed (zero volume); drop it"
                )));
            }
        }
        for (e, (&y, &nu)) in youngs_modulus_pa.iter().zip(poisson_ratio).enumerate() {
            if !(y > 0.0 && y.is_finite()) {
                return Err(Error::invalid(format!("prism {e}: Young's modulus {y} Pa must be finite and > 0")));
            }
            if !(0.0..=0.5).contains(&nu) {
                return Err(Error::invalid(format!("prism {e}: Poisson ratio {nu} must lie in [0, 0.5]")));
            }
        }
        Ok(())
    }
}
