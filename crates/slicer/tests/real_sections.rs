//! Sections of files real CAD systems exported (`real/occt/` of the
//! fixtures) against OpenCASCADE's sections and the corpus's independent
//! verdicts:
//! - a closed section (away from planes through horizontal faces and those
//!   a verdict skips): the same loop count, total length and net area
//!   within 1e-5 relative (length only where the area is unverified), no
//!   open pieces;
//! - an open section (an open sheet, or a model OCCT could not close): the
//!   loops' and open pieces' total length within 1e-4 relative of the
//!   independent length where the verdict gives one, else of OCCT's.
//!
//! Cases that still fail are listed with the reason; the test fails when
//! one of them starts to pass, so the list stays true (`tests/README.md`).

use trusurf_slicer::{SectionOptions, Sectioner};
use trusurf_testkit::{fixtures_or_skip, real_corpus};

/// Closed sections: total length and net area, relative.
const CLOSED_REL: f64 = 1e-5;
/// Open sections: total length, relative.
const OPEN_REL: f64 = 1e-4;

/// (file, section index, why) of the cases that still fail.
const NOT_YET: &[(&str, usize, &str)] = &[
    (
        "PRO20360-T1.igs",
        6,
        "ours 24.48, OCCT 20.70, a dense marching 24.2 (its error bound too wide here to decide)",
    ),
    (
        "bug23171_tube_surf.igs",
        3,
        "z = 0 through the halves' shared straight edges: each edge taken as a loop out and back",
    ),
    (
        "OCC8842_cone_Ideas.igs",
        3,
        "z = 0 through the apex region: length 7e-5 long",
    ),
    ("PRO19800.igs", 0, "half cone over its seam: 0.7% long"),
    ("PRO19800.igs", 1, "half cone over its seam: 0.7% long"),
    ("PRO19800.igs", 2, "half cone over its seam: 0.9% long"),
    (
        "PRO19800.igs",
        6,
        "4.7e-4 long near the apex circle (0.034 mm across), which the trimming curve jumps across rather than follows",
    ),
    (
        "PRO20359-L15.igs",
        1,
        "1.4e-4 rel: its two trimming forms are 0.005 mm apart",
    ),
    ("PRO20359-L15.igs", 0, "2e-4 rel: trimming"),
    ("PRO20359-L15.igs", 4, "1.5e-4 rel: trimming"),
    ("PRO20359-L15.igs", 5, "1.5e-4 rel: trimming"),
    ("PRO20359-L15.igs", 6, "2.8e-4 rel: trimming"),
    ("PRO20359-L5.igs", 6, "a piece missing (0.3%)"),
    ("PRO20360-T4.igs", 4, "1e-4 rel short"),
    (
        "bug22566_test_Bad.igs",
        1,
        "3.4e-5 long: our loop bridges the 0.0146 mm gap between two faces that OCCT leaves open at z = 0",
    ),
    (
        "bug22566_test_Bad.igs",
        2,
        "3.4e-5 long: our loop bridges the 0.0146 mm gap between two faces that OCCT leaves open at z = 0",
    ),
    (
        "bug22566_test_Bad.igs",
        3,
        "z = 0 on the half faces' shared edges: 433.4125 against the closed form 433.398 plus the bridged gap",
    ),
    (
        "bug22566_test_Bad.igs",
        4,
        "mirror of the height below (now closed, same length): 3.4e-5 long, the bridged gap",
    ),
    (
        "bug22566_test_Bad.igs",
        5,
        "mirror of the height below (now closed, same length): 3.4e-5 long, the bridged gap",
    ),
    (
        "bug22869_Spring.igs",
        3,
        "OCCT 0.05% long (no independent length here)",
    ),
    (
        "bug22869_Spring.igs",
        4,
        "OCCT 0.05% long (no independent length here)",
    ),
    (
        "bug22869_Spring.igs",
        5,
        "OCCT 0.05% long (no independent length here)",
    ),
    (
        "bug22869_Spring.igs",
        6,
        "OCCT 0.05% long (no independent length here)",
    ),
    ("occ22470.igs", 6, "net area 1.1e-5 off"),
    (
        "CTS17806-38038.igs",
        0,
        "a sliver of a face: 9e-4 short (its two boundary forms are 0.07 mm apart)",
    ),
    (
        "CTS17806-38038.igs",
        1,
        "a sliver of a face: 9e-4 short (its two boundary forms are 0.07 mm apart)",
    ),
    (
        "CTS17806-38038.igs",
        2,
        "a sliver of a face: 9e-4 short (its two boundary forms are 0.07 mm apart)",
    ),
    (
        "CTS17806-38038.igs",
        3,
        "a sliver of a face: 9e-4 short (its two boundary forms are 0.07 mm apart)",
    ),
    (
        "CTS17806-38038.igs",
        4,
        "a sliver of a face: 9e-4 short (its two boundary forms are 0.07 mm apart)",
    ),
    (
        "CTS17806-38038.igs",
        5,
        "a sliver of a face: 9e-4 short (its two boundary forms are 0.07 mm apart)",
    ),
    (
        "CTS17806-38038.igs",
        6,
        "a sliver of a face: 9e-4 short (its two boundary forms are 0.07 mm apart)",
    ),
];

