//! The NC programs read back: a small parser of the XYUV G-code and the
//! APT CL data reconstructs every ruling of the plan as cut (placed) from
//! the program alone, to 1e-6 mm; with a kerf the path is that far from
//! the ruling, out along the normal.

use glam::{DVec2, DVec3};
use trusurf_output::machine::MachineProfile;
use trusurf_output::nc::{program, NcJob};
use trusurf_slicer::{
    CutLayer, Placement, Plan, PlanSettings, Planner, SectionOptions, Sectioner, ThicknessDb,
};

/// Within this of the plan's rulings (mm).
const RECONSTRUCTED: f64 = 1e-6;

fn cut_sample(placement: Placement) -> (Plan, Vec<CutLayer>) {
    let m = trusurf_geometry::sample::by_name("case-study")
        .unwrap()
        .unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let p = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db())).unwrap();
    let mut plan = p.plan(&mut |_| {}).unwrap();
    let cut = p.cut(&mut plan, placement).unwrap();
    (plan, cut)
}

/// The numbers after `key` in `line` ("X = x + 12.5" style headers).
fn after(line: &str, key: &str) -> f64 {
    let rest = &line[line.find(key).unwrap() + key.len()..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .unwrap_or(rest.len());
    rest[..end].parse().unwrap()
}

/// Word `w` (e.g. 'X') of a G-code line.
fn word(line: &str, w: char) -> f64 {
    line.split_whitespace()
        .find_map(|t| t.strip_prefix(w))
        .unwrap()
        .parse()
        .unwrap()
}

/// The rulings of each loop of an XYUV program, as model-space lines
/// (a point at each of the two planes).
fn read_xyuv(text: &str) -> Vec<Vec<(DVec3, DVec3)>> {
    let planes = text.lines().find(|l| l.starts_with("(PLANES:")).unwrap();
    let (za, zb) = (after(planes, "XY z = "), after(planes, "UV z = "));
    let frame = text
        .lines()
        .find(|l| l.starts_with("(MODEL TO MACHINE:"))
        .unwrap();
    let o = DVec2::new(after(frame, "X = x + "), after(frame, "Y = y + "));
    let mut loops = Vec::new();
    let mut current: Option<Vec<(DVec3, DVec3)>> = None;
    for line in text.lines() {
        if line.starts_with("(rulings ") {
            current = Some(Vec::new());
        } else if line.starts_with("(loop ") && line.ends_with("closed)") {
            let mut l = current.take().unwrap();
            // The path closes on its first ruling.
            let last = l.pop().unwrap();
            assert!((last.0 - l[0].0).length() < 1e-9, "{line}");
            loops.push(l);
        } else if let (Some(l), true) = (current.as_mut(), line.starts_with("G1 ")) {
            let a = DVec2::new(word(line, 'X'), word(line, 'Y')) - o;
            let b = DVec2::new(word(line, 'U'), word(line, 'V')) - o;
            l.push((a.extend(za), b.extend(zb)));
        }
    }
    loops
}

/// The rulings of each loop of a CL program: (tool tip, unit axis).
fn read_cl(text: &str) -> Vec<Vec<(DVec3, DVec3)>> {
    let frame = text
        .lines()
        .find(|l| l.contains("MODEL TO MACHINE:"))
        .unwrap();
    let o = DVec3::new(after(frame, "X = x + "), after(frame, "Y = y + "), 0.0);
    assert!(text.contains("MULTAX/ON") && text.trim_end().ends_with("FINI"));
    let mut loops = Vec::new();
    let mut current: Option<Vec<(DVec3, DVec3)>> = None;
    for line in text.lines() {
        if line.starts_with("$$ rulings ") {
            current = Some(Vec::new());
        } else if line.starts_with("$$ loop ") && line.ends_with("closed") {
            let mut l = current.take().unwrap();
            l.pop();
            loops.push(l);
        } else if let (Some(l), Some(v)) = (current.as_mut(), line.strip_prefix("GOTO/")) {
            let x: Vec<f64> = v.split(',').map(|t| t.trim().parse().unwrap()).collect();
            let axis = DVec3::new(x[3], x[4], x[5]);
            assert!((axis.length() - 1.0).abs() < 1e-9, "{line}");
            l.push((DVec3::new(x[0], x[1], x[2]) - o, axis));
        }
    }
    loops
}

/// The line through `a` and `b` at height `z`.
fn at(a: DVec3, b: DVec3, z: f64) -> DVec3 {
    a + (b - a) * ((z - a.z) / (b.z - a.z))
}

fn profile(kind: &str, kerf: f64) -> MachineProfile {
    let planes = "xy_plane = { from = \"bottom\", offset = -300.0 }\nuv_plane = { from = \"top\", offset = 250.0 }\n";
    let text = format!(
        "name = \"test\"\nkind = \"{kind}\"\nfeed = 100.0\nkerf = {kerf}\nlead = 5.0\nclearance = 5.0\norigin = [30.0, -20.0]\ntip_below = 1.5\n{}",
        if kind == "xyuv" { planes } else { "" }
    );
    MachineProfile::from_toml(&text, "test.toml").unwrap()
}

/// Largest distance of the plan's ruling ends from the lines read back
/// (with a kerf: how far the path line is from the ruling, less the kerf).
fn check(plan: &Plan, cut: &[CutLayer], kind: &str, kerf: f64) -> f64 {
    let p = profile(kind, kerf);
    let job = NcJob::new(&p, "sample", DVec2::new(-100.0, -100.0), plan.layers.len());
    let mut worst = 0.0f64;
    for (l, c) in plan.layers.iter().zip(cut) {
        let prog = program(&job, l, c);
        let read = if kind == "xyuv" {
            read_xyuv(&prog.text)
        } else {
            read_cl(&prog.text)
                .into_iter()
                .map(|lp| {
                    lp.into_iter()
                        .map(|(tip, axis)| (tip, tip + axis))
                        .collect()
                })
                .collect()
        };
        let r = &c.rulings;
        assert_eq!(read.len(), r.loops.len(), "layer {}", l.index);
        for (li, lp) in read.iter().enumerate() {
            assert_eq!(lp.len(), r.loops[li].len(), "layer {} loop {li}", l.index);
            for (k, &(a, b)) in lp.iter().enumerate() {
                let (b0, b1) = r.ends(li, k).unwrap();
                let (q0, q1) = (at(a, b, r.z_bottom), at(a, b, r.z_top));
                if kerf == 0.0 {
                    // Each end of the ruling on the line read back (the
                    // distance square to it: a flat ruling's point at a
                    // plane moves along it by the rounding over its slope).
                    let u = (b - a).normalize();
                    let off = |x: DVec3| (x - a - u * (x - a).dot(u)).length();
                    worst = worst.max(off(b0)).max(off(b1));
                    // And it spans the layer: its ends are on its planes.
                    assert!((q0 - b0).length() < 1e-3 && (q1 - b1).length() < 1e-3);
                } else {
                    // The path line is parallel to the ruling, kerf away.
                    let axis = (b1 - b0).normalize();
                    let off = q0 - b0;
                    let d = (off - axis * off.dot(axis)).length();
                    worst = worst.max((d - kerf).abs());
                    assert!(((q1 - q0).normalize() - axis).length() < 1e-6);
                    let n = r.loops[li][k].normal;
                    assert!(off.dot(n) > 0.0, "the kerf moves the path out");
                }
            }
        }
    }
    worst
}

#[test]
fn xyuv_and_cl_programs_read_back_to_every_ruling() {
    for placement in [Placement::Mid, Placement::Outtol] {
        let (plan, cut) = cut_sample(placement);
        for kind in ["xyuv", "cl"] {
            let e = check(&plan, &cut, kind, 0.0);
            assert!(e <= RECONSTRUCTED, "{kind} {placement:?}: {e} mm");
            let e = check(&plan, &cut, kind, 0.4);
            assert!(e <= RECONSTRUCTED, "{kind} {placement:?} with kerf: {e} mm");
        }
    }
}

#[test]
fn programs_state_units_frame_and_layer() {
    let (plan, cut) = cut_sample(Placement::Mid);
    let p = MachineProfile::load("hotwire").unwrap();
    let job = NcJob::new(&p, "sample", DVec2::ZERO, plan.layers.len());
    let prog = program(&job, &plan.layers[3], &cut[3]);
    let head: Vec<&str> = prog.text.lines().take(8).collect();
    let head = head.join("\n");
    assert!(head.contains("layer 4 of"), "{head}");
    assert!(
        head.contains("units mm") && head.contains("MODEL TO MACHINE"),
        "{head}"
    );
    assert!(head.contains(&format!("thickness {:.4}", plan.layers[3].thickness)));
    assert!(prog.text.contains("M3 S60") && prog.text.contains("G4 P3.000"));
    assert!(prog.text.trim_end().ends_with("M30"));
    assert_eq!(prog.file, "layer_004.nc");
}

/// Each program's largest taper is the largest angle from the layer axis
/// of the lines read back from it; a machine that does not reach it is
/// told in the program's header and in the index, one that does is not.
#[test]
fn a_layer_tilted_beyond_the_machine_s_taper_says_so() {
    let (plan, cut) = cut_sample(Placement::Mid);
    let p = profile("xyuv", 0.0);
    assert_eq!(p.max_taper, None);
    let job = NcJob::new(&p, "sample", DVec2::ZERO, plan.layers.len());
    let programs: Vec<_> = plan
        .layers
        .iter()
        .zip(&cut)
        .map(|(l, c)| program(&job, l, c))
        .collect();
    let mut steepest = (0.0f64, 0);
    for prog in &programs {
        let read = read_xyuv(&prog.text)
            .into_iter()
            .flatten()
            .map(|(a, b)| ((b.z - a.z) / (b - a).length()).acos().to_degrees())
            .fold(0.0, f64::max);
        assert!(
            (read - prog.max_taper).abs() <= 1e-6,
            "layer {}: {read} read back, {} stated",
            prog.layer,
            prog.max_taper
        );
        assert!(prog.machine_reaches, "no limit: every taper is reached");
        if prog.max_taper > steepest.0 {
            steepest = (prog.max_taper, prog.layer);
        }
    }
    // (The sample's dome: its top layers' rulings lie almost flat.)
    assert!(steepest.0 > 60.0, "{steepest:?}");
    let (taper, k) = steepest;
    for (limit, reached) in [(taper + 0.01, true), (taper - 0.01, false)] {
        let mut limited = p.clone();
        limited.max_taper = Some(limit);
        let job = NcJob::new(&limited, "sample", DVec2::ZERO, plan.layers.len());
        let prog = program(&job, &plan.layers[k], &cut[k]);
        assert_eq!(prog.machine_reaches, reached, "limit {limit}");
        let head: String = prog.text.lines().take(4).collect();
        assert_eq!(head.contains("WARNING"), !reached, "{head}");
        let index: serde_json::Value = serde_json::from_str(&trusurf_output::nc::index_json(
            &job,
            &plan.layers[k..=k],
            std::slice::from_ref(&prog),
        ))
        .unwrap();
        let entry = &index["programs"][0];
        assert_eq!(entry["machine_reaches"], reached);
        assert!((entry["max_taper_deg"].as_f64().unwrap() - taper).abs() < 1e-12);
    }
}
