//! The per-run report: one self-contained HTML file (images inlined as `data:` URIs) that a
//! surgeon opens in any browser.
//!
//! It is built after a run from the validated graph, the run's outcomes and timings, and the
//! node outputs (loaded from the cache tiers, so a fully cached re-run writes the same report):
//!
//! * header: graph file, date (UTC), engine version, run status;
//! * inputs: every file the graph reads (graph, includes, path parameters) with size and blake3;
//! * the surgical plan (every `SurgicalPlan` node's table, §18.4 / Table 6.1);
//! * the model: prism meshes, solver formulation and solve statistics;
//! * the material table (every `Segment` node's tissues) and the segmentation classes;
//! * timings per node (ran with milliseconds, cached, failed with the error, blocked);
//! * every PNG the run wrote (before/after renders, profile lines, error map, masks …);
//! * every other Table, Scalar and Transform output.
//!
//! The file is written to a temporary sibling and renamed into place, so a reader never sees a
//! half-written report.

mod html;
mod sections;

use crate::exec::{Engine, RunReport};
use crate::graph::Graph;
use std::path::{Path, PathBuf};

pub use crate::files::check_report_path as check_path;

/// Builds the report of `run` (a run of `graph` on `engine`) and writes it atomically to
/// `path`, creating missing folders. Returns the report's size in bytes.
pub fn write(graph: &Graph, run: &RunReport, engine: &mut Engine, path: &Path) -> Result<u64, String> {
    check_path(path)?;
    let html = sections::build(graph, run, engine, path);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create `{}`: {e}", dir.display()))?;
    }
    let tmp = temp_sibling(path);
    std::fs::write(&tmp, html.as_bytes()).map_err(|e| format!("cannot write `{}`: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("cannot move the report into place at `{}`: {e}", path.display())
    })?;
    Ok(html.len() as u64)
}

/// `.<name>.<pid>.tmp` beside `path` (same folder, so the rename is atomic).
fn temp_sibling(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "report".into());
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// `YYYY-MM-DD HH:MM:SS UTC` for seconds since the Unix epoch (proleptic Gregorian calendar).
pub fn utc_string(unix_secs: u64) -> String {
    let days = (unix_secs / 86_400) as i64;
    let rem = unix_secs % 86_400;
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC", rem / 3600, rem % 3600 / 60, rem % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_match_known_instants() {
        assert_eq!(utc_string(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc_string(951_782_400), "2000-02-29 00:00:00 UTC");
        assert_eq!(utc_string(1_798_761_599), "2026-12-31 23:59:59 UTC");
    }

    #[test]
    fn report_paths_are_checked() {
        let dir = tempfile::tempdir().unwrap();
        assert!(check_path(&dir.path().join("a/b/report.html")).is_ok());
        assert!(check_path(&dir.path().join("report.txt")).unwrap_err().contains(".html"));
        std::fs::create_dir(dir.path().join("r.html")).unwrap();
        assert!(check_path(&dir.path().join("r.html")).unwrap_err().contains("is a folder"));
        std::fs::write(dir.path().join("f"), b"x").unwrap();
        assert!(check_path(&dir.path().join("f/report.html")).unwrap_err().contains("is a file"));
    }
}
