//! Entity types the fixtures do not cover, on small files built here with
//! known answers: 120 with chained 124s in inches, 118, 122, 143/141,
//! 144 with a hole, 186 B-rep over a 192 cylinder, 402 and 408/308, 106
//! and 112 curves.

use std::f64::consts::TAU;

use trusurf_geometry::glam::DVec3;
use trusurf_geometry::Model;
use trusurf_iges::writer::{real, write_raw, RawEntity, RawGlobal};

/// Builds a file entity by entity; `add` returns the new entity's DE.
#[derive(Default)]
struct File {
    ents: Vec<RawEntity>,
}

impl File {
    fn add(
        &mut self,
        t: u32,
        form: i64,
        params: &[String],
        transform: usize,
        subordinate: u8,
    ) -> usize {
        self.ents.push(RawEntity {
            entity_type: t,
            form,
            transform,
            subordinate,
            params: params.to_vec(),
        });
        2 * self.ents.len() - 1
    }
    fn read(&self, units_flag: i64, units_name: &str) -> Model {
        let text = write_raw(
            &self.ents,
            &RawGlobal {
                file_name: "t.igs",
                start: "entity test",
                units_flag,
                units_name,
                resolution: 1e-9,
                max_coord: 100.0,
            },
        );
        trusurf_iges::read_bytes(text.as_bytes(), "t.igs").unwrap_or_else(|e| panic!("{e}"))
    }
}

fn p(xs: &[f64]) -> Vec<String> {
    xs.iter().map(|&x| real(x)).collect()
}

fn ptrs(xs: &[usize]) -> Vec<String> {
    xs.iter().map(|x| x.to_string()).collect()
}

fn cat(parts: &[Vec<String>]) -> Vec<String> {
    parts.concat()
}

fn assert_bbox(m: &Model, lo: [f64; 3], hi: [f64; 3], tol: f64) {
    let bb = m.bbox();
    assert!(
        (bb.min - DVec3::from(lo)).abs().max_element() < tol,
        "min {:?} vs {lo:?}",
        bb.min
    );
    assert!(
        (bb.max - DVec3::from(hi)).abs().max_element() < tol,
        "max {:?} vs {hi:?}",
        bb.max
    );
}

fn circle(f: &mut File, z: f64, r: f64, sub: u8) -> usize {
    f.add(100, 0, &p(&[z, 0.0, 0.0, r, 0.0, r, 0.0]), 0, sub)
}

/// A bilinear 128 square `[0, s]^2` at z = 0.
fn square(f: &mut File, s: f64, sub: u8) -> usize {
    let mut v = ptrs(&[1, 1, 1, 1, 0, 0, 1, 0, 0]);
    v.extend(p(&[0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0]));
    v.extend(p(&[1.0; 4]));
    v.extend(p(&[0.0, 0.0, 0.0, s, 0.0, 0.0, 0.0, s, 0.0, s, s, 0.0]));
    v.extend(p(&[0.0, 1.0, 0.0, 1.0]));
    f.add(128, 0, &v, 0, sub)
}

#[test]
fn revolved_surface_in_inches_with_chained_transforms() {
    let mut f = File::default();
    let b = f.add(
        124,
        0,
        &p(&[0., -1., 0., 0., 1., 0., 0., 0., 0., 0., 1., 0.]),
        0,
        1,
    );
    let a = f.add(
        124,
        0,
        &p(&[1., 0., 0., 1., 0., 1., 0., 2., 0., 0., 1., 3.]),
        b,
        1,
    );
    let axis = f.add(110, 0, &p(&[0., 0., 0., 0., 0., 1.]), 0, 1);
    let gen = f.add(110, 0, &p(&[1., 0., 0., 1., 0., 2.]), 0, 1);
    f.add(120, 0, &cat(&[ptrs(&[axis, gen]), p(&[0.0, TAU])]), a, 0);
    let m = f.read(1, "INCH");
    assert_eq!(m.info.scale_to_mm, 25.4);
    // Radius 1 about z, z 0..2; moved by (1, 2, 3); turned 90 degrees about z.
    assert_bbox(&m, [-76.2, 0.0, 76.2], [-25.4, 50.8, 127.0], 1e-9);
    let face = &m.faces[0];
    let d = face.surface.derivs(0.5, 1.0);
    let centre = DVec3::new(-50.8, 25.4, d.point.z);
    assert!(((d.point - centre).length() - 25.4).abs() < 1e-9);
    // IGES 120 is parameterised (t, theta): its natural normal s_t x s_theta
    // points into this cylinder, and the reader keeps it.
    let n = d.natural_normal().unwrap();
    assert!((n + (d.point - centre) / 25.4).length() < 1e-12, "{n}");
}

