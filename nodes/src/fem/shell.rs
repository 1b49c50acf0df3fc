//! Prism shells between coaxial cylinders: the Lamé verification geometry, and a stand-in for
//! the skull-to-skin tissue layer (bottom = inner = skull side, top = outer = skin side).

use super::prism_mesh::PrismMesh;
use crate::decl::{Declared, Field};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Geometry and material of a cylindrical prism shell (axis = z through the origin).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CylinderShellParams {
    /// Inner radius, mm (> 0). Default 60.
    pub r_inner_mm: f64,
    /// Outer radius, mm (> r_inner_mm). Default 75.
    pub r_outer_mm: f64,
    /// Height, mm (> 0). Default 10.
    pub height_mm: f64,
    /// Angular divisions (≥ 3). Default 64.
    pub n_phi: usize,
    /// Radial prism layers (≥ 1). Default 4.
    pub n_layers: usize,
    /// Axial divisions (≥ 1). Default 1.
    pub n_z: usize,
    /// Young's modulus, Pa (> 0). Default 3000.
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio in [0, 0.5]. Default 0.45.
    pub poisson_ratio: f64,
}

impl Default for CylinderShellParams {
    fn default() -> Self {
        Self {
            r_inner_mm: 60.0,
            r_outer_mm: 75.0,
            height_mm: 10.0,
            n_phi: 64,
            n_layers: 4,
            n_z: 1,
            youngs_modulus_pa: 3000.0,
            poisson_ratio: 0.45,
        }
    }
}

impl Declared for CylinderShellParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::float("r_inner_mm", 1e-3, 1e4, "mm", "inner radius"),
            Field::float("r_outer_mm", 1e-3, 1e4, "mm", "outer radius"),
            Field::float("height_mm", 1e-3, 1e4, "mm", "height"),
            Field::int("n_phi", 3, 100_000, "", "angular divisions"),
            Field::int("n_layers", 1, 1000, "", "radial prism layers"),
            Field::int("n_z", 1, 10_000, "", "axial divisions"),
            Field::float("youngs_modulus_pa", 1e-6, 1e12, "Pa", "Young's modulus"),
            Field::float(
                "poisson_ratio",
                0.0,
                0.5,
                "",
                "Poisson's ratio (0.5 = incompressible: use the mixed formulation)",
            ),
        ]
    }
    /// The radii must nest (each field's own range is checked by the engine); the full check
    /// is the inherent [`CylinderShellParams::validate`], run when the shell is built.
    fn validate(&self) -> Result<()> {
        let (a, b) = (self.r_inner_mm, self.r_outer_mm);
        if b <= a {
            return Err(Error::invalid(format!("`r_outer_mm` = {b} must exceed r_inner_mm ({a})")));
        }
        CylinderShellParams::validate(self)
    }
}

impl CylinderShellParams {
    /// Rejects degenerate shells.
    pub fn validate(&self) -> Result<()> {
        let Self { r_inner_mm, r_outer_mm, height_mm, n_phi, n_layers, n_z, youngs_modulus_pa, poisson_ratio } = *self;
        if !(r_inner_mm > 0.0 && r_outer_mm > r_inner_mm && r_outer_mm.is_finite()) {
            return Err(Error::invalid(format!("need 0 < r_inner_mm < r_outer_mm, got {r_inner_mm} and {r_outer_mm}")));
        }
        if !(height_mm > 0.0 && height_mm.is_finite()) {
            return Err(Error::invalid(format!("height_mm must be positive, got {height_mm}")));
        }
        if n_phi < 3 || n_layers < 1 || n_z < 1 {
            return Err(Error::invalid(format!(
                "need n_phi ≥ 3, n_layers ≥ 1, n_z ≥ 1; got {n_phi}, {n_layers}, {n_z}"
            )));
        }
        let nodes = (n_phi as u64).saturating_mul(n_layers as u64 + 1).saturating_mul(n_z as u64 + 1);
        crate::limits::check_mesh_nodes(
            nodes,
            &format!("the shell (`n_phi` {n_phi} × {} × {})", n_layers + 1, n_z + 1),
        )?;
        if !(youngs_modulus_pa > 0.0 && youngs_modulus_pa.is_finite() && (0.0..=0.5).contains(&poisson_ratio)) {
            return Err(Error::invalid(format!(
                "need E > 0 and 0 ≤ ν ≤ 0.5, got E = {youngs_modulus_pa} Pa, ν = {poisson_ratio}"
            )));
        }
        Ok(())
    }
}

