//! Faces: a surface and the part of it that is real (IGES 144 / 143 / 510
//! trimming loops). A loop keeps its exact curves, in parameter space, in
//! model space or both, and a parameter-space polygon for inside tests.

use glam::{DVec2, DVec3};

use crate::project::{closest_point_with, refine, ProjectOptions, SeedGrid};
use crate::trim_check::{check_trim_loop, TrimCheck, TrimPreference, TrimSource};
use crate::{NurbsCurve, NurbsSurface};

/// A closed trimming loop: its curves in the surface's `(u, v)` space
/// (`z` = 0) and/or in model space, as the file gave them.
#[derive(Clone, Debug)]
pub struct TrimLoop {
    /// Curves in parameter space (may be empty).
    pub uv: Vec<NurbsCurve>,
    /// Curves in model space (may be empty).
    pub model: Vec<NurbsCurve>,
    polygon: Vec<DVec2>,
    /// The polygon's edges by horizontal slab of the parameter plane, so an
    /// inside test looks only at the edges that span its `v`. A step into a
    /// vertex where a new curve starts (and the closing step) is not an
    /// edge when the loop has several curves: a file's curves need not run
    /// head to tail.
    slabs: EdgeSlabs,
    /// For each closed direction of the surface, the polygon's range in it
    /// and the period: a query outside the range is tested a period round
    /// (a loop across the seam, or once round the surface).
    windows: [Option<(f64, f64, f64)>; 2],
    /// How the file's two forms of the loop compared, when checked.
    pub check: Option<TrimCheck>,
}

/// Edges of a polygon bucketed by `v` (see [`TrimLoop`]).
#[derive(Clone, Debug, Default)]
struct EdgeSlabs {
    v0: f64,
    height: f64,
    /// Indices `i` of the edges `polygon[i] -> polygon[i + 1]` (wrapping)
    /// meeting each slab.
    slabs: Vec<Vec<u32>>,
    /// The lowest slab each edge meets, by its index `i` (so a band's
    /// query takes an edge once, in the first of its slabs, without
    /// looking at its ends again).
    lowest: Vec<u32>,
}

/// Edges per slab aimed at when a polygon is bucketed.
const EDGES_PER_SLAB: usize = 8;
/// Most slabs of one polygon.
const MAX_SLABS: usize = 1024;

impl EdgeSlabs {
    fn new(polygon: &[DVec2], breaks: &[usize]) -> Self {
        let n = polygon.len();
        let edges: Vec<usize> = (0..n)
            .filter(|&i| {
                let j = (i + 1) % n;
                breaks.is_empty() || !(j == 0 || breaks.binary_search(&j).is_ok())
            })
            .collect();
        let (lo, hi) = polygon
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
                (a.min(q.y), b.max(q.y))
            });
        let count = (edges.len() / EDGES_PER_SLAB).clamp(1, MAX_SLABS);
        if !(hi > lo) {
            return Self {
                v0: lo,
                height: 1.0,
                slabs: vec![edges.iter().map(|&i| i as u32).collect()],
                lowest: vec![0; n],
            };
        }
        let height = (hi - lo) / count as f64;
        let mut slabs = vec![Vec::new(); count];
        let mut lowest = vec![0; n];
        for &i in &edges {
            let (a, b) = (polygon[i].y, polygon[(i + 1) % n].y);
            let k0 = (((a.min(b) - lo) / height).max(0.0) as usize).min(count - 1);
            let k1 = (((a.max(b) - lo) / height).max(0.0) as usize).min(count - 1);
            for slab in &mut slabs[k0..=k1] {
                slab.push(i as u32);
            }
            lowest[i] = k0 as u32;
        }
        Self {
            v0: lo,
            height,
            slabs,
            lowest,
        }
    }

    /// The edges that may span `v` (none outside the polygon's range).
    fn at(&self, v: f64) -> &[u32] {
        // (A conversion truncates, so of a value not below 0 it is the
        // floor, inline: `floor` itself is a call to the C library on a
        // processor without SSE4.1, a few percent of the hammer's plan.)
        let k = (v - self.v0) / self.height;
        if !(k >= 0.0) || k as usize >= self.slabs.len() {
            return &[];
        }
        &self.slabs[k as usize]
    }

    /// The slab holding `v`, clamped to the slabs there are.
    fn slab_of(&self, v: f64) -> usize {
        let k = (v - self.v0) / self.height;
        if k >= 0.0 {
            (k as usize).min(self.slabs.len() - 1)
        } else {
            0
        }
    }

    /// Each edge that may meet the band `lo <= v <= hi`, once: an edge is
    /// taken in the first slab of the band that it meets.
    fn in_band(&self, lo: f64, hi: f64) -> impl Iterator<Item = usize> + '_ {
        let (k0, k1) = (self.slab_of(lo), self.slab_of(hi));
        // (Slab indices fit: there are at most MAX_SLABS.)
        (k0..=k1).flat_map(move |k| {
            self.slabs[k]
                .iter()
                .map(|&i| i as usize)
                .filter(move |&i| self.lowest[i].max(k0 as u32) == k as u32)
        })
    }
}

/// True when the segments `a-b` and `c-d` cross: strictly on either side
/// of `a-b`, counting an end of `c-d` on the line of `a-b` as above it
/// (so a crossing through a polygon vertex counts once).
fn segments_cross(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let side = |p: DVec2| (b - a).perp_dot(p - a) >= 0.0;
    let side2 = |p: DVec2| (d - c).perp_dot(p - c) >= 0.0;
    side(c) != side(d) && side2(a) != side2(b)
}

/// Where a face came from in its file.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FaceOrigin {
    /// Entity type of the face (144, 143, 510, or the surface's own type
    /// for an untrimmed surface).
    pub entity_type: u32,
    /// Directory-entry number of the face entity (0 for built-in models).
    pub de: usize,
    /// Entity type of the underlying surface (128, 120, 108, ...).
    pub surface_type: u32,
    /// Directory-entry number of the surface.
    pub surface_de: usize,
}

