//! The `trusurf` binary end to end, in a temporary folder.

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

fn trusurf(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trusurf"))
        .args(args)
        .output()
        .expect("run trusurf")
}

/// `trusurf args`, which must succeed (else its stderr is the failure).
fn trusurf_ok(args: &[&str]) -> Output {
    let out = trusurf(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn ok_json(args: &[&str]) -> Value {
    let out = trusurf_ok(args);
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// A fresh temporary folder for one test.
fn temp_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("trusurf-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bbox(j: &Value) -> ([f64; 3], [f64; 3]) {
    let f = |k: &str| {
        let a = j["bbox"][k].as_array().unwrap();
        [
            a[0].as_f64().unwrap(),
            a[1].as_f64().unwrap(),
            a[2].as_f64().unwrap(),
        ]
    };
    (f("min"), f("max"))
}

#[test]
fn info_on_the_built_in_sample() {
    let j = ok_json(&["info", "--sample", "case-study", "--json"]);
    assert_eq!(j["surfaces"], 4);
    assert_eq!(j["units"], "MM");
    assert_eq!(j["entity_counts"]["128"], 4);
    let (lo, hi) = bbox(&j);
    assert!((hi[2] - 200.0).abs() < 1e-9 && lo[2].abs() < 1e-9);
    assert!((hi[0] - 70.0).abs() < 1e-9 && (lo[0] + 70.0).abs() < 1e-9);
    assert!(j["warnings"].as_array().unwrap().is_empty());
    let out = trusurf(&["info", "--sample", "case-study"]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("surfaces    4") && text.contains("bbox z"),
        "{text}"
    );
}

#[test]
fn sample_writes_an_iges_file_that_reads_back() {
    let d = temp_dir("sample");
    let f = d.join("case.igs");
    trusurf_ok(&["sample", "case-study", "-o", f.to_str().unwrap()]);
    let a = ok_json(&["info", "--sample", "case-study", "--json"]);
    let b = ok_json(&["info", f.to_str().unwrap(), "--json"]);
    assert_eq!(a["bbox"], b["bbox"]);
    assert_eq!(b["surfaces"], 4);
    // No temporary file is left behind.
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(left.len(), 1, "{left:?}");
}

#[test]
fn orientation_turns_the_chosen_axis_to_z() {
    let j = ok_json(&["info", "--sample", "case-study", "--json", "--axis", "x"]);
    let (lo, hi) = bbox(&j);
    // Model +x becomes +z: the 200 mm height now lies along a horizontal axis.
    assert!(
        (hi[2] - 70.0).abs() < 1e-9 && (lo[2] + 70.0).abs() < 1e-9,
        "{lo:?} {hi:?}"
    );
    let height = (0..2).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    assert!((height - 200.0).abs() < 1e-9);
    let j = ok_json(&["info", "--sample", "case-study", "--json", "--axis", "-z"]);
    let (lo, hi) = bbox(&j);
    assert!(
        (lo[2] + 200.0).abs() < 1e-9 && hi[2].abs() < 1e-9,
        "{lo:?} {hi:?}"
    );
    let j = ok_json(&["info", "--sample", "case-study", "--json", "--up", "0,0,2"]);
    assert!((bbox(&j).1[2] - 200.0).abs() < 1e-9);
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let d = temp_dir("bad");
    let f = d.join("broken.igs");
    std::fs::write(&f, "this is not an IGES file\n").unwrap();
    for args in [
        vec!["info", f.to_str().unwrap()],
        vec!["info", "missing-file.igs"],
        vec!["info", "part.step"],
        vec!["info", "--sample", "nope"],
        vec!["info", "--sample", "case-study", "--up", "0,0,0"],
    ] {
        let out = trusurf(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        assert!(err.starts_with("trusurf: error:"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let out = trusurf(&["info", f.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("broken.igs:1"));
}

#[test]
fn info_on_fixtures() {
    let Some(dir) = trusurf_testkit::fixtures_or_skip("info_on_fixtures") else {
        return;
    };
    let f = dir.join("sphere_r50_inch.igs");
    let j = ok_json(&["info", f.to_str().unwrap(), "--json"]);
    assert_eq!(j["units"], "INCH");
    assert_eq!(j["scale_to_mm"], 25.4);
    let (lo, hi) = bbox(&j);
    assert!((hi[2] - 100.0).abs() < 1e-9 && (lo[0] + 50.0).abs() < 1e-9);
    let f = dir.join("real/igesio_sample_curves.igs");
    let out = trusurf(&["info", f.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no surfaces"));
}

#[test]
fn slice_the_built_in_sample_writes_a_plan() {
    let d = temp_dir("slice");
    let f = d.join("plan.json");
    let out = trusurf_ok(&[
        "slice",
        "--sample",
        "case-study",
        "--tol",
        "0.05",
        "--json",
        f.to_str().unwrap(),
    ]);
    let table = String::from_utf8(out.stdout).unwrap();
    assert!(
        table.contains("limited_by") && table.contains("layers, build height 200"),
        "{table}"
    );
    let j: Value = serde_json::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
    let layers = j["layers"].as_array().unwrap();
    assert_eq!(
        j["summary"]["layers"].as_u64().unwrap() as usize,
        layers.len()
    );
    assert!(layers.len() > 20);
    assert!((j["summary"]["build_height"].as_f64().unwrap() - 200.0).abs() < 1e-9);
    assert_eq!(j["settings"]["tolerance"].as_f64().unwrap(), 0.05);
    assert!(j["model"]["bbox"]["max"].is_array());
    for key in [
        "index",
        "z_bottom",
        "z_top",
        "thickness",
        "predicted_error",
        "actual_error",
        "inflection",
        "limited_by",
        "loops",
        "points",
    ] {
        assert!(layers[0].get(key).is_some(), "layer key {key}");
    }
    // Without --verify the exact error is not measured.
    assert!(layers[0]["actual_error"].is_null());
    assert!(j["summary"]["layers_over_tolerance_actual"].is_null());
    let mut z = 0.0;
    for l in layers {
        assert_eq!(l["z_bottom"].as_f64().unwrap(), z);
        z = l["z_top"].as_f64().unwrap();
    }
    assert!((z - 200.0).abs() < 1e-9);
    // The user's number of contour points judges every layer.
    let pj = ok_json(&[
        "slice",
        "--sample",
        "case-study",
        "--tol",
        "0.05",
        "--points",
        "24",
        "--json",
        "-",
    ]);
    assert!(pj["layers"]
        .as_array()
        .unwrap()
        .iter()
        .all(|l| l["points"].as_u64().unwrap() >= 24));
    assert_eq!(pj["settings"]["points"]["per_loop"], 24);
    // JSON to stdout.
    let j = ok_json(&[
        "slice",
        "--sample",
        "case-study",
        "--json",
        "-",
        "--edges",
        "square",
    ]);
    assert!(j["layers"].as_array().unwrap().len() > layers.len());
}

#[test]
fn section_prints_loops_as_json() {
    let j = ok_json(&["section", "--sample", "case-study", "--z", "105", "--json"]);
    assert_eq!(j["z"], 105.0);
    let loops = j["loops"].as_array().unwrap();
    assert_eq!(loops.len(), 1);
    let r = 70.0 - 20.0 * 45.0 / 90.0;
    let len = loops[0]["length"].as_f64().unwrap();
    assert!(
        (len - std::f64::consts::TAU * r).abs() < 1e-6 * len,
        "{len}"
    );
    assert!(loops[0]["outer"].as_bool().unwrap());
    assert!(loops[0]["area"].as_f64().unwrap() > 0.0);
    // Twelve points of the hemisphere at z = 170, for a 2 mm layer.
    let samples_at_170 = |more: &[&str]| -> Vec<Value> {
        let mut args = vec![
            "section",
            "--sample",
            "case-study",
            "--z",
            "170",
            "--json",
            "--points",
            "12",
            "--thickness",
            "2",
        ];
        args.extend_from_slice(more);
        let j = ok_json(&args);
        let samples = j["loops"][0]["samples"].as_array().unwrap().clone();
        assert!(samples.len() >= 12);
        samples
    };
    for p in &samples_at_170(&[]) {
        let k = p["kappa"].as_f64().unwrap();
        assert!((k - 1.0 / 50.0).abs() < 1e-9, "hemisphere curvature {k}");
        assert!(
            p["c"][2].as_f64().unwrap() > 0.0,
            "cutting vector points up"
        );
    }
    // With the rulings limited to 20 degrees (the hemisphere slopes 23.6
    // degrees at z = 170): each cutting vector 20 degrees from the axis,
    // and the cusp height the largest distance of the ruling from the
    // sphere (centre (0, 0, 150), radius 50), sampled along it here.
    let centre = [0.0, 0.0, 150.0];
    for p in &samples_at_170(&["--max-tilt", "20"]) {
        let v = |key: &str| -> [f64; 3] {
            let a = p[key].as_array().unwrap();
            [0, 1, 2].map(|i| a[i].as_f64().unwrap())
        };
        let (x, c) = (v("xyz"), v("c"));
        let from_centre = |q: [f64; 3]| {
            ((q[0] - centre[0]).powi(2) + (q[1] - centre[1]).powi(2) + (q[2] - centre[2]).powi(2))
                .sqrt()
        };
        assert!(
            (from_centre(x) - 50.0).abs() < 1e-6,
            "{x:?} is on the sphere"
        );
        assert!((c[2] - 20f64.to_radians().cos()).abs() < 1e-12, "{c:?}");
        let cusp = (0..=400)
            .map(|i| {
                let dz = (i as f64 / 400.0 - 0.5) * 2.0;
                let q = [0, 1, 2].map(|k| x[k] + c[k] * dz / c[2]);
                (from_centre(q) - 50.0).abs()
            })
            .fold(0.0, f64::max);
        let stated = p["cusp"].as_f64().unwrap();
        assert!((stated - cusp).abs() < 1e-6, "cusp {stated} against {cusp}");
    }
}

#[test]
fn slice_and_section_reject_bad_settings() {
    let bad = [
        "slice --tol 0",
        "slice --tol -1",
        "slice --tol NaN",
        "slice --thicknesses 1,-2",
        "slice --thicknesses 1,x",
        "slice --uniform 0",
        "slice --uniform 0.0000001",
        "slice --thicknesses 0.0001",
        "slice --auto-alpha 100",
        "slice --max-tilt 0",
        "slice --max-tilt 91",
        "slice --max-tilt -5",
        "section --z 100 --max-tilt 0",
        "slice --max-tilt machine",
        "slice --points 0",
        "slice --spacing -1",
        "section --z 100 --chord-tol 1e-9",
        "section --z 100 --spacing -1",
        "section --z 100 --points 0",
        "section --z 250",
        "section --z -1",
    ];
    let runs = bad
        .iter()
        .map(|line| {
            let mut args: Vec<&str> = line.split_whitespace().collect();
            args.splice(1..1, ["--sample", "case-study"]);
            args
        })
        .chain([vec!["slice", "--sample", "case-study", "--thicknesses", ""]]);
    for args in runs {
        let out = trusurf(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(
            err.starts_with("trusurf: error:") && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
    // Refused by the argument parser, which says what is wrong.
    for (line, says) in [
        ("slice --machine 5axis", "--emit"),
        ("slice --placement sideways", "sideways"),
        ("slice --max-tilt steep", "steep"),
    ] {
        let mut args: Vec<&str> = line.split_whitespace().collect();
        args.splice(1..1, ["--sample", "case-study"]);
        let out = trusurf(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(
            err.contains("error:") && err.contains(says),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn the_readme_command_verifies_plots_and_guarantees() {
    // The README's first command: plan, exact error of every layer, plot.
    let d = temp_dir("verify");
    let (plan, plot) = (d.join("plan.json"), d.join("errors.png"));
    let out = trusurf_ok(&[
        "slice",
        "--sample",
        "case-study",
        "--tol",
        "0.05",
        "--verify",
        "--json",
        plan.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    let table = String::from_utf8(out.stdout).unwrap();
    assert!(
        table.contains("exact") && table.contains("OVER (exact)"),
        "{table}"
    );
    let j: Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    let layers = j["layers"].as_array().unwrap();
    for l in layers {
        for key in ["actual_error", "actual_inplane", "actual_cusp", "worst_at"] {
            assert!(!l[key].is_null(), "layer {} has no {key}", l["index"]);
        }
    }
    // The prediction lets layers through that the exact error does not.
    let over = j["summary"]["layers_over_tolerance_actual"]
        .as_u64()
        .unwrap();
    assert!(over > j["summary"]["layers_over_tolerance"].as_u64().unwrap());
    assert!(j["summary"]["max_actual_error"].as_f64().unwrap() > 0.05);
    assert_eq!(&std::fs::read(&plot).unwrap()[..4], b"\x89PNG");
    // Planned by the exact error: every layer within the tolerance or
    // marked as beyond the thinnest sheet.
    let g = ok_json(&[
        "slice",
        "--sample",
        "case-study",
        "--tol",
        "0.05",
        "--guarantee",
        "--json",
        "-",
    ]);
    assert_eq!(g["settings"]["inflection"], "exact");
    for l in g["layers"].as_array().unwrap() {
        let e = l["actual_error"].as_f64();
        assert!(
            e.is_some_and(|e| e <= 0.05) || l["limited_by"] == "thinnest_sheet",
            "{l}"
        );
    }
    // A plot of another kind is refused, and nothing is left behind.
    let bad = trusurf(&[
        "slice",
        "--sample",
        "case-study",
        "--plot",
        d.join("x.pdf").to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains(".svg or .png"));
    assert!(!d.join("x.pdf").exists());
}

/// Headless Chromium, if the machine has it: `TRUSURF_CHROMIUM`, else
/// `chromium` on the path. With `TRUSURF_REQUIRE_CHROMIUM` set (CI), its
/// absence is a failure.
fn chromium() -> Option<PathBuf> {
    let named = std::env::var_os("TRUSURF_CHROMIUM").map(PathBuf::from);
    let found = named.or_else(|| {
        ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
            .iter()
            .map(PathBuf::from)
            .find(|p| p.exists())
    });
    if found.is_none() {
        assert!(
            std::env::var_os("TRUSURF_REQUIRE_CHROMIUM").is_none(),
            "TRUSURF_REQUIRE_CHROMIUM is set but no chromium was found"
        );
        eprintln!("skipped the browser check: no chromium (install Debian's chromium)");
    }
    found
}

/// Runs headless Chromium on `page` with `args` (a fresh profile, no
/// network).
fn run_chromium(
    browser: &std::path::Path,
    profile: &std::path::Path,
    args: &[&str],
    page: &std::path::Path,
) -> Output {
    Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            &format!("--user-data-dir={}", profile.display()),
        ])
        .args(args)
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("run chromium")
}

#[test]
fn the_readme_command_emits_everything_and_the_report_renders() {
    // The README's first command, into a temporary folder.
    let d = temp_dir("emit");
    let out_dir = d.join("out");
    let out = trusurf_ok(&[
        "slice",
        "--sample",
        "case-study",
        "--tol",
        "0.05",
        "--verify",
        "--emit",
        out_dir.to_str().unwrap(),
    ]);
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("plan.json")).unwrap()).unwrap();
    let n = j["layers"].as_array().unwrap().len();
    let index: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("nc/index.json")).unwrap())
            .unwrap();
    let programs = index["programs"].as_array().unwrap();
    assert_eq!(programs.len(), n);
    for p in programs {
        let file = out_dir.join("nc").join(p["file"].as_str().unwrap());
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(
            text.starts_with("(trusurf layer ") && text.contains("G1 X"),
            "{}",
            file.display()
        );
        assert!(p["rulings"].as_u64().unwrap() > 0);
    }
    // The layers whose rulings tilt further than the machine reaches (the
    // dome's, on the shipped hot-wire's 40 degrees) are listed in the index
    // and named in one warning.
    let beyond: Vec<&Value> = programs
        .iter()
        .filter(|p| !p["machine_reaches"].as_bool().unwrap())
        .collect();
    assert!(!beyond.is_empty());
    assert!(beyond
        .iter()
        .all(|p| p["max_taper_deg"].as_f64().unwrap() > 40.0));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!(
            "warning: {} layer(s) have rulings tilted further from the layer axis than machine hotwire reaches (40 deg)",
            beyond.len()
        )),
        "{stderr}"
    );
    for k in 1..=n {
        let svg =
            std::fs::read_to_string(out_dir.join(format!("drawings/layer_{k:03}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("<polygon"));
    }
    let stl = std::fs::read(out_dir.join("part.stl")).unwrap();
    let triangles = u32::from_le_bytes(stl[80..84].try_into().unwrap()) as usize;
    assert_eq!(stl.len(), 84 + 50 * triangles);
    assert_eq!(
        &std::fs::read(out_dir.join("errors.png")).unwrap()[..4],
        b"\x89PNG"
    );
    // Nothing half-written is left.
    let leftovers: Vec<_> = walk(&out_dir)
        .into_iter()
        .filter(|p| p.to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let report = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    // Self-contained: nothing is fetched (the only URLs are SVG's
    // namespace names).
    for fetch in ["src=\"http", "href=\"http", "url(http", "<link", "<img"] {
        assert!(!report.contains(fetch), "the report fetches: {fetch}");
    }
    assert!(report.contains("id=\"layers\"") && report.contains("id=\"plot\""));
    // It says which programs the machine cannot cut as written.
    assert!(
        report.contains(&format!(
            "<p id=\"taper\" class=\"warning\">{} program(s) tilt",
            beyond.len()
        )),
        "the report names the programs beyond the machine's taper"
    );

    // The report in a real browser: it loads, its script runs without
    // errors, and it shows the layer table, the plots and every drawing.
    let Some(browser) = chromium() else { return };
    let page = out_dir.join("report.html");
    let dom = run_chromium(&browser, &d.join("profile-dom"), &["--dump-dom"], &page);
    let dom = String::from_utf8_lossy(&dom.stdout);
    let body = dom
        .find("<body")
        .map(|i| &dom[i..dom[i..].find('>').map_or(dom.len(), |e| i + e)]);
    let body = body.unwrap_or_else(|| panic!("chromium rendered no page: {dom}"));
    assert!(!body.contains("data-errors"), "{body}");
    assert!(body.contains(&format!("data-layers=\"{n}\"")), "{body}");
    assert!(body.contains("data-plots=\"1\""), "{body}");
    assert!(body.contains(&format!("data-drawings=\"{n}\"")), "{body}");
    // And a screenshot, to look at (kept beside the outputs).
    let shot = d.join("report.png");
    let _ = run_chromium(
        &browser,
        &d.join("profile-shot"),
        &[
            "--window-size=1200,2400",
            &format!("--screenshot={}", shot.display()),
        ],
        &page,
    );
    assert_eq!(&std::fs::read(&shot).unwrap()[..4], b"\x89PNG");
}

/// Every file under `dir`.
fn walk(dir: &std::path::Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// Planned within the machine's tilt (`--max-tilt machine`: the shipped
/// hot-wire's 40 degrees), every layer's program is one the machine
/// reaches, and nothing warns of it; the layers the limited rulings cannot
/// make within the tolerance (the dome's top) are reported, by the exact
/// error, as limited by the thinnest sheet.
#[test]
fn a_plan_within_the_machine_s_tilt_gives_programs_it_reaches() {
    let d = temp_dir("max-tilt");
    let out_dir = d.join("out");
    let out = trusurf_ok(&[
        "slice",
        "--sample",
        "case-study",
        "--tol",
        "0.05",
        "--guarantee",
        "--max-tilt",
        "machine",
        "--emit",
        out_dir.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("tilted further"), "{stderr}");
    let index: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("nc/index.json")).unwrap())
            .unwrap();
    let programs = index["programs"].as_array().unwrap();
    let steepest = programs
        .iter()
        .map(|p| p["max_taper_deg"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(steepest > 39.9 && steepest <= 40.0 + 1e-9, "{steepest}");
    assert!(programs.iter().all(|p| p["machine_reaches"] == true));
    let report = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    assert!(!report.contains("id=\"taper\""));
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("plan.json")).unwrap()).unwrap();
    assert!((j["settings"]["max_tilt"].as_f64().unwrap() - 40f64.to_radians()).abs() < 1e-15);
    let layers = j["layers"].as_array().unwrap();
    let over: Vec<&Value> = layers
        .iter()
        .filter(|l| l["actual_error"].as_f64().unwrap() > 0.05)
        .collect();
    assert!(!over.is_empty());
    assert!(over.iter().all(|l| l["limited_by"] == "thinnest_sheet"));
}

#[test]
fn a_real_model_goes_through_emit_end_to_end() {
    let Some(dir) = trusurf_testkit::fixtures_or_skip("a_real_model_goes_through_emit_end_to_end")
    else {
        return;
    };
    let model = dir.join("real/occt/OCC8842_cone_CATIA.igs");
    let d = temp_dir("emit-real");
    for machine in ["hotwire", "5axis"] {
        let out_dir = d.join(machine);
        trusurf_ok(&[
            "slice",
            model.to_str().unwrap(),
            "--tol",
            "0.1",
            "--verify",
            "--placement",
            "outtol",
            "--machine",
            machine,
            "--emit",
            out_dir.to_str().unwrap(),
        ]);
        let j: Value =
            serde_json::from_str(&std::fs::read_to_string(out_dir.join("plan.json")).unwrap())
                .unwrap();
        assert_eq!(j["placement"], "outtol");
        for l in j["layers"].as_array().unwrap() {
            // Outside the CAD surface everywhere, within the tolerance.
            assert!(l["actual_inside"].as_f64().unwrap() <= 1e-6, "{l}");
            assert!(l["actual_error"].as_f64().unwrap() <= 0.1, "{l}");
            assert!(l["crossings"].as_array().unwrap().is_empty(), "{l}");
        }
        let ext = if machine == "5axis" { "cl" } else { "nc" };
        let first = std::fs::read_to_string(out_dir.join(format!("nc/layer_001.{ext}"))).unwrap();
        assert!(first.contains(if machine == "5axis" { "GOTO/" } else { "G1 X" }));
        for f in [
            "part.stl",
            "report.html",
            "errors.svg",
            "drawings/layer_001.svg",
        ] {
            assert!(out_dir.join(f).exists(), "{machine}: {f}");
        }
    }
    // A machine that does not exist is a clear error, and nothing is
    // written.
    let none = d.join("none");
    let out = trusurf(&[
        "slice",
        model.to_str().unwrap(),
        "--machine",
        "laser-cutter",
        "--emit",
        none.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no machine named"));
    assert!(!none.exists());
}
