//! Per-prism Young's modulus and Poisson's ratio by 3D scan conversion (THESIS §9.3, thesis
//! §5.3.5.2): every voxel centre inside a prism counts, read directly (no interpolation), and the
//! prism gets the mean E and ν of its soft voxels (E > 0 and finite; rigid and ignored voxels carry
//! E = 0 in the segmentation's convention).
//!
//! **Inside test.** The voxel-index box of the prism's bounding box is visited, and each centre `p`
//! is mapped back through the P6 isoparametric map `x(ξ, η, ζ) = (1 − ζ) B(ξ, η) + ζ T(ξ, η)` (B, T
//! the bottom and top triangles) by Newton from the centroid; `p` is inside iff `ξ, η ≥ 0`,
//! `ξ + η ≤ 1` and `0 ≤ ζ ≤ 1` (centres outside slabs that bound the nodes' convex hull, which
//! holds the prism, are rejected before Newton). The thesis splits the prism into three tetrahedra instead; we invert
//! the P6 map because the side faces of a P6 prism are bilinear patches that depend only on their
//! four nodes, so two neighbours see the *same* curved face, whereas two tetrahedral splits of
//! neighbouring prisms pick their own diagonals and overlap or leave gaps where a face is not flat.
//!
//! **Tie rule (simulated perturbation).** A centre on a shared face, edge or node (common when mesh
//! and grid are both regular) is decided as if it were moved by an infinitesimal step along the
//! fixed, generic direction [`TIE_DIRECTION`]: a constraint within [`TOLERANCE`] of its bound
//! passes iff its derivative along that direction (`J⁻¹ d` in reference coordinates) points
//! inside. The direction crosses a shared face from one neighbour into the other, so exactly one
//! of them claims the centre (and around an edge or node, exactly one of the elements meeting
//! there). The tests count every centre of conforming meshes, collapsed prisms included, once.
//!
//! **Degenerate prisms.** With two collapsed vertical edges the P6 map *is* the linear
//! tetrahedron, so the exact barycentric test is used. With one (a pyramid) the map is a cone over
//! the bilinear quad with its apex on the collapsed edge, and `det J` vanishes only there; where
//! Newton meets a (nearly) singular Jacobian, or does not converge, the point is decided on the
//! split into tetrahedra instead. Near the apex that split is exact: the pyramid's faces through
//! the apex are flat triangles, and it differs from the cone only next to the curved quad, which
//! is far from the singular point. [`MaterialStats::points_by_tetrahedra`] counts these cases.
//!
//! **Fallback.** A prism with no voxel centre inside (smaller than a voxel) takes the previous
//! rule: trilinear samples at its centroid and six interior points. A prism with centres inside
//! but none soft keeps its value (it lies in bone, air or metal).

use super::prism_mesh::PrismMesh;
use crate::{Error, Result, Volume};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Direction of the simulated perturbation that breaks ties on shared faces: generic (no two
/// components in a simple ratio, none zero), so that no mesh face of practical interest
/// contains it.
pub const TIE_DIRECTION: [f64; 3] = [1.0, 0.754_877_666_246_692_7, 0.569_840_290_998_053_2];

/// Reference-coordinate distance within which a constraint counts as "on the face" and the tie
/// rule decides.
pub const TOLERANCE: f64 = 1e-9;

/// What the scan conversion measured.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MaterialStats {
    /// Prisms that got the mean over the soft voxel centres inside them.
    pub prisms_by_voxels: usize,
    /// Prisms with no voxel centre inside that got the sample-point average instead.
    pub prisms_by_samples: usize,
    /// Prisms that kept their value: no soft voxel inside, or (without voxels) no soft sample.
    pub prisms_unchanged: usize,
    /// Voxel centres inside prisms, soft or not, summed over prisms.
    pub voxels_inside: usize,
    /// Soft voxel centres averaged (E > 0, E and ν finite), summed over prisms.
    pub voxels_soft: usize,
    /// `voxels_inside / prisms`.
    pub mean_voxels_per_prism: f64,
    /// Inside tests decided on the tetrahedral split (singular Jacobian or no Newton convergence).
    pub points_by_tetrahedra: usize,
}

