//! The exact error of every layer (`slicer::exact`) against closed forms
//! and independent computations:
//! - sphere and cone: the prediction is exact there (the paper: "predicted
//!   exactly"), so predicted and exact (at the rulings) agree to 1e-9 mm;
//! - the surfaces of revolution of the fixtures (`revolved_3surf`,
//!   `wavy_vase`, the sphere, the cone, the cylinder): the exact in-plane
//!   difference of every layer against the meridian alone (the tangent
//!   line at the cut height against the profile at the layer's bottom and
//!   top), computed here from the reference's own profile data;
//! - planning by the exact error (`Inflection::Exact`) leaves no layer over
//!   the tolerance but those the thinnest sheet cannot make;
//! - what the prediction lets through: a layer across the inflection of
//!   `revolved_3surf` whose prediction passes while its exact error does
//!   not, flagged by the verification.

use trusurf_slicer::plan::INSIDE_STEP;
use trusurf_slicer::{
    Edges, Inflection, LimitedBy, Measure, PlanSettings, Planner, SectionOptions, Sectioner,
    ThicknessDb,
};
use trusurf_testkit::{fixtures_or_skip, REAL_CLOSED_MODELS};

/// Predicted against exact (at the rulings) on every layer with a bounded
/// prediction, for the in-plane and the cusp measure; with `max_tilt`
/// (degrees), the rulings limited to it (none leaning further) and
/// predicted so.
fn predicted_is_exact(name: &str, max_tilt: Option<f64>) {
    let Some(dir) = fixtures_or_skip(name) else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join(name)).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    for measure in [Measure::Inplane, Measure::Cusp] {
        let mut settings = PlanSettings::new(0.1, ThicknessDb::default_db());
        settings.measure = measure;
        settings.max_tilt = max_tilt.map(f64::to_radians);
        let p = Planner::new(&s, settings).unwrap();
        let plan = p.plan(&mut |_| {}).unwrap();
        let mut compared = 0;
        let mut limited = 0;
        for l in &plan.layers {
            if let Some(max) = max_tilt {
                for tilt in p.rulings(l.z_bottom, l.thickness).unwrap().tilts() {
                    let tilt = tilt.to_degrees();
                    assert!(tilt <= max + 1e-9, "{name} layer {}: {tilt} deg", l.index);
                    limited += usize::from(tilt > max - 1e-9);
                }
            }
            let Some(predicted) = l.predicted_error else {
                continue; // unbounded (the layer plane misses the local circle)
            };
            let (e, _) = p.exact_layer(l.z_bottom, l.thickness).unwrap();
            let exact = match measure {
                Measure::Cusp => e.cusp_rulings,
                _ => e.inplane_rulings,
            };
            assert!(
                (predicted - exact).abs() <= 1e-9,
                "{name} {measure:?} layer {} [{}, {}]: predicted {predicted}, exact {exact}",
                l.index,
                l.z_bottom,
                l.z_top
            );
            // Between the rulings the cut runs straight: the whole
            // boundary is off by at most about the section's chord
            // tolerance more.
            let whole = match measure {
                Measure::Cusp => e.cusp,
                _ => e.inplane,
            };
            let chord = s.options().chord_tolerance;
            assert!(
                whole >= exact - 1e-12 && whole <= exact + 2.0 * chord * l.thickness.max(1.0),
                "{name} layer {}: {whole} against {exact}",
                l.index
            );
            compared += 1;
        }
        assert!(compared >= 2, "{name}: only {compared} layers compared");
        assert!(
            max_tilt.is_none() || limited > 0,
            "{name}: no ruling was limited"
        );
    }
}

#[test]
fn on_a_sphere_the_prediction_is_exact() {
    predicted_is_exact("sphere_r50_b128.igs", None);
}

#[test]
fn on_a_cone_the_prediction_is_exact() {
    predicted_is_exact("cone_frustum_b128.igs", None);
}

/// Rulings limited to a machine's tilt are no tangents, but they stay in
/// the meridian plane: on a sphere and a cone the local circle (or line)
/// is still the surface there, so the prediction is still exact.
#[test]
fn with_the_tilt_limited_the_prediction_is_still_exact_on_a_sphere_and_a_cone() {
    predicted_is_exact("sphere_r50_b128.igs", Some(30.0));
    predicted_is_exact("cone_frustum_b128.igs", Some(10.0));
}

/// The profile of `revolved_3surf` from its reference's `meridian`: the
/// radius at height `z` and its slope `dr/dz`, computed here without the
/// code under test (de Boor's algorithm on the B-spline, the cone's line,
/// the hemisphere's circle).
struct Meridian {
    segments: Vec<serde_json::Value>,
}

impl Meridian {
    /// (r, dr/dz) at height `z`.
    fn at(&self, z: f64) -> (f64, f64) {
        for s in &self.segments {
            let zr = &s["z_range"];
            let (z0, z1) = (zr[0].as_f64().unwrap(), zr[1].as_f64().unwrap());
            if !(z >= z0 - 1e-12 && z <= z1 + 1e-12) || z0 == z1 {
                continue;
            }
            match s["kind"].as_str().unwrap() {
                "line" => {
                    let p0 = (s["p0"][0].as_f64().unwrap(), s["p0"][1].as_f64().unwrap());
                    let p1 = (s["p1"][0].as_f64().unwrap(), s["p1"][1].as_f64().unwrap());
                    let slope = (p1.0 - p0.0) / (p1.1 - p0.1);
                    return (p0.0 + slope * (z - p0.1), slope);
                }
                "arc" => {
                    let c = s["center"][1].as_f64().unwrap();
                    let r = s["radius"].as_f64().unwrap();
                    let rr = (r * r - (z - c) * (z - c)).max(0.0).sqrt();
                    return (rr, -(z - c) / rr);
                }
                "bspline" => return bspline_at(s, z),
                k => panic!("meridian segment {k}"),
            }
        }
        panic!("z = {z} not on the meridian");
    }
}

/// A point and first derivative of a non-rational B-spline in (r, z) by de
/// Boor's algorithm.
fn de_boor(p: usize, knots: &[f64], ctrl: &[(f64, f64)], t: f64) -> ((f64, f64), (f64, f64)) {
    let n = ctrl.len();
    let mut span = p;
    while span + 1 < n && knots[span + 1] <= t {
        span += 1;
    }
    let eval = |pts: &[(f64, f64)], deg: usize, kn: &[f64]| {
        let mut d: Vec<(f64, f64)> = (0..=deg).map(|j| pts[span - deg + j]).collect();
        for r in 1..=deg {
            for j in (r..=deg).rev() {
                let i = span - deg + j;
                let den = kn[i + deg + 1 - r] - kn[i];
                let a = if den > 0.0 { (t - kn[i]) / den } else { 0.0 };
                d[j] = (
                    (1.0 - a) * d[j - 1].0 + a * d[j].0,
                    (1.0 - a) * d[j - 1].1 + a * d[j].1,
                );
            }
        }
        d[deg]
    };
    let point = eval(ctrl, p, knots);
    // Derivative: the control points of the derivative curve, degree p - 1
    // on the same knots less one at each end (indices shift by one).
    let dctrl: Vec<(f64, f64)> = (0..n - 1)
        .map(|i| {
            let den = knots[i + p + 1] - knots[i + 1];
            let f = if den > 0.0 { p as f64 / den } else { 0.0 };
            (
                f * (ctrl[i + 1].0 - ctrl[i].0),
                f * (ctrl[i + 1].1 - ctrl[i].1),
            )
        })
        .collect();
    let mut padded = vec![(0.0, 0.0)];
    padded.extend(dctrl);
    let deriv = eval(&padded, p - 1, knots);
    (point, deriv)
}

