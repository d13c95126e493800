//! Exact plane sections `z = h` of a model.
//!
//! Every face is sampled once on a parameter grid through its knots and
//! the critical points of its height (so a local top is a grid vertex). A
//! section marches that grid: a crossing on a grid edge is found exactly on
//! the iso-parameter line (safeguarded Newton), crossings are linked cell by
//! cell into chains, chains are clipped to the real (trimmed) part of the
//! face at the exact boundary crossings, chained across faces and seams
//! into closed loops, and refined by Newton's method until every chord is
//! within the chord tolerance of the true curve.
//!
//! A point exactly at height `h` counts as above the plane, so a section
//! at a height where the part has a horizontal edge or face is the limit
//! from below, taken once (the lowest height of the part is the limit from
//! above).

use glam::{DVec2, DVec3};
use rayon::prelude::*;
use trusurf_geometry::numeric::{CONVERGED_STEP, POLE_NUDGE, SAME_POINT, VERTICAL_NORMAL};
use trusurf_geometry::{
    measure_gaps, Aabb, BoundaryCurve, Face, GapReport, Model, NurbsSurface, TrimSource,
};

/// Settings of the section tracer.
#[derive(Clone, Copy, Debug)]
pub struct SectionOptions {
    /// Largest distance (mm) between a chord of the traced polyline and
    /// the true section curve.
    pub chord_tolerance: f64,
    /// Grid cells per polynomial piece in each direction.
    pub grid_per_span: usize,
    /// Minimum grid cells in each direction of a face.
    pub grid_min: usize,
    /// Maximum grid cells in each direction of a face.
    pub grid_max: usize,
    /// Largest gap (mm) closed when chaining pieces into loops; larger gaps
    /// are reported.
    pub join_tolerance: f64,
}

impl Default for SectionOptions {
    fn default() -> Self {
        Self {
            chord_tolerance: 1e-3,
            grid_per_span: 6,
            grid_min: 24,
            grid_max: 256,
            join_tolerance: 1e-3,
        }
    }
}

/// Default chord tolerance (mm), for parts of ordinary size...
pub const DEFAULT_CHORD_TOLERANCE: f64 = 1e-3;
/// ... and at most this fraction of the part's size (a 0.1 mm part is
/// traced as finely, relative to itself, as a 100 mm one).
pub const CHORD_RELATIVE: f64 = 1e-5;
/// Default join tolerance (mm) where the faces meet exactly...
pub const DEFAULT_JOIN_TOLERANCE: f64 = 1e-3;
/// ... raised to this many times the widest gap measured between faces...
pub const JOIN_GAP_FACTOR: f64 = 2.0;
/// ... but never above this (mm)...
pub const JOIN_CAP: f64 = 0.05;
/// ... nor above this fraction of the part's size.
pub const JOIN_CAP_RELATIVE: f64 = 1e-4;
/// Gaps are looked for up to this many join caps from each edge (beyond,
/// an edge is free).
pub const GAP_SEARCH_CAPS: f64 = 10.0;

impl SectionOptions {
    /// Settings for `model`: the chord tolerance scaled to its size, and
    /// the join tolerance derived from the gaps measured between its faces
    /// (returned too), capped at [`JOIN_CAP`] or [`JOIN_CAP_RELATIVE`] of
    /// its size, whichever is smaller.
    pub fn for_model(model: &Model) -> (Self, GapReport) {
        let size = model_size(model);
        let cap = JOIN_CAP.min(JOIN_CAP_RELATIVE * size);
        let gaps = measure_gaps(model, GAP_SEARCH_CAPS * cap);
        let widest = gaps.largest().map_or(0.0, |g| g.gap);
        let floor = DEFAULT_JOIN_TOLERANCE.min(cap);
        let options = Self {
            chord_tolerance: DEFAULT_CHORD_TOLERANCE.min(CHORD_RELATIVE * size),
            join_tolerance: (JOIN_GAP_FACTOR * widest).clamp(floor, cap),
            ..Self::default()
        };
        (options, gaps)
    }
}

/// The size of a model (diagonal of its control points' box, mm): the
/// scale of its tolerances.
pub fn model_size(model: &Model) -> f64 {
    let b = model
        .faces
        .iter()
        .map(|f| f.surface.control_bbox())
        .fold(Aabb::EMPTY, Aabb::union);
    if b.is_empty() {
        1.0
    } else {
        b.size().length().max(f64::MIN_POSITIVE)
    }
}

/// Newton iterations at most when refining a point onto the section.
pub const NEWTON_ITERATIONS: usize = 50;
/// Height residual (relative to the part size) at which a point counts as
/// on the plane.
pub const HEIGHT_RESIDUAL: f64 = 1e-13;
/// A point within this many model resolutions (the file's own tolerance)
/// of a trimming edge is on that edge.
pub const ON_BOUNDARY_RESOLUTIONS: f64 = 10.0;
/// ... but at most this (mm)...
pub const ON_BOUNDARY_CAP: f64 = 1e-4;
/// ... and at most this fraction of the part's size.
pub const ON_BOUNDARY_CAP_RELATIVE: f64 = 1e-6;
/// Relative distance (of a parameter range) within which two grid lines or
/// two horizontal points are one.
pub const SAME_PARAMETER: f64 = 1e-9;
/// Relative difference of length and of area below which two loops at one
/// height (lying on each other) are one loop met twice.
pub const DUPLICATE_LOOP: f64 = 1e-6;
/// How many height tolerances a section that leaves open pieces (a plane
/// through an edge or seam) is moved to close them.
pub const PERTURB_STEPS: f64 = 10.0;
/// A chain ending on its face's own edge is carried to a crossing of the
/// shared model-space edge up to this many times the face's measured
/// disagreement between its two trimming forms.
pub const TRIM_SNAP_FACTOR: f64 = 2.0;
/// A walk along the section curve between two boundary crossings takes
/// this many steps over the distance to the nearest other crossing.
pub const WALK_STEPS_PER_GAP: f64 = 16.0;
/// Most steps of one walk.
pub const WALK_MAX_STEPS: usize = 4096;
/// A walk that leaves the face within this many steps of a boundary
/// crossing has arrived there.
pub const WALK_ARRIVAL_STEPS: f64 = 2.0;
/// Largest turn (radians) of the tangent along one refined chord for which
/// the chord's length and area are corrected by the arc through its end
/// tangents (30 degrees: a chord within the chord tolerance of a curve
/// turning more is at a crease or a tip tighter than that tolerance).
pub const ARC_TRUST_ANGLE: f64 = std::f64::consts::PI / 6.0;
/// A chord's midpoint may move at most this fraction of the chord's
/// parameter length when it is put onto the plane.
pub const MIDPOINT_SLIDE: f64 = 0.5;
/// Deepest recursive halving of one chord.
pub const MAX_CHORD_DEPTH: usize = 24;

/// A point of a section, exactly on the surface at the section height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionPoint {
    /// Position (z = the section height).
    pub xyz: DVec3,
    /// Index of the face it lies on.
    pub face: usize,
    /// Parameters on that face's surface.
    pub uv: DVec2,
    /// True where the loop passes from one face to another.
    pub junction: bool,
    /// At a junction or a seam: the same point on the next face (or on
    /// the other side of the seam), as (face, parameters).
    pub alt: Option<(usize, DVec2)>,
}

impl SectionPoint {
    /// Parameters of this point on face `f` nearest to `near`, if known.
    pub fn uv_on(&self, f: usize, near: DVec2) -> Option<DVec2> {
        let own = (self.face == f).then_some(self.uv);
        let alt = self.alt.filter(|a| a.0 == f).map(|a| a.1);
        match (own, alt) {
            (Some(a), Some(b)) => Some(if (a - near).length() <= (b - near).length() {
                a
            } else {
                b
            }),
            (a, b) => a.or(b),
        }
    }
}

/// One closed loop of a section.
#[derive(Clone, Debug)]
pub struct SectionLoop {
    /// The points in order (the first is not repeated at the end); outer
    /// loops run counter-clockwise seen from +z, holes clockwise.
    pub points: Vec<SectionPoint>,
    /// True for an outer boundary (nesting depth 0, 2, ...).
    pub outer: bool,
    /// Curve length (arc-corrected polyline: each chord replaced by the
    /// circular arc that meets the exact tangents at its ends).
    pub length: f64,
    /// Enclosed area, positive for outer loops and negative for holes
    /// (arc-corrected like the length).
    pub area: f64,
}

/// A place where the tracer could not close a loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpenEnd {
    /// Where the open piece ends.
    pub at: DVec3,
    /// Distance to the nearest other free end (infinite when none).
    pub gap: f64,
}

/// A piece of a section that could not be closed into a loop (an open
/// sheet, a gap between faces wider than the join tolerance, a face that
/// is missing).
#[derive(Clone, Debug)]
pub struct OpenPiece {
    /// The points in order, refined like a loop's (chords within the chord
    /// tolerance of the curve).
    pub points: Vec<SectionPoint>,
    /// Curve length (arc-corrected like a loop's, without a closing chord).
    pub length: f64,
    /// Distance from its ends to the nearest other free end (infinite when
    /// none).
    pub gap: f64,
}

