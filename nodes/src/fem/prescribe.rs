//! Prescribed displacements (Dirichlet conditions) on a prism mesh: the parameters of the
//! `Prescribe` node, and the check that a prescribed set fixes every rigid-body motion before a
//! solve is attempted.

use super::prism_mesh::PrismMesh;
use crate::decl::{Declared, Field};
use crate::{Error, Result};
use nalgebra::{Matrix6, SymmetricEigen};
use serde::{Deserialize, Serialize};

/// Which mesh nodes a prescribed set holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeSelect {
    /// The skull side: nodes on no prism's top face.
    #[default]
    Bottom,
    /// The skin side: nodes on no prism's bottom face.
    Top,
    /// Every node.
    All,
}

impl NodeSelect {
    /// The name as written in graph files.
    pub fn as_str(self) -> &'static str {
        match self {
            NodeSelect::Bottom => "bottom",
            NodeSelect::Top => "top",
            NodeSelect::All => "all",
        }
    }
}

/// How the prescribed displacement is given.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PrescribeMode {
    /// u = 0.
    #[default]
    Fixed,
    /// u = `vector_mm`.
    Vector,
    /// `radial_mm` away from the z axis.
    Radial,
    /// u = T·x − x from a transform (a bone move of a surgical plan).
    Transform,
}

impl PrescribeMode {
    /// The name as written in graph files.
    pub fn as_str(self) -> &'static str {
        match self {
            PrescribeMode::Fixed => "fixed",
            PrescribeMode::Vector => "vector",
            PrescribeMode::Radial => "radial",
            PrescribeMode::Transform => "transform",
        }
    }
}

/// A displacement component.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// x (component 0).
    X,
    /// y (component 1).
    Y,
    /// z (component 2).
    Z,
}

impl Axis {
    /// The component index 0, 1 or 2.
    pub fn index(self) -> u8 {
        self as u8
    }
    /// The name as written in graph files.
    pub fn as_str(self) -> &'static str {
        ["x", "y", "z"][self as usize]
    }
}

/// Parameters of the `Prescribe` node: which nodes, which components, which displacement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrescribeParams {
    /// Which nodes. Default bottom (skull side).
    pub select: NodeSelect,
    /// How the displacement is given. Default fixed.
    pub mode: PrescribeMode,
    /// Displacement for mode vector, mm. Default 0.
    pub vector_mm: [f64; 3],
    /// Radial displacement for mode radial, mm. Default 0.
    pub radial_mm: f64,
    /// Components to prescribe (non-empty). Default x, y, z.
    pub components: Vec<Axis>,
    /// Lower corner of the box the nodes must lie in, mm. Default −10⁴ (no limit).
    pub box_min_mm: [f64; 3],
    /// Upper corner of that box, mm. Default 10⁴.
    pub box_max_mm: [f64; 3],
}

impl Default for PrescribeParams {
    fn default() -> Self {
        Self {
            select: NodeSelect::Bottom,
            mode: PrescribeMode::Fixed,
            vector_mm: [0.0; 3],
            radial_mm: 0.0,
            components: vec![Axis::X, Axis::Y, Axis::Z],
            box_min_mm: [-1e4; 3],
            box_max_mm: [1e4; 3],
        }
    }
}

impl Declared for PrescribeParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::choice("select", &["bottom", "top", "all"], "which nodes"),
            Field::choice("mode", &["fixed", "vector", "radial", "transform"], "how the displacement is given"),
            Field::floats("vector_mm", 3, -1e4, 1e4, "mm", "displacement for mode vector"),
            Field::float("radial_mm", -1e4, 1e4, "mm", "radial displacement for mode radial"),
            Field::strs_of("components", &["x", "y", "z"], "components to prescribe: any of \"x\", \"y\", \"z\""),
            Field::floats(
                "box_min_mm",
                3,
                -1e4,
                1e4,
                "mm",
                "only nodes inside this box (lower corner), e.g. an osteotomy region",
            ),
            Field::floats("box_max_mm", 3, -1e4, 1e4, "mm", "upper corner of the region box"),
        ]
    }
    fn validate(&self) -> Result<()> {
        if self.components.is_empty() {
            return Err(Error::invalid("`components` is empty: give a non-empty list of \"x\", \"y\", \"z\""));
        }
        let mut seen = vec![];
        for c in &self.components {
            if seen.contains(c) {
                return Err(Error::invalid(format!(
                    "`components` lists {c:?} twice: give each of x, y, z at most once"
                )));
            }
            seen.push(*c);
        }
        Ok(())
    }
}

