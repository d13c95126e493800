//! The layer plan: the paper's greedy adaptive slicing ("the largest
//! layer thickness that will produce an error less than the specified
//! maximum", every candidate judged at the contour of its own mid-height),
//! with surface joins and horizontal faces as layer boundaries, gaps
//! filled exactly by sheet combinations where one exists, the paper's two
//! inflection procedures, and the uniform and square-edged baselines.

mod fill;
mod kept;
mod rulings;
mod verify;

use verify::{fill_actual, sum_up_actual};

use serde::Serialize;
use std::sync::Arc;
use trusurf_geometry::Model;

use crate::contour::{
    analyse_loop, curvature_at_height, side_votes, sides_from_votes, PointGeometry,
    DEFAULT_CREASE_ANGLE, KAPPA_ZERO,
};
use crate::exact::{
    exact_error, exact_error_with, ExactError, LayerRulings, PlaneSection, RulingAt, Scope,
};
use crate::measures::{
    cusp_height, in_plane_difference, limited_tilt, square_edge_cusp, tilted_ruling_errors,
};
use crate::placement::{place, resolve_crossings, Placement, CROSSING_MIN_STEP};
use crate::section::{HorizontalKind, HorizontalPoint, SectionLoop, SectionPoint, Sectioner};
use crate::stock::ThicknessDb;

/// Which error measure judges a layer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    /// Cusp height (eq 1).
    Cusp,
    /// In-plane difference at top and bottom (eqs 2-3).
    Inplane,
    /// In-plane where it is finite and `alpha` is at most `max_alpha`
    /// (radians), cusp where the normal is near vertical.
    Auto {
        /// Largest `|alpha|` judged in plane.
        max_alpha: f64,
    },
}

/// Default `auto` threshold in degrees: in plane up to 60 degrees.
pub const AUTO_MAX_ALPHA_DEG: f64 = 60.0;
/// Default `auto` threshold in radians.
pub const AUTO_MAX_ALPHA: f64 = AUTO_MAX_ALPHA_DEG * std::f64::consts::PI / 180.0;

/// The paper's procedures for layers that contain an inflection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Inflection {
    /// No adjustment.
    None,
    /// Halve the allowable error of such a layer.
    Halve,
    /// Judge such a layer by the largest of the curvatures at its bottom,
    /// middle and top.
    Max3,
    /// Judge every layer by its exact error (the prediction only screens
    /// and orders the candidates): the guaranteed tolerance.
    Exact,
}

/// Edge style of the layers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Edges {
    /// TruSurf's sloped edges along the rulings.
    Sloped,
    /// Conventional square edges (baseline: adaptive by the cusp `t |n_z|`,
    /// Dolenc & Makela, judged at the layer's bottom, middle and top). The
    /// walls are cut vertical through the contour at mid-height and judged
    /// by their cusp height (exactly so with [`Inflection::Exact`]).
    Square,
}

/// Everything that decides a plan.
#[derive(Clone, Debug, Serialize)]
pub struct PlanSettings {
    /// Maximum allowable error (mm).
    pub tolerance: f64,
    /// Error measure.
    pub measure: Measure,
    /// Sheets available.
    pub stock: ThicknessDb,
    /// Inflection procedure.
    pub inflection: Inflection,
    /// Edge style.
    pub edges: Edges,
    /// Constant layers of this thickness instead of adaptive ones.
    pub uniform: Option<f64>,
    /// Angle (radians) above which a junction is a crease.
    pub crease_angle: f64,
    /// Which contour points judge a layer: `None` for every exact point
    /// the tracer finds (its sampling grid's crossings), else the paper's
    /// user-chosen number per loop or spacing (junctions and creases kept).
    pub points: Option<ContourPoints>,
    /// Largest tilt (radians) of a ruling from the layer axis, where the
    /// machine cannot tilt its wire or tool as far as the surface slopes
    /// (a wire-EDM's taper, a 5-axis head's reach): steeper rulings are
    /// limited to it, no longer tangent to the surface, and predicted and
    /// measured so (`measures::tilted_ruling_errors`). `None`: the paper's
    /// rulings, along the surface's slope however flat.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_tilt: Option<f64>,
}

/// The user's choice of contour points.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ContourPoints {
    /// This many points per loop, evenly by length.
    PerLoop(usize),
    /// One point every this many mm.
    Spacing(f64),
}

impl PlanSettings {
    /// The error that judges each layer, as reports name it: `"exact"`
    /// for a plan by [`Inflection::Exact`], else `"predicted"`.
    pub fn judging_error(&self) -> &'static str {
        if self.inflection == Inflection::Exact {
            "exact"
        } else {
            "predicted"
        }
    }

    /// What a layer's prediction comes from, as reports name it: the
    /// paper's local circle (eqs 1-3) for sloped edges, the conventional
    /// cusp rule for square ones.
    pub fn prediction(&self) -> &'static str {
        match self.edges {
            Edges::Sloped => "local circle, eqs 1-3",
            Edges::Square => "cusp rule t |n_z|",
        }
    }

    /// Adaptive sloped layers with the given tolerance and stock.
    pub fn new(tolerance: f64, stock: ThicknessDb) -> Self {
        Self {
            tolerance,
            measure: Measure::Auto {
                max_alpha: AUTO_MAX_ALPHA,
            },
            stock,
            inflection: Inflection::None,
            edges: Edges::Sloped,
            uniform: None,
            crease_angle: DEFAULT_CREASE_ANGLE,
            points: None,
            max_tilt: None,
        }
    }
}

/// Why a layer has the thickness it has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LimitedBy {
    /// Every thicker sheet that fits predicts too much error.
    Tolerance,
    /// The thickest sheet was used.
    ThickestSheet,
    /// Thicker sheets do not fit below the next join or horizontal face
    /// (or would leave a gap no combination of sheets fills).
    Join,
    /// As `Join`, the next boundary being the top of the part.
    Top,
    /// Even the thinnest sheet that fits predicts too much error.
    ThinnestSheet,
    /// No combination of sheets fills the gap to the next boundary: this
    /// layer needs a sheet made to this thickness.
    Custom,
    /// Constant layers were asked for.
    Uniform,
    /// Chosen with the rest of its gap: the fewest layers within the
    /// tolerance that fill the gap between two boundaries exactly.
    Fill,
}

