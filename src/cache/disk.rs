//! The on-disk cache: a key → entry table beside a content-addressed blob store.
//!
//! Layout under the cache root (default `.faceflow/cache` beside the graph):
//! `entries/ab/<key>.json` (what a node produced for that key), `blobs/cd/<hash>` (encoded
//! [`Data`], named by blake3 of its bytes), `runs/<graph>.json` (the last run's manifest, for
//! `explain`) and `tmp/`. Every file is written to `tmp/` and renamed into place, and an entry is
//! written only after all its blobs, so a run killed at any moment leaves either a complete
//! entry or none. Blobs are verified against their name on every read; a mismatch deletes the
//! blob and reports it, so a corrupted entry is recomputed, never used.

use crate::port::{hex, Data, Hash, PortType};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// One output recorded in an entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutRecord {
    /// Output port.
    pub port: String,
    /// Its type.
    pub ty: PortType,
    /// blake3 of the blob, hex.
    pub hash: String,
    /// Blob size in bytes.
    pub size: u64,
    /// Voxel count of a volume output (so `--max-voxels` holds for cached values too).
    #[serde(default)]
    pub voxels: Option<u64>,
}

/// What one node run produced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// Node kind.
    pub kind: String,
    /// Node implementation version.
    pub version: u32,
    /// Node name in the graph that produced it (informational).
    pub node: String,
    /// Outputs, sorted by port.
    pub outputs: Vec<OutRecord>,
    /// Seconds the computation took.
    pub run_secs: f64,
    /// Unix time of creation.
    pub created_unix: u64,
    /// Files the node wrote (absolute path, blake3 hex): the entry is a hit only while each
    /// still has this content.
    #[serde(default)]
    pub written: Vec<WrittenFile>,
}

/// A file a node wrote, with the content hash it wrote.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WrittenFile {
    /// Absolute path.
    pub path: PathBuf,
    /// blake3 of its content, hex.
    pub hash: String,
}

/// Cache I/O failures.
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    /// The file system refused.
    #[error("cache I/O failed: {source} (path: {})", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// The folder is not a Faceflow cache: nothing in it is touched.
    #[error("{} is not a Faceflow cache (it has no {MARKER} marker and holds other files); choose an empty or new folder with --cache-dir", .0.display())]
    NotACache(PathBuf),
    /// A blob's content does not match its hash (deleted; the producer re-runs).
    #[error("cache blob {hash} is corrupt ({why}); it was removed and will be recomputed")]
    Corrupt {
        /// The blob's hash.
        hash: String,
        /// What was wrong.
        why: String,
    },
}

/// The file that marks a folder as a Faceflow cache; maintenance refuses folders without it.
pub const MARKER: &str = "FACEFLOW-CACHE";
const MARKER_TEXT: &str =
    "This folder is a Faceflow cache: `faceflow cache clear` may delete the files it made here.\n";
const SUBDIRS: [&str; 4] = ["entries", "blobs", "runs", "tmp"];

