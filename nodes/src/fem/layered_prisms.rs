//! Multi-layer prism meshes between a skin surface and a skull surface of identical topology,
//! with a uniform or an adaptive layer count (THESIS §8.3 "Multi-layer, adaptive (Motsch)",
//! thesis §5.3.4.2, Fig. 5.20).
//!
//! **Layer counts.** Each surface vertex `v` (tissue thickness `d = ‖skin − skull‖`) gets `n_v`
//! layers: `n_layers` everywhere, or adaptively `n_min = ⌈d/h_max⌉`,
//! `n_max = max(n_min, ⌊d/h_min⌋)`, `n_v = clamp(round(d/h_target), n_min, n_max)`. Then
//! [`smooth_layer_counts`] raises the lower end of every mesh edge until neighbours differ by at
//! most one. Only raising makes it terminate (counts grow and never pass the largest count).
//!
//! **Nodes.** Vertex `v` owns `n_v + 1` nodes evenly spaced on its vertical edge, level 0 on the
//! skull and level `n_v` on the skin, shared by every column around `v`.
//!
//! **Crack-free transitions by collapsed P6 prisms (our equivalent of the thesis's transition
//! tetrahedra).** After smoothing, the three counts of a triangle lie in `{L − 1, L}`, where
//! `L = max(n_a, n_b, n_c)`, and the column above it gets `L` prism layers. A vertex with
//! `n_v = L` takes levels `ℓ → ℓ + 1` in layer `ℓ`. A vertex with `n_v = L − 1` is *stalled* once,
//! at layer `ℓ* = ⌊(L − 1)/2⌋` ([`transition_layer`]). There its vertical edge collapses (bottom node =
//! top node, so the P6 prism becomes a pyramid, or a tetrahedron when two vertices stall). Below
//! `ℓ*` it follows `ℓ`, above it `ℓ − 1`. This conforms for two reasons:
//! * `ℓ*` depends only on `L`, and an edge `(a, b)` with `n_a ≠ n_b` forces `L = max(n_a, n_b)` in
//!   *both* columns beside it (the third vertex differs by at most one from both). So both columns
//!   stall `b` at the same layer and tile the vertical strip between `a` and `b` with the same faces:
//!   bilinear quads, plus one triangle `(a_ℓ*, a_ℓ*+1, b_ℓ*)`. On a side face with one collapsed edge,
//!   the P6 trace `(1−t)(1−ζ)u₀ + (1−t)ζ u₁ + t u₂` uses barycentric weights of that triangle for
//!   both position and displacement, so it is the linear interpolant on it, the same from both sides.
//! * With `n_a = n_b = n`, one column may have `L = n` and the other `L = n + 1`. The second stalls
//!   both `a` and `b` at one layer, and that face degenerates to a segment (zero area). The remaining
//!   quads are the same `(a_k, b_k, a_k+1, b_k+1)` as in the first column.
//!
//! Faces between layers of one column coincide by construction. A P6 prism with two collapsed
//! edges is exactly the linear tetrahedron: with `μ = λ_a ζ` the map and the field are both the
//! barycentric combination `(λ_a − μ, μ, λ_b, λ_c)` of the four distinct nodes. A P6 prism with one
//! collapsed edge is the standard degenerate-brick pyramid. Its Jacobian vanishes only on the
//! collapsed edge, so interior Gauss points see `det J > 0`. Linear fields stay exact: the
//! isoparametric map is complete, and the degree (2, 2) rule integrates `adj(J)ᵀ ∇N` exactly.
//! `ℓ* ≤ L − 2` for `L ≥ 2`, so the skin layer is never a transition, and a P12 skin layer
//! ([`super::c1_elasticity`]) can sit on top unchanged.
//!
//! Orientation: triangles are counter-clockwise seen from the skin side (outside), as
//! [`crate::TriMesh`] and [`super::scan_prisms`] use. Then node `3 + i` lies above `i` and
//! `det J > 0`.

use super::p6::PrismValues;
use super::prism_mesh::PrismMesh;
use super::quadrature::PrismRule;
use crate::decl::{Declared, Field};
use crate::{Error, Result, TriMesh};
use serde::{Deserialize, Serialize};

