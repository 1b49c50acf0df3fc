//! Skull masks on a face mesh that was not built on the mask's (φ, z) grid (a laser scan
//! projected radially onto a template CT, §5.3.3): each skull-side node takes the mask value of
//! its nearest grid sample. The §10.1 lookup of [`crate::surgery::nodes_in_mask`] needs
//! every node on a grid ray, which only meshes built from the same range scan satisfy.

use crate::decl::{Declared, Field};
use crate::{Error, HeightField, Result};
use serde::{Deserialize, Serialize};

fn check_grid(grid: &HeightField) -> Result<()> {
    let steps_ok = grid.dphi_rad.is_finite() && grid.dphi_rad != 0.0 && grid.dz_mm.is_finite() && grid.dz_mm != 0.0;
    let origin_ok =
        grid.phi0_rad.is_finite() && grid.z0_mm.is_finite() && grid.axis_xy_mm.iter().all(|v| v.is_finite());
    if grid.n_phi == 0 || grid.n_z == 0 || !steps_ok || !origin_ok {
        return Err(Error::invalid(format!(
            "height-field grid {} × {} with steps ({}, {}) and origin ({}, {}) is not usable: give a RangeScan height field",
            grid.n_phi, grid.n_z, grid.dphi_rad, grid.dz_mm, grid.phi0_rad, grid.z0_mm
        )));
    }
    Ok(())
}

/// The grid sample `(a, s)` nearest to a world point in (φ, z), or `None` when the point lies
/// more than half a step beyond the grid's first or last sample in φ or z.
pub fn nearest_sample(grid: &HeightField, p: [f64; 3]) -> Option<(usize, usize)> {
    let (phi, z, _) = grid.chart_of(p);
    let n = grid.n_phi as f64;
    let mut ta = (phi - grid.phi0_rad) / grid.dphi_rad;
    let period = std::f64::consts::TAU / grid.dphi_rad.abs();
    if (n * grid.dphi_rad).abs() >= std::f64::consts::TAU - 1e-9 {
        ta = ta.rem_euclid(period);
        if ta >= n - 0.5 {
            ta -= period;
        }
    } else {
        // atan2 is in (−π, π]; a grid may start below −π or end above π.
        for k in [-1.0, 1.0] {
            if !(-0.5..n - 0.5).contains(&ta) && (-0.5..n - 0.5).contains(&(ta + k * period)) {
                ta += k * period;
            }
        }
    }
    let ts = (z - grid.z0_mm) / grid.dz_mm;
    let inside = |t: f64, n: usize| (-0.5..n as f64 - 0.5).contains(&t);
    if !inside(ta, grid.n_phi) || !inside(ts, grid.n_z) {
        return None;
    }
    let a = (ta.round().max(0.0) as usize).min(grid.n_phi - 1);
    let s = (ts.round().max(0.0) as usize).min(grid.n_z - 1);
    Some((a, s))
}

/// The nodes among `ids` (positions `nodes`, mm) whose nearest grid sample is set in `mask`
/// (`n_phi × n_z`, φ fastest); nodes off the grid are not in it.
pub fn nodes_in_mask_nearest(nodes: &[[f64; 3]], ids: &[u32], grid: &HeightField, mask: &[bool]) -> Result<Vec<u32>> {
    check_grid(grid)?;
    if mask.len() != grid.n_phi * grid.n_z {
        return Err(Error::invalid(format!(
            "mask has {} samples for a {} × {} grid",
            mask.len(),
            grid.n_phi,
            grid.n_z
        )));
    }
    let mut out = vec![];
    for &n in ids {
        let p = *nodes
            .get(n as usize)
            .ok_or_else(|| Error::invalid(format!("node {n} is past the {} nodes", nodes.len())))?;
        if p.iter().any(|v| !v.is_finite()) {
            return Err(Error::invalid(format!("node {n} has a non-finite position {p:?}")));
        }
        if let Some((a, s)) = nearest_sample(grid, p) {
            if mask[a + grid.n_phi * s] {
                out.push(n);
            }
        }
    }
    Ok(out)
}

