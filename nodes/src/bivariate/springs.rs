//! The spring mesh of the bivariate model (§5.3.4.1, spec §8.2): main springs `skin i → skull i`
//! and strut springs `skin i → skull j` for the one-ring neighbours `j` of `i`, with rest lengths
//! and stiffnesses from the series line integral (§9.4).

use serde::{Deserialize, Serialize};

use super::stiffness::{series_compliance, SeriesIntegral};
use crate::decl::{Declared, Field};
use crate::{Error, Result, TriMesh, Volume};

/// Skull-mesh attribute flagging vertices where the radial projection met no bone (> 0.5 = set).
pub const NO_BONE_ATTRIBUTE: &str = "no_bone";

/// Parameters of [`build_spring_mesh`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpringParams {
    /// Line-integral step, in voxels of the smallest spacing. Default 0.5, range (0, 0.5].
    pub max_step_voxels: f64,
    /// Add strut springs to the one-ring skull vertices. Default true.
    pub strut_springs: bool,
    /// Factor on every strut spring's stiffness (1 = the line integral as is). Default 1, range [0, 1e6].
    pub strut_weight: f64,
    /// Stiffness of a spring with no soft tissue on its path (entirely in bone and/or air, or of
    /// zero length): the thesis's `1/c = 0`, i.e. `c = ∞`, as a penalty, N/mm³. Default 100,
    /// range (0, 1e12).
    pub rigid_stiffness_n_per_mm3: f64,
}

impl Default for SpringParams {
    fn default() -> Self {
        Self { max_step_voxels: 0.5, strut_springs: true, strut_weight: 1.0, rigid_stiffness_n_per_mm3: 100.0 }
    }
}

/// Parameters of the spring-mesh node: [`SpringParams`] plus the uniform modulus used when no
/// stiffness volume is given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringMeshParams {
    /// Uniform tissue modulus when no stiffness volume is connected, MPa. Default 0.12.
    pub modulus_mpa: f64,
    /// As [`SpringParams::max_step_voxels`].
    pub max_step_voxels: f64,
    /// As [`SpringParams::strut_springs`].
    pub strut_springs: bool,
    /// As [`SpringParams::strut_weight`].
    pub strut_weight: f64,
    /// As [`SpringParams::rigid_stiffness_n_per_mm3`].
    pub rigid_stiffness_n_per_mm3: f64,
}

impl Default for SpringMeshParams {
    fn default() -> Self {
        let d = SpringParams::default();
        Self {
            modulus_mpa: 0.12,
            max_step_voxels: d.max_step_voxels,
            strut_springs: d.strut_springs,
            strut_weight: d.strut_weight,
            rigid_stiffness_n_per_mm3: d.rigid_stiffness_n_per_mm3,
        }
    }
}

impl SpringMeshParams {
    /// The spring builder's parameters.
    pub fn spring_params(&self) -> SpringParams {
        SpringParams {
            max_step_voxels: self.max_step_voxels,
            strut_springs: self.strut_springs,
            strut_weight: self.strut_weight,
            rigid_stiffness_n_per_mm3: self.rigid_stiffness_n_per_mm3,
        }
    }
}

impl Declared for SpringMeshParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::float(
                "modulus_mpa",
                1e-9,
                1e9,
                "MPa",
                "uniform tissue modulus when no stiffness volume is connected",
            ),
            Field::float(
                "max_step_voxels",
                1e-3,
                0.5,
                "voxels",
                "line-integral step, in voxels of the smallest spacing",
            ),
            Field::bool(
                "strut_springs",
                "add strut springs to the one-ring skull vertices (without them the skin can slide along the skull)",
            ),
            Field::float("strut_weight", 0.0, 1e6, "", "factor on every strut spring's stiffness"),
            Field::float(
                "rigid_stiffness_n_per_mm3",
                1e-9,
                1e11,
                "N/mm³",
                "stiffness of a spring with no soft tissue on its path (the thesis's c = ∞)",
            ),
        ]
    }
}

