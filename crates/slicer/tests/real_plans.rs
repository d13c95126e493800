//! Plans of the closed models among the files real CAD systems exported
//! (`real/occt/` of the fixtures) at 0.1 mm: every one plans, no layer's
//! prediction is NaN or a number astronomically small from a broken
//! contour, every layer has a closed loop, and no layer leaves contour
//! pieces that do not close.

use trusurf_slicer::{PlanSettings, Planner, SectionOptions, Sectioner, ThicknessDb};
use trusurf_testkit::{fixtures_or_skip, REAL_CLOSED_MODELS};

/// Plan settings at `tol` that judge every layer by its exact error.
fn guaranteed(tol: f64) -> PlanSettings {
    let mut settings = PlanSettings::new(tol, ThicknessDb::default_db());
    settings.inflection = trusurf_slicer::Inflection::Exact;
    settings
}

/// A positive prediction below this (mm) comes from a broken contour.
const ASTRONOMICALLY_SMALL: f64 = 1e-12;

#[test]
fn closed_real_models_plan_at_0_1_mm() {
    let Some(dir) = fixtures_or_skip("closed_real_models_plan_at_0_1_mm") else {
        return;
    };
    let mut failures = Vec::new();
    for name in REAL_CLOSED_MODELS {
        let m = trusurf_iges::read_file(&dir.join("real/occt").join(name)).unwrap();
        let (o, _) = SectionOptions::for_model(&m);
        let s = Sectioner::new(&m, o);
        let plan = match Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db()))
            .unwrap()
            .plan(&mut |_| {})
        {
            Ok(p) => p,
            Err(e) => {
                failures.push(format!("{name}: {e}"));
                continue;
            }
        };
        assert!(!plan.layers.is_empty(), "{name}");
        for l in &plan.layers {
            if let Some(e) = l.predicted_error {
                if !(e == 0.0 || e >= ASTRONOMICALLY_SMALL) {
                    failures.push(format!("{name} layer {}: predicted {e}", l.index));
                }
            }
            if l.loops == 0 {
                failures.push(format!("{name} layer {}: no loop", l.index));
            }
        }
        let open = plan.summary.heights_with_open_pieces;
        if open > 0 {
            failures.push(format!("{name}: {open} layers with open pieces"));
        }
        // The layers stack: each starts where the last ended, from the
        // part's bottom to its top to the plan's height resolution (the
        // bearing's boundaries less than half a fill quantum apart left
        // slivers of up to 0.5 um unfilled).
        let (zmin, zmax) = s.z_range();
        let ends = (plan.layers[0].z_bottom, plan.layers.last().unwrap().z_top);
        let quantum = trusurf_slicer::plan::FILL_QUANTUM;
        if (ends.0 - zmin).abs() > quantum || (ends.1 - zmax).abs() > quantum {
            failures.push(format!(
                "{name}: layers span {ends:?}, the part {:?}",
                (zmin, zmax)
            ));
        }
        for w in plan.layers.windows(2) {
            if w[0].z_top != w[1].z_bottom {
                failures.push(format!(
                    "{name}: layer {} ends at {}, layer {} starts at {}",
                    w[0].index, w[0].z_top, w[1].index, w[1].z_bottom
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Where a section loop is born or two merge at a vertex, a layer ends:
/// `UKI60998.igs` (a block with a pocket of planar and ruled walls) gets a
/// loop at the pocket's lowest corner, z = -30 - 15 (sqrt 2 - 1), which
/// merges with the outer loop at z = -15 - 5 sqrt 2 (the design's closed
/// forms; the file writes its numbers to single precision, 102.49999817
/// for 102.5, so they hold to that); before, layers ran across both and
/// their exact error was 28 mm. Every layer's planes (just inside) now cut as
/// many loops as its mid-height.
#[test]
fn layers_end_where_loops_are_born_or_merge() {
    let Some(dir) = fixtures_or_skip("layers_end_where_loops_are_born_or_merge") else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("real/occt/UKI60998.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let plan = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db()))
        .unwrap()
        .plan(&mut |_| {})
        .unwrap();
    let sqrt2 = 2f64.sqrt();
    // Single precision over the part's 100 mm.
    let written = f64::from(f32::EPSILON) * 100.0;
    for event in [-30.0 - 15.0 * (sqrt2 - 1.0), -15.0 - 5.0 * sqrt2] {
        assert!(
            plan.boundaries.iter().any(|b| (b - event).abs() < written),
            "no boundary at {event}: {:?}",
            plan.boundaries
        );
    }
    for l in &plan.layers {
        let t = l.z_top - l.z_bottom;
        let loops = |z: f64| s.section(z).loops.len();
        let mid = loops(l.z_bottom + 0.5 * t);
        for z in [l.z_bottom + 1e-3 * t, l.z_top - 1e-3 * t] {
            assert_eq!(loops(z), mid, "layer {} at z = {z}", l.index);
        }
    }
}

/// `UKI60998.igs` (I-DEAS): a pocket whose flat 45-degree wall meets an
/// oblique cylinder along a curved edge that runs through the layers at a
/// slant. A crease's ruling is the chord of that edge between the layer's
/// planes: its ends are the vertices of the exact sections there (the
/// edge's tangent at mid-height missed them by up to 0.8 mm in 0.2 mm
/// layers), and so are its neighbours' limits.
#[test]
fn crease_rulings_meet_the_edge_at_both_planes() {
    let Some(dir) = fixtures_or_skip("crease_rulings_meet_the_edge_at_both_planes") else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("real/occt/UKI60998.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let planner = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db())).unwrap();
    let mut creases = 0;
    for (z0, t) in [(-36.0, 0.2), (-34.5, 2.0), (-25.0, 1.5), (-21.5, 0.5)] {
        let r = planner.rulings(z0, t).unwrap();
        let sections = [s.section(z0), s.section(z0 + t)];
        for (li, l) in r.loops.iter().enumerate() {
            for (k, g) in l.iter().enumerate() {
                let Some((other, _)) = g.at.alt.filter(|a| g.crease && a.0 != g.at.face) else {
                    continue;
                };
                let (bottom, top) = r.ends(li, k).unwrap();
                for (end, sec) in [bottom, top].into_iter().zip(&sections) {
                    // The nearest junction of the same two faces there.
                    let d = sec
                        .loops
                        .iter()
                        .flat_map(|l| &l.points)
                        .filter(|p| p.joins(g.at.face, other))
                        .map(|p| (p.xyz - end).length())
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        d <= 1e-9,
                        "z0 {z0}, t {t}: crease {k} of loop {li} ends {d} mm from the edge at z = {}",
                        sec.z
                    );
                    creases += 1;
                }
            }
        }
    }
    assert!(creases >= 16, "only {creases} crease ends checked");
}

/// `UKI60998.igs` (a block with oblique cylindrical pockets) has a pocket
/// born at the lowest point of an oblique edge, (15 - 5 sqrt 2, -50,
/// -15 (1 + sqrt 2)), and a pocket that breaks through into the outside at
/// the lowest point of another, (15 + 5 sqrt 2, -50, -(15 + 5 sqrt 2)).
/// The loops grow from those points like the square root of the height,
/// so the paper's rulings (tangents at mid-height) end far from them at
/// the event's plane (0.84 mm in the thinnest sheet, 0.2 mm): the rulings
/// that miss the section there by more than the tolerance are moved onto
/// it and judged along their length, and the crease ruling runs down its
/// edge into the vertex. With the exact error guaranteed, the layer
/// above the birth then meets the tolerance with a sheet thicker than the
/// thinnest, and the crease of the merge layer ends on its vertex.
#[test]
fn rulings_converge_to_the_vertex_where_a_pocket_is_born_or_breaks_through() {
    use trusurf_slicer::LimitedBy;
    let Some(dir) =
        fixtures_or_skip("rulings_converge_to_the_vertex_where_a_pocket_is_born_or_breaks_through")
    else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("real/occt/UKI60998.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let root2 = std::f64::consts::SQRT_2;
    let (birth, merge) = (-15.0 * (1.0 + root2), -(15.0 + 5.0 * root2));
    let planner = Planner::new(&s, guaranteed(0.1)).unwrap();
    let plan = planner.plan(&mut |_| {}).unwrap();
    let born = plan
        .layers
        .iter()
        .find(|l| (l.z_bottom - birth).abs() < 1e-6)
        .expect("a layer starts where the pocket is born");
    assert!(
        born.within_tolerance && born.limited_by != LimitedBy::ThinnestSheet,
        "the layer above the birth: {:?}, {:?} mm, {:?}",
        born.limited_by,
        born.actual_error,
        born.thickness
    );
    // The crease that rises from the merge vertex: its ruling's bottom end
    // is the vertex.
    let vertex = trusurf_geometry::glam::DVec2::new(15.0 + 5.0 * root2, -50.0);
    let r = planner.rulings(merge, 0.2).unwrap();
    let nearest = (0..r.loops.len())
        .flat_map(|li| (0..r.loops[li].len()).map(move |k| (li, k)))
        .filter(|&(li, k)| r.loops[li][k].crease)
        .filter_map(|(li, k)| r.ends(li, k))
        .map(|(bottom, _)| (bottom.truncate() - vertex).length())
        .fold(f64::INFINITY, f64::min);
    assert!(
        nearest <= 1e-6,
        "no crease ruling ends at the merge vertex: nearest {nearest} mm"
    );
}

/// `bug22566_test_Bad.igs` has a slot whose walls end at z = 7.49996 (an
/// edge's highest point) while the loop count stays one, so no topology
/// event makes it a layer boundary: the thinnest sheet across it, its
/// rulings from a contour without the slot, misses the slot's 18 mm by
/// 7.3 mm. Planned by the exact error, that layer is split at the vertex
/// (made to measure) where the part below it is nearer the tolerance.
#[test]
fn a_layer_no_sheet_makes_is_split_at_a_vertex_inside_it() {
    use trusurf_slicer::LimitedBy;
    let Some(dir) = fixtures_or_skip("a_layer_no_sheet_makes_is_split_at_a_vertex_inside_it")
    else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("real/occt/bug22566_test_Bad.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    // The slot's top: the file's edge extreme near 7.5.
    let top = trusurf_slicer::topology::candidate_heights(&s, 1e-6)
        .into_iter()
        .find(|h| (h - 7.5).abs() < 0.01)
        .expect("the slot's top is a candidate height");
    let planner = Planner::new(&s, guaranteed(0.1)).unwrap();
    let plan = planner.plan(&mut |_| {}).unwrap();
    let quantum = trusurf_slicer::plan::FILL_QUANTUM;
    let split = plan
        .layers
        .iter()
        .find(|l| (l.z_top - top).abs() <= quantum)
        .expect("a layer ends at the slot's top");
    assert_eq!(split.limited_by, LimitedBy::Custom);
    let (across, _) = planner.exact_layer(split.z_bottom, 0.2).unwrap();
    let below = split.actual_error.unwrap();
    assert!(
        below < across.judged,
        "split {below} mm against the thinnest sheet across the slot's top {} mm",
        across.judged
    );
}

/// A layer made to measure, and the count of layers over the tolerance,
/// are reported with the error that judged them: the exact error where
/// the plan is by the exact error (occ22470's layer under its step read
/// "predicted error 35.5953 mm" beside a prediction of 0.2457 mm), the
/// prediction otherwise.
#[test]
fn a_layer_made_to_measure_names_the_error_that_judged_it() {
    let Some(dir) = fixtures_or_skip("a_layer_made_to_measure_names_the_error_that_judged_it")
    else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("real/occt/bearing.iges")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    // Square edges too are judged by their exact error (their walls' cusp
    // height) in a plan by it.
    let mut square = guaranteed(0.1);
    square.edges = trusurf_slicer::Edges::Square;
    assert_eq!(square.judging_error(), "exact");
    assert_eq!(guaranteed(0.1).judging_error(), "exact");
    // (At 0.5 um, so that layers the sheets cannot make are over by their
    // exact error: at 0.1 mm every layer of this 0.03 mm part is within.)
    for (settings, by) in [
        (guaranteed(0.0005), "(exact error"),
        (
            PlanSettings::new(0.1, ThicknessDb::default_db()),
            "(predicted error",
        ),
    ] {
        let plan = Planner::new(&s, settings)
            .unwrap()
            .plan(&mut |_| {})
            .unwrap();
        let custom: Vec<&String> = plan
            .warnings
            .iter()
            .filter(|w| w.contains("needs a sheet made to"))
            .collect();
        assert!(!custom.is_empty(), "{:?}", plan.warnings);
        for w in custom {
            assert!(w.contains(by), "{w}");
        }
        if by == "(exact error" {
            assert!(
                plan.warnings
                    .iter()
                    .any(|w| w.contains("over the tolerance by their exact error")),
                "{:?}",
                plan.warnings
            );
        }
    }
}

/// The 0.1 mm `bearing.iges` (file resolution 1e-4 mm) meets its base's
/// neighbours with gaps of up to 1.3e-4 mm, wider than its join tolerance
/// (1.6e-5, 1e-4 of its size): the section a hair above the base does not
/// close (up to some 3e-4 mm above it; a hair above it the plane runs
/// along a trimming edge), and the first layer's exact error read
/// unbounded. Its section is now taken where it first closes, by decades,
/// within a quarter of the layer; every layer is measured.
#[test]
fn a_base_whose_section_closes_only_above_the_files_accuracy_is_measured_there() {
    let Some(dir) = fixtures_or_skip(
        "a_base_whose_section_closes_only_above_the_files_accuracy_is_measured_there",
    ) else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("real/occt/bearing.iges")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let p = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db())).unwrap();
    let mut plan = p.plan(&mut |_| {}).unwrap();
    p.verify(&mut plan).unwrap();
    for l in &plan.layers {
        assert!(
            l.actual_error.is_some_and(f64::is_finite),
            "layer {} [{}, {}]: {:?}",
            l.index,
            l.z_bottom,
            l.z_top,
            l.actual_error
        );
    }
    let first = &plan.layers[0];
    let (z0, t) = (first.z_bottom, first.thickness);
    let at = p.measured_plane(z0, z0, t);
    let hair = trusurf_slicer::plan::INSIDE_STEP * t;
    assert!(at > z0 + hair && at <= z0 + trusurf_slicer::plan::INSIDE_MAX_SHARE * t);
    // (The depth a decade less leaves it open.)
    let less = z0 + (at - z0) / trusurf_slicer::plan::INSIDE_DECADE;
    assert!(!s.trace(less, false).open_pieces.is_empty(), "at {less}");
    let closed = s.trace(at, true);
    assert!(
        closed.open_pieces.is_empty() && closed.loops.len() == 1,
        "at {at}"
    );
}

/// `hammer.iges`: along a horizontal edge 4.1 m long at z = 22655.62754
/// two loops are born (faces rising from the edge), so thin a hair (1e-6
/// of a 0.2 mm layer) above it that the tracer does not see them. The
/// layer's bottom section held the old loop alone, and the ruling ends of
/// the new loops were measured against it, 6.5 m away: an in-plane
/// difference of 6512 mm. The section is now taken where it has the loops
/// the part has above the edge (three; seen 2e-5 mm up, not 2e-6), the
/// nearest depth by decades within a quarter of the layer.
#[test]
fn loops_born_along_a_horizontal_edge_are_measured_where_the_section_shows_them() {
    let Some(dir) = fixtures_or_skip(
        "loops_born_along_a_horizontal_edge_are_measured_where_the_section_shows_them",
    ) else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("real/occt/hammer.iges")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let p = Planner::new(&s, guaranteed(0.1)).unwrap();
    let (z0, t) = (22655.62754, 0.2);
    let loops = |z: f64| s.trace(z, false).loops.len();
    assert_eq!(loops(z0 + 0.5 * t), 3);
    let hair = trusurf_slicer::plan::INSIDE_STEP * t;
    assert_eq!(
        loops(z0 + hair),
        1,
        "the tracer sees the new loops a hair up"
    );
    let at = p.measured_plane(z0, z0, t);
    assert!(
        at > z0 + hair && at <= z0 + trusurf_slicer::plan::INSIDE_MAX_SHARE * t,
        "bottom plane at {at}"
    );
    assert_eq!(loops(at), 3, "at {at}");
    let (e, _) = p.exact_layer(z0, t).unwrap();
    assert!(e.inplane < 1.0, "in-plane difference {}", e.inplane);
}

/// `UKI60998.igs` at 0.1 mm by the exact error: the gap from its join at
/// z = -22.3 to the merge at -22.0711 is 0.2289 mm, a 0.2 mm sheet and a
/// rest no sheet fills. Made to measure as one layer (the last sheet and
/// the rest), it read 0.159 mm; the sheet (0.053 mm) and the rest made to
/// measure alone (0.029 mm) are both within the tolerance, and are laid.
#[test]
fn a_rest_made_to_measure_alone_keeps_the_sheet_below_it_within_the_tolerance() {
    let Some(dir) = fixtures_or_skip(
        "a_rest_made_to_measure_alone_keeps_the_sheet_below_it_within_the_tolerance",
    ) else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("real/occt/UKI60998.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let plan = Planner::new(&s, guaranteed(0.1))
        .unwrap()
        .plan(&mut |_| {})
        .unwrap();
    let merge = -15.0 - 5.0 * 2f64.sqrt();
    let under: Vec<_> = plan
        .layers
        .iter()
        .filter(|l| l.z_bottom >= -22.3 - 1e-9 && l.z_top <= merge + 1e-5)
        .collect();
    assert_eq!(under.len(), 2, "{under:?}");
    assert!((under[0].thickness - 0.2).abs() < 1e-9 && under[0].sheet.is_some());
    assert_eq!(under[1].limited_by, trusurf_slicer::LimitedBy::Custom);
    assert!(under[1].thickness < 0.03);
    for l in under {
        let e = l.actual_error.unwrap();
        assert!(
            e <= 0.1,
            "layer {} [{}, {}]: {e}",
            l.index,
            l.z_bottom,
            l.z_top
        );
    }
}

/// A guaranteed plan within a machine's tilt on a real file (`UKI60998`,
/// some of whose rulings lean further than 30 degrees unlimited): no
/// ruling of any layer leans further than the limit, and every layer over
/// the tolerance by its exact error is one not even the thinnest sheet
/// (or a sheet made to measure) makes within it.
#[test]
fn a_guaranteed_plan_within_a_tilt_limit_holds_on_a_real_file() {
    let Some(dir) = fixtures_or_skip("a_guaranteed_plan_within_a_tilt_limit_holds_on_a_real_file")
    else {
        return;
    };
    let m = trusurf_iges::read_file(&dir.join("real/occt/UKI60998.igs")).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let max = 30.0f64;
    let mut settings = guaranteed(0.1);
    settings.max_tilt = Some(max.to_radians());
    let p = Planner::new(&s, settings).unwrap();
    let plan = p.plan(&mut |_| {}).unwrap();
    let mut at_limit = 0;
    for l in &plan.layers {
        for tilt in p.rulings(l.z_bottom, l.thickness).unwrap().tilts() {
            let tilt = tilt.to_degrees();
            assert!(tilt <= max + 1e-9, "layer {}: {tilt} deg", l.index);
            at_limit += usize::from(tilt > max - 1e-9);
        }
        let e = l.actual_error.unwrap_or(f64::INFINITY);
        assert!(
            e <= 0.1
                || matches!(
                    l.limited_by,
                    trusurf_slicer::LimitedBy::ThinnestSheet | trusurf_slicer::LimitedBy::Custom
                ),
            "layer {} [{}, {}]: {e} mm, {:?}",
            l.index,
            l.z_bottom,
            l.z_top,
            l.limited_by
        );
    }
    assert!(at_limit > 0, "no ruling was limited");
}