impl MaterialStats {
    /// Prisms that got a measured value (by voxels or by samples).
    pub fn measured(&self) -> usize {
        self.prisms_by_voxels + self.prisms_by_samples
    }
}

/// Averages E and ν per prism by scan conversion (see the module doc); returns how many prisms got
/// a measured value. Others keep theirs.
pub fn average_materials(mesh: &mut PrismMesh, youngs_modulus_pa: &Volume, poisson_ratio: &Volume) -> Result<usize> {
    scan_convert_materials(mesh, youngs_modulus_pa, poisson_ratio).map(|s| s.measured())
}

/// Per-prism outcome of the scan conversion.
enum Outcome {
    Voxels { e: f64, nu: f64, inside: usize, soft: usize, tet: usize },
    NoSoftVoxel { inside: usize, tet: usize },
    Samples { e: f64, nu: f64, tet: usize },
    Unchanged { tet: usize },
}

/// Averages E and ν per prism over the soft voxel centres inside it (module doc), in parallel
/// over prisms, and reports the counts. E and ν must share one grid.
pub fn scan_convert_materials(
    mesh: &mut PrismMesh,
    youngs_modulus_pa: &Volume,
    poisson_ratio: &Volume,
) -> Result<MaterialStats> {
    check_grids(youngs_modulus_pa, poisson_ratio)?;
    mesh.validate()?;
    let outcomes: Vec<Outcome> = mesh
        .prisms
        .par_iter()
        .map(|pr| {
            let x = pr.map(|i| mesh.nodes[i as usize]);
            let (mut se, mut snu, mut inside, mut soft) = (0.0, 0.0, 0usize, 0usize);
            let tet = scan_prism(&x, youngs_modulus_pa, |idx| {
                inside += 1;
                let (e, nu) = (youngs_modulus_pa.data.get_f64(idx), poisson_ratio.data.get_f64(idx));
                if e > 0.0 && e.is_finite() && nu.is_finite() {
                    se += e;
                    snu += nu.clamp(0.0, 0.5);
                    soft += 1;
                }
            });
            match (inside, soft) {
                (0, _) => match sample_average(&x, youngs_modulus_pa, poisson_ratio) {
                    Some((e, nu)) => Outcome::Samples { e, nu, tet },
                    None => Outcome::Unchanged { tet },
                },
                (_, 0) => Outcome::NoSoftVoxel { inside, tet },
                _ => Outcome::Voxels { e: se / soft as f64, nu: snu / soft as f64, inside, soft, tet },
            }
        })
        .collect();
    let mut s = MaterialStats::default();
    for (k, o) in outcomes.into_iter().enumerate() {
        let (value, tet) = match o {
            Outcome::Voxels { e, nu, inside, soft, tet } => {
                s.prisms_by_voxels += 1;
                s.voxels_inside += inside;
                s.voxels_soft += soft;
                (Some((e, nu)), tet)
            }
            Outcome::NoSoftVoxel { inside, tet } => {
                s.prisms_unchanged += 1;
                s.voxels_inside += inside;
                (None, tet)
            }
            Outcome::Samples { e, nu, tet } => {
                s.prisms_by_samples += 1;
                (Some((e, nu)), tet)
            }
            Outcome::Unchanged { tet } => {
                s.prisms_unchanged += 1;
                (None, tet)
            }
        };
        s.points_by_tetrahedra += tet;
        if let Some((e, nu)) = value {
            mesh.youngs_modulus_pa[k] = e;
            mesh.poisson_ratio[k] = nu;
        }
    }
    s.mean_voxels_per_prism = s.voxels_inside as f64 / mesh.n_prisms() as f64;
    Ok(s)
}

