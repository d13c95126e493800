//! Sections of files real CAD systems exported (`real/occt/` of the
//! fixtures) against OpenCASCADE's sections and the corpus's independent
//! verdicts:
//! - a closed section (away from planes through horizontal faces and those
//!   a verdict skips): the same loop count, total length and net area
//!   within 1e-5 relative (length only where the area is unverified), no
//!   open pieces;
//! - an open section (an open sheet, or a model OCCT could not close): the
//!   loops' and open pieces' total length within 1e-4 relative of the
//!   independent length where the verdict gives one, else of OCCT's.
//!
//! Cases that still fail are listed with the reason; the test fails when
//! one of them starts to pass, so the list stays true (`tests/README.md`).

use trusurf_geometry::glam::{DVec2, DVec3};
use trusurf_geometry::measure_gaps;
use trusurf_slicer::section::model_size;
use trusurf_slicer::{SectionOptions, Sectioner};
use trusurf_testkit::{fixtures_or_skip, real_corpus};

/// Closed sections: total length and net area, relative.
const CLOSED_REL: f64 = 1e-5;
/// Open sections: total length, relative.
const OPEN_REL: f64 = 1e-4;

/// (file, section index, why) of the cases that still fail.
const NOT_YET: &[(&str, usize, &str)] = &[];

/// (file, section index) of the sections whose net area is judged by the
/// refined polygon ([`refined_area`]) instead of by OpenCASCADE's figure,
/// which lies outside its bounds: `occ22470` at z = 105 (OpenCASCADE's
/// 868.8708 mm^2 against 868.8612, 1.1e-5 relative, on a thin 350 mm loop
/// whose length both agree on to 2.4e-7).
const AREA_VERDICTS: &[(&str, usize)] = &[("occ22470.igs", 6)];
/// Parts each chord of our section is cut into by [`refined_area`].
const AREA_REFINE: usize = 32;
/// Relative rounding of each term of [`refined_area`]'s polygon area,
/// added to its error.
const AREA_ROUNDING: f64 = 1e-12;
/// Newton steps putting a point of [`refined_area`] on the section.
const AREA_NEWTON_STEPS: usize = 40;

