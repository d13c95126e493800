//! Material tolerance (`slicer::placement`), checked with the signed exact
//! error of the layered part as cut:
//! - `outtol` leaves no point of any layer's boundary inside the CAD
//!   surface, `intol` none outside, on `revolved_3surf` (a concave spline,
//!   a cone, a dome) and `wavy_vase` (ten inflections), with the paper's
//!   rulings and with rulings limited to a machine's tilt;
//! - `minerr` is never worse than the paper's placement (each ruling's
//!   signed range is centred on zero, where the paper's contains zero);
//! - two neighbouring rulings that cross are found and merged, a crease
//!   ruling kept; many, chained, merged as along a list that shrinks as
//!   they are.

use trusurf_slicer::placement::resolve_crossings;
use trusurf_slicer::{
    Placement, Plan, PlanSettings, Planner, SectionOptions, Sectioner, ThicknessDb,
};
use trusurf_testkit::fixtures_or_skip;

/// What a placement may leave on the wrong side: what its passes settle
/// to, a thousandth of the section's chord tolerance (0.001 mm here).
const SETTLED: f64 = 1e-6;

/// The plan at 0.1 mm (its rulings limited to `max_tilt` radians where
/// given), cut and verified with each placement.
fn placed(m: &trusurf_geometry::Model, max_tilt: Option<f64>) -> Vec<(Placement, Plan)> {
    let s = Sectioner::new(m, SectionOptions::for_model(m).0);
    let mut settings = PlanSettings::new(0.1, ThicknessDb::default_db());
    settings.max_tilt = max_tilt;
    let p = Planner::new(&s, settings).unwrap();
    let plan = p.plan(&mut |_| {}).unwrap();
    [
        Placement::Mid,
        Placement::Outtol,
        Placement::Intol,
        Placement::Minerr,
    ]
    .into_iter()
    .map(|placement| {
        let mut plan = plan.clone();
        let cut = p.cut(&mut plan, placement).unwrap();
        p.verify_cut(&mut plan, &cut);
        (placement, plan)
    })
    .collect()
}

#[test]
fn outtol_and_intol_keep_the_promised_side_on_every_layer() {
    let Some(dir) = fixtures_or_skip("outtol_and_intol_keep_the_promised_side_on_every_layer")
    else {
        return;
    };
    // (And with the rulings limited to a machine's 40 degrees: no longer
    // tangents where the surface is flatter, placed all the same.)
    let cases = ["revolved_3surf_b128.igs", "wavy_vase_b128.igs"]
        .into_iter()
        .flat_map(|f| [(f, None), (f, Some(40f64.to_radians()))]);
    for (file, max_tilt) in cases {
        let m = trusurf_iges::read_file(&dir.join(file)).unwrap();
        let plans = placed(&m, max_tilt);
        let file = format!("{file} (max tilt {max_tilt:?})");
        let of = |want: Placement| &plans.iter().find(|(p, _)| *p == want).unwrap().1;
        let (mid, outtol, intol, minerr) = (
            of(Placement::Mid),
            of(Placement::Outtol),
            of(Placement::Intol),
            of(Placement::Minerr),
        );
        // The paper's placement has material on both sides somewhere.
        let most = |p: &Plan, f: fn(&trusurf_slicer::Layer) -> Option<f64>| {
            p.layers.iter().filter_map(f).fold(0.0f64, f64::max)
        };
        assert!(most(mid, |l| l.actual_inside) > 0.01, "{file}");
        assert!(most(mid, |l| l.actual_outside) > 0.01, "{file}");
        for (k, l) in outtol.layers.iter().enumerate() {
            let inside = l.actual_inside.unwrap();
            assert!(
                inside <= SETTLED,
                "{file} outtol layer {k}: {inside} mm inside"
            );
        }
        for (k, l) in intol.layers.iter().enumerate() {
            let outside = l.actual_outside.unwrap();
            assert!(
                outside <= SETTLED,
                "{file} intol layer {k}: {outside} mm outside"
            );
        }
        // The move is the in-plane difference: the material on the other
        // side is what the paper's placement had in all (to what the
        // strips add).
        for (k, (m, l)) in mid.layers.iter().zip(&minerr.layers).enumerate() {
            let worst =
                |l: &trusurf_slicer::Layer| l.actual_inside.unwrap().max(l.actual_outside.unwrap());
            assert!(
                worst(l) <= worst(m) + SETTLED,
                "{file} minerr layer {k}: {} against {} at mid",
                worst(l),
                worst(m)
            );
        }
    }
}

/// The built-in sample's rulings for the layer 100..110 mm.
fn sample_rulings() -> trusurf_slicer::exact::LayerRulings {
    let m = trusurf_geometry::sample::by_name("case-study")
        .unwrap()
        .unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let p = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db())).unwrap();
    p.rulings(100.0, 10.0).unwrap()
}

#[test]
fn crossing_rulings_are_found_and_merged() {
    let mut r = sample_rulings();
    let n = r.loops[0].len();
    assert!(r.loops[0].len() > 20);
    assert!(resolve_crossings(&mut r.clone(), 1e-6).is_empty());
    // Tilt ruling 10 along the contour until it passes its neighbour:
    // over the layer's 10 mm its top moves 3 point spacings on.
    let g = r.loops[0][10];
    let spacing = (r.loops[0][11].at.xyz - g.at.xyz).length();
    let tilted = (g.cutting + g.tangent * (6.0 * spacing / 10.0)).normalize();
    r.loops[0][10].cutting = tilted;
    let found = resolve_crossings(&mut r, 1e-6);
    assert!(
        !found.is_empty(),
        "the tilted ruling crosses its neighbours"
    );
    assert!(found.iter().all(|c| c.contour_loop == 0));
    let near = |c: &trusurf_slicer::exact::RulingAt| {
        (glam::DVec3::from_array(c.xyz) - g.at.xyz).length() < 10.0 * spacing + 10.0
    };
    assert!(found.iter().all(near), "{found:?}");
    assert_eq!(r.loops[0].len(), n - found.len());
    // What is left crosses nowhere.
    assert!(resolve_crossings(&mut r, 1e-6).is_empty());
}