/// One layer of the plan.
#[derive(Clone, Debug, Serialize)]
pub struct Layer {
    /// 0 at the bottom.
    pub index: usize,
    /// Bottom height (mm).
    pub z_bottom: f64,
    /// Top height (mm).
    pub z_top: f64,
    /// Thickness (mm).
    pub thickness: f64,
    /// Sheet name from the stock, if it is a stock sheet.
    pub sheet: Option<String>,
    /// Largest predicted error over the contour points at mid-height (mm);
    /// `None` where it is unbounded (the layer plane misses the local
    /// circle, or a horizontal surface).
    pub predicted_error: Option<f64>,
    /// The exact error for the plan's measure (mm), when verified (or
    /// planned by the exact error); `None` otherwise or where unbounded.
    pub actual_error: Option<f64>,
    /// The exact in-plane difference (mm), when verified.
    pub actual_inplane: Option<f64>,
    /// The exact cusp height (mm), when verified.
    pub actual_cusp: Option<f64>,
    /// Where the exact error of the plan's measure is largest.
    pub worst_at: Option<RulingAt>,
    /// Most material in excess of the CAD surface, and most missing (mm),
    /// when verified.
    pub actual_outside: Option<f64>,
    /// Most material missing inside the CAD surface (mm), when verified.
    pub actual_inside: Option<f64>,
    /// The curvature changes sign within the layer at some contour point.
    pub inflection: bool,
    /// Why this thickness.
    pub limited_by: LimitedBy,
    /// Whether the error that judged the layer is within the tolerance
    /// that applied: the prediction, or with [`Inflection::Exact`] its
    /// exact error.
    pub within_tolerance: bool,
    /// Closed loops at mid-height.
    pub loops: usize,
    /// Contour points judged.
    pub points: usize,
    /// Crease points (judged by their neighbours, not by curvature).
    pub creases: usize,
    /// Largest gap (mm) of a contour piece at mid-height that could not be
    /// closed into a loop, if any.
    pub open_gap: Option<f64>,
    /// The contour pieces at mid-height that could not be closed into a
    /// loop (left out of the layer).
    pub open_pieces: Vec<OpenPieceAt>,
    /// Where two neighbouring rulings crossed between the layer's planes
    /// and were merged (when cut: [`Planner::cut`]).
    pub crossings: Vec<RulingAt>,
}

/// A layer as it will be cut.
#[derive(Clone, Debug)]
pub struct CutLayer {
    /// Its rulings, placed, spanning the layer's own planes.
    pub rulings: LayerRulings,
    /// The planes its exact error is measured at (the layer's own, or
    /// just inside where one holds a horizontal face or a summit).
    pub measured: (f64, f64),
    /// Where neighbouring rulings crossed and were merged.
    pub crossings: Vec<RulingAt>,
    /// What the placement could not settle (mm; 0 for [`Placement::Mid`]).
    pub placement_residual: f64,
}

/// Where a contour piece that does not close lies.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OpenPieceAt {
    /// First point `[x, y, z]` (mm).
    pub start: [f64; 3],
    /// Last point `[x, y, z]` (mm).
    pub end: [f64; 3],
    /// Length along the curve (mm).
    pub length: f64,
    /// Distance to the nearest other free end (mm); `None` when there is
    /// none.
    pub gap: Option<f64>,
}

/// Totals of a plan.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Number of layers.
    pub layers: usize,
    /// Largest predicted error of any layer (mm); `None` if unbounded.
    pub max_predicted_error: Option<f64>,
    /// Layers over the tolerance by the error that judged them (see
    /// [`Layer::within_tolerance`]).
    pub layers_over_tolerance: usize,
    /// Height built (mm).
    pub build_height: f64,
    /// Layers that need a sheet made to measure.
    pub custom_layers: usize,
    /// Layers whose mid-height contour left pieces that do not close.
    pub heights_with_open_pieces: usize,
    /// Largest exact error of any layer (mm), when verified; `None`
    /// otherwise or where unbounded.
    pub max_actual_error: Option<f64>,
    /// Layers whose exact error is over the tolerance, when verified.
    pub layers_over_tolerance_actual: Option<usize>,
}

/// A complete plan.
#[derive(Clone, Debug, Serialize)]
pub struct Plan {
    /// Layers bottom to top.
    pub layers: Vec<Layer>,
    /// Heights that had to be layer boundaries (part bottom and top,
    /// joins and horizontal faces).
    pub boundaries: Vec<f64>,
    /// Things the user should know.
    pub warnings: Vec<String>,
    /// Totals.
    pub summary: Summary,
    /// What the layers' `predicted_error` comes from, as reports name it
    /// ([`PlanSettings::prediction`]).
    pub prediction: &'static str,
}

/// What can stop a plan.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// Tolerance not a positive number.
    #[error("the tolerance must be a positive number of mm, not {0}")]
    Tolerance(f64),
    /// Uniform thickness not a positive number.
    #[error("the uniform layer thickness must be a number of mm of at least {min}, not {0}", min = crate::stock::MIN_SHEET)]
    Uniform(f64),
    /// More layers than a plan is made for.
    #[error("more than {MAX_LAYERS} layers would be needed (sheets too thin for this part?)")]
    TooManyLayers,
    /// The model has no height.
    #[error("the model has no extent along the build direction")]
    Flat,
    /// The model is taller than a plan is made for.
    #[error("the model is {0:.3e} mm tall; plans are made for parts up to {max} mm", max = MAX_BUILD_HEIGHT)]
    TooTall(f64),
    /// No closed contour where one is needed.
    #[error("no closed contour at z = {z:.6} mm (open surfaces?): {detail}")]
    NoContour {
        /// Height.
        z: f64,
        /// What was found.
        detail: String,
    },
}

/// Relative height spread (of the part's height) below which a boundary
/// edge is horizontal.
pub const FLAT_EDGE: f64 = 1e-9;
/// Relative distance (of the part's height) within which two horizontal
/// edges of one face are the two sides of a seam.
pub const SEAM_TWIN: f64 = 1e-6;
/// Heights closer than this (mm) are the same layer boundary.
pub const BOUNDARY_MERGE: f64 = 1e-6;
/// Most layers in one plan: a bound against a sheet list or a uniform
/// thickness far too thin for the part.
pub const MAX_LAYERS: usize = 1_000_000;
/// Tallest part planned (mm): 100 m, far past any stack of sheets, and a
/// bound on the exact-fill tables (one entry per quantum of height).
pub const MAX_BUILD_HEIGHT: f64 = 1e5;
/// Sheet combinations are matched to gaps in units of this (mm).
pub const FILL_QUANTUM: f64 = 1e-3;
/// Largest gap, in lattice steps of the sheet thicknesses' common divisor,
/// filled by the exhaustive fewest-layers search; longer gaps use the
/// paper's greedy choice with an exact-fill constraint.
pub const DP_MAX_STATES: u64 = 150;
/// Layers laid by the greedy fill that are taken up again, with the rest
/// of the gap, where the rest cannot be made within the tolerance.
pub const REFILL_LAYERS: usize = 4;
/// Layers taken up again, with the rest, before a gap ends in a layer made
/// to measure that is over the tolerance.
pub const CUSTOM_REFILL_LAYERS: usize = 8;
/// Sheets of one layer rejected before the greedy fill judges the next two
/// at a time, the second on another worker thread where one is idle: a
/// sheet judged beside one within the tolerance is work lost, and the pair
/// waits for it (after one rejection, `occ22470.igs` took 3.4% more
/// instructions on two threads; after two, none more).
pub const SPECULATE_AFTER: usize = 2;

