//! Skull masks on a face mesh that was not built on the mask's (φ, z) grid (a laser scan
//! projected radially onto a template CT, §5.3.3): each skull-side node takes the mask value of
//! its nearest grid sample. The §10.1 lookup of [`crate::surgery::nodes_in_mask`] needs
//! every node on a grid ray, which only meshes built from the same range scan satisfy.

use crate::{Error, HeightField, Result};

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
}
