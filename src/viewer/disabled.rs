//! [`Viewer`] in a build without the `viewer` feature: a type with no values, so every call
//! site compiles unchanged and none of them can be reached.

use super::{Target, NO_VIEWER};
use crate::port::Data;
use std::sync::Arc;

/// No recording can exist in this build; [`Viewer::open`] always fails.
pub enum Viewer {}

impl Viewer {
    /// Always fails: this build has no Rerun viewer.
    pub fn open(_target: &Target, _recording_id: &str) -> Result<Self, String> {
        Err(NO_VIEWER.into())
    }

    /// Unreachable (no `Viewer` exists).
    pub fn set_run(&self, _run: i64) {
        match *self {}
    }

    /// Unreachable (no `Viewer` exists).
    pub fn log_outputs(&self, _node: &str, _outputs: &[(String, Arc<Data>)]) {
        match *self {}
    }

    /// Unreachable (no `Viewer` exists).
    pub fn log_text(&self, _node: &str, _level: &str, _text: &str) {
        match *self {}
    }

    /// Unreachable (no `Viewer` exists).
    pub fn flush(&self) {
        match *self {}
    }
}