impl SpringParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !(self.max_step_voxels > 0.0 && self.max_step_voxels <= 0.5) {
            return Err(Error::invalid(format!("max_step_voxels {} must be in (0, 0.5]", self.max_step_voxels)));
        }
        if !(0.0..=1e6).contains(&self.strut_weight) {
            return Err(Error::invalid(format!("strut_weight {} must be in [0, 1e6]", self.strut_weight)));
        }
        if !(self.rigid_stiffness_n_per_mm3 > 0.0 && self.rigid_stiffness_n_per_mm3 < 1e12) {
            return Err(Error::invalid(format!(
                "rigid_stiffness_n_per_mm3 {} must be in (0, 1e12)",
                self.rigid_stiffness_n_per_mm3
            )));
        }
        Ok(())
    }
}

/// Main (radial) or strut (oblique) spring.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SpringKind {
    /// Skin vertex `i` to skull vertex `i`.
    Main,
    /// Skin vertex `i` to the skull vertex of a one-ring neighbour.
    Strut,
}

/// One spring.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spring {
    /// Skin vertex.
    pub skin: u32,
    /// Skull vertex.
    pub skull: u32,
    /// Main or strut.
    pub kind: SpringKind,
    /// Rest length `ℓ = ‖x_s − x_b‖`, mm.
    pub rest_length_mm: f64,
    /// Stiffness `c_k` (traction per mm of stretch), N/mm³; 0 for no-bone or detached ends.
    pub stiffness_n_per_mm3: f64,
    /// The line integral behind the stiffness.
    pub series: SeriesIntegral,
}

/// Springs between a skin mesh and its topologically identical skull mesh.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpringMesh {
    /// Rest skin positions, mm.
    #[serde(with = "crate::types::pod::vec")]
    pub skin_mm: Vec<[f64; 3]>,
    /// Rest skull positions, mm.
    #[serde(with = "crate::types::pod::vec")]
    pub skull_mm: Vec<[f64; 3]>,
    /// Per skull vertex: no bone was met (its springs have stiffness 0).
    pub no_bone: Vec<bool>,
    /// Main springs first (spring `i` is the main spring of vertex `i`), then struts by skin vertex.
    pub springs: Vec<Spring>,
}

impl SpringMesh {
    /// Number of main and strut springs.
    pub fn counts(&self) -> (usize, usize) {
        let main = self.springs.iter().filter(|s| s.kind == SpringKind::Main).count();
        (main, self.springs.len() - main)
    }

    /// Zeroes the springs that end on masked skull vertices (tissue not attached to the bone,
    /// e.g. lips over the teeth, §10.4). Returns how many springs were detached.
    pub fn detach(&mut self, skull_mask: &[bool]) -> Result<usize> {
        if skull_mask.len() != self.skull_mm.len() {
            return Err(Error::invalid(format!(
                "detach mask has {} flags for {} skull vertices",
                skull_mask.len(),
                self.skull_mm.len()
            )));
        }
        let mut n = 0;
        for s in &mut self.springs {
            if skull_mask[s.skull as usize] && s.stiffness_n_per_mm3 != 0.0 {
                s.stiffness_n_per_mm3 = 0.0;
                n += 1;
            }
        }
        Ok(n)
    }
}

/// One-ring neighbours of each vertex, ascending (the force sum does not depend on the order).
pub fn one_rings(n_vertices: usize, triangles: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let mut ring = vec![Vec::new(); n_vertices];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3]);
            if a < n_vertices && (b as usize) < n_vertices {
                ring[a].push(b);
                ring[b as usize].push(a as u32);
            }
        }
    }
    for r in &mut ring {
        r.sort_unstable();
        r.dedup();
    }
    ring
}

fn check_pair(skin: &TriMesh, skull: &TriMesh) -> Result<Vec<bool>> {
    if skin.n_vertices() != skull.n_vertices() || skin.triangles != skull.triangles {
        return Err(Error::invalid(format!(
            "skin ({} vertices, {} triangles) and skull ({} vertices, {} triangles) must have identical \
             topology: build the skull by radial projection of the skin (or both from one RangeScan)",
            skin.n_vertices(),
            skin.n_triangles(),
            skull.n_vertices(),
            skull.n_triangles()
        )));
    }
    if skin.triangles.is_empty() {
        return Err(Error::invalid("skin mesh has no triangles"));
    }
    if let Some(t) = skin.triangles.iter().position(|t| t.iter().any(|&i| i as usize >= skin.n_vertices())) {
        return Err(Error::invalid(format!("triangle {t} references a vertex ≥ {}", skin.n_vertices())));
    }
    if skin.positions.iter().chain(&skull.positions).flatten().any(|x| !x.is_finite()) {
        return Err(Error::invalid("skin or skull has a non-finite vertex position"));
    }
    match skull.attributes.get(NO_BONE_ATTRIBUTE) {
        None => Ok(vec![false; skull.n_vertices()]),
        Some(v) if v.len() == skull.n_vertices() => Ok(v.iter().map(|&x| x > 0.5).collect()),
        Some(v) => Err(Error::invalid(format!(
            "skull attribute `{NO_BONE_ATTRIBUTE}` has {} values for {} vertices",
            v.len(),
            skull.n_vertices()
        ))),
    }
}