fn bspline_at(s: &serde_json::Value, z: f64) -> (f64, f64) {
    let p = s["degree"].as_u64().unwrap() as usize;
    let knots: Vec<f64> = s["knot_vector"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let ctrl: Vec<(f64, f64)> = s["control_points_rz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| (c[0].as_f64().unwrap(), c[1].as_f64().unwrap()))
        .collect();
    // z(t) is monotone: bisection.
    let (mut lo, mut hi) = (knots[p], knots[knots.len() - 1 - p]);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if de_boor(p, &knots, &ctrl, mid).0 .1 < z {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t = 0.5 * (lo + hi);
    let ((r, _), (dr, dz)) = de_boor(p, &knots, &ctrl, t.min(knots[knots.len() - 1 - p] - 1e-15));
    (r, dr / dz)
}

/// The exact in-plane difference (at the rulings) of every layer of the
/// fixture `name`'s plans at 0.1 and 0.01 mm against its meridian.
fn inplane_matches_the_meridian(dir: &std::path::Path, name: &str) {
    let r: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join(format!("{name}.ref.json"))).unwrap(),
    )
    .unwrap();
    let meridian = Meridian {
        segments: r["meridian"]["segments"].as_array().unwrap().clone(),
    };
    // Where the profile meets the axis square: the poles of its arcs
    // centred on the axis (a dome's top).
    let summits: Vec<f64> = meridian
        .segments
        .iter()
        .filter(|s| s["kind"] == "arc" && s["center"][0].as_f64().unwrap().abs() <= 1e-9)
        .flat_map(|s| {
            let (c, r) = (
                s["center"][1].as_f64().unwrap(),
                s["radius"].as_f64().unwrap(),
            );
            let zr = [
                s["z_range"][0].as_f64().unwrap(),
                s["z_range"][1].as_f64().unwrap(),
            ];
            [c - r, c + r]
                .into_iter()
                .filter(move |h| zr.iter().any(|e| (e - h).abs() <= 1e-9))
        })
        .collect();
    let m = trusurf_iges::read_file(&dir.join(format!("{name}_b128.igs"))).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let (zmin, zmax) = s.z_range();
    let mut flat = s.horizontal_heights();
    flat.extend(trusurf_slicer::plan::boundary_heights(&m, (zmin, zmax)));
    for tol in [0.1, 0.01] {
        let mut settings = PlanSettings::new(tol, ThicknessDb::default_db());
        settings.measure = Measure::Inplane;
        let p = Planner::new(&s, settings).unwrap();
        let plan = p.plan(&mut |_| {}).unwrap();
        for l in &plan.layers {
            let (z0, z1, t) = (l.z_bottom, l.z_top, l.thickness);
            let zc = z0 + 0.5 * t;
            // The layer planes, moved a hair inside where the part is
            // horizontal or has a join (a base disc, a crease, an apex),
            // as documented; at a summit (the profile meets the axis
            // square, a dome's top) the plane is the summit's own, whose
            // section is the point on the axis.
            let plane = |z: f64, inward: f64| {
                if let Some(&h) = summits.iter().find(|&&h| (h - z).abs() <= 1e-6) {
                    h
                } else if flat.iter().any(|&h| (h - z).abs() <= 1e-6) {
                    z + inward * INSIDE_STEP * t
                } else {
                    z
                }
            };
            let (zb, zt) = (plane(z0, 1.0), plane(z1, -1.0));
            let (rc, slope) = meridian.at(zc);
            let line = |z: f64| rc + slope * (z - zc);
            // (A ruling may cross the axis near an apex: its end is then
            // at radius |line| on the other side.)
            let want = (line(zb).abs() - meridian.at(zb).0)
                .abs()
                .max((line(zt).abs() - meridian.at(zt).0).abs());
            let (e, _) = p.exact_layer(z0, t).unwrap();
            assert!(
                (e.inplane_rulings - want).abs() <= 1e-6,
                "{name} tol {tol} layer {} [{z0}, {z1}]: exact {} against the meridian's {want}",
                l.index,
                e.inplane_rulings
            );
        }
    }
}

#[test]
fn exact_inplane_of_revolved_layers_matches_the_meridian() {
    let Some(dir) = fixtures_or_skip("exact_inplane_of_revolved_layers_matches_the_meridian")
    else {
        return;
    };
    for name in [
        "revolved_3surf",
        "wavy_vase",
        "sphere_r50",
        "cone_frustum",
        "cylinder_r40_h100",
    ] {
        inplane_matches_the_meridian(&dir, name);
    }
}

/// Every layer of a plan by the exact error meets the tolerance, or says
/// that not even the thinnest sheet could.
fn guaranteed(path: &std::path::Path, tolerances: &[f64]) {
    guaranteed_with(path, tolerances, Edges::Sloped);
}

fn guaranteed_with(path: &std::path::Path, tolerances: &[f64], edges: Edges) {
    let m = trusurf_iges::read_file(path).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    for &tol in tolerances {
        let mut settings = PlanSettings::new(tol, ThicknessDb::default_db());
        settings.inflection = Inflection::Exact;
        settings.edges = edges;
        let planner = Planner::new(&s, settings).unwrap();
        let plan = planner.plan(&mut |_| {}).unwrap();
        // What the planner judged is the layer as it is cut (crossing
        // rulings merged, as `cut` merges them): measured again on the cut
        // rulings, every layer's exact error is the same, up to the chord
        // tolerance (each pass traces its contour anew, to that tolerance;
        // unmerged crossings made 0.84 mm of 0.05).
        let chord = s.options().chord_tolerance;
        let mut again = plan.clone();
        planner.verify(&mut again).unwrap();
        for (l, c) in plan.layers.iter().zip(&again.layers) {
            // (A layer made to measure, never judged, has none.)
            let (Some(a), Some(b)) = (l.actual_error, c.actual_error) else {
                continue;
            };
            assert!(
                (a - b).abs() <= chord,
                "{} at {tol}: layer {} judged {a}, as cut {b}",
                path.display(),
                l.index
            );
        }
        assert!(plan.summary.layers_over_tolerance_actual.is_some());
        // The most material outside and inside are the cusp height's
        // distances by their side, so the larger is the cusp height (the
        // sides once took distances the cusp height had confirmed smaller:
        // the loft at 0.1 mm read 1.67 mm outside a layer whose cusp height
        // is 0.034 mm).
        for l in &plan.layers {
            let (Some(c), Some(o), Some(i)) = (l.actual_cusp, l.actual_outside, l.actual_inside)
            else {
                continue;
            };
            assert!(
                (o.max(i) - c).abs() <= 1e-9 * (1.0 + c),
                "{} at {tol}: layer {} [{}, {}] cusp {c}, outside {o}, inside {i}",
                path.display(),
                l.index,
                l.z_bottom,
                l.z_top
            );
        }
        // "Not even the thinnest sheet" means that sheet: the fill takes
        // up its last layers again where the sheets laid so far leave a
        // rest only thicker sheets fill (a 0.5 mm layer at the filleted
        // box's top, 0.063 mm off, was labelled so).
        let thinnest = ThicknessDb::default_db()
            .sheets()
            .iter()
            .map(|s| s.thickness)
            .fold(f64::INFINITY, f64::min);
        for l in plan
            .layers
            .iter()
            .filter(|l| l.limited_by == LimitedBy::ThinnestSheet)
        {
            assert!(
                (l.thickness - thinnest).abs() <= 1e-9,
                "{} at {tol}: layer {} [{}, {}] is {} mm, the thinnest sheet {thinnest} mm",
                path.display(),
                l.index,
                l.z_bottom,
                l.z_top,
                l.thickness
            );
        }
        for l in &plan.layers {
            let ok = l.actual_error.is_some_and(|e| e <= tol);
            // (A layer made to measure closes a gap thinner than any
            // sheet: no thinner sheet exists to try either.)
            let beyond = matches!(l.limited_by, LimitedBy::ThinnestSheet | LimitedBy::Custom);
            assert!(
                ok || beyond,
                "{} at {tol}: layer {} [{}, {}] exact {:?} ({:?})",
                path.display(),
                l.index,
                l.z_bottom,
                l.z_top,
                l.actual_error,
                l.limited_by
            );
        }
    }
}

#[test]
fn planning_by_the_exact_error_meets_the_tolerance() {
    let Some(dir) = fixtures_or_skip("planning_by_the_exact_error_meets_the_tolerance") else {
        return;
    };
    for name in [
        "revolved_3surf_b128.igs",
        "wavy_vase_b128.igs",
        "sphere_r50_b128.igs",
        "cone_frustum_b128.igs",
        "torus_R60_r20_b128.igs",
        "cylinder_r40_h100_b128.igs",
    ] {
        guaranteed(&dir.join(name), &[0.1, 0.05, 0.01]);
    }
    // Trimmed faces with creases, and a loft whose joins twist round the
    // part under a tilted top.
    for name in ["filleted_box_nurbs_trimmed.igs", "twisted_loft_b128.igs"] {
        guaranteed(&dir.join(name), &[0.1]);
    }
}

/// The guaranteed plan is the same on one worker thread and on four: the
/// greedy fill judges a layer's sheets two at a time once two are
/// rejected, the second on another thread where one is idle
/// (`Planner::thickest_within`), and takes the first within the
/// tolerance, as judging them in turn does.
#[test]
fn the_guaranteed_plan_does_not_depend_on_the_threads() {
    let Some(dir) = fixtures_or_skip("the_guaranteed_plan_does_not_depend_on_the_threads") else {
        return;
    };
    for (name, tol) in [
        ("revolved_3surf_b128.igs", 0.01),
        ("real/occt/UKI60998.igs", 0.1),
        ("real/occt/occ22470.igs", 0.1),
    ] {
        let m = trusurf_iges::read_file(&dir.join(name)).unwrap();
        let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
        let plan_on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut settings = PlanSettings::new(tol, ThicknessDb::default_db());
                settings.inflection = Inflection::Exact;
                Planner::new(&s, settings)
                    .unwrap()
                    .plan(&mut |_| {})
                    .unwrap()
            })
        };
        let (one, four) = (plan_on(1), plan_on(4));
        let key = |l: &trusurf_slicer::Layer| {
            (
                l.z_bottom,
                l.z_top,
                l.sheet.clone(),
                l.limited_by,
                l.actual_error,
            )
        };
        assert_eq!(one.layers.len(), four.layers.len(), "{name}");
        for (a, b) in one.layers.iter().zip(&four.layers) {
            assert_eq!(key(a), key(b), "{name}: layer {}", a.index);
        }
    }
}

