//! The FE model as a VTK XML unstructured grid (`.vtu`), which ParaView, VTK and meshio read:
//! the prisms as `VTK_WEDGE` cells, prisms with collapsed vertical edges as `VTK_PYRAMID` (one
//! edge) or `VTK_TETRA` (two), each in VTK's own vertex order and orientation; per cell Young's
//! modulus and Poisson's ratio; per point the prescribed components, their values and (if given)
//! the solved displacement, and which prescribed set each node (`prescribed_set`) and prism
//! (`region`, by its skull-side nodes) belongs to. Written by hand: VTK's XML format is plain text, and no Rust crate
//! writes it for wedges with data arrays.

use std::fmt::Write as _;
use std::path::Path;

use crate::decl::{Declared, Field};
use crate::fem::prism_mesh::PrismMesh;
use crate::{Error, Result};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// How the arrays of a `.vtu` are stored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VtuEncoding {
    /// Raw little-endian bytes in the file's `AppendedData` section (VTK's fastest to read and
    /// write; ParaView, VTK and meshio read it).
    #[default]
    Binary,
    /// Numbers as text (full precision), for reading or diffing by eye.
    Ascii,
}

/// Parameters of the `WriteModel` node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WriteModelParams {
    /// Output file, `.vtu`. Default `out/model.vtu`.
    pub path: std::path::PathBuf,
    /// `binary` (default: appended raw data) or `ascii`.
    pub encoding: VtuEncoding,
}

impl Default for WriteModelParams {
    fn default() -> Self {
        Self { path: std::path::PathBuf::from("out/model.vtu"), encoding: VtuEncoding::Binary }
    }
}

impl Declared for WriteModelParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::out_file("path", "output file (.vtu: VTK XML unstructured grid)"),
            Field::choice("encoding", &["binary", "ascii"], "arrays as appended raw bytes (binary) or as text (ascii)"),
        ]
    }
    fn validate(&self) -> Result<()> {
        match self.path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("vtu") => Ok(()),
            _ => Err(Error::invalid(format!(
                "`path` {} must end in .vtu (the VTK XML unstructured grid ParaView and meshio read)",
                self.path.display()
            ))),
        }
    }
}

/// VTK cell type ids (vtkCellType.h).
const VTK_TETRA: u8 = 10;
const VTK_WEDGE: u8 = 13;
const VTK_PYRAMID: u8 = 14;

/// What [`write_vtu`] wrote.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct VtuCounts {
    /// Cells written as wedges.
    pub wedges: usize,
    /// Cells written as pyramids (one collapsed vertical edge).
    pub pyramids: usize,
    /// Cells written as tetrahedra (two collapsed vertical edges).
    pub tetrahedra: usize,
}

