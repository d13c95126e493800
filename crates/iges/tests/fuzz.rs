//! Mutation fuzzing of the reader: bytes flipped, lines cut or repeated,
//! numbers changed, files truncated. The reader must return `Ok` or `Err`
//! and never panic. `TRUSURF_FUZZ_CASES` sets the number of cases (CI runs
//! the default, a short run).

use proptest::prelude::*;
use trusurf_geometry::sample;
use trusurf_testkit::mutate::{apply, Mutation, NUMBERS};

/// Seed files: the written sample always, and some fixtures when present.
fn seeds() -> Vec<(String, Vec<u8>)> {
    let m = sample::case_study().unwrap();
    let mut out = vec![(
        "sample".to_string(),
        trusurf_iges::writer::write_model(&m, "s.igs")
            .unwrap()
            .into_bytes(),
    )];
    if let Some(dir) = trusurf_testkit::fixtures_dir() {
        for name in [
            "sphere_r50_trimmed.igs",
            "revolved_3surf_trimmed_stock.igs",
            "cone_frustum_b128.igs",
            "torus_R60_r20_trimmed.igs",
            "filleted_box_trimmed.igs",
            "real/igesio_single_rounded_cube.igs",
            "real/igesio_sample_curves.igs",
        ] {
            if let Ok(b) = std::fs::read(dir.join(name)) {
                out.push((name.to_string(), b));
            }
        }
    } else {
        eprintln!("fuzz: fixtures not found, fuzzing the built-in sample only");
    }
    out
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (0.0f64..1.0, any::<u8>()).prop_map(|(at, byte)| Mutation::Flip { at, byte }),
        (0.0f64..1.0).prop_map(|at| Mutation::CutLine { at }),
        (0.0f64..1.0).prop_map(|at| Mutation::RepeatLine { at }),
        (0.0f64..1.0).prop_map(|at| Mutation::Truncate { at }),
        (0.0f64..1.0, 0..NUMBERS.len()).prop_map(|(at, with)| Mutation::Number { at, with }),
    ]
}

fn cases() -> u32 {
    trusurf_testkit::env_count("TRUSURF_FUZZ_CASES", 300) as u32
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_files_never_panic(which in 0usize..64, muts in prop::collection::vec(mutation(), 1..6)) {
        thread_local!(static SEEDS: Vec<(String, Vec<u8>)> = seeds());
        SEEDS.with(|seeds| {
            let (name, bytes) = &seeds[which % seeds.len()];
            let mut data = bytes.clone();
            for m in &muts {
                apply(&mut data, m);
            }
            // Ok or Err are both fine; a panic fails the test.
            let r = trusurf_iges::read_bytes(&data, name);
            if std::env::var_os("TRUSURF_FUZZ_VERBOSE").is_some() {
                eprintln!("{name}: {}", r.as_ref().map(|m| format!("ok {} faces", m.faces.len())).unwrap_or_else(|e| e.to_string()));
            }
        });
    }
}
