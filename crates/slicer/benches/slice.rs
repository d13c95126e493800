//! Section and slice timings.
//!
//! `cargo bench -p trusurf-slicer --bench slice`: one exact section of
//! `revolved_3surf_b128.igs` (the fixture when it is found, else the
//! built-in case-study part, the same geometry), and the whole adaptive
//! slice of it at 0.1 and 0.01 mm; verifying every layer by its exact
//! error, and planning by it. One thread.

use divan::{black_box, Bencher};
use trusurf_geometry::Model;
use trusurf_slicer::{PlanSettings, Planner, SectionOptions, Sectioner, ThicknessDb};

fn main() {
    divan::main();
}

fn model() -> Model {
    if let Some(dir) = trusurf_testkit::fixtures_dir() {
        if let Ok(m) = trusurf_iges::read_file(&dir.join("revolved_3surf_b128.igs")) {
            return m;
        }
    }
    eprintln!("bench: fixture not found, using the built-in case-study part");
    trusurf_geometry::sample::case_study().expect("sample")
}

#[divan::bench(args = [20.0, 105.0, 180.0])]
fn exact_section(bencher: Bencher, z: f64) {
    let m = model();
    let s = Sectioner::new(&m, SectionOptions::default());
    bencher.bench_local(|| black_box(s.section(black_box(z))));
}

#[divan::bench]
fn prepare_model(bencher: Bencher) {
    let m = model();
    bencher.bench_local(|| black_box(Sectioner::new(&m, SectionOptions::default())));
}

#[divan::bench(args = [0.1, 0.01], sample_count = 20)]
fn adaptive_slice(bencher: Bencher, tol: f64) {
    let m = model();
    let s = Sectioner::new(&m, SectionOptions::default());
    bencher.bench_local(|| {
        let p = Planner::new(&s, PlanSettings::new(tol, ThicknessDb::default_db())).unwrap();
        black_box(p.plan(&mut |_| {}).unwrap())
    });
}

/// The exact error: verifying every layer of the 0.01 mm plan, and the
/// whole plan by the exact error (`--inflection exact`) at 0.1 and 0.01 mm.
#[divan::bench(sample_count = 5)]
fn verify_every_layer_at_0_01(bencher: Bencher) {
    let m = model();
    let s = Sectioner::new(&m, SectionOptions::default());
    let p = Planner::new(&s, PlanSettings::new(0.01, ThicknessDb::default_db())).unwrap();
    let plan = p.plan(&mut |_| {}).unwrap();
    bencher.bench_local(|| {
        let mut plan = plan.clone();
        p.verify(&mut plan).unwrap();
        black_box(plan)
    });
}

#[divan::bench(args = [0.1, 0.01], sample_count = 10)]
fn plan_by_the_exact_error(bencher: Bencher, tol: f64) {
    let m = model();
    let s = Sectioner::new(&m, SectionOptions::default());
    bencher.bench_local(|| {
        let mut settings = PlanSettings::new(tol, ThicknessDb::default_db());
        settings.inflection = trusurf_slicer::Inflection::Exact;
        let p = Planner::new(&s, settings).unwrap();
        black_box(p.plan(&mut |_| {}).unwrap())
    });
}
