//! Test support shared by the trusurf crates.
//!
//! Fixture tests find the reference data through the `TRUSURF_FIXTURES`
//! environment variable, else in `../shared/fixtures` beside the
//! repository. Where neither exists (a user's fresh clone) they call
//! [`fixtures_or_skip`], which says they are skipped, and return.

use std::path::{Path, PathBuf};

use serde_json::Value;

pub mod mutate;

/// The closed models (solids) of the real corpus (`real/occt/`).
pub const REAL_CLOSED_MODELS: &[&str] = &[
    "OCC8842_cone_CATIA.igs",
    "OCC8842_cone_Ideas.igs",
    "OCC8842_cylinder_CATIA.igs",
    "OCC8842_cylinder_Ideas.igs",
    "UKI60998.igs",
    "occ22470.igs",
    "BIGES.igs",
    "bug22566_test_Bad.igs",
    "bearing.iges",
    "hammer.iges",
];

/// The repository root (two levels above this crate).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap_or_else(|_| PathBuf::from("."))
}

/// The fixtures folder, if there is one.
pub fn fixtures_dir() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("TRUSURF_FIXTURES") {
        let p = PathBuf::from(p);
        if p.is_dir() {
            return Some(p);
        }
        panic!("TRUSURF_FIXTURES={} is not a folder", p.display());
    }
    let p = repo_root().join("../shared/fixtures");
    p.is_dir().then_some(p)
}

/// The fixtures folder, or `None` after printing that the test is skipped.
pub fn fixtures_or_skip(test: &str) -> Option<PathBuf> {
    let d = fixtures_dir();
    if d.is_none() {
        // Written to the process's stderr handle directly: the test
        // harness captures only the print macros, so this shows.
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "{test}: skipped (no fixtures: set TRUSURF_FIXTURES or put shared/fixtures beside the repo)"
        );
    }
    d
}

/// Every `*.ref.json` in the fixtures folder, as (stem, parsed JSON).
pub fn references(dir: &Path) -> Vec<(String, Value)> {
    let mut out = Vec::new();
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("fixtures folder")
        .flatten()
        .collect();
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let name = e.file_name().to_string_lossy().to_string();
        if let Some(stem) = name.strip_suffix(".ref.json") {
            let text = std::fs::read_to_string(e.path()).expect("read ref.json");
            out.push((
                stem.to_string(),
                serde_json::from_str(&text).expect("parse ref.json"),
            ));
        }
    }
    out
}

/// The corpus of files real CAD systems exported (`real/occt/`), as
/// (path of the IGES file, its reference), sorted by name.
pub fn real_corpus(dir: &Path) -> Vec<(PathBuf, Value)> {
    let folder = dir.join("real/occt");
    if !folder.is_dir() {
        return Vec::new();
    }
    references(&folder)
        .into_iter()
        .map(|(_, r)| {
            let name = r["name"].as_str().expect("name").to_string();
            (folder.join(name), r)
        })
        .collect()
}

/// A reference's number that may be written as text (`".01D0"`), as IGES
/// writes it.
pub fn number_text(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => s.trim().replace(['D', 'd'], "E").parse().ok(),
        _ => None,
    }
}

/// Every IGES file a reference describes, as (file name, its reference).
pub fn referenced_iges(dir: &Path) -> Vec<(String, Value)> {
    let mut out = Vec::new();
    for (_, r) in references(dir) {
        let names: Vec<String> = r["files"]
            .as_object()
            .expect("files")
            .keys()
            .filter(|f| f.ends_with(".igs"))
            .cloned()
            .collect();
        for f in names {
            out.push((f, r.clone()));
        }
    }
    out
}

/// Every `.igs` file in the fixtures folder and its `real/` subfolder.
pub fn iges_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for d in [dir.to_path_buf(), dir.join("real")] {
        if let Ok(rd) = std::fs::read_dir(&d) {
            for e in rd.flatten() {
                if e.path()
                    .extension()
                    .is_some_and(|x| x == "igs" || x == "iges")
                {
                    out.push(e.path());
                }
            }
        }
    }
    out.sort();
    out
}

/// A test's case count: the environment variable `var` when set to a
/// number, else `default`.
pub fn env_count(var: &str, default: usize) -> usize {
    std::env::var(var)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// A JSON array of three numbers.
pub fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().expect("array of 3");
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}
