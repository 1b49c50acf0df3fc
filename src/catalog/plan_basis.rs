//! What-if planning beyond the thesis: the soft-tissue responses to unit moves of each bone
//! region, solved once on the factorised model, so that any plan is a weighted sum.
//!
//! `PlanBasis` solves one right-hand side per generator and region; `ApplyPlanBasis` turns
//! the plan's transforms into weights and sums. With `basis: "affine"` (12 generators per
//! region, see `faceflow_nodes::surgery::affine_basis`) the sum equals the direct solve up to
//! round-off for any rigid move; `ApplyPlanBasis` reports that difference when the direct
//! solve is connected.

use super::fem::{elastic_params, factorised_model, inverted_message, mesh_with_poisson, solve_in_steps};
use super::helpers::checked;
use crate::node::{outputs, Ctx, NodeError, Outputs};
use crate::port::Data;
use faceflow_nodes::expression::superpose::FieldBasis;
use faceflow_nodes::fem::prism_mesh::PrismMesh;
use faceflow_nodes::fem::quality::inverted_prisms;
use faceflow_nodes::fem::shell::bottom_and_top_nodes;
use faceflow_nodes::fem::solve::deformed_top;
use faceflow_nodes::surgery::affine_basis::{
    affine_generator, affine_weights, ApplyPlanBasisParams, PlanBasisParams, AFFINE_NAMES, N_AFFINE,
};
use faceflow_nodes::surgery::cut_bands::cut_band;
use faceflow_nodes::{Cell, Landmarks, Prescribed, Table, Transform, TriMesh, VectorField};
use rayon::prelude::*;
use std::time::Instant;

/// A bone region: its name, reference point (mm) and skull-side nodes.
type Region = (String, [f64; 3], Vec<u32>);

/// Region names, reference points and disjoint node sets (later regions win shared nodes).
fn regions(ctx: &Ctx<'_>, p: &PlanBasisParams, landmarks: &Landmarks) -> Result<Vec<Region>, NodeError> {
    let (names, refs) = (&p.regions, &p.references);
    if names.len() != refs.len() {
        return Err(NodeError::Other(format!(
            "`regions` has {} names but `references` {}: give one reference landmark per region",
            names.len(),
            refs.len()
        )));
    }
    let sets = ctx.inputs_of::<Prescribed>("sets")?;
    if sets.len() != names.len() {
        return Err(NodeError::Other(format!(
            "`regions` names {} regions but the `sets` input lists {} node sets: give one per region, in order",
            names.len(),
            sets.len()
        )));
    }
    let mut out = vec![];
    for ((name, r), set) in names.iter().zip(refs).zip(sets) {
        let c = landmarks.get(r).ok_or_else(|| {
            NodeError::Other(format!(
                "region `{name}`: reference landmark `{r}` is missing (have: {})",
                landmarks.names().join(", ")
            ))
        })?;
        let mut nodes: Vec<u32> = set.components.iter().map(|c| c.0).collect();
        nodes.dedup();
        out.push((name.clone(), c, nodes));
    }
    for k in 0..out.len() {
        let later: std::collections::BTreeSet<u32> = out[k + 1..].iter().flat_map(|r| r.2.iter().copied()).collect();
        out[k].2.retain(|n| !later.contains(n));
    }
    Ok(out)
}

