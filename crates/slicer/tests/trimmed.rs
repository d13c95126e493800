//! Trimmed faces whose trimming boundary the sampling grid does not see:
//! a notch narrower than a grid cell that the section crosses, and a face
//! trimmed to a strip narrower than a grid cell along its own edge. The
//! face is a plane sloping at 45 degrees, so every section is a straight
//! line and its exact length is known.

use trusurf_geometry::glam::DVec3;
use trusurf_geometry::{Face, FaceOrigin, Model, NurbsCurve, NurbsSurface, TrimLoop};
use trusurf_slicer::{SectionOptions, Sectioner};

/// Side of the face (mm).
const SIDE: f64 = 100.0;

/// The plane `z = y` over 0 <= x, y <= SIDE, trimmed by the polygon
/// `corners` given in its parameters (u = x / SIDE, v = y / SIDE).
fn sloping_face(corners: &[(f64, f64)]) -> Model {
    let s = NurbsSurface::planar_patch(DVec3::ZERO, DVec3::X * SIDE, DVec3::new(0.0, SIDE, SIDE));
    let f = Face::trimmed_by_polygon(s, corners);
    Model {
        faces: vec![f],
        info: Default::default(),
    }
}

fn section_at(m: &Model, z: f64) -> trusurf_slicer::Section {
    Sectioner::new(m, SectionOptions::for_model(m).0).section(z)
}

#[test]
fn a_notch_narrower_than_a_grid_cell_splits_the_section() {
    // A notch 0.3 mm wide, from the top edge down to y = 30 mm.
    let (a, b) = (0.5, 0.503);
    let m = sloping_face(&[
        (0.0, 0.0),
        (1.0, 0.0),
        (1.0, 1.0),
        (b, 1.0),
        (b, 0.3),
        (a, 0.3),
        (a, 1.0),
        (0.0, 1.0),
    ]);
    assert!(!m.faces[0].contains_uv(0.5015, 0.5));
    let sec = section_at(&m, 50.0);
    assert_eq!(sec.open_pieces.len(), 2, "{:?}", sec.open_pieces);
    let want = SIDE * (1.0 - (b - a));
    let got = sec.open_length();
    assert!((got - want).abs() < 1e-9, "{got} against {want}");
    // No point of the section lies in the notch.
    for p in sec.open_pieces.iter().flat_map(|p| &p.points) {
        let x = p.xyz.x / SIDE;
        assert!(
            !(x > a + 1e-12 && x < b - 1e-12),
            "{:?} in the notch",
            p.xyz
        );
    }
    // Below the notch the section is whole.
    let below = section_at(&m, 20.0);
    assert_eq!(below.open_pieces.len(), 1);
    assert!((below.open_length() - SIDE).abs() < 1e-9);
}

#[test]
fn a_strip_along_the_face_edge_narrower_than_a_grid_cell_is_kept() {
    // The real part is the strip 0 <= x <= 1 mm along the surface's own
    // edge u = 0: the grid's first chain point lies on that edge (on the
    // boundary) and its next one outside, so the piece lies between them.
    let w = 0.01;
    let m = sloping_face(&[(0.0, 0.0), (w, 0.0), (w, 1.0), (0.0, 1.0)]);
    let sec = section_at(&m, 50.0);
    assert_eq!(sec.open_pieces.len(), 1, "{:?}", sec.open_pieces);
    let got = sec.open_length();
    assert!((got - w * SIDE).abs() < 1e-9, "{got}");
    let ends = [
        sec.open_pieces[0].points[0].xyz.truncate(),
        sec.open_pieces[0].points.last().unwrap().xyz.truncate(),
    ];
    let (lo, hi) = (ends[0].x.min(ends[1].x), ends[0].x.max(ends[1].x));
    assert!(lo.abs() < 1e-9 && (hi - w * SIDE).abs() < 1e-9, "{ends:?}");
    assert!(ends.iter().all(|e| (e.y - 50.0).abs() < 1e-9));
}