fn build(
    skin: &TriMesh,
    skull: &TriMesh,
    p: &SpringParams,
    integrate: &(dyn Fn([f64; 3], [f64; 3]) -> SeriesIntegral + Sync),
) -> Result<SpringMesh> {
    p.validate()?;
    let no_bone = check_pair(skin, skull)?;
    let n = skin.n_vertices();
    let mut pairs: Vec<(u32, u32, SpringKind)> = (0..n as u32).map(|i| (i, i, SpringKind::Main)).collect();
    if p.strut_springs {
        for (i, ring) in one_rings(n, &skin.triangles).iter().enumerate() {
            pairs.extend(ring.iter().map(|&j| (i as u32, j, SpringKind::Strut)));
        }
    }
    use rayon::prelude::*;
    let springs = pairs
        .par_iter()
        .map(|&(i, j, kind)| {
            let (a, b) = (skin.positions[i as usize], skull.positions[j as usize]);
            let series = integrate(a, b);
            let rest_length_mm = (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>().sqrt();
            // Thesis §9.4: bone contributes 0 compliance, so a path without soft tissue is c = ∞.
            let mut c = if series.soft_length_mm > 0.0 && series.compliance_mm3_per_n > 0.0 {
                1.0 / series.compliance_mm3_per_n
            } else {
                p.rigid_stiffness_n_per_mm3
            };
            if kind == SpringKind::Strut {
                c *= p.strut_weight;
            }
            if no_bone[j as usize] {
                c = 0.0;
            }
            Spring { skin: i, skull: j, kind, rest_length_mm, stiffness_n_per_mm3: c, series }
        })
        .collect();
    Ok(SpringMesh { skin_mm: skin.positions.clone(), skull_mm: skull.positions.clone(), no_bone, springs })
}

/// Builds the spring mesh with stiffnesses from the series line integral through `stiffness`
/// (a stiffness volume, see [`stiffness`](super::stiffness)). Skull vertices flagged by the
/// `no_bone` attribute get stiffness 0 (§9.4); a path without soft tissue gets
/// `rigid_stiffness_n_per_mm3` (the thesis's c = ∞).
pub fn build_spring_mesh(skin: &TriMesh, skull: &TriMesh, stiffness: &Volume, p: &SpringParams) -> Result<SpringMesh> {
    stiffness.sanity_check().map_err(Error::InvalidInput)?;
    if let crate::VoxelData::F32(v) = &stiffness.data {
        if let Some(i) = v.iter().position(|x| x.is_nan()) {
            return Err(Error::invalid(format!("stiffness voxel {i} is NaN; use 0 for air and +∞ for bone")));
        }
    }
    build(skin, skull, p, &|a, b| series_compliance(stiffness, a, b, p.max_step_voxels))
}

/// Builds the spring mesh in a homogeneous medium of modulus `modulus_mpa` (N/mm²): every spring
/// gets the analytic series stiffness `c / ℓ` (tests, quick studies).
pub fn build_spring_mesh_uniform(
    skin: &TriMesh,
    skull: &TriMesh,
    modulus_mpa: f64,
    p: &SpringParams,
) -> Result<SpringMesh> {
    if !(modulus_mpa > 0.0 && modulus_mpa.is_finite()) {
        return Err(Error::invalid(format!("modulus_mpa must be > 0 and finite, got {modulus_mpa}")));
    }
    build(skin, skull, p, &|a, b| {
        let l = (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>().sqrt();
        SeriesIntegral { compliance_mm3_per_n: l / modulus_mpa, soft_length_mm: l, ..Default::default() }
    })
}
