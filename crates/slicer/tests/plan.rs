//! The adaptive plan: closed-form checks on spheres, cones and cylinders,
//! coverage and joins on the case-study part, inflections on the wavy
//! vase, and bad input.

use std::f64::consts::{FRAC_PI_2, TAU};

use trusurf_geometry::glam::DVec3;
use trusurf_geometry::{sample, Face, FaceOrigin, Model, NurbsCurve, NurbsSurface};
use trusurf_slicer::contour::{analyse_loop, DEFAULT_CREASE_ANGLE};
use trusurf_slicer::measures::cusp_height;
use trusurf_slicer::{
    Edges, Inflection, LimitedBy, Measure, Plan, PlanError, PlanSettings, Planner, SectionOptions,
    Sectioner, ThicknessDb,
};
use trusurf_testkit::fixtures_or_skip;

/// A model of surfaces of revolution about +z from meridian curves.
fn revolved(profiles: &[NurbsCurve]) -> Model {
    let faces = profiles
        .iter()
        .map(|p| {
            Face::untrimmed(
                NurbsSurface::revolve(p, DVec3::ZERO, DVec3::Z, 0.0, TAU).unwrap(),
                FaceOrigin::default(),
            )
        })
        .collect();
    Model {
        faces,
        info: Default::default(),
    }
}

fn sphere(r: f64) -> Model {
    let arc = NurbsCurve::arc(
        DVec3::new(0.0, 0.0, r),
        DVec3::X,
        DVec3::Z,
        r,
        -FRAC_PI_2,
        FRAC_PI_2,
    )
    .unwrap();
    revolved(&[arc])
}

fn plan(m: &Model, settings: PlanSettings) -> Plan {
    let s = Sectioner::new(m, SectionOptions::default());
    Planner::new(&s, settings)
        .unwrap()
        .plan(&mut |_| {})
        .unwrap()
}

fn check_cover(p: &Plan, bottom: f64, top: f64) {
    assert!(
        (p.layers[0].z_bottom - bottom).abs() < 1e-9,
        "starts at {}",
        p.layers[0].z_bottom
    );
    assert!((p.layers.last().unwrap().z_top - top).abs() < 1e-9);
    for w in p.layers.windows(2) {
        assert_eq!(
            w[0].z_top, w[1].z_bottom,
            "layers {} and {} leave a gap or overlap",
            w[0].index, w[1].index
        );
    }
    for l in &p.layers {
        assert!(l.z_top > l.z_bottom);
        assert!(
            l.loops >= 1 && l.points > 0,
            "layer {} was judged on no contour",
            l.index
        );
        assert!(l.open_gap.is_none(), "layer {}: open contour", l.index);
        assert!(
            (l.z_top - l.z_bottom - l.thickness).abs() < 1e-6,
            "layer {}: thickness {} vs {}",
            l.index,
            l.thickness,
            l.z_top - l.z_bottom
        );
    }
}

/// Every join is a layer boundary and no layer straddles one.
fn check_joins(p: &Plan, joins: &[f64], what: &str) {
    for &join in joins {
        assert!(
            p.boundaries.iter().any(|b| (b - join).abs() < 1e-9),
            "{what}: {join} is a boundary"
        );
        for l in &p.layers {
            assert!(
                !(l.z_bottom < join - 1e-9 && l.z_top > join + 1e-9),
                "{what}: layer {} straddles {join}",
                l.index
            );
        }
    }
}

#[test]
fn sphere_equator_cusp_is_closed_form() {
    let r = 50.0;
    let m = sphere(r);
    let s = Sectioner::new(&m, SectionOptions::default());
    let sec = s.section(r);
    assert_eq!(sec.loops.len(), 1);
    let pts = analyse_loop(&m, &sec.loops[0], DEFAULT_CREASE_ANGLE);
    assert!(pts.len() > 100);
    for t in [0.5, 2.0, 10.0, 40.0] {
        let want = ((t / 2.0f64).powi(2) + r * r).sqrt() - r;
        for p in &pts {
            assert!(
                (p.normal - DVec3::new(p.at.xyz.x, p.at.xyz.y, 0.0) / r).length() < 1e-9,
                "outward normal"
            );
            assert!((p.kappa.unwrap() - 1.0 / r).abs() < 1e-12, "convex +1/R");
            let c = cusp_height(t, p.alpha, p.kappa.unwrap());
            assert!((c - want).abs() < 1e-10, "t {t}: {c} vs {want}");
        }
    }
}