/// Relative height step (of the layer's thickness) used to look just
/// inside a layer's bottom and top where the part is horizontal there.
pub const INSIDE_STEP: f64 = 1e-6;
/// Where a layer plane runs along a trimming edge, its exact section is
/// taken this many times [`Sectioner::boundary_band`] inside the layer
/// ([`Planner::inside_hair`]) ...
pub const INSIDE_BANDS: f64 = 4.0;
/// ... at most this share of the layer's thickness.
pub const INSIDE_MAX_SHARE: f64 = 0.25;
/// Where the section a hair inside a layer's flat plane does not close,
/// the depth is tried this many times deeper at a step
/// ([`Planner::inside_hair`]).
pub const INSIDE_DECADE: f64 = 10.0;
/// How far (a share of the distance from a crease's contour point to where
/// its tangent meets a layer plane) the edge's point in that plane's
/// section may lie from the tangent's end to be taken for it
/// (for a crease ruling's chord): the tangent leaves the edge by second-order
/// terms only.
pub const CHORD_REACH: f64 = 1.0;
/// When planning by the exact error, a candidate is screened out (not
/// measured) only where its predicted error is over this many times the
/// tolerance: the prediction may be pessimistic.
pub const EXACT_SCREEN_FACTOR: f64 = 2.0;
/// [`EXACT_SCREEN_FACTOR`] for square edges: their walls are cut through
/// the contour at mid-height, so their exact cusp is about half the
/// conventional rule `t |n_z|` (whose wall is at one of the layer's
/// planes) that screens them.
pub const SQUARE_EXACT_SCREEN_FACTOR: f64 = 2.0 * EXACT_SCREEN_FACTOR;

/// One layer of an exact gap fill: sheet index, height reached (quanta
/// from the gap's start) and its judgement.
type FillStep = (usize, u64, Judged);

/// The judgement of one candidate layer.
#[derive(Clone, Debug)]
struct Judged {
    /// The error that decides (the prediction, or the exact error when
    /// planning by it).
    error: f64,
    /// The predicted error.
    predicted: f64,
    /// The exact errors, when computed.
    exact: Option<ExactError>,
    inflection: bool,
    loops: usize,
    points: usize,
    creases: usize,
    /// Largest gap of a piece that could not be closed into a loop.
    open_gap: Option<f64>,
    /// The pieces that could not be closed.
    open: Vec<OpenPieceAt>,
    /// Where neighbouring rulings crossed (merged), when judged by the
    /// exact error on the layer as it will be cut.
    crossings: Vec<RulingAt>,
    /// Passed by the exact lower bound and then found over the tolerance
    /// by the measure of the layer: the bound missed its error.
    bound_missed: bool,
}

impl Judged {
    /// A candidate rejected by screening: `error` is its first point over
    /// the tolerance, a lower bound of its error.
    fn rejected(error: f64) -> Self {
        Self {
            error,
            predicted: error,
            exact: None,
            inflection: false,
            loops: 0,
            points: 0,
            creases: 0,
            open_gap: None,
            open: Vec::new(),
            crossings: Vec::new(),
            bound_missed: false,
        }
    }
}

/// The parts of an exact judgement, where there is one.
fn unzip3<A, B>(x: Option<(A, B, bool)>) -> (Option<A>, Option<B>, bool) {
    match x {
        Some((a, b, c)) => (Some(a), Some(b), c),
        None => (None, None, false),
    }
}

/// The analysed contour at one height.
struct Contour {
    points: Vec<PointGeometry>,
    /// How many of `points` each loop has, in order.
    per_loop: Vec<usize>,
    loops: usize,
    open_gap: Option<f64>,
    open: Vec<OpenPieceAt>,
}

/// Heights of horizontal edges (joins, horizontal faces) of the model and
/// its bottom and top.
pub fn boundary_heights(model: &Model, z_range: (f64, f64)) -> Vec<f64> {
    let mut hs = vec![z_range.0, z_range.1];
    hs.extend(flat_edge_heights(model, z_range));
    hs.sort_by(f64::total_cmp);
    hs.dedup_by(|a, b| (*a - *b).abs() <= BOUNDARY_MERGE);
    hs
}

/// Heights of the model's horizontal edges (joins, the rims of horizontal
/// faces), sorted.
fn flat_edge_heights(model: &Model, z_range: (f64, f64)) -> Vec<f64> {
    let size = (z_range.1 - z_range.0).abs().max(1.0);
    let flat = FLAT_EDGE * size;
    let mut hs = Vec::new();
    for f in &model.faces {
        let mut edges: Vec<(f64, trusurf_geometry::glam::DVec3)> = Vec::new();
        // (Seams inside a face are no boundary: `boundary` leaves them out.)
        for c in f.boundary().iter() {
            let (a, b) = c.domain();
            let pts: Vec<_> = (0..=16)
                .map(|i| c.point(a + (b - a) * i as f64 / 16.0))
                .collect();
            let (lo, hi) = pts
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                    (l.min(p.z), h.max(p.z))
                });
            let len: f64 = pts.windows(2).map(|w| (w[1] - w[0]).length()).sum();
            if hi - lo <= flat && len > flat {
                edges.push((0.5 * (lo + hi), pts[8]));
            }
        }
        // An edge met twice in one face's boundary is a seam, not a join.
        for (i, e) in edges.iter().enumerate() {
            let twin = edges.iter().enumerate().any(|(j, o)| {
                j != i && (o.0 - e.0).abs() <= flat && (o.1 - e.1).length() <= SEAM_TWIN * size
            });
            if !twin {
                hs.push(e.0);
            }
        }
    }
    hs.sort_by(f64::total_cmp);
    hs.dedup_by(|a, b| (*a - *b).abs() <= BOUNDARY_MERGE);
    hs.retain(|&h| h >= z_range.0 - BOUNDARY_MERGE && h <= z_range.1 + BOUNDARY_MERGE);
    hs
}

