//! Property tests of the evaluator over degrees 1 to 5, random knot
//! multiplicities and weights: derivatives against finite differences,
//! partition of unity, Euler's formula, and closed-form curvatures of the
//! sphere and cylinder under random rigid motions.

use proptest::prelude::*;
use std::f64::consts::{PI, TAU};
use trusurf_geometry::basis::{basis_derivs, MAX_ORDER};
use trusurf_geometry::glam::{DAffine3, DQuat, DVec3};
use trusurf_geometry::{steepest_ascent, NurbsCurve, NurbsSurface, SurfaceSpec};

/// A clamped knot vector for `n` control points of degree `p`, interior
/// knots with multiplicities from 1 to `p` drawn from `mults`.
fn knots(p: usize, n: usize, gaps: &[f64], mults: &[usize]) -> Vec<f64> {
    let mut k = vec![0.0; p + 1];
    let interior = n - p - 1;
    let mut t = 0.0;
    let mut i = 0;
    let mut g = 0;
    while i < interior {
        t += 0.2 + gaps[g % gaps.len()];
        let m = (mults[g % mults.len()] % p + 1).min(interior - i);
        for _ in 0..m {
            k.push(t);
        }
        i += m;
        g += 1;
    }
    let end = t + 0.2 + gaps[0];
    k.extend(std::iter::repeat_n(end, p + 1));
    k
}

#[derive(Debug, Clone)]
struct Case {
    surface: NurbsSurface,
    /// Parameters strictly inside knot spans.
    uv: Vec<(f64, f64)>,
}

fn surface_case() -> impl Strategy<Value = Case> {
    (1usize..=5, 1usize..=5, 0usize..5, 0usize..5)
        .prop_flat_map(|(p, q, eu, ev)| {
            let (nu, nv) = (p + 1 + eu, q + 1 + ev);
            (
                Just((p, q, nu, nv)),
                prop::collection::vec(0.0f64..1.0, 6),
                prop::collection::vec(0usize..5, 6),
                prop::collection::vec(-50.0f64..50.0, 3 * nu * nv),
                prop::collection::vec(0.3f64..3.0, nu * nv),
                prop::collection::vec((0.0f64..1.0, 0.15f64..0.85, 0.0f64..1.0, 0.15f64..0.85), 4),
            )
        })
        .prop_map(|((p, q, nu, nv), gaps, mults, xyz, w, picks)| {
            let ku = knots(p, nu, &gaps, &mults);
            let kv = knots(q, nv, &gaps[1..], &mults[1..]);
            let points = xyz
                .chunks_exact(3)
                .map(|c| DVec3::new(c[0], c[1], c[2]))
                .collect();
            let spans = |k: &[f64]| -> Vec<(f64, f64)> {
                k.windows(2)
                    .filter(|w| w[1] > w[0])
                    .map(|w| (w[0], w[1]))
                    .collect()
            };
            let (su, sv) = (spans(&ku), spans(&kv));
            let uv = picks
                .iter()
                .map(|&(a, fa, b, fb)| {
                    let s = su[((a * su.len() as f64) as usize).min(su.len() - 1)];
                    let t = sv[((b * sv.len() as f64) as usize).min(sv.len() - 1)];
                    (s.0 + fa * (s.1 - s.0), t.0 + fb * (t.1 - t.0))
                })
                .collect();
            let surface = NurbsSurface::new(SurfaceSpec {
                degree: (p, q),
                count: (nu, nv),
                knots: (ku, kv),
                points,
                weights: w,
                domain: None,
                periodic: [false, false],
            })
            .expect("valid random surface");
            Case { surface, uv }
        })
}

fn close(a: DVec3, b: DVec3, scale: f64, tol: f64) -> bool {
    (a - b).length() <= tol * scale.max(1.0)
}