/// A (possibly trimmed) face.
#[derive(Clone, Debug)]
pub struct Face {
    /// The underlying surface, as exact NURBS.
    pub surface: NurbsSurface,
    /// The outer trimming loop; `None` means the whole parameter domain.
    pub outer: Option<TrimLoop>,
    /// Inner loops (holes).
    pub holes: Vec<TrimLoop>,
    /// True when the file says the face's side is opposite the natural
    /// normal `s_u x s_v` (a shell's face orientation flag). Outward
    /// normals are decided from the contours later; this is the file's word.
    pub reversed: bool,
    /// Provenance.
    pub origin: FaceOrigin,
}

/// Samples per polynomial piece when a trimming curve is turned into the
/// inside-test polygon.
pub const TRIM_POLYGON_SAMPLES_PER_SPAN: usize = 24;

/// Largest distance (mm) at which a projected trimming point continued from
/// its neighbour is accepted before a fresh global projection is made.
pub const TRIM_PROJECTION_CONTINUITY: f64 = 1e-6;

/// Largest distance, relative to the surface's size, between the image on
/// the surface of a projected trimming polygon's edge and the projected
/// curve (checked at the edge's middle, edges halved until it holds).
pub const TRIM_POLYGON_RELATIVE: f64 = 1e-6;

/// How far (a share of the edge's parameter box, each way) the projected
/// middle of a trimming polygon's edge may lie outside that box and still
/// be followed as a bend of the projection.
pub const TRIM_POLYGON_BEND_BOX: f64 = 0.5;

/// Share of a closed direction's period, at each end of its range, within
/// which a projected trimming polygon's two ends must lie for the step
/// between them to be a crossing of the seam.
pub const SEAM_STEP_SHARE: f64 = 0.25;

/// Deepest halving of one edge of a projected trimming polygon.
pub const TRIM_POLYGON_MAX_DEPTH: usize = 12;

/// A trimming curve's inside-test polygon, one edge at a time: an edge is
/// halved until its middle, mapped onto the surface, lies within `tol` of
/// the curve's point there. For a model-space curve projected onto its
/// surface, that point is the projection of the curve's (`projected`),
/// and where the projection bends (a curve running into a tiny apex
/// circle, whose parameter swings round it) the edge is halved too; for a
/// parameter-space curve it is the curve's own point.
struct PolygonChord<'a> {
    surface: &'a NurbsSurface,
    curve: &'a NurbsCurve,
    /// The projection's options, for a model-space curve; `None` for a
    /// parameter-space one.
    projected: Option<&'a ProjectOptions>,
    tol: f64,
}

impl PolygonChord<'_> {
    /// The curve's parameters at `t`, from the edge's middle `mid`.
    fn uv_at(&self, t: f64, mid: DVec2) -> DVec2 {
        match self.projected {
            Some(opts) => {
                let pr = refine(self.surface, self.curve.point(t), mid.x, mid.y, opts);
                DVec2::new(pr.u, pr.v)
            }
            None => self.curve.point(t).truncate(),
        }
    }

    /// The surface's point at parameters `uv` (a parameter-space curve's
    /// may lie a period round a closed direction).
    fn surface_point(&self, uv: DVec2) -> DVec3 {
        let (u, v) = self.surface.wrap_uv(uv.x, uv.y);
        self.surface.point(u, v)
    }

    /// Pushes the parameters strictly between `(t0, uv0)` and `(t1, uv1)`
    /// that keep the polygon within the tolerance of the curve.
    fn fill(&self, t0: f64, uv0: DVec2, t1: f64, uv1: DVec2, depth: usize, out: &mut Vec<DVec2>) {
        if depth >= TRIM_POLYGON_MAX_DEPTH {
            return;
        }
        // A step across a seam of a closed surface (from near one end of
        // the range to near the other) is the unwrapping's to judge, not a
        // bend; a long step that only looks like one (a curve into a tiny
        // apex circle, where the projection swings round) is followed.
        let closed = self.surface.closed_directions();
        let dom = self.surface.domain();
        for k in 0..2 {
            let (a, b) = dom[k];
            let near = SEAM_STEP_SHARE * (b - a);
            let (lo, hi) = (uv0[k].min(uv1[k]), uv0[k].max(uv1[k]));
            if self.projected.is_some()
                && closed[k]
                && lo - a <= near
                && b - hi <= near
                && hi - lo > 0.5 * (b - a)
            {
                return;
            }
        }
        let tm = 0.5 * (t0 + t1);
        let mid = 0.5 * (uv0 + uv1);
        let uvm = self.uv_at(tm, mid);
        if (self.surface_point(mid) - self.surface_point(uvm)).length() <= self.tol {
            return;
        }
        // A projection that jumps out of the edge's own parameter box (a
        // curve off its surface, whose nearest points hop about) is no
        // bend to follow.
        let (lo, hi) = (uv0.min(uv1), uv0.max(uv1));
        let slack = TRIM_POLYGON_BEND_BOX * (hi - lo);
        if self.projected.is_some() && (uvm.cmplt(lo - slack).any() || uvm.cmpgt(hi + slack).any())
        {
            return;
        }
        self.fill(t0, uv0, tm, uvm, depth + 1, out);
        out.push(uvm);
        self.fill(tm, uvm, t1, uv1, depth + 1, out);
    }
}

