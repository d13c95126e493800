//! Offset surfaces (IGES 140) against closed forms: a sphere of radius R
//! offset by d is the sphere of radius R + d (along the natural normal),
//! a cylinder's offset the cylinder of radius r + d; first derivatives
//! against finite differences; curvature 1 / (R + d).

use std::f64::consts::PI;

use trusurf_geometry::glam::DVec3;
use trusurf_geometry::{NurbsCurve, NurbsSurface};

const R: f64 = 50.0;

/// A sphere of radius R about the origin: a half circle in the xz plane
/// revolved about z (rational, degree 2 both ways).
fn sphere() -> NurbsSurface {
    let meridian =
        NurbsCurve::arc(DVec3::ZERO, DVec3::X, DVec3::Z, R, -0.5 * PI, 0.5 * PI).unwrap();
    NurbsSurface::revolve(&meridian, DVec3::ZERO, DVec3::Z, 0.0, 2.0 * PI).unwrap()
}

/// Interior parameters (away from the poles).
fn params(s: &NurbsSurface) -> Vec<(f64, f64)> {
    let [(u0, u1), (v0, v1)] = s.domain();
    let mut out = Vec::new();
    for i in 1..8 {
        for j in 1..8 {
            out.push((
                u0 + (u1 - u0) * i as f64 / 8.0,
                v0 + (v1 - v0) * j as f64 / 8.0,
            ));
        }
    }
    out
}

#[test]
fn an_offset_sphere_is_a_sphere() {
    let base = sphere();
    for d in [5.0, -20.0, 0.5] {
        let s = base.offset_by(d);
        assert_eq!(s.offset_distance(), d);
        for (u, v) in params(&s) {
            let b = base.derivs(u, v);
            // The side the natural normal points to.
            let side = b.su.cross(b.sv).dot(b.point).signum();
            let o = s.derivs(u, v);
            assert!(
                (o.point.length() - (R + side * d)).abs() < 1e-9,
                "{}",
                o.point.length()
            );
            // The same normal as the base.
            let (nb, no) = (b.natural_normal().unwrap(), o.natural_normal().unwrap());
            assert!((nb - no).length() < 1e-9);
            // First derivatives against central differences.
            let h = 1e-6;
            let fu = (s.point(u + h, v) - s.point(u - h, v)) / (2.0 * h);
            let fv = (s.point(u, v + h) - s.point(u, v - h)) / (2.0 * h);
            assert!(
                (fu - o.su).length() <= 1e-5 * (1.0 + o.su.length()),
                "{fu} {}",
                o.su
            );
            assert!((fv - o.sv).length() <= 1e-5 * (1.0 + o.sv.length()));
            // Curvature of a sphere of radius R + d in every direction,
            // convex with the outward (radial) normal.
            let outward = o.point.normalize();
            for dir in [o.su, o.sv, o.su + o.sv, o.su - 2.0 * o.sv] {
                let k = o.normal_curvature(outward, dir.normalize());
                let want = 1.0 / (R + side * d);
                assert!((k - want).abs() <= 1e-7 * want.abs(), "{k} vs {want}");
            }
        }
    }
}

#[test]
fn an_offset_cylinder_is_a_cylinder() {
    let r = 40.0;
    let line = NurbsCurve::line(DVec3::new(r, 0.0, 0.0), DVec3::new(r, 0.0, 100.0));
    let base = NurbsSurface::revolve(&line, DVec3::ZERO, DVec3::Z, 0.0, 2.0 * PI).unwrap();
    let d = 3.0;
    let s = base.offset_by(d);
    for (u, v) in params(&s) {
        let b = base.derivs(u, v);
        let side =
            b.su.cross(b.sv)
                .dot(b.point.truncate().extend(0.0))
                .signum();
        let o = s.derivs(u, v);
        let radial = o.point.truncate().length();
        assert!((radial - (r + side * d)).abs() < 1e-9);
        let outward = o.point.truncate().extend(0.0).normalize();
        // Around: 1 / (r + d); along the axis: 0.
        let around = o.normal_curvature(outward, DVec3::Z.cross(outward));
        let along = o.normal_curvature(outward, DVec3::Z);
        assert!((around - 1.0 / (r + side * d)).abs() < 1e-9, "{around}");
        assert!(along.abs() < 1e-9, "{along}");
    }
}

#[test]
fn offsets_follow_maps_and_reparameterisations() {
    let s = sphere().offset_by(5.0);
    let (u, v) = (1.0, 0.3);
    let p = s.point(u, v);
    // A uniform scale by 2 doubles the offset as well.
    let m = trusurf_geometry::glam::DAffine3::from_scale(DVec3::splat(2.0));
    assert!((s.transformed(&m).point(u, v) - 2.0 * p).length() < 1e-9);
    // A mirror keeps the offset surface where it was mirrored to.
    let mirror = trusurf_geometry::glam::DAffine3::from_scale(DVec3::new(-1.0, 1.0, 1.0));
    let q = s.transformed(&mirror).point(u, v);
    assert!((q - DVec3::new(-p.x, p.y, p.z)).length() < 1e-9);
    // Reversing u or swapping u and v turns the natural normal round, and
    // the offset with it: the same offset surface.
    let [(u0, u1), _] = s.domain();
    assert!((s.reversed_u().point(u0 + u1 - u, v) - p).length() < 1e-9);
    assert!((s.swapped_uv().point(v, u) - p).length() < 1e-9);
}