/// The planner.
pub struct Planner<'s, 'm> {
    sectioner: &'s Sectioner<'m>,
    settings: PlanSettings,
    /// Outward side of each face's natural normal, for screening and the
    /// exact error's signs.
    sides: std::sync::Arc<[f64]>,
    /// Heights where the part is horizontal somewhere, its joins and
    /// horizontal edges, and its bottom and top: a layer plane there is
    /// measured a hair inside the layer.
    flat_heights: Vec<f64>,
    /// Heights where a loop is born, dies or merges at a vertex or an
    /// edge's extreme (`crate::topology`): layer boundaries.
    topology_events: Vec<f64>,
    /// The vertices and edge extremes at the topology events, each with
    /// the face whose boundary it is on.
    vertex_points: Vec<(trusurf_geometry::glam::DVec3, usize)>,
    /// The heights of every vertex and edge extreme inside the part that is
    /// no layer boundary (a face's edge ending or turning there without the
    /// loops changing: a slot's top): where a layer that not even the
    /// thinnest sheet makes within the tolerance is split.
    inner_vertices: Vec<f64>,
    /// Heights where the part's only horizontal points are summits or
    /// hollows, with those points and the side (+1 above, -1 below, 0 for
    /// both) where none of them is: a layer plane there is measured at the
    /// summit's own height, where the exact section is the summit point
    /// (beside any loops the plane cuts elsewhere).
    summits: Vec<SummitPlane>,
    /// Between the critical heights, bottom to top: each gap's bottom and
    /// top and its number of closed loops (`crate::topology::Survey`), what
    /// a layer plane's section a hair inside the gap must show.
    gap_loops: Vec<(f64, f64, Option<usize>)>,
    /// The exact sections at the layer planes measured last (the
    /// candidates of one layer share its bottom plane, and a plane is the
    /// top of candidates of several layers below it), least recently used
    /// first, with the memory each holds.
    plane_sections: kept::Kept<f64, PlaneSection>,
    /// The analysed contours at the heights judged last (by height and
    /// whether refined to the chord tolerance): a candidate's middle is
    /// another's, and a layer laid is judged whole again.
    contours: kept::Kept<(f64, bool), Contour>,
    /// How far inside each layer plane at a flat height (plane, side,
    /// thickness) its section is taken ([`Planner::inside_hair`]), as
    /// found.
    hairs: std::sync::Mutex<Vec<([f64; 3], f64)>>,
}

/// A height where every horizontal point of the part is a summit or a
/// hollow ([`summit_planes`]).
struct SummitPlane {
    /// The height (of its first point).
    z: f64,
    /// The points, each once.
    points: Vec<SectionPoint>,
    /// Where the plane is traced: +1 a hair above (all summits), -1 below
    /// (all hollows), 0 at the plane (both).
    side: f64,
}

/// The heights at which every horizontal point of the part is a summit or
/// a hollow (none is a saddle or on a flat region there), each with its
/// points; heights within `merge` of one another are one.
fn summit_planes(points: &[HorizontalPoint], merge: f64) -> Vec<SummitPlane> {
    let mut sorted: Vec<&HorizontalPoint> = points.iter().collect();
    sorted.sort_by(|a, b| a.point.xyz.z.total_cmp(&b.point.xyz.z));
    let mut out = Vec::new();
    let mut k = 0;
    while k < sorted.len() {
        let z = sorted[k].point.xyz.z;
        let group: Vec<&HorizontalPoint> = sorted[k..]
            .iter()
            .take_while(|h| h.point.xyz.z - z <= merge)
            .copied()
            .collect();
        k += group.len();
        if group.iter().any(|h| h.kind == HorizontalKind::Other) {
            continue;
        }
        // (Points met twice, by faces sharing an edge or at a pole, stand
        // once.)
        let mut pts: Vec<SectionPoint> = Vec::new();
        for h in &group {
            if !pts.iter().any(|p| (p.xyz - h.point.xyz).length() <= merge) {
                pts.push(h.point);
            }
        }
        let summits = group.iter().all(|h| h.kind == HorizontalKind::Summit);
        let hollows = group.iter().all(|h| h.kind == HorizontalKind::Hollow);
        let side = if summits {
            1.0
        } else if hollows {
            -1.0
        } else {
            0.0
        };
        out.push(SummitPlane {
            z: pts[0].xyz.z,
            points: pts,
            side,
        });
    }
    out
}

/// The part's very top and bottom where only vertices or edge extremes
/// reach them (a cone's apex, a tilted cap's highest point: no horizontal
/// edge or face, ridge or saddle there), as planes whose section is those
/// points (beside the summits already among `summits` at that height);
/// with those points on every face whose boundary has them.
fn end_vertex_planes(
    sectioner: &Sectioner<'_>,
    horizontal: &[HorizontalPoint],
    summits: &[SummitPlane],
) -> (
    Vec<SummitPlane>,
    Vec<(trusurf_geometry::glam::DVec3, usize)>,
) {
    let model = sectioner.model();
    let (zmin, zmax) = sectioner.z_range();
    let near = |z: f64, h: f64| (z - h).abs() <= BOUNDARY_MERGE;
    let flat_edges = flat_edge_heights(model, (zmin, zmax));
    let vertices = crate::topology::candidate_points(sectioner);
    let opts = trusurf_geometry::ProjectOptions::default();
    let (mut out, mut on_faces) = (Vec::new(), Vec::new());
    for (z, side) in [(zmin, -1.0), (zmax, 1.0)] {
        let flat = flat_edges.iter().any(|&h| near(h, z))
            || horizontal
                .iter()
                .any(|h| h.kind == HorizontalKind::Other && near(h.point.xyz.z, z));
        if flat || summits.iter().any(|p| near(p.z, z)) {
            continue;
        }
        let mut points: Vec<SectionPoint> = Vec::new();
        for &(p, face) in vertices.iter().filter(|v| near(v.0.z, z)) {
            on_faces.push((p, face));
            if points
                .iter()
                .any(|q| (q.xyz - p).length() <= BOUNDARY_MERGE)
            {
                continue;
            }
            let pr = trusurf_geometry::closest_point(&model.faces[face].surface, p, &opts);
            points.push(SectionPoint {
                xyz: p,
                face,
                uv: trusurf_geometry::glam::DVec2::new(pr.u, pr.v),
                junction: false,
                alt: None,
            });
        }
        if !points.is_empty() {
            out.push(SummitPlane { z, points, side });
        }
    }
    (out, on_faces)
}

/// Makes `layers` stack without gaps: a gap between layer boundaries
/// thinner than half a fill quantum holds no layer (heights come in whole
/// quanta), so the layer below reaches up across it (the bearing, 0.03 mm
/// tall, left five such slivers of up to 0.5 um). A layer made to measure
/// takes its new thickness. Returns the layers stretched. (The first and
/// last layers keep the boundaries nearest the part's bottom and top,
/// within a quantum of them: occ22470's faces dip 15 nm below its base.)
fn close_slivers(layers: &mut [Layer]) -> Vec<usize> {
    let mut stretched = Vec::new();
    let sliver = |gap: f64| gap > 0.0 && gap <= FILL_QUANTUM;
    let stretch = |l: &mut Layer, z0: f64, z1: f64| {
        (l.z_bottom, l.z_top) = (z0, z1);
        if l.limited_by == LimitedBy::Custom || l.sheet.is_none() {
            l.thickness = z1 - z0;
        }
    };
    for k in 1..layers.len() {
        let above = layers[k].z_bottom;
        let below = &mut layers[k - 1];
        if sliver(above - below.z_top) {
            let bottom = below.z_bottom;
            stretch(below, bottom, above);
            stretched.push(k - 1);
        }
    }
    stretched
}