impl TrimLoop {
    /// Builds a loop on `surface`. The inside-test polygon comes from the
    /// parameter-space curves, or, when there are none, from the
    /// model-space curves projected onto the surface.
    pub fn new(surface: &NurbsSurface, uv: Vec<NurbsCurve>, model: Vec<NurbsCurve>) -> Self {
        let mut polygon = Vec::new();
        let mut breaks = Vec::new();
        let b = surface.control_bbox();
        let tol = TRIM_POLYGON_RELATIVE * (b.max - b.min).length();
        if !uv.is_empty() {
            for c in &uv {
                if uv.len() > 1 {
                    breaks.push(polygon.len());
                }
                // (A line in parameter space is its own polygon.)
                let per = if c.degree() == 1 {
                    1
                } else {
                    TRIM_POLYGON_SAMPLES_PER_SPAN
                };
                let chord = PolygonChord {
                    surface,
                    curve: c,
                    projected: None,
                    tol,
                };
                let mut prev: Option<(f64, DVec2)> = None;
                for (t, p) in with_height_extremes(surface, c, c.sample(per)) {
                    let uv = p.truncate();
                    if let Some((t0, uv0)) = prev.filter(|_| c.degree() > 1) {
                        chord.fill(t0, uv0, t, uv, 0, &mut polygon);
                    }
                    polygon.push(uv);
                    prev = Some((t, uv));
                }
            }
        } else if !model.is_empty() {
            let opts = ProjectOptions::default();
            let grid = SeedGrid::new(surface, &opts);
            let mut last: Option<(f64, f64)> = None;
            for c in &model {
                let per = if c.degree() == 1 {
                    2
                } else {
                    TRIM_POLYGON_SAMPLES_PER_SPAN
                };
                let mut prev: Option<(f64, DVec2)> = None;
                for (t, p) in c.sample(per) {
                    // (Continued from its neighbour where that lands on
                    // the surface, else the nearer of that and a fresh
                    // global projection, whose seeds can all lead to a
                    // far local minimum: `bug22869_Spring.igs`'s base
                    // curve, along its face's edge some 0.005 mm off the
                    // surface, projected 3.3 mm away against 0.0045 mm
                    // continued, and its polygon ran out there and back.)
                    let near = last.map(|(u, v)| refine(surface, p, u, v, &opts));
                    let pr = match near {
                        Some(n) if n.distance < TRIM_PROJECTION_CONTINUITY => n,
                        _ => {
                            let global = closest_point_with(surface, &grid, p, &opts);
                            match near {
                                Some(n) if n.distance < global.distance => n,
                                _ => global,
                            }
                        }
                    };
                    last = Some((pr.u, pr.v));
                    let uv = DVec2::new(pr.u, pr.v);
                    if let Some((t0, uv0)) = prev {
                        let chord = PolygonChord {
                            surface,
                            curve: c,
                            projected: Some(&opts),
                            tol,
                        };
                        chord.fill(t0, uv0, t, uv, 0, &mut polygon);
                    }
                    polygon.push(uv);
                    prev = Some((t, uv));
                }
            }
        }
        // Parameter-space curves from the file are continuous already;
        // projected points may land on either side of a seam, and a point
        // projected onto a pole has an arbitrary parameter along it.
        if uv.is_empty() {
            polygon = spread_poles(surface, &polygon);
        }
        // (A file's parameter-space curves need not run head to tail: only
        // a projected polygon, continuous, or a single curve is judged for
        // going once round.)
        let continuous = uv.is_empty() || uv.len() == 1;
        let windows = unwrap_periodic(surface, &mut polygon, uv.is_empty(), continuous);
        let slabs = EdgeSlabs::new(&polygon, &breaks);
        Self {
            uv,
            model,
            polygon,
            slabs,
            windows,
            check: None,
        }
    }

    /// Builds a loop from the file's forms after checking that they agree
    /// ([`check_trim_loop`]): the form not to be trusted is dropped, and the
    /// outcome is kept in [`TrimLoop::check`].
    pub fn checked(
        surface: &NurbsSurface,
        uv: Vec<NurbsCurve>,
        model: Vec<NurbsCurve>,
        preference: TrimPreference,
        tolerance: f64,
    ) -> Self {
        let mut check = check_trim_loop(surface, &uv, &model, preference, tolerance);
        let built = match check.source {
            TrimSource::Parameter if !uv.is_empty() => Self::new(surface, uv, Vec::new()),
            TrimSource::Model if !model.is_empty() && !check.uv_leaves_domain && !uv.is_empty() => {
                // Model-space curves projected onto the surface lose which
                // side of a seam an edge runs on (a seam edge used up and
                // down collapses): keep the projection only where it
                // encloses as much as the parameter-space loop does.
                let projected = Self::new(surface, Vec::new(), model.clone());
                let given = Self::new(surface, uv.clone(), Vec::new());
                if projected.area().abs() >= PROJECTED_AREA_SHARE * given.area().abs() {
                    projected
                } else {
                    check.source = TrimSource::Both;
                    Self { model, ..given }
                }
            }
            TrimSource::Model if !model.is_empty() => Self::new(surface, Vec::new(), model),
            _ => Self::new(surface, uv, model),
        };
        Self {
            check: Some(check),
            ..built
        }
    }

    /// The widest gap (mm) between the ends of the loop's curves, in model
    /// space, and where: each curve end's distance to the nearest end of
    /// another curve of the loop (its own other end for a loop of one
    /// curve). A loop whose curves run end to end has a gap of zero.
    pub fn largest_gap(&self, surface: &NurbsSurface) -> (f64, DVec3) {
        let ends: Vec<(DVec3, DVec3)> = if !self.model.is_empty() {
            self.model
                .iter()
                .map(|c| {
                    let (a, b) = c.domain();
                    (c.point(a), c.point(b))
                })
                .collect()
        } else {
            self.uv
                .iter()
                .map(|c| {
                    let (a, b) = c.domain();
                    (surface.point_along(c, a), surface.point_along(c, b))
                })
                .collect()
        };
        let mut worst = (0.0, DVec3::ZERO);
        for (k, &(a, b)) in ends.iter().enumerate() {
            for p in [a, b] {
                let mut best = if ends.len() == 1 {
                    (a - b).length()
                } else {
                    f64::INFINITY
                };
                for (j, &(c, d)) in ends.iter().enumerate() {
                    if j != k {
                        best = best.min((p - c).length()).min((p - d).length());
                    }
                }
                if best.is_finite() && best > worst.0 {
                    worst = (best, p);
                }
            }
        }
        worst
    }

