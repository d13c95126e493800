//! The plots of a plan, written as SVG and PNG from the built-in sample
//! part (no fixtures needed): the files are what their names say, written
//! whole (no temporary file left), with the axes and legend labelled.

use trusurf_output::plot_plan;
use trusurf_slicer::{PlanSettings, Planner, SectionOptions, Sectioner, ThicknessDb};

fn verified_plan() -> trusurf_slicer::Plan {
    let m = trusurf_geometry::sample::case_study().unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let p = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db())).unwrap();
    let mut plan = p.plan(&mut |_| {}).unwrap();
    p.verify(&mut plan).unwrap();
    plan
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("trusurf-plot-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn plots_are_written_as_svg_and_png() {
    let plan = verified_plan();
    let dir = temp_dir("formats");
    let svg = dir.join("errors.svg");
    plot_plan(&plan, 0.1, "case study", &svg).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg"));
    for label in [
        "height z (mm)",
        "error (mm)",
        "thickness (mm)",
        "tolerance 0.1 mm",
        "exact",
        "predicted (local circle, eqs 1-3)",
    ] {
        assert!(text.contains(label), "no {label:?} in the SVG");
    }
    let png = dir.join("errors.png");
    plot_plan(&plan, 0.1, "case study", &png).unwrap();
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // Nothing but the two plots is left in the folder.
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    names.sort();
    assert_eq!(names, ["errors.png", "errors.svg"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_plot_with_another_extension_is_refused() {
    let plan = verified_plan();
    let dir = temp_dir("refused");
    let e = plot_plan(&plan, 0.1, "case study", &dir.join("errors.pdf")).unwrap_err();
    assert!(e.to_string().contains(".svg or .png"), "{e}");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    let _ = std::fs::remove_dir_all(&dir);
}