#[test]
fn cones_and_cylinders_predict_zero_and_take_the_thickest_sheet() {
    let cyl = revolved(&[NurbsCurve::line(
        DVec3::new(40.0, 0.0, 0.0),
        DVec3::new(40.0, 0.0, 100.0),
    )]);
    let cone = revolved(&[NurbsCurve::line(
        DVec3::new(60.0, 0.0, 0.0),
        DVec3::new(20.0, 0.0, 100.0),
    )]);
    for (name, m) in [("cylinder", cyl), ("cone", cone)] {
        for measure in [Measure::Cusp, Measure::Inplane] {
            let mut st = PlanSettings::new(0.01, ThicknessDb::default_db());
            st.measure = measure;
            let p = plan(&m, st);
            check_cover(&p, 0.0, 100.0);
            assert_eq!(p.layers.len(), 2, "{name}: 70 + 30 mm");
            assert_eq!(p.layers[0].thickness, 70.0);
            assert_eq!(p.layers[0].limited_by, LimitedBy::ThickestSheet, "{name}");
            for l in &p.layers {
                assert!(
                    l.predicted_error.unwrap() < 1e-9,
                    "{name}: {:?}",
                    l.predicted_error
                );
            }
        }
    }
}

#[test]
fn case_study_layers_cover_the_part_and_respect_the_joins() {
    let m = sample::case_study().unwrap();
    for tol in [0.1, 0.05, 0.01] {
        for inflection in [Inflection::None, Inflection::Halve, Inflection::Max3] {
            let mut st = PlanSettings::new(tol, ThicknessDb::default_db());
            st.inflection = inflection;
            let p = plan(&m, st);
            check_cover(&p, 0.0, 200.0);
            check_joins(&p, &[60.0, 150.0], "sample");
            for l in &p.layers {
                let allowed = if l.inflection && inflection == Inflection::Halve {
                    tol / 2.0
                } else {
                    tol
                };
                let ok = l.predicted_error.is_some_and(|e| e <= allowed);
                assert_eq!(ok, l.within_tolerance, "layer {}", l.index);
                assert!(
                    ok || matches!(l.limited_by, LimitedBy::ThinnestSheet | LimitedBy::Custom),
                    "layer {} over tolerance without a reason",
                    l.index
                );
            }
            // The cone (z 60-150) is built from the thickest sheets.
            let cone: Vec<_> = p
                .layers
                .iter()
                .filter(|l| l.z_bottom >= 60.0 && l.z_top <= 150.0)
                .collect();
            assert_eq!(
                cone.iter().map(|l| l.thickness).collect::<Vec<_>>(),
                vec![70.0, 20.0]
            );
            assert!(cone
                .iter()
                .all(|l| l.predicted_error.is_some_and(|e| e < 1e-9)));
        }
    }
}

#[test]
fn fewer_layers_than_square_edges_and_uniform_baseline() {
    let m = sample::case_study().unwrap();
    let sloped = plan(&m, PlanSettings::new(0.05, ThicknessDb::default_db()));
    let mut st = PlanSettings::new(0.05, ThicknessDb::default_db());
    st.edges = Edges::Square;
    let square = plan(&m, st);
    check_cover(&square, 0.0, 200.0);
    assert!(
        square.layers.len() > 5 * sloped.layers.len(),
        "{} vs {}",
        square.layers.len(),
        sloped.layers.len()
    );
    let mut st = PlanSettings::new(0.05, ThicknessDb::default_db());
    st.uniform = Some(3.0);
    let uni = plan(&m, st);
    check_cover(&uni, 0.0, 200.0);
    assert_eq!(uni.layers.len(), 67);
    assert!(uni.layers[..66]
        .iter()
        .all(|l| (l.thickness - 3.0).abs() < 1e-12 && l.limited_by == LimitedBy::Uniform));
    assert_eq!(uni.layers[66].limited_by, LimitedBy::Top);
}