/// Six times the signed volume of the tetrahedron `a b c d` (positive when `a b c` faces `d`).
fn tet6(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> f64 {
    let (a, b, c, d) = (Vector3::from(a), Vector3::from(b), Vector3::from(c), Vector3::from(d));
    (b - a).cross(&(c - a)).dot(&(d - a))
}

/// The VTK cell of prism `p` of `mesh`: its type and vertex ids in VTK order. VTK wants a wedge's
/// first triangle, a pyramid's base and a tetrahedron's first triangle to face (right-hand rule)
/// away from, toward and toward the rest of the cell respectively.
pub fn vtk_cell(mesh: &PrismMesh, p: usize) -> Result<(u8, Vec<u32>)> {
    let n = mesh.prisms[p];
    let x = |i: u32| mesh.nodes[i as usize];
    let collapsed: Vec<usize> = (0..3).filter(|&k| n[k] == n[k + 3]).collect();
    match collapsed.as_slice() {
        [] => Ok(if tet6(x(n[0]), x(n[1]), x(n[2]), x(n[3])) > 0.0 {
            (VTK_WEDGE, vec![n[0], n[2], n[1], n[3], n[5], n[4]])
        } else {
            (VTK_WEDGE, n.to_vec())
        }),
        &[k] => {
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            let base = [n[i], n[j], n[j + 3], n[i + 3]];
            let v = |i: u32| Vector3::from(x(i));
            let normal = (v(base[2]) - v(base[0])).cross(&(v(base[3]) - v(base[1])));
            let apex = n[k];
            let toward = normal.dot(&(v(apex) - v(base[0]))) > 0.0;
            let base = if toward { base } else { [base[0], base[3], base[2], base[1]] };
            Ok((VTK_PYRAMID, vec![base[0], base[1], base[2], base[3], apex]))
        }
        &[k, l] => {
            let m = 3 - k - l;
            let t = [n[k], n[l], n[m], n[m + 3]];
            let positive = tet6(x(t[0]), x(t[1]), x(t[2]), x(t[3])) > 0.0;
            Ok((VTK_TETRA, if positive { t.to_vec() } else { vec![t[1], t[0], t[2], t[3]] }))
        }
        _ => Err(Error::invalid(format!("prism {p} has all three vertical edges collapsed: it has no volume"))),
    }
}

/// One data array's values, in the VTK type they are written as.
enum Values {
    Int32(Vec<i32>),
    Int64(Vec<i64>),
    UInt8(Vec<u8>),
    Float64(Vec<f64>),
}

impl Values {
    fn vtk_type(&self) -> &'static str {
        match self {
            Values::Int32(_) => "Int32",
            Values::Int64(_) => "Int64",
            Values::UInt8(_) => "UInt8",
            Values::Float64(_) => "Float64",
        }
    }
    fn text(&self) -> Vec<String> {
        match self {
            Values::Int32(v) => v.iter().map(|x| x.to_string()).collect(),
            Values::Int64(v) => v.iter().map(|x| x.to_string()).collect(),
            Values::UInt8(v) => v.iter().map(|x| x.to_string()).collect(),
            // `{:?}` prints the shortest text that reads back to the same f64.
            Values::Float64(v) => v.iter().map(|x| format!("{x:?}")).collect(),
        }
    }
    fn bytes(&self) -> Vec<u8> {
        match self {
            Values::Int32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::Int64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::UInt8(v) => v.clone(),
            Values::Float64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        }
    }
}

/// The XML text and, for the binary encoding, the appended raw data (each array a `UInt64`
/// byte count, then its bytes).
struct VtuText {
    xml: String,
    appended: Option<Vec<u8>>,
}