#[test]
fn tabulated_cylinder_and_ruled_cone() {
    let mut f = File::default();
    let c = circle(&mut f, 0.0, 5.0, 1);
    f.add(122, 0, &cat(&[ptrs(&[c]), p(&[5.0, 0.0, 10.0])]), 0, 0);
    let m = f.read(2, "MM");
    assert_bbox(&m, [-5.0, -5.0, 0.0], [5.0, 5.0, 10.0], 1e-9);
    let s = &m.faces[0].surface;
    for (u, v) in [(0.3, 0.2), (2.0, 0.9), (5.0, 0.5)] {
        let q = s.point(u, v);
        assert!((q.x.hypot(q.y) - 5.0).abs() < 1e-12);
    }
    let mut f = File::default();
    let c0 = circle(&mut f, 0.0, 10.0, 1);
    let c1 = circle(&mut f, 10.0, 5.0, 1);
    f.add(118, 1, &ptrs(&[c0, c1, 0, 0]), 0, 0);
    let m = f.read(2, "MM");
    assert_bbox(&m, [-10.0, -10.0, 0.0], [10.0, 10.0, 10.0], 1e-9);
    let s = &m.faces[0].surface;
    for (u, v) in [(0.1, 0.25), (0.6, 0.5), (0.9, 0.75)] {
        let q = s.point(u, v);
        assert!((q.x.hypot(q.y) - (10.0 - q.z / 2.0)).abs() < 1e-12, "{q}");
    }
}

#[test]
fn bounded_surface_and_trimmed_surface_with_a_hole() {
    let mut f = File::default();
    let sq = square(&mut f, 10.0, 1);
    let c = f.add(100, 0, &p(&[0.0, 5.0, 5.0, 8.0, 5.0, 8.0, 5.0]), 0, 1);
    let b = f.add(141, 0, &ptrs(&[0, 0, sq, 1, c, 1, 0]), 0, 1);
    f.add(143, 0, &ptrs(&[0, sq, 1, b]), 0, 0);
    let m = f.read(2, "MM");
    assert_eq!(
        m.faces.len(),
        1,
        "the base surface is not a face of its own"
    );
    assert_bbox(&m, [2.0, 2.0, 0.0], [8.0, 8.0, 0.0], 1e-9);

    let mut f = File::default();
    let sq = square(&mut f, 10.0, 1);
    let c = f.add(100, 0, &p(&[0.0, 5.0, 5.0, 8.0, 5.0, 8.0, 5.0]), 0, 1);
    let hole = f.add(142, 0, &ptrs(&[0, sq, 0, c, 2]), 0, 1);
    f.add(144, 0, &ptrs(&[sq, 0, 1, 0, hole]), 0, 0);
    let m = f.read(2, "MM");
    let face = &m.faces[0];
    assert_eq!(face.holes.len(), 1);
    assert!(
        !face.contains_uv(0.5, 0.5),
        "the hole's centre is not on the face"
    );
    assert!(face.contains_uv(0.05, 0.05) && face.contains_uv(0.5, 0.95));
    assert_bbox(&m, [0.0, 0.0, 0.0], [10.0, 10.0, 0.0], 1e-9);
}

