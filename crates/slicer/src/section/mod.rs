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
//! One file per stage: `grid` (a face's sampling grid, its horizontal
//! points, exact crossings on grid edges), `trace` (marching the grid into
//! chains), `trim` (clipping to the real part of a trimmed face, sewing
//! gaps, walking the exact curve between boundary crossings), `chain`
//! (pieces into loops across faces, outer loops and holes), `measure`
//! (chord refinement, length and area on the exact curve) and `resample`
//! (points spaced along a loop).
//!
//! A point exactly at height `h` counts as above the plane, so a section
//! at a height where the part has a horizontal edge or face is the limit
//! from below, taken once (the lowest height of the part is the limit from
//! above).

mod boxes;
mod chain;
mod grid;
mod measure;
mod resample;
mod trace;
mod trim;

pub use chain::loop_contains;
use chain::{chain_pieces, classify, dedupe_loops, dist_point_segment};
pub(crate) use measure::segment_face;

use glam::{DVec2, DVec3};
use rayon::prelude::*;
use trusurf_geometry::numeric::SAME_POINT;
use trusurf_geometry::{measure_gaps, Aabb, BoundaryCurve, GapReport, Model};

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
        let mut options = Self::for_size(size);
        options.join_tolerance = (JOIN_GAP_FACTOR * widest).clamp(options.join_tolerance, cap);
        (options, gaps)
    }

    /// Settings scaled to a part of `size` mm (the diagonal of its box)
    /// with no gap measured: the chord tolerance as in
    /// [`SectionOptions::for_model`], the join tolerance at its floor.
    pub fn for_size(size: f64) -> Self {
        let cap = JOIN_CAP.min(JOIN_CAP_RELATIVE * size);
        Self {
            chord_tolerance: DEFAULT_CHORD_TOLERANCE.min(CHORD_RELATIVE * size),
            join_tolerance: DEFAULT_JOIN_TOLERANCE.min(cap),
            ..Self::default()
        }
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
/// Newton's last step onto the surface or the section curve, as a
/// fraction of the chord tolerance, for a closest point: as Newton's
/// method converges quadratically, the foot is then right to about the
/// curvature times the step squared (2e-12 mm for a 0.001 mm chord
/// tolerance on a 50 mm radius), and the distance better still.
pub const FOOT_STEP: f64 = 1e-2;
/// Height residual (relative to the part size) at which a point counts as
/// on the plane.
pub const HEIGHT_RESIDUAL: f64 = 1e-13;
/// Points in a row of one face's section piece, within the boundary band
/// of its trimming edge, beyond which the plane runs along that edge
/// ([`Sectioner::runs_along_trimmed_edge`]; a piece that crosses the edge
/// has its end there, and at most a neighbour or two near it).
pub const EDGE_RUN_POINTS: usize = 3;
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
/// Area, against the square of its length, below which a loop encloses
/// nothing (it may run out along a curve and back).
pub const RETRACED_AREA: f64 = 1e-9;
/// Cosine below which the way a loop runs turns right round at a point.
pub const REVERSAL_COSINE: f64 = -0.999;

/// One leg of a loop that runs out along a curve and back on itself
/// (encloses no area, turns right round at exactly two points): the
/// points from one turning point to the other. `None` for a real loop.
fn retraced_leg(l: &SectionLoop) -> Option<Vec<SectionPoint>> {
    if l.area.abs() > RETRACED_AREA * l.length * l.length {
        return None;
    }
    let n = l.points.len();
    let at = |k: usize| l.points[k % n].xyz;
    let turns: Vec<usize> = (0..n)
        .filter(|&k| {
            let (a, b) = (at(k + n - 1), at(k + 1));
            let (d0, d1) = (
                (at(k) - a).normalize_or_zero(),
                (b - at(k)).normalize_or_zero(),
            );
            d0.dot(d1) < REVERSAL_COSINE
        })
        .collect();
    let [t0, t1] = turns[..] else {
        return None;
    };
    Some((t0..=t1).map(|k| l.points[k]).collect())
}

/// Relative difference of length and of area below which two loops at one
/// height (lying on each other) are one loop met twice.
pub const DUPLICATE_LOOP: f64 = 1e-6;
/// Relative difference of two polylines' lengths and areas within which
/// their loops may be one loop traced twice (measured exactly to decide).
pub const POLYLINE_DOUBT: f64 = 1e-3;
/// Chord tolerances times its length within which a polyline's area may
/// be that of a loop enclosing nothing (measured exactly to decide).
pub const POLYLINE_AREA_CHORDS: f64 = 4.0;
/// How many height tolerances a section that leaves open pieces (a plane
/// through an edge or seam) is moved to close them.
pub const PERTURB_STEPS: f64 = 10.0;
/// A chain ending on its face's own edge is carried to a crossing of the
/// shared model-space edge up to this many times the face's measured
/// disagreement between its two trimming forms.
pub const TRIM_SNAP_FACTOR: f64 = 2.0;
/// A chain end carried further than its slack to the shared edge's
/// crossing (the edge meets the plane at a shallow angle) must run along
/// that edge: the carry is checked at one point per slack, at most this
/// many points.
pub const TRIM_CARRY_CHECKS: usize = 64;
/// Whether a point is within a distance of a face's boundary is searched
/// along a boundary chord until the bracket is this share of that
/// distance long (the nearest distance found to that share) ...
pub const NEAR_BOUNDARY_RESOLUTION: f64 = 1e-2;
/// ... in at most this many golden-section steps.
pub const NEAR_BOUNDARY_STEPS: usize = 60;
/// A walk along the section curve between two boundary crossings takes
/// this many steps over the distance to the nearest other crossing.
pub const WALK_STEPS_PER_GAP: f64 = 16.0;
/// Most steps of one walk.
pub const WALK_MAX_STEPS: usize = 4096;
/// A walk step that moves less than this share of a step is held at the
/// end of the surface's domain: the walk has left the face there.
pub const WALK_STALL: f64 = 0.25;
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
/// Halvings of a trimming polygon's edge when its crossing with a plane
/// is found.
pub const BISECTION_STEPS: usize = 60;
/// Boundary chords per box when boundary distances are screened.
pub const BOUNDARY_CHUNK: usize = 16;
/// A boundary chord's sagitta is taken as this many times the largest
/// distance of the curve from it at the chord's quarter points.
pub const SAGITTA_SAFETY: f64 = 2.0;
/// Deepest recursive halving of one chord.
pub const MAX_CHORD_DEPTH: usize = 24;
/// Most equal parts one chord is split into at once in refinement.
pub const MAX_CHORD_SPLIT: usize = 16;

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
    /// True at a junction where the loop passes between faces `a` and `b`
    /// (either way).
    pub fn joins(&self, a: usize, b: usize) -> bool {
        self.junction
            && self
                .alt
                .is_some_and(|(f, _)| (self.face, f) == (a, b) || (self.face, f) == (b, a))
    }

    /// Its parameters on face `f`: its own and its other copy's there
    /// (across a seam, or on the other face at a junction).
    fn params_on(&self, f: usize) -> [Option<DVec2>; 2] {
        [
            (self.face == f).then_some(self.uv),
            self.alt.filter(|a| a.0 == f).map(|a| a.1),
        ]
    }

    /// The parameters of `self` and `other` on face `f` nearest each other
    /// (at a seam, the copies on the same side of it); `None` where either
    /// is not on `f`.
    pub fn params_with(&self, other: &SectionPoint, f: usize) -> Option<(DVec2, DVec2)> {
        let (mine, theirs) = (self.params_on(f), other.params_on(f));
        // (Mostly each has one copy there.)
        if let ([Some(a), None] | [None, Some(a)], [Some(b), None] | [None, Some(b)]) =
            (mine, theirs)
        {
            return Some((a, b));
        }
        mine.into_iter()
            .flatten()
            .flat_map(|a| theirs.into_iter().flatten().map(move |b| (a, b)))
            .min_by(|x, y| (x.0 - x.1).length().total_cmp(&(y.0 - y.1).length()))
    }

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

/// Least ratio of the Gaussian curvature to the mean curvature squared
/// (`4 k1 k2 / (k1 + k2)^2`, independent of the parameterisation and the
/// scale) at which a surface curves the same way in every direction: below
/// it one principal curvature is rounding beside the other (the bottom
/// ring of a torus, a cylinder's side), and a horizontal point there is on
/// a ridge or trough, not a summit or hollow.
pub const SUMMIT_CURVATURE_RATIO: f64 = 1e-9;

/// Whether the surface at `d` curves the same way in every direction
/// (its Gaussian curvature positive against its mean curvature,
/// [`SUMMIT_CURVATURE_RATIO`]); `false` where its normal is undefined.
pub(crate) fn curves_one_way(d: &trusurf_geometry::SurfaceDerivs) -> bool {
    d.natural_normal().is_some_and(|n| {
        let (h, k) = d.mean_gaussian(n);
        k > SUMMIT_CURVATURE_RATIO * h * h
    })
}

/// What the horizontal point `(u, v)` of `s` is: a summit or hollow where
/// the height's Hessian is `definite` there, or, at a pole (its normal
/// undefined, the parameterisation hiding the Hessian), where the surface
/// just inside the domain curves the same way in every direction
/// (positive Gaussian curvature: the pole of a sphere, a dome's top); a
/// summit where the height falls away from it.
fn extreme_kind(
    s: &trusurf_geometry::NurbsSurface,
    u: f64,
    v: f64,
    definite: bool,
) -> HorizontalKind {
    let d = s.derivs(u, v);
    let (extreme, falls) = if d.natural_normal().is_some() {
        (definite, d.suu.z + d.svv.z < 0.0)
    } else {
        let [(u0, u1), (v0, v1)] = s.domain();
        let (um, vm) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
        let nudge = trusurf_geometry::numeric::POLE_NUDGE;
        let near = s.derivs(u + nudge * (um - u), v + nudge * (vm - v));
        let curved = curves_one_way(&near);
        (curved, near.point.z < d.point.z)
    };
    match (extreme, falls) {
        (false, _) => HorizontalKind::Other,
        (true, true) => HorizontalKind::Summit,
        (true, false) => HorizontalKind::Hollow,
    }
}

/// What a horizontal point is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HorizontalKind {
    /// A strict local maximum of the height: the section at its height is
    /// the point alone, near it.
    Summit,
    /// A strict local minimum of the height.
    Hollow,
    /// A saddle, or a point of a horizontal ridge or region.
    Other,
}