/// Bounds `(area, error)` on the net area of the section `sec` at height
/// `h`, computed on the exact curve independently of the tracer's measure:
/// every chord of our loops that stays on one face is cut into
/// [`AREA_REFINE`] parts, each new point put exactly on the plane by
/// Newton's method on the face's surface along the parameter-space
/// gradient of the height (each ends within 1e-12 of `h`, or the check
/// fails). The polygon of exact points gives the area; each of its chords
/// misses at most the triangle of the chord and the curve's end tangents
/// (chord^2 tan(theta / 2) / 4, theta their turn), whose sum (with the
/// terms' rounding) is the error.
fn refined_area(
    model: &trusurf_geometry::Model,
    sec: &trusurf_slicer::Section,
    h: f64,
) -> Result<(f64, f64), String> {
    let tangent = |f: usize, uv: DVec2| {
        let s = &model.faces[f].surface;
        let (u, v) = s.wrap_uv(uv.x, uv.y);
        let d = s.derivs1(u, v);
        d.su.cross(d.sv).cross(DVec3::Z).normalize_or_zero()
    };
    let on_plane = |f: usize, mut uv: DVec2| -> Option<(DVec3, DVec2)> {
        let s = &model.faces[f].surface;
        for _ in 0..AREA_NEWTON_STEPS {
            let (u, v) = s.wrap_uv(uv.x, uv.y);
            uv = DVec2::new(u, v);
            let d = s.derivs1(u, v);
            let g = DVec2::new(d.su.z, d.sv.z);
            let miss = d.point.z - h;
            if miss.abs() <= 1e-12 * (1.0 + h.abs()) {
                return Some((d.point, uv));
            }
            if g.length_squared() == 0.0 {
                return None;
            }
            uv -= g * (miss / g.length_squared());
        }
        None
    };
    let (mut area, mut error) = (0.0, 0.0);
    for l in &sec.loops {
        let n = l.points.len();
        // Exact points in loop order, each with the curve's tangent at the
        // start of the chord that leaves it and at the end of the chord
        // that reaches it, both on the face that chord runs on (at a
        // crease the two faces' tangents differ).
        let mut exact: Vec<(DVec3, DVec3, DVec3)> = Vec::with_capacity(n * AREA_REFINE);
        let mut incoming: Option<DVec3> = None;
        for i in 0..n {
            let (a, b) = (&l.points[i], &l.points[(i + 1) % n]);
            // The face the chord runs on, and its ends' parameters there.
            let on = [Some(a.face), a.alt.map(|x| x.0)]
                .into_iter()
                .flatten()
                .find_map(|f| Some((f, a.uv_on(f, a.uv)?, b.uv_on(f, a.uv)?)));
            let Some((f, ua, ub)) = on else {
                // A join across a gap: a straight step, its own tangent.
                let t = (b.xyz - a.xyz).normalize_or_zero();
                exact.push((a.xyz, t, incoming.take().unwrap_or(t)));
                incoming = Some(t);
                continue;
            };
            // Across a closed surface's seam the chord is the short way.
            let surface = &model.faces[f].surface;
            let mut ub = ub;
            for (axis, closed) in surface.closed_directions().into_iter().enumerate() {
                let (lo, hi) = surface.domain()[axis];
                let period = hi - lo;
                if closed && (ub[axis] - ua[axis]).abs() > 0.5 * period {
                    ub[axis] -= period * (ub[axis] - ua[axis]).signum();
                }
            }
            let start = tangent(f, ua);
            exact.push((a.xyz, start, incoming.take().unwrap_or(start)));
            for k in 1..AREA_REFINE {
                let seed = ua.lerp(ub, k as f64 / AREA_REFINE as f64);
                let (p, uv) = on_plane(f, seed)
                    .ok_or_else(|| format!("no exact point near {seed} on face {f}"))?;
                let t = tangent(f, uv);
                exact.push((p, t, t));
            }
            incoming = Some(tangent(f, ub));
        }
        if let (Some(t), Some(first)) = (incoming, exact.first_mut()) {
            first.2 = t;
        }
        let o = exact[0].0;
        let m = exact.len();
        for i in 0..m {
            let ((p, tp, _), (q, _, tq)) = (exact[i], exact[(i + 1) % m]);
            let term = 0.5 * (p - o).truncate().perp_dot((q - o).truncate());
            area += term;
            error += AREA_ROUNDING * term.abs();
            let chord = (q - p).length();
            let turn = tp.dot(tq).abs().min(1.0).acos();
            error += chord * chord * (0.5 * turn).tan() / 4.0;
        }
    }
    Ok((area, error))
}

/// How a section is judged by the independent dense computation
/// ([`dense_bounds`]) instead of by OpenCASCADE's figure.
#[derive(Clone, Copy, PartialEq)]
enum Dense {
    /// OpenCASCADE's length lies outside the dense bounds (widened by how
    /// well the file knows the face edges the section ends on), ours inside.
    Disproved,
    /// The file fixes the length no better than the reference's 1e-4: the
    /// widened dense bounds span more than that and hold both ours and
    /// OpenCASCADE's (the trimming's two forms or its resolution leave the
    /// section's ends that uncertain), so neither figure can be the truth.
    FileAccuracy,
    /// The plane holds face edges (faces meet in it), where the dense grid
    /// cannot judge: the section is judged by the dense sections
    /// [`EDGE_PLANE_OFFSET`] above and below, each of which must hold ours
    /// (walls crossing the plane: the length is continuous there), and
    /// OpenCASCADE's figure must lie outside both.
    EdgePlane,
}

/// How far above and below a plane through face edges the dense sections
/// that judge it are taken (mm).
const EDGE_PLANE_OFFSET: f64 = 1e-3;

