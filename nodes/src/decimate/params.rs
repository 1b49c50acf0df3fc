//! Parameters of the decimation node.

use serde::{Deserialize, Serialize};

use super::DecimateParams;
use crate::decl::{Declared, Field};

/// The decimation node's parameters: the angle criterion, iteration limit, boundary removal
/// and target count (the rest of [`DecimateParams`] at its defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DecimateNodeParams {
    /// See [`DecimateParams::max_angle_rad`]. Default π/200.
    pub max_angle_rad: f64,
    /// See [`DecimateParams::max_iterations`]. Default 30.
    pub max_iterations: usize,
    /// See [`DecimateParams::remove_boundary`]. Default true.
    pub remove_boundary: bool,
    /// See [`DecimateParams::target_vertex_count`]. Default 0 (off).
    pub target_vertex_count: usize,
}

impl Default for DecimateNodeParams {
    fn default() -> Self {
        let d = DecimateParams::default();
        Self {
            max_angle_rad: d.max_angle_rad,
            max_iterations: d.max_iterations,
            remove_boundary: d.remove_boundary,
            target_vertex_count: d.target_vertex_count,
        }
    }
}

impl Declared for DecimateNodeParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::float("max_angle_rad", 0.0, std::f64::consts::FRAC_PI_2, "rad", "angle criterion (thesis: π/200)"),
            Field::int("max_iterations", 1, 1000, "", "iteration limit"),
            Field::bool("remove_boundary", "also remove vertices on straight boundary runs"),
            Field::int(
                "target_vertex_count",
                0,
                i64::MAX,
                "",
                "relax the angle until this many vertices remain (0 = off)",
            ),
        ]
    }
}

impl DecimateNodeParams {
    /// The decimation parameters.
    pub fn decimate(&self) -> DecimateParams {
        DecimateParams {
            max_angle_rad: self.max_angle_rad,
            max_iterations: self.max_iterations,
            remove_boundary: self.remove_boundary,
            target_vertex_count: self.target_vertex_count,
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn declared_fields_are_the_serde_fields_and_defaults_are_decimate_params() {
        let mut keys: Vec<String> = crate::decl::defaults::<DecimateNodeParams>().keys().cloned().collect();
        let mut names: Vec<String> = DecimateNodeParams::fields().iter().map(|f| f.name.to_string()).collect();
        keys.sort();
        names.sort();
        assert_eq!(keys, names);
        assert_eq!(DecimateNodeParams::default().decimate(), DecimateParams::default());
    }
}