/// Which side of a prism mesh's nodes to hold.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeSide {
    /// The skull-side (bottom) nodes.
    #[default]
    Bottom,
    /// The skin-side (top) nodes.
    Top,
}

impl NodeSide {
    /// The declared name ("bottom", "top").
    pub fn name(self) -> &'static str {
        match self {
            NodeSide::Bottom => "bottom",
            NodeSide::Top => "top",
        }
    }
}

/// Parameters of holding the nodes whose nearest grid sample lies in a mask.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoldMaskedParams {
    /// Skull-side or skin-side nodes. Default bottom.
    pub select: NodeSide,
    /// Nodes this close to the axis stay free, mm. Default 0, range [0, 500].
    pub free_within_radius_mm: f64,
    /// Hold only nodes at or above this height (LPS z), mm. Default −1e4.
    pub z_min_mm: f64,
    /// Hold only nodes at or below this height, mm. Default 1e4.
    pub z_max_mm: f64,
}

impl Default for HoldMaskedParams {
    fn default() -> Self {
        Self { select: NodeSide::Bottom, free_within_radius_mm: 0.0, z_min_mm: -1e4, z_max_mm: 1e4 }
    }
}

impl HoldMaskedParams {
    /// A label of the held set from the parameters (for messages naming prescribed sets),
    /// e.g. "HoldMasked (bottom, z ≤ 145 mm)": the node's name must not enter its outputs.
    pub fn label(&self) -> String {
        let d = Self::default();
        let mut parts = vec![self.select.name().to_string()];
        if self.free_within_radius_mm != d.free_within_radius_mm {
            parts.push(format!("free within {} mm", self.free_within_radius_mm));
        }
        if self.z_min_mm != d.z_min_mm {
            parts.push(format!("z ≥ {} mm", self.z_min_mm));
        }
        if self.z_max_mm != d.z_max_mm {
            parts.push(format!("z ≤ {} mm", self.z_max_mm));
        }
        format!("HoldMasked ({})", parts.join(", "))
    }
}