impl VtuText {
    /// Appends a `<DataArray>` of `values` (`components` per tuple).
    fn array(&mut self, name: &str, components: usize, values: Values) {
        let ty = values.vtk_type();
        let head = format!(r#"        <DataArray type="{ty}" Name="{name}" NumberOfComponents="{components}""#);
        match &mut self.appended {
            Some(data) => {
                let _ = writeln!(self.xml, r#"{head} format="appended" offset="{}"/>"#, data.len());
                let bytes = values.bytes();
                data.extend((bytes.len() as u64).to_le_bytes());
                data.extend(bytes);
            }
            None => {
                let _ = writeln!(self.xml, r#"{head} format="ascii">"#);
                for (k, v) in values.text().iter().enumerate() {
                    self.xml.push_str(v);
                    self.xml.push(if (k + 1) % (3 * components.max(1)) == 0 { '\n' } else { ' ' });
                }
                self.xml.push_str("\n        </DataArray>\n");
            }
        }
    }
}

/// Writes `mesh` as `.vtu` at `path`. `prescribed` lists `(node, component, value mm)`; `sources`
/// names the prescribed sets (disjoint node lists, as `Prescribed::sources`): point data
/// `prescribed_set` is 1 + the set of each node (0: free) and cell data `region` the set most of a
/// prism's bottom nodes belong to (the bone segment under a first-layer prism; 0 over free bone and
/// in the layers above), with the names in a comment at the top of the file.
/// `displacement_mm` (one vector per node) is written as point data when given.
pub fn write_vtu(
    path: impl AsRef<Path>,
    mesh: &PrismMesh,
    prescribed: &[(u32, u8, f64)],
    sources: &[(String, Vec<u32>)],
    displacement_mm: Option<&[[f64; 3]]>,
) -> Result<VtuCounts> {
    write_vtu_as(path, mesh, prescribed, sources, displacement_mm, VtuEncoding::Ascii)
}

/// [`write_vtu`] with the arrays stored as `encoding` says.
pub fn write_vtu_as(
    path: impl AsRef<Path>,
    mesh: &PrismMesh,
    prescribed: &[(u32, u8, f64)],
    sources: &[(String, Vec<u32>)],
    displacement_mm: Option<&[[f64; 3]]>,
    encoding: VtuEncoding,
) -> Result<VtuCounts> {
    let path = path.as_ref();
    mesh.validate()?;
    if let Some(u) = displacement_mm {
        if u.len() != mesh.n_nodes() {
            return Err(Error::invalid(format!(
                "{} displacement vectors for {} mesh nodes: give one per node",
                u.len(),
                mesh.n_nodes()
            )));
        }
    }
    let mut flags = vec![0i32; mesh.n_nodes()];
    let mut values = vec![[0.0f64; 3]; mesh.n_nodes()];
    for &(node, c, v) in prescribed {
        let (n, c) = (node as usize, usize::from(c));
        if n >= mesh.n_nodes() || c > 2 {
            return Err(Error::invalid(format!(
                "prescribed (node {node}, component {c}) is out of range: {} nodes, components 0..=2",
                mesh.n_nodes()
            )));
        }
        flags[n] |= 1 << c;
        values[n][c] = v;
    }
    let mut set = vec![0i32; mesh.n_nodes()];
    for (k, (name, nodes)) in sources.iter().enumerate() {
        if let Some(&bad) = nodes.iter().find(|&&n| n as usize >= mesh.n_nodes()) {
            return Err(Error::invalid(format!(
                "prescribed set `{name}` names node {bad}, beyond the {} nodes",
                mesh.n_nodes()
            )));
        }
        for &n in nodes {
            set[n as usize] = k as i32 + 1;
        }
    }
    let region: Vec<i32> = mesh
        .prisms
        .iter()
        .map(|p| {
            let b = [set[p[0] as usize], set[p[1] as usize], set[p[2] as usize]];
            let count = |v: i32| b.iter().filter(|&&x| x == v).count();
            b.iter().copied().filter(|&v| v > 0).max_by_key(|&v| (count(v), -v)).unwrap_or(0)
        })
        .collect();
    let mut cells = Vec::with_capacity(mesh.n_prisms());
    let mut counts = VtuCounts::default();
    for p in 0..mesh.n_prisms() {
        let cell = vtk_cell(mesh, p)?;
        match cell.0 {
            VTK_WEDGE => counts.wedges += 1,
            VTK_PYRAMID => counts.pyramids += 1,
            _ => counts.tetrahedra += 1,
        }
        cells.push(cell);
    }
    let mut s = String::with_capacity(64 * (mesh.n_nodes() + mesh.n_prisms()));
    s.push_str("<?xml version=\"1.0\"?>\n");
    let legend: Vec<String> = std::iter::once("0 = free".to_string())
        .chain(
            sources
                .iter()
                .enumerate()
                .map(|(k, (name, _))| format!("{} = {}", k + 1, name.replace("--", "- -").replace(['\n', '\r'], " "))),
        )
        .collect();
    let _ = writeln!(s, "<!-- written by faceflow (mm, Pa); prescribed_set and region: {} -->", legend.join("; "));
    s.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    s.push_str("  <UnstructuredGrid>\n");
    let _ = writeln!(s, r#"    <Piece NumberOfPoints="{}" NumberOfCells="{}">"#, mesh.n_nodes(), cells.len());
    s.push_str("      <PointData Vectors=\"displacement_mm\">\n");
    let mut t = VtuText { xml: s, appended: (encoding == VtuEncoding::Binary).then(Vec::new) };
    let flat = |v: &[[f64; 3]]| Values::Float64(v.iter().flatten().copied().collect());
    t.array("prescribed_components", 1, Values::Int32(flags));
    t.array("prescribed_set", 1, Values::Int32(set));
    t.array("prescribed_mm", 3, flat(&values));
    if let Some(u) = displacement_mm {
        t.array("displacement_mm", 3, flat(u));
    }
    t.xml.push_str("      </PointData>\n      <CellData Scalars=\"youngs_modulus_pa\">\n");
    t.array("youngs_modulus_pa", 1, Values::Float64(mesh.youngs_modulus_pa.clone()));
    t.array("poisson_ratio", 1, Values::Float64(mesh.poisson_ratio.clone()));
    t.array("prism", 1, Values::Int32((0..cells.len() as i32).collect()));
    t.array("region", 1, Values::Int32(region));
    t.xml.push_str("      </CellData>\n      <Points>\n");
    t.array("points_mm", 3, flat(&mesh.nodes));
    t.xml.push_str("      </Points>\n      <Cells>\n");
    t.array("connectivity", 1, Values::Int64(cells.iter().flat_map(|c| c.1.iter().map(|&i| i64::from(i))).collect()));
    let mut end = 0i64;
    let offsets = cells
        .iter()
        .map(|c| {
            end += c.1.len() as i64;
            end
        })
        .collect();
    t.array("offsets", 1, Values::Int64(offsets));
    t.array("types", 1, Values::UInt8(cells.iter().map(|c| c.0).collect()));
    t.xml.push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n");
    let mut bytes = t.xml.into_bytes();
    if let Some(data) = t.appended {
        // VTK's raw appended section: an underscore, then the arrays at their offsets.
        bytes.extend(b"  <AppendedData encoding=\"raw\">\n   _");
        bytes.extend(data);
        bytes.extend(b"\n  </AppendedData>\n");
    }
    bytes.extend(b"</VTKFile>\n");
    std::fs::write(path, bytes).map_err(|e| Error::io(path, e))?;
    Ok(counts)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two stacked layers of one prism each, the upper with one and two collapsed edges variants.
    fn mesh(prisms: Vec<[u32; 6]>) -> PrismMesh {
        let nodes =
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]];
        let n = prisms.len();
        PrismMesh { nodes, prisms, youngs_modulus_pa: vec![3000.0; n], poisson_ratio: vec![0.45; n] }
    }

    /// Signed volume of a VTK cell by its own convention: positive when oriented as VTK wants.
    fn vtk_volume(m: &PrismMesh, cell: &(u8, Vec<u32>)) -> f64 {
        let x = |i: u32| m.nodes[i as usize];
        let tet = |a: u32, b: u32, c: u32, d: u32| tet6(x(a), x(b), x(c), x(d)) / 6.0;
        let v = &cell.1;
        match cell.0 {
            // First triangle's normal away from the second: rewound to face it, the wedge
            // (a b c / d e f, d above a) is the tetrahedra abcd, bcde and cdef.
            VTK_WEDGE => {
                let w = [v[0], v[2], v[1], v[3], v[5], v[4]];
                tet(w[0], w[1], w[2], w[3]) + tet(w[1], w[2], w[3], w[4]) + tet(w[2], w[3], w[4], w[5])
            }
            VTK_PYRAMID => tet(v[0], v[1], v[2], v[4]) + tet(v[0], v[2], v[3], v[4]),
            _ => tet(v[0], v[1], v[2], v[3]),
        }
    }

    #[test]
    fn cells_take_vtk_order_and_orientation_whichever_way_the_prism_is_wound() {
        for prism in [[0, 1, 2, 3, 4, 5], [0, 2, 1, 3, 5, 4], [3, 4, 5, 0, 1, 2]] {
            let m = mesh(vec![prism]);
            let c = vtk_cell(&m, 0).unwrap();
            assert_eq!(c.0, VTK_WEDGE);
            assert!((vtk_volume(&m, &c) - 0.5).abs() < 1e-12, "{prism:?}: {c:?} has volume {}", vtk_volume(&m, &c));
        }
        for prism in [[0, 1, 2, 0, 4, 5], [0, 2, 1, 0, 5, 4]] {
            let m = mesh(vec![prism]);
            let c = vtk_cell(&m, 0).unwrap();
            assert_eq!((c.0, c.1.len()), (VTK_PYRAMID, 5));
            assert!((vtk_volume(&m, &c) - 1.0 / 3.0).abs() < 1e-12, "{prism:?}: {c:?}");
        }
        for prism in [[0, 1, 2, 0, 1, 5], [0, 2, 1, 0, 5, 1]] {
            let m = mesh(vec![prism]);
            let c = vtk_cell(&m, 0).unwrap();
            assert_eq!((c.0, c.1.len()), (VTK_TETRA, 4));
            assert!((vtk_volume(&m, &c) - 1.0 / 6.0).abs() < 1e-12, "{prism:?}: {c:?}");
        }
        assert!(vtk_cell(&mesh(vec![[0, 1, 2, 0, 1, 2]]), 0).is_err());
    }

    #[test]
    fn the_file_holds_every_point_cell_and_array_with_full_precision() {
        let dir = std::env::temp_dir().join(format!("faceflow-vtu-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("m.vtu");
        let m = mesh(vec![[0, 1, 2, 3, 4, 5]]);
        let u: Vec<[f64; 3]> = (0..6).map(|i| [0.1 * f64::from(i), 1.0 / 3.0, -2.5e-7]).collect();
        let sets = vec![("fixed".to_string(), vec![0, 1]), ("le_fort_i".to_string(), vec![2, 5])];
        let counts = write_vtu(&path, &m, &[(0, 0, 0.25), (0, 2, -1.0), (5, 1, 1.0 / 7.0)], &sets, Some(&u)).unwrap();
        assert_eq!(counts, VtuCounts { wedges: 1, pyramids: 0, tetrahedra: 0 });
        let text = std::fs::read_to_string(&path).unwrap();
        for needle in [
            r#"NumberOfPoints="6" NumberOfCells="1""#,
            r#"Name="displacement_mm" NumberOfComponents="3""#,
            r#"Name="youngs_modulus_pa""#,
            "0.3333333333333333",
            "0.14285714285714285",
            "-2.5e-7",
        ] {
            assert!(text.contains(needle), "missing `{needle}`");
        }
        // Node 0 has x and z prescribed: bits 0 and 2.
        let flags =
            text.split(r#"Name="prescribed_components" NumberOfComponents="1" format="ascii">"#).nth(1).unwrap();
        assert!(flags.trim_start().starts_with("5 0 0\n0 0 2"), "{}", &flags[..40]);
        // Nodes 0 and 1 fixed, 2 and 5 in the Le Fort I set; the prism's bottom (0, 1, 2) is mostly fixed.
        let sets_of = text.split(r#"Name="prescribed_set" NumberOfComponents="1" format="ascii">"#).nth(1).unwrap();
        assert!(sets_of.trim_start().starts_with("1 1 2\n0 0 2"), "{}", &sets_of[..30]);
        let region = text.split(r#"Name="region" NumberOfComponents="1" format="ascii">"#).nth(1).unwrap();
        assert!(region.trim_start().starts_with('1'), "{}", &region[..20]);
        assert!(text.contains("0 = free; 1 = fixed; 2 = le_fort_i"), "legend");
        // The binary encoding holds the same values, raw, at the offsets its headers give.
        let bin = dir.join("b.vtu");
        write_vtu_as(&bin, &m, &[(0, 0, 0.25)], &sets, Some(&u), VtuEncoding::Binary).unwrap();
        let bytes = std::fs::read(&bin).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        let offset: usize = text
            .split(r#"Name="displacement_mm" NumberOfComponents="3" format="appended" offset=""#)
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let marker = b"<AppendedData encoding=\"raw\">\n   _";
        let start = bytes.windows(marker.len()).position(|w| w == marker).unwrap() + marker.len();
        let at = start + offset;
        assert_eq!(u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()), 6 * 3 * 8);
        let read: Vec<f64> =
            bytes[at + 8..at + 8 + 144].chunks(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
        assert_eq!(read, u.iter().flatten().copied().collect::<Vec<_>>());
        assert!(write_vtu(&path, &m, &[(9, 0, 0.0)], &[], None).is_err());
        assert!(write_vtu(&path, &m, &[], &[], Some(&u[..3])).is_err());
        assert!(write_vtu(&path, &m, &[], &[("x".into(), vec![6])], None).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
