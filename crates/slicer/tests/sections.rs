//! Sections against the reference fixtures (OpenCASCADE's
//! `BRepAlgoAPI_Section`, refined onto the exact surfaces).

use trusurf_geometry::glam::{DVec2, DVec3};
use trusurf_slicer::{PlanSettings, Planner, Section, SectionOptions, Sectioner, ThicknessDb};
use trusurf_testkit::{fixtures_or_skip, referenced_iges};

/// Loop count must match; total length and net area within this, relative.
const REL_TOL: f64 = 1e-6;
/// Every traced point within this (mm) of the reference contour.
const POINT_TOL: f64 = 1e-6;

/// Distance from `p` to the reference loop: to the circle through the
/// nearest three consecutive reference points (they lie on the exact
/// contour about 1 mm apart, so their chords are far off the curve), or
/// to the chord where three points are collinear.
fn distance_to_reference(p: DVec2, pts: &[DVec2]) -> f64 {
    let n = pts.len();
    let mut best = f64::INFINITY;
    let mut k_near = 0;
    for (k, q) in pts.iter().enumerate() {
        let d = (*q - p).length();
        if d < best {
            best = d;
            k_near = k;
        }
    }
    let mut out = best;
    for k in [k_near + n - 2, k_near + n - 1, k_near] {
        let (a, b, c) = (pts[k % n], pts[(k + 1) % n], pts[(k + 2) % n]);
        // Circumcircle of a, b, c.
        let (ab, ac) = (b - a, c - a);
        let d = 2.0 * ab.perp_dot(ac);
        let seg = |x: DVec2, y: DVec2| {
            let t = ((p - x).dot(y - x) / (y - x).length_squared()).clamp(0.0, 1.0);
            (x + t * (y - x) - p).length()
        };
        let chord = seg(a, b).min(seg(b, c));
        if d.abs() < 1e-12 * ab.length() * ac.length() {
            out = out.min(chord);
            continue;
        }
        let cx = (ac.y * ab.length_squared() - ab.y * ac.length_squared()) / d;
        let cy = (ab.x * ac.length_squared() - ac.x * ab.length_squared()) / d;
        let centre = a + DVec2::new(cx, cy);
        let r = (a - centre).length();
        // Only near this arc (between a and c).
        if (p - b).length() <= (c - a).length() {
            out = out.min(((p - centre).length() - r).abs());
        }
    }
    out
}

