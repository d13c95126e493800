//! Reading models and writing outputs safely.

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
    trusurf_output::files::write_atomic(path, bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}
