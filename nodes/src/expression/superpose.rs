//! Precomputed fields and their linear superposition (§19.8, eqs. 7.11–7.15).
//!
//! The model is linear, so with one factorised `K` the field of any weighted sum of action-unit
//! loads is the weighted sum of the fields: `B' = B + Σ_k w_k U_k` (7.14). Composing costs 3
//! multiplications and 3 additions per unit per vertex. The kernel keeps the rest positions and
//! every field as one contiguous `f64` array (field-major, `[k][vertex][xyz]`) and runs
//! cache-sized vertex blocks, all units per block, blocks in parallel: the output block stays in
//! L1 while each field streams through once.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::emotions::{default_emotions, EmotionTable};
use crate::decl::{Declared, Field};
use crate::{Error, Result};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Vertex-block length (values, 3 per vertex) of the kernel: 4096 doubles = 32 KiB.
const BLOCK: usize = 4096;

/// Named displacement fields over one set of skin vertices (the top nodes of a prism mesh).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FieldBasis {
    /// Field names (action units, muscles or emotions), unique.
    pub names: Vec<String>,
    /// Rest positions `B` of the vertices, mm.
    #[serde(with = "crate::types::pod::vec")]
    pub rest_mm: Vec<[f64; 3]>,
    /// Skin triangles over the vertices.
    #[serde(with = "crate::types::pod::vec")]
    pub triangles: Vec<[u32; 3]>,
    /// Prism-mesh node of each vertex (empty if not from a prism mesh).
    #[serde(with = "crate::types::pod::vec")]
    pub nodes: Vec<u32>,
    /// The fields `U_k`, mm: `names.len() × rest_mm.len() × 3` values, field-major.
    #[serde(with = "crate::types::pod::vec")]
    pub displacements_mm: Vec<f64>,
}

impl FieldBasis {
    /// Number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.rest_mm.len()
    }

    /// Number of fields.
    pub fn n_fields(&self) -> usize {
        self.names.len()
    }

    /// Field `k` as `3·n_vertices` values.
    pub fn field(&self, k: usize) -> &[f64] {
        let n = 3 * self.n_vertices();
        &self.displacements_mm[k * n..(k + 1) * n]
    }

    /// Index of the field called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Checks sizes, indices, unique names and finiteness.
    pub fn validate(&self) -> Result<()> {
        let n = self.n_vertices();
        if self.displacements_mm.len() != 3 * n * self.names.len() {
            return Err(Error::invalid(format!(
                "field basis holds {} values for {} fields × {n} vertices × 3",
                self.displacements_mm.len(),
                self.names.len()
            )));
        }
        if !self.nodes.is_empty() && self.nodes.len() != n {
            return Err(Error::invalid(format!("{} node ids for {n} vertices", self.nodes.len())));
        }
        if let Some(t) = self.triangles.iter().find(|t| t.iter().any(|&i| i as usize >= n)) {
            return Err(Error::invalid(format!("triangle {t:?} references a vertex beyond the {n} vertices")));
        }
        let mut seen = std::collections::BTreeSet::new();
        if let Some(d) = self.names.iter().find(|s| !seen.insert(s.as_str())) {
            return Err(Error::invalid(format!("field `{d}` appears twice in the basis")));
        }
        if self.displacements_mm.iter().chain(self.rest_mm.iter().flatten()).any(|x| !x.is_finite()) {
            return Err(Error::invalid("field basis has a non-finite value"));
        }
        Ok(())
    }

    /// Weight per field from (name, weight) pairs; unknown names are an error naming the choices.
    pub fn weight_vector(&self, pairs: &[(String, f64)]) -> Result<Vec<f64>> {
        let mut w = vec![0.0; self.n_fields()];
        for (name, v) in pairs {
            let k = self.index_of(name).ok_or_else(|| {
                Error::invalid(format!("no field `{name}` in the basis (it has: {})", self.names.join(", ")))
            })?;
            if !v.is_finite() {
                return Err(Error::invalid(format!("weight of `{name}` is not finite")));
            }
            w[k] += v;
        }
        Ok(w)
    }

    /// The displacement `Σ w_k U_k` per vertex (mm).
    pub fn displacement(&self, weights: &[f64]) -> Result<Vec<[f64; 3]>> {
        let zero = vec![0.0; 3 * self.n_vertices()];
        let mut out = vec![0.0; zero.len()];
        superpose_into(&zero, &self.displacements_mm, weights, &mut out)?;
        Ok(out.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    }
}

