//! Spring forces after the bone moves (eq. 6.1) and their surface loads (eqs. 6.2–6.3).
//!
//! Sign convention: `d = (x_b^j + τ_j) − (x_s^i + u_i)` points from the (displaced) skin end to
//! the (moved) skull end; the force on the skin is
//! `f_i = k_c Σ_s c_s (‖d‖ − ℓ_s) d/‖d‖`, so a stretched spring (‖d‖ > ℓ) pulls the skin towards
//! the bone and a compressed one pushes it away. `f_i` is a traction (N/mm² of skin, `c_s` in
//! N/mm³); it is interpolated linearly (N3) over each patch and tested with the plate–membrane
//! shape functions Φ: `F = ∫ Φ Σ_i N3_i f_i du dv = L f` per Cartesian component.

use rayon::prelude::*;

use super::springs::SpringMesh;
use crate::fem::barycentric::ParamTriangle;
use crate::fem::plate::{PlateMembraneParams, SurfaceDofs, SurfaceElement, SurfaceMesh};
use crate::fem::quadrature::TriangleRule;
use crate::fem::sparse::{mat_vec, SparseMatrix};
use crate::fem::triangle_shape::{N9Star, N12};
use crate::{Error, Result};
use faer::sparse::{SparseColMat, Triplet};

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm3(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn check_len(what: &str, got: usize, want: usize) -> Result<()> {
    if got != want {
        return Err(Error::invalid(format!("{what} has {got} vectors for {want} vertices; give one per vertex")));
    }
    Ok(())
}

/// Current axis of every spring, `d = (x_b + τ) − (x_s + u)`.
fn axes(springs: &SpringMesh, skin_u: &[[f64; 3]], bone_u: &[[f64; 3]]) -> Vec<[f64; 3]> {
    springs
        .springs
        .iter()
        .map(|s| {
            let (i, j) = (s.skin as usize, s.skull as usize);
            let b = springs.skull_mm[j];
            let x = springs.skin_mm[i];
            sub(
                [b[0] + bone_u[j][0], b[1] + bone_u[j][1], b[2] + bone_u[j][2]],
                [x[0] + skin_u[i][0], x[1] + skin_u[i][1], x[2] + skin_u[i][2]],
            )
        })
        .collect()
}

/// Stretch `‖d‖ − ℓ` (mm) of every spring at the given skin and bone displacements.
pub fn spring_stretch_mm(springs: &SpringMesh, skin_u: &[[f64; 3]], bone_u: &[[f64; 3]]) -> Result<Vec<f64>> {
    check_len("skin displacement", skin_u.len(), springs.skin_mm.len())?;
    check_len("bone displacement", bone_u.len(), springs.skull_mm.len())?;
    Ok(axes(springs, skin_u, bone_u).iter().zip(&springs.springs).map(|(d, s)| norm3(*d) - s.rest_length_mm).collect())
}

/// Eq. 6.1: the traction (N/mm²) on each skin vertex from all its springs, at skin displacement
/// `skin_u` (mm, zero for the first load step) and bone displacement `bone_u` (mm per skull
/// vertex). `force_scale` is the thesis's `k_c`. A spring of zero current length keeps its rest
/// direction (zero-rest-length springs act as `c·d`).
pub fn spring_forces(
    springs: &SpringMesh,
    skin_u: &[[f64; 3]],
    bone_u: &[[f64; 3]],
    force_scale: f64,
) -> Result<Vec<[f64; 3]>> {
    check_len("skin displacement", skin_u.len(), springs.skin_mm.len())?;
    check_len("bone displacement", bone_u.len(), springs.skull_mm.len())?;
    let mut f = vec![[0.0; 3]; springs.skin_mm.len()];
    for (d, s) in axes(springs, skin_u, bone_u).iter().zip(&springs.springs) {
        if s.stiffness_n_per_mm3 == 0.0 {
            continue;
        }
        let len = norm3(*d);
        let dir = if len > 1e-12 * s.rest_length_mm.max(1.0) {
            d.map(|x| x / len)
        } else {
            let r = sub(springs.skull_mm[s.skull as usize], springs.skin_mm[s.skin as usize]);
            let l = norm3(r);
            if l == 0.0 {
                [0.0; 3]
            } else {
                r.map(|x| x / l)
            }
        };
        let m = force_scale * s.stiffness_n_per_mm3 * (len - s.rest_length_mm);
        for c in 0..3 {
            f[s.skin as usize][c] += m * dir[c];
        }
    }
    Ok(f)
}

/// Eq. 6.1 linearised about the rest axes `n₀` (small displacements, like the trivariate
/// model's linear elasticity): `f_i = k_c Σ_s c_s n₀ (n₀·(τ_j − u_i))`. Linear, so the bivariate
/// solve converges in one step.
pub fn spring_forces_linearised(
    springs: &SpringMesh,
    skin_u: &[[f64; 3]],
    bone_u: &[[f64; 3]],
    force_scale: f64,
) -> Result<Vec<[f64; 3]>> {
    check_len("skin displacement", skin_u.len(), springs.skin_mm.len())?;
    check_len("bone displacement", bone_u.len(), springs.skull_mm.len())?;
    let mut f = vec![[0.0; 3]; springs.skin_mm.len()];
    for s in &springs.springs {
        let k = force_scale * s.stiffness_n_per_mm3;
        if k == 0.0 {
            continue;
        }
        let (i, j) = (s.skin as usize, s.skull as usize);
        let rel = sub(bone_u[j], skin_u[i]);
        let d0 = sub(springs.skull_mm[j], springs.skin_mm[i]);
        let l = norm3(d0);
        for c in 0..3 {
            f[i][c] +=
                if l > 0.0 { k * d0[c] * (0..3).map(|a| d0[a] * rel[a]).sum::<f64>() / (l * l) } else { k * rel[c] };
        }
    }
    Ok(f)
}

/// Springs whose current axis points against its rest axis (`d·d₀ ≤ 0`): the bone end has moved
/// past the skin end, where eq. 6.1 flips from pushing to pulling.
pub fn turned_over_springs(springs: &SpringMesh, skin_u: &[[f64; 3]], bone_u: &[[f64; 3]]) -> usize {
    axes(springs, skin_u, bone_u)
        .iter()
        .zip(&springs.springs)
        .filter(|(d, s)| {
            let d0 = sub(springs.skull_mm[s.skull as usize], springs.skin_mm[s.skin as usize]);
            s.stiffness_n_per_mm3 > 0.0 && s.rest_length_mm > 0.0 && (0..3).map(|a| d[a] * d0[a]).sum::<f64>() <= 0.0
        })
        .count()
}

/// Tangent of eq. 6.1 per skin vertex, `T_i ≈ −∂f_i/∂u_i = k_c Σ_s c_s (n nᵀ + max(0, 1 − ℓ/‖d‖)
/// (I − n nᵀ))` along the current axes `n = d/‖d‖` (`c_s I` for a spring of zero current length).
/// The lateral (geometric) term of a compressed spring is negative; it is dropped so `T_i` stays
/// positive semidefinite. At rest (`u = τ = 0`) this is `k_c Σ c n₀n₀ᵀ`.
pub fn spring_tangents(
    springs: &SpringMesh,
    skin_u: &[[f64; 3]],
    bone_u: &[[f64; 3]],
    force_scale: f64,
) -> Result<Vec<[[f64; 3]; 3]>> {
    spring_tangents_with(springs, skin_u, bone_u, force_scale, false)
}

/// [`spring_tangents`], optionally keeping the negative lateral term of compressed springs
/// (`full = true`: the exact `−∂f_i/∂u_i`, indefinite where springs are compressed by more than
/// the plate and the other springs hold; a spring shorter than 1e-6 ℓ counts as `c I`).
pub fn spring_tangents_with(
    springs: &SpringMesh,
    skin_u: &[[f64; 3]],
    bone_u: &[[f64; 3]],
    force_scale: f64,
    full: bool,
) -> Result<Vec<[[f64; 3]; 3]>> {
    check_len("skin displacement", skin_u.len(), springs.skin_mm.len())?;
    check_len("bone displacement", bone_u.len(), springs.skull_mm.len())?;
    let mut t = vec![[[0.0; 3]; 3]; springs.skin_mm.len()];
    for (d, s) in axes(springs, skin_u, bone_u).iter().zip(&springs.springs) {
        let k = force_scale * s.stiffness_n_per_mm3;
        if k == 0.0 {
            continue;
        }
        let l = norm3(*d);
        // A spring of (nearly) zero current length has no axis: c I.
        let along = l > 0.0 && l > 1e-6 * s.rest_length_mm;
        let lateral = match (along, full) {
            (false, _) => 1.0,
            (true, false) => (1.0 - s.rest_length_mm / l).max(0.0),
            (true, true) => 1.0 - s.rest_length_mm / l,
        };
        let ti = &mut t[s.skin as usize];
        for a in 0..3 {
            for b in 0..3 {
                let nn = if along { d[a] * d[b] / (l * l) } else { 0.0 };
                let id = if a == b { 1.0 } else { 0.0 };
                ti[a][b] += k * (nn + lateral * (id - nn));
            }
        }
    }
    Ok(t)
}

/// `L[dof][node] = ∫ Φ_dof N3_node du dv` (eq. 6.3 with the N3 force field of eq. 6.2):
/// `n_dofs × n_nodes`, so the load of one component is `L f`.
pub fn load_interpolation(
    mesh: &SurfaceMesh,
    dofs: &SurfaceDofs,
    params: &PlateMembraneParams,
) -> Result<SparseMatrix> {
    let rule = TriangleRule::vertex_collapsed(params.quadrature_order)?;
    let per: Vec<Vec<Triplet<usize, usize, f64>>> = (0..mesh.triangles.len())
        .into_par_iter()
        .map(|t| {
            let tri_nodes = mesh.triangles[t];
            let tri = ParamTriangle::new(tri_nodes.map(|i| mesh.nodes_uv[i as usize]))
                .map_err(|e| Error::invalid(format!("triangle {t}: {e}")))?;
            let ld = dofs.element_dofs(&tri_nodes);
            let mut le = vec![[0.0; 3]; ld.len()];
            let (n9, n12) = (N9Star::new(tri), N12::new(tri));
            for (p, w) in rule.points.iter().zip(&rule.weights) {
                let phi: Vec<f64> = match dofs.element {
                    SurfaceElement::N9Star => n9.eval(*p).iter().map(|j| j.v).collect(),
                    SurfaceElement::N12 => n12.eval(*p).iter().map(|j| j.v).collect(),
                };
                let jxw = w * 2.0 * tri.area;
                for (a, fa) in phi.iter().enumerate() {
                    for k in 0..3 {
                        le[a][k] += jxw * fa * p[k];
                    }
                }
            }
            Ok(ld
                .iter()
                .zip(le)
                .flat_map(|(&d, row)| (0..3).map(move |k| Triplet::new(d, tri_nodes[k] as usize, row[k])))
                .collect())
        })
        .collect::<Result<_>>()?;
    let triplets: Vec<_> = per.into_iter().flatten().collect();
    SparseColMat::try_new_from_triplets(dofs.n_dofs(), mesh.nodes_uv.len(), &triplets)
        .map_err(|e| Error::Numerical(format!("load interpolation assembly failed: {e:?}")))
}

/// The three right-hand sides `F_c = L f_c` (c = x, y, z) of nodal tractions `f`.
pub fn surface_loads(l: &SparseMatrix, forces: &[[f64; 3]]) -> [Vec<f64>; 3] {
    std::array::from_fn(|c| mat_vec(l, &forces.iter().map(|f| f[c]).collect::<Vec<_>>()))
}