/// The layers of one gap between layer boundaries, with its warnings.
type FilledGap = (Vec<Layer>, Vec<String>);

/// A ruling end at a topology event's plane, off the section there by `d`,
/// is moved onto the event's vertex where that is within this many times
/// `d` of it (else onto the section's nearest point).
pub const VERTEX_SNAP_RATIO: f64 = 2.0;

/// Layer-plane sections kept by [`Planner`] per worker thread at least
/// (the gaps between layer boundaries are planned in parallel, each trying
/// its candidates from one bottom plane)...
const PLANE_SECTIONS_KEPT: usize = 4;
/// ... and more while they hold less memory than this (bytes): a plane
/// is met again as the top of candidates of the layers below it whose
/// sheets end there (the hammer's 0.2 mm layers in its gaps meet each
/// plane up to seven times, most of them 17 to 256 sections apart: kept
/// four a thread, 77% of the sections of its guaranteed plan's first
/// 100 s were traced again; kept within 64 MB, its plan takes 150 s
/// instead of 176 s on two cores, and 280 MB at most instead of 191 MB;
/// within 16 MB, 167 s; within 256 MB, 151 s and 626 MB).
const PLANE_SECTIONS_BYTES: usize = 64 << 20;
/// Analysed contours kept by [`Planner`] per worker thread at least, and
/// more while they hold less memory than [`CONTOURS_BYTES`]: a candidate's
/// middle is the middle of candidates of other layers, and each layer is
/// judged again when laid or verified (of the hammer's guaranteed plan's
/// contours, 65% of those through the grid's crossings and 62% of those
/// refined were traced again in its first 80 s; kept within 64 MB, the
/// plan takes 123 to 142 s instead of 157 to 162 s on two cores, and
/// 428 to 502 MB of memory at most instead of 281 MB).
const CONTOURS_KEPT: usize = 4;
/// See [`CONTOURS_KEPT`] (bytes).
const CONTOURS_BYTES: usize = 64 << 20;

impl<'s, 'm> Planner<'s, 'm> {
    /// A planner over a prepared model.
    pub fn new(sectioner: &'s Sectioner<'m>, settings: PlanSettings) -> Result<Self, PlanError> {
        if !(settings.tolerance > 0.0 && settings.tolerance.is_finite()) {
            return Err(PlanError::Tolerance(settings.tolerance));
        }
        if let Some(u) = settings.uniform {
            if !(u >= crate::stock::MIN_SHEET && u.is_finite()) {
                return Err(PlanError::Uniform(u));
            }
        }
        let (zmin, zmax) = sectioner.z_range();
        let mut flat_heights = sectioner.horizontal_heights();
        let horizontal = sectioner.horizontal_points();
        let mut summits = summit_planes(&horizontal, BOUNDARY_MERGE);
        let (ends, end_vertices) = end_vertex_planes(sectioner, &horizontal, &summits);
        summits.extend(ends);
        flat_heights.extend(boundary_heights(sectioner.model(), (zmin, zmax)));
        // One section per generic height serves the faces' sides and the
        // topology events.
        let survey = crate::topology::survey(sectioner, &flat_heights, BOUNDARY_MERGE, |sec| {
            side_votes(sectioner.model(), sec, settings.crease_angle)
        });
        let sides = sides_from_votes(
            sectioner,
            settings.crease_angle,
            survey.looks().flatten().copied(),
        );
        let (topology_events, mut vertex_points) = if settings.uniform.is_some() {
            (Vec::new(), Vec::new())
        } else {
            (survey.events(), survey.event_points())
        };
        // (A crease's chord ends on the part's top or bottom vertex too.)
        vertex_points.extend(end_vertices);
        let inner_vertices = survey.candidates();
        let gap_loops = survey.gap_loops();
        flat_heights.extend(&topology_events);
        Ok(Self {
            sectioner,
            settings,
            sides: sides.into(),
            flat_heights,
            topology_events,
            vertex_points,
            inner_vertices,
            summits,
            gap_loops,
            plane_sections: kept::Kept::new(PLANE_SECTIONS_KEPT, PLANE_SECTIONS_BYTES),
            contours: kept::Kept::new(CONTOURS_KEPT, CONTOURS_BYTES),
            hairs: std::sync::Mutex::new(Vec::new()),
        })
    }

    /// Per face, +1 where its natural normal points out of the solid, -1
    /// where it points in (decided from the loops of the sections, never
    /// from the parameterisation).
    pub fn face_sides(&self) -> &[f64] {
        &self.sides
    }

    /// Error of one contour point for a sloped layer of thickness `t`.
    fn point_error(&self, t: f64, alpha: f64, kappa: f64) -> f64 {
        // A curvature within rounding of zero (a plane or a cylinder's
        // straight direction, evaluated through a rational net) is zero: its
        // error is 0, not a number like 1e-60.
        let kappa = if kappa.abs() <= KAPPA_ZERO {
            0.0
        } else {
            kappa
        };
        match self.settings.measure {
            Measure::Cusp => self.predicted_cusp(t, alpha, kappa),
            Measure::Inplane => self.predicted_inplane(t, alpha, kappa),
            Measure::Auto { max_alpha } => {
                let e = self.predicted_inplane(t, alpha, kappa);
                if alpha.abs() <= max_alpha && e.is_finite() {
                    e
                } else {
                    self.predicted_cusp(t, alpha, kappa)
                }
            }
        }
    }

    /// The ruling's errors at a point of slope `alpha` where the machine's
    /// tilt limit keeps it from the surface's slope (in-plane difference
    /// at the top and bottom, cusp height); `None` where the ruling is the
    /// paper's tangent.
    fn tilt_limited(&self, t: f64, alpha: f64, kappa: f64) -> Option<(f64, f64, f64)> {
        let max = self.settings.max_tilt.filter(|m| alpha.abs() > *m)?;
        Some(tilted_ruling_errors(
            t,
            alpha,
            kappa,
            limited_tilt(alpha, max),
        ))
    }

    /// The predicted in-plane difference of a point (the larger of top and
    /// bottom: eqs 2 and 3, or the tilt-limited ruling's).
    fn predicted_inplane(&self, t: f64, alpha: f64, kappa: f64) -> f64 {
        let (a, b) = match self.tilt_limited(t, alpha, kappa) {
            Some((a, b, _)) => (a, b),
            None => in_plane_difference(t, alpha, kappa),
        };
        a.max(b)
    }

