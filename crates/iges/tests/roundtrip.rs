//! The writer and the reader agree bit for bit.

use trusurf_geometry::sample;

#[test]
fn case_study_round_trips_bit_for_bit() {
    let m = sample::case_study().unwrap();
    let text = trusurf_iges::writer::write_model(&m, "case-study.igs").unwrap();
    for (i, line) in text.lines().enumerate() {
        assert_eq!(line.len(), 80, "line {} is not 80 columns: {line:?}", i + 1);
    }
    let back = trusurf_iges::read_bytes(text.as_bytes(), "case-study.igs").unwrap();
    assert!(back.info.warnings.is_empty(), "{:?}", back.info.warnings);
    assert_eq!(back.faces.len(), m.faces.len());
    for (a, b) in m.faces.iter().zip(&back.faces) {
        assert_eq!(a.surface, b.surface, "surfaces differ after the round trip");
    }
    assert_eq!(back.info.entity_counts.get(&128), Some(&4));
}

/// A file written with no line breaks (its 80-column records on one line)
/// reads the same, with a warning.
#[test]
fn records_without_line_breaks_read_the_same() {
    let m = sample::case_study().unwrap();
    let text = trusurf_iges::writer::write_model(&m, "case-study.igs").unwrap();
    let one_line: String = text.lines().collect();
    let back = trusurf_iges::read_bytes(one_line.as_bytes(), "one-line.igs").unwrap();
    assert!(
        back.info.warnings.iter().any(|w| w.contains("line breaks")),
        "{:?}",
        back.info.warnings
    );
    assert_eq!(back.faces.len(), m.faces.len());
    for (a, b) in m.faces.iter().zip(&back.faces) {
        assert_eq!(a.surface, b.surface);
    }
}

/// A units flag the file leaves empty or sets to 0 means inches (IGES's
/// default), said in a warning; the user's units replace the file's.
#[test]
fn missing_units_are_inches_unless_the_user_says() {
    let m = sample::case_study().unwrap();
    let text = trusurf_iges::writer::write_model(&m, "case-study.igs").unwrap();
    let mm = trusurf_iges::read_bytes(text.as_bytes(), "mm.igs").unwrap();
    // The writer writes ",2,2HMM," for the units flag and name.
    assert!(text.contains(",2,2HMM,"), "writer's units changed");
    let zero = text.replacen(",2,2HMM,", ",0,2HXX,", 1);
    let inch = trusurf_iges::read_bytes(zero.as_bytes(), "zero.igs").unwrap();
    assert_eq!(inch.info.scale_to_mm, 25.4);
    assert!(inch.info.warnings.iter().any(|w| w.contains("inches")));
    let opts = trusurf_iges::ReadOptions {
        units_mm: Some(1.0),
    };
    let user = trusurf_iges::read_bytes_with(zero.as_bytes(), "zero.igs", &opts).unwrap();
    assert_eq!(user.bbox(), mm.bbox());
    let bad = trusurf_iges::ReadOptions {
        units_mm: Some(-1.0),
    };
    assert!(trusurf_iges::read_bytes_with(text.as_bytes(), "x.igs", &bad).is_err());
}
