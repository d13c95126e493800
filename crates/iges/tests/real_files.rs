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
const BOX_NOT_YET: &[(&str, &str)] = &[];

/// Why a box may leave the reference's window: each is measured, not
/// assumed, and every file that needs one is listed in [`BOX_VERDICTS`].
#[derive(Clone, Copy, Debug, PartialEq)]
enum BoxVerdict {
    /// Ours is inside the lower bound by more than the file's resolution,
    /// but by less than OCCT's largest edge tolerance, and equals OCCT's
    /// own exact box (`bbox_occt_addoptimal`) to the resolution: the bound
    /// holds points OCCT's classifier accepts outside a trimming edge
    /// (the corpus's README: a lower bound "up to the file's own tolerance
    /// at trimming edges").
    ClassifierTolerance,
    /// Ours exceeds the lower bound by more than [`BBOX_OVERSHOOT`], at a
    /// face whose model-space trimming curves lie off its surface by at
    /// least as much (measured here by projection): the file does not say
    /// where between its edge and the edge's image on the surface the face
    /// ends.
    EdgeOffSurface,
}

/// The files whose box needs a verdict, and which.
const BOX_VERDICTS: &[(&str, BoxVerdict)] = &[
    ("bug22869_Spring.igs", BoxVerdict::EdgeOffSurface),
    ("occ22470.igs", BoxVerdict::ClassifierTolerance),
];

/// Largest distance (mm) from `face`'s surface of its model-space trimming
/// curves, at 16 points per polynomial piece.
fn edges_off_surface(face: &trusurf_geometry::Face) -> f64 {
    let opts = trusurf_geometry::ProjectOptions::default();
    let grid = trusurf_geometry::SeedGrid::new(&face.surface, &opts);
    face.outer
        .iter()
        .chain(&face.holes)
        .flat_map(|l| &l.model)
        .flat_map(|c| c.sample(16))
        .map(|(_, p)| {
            trusurf_geometry::project::closest_point_with(&face.surface, &grid, p, &opts).distance
        })
        .fold(0.0, f64::max)
}

/// What the reference says of one file's box.
struct BoxReference {
    lower: [[f64; 3]; 2],
    addoptimal: Option<[[f64; 3]; 2]>,
    resolution: f64,
    slack: f64,
    edge_tolerance: f64,
}

/// The box's misses of the reference window, and the verdicts that explain
/// the others.
fn box_check(m: &trusurf_geometry::Model, r: &BoxReference) -> (Vec<String>, Vec<BoxVerdict>) {
    let b = m.bbox();
    let found = [b.min.to_array(), b.max.to_array()];
    let faces: Vec<_> = m
        .faces
        .iter()
        .map(|f| trusurf_geometry::face_bbox(f, &Default::default()))
        .collect();
    let (mut bad, mut used) = (Vec::new(), Vec::new());
    for k in 0..3 {
        for side in 0..2 {
            // Outward: how far ours lies beyond the lower bound.
            let sign = if side == 0 { -1.0 } else { 1.0 };
            let out = sign * (found[side][k] - r.lower[side][k]);
            let name = if side == 0 { "min" } else { "max" };
            if out >= -r.slack && out <= BBOX_OVERSHOOT {
                continue;
            }
            let verdict = if out < 0.0 {
                let same_as_occt = r
                    .addoptimal
                    .is_some_and(|a| (a[side][k] - found[side][k]).abs() <= r.resolution);
                (same_as_occt && -out <= r.edge_tolerance.min(BBOX_SLACK_CAP))
                    .then_some(BoxVerdict::ClassifierTolerance)
            } else {
                let at = faces
                    .iter()
                    .position(|fb| [fb.min, fb.max][side][k] == found[side][k]);
                at.filter(|&i| out <= edges_off_surface(&m.faces[i]).min(BBOX_SLACK_CAP))
                    .map(|_| BoxVerdict::EdgeOffSurface)
            };
            match verdict {
                Some(v) => used.push(v),
                None => bad.push(format!("{name}[{k}] off by {out:+.3e} outward")),
            }
        }
    }
    used.dedup();
    (bad, used)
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
        let resolution = number_text(&r["resolution"]).unwrap_or(0.0).abs();
        let reference = BoxReference {
            lower: [vec3(&lower[0]), vec3(&lower[1])],
            addoptimal: r
                .get("bbox_occt_addoptimal")
                .map(|a| [vec3(&a[0]), vec3(&a[1])]),
            resolution,
            slack: r["bbox_verdict_tol"]
                .as_f64()
                .unwrap_or(resolution.min(BBOX_SLACK_CAP)),
            edge_tolerance: r["occt_max_edge_tolerance"].as_f64().unwrap_or(0.0),
        };
        let (bad, used) = box_check(&m, &reference);
        let listed: Vec<BoxVerdict> = BOX_VERDICTS
            .iter()
            .filter(|v| v.0 == name)
            .map(|v| v.1)
            .collect();
        if used != listed {
            failures.push(format!(
                "{name}: box verdicts {used:?}, BOX_VERDICTS lists {listed:?}"
            ));
        }
        let err = (!bad.is_empty()).then(|| bad.join(", "));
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
