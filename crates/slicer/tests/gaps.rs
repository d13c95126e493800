//! Faces that do not quite meet, as real exporters write them: the gap is
//! measured, the join tolerance follows it, the loop closes across it and
//! the join is reported.

use std::f64::consts::PI;

use trusurf_geometry::glam::DVec3;
use trusurf_geometry::{measure_gaps, Face, FaceOrigin, Model, NurbsCurve, NurbsSurface};
use trusurf_slicer::{SectionOptions, Sectioner};

/// Writes `faces` with our IGES writer and reads them back, as a file.
fn through_iges(surfaces: Vec<NurbsSurface>, name: &str) -> Model {
    let m = Model {
        faces: surfaces
            .into_iter()
            .map(|s| Face::untrimmed(s, FaceOrigin::default()))
            .collect(),
        info: Default::default(),
    };
    let text = trusurf_iges::writer::write_model(&m, name).unwrap();
    trusurf_iges::read_bytes(text.as_bytes(), name).unwrap()
}

/// A non-rational B-spline surface.
fn polynomial(
    degree: (usize, usize),
    count: (usize, usize),
    knots: (Vec<f64>, Vec<f64>),
    points: Vec<DVec3>,
) -> NurbsSurface {
    NurbsSurface::new(trusurf_geometry::SurfaceSpec {
        degree,
        count,
        knots,
        weights: vec![1.0; points.len()],
        points,
        domain: None,
        periodic: [false, false],
    })
    .unwrap()
}

/// The model prepared for sections as the command line prepares it.
fn prepared(m: &Model) -> Sectioner<'_> {
    Sectioner::new(m, SectionOptions::for_model(m).0)
}

/// The largest x of the first open piece's points (a hairpin's tip).
fn farthest_x(sec: &trusurf_slicer::Section) -> f64 {
    sec.open_pieces[0]
        .points
        .iter()
        .map(|p| p.xyz.x)
        .fold(f64::MIN, f64::max)
}

/// Radius of the tube (mm) and the gap left between its two halves.
const R: f64 = 40.0;
const GAP: f64 = 0.004;

/// A tube 100 mm tall in two half shells; the second is `GAP` wider, so
/// the halves meet with a radial gap of `GAP` along both joins. Written
/// with our IGES writer and read back, as a file would be.
fn split_tube() -> Model {
    let half = |r: f64, a0: f64, a1: f64| {
        let line = NurbsCurve::line(DVec3::new(r, 0.0, 0.0), DVec3::new(r, 0.0, 100.0));
        NurbsSurface::revolve(&line, DVec3::ZERO, DVec3::Z, a0, a1).unwrap()
    };
    through_iges(
        vec![half(R, 0.0, PI), half(R + GAP, PI, 2.0 * PI)],
        "split-tube.igs",
    )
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
    let s = prepared(&m);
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

/// A sheet whose horizontal section is a hairpin: out 52 mm and back, its
/// tip (radius under 0.01 mm) between two grid lines of the surface and
/// the hairpin narrower than a grid cell.
fn hairpin() -> Model {
    // Cubic in u, linear in v (z = 100 v).
    let xy = [(0.0, 0.0), (97.0, 0.1), (35.0, 0.4), (0.0, 1.0)];
    let mut points = Vec::new();
    for z in [0.0, 100.0] {
        for &(x, y) in &xy {
            points.push(DVec3::new(x, y, z));
        }
    }
    let s = polynomial(
        (3, 1),
        (4, 2),
        (
            vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0],
            vec![0.0, 0.0, 1.0, 1.0],
        ),
        points,
    );
    through_iges(vec![s], "hairpin.igs")
}

/// The hairpin curve's length and its tip's x, independently: the cubic's
/// polyline at a million points.
fn hairpin_length() -> (f64, f64) {
    let b = |t: f64, c: [f64; 4]| {
        let s = 1.0 - t;
        s * s * s * c[0] + 3.0 * s * s * t * c[1] + 3.0 * s * t * t * c[2] + t * t * t * c[3]
    };
    let n = 1_000_000;
    let at = |k: usize| {
        let t = k as f64 / n as f64;
        (b(t, [0.0, 97.0, 35.0, 0.0]), b(t, [0.0, 0.1, 0.4, 1.0]))
    };
    let length = (0..n)
        .map(|k| {
            let (a, c) = (at(k), at(k + 1));
            (c.0 - a.0).hypot(c.1 - a.1)
        })
        .sum();
    let tip = (0..=n).map(|k| at(k).0).fold(f64::MIN, f64::max);
    (length, tip)
}

#[test]
fn a_hairpin_narrower_than_a_grid_cell_is_traced() {
    let m = hairpin();
    let s = prepared(&m);
    let sec = s.section(50.0);
    assert!(sec.loops.is_empty());
    assert_eq!(sec.open_pieces.len(), 1);
    let (want, want_tip) = hairpin_length();
    let got = sec.open_length();
    assert!((got - want).abs() <= 1e-6 * want, "{got} vs {want}");
    // The tip is on the traced curve.
    let tip = farthest_x(&sec);
    assert!((tip - want_tip).abs() < 1e-3, "{tip} vs {want_tip}");
}

/// A flat 100 x 100 mm sheet with a bump 0.01 mm high (bicubic, 10 x 10
/// control points at their Greville places, so x = 100 u and y = 100 v
/// exactly; one interior control point raised).
fn bump() -> (Model, NurbsSurface) {
    let n = 10;
    let knots: Vec<f64> = (0..n + 4)
        .map(|k| ((k as f64 - 3.0) / (n as f64 - 3.0)).clamp(0.0, 1.0))
        .collect();
    let greville = |i: usize| (knots[i + 1] + knots[i + 2] + knots[i + 3]) / 3.0;
    let mut points = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let z = if (i, j) == (5, 4) { 0.0225 } else { 0.0 };
            points.push(DVec3::new(100.0 * greville(i), 100.0 * greville(j), z));
        }
    }
    let s = polynomial((3, 3), (n, n), (knots.clone(), knots), points);
    (through_iges(vec![s.clone()], "bump.igs"), s)
}

