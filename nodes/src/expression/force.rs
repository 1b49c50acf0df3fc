//! The muscle force model (eqs. 7.1–7.10, after Lee, Terzopoulos and Waters): per-vertex
//! tractions of a muscle at activation 1, and the consistent nodal forces on the skin.
//!
//! **Units.** Positions mm; tractions Pa (force per skin area); nodal forces N. A traction field
//! `t` interpolated linearly over each skin triangle (N3, §19.1 "continuous load") gives the
//! nodal loads `F_a = Σ_T ∫_T N_a Σ_b N_b t_b dA = Σ_T A_T/12 · (2 t_a + Σ_{b≠a} t_b)`, times
//! 10⁻⁶ N/mm² per Pa, so the load does not depend on how finely the skin is meshed.
//!
//! **Normals.** `n_j^s` and `n_j^b` are the skin's area-weighted vertex normals at the skin
//! vertices nearest to `m^s` and to `m^b` (impl. choice: the surface model has no skull normals;
//! the skin above the origin stands in). Only `n n^T` enters, so orientation does not matter.

use super::muscles::{Muscle, MuscleKind};
use super::v3::{self, V};
use crate::fem::prism_mesh::PrismMesh;
use crate::fem::shell::bottom_and_top_nodes;
use crate::{Error, Result};

/// Pa → N/mm².
const N_PER_MM2_PER_PA: f64 = 1e-6;

/// The longitudinal weight Θ(ε; k) of eq. 7.8 — a replaceable strategy (the thesis's formula is
/// not recoverable).
pub trait LongitudinalWeight {
    /// Weight at normalised position `eps` for shape constant `k`; 0 outside (0, 1).
    fn weight(&self, eps: f64, k: f64) -> f64;
}

/// `Θ(ε) = sin(πε)^k` on (0, 1), 0 elsewhere (the spec's reconstruction; k = 2 gives the legible
/// fragment ½(sin(2πε − π/2) + 1)).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SinePower;

impl LongitudinalWeight for SinePower {
    fn weight(&self, eps: f64, k: f64) -> f64 {
        if eps > 0.0 && eps < 1.0 {
            (std::f64::consts::PI * eps).sin().max(0.0).powf(k)
        } else {
            0.0
        }
    }
}

/// The latitudinal raised cosine of eq. 7.9: `Ψ(γ) = ½(cos(πγ/ω) + 1)` for `0 ≤ γ < ω`, else 0.
pub fn raised_cosine(gamma: f64, omega: f64) -> f64 {
    if gamma >= 0.0 && gamma < omega {
        0.5 * ((std::f64::consts::PI * gamma / omega).cos() + 1.0)
    } else {
        0.0
    }
}

/// A triangulated skin surface: positions (mm) and triangles; `nodes` maps each vertex to its
/// prism-mesh node where the surface came from one.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SkinSurface {
    /// Prism-mesh node of each vertex (empty for a free-standing surface).
    pub nodes: Vec<u32>,
    /// Vertex positions, mm.
    pub positions_mm: Vec<V>,
    /// Triangles over the vertices.
    pub triangles: Vec<[u32; 3]>,
}

impl SkinSurface {
    /// The skin side of a prism mesh: top nodes on no prism's bottom face, in ascending node order
    /// (the order of `SolveElastic.skin`), and the top faces of the outermost prisms.
    pub fn of_prisms(mesh: &PrismMesh) -> Result<Self> {
        let (_, top) = bottom_and_top_nodes(mesh);
        let mut index = vec![u32::MAX; mesh.nodes.len()];
        for (k, &n) in top.iter().enumerate() {
            index[n as usize] = k as u32;
        }
        let triangles: Vec<[u32; 3]> = mesh
            .prisms
            .iter()
            .filter(|p| p[3..].iter().all(|&n| index[n as usize] != u32::MAX))
            .map(|p| [index[p[3] as usize], index[p[4] as usize], index[p[5] as usize]])
            .collect();
        if triangles.is_empty() {
            return Err(Error::invalid(
                "the prism mesh has no skin-side faces (no prism top lies on the outer surface)",
            ));
        }
        let positions_mm = top.iter().map(|&n| mesh.nodes[n as usize]).collect();
        Ok(Self { nodes: top, positions_mm, triangles })
    }