/// (file, section index) where OpenCASCADE's length is disproved by the
/// independent dense computation below, face by face: our length and the
/// dense one agree within the dense method's error bound, OpenCASCADE's
/// does not. (`PRO20360-T1/T4`: single trimmed faces whose two trimming
/// forms agree to 0.001 mm, where OpenCASCADE's section includes pieces
/// outside the trimming loop; `BIGES` at z = 25 and 50: OpenCASCADE leaves
/// out 200 mm of the outer wall's planar faces.)
const OCCT_DISPROVED: &[(&str, usize)] = &[
    ("BIGES.igs", 0),
    ("BIGES.igs", 1),
    ("PRO20360-T1.igs", 1),
    ("PRO20360-T1.igs", 5),
    ("PRO20360-T4.igs", 1),
];

/// The length of the section `z = h` of a single trimmed face, computed
/// independently of the tracer: plain marching squares over a fine grid of
/// the whole parameter domain, each crossing put on its grid edge by linear
/// interpolation, only cells whose four corners lie on the real part of the
/// face counted. Returns the length and a bound on its error: the cells cut
/// by the trimming boundary are missed (at most two cell diagonals per end
/// of a piece, each piece having two ends) and the chords of the rest fall
/// short of the curve by a relative amount far below that.
fn dense_length(face: &trusurf_geometry::Face, h: f64, pieces: usize) -> (f64, f64) {
    let s = &face.surface;
    let [(u0, u1), (v0, v1)] = s.domain();
    let (nu, nv) = (1500usize, 300usize);
    let at = |i: usize, j: usize| {
        let (u, v) = (
            u0 + (u1 - u0) * i as f64 / nu as f64,
            v0 + (v1 - v0) * j as f64 / nv as f64,
        );
        (s.point(u, v), face.contains_uv(u, v))
    };
    let grid: Vec<_> = (0..=nv)
        .flat_map(|j| (0..=nu).map(move |i| (i, j)))
        .map(|(i, j)| at(i, j))
        .collect();
    let g = |i: usize, j: usize| grid[j * (nu + 1) + i];
    let (mut length, mut diag): (f64, f64) = (0.0, 0.0);
    for j in 0..nv {
        for i in 0..nu {
            let c = [g(i, j), g(i + 1, j), g(i + 1, j + 1), g(i, j + 1)];
            diag = diag
                .max((c[2].0 - c[0].0).length())
                .max((c[3].0 - c[1].0).length());
            if !c.iter().all(|x| x.1) {
                continue;
            }
            let mut pts = Vec::new();
            for e in 0..4 {
                let (a, b) = (c[e].0, c[(e + 1) % 4].0);
                if (a.z > h) != (b.z > h) {
                    pts.push(a.lerp(b, (a.z - h) / (a.z - b.z)).truncate());
                }
            }
            if pts.len() >= 2 {
                length += (pts[1] - pts[0]).length();
            }
            if pts.len() == 4 {
                length += (pts[3] - pts[2]).length();
            }
        }
    }
    (length, 2.0 * pieces as f64 * 2.0 * diag + 1e-4 * length)
}