    /// Signed area of the parameter-space polygon (shoelace, over its
    /// edges).
    pub fn area(&self) -> f64 {
        let n = self.polygon.len();
        (0..n)
            .map(|i| 0.5 * self.polygon[i].perp_dot(self.polygon[(i + 1) % n]))
            .sum()
    }

    /// The loop with its model-space curves mapped by `m` (the
    /// parameter-space data is unchanged by a map of the whole face).
    pub fn transformed(&self, m: &glam::DAffine3) -> Self {
        Self {
            uv: self.uv.clone(),
            model: self.model.iter().map(|c| c.transformed(m)).collect(),
            polygon: self.polygon.clone(),
            slabs: self.slabs.clone(),
            windows: self.windows,
            check: self.check,
        }
    }

    /// The parameter-space polygon used for inside tests.
    pub fn polygon(&self) -> &[DVec2] {
        &self.polygon
    }

    /// The shift by whole periods that brings `q` into the polygon's range
    /// in each closed direction (zero where it is in range already or
    /// nowhere near).
    fn window_shift(&self, q: DVec2) -> DVec2 {
        let mut shift = DVec2::ZERO;
        for (axis, w) in self.windows.iter().enumerate() {
            if let Some((lo, hi, period)) = *w {
                let x = q[axis];
                if x < lo && x + period <= hi {
                    shift[axis] = period;
                } else if x > hi && x - period >= lo {
                    shift[axis] = -period;
                }
            }
        }
        shift
    }

    /// Number of the polygon's edges that the parameter-space segment
    /// `a-b` crosses.
    fn segment_crossings(&self, a: DVec2, b: DVec2) -> usize {
        let shift = self.window_shift(a);
        let (a, b) = (a + shift, b + shift);
        let p = &self.polygon;
        let n = p.len();
        self.slabs
            .in_band(a.y.min(b.y), a.y.max(b.y))
            .filter(|&i| segments_cross(a, b, p[i], p[if i + 1 == n { 0 } else { i + 1 }]))
            .count()
    }

    /// Number of crossings of the ray from `q` towards +u (even-odd rule).
    fn crossings(&self, q: DVec2) -> usize {
        let q = q + self.window_shift(q);
        let n = self.polygon.len();
        let mut count = 0;
        for &i in self.slabs.at(q.y) {
            let i = i as usize;
            // (Not `% n`: a division, in the inside test's inner loop.)
            let j = if i + 1 == n { 0 } else { i + 1 };
            let a = self.polygon[i];
            let b = self.polygon[j];
            if (a.y > q.y) != (b.y > q.y) {
                let x = a.x + (q.y - a.y) * (b.x - a.x) / (b.y - a.y);
                if x > q.x {
                    count += 1;
                }
            }
        }
        count
    }
}

/// The samples `(t, uv)` of the parameter-space curve `c` on `surface`
/// with the points inserted where the height along it turns (a local
/// extreme of `z` near a sampled one, by golden-section search between
/// its neighbours): the polygon then reaches the
/// curve's own highest and lowest points, so a plane just under a trimming
/// circle's top (the cap of a cylinder lying down) still crosses it where
/// a chord between samples would pass below the plane.
fn with_height_extremes(
    surface: &NurbsSurface,
    c: &NurbsCurve,
    samples: Vec<(f64, DVec3)>,
) -> Vec<(f64, DVec3)> {
    let height = |t: f64| {
        let q = c.point(t);
        let (u, v) = surface.wrap_uv(q.x, q.y);
        surface.point(u, v).z
    };
    let ts: Vec<f64> = samples.iter().map(|s| s.0).collect();
    let z: Vec<f64> = ts.iter().map(|&t| height(t)).collect();
    let mut out = samples;
    for t in crate::numeric::extremes_between_samples(&ts, &z, height, HEIGHT_EXTREME_STEPS) {
        out.push((t, c.point(t)));
    }
    // (In order along the curve.)
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out.dedup_by(|a, b| a.0 == b.0);
    out
}

/// Golden-section steps putting a height extreme of a trimming curve,
/// between the samples either side of a sampled one, on the curve (24
/// leave 1e-5 of that bracket: the extreme's height is then off by 1e-10
/// of the samples' own sagitta).
pub const HEIGHT_EXTREME_STEPS: usize = 24;

/// Least share of the parameter-space loop's area that the projection of
/// the model-space loop must enclose to replace it.
pub const PROJECTED_AREA_SHARE: f64 = 0.5;

/// Fraction of a parameter range by which a point on the domain's edge is
/// moved inside before the even-odd test (see [`Face::contains_uv`]).
pub const DOMAIN_EDGE_NUDGE: f64 = 1e-9;

/// Relative length of a partial derivative below which its direction is
/// collapsed (a pole).
const POLE_DERIVATIVE_RATIO: f64 = 1e-9;

/// A polygon vertex projected onto a pole (where one parameter direction
/// collapses to a point) takes the collapsed parameter of its neighbours:
/// it becomes two vertices, one with the previous vertex's value and one
/// with the next's, so the polygon runs along the pole's iso-line.
fn spread_poles(surface: &NurbsSurface, polygon: &[DVec2]) -> Vec<DVec2> {
    let n = polygon.len();
    let mut out = Vec::with_capacity(n + 4);
    for k in 0..n {
        let q = polygon[k];
        let d = surface.derivs(q.x, q.y);
        let scale = d.su.length() + d.sv.length();
        let (prev, next) = (polygon[(k + n - 1) % n], polygon[(k + 1) % n]);
        if d.su.length() <= POLE_DERIVATIVE_RATIO * scale {
            out.push(DVec2::new(prev.x, q.y));
            out.push(DVec2::new(next.x, q.y));
        } else if d.sv.length() <= POLE_DERIVATIVE_RATIO * scale {
            out.push(DVec2::new(q.x, prev.y));
            out.push(DVec2::new(q.x, next.y));
        } else {
            out.push(q);
        }
    }
    out
}

