//! Orienting a face scan's triangles outward from a vertical cylinder axis: the prism builder
//! needs the skin counter-clockwise seen from outside, and scanners write either winding.

use crate::decl::{Declared, Field};
use crate::{Error, Result, TriMesh};
use serde::{Deserialize, Serialize};

/// Area-weighted mean of `n̂ · r̂` over the triangles: the unit normal (from the winding)
/// against the horizontal direction from the axis through `axis_xy_mm` to the centroid; +1 for
/// a cylinder wound outward, −1 inward. Triangles on the axis or without area count nothing.
pub fn outward_score(mesh: &TriMesh, axis_xy_mm: [f64; 2]) -> Result<f64> {
    if axis_xy_mm.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid(format!("axis_xy_mm {axis_xy_mm:?} must be finite")));
    }
    let n = mesh.positions.len();
    if let Some(t) = mesh.triangles.iter().find(|t| t.iter().any(|&i| i as usize >= n)) {
        return Err(Error::invalid(format!("triangle {t:?} references a vertex beyond the {n} vertices")));
    }
    let (mut sum, mut area) = (0.0, 0.0);
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
        let (u, v) = ([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
        // Twice the area times the unit normal.
        let cr = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
        let r = [(a[0] + b[0] + c[0]) / 3.0 - axis_xy_mm[0], (a[1] + b[1] + c[1]) / 3.0 - axis_xy_mm[1]];
        let rn = r[0].hypot(r[1]);
        let a2 = (cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]).sqrt();
        if rn > 1e-12 && a2.is_finite() {
            sum += (cr[0] * r[0] + cr[1] * r[1]) / rn;
            area += a2;
        }
    }
    if area <= 0.0 || !area.is_finite() {
        return Err(Error::invalid(
            "the mesh has no triangle with area off the axis, so its orientation cannot be judged",
        ));
    }
    Ok(sum / area)
}

/// The mesh with every triangle's winding reversed (and normals negated) when it faces the axis
/// on the whole (score < 0, see [`outward_score`]); returns it and whether it was flipped. The
/// decision is global, so a consistently wound mesh stays consistent (concave spots such as
/// the sides of the nose keep their local inward tilt).
pub fn orient_outward(mesh: &TriMesh, axis_xy_mm: [f64; 2]) -> Result<(TriMesh, bool)> {
    let flip = outward_score(mesh, axis_xy_mm)? < 0.0;
    let mut out = mesh.clone();
    if flip {
        out.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        if let Some(n) = &mut out.normals {
            n.iter_mut().for_each(|v| *v = v.map(|x| -x));
        }
    }
    Ok((out, flip))
}

/// Parameters of orienting a mesh outward: the cylinder axis when no height field gives it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrientOutwardParams {
    /// Cylinder axis (x, y), mm. Default (0, 0).
    pub axis_xy_mm: [f64; 2],
}

impl Declared for OrientOutwardParams {
    fn fields() -> Vec<Field> {
        vec![Field::floats("axis_xy_mm", 2, -1e4, 1e4, "mm", "cylinder axis (x, y) when `grid` is not connected")]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A half cylinder of radius `r` about (ax, ay), wound outward unless `inward`.
    fn half_cylinder(r: f64, ax: f64, ay: f64, inward: bool) -> TriMesh {
        let (n_phi, n_z) = (16, 4);
        let mut pos = vec![];
        for k in 0..n_z {
            for j in 0..n_phi {
                let phi = -1.5 + 3.0 * j as f64 / (n_phi - 1) as f64;
                pos.push([ax + r * phi.sin(), ay - r * phi.cos(), 10.0 * k as f64]);
            }
        }
        let mut tris = vec![];
        for k in 0..n_z - 1 {
            for j in 0..n_phi - 1 {
                let v = (k * n_phi + j) as u32;
                let (a, b, c, d) = (v, v + 1, v + n_phi as u32, v + 1 + n_phi as u32);
                // Outward (−y at φ = 0) is counter-clockwise for (a, b, d) seen from outside.
                let (t1, t2) = ([a, b, d], [a, d, c]);
                if inward {
                    tris.push([t1[0], t1[2], t1[1]]);
                    tris.push([t2[0], t2[2], t2[1]]);
                } else {
                    tris.push(t1);
                    tris.push(t2);
                }
            }
        }
        TriMesh::new(pos, tris)
    }

    #[test]
    fn the_score_is_plus_one_outward_and_minus_one_inward_on_a_cylinder() {
        // Each facet's normal is radial at the facet's mid angle; a triangle has two corners
        // on one column and one on the other (Δφ = 0.2 rad apart), so its centroid's direction
        // is atan(tan(Δφ/2) / 3) off the mid angle, and every triangle scores that cosine.
        let expect = ((0.1f64).tan() / 3.0).atan().cos();
        let out = outward_score(&half_cylinder(50.0, 3.0, -7.0, false), [3.0, -7.0]).unwrap();
        let inw = outward_score(&half_cylinder(50.0, 3.0, -7.0, true), [3.0, -7.0]).unwrap();
        assert!((out - expect).abs() < 1e-12, "{out} vs {expect}");
        assert!((inw + expect).abs() < 1e-12, "{inw} vs {}", -expect);
    }

    #[test]
    fn an_inward_mesh_is_flipped_and_an_outward_one_kept() {
        let good = half_cylinder(40.0, 0.0, 0.0, false);
        let bad = half_cylinder(40.0, 0.0, 0.0, true);
        let (kept, flipped) = orient_outward(&good, [0.0, 0.0]).unwrap();
        assert!(!flipped);
        assert_eq!(kept, good);
        let (fixed, flipped) = orient_outward(&bad, [0.0, 0.0]).unwrap();
        assert!(flipped);
        assert_eq!(fixed.positions, bad.positions);
        assert!(outward_score(&fixed, [0.0, 0.0]).unwrap() > 0.99);
        // Every triangle of the flipped mesh equals the outward mesh's up to rotation.
        for (f, g) in fixed.triangles.iter().zip(&good.triangles) {
            let rot = |t: &[u32; 3], k: usize| [t[k], t[(k + 1) % 3], t[(k + 2) % 3]];
            assert!((0..3).any(|k| rot(f, k) == *g), "{f:?} vs {g:?}");
        }
    }

    #[test]
    fn bad_input_is_refused() {
        let m = half_cylinder(40.0, 0.0, 0.0, false);
        assert!(orient_outward(&m, [f64::NAN, 0.0]).is_err());
        let empty = TriMesh::new(vec![], vec![]);
        assert!(orient_outward(&empty, [0.0, 0.0]).is_err());
        let broken = TriMesh::new(vec![[0.0; 3]], vec![[0, 1, 2]]);
        assert!(outward_score(&broken, [0.0, 0.0]).is_err());
    }
}