/// A point where a face is horizontal ([`Sectioner::horizontal_points`]).
#[derive(Clone, Copy, Debug)]
pub struct HorizontalPoint {
    /// Where, as a point of the section at its height.
    pub point: SectionPoint,
    /// What it is.
    pub kind: HorizontalKind,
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
    /// The pieces that could not be closed into a loop.
    pub open_pieces: Vec<OpenPiece>,
    /// Places where a loop was closed across a gap wider than the file's
    /// stated resolution (within the join tolerance).
    pub wide_joins: Vec<OpenEnd>,
}

impl Section {
    /// Sum of the loop lengths (0 with none).
    pub fn total_length(&self) -> f64 {
        plus_zero(self.loops.iter().map(|l| l.length).sum())
    }
    /// Outer areas minus hole areas (0 with none).
    pub fn net_area(&self) -> f64 {
        plus_zero(self.loops.iter().map(|l| l.area).sum())
    }
    /// Both ends of every open piece, with its gap.
    pub fn open_ends(&self) -> Vec<OpenEnd> {
        self.open_pieces
            .iter()
            .flat_map(|p| {
                let ends = [p.points.last(), p.points.first()];
                ends.into_iter()
                    .flatten()
                    .map(|e| OpenEnd {
                        at: e.xyz,
                        gap: p.gap,
                    })
                    .collect::<Vec<_>>()
            })
            .collect()
    }
    /// Sum of the open pieces' lengths (0 with none).
    pub fn open_length(&self) -> f64 {
        plus_zero(self.open_pieces.iter().map(|p| p.length).sum())
    }
}

