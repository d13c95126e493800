//! The reader against the reference fixtures made by OpenCASCADE.

use trusurf_geometry::glam::DVec3;
use trusurf_geometry::{closest_point, steepest_ascent, Face, Model, ProjectOptions};
use trusurf_testkit::{fixtures_or_skip, iges_files, references, vec3};

/// Bounding boxes must match the reference within this (mm).
const BBOX_TOL: f64 = 1e-4;
/// Sample positions and normals must match within this.
const SAMPLE_TOL: f64 = 1e-6;
/// Curvatures must match within this, relative (floored at 1e-3 /mm).
const KAPPA_REL_TOL: f64 = 1e-6;

fn read(path: &std::path::Path) -> Model {
    trusurf_iges::read_file(path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn every_fixture_file_reads() {
    let Some(dir) = fixtures_or_skip("every_fixture_file_reads") else {
        return;
    };
    let files = iges_files(&dir);
    assert!(
        files.len() >= 20,
        "expected the fixture set, found {} files",
        files.len()
    );
    for f in files {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        let r = trusurf_iges::read_file(&f);
        if name == "igesio_sample_curves.igs" {
            let e = r.expect_err("a file of curves only has no surface");
            assert!(e.message.contains("no surfaces"), "{e}");
        } else {
            let m = r.unwrap_or_else(|e| panic!("{e}"));
            assert!(!m.faces.is_empty(), "{name}");
        }
    }
}

/// The face nearest to `p` with the projection onto it.
fn nearest_face(m: &Model, p: DVec3) -> (&Face, f64, f64, f64) {
    let opts = ProjectOptions::default();
    let mut best: Option<(&Face, f64, f64, f64)> = None;
    for f in &m.faces {
        let pr = closest_point(&f.surface, p, &opts);
        if !f.contains_uv(pr.u, pr.v) && pr.distance > 1e-9 {
            continue;
        }
        if best.is_none_or(|b| pr.distance < b.3) {
            best = Some((f, pr.u, pr.v, pr.distance));
        }
    }
    best.expect("some face")
}

/// Every reference sample lies on the model with the same outward normal
/// and curvature along the cutting vector.
fn check_samples(m: &Model, r: &serde_json::Value, fname: &str, natural_outward: bool) {
    for s in r["samples"].as_array().unwrap() {
        let id = &s["id"];
        let p = DVec3::from(vec3(&s["xyz"]));
        let n_ref = DVec3::from(vec3(&s["normal"]));
        let (face, u, v, dist) = nearest_face(m, p);
        assert!(
            dist < SAMPLE_TOL,
            "{fname} sample {id}: {dist} mm off the model"
        );
        let d = face.surface.derivs(u, v);
        let mut n = d
            .natural_normal()
            .unwrap_or_else(|| panic!("{fname} sample {id}: degenerate normal"));
        if face.reversed {
            n = -n;
        }
        if !natural_outward && n.dot(n_ref) < 0.0 {
            // Trimmed files: the outward side is decided from the contours
            // (issue 3), not from the parameterisation.
            n = -n;
        }
        assert!(
            (n - n_ref).length() < SAMPLE_TOL,
            "{fname} sample {id}: normal {n} vs {n_ref}"
        );
        if let Some(k_ref) = s["kappa_c"].as_f64() {
            let c = steepest_ascent(n).unwrap();
            let c_ref = DVec3::from(vec3(&s["c"]));
            assert!(
                (c - c_ref).length() < SAMPLE_TOL,
                "{fname} sample {id}: c {c} vs {c_ref}"
            );
            let k = d.normal_curvature(n, c);
            let tol = KAPPA_REL_TOL * k_ref.abs().max(1e-3);
            assert!(
                (k - k_ref).abs() < tol,
                "{fname} sample {id}: kappa_c {k} vs {k_ref}"
            );
        }
    }
}

#[test]
fn built_in_sample_is_the_reference_case_study_part() {
    let Some(dir) = fixtures_or_skip("built_in_sample_is_the_reference_case_study_part") else {
        return;
    };
    let r = references(&dir)
        .into_iter()
        .find(|(s, _)| s == "revolved_3surf")
        .unwrap()
        .1;
    let m = trusurf_geometry::sample::case_study().unwrap();
    assert_eq!(
        m.faces.len() as u64,
        r["topology"]["n_faces"].as_u64().unwrap()
    );
    let bb = m.bbox();
    let want = r["bbox"].as_array().unwrap();
    assert!(
        (bb.min - DVec3::from(vec3(&want[0]))).length() < 1e-9,
        "{bb:?}"
    );
    assert!(
        (bb.max - DVec3::from(vec3(&want[1]))).length() < 1e-9,
        "{bb:?}"
    );
    check_samples(&m, &r, "sample:case-study", true);
}

#[test]
fn counts_bboxes_and_samples_match_the_reference() {
    let Some(dir) = fixtures_or_skip("counts_bboxes_and_samples_match_the_reference") else {
        return;
    };
    let refs = references(&dir);
    assert!(refs.len() >= 8);
    let mut checked_files = 0;
    for (_, r) in &refs {
        let files = r["files"].as_object().unwrap();
        for (fname, meta) in files {
            if !fname.ends_with(".igs") {
                continue;
            }
            let m = read(&dir.join(fname));
            checked_files += 1;
            // Entity counts as in the file's directory section.
            let want = meta["entity_counts"].as_object().unwrap();
            assert_eq!(
                m.info.entity_counts.len(),
                want.len(),
                "{fname}: entity types {:?}",
                m.info.entity_counts
            );
            for (t, n) in want {
                let t: u32 = t.parse().unwrap();
                assert_eq!(
                    m.info.entity_counts.get(&t).copied(),
                    n.as_u64().map(|n| n as usize),
                    "{fname}: type {t}"
                );
            }
            assert_eq!(
                m.faces.len() as u64,
                r["topology"]["n_faces"].as_u64().unwrap(),
                "{fname}: faces"
            );
            // Tight bounding box.
            let bb = m.bbox();
            let want = r["bbox"].as_array().unwrap();
            let (lo, hi) = (vec3(&want[0]), vec3(&want[1]));
            for k in 0..3 {
                assert!(
                    (bb.min[k] - lo[k]).abs() < BBOX_TOL,
                    "{fname}: bbox min[{k}] {} vs {}",
                    bb.min[k],
                    lo[k]
                );
                assert!(
                    (bb.max[k] - hi[k]).abs() < BBOX_TOL,
                    "{fname}: bbox max[{k}] {} vs {}",
                    bb.max[k],
                    hi[k]
                );
            }
            let natural_outward = meta["variant"]
                .as_str()
                .is_some_and(|v| v.starts_with("b128"));
            check_samples(&m, r, fname, natural_outward);
        }
    }
    assert!(checked_files >= 17, "checked {checked_files} IGES files");
}

#[test]
fn inch_sphere_reads_as_50_mm() {
    let Some(dir) = fixtures_or_skip("inch_sphere_reads_as_50_mm") else {
        return;
    };
    let m = read(&dir.join("sphere_r50_inch.igs"));
    assert_eq!(m.info.scale_to_mm, 25.4);
    assert_eq!(m.info.units, "INCH");
    let bb = m.bbox();
    assert!(
        (bb.min - DVec3::new(-50.0, -50.0, 0.0)).length() < 1e-9,
        "{bb:?}"
    );
    assert!(
        (bb.max - DVec3::new(50.0, 50.0, 100.0)).length() < 1e-9,
        "{bb:?}"
    );
    let opts = ProjectOptions::default();
    for q in [DVec3::new(30.0, 10.0, 60.0), DVec3::new(-5.0, 1.0, 2.0)] {
        let pr = closest_point(&m.faces[0].surface, q, &opts);
        let r = (pr.point - DVec3::new(0.0, 0.0, 50.0)).length();
        assert!((r - 50.0).abs() < 1e-9, "radius {r}");
    }
}
