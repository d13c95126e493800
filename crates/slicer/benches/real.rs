//! Timings on files real CAD systems exported (`real/occt/` of the
//! fixtures; skipped with a message where they are not found).
//!
//! `cargo bench -p trusurf-slicer --bench real`: for `bearing.iges` (213
//! trimmed faces, Euclid) and `hammer.iges` (45 trimmed faces, 38 m
//! tall): reading the file, preparing it (gap measurement and join
//! tolerance, sampling grids, horizontal points, bounding box), one exact
//! section at the middle reference height, and the whole slice at 0.1 mm;
//! the plan by the exact error at 0.1 mm for `bearing.iges` and
//! `occ22470.igs` (the hammer's takes some ten minutes: README).

use std::path::PathBuf;

use divan::{black_box, Bencher};
use trusurf_geometry::Model;
use trusurf_slicer::{PlanSettings, Planner, SectionOptions, Sectioner, ThicknessDb};

fn main() {
    divan::main();
}

const FILES: &[&str] = &["bearing.iges", "hammer.iges"];
/// The files whose plan by the exact error is timed.
const GUARANTEED: &[&str] = &["bearing.iges", "occ22470.igs"];

fn path(name: &str) -> Option<PathBuf> {
    let p = trusurf_testkit::fixtures_dir()?
        .join("real/occt")
        .join(name);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!("bench: {name} not found, skipped");
        None
    }
}

fn model(name: &str) -> Option<Model> {
    Some(trusurf_iges::read_file(&path(name)?).expect("corpus file reads"))
}

/// The middle reference height of the file's `.ref.json`.
fn middle_height(name: &str) -> Option<f64> {
    let p = path(name)?.with_file_name(format!("{}.ref.json", name.rsplit_once('.')?.0));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()?;
    r["sections"][3]["z"].as_f64()
}

#[divan::bench(args = FILES, sample_count = 10)]
fn read(bencher: Bencher, name: &str) {
    let Some(p) = path(name) else { return };
    bencher.bench_local(|| black_box(trusurf_iges::read_file(&p).unwrap()));
}

#[divan::bench(args = FILES, sample_count = 10)]
fn prepare(bencher: Bencher, name: &str) {
    let Some(m) = model(name) else { return };
    bencher.bench_local(|| {
        let (o, _) = SectionOptions::for_model(&m);
        black_box(Sectioner::new(&m, o))
    });
}

#[divan::bench(args = FILES, sample_count = 30)]
fn one_section(bencher: Bencher, name: &str) {
    let (Some(m), Some(z)) = (model(name), middle_height(name)) else {
        return;
    };
    let (o, _) = SectionOptions::for_model(&m);
    let s = Sectioner::new(&m, o);
    bencher.bench_local(|| black_box(s.section(black_box(z))));
}

/// The whole plan of `name` at 0.1 mm (after preparing), by `inflection`
/// where given, else by the default.
fn plan_at_0_1(bencher: Bencher, name: &str, inflection: Option<trusurf_slicer::Inflection>) {
    let Some(m) = model(name) else { return };
    let (o, _) = SectionOptions::for_model(&m);
    let s = Sectioner::new(&m, o);
    bencher.bench_local(|| {
        let mut settings = PlanSettings::new(0.1, ThicknessDb::default_db());
        if let Some(i) = inflection {
            settings.inflection = i;
        }
        let p = Planner::new(&s, settings).unwrap();
        black_box(p.plan(&mut |_| {}).unwrap())
    });
}

#[divan::bench(args = FILES, sample_count = 1, sample_size = 1)]
fn slice_at_0_1(bencher: Bencher, name: &str) {
    plan_at_0_1(bencher, name, None);
}

#[divan::bench(args = GUARANTEED, sample_count = 1, sample_size = 1)]
fn guaranteed_at_0_1(bencher: Bencher, name: &str) {
    plan_at_0_1(bencher, name, Some(trusurf_slicer::Inflection::Exact));
}
