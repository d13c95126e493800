//! The geometry at every point of a contour loop, in the conventions of
//! DESIGN.md: outward normal (oriented from the loop, never from the
//! parameterisation), contour tangent, cutting vector, `alpha` and the
//! normal curvature along the cutting vector (eqs 4-8).

use glam::{DVec2, DVec3};
use rayon::prelude::*;
use trusurf_geometry::numeric::{POLE_NUDGE, VERTICAL_NORMAL};
use trusurf_geometry::{steepest_ascent, Model};

use crate::section::{loop_contains, Section, SectionLoop, SectionPoint, Sectioner};

/// Angle (radians) between the normals of two faces above which their
/// junction is a crease, where the ruling follows the edge.
pub const DEFAULT_CREASE_ANGLE: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// Relative height (of the walk's length plus one mm) at which a walk to a
/// height has arrived; also the relative height below which a face counts
/// as flat for the side probes.
pub const WALK_HEIGHT_TOLERANCE: f64 = 1e-9;

/// Curvatures smaller than this (1/mm) count as zero when looking for a
/// sign change (an inflection).
pub const KAPPA_ZERO: f64 = 1e-9;

/// Geometry of one contour point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointGeometry {
    /// The section point.
    pub at: SectionPoint,
    /// Unit outward normal.
    pub normal: DVec3,
    /// Unit horizontal tangent along the loop.
    pub tangent: DVec3,
    /// Cutting vector: unit, pointing up; at a crease the edge's tangent.
    pub cutting: DVec3,
    /// Angle between the normal and the layer plane (`sin alpha = n_z`).
    pub alpha: f64,
    /// Normal curvature along the cutting vector, convex positive; `None`
    /// at a crease (the ruling follows the edge).
    pub kappa: Option<f64>,
    /// True at a crease between two faces.
    pub crease: bool,
    /// +1 when the face's natural normal `s_u x s_v` is outward here, -1
    /// when it is inward.
    pub side: f64,
}

/// The outward normal of face `f` at `uv`, given the outward horizontal
/// direction `out` (from the loop): the natural normal or its opposite.
fn oriented_normal(
    model: &Model,
    f: usize,
    uv: DVec2,
    out: DVec2,
) -> Option<(DVec3, f64, trusurf_geometry::SurfaceDerivs)> {
    let s = &model.faces[f].surface;
    let d = s.derivs(uv.x, uv.y);
    let n = d.natural_normal().or_else(|| {
        // A pole: step a little into the domain.
        let [(u0, u1), (v0, v1)] = s.domain();
        let (u, v) = (
            uv.x + POLE_NUDGE * (0.5 * (u0 + u1) - uv.x),
            uv.y + POLE_NUDGE * (0.5 * (v0 + v1) - uv.y),
        );
        s.derivs(u, v).natural_normal()
    })?;
    let side = if n.truncate().dot(out) >= 0.0 {
        1.0
    } else {
        -1.0
    };
    Some((side * n, side, d))
}

/// Analyses every point of a loop (outer loops counter-clockwise, holes
/// clockwise, so the material is on the left).
pub fn analyse_loop(model: &Model, l: &SectionLoop, crease_angle: f64) -> Vec<PointGeometry> {
    let n = l.points.len();
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let p = l.points[k];
        let prev = l.points[(k + n - 1) % n].xyz.truncate();
        let next = l.points[(k + 1) % n].xyz.truncate();
        let travel = (next - prev).try_normalize().unwrap_or(DVec2::X);
        let right = DVec2::new(travel.y, -travel.x);
        let Some((normal, side, d)) = oriented_normal(model, p.face, p.uv, right) else {
            continue;
        };
        let t = DVec2::new(-normal.y, normal.x)
            .try_normalize()
            .unwrap_or(travel);
        let t = if t.dot(travel) < 0.0 { -t } else { t };
        let tangent = t.extend(0.0);
        let alpha = normal.z.clamp(-1.0, 1.0).asin();
        let mut crease = false;
        let mut cutting = steepest_ascent(normal).unwrap_or(DVec3::Z);
        if let Some((f2, uv2)) = p.alt.filter(|a| a.0 != p.face) {
            if let Some((n2, _, _)) = oriented_normal(model, f2, uv2, right) {
                if normal.angle_between(n2) > crease_angle {
                    let e = normal.cross(n2);
                    if let Some(e) = e.try_normalize().filter(|e| e.z.abs() > VERTICAL_NORMAL) {
                        crease = true;
                        cutting = if e.z < 0.0 { -e } else { e };
                    }
                }
            }
        }
        let kappa = (!crease).then(|| d.normal_curvature(normal, cutting));
        out.push(PointGeometry {
            at: p,
            normal,
            tangent,
            cutting,
            alpha,
            kappa,
            crease,
            side,
        });
    }
    out
}