/// How close (as a fraction of the period) a loop's net travel in a closed
/// direction must be to one period for it to go once round the surface.
const ONCE_ROUND: f64 = 0.05;

/// A domain edge shorter than this share of the other closes a loop that
/// goes once round (see [`unwrap_periodic`]).
const SHORTER_EDGE: f64 = 0.5;

/// Vertices this close (a share of the parameter range) to the nearest
/// one count as as near to a domain edge (see [`unwrap_periodic`]).
const SAME_EDGE: f64 = 1e-9;

/// Samples along a domain edge when its length in model space is
/// compared (see [`unwrap_periodic`]).
const EDGE_LENGTH_SAMPLES: usize = 32;

/// Makes a parameter-space polygon continuous across the seams of a closed
/// surface (with `unwrap`: a jump of more than half the period is a
/// crossing of the seam, not a step), closes a `continuous` loop that goes
/// once round the surface along a domain edge, then shifts it by whole
/// periods so that it sits over the parameter domain. Returns the
/// polygon's range and the period in each closed direction.
fn unwrap_periodic(
    surface: &NurbsSurface,
    polygon: &mut Vec<DVec2>,
    unwrap: bool,
    continuous: bool,
) -> [Option<(f64, f64, f64)>; 2] {
    let closed = surface.closed_directions();
    let dom = surface.domain();
    let mut windows = [None; 2];
    for axis in 0..2 {
        if !closed[axis] || polygon.is_empty() {
            continue;
        }
        let (a, b) = dom[axis];
        let period = b - a;
        let mut shift = 0.0;
        let mut prev = polygon[0][axis];
        for q in polygon.iter_mut().skip(1).filter(|_| unwrap) {
            let raw = q[axis];
            let step = raw + shift - prev;
            if step > 0.5 * period {
                shift -= period;
            } else if step < -0.5 * period {
                shift += period;
            }
            q[axis] = raw + shift;
            prev = q[axis];
        }
        // A loop once round the surface bounds the face together with an
        // edge of the other parameter's range: the one that is shorter in
        // model space (a pole, or the tiny circle where a generatrix stops
        // just short of the axis), which the file need not give as a
        // curve. The polygon runs along that edge, back by a period, where
        // the loop comes nearest to it (at a pole, where it passes), so
        // that it closes in the plane with no cut across the face.
        let n = polygon.len();
        let closure = polygon[n - 1][axis] - polygon[0][axis];
        if continuous && n > 2 && (closure.abs() - period).abs() <= ONCE_ROUND * period {
            let other = 1 - axis;
            let (c0, c1) = dom[other];
            let (l0, l1) = (
                edge_length(surface, other, c0),
                edge_length(surface, other, c1),
            );
            // Where the two are alike (two poles), the face is the side on
            // the right of the loop's way round, as exporters write it
            // (a SolidWorks quarter torus through both its poles, a CATIA
            // half cone).
            let right = if (closure > 0.0) == (axis == 1) {
                c1
            } else {
                c0
            };
            let edge = if l0 < SHORTER_EDGE * l1 {
                c0
            } else if l1 < SHORTER_EDGE * l0 {
                c1
            } else {
                right
            };
            // The nearest vertex; of several as near (a loop along the
            // edge), the one nearest the seam.
            let gap = |q: &DVec2| (q[other] - edge).abs();
            let nearest = polygon.iter().map(gap).fold(f64::INFINITY, f64::min);
            let seam = |q: &DVec2| {
                let x = (q[axis] - a).rem_euclid(period);
                x.min(period - x)
            };
            let k = (0..n)
                .filter(|&k| gap(&polygon[k]) <= nearest + SAME_EDGE * (c1 - c0))
                .min_by(|&i, &j| seam(&polygon[i]).total_cmp(&seam(&polygon[j])))
                .unwrap_or(n - 1);
            let mut on = polygon[k];
            on[other] = edge;
            let mut back = on;
            back[axis] -= closure;
            for q in &mut polygon[k + 1..] {
                q[axis] -= closure;
            }
            polygon.splice(k + 1..k + 1, [on, back]);
        }
        let (lo, hi) = polygon
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), q| {
                (l.min(q[axis]), h.max(q[axis]))
            });
        let k = ((0.5 * (lo + hi) - 0.5 * (a + b)) / period).round();
        if k != 0.0 {
            for q in polygon.iter_mut() {
                q[axis] -= k * period;
            }
        }
        windows[axis] = Some((lo - k * period, hi - k * period, period));
    }
    windows
}

/// Length in model space of the domain edge where parameter `axis` is
/// `value` (the other running over its range), from a polygon of samples.
fn edge_length(surface: &NurbsSurface, axis: usize, value: f64) -> f64 {
    let (a, b) = surface.domain()[1 - axis];
    let at = |k: usize| {
        let t = a + (b - a) * k as f64 / EDGE_LENGTH_SAMPLES as f64;
        if axis == 0 {
            surface.point(value, t)
        } else {
            surface.point(t, value)
        }
    };
    (0..EDGE_LENGTH_SAMPLES)
        .map(|k| (at(k + 1) - at(k)).length())
        .sum()
}

impl Face {
    /// An untrimmed face.
    pub fn untrimmed(surface: NurbsSurface, origin: FaceOrigin) -> Self {
        Self {
            surface,
            outer: None,
            holes: Vec::new(),
            reversed: false,
            origin,
        }
    }