/// (file, section index, verdict) of the sections judged by the dense
/// computation. Disproved: `PRO20360-T1/T4` (single trimmed faces whose
/// trimming forms agree to 0.001 mm, where OpenCASCADE's section includes
/// pieces outside the trimming loop), `BIGES` at z = 25 and 50
/// (OpenCASCADE leaves out 200 mm of the outer wall's planar faces),
/// `bug22566_test_Bad` (OpenCASCADE 0.014 mm short: it leaves a gap of
/// 0.007 mm twice between faces whose edges meet to 1e-10 mm),
/// `bug22869_Spring` (OpenCASCADE 0.05% long at every height, as the
/// corpus's own dense contouring found at the three lower ones),
/// `PRO20359-L5` at its top, `PRO19800` near its bottom (OpenCASCADE 1.9 to
/// 2.4% short, where the face's edge is a model-space curve up to 0.07 mm
/// off the surface), `OCC131-1` at its top. At the file's
/// accuracy: `PRO20360-T4` at z =
/// 675.6 and `PRO20359-L15` (trimming forms 0.005 mm apart, on a
/// face the plane meets at a shallow angle), `CTS17806-38038` (a sliver
/// whose model-space edges are 0.07 mm off its parameter-space ones),
/// `OCC131-1` one height below its top.
const DENSE_VERDICTS: &[(&str, usize, Dense)] = &[
    ("BIGES.igs", 0, Dense::Disproved),
    ("BIGES.igs", 1, Dense::Disproved),
    ("PRO20360-T1.igs", 1, Dense::Disproved),
    ("PRO20360-T1.igs", 5, Dense::Disproved),
    ("PRO20360-T1.igs", 6, Dense::Disproved),
    ("PRO20360-T4.igs", 1, Dense::Disproved),
    ("PRO20360-T4.igs", 4, Dense::FileAccuracy),
    ("PRO20359-L5.igs", 6, Dense::Disproved),
    ("bug22566_test_Bad.igs", 1, Dense::Disproved),
    ("bug22566_test_Bad.igs", 2, Dense::Disproved),
    ("bug22566_test_Bad.igs", 4, Dense::Disproved),
    ("bug22566_test_Bad.igs", 5, Dense::Disproved),
    ("bug22566_test_Bad.igs", 3, Dense::EdgePlane),
    ("bug22869_Spring.igs", 3, Dense::Disproved),
    ("bug22869_Spring.igs", 4, Dense::Disproved),
    ("bug22869_Spring.igs", 5, Dense::Disproved),
    ("bug22869_Spring.igs", 6, Dense::Disproved),
    ("PRO20359-L15.igs", 0, Dense::FileAccuracy),
    ("PRO20359-L15.igs", 1, Dense::FileAccuracy),
    ("PRO20359-L15.igs", 4, Dense::FileAccuracy),
    ("PRO20359-L15.igs", 5, Dense::FileAccuracy),
    ("PRO20359-L15.igs", 6, Dense::FileAccuracy),
    ("CTS17806-38038.igs", 0, Dense::FileAccuracy),
    ("CTS17806-38038.igs", 1, Dense::FileAccuracy),
    ("CTS17806-38038.igs", 2, Dense::FileAccuracy),
    ("CTS17806-38038.igs", 3, Dense::FileAccuracy),
    ("CTS17806-38038.igs", 4, Dense::FileAccuracy),
    ("CTS17806-38038.igs", 5, Dense::FileAccuracy),
    ("CTS17806-38038.igs", 6, Dense::FileAccuracy),
    ("PRO19800.igs", 0, Dense::Disproved),
    ("PRO19800.igs", 1, Dense::Disproved),
    ("PRO19800.igs", 2, Dense::Disproved),
    ("OCC131-1.igs", 5, Dense::FileAccuracy),
    ("OCC131-1.igs", 6, Dense::Disproved),
];

/// Cells of the dense grid over a face's parameter domain (about).
const DENSE_CELLS: f64 = 450_000.0;
/// Halvings of a grid cell cut by the trimming boundary.
const DENSE_DEPTH: usize = 8;
/// Smallest sine of the angle between a section and a face edge it ends
/// on that is taken (an edge along the section for 1 / this of its
/// uncertainty).
const MIN_EDGE_SINE: f64 = 0.05;
/// Bisection steps putting a crossing on its grid edge.
const DENSE_BISECTIONS: usize = 60;

/// A grid corner of the dense section: parameters, point, on the real
/// part of the face.
type Corner = (DVec2, DVec3, bool);