impl Declared for HoldMaskedParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::choice("select", &["bottom", "top"], "skull-side or skin-side nodes"),
            Field::float(
                "free_within_radius_mm",
                0.0,
                500.0,
                "mm",
                "leave nodes this close to the axis free: just above ProjectToSkull's min_radius_mm frees its no-bone fallback points",
            ),
            Field::float("z_min_mm", -1e4, 1e4, "mm", "hold only nodes at or above this height (LPS z)"),
            Field::float(
                "z_max_mm",
                -1e4,
                1e4,
                "mm",
                "hold only nodes at or below this height, e.g. below the brows so the forehead slides",
            ),
        ]
    }

    /// `z_min_mm ≤ z_max_mm`.
    fn validate(&self) -> Result<()> {
        if self.z_min_mm > self.z_max_mm {
            return Err(Error::invalid(format!(
                "`z_max_mm` = {} is below z_min_mm = {}",
                self.z_max_mm, self.z_min_mm
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 8 angles from −70° in 20° steps, 5 rows from z = 10 in 4 mm steps, axis at (2, −3).
    fn grid() -> HeightField {
        HeightField {
            n_phi: 8,
            n_z: 5,
            phi0_rad: (-70f64).to_radians(),
            dphi_rad: 20f64.to_radians(),
            z0_mm: 10.0,
            dz_mm: 4.0,
            axis_xy_mm: [2.0, -3.0],
            r_mm: vec![50.0; 40],
        }
    }

    /// The point at angle `phi_deg`, height `z` and radius `r` about the grid's axis.
    fn at(phi_deg: f64, z: f64, r: f64) -> [f64; 3] {
        let p = phi_deg.to_radians();
        [2.0 + r * p.sin(), -3.0 - r * p.cos(), z]
    }

    #[test]
    fn points_between_rays_take_the_nearest_sample_at_any_radius() {
        let g = grid();
        // Sample (a, s) sits at φ = −70 + 20a degrees, z = 10 + 4s.
        assert_eq!(nearest_sample(&g, at(-70.0, 10.0, 60.0)), Some((0, 0)));
        assert_eq!(nearest_sample(&g, at(-1.0, 17.9, 33.0)), Some((3, 2))); // −10° is 9° away, +10° 11°
        assert_eq!(nearest_sample(&g, at(1.0, 18.1, 80.0)), Some((4, 2)));
        assert_eq!(nearest_sample(&g, at(79.0, 27.9, 5.0)), Some((7, 4))); // within half a step past the last
        assert_eq!(nearest_sample(&g, at(81.0, 20.0, 50.0)), None);
        assert_eq!(nearest_sample(&g, at(0.0, 7.9, 50.0)), None);
        assert_eq!(nearest_sample(&g, at(0.0, 28.1, 50.0)), None);
        assert_eq!(nearest_sample(&g, at(180.0, 20.0, 50.0)), None);
    }

    #[test]
    fn a_full_circle_grid_wraps_across_minus_pi() {
        let g = HeightField {
            n_phi: 36,
            phi0_rad: -std::f64::consts::PI,
            dphi_rad: 10f64.to_radians(),
            r_mm: vec![1.0; 180],
            ..grid()
        };
        // 178° is 2° from the first sample (−180°), 8° from the last (170°).
        assert_eq!(nearest_sample(&g, at(178.0, 10.0, 50.0)), Some((0, 0)));
        assert_eq!(nearest_sample(&g, at(174.0, 10.0, 50.0)), Some((35, 0)));
    }

    #[test]
    fn nodes_take_their_nearest_samples_mask_value() {
        let g = grid();
        let mut mask = vec![false; 40];
        mask[3 + 8 * 2] = true; // φ = −10°, z = 18
        let nodes = [at(-12.0, 17.0, 40.0), at(-1.0, 19.5, 70.0), at(1.0, 18.0, 40.0), at(-10.0, 30.0, 40.0)];
        let got = nodes_in_mask_nearest(&nodes, &[0, 1, 2, 3], &g, &mask).unwrap();
        assert_eq!(got, vec![0, 1]);
        assert!(nodes_in_mask_nearest(&nodes, &[4], &g, &mask).is_err());
        assert!(nodes_in_mask_nearest(&nodes, &[0], &g, &mask[..39]).is_err());
        assert!(nodes_in_mask_nearest(&[[f64::NAN; 3]], &[0], &g, &mask).is_err());
        let bad = HeightField { dz_mm: 0.0, ..grid() };
        assert!(nodes_in_mask_nearest(&nodes, &[0], &bad, &mask).is_err());
    }

    #[test]
    fn hold_params_refuse_an_empty_height_slab_and_name_the_choices() {
        let ok = HoldMaskedParams { z_min_mm: 10.0, z_max_mm: 10.0, ..Default::default() };
        assert!(ok.validate().is_ok());
        let bad = HoldMaskedParams { z_min_mm: 20.0, z_max_mm: 10.0, ..Default::default() };
        let msg = bad.validate().unwrap_err().to_string();
        assert!(msg.contains("`z_max_mm` = 10 is below z_min_mm = 20"), "{msg}");
        let crate::decl::FieldKind::Choice(names) = HoldMaskedParams::fields()[0].kind.clone() else {
            panic!("choice")
        };
        for n in names {
            let s: NodeSide = serde_json::from_value(serde_json::json!(n)).expect("each choice is a variant");
            assert_eq!(s.name(), *n);
        }
        let p = HoldMaskedParams { free_within_radius_mm: 25.5, z_max_mm: 145.0, ..Default::default() };
        assert_eq!(p.label(), "HoldMasked (bottom, free within 25.5 mm, z ≤ 145 mm)");
    }
}
