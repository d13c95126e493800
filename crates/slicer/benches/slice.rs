//! Section and slice timings.
//!
//! `cargo bench -p trusurf-slicer --bench slice`: one exact section of
//! `revolved_3surf_b128.igs` (the fixture when it is found, else the
//! built-in case-study part, the same geometry), and the whole adaptive
//! slice of it at 0.1 and 0.01 mm. One thread.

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