pub(super) fn run_basis(ctx: &Ctx<'_>, p: &PlanBasisParams) -> Result<Outputs, NodeError> {
    let input_mesh: &PrismMesh = ctx.input("mesh")?;
    let mesh = mesh_with_poisson(p.poisson_ratio, input_mesh)?;
    let mesh: &PrismMesh = &mesh;
    let fixed: &Prescribed = ctx.input("fixed")?;
    let landmarks: &Landmarks = ctx.input("landmarks")?;
    let regions = regions(ctx, p, landmarks)?;
    // The prescribed set: fixed nodes, then each region's (all three components).
    let mut owner: std::collections::BTreeMap<u32, Option<usize>> =
        fixed.components.iter().map(|c| (c.0, None)).collect();
    for (k, r) in regions.iter().enumerate() {
        for &n in &r.2 {
            owner.insert(n, Some(k));
        }
    }
    // The same ramp over the cuts as MergePrescribed's over [fixed, regions…]: linear in the
    // moves, so each generator carries it exactly.
    let segments: std::collections::BTreeMap<u32, usize> =
        owner.iter().map(|(&n, o)| (n, o.map_or(0, |k| k + 1))).collect();
    let ramp = checked(cut_band(&mesh.nodes, &segments, p.cut_band_mm))?;
    let dofs: Vec<(u32, u8)> = owner.keys().flat_map(|&n| (0..3u8).map(move |c| (n, c))).collect();
    let params = elastic_params(p.formulation.as_str(), "direct");
    let (model, reused, factor_s) = factorised_model(ctx, mesh, &dofs, &params, &[])?;
    let (_, top) = bottom_and_top_nodes(mesh);
    let skin = checked(deformed_top(mesh, &vec![[0.0; 3]; mesh.nodes.len()]))?;
    let total = regions.len() * N_AFFINE;
    let t0 = Instant::now();
    (ctx.progress)(0.5, &format!("solving {total} unit moves on one factorisation"));
    let names: Vec<String> =
        regions.iter().flat_map(|(name, _, _)| AFFINE_NAMES.iter().map(move |g| format!("{name}.{g}"))).collect();
    // One right-hand side per (region, generator), built in parallel.
    let cases: Vec<Vec<f64>> = (0..regions.len() * N_AFFINE)
        .into_par_iter()
        .map(|kg| {
            let (k, g) = (kg / N_AFFINE, kg % N_AFFINE);
            let c = regions[k].1;
            dofs.iter()
                .map(|&(n, comp)| {
                    let at = |m: u32| match owner[&m] {
                        Some(o) if o == k => affine_generator(g, mesh.nodes[m as usize], c)[comp as usize],
                        _ => 0.0,
                    };
                    ramp.get(&n).map_or_else(|| at(n), |b| b.blend(at(n), at))
                })
                .collect()
        })
        .collect();
    let no_forces = vec![[0.0; 3]; mesh.nodes.len()];
    let rhs: Vec<(&[f64], &[[f64; 3]])> = cases.iter().map(|v| (v.as_slice(), no_forces.as_slice())).collect();
    let sols = checked(model.solve_displacements_with_forces(&rhs))?;
    let fields: Vec<f64> = sols.iter().flat_map(|sol| top.iter().flat_map(|&n| sol[n as usize])).collect();
    let nodal_fields: Vec<f64> = sols.iter().flat_map(|sol| sol.iter().flatten().copied()).collect();
    let solve_s = t0.elapsed().as_secs_f64();
    // Times and the reuse flag differ between runs of the same inputs: run statistics, never
    // part of the hashed `stats` table.
    ctx.stat("factorisation_reused", f64::from(u8::from(reused)), "");
    ctx.stat("factorise", if reused { 0.0 } else { factor_s }, "s");
    ctx.stat("solve", solve_s, "s");
    let nodal = FieldBasis {
        names: names.clone(),
        rest_mm: mesh.nodes.clone(),
        triangles: vec![],
        nodes: (0..mesh.nodes.len() as u32).collect(),
        displacements_mm: nodal_fields,
    };
    let basis = FieldBasis {
        names,
        rest_mm: skin.positions.clone(),
        triangles: skin.triangles.clone(),
        nodes: top.clone(),
        displacements_mm: fields,
    };
    checked(basis.validate())?;
    checked(nodal.validate())?;
    let mut t = Table::new(&["measure", "value"]);
    for (k, v) in [("regions", regions.len() as f64), ("solves", total as f64), ("skin_vertices", top.len() as f64)] {
        t.push(vec![Cell::Text(k.into()), Cell::Num(v)]);
    }
    Ok(outputs([("basis", Data::FieldBasis(basis)), ("nodal", Data::FieldBasis(nodal)), ("stats", Data::Table(t))]))
}