#[test]
fn where_opencascade_is_disproved_the_dense_section_agrees_with_ours() {
    let Some(dir) =
        fixtures_or_skip("where_opencascade_is_disproved_the_dense_section_agrees_with_ours")
    else {
        return;
    };
    for &(name, k) in OCCT_DISPROVED {
        let path = dir.join("real/occt").join(name);
        let r: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(path.with_file_name(name.replace(".igs", ".ref.json")))
                .unwrap(),
        )
        .unwrap();
        let want = &r["sections"][k];
        let (z, occt) = (
            want["z"].as_f64().unwrap(),
            want["occt_total_length"].as_f64().unwrap(),
        );
        let model = trusurf_iges::read_file(&path).unwrap();
        let (options, _) = SectionOptions::for_model(&model);
        let sec = Sectioner::new(&model, options).section(z);
        let ours = sec.total_length() + sec.open_length();
        // Face by face; the error bound counts the pieces' ends: ours for a
        // single face, two pieces a face where there are several (planar
        // walls here).
        let pieces = if model.faces.len() == 1 {
            (sec.loops.len() + sec.open_pieces.len()).max(1)
        } else {
            2
        };
        let (mut dense, mut bound) = (0.0, 0.0);
        for face in &model.faces {
            let (l, b) = dense_length(face, z, pieces);
            if l > 0.0 {
                dense += l;
                bound += b;
            }
        }
        assert!(
            (ours - dense).abs() <= bound,
            "{name} section {k}: ours {ours} against the dense {dense} (+-{bound})"
        );
        assert!(
            (occt - dense).abs() > bound,
            "{name} section {k}: OpenCASCADE's {occt} is within the dense {dense} (+-{bound}): not disproved"
        );
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

#[test]
fn real_sections_match_the_references() {
    let Some(dir) = fixtures_or_skip("real_sections_match_the_references") else {
        return;
    };
    let mut failures = Vec::new();
    let mut checked = 0;
    for (path, r) in real_corpus(&dir) {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let Ok(model) = trusurf_iges::read_file(&path) else {
            continue; // the reader's own test says which files do not read
        };
        let (options, _) = SectionOptions::for_model(&model);
        let s = Sectioner::new(&model, options);
        let Some(sections) = r["sections"].as_array() else {
            continue;
        };
        for (k, want) in sections.iter().enumerate() {
            if want["verdict_skip"].as_bool() == Some(true)
                || want["plane_contains_horizontal_face"].as_bool() == Some(true)
            {
                continue;
            }
            if OCCT_DISPROVED.contains(&(name.as_str(), k)) {
                continue; // compared with the dense section instead (below)
            }
            let z = want["z"].as_f64().unwrap();
            let sec = s.section(z);
            let length = sec.total_length();
            // The reported length is the curve's: never shorter than the
            // polyline of the reported points (chords of a curve), and
            // longer by no more than the chord tolerance allows per chord.
            let tol = s.options().chord_tolerance;
            let pieces = sec
                .loops
                .iter()
                .map(|l| (&l.points, l.length, true))
                .chain(sec.open_pieces.iter().map(|p| (&p.points, p.length, false)));
            for (pts, reported, closed) in pieces {
                let n = pts.len();
                let segments = if closed { n } else { n - 1 };
                let poly: f64 = (0..segments)
                    .map(|k| (pts[(k + 1) % n].xyz - pts[k].xyz).length())
                    .sum();
                let excess = reported - poly;
                if !(excess >= -1e-9 * poly && excess <= segments as f64 * tol) {
                    failures.push(format!(
                        "{name} section {k} (z = {z}): length {reported} against its polyline {poly}"
                    ));
                }
            }
            let problem = if want["closed"].as_bool() == Some(true) {
                let n = want["n_loops"].as_u64().unwrap() as usize;
                let l_ref = want["chained_length"].as_f64().unwrap();
                let a_ref = want["net_area"].as_f64().unwrap();
                let area_checked = want["area_unverified"].as_bool() != Some(true);
                if sec.loops.len() != n {
                    Some(format!("{} loops, reference {n}", sec.loops.len()))
                } else if !sec.open_pieces.is_empty() {
                    Some(format!("{} open pieces", sec.open_pieces.len()))
                } else if rel(length, l_ref) > CLOSED_REL {
                    Some(format!("length {length} against {l_ref}"))
                } else if area_checked && rel(sec.net_area(), a_ref) > CLOSED_REL {
                    Some(format!("net area {} against {a_ref}", sec.net_area()))
                } else {
                    None
                }
            } else {
                let l_ref = want["independent_total_length"]
                    .as_f64()
                    .unwrap_or_else(|| want["occt_total_length"].as_f64().unwrap());
                let total = length + sec.open_length();
                (rel(total, l_ref) > OPEN_REL).then(|| {
                    format!(
                        "total length {total} ({} loops, {} open pieces) against {l_ref}",
                        sec.loops.len(),
                        sec.open_pieces.len()
                    )
                })
            };
            checked += 1;
            let known = NOT_YET.iter().find(|c| c.0 == name && c.1 == k);
            match (problem, known) {
                (Some(p), None) => failures.push(format!("{name} section {k} (z = {z}): {p}")),
                (None, Some(c)) => failures.push(format!(
                    "{name} section {k} (z = {z}) now matches: take it off NOT_YET ({})",
                    c.2
                )),
                _ => {}
            }
        }
    }
    assert!(checked >= 150, "only {checked} sections checked");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
