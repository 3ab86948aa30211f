//! Output directories that appear whole or not at all: files are written into a temporary
//! sibling, which is renamed into place on [`OutputDir::commit`]. Dropped uncommitted, the
//! temporary directory is removed.

use std::path::{Path, PathBuf};

/// A directory being written.
#[derive(Debug)]
pub struct OutputDir {
    target: PathBuf,
    temp: PathBuf,
    committed: bool,
}

impl OutputDir {
    /// Starts writing `target`; its parent must exist or be creatable.
    pub fn create(target: &Path) -> std::io::Result<Self> {
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent)?;
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
        let temp = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if temp.exists() {
            std::fs::remove_dir_all(&temp)?;
        }
        std::fs::create_dir(&temp)?;
        Ok(Self { target: target.to_path_buf(), temp, committed: false })
    }

    /// Path of a file inside the directory being written.
    pub fn path(&self, file: &str) -> PathBuf {
        self.temp.join(file)
    }

    /// Writes one file.
    pub fn write(&self, file: &str, bytes: impl AsRef<[u8]>) -> std::io::Result<()> {
        std::fs::write(self.path(file), bytes)
    }

    /// Moves the finished directory into place, replacing an earlier one.
    pub fn commit(mut self) -> std::io::Result<PathBuf> {
        if self.target.exists() {
            let old = self.temp.with_extension("old");
            std::fs::rename(&self.target, &old)?;
            std::fs::rename(&self.temp, &self.target)?;
            std::fs::remove_dir_all(&old)?;
        } else {
            std::fs::rename(&self.temp, &self.target)?;
        }
        self.committed = true;
        Ok(self.target.clone())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.temp);
        }
    }
}

/// Writes a file through a temporary sibling, so that a failure leaves no partial file.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}
