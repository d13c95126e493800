//! The reader on files real CAD systems exported (`real/occt/` of the
//! fixtures): every file reads, or is refused for the reason its reference
//! expects, and its bounding box contains the reference's lower bound (up
//! to the file's own resolution, capped at 0.01 mm) and exceeds it by at
//! most 1e-3 mm. Files that still fail a check are listed below with the
//! reason; the test fails when one of them starts to pass, so the list
//! stays true (see `tests/README.md`).

use trusurf_testkit::{fixtures_or_skip, number_text, real_corpus, vec3};

/// How far a box may exceed the reference's lower bound (mm).
const BBOX_OVERSHOOT: f64 = 1e-3;
/// Cap on the slack allowed inside the lower bound (mm): OCCT's classifier
/// accepts points this close outside a trimming edge.
const BBOX_SLACK_CAP: f64 = 1e-2;

/// Files trusurf does not read yet, with why.
const NOT_READ_YET: &[(&str, &str)] = &[];

/// Files whose box still misses the reference, with why.
const BOX_NOT_YET: &[(&str, &str)] = &[
    (
        "OCC131-3.igs",
        "min y 8.5e-4 mm inside the lower bound (resolution 7.5e-4): trimming edge",
    ),
    ("PRO20359-L15.igs", "max x 2.3e-3 mm past the lower bound"),
    (
        "bug22869_Spring.igs",
        "min x 3.4e-3 and min y 1.4e-3 mm past the lower bound (ours equals OCCT's AddOptimal to 1e-8): face 0's loop uses two model-space edges up to 4 mm off its surface, whose projection is not its edge",
    ),
    (
        "occ22470.igs",
        "max x 5.3e-5 mm inside the lower bound (resolution 1e-5); ours equals OCCT's own AddOptimal (176.940032) to 1e-7: the bound holds classifier points just outside the trimming edge (OCCT edge tolerance 7.5e-4)",
    ),
];

fn box_error(found: [[f64; 3]; 2], lower: [[f64; 3]; 2], slack: f64) -> Option<String> {
    let mut bad = Vec::new();
    for k in 0..3 {
        let (dmin, dmax) = (found[0][k] - lower[0][k], found[1][k] - lower[1][k]);
        if !(dmin <= slack && dmin >= -BBOX_OVERSHOOT) {
            bad.push(format!("min[{k}] off by {dmin:.3e}"));
        }
        if !(dmax >= -slack && dmax <= BBOX_OVERSHOOT) {
            bad.push(format!("max[{k}] off by {dmax:.3e}"));
        }
    }
    (!bad.is_empty()).then(|| bad.join(", "))
}

#[test]
fn every_real_file_reads_with_the_reference_box() {
    let Some(dir) = fixtures_or_skip("every_real_file_reads_with_the_reference_box") else {
        return;
    };
    let corpus = real_corpus(&dir);
    assert!(
        corpus.len() >= 30,
        "expected the real corpus, found {}",
        corpus.len()
    );
    let mut failures = Vec::new();
    for (path, r) in &corpus {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let read = trusurf_iges::read_file(path);
        let known_unread = NOT_READ_YET.iter().find(|k| k.0 == name);
        if let Some(want) = r["expect_refusal_contains"].as_str() {
            match read {
                Err(e) if e.message.contains(want) => {}
                Err(e) => failures.push(format!("{name}: refused, but with {e}")),
                Ok(_) => failures.push(format!("{name}: read, expected a refusal ({want})")),
            }
            continue;
        }
        let m = match (read, known_unread) {
            (Ok(_), Some(k)) => {
                failures.push(format!(
                    "{name}: now reads: take it off NOT_READ_YET ({})",
                    k.1
                ));
                continue;
            }
            (Err(_), Some(_)) => continue,
            (Err(e), None) => {
                failures.push(format!("{name}: {e}"));
                continue;
            }
            (Ok(m), None) => m,
        };
        let want = r["occt_faces"].as_u64().unwrap() as usize;
        if m.faces.len() != want {
            failures.push(format!("{name}: {} faces, OCCT {want}", m.faces.len()));
        }
        let lower = r
            .get("bbox_verdict")
            .unwrap_or(&r["bbox_refined_lower_bound"]);
        let lower = [vec3(&lower[0]), vec3(&lower[1])];
        let resolution = number_text(&r["resolution"]).unwrap_or(0.0).abs();
        let slack = r["bbox_verdict_tol"]
            .as_f64()
            .unwrap_or(resolution.min(BBOX_SLACK_CAP));
        let b = m.bbox();
        let err = box_error([b.min.to_array(), b.max.to_array()], lower, slack);
        match (err, BOX_NOT_YET.iter().find(|k| k.0 == name)) {
            (Some(e), None) => failures.push(format!("{name}: box {e}")),
            (None, Some(k)) => failures.push(format!(
                "{name}: box now right: take it off BOX_NOT_YET ({})",
                k.1
            )),
            _ => {}
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn tolerated_headers_say_so() {
    let Some(dir) = fixtures_or_skip("tolerated_headers_say_so") else {
        return;
    };
    let occt = dir.join("real/occt");
    // Units flag 0 and no name: inches, with a warning; the user can say.
    let m = trusurf_iges::read_file(&occt.join("bad_header.igs")).unwrap();
    assert_eq!(m.info.scale_to_mm, 25.4);
    assert!(
        m.info.warnings.iter().any(|w| w.contains("inches")),
        "{:?}",
        m.info.warnings
    );
    assert!(m
        .info
        .warnings
        .iter()
        .any(|w| w.contains("parameter lines")));
    let opts = trusurf_iges::ReadOptions {
        units_mm: Some(1.0),
    };
    let mm = trusurf_iges::read_file_with(&occt.join("bad_header.igs"), &opts).unwrap();
    assert_eq!(mm.info.scale_to_mm, 1.0);
    let (a, b) = (m.bbox(), mm.bbox());
    assert!(((a.max - a.min) - 25.4 * (b.max - b.min)).length() < 1e-9);
    // A lone B-rep face (510 with no shell) is a face.
    let m = trusurf_iges::read_file(&occt.join("bug25837_S.igs")).unwrap();
    assert_eq!(m.faces.len(), 1);
    assert!(m.info.warnings.iter().any(|w| w.contains("no shell")));
    // Records on one line: split at 80 columns; this file holds only curves.
    let e = trusurf_iges::read_file(&occt.join("Disc.igs")).unwrap_err();
    assert!(e.message.contains("no surfaces"), "{e}");
}
