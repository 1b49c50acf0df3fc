//! Vertex masks for ICP from boxes on the cylindrical (φ, z) chart: the unaltered regions of a
//! face (forehead, eyes, nose, ears) that registration to a post-operative surface may use.

use crate::{Error, Result, TriMesh};
use serde::{Deserialize, Serialize};

/// A box on the cylindrical chart: φ (degrees; 0 = straight ahead, −y; positive towards the
/// patient's left, +x) and z (mm, LPS superior).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ChartBox {
    /// φ range [min, max] in degrees, within [−180, 180], min ≤ max.
    pub phi_deg: (f64, f64),
    /// z range [min, max] in mm, min ≤ max.
    pub z_mm: (f64, f64),
}

/// Which vertices take part: those inside any `keep` box (every vertex when `keep` is empty)
/// and inside no `drop` box.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ChartMask {
    /// Regions to use (unaltered anatomy). Default empty = everywhere.
    pub keep: Vec<ChartBox>,
    /// Regions to leave out (the operated region), applied after `keep`. Default empty.
    pub drop: Vec<ChartBox>,
}

impl ChartMask {
    /// True when the mask lets every vertex through.
    pub fn is_all(&self) -> bool {
        self.keep.is_empty() && self.drop.is_empty()
    }
    /// Every box must be finite with min ≤ max and φ within [−180°, 180°].
    pub fn validate(&self) -> Result<()> {
        for (what, b) in self.keep.iter().map(|b| ("keep", b)).chain(self.drop.iter().map(|b| ("drop", b))) {
            let (p, z) = (b.phi_deg, b.z_mm);
            let finite = [p.0, p.1, z.0, z.1].iter().all(|x| x.is_finite());
            if !finite || p.0 > p.1 || z.0 > z.1 || p.0 < -180.0 || p.1 > 180.0 {
                return Err(Error::invalid(format!(
                    "{what} box phi_deg {p:?}, z_mm {z:?}: each range is (min, max) with min ≤ max, φ within [−180, 180]°"
                )));
            }
        }
        Ok(())
    }
    /// The mask for `mesh`'s vertices. φ and z come from the mesh's (φ, z) chart when it has one
    /// (range-scan meshes), else from the positions about the vertical axis through `axis_xy_mm`
    /// (φ = atan2(x − x₀, −(y − y₀)), the height-field convention). Errors when no vertex passes.
    pub fn vertices(&self, mesh: &TriMesh, axis_xy_mm: [f64; 2]) -> Result<Vec<bool>> {
        self.validate()?;
        let inside = |b: &ChartBox, phi_deg: f64, z: f64| {
            (b.phi_deg.0..=b.phi_deg.1).contains(&phi_deg) && (b.z_mm.0..=b.z_mm.1).contains(&z)
        };
        let chart: Vec<(f64, f64)> = match &mesh.chart {
            Some(c) if c.len() == mesh.n_vertices() => {
                c.iter().map(|&[phi, z]| (wrap_deg(phi.to_degrees()), z)).collect()
            }
            _ => mesh
                .positions
                .iter()
                .map(|p| ((p[0] - axis_xy_mm[0]).atan2(-(p[1] - axis_xy_mm[1])).to_degrees(), p[2]))
                .collect(),
        };
        let mask: Vec<bool> = chart
            .iter()
            .map(|&(phi, z)| {
                (self.keep.is_empty() || self.keep.iter().any(|b| inside(b, phi, z)))
                    && !self.drop.iter().any(|b| inside(b, phi, z))
            })
            .collect();
        if !mask.iter().any(|&m| m) {
            return Err(Error::invalid(format!(
                "the ICP mask keeps none of the {} vertices; check the keep/drop boxes against the mesh's φ (deg) and z (mm) range",
                mesh.n_vertices()
            )));
        }
        Ok(mask)
    }
}

/// An angle in degrees wrapped to (−180, 180].
fn wrap_deg(a: f64) -> f64 {
    let w = (a + 180.0).rem_euclid(360.0) - 180.0;
    if w == -180.0 {
        180.0
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keep_and_drop_boxes_select_vertices() {
        // Points at φ = 0°, 90°, −90° (x = sin φ, y = −cos φ) and two heights.
        let pts = vec![[0.0, -50.0, 10.0], [50.0, 0.0, 10.0], [-50.0, 0.0, 10.0], [0.0, -50.0, -40.0]];
        let mesh = TriMesh::new(pts, vec![[0, 1, 2]]);
        let m = ChartMask {
            keep: vec![ChartBox { phi_deg: (-100.0, 100.0), z_mm: (-60.0, 60.0) }],
            drop: vec![ChartBox { phi_deg: (-30.0, 30.0), z_mm: (-60.0, -20.0) }],
        };
        assert_eq!(m.vertices(&mesh, [0.0, 0.0]).unwrap(), vec![true, true, true, false]);
        let only_left = ChartMask { keep: vec![ChartBox { phi_deg: (45.0, 135.0), z_mm: (0.0, 20.0) }], drop: vec![] };
        assert_eq!(only_left.vertices(&mesh, [0.0, 0.0]).unwrap(), vec![false, true, false, false]);
        assert!(ChartMask::default().vertices(&mesh, [0.0, 0.0]).unwrap().iter().all(|&b| b));
        let none = ChartMask { keep: vec![ChartBox { phi_deg: (170.0, 180.0), z_mm: (0.0, 1.0) }], drop: vec![] };
        assert!(none.vertices(&mesh, [0.0, 0.0]).unwrap_err().to_string().contains("keeps none"));
        let bad = ChartMask { keep: vec![ChartBox { phi_deg: (10.0, -10.0), z_mm: (0.0, 1.0) }], drop: vec![] };
        assert!(bad.validate().unwrap_err().to_string().contains("min ≤ max"));
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert_eq!(wrap_deg(270.0), -90.0);
    }
}
