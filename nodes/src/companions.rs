//! The files a reader opens besides the one it is given: a MetaImage header's data file, an
//! OBJ's material library and its textures. They belong in a cache key as much as the file
//! named, or editing `vol.raw` behind `vol.mhd` would leave a stale result.

use std::path::{Path, PathBuf};

/// Companion files of `path` that exist, in a fixed order (may be empty).
pub fn companion_files(path: &Path) -> Vec<PathBuf> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    let dir = path.parent().unwrap_or(Path::new(""));
    let mut out = match ext.as_str() {
        "mhd" => header_values(path, "ElementDataFile", '=').into_iter().map(|v| dir.join(v)).collect(),
        "obj" => {
            let mut files = vec![];
            for lib in header_values(path, "mtllib", ' ') {
                let mtl = dir.join(&lib);
                let mdir = mtl.parent().unwrap_or(Path::new("")).to_path_buf();
                for key in ["map_Kd", "map_Ka", "map_Ks", "map_Bump", "bump", "map_d"] {
                    files.extend(header_values(&mtl, key, ' ').into_iter().map(|t| mdir.join(t)));
                }
                files.insert(0, mtl);
            }
            files
        }
        _ => vec![],
    };
    out.retain(|p| p.is_file() && p != path);
    out.dedup();
    out
}

/// Values of `key` lines (`key = value` or `key value`) in a small text header; reading stops
/// after 4 MiB so a binary or huge file is not scanned whole.
fn header_values(path: &Path, key: &str, sep: char) -> Vec<String> {
    use std::io::Read;
    let mut text = String::new();
    let Ok(f) = std::fs::File::open(path) else { return vec![] };
    let mut bytes = vec![];
    if f.take(4 << 20).read_to_end(&mut bytes).is_err() {
        return vec![];
    }
    text.push_str(&String::from_utf8_lossy(&bytes));
    text.lines()
        .filter_map(|l| {
            let l = l.trim();
            let rest = l.strip_prefix(key)?;
            let rest = if sep == '=' { rest.trim_start().strip_prefix('=')? } else { rest.strip_prefix([' ', '\t'])? };
            // The texture is the last token (options such as `-s 1 1 1` come first).
            let v = if sep == '=' { rest.trim() } else { rest.split_whitespace().last().unwrap_or("") };
            (!v.is_empty() && v != "LOCAL").then(|| v.to_string())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metaimage_data_file_and_obj_material_chain() {
        let d = std::env::temp_dir().join(format!("ff-companions-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("v.mhd"), "NDims = 3\nElementDataFile = v.raw\n").unwrap();
        std::fs::write(d.join("v.raw"), [0u8; 8]).unwrap();
        assert_eq!(companion_files(&d.join("v.mhd")), vec![d.join("v.raw")]);
        std::fs::write(d.join("m.obj"), "mtllib m.mtl\nv 0 0 0\n").unwrap();
        std::fs::write(d.join("m.mtl"), "newmtl a\nmap_Kd -s 1 1 1 tex.png\n").unwrap();
        std::fs::write(d.join("tex.png"), [1u8]).unwrap();
        assert_eq!(companion_files(&d.join("m.obj")), vec![d.join("m.mtl"), d.join("tex.png")]);
        // A header naming itself (ElementDataFile = LOCAL) or a missing file adds nothing.
        std::fs::write(d.join("w.mhd"), "ElementDataFile = LOCAL\n").unwrap();
        assert!(companion_files(&d.join("w.mhd")).is_empty());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
