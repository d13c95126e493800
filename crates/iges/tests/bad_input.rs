//! Bad input gives a clear error naming the file, the line and the entity;
//! never a panic, never unbounded memory.

use trusurf_geometry::sample;
use trusurf_iges::writer::{real, surface_entity, write_raw, RawEntity, RawGlobal};
use trusurf_iges::{read_bytes, IgesError};

fn sample_text() -> String {
    trusurf_iges::writer::write_model(&sample::case_study().unwrap(), "s.igs").unwrap()
}

fn raw(entities: &[RawEntity]) -> String {
    write_raw(
        entities,
        &RawGlobal {
            file_name: "bad.igs",
            start: "bad input test",
            units_flag: 2,
            units_name: "MM",
            resolution: 1e-7,
            max_coord: 100.0,
        },
    )
}

fn err(text: &str) -> IgesError {
    match read_bytes(text.as_bytes(), "bad.igs") {
        Ok(m) => panic!("expected an error, read {} faces", m.faces.len()),
        Err(e) => e,
    }
}

fn entity(t: u32, params: &[&str]) -> RawEntity {
    RawEntity {
        entity_type: t,
        form: 0,
        transform: 0,
        subordinate: 0,
        params: params.iter().map(|s| s.to_string()).collect(),
    }
}

/// A bilinear 128 with the given parameter overrides applied.
fn patch(edit: impl Fn(&mut Vec<String>)) -> RawEntity {
    let m = sample::case_study().unwrap();
    let mut e = surface_entity(&m.faces[0].surface);
    edit(&mut e.params);
    e
}

#[test]
fn truncated_file() {
    let t = sample_text();
    for cut in [t.len() / 3, t.len() / 2, t.len() - 200] {
        // Any outcome but a panic; cutting inside the directory must fail.
        let _ = read_bytes(&t.as_bytes()[..cut], "cut.igs");
    }
    let d_start = t.find("     128       1").unwrap();
    let e = err(&t[..d_start + 81]);
    assert!(e.line > 0, "{e}");
    assert_eq!(e.file, "bad.igs");
}

#[test]
fn not_an_iges_file() {
    let e = err("hello world\nthis is not IGES\n");
    assert!(e.message.contains("section letter"), "{e}");
    assert_eq!(e.line, 1);
    let e = err("");
    assert!(e.message.contains("empty"), "{e}");
}

#[test]
fn wrong_columns() {
    let t = sample_text();
    // Shift the first directory line right by one column.
    let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
    let i = lines
        .iter()
        .position(|l| l.as_bytes().get(72) == Some(&b'D'))
        .unwrap();
    lines[i] = format!(" {}", &lines[i][..79]);
    let e = err(&lines.join("\n"));
    assert!(e.line > 0, "{e}");
}

#[test]
fn pointer_to_nowhere_and_to_the_wrong_type() {
    let e = err(&raw(&[entity(144, &["99", "0", "0", "0"])]));
    assert!(
        e.message.contains("99") && e.message.contains("does not exist"),
        "{e}"
    );
    assert_eq!(e.entity.map(|x| x.de), Some(1));
    let e = err(&raw(&[
        entity(144, &["3", "0", "0", "0"]),
        entity(110, &["0", "0", "0", "1", "0", "0"]),
    ]));
    assert!(e.message.contains("not a surface"), "{e}");
    assert_eq!(e.entity.map(|x| x.de), Some(3));
    let e = err(&raw(&[
        entity(120, &["3", "3", "0", "1"]),
        entity(100, &["0", "0", "0", "1", "0", "1", "0"]),
    ]));
    assert!(e.message.contains("expected a line"), "{e}");
}

#[test]
fn cyclic_transformation_chain() {
    let rot = ["1", "0", "0", "0", "0", "1", "0", "0", "0", "0", "1", "0"];
    let mut a = entity(124, &rot);
    a.transform = 3;
    a.subordinate = 1;
    let mut b = entity(124, &rot);
    b.transform = 1;
    b.subordinate = 1;
    let mut s = patch(|_| {});
    s.transform = 1;
    let e = err(&raw(&[a, b, s]));
    assert!(e.message.contains("cyclic"), "{e}");
}

#[test]
fn bad_degrees_knots_weights_and_numbers() {
    // Parameter indices: 1 K1, 2 K2, 3 M1, 4 M2, 9.. knots.
    let cases: Vec<(RawEntity, &str)> = vec![
        (patch(|p| p[2] = "0".into()), "degree 0"),
        (patch(|p| p[2] = "31".into()), "degree 31"),
        (patch(|p| p[10] = real(5.0)), "smaller than the knot before"),
        (patch(|p| p[9 + 12 + 4] = real(0.0)), "weight"),
        (patch(|p| p[9 + 12 + 4] = real(-1.0)), "weight"),
        (
            patch(|p| p[9 + 12 + 18 + 1] = "NaN".into()),
            "not a finite number",
        ),
        (
            patch(|p| p[9 + 12 + 18 + 1] = "1.0E999".into()),
            "not a finite number",
        ),
        (patch(|p| p[0] = "1000000000000".into()), "parameters"),
        (patch(|p| p[1] = "1000000000000".into()), "parameters"),
        (patch(|p| p.truncate(20)), "parameters"),
    ];
    for (e, want) in cases {
        let got = err(&raw(&[e]));
        assert!(got.message.contains(want), "want {want:?}: {got}");
        assert_eq!(got.entity.map(|x| x.entity_type), Some(128), "{got}");
        assert!(got.line > 0, "{got}");
        assert!(got.to_string().starts_with("bad.igs:"), "{got}");
    }
}

#[test]
fn no_surfaces_is_a_clear_error() {
    let e = err(&raw(&[entity(110, &["0", "0", "0", "1", "0", "0"])]));
    assert!(e.message.contains("no surfaces"), "{e}");
}

#[test]
fn unknown_entities_are_skipped_with_a_warning() {
    let s = patch(|_| {});
    let odd = entity(999, &["1", "2"]);
    let m = read_bytes(raw(&[s, odd]).as_bytes(), "w.igs").unwrap();
    assert_eq!(m.faces.len(), 1);
    assert!(
        m.info.warnings.iter().any(|w| w.contains("type 999")),
        "{:?}",
        m.info.warnings
    );
}

#[test]
fn tolerates_crlf_cr_stripped_lines_and_eof_marker() {
    let t = sample_text();
    let want = read_bytes(t.as_bytes(), "a").unwrap();
    let variants = [
        t.replace('\n', "\r\n"),
        t.replace('\n', "\r"),
        format!("{t}\u{1a}"),
        // Start and Global lines with the padding before column 73 removed.
        t.lines()
            .map(|l| match l.as_bytes()[72] {
                b'S' | b'G' => format!("{}{}", l[..72].trim_end(), &l[72..]),
                _ => l.to_string(),
            })
            .collect::<Vec<_>>()
            .join("\n"),
    ];
    for v in variants {
        let m = read_bytes(v.as_bytes(), "v").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.faces.len(), want.faces.len());
        for (a, b) in m.faces.iter().zip(&want.faces) {
            assert_eq!(a.surface, b.surface);
        }
    }
}