/// `out = rest + Σ_k w_k fields[k]` over flat arrays (`rest.len()` values per field), parallel over
/// cache-sized blocks; zero weights are skipped.
pub fn superpose_into(rest: &[f64], fields: &[f64], weights: &[f64], out: &mut [f64]) -> Result<()> {
    let n = rest.len();
    if out.len() != n || fields.len() != n * weights.len() {
        return Err(Error::invalid(format!(
            "superpose: rest {n}, out {}, fields {} for {} weights do not fit",
            out.len(),
            fields.len(),
            weights.len()
        )));
    }
    let active: Vec<(usize, f64)> = weights.iter().copied().enumerate().filter(|&(_, w)| w != 0.0).collect();
    out.par_chunks_mut(BLOCK).enumerate().for_each(|(b, o)| {
        let start = b * BLOCK;
        o.copy_from_slice(&rest[start..start + o.len()]);
        for &(k, w) in &active {
            let f = &fields[k * n + start..k * n + start + o.len()];
            for (y, x) in o.iter_mut().zip(f) {
                *y += w * x;
            }
        }
    });
    Ok(())
}

/// The same sum without blocking, threads or flat arrays: the reference for tests and benchmarks.
pub fn superpose_naive(rest: &[[f64; 3]], fields: &[Vec<[f64; 3]>], weights: &[f64]) -> Vec<[f64; 3]> {
    let mut out = rest.to_vec();
    for (f, &w) in fields.iter().zip(weights) {
        for (o, u) in out.iter_mut().zip(f) {
            for c in 0..3 {
                o[c] += w * u[c];
            }
        }
    }
    out
}

/// The message of a domain error without its kind prefix.
fn message(e: Error) -> String {
    match e {
        Error::InvalidInput(m) => m,
        other => other.to_string(),
    }
}

/// Parameters of a superposed expression: weights per basis field, plus a base emotion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuperposeParams {
    /// Weight per basis field (dimensionless; 1 = the unit as precomputed).
    pub weights: BTreeMap<String, f64>,
    /// Base emotion to add, a name in `emotions`; "" = none.
    pub emotion: String,
    /// Scale of the emotion's activations, [0, 2]. Default 1.
    pub intensity: f64,
    /// The emotion table. Default [`default_emotions`] (Table 7.2).
    pub emotions: EmotionTable,
}

impl Default for SuperposeParams {
    fn default() -> Self {
        Self { weights: BTreeMap::new(), emotion: String::new(), intensity: 1.0, emotions: default_emotions() }
    }
}

impl Declared for SuperposeParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::record::<BTreeMap<String, f64>>(
                "weights",
                "{field: weight}",
                "weight per basis field (e.g. { \"lip_corner_puller\": 0.7 }); dimensionless, any finite value (1 = the unit as precomputed)",
            ),
            Field::string(
                "emotion",
                "base emotion to add: a name in `emotions` (default table: surprise, fear, anger, disgust, sadness, happiness); \"\" = none",
            ),
            Field::float("intensity", 0.0, 2.0, "", "scale of the emotion's Table 7.2 activations"),
            Field::record::<EmotionTable>(
                "emotions",
                "EmotionTable",
                "EmotionTable(emotions: [(name, action_units: {unit: percent 0..100})]); default: Table 7.2 as recoverable",
            ),
        ]
    }

    /// Finite weights; a valid emotion table that holds `emotion`.
    fn validate(&self) -> Result<()> {
        if let Some((k, v)) = self.weights.iter().find(|(_, v)| !v.is_finite()) {
            return Err(Error::invalid(format!("`weights`: weight of `{k}` is {v}; give a finite number")));
        }
        self.emotions.validate().map_err(|e| Error::invalid(format!("`emotions`: {}", message(e))))?;
        if !self.emotion.is_empty() && self.emotions.get(&self.emotion).is_none() {
            return Err(Error::invalid(format!(
                "`emotion`: \"{}\" is not in the emotion table (it has: {})",
                self.emotion,
                self.emotions.names().join(", ")
            )));
        }
        Ok(())
    }
}

/// Parameters of a picture grid of expressions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpressionGridParams {
    /// Output PNG.
    pub path: PathBuf,
    /// Camera of every tile: "front", "left", "right" or "top".
    pub view: String,
    /// Width (and height) of each tile, px.
    pub width_px: u32,
    /// Tiles per row.
    pub columns: usize,
    /// PNG textured onto every face through its uv (`None` = none).
    pub texture: Option<PathBuf>,
}

impl Default for ExpressionGridParams {
    fn default() -> Self {
        Self {
            path: PathBuf::from("out/expressions.png"),
            view: "front".into(),
            width_px: 320,
            columns: 3,
            texture: None,
        }
    }
}

impl Declared for ExpressionGridParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::out_file("path", "output PNG"),
            Field::choice("view", &crate::render::View::NAMES, "camera of every tile"),
            Field::int("width_px", 16, 4096, "px", "width (and height) of each tile"),
            Field::int("columns", 1, 6, "", "tiles per row"),
            Field::in_file(
                "texture",
                "PNG textured onto every face through its uv, relative to the graph file (left out = none)",
            )
            .optional(),
        ]
    }
}