pub(super) fn run_apply(ctx: &Ctx<'_>, p: &ApplyPlanBasisParams) -> Result<Outputs, NodeError> {
    let basis: &FieldBasis = ctx.input("basis")?;
    let landmarks: &Landmarks = ctx.input("landmarks")?;
    let (names, refs) = (&p.regions, &p.references);
    let moves = ctx.inputs_of::<Transform>("moves")?;
    if names.len() != refs.len() || moves.len() > names.len() {
        return Err(NodeError::Other(format!(
            "give one reference landmark per region ({} regions, {} references) and at most one move per region ({} moves)",
            names.len(),
            refs.len(),
            moves.len()
        )));
    }
    let mut weights = vec![0.0; basis.n_fields()];
    for ((name, r), t) in names.iter().zip(refs).zip(moves) {
        let c = landmarks
            .get(r)
            .ok_or_else(|| NodeError::Other(format!("region `{name}`: reference landmark `{r}` is missing")))?;
        let w = checked(affine_weights(t, c))?;
        for (g, gname) in AFFINE_NAMES.iter().enumerate() {
            let field = format!("{name}.{gname}");
            let k = basis.index_of(&field).ok_or_else(|| {
                NodeError::Other(format!(
                    "the basis has no field `{field}`: PlanBasis was built for regions {:?}",
                    basis.names
                ))
            })?;
            weights[k] = w[g];
        }
    }
    let t0 = Instant::now();
    let u = checked(basis.displacement(&weights))?;
    let nodal = ctx.input_opt::<FieldBasis>("nodal")?;
    if let Some(nb) = nodal {
        if nb.names != basis.names {
            return Err(NodeError::Other(
                "`nodal` and `basis` hold different fields: connect both outputs of the same PlanBasis".into(),
            ));
        }
    }
    let u_nodal = nodal.map(|nb| checked(nb.displacement(&weights))).transpose()?;
    ctx.stat("evaluation", t0.elapsed().as_secs_f64(), "s");
    let mut t = Table::new(&["measure", "value"]);
    t.push(vec![Cell::Text("fields".into()), Cell::Num(basis.n_fields() as f64)]);
    t.push(vec![Cell::Text("skin_vertices".into()), Cell::Num(basis.n_vertices() as f64)]);
    let (skin, field) = match (ctx.input_opt::<PrismMesh>("mesh")?, nodal.zip(u_nodal)) {
        (Some(mesh), Some((nb, u_all))) => {
            if nb.n_vertices() != mesh.nodes.len() {
                return Err(NodeError::Other(format!(
                    "the nodal basis has {} nodes but the mesh {}: connect the mesh PlanBasis was built on",
                    nb.n_vertices(),
                    mesh.nodes.len()
                )));
            }
            let (u_all, increments, n_inverted) = checked_for_folds(ctx, p, mesh, u_all)?;
            t.push(vec![Cell::Text("inverted_prisms".into()), Cell::Num(n_inverted as f64)]);
            t.push(vec![Cell::Text("increments".into()), Cell::Num(increments as f64)]);
            let skin = checked(deformed_top(mesh, &u_all))?;
            (skin, VectorField { positions_mm: mesh.nodes.clone(), vectors_mm: u_all })
        }
        (Some(_), None) => return Err(NodeError::Other(
            "`mesh` is connected but `nodal` is not: the fold check needs every node's displacement (PlanBasis.nodal)"
                .into(),
        )),
        (None, nodal) => {
            let positions: Vec<[f64; 3]> =
                basis.rest_mm.iter().zip(&u).map(|(x, d)| [x[0] + d[0], x[1] + d[1], x[2] + d[2]]).collect();
            let mut skin = TriMesh::new(positions, basis.triangles.clone());
            skin.attributes.insert(
                "displacement_mm".into(),
                u.iter().map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()).collect(),
            );
            let field = match nodal {
                Some((nb, u_all)) => VectorField { positions_mm: nb.rest_mm.clone(), vectors_mm: u_all },
                None => VectorField { positions_mm: basis.rest_mm.clone(), vectors_mm: u.clone() },
            };
            (skin, field)
        }
    };
    // The skin displacement as output (after a stepped fallback, the stepped solve's).
    let u: Vec<[f64; 3]> = if field.vectors_mm.len() == u.len() {
        field.vectors_mm.clone()
    } else {
        basis.nodes.iter().map(|&n| field.vectors_mm[n as usize]).collect()
    };
    if let Some(direct) = ctx.input_opt::<VectorField>("direct")? {
        let (mut max, mut sum2) = (0.0f64, 0.0);
        for (i, &n) in basis.nodes.iter().enumerate() {
            let d = direct.vectors_mm.get(n as usize).ok_or_else(|| {
                NodeError::Other(format!(
                    "the direct field has {} vectors but the basis refers to node {n}",
                    direct.vectors_mm.len()
                ))
            })?;
            let e = ((u[i][0] - d[0]).powi(2) + (u[i][1] - d[1]).powi(2) + (u[i][2] - d[2]).powi(2)).sqrt();
            max = max.max(e);
            sum2 += e * e;
        }
        t.push(vec![Cell::Text("max_difference_to_direct_mm".into()), Cell::Num(max)]);
        t.push(vec![
            Cell::Text("max_displacement_mm".into()),
            Cell::Num(u.iter().map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()).fold(0.0, f64::max)),
        ]);
        t.push(vec![
            Cell::Text("rms_difference_to_direct_mm".into()),
            Cell::Num((sum2 / basis.n_vertices().max(1) as f64).sqrt()),
        ]);
    }
    Ok(outputs([("skin", Data::TriMesh(skin)), ("displacement", Data::VectorField(field)), ("stats", Data::Table(t))]))
}