fn check(
    name: &str,
    sectioner: &Sectioner<'_>,
    sec: &Section,
    want: &serde_json::Value,
) -> Result<(), String> {
    let z = want["z"].as_f64().unwrap();
    let n = want["n_loops"].as_u64().unwrap() as usize;
    let (len_ref, area_ref) = match want.get("analytic") {
        Some(a) => (
            a["total_length"].as_f64().unwrap(),
            a["net_area"].as_f64().unwrap(),
        ),
        None => (
            want["total_length"].as_f64().unwrap(),
            want["net_area"].as_f64().unwrap(),
        ),
    };
    if !sec.open_pieces.is_empty() {
        return Err(format!("{name} z={z}: open ends {:?}", sec.open_ends()));
    }
    if sec.loops.len() != n {
        return Err(format!(
            "{name} z={z}: {} loops, want {n} (open ends {:?})",
            sec.loops.len(),
            sec.open_ends()
        ));
    }
    let (len, area) = (sec.total_length(), sec.net_area());
    if ((len - len_ref) / len_ref).abs() > REL_TOL {
        return Err(format!(
            "{name} z={z}: length {len} vs {len_ref} ({:e})",
            (len - len_ref) / len_ref
        ));
    }
    if ((area - area_ref) / area_ref).abs() > REL_TOL {
        return Err(format!(
            "{name} z={z}: area {area} vs {area_ref} ({:e})",
            (area - area_ref) / area_ref
        ));
    }
    for rl in want["loops"].as_array().unwrap() {
        let pts: Vec<DVec2> = rl["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|q| DVec2::new(q[0].as_f64().unwrap(), q[1].as_f64().unwrap()))
            .collect();
        // Our loop that contains the reference's first point on its curve.
        let mine = sec
            .loops
            .iter()
            .min_by(|a, b| {
                let da = a
                    .points
                    .iter()
                    .map(|p| (p.xyz.truncate() - pts[0]).length())
                    .fold(f64::INFINITY, f64::min);
                let db = b
                    .points
                    .iter()
                    .map(|p| (p.xyz.truncate() - pts[0]).length())
                    .fold(f64::INFINITY, f64::min);
                da.total_cmp(&db)
            })
            .unwrap();
        let outer = rl["depth"].as_u64().unwrap() % 2 == 0;
        if mine.outer != outer {
            return Err(format!(
                "{name} z={z}: loop outer={} want {outer}",
                mine.outer
            ));
        }
        // Every reference point (exact on the true contour) lies on our
        // exact section curve: projected from our nearest traced points.
        let mut worst: f64 = 0.0;
        for q in &pts {
            let mut order: Vec<(f64, usize)> = mine
                .points
                .iter()
                .enumerate()
                .map(|(k, p)| ((p.xyz.truncate() - *q).length(), k))
                .collect();
            order.sort_by(|a, b| a.0.total_cmp(&b.0));
            let d = order[..order.len().min(4)]
                .iter()
                .flat_map(|&(_, k)| {
                    // A junction is on two faces: try both.
                    let p = mine.points[k];
                    let alt =
                        p.alt
                            .map(|(face, uv)| trusurf_slicer::SectionPoint { face, uv, ..p });
                    std::iter::once(p).chain(alt)
                })
                .map(|p| (sectioner.nearest_on_section(&p, *q).xyz.truncate() - *q).length())
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
        }
        if worst > POINT_TOL {
            return Err(format!(
                "{name} z={z}: a reference point is {worst:e} mm off our section"
            ));
        }
        // And our traced points lie near the reference contour (its 1 mm
        // chords, corrected by local circles).
        let far = mine
            .points
            .iter()
            .map(|p| distance_to_reference(p.xyz.truncate(), &pts))
            .fold(0.0, f64::max);
        if far > 1e-3 {
            return Err(format!(
                "{name} z={z}: a traced point is {far:e} mm off the reference polyline"
            ));
        }
    }
    for l in &sec.loops {
        for p in &l.points {
            if (p.xyz.z - z).abs() > 1e-12 {
                return Err(format!("{name} z={z}: point at z {}", p.xyz.z));
            }
        }
    }
    Ok(())
}

#[test]
fn sections_match_the_reference() {
    let Some(dir) = fixtures_or_skip("sections_match_the_reference") else {
        return;
    };
    let mut failures = Vec::new();
    let mut checked = 0;
    for (fname, r) in referenced_iges(&dir) {
        let m = trusurf_iges::read_file(&dir.join(&fname)).unwrap();
        let s = Sectioner::new(&m, SectionOptions::default());
        for want in r["sections"].as_array().unwrap() {
            let sec = s.section(want["z"].as_f64().unwrap());
            checked += 1;
            if let Err(e) = check(&fname, &s, &sec, want) {
                failures.push(e);
            }
        }
    }
    assert!(checked > 150, "{checked}");
    assert!(
        failures.is_empty(),
        "{} of {checked} sections differ:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// The outward side of every face, decided from the contour loops (never
/// from the parameterisation), matches the reference's outward normals,
/// and the curvature along the cutting vector follows.
#[test]
fn outward_normals_from_the_loops_match_the_reference() {
    use trusurf_geometry::{closest_point, steepest_ascent, ProjectOptions};
    let Some(dir) = fixtures_or_skip("outward_normals_from_the_loops_match_the_reference") else {
        return;
    };
    let mut checked = 0;
    for (fname, r) in referenced_iges(&dir) {
        let m = trusurf_iges::read_file(&dir.join(&fname)).unwrap();
        let s = Sectioner::new(&m, SectionOptions::default());
        let settings = PlanSettings::new(0.1, ThicknessDb::default_db());
        let planner = Planner::new(&s, settings).unwrap();
        let sides = planner.face_sides();
        for sample in r["samples"].as_array().unwrap() {
            let v = |k: &str| {
                let a = sample[k].as_array().unwrap();
                DVec3::new(
                    a[0].as_f64().unwrap(),
                    a[1].as_f64().unwrap(),
                    a[2].as_f64().unwrap(),
                )
            };
            let (p, n_ref) = (v("xyz"), v("normal"));
            let opts = ProjectOptions::default();
            let (fi, pr) = m
                .faces
                .iter()
                .enumerate()
                .map(|(i, f)| (i, closest_point(&f.surface, p, &opts)))
                .filter(|(i, pr)| m.faces[*i].contains_uv(pr.u, pr.v) || pr.distance < 1e-9)
                .min_by(|a, b| a.1.distance.total_cmp(&b.1.distance))
                .unwrap();
            let d = m.faces[fi].surface.derivs(pr.u, pr.v);
            let n = d.natural_normal().unwrap() * sides[fi];
            assert!(
                (n - n_ref).length() < 1e-6,
                "{fname} sample {}: normal {n} vs {n_ref} (face {fi})",
                sample["id"]
            );
            if let Some(k_ref) = sample["kappa_c"].as_f64() {
                let k = d.normal_curvature(n, steepest_ascent(n).unwrap());
                assert!(
                    (k - k_ref).abs() < 1e-6 * k_ref.abs().max(1e-3),
                    "{fname} sample {}: kappa {k} vs {k_ref}",
                    sample["id"]
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 300, "{checked}");
}

/// Parts turned on their side still give closed loops at every height
/// (trimming edges then cross the planes at their vertices and along
/// their straight pieces).
#[test]
fn parts_on_their_side_close_their_loops() {
    use trusurf_geometry::BuildOrientation;
    let Some(dir) = fixtures_or_skip("parts_on_their_side_close_their_loops") else {
        return;
    };
    let mut checked = 0;
    for name in [
        "twisted_loft_trimmed.igs",
        "twisted_loft_b128.igs",
        "filleted_box_trimmed.igs",
        "filleted_box_nurbs_trimmed.igs",
        "revolved_3surf_trimmed.igs",
        "torus_R60_r20_trimmed.igs",
        "cone_frustum_trimmed.igs",
    ] {
        let m = trusurf_iges::read_file(&dir.join(name)).unwrap();
        for up in [DVec3::X, -DVec3::Y, DVec3::new(1.0, 1.0, 1.0)] {
            let mo = m.oriented(BuildOrientation::from_up(up).unwrap());
            let s = Sectioner::new(&mo, SectionOptions::default());
            let (lo, hi) = s.z_range();
            // Even heights, and the heights of trimming-curve ends (where
            // an edge crosses the plane at its vertex).
            let mut heights: Vec<f64> = (1..24).map(|k| lo + (hi - lo) * k as f64 / 24.0).collect();
            let mut ends: Vec<f64> = mo
                .faces
                .iter()
                .flat_map(|f| f.boundary().into_iter().map(|c| c.point(c.domain().0).z))
                .filter(|&z| z > lo + 1e-6 && z < hi - 1e-6)
                .collect();
            ends.sort_by(f64::total_cmp);
            ends.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
            heights.extend(ends.iter().step_by(ends.len().div_ceil(12).max(1)));
            for z in heights {
                for refine in [true, false] {
                    let sec = s.section_with(z, refine);
                    assert!(
                        !sec.loops.is_empty() && sec.open_pieces.is_empty(),
                        "{name} up {up} z {z}: {} loops, open {:?}",
                        sec.loops.len(),
                        sec.open_ends()
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 400);
}

/// Two encodings of one part (analytic 108/120 faces and their NURBS
/// conversion), stood on a corner, give the same sections.
#[test]
fn analytic_and_nurbs_encodings_section_alike() {
    use trusurf_geometry::BuildOrientation;
    let Some(dir) = fixtures_or_skip("analytic_and_nurbs_encodings_section_alike") else {
        return;
    };
    let up = BuildOrientation::from_up(DVec3::new(1.0, 1.0, 1.0)).unwrap();
    let a = trusurf_iges::read_file(&dir.join("filleted_box_trimmed.igs"))
        .unwrap()
        .oriented(up);
    let b = trusurf_iges::read_file(&dir.join("filleted_box_nurbs_trimmed.igs"))
        .unwrap()
        .oriented(up);
    let (sa, sb) = (
        Sectioner::new(&a, SectionOptions::default()),
        Sectioner::new(&b, SectionOptions::default()),
    );
    let (lo, hi) = sa.z_range();
    for k in 1..40 {
        let z = lo + (hi - lo) * k as f64 / 40.0;
        let (x, y) = (sa.section(z), sb.section(z));
        assert_eq!(x.loops.len(), 1, "z {z}: {:?}", x.open_ends());
        assert_eq!(y.loops.len(), 1, "z {z}: {:?}", y.open_ends());
        assert!(
            (x.total_length() - y.total_length()).abs() < 1e-6 * y.total_length(),
            "z {z}: length {} vs {}",
            x.total_length(),
            y.total_length()
        );
        assert!(
            (x.net_area() - y.net_area()).abs() < 1e-6 * y.net_area(),
            "z {z}: area {} vs {}",
            x.net_area(),
            y.net_area()
        );
    }
}

/// Just under a torus's top circle and just over its bottom one (circles
/// of horizontal points, not isolated summits) the plane cuts two circles
/// close on either side, radii `R +- sqrt(r^2 - (z - c)^2)`: both found,
/// with the closed form's length `4 pi R` and net area `4 pi R sqrt(..)`,
/// in both encodings (NURBS and trimmed analytic). The grid once missed
/// them above 39.985 mm: its rows passed either side of the ridge.
#[test]
fn just_under_a_torus_ridge_the_two_circles_are_found() {
    let Some(dir) = fixtures_or_skip("just_under_a_torus_ridge_the_two_circles_are_found") else {
        return;
    };
    let (big, small, centre) = (60.0, 20.0, 20.0);
    for name in ["torus_R60_r20_b128.igs", "torus_R60_r20_trimmed.igs"] {
        let m = trusurf_iges::read_file(&dir.join(name)).unwrap();
        let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
        for z in [39.99, 39.999, 39.99999, 1e-4, 1e-2] {
            let sec = s.section(z);
            let h = (small * small - (z - centre) * (z - centre)).sqrt();
            let (length, area) = (
                4.0 * std::f64::consts::PI * big,
                4.0 * std::f64::consts::PI * big * h,
            );
            assert_eq!(sec.loops.len(), 2, "{name} z {z}");
            assert!(
                (sec.total_length() - length).abs() <= 1e-6 * length
                    && (sec.net_area().abs() - area).abs() <= 1e-6 * area,
                "{name} z {z}: length {} area {} against {length} {area}",
                sec.total_length(),
                sec.net_area()
            );
        }
    }
}
