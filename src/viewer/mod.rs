//! Rerun logging: every node output under `/<node>/<port>`, a text log per node under
//! `/<node>/log`, on a `run` timeline (one step per executed node).
//!
//! # Thread safety
//! A [`Viewer`] wraps a `rerun::RecordingStream`, which is thread-safe and batches internally;
//! the CLI logs from its event thread only, never while the scheduler holds state.
//!
//! # Without the `viewer` feature
//! `cargo build --no-default-features` leaves rerun out (the fuzz targets build the engine this
//! way: rerun under a sanitizer is too slow to build). Parsing a [`Target`] then always fails
//! with [`NO_VIEWER`], so `--rerun …` is refused on the command line, and [`Viewer`] is a type
//! with no values.

#[cfg(feature = "viewer")]
mod convert;
#[cfg(not(feature = "viewer"))]
mod disabled;
#[cfg(feature = "viewer")]
mod stream;

#[cfg(not(feature = "viewer"))]
pub use disabled::Viewer;
use std::path::PathBuf;
#[cfg(feature = "viewer")]
pub use stream::Viewer;

/// How Faceflow's LPS axes map to the viewer: +x towards the patient's left, +y posterior,
/// +z superior (right-handed), so the viewer shows the anatomy unmirrored.
#[cfg(feature = "viewer")]
pub fn lps_view_coordinates() -> rerun::ViewCoordinates {
    rerun::ViewCoordinates::LBU()
}

/// The message for `--rerun` in a build without the `viewer` feature.
pub const NO_VIEWER: &str = "this build has no Rerun viewer (built without the `viewer` feature)";

/// Where the recording goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// Start a viewer (the `rerun` binary from `pip install rerun-sdk==0.36.*`) and stream to it.
    Spawn,
    /// Stream to a running viewer at a gRPC address (default `rerun+http://127.0.0.1:9876/proxy`).
    Connect(Option<String>),
    /// Write an `.rrd` file.
    Save(PathBuf),
}

impl std::str::FromStr for Target {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if cfg!(not(feature = "viewer")) {
            return Err(NO_VIEWER.into());
        }
        match s.split_once('=') {
            None if s == "spawn" => Ok(Target::Spawn),
            None if s == "connect" => Ok(Target::Connect(None)),
            Some(("connect", addr)) => Ok(Target::Connect(Some(addr.into()))),
            Some(("save", path)) if !path.is_empty() => Ok(Target::Save(path.into())),
            _ => Err(format!("`{s}` is not spawn, connect[=ADDR] or save=PATH")),
        }
    }
}