#[test]
fn inflections_of_the_wavy_vase_are_found() {
    let Some(dir) = fixtures_or_skip("inflections_of_the_wavy_vase_are_found") else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("wavy_vase_b128.igs")).unwrap();
    let text = std::fs::read_to_string(dir.join("wavy_vase.ref.json")).unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    // The inflection heights, wherever the reference lists them.
    let mut zs: Vec<f64> = Vec::new();
    fn collect(v: &serde_json::Value, zs: &mut Vec<f64>) {
        match v {
            serde_json::Value::Object(o) => {
                if let Some(z) = o
                    .get("z")
                    .and_then(|z| z.as_f64())
                    .filter(|_| o.contains_key("dkappa_ds") || o.contains_key("rate"))
                {
                    zs.push(z);
                }
                o.values().for_each(|x| collect(x, zs));
            }
            serde_json::Value::Array(a) => a.iter().for_each(|x| collect(x, zs)),
            _ => {}
        }
    }
    collect(&r["meridian"], &mut zs);
    zs.sort_by(f64::total_cmp);
    zs.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
    let p = plan(&m, PlanSettings::new(0.1, ThicknessDb::default_db()));
    check_cover(&p, 0.0, 200.0);
    let flagged: Vec<_> = p.layers.iter().filter(|l| l.inflection).collect();
    assert_eq!(flagged.len(), 10, "ten inflections, one layer each");
    if !zs.is_empty() {
        assert_eq!(zs.len(), 10);
        for z in &zs {
            assert!(
                flagged.iter().any(|l| l.z_bottom <= *z && l.z_top >= *z),
                "no flagged layer holds the inflection at z {z}"
            );
        }
    }
    let mut st = PlanSettings::new(0.1, ThicknessDb::default_db());
    st.inflection = Inflection::Halve;
    let halved = plan(&m, st);
    assert!(halved.layers.len() > p.layers.len());
    for l in halved.layers.iter().filter(|l| l.inflection) {
        assert!(l.predicted_error.unwrap() <= 0.05, "layer {}", l.index);
    }
}

#[test]
fn bad_settings_and_open_models_are_clear_errors() {
    let m = sample::case_study().unwrap();
    let s = Sectioner::new(&m, SectionOptions::default());
    for tol in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            Planner::new(&s, PlanSettings::new(tol, ThicknessDb::default_db())),
            Err(PlanError::Tolerance(_))
        ));
    }
    let mut st = PlanSettings::new(0.1, ThicknessDb::default_db());
    st.uniform = Some(0.0);
    assert!(matches!(Planner::new(&s, st), Err(PlanError::Uniform(_))));
    assert!(ThicknessDb::from_thicknesses(&[]).is_err());
    assert!(ThicknessDb::from_thicknesses(&[2.0, 0.0]).is_err());
    // One flat vertical wall: its sections never close.
    let wall = Model {
        faces: vec![Face::untrimmed(
            NurbsSurface::planar_patch(DVec3::ZERO, DVec3::X * 10.0, DVec3::Z * 10.0),
            FaceOrigin::default(),
        )],
        info: Default::default(),
    };
    let s = Sectioner::new(&wall, SectionOptions::default());
    let sec = s.section(5.0);
    assert!(
        sec.loops.is_empty() && sec.open_ends().len() == 2,
        "{:?}",
        sec.open_ends()
    );
    let e = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db()))
        .unwrap()
        .plan(&mut |_| {})
        .unwrap_err();
    assert!(matches!(e, PlanError::NoContour { .. }), "{e}");
    assert!(e.to_string().contains("open model"), "{e}");
    assert!(e.to_string().contains("1.000e1 mm"), "{e}");
}

/// A closed part with a stray open sheet beside it: the plan is made on the
/// loops that close, and every layer the sheet crosses reports its piece.
#[test]
fn open_pieces_do_not_stop_a_plan() {
    let mut m = sample::case_study().unwrap();
    // A wall 10 mm wide from z = 0 to 10, away from the part.
    m.faces.push(Face::untrimmed(
        NurbsSurface::planar_patch(
            DVec3::new(200.0, 0.0, 0.0),
            DVec3::X * 10.0,
            DVec3::Z * 10.0,
        ),
        FaceOrigin::default(),
    ));
    let s = Sectioner::new(&m, SectionOptions::default());
    let plan = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db()))
        .unwrap()
        .plan(&mut |_| {})
        .unwrap();
    let with_open: Vec<_> = plan
        .layers
        .iter()
        .filter(|l| !l.open_pieces.is_empty())
        .collect();
    assert!(!with_open.is_empty());
    assert_eq!(plan.summary.heights_with_open_pieces, with_open.len());
    for l in &plan.layers {
        let mid = 0.5 * (l.z_bottom + l.z_top);
        // Exactly the layers whose mid-height cuts the wall report it.
        assert_eq!(
            !l.open_pieces.is_empty(),
            mid < 10.0,
            "layer {} at {mid}",
            l.index
        );
        assert!(l.loops >= 1, "layer {}", l.index);
        for p in &l.open_pieces {
            assert!((p.length - 10.0).abs() < 1e-9, "{p:?}");
            assert!((p.start[0] - 200.0).abs().min((p.end[0] - 200.0).abs()) < 1e-9);
        }
    }
}

