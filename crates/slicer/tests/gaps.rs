//! Faces that do not quite meet, as real exporters write them: the gap is
//! measured, the join tolerance follows it, the loop closes across it and
//! the join is reported.

use std::f64::consts::PI;

use trusurf_geometry::glam::DVec3;
use trusurf_geometry::{measure_gaps, Face, FaceOrigin, Model, NurbsCurve, NurbsSurface};
use trusurf_slicer::{SectionOptions, Sectioner};

/// Radius of the tube (mm) and the gap left between its two halves.
const R: f64 = 40.0;
const GAP: f64 = 0.004;

/// A tube 100 mm tall in two half shells; the second is `GAP` wider, so
/// the halves meet with a radial gap of `GAP` along both joins. Written
/// with our IGES writer and read back, as a file would be.
fn split_tube() -> Model {
    let half = |r: f64, a0: f64, a1: f64| {
        let line = NurbsCurve::line(DVec3::new(r, 0.0, 0.0), DVec3::new(r, 0.0, 100.0));
        let s = NurbsSurface::revolve(&line, DVec3::ZERO, DVec3::Z, a0, a1).unwrap();
        Face::untrimmed(s, FaceOrigin::default())
    };
    let m = Model {
        faces: vec![half(R, 0.0, PI), half(R + GAP, PI, 2.0 * PI)],
        info: Default::default(),
    };
    let text = trusurf_iges::writer::write_model(&m, "split-tube.igs").unwrap();
    trusurf_iges::read_bytes(text.as_bytes(), "split-tube.igs").unwrap()
}

#[test]
fn a_gap_between_faces_is_measured() {
    let m = split_tube();
    let g = measure_gaps(&m, 1.0);
    let widest = g.largest().unwrap();
    // Each half's straight edges are GAP from the other half's.
    assert!((widest.gap - GAP).abs() < 1e-9, "{widest:?}");
    // The top and bottom circles are free edges (the tube is open there).
    assert_eq!(g.free_edges, 4, "{g:?}");
    let (o, _) = SectionOptions::for_model(&m);
    assert!(
        (o.join_tolerance - 2.0 * GAP).abs() < 1e-9,
        "{}",
        o.join_tolerance
    );
}

#[test]
fn a_loop_closes_across_the_measured_gap_and_says_where() {
    let m = split_tube();
    let (o, _) = SectionOptions::for_model(&m);
    let s = Sectioner::new(&m, o);
    let sec = s.section(50.0);
    assert_eq!(sec.loops.len(), 1);
    assert!(sec.open_pieces.is_empty());
    // Two half circles, and at most the two bridges across the gap (ends
    // within the join tolerance may be merged into one point).
    let arcs = PI * R + PI * (R + GAP);
    let l = sec.total_length();
    assert!(
        l >= arcs - 1e-6 && l <= arcs + 2.0 * GAP + 1e-6,
        "{l} vs {arcs}"
    );
    assert_eq!(sec.wide_joins.len(), 2, "{:?}", sec.wide_joins);
    for j in &sec.wide_joins {
        assert!((j.gap - GAP).abs() < 1e-9, "{j:?}");
        assert!(
            j.at.y.abs() < 1e-9 && (j.at.x.abs() - R).abs() <= GAP + 1e-9,
            "{j:?}"
        );
    }
}

#[test]
fn a_gap_wider_than_the_join_tolerance_stays_open() {
    let m = split_tube();
    let o = SectionOptions {
        join_tolerance: GAP / 4.0,
        ..SectionOptions::default()
    };
    let s = Sectioner::new(&m, o);
    let sec = s.section(50.0);
    assert!(sec.loops.is_empty());
    assert_eq!(sec.open_pieces.len(), 2);
    for p in &sec.open_pieces {
        assert!((p.gap - GAP).abs() < 1e-9, "{}", p.gap);
    }
    assert!((sec.open_length() - (PI * R + PI * (R + GAP))).abs() < 1e-6);
}