#[test]
fn a_loop_smaller_than_a_grid_cell_is_found() {
    let (m, surface) = bump();
    let s = prepared(&m);
    let (_, top) = s.z_range();
    assert!(top > 0.009 && top < 0.011, "bump height {top}");
    // Just under the summit the loop is far smaller than a grid cell
    // (100 mm / 42 cells).
    for depth in [1e-6, 1e-4, 3e-3] {
        let h = top - depth;
        let sec = s.section(h);
        assert_eq!(
            sec.loops.len(),
            1,
            "depth {depth}: {:?}",
            sec.open_pieces.len()
        );
        assert!(sec.open_pieces.is_empty());
        let l = &sec.loops[0];
        // Independently: the area where the surface is above h, counted on
        // a fine grid of the parameter square around the summit (x = 100 u,
        // y = 100 v exactly).
        let (cx, cy) = {
            let p = l.points.iter().fold(DVec3::ZERO, |a, p| a + p.xyz) / l.points.len() as f64;
            (p.x / 100.0, p.y / 100.0)
        };
        let half = l
            .points
            .iter()
            .map(|p| {
                (p.xyz.x / 100.0 - cx)
                    .abs()
                    .max((p.xyz.y / 100.0 - cy).abs())
            })
            .fold(0.0, f64::max)
            * 1.2;
        let k = 1000;
        let cell = 2.0 * half / k as f64;
        let mut above = 0usize;
        for j in 0..k {
            for i in 0..k {
                let u = cx - half + (i as f64 + 0.5) * cell;
                let v = cy - half + (j as f64 + 0.5) * cell;
                if surface.point(u, v).z > h {
                    above += 1;
                }
            }
        }
        let area = above as f64 * (100.0 * cell).powi(2);
        // The counting error is about a cell's width times the perimeter.
        let err = 100.0 * cell * l.length;
        assert!(
            (l.area - area).abs() <= err,
            "depth {depth}: area {} vs {area} (+-{err})",
            l.area
        );
        for p in &l.points {
            let q = surface.point(p.uv.x, p.uv.y);
            assert!((q.z - h).abs() < 1e-12 && (q.truncate() - p.xyz.truncate()).length() < 1e-9);
        }
    }
}

/// A sheet z = 10 u + 100 (v - 0.52)^2 (x = 100 u, y = 100 v): the section
/// z = 4.6033 is the parabola u = 0.46033 - 10 (v - 0.52)^2, whose tip pokes
/// 0.002 past the grid line u = 11/24 between v = 0.506 and 0.534: both
/// crossings of that grid line lie on one edge of one cell, so the cell's
/// corners show no change of side.
fn fold() -> Model {
    let b = [27.04, -24.96, 23.04];
    let mut points = Vec::new();
    for (l, y) in [0.0, 50.0, 100.0].into_iter().enumerate() {
        for (i, x) in [0.0, 100.0].into_iter().enumerate() {
            points.push(DVec3::new(x, y, 10.0 * i as f64 + b[l]));
        }
    }
    let s = polynomial(
        (1, 2),
        (2, 3),
        (vec![0.0, 0.0, 1.0, 1.0], vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0]),
        points,
    );
    through_iges(vec![s], "fold.igs")
}

#[test]
fn a_fold_inside_a_grid_cell_is_traced() {
    let m = fold();
    let s = prepared(&m);
    let tip_x = 100.0 * (11.0 / 24.0) + 0.2;
    let sec = s.section(0.1 * tip_x);
    assert!(sec.loops.is_empty());
    assert_eq!(sec.open_pieces.len(), 1, "{:?}", sec.open_pieces.len());
    // In model space the curve is x = tip - 1000 (y / 100 - 0.52)^2 between
    // the two points where it meets x = 0; its length in closed form: the
    // parabola x = tip - a t^2 with t = y - 52, a = 0.1, |t| <= sqrt(tip/a).
    let a: f64 = 0.1;
    let t1 = (tip_x / a).sqrt();
    let prim = |t: f64| {
        let k = 2.0 * a * t;
        (k * (1.0 + k * k).sqrt() + k.asinh()) / (4.0 * a)
    };
    let want = 2.0 * prim(t1);
    let got = sec.open_length();
    assert!((got - want).abs() <= 1e-6 * want, "{got} vs {want}");
    let tip = farthest_x(&sec);
    // The tip is within the chord tolerance of the traced points.
    assert!((tip - tip_x).abs() <= s.options().chord_tolerance, "{tip}");
}

#[test]
fn a_plane_touching_a_ridge_gives_nothing() {
    // A roof of two planes meeting along a ridge at z = 10: the plane
    // z = 10 only touches the part there.
    let plane = |a: DVec3, b: DVec3, c: DVec3| NurbsSurface::planar_patch(a, b - a, c - a);
    let ridge = (DVec3::new(0.0, 50.0, 10.0), DVec3::new(100.0, 50.0, 10.0));
    let m = through_iges(
        vec![
            plane(DVec3::ZERO, DVec3::new(100.0, 0.0, 0.0), ridge.0),
            plane(ridge.0, ridge.1, DVec3::new(0.0, 100.0, 0.0)),
        ],
        "roof.igs",
    );
    let sec = prepared(&m).section(10.0);
    assert!(
        sec.loops.is_empty() && sec.open_pieces.is_empty(),
        "{sec:?}"
    );
}
