//! Finite elements for the facial tissue model (thesis ch. 3–4, spec §11–§17).
//!
//! Responsibilities, kept apart:
//! * [`barycentric`]: parameter-plane triangle geometry and the Jacobians `J_1`, `J_2`;
//! * [`quadrature`]: reference-cell rules, named by exact degree;
//! * [`sparse`]: assembly into faer matrices, Dirichlet elimination, factorisations and PCG;
//! * [`elastic_curve`]: the 1D warm-up of ch. 3 (Hermite cubics vs Ritz).

// Index loops mirror the tensor notation of the thesis; negated comparisons deliberately reject NaN.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod barycentric;
pub mod c1_elasticity;
#[cfg(test)]
mod c1_elasticity_tests;
pub mod elastic_curve;
pub mod elasticity;
#[cfg(test)]
mod elasticity_tests;
pub mod jet;
pub mod p12;
pub mod p6;
pub mod plate;
pub mod prism_mesh;
pub mod quadrature;
pub mod sparse;
pub mod triangle_shape;