/// 96 cases, or `PROPTEST_CASES`.
fn cases() -> u32 {
    trusurf_testkit::env_count("PROPTEST_CASES", 96) as u32
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn derivatives_match_finite_differences(case in surface_case()) {
        let s = &case.surface;
        let h = 1e-6;
        for &(u, v) in &case.uv {
            let d = s.derivs(u, v);
            let du = s.derivs(u + h, v);
            let dd = s.derivs(u - h, v);
            let eu = s.derivs(u, v + h);
            let ed = s.derivs(u, v - h);
            let scale = d.su.length() + d.sv.length() + d.suu.length() + d.svv.length();
            prop_assert!(close(d.su, (du.point - dd.point) / (2.0 * h), scale, 1e-6), "s_u {} vs {}", d.su, (du.point - dd.point) / (2.0 * h));
            prop_assert!(close(d.sv, (eu.point - ed.point) / (2.0 * h), scale, 1e-6));
            prop_assert!(close(d.suu, (du.su - dd.su) / (2.0 * h), scale, 1e-5));
            prop_assert!(close(d.svv, (eu.sv - ed.sv) / (2.0 * h), scale, 1e-5));
            prop_assert!(close(d.suv, (eu.su - ed.su) / (2.0 * h), scale, 1e-5));
            prop_assert!(close(d.suv, (du.sv - dd.sv) / (2.0 * h), scale, 1e-5));
        }
    }

    #[test]
    fn first_order_evaluation_agrees(case in surface_case()) {
        for &(u, v) in &case.uv {
            let (a, b) = (case.surface.derivs(u, v), case.surface.derivs1(u, v));
            prop_assert_eq!(a.point, b.point);
            prop_assert_eq!(a.su, b.su);
            prop_assert_eq!(a.sv, b.sv);
            prop_assert_eq!(b.suu, DVec3::ZERO);
            prop_assert_eq!(case.surface.point(u, v), a.point);
        }
    }

    #[test]
    fn basis_is_a_partition_of_unity(case in surface_case()) {
        let (ku, _) = case.surface.knots();
        let (p, _) = case.surface.degree();
        let (nu, _) = case.surface.control_count();
        for &(u, _) in &case.uv {
            let b = basis_derivs::<MAX_ORDER>(ku, p, nu, u);
            let s0: f64 = b.values[0][..=p].iter().sum();
            let s1: f64 = b.values[1][..=p].iter().sum();
            prop_assert!((s0 - 1.0).abs() < 1e-13);
            prop_assert!(s1.abs() < 1e-9 * (1.0 + b.values[1][..=p].iter().map(|x| x.abs()).sum::<f64>()));
            prop_assert!(b.values[0][..=p].iter().all(|&x| x >= -1e-15));
        }
    }

    #[test]
    fn eulers_formula_holds(case in surface_case(), theta in 0.0f64..PI) {
        let s = &case.surface;
        for &(u, v) in &case.uv {
            let d = s.derivs(u, v);
            let Some(n) = d.natural_normal() else { continue };
            let pc = d.principal(n);
            let e1 = pc.k1_dir;
            let e2 = n.cross(e1);
            let dir = theta.cos() * e1 + theta.sin() * e2;
            let k = d.normal_curvature(n, dir);
            let euler = pc.k1 * theta.cos().powi(2) + pc.k2 * theta.sin().powi(2);
            let scale = pc.k1.abs().max(pc.k2.abs()).max(1e-6);
            prop_assert!((k - euler).abs() <= 1e-7 * scale, "kappa {k} euler {euler}");
            prop_assert!(pc.k1 >= pc.k2);
        }
    }

    #[test]
    fn moved_sphere_and_cylinder_have_closed_form_curvatures(
        r in 1.0f64..500.0,
        axis in (-1.0f64..1.0, -1.0f64..1.0, 0.1f64..1.0),
        angle in 0.0f64..TAU,
        shift in (-100.0f64..100.0, -100.0f64..100.0, -100.0f64..100.0),
        uv in prop::collection::vec((0.01f64..0.99, 0.05f64..0.95), 6),
    ) {
        let m = DAffine3::from_rotation_translation(
            DQuat::from_axis_angle(DVec3::new(axis.0, axis.1, axis.2).normalize(), angle),
            DVec3::new(shift.0, shift.1, shift.2),
        );
        let arc = NurbsCurve::arc(DVec3::ZERO, DVec3::X, DVec3::Z, r, -PI / 2.0, PI / 2.0).unwrap();
        let sphere = NurbsSurface::revolve(&arc, DVec3::ZERO, DVec3::Z, 0.0, TAU).unwrap().transformed(&m);
        let line = NurbsCurve::line(DVec3::new(r, 0.0, 0.0), DVec3::new(r, 0.0, 3.0 * r));
        let cyl = NurbsSurface::revolve(&line, DVec3::ZERO, DVec3::Z, 0.0, TAU).unwrap().transformed(&m);
        for &(a, b) in &uv {
            let (u, v) = (a * TAU, -PI / 2.0 + b * PI);
            let d = sphere.derivs(u, v);
            let n = d.natural_normal().unwrap();
            let centre = m.transform_point3(DVec3::ZERO);
            prop_assert!(((d.point - centre).length() - r).abs() < 1e-9 * r);
            let pc = d.principal(n);
            prop_assert!((pc.k1 - 1.0 / r).abs() < 1e-9 / r && (pc.k2 - 1.0 / r).abs() < 1e-9 / r);
            if let Some(c) = steepest_ascent(n) {
                prop_assert!((d.normal_curvature(n, c) - 1.0 / r).abs() < 1e-9 / r);
            }
            let d = cyl.derivs(u, b);
            let n = d.natural_normal().unwrap();
            let pc = d.principal(n);
            prop_assert!((pc.k1 - 1.0 / r).abs() < 1e-9 / r, "k1 {} vs {}", pc.k1, 1.0 / r);
            prop_assert!(pc.k2.abs() < 1e-9 / r, "k2 {}", pc.k2);
        }
    }
}