    /// `surface` trimmed by the polygon through `corners` in its parameter
    /// space (straight parameter-space edges, closed back to the first).
    pub fn trimmed_by_polygon(surface: NurbsSurface, corners: &[(f64, f64)]) -> Self {
        let n = corners.len();
        let uv = (0..n)
            .map(|i| {
                let (a, b) = (corners[i], corners[(i + 1) % n]);
                NurbsCurve::line(DVec3::new(a.0, a.1, 0.0), DVec3::new(b.0, b.1, 0.0))
            })
            .collect();
        let outer = Some(TrimLoop::new(&surface, uv, Vec::new()));
        Self {
            outer,
            ..Self::untrimmed(surface, FaceOrigin::default())
        }
    }

    /// True when the face has trimming loops.
    pub fn is_trimmed(&self) -> bool {
        self.outer.is_some() || !self.holes.is_empty()
    }

    /// True when `(u, v)` lies on the real part of the face.
    ///
    /// A point on an edge of the parameter domain is tested a hair inside
    /// the domain ([`DOMAIN_EDGE_NUDGE`] of its range): exporters often run
    /// a trimming curve along the surface's own edge, where the even-odd
    /// test of a point on the polygon itself could go either way, and the
    /// real part of the face next to such an edge is what decides.
    pub fn contains_uv(&self, u: f64, v: f64) -> bool {
        let nudged = |x: f64, (a, b): (f64, f64)| {
            let e = DOMAIN_EDGE_NUDGE * (b - a);
            if x <= a + e {
                a + e
            } else if x >= b - e {
                b - e
            } else {
                x
            }
        };
        let [du, dv] = self.surface.domain();
        let q = DVec2::new(nudged(u, du), nudged(v, dv));
        let mut count = 0;
        if let Some(o) = &self.outer {
            count += o.crossings(q);
        } else {
            count += 1;
        }
        for h in &self.holes {
            count += h.crossings(q);
        }
        count % 2 == 1
    }

    /// How many times the parameter-space segment `a-b` crosses the
    /// trimming loops' polygons (0 for an untrimmed face): two or more
    /// between two points on the real part of the face mean the straight
    /// way between them leaves it.
    pub fn boundary_cuts(&self, a: DVec2, b: DVec2) -> usize {
        self.outer
            .iter()
            .chain(&self.holes)
            .map(|l| l.segment_crossings(a, b))
            .sum()
    }

    /// The boundary as 3-D curves: each trimming curve (its model-space form
    /// when present, else its parameter-space form mapped by the surface),
    /// and the four domain edges when there is no outer loop. A curve along
    /// a seam of a closed surface with the face on both sides of it (the
    /// domain edges of a whole torus, a loop that runs up and down a
    /// cylinder's seam) is no boundary of the part and is left out.
    pub fn boundary(&self) -> Vec<BoundaryCurve<'_>> {
        let mut out = self.boundary_and_seams();
        let closed = self.surface.closed_directions();
        if closed.contains(&true) {
            let grid = SeedGrid::new(&self.surface, &ProjectOptions::default());
            out.retain(|c| !self.is_seam_interior(c, closed, &grid));
        }
        out
    }

    /// [`Self::boundary`] with the seams inside the face kept: every curve
    /// the file bounds the face by, or its domain's four edges (where a
    /// box looks for extremes on the face's edges, a seam counts).
    pub fn boundary_and_seams(&self) -> Vec<BoundaryCurve<'_>> {
        self.edge_curves(false)
    }

    /// The curves that bound the face's region on its surface, for its
    /// extent (a box): [`Self::boundary_and_seams`], except that a loop
    /// whose two forms agree within the trim check's tolerance is taken in
    /// parameter space (the region the inside test bounds, on the surface;
    /// its model-space copy adds only the file's disagreement, up to that
    /// tolerance, beyond it). A model-space-only loop also needs the
    /// surface along its projection ([`TrimLoop::polygon`]), which the
    /// caller evaluates.
    pub fn region_boundary(&self) -> Vec<BoundaryCurve<'_>> {
        self.edge_curves(true)
    }

    fn edge_curves(&self, region: bool) -> Vec<BoundaryCurve<'_>> {
        let mut out = Vec::new();
        let s = &self.surface;
        if self.outer.is_none() {
            let [(u0, u1), (v0, v1)] = s.domain();
            let corners = [(u0, v0), (u1, v0), (u1, v1), (u0, v1)];
            for i in 0..4 {
                let (a, b) = (corners[i], corners[(i + 1) % 4]);
                out.push(BoundaryCurve::OnSurface(
                    s,
                    NurbsCurve::line(DVec3::new(a.0, a.1, 0.0), DVec3::new(b.0, b.1, 0.0)),
                ));
            }
        }
        for l in self.outer.iter().chain(&self.holes) {
            let agreed = l.check.is_some_and(|c| c.forms_agree());
            if !(l.model.is_empty() || region && agreed && !l.uv.is_empty()) {
                out.extend(l.model.iter().map(|c| BoundaryCurve::Model(c.clone())));
            } else {
                out.extend(l.uv.iter().map(|c| BoundaryCurve::OnSurface(s, c.clone())));
            }
        }
        out
    }

    /// Whether boundary curve `c` runs along a seam (its parameters, at
    /// [`SEAM_CURVE_SAMPLES`] points, all at an end of a closed direction)
    /// with the face on both sides of it.
    fn is_seam_interior(&self, c: &BoundaryCurve<'_>, closed: [bool; 2], grid: &SeedGrid) -> bool {
        let s = &self.surface;
        let dom = s.domain();
        let (t0, t1) = c.domain();
        let opts = ProjectOptions::default();
        let uvs: Vec<DVec2> = (0..SEAM_CURVE_SAMPLES)
            .map(|k| {
                let t = t0 + (t1 - t0) * (k as f64 + 0.5) / SEAM_CURVE_SAMPLES as f64;
                match c {
                    BoundaryCurve::OnSurface(_, pc) => pc.point(t).truncate(),
                    BoundaryCurve::Model(mc) => {
                        let pr = closest_point_with(s, grid, mc.point(t), &opts);
                        DVec2::new(pr.u, pr.v)
                    }
                }
            })
            .collect();
        (0..2).any(|axis| {
            let (a, b) = dom[axis];
            let near = SAME_PARAMETER_SHARE * (b - a);
            // (A projected point on the seam lands at either end.)
            let on_seam = uvs
                .iter()
                .all(|q| (q[axis] - a).abs() <= near || (q[axis] - b).abs() <= near);
            if !closed[axis] || !on_seam {
                return false;
            }
            // Both sides of the seam at the curve's middle.
            let m = uvs[uvs.len() / 2];
            let step = SEAM_SIDE_STEP * (b - a);
            let side = |x: f64| {
                let mut q = m;
                q[axis] = x;
                self.contains_uv(q.x, q.y)
            };
            side(a + step) && side(b - step)
        })
    }
}

