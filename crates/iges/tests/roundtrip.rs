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