#[test]
fn a_free_edge_off_its_surface_ends_the_section_where_its_projection_does() {
    // The face's edge given only in model space, DELTA above the surface:
    // the left side runs from (10, 0) to (30, 100) in x, y. Projected onto
    // the plane z = y (along its normal, which moves a point DELTA / 2 in
    // y) it meets z = 50 at y = 50, x = 10 + 20 (50 - DELTA / 2) / 100; the
    // model-space curve itself meets that plane off the surface.
    const DELTA: f64 = 0.05;
    let s = NurbsSurface::planar_patch(
        DVec3::new(-50.0, -50.0, -50.0),
        DVec3::X * 200.0,
        DVec3::new(0.0, 200.0, 200.0),
    );
    let up = DVec3::new(0.0, 0.0, DELTA);
    let corners = [
        DVec3::new(10.0, 0.0, 0.0),
        DVec3::new(90.0, 0.0, 0.0),
        DVec3::new(90.0, 100.0, 100.0),
        DVec3::new(30.0, 100.0, 100.0),
    ];
    let model: Vec<NurbsCurve> = (0..4)
        .map(|i| NurbsCurve::line(corners[i] + up, corners[(i + 1) % 4] + up))
        .collect();
    let mut f = Face::untrimmed(s.clone(), FaceOrigin::default());
    f.outer = Some(TrimLoop::new(&s, Vec::new(), model));
    let m = Model {
        faces: vec![f],
        info: Default::default(),
    };
    let sec = section_at(&m, 50.0);
    assert_eq!(sec.open_pieces.len(), 1, "{:?}", sec.open_pieces);
    let pts = &sec.open_pieces[0].points;
    let left = pts
        .iter()
        .min_by(|a, b| a.xyz.x.total_cmp(&b.xyz.x))
        .unwrap()
        .xyz;
    let want = 10.0 + 20.0 * (50.0 - 0.5 * DELTA) / 100.0;
    assert!((left.y - 50.0).abs() < 1e-9, "{left:?} off the surface");
    assert!((left.x - want).abs() < 1e-9, "{left:?} against x = {want}");
    let got = sec.open_length();
    assert!((got - (90.0 - want)).abs() < 1e-9, "{got}");
}

#[test]
fn a_section_through_a_corner_narrower_than_a_grid_cell_is_found() {
    // A thin triangle pointing down, its apex at (50, 30), 0.6 mm wide at
    // y = 90: just above the apex the section is a chord of the triangle
    // between two grid points that both lie outside it.
    let m = sloping_face(&[(0.5, 0.3), (0.503, 0.9), (0.497, 0.9)]);
    for d in [0.5, 5.0, 30.0] {
        let sec = section_at(&m, 30.0 + d);
        // The triangle widens by 0.6 mm over its 60 mm.
        let want = d * 0.6 / 60.0;
        assert_eq!(sec.open_pieces.len(), 1, "{d}: {:?}", sec.open_pieces);
        let got = sec.open_length();
        assert!((got - want).abs() < 1e-9, "{d}: {got} against {want}");
    }
}

/// The trimmed cylinder of the fixtures (r = 40, caps at z = 0 and 100)
/// built along (1, 1, 1): just below the top point of its bottom cap
/// (z = 40 sqrt(2/3)) the section crosses the cap in a short chord between
/// two grid points that lie outside the disc. The loop closes, and the
/// cap's piece of it is the closed-form chord, 2 sqrt(2 r d - d^2) at the
/// depth d = dz / sin(theta) down the tilted cap.
#[test]
fn a_short_chord_across_a_tilted_cap_closes_the_loop() {
    use trusurf_geometry::BuildOrientation;
    let Some(dir) =
        trusurf_testkit::fixtures_or_skip("a_short_chord_across_a_tilted_cap_closes_the_loop")
    else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("cylinder_r40_h100_trimmed.igs")).unwrap();
    let o = BuildOrientation::from_up(DVec3::ONE).unwrap();
    let axis = o.rotation().transform_vector3(DVec3::Z);
    let m = m.oriented(o);
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let (r, sin) = (40.0, (2.0f64 / 3.0).sqrt());
    let top = r * sin;
    for dz in [0.0123, 0.05, 0.3] {
        let sec = s.section(top - dz);
        assert!(
            sec.open_pieces.is_empty(),
            "{dz}: {:?}",
            sec.open_pieces.len()
        );
        assert_eq!(sec.loops.len(), 1);
        // The cap's points: on the plane through the origin across the axis.
        let on_cap: Vec<DVec3> = sec.loops[0]
            .points
            .iter()
            .map(|p| p.xyz)
            .filter(|p| p.dot(axis).abs() < 1e-6)
            .collect();
        let span = on_cap
            .iter()
            .flat_map(|a| on_cap.iter().map(move |b| (*a - *b).length()))
            .fold(0.0, f64::max);
        let d = dz / sin;
        let want = 2.0 * (2.0 * r * d - d * d).sqrt();
        assert!(
            (span - want).abs() < 1e-6,
            "{dz}: chord {span} against {want}"
        );
    }
}