/// Points at which a boundary curve is tested for running along a seam.
pub const SEAM_CURVE_SAMPLES: usize = 5;
/// How near (a share of the parameter range) a boundary curve's parameters
/// must be to a seam to run along it.
pub const SAME_PARAMETER_SHARE: f64 = 1e-6;
/// How far (a share of the parameter range) either side of a seam the face
/// is looked for.
pub const SEAM_SIDE_STEP: f64 = 1e-4;

/// A boundary curve of a face in model space.
#[derive(Clone, Debug)]
pub enum BoundaryCurve<'a> {
    /// A model-space curve.
    Model(NurbsCurve),
    /// A parameter-space curve on a surface.
    OnSurface(&'a NurbsSurface, NurbsCurve),
}

impl BoundaryCurve<'_> {
    /// Parameter range.
    pub fn domain(&self) -> (f64, f64) {
        match self {
            Self::Model(c) | Self::OnSurface(_, c) => c.domain(),
        }
    }
    /// Breakpoints of the defining curve.
    pub fn breakpoints(&self) -> Vec<f64> {
        match self {
            Self::Model(c) | Self::OnSurface(_, c) => c.breakpoints(),
        }
    }
    /// `(t, point)` at `per_span` steps over every polynomial piece of the
    /// defining curve, ends included.
    pub fn sample(&self, per_span: usize) -> Vec<(f64, DVec3)> {
        let bps = self.breakpoints();
        let per = per_span.max(1);
        let mut out = Vec::with_capacity((bps.len() - 1) * per + 1);
        for w in bps.windows(2) {
            for k in 0..per {
                let t = w[0] + (w[1] - w[0]) * k as f64 / per as f64;
                out.push((t, self.point(t)));
            }
        }
        let t = *bps.last().unwrap_or(&0.0);
        out.push((t, self.point(t)));
        out
    }

    /// Model-space point at `t`.
    #[inline]
    pub fn point(&self, t: f64) -> DVec3 {
        match self {
            Self::Model(c) => c.point(t),
            Self::OnSurface(s, c) => s.point_along(c, t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit plane patch trimmed by a polygon given in parameter space.
    fn face_with(corners: &[(f64, f64)]) -> Face {
        let s = NurbsSurface::planar_patch(DVec3::ZERO, DVec3::X, DVec3::Y);
        Face::trimmed_by_polygon(s, corners)
    }

    /// A CATIA-style half cone: a line revolved through 6.28318 (a full
    /// turn to six digits) whose generatrix stops 0.03 mm short of the
    /// axis, so its apex is a tiny circle; the trimming loop, given in
    /// model space only, runs round the base's front half, up one
    /// generatrix, round the BACK half of the tiny circle and down the
    /// other. The surface is closed; the loop goes once round it and is
    /// closed along the tiny circle: the face is the front half, up to the
    /// circle.
    #[test]
    fn a_loop_once_round_a_cone_closes_along_its_apex_circle() {
        use std::f64::consts::PI;
        // A full turn as exporters write it, to six digits.
        #[allow(clippy::approx_constant)]
        const TRUNCATED_TURN: f64 = 6.28318;
        let tip = 0.03;
        let profile = NurbsCurve::line(DVec3::new(10.0, 0.0, 0.0), DVec3::new(tip, 0.0, 6.0));
        let s =
            NurbsSurface::revolve(&profile, DVec3::ZERO, DVec3::Z, 0.0, TRUNCATED_TURN).unwrap();
        assert_eq!(s.closed_directions(), [true, false]);
        let arc = |r: f64, z: f64, a0: f64, a1: f64| {
            NurbsCurve::arc(DVec3::new(0.0, 0.0, z), DVec3::X, DVec3::Y, r, a0, a1).unwrap()
        };
        let model = vec![
            arc(10.0, 0.0, 0.0, PI),
            NurbsCurve::line(DVec3::new(-10.0, 0.0, 0.0), DVec3::new(-tip, 0.0, 6.0)),
            arc(tip, 6.0, PI, 2.0 * PI),
            NurbsCurve::line(DVec3::new(tip, 0.0, 6.0), DVec3::new(10.0, 0.0, 0.0)),
        ];
        let outer = Some(TrimLoop::new(&s, Vec::new(), model));
        let f = Face {
            outer,
            ..Face::untrimmed(s, FaceOrigin::default())
        };
        let [(u0, u1), (v0, v1)] = f.surface.domain();
        let at = |turn: f64, v: f64| (u0 + turn * (u1 - u0), v0 + v * (v1 - v0));
        for (turn, v, inside) in [
            (0.25, 0.5, true),
            (0.75, 0.5, false),
            (0.1, 0.02, true),
            (0.6, 0.02, false),
            // Up to the apex circle on the front half, where the loop
            // itself never runs.
            (0.25, 0.99999, true),
            (0.25, 1.0, true),
            (0.45, 0.999, true),
        ] {
            let (u, v) = at(turn, v);
            assert_eq!(f.contains_uv(u, v), inside, "turn {turn}, v {v}");
        }
    }

    /// A 100 mm square plate trimmed by a circle of radius 35 mm given in
    /// parameter space (a rational arc of four quarter spans): its inside
    /// test follows the circle to within the polygon's tolerance (some
    /// 1.4e-4 mm here), all the way round. (Sampled at 24 points a span
    /// alone, the polygon's chords fell 0.019 mm inside the circle, and a
    /// point of the plate there counted as off it.)
    #[test]
    fn a_circle_trimmed_in_parameter_space_is_followed_to_the_tolerance() {
        use std::f64::consts::TAU;
        let size = 100.0;
        let s = NurbsSurface::planar_patch(DVec3::ZERO, size * DVec3::X, size * DVec3::Y);
        let (centre, r) = (DVec3::new(0.5, 0.5, 0.0), 0.35);
        let circle = NurbsCurve::arc(centre, DVec3::X, DVec3::Y, r, 0.0, TAU).unwrap();
        assert!(circle.breakpoints().len() >= 5, "a span a quarter at most");
        let f = Face {
            outer: Some(TrimLoop::new(&s, vec![circle], Vec::new())),
            ..Face::untrimmed(s, FaceOrigin::default())
        };
        let b = f.surface.control_bbox();
        let tol = TRIM_POLYGON_RELATIVE * (b.max - b.min).length();
        // (Three times the tolerance off the circle, in parameters: the
        // plate is `size` mm a unit.)
        let off = 3.0 * tol / size;
        for k in 0..3600 {
            let a = TAU * (k as f64 + 0.5) / 3600.0;
            let at = |radius: f64| {
                let q = centre.truncate() + radius * DVec2::new(a.cos(), a.sin());
                f.contains_uv(q.x, q.y)
            };
            assert!(at(r - off), "inside at {:.3} degrees", a.to_degrees());
            assert!(!at(r + off), "outside at {:.3} degrees", a.to_degrees());
        }
    }

    #[test]
    fn a_segment_over_a_notch_crosses_the_boundary_twice() {
        // A square with a notch 0.1 wide cut down from its top edge to
        // v = 0.5 at u = 0.45 .. 0.55.
        let f = face_with(&[
            (0.1, 0.1),
            (0.9, 0.1),
            (0.9, 0.9),
            (0.55, 0.9),
            (0.55, 0.5),
            (0.45, 0.5),
            (0.45, 0.9),
            (0.1, 0.9),
        ]);
        let (a, b) = (DVec2::new(0.2, 0.7), DVec2::new(0.8, 0.7));
        assert!(f.contains_uv(a.x, a.y) && f.contains_uv(b.x, b.y));
        assert!(!f.contains_uv(0.5, 0.7));
        assert_eq!(f.boundary_cuts(a, b), 2);
        // Below the notch the way is clear; out of the face, one cut.
        assert_eq!(
            f.boundary_cuts(DVec2::new(0.2, 0.3), DVec2::new(0.8, 0.3)),
            0
        );
        assert_eq!(
            f.boundary_cuts(DVec2::new(0.5, 0.3), DVec2::new(0.5, 0.95)),
            1
        );
        // In through a vertex of the polygon (0.1, 0.1): counted once;
        // touching one (0.9, 0.1) from outside: not at all.
        assert_eq!(
            f.boundary_cuts(DVec2::new(0.0, 0.0), DVec2::new(0.5, 0.5)),
            1
        );
        assert_eq!(
            f.boundary_cuts(DVec2::new(0.8, 0.0), DVec2::new(1.0, 0.2)),
            0
        );
        // An untrimmed face has no cuts.
        let plain = Face::untrimmed(f.surface.clone(), FaceOrigin::default());
        assert_eq!(plain.boundary_cuts(a, b), 0);
    }

    /// On a polygon of many edges (many slabs), the cuts of a segment are
    /// every edge it crosses, each counted once however many slabs of its
    /// band the edge meets: a comb of 60 teeth, crossed straight and
    /// slanting, short and across the whole face.
    #[test]
    fn a_segment_s_cuts_are_every_edge_it_crosses_once() {
        let teeth = 60;
        let mut corners = vec![(0.05, 0.05), (0.95, 0.05)];
        for k in (0..teeth).rev() {
            let u0 = 0.1 + 0.8 * k as f64 / teeth as f64;
            let u1 = u0 + 0.4 / teeth as f64;
            // Tooth tips at varied heights, so edges span varied slabs.
            let tip = 0.5 + 0.4 * ((k * 7) % 11) as f64 / 11.0;
            corners.extend([(u1, 0.3), (u1, tip), (u0, tip), (u0, 0.3)]);
        }
        let f = face_with(&corners);
        let outer = f.outer.as_ref().unwrap();
        assert!(
            outer.slabs.slabs.len() > 10,
            "{} slabs",
            outer.slabs.slabs.len()
        );
        let p = &outer.polygon;
        let n = p.len();
        let brute = |a: DVec2, b: DVec2| {
            (0..n)
                .filter(|&i| segments_cross(a, b, p[i], p[(i + 1) % n]))
                .count()
        };
        let mut crossed = 0;
        for k in 0..40 {
            let t = k as f64 / 40.0;
            for (a, b) in [
                (
                    DVec2::new(0.02, 0.1 + 0.8 * t),
                    DVec2::new(0.98, 0.9 - 0.8 * t),
                ),
                (
                    DVec2::new(0.1 + 0.8 * t, 0.0),
                    DVec2::new(0.9 - 0.8 * t, 1.0),
                ),
                (
                    DVec2::new(0.3 + 0.01 * t, 0.2),
                    DVec2::new(0.31, 0.2 + 0.7 * t),
                ),
            ] {
                let expect = brute(a, b);
                crossed += expect;
                assert_eq!(f.boundary_cuts(a, b), expect, "{a} - {b}");
            }
        }
        assert!(crossed > 1000, "{crossed} crossings");
    }
}