/// Walks on the surface from a contour point along the steepest-ascent
/// curve (the local cutting vector, re-taken at every step) until height
/// `z`, staying on the face; returns the normal curvature there along the
/// local cutting vector, with the same side. `None` where the walk meets a
/// degenerate point or leaves the face before reaching `z`.
pub fn curvature_at_height(model: &Model, g: &PointGeometry, z: f64) -> Option<f64> {
    let s = &model.faces[g.at.face].surface;
    let [(u0, u1), (v0, v1)] = s.domain();
    let (mut u, mut v) = (g.at.uv.x, g.at.uv.y);
    let total = (z - g.at.xyz.z).abs();
    for _ in 0..crate::section::NEWTON_ITERATIONS {
        let d = s.derivs(u, v);
        let n = d.natural_normal()? * g.side;
        let c = steepest_ascent(n)?;
        let f = d.point.z - z;
        if f.abs() <= WALK_HEIGHT_TOLERANCE * (1.0 + total) {
            return Some(d.normal_curvature(n, c));
        }
        // Along c the height changes at the rate c_z per unit length.
        let lim = total * (1.0 + WALK_HEIGHT_TOLERANCE) + WALK_HEIGHT_TOLERANCE;
        let step = (-f / c.z).max(-lim).min(lim);
        let (du, dv) = d.tangent_to_param(c);
        let (nu, nv) = ((u + step * du).clamp(u0, u1), (v + step * dv).clamp(v0, v1));
        if nu == u && nv == v {
            return None;
        }
        (u, v) = (nu, nv);
    }
    None
}

/// Heights per face (shares of its height) at which [`sides_from_votes`] looks
/// at the loops of a face no vote names.
pub const SIDE_PROBES: [f64; 3] = [0.25, 0.5, 0.75];

/// The votes of one section's loops on the sides of the faces they pass
/// through: `(face, side)` per contour point (the material is on the left
/// of a loop).
pub fn side_votes(model: &Model, sec: &Section, crease_angle: f64) -> Vec<(usize, f64)> {
    sec.loops
        .iter()
        .flat_map(|l| {
            analyse_loop(model, l, crease_angle)
                .into_iter()
                .map(|p| (p.at.face, p.side))
        })
        .collect()
}