/// How many layers each vertical edge gets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LayerMode {
    /// `n_layers` everywhere.
    Uniform,
    /// From the tissue thickness and `h_min_mm`, `h_target_mm`, `h_max_mm`.
    Adaptive,
}

/// Parameters of [`layered_prisms`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LayeredPrismParams {
    /// Uniform or adaptive layer counts. Default `Uniform`.
    pub mode: LayerMode,
    /// Layers in `Uniform` mode, 1..=`max_layers`. Default 2.
    pub n_layers: u32,
    /// Smallest wanted prism height in `Adaptive` mode, mm, in (0, `h_target_mm`]. Default 2.
    pub h_min_mm: f64,
    /// Largest allowed prism height in `Adaptive` mode, mm, in [`h_target_mm`, ∞). Default 6.
    pub h_max_mm: f64,
    /// Preferred prism height in `Adaptive` mode, mm, in [`h_min_mm`, `h_max_mm`]. Default 4.
    pub h_target_mm: f64,
    /// Largest layer count of any vertex, 1..=64. Default 16.
    pub max_layers: u32,
    /// Tissue thinner than this at a vertex is an error, mm (≥ 0; zero thickness is always one). Default 1.
    pub min_thickness_mm: f64,
    /// Young's modulus of every prism before material averaging, Pa (> 0). Default 3000.
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio of every prism before material averaging, in [0, 0.5]. Default 0.45.
    pub poisson_ratio: f64,
}

impl Default for LayeredPrismParams {
    fn default() -> Self {
        Self {
            mode: LayerMode::Uniform,
            n_layers: 2,
            h_min_mm: 2.0,
            h_max_mm: 6.0,
            h_target_mm: 4.0,
            max_layers: 16,
            min_thickness_mm: 1.0,
            youngs_modulus_pa: 3000.0,
            poisson_ratio: 0.45,
        }
    }
}

impl Declared for LayeredPrismParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::choice("mode", &["uniform", "adaptive"], "equal layer counts, or from the tissue thickness"),
            Field::int("n_layers", 1, 64, "", "layers in uniform mode"),
            Field::float("h_min_mm", 1e-3, 100.0, "mm", "smallest wanted prism height (adaptive)"),
            Field::float("h_target_mm", 1e-3, 100.0, "mm", "preferred prism height (adaptive)"),
            Field::float("h_max_mm", 1e-3, 100.0, "mm", "largest allowed prism height (adaptive)"),
            Field::int("max_layers", 1, 64, "", "largest layer count of any vertex"),
            Field::float("min_thickness_mm", 0.0, 100.0, "mm", "thinner tissue at a vertex is an error"),
            Field::float("youngs_modulus_pa", 1e-6, 1e12, "Pa", "E where no volume is given"),
            Field::float("poisson_ratio", 0.0, 0.5, "", "ν where no volume is given"),
        ]
    }
    /// The cross-field conditions (each field's own range is checked by the engine); the full
    /// check is the inherent [`LayeredPrismParams::validate`], run when the mesh is built.
    fn validate(&self) -> Result<()> {
        let (lo, t, hi) = (self.h_min_mm, self.h_target_mm, self.h_max_mm);
        if !(lo <= t && t <= hi) {
            return Err(Error::invalid(format!("need h_min_mm ≤ `h_target_mm` ≤ h_max_mm, got {lo} ≤ {t} ≤ {hi}")));
        }
        if self.n_layers > self.max_layers {
            return Err(Error::invalid(format!(
                "`n_layers` = {} exceeds max_layers = {}",
                self.n_layers, self.max_layers
            )));
        }
        Ok(())
    }
}

