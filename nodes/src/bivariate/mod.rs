//! The bivariate model (thesis §5.3.4.1, §5.3.5.3, §6.4.2; spec §8.2, §9.4, §12.4, §18.7): a
//! plate–membrane skin surface held on the skull by springs.
//!
//! | item | what |
//! |---|---|
//! | [`stiffness_knots`], [`stiffness_volume_from_ct`] | Table 5.5 spring-stiffness column → per-voxel c(x) (MPa) |
//! | [`series_compliance`] | eqs. 5.13–5.14: `1/c_k = Σ l_h / c_h` along a spring |
//! | [`build_spring_mesh`], [`SpringMesh`] | main + strut springs, rest lengths, stiffnesses (N/mm³) |
//! | [`spring_forces`], [`load_interpolation`], [`surface_loads`] | eq. 6.1 tractions, N3-interpolated loads (6.2–6.3) |
//! | [`alpha_beta_from_masks`], [`arc_length_chart`] | α, β per triangle from (φ, z) masks; surface parameters |
//! | [`solve_bivariate`] | (modified) Newton iteration until the spring forces settle |
//! | [`LinearBivariate`] | the linearised model factorised once: one solve per traction / bone-move case |
//!
//! Units: lengths mm; c(x) N/mm² (a 1D tissue modulus); spring stiffness `c_k` N/mm³ (traction
//! per mm of stretch, = c/ℓ for a uniform column); tractions N/mm²; α N/mm; β N·mm (with the
//! arc-length parameters `(R̄ φ, z)` in mm). The thesis leaves all of these unspecified.

// Negated comparisons deliberately reject NaN; index loops mirror the 3×3 tensor notation.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

mod compare;
mod linear;
mod loads;
mod solve;
mod springs;
mod stiffness;
mod surface;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_compare;

pub use self::compare::CompareFieldsParams;
pub use self::linear::{BivariateActionUnitBasisParams, LinearBivariate};
pub use self::loads::{
    load_interpolation, spring_forces, spring_forces_linearised, spring_stretch_mm, spring_tangents,
    spring_tangents_with, surface_loads, turned_over_springs,
};
pub use self::solve::{
    solve_bivariate, BivariateParams, BivariateSolution, SolveBivariateParams, SpringForceStats, Tangent,
};
pub use self::springs::{
    build_spring_mesh, build_spring_mesh_uniform, one_rings, Spring, SpringKind, SpringMesh, SpringMeshParams,
    SpringParams, NO_BONE_ATTRIBUTE,
};
pub use self::stiffness::{
    series_compliance, stiffness_knots, stiffness_volume_from_ct, SeriesIntegral, SpringStiffnessParams, StiffnessKnot,
    RIGID_THRESHOLD_MPA,
};
pub use self::surface::{alpha_beta_from_masks, arc_length_chart, grey_of, AlphaBeta, AlphaBetaMaskParams, ArcChart};