/// Bounds `(lower, upper)` on the length of the section `z = h` of one
/// trimmed face, computed independently of the tracer: marching squares
/// over a fine grid of the parameter domain (cells shaped to the face's
/// model-space extents), each crossing put exactly on its grid edge by
/// bisection. A cell whose four corners are on the real part of the face
/// adds its chords between exact curve points, each no longer than the
/// arc it spans: their sum is the lower bound. Each chord's arc is at most
/// the chord over cos(theta / 2), theta the turn of the curve's tangent
/// between its ends (the arc lies in the triangle of the chord and the end
/// tangents); a cell cut by the trimming boundary is halved down to
/// `DENSE_DEPTH` times and what is left adds its diagonal; a saddle cell
/// (four crossings) is left out and adds both diagonals. Those make the
/// upper bound.
fn dense_bounds(face: &trusurf_geometry::Face, h: f64) -> (f64, f64) {
    let s = &face.surface;
    let [(u0, u1), (v0, v1)] = s.domain();
    let extent = |k: usize| {
        (0..=4)
            .map(|m| {
                let w = m as f64 / 4.0;
                let at = |t: f64| {
                    if k == 0 {
                        s.point(u0 + (u1 - u0) * t, v0 + (v1 - v0) * w)
                    } else {
                        s.point(u0 + (u1 - u0) * w, v0 + (v1 - v0) * t)
                    }
                };
                (0..32)
                    .map(|i| (at((i + 1) as f64 / 32.0) - at(i as f64 / 32.0)).length())
                    .sum::<f64>()
            })
            .fold(f64::MIN_POSITIVE, f64::max)
    };
    let (eu, ev) = (extent(0), extent(1));
    let nu = ((DENSE_CELLS * eu / ev).sqrt().round() as usize).clamp(16, 20_000);
    let nv = ((DENSE_CELLS / nu as f64).round() as usize).clamp(16, 20_000);
    let mut d = DenseFace {
        face,
        h,
        sums: (0.0, 0.0, 0.0),
    };
    let row = |d: &DenseFace, j: usize| -> Vec<Corner> {
        let v = v0 + (v1 - v0) * j as f64 / nv as f64;
        (0..=nu)
            .map(|i| d.corner(u0 + (u1 - u0) * i as f64 / nu as f64, v))
            .collect()
    };
    let mut lo = row(&d, 0);
    for j in 0..nv {
        let hi = row(&d, j + 1);
        for i in 0..nu {
            d.cell([lo[i], lo[i + 1], hi[i + 1], hi[i]], DENSE_DEPTH);
        }
        lo = hi;
    }
    let (chords, excess, missed) = d.sums;
    (chords, chords + excess + missed)
}

/// One face's dense section at height `h`, summing (chords, their
/// excess, what the trimmed and saddle cells may hold).
struct DenseFace<'a> {
    face: &'a trusurf_geometry::Face,
    h: f64,
    sums: (f64, f64, f64),
}

impl DenseFace<'_> {
    fn corner(&self, u: f64, v: f64) -> Corner {
        let s = &self.face.surface;
        (DVec2::new(u, v), s.point(u, v), self.face.contains_uv(u, v))
    }

    /// The exact crossing on the grid edge a-b, with the section's tangent.
    fn crossing(&self, a: Corner, b: Corner) -> (DVec3, DVec3) {
        let s = &self.face.surface;
        let (mut lo, mut hi) = (a.0, b.0);
        let below = a.1.z <= self.h;
        for _ in 0..DENSE_BISECTIONS {
            let m = 0.5 * (lo + hi);
            if (s.point(m.x, m.y).z <= self.h) == below {
                lo = m;
            } else {
                hi = m;
            }
        }
        let m = 0.5 * (lo + hi);
        let d = s.derivs(m.x, m.y);
        let tangent = d.su.cross(d.sv).cross(DVec3::Z).normalize_or_zero();
        (s.point(m.x, m.y), tangent)
    }

    fn cell(&mut self, c: [Corner; 4], depth: usize) {
        let h = self.h;
        let above = c.iter().filter(|x| x.1.z > h).count();
        if above == 0 || above == 4 {
            return;
        }
        // Cut by the trimming boundary: corners on both sides, or a side
        // of the cell crossed by it (a sliver of the face between two
        // corners outside).
        let inside = c.iter().filter(|x| x.2).count();
        let cut = (0..4).any(|e| self.face.boundary_cuts(c[e].0, c[(e + 1) % 4].0) > 0);
        if inside == 0 && !cut {
            return;
        }
        let edges: Vec<usize> = (0..4)
            .filter(|&e| (c[e].1.z > h) != (c[(e + 1) % 4].1.z > h))
            .collect();
        if inside == 4 && !cut && edges.len() == 2 {
            let (p, tp) = self.crossing(c[edges[0]], c[(edges[0] + 1) % 4]);
            let (q, tq) = self.crossing(c[edges[1]], c[(edges[1] + 1) % 4]);
            let chord = (q - p).length();
            let turn = tp.dot(tq).abs().min(1.0).acos();
            self.sums.0 += chord;
            self.sums.1 += chord * (1.0 / (0.5 * turn).cos() - 1.0);
            return;
        }
        if depth == 0 {
            let diagonal = (c[2].1 - c[0].1).length().max((c[3].1 - c[1].1).length());
            self.sums.2 += diagonal * if edges.len() == 4 { 2.0 } else { 1.0 };
            return;
        }
        let (a, b) = (c[0].0, c[2].0);
        let m = 0.5 * (a + b);
        let (mu, mv, l, bo, r) = (
            self.corner(m.x, a.y),
            self.corner(b.x, m.y),
            self.corner(a.x, m.y),
            self.corner(m.x, b.y),
            self.corner(m.x, m.y),
        );
        for q in [
            [c[0], mu, r, l],
            [mu, c[1], mv, r],
            [r, mv, c[2], bo],
            [l, r, bo, c[3]],
        ] {
            self.cell(q, depth - 1);
        }
    }
}