    /// Checks indices and finiteness.
    pub fn validate(&self) -> Result<()> {
        let n = self.positions_mm.len();
        if let Some(t) = self.triangles.iter().find(|t| t.iter().any(|&i| i as usize >= n)) {
            return Err(Error::invalid(format!("skin triangle {t:?} references a vertex beyond the {n} vertices")));
        }
        if self.positions_mm.iter().flatten().any(|x| !x.is_finite()) {
            return Err(Error::invalid("skin surface has a non-finite coordinate"));
        }
        if !self.nodes.is_empty() && self.nodes.len() != n {
            return Err(Error::invalid(format!("{} node ids for {n} skin vertices", self.nodes.len())));
        }
        Ok(())
    }

    /// Area-weighted vertex normals (unit; zero where a vertex touches no non-degenerate triangle).
    pub fn vertex_normals(&self) -> Vec<V> {
        let p = &self.positions_mm;
        let mut acc = vec![[0.0; 3]; p.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| p[i as usize]);
            let n = v3::cross(v3::sub(b, a), v3::sub(c, a));
            for &i in t {
                acc[i as usize] = v3::add(acc[i as usize], n);
            }
        }
        acc.into_iter().map(|n| v3::unit(n).unwrap_or([0.0; 3])).collect()
    }

    /// The normal of the skin vertex nearest `q`; the sum over vertices tied for nearest (to
    /// 1e-9 relative), so a point on a symmetric mesh's mirror plane, equidistant from a mirrored
    /// pair (the procerus origin behind the nose root), gets a mirror-symmetric normal instead of
    /// the lower-indexed one's.
    fn normal_nearest(&self, normals: &[V], q: V) -> V {
        let d2 = |p: &V| {
            let d = v3::sub(*p, q);
            v3::dot(d, d)
        };
        let min = self.positions_mm.iter().map(d2).fold(f64::INFINITY, f64::min);
        let tie = min * (1.0 + 1e-9) + 1e-18;
        let sum = self
            .positions_mm
            .iter()
            .zip(normals)
            .filter(|(p, _)| d2(p) <= tie)
            .fold([0.0; 3], |acc, (_, n)| v3::add(acc, *n));
        v3::unit(sum).unwrap_or([0.0; 3])
    }

    /// Consistent nodal forces (N) of a per-vertex traction field (Pa), linear over each triangle.
    pub fn nodal_forces_n(&self, traction_pa: &[V]) -> Result<Vec<V>> {
        if traction_pa.len() != self.positions_mm.len() {
            return Err(Error::invalid(format!(
                "{} traction vectors for {} skin vertices; give one per vertex",
                traction_pa.len(),
                self.positions_mm.len()
            )));
        }
        let p = &self.positions_mm;
        let mut f = vec![[0.0; 3]; p.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| p[i as usize]);
            let area = 0.5 * v3::norm(v3::cross(v3::sub(b, a), v3::sub(c, a)));
            let sum = t.iter().fold([0.0; 3], |s, &i| v3::add(s, traction_pa[i as usize]));
            for &i in t {
                let ti = traction_pa[i as usize];
                let w = area / 12.0 * N_PER_MM2_PER_PA;
                f[i as usize] = v3::add(f[i as usize], v3::scale(v3::add(sum, ti), w));
            }
        }
        Ok(f)
    }

    /// Per-vertex traction (Pa) of `muscle` at activation 1 with the longitudinal weight `theta`.
    pub fn traction_pa(&self, muscle: &Muscle, theta: &dyn LongitudinalWeight) -> Result<Vec<V>> {
        muscle.validate()?;
        self.validate()?;
        if self.positions_mm.is_empty() {
            return Err(Error::invalid("the skin surface has no vertices"));
        }
        let (mb, ms) = (muscle.skull_mm, muscle.skin_mm);
        let fibre = v3::sub(ms, mb);
        let len = v3::norm(fibre);
        let m = v3::scale(fibre, 1.0 / len);
        let normals = self.vertex_normals();
        let s0 = muscle.stress_pa;
        let out = match muscle.kind {
            MuscleKind::Linear => {
                let ns = self.normal_nearest(&normals, ms);
                let mut nb = self.normal_nearest(&normals, mb);
                if v3::dot(ns, nb) < 0.0 {
                    nb = v3::scale(nb, -1.0);
                }
                // Degenerate normals (a skin patch of collapsed triangles) leave γ = |p|.
                let n = v3::unit(v3::add(ns, nb)).unwrap_or([0.0; 3]);
                let pull = v3::scale(m, -s0);
                self.positions_mm
                    .iter()
                    .map(|&x| {
                        let d = v3::sub(x, mb);
                        let rho = v3::dot(d, m); // (7.2)
                        let eps = rho / len; // (7.5)
                        let w_long = theta.weight(eps, muscle.shape_k);
                        if w_long == 0.0 {
                            return [0.0; 3];
                        }
                        let p = v3::sub(d, v3::scale(m, rho)); // (7.3)
                        let gamma = v3::norm(v3::sub(p, v3::scale(n, v3::dot(p, n)))); // (7.4)
                        v3::scale(pull, w_long * raised_cosine(gamma, muscle.width_mm))
                        // (7.6), (7.7)
                    })
                    .collect()
            }
            MuscleKind::Sphincter { semi_axes_mm: [ax, bx] } => {
                let n = m;
                let lr = v3::sub([1.0, 0.0, 0.0], v3::scale(n, n[0]));
                let a_hat =
                    v3::unit(lr).unwrap_or_else(|| v3::unit(v3::cross([0.0, 0.0, 1.0], n)).unwrap_or([0.0, 1.0, 0.0]));
                let b_hat = v3::cross(n, a_hat);
                self.positions_mm
                    .iter()
                    .map(|&x| {
                        let d = v3::sub(x, ms);
                        let depth = v3::dot(d, n);
                        let dt = v3::sub(d, v3::scale(n, depth));
                        let e = (v3::dot(dt, a_hat) / ax).hypot(v3::dot(dt, b_hat) / bx);
                        let w = theta.weight(e, muscle.shape_k) * raised_cosine(depth.abs(), muscle.width_mm);
                        match v3::unit(dt) {
                            Some(u) if w > 0.0 => v3::scale(u, -s0 * w),
                            _ => [0.0; 3],
                        }
                    })
                    .collect()
            }
        };
        Ok(out)
    }

    /// Nodal forces (N) of `muscle` at activation 1 with the default weight [`SinePower`].
    pub fn muscle_forces_n(&self, muscle: &Muscle) -> Result<Vec<V>> {
        self.nodal_forces_n(&self.traction_pa(muscle, &SinePower)?)
    }

    /// Scatters per-vertex vectors onto all `n_nodes` prism-mesh nodes (zero elsewhere).
    pub fn scatter(&self, per_vertex: &[V], n_nodes: usize) -> Result<Vec<V>> {
        if self.nodes.len() != per_vertex.len() || self.nodes.iter().any(|&n| n as usize >= n_nodes) {
            return Err(Error::invalid(format!(
                "cannot scatter {} vectors through {} node ids onto {n_nodes} nodes",
                per_vertex.len(),
                self.nodes.len()
            )));
        }
        let mut out = vec![[0.0; 3]; n_nodes];
        for (&n, &v) in self.nodes.iter().zip(per_vertex) {
            out[n as usize] = v;
        }
        Ok(out)
    }
}
