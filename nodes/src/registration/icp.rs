//! Iterative closest point, point-to-plane variant, between two triangle meshes.

use super::mask::ChartMask;
use super::nn_grid::PointGrid;
use crate::decl::{Declared, Field};
use crate::{Error, Result, Transform, TriMesh};
use nalgebra::{Matrix4, Matrix6, Rotation3, Vector3, Vector6};
use serde::{Deserialize, Serialize};

/// Parameters of [`icp_point_to_plane`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IcpParams {
    /// Maximum number of ICP iterations. Default 50, valid 1..=10000.
    pub max_iterations: usize,
    /// Stop when the last update moved every participating source point by less than this (mm).
    /// Default 1e-6, valid > 0.
    pub tolerance_mm: f64,
    /// Pairs farther apart than this are rejected as outliers (mm); 0 disables rejection.
    /// Default 10, valid ≥ 0.
    pub outlier_distance_mm: f64,
    /// Fewest accepted pairs before the fit fails. Default 6, valid ≥ 6.
    pub min_pairs: usize,
}

impl Default for IcpParams {
    fn default() -> Self {
        Self { max_iterations: 50, tolerance_mm: 1e-6, outlier_distance_mm: 10.0, min_pairs: 6 }
    }
}

impl IcpParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !(1..=10000).contains(&self.max_iterations) {
            return Err(Error::invalid(format!("max_iterations must be in 1..=10000, got {}", self.max_iterations)));
        }
        if !(self.tolerance_mm > 0.0 && self.tolerance_mm.is_finite()) {
            return Err(Error::invalid(format!("tolerance_mm must be > 0, got {}", self.tolerance_mm)));
        }
        if !(self.outlier_distance_mm >= 0.0 && self.outlier_distance_mm.is_finite()) {
            return Err(Error::invalid(format!(
                "outlier_distance_mm must be ≥ 0 (0 = off), got {}",
                self.outlier_distance_mm
            )));
        }
        if self.min_pairs < 6 {
            return Err(Error::invalid(format!("min_pairs must be ≥ 6, got {}", self.min_pairs)));
        }
        Ok(())
    }
}

/// The ICP node's parameters: the iteration settings (the rest of [`IcpParams`] at its
/// defaults) and which source vertices take part.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IcpRefineParams {
    /// See [`IcpParams::max_iterations`]. Default 50.
    pub max_iterations: usize,
    /// See [`IcpParams::tolerance_mm`]. Default 1e-6 mm.
    pub tolerance_mm: f64,
    /// See [`IcpParams::outlier_distance_mm`]. Default 10 mm.
    pub outlier_distance_mm: f64,
    /// Chart boxes selecting the source vertices that take part. Default: all.
    pub mask: ChartMask,
    /// Cylinder axis (x, y) for φ when the source mesh has no chart, mm. Default (0, 0).
    pub axis_xy_mm: [f64; 2],
    /// Per-vertex attribute of the source selecting vertices (> 0.5) instead of `mask`; empty =
    /// use `mask`. Default empty.
    pub mask_attribute: String,
}

impl Default for IcpRefineParams {
    fn default() -> Self {
        let d = IcpParams::default();
        Self {
            max_iterations: d.max_iterations,
            tolerance_mm: d.tolerance_mm,
            outlier_distance_mm: d.outlier_distance_mm,
            mask: ChartMask::default(),
            axis_xy_mm: [0.0, 0.0],
            mask_attribute: String::new(),
        }
    }
}

impl Declared for IcpRefineParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::int("max_iterations", 1, 10_000, "", "iteration limit"),
            Field::float("tolerance_mm", 0.0, 10.0, "mm", "stop when the RMS changes less than this"),
            Field::float("outlier_distance_mm", 0.0, 1e4, "mm", "reject pairs farther apart (0 = off)"),
            Field::record::<ChartMask>(
                "mask",
                "ChartMask",
                "source vertices that take part: (keep: [(phi_deg: (min, max), z_mm: (min, max))], drop: [...]); empty = all",
            ),
            Field::floats("axis_xy_mm", 2, -1e4, 1e4, "mm", "cylinder axis for φ when the source mesh has no chart"),
            Field::string(
                "mask_attribute",
                "per-vertex attribute of the source selecting vertices (> 0.5); empty = use `mask`",
            ),
        ]
    }

    fn validate(&self) -> Result<()> {
        self.mask.validate().map_err(|e| {
            Error::invalid(format!(
                "`mask` has an invalid box: {}",
                match e {
                    Error::InvalidInput(m) => m,
                    other => other.to_string(),
                }
            ))
        })?;
        if !self.mask.is_all() && !self.mask_attribute.is_empty() {
            return Err(Error::invalid(
                "`mask_attribute` is set while mask boxes are given too: give either mask boxes or `mask_attribute`, not both",
            ));
        }
        Ok(())
    }
}