#[test]
fn gaps_no_sheet_combination_fills_are_reported() {
    // A 10.3 mm cylinder from 1 mm and 2 mm sheets: 0.3 mm is left over.
    let m = revolved(&[NurbsCurve::line(
        DVec3::new(40.0, 0.0, 0.0),
        DVec3::new(40.0, 0.0, 10.3),
    )]);
    let p = plan(
        &m,
        PlanSettings::new(0.1, ThicknessDb::from_thicknesses(&[1.0, 2.0]).unwrap()),
    );
    check_cover(&p, 0.0, 10.3);
    let custom: Vec<_> = p
        .layers
        .iter()
        .filter(|l| l.limited_by == LimitedBy::Custom)
        .collect();
    assert_eq!(custom.len(), 1);
    assert!(
        (custom[0].thickness - 2.3).abs() < 1e-9 || (custom[0].thickness - 1.3).abs() < 1e-9,
        "{}",
        custom[0].thickness
    );
    assert_eq!(p.summary.custom_layers, 1);
    assert!(
        p.warnings.iter().any(|w| w.contains("made to")),
        "{:?}",
        p.warnings
    );
}

#[test]
fn reference_case_study_part_plans_like_the_sample() {
    let Some(dir) = fixtures_or_skip("reference_case_study_part_plans_like_the_sample") else {
        return;
    };
    for file in ["revolved_3surf_b128.igs", "revolved_3surf_trimmed.igs"] {
        let m = trusurf_iges::read_file(&dir.join(file)).unwrap();
        let sample = sample::case_study().unwrap();
        for tol in [0.1, 0.01] {
            let p = plan(&m, PlanSettings::new(tol, ThicknessDb::default_db()));
            check_cover(&p, 0.0, 200.0);
            check_joins(&p, &[60.0, 150.0], file);
            let q = plan(&sample, PlanSettings::new(tol, ThicknessDb::default_db()));
            assert_eq!(p.layers.len(), q.layers.len(), "{file} at {tol}");
            for (a, b) in p.layers.iter().zip(&q.layers) {
                assert!(
                    (a.z_top - b.z_top).abs() < 1e-9,
                    "{file}: layer {} ends at {} vs {}",
                    a.index,
                    a.z_top,
                    b.z_top
                );
                let (ea, eb) = (a.predicted_error.unwrap(), b.predicted_error.unwrap());
                assert!(
                    (ea - eb).abs() <= 1e-6 * eb.max(1e-6),
                    "{file}: layer {} error {ea} vs {eb}",
                    a.index
                );
            }
        }
    }
}

/// Mutated fixture files that still read must section and plan without a
/// panic (an error is fine).
#[test]
fn mutated_models_never_panic_the_slicer() {
    use trusurf_testkit::mutate::{apply, Mutator};
    let Some(dir) = fixtures_or_skip("mutated_models_never_panic_the_slicer") else {
        return;
    };
    let files = [
        "revolved_3surf_trimmed.igs",
        "sphere_r50_b128.igs",
        "filleted_box_trimmed.igs",
        "torus_R60_r20_trimmed.igs",
    ];
    let mut rng = Mutator::new(0x7275_7375_7266);
    let mut planned = 0;
    let cases = trusurf_testkit::env_count("TRUSURF_FUZZ_CASES", 48);
    for case in 0..cases {
        let name = files[case % files.len()];
        let mut data = std::fs::read(dir.join(name)).unwrap();
        apply(&mut data, &rng.next_mutation());
        let Ok(m) = trusurf_iges::read_bytes(&data, name) else {
            continue;
        };
        let s = Sectioner::new(&m, SectionOptions::default());
        let (lo, hi) = s.z_range();
        for k in 0..5 {
            let _ = s.section(lo + (hi - lo) * k as f64 / 4.0);
        }
        if let Ok(p) = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db())) {
            if p.plan(&mut |_| {}).is_ok() {
                planned += 1;
            }
        }
    }
    assert!(planned > 0, "no mutated model got as far as a plan");
}