/// `x` with a negative zero (the sum of nothing) made positive, so that
/// no "-0" is printed.
fn plus_zero(x: f64) -> f64 {
    x + 0.0
}

/// Golden-section steps at most refining the nearest point of a trimming
/// curve ([`Sectioner::trim_distance`]; fewer where the bracket of two
/// sample spacings is short).
pub const TRIM_DISTANCE_STEPS: usize = 40;

/// One face prepared for sectioning.
#[derive(Clone, Debug)]
struct FaceGrid<'m> {
    /// Horizontal points `(u, v, z, summit or hollow)` of the surface
    /// (before trimming).
    horizontal: Vec<(f64, f64, f64, bool)>,
    /// Boundary curves of a trimmed face with samples `(t, point)`.
    boundary: Vec<(BoundaryCurve<'m>, Vec<(f64, DVec3)>)>,
    /// For each boundary curve, boxes of its samples in chunks of
    /// [`BOUNDARY_CHUNK`] chords, with the chunk's largest chord sagitta
    /// (and boxes of groups of those).
    boundary_boxes: Vec<boxes::ChunkBoxes>,
    /// For each boundary curve, how far each chord between its samples
    /// may stray from the curve ([`chord_sagitta`]).
    boundary_sag: Vec<Vec<f64>>,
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
    /// Distance (mm) within which a point's side of a trimming edge is
    /// uncertain: `on_boundary`, or the inside-test polygons' tolerance
    /// on the largest trimmed face where that is larger.
    boundary_band: f64,
    /// Each face's seed grid for closest-point projections onto the whole
    /// face (made on the first).
    seed_grids: Vec<std::sync::OnceLock<trusurf_geometry::SeedGrid>>,
    /// Each face's record of whether its last chord midpoint lay on the
    /// plane from the start (see [`Self::onto_plane_from`]).
    plane_starts: Vec<StartRecord>,
}