/// Whether a file name is one the cache writes under `sub` (all else is left alone).
fn is_cache_name(sub: &str, name: &str) -> bool {
    let hex64 = |s: &str| s.len() == 64 && s.bytes().all(|b| b.is_ascii_hexdigit());
    match sub {
        "blobs" => hex64(name),
        "entries" => name.strip_suffix(".json").is_some_and(hex64),
        "runs" => name.ends_with(".json"),
        // Temp files: `<pid>-<nanos>-<name>` and `probe-<pid>`.
        _ => {
            name.starts_with("probe-")
                || name.split('-').next().is_some_and(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
        }
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CacheError + '_ {
    move |source| CacheError::Io { path: path.to_path_buf(), source }
}

/// A disk cache rooted at a folder.
#[derive(Clone, Debug)]
pub struct DiskCache {
    root: PathBuf,
}

/// Totals reported by `faceflow cache stats`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Stats {
    /// Entry count.
    pub entries: usize,
    /// Blob count.
    pub blobs: usize,
    /// Total blob bytes.
    pub blob_bytes: u64,
    /// Leftover temporary files (from killed runs).
    pub tmp_files: usize,
}

/// Whether `root` holds anything besides the cache's own sub-folders.
fn has_foreign_entries(root: &Path) -> Result<bool, CacheError> {
    Ok(std::fs::read_dir(root)
        .map_err(io(root))?
        .flatten()
        .any(|e| !SUBDIRS.contains(&e.file_name().to_string_lossy().as_ref())))
}

impl DiskCache {
    /// Opens (creating if needed) a cache folder for a run; fails clearly if it is not writable
    /// or is a folder that is not a Faceflow cache.
    pub fn open(root: &Path) -> Result<Self, CacheError> {
        std::fs::create_dir_all(root).map_err(io(root))?;
        Self::claim(root)?;
        for sub in SUBDIRS {
            let d = root.join(sub);
            std::fs::create_dir_all(&d).map_err(io(&d))?;
        }
        let probe = root.join("tmp").join(format!("probe-{}", std::process::id()));
        let probed = std::fs::write(&probe, b"ok").map_err(io(&probe));
        let _ = std::fs::remove_file(&probe);
        probed?;
        Ok(Self { root: root.to_path_buf() })
    }

    /// Opens an existing cache for maintenance (`stats`, `gc`, `clear`): writes nothing, so it
    /// works on a full disk, and refuses a folder without the cache's marker file.
    ///
    /// An empty folder is an empty cache: a run killed between creating the folder and
    /// writing its marker (the first thing written in it) leaves exactly that.
    pub fn open_existing(root: &Path) -> Result<Self, CacheError> {
        let empty = || std::fs::read_dir(root).map(|mut d| d.next().is_none()).unwrap_or(false);
        if !root.join(MARKER).is_file() && !empty() {
            return Err(CacheError::NotACache(root.to_path_buf()));
        }
        Ok(Self { root: root.to_path_buf() })
    }

    /// Writes the marker into a new or empty folder, adopts a cache made before markers
    /// existed (nothing but the cache's own sub-folders), and refuses anything else.
    fn claim(root: &Path) -> Result<(), CacheError> {
        let marker = root.join(MARKER);
        if marker.is_file() {
            return Ok(());
        }
        if has_foreign_entries(root)? {
            return Err(CacheError::NotACache(root.to_path_buf()));
        }
        std::fs::write(&marker, MARKER_TEXT).map_err(io(&marker))
    }

    /// The cache folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    fn entry_path(&self, key: &Hash) -> PathBuf {
        let k = hex(key);
        self.root.join("entries").join(&k[..2]).join(format!("{k}.json"))
    }

    fn blob_path(&self, hash: &str) -> PathBuf {
        self.root.join("blobs").join(&hash[..2.min(hash.len())]).join(hash)
    }

    /// Writes `bytes` to `dest` atomically (temp file, then rename).
    ///
    /// No fsync: a rename is atomic against a killed process, and after a power loss any
    /// half-written file fails its hash check on read and is recomputed.
    pub fn write_atomic(&self, dest: &Path, bytes: &[u8]) -> Result<(), CacheError> {
        if let Some(parent) = dest.parent() {
            std::fs::create_dir_all(parent).map_err(io(parent))?;
        }
        let tmp = self.root.join("tmp").join(format!(
            "{}-{}-{}",
            std::process::id(),
            std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0),
            dest.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default()
        ));
        let written = std::fs::File::create(&tmp).and_then(|mut f| f.write_all(bytes)).map_err(io(&tmp));
        // A failed write (a full disk) leaves no partial temp file behind.
        let moved = written.and_then(|_| std::fs::rename(&tmp, dest).map_err(io(dest)));
        if moved.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        moved
    }

    /// The entry for a key, if present and readable (an unreadable one is removed).
    pub fn entry(&self, key: &Hash) -> Option<Entry> {
        let p = self.entry_path(key);
        let bytes = std::fs::read(&p).ok()?;
        match serde_json::from_slice::<Entry>(&bytes) {
            Ok(e) if e.outputs.iter().all(|o| self.has_blob(&o.hash, o.size)) => Some(e),
            _ => {
                let _ = std::fs::remove_file(&p);
                None
            }
        }
    }

    /// Whether a blob exists with the recorded size (its content is verified on read).
    pub fn has_blob(&self, hash: &str, size: u64) -> bool {
        std::fs::metadata(self.blob_path(hash)).map(|m| m.len() == size).unwrap_or(false)
    }

    /// Reads and verifies a blob.
    pub fn read_blob(&self, hash: &str) -> Result<Data, CacheError> {
        let p = self.blob_path(hash);
        let bytes = std::fs::read(&p).map_err(io(&p))?;
        let actual = hex(blake3::hash(&bytes).as_bytes());
        if actual != hash {
            let _ = std::fs::remove_file(&p);
            return Err(CacheError::Corrupt { hash: hash.into(), why: format!("content hashes to {actual}") });
        }
        Data::decode(&bytes).map_err(|why| {
            let _ = std::fs::remove_file(&p);
            CacheError::Corrupt { hash: hash.into(), why }
        })
    }

    /// Stores encoded bytes under their hash (skipped when already present).
    pub fn put_blob(&self, hash: &str, bytes: &[u8]) -> Result<(), CacheError> {
        let p = self.blob_path(hash);
        if self.has_blob(hash, bytes.len() as u64) {
            return Ok(());
        }
        self.write_atomic(&p, bytes)
    }

    /// Records an entry (after its blobs).
    pub fn put_entry(&self, key: &Hash, e: &Entry) -> Result<(), CacheError> {
        let json = serde_json::to_vec_pretty(e).expect("entries serialise");
        self.write_atomic(&self.entry_path(key), &json)
    }

    /// Removes an entry (e.g. when one of its blobs turned out corrupt).
    pub fn remove_entry(&self, key: &Hash) {
        let _ = std::fs::remove_file(self.entry_path(key));
    }

    /// Path of a graph's last-run manifest.
    pub fn manifest_path(&self, graph_id: &str) -> PathBuf {
        self.root.join("runs").join(format!("{graph_id}.json"))
    }

    /// The cache's own files under one of its sub-folders: regular files (never links) with
    /// the names the cache gives, at most two levels down. Links are not followed, so a linked
    /// `tmp/` or `blobs/xx` can never lead a deletion outside the cache.
    fn walk(&self, sub: &str) -> Vec<PathBuf> {
        let mut out = vec![];
        let mut stack = vec![(self.root.join(sub), 0)];
        while let Some((d, depth)) = stack.pop() {
            if !std::fs::symlink_metadata(&d).is_ok_and(|m| m.is_dir()) {
                continue;
            }
            let Ok(rd) = std::fs::read_dir(&d) else {
                continue;
            };
            for e in rd.flatten() {
                let Ok(ft) = e.file_type() else { continue };
                if ft.is_dir() && depth == 0 && matches!(sub, "entries" | "blobs") {
                    stack.push((e.path(), depth + 1));
                } else if ft.is_file() && is_cache_name(sub, &e.file_name().to_string_lossy()) {
                    out.push(e.path());
                }
            }
        }
        out
    }

    /// Counts entries, blobs and leftovers.
    pub fn stats(&self) -> Stats {
        let blobs = self.walk("blobs");
        Stats {
            entries: self.walk("entries").len(),
            blob_bytes: blobs.iter().filter_map(|b| std::fs::metadata(b).ok()).map(|m| m.len()).sum(),
            blobs: blobs.len(),
            tmp_files: self.walk("tmp").len(),
        }
    }

    /// Removes temp files, entries with missing blobs, unreferenced blobs, and then the oldest
    /// entries until the blobs fit in `max_bytes`. Returns (entries removed, bytes freed).
    pub fn gc(&self, max_bytes: Option<u64>) -> (usize, u64) {
        for t in self.walk("tmp") {
            let _ = std::fs::remove_file(t);
        }
        let mut entries: Vec<(PathBuf, Entry)> = self
            .walk("entries")
            .into_iter()
            .filter_map(|p| {
                let e = std::fs::read(&p).ok().and_then(|b| serde_json::from_slice::<Entry>(&b).ok());
                match e {
                    Some(e) if e.outputs.iter().all(|o| self.has_blob(&o.hash, o.size)) => Some((p, e)),
                    _ => {
                        let _ = std::fs::remove_file(&p);
                        None
                    }
                }
            })
            .collect();
        let mut removed = 0;
        entries.sort_by_key(|(_, e)| std::cmp::Reverse(e.created_unix));
        if let Some(limit) = max_bytes {
            let mut total = 0u64;
            let mut seen = std::collections::HashSet::new();
            entries.retain(|(p, e)| {
                let add: u64 = e.outputs.iter().filter(|o| !seen.contains(&o.hash)).map(|o| o.size).sum();
                if total + add > limit {
                    let _ = std::fs::remove_file(p);
                    removed += 1;
                    false
                } else {
                    total += add;
                    seen.extend(e.outputs.iter().map(|o| o.hash.clone()));
                    true
                }
            });
        }
        let live: std::collections::HashSet<String> =
            entries.iter().flat_map(|(_, e)| e.outputs.iter().map(|o| o.hash.clone())).collect();
        let mut freed = 0;
        for b in self.walk("blobs") {
            let name = b.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
            if !live.contains(&name) {
                freed += std::fs::metadata(&b).map(|m| m.len()).unwrap_or(0);
                let _ = std::fs::remove_file(&b);
            }
        }
        (removed, freed)
    }

    /// Deletes every file the cache made (entries, blobs, manifests, temp files) and the
    /// sub-folders left empty; anything else in the folder stays.
    pub fn clear(&self) -> Result<(), CacheError> {
        for sub in SUBDIRS {
            for f in self.walk(sub) {
                std::fs::remove_file(&f).map_err(io(&f))?;
            }
            for d in ["entries", "blobs"].iter().filter(|&&d| d == sub) {
                let dir = self.root.join(d);
                if std::fs::symlink_metadata(&dir).is_ok_and(|m| m.is_dir()) {
                    for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
                        if e.file_type().is_ok_and(|t| t.is_dir()) {
                            let _ = std::fs::remove_dir(e.path());
                        }
                    }
                }
            }
        }
        Ok(())
    }
}