impl LayeredPrismParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !(1..=64).contains(&self.max_layers) {
            return Err(Error::invalid(format!("max_layers must be in 1..=64, got {}", self.max_layers)));
        }
        if !(1..=self.max_layers).contains(&self.n_layers) {
            return Err(Error::invalid(format!(
                "n_layers must be in 1..=max_layers ({}), got {}",
                self.max_layers, self.n_layers
            )));
        }
        let (lo, t, hi) = (self.h_min_mm, self.h_target_mm, self.h_max_mm);
        if !(lo > 0.0 && lo <= t && t <= hi && hi.is_finite()) {
            return Err(Error::invalid(format!("need 0 < h_min_mm ≤ h_target_mm ≤ h_max_mm < ∞, got {lo}, {t}, {hi}")));
        }
        if !(self.min_thickness_mm >= 0.0 && self.min_thickness_mm.is_finite()) {
            return Err(Error::invalid(format!("min_thickness_mm must be ≥ 0, got {}", self.min_thickness_mm)));
        }
        if !(self.youngs_modulus_pa > 0.0
            && self.youngs_modulus_pa.is_finite()
            && (0.0..=0.5).contains(&self.poisson_ratio))
        {
            return Err(Error::invalid(format!(
                "need E > 0 and 0 ≤ ν ≤ 0.5, got E = {} Pa, ν = {}",
                self.youngs_modulus_pa, self.poisson_ratio
            )));
        }
        Ok(())
    }
}

/// A layered prism mesh and how it was built.
#[derive(Clone, Debug, PartialEq)]
pub struct LayeredPrisms {
    /// The mesh (bottom = skull side, top = skin side).
    pub mesh: PrismMesh,
    /// Layer count per surface vertex, after smoothing.
    pub layers: Vec<u32>,
    /// Node of vertex `v` at level `k` (0 = skull, `layers[v]` = skin) is `first_node[v] + k`.
    pub first_node: Vec<u32>,
    /// Surface triangle of each prism.
    pub prism_triangle: Vec<u32>,
    /// Layer of each prism in its column (0 at the skull).
    pub prism_layer: Vec<u32>,
    /// Smoothing passes over the edges that changed a count.
    pub smoothing_passes: usize,
    /// Vertices whose count smoothing raised.
    pub n_raised: usize,
    /// Prisms with one collapsed vertical edge (pyramids).
    pub n_pyramids: usize,
    /// Prisms with two collapsed vertical edges (tetrahedra).
    pub n_tetrahedra: usize,
}

impl LayeredPrisms {
    /// Skull node of surface vertex `v`.
    pub fn skull_node(&self, v: usize) -> u32 {
        self.first_node[v]
    }
    /// Skin node of surface vertex `v`.
    pub fn skin_node(&self, v: usize) -> u32 {
        self.first_node[v] + self.layers[v]
    }
}

/// The layer at which a vertex with `L − 1` layers stalls in a column of `L` layers: `⌊(L − 1)/2⌋`.
/// Mid-depth keeps transitions off the skull for `L ≥ 3` and off the skin for every `L ≥ 2`. On
/// the Lamé cylinder (strain largest at the skull), stalling in the skull layer (`ℓ* = 0`) gave
/// 1.6–8× larger errors than mid-depth, and `ℓ* = L − 2` gave 0.9–1.6× the mid-depth errors.
pub fn transition_layer(column_layers: u32) -> u32 {
    column_layers.saturating_sub(1) / 2
}

/// Per-vertex layer counts from tissue thickness (mm), before smoothing.
pub fn layer_counts(thickness_mm: &[f64], p: &LayeredPrismParams) -> Result<Vec<u32>> {
    p.validate()?;
    thickness_mm
        .iter()
        .enumerate()
        .map(|(v, &d)| {
            if !(d > 0.0 && d >= p.min_thickness_mm && d.is_finite()) {
                return Err(Error::invalid(format!(
                    "vertex {v}: tissue thickness {d} mm is below min_thickness_mm {} (or not positive); \
                     project the skull with a minimum thickness or lower min_thickness_mm",
                    p.min_thickness_mm
                )));
            }
            if p.mode == LayerMode::Uniform {
                return Ok(p.n_layers);
            }
            let n_min = (d / p.h_max_mm).ceil().max(1.0);
            if n_min > f64::from(p.max_layers) {
                return Err(Error::invalid(format!(
                    "vertex {v}: {d} mm of tissue needs {n_min} layers of at most h_max_mm {} mm, more than \
                     max_layers {}; raise h_max_mm or max_layers",
                    p.h_max_mm, p.max_layers
                )));
            }
            let n_max = n_min.max((d / p.h_min_mm).floor()).min(f64::from(p.max_layers));
            Ok((d / p.h_target_mm).round().clamp(n_min, n_max) as u32)
        })
        .collect()
}