/// Linear indices (x fastest) of the voxel centres of `grid` inside the prism with node positions
/// `x_mm` (mesh order), under the module's tie rule.
pub fn voxels_in_prism(x_mm: &[[f64; 3]; 6], grid: &Volume) -> Vec<usize> {
    let mut out = vec![];
    scan_prism(x_mm, grid, |i| out.push(i));
    out
}

fn check_grids(e: &Volume, nu: &Volume) -> Result<()> {
    for (name, v) in [("Young's modulus", e), ("Poisson ratio", nu)] {
        v.sanity_check().map_err(|m| Error::invalid(format!("{name} volume: {m}")))?;
    }
    if e.dims != nu.dims || e.spacing_mm != nu.spacing_mm || e.origin_mm != nu.origin_mm {
        return Err(Error::invalid(format!(
            "E and ν volumes must share one grid, got dims {:?} / {:?}, spacing {:?} / {:?} mm, origin {:?} / {:?} mm; \
             take both from one segmentation",
            e.dims, nu.dims, e.spacing_mm, nu.spacing_mm, e.origin_mm, nu.origin_mm
        )));
    }
    Ok(())
}

/// Calls `visit` with the linear index of every voxel centre inside the prism; returns how many
/// centres were decided on the tetrahedral split.
fn scan_prism(x: &[[f64; 3]; 6], grid: &Volume, mut visit: impl FnMut(usize)) -> usize {
    let mut lo = [0usize; 3];
    let mut hi = [0usize; 3];
    for a in 0..3 {
        let (mn, mx) = x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(m, n), p| (m.min(p[a]), n.max(p[a])));
        // A hair wider than the box, so that centres on its faces are tested rather than lost to rounding.
        let l = ((mn - grid.origin_mm[a]) / grid.spacing_mm[a] - 1e-7).ceil().max(0.0);
        let h = ((mx - grid.origin_mm[a]) / grid.spacing_mm[a] + 1e-7).floor();
        if !(h >= l) || h < 0.0 || l > (grid.dims[a] - 1) as f64 {
            return 0;
        }
        lo[a] = l as usize;
        hi[a] = (h as usize).min(grid.dims[a] - 1);
    }
    let shape = Shape::new(x);
    let mut tet = 0;
    for k in lo[2]..=hi[2] {
        for j in lo[1]..=hi[1] {
            for i in lo[0]..=hi[0] {
                let p = grid.world_mm([i as f64, j as f64, k as f64]);
                let (inside, by_tets) = shape.contains(p);
                tet += by_tets as usize;
                if inside {
                    visit(grid.index(i, j, k));
                }
            }
        }
    }
    tet
}

/// A prism prepared for inside tests.
struct Shape {
    /// `x = c[0] + ξ c[1] + η c[2] + ζ c[3] + ξζ c[4] + ηζ c[5]`.
    c: [[f64; 3]; 6],
    /// Non-degenerate tetrahedra of the split `(0,1,2,3), (1,2,3,4), (2,3,4,5)`: first vertex and
    /// the inverse of `[v1 − v0, v2 − v0, v3 − v0]`.
    tets: Vec<([f64; 3], [[f64; 3]; 3])>,
    /// Two collapsed edges: the P6 map is the tetrahedron, decide on it directly.
    tetrahedron: bool,
    /// `|det J|` below which Newton gives up: 1e-6 of its value at the centroid.
    singular_det: f64,
    /// Quick rejection: `(n, lo, hi)` with `lo ≤ n·x ≤ hi` over the nodes, so over the whole
    /// prism (every point is a convex combination of the nodes), widened by a hair.
    slabs: Vec<([f64; 3], f64, f64)>,
}