/// A plane section.
#[derive(Clone, Debug)]
pub struct Section {
    /// Height of the plane.
    pub z: f64,
    /// Closed loops.
    pub loops: Vec<SectionLoop>,
    /// Ends of pieces that could not be closed into a loop.
    pub open_ends: Vec<OpenEnd>,
    /// The pieces that could not be closed into a loop.
    pub open_pieces: Vec<OpenPiece>,
    /// Places where a loop was closed across a gap wider than the file's
    /// stated resolution (within the join tolerance).
    pub wide_joins: Vec<OpenEnd>,
}

impl Section {
    /// Sum of the loop lengths.
    pub fn total_length(&self) -> f64 {
        self.loops.iter().map(|l| l.length).sum()
    }
    /// Outer areas minus hole areas.
    pub fn net_area(&self) -> f64 {
        self.loops.iter().map(|l| l.area).sum()
    }
    /// Sum of the open pieces' lengths.
    pub fn open_length(&self) -> f64 {
        self.open_pieces.iter().map(|p| p.length).sum()
    }
}

/// One face prepared for sectioning.
#[derive(Clone, Debug)]
struct FaceGrid<'m> {
    /// Horizontal points `(u, v, z, summit or hollow)` of the surface
    /// (before trimming).
    horizontal: Vec<(f64, f64, f64, bool)>,
    /// Boundary curves of a trimmed face with samples `(t, point)`.
    boundary: Vec<(BoundaryCurve<'m>, Vec<(f64, DVec3)>)>,
    us: Vec<f64>,
    vs: Vec<f64>,
    /// Height at each grid vertex, `u` fastest.
    z: Vec<f64>,
    /// Each grid vertex, `u` fastest (seeds for projections).
    xyz: Vec<DVec3>,
    /// Lowest and highest vertex height of each row of cells.
    row_range: Vec<(f64, f64)>,
    /// Height range of the whole face grid.
    range: (f64, f64),
    trimmed: bool,
    /// Half the period of each closed parameter direction (infinite where
    /// the surface is not closed that way).
    half_period: [f64; 2],
    /// Largest distance (mm) between the model-space edges the face shares
    /// and its own parameter-space edges, where the file's two forms
    /// disagree by a sewing gap and both are kept.
    trim_slack: f64,
}

/// A model prepared for repeated sections.
#[derive(Clone, Debug)]
pub struct Sectioner<'m> {
    model: &'m Model,
    grids: Vec<FaceGrid<'m>>,
    options: SectionOptions,
    /// Height tolerance for "on the plane".
    z_eps: f64,
    /// Lowest and highest z of the model.
    z_range: (f64, f64),
    /// Tight bounding box of the model.
    bbox: Aabb,
    /// Distance (mm) within which a point counts as on a trimming edge.
    on_boundary: f64,
}

fn merge_sorted(mut v: Vec<f64>, extra: &[f64], min_gap: f64) -> Vec<f64> {
    v.extend_from_slice(extra);
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() <= min_gap);
    v
}

/// Largest `sin^2` of the slope at a grid vertex from which Newton's method
/// looks for a horizontal point nearby.
const SLOPE_CANDIDATE: f64 = 0.05;
/// A vertex whose `sin^2` of slope is below this is horizontal itself (a
/// ridge or a flat region, where Newton's system is singular).
const SLOPE_FLAT: f64 = 1e-24;

/// Whether the surface normal at `(u, v)` is vertical (at a degenerate
/// point, a pole, the normal just inside the domain is used: a zero height
/// gradient there can come from the collapsed parameterisation alone).
fn normal_is_vertical(s: &NurbsSurface, u: f64, v: f64) -> bool {
    let [(u0, u1), (v0, v1)] = s.domain();
    let n = s.derivs(u, v).natural_normal().or_else(|| {
        let (um, vm) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
        s.derivs(u + POLE_NUDGE * (um - u), v + POLE_NUDGE * (vm - v))
            .natural_normal()
    });
    n.is_some_and(|n| n.z.abs() >= 1.0 - VERTICAL_NORMAL)
}

/// Points where the surface is horizontal (`z_u = z_v = 0`: maxima, minima,
/// saddles, and flat ridges or regions), as `(u, v, z)`: Newton's method
/// on the height gradient from the grid vertices where the slope is
/// locally least, kept inside the domain. The flag is true for a strict
/// summit or hollow (the height's Hessian is definite).
fn horizontal_points(s: &NurbsSurface, us: &[f64], vs: &[f64]) -> Vec<(f64, f64, f64, bool)> {
    let (nu, nv) = (us.len(), vs.len());
    let mut slope = Vec::with_capacity(nu * nv);
    for &v in vs {
        for &u in us {
            let d = s.derivs(u, v);
            let m = d.su.length_squared() + d.sv.length_squared();
            slope.push(if m > 0.0 {
                (d.su.z * d.su.z + d.sv.z * d.sv.z) / m
            } else {
                0.0
            });
        }
    }
    let [(u0, u1), (v0, v1)] = s.domain();
    let mut out: Vec<(f64, f64, f64, bool)> = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            let here = slope[j * nu + i];
            if here > SLOPE_CANDIDATE {
                continue;
            }
            let mut least = true;
            for dj in -1i64..=1 {
                for di in -1i64..=1 {
                    let (a, b) = (i as i64 + di, j as i64 + dj);
                    if (di, dj) != (0, 0)
                        && a >= 0
                        && b >= 0
                        && (a as usize) < nu
                        && (b as usize) < nv
                    {
                        least &= slope[b as usize * nu + a as usize] >= here;
                    }
                }
            }
            if !least {
                continue;
            }
            let (mut u, mut v) = (us[i], vs[j]);
            let mut found = here <= SLOPE_FLAT;
            for _ in 0..NEWTON_ITERATIONS {
                let d = s.derivs(u, v);
                let (gu, gv) = (d.su.z, d.sv.z);
                let (a, b, c) = (d.suu.z, d.suv.z, d.svv.z);
                let det = a * c - b * b;
                if det.abs() < 1e-300 {
                    break;
                }
                let (nu_, nv_) = (
                    (u + (-gu * c + gv * b) / det).clamp(u0, u1),
                    (v + (-gv * a + gu * b) / det).clamp(v0, v1),
                );
                let moved = (d.su * (nu_ - u) + d.sv * (nv_ - v)).length();
                (u, v) = (nu_, nv_);
                if moved < CONVERGED_STEP * (1.0 + d.point.length()) {
                    let d = s.derivs(u, v);
                    let m = d.su.length_squared() + d.sv.length_squared();
                    found |= m == 0.0 || (d.su.z * d.su.z + d.sv.z * d.sv.z) / m <= 1e-20;
                    break;
                }
            }
            if !found || !normal_is_vertical(s, u, v) {
                continue;
            }
            let d = s.derivs(u, v);
            let definite = d.suu.z * d.svv.z - d.suv.z * d.suv.z > 0.0;
            if !out.iter().any(|q| {
                (q.0 - u).abs() <= SAME_PARAMETER * (u1 - u0)
                    && (q.1 - v).abs() <= SAME_PARAMETER * (v1 - v0)
            }) {
                out.push((u, v, d.point.z, definite));
            }
        }
    }
    out
}

impl<'m> Sectioner<'m> {
    /// Prepares every face of `model`.
    pub fn new(model: &'m Model, options: SectionOptions) -> Self {
        let mut grids = Vec::with_capacity(model.faces.len());
        let mut zr = (f64::INFINITY, f64::NEG_INFINITY);
        // Faces are prepared independently, in parallel.
        grids.extend(
            model
                .faces
                .par_iter()
                .map(|f| Self::grid(f, &options))
                .collect::<Vec<_>>(),
        );
        for g in &grids {
            zr = (zr.0.min(g.range.0), zr.1.max(g.range.1));
        }
        let size = (zr.1 - zr.0).abs().max(1.0);
        let bb = model.bbox();
        let z_range = if bb.is_empty() {
            zr
        } else {
            (bb.min.z, bb.max.z)
        };
        Self {
            model,
            grids,
            options,
            z_eps: HEIGHT_RESIDUAL * size * 1e3,
            z_range,
            bbox: bb,
            on_boundary: (ON_BOUNDARY_RESOLUTIONS * model.info.resolution_mm)
                .max(1e-9 * size)
                .min(ON_BOUNDARY_CAP.min(ON_BOUNDARY_CAP_RELATIVE * model_size(model))),
        }
    }