    /// The predicted cusp height of a point (eq 1, or the tilt-limited
    /// ruling's).
    fn predicted_cusp(&self, t: f64, alpha: f64, kappa: f64) -> f64 {
        match self.tilt_limited(t, alpha, kappa) {
            Some((_, _, c)) => c,
            None => cusp_height(t, alpha, kappa),
        }
    }

    /// Contour points of the loops at height `z`: every exact crossing of
    /// the tracer's grid (or the user's points).
    fn contour(&self, z: f64) -> Result<Arc<Contour>, PlanError> {
        self.contour_with(z, false)
    }

    /// Contour points at height `z`; with `refined`, the contour traced
    /// to the chord tolerance (the rulings the cutter follows: straight
    /// between them, within the chord tolerance of the section).
    fn contour_with(&self, z: f64, refined: bool) -> Result<Arc<Contour>, PlanError> {
        if let Some(c) = self.contours.get(&(z, refined)) {
            return Ok(c);
        }
        let c = Arc::new(self.contour_traced(z, refined)?);
        let bytes = c.points.len() * std::mem::size_of::<PointGeometry>();
        self.contours.put((z, refined), c.clone(), bytes);
        Ok(c)
    }

    /// [`Self::contour_with`], traced.
    fn contour_traced(&self, z: f64, refined: bool) -> Result<Contour, PlanError> {
        let sec = self.sectioner.trace(z, refined);
        let open_gap = (!sec.open_pieces.is_empty())
            .then(|| sec.open_pieces.iter().map(|p| p.gap).fold(0.0, f64::max));
        let open: Vec<OpenPieceAt> = sec
            .open_pieces
            .iter()
            .filter_map(|p| {
                Some(OpenPieceAt {
                    start: p.points.first()?.xyz.to_array(),
                    end: p.points.last()?.xyz.to_array(),
                    length: p.length,
                    gap: p.gap.is_finite().then_some(p.gap),
                })
            })
            .collect();
        // Pieces that do not close leave the layer to the loops that do; a
        // height where nothing closes is planned on nothing (reported).
        if sec.loops.is_empty() && open.is_empty() {
            return Err(PlanError::NoContour {
                z,
                detail: "nothing cut".into(),
            });
        }
        let model = self.sectioner.model();
        let mut points = Vec::new();
        let mut per_loop = Vec::new();
        let loops = sec.loops.len();
        for l in sec.loops {
            let l = match self.settings.points {
                None => l,
                Some(ContourPoints::PerLoop(n)) => self.sectioner.resample_loop(&l, Some(n), None),
                Some(ContourPoints::Spacing(mm)) => {
                    self.sectioner.resample_loop(&l, None, Some(mm))
                }
            };
            let analysed = analyse_loop(model, &l, self.settings.crease_angle);
            per_loop.push(analysed.len());
            // (The first loop's points moved, not copied: a refined loop
            // holds some tens of kilobytes of them.)
            if points.is_empty() {
                points = analysed;
            } else {
                points.extend(analysed);
            }
        }
        Ok(Contour {
            points,
            per_loop,
            loops,
            open_gap,
            open,
        })
    }

    /// Like [`Self::contour_with`], but a height within the join tolerance
    /// of the part's bottom or top may have no contour (a pole, a point).
    fn contour_near_ends(&self, z: f64, refined: bool) -> Result<Arc<Contour>, PlanError> {
        let (zmin, zmax) = self.sectioner.z_range();
        let band = self.sectioner.options().join_tolerance;
        match self.contour_with(z, refined) {
            Err(PlanError::NoContour { .. }) if z - zmin <= band || zmax - z <= band => {
                Ok(Arc::new(Contour {
                    points: Vec::new(),
                    per_loop: Vec::new(),
                    loops: 0,
                    open_gap: None,
                    open: Vec::new(),
                }))
            }
            r => r,
        }
    }

    /// The first exact grid crossing at height `z` whose error (from its
    /// derivatives and face) is over the tolerance: any one such point
    /// rejects a layer, since its error is the maximum over its points.
    fn screen(
        &self,
        z: f64,
        factor: f64,
        error: &dyn Fn(&trusurf_geometry::SurfaceDerivs, usize) -> Option<f64>,
    ) -> Option<f64> {
        let model = self.sectioner.model();
        let tol = factor * self.settings.tolerance;
        let mut over = None;
        self.sectioner.for_each_crossing(z, &mut |p| {
            let d = model.faces[p.face].surface.derivs(p.uv.x, p.uv.y);
            match error(&d, p.face) {
                Some(e) if e > tol => {
                    over = Some(e);
                    false
                }
                _ => true,
            }
        });
        over
    }

    /// Judges the layer `[z0, z0 + t]`; with `screen`, a layer is rejected
    /// at the first contour point over the tolerance (its error is then
    /// only a lower bound).
    fn judge(&self, z0: f64, t: f64, screen: bool) -> Result<Judged, PlanError> {
        self.judge_bounded(z0, t, screen, true)
    }