/// Builds the shell: node `(layer k, angle j, level l)`, two prisms per (φ, z) cell and layer,
/// each with its bottom triangle on the inner cylinder side.
pub fn cylinder_shell(p: &CylinderShellParams) -> Result<PrismMesh> {
    p.validate()?;
    let (n_phi, n_z) = (p.n_phi, p.n_z);
    let id = |k: usize, j: usize, l: usize| ((k * n_phi + j % n_phi) * (n_z + 1) + l) as u32;
    let mut nodes = Vec::with_capacity((p.n_layers + 1) * n_phi * (n_z + 1));
    for k in 0..=p.n_layers {
        let r = p.r_inner_mm + (p.r_outer_mm - p.r_inner_mm) * k as f64 / p.n_layers as f64;
        for j in 0..n_phi {
            let phi = 2.0 * std::f64::consts::PI * j as f64 / n_phi as f64;
            for l in 0..=n_z {
                nodes.push([r * phi.cos(), r * phi.sin(), p.height_mm * l as f64 / n_z as f64]);
            }
        }
    }
    let mut prisms = Vec::with_capacity(2 * p.n_layers * n_phi * n_z);
    for k in 0..p.n_layers {
        for j in 0..n_phi {
            for l in 0..n_z {
                for tri in [[(j, l), (j + 1, l), (j + 1, l + 1)], [(j, l), (j + 1, l + 1), (j, l + 1)]] {
                    let b = tri.map(|(a, z)| id(k, a, z));
                    let t = tri.map(|(a, z)| id(k + 1, a, z));
                    prisms.push([b[0], b[1], b[2], t[0], t[1], t[2]]);
                }
            }
        }
    }
    let n = prisms.len();
    Ok(PrismMesh {
        nodes,
        prisms,
        youngs_modulus_pa: vec![p.youngs_modulus_pa; n],
        poisson_ratio: vec![p.poisson_ratio; n],
    })
}

/// Nodes on no prism's top face (the innermost, skull-side surface) and on no prism's bottom
/// face (the outermost, skin-side surface), each sorted. Collapsed vertical edges are ignored.
pub fn bottom_and_top_nodes(mesh: &PrismMesh) -> (Vec<u32>, Vec<u32>) {
    let n = mesh.nodes.len();
    let (mut is_bottom, mut is_top) = (vec![false; n], vec![false; n]);
    for p in &mesh.prisms {
        // A collapsed vertical edge is neither a bottom nor a top face corner of its prism: its
        // node lies on the skull or skin only through the neighbouring full layers.
        for i in (0..3).filter(|&i| p[i] != p[i + 3]) {
            is_bottom[p[i] as usize] = true;
            is_top[p[i + 3] as usize] = true;
        }
    }
    let inner = (0..n as u32).filter(|&i| is_bottom[i as usize] && !is_top[i as usize]).collect();
    let outer = (0..n as u32).filter(|&i| is_top[i as usize] && !is_bottom[i as usize]).collect();
    (inner, outer)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_declaration_refuses_nested_radii_the_wrong_way_round() {
        assert!(Declared::validate(&CylinderShellParams::default()).is_ok());
        let bad = CylinderShellParams { r_inner_mm: 75.0, r_outer_mm: 60.0, ..Default::default() };
        let e = Declared::validate(&bad).unwrap_err().to_string();
        assert!(e.contains("`r_outer_mm` = 60 must exceed r_inner_mm (75)"), "{e}");
        let equal = CylinderShellParams { r_inner_mm: 60.0, r_outer_mm: 60.0, ..Default::default() };
        assert!(Declared::validate(&equal).is_err());
        let names: Vec<&str> = CylinderShellParams::fields().iter().map(|f| f.name).collect();
        let d = crate::decl::defaults::<CylinderShellParams>();
        assert_eq!(names.len(), d.len());
        assert!(names.iter().all(|n| d.contains_key(*n)));
    }

    #[test]
    fn the_shell_is_valid_with_inner_nodes_on_the_inner_cylinder() {
        let p = CylinderShellParams { n_phi: 32, n_layers: 3, n_z: 2, ..Default::default() };
        let m = cylinder_shell(&p).unwrap();
        m.validate().unwrap();
        assert_eq!(m.prisms.len(), 2 * 32 * 3 * 2);
        let (inner, outer) = bottom_and_top_nodes(&m);
        assert_eq!(inner.len(), 32 * 3);
        assert_eq!(outer.len(), 32 * 3);
        for &i in &inner {
            let q = m.nodes[i as usize];
            assert!((q[0].hypot(q[1]) - p.r_inner_mm).abs() < 1e-9);
        }
        assert!(p.validate().is_ok());
        assert!(CylinderShellParams { r_outer_mm: 10.0, ..p }.validate().is_err());
    }
}
