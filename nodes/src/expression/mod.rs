//! Facial expression synthesis (thesis ch. 7, spec §19): muscles, their force fields, FACS
//! action units, base emotions, jaw rotation and the linear superposition of precomputed fields.
//!
//! Bottom-up (Fig. 7.17): a [`muscles::MuscleSet`] (one central fibre per muscle) → per-vertex
//! tractions and consistent nodal forces ([`force`]) → one FE solve per action unit
//! ([`facs::ActionUnit`] = weighted muscles, or a jaw rotation ([`jaw`]) as prescribed bone
//! displacement) → a [`superpose::FieldBasis`] → expressions `B' = B + Σ w_k U_k`
//! ([`superpose`], eqs. 7.11–7.15), with base emotions ([`emotions`]) as weighted action units.
//!
//! Units: mm, N, Pa (tractions), rad. Frame: patient LPS (+x left, +y posterior, +z superior).

// Index loops mirror the vector notation of the thesis; negated comparisons deliberately reject NaN.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod default_set;
pub mod emotions;
pub mod facs;
pub mod force;
pub mod jaw;
pub mod muscles;
pub mod scan_masks;
pub mod superpose;
#[cfg(test)]
mod tests;

pub(crate) mod v3 {
    //! Small 3-vector helpers.
    pub type V = [f64; 3];
    pub fn sub(a: V, b: V) -> V {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }
    pub fn add(a: V, b: V) -> V {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    }
    pub fn scale(a: V, s: f64) -> V {
        [a[0] * s, a[1] * s, a[2] * s]
    }
    pub fn dot(a: V, b: V) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
    pub fn cross(a: V, b: V) -> V {
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    }
    pub fn norm(a: V) -> f64 {
        dot(a, a).sqrt()
    }
    /// `a / |a|`, or `None` for a (near-)zero vector.
    pub fn unit(a: V) -> Option<V> {
        let n = norm(a);
        (n > 1e-300 && n.is_finite()).then(|| scale(a, 1.0 / n))
    }
}
