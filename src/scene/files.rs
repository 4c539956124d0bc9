//! Whether two paths name one file: what every writer that must not overwrite its own
//! input asks (`penumbra import -o`, and the CLI's other outputs).

use std::path::{Path, PathBuf};

/// Whether `a` and `b` name the same file. Existing files are compared by device and
/// inode, which sees through symlinks, hard links and `./` spellings; a missing file is
/// compared by canonical folder and file name.
pub fn same_file(a: &Path, b: &Path) -> bool {
    let meta = |p: &Path| std::fs::metadata(p).ok();
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let id = |m: std::fs::Metadata| (m.dev(), m.ino());
        if let (Some(x), Some(y)) = (meta(a), meta(b)) {
            return id(x) == id(y);
        }
    }
    match (canonical(a), canonical(b)) {
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

/// The canonical path of `p`, or of its folder joined with its name when `p` does not
/// exist yet.
fn canonical(p: &Path) -> Option<PathBuf> {
    if let Ok(c) = p.canonicalize() {
        return Some(c);
    }
    let name = p.file_name()?;
    let dir = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    Some(dir.canonicalize().ok()?.join(name))
}