impl PrescribeParams {
    /// A name for the prescribed set made from the parameters alone (never from the graph node's
    /// name), e.g. `Prescribe (radial bottom, 30 mm, x y)`; `plan_move` (the transform's label)
    /// is appended. Failed solves list the sets behind a problem by this name.
    pub fn label(&self, plan_move: Option<&str>) -> String {
        let mut parts = vec![format!("{} {}", self.mode.as_str(), self.select.as_str())];
        match self.mode {
            PrescribeMode::Vector => parts.push(format!("{:?} mm", self.vector_mm)),
            PrescribeMode::Radial => parts.push(format!("{} mm", self.radial_mm)),
            PrescribeMode::Fixed | PrescribeMode::Transform => {}
        }
        let mut comps = self.components.clone();
        comps.sort_unstable();
        comps.dedup();
        if comps.len() < 3 {
            parts.push(comps.iter().map(|a| a.as_str()).collect::<Vec<_>>().join(" "));
        }
        let whole = Self::default();
        if self.box_min_mm != whole.box_min_mm || self.box_max_mm != whole.box_max_mm {
            parts.push(format!("box {:?}..{:?} mm", self.box_min_mm, self.box_max_mm));
        }
        parts.extend(plan_move.map(String::from));
        format!("Prescribe ({})", parts.join(", "))
    }
}

