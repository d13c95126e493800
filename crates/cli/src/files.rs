//! Reading models and writing outputs safely.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use trusurf_geometry::{sample, Model};

/// Where a model comes from: a file or a built-in sample.
#[derive(Clone, Debug)]
pub enum ModelSource {
    /// A CAD file.
    File(PathBuf),
    /// A built-in sample by name.
    Sample(String),
}

/// Loads a model.
pub fn load(source: &ModelSource, options: &trusurf_iges::ReadOptions) -> Result<Model> {
    match source {
        ModelSource::Sample(name) => match sample::by_name(name) {
            Some(m) => Ok(m?),
            None => bail!(
                "no built-in sample named {name:?} (there are: {})",
                sample::SAMPLE_NAMES.join(", ")
            ),
        },
        ModelSource::File(path) => {
            let ext = path
                .extension()
                .map(|e| e.to_string_lossy().to_ascii_lowercase())
                .unwrap_or_default();
            match ext.as_str() {
                "stp" | "step" => bail!(
                    "{}: STEP input is not supported yet; export IGES",
                    path.display()
                ),
                _ => Ok(trusurf_iges::read_file_with(path, options)?),
            }
        }
    }
}

/// Writes `bytes` to `path` through a temporary file in the same folder
/// and a rename, so a reader never sees half a file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path.file_name().context("output path has no file name")?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| -> Result<()> {
        let mut f = std::fs::File::create(&tmp)
            .with_context(|| format!("cannot create {}", tmp.display()))?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
