//! Writing a file whole or not at all: the bytes go to a uniquely named
//! temporary file in the same folder, are synced, and the file is renamed
//! onto the target (an atomic replace on POSIX file systems). On any failure
//! the temporary file is removed and the target is left as it was.

use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes `bytes` to `path` atomically.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the output path has no file name",
        )
    })?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let tmp = dir.join(format!(
        ".{}.{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// A folder built in a hidden staging place inside the output folder and
/// moved onto its final name only when everything else is written
/// ([`StagedDir::install`]); dropped without that (an error, a panic), the
/// staging place is removed and the old folder, if any, is left alone.
pub struct StagedDir {
    root: std::path::PathBuf,
    dir: std::path::PathBuf,
}

impl StagedDir {
    /// Stages `out/<name>` in `out/.<name>.<pid>.<n>.tmp/<name>` (the
    /// staging root is created; `dir()` itself is not).
    pub fn new(out: &Path, name: &str) -> std::io::Result<Self> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let root = out.join(format!(
            ".{name}.{}.{}.tmp",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&root)?;
        Ok(StagedDir {
            dir: root.join(name),
            root,
        })
    }

    /// Where the folder is built.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Moves the built folder onto `target`, replacing an old one.
    pub fn install(self, target: &Path) -> std::io::Result<std::path::PathBuf> {
        if target.exists() {
            std::fs::remove_dir_all(target)?;
        }
        std::fs::rename(&self.dir, target)?;
        Ok(target.to_path_buf())
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.root);
    }
}