impl IcpRefineParams {
    /// The ICP iteration parameters.
    pub fn icp(&self) -> IcpParams {
        IcpParams {
            max_iterations: self.max_iterations,
            tolerance_mm: self.tolerance_mm,
            outlier_distance_mm: self.outlier_distance_mm,
            ..Default::default()
        }
    }
}

/// Outcome of an ICP run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IcpResult {
    /// Refined map from source-mesh to target-mesh coordinates.
    pub target_from_source: Transform,
    /// Iterations performed.
    pub iterations: usize,
    /// True when the update fell below `tolerance_mm` before `max_iterations`.
    pub converged: bool,
    /// Point-to-plane RMS distance (mm) of the accepted pairs at the final transform.
    pub rms_mm: f64,
    /// Accepted pairs at the final transform.
    pub n_pairs: usize,
    /// Point-to-plane distance (mm) per source vertex at the final transform; NaN where the
    /// vertex is masked out or rejected as an outlier.
    pub residuals_mm: Vec<f64>,
    /// Point-to-plane RMS (mm) before each iteration's update.
    pub rms_history_mm: Vec<f64>,
}

/// Refines `initial` (target_from_source) so the source mesh's vertices lie on the target surface.
///
/// Each iteration pairs every participating source vertex $p_i = T(s_i)$ with its nearest target
/// vertex $q_i$ (uniform-grid search) and that vertex's normal $n_i$, rejects pairs farther than
/// `outlier_distance_mm`, and solves the linearised point-to-plane problem (Chen & Medioni 1991;
/// Low 2004) $\min \sum_i ((p_i - c)\times n_i\cdot\omega + n_i\cdot t + (p_i - q_i)\cdot n_i)^2$
/// about the pair centroid $c$ by SVD; the update is applied as an exact rotation
/// $R = \exp([\omega]_\times)$. `source_mask` (one bool per source vertex) restricts which vertices
/// participate, e.g. regions that surgery does not change.
///
/// Warnings: ICP finds a local minimum; start from a landmark fit. On surfaces with symmetry
/// (planes, cylinders) some motions are unconstrained and are left at the initial value.
pub fn icp_point_to_plane(
    source: &TriMesh,
    target: &TriMesh,
    initial: &Transform,
    source_mask: Option<&[bool]>,
    params: &IcpParams,
) -> Result<IcpResult> {
    params.validate()?;
    for (name, m) in [("source", source), ("target", target)] {
        m.sanity_check().map_err(|e| Error::invalid(format!("ICP {name} mesh: {e}")))?;
    }
    if let Some(mask) = source_mask {
        if mask.len() != source.n_vertices() {
            return Err(Error::invalid(format!(
                "ICP source mask has {} entries for {} vertices",
                mask.len(),
                source.n_vertices()
            )));
        }
    }
    if target.n_triangles() == 0 {
        return Err(Error::invalid("ICP target mesh has no triangles, so no normals; pass a surface"));
    }
    let normals = match &target.normals {
        Some(n) => n.clone(),
        None => target.compute_normals(),
    };
    let grid = PointGrid::new(&target.positions);
    let max_d = if params.outlier_distance_mm > 0.0 { params.outlier_distance_mm } else { f64::INFINITY };
    let active: Vec<usize> = (0..source.n_vertices()).filter(|&i| source_mask.is_none_or(|m| m[i])).collect();
    let mut m = initial.to_matrix();
    let mut history = vec![];
    let mut converged = false;
    let mut iterations = 0;
    for _ in 0..params.max_iterations {
        iterations += 1;
        let pairs = correspond(&m, source, &active, target, &normals, &grid, max_d);
        if pairs.len() < params.min_pairs {
            return Err(Error::Numerical(format!(
                "ICP found only {} pairs within {max_d} mm (need {}); improve the initial alignment or raise outlier_distance_mm",
                pairs.len(),
                params.min_pairs
            )));
        }
        let rms = (pairs.iter().map(|p| p.3 * p.3).sum::<f64>() / pairs.len() as f64).sqrt();
        history.push(rms);
        let mut c = Vector3::zeros();
        for p in &pairs {
            c += p.0;
        }
        c /= pairs.len() as f64;
        let mut ata = Matrix6::<f64>::zeros();
        let mut atb = Vector6::<f64>::zeros();
        let mut rmax: f64 = 0.0;
        for (p, _q, n, r) in &pairs {
            let d = p - c;
            rmax = rmax.max(d.norm());
            let cr = d.cross(n);
            let row = Vector6::new(cr.x, cr.y, cr.z, n.x, n.y, n.z);
            ata += row * row.transpose();
            atb -= row * *r;
        }
        let svd = ata.svd(true, true);
        let tol = svd.singular_values.max() * 1e-10;
        let x = svd.solve(&atb, tol).map_err(|e| Error::Numerical(format!("ICP 6×6 solve failed: {e}")))?;
        let omega = Vector3::new(x[0], x[1], x[2]);
        let t = Vector3::new(x[3], x[4], x[5]);
        let rot = Rotation3::new(omega);
        // update(p) = R (p − c) + c + t
        let mut upd = Matrix4::<f64>::identity();
        upd.fixed_view_mut::<3, 3>(0, 0).copy_from(rot.matrix());
        upd.fixed_view_mut::<3, 1>(0, 3).copy_from(&(c + t - rot * c));
        m = upd * m;
        if m.iter().any(|v| !v.is_finite()) {
            return Err(Error::Numerical("ICP produced a non-finite transform".into()));
        }
        if omega.norm() * rmax + t.norm() < params.tolerance_mm {
            converged = true;
            break;
        }
    }
    let pairs_final = correspond(&m, source, &active, target, &normals, &grid, max_d);
    let mut residuals = vec![f64::NAN; source.n_vertices()];
    let ss: f64 = pairs_final.iter().map(|p| p.3 * p.3).sum();
    for &i in &active {
        let p = Transform::from_matrix(&m).apply(source.positions[i]);
        if let Some((j, _)) = grid.nearest(p, max_d) {
            let n = Vector3::from(normals[j]);
            residuals[i] = ((Vector3::from(p) - Vector3::from(target.positions[j])).dot(&n)).abs();
        }
    }
    let n_pairs = pairs_final.len();
    Ok(IcpResult {
        target_from_source: Transform::from_matrix(&m),
        iterations,
        converged,
        rms_mm: (ss / n_pairs.max(1) as f64).sqrt(),
        n_pairs,
        residuals_mm: residuals,
        rms_history_mm: history,
    })
}

