//! A plane through a cone's apex: the section runs through the pole of the
//! surface, where the normal (and so the section's tangent) is undefined.
//! Its length and the area it closes are measured on the exact points,
//! not on arcs fitted to a tangent there.

use std::f64::consts::PI;

use trusurf_geometry::glam::DVec3;
use trusurf_geometry::{Face, FaceOrigin, Model, NurbsCurve, NurbsSurface};
use trusurf_slicer::{SectionOptions, Sectioner};

/// Radius of the cone's base and its height (mm).
const R: f64 = 35.0;
const H: f64 = 100.0;

#[test]
fn a_plane_through_a_cone_apex_gives_the_exact_generatrices() {
    // The generatrix from the base (R, 0, 0) to the apex (0, H, 0),
    // revolved about the y axis: the plane z = 0 holds the axis.
    let line = NurbsCurve::line(DVec3::new(R, 0.0, 0.0), DVec3::new(0.0, H, 0.0));
    let cone = NurbsSurface::revolve(&line, DVec3::ZERO, DVec3::Y, 0.0, 2.0 * PI).unwrap();
    let m = Model {
        faces: vec![Face::untrimmed(cone, FaceOrigin::default())],
        info: Default::default(),
    };
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let sec = s.section(0.0);
    let side = (R * R + H * H).sqrt();
    let got = sec.total_length() + sec.open_length();
    assert!(
        (got - 2.0 * side).abs() < 1e-9,
        "{got} against {}",
        2.0 * side
    );
    // Every point on one of the two generatrices.
    for p in sec
        .open_pieces
        .iter()
        .flat_map(|p| &p.points)
        .chain(sec.loops.iter().flat_map(|l| &l.points))
    {
        let off = (p.xyz.x.abs() / R + p.xyz.y / H - 1.0).abs();
        assert!(off < 1e-9, "{:?}", p.xyz);
    }
}