/// A whole torus trimmed by the four edges of its parameter domain (its
/// two seams, each given twice): no edge of the part. Laid on its side,
/// a plane just inside its outermost point cuts a small oval round the
/// corner where both seams meet; the trimmed encoding must section as the
/// untrimmed one (the same surface) does, there and elsewhere. (The seams
/// were once taken for trimming edges: the oval lost a quarter of its
/// length to a chord.)
#[test]
fn seams_given_as_trimming_edges_are_no_boundary() {
    use trusurf_geometry::BuildOrientation;
    let Some(dir) =
        trusurf_testkit::fixtures_or_skip("seams_given_as_trimming_edges_are_no_boundary")
    else {
        return;
    };
    let read = |name: &str| trusurf_iges::read_file(&dir.join(name)).unwrap();
    let o = BuildOrientation::from_up(DVec3::X).unwrap();
    let whole = read("torus_R60_r20_b128.igs").oriented(o);
    let trimmed = read("torus_R60_r20_trimmed.igs").oriented(o);
    for z in [79.9, 79.0, 75.0, 60.0, 0.0, -79.9] {
        let (a, b) = (section_at(&whole, z), section_at(&trimmed, z));
        assert_eq!(a.loops.len(), b.loops.len(), "z = {z}");
        assert!(b.open_pieces.is_empty(), "z = {z}: open pieces");
        let rel = (a.total_length() - b.total_length()).abs() / a.total_length();
        assert!(
            rel < 1e-6,
            "z = {z}: length {} against {}",
            b.total_length(),
            a.total_length()
        );
        let rel = (a.net_area() - b.net_area()).abs() / a.net_area().abs();
        assert!(
            rel < 1e-5,
            "z = {z}: area {} against {}",
            b.net_area(),
            a.net_area()
        );
    }
}

/// A vertical disc: the plane y = 0 over -30 <= x, z <= 30, trimmed by a
/// circle of radius 25 about the origin given in its parameters. A plane
/// just under the circle's top cuts a chord of 2 sqrt(2 R d - d^2) that no
/// sample of the trimming circle straddles (they all lie below the plane:
/// the top falls between two of them), so its two crossings must be
/// found at the circle's own highest point: the chord is a piece of the
/// section, never lost (the top layer of OpenCASCADE's lying cylinder
/// `OCC8842_cylinder_Ideas` had its in-plane difference unbounded for want
/// of it).
#[test]
fn a_chord_just_under_a_trimming_circles_top_is_found() {
    let s = NurbsSurface::planar_patch(
        DVec3::new(-30.0, 0.0, -30.0),
        DVec3::X * 60.0,
        DVec3::Z * 60.0,
    );
    let r = 25.0;
    let circle = NurbsCurve::arc(
        DVec3::new(0.5, 0.5, 0.0),
        DVec3::X,
        DVec3::Y,
        r / 60.0,
        // (Begun off the axes, so no sample of it falls on its top.)
        0.05,
        0.05 + std::f64::consts::TAU,
    )
    .unwrap();
    let outer = TrimLoop::new(&s, vec![circle], Vec::new());
    let m = Model {
        faces: vec![Face {
            surface: s,
            outer: Some(outer),
            holes: Vec::new(),
            reversed: false,
            origin: FaceOrigin::default(),
        }],
        info: Default::default(),
    };
    for depth in [1e-3, 1e-5] {
        let sec = section_at(&m, r - depth);
        let want = 2.0 * (2.0 * r * depth - depth * depth).sqrt();
        let got = sec.total_length() + sec.open_length();
        assert!(
            (got - want).abs() <= 1e-6 * want.max(1.0),
            "depth {depth}: {got} against the chord {want} ({} loops, {} open)",
            sec.loops.len(),
            sec.open_pieces.len()
        );
    }
}

/// The distance from a point to a face's trimming curves (which a foot
/// off the trimmed region is measured by) is the nearest of all the
/// curves, however many are passed over as too far: on the notched face
/// (eight straight edges, mapped onto the sloping plane as straight
/// segments) it equals the distance to the nearest segment in closed form,
/// from points all around the face, above and below it.
#[test]
fn the_distance_to_the_trimming_curves_is_to_the_nearest_of_them() {
    let corners = [
        (0.0, 0.0),
        (1.0, 0.0),
        (1.0, 1.0),
        (0.503, 1.0),
        (0.503, 0.3),
        (0.5, 0.3),
        (0.5, 1.0),
        (0.0, 1.0),
    ];
    let m = sloping_face(&corners);
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let on_plane = |(u, v): (f64, f64)| DVec3::new(SIDE * u, SIDE * v, SIDE * v);
    let nearest = |x: DVec3| {
        (0..corners.len())
            .map(|i| {
                let (a, b) = (
                    on_plane(corners[i]),
                    on_plane(corners[(i + 1) % corners.len()]),
                );
                let t = ((x - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                (a.lerp(b, t) - x).length()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let mut compared = 0;
    for i in 0..=28 {
        for j in 0..=28 {
            for dz in [-15.0, -0.7, 0.0, 2.5, 20.0] {
                let (x, y) = (
                    -20.0 + 5.0 * i as f64 + 0.013 * j as f64,
                    -20.0 + 5.0 * j as f64,
                );
                let p = DVec3::new(x, y, y + dz);
                let want = nearest(p);
                // (Within a hair of a segment the golden sections' last
                // bracket, 1e-5 mm, decides: a kink in the distance.)
                if want < 0.5 {
                    continue;
                }
                let got = s.trim_distance(0, p);
                assert!(
                    (got - want).abs() <= 1e-9 * SIDE,
                    "{p}: {got} against {want}"
                );
                compared += 1;
            }
        }
    }
    assert!(compared > 3000, "{compared} points compared");
}