/// Square edges are cut as vertical walls through the contour at
/// mid-height: on the sphere (centre (0, 0, 50), radius 50) the wall of a
/// layer is the cylinder of the mid-height circle's radius, so its exact
/// error has a closed form: the cusp height at the rulings is the larger
/// distance of the wall's ends from the sphere, the in-plane difference the
/// wall's radius against the section circle's at each measured plane.
/// (They were measured as sloped rulings: 0.025 mm for layers whose
/// staircase is 0.1 mm off; and planned by the exact error, never
/// measured: every layer read unbounded.)
#[test]
fn square_edges_are_measured_as_vertical_walls() {
    let Some(dir) = fixtures_or_skip("square_edges_are_measured_as_vertical_walls") else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("sphere_r50_b128.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let (c, r) = (50.0f64, 50.0f64);
    // (The top plane is 100 - 1.4e-14, the summit's own plane: its
    // section is the pole itself, not the circle of radius sqrt(2 R 1e-14).)
    let radius = |z: f64| match r - (z - c).abs() {
        h if h <= 1e-9 => 0.0,
        h => (h * (2.0 * r - h)).sqrt(),
    };
    let mut settings = PlanSettings::new(0.1, ThicknessDb::default_db());
    settings.edges = Edges::Square;
    let p = Planner::new(&s, settings).unwrap();
    let mut plan = p.plan(&mut |_| {}).unwrap();
    p.verify(&mut plan).unwrap();
    // (The prediction is the rule's, and reports say so.)
    assert_eq!(plan.prediction, "cusp rule t |n_z|");
    let chord = s.options().chord_tolerance;
    let mut compared = 0;
    for l in &plan.layers {
        let (z0, t) = (l.z_bottom, l.thickness);
        let wall = radius(z0 + 0.5 * t);
        let planes = [p.measured_plane(z0, z0, t), p.measured_plane(z0 + t, z0, t)];
        let cusp = planes
            .map(|z| ((wall * wall + (z - c) * (z - c)).sqrt() - r).abs())
            .into_iter()
            .fold(0.0, f64::max);
        let inplane = planes
            .map(|z| (wall - radius(z)).abs())
            .into_iter()
            .fold(0.0, f64::max);
        let (e, measure) = p.exact_layer(z0, t).unwrap();
        assert!(
            (e.cusp_rulings - cusp).abs() <= 1e-9 && (e.inplane_rulings - inplane).abs() <= 1e-9,
            "layer {} [{z0}, {}]: cusp {} against {cusp}, in plane {} against {inplane}",
            l.index,
            l.z_top,
            e.cusp_rulings,
            e.inplane_rulings
        );
        // Judged by the cusp height, as the rule judges square edges; the
        // flat strips between rulings add at most the chord tolerance.
        assert_eq!(measure, e.cusp, "layer {}", l.index);
        assert!(
            e.cusp >= cusp - 1e-9 && e.cusp <= cusp + chord,
            "layer {}",
            l.index
        );
        // The verification measures the same walls.
        let verified = l.actual_error.unwrap();
        assert!(
            (verified - e.cusp).abs() <= chord,
            "layer {}: {verified}",
            l.index
        );
        // The rule's wall is at one plane: the wall at mid-height halves
        // it (on the sphere the rule at the layer's end, (t/2) z/R + t^2/4R
        // halved, is over the wall's (t/2) z/R + t^2/8R).
        let rule = l.predicted_error.unwrap();
        assert!(
            e.cusp <= 0.5 * rule + chord,
            "layer {}: exact {} against the rule's {rule}",
            l.index,
            e.cusp
        );
        compared += 1;
    }
    assert!(compared > 100, "{compared} layers");
    // Planned by the exact error, every layer is measured, and within the
    // tolerance where a sheet can make it.
    guaranteed_with(&dir.join("sphere_r50_b128.igs"), &[0.1], Edges::Square);
}

/// Under revolved_3surf's pole at 0.01 mm the fill once ended in a 0.3 mm
/// layer made to measure, 0.016 mm off: over the tolerance, such a layer
/// gives way to stock sheets within it (the last layers planned again),
/// so only the pole's layer, which not even the thinnest sheet makes, is
/// over.
#[test]
fn a_layer_made_to_measure_over_the_tolerance_gives_way_to_stock_sheets() {
    let Some(dir) =
        fixtures_or_skip("a_layer_made_to_measure_over_the_tolerance_gives_way_to_stock_sheets")
    else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("revolved_3surf_b128.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    for inflection in [Inflection::None, Inflection::Exact] {
        let mut settings = PlanSettings::new(0.01, ThicknessDb::default_db());
        settings.inflection = inflection;
        let plan = Planner::new(&s, settings)
            .unwrap()
            .plan(&mut |_| {})
            .unwrap();
        let top = plan.layers.last().unwrap();
        assert_eq!(top.limited_by, LimitedBy::ThinnestSheet);
        for l in &plan.layers[..plan.layers.len() - 1] {
            // (Judged by the prediction, or by the exact error.)
            assert!(
                l.limited_by != LimitedBy::Custom && l.within_tolerance,
                "{inflection:?} layer {} [{}, {}] {:?}: predicted {:?}, exact {:?}",
                l.index,
                l.z_bottom,
                l.z_top,
                l.limited_by,
                l.predicted_error,
                l.actual_error
            );
        }
    }
}

/// The distance from `p` to each of `m`'s faces: the nearest of a 200 x
/// 200 grid and of a global closest-point projection (the geometry
/// crate's, seeded from its own grid over the whole face), not the
/// plan's feet seeded from the previous ruling's.
fn distances_to_faces(m: &trusurf_geometry::Model, p: trusurf_geometry::glam::DVec3) -> Vec<f64> {
    const N: usize = 200;
    // (Sliding along a face's edge where Newton's step points out of it,
    // to the face's nearest point there.)
    let opts = trusurf_geometry::ProjectOptions {
        slide_on_edges: true,
        ..Default::default()
    };
    m.faces
        .iter()
        .map(|f| {
            let s = &f.surface;
            let [(u0, u1), (v0, v1)] = s.domain();
            let mut nearest = f64::INFINITY;
            for i in 0..=N {
                for j in 0..=N {
                    let u = u0 + (u1 - u0) * i as f64 / N as f64;
                    let v = v0 + (v1 - v0) * j as f64 / N as f64;
                    if f.contains_uv(u, v) {
                        nearest = nearest.min((s.point(u, v) - p).length());
                    }
                }
            }
            let q = trusurf_geometry::closest_point(s, p, &opts);
            if f.contains_uv(q.u, q.v) {
                nearest = nearest.min(q.distance);
            }
            nearest
        })
        .collect()
}

/// The cusp height is a true distance to the part: on the twisted loft's
/// tilted cap (a planar patch ruled between two curves), Newton's method
/// from the previous ruling's foot stopped at local minima up to 12 mm
/// from points that lie on the cap itself (a layer reported 12.16 mm off).
/// Every layer by the cap (above z = 140): its cusp height's worst point
/// is that far from the part, to 1e-6 mm (the distance to each face found
/// by a dense grid and a global projection). (Newton's method held on a
/// face's domain edge also put feet beside the junction of a wall and the
/// cap up to 1.2e-3 mm too far, until it slid along the edge.)
#[test]
fn the_cusp_height_is_the_distance_to_the_nearest_point_of_the_part() {
    let Some(dir) =
        fixtures_or_skip("the_cusp_height_is_the_distance_to_the_nearest_point_of_the_part")
    else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("twisted_loft_b128.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let mut settings = PlanSettings::new(0.1, ThicknessDb::default_db());
    settings.inflection = Inflection::Exact;
    let p = Planner::new(&s, settings).unwrap();
    let plan = p.plan(&mut |_| {}).unwrap();
    let mut compared = 0;
    // (The plan's layers by the cap, and one whose bottom ruling end lies
    // on the part where Newton's method, from the previous ruling's foot,
    // stopped in a local minimum 1.273 mm away, nearer than the
    // surface point at the contour point's own parameters: the end's
    // distance from the layer plane's exact section, a curve of the
    // part, bounds it too. And a 1.5 mm layer whose long, nearly
    // horizontal rulings pass through the part: refined by Brent's steps
    // along a ruling, its cusp height read 2.94 mm at a point lying on
    // the part, a far local minimum nearer than the contour point. And a
    // 1 mm layer below it, whose cusp height read 2.94 mm until the
    // ruling's ends bounded every sample's distance, not only their own:
    // it is 0.0356 mm.)
    let layers: Vec<(f64, f64)> = plan
        .layers
        .iter()
        .filter(|l| l.z_bottom >= 140.0)
        .map(|l| (l.z_bottom, l.thickness))
        .chain([(147.301, 0.5), (150.201, 1.5), (149.0, 1.0)])
        .collect();
    for (z0, t) in layers {
        let (e, _) = p.exact_layer(z0, t).unwrap();
        let Some(at) = e.cusp_at else {
            continue;
        };
        let ds = distances_to_faces(&m, trusurf_geometry::glam::DVec3::from_array(at.xyz));
        let nearest = ds.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(
            (e.cusp - nearest).abs() <= 1e-6,
            "layer [{z0}, {}]: cusp {} at {:?}, the faces are {ds:?} away",
            z0 + t,
            e.cusp,
            at.xyz
        );
        compared += 1;
    }
    assert!(compared >= 20, "only {compared} layers compared");
}

#[test]
fn verification_flags_what_the_prediction_lets_through() {
    let Some(dir) = fixtures_or_skip("verification_flags_what_the_prediction_lets_through") else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("revolved_3surf_b128.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let settings = PlanSettings::new(0.1, ThicknessDb::default_db());
    let p = Planner::new(&s, settings).unwrap();
    let mut plan = p.plan(&mut |_| {}).unwrap();
    p.verify(&mut plan).unwrap();
    // The layer across the meridian's inflection (z = 44.92): its
    // prediction, from the local circle at mid-height, passes.
    let across = plan
        .layers
        .iter()
        .find(|l| l.z_bottom < 44.9246 && l.z_top > 44.9246)
        .unwrap();
    assert!(across.inflection && across.within_tolerance);
    let exact = across.actual_error.unwrap();
    assert!(exact > 0.1, "layer {}: exact {exact}", across.index);
    let over = plan.summary.layers_over_tolerance_actual.unwrap();
    assert!(over >= 1 && plan.summary.layers_over_tolerance == 0);
    assert!(plan.summary.max_actual_error.unwrap() >= exact);
}

#[test]
fn planning_real_closed_models_by_the_exact_error_meets_the_tolerance() {
    let Some(dir) =
        fixtures_or_skip("planning_real_closed_models_by_the_exact_error_meets_the_tolerance")
    else {
        return;
    };
    // The closed models of the real corpus but the 38 m hammer (954
    // layers: minutes by the exact error), at 0.1 / 0.05 / 0.01 mm.
    for name in REAL_CLOSED_MODELS.iter().filter(|&&n| n != "hammer.iges") {
        guaranteed(&dir.join("real/occt").join(name), &[0.1, 0.05, 0.01]);
    }
}

/// Distance from `q` to the closed polylines `loops` (brute force).
fn to_loops(q: glam::DVec2, loops: &[Vec<glam::DVec2>]) -> f64 {
    let mut best = f64::INFINITY;
    for l in loops {
        for i in 0..l.len() {
            let (a, b) = (l[i], l[(i + 1) % l.len()]);
            let ab = b - a;
            let t = ((q - a).dot(ab) / ab.length_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
            best = best.min((a + ab * t - q).length());
        }
    }
    best
}

/// The in-plane difference at plane `z` by brute force: the two-sided
/// distance between the layer's boundary `r` there (ruling ends and
/// points along the chords between them) and the section traced by
/// `fine`.
fn inplane_by_brute_force(
    fine: &Sectioner<'_>,
    r: &trusurf_slicer::exact::LayerRulings,
    z: f64,
) -> f64 {
    use glam::DVec2;
    let cad: Vec<Vec<DVec2>> = fine
        .section(z)
        .loops
        .iter()
        .map(|l| l.points.iter().map(|p| p.xyz.truncate()).collect())
        .collect();
    let layer: Vec<Vec<DVec2>> = (0..r.loops.len())
        .map(|li| {
            (0..r.loops[li].len())
                .filter_map(|k| r.end_at(li, k, z).map(|p| p.truncate()))
                .collect()
        })
        .collect();
    let mut d = 0.0f64;
    for l in &layer {
        for k in 0..l.len() {
            let (a, b) = (l[k], l[(k + 1) % l.len()]);
            for f in [0.0, 0.25, 0.5, 0.75] {
                d = d.max(to_loops(a.lerp(b, f), &cad));
            }
        }
    }
    for q in cad.iter().flatten() {
        d = d.max(to_loops(*q, &layer));
    }
    d
}

/// The model in `file` planned at 0.1 mm, handed to `check` with a
/// sectioner ten thousand times finer than the planner's (and the
/// planner's section options).
fn with_a_fine_sectioner(
    file: &std::path::Path,
    check: impl FnOnce(&Planner<'_, '_>, &Sectioner<'_>, SectionOptions),
) {
    let m = trusurf_iges::read_file(file).unwrap();
    let options = SectionOptions::for_model(&m).0;
    let s = Sectioner::new(&m, options);
    let fine = Sectioner::new(
        &m,
        SectionOptions {
            chord_tolerance: 1e-4 * options.chord_tolerance,
            ..options
        },
    );
    let p = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db())).unwrap();
    check(&p, &fine, options);
}

/// Where a filleted box's flat sides meet its fillets (faces meeting
/// tangentially, junctions in every section), the exact in-plane
/// difference equals an independent one: the two-sided distance between
/// the layer's boundary (ruling ends and points along the chords between
/// them) and the section traced ten thousand times finer, by brute force.
/// (It was the upper bound d + chord, 0.001 mm too high, where the foot
/// of a point lay across a junction.)
#[test]
fn exact_inplane_at_fillet_junctions_matches_a_fine_section() {
    let Some(dir) = fixtures_or_skip("exact_inplane_at_fillet_junctions_matches_a_fine_section")
    else {
        return;
    };
    with_a_fine_sectioner(&dir.join("filleted_box_trimmed.igs"), |p, fine, _| {
        for (z0, t) in [(4.0, 2.0), (52.0, 2.0)] {
            let (e, _) = p.exact_layer(z0, t).unwrap();
            let r = p.rulings(z0, t).unwrap();
            let independent = [z0, z0 + t]
                .map(|z| inplane_by_brute_force(fine, &r, z))
                .into_iter()
                .fold(0.0, f64::max);
            assert!(
                (e.inplane - independent).abs() <= 1e-5,
                "layer [{z0}, {}]: exact in-plane {} against {independent}",
                z0 + t,
                e.inplane
            );
        }
    });
}

/// On a real file, under its top (`occ22470.igs`, the layer z = 119.8 to
/// 120, 2.7 mm in plane, `thinnest_sheet` at 0.1 mm): ruling ends farther
/// from the CAD section than its chords are long, measured at a plane a
/// hair inside the flat at 120. The exact in-plane difference equals the
/// brute-force one at that plane to 1e-6 mm. (It read 2.2e-5 mm high
/// where the nearest point was searched along the nearest chord alone.)
#[test]
fn exact_inplane_far_from_a_real_section_matches_a_fine_section() {
    let Some(dir) =
        fixtures_or_skip("exact_inplane_far_from_a_real_section_matches_a_fine_section")
    else {
        return;
    };
    with_a_fine_sectioner(&dir.join("real/occt/occ22470.igs"), |p, fine, options| {
        let (z0, t) = (119.8, 0.2);
        let (e, _) = p.exact_layer(z0, t).unwrap();
        let z = e.inplane_at.expect("where the in-plane difference is").xyz[2];
        assert!(z > z0 + 0.5 * t && z < z0 + t, "measured at {z}");
        // The rulings as measured: crossing neighbours merged (under the top
        // some cross; unmerged, their ends read 3.8 mm off).
        let mut r = p.rulings(z0, t).unwrap();
        let merged = trusurf_slicer::placement::resolve_crossings(
            &mut r,
            trusurf_slicer::placement::CROSSING_MIN_STEP * options.chord_tolerance,
        );
        assert!(!merged.is_empty(), "no rulings crossed");
        let independent = inplane_by_brute_force(fine, &r, z);
        assert!(
            e.inplane > 1.0 && (e.inplane - independent).abs() <= 1e-6,
            "exact in-plane {} against {independent} at z = {z}",
            e.inplane
        );
    });
}

/// The largest of `f` on `[0, 1]`: sampled, then refined by golden
/// section about the largest sample (for the closed-form references).
fn max_on_unit(f: impl Fn(f64) -> f64, samples: usize) -> f64 {
    let (mut best_t, mut best) = (0.0, f64::NEG_INFINITY);
    for i in 0..=samples {
        let t = i as f64 / samples as f64;
        if f(t) > best {
            (best_t, best) = (t, f(t));
        }
    }
    let h = 1.0 / samples as f64;
    let (mut a, mut b) = ((best_t - h).max(0.0), (best_t + h).min(1.0));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..80 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if f(c) > f(d) {
            b = d;
        } else {
            a = c;
        }
    }
    best.max(f(0.5 * (a + b)))
}

/// On the torus (R 60, r 20, about +z) the exact section at height z is
/// two circles, of radius 60 +- sqrt(20^2 - (z - 20)^2): the whole exact
/// in-plane difference of every layer (ruling ends and the chords between
/// them, both loops, the seam where the surface's u wraps round) equals
/// the two-sided distance between the layer's boundary and those circles,
/// computed here from the ruling ends alone. (Across the seam a foot was
/// sought from parameters interpolated the long way round, and the layer
/// reported the upper bound d + chord, up to 5e-4 mm too high; at a
/// junction the foot was sought on the wrong face.)
#[test]
fn exact_inplane_of_torus_layers_matches_its_circles() {
    use glam::DVec2;
    let Some(dir) = fixtures_or_skip("exact_inplane_of_torus_layers_matches_its_circles") else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("torus_R60_r20_b128.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let (zmin, zmax) = s.z_range();
    let mut flat = s.horizontal_heights();
    flat.extend(trusurf_slicer::plan::boundary_heights(&m, (zmin, zmax)));
    let p = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db())).unwrap();
    let plan = p.plan(&mut |_| {}).unwrap();
    assert!(plan.layers.len() >= 10);
    let radii = |z: f64| {
        let h = (400.0 - (z - 20.0) * (z - 20.0)).max(0.0).sqrt();
        [60.0 - h, 60.0 + h]
    };
    let to_circles = |q: DVec2, z: f64| {
        radii(z)
            .into_iter()
            .map(|r| (q.length() - r).abs())
            .fold(f64::INFINITY, f64::min)
    };
    for l in &plan.layers {
        let (z0, t) = (l.z_bottom, l.thickness);
        let r = p.rulings(z0, t).unwrap();
        let mut independent = 0.0f64;
        for (z, inward) in [(z0, 1.0), (z0 + t, -1.0)] {
            let z = if flat.iter().any(|&h| (h - z).abs() <= 1e-6) {
                z + inward * INSIDE_STEP * t
            } else {
                z
            };
            // The ruling ends, from each contour point along its cutting
            // vector.
            let layer: Vec<Vec<DVec2>> = r
                .loops
                .iter()
                .map(|l| {
                    l.iter()
                        .map(|g| (g.at.xyz + g.cutting * ((z - r.z_cut) / g.cutting.z)).truncate())
                        .collect()
                })
                .collect();
            // The boundary against the circles, edge by edge.
            for l in &layer {
                for k in 0..l.len() {
                    let (a, b) = (l[k], l[(k + 1) % l.len()]);
                    independent = independent.max(max_on_unit(|f| to_circles(a.lerp(b, f), z), 8));
                }
            }
            // The circles against the boundary: each arc between the
            // angles of two neighbouring ruling ends, against the edges
            // about it.
            for radius in radii(z) {
                let l = layer
                    .iter()
                    .min_by(|x, y| {
                        let off = |l: &Vec<DVec2>| (l[0].length() - radius).abs();
                        off(x).total_cmp(&off(y))
                    })
                    .unwrap();
                let n = l.len();
                for k in 0..n {
                    let (a0, a1) = (l[k].to_angle(), l[(k + 1) % n].to_angle());
                    let span = (a1 - a0 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                        - std::f64::consts::PI;
                    let near = |q: DVec2| {
                        (k + n - 2..k + n + 3)
                            .map(|j| {
                                let (a, b) = (l[j % n], l[(j + 1) % n]);
                                let ab = b - a;
                                let f = ((q - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
                                (a + ab * f - q).length()
                            })
                            .fold(f64::INFINITY, f64::min)
                    };
                    independent = independent.max(max_on_unit(
                        |f| near(radius * DVec2::from_angle(a0 + f * span)),
                        8,
                    ));
                }
            }
        }
        let (e, _) = p.exact_layer(z0, t).unwrap();
        assert!(
            (e.inplane - independent).abs() <= 1e-8,
            "layer {} [{z0}, {}]: exact in-plane {} against the circles' {independent}",
            l.index,
            z0 + t,
            e.inplane
        );
    }
}

/// The cusp height is the largest along the strips: on the lying cone of
/// `OCC8842_cone_Ideas` (its layers beside the plane of its axis, where
/// neighbouring rulings' ends lie unevenly), the layer's boundary at its
/// two planes, sampled 16 times along every strip between rulings of one
/// face, is nowhere farther from the part (a global closest-point
/// projection onto each face) than the reported cusp height, and that is
/// a true distance there. (The strips were measured at their middles
/// alone: 0.08541 mm for the 0.08549 mm a quarter of the way along.)
#[test]
fn the_cusp_height_is_the_largest_along_the_strips() {
    use trusurf_geometry::glam::DVec3;
    let Some(dir) = fixtures_or_skip("the_cusp_height_is_the_largest_along_the_strips") else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("real/occt/OCC8842_cone_Ideas.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let p = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db())).unwrap();
    let opts = trusurf_geometry::ProjectOptions {
        slide_on_edges: true,
        ..Default::default()
    };
    let to_part = |x: DVec3| {
        m.faces
            .iter()
            .filter_map(|f| {
                let q = trusurf_geometry::closest_point(&f.surface, x, &opts);
                f.contains_uv(q.u, q.v).then_some(q.distance)
            })
            .fold(f64::INFINITY, f64::min)
    };
    for (z0, t) in [(-0.8, 0.2), (-0.6, 0.2), (-0.4, 0.2)] {
        let (e, _) = p.exact_layer(z0, t).unwrap();
        let r = p.rulings(z0, t).unwrap();
        let mut independent = 0.0f64;
        for l in &r.loops {
            let n = l.len();
            for k in 0..n {
                let (g, h) = (&l[k], &l[(k + 1) % n]);
                if g.at.face != h.at.face {
                    continue;
                }
                for z in [z0, z0 + t] {
                    let end = |g: &trusurf_slicer::contour::PointGeometry| {
                        g.at.xyz + g.cutting * ((z - r.z_cut) / g.cutting.z)
                    };
                    let (a, b) = (end(g), end(h));
                    for i in 0..=16 {
                        independent = independent.max(to_part(a.lerp(b, i as f64 / 16.0)));
                    }
                }
            }
        }
        let at = DVec3::from_array(e.cusp_at.unwrap().xyz);
        assert!(
            e.cusp >= independent - 1e-9 && (e.cusp - to_part(at)).abs() <= 1e-9,
            "layer [{z0}, {}]: cusp {} (the part {} away there) against the strips' {independent}",
            z0 + t,
            e.cusp,
            to_part(at)
        );
    }
}

/// At a step (occ22470 widens at z = 116: walls trimmed at that height
/// stand only above it), the plane a hair below the step runs along the
/// walls' trimmed edges, and the inside test keeps a strip of them there
/// (the section's area doubles, 1969 -> 4100 mm^2, within 1e-6 mm of
/// the step). The layer under the step is measured deeper, below that
/// band: its in-plane difference is the part's (some 3.6 mm where the
/// part flares into the step), not the walls' width (35.8 mm, when the
/// plane was a hair of 1e-6 of the layer below the step). A flat height
/// no trimmed edge runs along (the join of `revolved_3surf` at 60) keeps
/// the hair.
#[test]
fn a_layer_plane_by_a_trimmed_edge_is_measured_below_its_band() {
    let Some(dir) = fixtures_or_skip("a_layer_plane_by_a_trimmed_edge_is_measured_below_its_band")
    else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("real/occt/occ22470.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let band = s.boundary_band();
    assert!(band > 0.0 && band < 1e-3, "band {band}");
    assert!(s.runs_along_trimmed_edge(116.0 - 0.1 * band));
    assert!(!s.runs_along_trimmed_edge(116.0 - 10.0 * band));
    assert!(!s.runs_along_trimmed_edge(60.0));
    let mut settings = PlanSettings::new(0.1, ThicknessDb::default_db());
    settings.inflection = Inflection::Exact;
    let p = Planner::new(&s, settings).unwrap();
    let (z0, t) = (115.66176948307874, 116.0 - 115.66176948307874);
    let top = p.measured_plane(116.0, z0, t);
    assert!(
        top <= 116.0 - 2.0 * band && top >= 116.0 - 0.25 * t,
        "top plane {top}"
    );
    let (e, _) = p.exact_layer(z0, t).unwrap();
    assert!(
        e.inplane < 5.0 && e.judged < 1.0,
        "in-plane {} judged {}",
        e.inplane,
        e.judged
    );
    let m = trusurf_iges::read_file(&dir.join("revolved_3surf_b128.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let p = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db())).unwrap();
    assert_eq!(p.measured_plane(60.0, 59.0, 1.0), 60.0 - INSIDE_STEP);
}

/// The inside test of a face, independent of the code under test where
/// the face allows: on a surface closed in neither direction whose loops
/// all have parameter-space curves, the even-odd rule against those
/// curves sampled at [`DENSE_TRIM_SAMPLES`] points each; elsewhere the
/// face's own test (its polygons).
struct InsideTest<'a> {
    face: &'a trusurf_geometry::Face,
    dense: Option<Vec<Vec<glam::DVec2>>>,
}

/// Samples of each parameter-space trimming curve in [`InsideTest`].
const DENSE_TRIM_SAMPLES: usize = 20_000;

impl<'a> InsideTest<'a> {
    fn new(face: &'a trusurf_geometry::Face) -> Self {
        let loops: Vec<_> = face.outer.iter().chain(&face.holes).collect();
        let usable = face.surface.closed_directions() == [false, false]
            && loops.iter().all(|l| !l.uv.is_empty());
        let dense = usable.then(|| {
            loops
                .iter()
                .map(|l| {
                    l.uv.iter()
                        .flat_map(|c| {
                            let (a, b) = c.domain();
                            (0..DENSE_TRIM_SAMPLES).map(move |k| {
                                c.point(a + (b - a) * k as f64 / DENSE_TRIM_SAMPLES as f64)
                                    .truncate()
                            })
                        })
                        .collect()
                })
                .collect()
        });
        Self { face, dense }
    }

    fn contains(&self, u: f64, v: f64) -> bool {
        let Some(loops) = &self.dense else {
            return self.face.contains_uv(u, v);
        };
        let mut inside = false;
        for poly in loops {
            for (i, a) in poly.iter().enumerate() {
                let b = poly[(i + 1) % poly.len()];
                if (a.y > v) != (b.y > v) && u < a.x + (v - a.y) * (b.x - a.x) / (b.y - a.y) {
                    inside = !inside;
                }
            }
        }
        inside
    }
}

/// The distance from `x` to the model, found without the code under test:
/// every face's trimmed region sampled on a 240 x 240 grid of its domain,
/// the nearest dozen samples put on the surface by Newton's method (kept
/// where inside the trimming, by [`InsideTest`]), and the trimming curves
/// (in model space, else their parameter-space form on the surface)
/// sampled at 4000 points each, the nearest refined by golden section
/// between its neighbours.
fn brute_force_distance(
    m: &trusurf_geometry::Model,
    tests: &[InsideTest<'_>],
    x: glam::DVec3,
) -> f64 {
    use trusurf_geometry::project::{refine, ProjectOptions};
    let n = 240;
    let options = ProjectOptions {
        step_tolerance: 1e-12,
        slide_on_edges: true,
        descend: true,
        max_iterations: 200,
        ..Default::default()
    };
    let mut best = f64::INFINITY;
    for (f, inside) in m.faces.iter().zip(tests) {
        let [(u0, u1), (v0, v1)] = f.surface.domain();
        let mut samples: Vec<(f64, f64, f64)> = Vec::new();
        for i in 0..=n {
            for j in 0..=n {
                let u = u0 + (u1 - u0) * i as f64 / n as f64;
                let v = v0 + (v1 - v0) * j as f64 / n as f64;
                // (Candidates by the face's own test, kept by the other.)
                if f.contains_uv(u, v) {
                    samples.push(((f.surface.point(u, v) - x).length(), u, v));
                }
            }
        }
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        for &(d, u, v) in samples.iter().take(12) {
            if inside.contains(u, v) {
                best = best.min(d);
            }
            let p = refine(&f.surface, x, u, v, &options);
            if inside.contains(p.u, p.v) {
                best = best.min(p.distance);
            }
        }
        for l in f.outer.iter().chain(&f.holes) {
            let curves: Vec<Box<dyn Fn(f64) -> glam::DVec3 + '_>> = if l.model.is_empty() {
                l.uv.iter()
                    .map(|c| Box::new(|t| f.surface.point_along(c, t)) as Box<dyn Fn(f64) -> _>)
                    .collect()
            } else {
                l.model
                    .iter()
                    .map(|c| Box::new(|t| c.point(t)) as Box<dyn Fn(f64) -> _>)
                    .collect()
            };
            let domains = if l.model.is_empty() { &l.uv } else { &l.model };
            for (c, (a, b)) in curves.iter().zip(domains.iter().map(|c| c.domain())) {
                let count = 4000;
                let at = |k: usize| a + (b - a) * k as f64 / count as f64;
                let k = (0..=count)
                    .min_by(|&i, &j| (c(at(i)) - x).length().total_cmp(&(c(at(j)) - x).length()))
                    .unwrap_or(0);
                let (mut lo, mut hi) = (at(k.saturating_sub(1)), at((k + 1).min(count)));
                for _ in 0..80 {
                    let (m1, m2) = (lo + (hi - lo) * 0.382, lo + (hi - lo) * 0.618);
                    if (c(m1) - x).length() < (c(m2) - x).length() {
                        hi = m2;
                    } else {
                        lo = m1;
                    }
                }
                best = best.min((c(0.5 * (lo + hi)) - x).length());
            }
        }
    }
    best
}

/// What is wrong with the cusp height of `e` (of the layer `layer` of
/// `m`): not the larger of the most outside and inside (to 1e-9 mm), or
/// not the brute-force distance where it is reported (to 1e-6 mm).
fn cusp_failures(
    layer: &str,
    m: &trusurf_geometry::Model,
    tests: &[InsideTest<'_>],
    e: &trusurf_slicer::exact::ExactError,
) -> Vec<String> {
    let mut failures = Vec::new();
    if (e.cusp - e.outside.max(e.inside)).abs() > 1e-9 {
        failures.push(format!(
            "{layer}: cusp {} but most outside {} and inside {}",
            e.cusp, e.outside, e.inside
        ));
    }
    if let Some(at) = e.cusp_at {
        let truth = brute_force_distance(m, tests, glam::DVec3::from_array(at.xyz));
        if (truth - e.cusp).abs() > 1e-6 {
            failures.push(format!(
                "{layer}: cusp {} at {:?}, the distance there {truth}",
                e.cusp, at.xyz
            ));
        }
    }
    failures
}

/// Calls `f` with the corpus's real file `name` (in `dir`), its planner at
/// `settings` and the brute force's inside tests of its faces.
fn on_real_file(
    dir: &std::path::Path,
    name: &str,
    settings: PlanSettings,
    f: impl FnOnce(&trusurf_geometry::Model, &Planner<'_, '_>, &[InsideTest<'_>]),
) {
    let m = trusurf_iges::read_file(&dir.join("real/occt").join(name)).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let p = Planner::new(&s, settings).unwrap();
    let tests: Vec<InsideTest<'_>> = m.faces.iter().map(InsideTest::new).collect();
    f(&m, &p, &tests);
}

/// On real files, every layer's cusp height is the distance from the
/// surface at the point where it is reported (a far local minimum of the
/// distance taken for the nearest point would report more), and it is
/// the most outside or the most inside, whichever is more: the layers of
/// guaranteed plans at 0.1 mm. (Before the
/// trimming circles were followed to their tolerance, the base of
/// `OCC8842_cone_Ideas.igs` read 0.032 mm where the layer's boundary
/// runs on it; a ruling's largest distance that its confirmation lowered
/// hid the next largest; a face's foot off its trimmed region counted
/// for nothing across a gap between faces; `bug22869_Spring.igs`'s
/// projected trimming polygon had a slit across its face, and layer 11
/// read 0.340 mm at a point 1.53 mm from the part by this brute force.)
#[test]
fn a_cusp_height_is_the_distance_at_its_point_on_real_files() {
    let Some(dir) = fixtures_or_skip("a_cusp_height_is_the_distance_at_its_point_on_real_files")
    else {
        return;
    };
    let mut failures = Vec::new();
    for name in [
        "OCC8842_cone_Ideas.igs",
        "OCC8842_cylinder_Ideas.igs",
        "bug22566_test_Bad.igs",
        "bug22869_Spring.igs",
    ] {
        let mut settings = PlanSettings::new(0.1, ThicknessDb::default_db());
        settings.inflection = Inflection::Exact;
        on_real_file(&dir, name, settings, |m, p, tests| {
            let plan = p.plan(&mut |_| {}).unwrap();
            for l in &plan.layers {
                let (e, _) = p.exact_layer(l.z_bottom, l.thickness).unwrap();
                let layer = format!("{name} layer {}", l.index);
                failures.extend(cusp_failures(&layer, m, tests, &e));
            }
        });
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Two layers of `hammer.iges` (38 m long, 45 faces, whose trimming
/// curves lie up to 2.5 mm off their surfaces, an exporter's sewing gap) whose boundary runs along a junction and across a gap between
/// faces: the cusp height is the most outside or inside, and the distance
/// from the surface where it is reported. (The 3 mm layer at z = 23489.2
/// read 0.098 mm at a point 3.5e-6 mm from the surface while values under
/// the tolerance were not confirmed, and a cusp of 0.071 mm against
/// 0.098 mm inside when only a ruling's largest distance was; the 6 mm
/// layer at z = 22853.0 read 0.236 mm outside where the nearest face's
/// foot lay off its trimmed region and the face's edge, 0.003 mm away
/// across a gap, was not measured.)
#[test]
fn hammer_layers_along_a_junction_and_a_gap_report_the_distance_there() {
    let Some(dir) =
        fixtures_or_skip("hammer_layers_along_a_junction_and_a_gap_report_the_distance_there")
    else {
        return;
    };
    let mut failures = Vec::new();
    let settings = PlanSettings::new(0.1, ThicknessDb::default_db());
    on_real_file(&dir, "hammer.iges", settings, |m, p, tests| {
        for (z0, t) in [
            (23489.20605179299, 3.0),
            (22853.036979999997, 6.042310000004363),
        ] {
            let (e, _) = p.exact_layer(z0, t).unwrap();
            assert!(e.cusp_at.is_some(), "z {z0}: no cusp measured");
            failures.extend(cusp_failures(&format!("z {z0}"), m, tests, &e));
        }
    });
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The largest brute-force distance from the part of 8 points along the
/// strip (between two rulings of one face) of the layer `(z0, t)` that
/// passes nearest `near`, at the measured plane nearer it.
fn strip_by_brute_force(
    p: &Planner<'_, '_>,
    (m, tests): (&trusurf_geometry::Model, &[InsideTest<'_>]),
    (z0, t): (f64, f64),
    near: glam::DVec3,
) -> f64 {
    let r = p.measured_rulings(z0, t).unwrap();
    let z = if (near.z - r.z_bottom).abs() < (near.z - r.z_top).abs() {
        r.z_bottom
    } else {
        r.z_top
    };
    // (The strip's ends, and how far it passes from the point.)
    let mut nearest: Option<(f64, glam::DVec3, glam::DVec3)> = None;
    for (li, l) in r.loops.iter().enumerate() {
        let n = l.len();
        for k in 0..n {
            let ends = (r.end_at(li, k, z), r.end_at(li, (k + 1) % n, z));
            let (Some(a), Some(b)) = ends else { continue };
            if l[k].at.face != l[(k + 1) % n].at.face {
                continue;
            }
            let along = ((near - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
            let d = (a.lerp(b, along) - near).length();
            if nearest.is_none_or(|(e, _, _)| d < e) {
                nearest = Some((d, a, b));
            }
        }
    }
    let (_, a, b) = nearest.expect("the layer has strips");
    (1..=8)
        .map(|i| brute_force_distance(m, tests, a.lerp(b, i as f64 / 9.0)))
        .fold(0.0, f64::max)
}

/// Strips whose model (the cubic from its rulings' end distances and
/// gradients) does not hold, on real files: the cusp height is at least
/// the largest distance from the part of 8 points along the strip by
/// brute force, and the distance where it is reported.
/// - `hammer.iges`'s 5.07 mm layer at z = 23476.13681 (a layer of its plan
///   at 0.1 mm): ruling 95 of loop 2 runs onto a face beyond the one it
///   lies on, and its first foot at the bottom plane is a far local
///   minimum, -0.0709 mm where the end lies 1.7e-6 mm from the part. The
///   strip's model from that foot's value and gradient peaked at 0.0068
///   mm, and the layer read 0.0081 mm where the strip runs 0.0676 mm
///   outside.
/// - `occ22470.igs`'s 0.338 mm layer at z = 115.66 (its guaranteed plan at
///   0.1 mm, under the step at z = 116): the gradients at a strip's ends
///   at the top plane turn apart, and the layer read 0.1921 mm where the
///   strip runs 0.1974 mm outside.
#[test]
fn a_strip_whose_model_fails_is_searched_on_real_files() {
    use trusurf_geometry::glam::DVec3;
    let Some(dir) = fixtures_or_skip("a_strip_whose_model_fails_is_searched_on_real_files") else {
        return;
    };
    let mut failures = Vec::new();
    for (name, (z0, t), near, over) in [
        (
            "hammer.iges",
            (23476.13681, 5.069241792989487),
            DVec3::new(1176.706, 21083.142, 23476.13681),
            0.05,
        ),
        (
            "occ22470.igs",
            (115.66176948307874, 0.3382305169212003),
            DVec3::new(115.0654899246249, 20.441696309582973, 115.99910957794513),
            0.193,
        ),
    ] {
        let settings = PlanSettings::new(0.1, ThicknessDb::default_db());
        on_real_file(&dir, name, settings, |m, p, tests| {
            let (e, _) = p.exact_layer(z0, t).unwrap();
            let independent = strip_by_brute_force(p, (m, tests), (z0, t), near);
            let layer = format!("{name} z {z0}");
            failures.extend(cusp_failures(&layer, m, tests, &e));
            if e.cusp < independent - 1e-6 || independent < over {
                failures.push(format!(
                    "{layer}: cusp {} against {independent} by brute force along the strip",
                    e.cusp
                ));
            }
        });
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
