//! Plans of the closed models among the files real CAD systems exported
//! (`real/occt/` of the fixtures) at 0.1 mm: every one plans, no layer's
//! prediction is NaN or a number astronomically small from a broken
//! contour, every layer has a closed loop, and no layer leaves contour
//! pieces that do not close.

use trusurf_slicer::{PlanSettings, Planner, SectionOptions, Sectioner, ThicknessDb};
use trusurf_testkit::{fixtures_or_skip, REAL_CLOSED_MODELS};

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
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