#[test]
fn a_crossing_keeps_the_crease() {
    let mut r = sample_rulings();
    // Ruling 11 is a crease; ruling 10, before it, leans on past it (its
    // top 1.5 spacings on, its bottom 1.5 back: ruling 9 is taken out so
    // that only the crease is crossed).
    r.loops[0][11].crease = true;
    let crease_at = r.loops[0][11].at.xyz;
    let g = r.loops[0][10];
    let spacing = (g.at.xyz - crease_at).length();
    r.remove(0, 9);
    r.loops[0][9].cutting = (g.cutting + g.tangent * (3.0 * spacing / 10.0)).normalize();
    let found = resolve_crossings(&mut r, 1e-6);
    assert!(!found.is_empty());
    assert!(
        r.loops[0].iter().any(|q| q.crease && q.at.xyz == crease_at),
        "the crease ruling was dropped"
    );
    assert!(!r.loops[0].iter().any(|q| q.at.xyz == g.at.xyz));
    assert!(resolve_crossings(&mut r, 1e-6).is_empty());
}

/// Crossings merged as along a list that shrinks as they are (each drop
/// moving the later rulings up, the walk stepping back after a ruling is
/// dropped for its successor): the reference the ring walk must equal.
fn merged_along_a_list(
    r: &mut trusurf_slicer::exact::LayerRulings,
    min_step: f64,
) -> Vec<(usize, usize, [f64; 3])> {
    let mut found = Vec::new();
    for li in 0..r.loops.len() {
        let mut k = 0;
        while r.loops[li].len() > 3 && k < r.loops[li].len() {
            let kn = (k + 1) % r.loops[li].len();
            let (Some((b0, t0)), Some((b1, t1))) = (r.ends(li, k), r.ends(li, kn)) else {
                k += 1;
                continue;
            };
            let (db, dt) = ((b1 - b0).truncate(), (t1 - t0).truncate());
            if db.length() <= min_step || dt.length() <= min_step || db.dot(dt) >= 0.0 {
                k += 1;
                continue;
            }
            found.push((li, kn, (0.25 * (b0 + b1 + t0 + t1)).to_array()));
            let vertex = |g: &trusurf_slicer::contour::PointGeometry| g.crease || g.at.junction;
            if vertex(&r.loops[li][kn]) && !vertex(&r.loops[li][k]) {
                r.remove(li, k);
                k = k.saturating_sub(1);
            } else {
                r.remove(li, kn);
                if kn < k {
                    k -= 1;
                }
            }
        }
    }
    found
}

/// Many crossings in one loop, chained (rulings leaning on past two
/// neighbours), against creases (kept: the walk steps back to test the
/// ruling before against them) and at the loop's start (its first ruling
/// leaning back): the rulings kept and the crossings
/// found, in order and with their places, are those of the list walk.
#[test]
fn crossings_are_merged_as_along_a_shrinking_list() {
    let mut r = sample_rulings();
    let n = r.loops[0].len();
    assert!(n > 60, "{n} rulings");
    // Ruling `k` leaned along the loop so that its ends lie `spacings`
    // of its own spacing on (top) and back (bottom) at the layer's planes,
    // 5 mm from its cut height.
    let mut lean = |k: usize, spacings: f64| {
        let g = r.loops[0][k];
        let kn = (k + 1) % n;
        let spacing = (r.loops[0][kn].at.xyz - g.at.xyz).length();
        let slope = spacings * spacing / 5.0;
        r.loops[0][k].cutting = (g.cutting + g.tangent * slope).normalize();
    };
    // (Neighbours cross where their offsets differ by more than the
    // rulings between them, plus one.)
    for c in (10..n - 8).step_by(16) {
        // A crease at c, unleaned, after a fan of rulings leaning on: c - 1
        // crosses it and goes, then the walk steps back and c - 2, which
        // crosses neither c - 1 nor c - 3, goes too.
        for (back, offset) in [(1, 2.2), (2, 2.5), (3, 1.8), (4, 1.0), (5, 0.2)] {
            lean(c - back, offset);
        }
        // Eight on, a ruling leaning past two neighbours (a chain).
        lean(c + 8, 2.5);
    }
    // The first ruling leaning back past its neighbours.
    lean(0, -1.5);
    for c in (10..n - 8).step_by(16) {
        r.loops[0][c].crease = true;
    }
    let mut reference = r.clone();
    let expected = merged_along_a_list(&mut reference, 1e-6);
    let found = resolve_crossings(&mut r, 1e-6);
    assert!(expected.len() > 20, "{} crossings", expected.len());
    let found: Vec<(usize, usize, [f64; 3])> = found
        .iter()
        .map(|c| (c.contour_loop, c.point, c.xyz))
        .collect();
    assert_eq!(found, expected);
    let points = |r: &trusurf_slicer::exact::LayerRulings| {
        r.loops[0].iter().map(|g| g.at.xyz).collect::<Vec<_>>()
    };
    assert_eq!(points(&r), points(&reference));
    assert_eq!(r.by_cusp, reference.by_cusp);
    assert_eq!(r.shift, reference.shift);
}