    /// The model being sectioned.
    pub fn model(&self) -> &'m Model {
        self.model
    }

    /// Tight bounding box of the model (found once, when prepared).
    pub fn bbox(&self) -> Aabb {
        self.bbox
    }

    /// Lowest and highest z of the model.
    pub fn z_range(&self) -> (f64, f64) {
        self.z_range
    }

    /// Heights where the real part of some face is horizontal (its summits,
    /// hollows, saddles, flat ridges and horizontal regions), sorted.
    pub fn horizontal_heights(&self) -> Vec<f64> {
        let mut hs = Vec::new();
        for (fi, g) in self.grids.iter().enumerate() {
            let face = &self.model.faces[fi];
            for &(u, v, z, _) in &g.horizontal {
                let p = face.surface.point(u, v);
                if !g.trimmed
                    || face.contains_uv(u, v)
                    || self.boundary_distance(fi, p, self.on_boundary) <= self.on_boundary
                {
                    hs.push(z);
                }
            }
        }
        hs.sort_by(f64::total_cmp);
        hs.dedup_by(|a, b| (*a - *b).abs() <= self.z_eps);
        hs
    }

    /// Height range of face `fi` (of its sampling grid).
    pub fn face_z_range(&self, fi: usize) -> (f64, f64) {
        self.grids[fi].range
    }

    /// The settings in use.
    pub fn options(&self) -> &SectionOptions {
        &self.options
    }

    fn grid(f: &'m Face, o: &SectionOptions) -> FaceGrid<'m> {
        let s = &f.surface;
        let params = |dir: usize| {
            let bps = s.breakpoints(dir);
            let pieces = bps.len() - 1;
            let per = o.grid_per_span.max(1).max(o.grid_min.div_ceil(pieces));
            s.sample_params(dir, per, o.grid_max + 1)
        };
        let (mut us, mut vs) = (params(0), params(1));
        let eval = |us: &[f64], vs: &[f64]| {
            let mut xyz = Vec::with_capacity(us.len() * vs.len());
            for &v in vs {
                for &u in us {
                    xyz.push(s.point(u, v));
                }
            }
            xyz
        };
        let crit = horizontal_points(s, &us, &vs);
        // Summits and hollows become grid vertices, so a plane just below
        // a summit still sees a sign change; saddles and flat ridges do
        // not (a plane through them would meet the grid in a degenerate
        // vertex).
        let summits: Vec<_> = crit.iter().filter(|c| c.3).collect();
        let xyz = if summits.is_empty() {
            eval(&us, &vs)
        } else {
            let cu: Vec<f64> = summits.iter().map(|c| c.0).collect();
            let cv: Vec<f64> = summits.iter().map(|c| c.1).collect();
            let du = SAME_PARAMETER * (s.domain()[0].1 - s.domain()[0].0);
            let dv = SAME_PARAMETER * (s.domain()[1].1 - s.domain()[1].0);
            us = merge_sorted(us, &cu, du);
            vs = merge_sorted(vs, &cv, dv);
            eval(&us, &vs)
        };
        let z: Vec<f64> = xyz.iter().map(|p| p.z).collect();
        let nu = us.len();
        let trimmed = f.is_trimmed();
        let mut row_range = Vec::with_capacity(vs.len() - 1);
        let mut range = (f64::INFINITY, f64::NEG_INFINITY);
        for j in 0..vs.len() - 1 {
            let r = z[j * nu..(j + 2) * nu]
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            range = (range.0.min(r.0), range.1.max(r.1));
            row_range.push(r);
        }
        let boundary = if trimmed {
            f.boundary()
                .into_iter()
                .map(|c| {
                    let pts = c.sample(BOUNDARY_SAMPLES_PER_SPAN);
                    (c, pts)
                })
                .collect()
        } else {
            Vec::new()
        };
        let closed = s.closed_directions();
        let dom = s.domain();
        let half_period = [0, 1].map(|k| {
            if closed[k] {
                0.5 * (dom[k].1 - dom[k].0)
            } else {
                f64::INFINITY
            }
        });
        let trim_slack = f
            .outer
            .iter()
            .chain(&f.holes)
            .filter_map(|l| l.check)
            .filter(|c| c.source == TrimSource::Both)
            .filter_map(|c| c.deviation)
            .fold(0.0, f64::max);
        FaceGrid {
            trim_slack,
            half_period,
            horizontal: crit,
            boundary,
            us,
            vs,
            z,
            xyz,
            row_range,
            range,
            trimmed,
        }
    }

    /// The exact crossing of `z = h` on grid edge `e` of face `fi`: u-edges
    /// `(i, j)-(i+1, j)` are numbered `j * nu + i`, v-edges
    /// `(i, j)-(i, j+1)` are numbered `nu * nv + j * nu + i`.
    fn edge_crossing(&self, fi: usize, h: f64, e: usize) -> SectionPoint {
        let g = &self.grids[fi];
        let s = &self.model.faces[fi].surface;
        let (nu, nv) = (g.us.len(), g.vs.len());
        let (is_v, k) = if e >= nu * nv {
            (true, e - nu * nv)
        } else {
            (false, e)
        };
        let (i, j) = (k % nu, k / nu);
        let (a, b, za, zb) = if is_v {
            (g.vs[j], g.vs[j + 1], g.z[j * nu + i], g.z[(j + 1) * nu + i])
        } else {
            (g.us[i], g.us[i + 1], g.z[j * nu + i], g.z[j * nu + i + 1])
        };
        let at = |t: f64| if is_v { (g.us[i], t) } else { (t, g.vs[j]) };
        let t = root_on_iso(s, h, a, b, za, zb, is_v, at, self.z_eps);
        let (u, v) = at(t);
        let p = s.point(u, v);
        SectionPoint {
            xyz: DVec3::new(p.x, p.y, h),
            face: fi,
            uv: DVec2::new(u, v),
            junction: false,
            alt: None,
        }
    }

    /// Visits the exact crossings of `z = h` with every grid edge of every
    /// face, on the real part of the face, unordered, until `visit`
    /// returns false (cheap screening: no chaining, no refinement).
    /// Returns false when stopped early.
    pub fn for_each_crossing(&self, h: f64, visit: &mut dyn FnMut(&SectionPoint) -> bool) -> bool {
        let above = |z: f64| z >= h - self.z_eps;
        for (fi, g) in self.grids.iter().enumerate() {
            if g.range.1 < h - self.z_eps || g.range.0 > h + self.z_eps {
                continue;
            }
            let (nu, nv) = (g.us.len(), g.vs.len());
            let straddles = |r: Option<&(f64, f64)>| {
                r.is_some_and(|&(lo, hi)| hi >= h - self.z_eps && lo < h - self.z_eps)
            };
            let face = &self.model.faces[fi];
            let tol = self.on_boundary;
            let on_face = |p: &SectionPoint| {
                !g.trimmed
                    || face.contains_uv(p.uv.x, p.uv.y)
                    || self.boundary_distance(fi, p.xyz, tol) <= tol
            };
            for j in 0..nv {
                let below_row = if j > 0 { g.row_range.get(j - 1) } else { None };
                if !(straddles(below_row) || straddles(g.row_range.get(j))) {
                    continue;
                }
                for i in 0..nu {
                    let here = above(g.z[j * nu + i]);
                    let mut edges = [None, None];
                    if i + 1 < nu && here != above(g.z[j * nu + i + 1]) {
                        edges[0] = Some(j * nu + i);
                    }
                    if j + 1 < nv && here != above(g.z[(j + 1) * nu + i]) {
                        edges[1] = Some(nu * nv + j * nu + i);
                    }
                    for e in edges.into_iter().flatten() {
                        let p = self.edge_crossing(fi, h, e);
                        if on_face(&p) && !visit(&p) {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }

    /// Crossings of `z = h` on the grid lines of face `fi`, linked into
    /// chains within the face (before trimming).
    fn face_chains(&self, fi: usize, h: f64, out: &mut Vec<Vec<SectionPoint>>) {
        let g = &self.grids[fi];
        let s = &self.model.faces[fi].surface;
        let (nu, nv) = (g.us.len(), g.vs.len());
        let above = |z: f64| z >= h - self.z_eps;
        // Edge crossings, indexed: u-edges (i, j): (i,j)-(i+1,j) at j*nu+i,
        // v-edges (i, j): (i,j)-(i,j+1) at nu*nv + j*nu + i. `slot` maps an
        // edge to its crossing, `adj` holds each crossing's (at most two)
        // neighbours in the cells on either side of its edge.
        const NONE: u32 = u32::MAX;
        let mut slot = vec![NONE; 2 * nu * nv];
        let mut pts: Vec<SectionPoint> = Vec::new();
        let mut adj: Vec<[u32; 2]> = Vec::new();
        let mut crossing =
            |e: usize, pts: &mut Vec<SectionPoint>, adj: &mut Vec<[u32; 2]>| -> u32 {
                if slot[e] == NONE {
                    slot[e] = pts.len() as u32;
                    pts.push(self.edge_crossing(fi, h, e));
                    adj.push([NONE; 2]);
                }
                slot[e]
            };
        let mut pair =
            |a: usize, b: usize, pts: &mut Vec<SectionPoint>, adj: &mut Vec<[u32; 2]>| {
                let (ia, ib) = (crossing(a, pts, adj), crossing(b, pts, adj));
                for (x, y) in [(ia, ib), (ib, ia)] {
                    let n = &mut adj[x as usize];
                    if n[0] == NONE {
                        n[0] = y;
                    } else if n[1] == NONE {
                        n[1] = y;
                    }
                }
            };
        for j in 0..nv - 1 {
            let (lo, hi) = g.row_range[j];
            if hi < h - self.z_eps || lo >= h - self.z_eps {
                continue;
            }
            for i in 0..nu - 1 {
                let c00 = above(g.z[j * nu + i]);
                let c10 = above(g.z[j * nu + i + 1]);
                let c01 = above(g.z[(j + 1) * nu + i]);
                let c11 = above(g.z[(j + 1) * nu + i + 1]);
                let case = (c00 as u8) | (c10 as u8) << 1 | (c11 as u8) << 2 | (c01 as u8) << 3;
                if case == 0 || case == 15 {
                    continue;
                }
                let bottom = j * nu + i; // u-edge at j
                let top = (j + 1) * nu + i; // u-edge at j+1
                let left = nu * nv + j * nu + i; // v-edge at i
                let right = nu * nv + j * nu + i + 1; // v-edge at i+1
                match case {
                    1 | 14 => pair(left, bottom, &mut pts, &mut adj),
                    2 | 13 => pair(bottom, right, &mut pts, &mut adj),
                    3 | 12 => pair(left, right, &mut pts, &mut adj),
                    4 | 11 => pair(right, top, &mut pts, &mut adj),
                    6 | 9 => pair(bottom, top, &mut pts, &mut adj),
                    7 | 8 => pair(left, top, &mut pts, &mut adj),
                    5 | 10 => {
                        // Saddle: the cell centre decides.
                        let pc =
                            s.point(0.5 * (g.us[i] + g.us[i + 1]), 0.5 * (g.vs[j] + g.vs[j + 1]));
                        if (case == 5) == above(pc.z) {
                            pair(left, top, &mut pts, &mut adj);
                            pair(bottom, right, &mut pts, &mut adj);
                        } else {
                            pair(left, bottom, &mut pts, &mut adj);
                            pair(right, top, &mut pts, &mut adj);
                        }
                    }
                    _ => {}
                }
            }
        }
        // Walk the chains: open ones from their ends first, then loops.
        let n = pts.len();
        let mut used = vec![false; n];
        let mut chains = Vec::new();
        let degree = |k: usize| adj[k].iter().filter(|&&x| x != NONE).count();
        let starts = (0..n).filter(|&k| degree(k) == 1).chain(0..n);
        for start in starts.collect::<Vec<_>>() {
            if used[start] {
                continue;
            }
            let mut chain = vec![pts[start]];
            used[start] = true;
            let mut cur = start;
            while let Some(&next) = adj[cur].iter().find(|&&x| x != NONE && !used[x as usize]) {
                cur = next as usize;
                used[cur] = true;
                chain.push(pts[cur]);
            }
            if chain.len() > 2 && adj[cur].contains(&(start as u32)) {
                chain.push(pts[start]);
            }
            chains.push(chain);
        }
        if !g.trimmed {
            out.extend(chains);
            return;
        }
        let ends = boundary_crossings(&self.model.faces[fi], h, self.z_eps);
        let mut used = vec![false; ends.len()];
        let first = out.len();
        for chain in chains {
            self.clip_to_face(fi, h, chain, &ends, &mut used, out);
        }
        // A chain that ends on the face's own edge short of the model-space
        // edge it shares with its neighbour (a sewing gap, within the
        // measured disagreement of the file's two trimming forms) is carried
        // on to that edge's crossing, where the neighbour's chain ends too.
        let slack = TRIM_SNAP_FACTOR * g.trim_slack;
        if slack > 0.0 {
            for c in &mut out[first..] {
                for at_end in [false, true] {
                    let p = if at_end { c[c.len() - 1] } else { c[0] };
                    if p.junction {
                        continue;
                    }
                    let nearest = ends
                        .iter()
                        .enumerate()
                        .filter(|&(k, _)| !used[k])
                        .map(|(k, e)| ((*e - p.xyz).length(), k))
                        .min_by(|a, b| a.0.total_cmp(&b.0));
                    if let Some((_, k)) = nearest.filter(|&(d, _)| d > 0.0 && d <= slack) {
                        used[k] = true;
                        let q = SectionPoint {
                            xyz: DVec3::new(ends[k].x, ends[k].y, h),
                            junction: true,
                            ..p
                        };
                        if at_end {
                            c.push(q);
                        } else {
                            c.insert(0, q);
                        }
                    }
                }
            }
        }
        // Boundary crossings no chain reached: the section cuts a piece of
        // the face smaller than a grid cell (a corner). Pair them.
        for (k, e) in ends.iter().enumerate() {
            let near_piece = out[first..].iter().any(|c| {
                c.iter()
                    .any(|p| (p.xyz - *e).length() <= self.options.join_tolerance)
            });
            used[k] |= near_piece;
        }
        self.pair_loose_ends(fi, h, &ends, &mut used, out, first);
    }

    /// Joins boundary crossings of face `fi` that no traced chain reached,
    /// two by two (nearest first), where the section between them runs on
    /// the real part of the face.
    fn pair_loose_ends(
        &self,
        fi: usize,
        h: f64,
        ends: &[DVec3],
        used: &mut [bool],
        out: &mut Vec<Vec<SectionPoint>>,
        first: usize,
    ) {
        let face = &self.model.faces[fi];
        let s = &face.surface;
        let g = &self.grids[fi];
        let loose: Vec<usize> = (0..ends.len()).filter(|&k| !used[k]).collect();
        if loose.len() < 2 {
            return;
        }
        // Parameters of each loose end: Newton from the nearest grid vertex.
        let uv_of = |p: DVec3| {
            let (mut best, mut at) = (f64::INFINITY, (g.us[0], g.vs[0]));
            for (j, &v) in g.vs.iter().enumerate() {
                for (i, &u) in g.us.iter().enumerate() {
                    let d = (g.xyz[j * g.us.len() + i] - p).length_squared();
                    if d < best {
                        best = d;
                        at = (u, v);
                    }
                }
            }
            let pr = trusurf_geometry::project::refine(s, p, at.0, at.1, &Default::default());
            DVec2::new(pr.u, pr.v)
        };
        let uvs: Vec<DVec2> = loose.iter().map(|&k| uv_of(ends[k])).collect();
        let mut taken = vec![false; loose.len()];
        let point = |p: DVec3, uv: DVec2| SectionPoint {
            xyz: DVec3::new(p.x, p.y, h),
            face: fi,
            uv,
            junction: true,
            alt: None,
        };
        // First by walking: from each loose end along the exact section
        // curve into the face until it leaves the face again; the loose
        // end where it leaves is its partner (a hairpin or a piece far
        // smaller than a grid cell is followed, not guessed).
        for a in 0..loose.len() {
            if taken[a] {
                continue;
            }
            let others: Vec<usize> = (0..loose.len()).filter(|&b| b != a && !taken[b]).collect();
            let nearest = others
                .iter()
                .map(|&b| (ends[loose[b]] - ends[loose[a]]).length())
                .fold(f64::INFINITY, f64::min);
            if !nearest.is_finite() {
                break;
            }
            let Some((walked, exit)) = self.walk_on_face(fi, h, ends[loose[a]], uvs[a], nearest)
            else {
                continue;
            };
            let step = nearest / WALK_STEPS_PER_GAP;
            let partner = others
                .iter()
                .copied()
                .map(|b| ((ends[loose[b]] - exit).length(), b))
                .filter(|&(d, _)| d <= WALK_ARRIVAL_STEPS * step + self.options.join_tolerance)
                .min_by(|x, y| x.0.total_cmp(&y.0));
            // A walk along a piece the grid already traced repeats it.
            let traced = walked.get(walked.len() / 2).is_some_and(|&(m, _)| {
                out[first..].iter().any(|c| {
                    c.windows(2).any(|w| {
                        dist_point_segment(m, w[0].xyz, w[1].xyz)
                            <= step.max(self.options.join_tolerance)
                    })
                })
            });
            if traced {
                taken[a] = true;
                if let Some((_, b)) = partner {
                    taken[b] = true;
                }
                continue;
            }
            if let Some((_, b)) = partner {
                let mut piece = vec![point(ends[loose[a]], uvs[a])];
                piece.extend(walked.into_iter().map(|(p, uv)| SectionPoint {
                    junction: false,
                    ..point(p, uv)
                }));
                piece.push(point(ends[loose[b]], uvs[b]));
                out.push(piece);
                taken[a] = true;
                taken[b] = true;
            }
        }
        for a in 0..loose.len() {
            if taken[a] {
                continue;
            }
            let mut order: Vec<usize> = (0..loose.len()).filter(|&b| b != a && !taken[b]).collect();
            order.sort_by(|&x, &y| {
                (ends[loose[x]] - ends[loose[a]])
                    .length()
                    .total_cmp(&(ends[loose[y]] - ends[loose[a]]).length())
            });
            for b in order {
                let (pa, pb) = (ends[loose[a]], ends[loose[b]]);
                let m = 0.5 * (uvs[a] + uvs[b]);
                let Some((u, v, q)) = self.onto_plane(s, h, m.x, m.y) else {
                    continue;
                };
                let chord = (pb - pa).length();
                if chord > 0.0 && (q - 0.5 * (pa + pb)).length() < chord && face.contains_uv(u, v) {
                    out.push(vec![point(pa, uvs[a]), point(pb, uvs[b])]);
                    taken[a] = true;
                    taken[b] = true;
                    break;
                }
            }
        }
    }

    /// Walks the exact section curve `z = h` on face `fi` from a point on
    /// its boundary into the face, in steps of `scale / WALK_STEPS_PER_GAP`
    /// (each a tangent step followed by Newton's method back onto the
    /// plane), until the walk leaves the face. Returns the points inside
    /// and the first point outside (or on the boundary); `None` when the
    /// curve does not enter the face from there.
    #[allow(clippy::type_complexity)]
    fn walk_on_face(
        &self,
        fi: usize,
        h: f64,
        start: DVec3,
        uv: DVec2,
        scale: f64,
    ) -> Option<(Vec<(DVec3, DVec2)>, DVec3)> {
        let face = &self.model.faces[fi];
        let s = &face.surface;
        let step = scale / WALK_STEPS_PER_GAP;
        if !(step > 0.0) {
            return None;
        }
        let tol = self.on_boundary;
        let inside = |u: f64, v: f64, p: DVec3| {
            face.contains_uv(u, v) || self.boundary_distance(fi, p, tol) <= tol
        };
        let tangent = |u: f64, v: f64| {
            let d = s.derivs1(u, v);
            let n = d.su.cross(d.sv);
            let t = DVec3::new(-n.y, n.x, 0.0).try_normalize()?;
            let (du, dv) = d.tangent_to_param(t);
            (du.is_finite() && dv.is_finite()).then_some((t, DVec2::new(du, dv)))
        };
        let mut cur = (start, uv);
        // The direction that enters the face.
        let (t0, duv) = tangent(uv.x, uv.y)?;
        let mut dir = None;
        for sign in [1.0, -1.0] {
            let q = uv + sign * step * duv;
            if let Some((u, v, p)) = self.onto_plane(s, h, q.x, q.y) {
                if face.contains_uv(u, v) && (p - start).length() > 0.0 {
                    dir = Some(sign * t0);
                    break;
                }
            }
        }
        let mut dir = dir?;
        let mut walked = Vec::new();
        for _ in 0..WALK_MAX_STEPS {
            let (t, duv) = tangent(cur.1.x, cur.1.y)?;
            let sign = if t.dot(dir) < 0.0 { -1.0 } else { 1.0 };
            dir = sign * t;
            let q = cur.1 + sign * step * duv;
            let (u, v, p) = self.onto_plane(s, h, q.x, q.y)?;
            if (p - cur.0).length() > 2.0 * step {
                return None; // jumped to another branch
            }
            let p = DVec3::new(p.x, p.y, h);
            if !inside(u, v, p) {
                return Some((walked, p));
            }
            walked.push((p, DVec2::new(u, v)));
            cur = (p, DVec2::new(u, v));
        }
        None
    }

    /// Keeps the parts of a chain on the real part of a trimmed face, with
    /// the ends moved onto the exact boundary crossings.
    fn clip_to_face(
        &self,
        fi: usize,
        h: f64,
        pts: Vec<SectionPoint>,
        ends: &[DVec3],
        used: &mut [bool],
        out: &mut Vec<Vec<SectionPoint>>,
    ) {
        let face = &self.model.faces[fi];
        // A point on the boundary itself (a chain running along a trimming
        // edge) counts as inside.
        let tol = self.on_boundary;
        let inside: Vec<bool> = pts
            .iter()
            .map(|p| {
                face.contains_uv(p.uv.x, p.uv.y) || self.boundary_distance(fi, p.xyz, tol) <= tol
            })
            .collect();
        if inside.iter().all(|&b| b) {
            out.push(pts);
            return;
        }
        let mut snap = |a: &SectionPoint, b: &SectionPoint| -> Option<SectionPoint> {
            // The exact boundary crossing nearest to the segment a-b.
            let mut best: Option<(f64, usize)> = None;
            for (k, &e) in ends.iter().enumerate() {
                let d = dist_point_segment(e, a.xyz, b.xyz);
                if best.is_none_or(|x| d < x.0) {
                    best = Some((d, k));
                }
            }
            let (d, k) = best?;
            let e = ends[k];
            let seg = (b.xyz - a.xyz).length();
            if d > seg.max(self.options.join_tolerance) {
                return None;
            }
            used[k] = true;
            // Its parameters: project from the inside point.
            let pr = trusurf_geometry::project::refine(
                &face.surface,
                e,
                a.uv.x,
                a.uv.y,
                &Default::default(),
            );
            Some(SectionPoint {
                xyz: DVec3::new(e.x, e.y, h),
                face: fi,
                uv: DVec2::new(pr.u, pr.v),
                junction: true,
                alt: None,
            })
        };
        let mut cur: Vec<SectionPoint> = Vec::new();
        for k in 0..pts.len() {
            if inside[k] {
                if cur.is_empty() && k > 0 && !inside[k - 1] {
                    if let Some(p) = snap(&pts[k], &pts[k - 1]) {
                        cur.push(p);
                    }
                }
                cur.push(pts[k]);
            } else if !cur.is_empty() {
                if let Some(p) = snap(&pts[k - 1], &pts[k]) {
                    cur.push(p);
                }
                out.push(std::mem::take(&mut cur));
            }
        }
        if !cur.is_empty() {
            out.push(cur);
        }
    }

    /// Distance from `p` to the boundary curves of trimmed face `fi`
    /// (exact where below `limit`: refined on the nearest curve piece).
    fn boundary_distance(&self, fi: usize, p: DVec3, limit: f64) -> f64 {
        let mut best = f64::INFINITY;
        for (c, pts) in &self.grids[fi].boundary {
            for w in pts.windows(2) {
                let d = dist_point_segment(p, w[0].1, w[1].1);
                // The chord may be off the curve by its sagitta: refine only
                // the candidates that can be near enough.
                let sag = (w[1].1 - w[0].1).length();
                if d - sag > limit.min(best) {
                    continue;
                }
                let (t, _) = trusurf_geometry::numeric::golden_section_min(
                    |t| (c.point(t) - p).length(),
                    w[0].0,
                    w[1].0,
                    60,
                );
                best = best.min((c.point(t) - p).length());
            }
        }
        best
    }

    /// The point of the exact section curve through `from` (on its face)
    /// nearest to the horizontal position `q`: steps along the contour
    /// tangent, each followed by Newton's method back onto the plane.
    pub fn nearest_on_section(&self, from: &SectionPoint, q: DVec2) -> SectionPoint {
        let s = &self.model.faces[from.face].surface;
        let h = from.xyz.z;
        let (mut u, mut v) = (from.uv.x, from.uv.y);
        let mut p = from.xyz;
        for _ in 0..NEWTON_ITERATIONS {
            let d = s.derivs1(u, v);
            let n = d.su.cross(d.sv);
            let Some(t) = DVec2::new(-n.y, n.x).try_normalize() else {
                break;
            };
            let step = (q - p.truncate()).dot(t);
            let (du, dv) = d.tangent_to_param(t.extend(0.0));
            let Some((nu, nv, np)) = self.onto_plane(s, h, u + step * du, v + step * dv) else {
                break;
            };
            let moved = (np - p).length();
            (u, v, p) = (nu, nv, np);
            if moved <= CONVERGED_STEP * (1.0 + p.length()) {
                break;
            }
        }
        SectionPoint {
            xyz: DVec3::new(p.x, p.y, h),
            face: from.face,
            uv: DVec2::new(u, v),
            junction: false,
            alt: None,
        }
    }

    /// True when a section point lies on the edge of its face: on a
    /// trimming curve of a trimmed face, on the domain boundary otherwise.
    fn on_face_edge(&self, p: &SectionPoint) -> bool {
        let g = &self.grids[p.face];
        if g.trimmed {
            return self.boundary_distance(p.face, p.xyz, self.on_boundary) <= self.on_boundary;
        }
        let [(u0, u1), (v0, v1)] = self.model.faces[p.face].surface.domain();
        let (eu, ev) = (SAME_POINT * (u1 - u0), SAME_POINT * (v1 - v0));
        (p.uv.x - u0).abs() <= eu
            || (u1 - p.uv.x).abs() <= eu
            || (p.uv.y - v0).abs() <= ev
            || (v1 - p.uv.y).abs() <= ev
    }

    /// The loop with points spaced along it: `count` per loop evenly by
    /// length, or one every `spacing` mm, each moved onto the exact section
    /// curve; junctions (where faces meet, so every crease) are kept.
    pub fn resample_loop(
        &self,
        l: &SectionLoop,
        count: Option<usize>,
        spacing: Option<f64>,
    ) -> SectionLoop {
        let n = l.points.len();
        let mut cum = Vec::with_capacity(n + 1);
        cum.push(0.0);
        for k in 0..n {
            cum.push(cum[k] + (l.points[(k + 1) % n].xyz - l.points[k].xyz).length());
        }
        let total = cum[n];
        let step = match (count, spacing) {
            (Some(c), _) if c > 0 => total / c as f64,
            (_, Some(s)) if s > 0.0 && s.is_finite() => s,
            _ => return l.clone(),
        };
        let mut points = Vec::new();
        let mut k = 0;
        let mut target = 0.0;
        while target < total - SAME_POINT * (1.0 + total) {
            // Keep the junctions passed on the way.
            while cum[k + 1] <= target {
                k += 1;
                if l.points[k % n].junction {
                    points.push(l.points[k % n]);
                }
            }
            let (a, b) = (l.points[k], l.points[(k + 1) % n]);
            let f = (target - cum[k]) / (cum[k + 1] - cum[k]).max(f64::MIN_POSITIVE);
            let q = a.xyz.truncate().lerp(b.xyz.truncate(), f);
            let p = if f <= SAME_POINT {
                a
            } else {
                let from = if a.junction {
                    SectionPoint {
                        face: b.face,
                        uv: b.uv,
                        ..a
                    }
                } else {
                    a
                };
                self.nearest_on_section(&from, q)
            };
            if points.last().is_none_or(|x: &SectionPoint| {
                (x.xyz - p.xyz).length() > SAME_POINT * (1.0 + total)
            }) {
                points.push(p);
            }
            target += step;
        }
        for j in (k + 1)..n {
            if l.points[j].junction {
                points.push(l.points[j]);
            }
        }
        SectionLoop {
            points,
            outer: l.outer,
            length: l.length,
            area: l.area,
        }
    }

    /// The exact section at height `h`.
    pub fn section(&self, h: f64) -> Section {
        self.section_with(h, true)
    }

    /// The section at height `h`; with `refine` false, only the exact
    /// crossings of the sampling grid are kept (no chord refinement): the
    /// points are exact, the chords are not within the chord tolerance.
    pub fn section_with(&self, h: f64, refine: bool) -> Section {
        // The lowest height of the part is taken from above.
        let h_eff = if (h - self.z_range.0).abs() <= self.z_eps {
            h + 2.0 * self.z_eps
        } else {
            h
        };
        let first = self.section_at(h, h_eff, refine);
        if first.open_ends.is_empty() {
            return first;
        }
        // A plane through an edge or a seam of the model can leave pieces
        // that do not close: look a hair below, then above (the result is
        // reported at h; the shift is far below the model's resolution).
        let step = PERTURB_STEPS * self.z_eps;
        for dz in [-step, step, -10.0 * step, 10.0 * step] {
            let s = self.section_at(h, h_eff + dz, refine);
            if s.open_ends.is_empty() && !s.loops.is_empty() {
                return s;
            }
        }
        first
    }

    /// The section traced at `h_eff`, reported at height `h`.
    fn section_at(&self, h: f64, h_eff: f64, refine: bool) -> Section {
        let mut pieces = Vec::new();
        for fi in 0..self.grids.len() {
            let g = &self.grids[fi];
            if g.range.1 < h_eff - self.z_eps || g.range.0 > h_eff + self.z_eps {
                continue;
            }
            self.face_chains(fi, h_eff, &mut pieces);
        }
        for piece in &mut pieces {
            for p in piece.iter_mut() {
                p.xyz.z = h;
            }
        }
        let (closed, open, joins) = chain_pieces(pieces, self.options.join_tolerance);
        let resolution = self.model.info.resolution_mm;
        let wide_joins: Vec<OpenEnd> = joins
            .into_iter()
            .filter(|j| j.gap > resolution && j.gap > SAME_POINT * (1.0 + j.at.length()))
            .map(|mut j| {
                j.at.z = h;
                j
            })
            .collect();
        let mut loops: Vec<SectionLoop> = closed
            .into_iter()
            .filter_map(|pts| self.finish_loop(pts, h_eff, refine))
            .collect();
        for l in &mut loops {
            for p in &mut l.points {
                p.xyz.z = h;
            }
        }
        dedupe_loops(&mut loops, self.options.join_tolerance);
        classify(&mut loops);
        // An open piece lying on a closed loop repeats it (an unsewn model
        // or a face padded past its edge): not an open end.
        let tol = self.options.join_tolerance;
        let on_loops = |p: &SectionPoint| {
            loops.iter().any(|l| {
                let n = l.points.len();
                (0..n).any(|k| {
                    dist_point_segment(p.xyz, l.points[k].xyz, l.points[(k + 1) % n].xyz) <= tol
                })
            })
        };
        let mut open_ends = Vec::new();
        let mut open_pieces = Vec::new();
        // A piece running only along its face's edge, that closes into no
        // loop, is where the plane touches the part along that edge (a
        // tangential contact), not a gap.
        let on_edge = |p: &SectionPoint| self.on_face_edge(p);
        for (piece, gap) in open {
            if piece.iter().all(on_loops) || piece.iter().all(on_edge) {
                continue;
            }
            open_ends.push(OpenEnd {
                at: piece[piece.len() - 1].xyz,
                gap,
            });
            open_ends.push(OpenEnd {
                at: piece[0].xyz,
                gap,
            });
            let mut points = self.refined(piece, h_eff, refine, false);
            for p in &mut points {
                p.xyz.z = h;
            }
            let (length, _) = self.measure(&points, false);
            open_pieces.push(OpenPiece {
                points,
                length,
                gap,
            });
        }
        Section {
            z: h,
            loops,
            open_ends,
            open_pieces,
            wide_joins,
        }
    }

    /// Refines a closed point list by chord tolerance and measures it.
    fn finish_loop(&self, pts: Vec<SectionPoint>, h: f64, refine: bool) -> Option<SectionLoop> {
        let merged = self.refined(pts, h, refine, true);
        if merged.len() < 3 {
            return None;
        }
        let (length, area) = self.measure(&merged, true);
        if !(length > 0.0) {
            return None;
        }
        Some(SectionLoop {
            points: merged,
            outer: true,
            length,
            area,
        })
    }

    /// Merges coincident neighbours of a point list (closed: the last
    /// point joins the first) and, with `refine`, inserts points until
    /// every chord is within the chord tolerance of the curve.
    fn refined(
        &self,
        pts: Vec<SectionPoint>,
        h: f64,
        refine: bool,
        closed: bool,
    ) -> Vec<SectionPoint> {
        // Merge coincident neighbours (junctions of two faces, seams),
        // keeping the other side's parameters.
        // Only the ends that chaining joined (flagged as junctions) are
        // merged across the join tolerance; other points only when they
        // coincide, so a loop smaller than the tolerance survives.
        let same = |a: &SectionPoint, b: &SectionPoint| {
            let d = (a.xyz - b.xyz).length();
            d <= SAME_POINT * (1.0 + a.xyz.length())
                || (a.junction && b.junction && d <= self.options.join_tolerance)
        };
        let mut merged: Vec<SectionPoint> = Vec::with_capacity(pts.len());
        for p in pts {
            if let Some(last) = merged.last_mut() {
                if same(last, &p) {
                    if last.face != p.face || (last.uv - p.uv).length() > 0.0 {
                        last.alt = Some((p.face, p.uv));
                    }
                    last.junction = last.face != p.face;
                    continue;
                }
            }
            merged.push(p);
        }
        if closed && merged.len() > 1 && same(&merged[0], &merged[merged.len() - 1]) {
            let last = merged.pop().unwrap_or(merged[0]);
            if last.face != merged[0].face || (last.uv - merged[0].uv).length() > 0.0 {
                merged[0].alt = Some((last.face, last.uv));
            }
            merged[0].junction = last.face != merged[0].face;
        }
        let n = merged.len();
        let segments = if closed { n } else { n.saturating_sub(1) };
        let mut refined = Vec::with_capacity(n * 2);
        for k in 0..n {
            let a = merged[k];
            refined.push(a);
            if k >= segments {
                continue;
            }
            let b = merged[(k + 1) % n];
            if let Some(f) = segment_face(&a, &b).filter(|_| refine) {
                let ua = a.uv_on(f, b.uv_on(f, a.uv).unwrap_or(a.uv)).unwrap_or(a.uv);
                let ub = b.uv_on(f, ua).unwrap_or(b.uv);
                let a2 = SectionPoint {
                    face: f,
                    uv: ua,
                    ..a
                };
                let b2 = SectionPoint {
                    face: f,
                    uv: ub,
                    ..b
                };
                self.refine_chord(&a2, &b2, h, 0, &mut refined);
            }
        }
        refined
    }

    /// Newton's method from `(u, v)` onto `z = h` along the height gradient.
    fn onto_plane(
        &self,
        s: &NurbsSurface,
        h: f64,
        mut u: f64,
        mut v: f64,
    ) -> Option<(f64, f64, DVec3)> {
        let [(u0, u1), (v0, v1)] = s.domain();
        for _ in 0..NEWTON_ITERATIONS {
            let d = s.derivs1(u, v);
            let f = d.point.z - h;
            if f.abs() <= self.z_eps * 1e-3 {
                return Some((u, v, d.point));
            }
            let (gu, gv) = (d.su.z, d.sv.z);
            let g2 = gu * gu + gv * gv;
            if g2 <= 0.0 {
                return None;
            }
            u = (u - f * gu / g2).clamp(u0, u1);
            v = (v - f * gv / g2).clamp(v0, v1);
        }
        let p = s.point(u, v);
        ((p.z - h).abs() <= self.z_eps).then_some((u, v, p))
    }

    /// Inserts points between `a` and `b` (same face) until every chord is
    /// within the chord tolerance of the curve.
    fn refine_chord(
        &self,
        a: &SectionPoint,
        b: &SectionPoint,
        h: f64,
        depth: usize,
        out: &mut Vec<SectionPoint>,
    ) {
        if depth >= MAX_CHORD_DEPTH {
            return;
        }
        let s = &self.model.faces[a.face].surface;
        let m = 0.5 * (a.uv + b.uv);
        let Some((u, v, p)) = self.onto_plane(s, h, m.x, m.y) else {
            return;
        };
        let q = DVec3::new(p.x, p.y, a.xyz.z);
        let dev = dist_point_segment(q, a.xyz, b.xyz);
        // A midpoint that Newton's method carried away from the two ends in
        // parameter space (onto another branch) is not used. The test is in
        // parameter space: in model space the true midpoint of a hairpin
        // (a fin of the surface folding back) is far from its chord.
        // A chord across the seam of a closed surface has no meaningful
        // midpoint in parameter space: there the model-space test decides.
        let d = b.uv - a.uv;
        let half = self.grids[a.face].half_period;
        let across_seam = d.x.abs() > half[0] || d.y.abs() > half[1];
        let slid = if across_seam {
            (q - 0.5 * (a.xyz + b.xyz)).length() >= (b.xyz - a.xyz).length()
        } else {
            (DVec2::new(u, v) - m).length() > MIDPOINT_SLIDE * d.length()
        };
        if dev <= self.options.chord_tolerance || slid {
            return;
        }
        let mid = SectionPoint {
            xyz: q,
            face: a.face,
            uv: DVec2::new(u, v),
            junction: false,
            alt: None,
        };
        self.refine_chord(a, &mid, h, depth + 1, out);
        out.push(mid);
        self.refine_chord(&mid, b, h, depth + 1, out);
    }

    /// Horizontal unit tangent of the section at a point, along `dir`.
    fn tangent(&self, p: &SectionPoint, dir: DVec2) -> Option<DVec2> {
        let d = self.model.faces[p.face].surface.derivs1(p.uv.x, p.uv.y);
        let n = d.su.cross(d.sv);
        let t = DVec2::new(-n.y, n.x).try_normalize()?;
        Some(if t.dot(dir) < 0.0 { -t } else { t })
    }

    /// Arc-corrected length and signed area (positive counter-clockwise) of
    /// a closed point list, or the length of an open one.
    fn measure(&self, pts: &[SectionPoint], closed: bool) -> (f64, f64) {
        let n = pts.len();
        let segments = if closed { n } else { n.saturating_sub(1) };
        let (mut length, mut area) = (0.0, 0.0);
        // Each point's tangent on its own face, evaluated once (its sign is
        // fixed per segment below).
        let own: Vec<Option<DVec2>> = pts.iter().map(|p| self.tangent(p, DVec2::X)).collect();
        let along = |t: Option<DVec2>, dir: DVec2| t.map(|t| if t.dot(dir) < 0.0 { -t } else { t });
        for k in 0..segments {
            let (a, b) = (&pts[k], &pts[(k + 1) % n]);
            let (pa, pb) = (a.xyz.truncate(), b.xyz.truncate());
            let c = pb - pa;
            let chord = c.length();
            area += 0.5 * pa.perp_dot(pb);
            if chord == 0.0 {
                continue;
            }
            // The face the segment runs on, and both ends' tangents there.
            let on = |p: &SectionPoint, own: Option<DVec2>, f: usize, near: DVec2| {
                if p.face == f && p.alt.is_none_or(|x| x.0 != f) {
                    along(own, c)
                } else {
                    let uv = p.uv_on(f, near).unwrap_or(p.uv);
                    self.tangent(&SectionPoint { face: f, uv, ..*p }, c)
                }
            };
            let Some(f) = segment_face(a, b) else {
                length += chord;
                continue;
            };
            let ua = a.uv_on(f, b.uv).unwrap_or(a.uv);
            let ub = b.uv_on(f, ua).unwrap_or(b.uv);
            let end_a = (pa, ua, on(a, own[k], f, b.uv));
            let end_b = (pb, ub, on(b, own[(k + 1) % n], f, a.uv));
            let (l, extra) = self.curve_piece(f, a.xyz.z, end_a, end_b, 0);
            length += l;
            area += extra;
        }
        (length, area)
    }

    /// Length of the section curve between two of its points on face `f`
    /// (position, parameters, tangent), and the signed area between the
    /// curve and their chord: the arc through the end tangents where they
    /// turn gently, else the curve split at its exact midpoint (Newton onto
    /// the plane from the parameter midpoint) and measured piece by piece.
    #[allow(clippy::type_complexity)]
    fn curve_piece(
        &self,
        f: usize,
        h: f64,
        a: (DVec2, DVec2, Option<DVec2>),
        b: (DVec2, DVec2, Option<DVec2>),
        depth: usize,
    ) -> (f64, f64) {
        let c = b.0 - a.0;
        let chord = c.length();
        if chord == 0.0 {
            return (0.0, 0.0);
        }
        let along = |t: Option<DVec2>| t.map(|t| if t.dot(c) < 0.0 { -t } else { t });
        let phi = match (along(a.2), along(b.2)) {
            (Some(ta), Some(tb)) => {
                let cu = c / chord;
                let th0 = cu.perp_dot(ta).atan2(cu.dot(ta));
                let th1 = cu.perp_dot(tb).atan2(cu.dot(tb));
                // Turning angle, left positive (a circular arc has
                // th0 = -th1).
                th1 - th0
            }
            _ => 0.0,
        };
        if phi.abs() < SAME_POINT {
            return (chord, 0.0);
        }
        if phi.abs() <= ARC_TRUST_ANGLE {
            let half = 0.5 * phi;
            let r = chord / (2.0 * half.sin());
            return (chord * half / half.sin(), 0.5 * r * r * (phi - phi.sin()));
        }
        // A sharp turn within one chord (a hairpin's tip, tighter than the
        // chord tolerance): split it on the exact curve.
        let s = &self.model.faces[f].surface;
        let m = 0.5 * (a.1 + b.1);
        let split = (depth < MAX_CHORD_DEPTH)
            .then(|| self.onto_plane(s, h, m.x, m.y))
            .flatten()
            .filter(|&(u, v, _)| {
                (DVec2::new(u, v) - m).length() <= MIDPOINT_SLIDE * (b.1 - a.1).length()
            });
        let Some((u, v, p)) = split else {
            return (chord, 0.0);
        };
        let q = p.truncate();
        let uv = DVec2::new(u, v);
        let mid = SectionPoint {
            xyz: p,
            face: f,
            uv,
            junction: false,
            alt: None,
        };
        let tm = self.tangent(&mid, c);
        let (l0, a0) = self.curve_piece(f, h, a, (q, uv, tm), depth + 1);
        let (l1, a1) = self.curve_piece(f, h, (q, uv, tm), b, depth + 1);
        // The two halves' areas against their own chords, plus the triangle
        // between the halves' chords and the whole chord.
        (
            l0 + l1,
            a0 + a1 + 0.5 * (a.0.perp_dot(q) + q.perp_dot(b.0) - a.0.perp_dot(b.0)),
        )
    }
}

/// The face a segment between two section points runs on, when both ends
/// are known on one face.
fn segment_face(a: &SectionPoint, b: &SectionPoint) -> Option<usize> {
    let faces_a = [Some(a.face), a.alt.map(|x| x.0)];
    let faces_b = [Some(b.face), b.alt.map(|x| x.0)];
    // Prefer the face of the non-junction end.
    let order = if a.junction && !b.junction {
        [faces_b, faces_a]
    } else {
        [faces_a, faces_b]
    };
    for f in order[0].iter().flatten() {
        if order[1].iter().flatten().any(|g| g == f) {
            return Some(*f);
        }
    }
    None
}

/// Root of `z(t) - h` on an iso-parameter segment `[a, b]` whose end
/// heights straddle `h` (regula falsi safeguarded Newton).
#[allow(clippy::too_many_arguments)]
fn root_on_iso(
    s: &NurbsSurface,
    h: f64,
    a: f64,
    b: f64,
    za: f64,
    zb: f64,
    is_v: bool,
    at: impl Fn(f64) -> (f64, f64),
    z_eps: f64,
) -> f64 {
    let (fa, fb) = (za - h, zb - h);
    if fa.abs() <= z_eps && (fa >= -z_eps) {
        return a;
    }
    if fb.abs() <= z_eps && (fb >= -z_eps) {
        return b;
    }
    let (mut lo, mut hi, mut flo) = (a, b, fa);
    let mut t = a + (b - a) * fa / (fa - fb);
    for _ in 0..NEWTON_ITERATIONS {
        let (u, v) = at(t);
        let d = s.derivs1(u, v);
        let f = d.point.z - h;
        if f.abs() <= z_eps * 1e-3 {
            return t;
        }
        if (f < 0.0) == (flo < 0.0) {
            lo = t;
            flo = f;
        } else {
            hi = t;
        }
        let df = if is_v { d.sv.z } else { d.su.z };
        let newton = t - f / df;
        let (l, r) = if lo < hi { (lo, hi) } else { (hi, lo) };
        t = if df != 0.0 && newton > l && newton < r {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (hi - lo).abs() <= f64::EPSILON * (1.0 + a.abs().max(b.abs())) {
            return t;
        }
    }
    t
}

/// Exact points where the face's boundary curves cross `z = h`.
fn boundary_crossings(face: &Face, h: f64, z_eps: f64) -> Vec<DVec3> {
    let mut out = Vec::new();
    for c in face.boundary() {
        let samples = c.sample(BOUNDARY_SAMPLES_PER_SPAN);
        for w in samples.windows(2) {
            let ((ta, pa), (tb, pb)) = (w[0], w[1]);
            let (fa, fb) = (pa.z - h, pb.z - h);
            if (fa >= -z_eps) == (fb >= -z_eps) {
                continue;
            }
            // An end on the plane (within the height tolerance) is the
            // crossing; otherwise bisect with the same above/below rule.
            if fa.abs() <= z_eps {
                out.push(pa);
                continue;
            }
            if fb.abs() <= z_eps {
                out.push(pb);
                continue;
            }
            let (mut lo, mut hi, mut flo) = (ta, tb, fa);
            let mut p = pa;
            for _ in 0..100 {
                let t = 0.5 * (lo + hi);
                p = c.point(t);
                let f = p.z - h;
                if f.abs() <= z_eps * 1e-3 || (hi - lo).abs() < f64::EPSILON * (1.0 + ta.abs()) {
                    break;
                }
                if (f < 0.0) == (flo < 0.0) {
                    lo = t;
                    flo = f;
                } else {
                    hi = t;
                }
            }
            out.push(p);
        }
    }
    out
}

/// Samples per polynomial piece of a boundary curve.
const BOUNDARY_SAMPLES_PER_SPAN: usize = 16;

fn dist_point_segment(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + t * ab - p).length()
}

/// Joins open pieces end to end (nearest free ends first) into closed
/// loops; returns the loops (first point repeated at the end) and the ends
/// that stayed open.
#[allow(clippy::type_complexity)]
fn chain_pieces(
    pieces: Vec<Vec<SectionPoint>>,
    tol: f64,
) -> (
    Vec<Vec<SectionPoint>>,
    Vec<(Vec<SectionPoint>, f64)>,
    Vec<OpenEnd>,
) {
    let mut joins = Vec::new();
    let mut closed = Vec::new();
    let mut open: Vec<Vec<SectionPoint>> = Vec::new();
    for p in pieces {
        if p.len() < 2 {
            continue;
        }
        let (a, b) = (p[0].xyz, p[p.len() - 1].xyz);
        if p.len() > 3 && (a - b).length() <= tol.min(SAME_PARAMETER * (1.0 + a.length())) {
            closed.push(p);
        } else {
            open.push(p);
        }
    }
    // Greedy: repeatedly take a piece and extend it at its end with the
    // piece whose start or end is nearest, until it closes.
    let mut open_ends = Vec::new();
    while let Some(mut cur) = open.pop() {
        // An open chain is extended at its end, then (turned round) at its
        // start, before it is left open.
        let mut turned = false;
        loop {
            let end = cur[cur.len() - 1].xyz;
            let start = cur[0].xyz;
            let close_gap = (end - start).length();
            let mut best: Option<(f64, usize, bool)> = None;
            for (k, q) in open.iter().enumerate() {
                let d0 = (q[0].xyz - end).length();
                let d1 = (q[q.len() - 1].xyz - end).length();
                if best.is_none_or(|b| d0 < b.0) {
                    best = Some((d0, k, false));
                }
                if best.is_none_or(|b| d1 < b.0) {
                    best = Some((d1, k, true));
                }
            }
            let next = best.filter(|b| b.0 <= tol && b.0 < close_gap.max(0.0) + tol);
            if close_gap <= tol && next.is_none_or(|b| close_gap <= b.0) {
                joins.push(OpenEnd {
                    at: end,
                    gap: close_gap,
                });
                let first = cur[0];
                if let Some(last) = cur.last_mut() {
                    last.junction |= first.face != last.face;
                }
                cur.push(first);
                closed.push(cur);
                break;
            }
            match next {
                Some((d, k, reversed)) => {
                    joins.push(OpenEnd { at: end, gap: d });
                    let mut q = open.swap_remove(k);
                    if reversed {
                        q.reverse();
                    }
                    if let Some(last) = cur.last_mut() {
                        last.junction = true;
                    }
                    q[0].junction = true;
                    cur.extend(q);
                }
                None if !turned => {
                    turned = true;
                    cur.reverse();
                }
                None => {
                    open_ends.push((cur, f64::INFINITY));
                    break;
                }
            }
        }
    }
    // Each open piece's gap: from either of its ends to the nearest other
    // free end (its own other end included).
    let ends: Vec<(usize, DVec3)> = open_ends
        .iter()
        .enumerate()
        .flat_map(|(k, (p, _))| [(k, p[0].xyz), (k, p[p.len() - 1].xyz)])
        .collect();
    for (k, (p, gap)) in open_ends.iter_mut().enumerate() {
        let (a, b) = (p[0].xyz, p[p.len() - 1].xyz);
        let mut g = (a - b).length();
        for &(j, q) in &ends {
            if j != k {
                g = g.min((q - a).length()).min((q - b).length());
            }
        }
        *gap = if g > 0.0 { g } else { f64::MIN_POSITIVE };
    }
    (closed, open_ends, joins)
}

/// Drops loops that repeat another (an unsewn model can give a loop at a
/// join twice).
fn dedupe_loops(loops: &mut Vec<SectionLoop>, tol: f64) {
    let mut keep = vec![true; loops.len()];
    for i in 0..loops.len() {
        for j in 0..i {
            if !keep[j] || !keep[i] {
                continue;
            }
            let (a, b) = (&loops[i], &loops[j]);
            let rel = (a.length - b.length).abs() / a.length.max(b.length);
            let ra =
                (a.area.abs() - b.area.abs()).abs() / a.area.abs().max(b.area.abs()).max(1e-300);
            if rel < DUPLICATE_LOOP && ra < DUPLICATE_LOOP {
                let p = a.points[0].xyz;
                let near = b
                    .points
                    .iter()
                    .zip(b.points.iter().cycle().skip(1))
                    .any(|(x, y)| dist_point_segment(p, x.xyz, y.xyz) <= tol);
                if near {
                    keep[i] = false;
                }
            }
        }
    }
    let mut k = 0;
    loops.retain(|_| {
        k += 1;
        keep[k - 1]
    });
}

/// Point-in-polygon (even-odd) for a loop's xy polygon.
pub fn loop_contains(l: &SectionLoop, q: DVec2) -> bool {
    let n = l.points.len();
    let mut inside = false;
    for i in 0..n {
        let a = l.points[i].xyz.truncate();
        let b = l.points[(i + 1) % n].xyz.truncate();
        if (a.y > q.y) != (b.y > q.y) {
            let x = a.x + (q.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if x > q.x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Nesting depth decides outer loops and holes; outer loops are made
/// counter-clockwise and holes clockwise (area sign follows).
fn classify(loops: &mut [SectionLoop]) {
    let depth: Vec<usize> = (0..loops.len())
        .map(|i| {
            let q = loops[i].points[0].xyz.truncate();
            (0..loops.len())
                .filter(|&j| j != i && loop_contains(&loops[j], q))
                .count()
        })
        .collect();
    for (l, d) in loops.iter_mut().zip(depth) {
        l.outer = d % 2 == 0;
        let ccw = l.area > 0.0;
        if ccw != l.outer {
            l.points.reverse();
            l.area = -l.area;
        }
    }
}