/// Unique undirected edges of a triangle list.
fn edges(triangles: &[[u32; 3]]) -> Vec<(u32, u32)> {
    let mut e: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|t| (0..3).map(move |i| (t[i].min(t[(i + 1) % 3]), t[i].max(t[(i + 1) % 3]))))
        .collect();
    e.sort_unstable();
    e.dedup();
    e
}

/// Raises counts until every edge's two counts differ by at most one. Returns
/// (passes that changed a count, vertices raised).
pub fn smooth_layer_counts(counts: &mut [u32], triangles: &[[u32; 3]]) -> Result<(usize, usize)> {
    if let Some(t) = triangles.iter().position(|t| t.iter().any(|&i| i as usize >= counts.len())) {
        return Err(Error::invalid(format!("triangle {t} indexes past the {} layer counts", counts.len())));
    }
    let original = counts.to_vec();
    let edges = edges(triangles);
    let mut passes = 0;
    loop {
        let mut changed = false;
        for &(a, b) in &edges {
            let (a, b) = (a as usize, b as usize);
            let (lo, hi) = if counts[a] < counts[b] { (a, b) } else { (b, a) };
            if counts[hi] > counts[lo] + 1 {
                counts[lo] = counts[hi] - 1;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        passes += 1;
    }
    Ok((passes, counts.iter().zip(&original).filter(|(a, b)| a != b).count()))
}

fn check_surfaces(skin: &[[f64; 3]], skull: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<()> {
    if skin.len() != skull.len() {
        return Err(Error::invalid(format!(
            "skin has {} vertices but skull {}; the skull must be projected from this skin (same vertices)",
            skin.len(),
            skull.len()
        )));
    }
    if triangles.is_empty() {
        return Err(Error::invalid("the surface has no triangles"));
    }
    for (name, pts) in [("skin", skin), ("skull", skull)] {
        if let Some(v) = pts.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
            return Err(Error::invalid(format!("{name} vertex {v} has a non-finite position {:?}", pts[v])));
        }
    }
    let mut used = vec![false; skin.len()];
    for (t, tri) in triangles.iter().enumerate() {
        if tri.iter().any(|&i| i as usize >= skin.len()) || tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
            return Err(Error::invalid(format!(
                "triangle {t} {tri:?} repeats a vertex or indexes past the {} vertices",
                skin.len()
            )));
        }
        tri.iter().for_each(|&i| used[i as usize] = true);
    }
    if let Some(v) = used.iter().position(|u| !u) {
        return Err(Error::invalid(format!(
            "vertex {v} is in no triangle; remove unreferenced vertices before meshing"
        )));
    }
    Ok(())
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Builds the layered mesh with counts from [`layer_counts`], smoothed.
pub fn layered_prisms(
    skin: &[[f64; 3]],
    skull: &[[f64; 3]],
    triangles: &[[u32; 3]],
    p: &LayeredPrismParams,
) -> Result<LayeredPrisms> {
    check_surfaces(skin, skull, triangles)?;
    let d: Vec<f64> = skin.iter().zip(skull).map(|(s, b)| dot(sub(*s, *b), sub(*s, *b)).sqrt()).collect();
    layered_prisms_with_counts(skin, skull, triangles, layer_counts(&d, p)?, p)
}

/// Builds the layered mesh between a face mesh and its projected skull mesh (same triangles).
pub fn layered_prisms_from_meshes(face: &TriMesh, skull: &TriMesh, p: &LayeredPrismParams) -> Result<LayeredPrisms> {
    if face.triangles != skull.triangles {
        return Err(Error::invalid(
            "face and skull meshes have different triangles; project the skull from this face (ProjectToSkull)",
        ));
    }
    layered_prisms(&face.positions, &skull.positions, &face.triangles, p)
}

/// Builds the layered mesh from given per-vertex counts (each ≥ 1, ≤ `max_layers`), smoothing
/// them first. `p.mode`, `n_layers` and the `h_*` heights are not used.
pub fn layered_prisms_with_counts(
    skin: &[[f64; 3]],
    skull: &[[f64; 3]],
    triangles: &[[u32; 3]],
    mut counts: Vec<u32>,
    p: &LayeredPrismParams,
) -> Result<LayeredPrisms> {
    p.validate()?;
    check_surfaces(skin, skull, triangles)?;
    if counts.len() != skin.len() {
        return Err(Error::invalid(format!("{} layer counts for {} vertices", counts.len(), skin.len())));
    }
    if let Some(v) = counts.iter().position(|&n| !(1..=p.max_layers).contains(&n)) {
        return Err(Error::invalid(format!(
            "vertex {v}: layer count {} must be in 1..=max_layers ({})",
            counts[v], p.max_layers
        )));
    }
    let (smoothing_passes, n_raised) = smooth_layer_counts(&mut counts, triangles)?;
    for (t, tri) in triangles.iter().enumerate() {
        let [s, b] = [skin, skull].map(|x| tri.map(|i| x[i as usize]));
        let h = (0..3).fold([0.0; 3], |acc, i| {
            let d = sub(s[i], b[i]);
            [acc[0] + d[0], acc[1] + d[1], acc[2] + d[2]]
        });
        for (name, x) in [("skin", s), ("skull", b)] {
            if !(dot(cross(sub(x[1], x[0]), sub(x[2], x[0])), h) > 0.0) {
                return Err(Error::invalid(format!(
                    "triangle {t} {tri:?} is not counter-clockwise seen from the skin side on the {name} \
                     surface (or the skull lies outside the skin); reverse the winding or re-project the skull"
                )));
            }
        }
    }
    let mut first_node = Vec::with_capacity(counts.len());
    let mut nodes = Vec::with_capacity(counts.iter().map(|&n| n as usize + 1).sum());
    for (v, &n) in counts.iter().enumerate() {
        first_node.push(nodes.len() as u32);
        let (b, s) = (skull[v], skin[v]);
        for k in 0..=n {
            let f = f64::from(k) / f64::from(n);
            nodes.push([b[0] + f * (s[0] - b[0]), b[1] + f * (s[1] - b[1]), b[2] + f * (s[2] - b[2])]);
        }
    }
    let (mut prisms, mut prism_triangle, mut prism_layer) = (vec![], vec![], vec![]);
    let (mut n_pyramids, mut n_tetrahedra) = (0, 0);
    for (t, tri) in triangles.iter().enumerate() {
        let l_col = tri.iter().map(|&v| counts[v as usize]).max().unwrap_or(1);
        let stall = transition_layer(l_col);
        let level = |v: u32, l: u32| {
            let below = counts[v as usize] < l_col && l > stall;
            first_node[v as usize] + l - u32::from(below)
        };
        for l in 0..l_col {
            let b = tri.map(|v| level(v, l));
            let top = tri.map(|v| level(v, l + 1));
            match (0..3).filter(|&i| b[i] == top[i]).count() {
                1 => n_pyramids += 1,
                2 => n_tetrahedra += 1,
                _ => {}
            }
            prisms.push([b[0], b[1], b[2], top[0], top[1], top[2]]);
            prism_triangle.push(t as u32);
            prism_layer.push(l);
        }
    }
    let n = prisms.len();
    let mesh = PrismMesh {
        nodes,
        prisms,
        youngs_modulus_pa: vec![p.youngs_modulus_pa; n],
        poisson_ratio: vec![p.poisson_ratio; n],
    };
    mesh.validate()?;
    // The exact-volume rule: a cheap proof that every prism maps with det J > 0 at its Gauss points.
    let rule = PrismRule::new(2, 2)?;
    for (e, pr) in mesh.prisms.iter().enumerate() {
        PrismValues::new(&pr.map(|i| mesh.nodes[i as usize]), &rule).map_err(|err| {
            Error::invalid(format!("prism {e} (triangle {}, layer {}): {err}", prism_triangle[e], prism_layer[e]))
        })?;
    }
    Ok(LayeredPrisms {
        mesh,
        layers: counts,
        first_node,
        prism_triangle,
        prism_layer,
        smoothing_passes,
        n_raised,
        n_pyramids,
        n_tetrahedra,
    })
}

#[cfg(test)]
#[path = "layered_prisms_fem_tests.rs"]
mod fem_tests;
#[cfg(test)]
#[path = "layered_prisms_tests.rs"]
mod tests;