/// How well the file knows the edges of `face`: its resolution, or, where
/// a loop keeps both trimming forms, how far they are apart.
fn edge_uncertainty(model: &trusurf_geometry::Model, face: &trusurf_geometry::Face) -> f64 {
    face.outer
        .iter()
        .chain(&face.holes)
        .filter_map(|l| l.check)
        .filter(|c| c.source == trusurf_geometry::TrimSource::Both)
        .filter_map(|c| c.deviation)
        .fold(model.info.resolution_mm, f64::max)
}

/// Sine of the angle between the direction `along` and the edge of `face`
/// nearest to `p` (the chord of its boundary samples nearest to `p`).
fn sine_to_edge(face: &trusurf_geometry::Face, p: DVec3, along: DVec3) -> f64 {
    let mut best = (f64::INFINITY, DVec3::ZERO);
    for c in face.boundary() {
        for w in c.sample(16).windows(2) {
            let (a, b) = (w[0].1, w[1].1);
            let d = trusurf_geometry::numeric::dist_point_segment(p, a, b);
            if d < best.0 {
                best = (d, (b - a).normalize_or_zero());
            }
        }
    }
    along.cross(best.1).length()
}

/// The face as each of its file's trimming forms makes it: where a loop
/// keeps both forms (they agree within the file's accuracy), the face
/// trimmed by the parameter-space curves alone and by the model-space
/// curves alone; else the face itself. The dense bounds span them all: the
/// face's edge is known no better than its two forms agree.
fn trimming_forms(face: &trusurf_geometry::Face) -> Vec<trusurf_geometry::Face> {
    use trusurf_geometry::TrimLoop;
    let loops = || face.outer.iter().chain(&face.holes);
    if !loops().any(|l| !l.uv.is_empty() && !l.model.is_empty()) {
        return vec![face.clone()];
    }
    let only = |uv: bool| {
        let form = |l: &TrimLoop| {
            if uv {
                TrimLoop::new(&face.surface, l.uv.clone(), Vec::new())
            } else {
                TrimLoop::new(&face.surface, Vec::new(), l.model.clone())
            }
        };
        trusurf_geometry::Face {
            outer: face.outer.as_ref().map(form),
            holes: face.holes.iter().map(form).collect(),
            ..face.clone()
        }
    };
    vec![only(true), only(false)]
}

/// The dense bounds `(lower, upper)` on the section `z = h` of `model`
/// and how far the edges that `sec` (our section) ends on or passes
/// between leave its ends uncertain (`eps`).
fn dense_judgement(
    model: &trusurf_geometry::Model,
    sec: &trusurf_slicer::Section,
    h: f64,
) -> (f64, f64, f64) {
    let (mut lower, mut upper) = (0.0, 0.0);
    for face in &model.faces {
        let (l, u) = trimming_forms(face)
            .iter()
            .map(|f| dense_bounds(f, h))
            .fold((f64::INFINITY, 0.0f64), |(l, u), (a, b)| {
                (l.min(a), u.max(b))
            });
        lower += l;
        upper += u;
    }
    // Where the section ends on a face's edge, or passes from one face
    // to the next, that edge is known only so well: to the file's
    // resolution or the agreement of its trimming forms at a free edge
    // (an open piece's ends), to the measured gap between the faces at
    // a junction. The end may move that far across the edge, which is
    // that far over the sine of the angle between edge and section
    // along the section.
    let gap = measure_gaps(model, model_size(model))
        .largest()
        .map_or(0.0, |g| g.gap);
    let mut eps = 1e-9 * upper;
    let pieces = sec
        .loops
        .iter()
        .map(|l| (&l.points, true))
        .chain(sec.open_pieces.iter().map(|p| (&p.points, false)));
    for (pts, closed) in pieces {
        let n = pts.len();
        for (k, p) in pts.iter().enumerate() {
            let free_end = !closed && (k == 0 || k + 1 == n);
            if !(free_end || p.junction) {
                continue;
            }
            let other = if k + 1 < n { pts[k + 1] } else { pts[k - 1] };
            let along = (other.xyz - p.xyz).normalize_or_zero();
            let face = &model.faces[p.face];
            let known = if free_end {
                edge_uncertainty(model, face)
            } else {
                gap
            };
            eps += known / sine_to_edge(face, p.xyz, along).max(MIN_EDGE_SINE);
        }
    }
    (lower, upper, eps)
}