impl Shape {
    fn new(x: &[[f64; 3]; 6]) -> Self {
        let d = |a: usize, b: usize| sub(x[a], x[b]);
        let c = [x[0], d(1, 0), d(2, 0), d(3, 0), sub(d(4, 3), d(1, 0)), sub(d(5, 3), d(2, 0))];
        let scale = (0..6).flat_map(|a| (0..6).map(move |b| (a, b))).map(|(a, b)| norm(d(a, b))).fold(0.0, f64::max);
        let mut tets = vec![];
        for t in [[0, 1, 2, 3], [1, 2, 3, 4], [2, 3, 4, 5]] {
            let m = [d(t[1], t[0]), d(t[2], t[0]), d(t[3], t[0])];
            if let Some(inv) = inverse_columns(m, 1e-12 * scale.powi(3)) {
                tets.push((x[t[0]], inv));
            }
        }
        let collapsed = (0..3).filter(|&i| x[i] == x[i + 3]).count();
        // Bottom and top normals and rough side normals: thin or slanted prisms have large
        // bounding boxes, and these slabs spare Newton most of their centres.
        let mut slabs = vec![];
        let mid = |a: usize, b: usize| sub(x[b], x[a]);
        let mut normals = vec![cross(mid(0, 1), mid(0, 2)), cross(mid(3, 4), mid(3, 5))];
        for i in 0..3 {
            let j = (i + 1) % 3;
            let along = [0, 1, 2].map(|a| x[j][a] - x[i][a] + x[j + 3][a] - x[i + 3][a]);
            let up = [0, 1, 2].map(|a| x[i + 3][a] - x[i][a] + x[j + 3][a] - x[j][a]);
            normals.push(cross(along, up));
        }
        for n in normals {
            let len = norm(n);
            if len > 1e-12 * scale * scale {
                let n = n.map(|v| v / len);
                let (lo, hi) = x
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| (l.min(dot(n, *p)), h.max(dot(n, *p))));
                slabs.push((n, lo - 1e-7 * scale, hi + 1e-7 * scale));
            }
        }
        let mut shape = Self { c, tets, tetrahedron: collapsed == 2, singular_det: 0.0, slabs };
        let [c0, c1, c2] = shape.columns([1.0 / 3.0, 1.0 / 3.0, 0.5]);
        shape.singular_det = 1e-6 * dot(c0, cross(c1, c2)).abs();
        shape
    }

    /// Whether `p` is inside (tie rule applied), and whether the tetrahedra decided it.
    fn contains(&self, p: [f64; 3]) -> (bool, bool) {
        if self.slabs.iter().any(|&(n, lo, hi)| !(lo..=hi).contains(&dot(n, p))) {
            return (false, false);
        }
        if !self.tetrahedron {
            if let Some(inside) = self.contains_p6(p) {
                return (inside, false);
            }
        }
        let inside = self.tets.iter().any(|(v0, inv)| {
            let l = mul(inv, sub(p, *v0));
            let dl = mul(inv, TIE_DIRECTION);
            claims(&[1.0 - l[0] - l[1] - l[2], l[0], l[1], l[2]], &[-dl[0] - dl[1] - dl[2], dl[0], dl[1], dl[2]])
        });
        (inside, !self.tetrahedron)
    }

    /// Newton inversion of the P6 map from the centroid; `None` on a (nearly) singular Jacobian or
    /// without convergence.
    fn contains_p6(&self, p: [f64; 3]) -> Option<bool> {
        let c = &self.c;
        let mut r = [1.0 / 3.0, 1.0 / 3.0, 0.5];
        for _ in 0..30 {
            let [xi, eta, zeta] = r;
            let x: [f64; 3] = std::array::from_fn(|a| {
                c[0][a] + xi * c[1][a] + eta * c[2][a] + zeta * (c[3][a] + xi * c[4][a] + eta * c[5][a])
            });
            let inv = self.jacobian_inverse(r)?;
            let step = mul(&inv, sub(x, p));
            r = [r[0] - step[0], r[1] - step[1], r[2] - step[2]];
            if step.iter().zip(&r).all(|(s, r)| s.abs() < 1e-13 * r.abs().max(1.0)) {
                let dr = mul(&self.jacobian_inverse(r)?, TIE_DIRECTION);
                let g = [r[0], r[1], 1.0 - r[0] - r[1], r[2], 1.0 - r[2]];
                let dg = [dr[0], dr[1], -dr[0] - dr[1], dr[2], -dr[2]];
                return Some(claims(&g, &dg));
            }
            if r.iter().any(|v| !(v.abs() < 1e6)) {
                return None;
            }
        }
        None
    }

    /// Columns `∂x/∂ξ, ∂x/∂η, ∂x/∂ζ` of the Jacobian.
    fn columns(&self, r: [f64; 3]) -> [[f64; 3]; 3] {
        let c = &self.c;
        [
            std::array::from_fn(|a| c[1][a] + r[2] * c[4][a]),
            std::array::from_fn(|a| c[2][a] + r[2] * c[5][a]),
            std::array::from_fn(|a| c[3][a] + r[0] * c[4][a] + r[1] * c[5][a]),
        ]
    }

    /// Inverse of `∂x/∂(ξ, η, ζ)`; `None` where `|det J|` falls below 1e-6 of its centroid value
    /// (for a valid prism only next to a collapsed edge, where `∂x/∂ζ` vanishes).
    fn jacobian_inverse(&self, r: [f64; 3]) -> Option<[[f64; 3]; 3]> {
        inverse_columns(self.columns(r), self.singular_det)
    }
}