#[test]
fn brep_solid_over_an_analytic_cylinder() {
    let mut f = File::default();
    let o = f.add(116, 0, &p(&[0.0, 0.0, 0.0]), 0, 1);
    let ax = f.add(123, 0, &p(&[0.0, 0.0, 1.0]), 0, 1);
    let cyl = f.add(192, 0, &cat(&[ptrs(&[o, ax]), p(&[20.0])]), 0, 1);
    let bottom = circle(&mut f, 0.0, 20.0, 1);
    let top = circle(&mut f, 30.0, 20.0, 1);
    let seam = f.add(110, 0, &p(&[20.0, 0.0, 0.0, 20.0, 0.0, 30.0]), 0, 1);
    let verts = f.add(
        502,
        1,
        &cat(&[ptrs(&[2]), p(&[20.0, 0.0, 0.0, 20.0, 0.0, 30.0])]),
        0,
        1,
    );
    let edges = f.add(
        504,
        1,
        &ptrs(&[
            3, bottom, verts, 1, verts, 1, top, verts, 2, verts, 2, seam, verts, 1, verts, 2,
        ]),
        0,
        1,
    );
    let lp = f.add(
        508,
        1,
        &ptrs(&[
            4, 0, edges, 1, 1, 0, 0, edges, 3, 1, 0, 0, edges, 2, 0, 0, 0, edges, 3, 0, 0,
        ]),
        0,
        1,
    );
    let face = f.add(510, 1, &ptrs(&[cyl, 1, 1, lp]), 0, 1);
    let shell = f.add(514, 1, &ptrs(&[1, face, 1]), 0, 1);
    f.add(186, 0, &ptrs(&[shell, 1, 0]), 0, 0);
    let m = f.read(2, "MM");
    assert_eq!(m.faces.len(), 1);
    assert_bbox(&m, [-20.0, -20.0, 0.0], [20.0, 20.0, 30.0], 1e-9);
    let face = &m.faces[0];
    let [(u0, u1), (v0, v1)] = face.surface.domain();
    assert!((u1 - u0 - TAU).abs() < 1e-12, "full turn");
    assert!(face.contains_uv(0.5 * (u0 + u1), 0.5 * (v0 + v1)));
    let d = face.surface.derivs(1.0, 0.5 * (v0 + v1));
    let radial = DVec3::new(d.point.x, d.point.y, 0.0) / 20.0;
    assert!(
        (d.natural_normal().unwrap() - radial).length() < 1e-12,
        "192 normal points away from the axis"
    );
}

#[test]
fn groups_and_subfigure_instances() {
    let mut f = File::default();
    let sq = square(&mut f, 10.0, 1);
    let name = "4Hpart".to_string();
    let def = f.add(
        308,
        0,
        &[ptrs(&[0]), vec![name], ptrs(&[1, sq])].concat(),
        0,
        0,
    );
    let inst = f.add(
        408,
        0,
        &cat(&[ptrs(&[def]), p(&[100.0, 0.0, 0.0, 2.0])]),
        0,
        2,
    );
    f.add(402, 7, &ptrs(&[1, inst]), 0, 0);
    let m = f.read(2, "MM");
    assert_eq!(m.faces.len(), 1);
    assert_bbox(&m, [100.0, 0.0, 0.0], [120.0, 20.0, 0.0], 1e-9);
    assert!(m.info.warnings.is_empty(), "{:?}", m.info.warnings);
}