/// A face's record for [`Sectioner::onto_plane_from`] (a clone starts from
/// the same record).
#[derive(Debug, Default)]
pub(crate) struct StartRecord(pub(crate) std::sync::atomic::AtomicBool);

impl Clone for StartRecord {
    fn clone(&self) -> Self {
        use std::sync::atomic::{AtomicBool, Ordering::Relaxed};
        Self(AtomicBool::new(self.0.load(Relaxed)))
    }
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
        let on_boundary = (ON_BOUNDARY_RESOLUTIONS * model.info.resolution_mm)
            .max(1e-9 * size)
            .min(ON_BOUNDARY_CAP.min(ON_BOUNDARY_CAP_RELATIVE * model_size(model)));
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
            on_boundary,
            boundary_band: model
                .faces
                .iter()
                .filter(|f| f.is_trimmed())
                .map(|f| {
                    let b = f.surface.control_bbox();
                    trusurf_geometry::face::TRIM_POLYGON_RELATIVE * (b.max - b.min).length()
                })
                .fold(on_boundary, f64::max),
            seed_grids: (0..model.faces.len())
                .map(|_| std::sync::OnceLock::new())
                .collect(),
            plane_starts: (0..model.faces.len())
                .map(|_| StartRecord::default())
                .collect(),
        }
    }

    /// The closest point of face `f`'s surface to `x`, from the face's
    /// seed grid (kept for the next: building it is most of the work),
    /// refined by `options`, whose seeding all calls share.
    pub fn closest_point(
        &self,
        f: usize,
        x: DVec3,
        options: &trusurf_geometry::ProjectOptions,
    ) -> trusurf_geometry::Projection {
        let s = &self.model.faces[f].surface;
        let grid = self.seed_grids[f].get_or_init(|| trusurf_geometry::SeedGrid::new(s, options));
        trusurf_geometry::project::closest_point_with(s, grid, x, options)
    }

    /// The closest point to `x` of face `f`'s trimmed region, off its
    /// boundary: [`Self::closest_point`] from the seeds inside the
    /// trimming, kept where the foot stays inside (`None` where none
    /// does; the boundary is [`Self::trim_distance`]'s).
    pub fn closest_point_within(
        &self,
        f: usize,
        x: DVec3,
        options: &trusurf_geometry::ProjectOptions,
    ) -> Option<trusurf_geometry::Projection> {
        let face = &self.model.faces[f];
        let s = &face.surface;
        let grid = self.seed_grids[f].get_or_init(|| trusurf_geometry::SeedGrid::new(s, options));
        let region = |u: f64, v: f64| face.contains_uv(u, v);
        trusurf_geometry::project::closest_point_within(s, grid, x, options, &region)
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

    /// The distance (mm) within which a point's side of a face's trimming
    /// edge is uncertain: where a point counts as on the edge (kept on the
    /// face), or the tolerance of the polygons that test inside on the
    /// largest trimmed face, where that is larger.
    pub fn boundary_band(&self) -> f64 {
        self.boundary_band
    }

    /// Whether the plane `h` runs along a face's trimming edge: a piece of
    /// some trimmed face's section there (on its grid, before chaining)
    /// with more than [`EDGE_RUN_POINTS`] points in a row within
    /// [`Self::boundary_band`] of that face's edge. A plane that near a
    /// horizontal trimmed edge (a wall trimmed at a step's height) cuts a
    /// strip along the edge that the inside test cannot tell from the
    /// face, on either side of it.
    pub fn runs_along_trimmed_edge(&self, h: f64) -> bool {
        let band = self.boundary_band;
        (0..self.grids.len()).any(|fi| {
            let g = &self.grids[fi];
            if !g.trimmed || g.range.1 < h - self.z_eps || g.range.0 > h + self.z_eps {
                return false;
            }
            let mut pieces = Vec::new();
            self.face_chains(fi, h, &mut pieces);
            pieces.iter().any(|piece| {
                let mut run = 0;
                piece.iter().any(|p| {
                    run = if self.near_boundary(fi, p.xyz, band) {
                        run + 1
                    } else {
                        0
                    };
                    run > EDGE_RUN_POINTS
                })
            })
        })
    }

    /// Heights where the real part of some face is horizontal (its summits,
    /// hollows, saddles, flat ridges and horizontal regions), sorted.
    pub fn horizontal_heights(&self) -> Vec<f64> {
        let mut hs: Vec<f64> = self.real_horizontal().map(|(_, _, p, _)| p.z).collect();
        hs.sort_by(f64::total_cmp);
        hs.dedup_by(|a, b| (*a - *b).abs() <= self.z_eps);
        hs
    }

    /// The points where the real part of some face is horizontal, found
    /// where the faces were prepared (each where its sampling grid showed
    /// the least slope: a summit, hollow or saddle, or one point of a
    /// ridge or horizontal region).
    pub fn horizontal_points(&self) -> Vec<HorizontalPoint> {
        self.real_horizontal()
            .map(|(fi, uv, p, definite)| HorizontalPoint {
                point: SectionPoint {
                    xyz: p,
                    face: fi,
                    uv,
                    junction: false,
                    alt: None,
                },
                kind: extreme_kind(&self.model.faces[fi].surface, uv.x, uv.y, definite),
            })
            .collect()
    }

    /// The horizontal points found where the faces were prepared that lie
    /// on the real part of their face: (face, parameters, point, whether
    /// the height's Hessian is definite there).
    fn real_horizontal(&self) -> impl Iterator<Item = (usize, DVec2, DVec3, bool)> + '_ {
        self.grids.iter().enumerate().flat_map(move |(fi, g)| {
            let face = &self.model.faces[fi];
            g.horizontal.iter().filter_map(move |&(u, v, _, definite)| {
                let p = face.surface.point(u, v);
                (!g.trimmed
                    || face.contains_uv(u, v)
                    || self.near_boundary(fi, p, self.on_boundary))
                .then_some((fi, DVec2::new(u, v), p, definite))
            })
        })
    }

    /// Height range of face `fi` (of its sampling grid).
    pub fn face_z_range(&self, fi: usize) -> (f64, f64) {
        self.grids[fi].range
    }

    /// The settings in use.
    pub fn options(&self) -> &SectionOptions {
        &self.options
    }

    /// Whether face `f` closes on itself across `u` and across `v` (a
    /// seam), as measured when it was prepared.
    pub fn seams(&self, f: usize) -> [bool; 2] {
        self.grids[f].half_period.map(f64::is_finite)
    }

    /// Distance from `x` to the trimming curves of face `f` (infinite for
    /// an untrimmed face): the nearest of the curves' samples kept from
    /// preparing the face, refined by golden section between its
    /// neighbours. A curve whose chords (all of them, by their chunks'
    /// boxes, or the two there), less their sagittas, lie farther than the
    /// nearest sample of any curve (or than a curve already refined) cannot
    /// come nearer and is not refined.
    pub fn trim_distance(&self, f: usize, x: DVec3) -> f64 {
        use boxes::Offered;
        let g = &self.grids[f];
        let outside = |b: &Aabb| (b.min - x).max(x - b.max).max(DVec3::ZERO).length();
        // The nearest sample of a curve nearer than `within`, skipping the
        // chunks (and groups of them) whose boxes lie farther than that or
        // the nearest so far.
        let nearest_sample = |samples: &[(f64, DVec3)], boxes: &boxes::ChunkBoxes, within: f64| {
            let mut nearest: Option<(usize, f64)> = None;
            boxes.visit(|o| {
                let limit = nearest.map_or(within, |(_, d)| d.min(within));
                match o {
                    Offered::Group((b, _)) => outside(b) < limit,
                    Offered::Chunk(chunk, (b, _)) => {
                        if outside(b) < limit {
                            let chords = boxes::chords_of(chunk, samples.len());
                            for (i, sample) in samples
                                .iter()
                                .enumerate()
                                .take(chords.end + 1)
                                .skip(chords.start)
                            {
                                let d = (sample.1 - x).length();
                                if nearest.is_none_or(|(_, best)| d < best) {
                                    nearest = Some((i, d));
                                }
                            }
                        }
                        true
                    }
                }
            });
            nearest
        };
        // Every curve is at most as far as its nearest sample.
        let mut best = f64::INFINITY;
        for ((_, samples), boxes) in g.boundary.iter().zip(&g.boundary_boxes) {
            if let Some((_, d)) = nearest_sample(samples, boxes, best) {
                best = best.min(d);
            }
        }
        for (((c, samples), boxes), sags) in g
            .boundary
            .iter()
            .zip(&g.boundary_boxes)
            .zip(&g.boundary_sag)
        {
            // (The curve lies within its chunks' boxes widened by their
            // largest sagittas; a group's bound is below its chunks'.)
            let mut reach = f64::INFINITY;
            boxes.visit(|o| {
                match o {
                    Offered::Group((b, most)) => return outside(b) - most < reach,
                    Offered::Chunk(_, (b, most)) => reach = reach.min(outside(b) - most),
                }
                true
            });
            if reach >= best {
                continue;
            }
            let Some((k, d_sample)) = nearest_sample(samples, boxes, f64::INFINITY) else {
                continue;
            };
            let (ka, kb) = (k.saturating_sub(1), (k + 1).min(samples.len() - 1));
            // The curve between samples `ka` and `kb` lies within the
            // sagittas of its two chords there.
            // (A curve of one sample is that sample.)
            let chord = |s: usize| {
                sags.get(s).map_or(f64::INFINITY, |&sag| {
                    dist_point_segment(x, samples[s].1, samples[s + 1].1) - sag
                })
            };
            let lower = (ka..kb).map(chord).fold(d_sample, f64::min);
            if lower >= best {
                continue;
            }
            let (a, b) = (samples[ka].0, samples[kb].0);
            // Searched until the bracket is as short as a Newton foot's
            // last step (the distance is stationary there, so what is
            // left of it is of the order of that squared).
            let span = (samples[kb].1 - samples[ka].1).length();
            let steps = trusurf_geometry::numeric::golden_steps(
                span / (FOOT_STEP * self.options.chord_tolerance),
                TRIM_DISTANCE_STEPS,
            );
            let (_, d) = trusurf_geometry::numeric::golden_section_min(
                |t| (c.point(t) - x).length(),
                a.min(b),
                a.max(b),
                steps,
            );
            best = best.min(d.min(d_sample));
        }
        best
    }

    /// The exact section at height `h`.
    pub fn section(&self, h: f64) -> Section {
        self.section_with(h, true)
    }

    /// The section at height `h`; with `refine` false, only the exact
    /// crossings of the sampling grid are kept (no chord refinement): the
    /// points are exact, the chords are not within the chord tolerance.
    pub fn section_with(&self, h: f64, refine: bool) -> Section {
        self.section_detailed(h, refine, true)
    }

    /// The section's points alone, for planning: like
    /// [`Self::section_with`], but each loop's length and area are its
    /// polyline's (the measures on the exact curve cost a tangent
    /// evaluation a point, and only their signs and rough sizes decide
    /// anything inside the planner).
    pub fn trace(&self, h: f64, refine: bool) -> Section {
        self.section_detailed(h, refine, false)
    }

    /// The section at `h`; loops measured on the exact curve where
    /// `measure`, else as polylines.
    fn section_detailed(&self, h: f64, refine: bool, measure: bool) -> Section {
        // The lowest height of the part is taken from above.
        let h_eff = if (h - self.z_range.0).abs() <= self.z_eps {
            h + 2.0 * self.z_eps
        } else {
            h
        };
        self.section_near(h, h_eff, refine, measure)
    }

    /// [`Self::trace`] a hair (twice the height tolerance) above the plane
    /// `h` where `side` is positive, below where negative, reported at
    /// `h`: at a summit's own height, from above, the summit is no loop
    /// (traced at the plane, the height tolerance makes a tiny loop round
    /// it); at a hollow's, from below.
    pub fn trace_beside(&self, h: f64, side: f64, refine: bool) -> Section {
        let h_eff = h + 2.0 * self.z_eps * side.signum();
        self.section_near(h, h_eff, refine, false)
    }

    /// The section traced at `h_eff` (where the plane `h` is taken),
    /// reported at `h`; a plane that leaves pieces open is tried a hair
    /// below and above.
    fn section_near(&self, h: f64, h_eff: f64, refine: bool, measure: bool) -> Section {
        let first = self.section_at(h, h_eff, refine, measure);
        if first.open_pieces.is_empty() {
            return first;
        }
        // A plane through an edge or a seam of the model can leave pieces
        // that do not close: look a hair below, then above (the result is
        // reported at h; the shift is far below the model's resolution).
        let step = PERTURB_STEPS * self.z_eps;
        for dz in [-step, step, -10.0 * step, 10.0 * step] {
            let s = self.section_at(h, h_eff + dz, refine, measure);
            if s.open_pieces.is_empty() && !s.loops.is_empty() {
                return s;
            }
        }
        first
    }

    /// The section traced at `h_eff`, reported at height `h`.
    fn section_at(&self, h: f64, h_eff: f64, refine: bool, measure: bool) -> Section {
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
            .filter_map(|pts| self.finish_loop(pts, h_eff, refine, measure))
            .collect();
        if !measure {
            self.measure_doubtful(&mut loops);
        }
        for l in &mut loops {
            for p in &mut l.points {
                p.xyz.z = h;
            }
        }
        // A loop that runs out along a curve and back on itself (two faces
        // whose shared edge lies in the plane, each tracing it) encloses
        // nothing: it is one open curve, met twice. Where the faces it
        // joins lie on both sides of the plane the surface crosses the
        // plane there and the curve is kept (once); where they all lie on
        // one side the plane only touches the part along that edge.
        let mut retraced = Vec::new();
        loops.retain(|l| match retraced_leg(l) {
            Some(leg) => {
                if self.straddles(&l.points, h_eff) {
                    retraced.push(leg);
                }
                false
            }
            None => true,
        });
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
        let mut open_pieces = Vec::new();
        // A piece running only along its face's edge, that closes into no
        // loop, is where the plane touches the part along that edge (a
        // tangential contact), not a gap.
        let on_edge = |p: &SectionPoint| self.on_face_edge(p);
        for (piece, gap) in open {
            if piece.iter().all(on_loops) {
                continue;
            }
            // Judged on the refined points: a piece between two boundary
            // crossings with no grid point between them is one chord whose
            // two ends are on the edge however far the curve leaves it.
            let mut points = self.refined(piece, h_eff, refine, false);
            if points.iter().all(on_edge) {
                continue;
            }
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
        let first_leg = open_pieces.len();
        for points in retraced {
            let (length, _) = self.measure(&points, false);
            open_pieces.push(OpenPiece {
                points,
                length,
                gap: f64::INFINITY,
            });
        }
        // Each retraced curve's gap: to the nearest other free end.
        let ends: Vec<(usize, DVec3)> = open_pieces
            .iter()
            .enumerate()
            .flat_map(|(k, p)| [(k, p.points[0].xyz), (k, p.points[p.points.len() - 1].xyz)])
            .collect();
        for k in first_leg..open_pieces.len() {
            let p = &open_pieces[k].points;
            let (a, b) = (p[0].xyz, p[p.len() - 1].xyz);
            let gap = ends
                .iter()
                .filter(|e| e.0 != k)
                .map(|e| (e.1 - a).length().min((e.1 - b).length()))
                .fold((a - b).length(), f64::min);
            open_pieces[k].gap = gap.max(f64::MIN_POSITIVE);
        }
        Section {
            z: h,
            loops,
            open_pieces,
            wide_joins,
        }
    }

    /// Loops measured as polylines whose measures leave open whether they
    /// run out and back on themselves or repeat another loop (the two
    /// tests that read them): measured on the exact curve instead, so
    /// those tests decide as on exactly measured loops. A polyline's
    /// area is off by about its chord tolerance times its length, its
    /// length by a small fraction ([`POLYLINE_DOUBT`]).
    fn measure_doubtful(&self, loops: &mut [SectionLoop]) {
        let tau = self.options.chord_tolerance;
        let close = |a: f64, b: f64| (a - b).abs() <= POLYLINE_DOUBT * a.abs().max(b.abs());
        let doubtful: Vec<bool> = (0..loops.len())
            .map(|i| {
                let l = &loops[i];
                l.area.abs()
                    <= RETRACED_AREA * l.length * l.length + POLYLINE_AREA_CHORDS * tau * l.length
                    || loops.iter().enumerate().any(|(j, o)| {
                        j != i && close(l.length, o.length) && close(l.area.abs(), o.area.abs())
                    })
            })
            .collect();
        for (l, _) in loops.iter_mut().zip(doubtful).filter(|x| x.1) {
            (l.length, l.area) = self.measure(&l.points, true);
        }
    }

    /// True when the faces of `pts` lie on both sides of `z = h` (each
    /// face judged by its whole height range).
    fn straddles(&self, pts: &[SectionPoint], h: f64) -> bool {
        let (mut above, mut below) = (false, false);
        for p in pts {
            let (lo, hi) = self.face_z_range(p.face);
            above |= hi > h + self.z_eps;
            below |= lo < h - self.z_eps;
        }
        above && below
    }
}
