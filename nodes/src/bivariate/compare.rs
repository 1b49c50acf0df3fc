//! Parameters of comparing two displacement fields at landmarks (e.g. the bivariate and the
//! trivariate prediction of one surgery).

use crate::decl::{Declared, Field};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Which landmarks to read and how to label the two fields' columns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareFieldsParams {
    /// Landmarks to read (empty = all).
    pub names: Vec<String>,
    /// Column prefixes of the two fields. Default ["a", "b"].
    pub labels: Vec<String>,
}

impl Default for CompareFieldsParams {
    fn default() -> Self {
        Self { names: vec![], labels: vec!["a".into(), "b".into()] }
    }
}

impl Declared for CompareFieldsParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::strs("names", "landmarks to read (empty = all)"),
            Field::strs("labels", "column prefixes for the two fields, e.g. [\"bivariate\", \"trivariate\"]"),
        ]
    }

    /// Two different, non-empty labels.
    fn validate(&self) -> Result<()> {
        let l = &self.labels;
        if l.len() != 2 || l[0] == l[1] || l.iter().any(String::is_empty) {
            return Err(Error::invalid(format!("`labels` {l:?}: give two different, non-empty labels")));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_must_be_two_different_non_empty_names() {
        assert!(CompareFieldsParams::default().validate().is_ok());
        for bad in [vec!["a"], vec!["a", "a"], vec!["a", ""], vec!["a", "b", "c"]] {
            let p = CompareFieldsParams { labels: bad.iter().map(|s| s.to_string()).collect(), ..Default::default() };
            let msg = p.validate().unwrap_err().to_string();
            assert!(msg.contains("`labels`") && msg.contains("two different, non-empty labels"), "{msg}");
        }
    }
}
