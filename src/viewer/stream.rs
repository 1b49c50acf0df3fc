//! The Rerun recording stream behind [`Viewer`] (only with the `viewer` feature).

use super::{convert, Target};
use crate::port::Data;
use std::sync::Arc;

/// A live recording.
pub struct Viewer {
    rec: rerun::RecordingStream,
    step: std::sync::atomic::AtomicI64,
}

impl Viewer {
    /// Opens a recording whose id is derived from the graph, so re-runs of one graph share it.
    pub fn open(target: &Target, recording_id: &str) -> Result<Self, String> {
        if let Target::Save(p) = target {
            if let Some(parent) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(parent).map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
            }
        }
        let b = rerun::RecordingStreamBuilder::new("faceflow").recording_id(recording_id.to_string());
        let rec = match target {
            Target::Spawn => b.spawn(),
            Target::Connect(None) => b.connect_grpc(),
            Target::Connect(Some(url)) => b.connect_grpc_opts(url.clone()),
            Target::Save(p) => b.save(p),
        }
        .map_err(|e| format!("cannot open the Rerun recording: {e}"))?;
        // LPS: +x towards the patient's left, +y posterior, +z superior (right-handed).
        let _ = rec.log_static("/", &super::lps_view_coordinates());
        Ok(Self { rec, step: std::sync::atomic::AtomicI64::new(0) })
    }

    /// Sets the `run` timeline for what follows.
    pub fn set_run(&self, run: i64) {
        self.rec.set_time_sequence("run", run);
    }

    /// Logs a node's outputs on the next step of the `node_step` timeline.
    pub fn log_outputs(&self, node: &str, outputs: &[(String, Arc<Data>)]) {
        let step = self.step.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.rec.set_time_sequence("node_step", step);
        for (port, data) in outputs {
            let path = format!("/{node}/{port}");
            if let Err(e) = convert::log_data(&self.rec, &path, data) {
                self.log_text(node, "WARN", &format!("could not log `{port}`: {e}"));
            }
        }
    }

    /// Appends a line to the node's text log.
    pub fn log_text(&self, node: &str, level: &str, text: &str) {
        let _ =
            self.rec.log(format!("/{node}/log"), &rerun::TextLog::new(text.to_string()).with_level(level.to_string()));
    }

    /// Flushes everything to the sink.
    pub fn flush(&self) {
        let _ = self.rec.flush_blocking();
    }
}