#[test]
fn horizontal_points_are_layer_boundaries() {
    use std::f64::consts::PI;
    use trusurf_geometry::BuildOrientation;
    // A torus (R 60, r 20) on its side: summit and bottom at +-80, saddles
    // at the top and bottom of the hole, +-40.
    let tube = NurbsCurve::arc(
        DVec3::new(60.0, 0.0, 0.0),
        DVec3::X,
        DVec3::Z,
        20.0,
        -PI,
        PI,
    )
    .unwrap();
    let m = revolved(&[tube]).oriented(BuildOrientation::from_up(DVec3::X).unwrap());
    let p = plan(&m, PlanSettings::new(0.05, ThicknessDb::default_db()));
    check_cover(&p, -80.0, 80.0);
    for h in [-40.0, 40.0] {
        assert!(
            p.boundaries.iter().any(|b| (b - h).abs() < 1e-6),
            "saddle {h} is a boundary: {:?}",
            p.boundaries
        );
    }
    for l in &p.layers {
        assert!(
            l.predicted_error.is_some_and(|e| e <= 0.05),
            "layer {} at {}..{}: {:?}",
            l.index,
            l.z_bottom,
            l.z_top,
            l.predicted_error
        );
    }
}

/// The same part as untrimmed B-spline surfaces and as trimmed faces, in
/// several build orientations, gives the same plan.
#[test]
fn encodings_of_one_part_plan_alike_in_any_orientation() {
    use trusurf_geometry::BuildOrientation;
    let Some(dir) = fixtures_or_skip("encodings_of_one_part_plan_alike_in_any_orientation") else {
        return;
    };
    for base in [
        "cylinder_r40_h100",
        "cone_frustum",
        "sphere_r50",
        "torus_R60_r20",
        "revolved_3surf",
        "twisted_loft",
    ] {
        let a = trusurf_iges::read_file(&dir.join(format!("{base}_b128.igs"))).unwrap();
        let b = trusurf_iges::read_file(&dir.join(format!("{base}_trimmed.igs"))).unwrap();
        for up in [DVec3::Z, DVec3::X, DVec3::new(1.0, 1.0, 1.0)] {
            let o = BuildOrientation::from_up(up).unwrap();
            let (pa, pb) = (
                plan(
                    &a.oriented(o),
                    PlanSettings::new(0.05, ThicknessDb::default_db()),
                ),
                plan(
                    &b.oriented(o),
                    PlanSettings::new(0.05, ThicknessDb::default_db()),
                ),
            );
            assert_eq!(pa.layers.len(), pb.layers.len(), "{base} up {up}");
            for (x, y) in pa.layers.iter().zip(&pb.layers) {
                assert!(
                    (x.z_top - y.z_top).abs() < 1e-6,
                    "{base} up {up}: layer {} ends at {} vs {}",
                    x.index,
                    x.z_top,
                    y.z_top
                );
            }
        }
    }
}

#[test]
fn user_chosen_contour_points_are_exact_and_judge_the_layers() {
    use trusurf_slicer::ContourPoints;
    let m = sphere(50.0);
    let s = Sectioner::new(&m, SectionOptions::default());
    let sec = s.section(70.0);
    let r = (50.0f64 * 50.0 - 20.0 * 20.0).sqrt();
    for (count, spacing, want) in [
        (Some(12), None, 12),
        (
            None,
            Some(5.0),
            (std::f64::consts::TAU * r / 5.0).ceil() as usize,
        ),
    ] {
        let l = s.resample_loop(&sec.loops[0], count, spacing);
        assert_eq!(l.points.len(), want);
        for p in &l.points {
            assert!(
                (p.xyz.truncate().length() - r).abs() < 1e-9,
                "resampled points lie on the exact section"
            );
        }
    }
    let mut st = PlanSettings::new(0.05, ThicknessDb::default_db());
    st.points = Some(ContourPoints::PerLoop(16));
    let p = plan(&m, st);
    check_cover(&p, 0.0, 100.0);
    assert!(
        p.layers.iter().all(|l| l.points == 16),
        "{:?}",
        p.layers.iter().map(|l| l.points).collect::<Vec<_>>()
    );
    // The sphere is symmetric: 16 points judge it as well as all of them.
    let q = plan(&m, PlanSettings::new(0.05, ThicknessDb::default_db()));
    assert_eq!(p.layers.len(), q.layers.len());
}