#[test]
fn the_dense_section_holds_ours_where_it_judges_opencascade() {
    let Some(dir) = fixtures_or_skip("the_dense_section_holds_ours_where_it_judges_opencascade")
    else {
        return;
    };
    let mut failures = Vec::new();
    for &(name, k, verdict) in DENSE_VERDICTS {
        let path = dir.join("real/occt").join(name);
        let r: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(path.with_file_name(name.replace(".igs", ".ref.json")))
                .unwrap(),
        )
        .unwrap();
        let want = &r["sections"][k];
        let (z, occt) = (
            want["z"].as_f64().unwrap(),
            want["occt_total_length"].as_f64().unwrap(),
        );
        let model = trusurf_iges::read_file(&path).unwrap();
        let (options, _) = SectionOptions::for_model(&model);
        let sec = Sectioner::new(&model, options).section(z);
        let ours = sec.total_length() + sec.open_length();
        let heights: &[f64] = if verdict == Dense::EdgePlane {
            &[z - EDGE_PLANE_OFFSET, z + EDGE_PLANE_OFFSET]
        } else {
            &[z]
        };
        let mut outside = true;
        let mut within = true;
        let mut spread = 0.0f64;
        let mut bounds = Vec::new();
        for &h in heights {
            let (lower, upper, eps) = dense_judgement(&model, &sec, h);
            if !(ours >= lower - eps && ours <= upper + eps) {
                failures.push(format!(
                    "{name} section {k}: ours {ours} outside the dense bounds at z = {h} [{lower}, {upper}] (+- {eps})"
                ));
            }
            outside &= occt < lower - eps || occt > upper + eps;
            within &= !(occt < lower - eps || occt > upper + eps);
            spread = spread.max(upper - lower + 2.0 * eps);
            bounds.push(format!("[{lower}, {upper}] (+- {eps})"));
        }
        let bounds = bounds.join(", ");
        match verdict {
            Dense::Disproved | Dense::EdgePlane if !outside => failures.push(format!(
                "{name} section {k}: OpenCASCADE's {occt} is within the dense bounds {bounds}: not disproved"
            )),
            Dense::FileAccuracy if !within => failures.push(format!(
                "{name} section {k}: OpenCASCADE's {occt} is outside the dense bounds {bounds}: disproved, not a matter of the file's accuracy"
            )),
            Dense::FileAccuracy if spread <= OPEN_REL * occt => failures.push(format!(
                "{name} section {k}: the dense bounds {bounds} are within 1e-4: decidable"
            )),
            _ => {}
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

#[test]
fn real_sections_match_the_references() {
    let Some(dir) = fixtures_or_skip("real_sections_match_the_references") else {
        return;
    };
    let mut failures = Vec::new();
    let mut checked = 0;
    for (path, r) in real_corpus(&dir) {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let Ok(model) = trusurf_iges::read_file(&path) else {
            continue; // the reader's own test says which files do not read
        };
        let (options, _) = SectionOptions::for_model(&model);
        let s = Sectioner::new(&model, options);
        let Some(sections) = r["sections"].as_array() else {
            continue;
        };
        for (k, want) in sections.iter().enumerate() {
            if want["verdict_skip"].as_bool() == Some(true)
                || want["plane_contains_horizontal_face"].as_bool() == Some(true)
            {
                continue;
            }
            if DENSE_VERDICTS
                .iter()
                .any(|d| (d.0, d.1) == (name.as_str(), k))
            {
                continue; // compared with the dense section instead (below)
            }
            let z = want["z"].as_f64().unwrap();
            let sec = s.section(z);
            let length = sec.total_length();
            // The reported length is the curve's: never shorter than the
            // polyline of the reported points (chords of a curve), and
            // longer by no more than the chord tolerance allows per chord.
            let tol = s.options().chord_tolerance;
            let pieces = sec
                .loops
                .iter()
                .map(|l| (&l.points, l.length, true))
                .chain(sec.open_pieces.iter().map(|p| (&p.points, p.length, false)));
            for (pts, reported, closed) in pieces {
                let n = pts.len();
                let segments = if closed { n } else { n - 1 };
                let poly: f64 = (0..segments)
                    .map(|k| (pts[(k + 1) % n].xyz - pts[k].xyz).length())
                    .sum();
                let excess = reported - poly;
                if !(excess >= -1e-9 * poly && excess <= segments as f64 * tol) {
                    failures.push(format!(
                        "{name} section {k} (z = {z}): length {reported} against its polyline {poly}"
                    ));
                }
            }
            let problem = if want["closed"].as_bool() == Some(true) {
                let n = want["n_loops"].as_u64().unwrap() as usize;
                let l_ref = want["chained_length"].as_f64().unwrap();
                let a_ref = want["net_area"].as_f64().unwrap();
                let area_checked = want["area_unverified"].as_bool() != Some(true);
                // Our net area against the exact curve's, refined
                // independently of the tracer; where OpenCASCADE's is
                // disproved, it must lie outside those bounds.
                let disproved = AREA_VERDICTS.contains(&(name.as_str(), k));
                let ours = sec.net_area();
                let area_problem = match refined_area(&model, &sec, z) {
                    Err(e) => Some(e),
                    Ok((a, e)) if (ours - a).abs() > e => Some(format!(
                        "net area {ours} outside the refined polygon's {a} +- {e}"
                    )),
                    Ok((a, e)) if disproved && (a_ref - a).abs() <= e => Some(format!(
                        "OpenCASCADE's net area {a_ref} is within the refined polygon's {a} +- {e}: not disproved"
                    )),
                    _ if !disproved && area_checked && rel(ours, a_ref) > CLOSED_REL => {
                        Some(format!("net area {ours} against {a_ref}"))
                    }
                    _ => None,
                };
                if sec.loops.len() != n {
                    Some(format!("{} loops, reference {n}", sec.loops.len()))
                } else if !sec.open_pieces.is_empty() {
                    Some(format!("{} open pieces", sec.open_pieces.len()))
                } else if rel(length, l_ref) > CLOSED_REL {
                    Some(format!("length {length} against {l_ref}"))
                } else {
                    area_problem
                }
            } else {
                let l_ref = want["independent_total_length"]
                    .as_f64()
                    .unwrap_or_else(|| want["occt_total_length"].as_f64().unwrap());
                let total = length + sec.open_length();
                (rel(total, l_ref) > OPEN_REL).then(|| {
                    format!(
                        "total length {total} ({} loops, {} open pieces) against {l_ref}",
                        sec.loops.len(),
                        sec.open_pieces.len()
                    )
                })
            };
            checked += 1;
            let known = NOT_YET.iter().find(|c| c.0 == name && c.1 == k);
            match (problem, known) {
                (Some(p), None) => failures.push(format!("{name} section {k} (z = {z}): {p}")),
                (None, Some(c)) => failures.push(format!(
                    "{name} section {k} (z = {z}) now matches: take it off NOT_YET ({})",
                    c.2
                )),
                _ => {}
            }
        }
    }
    assert!(checked >= 150, "only {checked} sections checked");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// OpenCASCADE's lying cylinder from I-DEAS (radius 25, 150 long, planar
/// caps trimmed by circles): just under its top the section is the two
/// generators and a short chord on each cap, 300 + 4 sqrt(25^2 - z^2)
/// (closed form). The caps' chords lie between samples of their trimming
/// circles that are all below the plane (and inside the inside-test
/// polygon's chord of the circle's top) and were lost, leaving two open
/// generators, within some 0.02 mm of the top (the top layer's in-plane
/// difference was unbounded for want of them).
#[test]
fn just_under_a_lying_cylinders_top_the_caps_close_the_loop() {
    let Some(dir) = fixtures_or_skip("just_under_a_lying_cylinders_top_the_caps_close_the_loop")
    else {
        return;
    };
    let model = trusurf_iges::read_file(&dir.join("real/occt/OCC8842_cylinder_Ideas.igs")).unwrap();
    let (options, _) = SectionOptions::for_model(&model);
    let s = Sectioner::new(&model, options);
    for depth in [1e-1, 1e-2, 1e-3, 2e-7] {
        for z in [25.0 - depth, depth - 25.0] {
            let sec = s.section(z);
            let want = 300.0 + 4.0 * (625.0 - z * z).sqrt();
            assert!(
                sec.loops.len() == 1
                    && sec.open_pieces.is_empty()
                    && rel(sec.total_length(), want) <= CLOSED_REL,
                "z = {z}: {} loops, {} open, length {} against {want}",
                sec.loops.len(),
                sec.open_pieces.len(),
                sec.total_length()
            );
        }
    }
}

/// What is wrong with the section of `s` at `z`, if anything: not one
/// closed loop (an open piece or none), or its length or area not between
/// those of the sections 0.05 mm below and above (to 1e-3 of theirs).
fn closed_between_neighbours(s: &Sectioner<'_>, z: f64) -> Option<String> {
    let sec = s.section(z);
    if sec.loops.len() != 1 || !sec.open_pieces.is_empty() {
        return Some(format!(
            "z = {z}: {} loops, {} open",
            sec.loops.len(),
            sec.open_pieces.len()
        ));
    }
    let (below, above) = (s.section(z - 0.05), s.section(z + 0.05));
    let between = |f: &dyn Fn(&trusurf_slicer::Section) -> f64| {
        let (a, b, x) = (f(&below), f(&above), f(&sec));
        x >= a.min(b) - 1e-3 * a.abs() && x <= a.max(b) + 1e-3 * a.abs()
    };
    let area = |s: &trusurf_slicer::Section| s.loops.iter().map(|l| l.area).sum::<f64>();
    (!(between(&|s| s.total_length()) && between(&area))).then(|| {
        format!(
            "z = {z}: length {} (below {}, above {}), area {} (below {}, above {})",
            sec.total_length(),
            below.total_length(),
            above.total_length(),
            area(&sec),
            area(&below),
            area(&above)
        )
    })
}

/// Where a trimming edge runs within a hair of a grid point, the section
/// still closes: on occ22470 the wall face 0 is cut along a grid row with
/// its grid points 4.2 mm apart, and near z = 74.4 its left trimming edge
/// passes 0.036 mm beyond the grid point at u = 0.75. The clip took that
/// crossing (nearest to the chord) for the one the curve meets halfway
/// along the chord, the face's piece shrank to a spur, and the section
/// was left open by 6 mm (at 74.4, 83.2 and 94.8, heights a square plan
/// at 0.2 mm steps meets). Closed, its length and area lie between those
/// of the sections 0.05 mm below and above.
#[test]
fn a_trimming_edge_beside_a_grid_point_leaves_the_section_closed() {
    sections_close_between_neighbours(
        "a_trimming_edge_beside_a_grid_point_leaves_the_section_closed",
        "occ22470.igs",
        &[74.39, 74.4, 74.401, 83.2, 94.8],
    );
}

/// Checks [`closed_between_neighbours`] at `heights` on the corpus's file
/// `name` (for the test `test`, skipped without the fixtures).
fn sections_close_between_neighbours(test: &str, name: &str, heights: &[f64]) {
    let Some(dir) = fixtures_or_skip(test) else {
        return;
    };
    let model = trusurf_iges::read_file(&dir.join("real/occt").join(name)).unwrap();
    let (options, _) = SectionOptions::for_model(&model);
    let s = Sectioner::new(&model, options);
    let failures: Vec<String> = heights
        .iter()
        .filter_map(|&z| closed_between_neighbours(&s, z))
        .collect();
    assert!(failures.is_empty(), "{name}: {}", failures.join("\n"));
}

/// A trimming curve given in model space alone, projected onto its face
/// where it runs along the face's edge a hair off the surface:
/// `bug22869_Spring.igs`'s face 0 has its base curve some 0.005 mm off
/// the surface along its edge at u = -pi. The fresh global projection,
/// taken there instead of the one continued from the neighbouring point
/// (0.0045 mm off), landed on a far point 3.3 mm away, and the polygon
/// ran out to it and back: a slit some 0.03 wide in `u` across the face's
/// region, which left its sections open by 1.6 to 4.7 mm at the heights
/// of 16 layers of its plan at 0.1 mm and put a point 0.005 mm from the
/// helix 0.34 mm from the part. Closed, each section's length and area
/// lie between those 0.05 mm below and above.
#[test]
fn a_projected_trimming_curve_along_a_face_edge_leaves_no_slit() {
    sections_close_between_neighbours(
        "a_projected_trimming_curve_along_a_face_edge_leaves_no_slit",
        "bug22869_Spring.igs",
        &[1.0861, 1.4861, 3.1858, 5.5858],
    );
}