/// Refuses prescribed sets that leave a rigid-body motion free: the LU of the mixed system does
/// not always notice the singularity and would return a displacement plus an arbitrary rigid
/// motion. `dofs` are the prescribed (node, component) pairs; `sources` (the named prescribed
/// sets, if known) are listed in the message so the user sees which set holds too little.
///
/// Row (node n, component c) of C holds the c-component, at node n, of the six rigid modes
/// (three translations, three rotations about the mesh centroid); all six are fixed iff
/// rank C = 6, checked on the smallest eigenvalue of CᵀC (coordinates scaled to the mesh size).
///
/// Errors: [`Error::InvalidInput`] when a rigid motion is free (naming the dominant one), or a
/// DOF refers to a node or component the mesh does not have.
pub fn check_rigid_modes_fixed(mesh: &PrismMesh, dofs: &[(u32, u8)], sources: &[(String, Vec<u32>)]) -> Result<()> {
    if let Some(&(node, c)) = dofs.iter().find(|&&(n, c)| n as usize >= mesh.nodes.len() || c > 2) {
        return Err(Error::invalid(format!(
            "prescribed component {c} of node {node}: the mesh has {} nodes and components 0..=2",
            mesh.nodes.len()
        )));
    }
    let n = mesh.nodes.len().max(1) as f64;
    let centroid = mesh.nodes.iter().fold([0.0; 3], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n, a[2] + p[2] / n]);
    let scale =
        mesh.nodes.iter().map(|p| (0..3).map(|k| (p[k] - centroid[k]).abs()).fold(0.0, f64::max)).fold(1e-9, f64::max);
    let mut ctc = Matrix6::<f64>::zeros();
    for &(node, c) in dofs {
        let x = mesh.nodes[node as usize];
        let r = [(x[0] - centroid[0]) / scale, (x[1] - centroid[1]) / scale, (x[2] - centroid[2]) / scale];
        // Rotation about axis a moves x by e_a × r.
        let rot = [[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]];
        let mut row = [0.0; 6];
        row[c as usize] = 1.0;
        for (a, v) in rot.iter().enumerate() {
            row[3 + a] = v[c as usize];
        }
        for i in 0..6 {
            for j in 0..6 {
                ctc[(i, j)] += row[i] * row[j];
            }
        }
    }
    let eig = SymmetricEigen::new(ctc);
    let max = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
    let (k, min) =
        eig.eigenvalues.iter().copied().enumerate().fold((0, f64::MAX), |b, (i, v)| if v < b.1 { (i, v) } else { b });
    if min.is_nan() || min <= 1e-10 * max.max(1e-300) {
        let mode = eig.eigenvectors.column(k);
        let names = [
            "x translation",
            "y translation",
            "z translation",
            "rotation about x",
            "rotation about y",
            "rotation about z",
        ];
        let (dominant, _) =
            mode.iter().enumerate().fold((0, 0.0), |b, (i, v)| if v.abs() > b.1 { (i, v.abs()) } else { b });
        let sets = if sources.is_empty() {
            String::new()
        } else {
            let sets: Vec<String> = sources.iter().map(|(s, n)| format!("{s} holds {} nodes", n.len())).collect();
            format!(". The prescribed sets: {}", sets.join("; "))
        };
        return Err(Error::invalid(format!(
            "the prescribed displacements leave a rigid-body motion free (mostly {}): the system is under-constrained; fix more nodes or components (e.g. a rigid region){sets}",
            names[dominant]
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decl::FieldKind;
    use crate::fem::shell::{bottom_and_top_nodes, cylinder_shell, CylinderShellParams};

    fn shell() -> PrismMesh {
        cylinder_shell(&CylinderShellParams { n_phi: 12, n_layers: 1, ..Default::default() }).unwrap()
    }

    #[test]
    fn choice_names_match_the_declared_choices() {
        let fields = PrescribeParams::fields();
        let names = |i: usize| match fields[i].kind.clone() {
            FieldKind::Choice(n) | FieldKind::Strs(Some(n)) => n,
            other => panic!("not a choice: {other:?}"),
        };
        for n in names(0) {
            let v: NodeSelect = serde_json::from_value(serde_json::json!(n)).expect("a select variant");
            assert_eq!(v.as_str(), *n);
        }
        for n in names(1) {
            let v: PrescribeMode = serde_json::from_value(serde_json::json!(n)).expect("a mode variant");
            assert_eq!(v.as_str(), *n);
        }
        for n in names(4) {
            let v: Axis = serde_json::from_value(serde_json::json!(n)).expect("an axis");
            assert_eq!(v.as_str(), *n);
        }
    }

    #[test]
    fn defaults_are_the_old_catalog_values_and_empty_components_are_refused() {
        let d = crate::decl::defaults::<PrescribeParams>();
        assert_eq!(d["select"], "bottom");
        assert_eq!(d["mode"], "fixed");
        assert_eq!(d["components"], serde_json::json!(["x", "y", "z"]));
        assert_eq!(d["box_min_mm"], serde_json::json!([-1e4, -1e4, -1e4]));
        assert!(PrescribeParams::default().validate().is_ok());
        let none = PrescribeParams { components: vec![], ..Default::default() };
        assert!(none.validate().unwrap_err().to_string().contains("`components`"));
    }

    #[test]
    fn labels_come_from_the_parameters() {
        let p = PrescribeParams {
            mode: PrescribeMode::Radial,
            radial_mm: 30.0,
            components: vec![Axis::Y, Axis::X],
            ..Default::default()
        };
        assert_eq!(p.label(None), "Prescribe (radial bottom, 30 mm, x y)");
        assert_eq!(PrescribeParams::default().label(None), "Prescribe (fixed bottom)");
        let t = PrescribeParams { mode: PrescribeMode::Transform, select: NodeSelect::Top, ..Default::default() };
        assert_eq!(t.label(Some("plan move 0")), "Prescribe (transform top, plan move 0)");
    }

    #[test]
    fn a_fully_held_skull_side_fixes_every_rigid_motion() {
        let m = shell();
        let (bottom, _) = bottom_and_top_nodes(&m);
        let dofs: Vec<(u32, u8)> = bottom.iter().flat_map(|&n| (0..3u8).map(move |c| (n, c))).collect();
        check_rigid_modes_fixed(&m, &dofs, &[]).unwrap();
    }

    #[test]
    fn holding_only_z_leaves_rigid_motions_free_and_names_the_sets() {
        let m = shell();
        let all: Vec<u32> = (0..m.nodes.len() as u32).collect();
        let dofs: Vec<(u32, u8)> = all.iter().map(|&n| (n, 2)).collect();
        let sources = vec![("Prescribe (fixed all, z)".to_string(), all.clone())];
        let err = check_rigid_modes_fixed(&m, &dofs, &sources).unwrap_err();
        assert!(matches!(err, Error::InvalidInput(_)), "{err}");
        let msg = err.to_string();
        assert!(msg.contains("rigid-body motion free"), "{msg}");
        let free = ["x translation", "y translation", "rotation about z"];
        assert!(
            free.iter().any(|f| msg.contains(&format!("(mostly {f})"))),
            "only x, y and rotation about z are free: {msg}"
        );
        assert!(msg.contains(&format!("Prescribe (fixed all, z) holds {} nodes", all.len())), "{msg}");
        // Nothing prescribed at all: every motion is free.
        assert!(check_rigid_modes_fixed(&m, &[], &[]).is_err());
        // A DOF outside the mesh is an error, not a panic.
        assert!(check_rigid_modes_fixed(&m, &[(m.nodes.len() as u32, 0)], &[]).is_err());
    }
}
