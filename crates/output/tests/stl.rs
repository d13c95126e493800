//! The layered part as STL on reference parts: every layer a closed solid
//! (each edge in exactly two triangles, once each way), the volume within
//! what the layers' exact errors allow of the CAD volume (the reference's
//! `topology.volume`, from OpenCASCADE): |V - V_cad| <= area x largest
//! exact error.

use std::collections::HashMap;

use trusurf_output::layered_part;
use trusurf_slicer::{Placement, PlanSettings, Planner, SectionOptions, Sectioner, ThicknessDb};
use trusurf_testkit::fixtures_or_skip;

fn check(dir: &std::path::Path, file: &str, reference: &str) {
    let m = trusurf_iges::read_file(&dir.join(file)).unwrap();
    let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
    let p = Planner::new(&s, PlanSettings::new(0.1, ThicknessDb::default_db())).unwrap();
    let mut plan = p.plan(&mut |_| {}).unwrap();
    let cut = p.cut(&mut plan, Placement::Mid).unwrap();
    p.verify_cut(&mut plan, &cut);
    let mesh = layered_part(&cut);
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    for (&(a, b), &n) in &edges {
        assert_eq!(n, 1, "{file}: edge {a}-{b} used {n} times the same way");
        assert_eq!(
            edges.get(&(b, a)),
            Some(&1),
            "{file}: edge {a}-{b} has no twin"
        );
    }
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join(reference)).unwrap()).unwrap();
    let (v_cad, area) = (
        r["topology"]["volume"].as_f64().unwrap(),
        r["topology"]["surface_area"].as_f64().unwrap(),
    );
    let worst = plan.summary.max_actual_error.unwrap();
    let v = mesh.volume();
    eprintln!(
        "{file}: volume {v:.1} against {v_cad:.1} ({:.2e} relative)",
        (v - v_cad) / v_cad
    );
    assert!(
        (v - v_cad).abs() <= area * worst,
        "{file}: volume {v} against {v_cad} (bound {})",
        area * worst
    );
    // Written, and read back the size it says.
    let out = std::env::temp_dir().join(format!("trusurf-stl-{}-{file}.stl", std::process::id()));
    mesh.write_stl(&out, file).unwrap();
    let bytes = std::fs::read(&out).unwrap();
    let n = u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as usize;
    assert_eq!(n, mesh.triangles.len());
    assert_eq!(bytes.len(), 84 + 50 * n);
    // The file streamed triangle by triangle is the mesh's bytes.
    assert!(
        bytes == mesh.stl_bytes(file),
        "{file}: streamed STL differs"
    );
    let _ = std::fs::remove_file(&out);
}

#[test]
fn the_layered_part_is_watertight_with_the_cad_volume() {
    let Some(dir) = fixtures_or_skip("the_layered_part_is_watertight_with_the_cad_volume") else {
        return;
    };
    check(&dir, "revolved_3surf_b128.igs", "revolved_3surf.ref.json");
    check(
        &dir,
        "filleted_box_nurbs_trimmed.igs",
        "filleted_box.ref.json",
    );
}