type Pair = (Vector3<f64>, Vector3<f64>, Vector3<f64>, f64);

/// (moved source point, target point, target normal, signed point-to-plane distance) per pair.
fn correspond(
    m: &Matrix4<f64>,
    source: &TriMesh,
    active: &[usize],
    target: &TriMesh,
    normals: &[[f64; 3]],
    grid: &PointGrid,
    max_d: f64,
) -> Vec<Pair> {
    use rayon::prelude::*;
    let t = Transform::from_matrix(m);
    active
        .par_iter()
        .filter_map(|&i| {
            let p = t.apply(source.positions[i]);
            let (j, _) = grid.nearest(p, max_d)?;
            let n = Vector3::from(normals[j]);
            let (p, q) = (Vector3::from(p), Vector3::from(target.positions[j]));
            Some((p, q, n, (p - q).dot(&n)))
        })
        .collect()
}

#[cfg(test)]
mod decl_tests {
    use super::*;
    use crate::registration::{FitMethod, FitParams};

    #[test]
    fn the_node_defaults_are_the_algorithm_defaults() {
        assert_eq!(IcpRefineParams::default().icp(), IcpParams::default());
    }

    #[test]
    fn fit_method_names_match_the_declared_choices() {
        let crate::decl::FieldKind::Choice(names) = FitParams::fields()[0].kind.clone() else { panic!("choice") };
        let want = [FitMethod::Rigid, FitMethod::Similarity, FitMethod::Affine];
        for (n, m) in names.iter().zip(want) {
            let got: FitMethod = serde_json::from_value(serde_json::json!(n)).expect("each choice is a method");
            assert_eq!(got, m);
            assert_eq!(serde_json::to_value(m).unwrap(), serde_json::json!(n));
        }
        assert_eq!(FitParams::default().method, FitMethod::Rigid);
    }

    fn with_mask(mask: &str, attr: &str) -> IcpRefineParams {
        IcpRefineParams { mask: ron::from_str(mask).unwrap(), mask_attribute: attr.into(), ..Default::default() }
    }

    #[test]
    fn mask_parameters_are_checked_and_the_message_names_the_field() {
        assert!(IcpRefineParams::default().validate().is_ok());
        let boxed = "(keep:[(phi_deg:(-90.0,90.0),z_mm:(-15.0,120.0))],drop:[])";
        assert!(with_mask(boxed, "").validate().is_ok());
        assert!(with_mask("(keep:[],drop:[])", "unaltered").validate().is_ok());
        let reversed = "(keep:[(phi_deg:(90.0,-90.0),z_mm:(-15.0,120.0))],drop:[])";
        let e = with_mask(reversed, "").validate().unwrap_err().to_string();
        assert!(e.contains("`mask` has an invalid box: keep box phi_deg (90.0, -90.0)"), "{e}");
        let e = with_mask(boxed, "unaltered").validate().unwrap_err().to_string();
        assert!(e.contains("`mask_attribute`") && !e.contains("`mask`"), "placed at mask_attribute: {e}");
    }
}