    /// [`Self::judge`]; where `bound` is false, a screened candidate is
    /// measured without the exact lower bound first (which only saves
    /// time where it rejects: the judgement is the same).
    fn judge_bounded(
        &self,
        z0: f64,
        t: f64,
        screen: bool,
        bound: bool,
    ) -> Result<Judged, PlanError> {
        let model = self.sectioner.model();
        let exact_mode = self.settings.inflection == Inflection::Exact;
        if self.settings.edges == Edges::Square {
            let levels = [z0 + INSIDE_STEP * t, z0 + 0.5 * t, z0 + t - INSIDE_STEP * t];
            // Screening first, as for sloped edges (by the exact error, a
            // candidate is screened out only far over: the walls are cut
            // through the contour at mid-height, about halving the rule).
            let factor = if exact_mode {
                SQUARE_EXACT_SCREEN_FACTOR
            } else {
                1.0
            };
            for &z in levels.iter().filter(|_| screen) {
                let over = self.screen(z, factor, &|d, _| {
                    d.natural_normal().map(|n| square_edge_cusp(t, n.z))
                });
                if let Some(error) = over {
                    return Ok(Judged::rejected(error));
                }
            }
            let mut error: f64 = 0.0;
            let (mut loops, mut points) = (0, 0);
            let mut open_gap: Option<f64> = None;
            let mut open = Vec::new();
            let mut mid = None;
            for (k, z) in levels.into_iter().enumerate() {
                let c = self.contour_near_ends(z, false)?;
                loops = loops.max(c.loops);
                points += c.points.len();
                open_gap = match (open_gap, c.open_gap) {
                    (Some(a), Some(b)) => Some(a.max(b)),
                    (a, b) => a.or(b),
                };
                for p in &c.points {
                    error = error.max(square_edge_cusp(t, p.normal.z));
                }
                if k == 1 {
                    open = c.open.clone();
                    mid = Some(c);
                }
            }
            let exact = match mid.filter(|_| exact_mode) {
                Some(c) => {
                    Some(self.exact_judgement(z0, t, &c.points, &c.per_loop, screen, bound)?)
                }
                None => None,
            };
            let (exact, crossings, bound_missed) = unzip3(exact);
            return Ok(Judged {
                bound_missed,
                error: exact.as_ref().map_or(error, |e| e.judged),
                predicted: error,
                exact,
                inflection: false,
                loops,
                points,
                creases: 0,
                open_gap,
                open,
                crossings: crossings.unwrap_or_default(),
            });
        }
        // Screening: any one point over the tolerance rejects the layer
        // (its error is the maximum over the points), before any chaining.
        let zm = z0 + 0.5 * t;
        // Screening looks at every grid crossing, so it applies only when
        // those are the points that judge the layer.
        let factor = if exact_mode { EXACT_SCREEN_FACTOR } else { 1.0 };
        if screen && self.settings.points.is_none() {
            let over = self.screen(zm, factor, &|d, face| {
                let n = d.natural_normal()? * self.sides[face];
                let c = trusurf_geometry::steepest_ascent(n)?;
                Some(self.point_error(t, n.z.clamp(-1.0, 1.0).asin(), d.normal_curvature(n, c)))
            });
            if let Some(error) = over {
                return Ok(Judged::rejected(error));
            }
        }
        let contour = self.contour(zm)?;
        let Contour {
            points: pts,
            per_loop,
            loops,
            open_gap,
            open,
        } = &*contour;
        let creases = pts.iter().filter(|p| p.crease).count();
        // Whether the layer holds an inflection: the curvature along the
        // cutting vector changing sign between its bottom, middle and top.
        let sign = |k: f64| {
            if k > KAPPA_ZERO {
                1
            } else if k < -KAPPA_ZERO {
                -1
            } else {
                0
            }
        };
        let curvatures = |p: &PointGeometry| {
            let km = p.kappa.unwrap_or(0.0);
            let kb = curvature_at_height(model, p, z0).unwrap_or(km);
            let kt = curvature_at_height(model, p, z0 + t).unwrap_or(km);
            [kb, km, kt]
        };
        let crosses = |k: [f64; 3]| {
            let s = k.map(sign);
            s.contains(&1) && s.contains(&-1)
        };
        // The curvatures at the bottom, middle and top of every point, once
        // (judged by the exact error, only a layer that may be laid needs
        // them: see below).
        let kappas: Option<Vec<[f64; 3]>> =
            (!exact_mode).then(|| pts.iter().filter(|p| !p.crease).map(curvatures).collect());
        let inflection = kappas.as_ref().map(|ks| ks.iter().any(|&k| crosses(k)));
        // The prediction: from the curvature at mid-height, or with
        // `max3` across an inflection the largest of the three.
        let max3 = self.settings.inflection == Inflection::Max3 && inflection == Some(true);
        let mut error: f64 = 0.0;
        for (i, p) in pts.iter().filter(|p| !p.crease).enumerate() {
            let k = match kappas.as_ref().filter(|_| max3) {
                Some(ks) => ks[i]
                    .into_iter()
                    .fold(0.0, |a: f64, b: f64| if b.abs() > a.abs() { b } else { a }),
                None => p.kappa.unwrap_or(0.0),
            };
            error = error.max(self.point_error(t, p.alpha, k));
        }
        // By the exact error: measured until it is known to be over the
        // tolerance (screened candidates are rejected by that lower bound).
        let exact = if exact_mode {
            Some(self.exact_judgement(z0, t, pts, per_loop, screen, bound)?)
        } else {
            None
        };
        // (A candidate the exact error rejects is never laid: its
        // inflection is not looked for.)
        let rejected = exact
            .as_ref()
            .is_some_and(|e| screen && e.0.judged > self.settings.tolerance);
        let inflection = inflection.unwrap_or_else(|| {
            !rejected
                && pts
                    .iter()
                    .filter(|p| !p.crease)
                    .any(|p| crosses(curvatures(p)))
        });
        let decisive = exact.as_ref().map_or(error, |e| e.0.judged);
        let (exact, crossings, bound_missed) = unzip3(exact);
        Ok(Judged {
            error: decisive,
            predicted: error,
            exact,
            inflection,
            loops: *loops,
            points: pts.len(),
            creases,
            open_gap: *open_gap,
            open: open.clone(),
            crossings: crossings.unwrap_or_default(),
            bound_missed,
        })
    }

    /// The exact error of the layer `[z0, z0 + t]` whose contour at
    /// mid-height (from the grid's crossings) is `pts`, and where its
    /// rulings crossed; with `screen`, measured only until it is known to
    /// be over the tolerance: first (with `bound`) on the rulings through
    /// `pts` alone (a lower bound of the error: over the tolerance, the
    /// layer is rejected at once), then on the rulings the cutter follows;
    /// with whether that bound passed a layer the measure then rejects.
    fn exact_judgement(
        &self,
        z0: f64,
        t: f64,
        pts: &[PointGeometry],
        per_loop: &[usize],
        screen: bool,
        bound: bool,
    ) -> Result<(ExactError, Vec<RulingAt>, bool), PlanError> {
        let limit = if screen {
            self.settings.tolerance
        } else {
            f64::INFINITY
        };
        let bounded = screen && bound;
        if bounded {
            let (lower, _) = self.exact_of(z0, t, pts, per_loop, limit, Scope::Rulings);
            if lower.judged > limit {
                return Ok((lower, Vec::new(), false));
            }
        }
        let (e, crossings) = self.exact_layer_within(z0, t, limit)?;
        let missed = bounded && e.judged > limit;
        Ok((e, crossings, missed))
    }

    /// The tolerance a judged layer must meet.
    fn allowed(&self, j: &Judged) -> f64 {
        if j.inflection && self.settings.inflection == Inflection::Halve {
            0.5 * self.settings.tolerance
        } else {
            self.settings.tolerance
        }
    }

    /// The layer `[z0, z1]` (heights as given, so layers stack exactly).
    fn layer(
        &self,
        z0: f64,
        z1: f64,
        sheet: Option<String>,
        limited_by: LimitedBy,
        j: &Judged,
    ) -> Layer {
        let mut l = Layer {
            index: 0,
            z_bottom: z0,
            z_top: z1,
            thickness: z1 - z0,
            sheet,
            predicted_error: j.predicted.is_finite().then_some(j.predicted),
            actual_error: None,
            actual_inplane: None,
            actual_cusp: None,
            worst_at: None,
            actual_outside: None,
            actual_inside: None,
            inflection: j.inflection,
            limited_by,
            within_tolerance: j.error <= self.allowed(j),
            loops: j.loops,
            points: j.points,
            creases: j.creases,
            open_gap: j.open_gap,
            open_pieces: j.open.clone(),
            crossings: j.crossings.clone(),
        };
        if let Some(e) = &j.exact {
            fill_actual(&mut l, e, j.error, e.judged_at);
        }
        l
    }