/// For every face, +1 when its natural normal points out of the solid and
/// -1 when it points in, from the votes of sections' loops ([`side_votes`]:
/// those at the part's generic heights, [`crate::topology::survey`]). A
/// face with a height that no vote names is sectioned at its own
/// [`SIDE_PROBES`]; a face no section shows (a horizontal cap) is probed
/// just below and above ([`CAP_PROBE`]), else +1.
pub fn sides_from_votes(
    s: &Sectioner<'_>,
    crease_angle: f64,
    votes: impl IntoIterator<Item = (usize, f64)>,
) -> Vec<f64> {
    let model = s.model();
    let n = model.faces.len();
    let mut tally = vec![0.0; n];
    for (f, side) in votes {
        tally[f] += side;
    }
    let mut heights = Vec::new();
    for fi in (0..n).filter(|&fi| tally[fi] == 0.0) {
        let (lo, hi) = s.face_z_range(fi);
        if hi - lo > WALK_HEIGHT_TOLERANCE * (1.0 + hi.abs()) {
            heights.extend(SIDE_PROBES.iter().map(|f| lo + f * (hi - lo)));
        }
    }
    heights.sort_by(f64::total_cmp);
    heights.dedup_by(|a, b| (*a - *b).abs() < WALK_HEIGHT_TOLERANCE);
    // Each height's votes are independent: sections in parallel.
    let probed: Vec<Vec<(usize, f64)>> = heights
        .par_iter()
        .map(|&h| side_votes(model, &s.trace(h, false), crease_angle))
        .collect();
    let unvoted: Vec<bool> = tally.iter().map(|&t| t == 0.0).collect();
    for (f, side) in probed.into_iter().flatten() {
        if unvoted[f] {
            tally[f] += side;
        }
    }
    let (zmin, zmax) = s.z_range();
    let probe = CAP_PROBE * (zmax - zmin).max(1.0);
    let caps: Vec<(usize, CapSample)> = (0..n)
        .filter(|&fi| tally[fi] == 0.0)
        .filter_map(|fi| cap_sample(s, fi).map(|c| (fi, c)))
        .collect();
    // Caps at one height share their sections just below and above.
    let mut cap_heights: Vec<f64> = caps.iter().map(|c| c.1.point.z).collect();
    cap_heights.sort_by(f64::total_cmp);
    cap_heights.dedup_by(|a, b| (*a - *b).abs() <= WALK_HEIGHT_TOLERANCE * (1.0 + b.abs()));
    let beside: Vec<[Section; 2]> = cap_heights
        .par_iter()
        .map(|&z| [z - probe, z + probe].map(|h| s.trace(h, false)))
        .collect();
    for (fi, cap) in caps {
        let k = cap_heights.partition_point(|&z| {
            z < cap.point.z - WALK_HEIGHT_TOLERANCE * (1.0 + cap.point.z.abs())
        });
        let solid = |sec: &Section| {
            sec.loops
                .iter()
                .filter(|l| loop_contains(l, cap.point.truncate()))
                .count()
                % 2
                == 1
        };
        let [below, above] = &beside[k.min(beside.len() - 1)];
        tally[fi] = match (solid(below), solid(above)) {
            (true, false) => cap.normal_z.signum(),
            (false, true) => -cap.normal_z.signum(),
            _ => 0.0,
        };
    }
    tally
        .iter()
        .map(|&t| if t < 0.0 { -1.0 } else { 1.0 })
        .collect()
}

/// Relative height step (of the part's height) at which a horizontal face
/// is probed for material just below and just above it.
pub const CAP_PROBE: f64 = 1e-5;

/// A point of a horizontal face no section shows, and its natural normal's
/// z: the face's outward normal points up when the material is just below
/// the point and down when it is just above (point-in-loop of the sections
/// a little below and above, in [`sides_from_votes`]).
struct CapSample {
    point: DVec3,
    normal_z: f64,
}

/// A point inside face `fi` where its natural normal is near vertical.
fn cap_sample(s: &Sectioner<'_>, fi: usize) -> Option<CapSample> {
    let face = &s.model().faces[fi];
    let [(u0, u1), (v0, v1)] = face.surface.domain();
    const GRID: usize = 8;
    let (u, v) = (0..=GRID * GRID)
        .map(|k| {
            if k == 0 {
                (0.5, 0.5)
            } else {
                let (i, j) = ((k - 1) % GRID, (k - 1) / GRID);
                (
                    (i as f64 + 0.5) / GRID as f64,
                    (j as f64 + 0.5) / GRID as f64,
                )
            }
        })
        .map(|(a, b)| (u0 + a * (u1 - u0), v0 + b * (v1 - v0)))
        .find(|&(u, v)| face.contains_uv(u, v))?;
    let d = face.surface.derivs(u, v);
    let n = d.natural_normal()?;
    if n.z.abs() < 0.5 {
        return None;
    }
    Some(CapSample {
        point: d.point,
        normal_z: n.z,
    })
}