/// True when every constraint `g ≥ 0` holds, a constraint within [`TOLERANCE`] of 0 holding iff
/// it grows along the tie direction (`dg > 0`).
fn claims(g: &[f64], dg: &[f64]) -> bool {
    g.iter().zip(dg).all(|(&g, &dg)| g > TOLERANCE || (g >= -TOLERANCE && dg > 0.0))
}

/// Inverse (row-major) of the matrix with columns `m`; `None` if `|det| ≤ tol`.
fn inverse_columns(m: [[f64; 3]; 3], tol: f64) -> Option<[[f64; 3]; 3]> {
    let det = dot(m[0], cross(m[1], m[2]));
    if !(det.abs() > tol) {
        return None;
    }
    // Rows of the inverse are the reciprocal basis: (m1 × m2, m2 × m0, m0 × m1) / det.
    Some([cross(m[1], m[2]), cross(m[2], m[0]), cross(m[0], m[1])].map(|row| row.map(|v| v / det)))
}

/// The previous rule: trilinear samples at the centroid and at barycentric (2/3, 1/6, 1/6)-type
/// positions at ¼ and ¾ height, skipping rigid or ignored ones; `None` without a soft sample.
fn sample_average(x: &[[f64; 3]; 6], e: &Volume, nu: &Volume) -> Option<(f64, f64)> {
    let at = |w: [f64; 3], h: f64| -> [f64; 3] {
        std::array::from_fn(|c| (0..3).map(|i| w[i] * ((1.0 - h) * x[i][c] + h * x[i + 3][c])).sum())
    };
    let mut pts = vec![at([1.0 / 3.0; 3], 0.5)];
    for h in [0.25, 0.75] {
        for w in
            [[2.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0], [1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0], [1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0]]
        {
            pts.push(at(w, h));
        }
    }
    let (mut se, mut snu, mut n) = (0.0, 0.0, 0usize);
    for q in pts {
        if let (Some(ev), Some(nv)) = (e.sample_mm(q), nu.sample_mm(q)) {
            if ev > 0.0 && ev.is_finite() && nv.is_finite() {
                se += ev;
                snu += nv.clamp(0.0, 0.5);
                n += 1;
            }
        }
    }
    (n > 0).then(|| (se / n as f64, snu / n as f64))
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn mul(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

#[cfg(test)]
#[path = "voxel_materials_measure_tests.rs"]
mod measure_tests;
#[cfg(test)]
#[path = "voxel_materials_tests.rs"]
mod tests;