    /// A stock layer `[z, z1]` from sheet `i`.
    fn stock_layer(&self, z: f64, z1: f64, i: usize, lim: LimitedBy, j: &Judged) -> Layer {
        let sheet = &self.settings.stock.sheets()[i];
        let mut l = self.layer(z, z1, Some(sheet.name.clone()), lim, j);
        l.thickness = sheet.thickness;
        l
    }

    /// Builds the plan; `progress` is told the fraction of the height done.
    pub fn plan(&self, progress: &mut (dyn FnMut(f64) + Send)) -> Result<Plan, PlanError> {
        use rayon::prelude::*;
        let (zmin, zmax) = self.sectioner.z_range();
        if !(zmax - zmin > BOUNDARY_MERGE) {
            return Err(PlanError::Flat);
        }
        if !(zmax - zmin <= MAX_BUILD_HEIGHT) {
            return Err(PlanError::TooTall(zmax - zmin));
        }
        let thinnest = match self.settings.uniform {
            Some(u) => u,
            None => self
                .settings
                .stock
                .sheets()
                .iter()
                .map(|s| s.thickness)
                .fold(f64::INFINITY, f64::min),
        };
        if (zmax - zmin) / thinnest > MAX_LAYERS as f64 && self.settings.uniform.is_some() {
            return Err(PlanError::TooManyLayers);
        }
        let mut warnings = Vec::new();
        let mut layers = Vec::new();
        let boundaries = if self.settings.uniform.is_some() {
            vec![zmin, zmax]
        } else {
            let mut b = boundary_heights(self.sectioner.model(), (zmin, zmax));
            // Heights where the part is horizontal somewhere (a summit, a
            // saddle, a tangent edge): a ruling through such a point at a
            // layer's mid-height would be horizontal, so they are layer
            // boundaries too.
            b.extend(
                self.sectioner
                    .horizontal_heights()
                    .into_iter()
                    .filter(|&h| h > zmin && h < zmax),
            );
            // Heights where the section's topology changes at a vertex: a
            // layer across one would have rulings its planes lack.
            b.extend(&self.topology_events);
            b.sort_by(f64::total_cmp);
            b.dedup_by(|x, y| (*x - *y).abs() <= BOUNDARY_MERGE);
            b
        };
        if let Some(u) = self.settings.uniform {
            let mut z = zmin;
            while zmax - z > BOUNDARY_MERGE {
                let t = u.min(zmax - z);
                let j = self.judge(z, t, false)?;
                let lim = if t < u {
                    LimitedBy::Top
                } else {
                    LimitedBy::Uniform
                };
                let z1 = if t < u { zmax } else { z + t };
                layers.push(self.layer(z, z1, None, lim, &j));
                z = z1;
                progress((z - zmin) / (zmax - zmin));
            }
        } else {
            // Each gap between layer boundaries is filled on its own: in
            // parallel, joined in order (the first failing gap's error).
            let done = std::sync::Mutex::new((0.0, progress));
            let filled: Vec<Result<FilledGap, PlanError>> = boundaries
                .par_windows(2)
                .map(|w| {
                    let top_of_part = (w[1] - zmax).abs() <= BOUNDARY_MERGE;
                    let mut said = Vec::new();
                    let gap = self.fill_gap(w[0], w[1], top_of_part, &mut said);
                    if let Ok(mut d) = done.lock() {
                        d.0 += w[1] - w[0];
                        let share = d.0 / (zmax - zmin);
                        (d.1)(share);
                    }
                    gap.map(|l| (l, said))
                })
                .collect();
            for gap in filled {
                let (l, said) = gap?;
                layers.extend(l);
                warnings.extend(said);
            }
        }
        // (A layer stretched across a sliver is judged again as it is.)
        for k in close_slivers(&mut layers) {
            let l = &layers[k];
            let j = self.judge(l.z_bottom, l.z_top - l.z_bottom, false)?;
            let mut judged = self.layer(l.z_bottom, l.z_top, l.sheet.clone(), l.limited_by, &j);
            judged.thickness = l.thickness;
            layers[k] = judged;
        }
        for (k, l) in layers.iter_mut().enumerate() {
            l.index = k;
            if let Some(g) = l.open_gap {
                let zm = 0.5 * (l.z_bottom + l.z_top);
                warnings.push(format!(
                    "layer {k}: at z {zm:.4} mm {} contour piece(s) could not be closed into a loop (largest gap {g:.3e} mm); left out",
                    l.open_pieces.len().max(1)
                ));
            }
        }
        if !layers.is_empty() && layers.iter().all(|l| l.loops == 0) {
            let gap = layers.iter().filter_map(|l| l.open_gap).fold(0.0, f64::max);
            return Err(PlanError::NoContour {
                z: 0.5 * (zmin + zmax),
                detail: format!(
                    "no height closes into a loop: an open model (largest gap between piece ends {gap:.3e} mm)"
                ),
            });
        }
        let over = layers.iter().filter(|l| !l.within_tolerance).count();
        if over > 0 {
            warnings.push(format!(
                "{over} layer(s) over the tolerance by their {} error (see limited_by)",
                self.settings.judging_error()
            ));
        }
        let max_err = layers
            .iter()
            .map(|l| l.predicted_error)
            .try_fold(0.0f64, |m, e| e.map(|e| m.max(e)));
        let summary = Summary {
            layers: layers.len(),
            max_predicted_error: max_err,
            layers_over_tolerance: over,
            build_height: layers.last().map_or(0.0, |l| l.z_top)
                - layers.first().map_or(0.0, |l| l.z_bottom),
            custom_layers: layers
                .iter()
                .filter(|l| l.limited_by == LimitedBy::Custom)
                .count(),
            heights_with_open_pieces: layers
                .iter()
                .filter(|l| !l.open_pieces.is_empty() || l.open_gap.is_some())
                .count(),
            max_actual_error: None,
            layers_over_tolerance_actual: None,
        };
        let exact_mode = self.settings.inflection == Inflection::Exact;
        let mut plan = Plan {
            layers,
            boundaries,
            warnings,
            summary,
            prediction: self.settings.prediction(),
        };
        if exact_mode {
            sum_up_actual(&mut plan, self.settings.tolerance);
        }
        Ok(plan)
    }
}

fn fmt_err(e: f64) -> String {
    if e.is_finite() {
        format!("{e:.4} mm")
    } else {
        "unbounded".into()
    }
}