/// Load steps of the fallback when the linear (basis) prediction folds prisms.
const FALLBACK_INCREMENTS: usize = 8;

/// The fold check on the basis prediction: returns it when at most `max_inverted_prisms` fold;
/// else, with `prescribed` connected, the direct solve of those conditions in load steps on the
/// deforming geometry (as SolveElastic's `increments: 0`); else a refusal naming the folds.
/// Returns the displacement, the load steps (1 = the basis) and the folded count.
fn checked_for_folds(
    ctx: &Ctx<'_>,
    p: &ApplyPlanBasisParams,
    mesh: &PrismMesh,
    u_all: Vec<[f64; 3]>,
) -> Result<(Vec<[f64; 3]>, usize, usize), NodeError> {
    let folded = checked(inverted_prisms(mesh, Some(&u_all)))?;
    if folded.len() <= p.max_inverted_prisms {
        return Ok((u_all, 1, folded.len()));
    }
    let Some(pres) = ctx.input_opt::<Prescribed>("prescribed")? else {
        return Err(NodeError::Other(format!(
            "{} prisms fold under the plan's linear prediction ({} allowed by max_inverted_prisms); connect `prescribed` \
             (the plan's conditions, e.g. MergePrescribed) to solve it in load steps instead",
            folded.len(),
            p.max_inverted_prisms
        )));
    };
    (ctx.progress)(0.2, &format!("{} prisms fold under the linear prediction: solving in load steps", folded.len()));
    let dofs: Vec<(u32, u8)> = pres.components.iter().map(|&(n, c, _)| (n, c)).collect();
    let values: Vec<f64> = pres.components.iter().map(|c| c.2).collect();
    let params = elastic_params("mixed", "direct");
    let (model, _, _) = factorised_model(ctx, mesh, &dofs, &params, &pres.sources)?;
    let sol = solve_in_steps(ctx, &model, mesh, &dofs, &params, &values, FALLBACK_INCREMENTS)?;
    let stepped = checked(inverted_prisms(mesh, Some(&sol.displacement_mm)))?;
    if stepped.len() > p.max_inverted_prisms {
        return Err(NodeError::Other(inverted_message(
            mesh,
            pres,
            &stepped,
            p.max_inverted_prisms,
            &format!(" (the linear prediction folded {}; so did {FALLBACK_INCREMENTS} load steps)", folded.len()),
        )));
    }
    Ok((sol.displacement_mm, FALLBACK_INCREMENTS, stepped.len()))
}
