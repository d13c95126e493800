//! IGES 5.3 reader and writer for trusurf.
//!
//! [`read_file`] and [`read_bytes`] turn an IGES file into a
//! [`trusurf_geometry::Model`]: every surface in millimetres as exact NURBS,
//! with its trimming loops. Bad input gives an [`IgesError`] that names the
//! file, the line and the entity; the reader never panics and never
//! allocates more than the file's own size justifies.

mod directory;
mod error;
mod global;
mod params;
mod reader;
mod records;
pub mod writer;

use std::path::Path;

pub use directory::DirEntry;
pub use error::{EntityRef, IgesError};
pub use global::{unit_mm_from_flag, unit_mm_from_name, Global, DEFAULT_UNIT_MM};
pub use params::{parse_int, parse_real};
use trusurf_geometry::{Model, ModelInfo};

/// How to read a file, where its own header is not to be trusted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReadOptions {
    /// Millimetres per file unit, replacing the Global section's units.
    pub units_mm: Option<f64>,
}

/// Reads an IGES file from disk.
pub fn read_file(path: &Path) -> Result<Model, IgesError> {
    read_file_with(path, &ReadOptions::default())
}

/// Reads an IGES file from disk with options.
pub fn read_file_with(path: &Path, options: &ReadOptions) -> Result<Model, IgesError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| IgesError {
        file: name.clone(),
        line: 0,
        entity: None,
        message: format!("cannot read the file: {e}"),
        unsupported: false,
    })?;
    read_bytes_with(&bytes, &name, options)
}

/// Reads IGES data held in memory; `name` labels errors and the model.
pub fn read_bytes(bytes: &[u8], name: &str) -> Result<Model, IgesError> {
    read_bytes_with(bytes, name, &ReadOptions::default())
}

/// Reads IGES data held in memory with options.
pub fn read_bytes_with(
    bytes: &[u8],
    name: &str,
    options: &ReadOptions,
) -> Result<Model, IgesError> {
    let ctx = error::Ctx { file: name };
    if let Some(mm) = options.units_mm {
        if !(mm > 0.0 && mm.is_finite()) {
            return Err(ctx.err(
                0,
                None,
                format!("units of {mm} mm per file unit: not a positive number"),
            ));
        }
    }
    let sections = records::split(bytes, &ctx)?;
    let global = global::parse(&sections.global, &ctx, options.units_mm)?;
    let dir = directory::parse(&sections.directory, &ctx)?;
    if dir.is_empty() {
        return Err(ctx.err(0, None, "the directory section is empty: no entities"));
    }
    let units = if global.units_name.is_empty() {
        format!("flag {}", global.units_flag)
    } else {
        global.units_name.clone()
    };
    let resolution = global.resolution;
    let mut r = reader::Reader::new(ctx.clone(), global, &dir, sections.parameter);
    let entity_counts = r.entity_counts();
    let faces = r.faces()?;
    if faces.is_empty() {
        let types: Vec<String> = entity_counts.keys().map(|t| t.to_string()).collect();
        return Err(ctx.err(
            0,
            None,
            format!(
                "no surfaces in this model (entity types {}): nothing to slice",
                types.join(", ")
            ),
        ));
    }
    let mut warnings = sections.warnings.clone();
    warnings.extend(r.warnings.iter().cloned());
    if !sections.terminated {
        warnings.push("no terminate (T) record: the file may be truncated".into());
    }
    let to_mm = r.to_mm();
    Ok(Model {
        faces,
        info: ModelInfo {
            source: name.to_string(),
            units,
            scale_to_mm: to_mm,
            entity_counts,
            resolution_mm: resolution * to_mm,
            warnings,
        },
    })
}
