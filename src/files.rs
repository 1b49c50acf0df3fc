//! Files a graph names: content hashes of what it reads (a file with its companions, or a
//! folder's files) and path normalisation. A leaf module: graph loading and the cache use it.

use crate::port::Hash;
use std::collections::HashSet;
use std::io::{Error, ErrorKind};
use std::path::{Path, PathBuf};

/// Most files hashed under one folder parameter; a folder beyond it is refused, not walked for minutes.
const MAX_FILES: usize = 100_000;

/// blake3 of one regular file (a FIFO or device is refused: reading it could block forever).
pub fn hash_file(p: &Path) -> std::io::Result<Hash> {
    let f = open_regular(p)?;
    let mut h = blake3::Hasher::new();
    h.update_reader(f)?;
    Ok(*h.finalize().as_bytes())
}

/// Opens `p` for reading only if it is a regular file (after following links).
pub fn open_regular(p: &Path) -> std::io::Result<std::fs::File> {
    let m = std::fs::metadata(p)?;
    if !m.is_file() {
        return Err(Error::new(ErrorKind::InvalidInput, format!("{} is not a regular file", p.display())));
    }
    std::fs::File::open(p)
}

/// blake3 of a file and the companion files its reader opens (a MetaImage's data file, an OBJ's
/// materials and textures), or of a folder's sorted (relative name, content) pairs. Link loops
/// are detected, special files refused, and folders limited to 100,000 files.
pub fn hash_path(p: &Path) -> std::io::Result<Hash> {
    let mut h = blake3::Hasher::new();
    if std::fs::metadata(p)?.is_dir() {
        let mut files = vec![];
        let mut seen = HashSet::new();
        walk(p, &mut seen, &mut files)?;
        files.sort();
        for f in files {
            h.update(f.strip_prefix(p).unwrap_or(&f).to_string_lossy().as_bytes());
            h.update(&[0]);
            h.update(&hash_file(&f)?);
        }
    } else {
        h.update(&hash_file(p)?);
        for c in faceflow_nodes::companions::companion_files(p) {
            h.update(c.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default().as_bytes());
            h.update(&[0]);
            h.update(&hash_file(&c)?);
        }
    }
    Ok(*h.finalize().as_bytes())
}

fn walk(dir: &Path, seen: &mut HashSet<PathBuf>, files: &mut Vec<PathBuf>) -> std::io::Result<()> {
    let canon = std::fs::canonicalize(dir)?;
    if !seen.insert(canon) {
        return Err(Error::new(ErrorKind::InvalidInput, format!("symbolic-link loop at {}", dir.display())));
    }
    for e in std::fs::read_dir(dir)? {
        let path = e?.path();
        let m = std::fs::metadata(&path)?;
        if m.is_dir() {
            walk(&path, seen, files)?;
        } else if m.is_file() {
            files.push(path);
            if files.len() > MAX_FILES {
                return Err(Error::new(
                    ErrorKind::InvalidInput,
                    format!("{} holds more than {MAX_FILES} files", dir.display()),
                ));
            }
        }
        // Sockets, FIFOs and devices inside a folder are not data: skipped.
    }
    Ok(())
}

/// `p` made absolute against the working directory, with `.` and `..` removed lexically.
pub fn absolute(p: &Path) -> PathBuf {
    // An empty path is the working directory (`Path::new("a.ron").parent()` is empty).
    let p = if p.as_os_str().is_empty() { Path::new(".") } else { p };
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let mut out = PathBuf::new();
    for c in abs.components() {
        match c {
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

/// Checks a report path before anything runs: it must end in `.html` or `.htm`, must not be a
/// folder, and its nearest existing ancestor must be a folder (missing folders are created).
pub fn check_report_path(path: &Path) -> Result<(), String> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("html" | "htm")) {
        return Err(format!("the report is one HTML file: give a path ending in `.html` (got `{}`)", path.display()));
    }
    if path.is_dir() {
        return Err(format!("`{}` is a folder; give a file name such as `report.html` inside it", path.display()));
    }
    let mut anc = path.parent();
    while let Some(a) = anc {
        if a.as_os_str().is_empty() || a.is_dir() {
            return Ok(());
        }
        if a.exists() {
            return Err(format!(
                "`{}` is a file, so the report `{}` cannot be written below it",
                a.display(),
                path.display()
            ));
        }
        anc = a.parent();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn companions_change_the_hash_and_loops_are_refused() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("v.mhd"), "ElementDataFile = v.raw\n").unwrap();
        std::fs::write(d.path().join("v.raw"), [0u8; 4]).unwrap();
        let a = hash_path(&d.path().join("v.mhd")).unwrap();
        std::fs::write(d.path().join("v.raw"), [1u8; 4]).unwrap();
        assert_ne!(a, hash_path(&d.path().join("v.mhd")).unwrap(), "the data file is in the hash");
        #[cfg(unix)]
        {
            let sub = d.path().join("loop");
            std::fs::create_dir(&sub).unwrap();
            std::os::unix::fs::symlink(&sub, sub.join("again")).unwrap();
            let e = hash_path(d.path()).unwrap_err();
            assert!(e.to_string().contains("loop"), "{e}");
        }
    }
}
