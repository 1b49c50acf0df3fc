//! The catalog: every node kind the engine knows, each wrapping a `faceflow-nodes` algorithm.

mod bivariate;
mod bivariate_expressions;
mod evaluation;
mod expressions;
mod fem;
mod helpers;
mod imaging;
mod mesh;
mod model_mesh;
mod plan_basis;
mod registration;
mod render;
mod scan_model;
mod surgery;
mod util;

use crate::node::Node;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Node kinds by name.
#[derive(Clone, Default)]
pub struct Catalog {
    kinds: BTreeMap<&'static str, Arc<dyn Node>>,
}

impl Catalog {
    /// The catalog with every shipped node kind.
    pub fn standard() -> Self {
        let mut c = Catalog::default();
        util::register(&mut c);
        imaging::register(&mut c);
        fem::register(&mut c);
        model_mesh::register(&mut c);
        plan_basis::register(&mut c);
        mesh::register(&mut c);
        registration::register(&mut c);
        render::register(&mut c);
        surgery::register(&mut c);
        evaluation::register(&mut c);
        expressions::register(&mut c);
        scan_model::register(&mut c);
        bivariate::register(&mut c);
        bivariate_expressions::register(&mut c);
        c
    }
    /// Adds a kind (tests add their own).
    pub fn register(&mut self, node: impl Node + 'static) {
        let kind = node.spec().kind;
        assert!(self.kinds.insert(kind, Arc::new(node)).is_none(), "node kind `{kind}` registered twice");
    }
    /// Looks a kind up.
    pub fn get(&self, kind: &str) -> Option<Arc<dyn Node>> {
        self.kinds.get(kind).cloned()
    }
    /// All kind names, sorted.
    pub fn kinds(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.kinds.keys().copied()
    }
    /// All kinds, sorted by name.
    pub fn nodes(&self) -> impl Iterator<Item = &Arc<dyn Node>> {
        self.kinds.values()
    }
}