#[test]
fn copious_data_boundary_and_parametric_spline_generatrix() {
    let mut f = File::default();
    let plane = f.add(
        108,
        0,
        &p(&[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        0,
        1,
    );
    let poly = f.add(
        106,
        12,
        &cat(&[
            ptrs(&[2, 5]),
            p(&[0., 0., 0., 4., 0., 0., 4., 3., 0., 0., 3., 0., 0., 0., 0.]),
        ]),
        0,
        1,
    );
    let cos = f.add(142, 0, &ptrs(&[0, plane, 0, poly, 2]), 0, 1);
    f.add(144, 0, &ptrs(&[plane, 1, 0, cos]), 0, 0);
    let m = f.read(2, "MM");
    assert_bbox(&m, [0.0, 0.0, 0.0], [4.0, 3.0, 0.0], 1e-9);
    let n = m.faces[0]
        .surface
        .derivs(0.5, 0.5)
        .natural_normal()
        .unwrap();
    assert!((n - DVec3::Z).length() < 1e-12, "the plane's own normal");

    let mut f = File::default();
    let axis = f.add(110, 0, &p(&[0., 0., 0., 0., 0., 1.]), 0, 1);
    let mut spline = ptrs(&[3, 1, 3, 1]);
    spline.extend(p(&[0.0, 1.0]));
    spline.extend(p(&[
        10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0,
    ]));
    spline.extend(p(&[0.0; 12]));
    let gen = f.add(112, 0, &spline, 0, 1);
    f.add(120, 0, &cat(&[ptrs(&[axis, gen]), p(&[0.0, TAU])]), 0, 0);
    let m = f.read(2, "MM");
    assert_bbox(&m, [-10.0, -10.0, 0.0], [10.0, 10.0, 5.0], 1e-9);
}

#[test]
fn unsupported_entities_skip_their_face_with_a_warning() {
    let mut f = File::default();
    let sq = square(&mut f, 10.0, 1);
    // An offset curve (130) as a hole: valid IGES, not read yet.
    let base = f.add(110, 0, &p(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]), 0, 1);
    let offset = f.add(
        130,
        0,
        &cat(&[
            ptrs(&[base, 1, 0, 0, 0]),
            p(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
        ]),
        0,
        1,
    );
    let hole = f.add(142, 0, &ptrs(&[0, sq, 0, offset, 2]), 0, 1);
    f.add(144, 0, &ptrs(&[sq, 0, 1, 0, hole]), 0, 0);
    square(&mut f, 5.0, 0);
    let m = f.read(2, "MM");
    assert_eq!(
        m.faces.len(),
        1,
        "the second square is read, the first face is skipped"
    );
    assert!(
        m.info.warnings.iter().any(|w| w.contains("offset curve")),
        "{:?}",
        m.info.warnings
    );
}

#[test]
fn units_by_name_and_other_flags() {
    for (flag, name, mm) in [
        (3, "IN", 25.4),
        (3, "CM", 10.0),
        (10, "CM", 10.0),
        (6, "M", 1000.0),
        (9, "UM", 0.001),
    ] {
        let mut f = File::default();
        square(&mut f, 1.0, 0);
        let m = f.read(flag, name);
        assert_eq!(m.info.scale_to_mm, mm, "{flag} {name}");
        assert!((m.bbox().max.x - mm).abs() < 1e-12 * mm.max(1.0));
    }
}

#[test]
fn conic_arcs_are_exact() {
    // (A, B, C, D, E, F, start, end): an ellipse quarter, a rotated
    // ellipse arc, a parabola and a hyperbola arc; each extruded by a 122.
    let s2 = 2f64.sqrt();
    let cases: [([f64; 6], [f64; 2], [f64; 2]); 4] = [
        ([0.25, 0.0, 1.0, 0.0, 0.0, -1.0], [2.0, 0.0], [0.0, 1.0]),
        (
            [2.0, 1.0, 2.0, 0.0, 0.0, -3.0],
            [1.5f64.sqrt(), 0.0],
            [-(1.5f64.sqrt()), 0.0],
        ),
        ([1.0, 0.0, 0.0, 0.0, -1.0, 0.0], [-1.0, 1.0], [2.0, 4.0]),
        (
            [1.0, 0.0, -1.0, 0.0, 0.0, -1.0],
            [s2, -1.0],
            [5f64.sqrt(), 2.0],
        ),
    ];
    for (k, (q, a, b)) in cases.iter().enumerate() {
        let mut f = File::default();
        let params = cat(&[p(q), p(&[3.0]), p(a), p(b)]);
        let conic = f.add(104, 1 + k as i64 % 3, &params, 0, 1);
        f.add(
            122,
            0,
            &cat(&[ptrs(&[conic]), p(&[a[0], a[1], 13.0])]),
            0,
            0,
        );
        let m = f.read(2, "MM");
        let s = &m.faces[0].surface;
        let [(u0, u1), (v0, _)] = s.domain();
        let implicit = |x: f64, y: f64| {
            q[0] * x * x + q[1] * x * y + q[2] * y * y + q[3] * x + q[4] * y + q[5]
        };
        for i in 0..=40 {
            let pt = s.point(u0 + (u1 - u0) * i as f64 / 40.0, v0);
            assert!(
                implicit(pt.x, pt.y).abs() < 1e-12,
                "case {k}: {pt} is off the conic"
            );
            assert!((pt.z - 3.0).abs() < 1e-12);
        }
        let (start, end) = (s.point(u0, v0), s.point(u1, v0));
        assert!(
            (start.truncate() - DVec3::new(a[0], a[1], 0.0).truncate()).length() < 1e-12,
            "case {k} start {start}"
        );
        assert!(
            (end.truncate() - DVec3::new(b[0], b[1], 0.0).truncate()).length() < 1e-12,
            "case {k} end {end}"
        );
    }
}
