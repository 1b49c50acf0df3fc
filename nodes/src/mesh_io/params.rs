//! Parameters of the mesh reader and writer nodes.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::read_mesh;
use crate::decl::{Declared, Field};
use crate::error::Result;
use crate::TriMesh;

/// Which mesh file to read and how to bring it into LPS millimetres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReadMeshParams {
    /// PLY, OBJ or STL file.
    pub path: PathBuf,
    /// Factor applied to every coordinate (1000 for files in metres). Default 1.
    pub scale: f64,
    /// Map (x, y, z) → (x, −z, y): y-up, +z-facing scans to LPS. Default false.
    pub y_up_to_lps: bool,
}

impl Default for ReadMeshParams {
    fn default() -> Self {
        Self { path: PathBuf::new(), scale: 1.0, y_up_to_lps: false }
    }
}

impl Declared for ReadMeshParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::in_file("path", "the mesh file"),
            Field::float("scale", 1e-6, 1e6, "", "multiply coordinates (1000 for files in metres)"),
            Field::bool("y_up_to_lps", "map (x, y, z) → (x, −z, y): y-up, +z-facing scans to LPS"),
        ]
    }
}

impl ReadMeshParams {
    /// Reads the mesh, then scales it and, with `y_up_to_lps`, turns positions and normals.
    pub fn read(&self) -> Result<TriMesh> {
        let mut m = read_mesh(&self.path)?;
        let (s, rot) = (self.scale, self.y_up_to_lps);
        let map = |p: [f64; 3]| if rot { [p[0] * s, -p[2] * s, p[1] * s] } else { p.map(|x| x * s) };
        m.positions = m.positions.iter().map(|p| map(*p)).collect();
        if let Some(n) = &mut m.normals {
            *n = n.iter().map(|v| if rot { [v[0], -v[2], v[1]] } else { *v }).collect();
        }
        Ok(m)
    }
}

/// Where a mesh is written; the extension picks the format.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WriteMeshParams {
    /// Output file (`.ply`, `.obj`, `.stl`). Default `out/mesh.ply`.
    pub path: PathBuf,
    /// PLY: also write the (φ, z) chart and the nodal chart derivatives (to read the mesh back
    /// into Faceflow for C¹ work). Default false: viewers do not use them.
    #[serde(default)]
    pub chart_data: bool,
}

impl Default for WriteMeshParams {
    fn default() -> Self {
        Self { path: PathBuf::from("out/mesh.ply"), chart_data: false }
    }
}

impl Declared for WriteMeshParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::out_file("path", "output file"),
            Field::bool("chart_data", "PLY: also write the (φ, z) chart and its derivatives"),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_output_is_out_mesh_ply() {
        assert_eq!(crate::decl::defaults::<WriteMeshParams>()["path"], serde_json::json!("out/mesh.ply"));
    }

    #[test]
    fn read_scales_and_turns_y_up_scans_into_lps() {
        let dir = std::env::temp_dir().join(format!("faceflow-readmesh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("tri.obj");
        std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv 0 1 2\nf 1 2 3\n").unwrap();
        let plain = ReadMeshParams { path: path.clone(), ..Default::default() }.read().unwrap();
        assert_eq!(plain.positions[2], [0.0, 1.0, 2.0]);
        let turned = ReadMeshParams { path: path.clone(), scale: 10.0, y_up_to_lps: true }.read().unwrap();
        assert_eq!(turned.positions[2], [0.0, -20.0, 10.0]);
        std::fs::remove_dir_all(&dir).ok();
    }
}
