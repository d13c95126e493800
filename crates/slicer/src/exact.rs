//! The exact error of a layer (DESIGN.md "Exact error", the paper's
//! "further work"), measured on the layered part as it will be cut rather
//! than predicted from a local circle:
//!
//! - **in-plane difference**: at the layer's bottom and top planes, the
//!   two-sided Hausdorff distance, within the plane, between the exact CAD
//!   section there and the layer's boundary there (the ruling end points
//!   joined in loop order, as the cutter cuts them);
//! - **cusp height**: the largest distance from the layer's sloped boundary
//!   (the rulings and the ruled strips between neighbours) to the CAD
//!   surface, by closest-point projection.
//!
//! Every distance is to the exact curve or surface: candidates come from
//! the traced polylines, and each local maximum is refined by a
//! golden-section search on the exact geometry (Newton's method onto the
//! section curve or the surface at every step).

use glam::{DVec2, DVec3};
use serde::Serialize;

use crate::contour::PointGeometry;
use crate::section::{segment_face, Section, SectionPoint, Sectioner, FOOT_STEP};
use crate::segment_index::SegmentIndex;

/// Relative slack by which a foot on the surface may be farther from a
/// ruling's point than the ruling's own contour point before it is taken
/// for a lost local minimum (rounding only: the contour point bounds the
/// distance exactly).
pub const FOOT_REACH_SLACK: f64 = 1e-9;
/// Evaluations at most refining one local maximum of a distance (forty
/// golden sections shrink a bracket 1e8-fold; Brent's parabolas take a
/// handful on a smooth peak).
pub const REFINE_STEPS: usize = 40;
/// Width (a share of the refined parameter's unit span: an edge, a strip)
/// to which a local maximum of a distance is bracketed: at a peak the
/// distance is flat to second order, so its value is then exact to far
/// below [`PEAK_RESOLUTION`].
pub const PEAK_PARAMETER: f64 = 1e-9;
/// Half-width (a fraction of an edge) of the bracket about the modelled
/// peak of an edge's distance in which it is refined.
pub const PEAK_BRACKET: f64 = 0.5;
/// Half-width (a fraction of the ruling) of the bracket about a ruling's
/// largest sample inside it (a quarter point of [`RULING_SAMPLES`]) in
/// which its peak is refined: from the sample to the nearer end and to
/// the middle.
pub const RULING_BRACKET: f64 = 0.25;
/// Share of the chord tolerance by which a modelled peak of a distance
/// must rise above what is already measured to be refined: the exact
/// errors are reported to this resolution (1e-9 mm at the default chord
/// tolerance), below what Newton's method leaves of a foot.
pub const PEAK_RESOLUTION: f64 = 1e-6;
/// Distance from a curve, as a share of an edge's length, below which the
/// direction from a point's foot gives no slope for the edge's model (the
/// edge's middle is measured instead).
pub const SLOPE_FLOOR: f64 = 1e-6;
/// Where along each ruling (a fraction of its length, bottom to top) it is
/// measured against the surface before the largest is refined: its ends
/// and its quarter points (its middle is the contour point, on the
/// surface). The strip to the next ruling is measured at its two ends.
pub const RULING_SAMPLES: [f64; 4] = [0.0, 0.25, 0.75, 1.0];
/// Least share of the distance a ruling's contour point's curvature
/// predicts at its ends for the ruling to count as lying like a tangent
/// line there ([`RulingProbe`]'s quarter points are then skipped).
pub const QUADRATIC_SHARE: f64 = 0.5;
/// Fraction of a parameter range within which a closest point counts as
/// on the surface's domain edge (where a neighbouring face may be nearer).
pub const EDGE_FOOT: f64 = 1e-9;
/// A neighbouring face's normal is oriented by the contour point's outward
/// normal where the two agree at least this well (cosine); else the
/// distance takes the side of the contour point's own face.
pub const ORIENTING_COSINE: f64 = 0.5;
/// A face whose normal is this close to vertical (cosine) is horizontal
/// where a distance lands on it.
pub const HORIZONTAL_FACE_COSINE: f64 = 1.0 - 1e-9;
/// Smallest vertical component of a cutting vector for a ruling to reach
/// the layer's planes (a horizontal ruling has no ends there).
pub const MIN_CUTTING_Z: f64 = 1e-9;

/// A place on a layer's boundary, by its ruling: where the largest exact
/// error is, or where two rulings crossed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RulingAt {
    /// Loop of the layer's mid-height contour.
    pub contour_loop: usize,
    /// Index of the contour point (ruling) in that loop.
    pub point: usize,
    /// The point of the layered part's boundary where it is (mm).
    pub xyz: [f64; 3],
}

/// The exact errors of one layer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ExactError {
    /// The largest in-plane difference where the rulings are judged in
    /// plane, and the largest cusp height where they are judged by the
    /// cusp ([`LayerRulings::by_cusp`]): the error of the layer's measure.
    pub judged: f64,
    /// Where it is.
    pub judged_at: Option<RulingAt>,
    /// Largest in-plane difference over the bottom and top planes (mm);
    /// infinite where a ruling is horizontal.
    pub inplane: f64,
    /// Where it is.
    pub inplane_at: Option<RulingAt>,
    /// Largest distance from the rulings and ruled strips to the surface
    /// (mm).
    pub cusp: f64,
    /// Where it is.
    pub cusp_at: Option<RulingAt>,
    /// The in-plane difference at the rulings alone: the largest distance
    /// of a ruling's end from the CAD section (mm). The rest of
    /// [`Self::inplane`] is the chords between neighbouring rulings, at
    /// most about the section's chord tolerance.
    pub inplane_rulings: f64,
    /// The cusp height on the rulings alone (mm); the rest of
    /// [`Self::cusp`] is the strips between them.
    pub cusp_rulings: f64,
    /// Most material in excess (largest signed distance outside the CAD
    /// surface, mm; 0 when the layer is nowhere outside).
    pub outside: f64,
    /// Most material missing (largest distance inside the CAD surface, mm;
    /// 0 when the layer is nowhere inside).
    pub inside: f64,
}

/// How much of a layer's boundary is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scope {
    /// Everything: ruling ends, the chords and strips between them, and
    /// the CAD section against them.
    Full,
    /// The ruling ends against the CAD section and the rulings against
    /// the surface alone: a lower bound of the full error, cheap enough to
    /// reject a layer.
    Rulings,
}

/// A layer's rulings: the contour at its cut height, loop by loop, and the
/// heights it spans.
#[derive(Clone, Debug)]
pub struct LayerRulings {
    /// The analysed contour points of each loop at the cut height.
    pub loops: Vec<Vec<PointGeometry>>,
    /// Height of the contour the rulings pass through.
    pub z_cut: f64,
    /// Bottom of the layer.
    pub z_bottom: f64,
    /// Top of the layer.
    pub z_top: f64,
    /// For each ruling of each loop, whether the layer's measure judges
    /// it by the cusp height (else by the in-plane difference).
    pub by_cusp: Vec<Vec<bool>>,
    /// For each ruling of each loop, how far it is moved horizontally
    /// along the horizontal part of its outward normal (mm, positive
    /// outwards; 0 for the paper's placement, touching the surface at
    /// mid-height): the material tolerance (`crate::placement`).
    pub shift: Vec<Vec<f64>>,
    /// Per face, +1 where its natural normal points out of the solid, -1
    /// where it points in (the planner's); empty where not known. A
    /// distance to another face than the contour point's, whose normal
    /// cannot be oriented by the contour point's, takes its side from it.
    pub face_sides: std::sync::Arc<[f64]>,
}

impl LayerRulings {
    /// Rulings through the contour points `loops` at `z_cut`, unmoved,
    /// spanning `z_bottom..z_top`.
    pub fn new(
        loops: Vec<Vec<PointGeometry>>,
        by_cusp: Vec<Vec<bool>>,
        z_cut: f64,
        (z_bottom, z_top): (f64, f64),
    ) -> Self {
        let shift = loops.iter().map(|l| vec![0.0; l.len()]).collect();
        Self {
            loops,
            z_cut,
            z_bottom,
            z_top,
            by_cusp,
            shift,
            face_sides: std::sync::Arc::from([]),
        }
    }

    /// The rulings with the faces' sides known (see [`Self::face_sides`]).
    pub fn with_face_sides(mut self, sides: std::sync::Arc<[f64]>) -> Self {
        self.face_sides = sides;
        self
    }

    /// The unit horizontal direction ruling `g` is moved along (the
    /// horizontal part of its outward normal; zero where the normal is
    /// vertical).
    pub fn shift_direction(g: &PointGeometry) -> DVec3 {
        g.normal.truncate().normalize_or_zero().extend(0.0)
    }

    /// Where ruling `k` of loop `li` meets the plane `z`: `None` for a
    /// horizontal one.
    pub fn end_at(&self, li: usize, k: usize, z: f64) -> Option<DVec3> {
        let g = &self.loops[li][k];
        let origin = match self.shift[li][k] {
            0.0 => g.at.xyz,
            shift => g.at.xyz + shift * Self::shift_direction(g),
        };
        (g.cutting.z > MIN_CUTTING_Z).then(|| origin + g.cutting * ((z - self.z_cut) / g.cutting.z))
    }

    /// Ruling `k` of loop `li` as (bottom end, top end), on the layer's
    /// planes.
    pub fn ends(&self, li: usize, k: usize) -> Option<(DVec3, DVec3)> {
        Some((
            self.end_at(li, k, self.z_bottom)?,
            self.end_at(li, k, self.z_top)?,
        ))
    }

    /// Each ruling's tilt from the layer axis (radians), loop by loop: the
    /// angle a machine's wire or tool must reach to cut it (a horizontal
    /// ruling, which has no ends, left out).
    pub fn tilts(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.loops.len())
            .flat_map(move |li| (0..self.loops[li].len()).filter_map(move |k| self.ends(li, k)))
            .filter_map(|(b, t)| (t - b).try_normalize())
            .map(|axis| axis.z.abs().min(1.0).acos())
    }

    /// Removes ruling `k` of loop `li`.
    pub fn remove(&mut self, li: usize, k: usize) {
        self.loops[li].remove(k);
        self.by_cusp[li].remove(k);
        self.shift[li].remove(k);
    }
}

/// The items by their `key`, largest first, and where keys tie in their
/// own order (as a stable sort gives them), ordered only as far as they
/// are taken: a loop that stops once the rest cannot matter pays for a
/// heap (linear) and the items it takes, not for sorting them all.
fn largest_first<T>(items: Vec<T>, key: impl Fn(&T) -> f64) -> impl Iterator<Item = T> {
    struct Keyed<T>(f64, std::cmp::Reverse<usize>, T);
    impl<T> Ord for Keyed<T> {
        fn cmp(&self, other: &Self) -> std::cmp::Ordering {
            self.0.total_cmp(&other.0).then(self.1.cmp(&other.1))
        }
    }
    impl<T> PartialOrd for Keyed<T> {
        fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(other))
        }
    }
    impl<T> PartialEq for Keyed<T> {
        fn eq(&self, other: &Self) -> bool {
            self.cmp(other).is_eq()
        }
    }
    impl<T> Eq for Keyed<T> {}
    let mut heap: std::collections::BinaryHeap<Keyed<T>> = items
        .into_iter()
        .enumerate()
        .map(|(i, x)| Keyed(key(&x), std::cmp::Reverse(i), x))
        .collect();
    std::iter::from_fn(move || heap.pop().map(|k| k.2))
}

/// The peak of the parabola through `(0, a)`, `(1/2, m)`, `(1, b)` where
/// it lies strictly inside and above both ends: `(value, t)`; `None`
/// otherwise (the largest value is at an end).
fn parabola_peak(a: f64, m: f64, b: f64) -> Option<(f64, f64)> {
    // f(t) = a + p t + q t^2 with f(1/2) = m, f(1) = b.
    let q = 2.0 * (a + b) - 4.0 * m;
    let p = b - a - q;
    if !(q < 0.0) {
        return None;
    }
    let t = -p / (2.0 * q);
    (t > 0.0 && t < 1.0).then_some((a + p * t + q * t * t, t))
}

/// The interior local maximum of the cubic with values `f0`, `f1` and
/// slopes `g0`, `g1` at 0 and 1 (Hermite's), where it lies above both
/// ends: `(value, t)`; `None` otherwise (the largest value is at an end).
fn hermite_peak(f0: f64, g0: f64, f1: f64, g1: f64) -> Option<(f64, f64)> {
    // H(t) = f0 + g0 t + c2 t^2 + c3 t^3.
    let c2 = 3.0 * (f1 - f0) - 2.0 * g0 - g1;
    let c3 = 2.0 * (f0 - f1) + g0 + g1;
    let h = |t: f64| f0 + t * (g0 + t * (c2 + t * c3));
    // H'(t) = g0 + 2 c2 t + 3 c3 t^2 = 0 where H'' = 2 c2 + 6 c3 t < 0.
    let (qa, qb, qc) = (3.0 * c3, 2.0 * c2, g0);
    let roots: [Option<f64>; 2] = if qa.abs() <= f64::EPSILON * (qb.abs() + qc.abs()) {
        [(qb != 0.0).then(|| -qc / qb), None]
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            [None, None]
        } else {
            // (The root of larger magnitude first, the other from their
            // product, against cancellation.)
            let q = -0.5 * (qb + disc.sqrt().copysign(qb));
            [Some(q / qa), (q != 0.0).then(|| qc / q)]
        }
    };
    roots
        .into_iter()
        .flatten()
        .filter(|&t| t > 0.0 && t < 1.0 && 2.0 * c2 + 6.0 * c3 * t < 0.0)
        .map(|t| (h(t), t))
        .filter(|&(v, _)| v > f0 && v > f1)
        .max_by(|x, y| x.0.total_cmp(&y.0))
}

/// A point's distance from a curve: its value, and the unit vector from
/// its foot where the foot is an exact point of the curve (the distance's
/// gradient there).
#[derive(Clone, Copy, Debug)]
struct Distance {
    value: f64,
    from_foot: Option<DVec2>,
}

impl Distance {
    /// The distance `d` of `q` from the curve's point `foot`.
    fn to_point(q: DVec2, foot: DVec2, d: f64) -> Self {
        Self {
            value: d,
            from_foot: (d > 0.0).then(|| (q - foot) / d),
        }
    }

    /// A distance known without its foot.
    fn bound(d: f64) -> Self {
        Self {
            value: d,
            from_foot: None,
        }
    }

    /// The rate of change of the distance along the displacement `e`,
    /// where it is known well: the foot known and the point farther from
    /// the curve than [`SLOPE_FLOOR`] of `e` (closer, the direction from
    /// the foot is rounding).
    fn slope_along(&self, e: DVec2) -> Option<f64> {
        self.from_foot
            .filter(|_| self.value > SLOPE_FLOOR * e.length())
            .map(|u| u.dot(e))
    }
}

/// How a local maximum of a distance is refined.
#[derive(Clone, Copy, Debug, PartialEq)]
enum PeakSearch {
    /// Brent's search from the modelled peak: for distances from the
    /// exact sections, whose feet are the nearest points found through
    /// the section's segment grid (a smooth function but at kinks).
    Brent,
    /// Golden sections over the whole bracket: for distances from the
    /// surface, whose Newton feet can jump to a far local minimum on a
    /// long, nearly horizontal ruling (where the contour point's own
    /// distance is a weak bound); Brent's steps land on such jumps where
    /// the golden sections' do not (the twisted loft's layer at z =
    /// 150.201 read 2.94 mm at a point lying on the part). They stop
    /// once the best point and its neighbours in the bracket, at the
    /// steeper of their slopes, cannot hide a rise above `resolution`.
    Golden {
        /// The resolution (mm) to which the peak is wanted.
        resolution: f64,
        /// Where only a peak above a value is wanted, and how steeply the
        /// distance can rise (the searched segment's length: a distance
        /// is 1-Lipschitz in space).
        ceiling: Option<trusurf_geometry::numeric::Ceiling>,
    },
}

/// The maximum of `f` on `[0, 1]` near `t0` on the bracket
/// `[t0 - w, t0 + w]` clipped to `[0, 1]`: `(t, f(t))`.
fn refine_max(
    f: &dyn Fn(f64) -> Option<f64>,
    t0: f64,
    w: f64,
    search: PeakSearch,
) -> Option<(f64, f64)> {
    let (a, b) = ((t0 - w).max(0.0), (t0 + w).min(1.0));
    let value = |t: f64| f(t).unwrap_or(f64::NEG_INFINITY);
    let (t, v) = match search {
        PeakSearch::Brent => {
            trusurf_geometry::numeric::brent_max(value, a, b, t0, PEAK_PARAMETER, REFINE_STEPS)
        }
        PeakSearch::Golden {
            resolution,
            ceiling,
        } => trusurf_geometry::numeric::golden_section_max_capped(
            value,
            a,
            b,
            REFINE_STEPS,
            resolution,
            ceiling,
        ),
    };
    v.is_finite().then_some((t, v))
}

/// The layer's boundary at height `z`: each loop's ruling ends in order,
/// with their loop and point indices. `None` when a ruling is horizontal.
fn ruling_polygons(r: &LayerRulings, z: f64) -> Option<Vec<Vec<(DVec3, usize)>>> {
    // (Each loop made at its size: collected through `Option`, a vector
    // is grown from nothing by doubling.)
    let mut polys = Vec::with_capacity(r.loops.len());
    for (li, l) in r.loops.iter().enumerate() {
        let mut poly = Vec::with_capacity(l.len());
        for k in 0..l.len() {
            poly.push((r.end_at(li, k, z)?, k));
        }
        polys.push(poly);
    }
    Some(polys)
}

/// The largest of some distances, and where.
#[derive(Clone, Copy)]
struct PlaneError {
    value: f64,
    at: Option<RulingAt>,
}

impl PlaneError {
    const NONE: Self = Self {
        value: 0.0,
        at: None,
    };
    const UNBOUNDED: Self = Self {
        value: f64::INFINITY,
        at: None,
    };
    fn consider(&mut self, d: f64, at: RulingAt) {
        if d > self.value {
            *self = Self {
                value: d,
                at: Some(at),
            };
        }
    }
}

/// The exact CAD section at a layer plane, with its polylines indexed for
/// nearest-point queries (made once, shared by the layers and candidates
/// that meet at the plane).
pub struct PlaneSection {
    /// The section.
    pub section: Section,
    pub(crate) index: SegmentIndex,
}

impl PlaneSection {
    /// `section` indexed.
    pub fn new(section: Section) -> Self {
        let xy: Vec<Vec<DVec2>> = section
            .loops
            .iter()
            .map(|l| l.points.iter().map(|p| p.xyz.truncate()).collect())
            .collect();
        Self {
            index: SegmentIndex::of_closed_loops(&xy),
            section,
        }
    }

    /// The memory it holds (bytes, about): its points and their index.
    pub fn heap_bytes(&self) -> usize {
        let points = self
            .section
            .loops
            .iter()
            .map(|l| l.points.len())
            .sum::<usize>()
            + self
                .section
                .open_pieces
                .iter()
                .map(|p| p.points.len())
                .sum::<usize>();
        points * std::mem::size_of::<SectionPoint>() + self.index.heap_bytes()
    }
}

/// The exact in-plane difference at plane `z` between the CAD section
/// `plane` (exact, traced at `z`) and the layer's boundary there.
/// Returns the largest over all rulings, over those judged in plane, and
/// at the ruling ends alone.
fn inplane_at(
    sectioner: &Sectioner<'_>,
    r: &LayerRulings,
    plane: &PlaneSection,
    z: f64,
    limit: f64,
    scope: Scope,
    ends: &mut Vec<Vec<f64>>,
) -> (PlaneError, PlaneError, f64) {
    let Some(polys) = ruling_polygons(r, z) else {
        return (PlaneError::UNBOUNDED, PlaneError::UNBOUNDED, f64::INFINITY);
    };
    let mut at_rulings = 0.0f64;
    let cad: Vec<&[SectionPoint]> = plane
        .section
        .loops
        .iter()
        .map(|l| l.points.as_slice())
        .collect();
    let (mut best, mut judged) = (PlaneError::NONE, PlaneError::NONE);
    let in_plane = |li: usize, k: usize| !r.by_cusp[li][k];
    let cad_index = &plane.index;
    let no_poly = polys.iter().all(|l| l.is_empty());
    if cad_index.segments.is_empty() || no_poly {
        // Nothing to compare with: the whole other side is the error.
        let e = if cad_index.segments.is_empty() == no_poly {
            PlaneError::NONE
        } else {
            PlaneError::UNBOUNDED
        };
        return (e, e, e.value);
    }
    // Distance from a point of the plane to the exact CAD section, from
    // its nearest polyline segment `k` (at distance `d_poly`, foot at `t`
    // along it): Newton's method on the exact curve from the foot.
    let cad_distance = |q: DVec2, d_poly: f64, k: usize, t: f64| -> Option<Distance> {
        let (a, b, li, i) = cad_index.segments[k];
        let l = cad[li];
        let n = l.len();
        if n == 1 {
            // A summit's point: the distance is to the point itself.
            return Some(Distance::to_point(q, a, d_poly));
        }
        let chord = sectioner.options().chord_tolerance;
        if d_poly <= (b - a).length() {
            // Near the curve against its own polyline's spacing: Newton's
            // method along the curve from the polyline's foot (its
            // parameters interpolated on the face the segment runs on,
            // else the nearer end).
            let (pa, pb) = (&l[i], &l[(i + 1) % n]);
            let on_face =
                segment_face(pa, pb).and_then(|f| pa.params_with(pb, f).map(|uv| (f, uv)));
            let from = match on_face {
                Some((face, (ua, ub))) => SectionPoint {
                    face,
                    uv: ua.lerp(ub, t),
                    ..*pa
                },
                _ if t < 0.5 => *pa,
                _ => *pb,
            };
            // The foot must stay by the polyline's foot (else the
            // polyline's own distance stands, off by at most what its
            // chords miss).
            let poly_foot = a.lerp(b, t);
            let newton = |from: &SectionPoint| {
                let foot = sectioner.nearest_on_section(from, q).xyz.truncate();
                let d = (foot - q).length();
                (d.is_finite() && (foot - poly_foot).length() <= (b - a).length())
                    .then(|| Distance::to_point(q, foot, d))
            };
            // The exact curve is within the chord tolerance of its chords.
            let plausible = |d: &Distance| (d.value - d_poly).abs() <= chord;
            let mut d = newton(&from);
            if !d.as_ref().is_some_and(plausible) {
                // Off this face's piece: the foot may lie across the
                // junction at the nearer end, on the other face.
                let end = if t < 0.5 { pa } else { pb };
                if let Some((face, uv)) = end.alt.filter(|_| end.junction) {
                    let across = newton(&SectionPoint { face, uv, ..*end });
                    if across.as_ref().is_some_and(plausible) {
                        d = across;
                    }
                }
            }
            // The segment's ends are points of the exact curve.
            let (ea, eb) = (pa.xyz.truncate(), pb.xyz.truncate());
            let end = [ea, eb]
                .map(|e| Distance::to_point(q, e, (e - q).length()))
                .into_iter()
                .min_by(|x, y| x.value.total_cmp(&y.value))?;
            return Some(match d {
                Some(d) => [d, end, Distance::bound(d_poly + chord)]
                    .into_iter()
                    .min_by(|x, y| x.value.total_cmp(&y.value))?,
                None => Distance::bound(d_poly),
            });
        }
        // Far from a small loop: Newton's tangent steps would overshoot;
        // the nearest point is searched on the exact curve along the
        // segment and its neighbours instead.
        let on = |j: usize| {
            let (pa, pb) = (&l[j % n], &l[(j + 1) % n]);
            move |s: f64| {
                sectioner
                    .point_between(pa, pb, s)
                    .map(|p| (p.xyz.truncate() - q).length())
            }
        };
        let chord_distance = |j: usize| {
            let (pa, pb) = (l[j % n].xyz.truncate(), l[(j + 1) % n].xyz.truncate());
            segment_distance(q, pa, pb)
        };
        let best = least_near(&[i, i + n - 1, i + 1], chord_distance, chord, |j| {
            let f = on(j);
            let (_, v) = trusurf_geometry::numeric::golden_section_min(
                |s| f(s).unwrap_or(f64::INFINITY),
                0.0,
                1.0,
                REFINE_STEPS,
            );
            v
        });
        Some(Distance::bound(if best.is_finite() {
            best.min(d_poly + chord)
        } else {
            d_poly
        }))
    };
    // Distance from a point of the plane to the exact CAD section: the
    // nearest polyline segment, then Newton's method on the exact curve
    // from its nearer end. (With that segment's index.)
    let to_cad_on = |q: DVec2| -> Option<(Distance, usize)> {
        let (d_poly, k, t) = cad_index.nearest(q)?;
        let d = cad_distance(q, d_poly, k, t)?;
        Some((d, k))
    };
    let to_cad = |q: DVec2| to_cad_on(q).map(|x| x.0);
    let resolution = PEAK_RESOLUTION * sectioner.options().chord_tolerance;
    // (The CAD segment of each ruling end's foot.)
    let mut feet: Vec<Vec<usize>> = Vec::with_capacity(polys.len());
    // The layer's boundary against the CAD section: every ruling end and
    // every edge's middle, then the edges whose parabola through those
    // three values peaks inside and above the largest so far, refined most
    // promising first.
    for (li, l) in polys.iter().enumerate() {
        let n = l.len();
        let mut on_segment = Vec::with_capacity(n);
        let dist: Vec<Distance> = l
            .iter()
            .map(|p| {
                let (d, k) =
                    to_cad_on(p.0.truncate()).unwrap_or((Distance::bound(0.0), usize::MAX));
                on_segment.push(k);
                d
            })
            .collect();
        feet.push(on_segment);
        let ds: Vec<f64> = dist.iter().map(|d| d.value).collect();
        // (Each ruling end's distance from a point of the part, where its
        // foot is one: a bound for the cusp height's foot there.)
        ends.push(
            dist.iter()
                .map(|d| match d.from_foot {
                    Some(_) => d.value,
                    None => f64::INFINITY,
                })
                .collect(),
        );
        let at = |k: usize, p: DVec3| RulingAt {
            contour_loop: li,
            point: l[k].1,
            xyz: p.to_array(),
        };
        for k in 0..n {
            best.consider(ds[k], at(k, l[k].0));
            at_rulings = at_rulings.max(ds[k]);
            if in_plane(li, l[k].1) {
                judged.consider(ds[k], at(k, l[k].0));
            }
        }
        if judged.value > limit || scope == Scope::Rulings {
            if li + 1 < polys.len() && judged.value <= limit {
                continue;
            }
            return (best, judged, at_rulings);
        }
        // Each edge's distance is modelled from its ends: the cubic through
        // their values and slopes (the slope of a distance along the edge
        // is the edge against the unit vector from the foot), or, where
        // an end's foot is not known exactly, the parabola through the
        // ends and the edge's middle.
        let edges: Vec<(f64, usize, f64)> = (0..n)
            .filter_map(|k| {
                let kn = (k + 1) % n;
                let (a, b) = (l[k].0, l[kn].0);
                let e = (b - a).truncate();
                match (dist[k].slope_along(e), dist[kn].slope_along(e)) {
                    (Some(g0), Some(g1)) => hermite_peak(ds[k], g0, ds[kn], g1),
                    _ => {
                        let dm = to_cad(a.lerp(b, 0.5).truncate())?.value;
                        parabola_peak(ds[k], dm, ds[kn])
                    }
                }
                .map(|(p, t)| (p, k, t))
            })
            // (A peak below what is judged so far is never refined: the
            // largest so far only grows.)
            .filter(|e| e.0 > judged.value + resolution)
            .collect();
        for (bound, k, t_peak) in largest_first(edges, |e| e.0) {
            // (Once neither can be raised, neither can by a later one.)
            if bound <= best.value + resolution && bound <= judged.value + resolution {
                break;
            }
            let counts = in_plane(li, l[k].1) || in_plane(li, l[(k + 1) % n].1);
            if bound <= best.value + resolution && !(counts && bound > judged.value + resolution) {
                continue;
            }
            let (a, b) = (l[k].0, l[(k + 1) % n].0);
            let on = |t: f64| to_cad(a.lerp(b, t).truncate()).map(|d| d.value);
            if let Some((t, d)) = refine_max(&on, t_peak, PEAK_BRACKET, PeakSearch::Brent) {
                best.consider(d, at(k, a.lerp(b, t)));
                // The edge belongs to the nearer of its rulings.
                let end = if t < 0.5 { k } else { (k + 1) % n };
                if in_plane(li, l[end].1) {
                    judged.consider(d, at(end, a.lerp(b, t)));
                }
            }
        }
    }
    let poly_xy: Vec<Vec<DVec2>> = polys
        .iter()
        .map(|l| l.iter().map(|p| p.0.truncate()).collect())
        .collect();
    // (Indexed only when a CAD point needs it: the lower bound never does,
    // nor a layer whose boundary follows the section.)
    let poly_index = std::cell::OnceCell::new();
    let poly_index = || poly_index.get_or_init(|| SegmentIndex::of_closed_loops(&poly_xy));
    // The CAD section against the layer's boundary: every exact point,
    // then the local maxima refined along the exact curve (the curve is
    // within the chord tolerance of its chords), most promising first.
    // A CAD point belongs to the ruling at the nearer end of the nearest
    // edge of the layer's boundary.
    let to_poly = |q: DVec2| poly_index().nearest(q).map(|x| x.0);
    // The ruling at the nearer end of the layer's boundary's segment `s`
    // (at `t` along it).
    let ruling_of = |(_, s, t): (f64, usize, f64)| {
        let (_, _, li, i) = poly_index().segments[s];
        let n = polys[li].len();
        (li, polys[li][if t < 0.5 { i } else { (i + 1) % n }].1)
    };
    let take = |d: f64,
                ruling: Option<(usize, usize)>,
                p: DVec3,
                best: &mut PlaneError,
                judged: &mut PlaneError| {
        if d > judged.value || d > best.value {
            if let Some((li, point)) = ruling {
                let at = RulingAt {
                    contour_loop: li,
                    point,
                    xyz: p.to_array(),
                };
                best.consider(d, at);
                if in_plane(li, point) {
                    judged.consider(d, at);
                }
            }
        }
    };
    // Each CAD point's distance from the boundary is at most its distance
    // from the edges at the ruling ends whose feet lie on its loop just
    // before and just after it: where that is within the resolution of
    // what is judged already, the point cannot raise it and is not
    // searched for its nearest edge.
    let owners = ruling_end_owners(&cad, cad_index, &feet);
    let upper = |q: DVec2, owner: Option<RulingEnd>| {
        owner.map_or(f64::INFINITY, |(pl, i)| {
            let l = &poly_xy[pl];
            let n = l.len();
            let (prev, here, next) = (l[(i + n - 1) % n], l[i], l[(i + 1) % n]);
            segment_distance(q, prev, here).min(segment_distance(q, here, next))
        })
    };
    for (l, owners) in cad.iter().zip(&owners) {
        let n = l.len();
        let settled = judged.value + resolution;
        // (Each point's distance: exact with its nearest edge, or the
        // bound that settles it.)
        let near: Vec<(f64, Option<SegmentFoot>)> = l
            .iter()
            .zip(owners)
            .map(|(p, &(before, after))| {
                let q = p.xyz.truncate();
                let bound = upper(q, before).min(upper(q, after));
                if bound <= settled {
                    (bound, None)
                } else {
                    let x = poly_index().nearest(q);
                    (x.map_or(0.0, |x| x.0), x)
                }
            })
            .collect();
        let ds: Vec<f64> = near.iter().map(|x| x.0).collect();
        let mut peaks: Vec<(f64, usize)> = Vec::new();
        for k in 0..n {
            take(
                ds[k],
                near[k].1.map(ruling_of),
                l[k].xyz,
                &mut best,
                &mut judged,
            );
            let (prev, next) = (ds[(k + n - 1) % n], ds[(k + 1) % n]);
            if ds[k] >= prev && ds[k] >= next {
                if let Some((p, _)) = parabola_peak(prev, ds[k], next) {
                    // (Below what is judged so far, never refined.)
                    if p > judged.value {
                        peaks.push((p, k));
                    }
                }
            }
        }
        for (bound, k) in largest_first(peaks, |p| p.0) {
            if bound <= best.value && bound <= judged.value {
                break;
            }
            let counts = near[k]
                .1
                .or_else(|| poly_index().nearest(l[k].xyz.truncate()))
                .map(ruling_of)
                .is_some_and(|(li, p)| in_plane(li, p));
            if bound <= best.value && !counts {
                continue;
            }
            // Either side of the point, along the exact curve.
            for (a, b) in [(&l[(k + n - 1) % n], &l[k]), (&l[k], &l[(k + 1) % n])] {
                let on = |t: f64| {
                    sectioner
                        .point_between(a, b, t)
                        .and_then(|p| to_poly(p.xyz.truncate()))
                };
                if let Some((t, d)) = refine_max(&on, 0.5, 0.5, PeakSearch::Brent) {
                    let p = sectioner.point_between(a, b, t).map_or(a.xyz, |p| p.xyz);
                    if d > judged.value || d > best.value {
                        let ruling = poly_index().nearest(p.truncate()).map(ruling_of);
                        take(d, ruling, p, &mut best, &mut judged);
                    }
                }
            }
        }
    }
    (best, judged, at_rulings)
}

/// The least of `search(j)` over the `segments` of a polyline (the
/// nearest first), the least value on segment `j`'s piece of the curve
/// being at least its chord's distance `chord_distance(j)` less `sag`
/// (the curve is within `sag` of its chords): a segment whose chord is
/// farther than the least found plus `sag` holds nothing nearer and is
/// not searched. Values that are not finite count as none.
fn least_near(
    segments: &[usize],
    chord_distance: impl Fn(usize) -> f64,
    sag: f64,
    mut search: impl FnMut(usize) -> f64,
) -> f64 {
    segments.iter().fold(f64::INFINITY, |least, &j| {
        if chord_distance(j) - sag >= least {
            return least;
        }
        let v = search(j);
        if v.is_finite() {
            least.min(v)
        } else {
            least
        }
    })
}

/// The distance from `q` to the segment `a`-`b`, in the plane. (Not
/// `numeric::dist_point_segment` on points lifted to 3-D: this bounds
/// every CAD point's distance twice, and that form, through a
/// three-component `lerp`, took 0.9% more of the guaranteed plan's
/// instructions.)
fn segment_distance(q: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 {
        ((q - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + t * ab - q).length()
}

/// A ruling end of a layer's boundary at a plane: (loop, index in it).
type RulingEnd = (usize, usize);
/// A nearest segment: (distance, segment, parameter of the foot on it).
type SegmentFoot = (f64, usize, f64);

/// For each point of each CAD loop, the ruling ends (boundary loop, index)
/// whose feet on the CAD section lie nearest before and after it along
/// its loop: `feet[pl][i]` is the CAD segment (in `cad_index`) of the
/// foot of ruling end `i` of boundary loop `pl` (`usize::MAX`: none).
/// A point of a loop that no foot reaches has none.
fn ruling_end_owners<T>(
    cad: &[&[T]],
    cad_index: &SegmentIndex,
    feet: &[Vec<usize>],
) -> Vec<Vec<(Option<RulingEnd>, Option<RulingEnd>)>> {
    let mut marks: Vec<Vec<Option<RulingEnd>>> = cad.iter().map(|l| vec![None; l.len()]).collect();
    for (pl, f) in feet.iter().enumerate() {
        for (i, &k) in f.iter().enumerate() {
            if let Some(&(_, _, cl, ci)) = cad_index.segments.get(k) {
                marks[cl][ci] = Some((pl, i));
            }
        }
    }
    marks
        .iter()
        .map(|m| {
            let n = m.len();
            let mut owners = vec![(None, None); n];
            // Segment `j - 1` ends at point `j` and segment `j` starts
            // there (the loop closed: the last before the first).
            let mut last = m.iter().rev().flatten().next().copied();
            for j in 0..n {
                owners[j].0 = last;
                if m[j].is_some() {
                    last = m[j];
                }
            }
            let mut next = m.iter().flatten().next().copied();
            for j in (0..n).rev() {
                if m[j].is_some() {
                    next = m[j];
                }
                owners[j].1 = next;
            }
            owners
        })
        .collect()
}

/// The signed distance from `x` to the CAD surface (positive outside the
/// part, along the outward normal), by closest-point projection: onto the
/// face of contour point `g` from its parameters `uv`; where that foot
/// lands on the face's own domain edge (the ruling runs over onto a
/// neighbouring face), onto every face that can be nearer.
/// Also returns the foot's parameters on the contour point's own face where
/// that face decides the distance.
#[allow(clippy::too_many_arguments)]
fn surface_distance(
    sectioner: &Sectioner<'_>,
    g: &PointGeometry,
    anchor: DVec3,
    x: DVec3,
    uv: DVec2,
    bound: f64,
    every_face: bool,
    face_sides: &[f64],
) -> Foot {
    let faces = &sectioner.model().faces;
    let s = &faces[g.at.face].surface;
    // Newton's method onto the surface stops once its step is a small
    // fraction of the chord tolerance: the distance is stationary at the
    // foot, so what is left of it is of the order of that step squared.
    // (Its steps only ever go downhill: from a start across a fold of a
    // degenerate parameterisation, such as a seed grid's nearest point,
    // Newton's method can head for a far stationary point.)
    let project = trusurf_geometry::project::ProjectOptions {
        step_tolerance: FOOT_STEP * sectioner.options().chord_tolerance,
        slide_on_edges: true,
        descend: true,
        first_order_start: true,
        ..Default::default()
    };
    let pr = trusurf_geometry::project::refine(s, x, uv.x, uv.y, &project);
    let signed = |pr: &trusurf_geometry::Projection| {
        let n = pr
            .normal
            .map_or(g.normal, |n| if n.dot(g.normal) >= 0.0 { n } else { -n });
        let d = x - pr.point;
        if d.dot(n) >= 0.0 {
            d.length()
        } else {
            -d.length()
        }
    };
    let [(u0, u1), (v0, v1)] = s.domain();
    let (eu, ev) = (EDGE_FOOT * (u1 - u0), EDGE_FOOT * (v1 - v0));
    let at_edge = |u: f64, v: f64| [u <= u0 + eu || u >= u1 - eu, v <= v0 + ev || v >= v1 - ev];
    // A foot on a seam: the nearest point may be just across it.
    let seams = sectioner.seams(g.at.face);
    let mut pr = pr;
    let edge = at_edge(pr.u, pr.v);
    if (edge[0] && seams[0]) || (edge[1] && seams[1]) {
        let across = |x: f64, (a, b): (f64, f64), e: bool, closed: bool| {
            if e && closed {
                if x - a < b - x {
                    b
                } else {
                    a
                }
            } else {
                x
            }
        };
        let (u, v) = (
            across(pr.u, (u0, u1), edge[0], seams[0]),
            across(pr.v, (v0, v1), edge[1], seams[1]),
        );
        let other = trusurf_geometry::project::refine(s, x, u, v, &project);
        if other.distance < pr.distance {
            pr = other;
        }
    }
    // `anchor` (the surface at the contour point's parameters) is a point
    // of the part: a foot farther than it is a local minimum of the
    // distance that Newton's method found from its start (a degenerate
    // parameterisation, a ruled cap between two curves), not the nearest
    // point; the face is then searched whole, and the other faces too.
    // A foot stopped on the face's own domain edge may be one too (Newton
    // stepped out and was held there, where the nearest point is inside).
    // (`bound`, where the caller knows one, is another such point's
    // distance.)
    let reach = (x - anchor).length().min(bound);
    // (Rounding aside: a point on the part is some 1e-14 mm from both.)
    let lost = every_face
        || pr.distance
            > reach * (1.0 + FOOT_REACH_SLACK)
                + trusurf_geometry::numeric::SAME_POINT * (1.0 + x.length());
    let edge = at_edge(pr.u, pr.v);
    let on_edge = (edge[0] && !seams[0]) || (edge[1] && !seams[1]);
    // A foot inside the face's trimmed region that the search of the whole
    // face replaces by a nearer one outside it is still a point of the
    // part: kept, for the nearest point of the trimmed face is either
    // such an inner one or on the face's boundary. (Where the face is
    // searched whole, the inner one is the nearest of the feet from the
    // seeds inside the trimming too: a local minimum inside the region can
    // be nearer than its boundary and than the Newton foot, as on an
    // elliptic cylinder whose nearer minimum is off the region; one layer
    // of `UKI60998.igs` reads 2.3e-7 mm less inside.)
    let mut inner: Option<trusurf_geometry::Projection> = None;
    if lost || on_edge {
        let q = sectioner.closest_point(g.at.face, x, &project);
        if q.distance < pr.distance {
            let face = &faces[g.at.face];
            if !face.contains_uv(q.u, q.v) {
                let within = lost
                    .then(|| sectioner.closest_point_within(g.at.face, x, &project))
                    .flatten();
                inner = face
                    .contains_uv(pr.u, pr.v)
                    .then_some(pr)
                    .into_iter()
                    .chain(within)
                    .min_by(|a, b| a.distance.total_cmp(&b.distance));
            }
            pr = q;
        }
    }
    // A foot off the face's trimmed region is no point of the part: the
    // nearest point of the face is then on its boundary, which it shares
    // with its neighbours (measured below), or the inner foot kept above;
    // the anchor bounds the distance.
    let mut off_trim = !faces[g.at.face].contains_uv(pr.u, pr.v);
    let mut own = signed(&pr);
    if off_trim {
        let boundary = sectioner.trim_distance(g.at.face, x).min(reach);
        match inner {
            Some(p) if p.distance <= boundary => {
                pr = p;
                off_trim = false;
                own = signed(&pr);
            }
            _ => own = boundary.copysign(own),
        }
    }
    let own_foot = Foot {
        signed: own,
        uv: Some(DVec2::new(pr.u, pr.v)),
        // (The signed distance's gradient is the outward normal at the
        // foot, on either side.)
        gradient: pr
            .normal
            .map(|n| if n.dot(g.normal) >= 0.0 { n } else { -n }),
    };
    if !on_edge && !lost && !off_trim {
        return own_foot;
    }
    let mut best = own;
    for (fi, f) in faces.iter().enumerate() {
        if fi == g.at.face {
            continue;
        }
        let b = f.surface.control_bbox();
        if (b.min - x).max(x - b.max).max(DVec3::ZERO).length() >= best.abs() {
            continue;
        }
        let mut q = sectioner.closest_point(fi, x, &project);
        if q.distance >= best.abs() {
            continue;
        }
        // A foot outside the face's trimmed region is no point of the
        // part: the nearest point of that face is then on its boundary, or
        // (searched whole) a foot from a seed inside it. Where faces meet,
        // the boundary is a neighbour's too, but across a gap between them
        // it is not: it is measured. (Its side, on a rim, is the own
        // face's, as below.)
        if !f.contains_uv(q.u, q.v) {
            let rim = sectioner.trim_distance(fi, x);
            let within = lost
                .then(|| sectioner.closest_point_within(fi, x, &project))
                .flatten()
                .filter(|w| w.distance < rim.min(best.abs()));
            match within {
                Some(w) => q = w,
                None => {
                    if rim < best.abs() {
                        best = rim.copysign(own);
                    }
                    continue;
                }
            }
        }
        // The other face is oriented by the contour point's normal,
        // but a horizontal face (the part's base or top, which the
        // layer's planes run beside) faces away from the contour
        // point's height where the point is right over it, and across
        // a sharp edge (or off a horizontal face's rim) the normals
        // say nothing: the side is the own face's.
        best = match q.normal {
            Some(n)
                if n.z.abs() >= HORIZONTAL_FACE_COSINE
                    && (x.z - q.point.z).abs() >= HORIZONTAL_FACE_COSINE * q.distance =>
            {
                let outward = if g.at.xyz.z >= q.point.z { -1.0 } else { 1.0 };
                q.distance.copysign((x.z - q.point.z) * outward)
            }
            Some(n)
                if n.z.abs() >= HORIZONTAL_FACE_COSINE
                    || n.dot(g.normal).abs() < ORIENTING_COSINE =>
            {
                // That face's own side, where it is known and the foot
                // is one along its normal (not on its rim).
                let along = (x - q.point).dot(n);
                match face_sides.get(fi) {
                    Some(&side) if along.abs() >= ORIENTING_COSINE * q.distance => {
                        q.distance.copysign(along * side)
                    }
                    _ => q.distance.copysign(own),
                }
            }
            _ => signed(&q),
        };
    }
    // (Nothing is farther than the anchor.)
    let best = if best.abs() > reach {
        reach.copysign(best)
    } else {
        best
    };
    if best == own && !off_trim {
        own_foot
    } else {
        Foot {
            signed: best,
            uv: None,
            gradient: None,
        }
    }
}

/// A signed distance to the CAD surface, with the foot's parameters and
/// the distance's gradient (the oriented normal there) where the contour
/// point's own face decides it.
#[derive(Clone, Copy, Debug)]
struct Foot {
    signed: f64,
    uv: Option<DVec2>,
    gradient: Option<DVec3>,
}

/// A signed distance (positive outside the part) sampled on a layer's
/// boundary: where (`t` along the ruling), and its gradient where it is
/// known.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sample {
    /// The signed distance (mm).
    pub(crate) d: f64,
    /// Fraction of the ruling's length, bottom to top.
    pub(crate) t: f64,
    gradient: Option<DVec3>,
}

/// One ruling of a layer measured against the CAD surface: signed
/// distances (positive outside the part) along it, and along the ruled
/// strip to the next ruling.
pub(crate) struct RulingProbe<'a> {
    sectioner: &'a Sectioner<'a>,
    g: &'a PointGeometry,
    face_sides: &'a [f64],
    b0: DVec3,
    b1: DVec3,
    strip: Option<(DVec3, DVec3)>,
    /// The linear map from a displacement at the contour point to the
    /// parameter step of its part in the tangent plane: rows for u, v
    /// (made when first needed: most projections start from the previous
    /// ruling's feet).
    to_param: std::cell::OnceCell<(DVec3, DVec3)>,
    /// The surface at the contour point's parameters (a point of the
    /// part, where a moved ruling's own point no longer is).
    anchor: DVec3,
    /// Bounds of the distances of the ruling's bottom and top ends from
    /// the part, where known (their distances from the exact sections at
    /// the layer's planes); infinite otherwise.
    pub(crate) end_bounds: [f64; 2],
    /// The last point this probe measured and its distance from the part
    /// (found to a point of the part, so a bound of the true distance
    /// there, as `end_bounds` are of the ends').
    last: std::cell::Cell<Option<(DVec3, f64)>>,
}

impl<'a> RulingProbe<'a> {
    /// Ruling `k` of loop `li`; with `strip`, also the strip to the next
    /// ruling where both lie on one face. `None` for a horizontal ruling.
    pub(crate) fn new(
        sectioner: &'a Sectioner<'a>,
        r: &'a LayerRulings,
        li: usize,
        k: usize,
        strip: bool,
    ) -> Option<Self> {
        let l = &r.loops[li];
        let g = &l[k];
        let (b0, b1) = r.ends(li, k)?;
        let kn = (k + 1) % l.len();
        let strip = match r.ends(li, kn) {
            Some(c) if strip && l[kn].at.face == g.at.face => Some(c),
            _ => None,
        };
        // (A traced point inside one face's piece is on that face, to the
        // section's height tolerance; a junction's is shared by two faces
        // that may meet with a gap.)
        let anchor = if g.at.junction {
            sectioner.model().faces[g.at.face]
                .surface
                .point(g.at.uv.x, g.at.uv.y)
        } else {
            g.at.xyz
        };
        Some(Self {
            sectioner,
            g,
            face_sides: &r.face_sides,
            anchor,
            b0,
            b1,
            strip,
            to_param: std::cell::OnceCell::new(),
            end_bounds: [f64::INFINITY; 2],
            last: std::cell::Cell::new(None),
        })
    }

    /// The point of the ruling at fraction `t` of its length (bottom to
    /// top).
    pub(crate) fn point(&self, t: f64) -> DVec3 {
        self.b0.lerp(self.b1, t)
    }

    /// Parameters near the foot of `x`, to first order, inside the
    /// face's domain.
    fn seed(&self, x: DVec3) -> DVec2 {
        let d = x - self.g.at.xyz;
        // Each projection starts where the displacement from the contour
        // point, in its tangent plane, takes the point's parameters.
        let to_param = self.to_param.get_or_init(|| {
            let d1 = self.sectioner.model().faces[self.g.at.face]
                .surface
                .derivs1(self.g.at.uv.x, self.g.at.uv.y);
            let ff = d1.first_form();
            let det = ff.e * ff.g - ff.f * ff.f;
            if det > 0.0 {
                (
                    (ff.g * d1.su - ff.f * d1.sv) / det,
                    (ff.e * d1.sv - ff.f * d1.su) / det,
                )
            } else {
                (DVec3::ZERO, DVec3::ZERO)
            }
        });
        let uv = self.g.at.uv + DVec2::new(to_param.0.dot(d), to_param.1.dot(d));
        let [(u0, u1), (v0, v1)] = self.sectioner.model().faces[self.g.at.face]
            .surface
            .domain();
        if uv.is_finite() {
            uv.clamp(DVec2::new(u0, v0), DVec2::new(u1, v1))
        } else {
            self.g.at.uv
        }
    }

    /// A bound of the distance from `x` to the part: through either end
    /// of the ruling whose own distance is bounded (`end_bounds`), or the
    /// last point measured, by the triangle inequality (a distance is
    /// 1-Lipschitz: a foot farther than that from a point near the last
    /// one is a far local minimum, as where a junction's ruling runs onto
    /// the neighbouring face). (On a long ruling, nearly horizontal, the
    /// contour point is far from most of it, and a far local minimum of
    /// the distance could pass for the nearest point below that bound.)
    fn reach_bound(&self, x: DVec3) -> f64 {
        [(self.b0, self.end_bounds[0]), (self.b1, self.end_bounds[1])]
            .into_iter()
            .chain(self.last.get())
            .map(|(end, d)| (x - end).length() + d)
            .fold(f64::INFINITY, f64::min)
    }

    /// The foot of the point `x` (by this ruling) on the surface, its
    /// projection started at `seed`; with `every_face`, the whole face and
    /// every other searched too.
    fn foot(&self, x: DVec3, seed: DVec2, every_face: bool) -> Foot {
        let foot = surface_distance(
            self.sectioner,
            self.g,
            self.anchor,
            x,
            seed,
            self.reach_bound(x),
            every_face,
            self.face_sides,
        );
        self.last.set(Some((x, foot.signed.abs())));
        foot
    }

    /// Signed distance from the point `x` (by this ruling) to the surface.
    fn distance(&self, x: DVec3) -> f64 {
        self.foot(x, self.seed(x), false).signed
    }

    /// [`Self::distance`] with the whole face and every other searched
    /// (slower: for the values that decide), where that is nearer.
    fn confirmed(&self, x: DVec3, d: f64) -> f64 {
        let c = self.foot(x, self.seed(x), true).signed;
        if c.abs() < d.abs() {
            c
        } else {
            d
        }
    }

    /// Signed distance from the ruling's point at `t` to the surface.
    pub(crate) fn on_ruling(&self, t: f64) -> f64 {
        self.distance(self.point(t))
    }

    /// The point of the strip at `t` along the rulings, `s` of the way
    /// to the next ruling (`None` without a strip).
    fn strip_at(&self, t: f64, s: f64) -> Option<DVec3> {
        self.strip
            .map(|(c0, c1)| self.point(t).lerp(c0.lerp(c1, t), s))
    }

    /// The middle of the strip at `t` (`None` without a strip).
    fn strip_point(&self, t: f64) -> Option<DVec3> {
        self.strip_at(t, 0.5)
    }

    /// The strip's end at `t` (along the layer's plane there, from this
    /// ruling to the next) as a cubic in `s`: the signed distances at
    /// both rulings' ends there (`here`, `next`) and their slopes along
    /// it, `(f0, g0, f1, g1)`; `None` without a strip or where a gradient
    /// is not known.
    fn strip_model(&self, here: &Sample, next: &Sample, t: f64) -> Option<(f64, f64, f64, f64)> {
        let e = self.strip_at(t, 1.0)? - self.strip_at(t, 0.0)?;
        Some((here.d, here.gradient?.dot(e), next.d, next.gradient?.dot(e)))
    }

    /// The signed distances along the strip's two ends, measured at
    /// [`STRIP_SAMPLES`] of the way along each, with where, none confirmed
    /// yet (`None` without a strip). (The placement moves rulings by
    /// these: measured values, smooth in the moves, where a model of the
    /// strip from its rulings' ends made the iteration diverge.)
    pub(crate) fn strip_measured(&self) -> [Option<Measured>; STRIP_POINTS] {
        let mut measured = [None; STRIP_POINTS];
        let points = [0.0, 1.0]
            .into_iter()
            .flat_map(|t| STRIP_SAMPLES.map(|s| self.strip_at(t, s)));
        for (slot, x) in measured.iter_mut().zip(points) {
            *slot = x.map(|x| Measured {
                d: self.distance(x),
                x,
                confirmed: false,
            });
        }
        measured
    }

    /// The signed distances along the ruling at [`RULING_SAMPLES`], with
    /// where, none confirmed yet.
    pub(crate) fn ruling_measured(&self) -> [Option<Measured>; SAMPLES] {
        self.samples().map(|x| {
            x.map(|x| Measured {
                d: x.d,
                x: self.point(x.t),
                confirmed: false,
            })
        })
    }

    /// Confirms `m` ([`Self::confirmed`]) unless it is already.
    pub(crate) fn confirm(&self, m: &mut Measured) {
        if !m.confirmed {
            m.d = self.confirmed(m.x, m.d);
            m.confirmed = true;
        }
    }

    /// The signed distances along the ruling at [`RULING_SAMPLES`].
    pub(crate) fn samples(&self) -> [Option<Sample>; SAMPLES] {
        self.samples_hinted(&mut FootHints::default(), false)
    }

    /// Whether the distances `d0`, `d1` of the ruling's ends say it lies
    /// as a tangent line at its contour point does: each end on the side
    /// the point's curvature along the ruling bends away from, at least
    /// [`QUADRATIC_SHARE`] and at most its inverse of what that curvature
    /// predicts (`kappa l^2 / 2` at distance `l`). The distance then grows
    /// from the touching point to both ends (a cubic or quartic term large
    /// enough to bring it back down inside would take an end below that
    /// share), so the quarter points add nothing.
    fn ends_as_tangent(&self, d0: f64, d1: f64) -> bool {
        let Some(kappa) = self.g.kappa else {
            return false;
        };
        let p = self.g.at.xyz;
        [(d0, self.b0), (d1, self.b1)].into_iter().all(|(d, end)| {
            let predicted = 0.5 * kappa * end.distance_squared(p);
            let share = d / predicted;
            predicted.abs() > 0.0 && (QUADRATIC_SHARE..=1.0 / QUADRATIC_SHARE).contains(&share)
        })
    }

    /// [`Self::samples`], each projection started where the same sample's
    /// foot of the previous ruling of the loop lay relative to its contour
    /// point (`hints`, updated): along a contour the feet move with the
    /// contour points, so Newton's method mostly needs one step. With
    /// `tangent` (an unmoved ruling through its contour point) the quarter
    /// points are skipped where the ends show the ruling lying as a
    /// tangent line does ([`Self::ends_as_tangent`]).
    pub(crate) fn samples_hinted(
        &self,
        hints: &mut FootHints,
        tangent: bool,
    ) -> [Option<Sample>; SAMPLES] {
        let face = self.g.at.face;
        let [(u0, u1), (v0, v1)] = self.sectioner.model().faces[face].surface.domain();
        let span = HINT_SPAN * DVec2::new(u1 - u0, v1 - v0);
        let mut out: [Option<Sample>; SAMPLES] = [None; SAMPLES];
        // Ends first, then the quarter points.
        let order = [0, 3, 1, 2];
        let slots = order
            .into_iter()
            .map(|i| (i, RULING_SAMPLES[i], self.point(RULING_SAMPLES[i])));
        for (slot, t, x) in slots {
            if (slot == 1 || slot == 2) && tangent {
                if let (Some(a), Some(b)) = (out[0], out[3]) {
                    if self.ends_as_tangent(a.d, b.d) {
                        continue;
                    }
                }
            }
            let seed = match hints.offsets[slot] {
                Some(o) if hints.face == Some(face) && o.abs().cmplt(span).all() => {
                    (self.g.at.uv + o).clamp(DVec2::new(u0, v0), DVec2::new(u1, v1))
                }
                _ => self.seed(x),
            };
            let foot = self.foot(x, seed, false);
            hints.offsets[slot] = foot.uv.map(|f| f - self.g.at.uv);
            out[slot] = Some(Sample {
                d: foot.signed,
                t,
                gradient: foot.gradient,
            });
        }
        hints.face = Some(face);
        out
    }
}

/// Where along a strip's ends (a fraction of the way to the next ruling)
/// the placement measures it.
pub const STRIP_SAMPLES: [f64; 3] = [0.25, 0.5, 0.75];
/// Points of a strip the placement measures: [`STRIP_SAMPLES`] along both
/// of its ends.
pub(crate) const STRIP_POINTS: usize = 2 * STRIP_SAMPLES.len();
/// Least cosine between the distance's gradients (the oriented normals at
/// the feet) at a strip's two ends for its model to be taken: below it the
/// feet lie on parts of the surface turned more than 60 degrees apart
/// across a strip a chord long on one face, a far foot or a fold the cubic
/// cannot follow, and the strip is searched point by point (see
/// [`cusp_steered`]).
pub const STRIP_GRADIENT_COSINE: f64 = 0.5;
/// Points along a strip's end (evenly spaced, its rulings' ends left out)
/// at which it is searched where its model does not hold (see
/// [`cusp_steered`]) before the largest is refined.
pub const STRIP_SCAN: usize = 7;

/// A signed distance to the surface measured at `x`, and whether it is
/// confirmed by a search of the whole model ([`RulingProbe::confirm`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Measured {
    pub(crate) d: f64,
    pub(crate) x: DVec3,
    pub(crate) confirmed: bool,
}
/// Samples of a ruling: at [`RULING_SAMPLES`].
pub(crate) const SAMPLES: usize = RULING_SAMPLES.len();

/// Largest offset (a share of the face's parameter ranges) of a previous
/// ruling's foot from its contour point that still starts the next
/// ruling's projection (a larger one went round a seam).
pub const HINT_SPAN: f64 = 0.25;

/// Where the previous ruling's feet lay (see
/// [`RulingProbe::samples_hinted`]).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct FootHints {
    face: Option<usize>,
    offsets: [Option<DVec2>; SAMPLES],
}

/// The modelled largest distance (absolute) inside a ruling whose largest
/// sample is a quarter point: the peak of the parabola through it and its
/// two neighbouring samples (the largest of the three where it has none
/// between them). `None` where a sample is missing: the maximum is then
/// refined.
fn interior_peak(samples: &[Option<Sample>; SAMPLES]) -> Option<f64> {
    let at = |i: usize| samples[i].map(|s| (s.t, s.d.abs()));
    let d = |i: usize| at(i).map(|p| p.1);
    let first = if d(1)? >= d(2)? { 0 } else { 1 };
    let [(x0, y0), (x1, y1), (x2, y2)] = [at(first)?, at(first + 1)?, at(first + 2)?];
    // The parabola in Newton's form: its divided differences.
    let (s01, s12) = ((y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1));
    let curvature = (s12 - s01) / (x2 - x0);
    let largest = y0.max(y1).max(y2);
    if !(curvature < 0.0) {
        return Some(largest);
    }
    // Its vertex, where the slope s01 + curvature (2x - x0 - x1) is 0.
    let xv = 0.5 * (x0 + x1 - s01 / curvature);
    if !(xv > x0 && xv < x2) {
        return Some(largest);
    }
    Some(y0 + s01 * (xv - x0) + curvature * (xv - x0) * (xv - x1))
}

/// The exact cusp height of a layer: the rulings sampled along their
/// length, each measured against the surface, the largest refined along
/// its ruling; then the strips between neighbours along their two ends
/// (the layer's boundary at its planes), each modelled from its rulings'
/// ends (their distances and gradients) and refined where the model
/// rises above what is already measured (or measured at its middle where
/// an end's gradient is not known). Returns the largest over all rulings,
/// over those judged by the cusp, on the rulings alone, and the most
/// outside and inside.
///
/// The searches are steered by the distances as found, some of which the
/// end's confirmation can lower (a far local minimum of the distance
/// taken for the nearest point): where it lowers any by more than the
/// resolution, a search it cut short may have hidden a value above what
/// is settled, and the layer is measured again with the searches steered
/// by no more than the first measure settled.
fn cusp(
    sectioner: &Sectioner<'_>,
    r: &LayerRulings,
    ends_in_plane: &[Vec<Vec<f64>>; 2],
    limit: f64,
    confirm_above: f64,
    scope: Scope,
) -> (PlaneError, PlaneError, Sides) {
    let resolution = PEAK_RESOLUTION * sectioner.options().chord_tolerance;
    let measure = |cap: &Largest, suspect: &[EndOfRuling]| {
        cusp_steered(
            sectioner,
            r,
            ends_in_plane,
            (limit, confirm_above),
            scope,
            (cap, suspect),
        )
    };
    let (found, settled, whole, lowered) = measure(&Largest::UNBOUNDED, &[]);
    if whole && (found.lowered_by(&settled, resolution) || !lowered.is_empty()) {
        measure(&settled, &lowered).1.into_parts()
    } else {
        settled.into_parts()
    }
}

/// A ruling's end: its loop, its index in the loop, and which end (0 at
/// the bottom plane, 1 at the top).
type EndOfRuling = (usize, usize, usize);

/// [`cusp`]'s measure, its searches steered by the distances found but
/// never by more than `cap`, and the strips beside the ruling ends in
/// `suspect` searched with confirmed distances; the largest distances
/// found and settled, whether the measure went to its end (not stopped
/// over the limit), and the ruling ends whose distance the end's
/// confirmation lowered by more than the resolution.
///
/// A strip's model (the cubic from its rulings' end distances and
/// gradients) holds only where both ends' feet are the nearest points: a
/// far local minimum's foot gives a value and a gradient of another part
/// of the surface. So a strip beside an end whose confirmation lowered it
/// is searched point by point instead, each distance confirmed: at once
/// where the end is confirmed as it is measured, and in [`cusp`]'s second
/// measure where it is confirmed at the end (an end lowered only at the
/// end of the second measure keeps its strips' model). So is a strip
/// whose ends' gradients turn apart ([`STRIP_GRADIENT_COSINE`]).
/// (`hammer.iges`'s layer at z = 23476.13681: ruling 95 of loop 2 reads
/// -0.0709 mm at its bottom end, a foot on a face beyond the one it lies
/// on, -1.7e-6 mm confirmed; its strip's model to ruling 94 peaked at
/// 0.0068 mm where the strip runs 0.0676 mm outside.)
fn cusp_steered(
    sectioner: &Sectioner<'_>,
    r: &LayerRulings,
    ends_in_plane: &[Vec<Vec<f64>>; 2],
    (limit, confirm_above): (f64, f64),
    scope: Scope,
    (cap, suspect): (&Largest, &[EndOfRuling]),
) -> (Largest, Largest, bool, Vec<EndOfRuling>) {
    // The largest distances as found (they steer the searches and stop a
    // measure over `limit`), and as settled: confirmed, or (for the lower
    // bound, which only rejects) at most `confirm_above`. A full measure's
    // values are reported: every other one is kept to be confirmed at the
    // end, largest first, while it can still raise what is settled.
    let mut found = Largest::default();
    let mut settled = Largest::default();
    // (A full measure keeps most of its distances: some six a ruling.)
    let kept = match scope {
        Scope::Full => r.loops.iter().map(Vec::len).sum::<usize>() * (SAMPLES + 2),
        Scope::Rulings => 0,
    };
    let mut unconfirmed: Vec<Unconfirmed> = Vec::with_capacity(kept);
    let resolution = PEAK_RESOLUTION * sectioner.options().chord_tolerance;
    let strips = scope == Scope::Full;
    // (Ends confirmed lower as they are measured, and at the end.)
    let mut lowered_now: Vec<EndOfRuling> = Vec::new();
    let mut lowered_at_end: Vec<EndOfRuling> = Vec::new();
    for (li, l) in r.loops.iter().enumerate() {
        // A distance `d` at `x` by ruling `k` (on it or on its strip) over
        // `confirm_above` that would raise the largest so far is confirmed
        // by a search of the whole face and every other: a Newton foot can
        // be a far local minimum that no known point of the part exposes.
        // (With whether it was.)
        let decisive = |probe: &RulingProbe<'_>,
                        k: usize,
                        d: f64,
                        x: DVec3,
                        (best, judged): (&PlaneError, &PlaneError)| {
            let raises = d.abs() > best.value || (r.by_cusp[li][k] && d.abs() > judged.value);
            if d.abs() > confirm_above && raises {
                (probe.confirmed(x, d), true)
            } else {
                (d, false)
            }
        };
        // A distance `d` at `x` by ruling `k`, on it or on its strip: found,
        // and settled once confirmed (or, for the lower bound, where it is
        // at most `confirm_above`), else kept for the end.
        let mut count = |(d, confirmed): (f64, bool),
                         (probe, k, x): (&RulingProbe<'_>, usize, DVec3),
                         (on_ruling, end): (bool, Option<usize>),
                         (found, settled): (&mut Largest, &mut Largest)| {
            let at = RulingAt {
                contour_loop: li,
                point: k,
                xyz: x.to_array(),
            };
            let by_cusp = r.by_cusp[li][k];
            // (Found: confirmed, or too small to be confirmed at once; a
            // larger one is confirmed at once where it would raise this.)
            if confirmed || d.abs() <= confirm_above {
                found.take(d, at, by_cusp, on_ruling);
            }
            if confirmed || (scope == Scope::Rulings && d.abs() <= confirm_above) {
                settled.take(d, at, by_cusp, on_ruling);
            } else {
                unconfirmed.push(Unconfirmed {
                    d,
                    li,
                    k,
                    x,
                    end_bounds: probe.end_bounds,
                    on_ruling,
                    end,
                });
            }
        };
        let mut hints = FootHints::default();
        let mut probes = Vec::with_capacity(l.len());
        let mut ends = Vec::with_capacity(l.len());
        for k in 0..l.len() {
            let Some(mut probe) = RulingProbe::new(sectioner, r, li, k, strips) else {
                return (Largest::UNBOUNDED, Largest::UNBOUNDED, false, Vec::new());
            };
            // Each end lies in a layer plane: its distance from the exact
            // section there (from a point of the part) bounds its distance
            // from the part.
            for (end, planes) in ends_in_plane.iter().enumerate() {
                if let Some(&d) = planes.get(li).and_then(|l| l.get(k)) {
                    probe.end_bounds[end] = d;
                }
            }
            // The largest distance on the ruling's samples: (|d|, t).
            let mut worst = (0.0f64, 0.0f64);
            let tangent = !r.by_cusp[li][k] && r.shift[li][k] == 0.0;
            let samples = probe.samples_hinted(&mut hints, tangent);
            // (Its samples and refined peak, signed, and where; which end
            // of the ruling.)
            let mut measured = [None; SAMPLES + 1];
            for (slot, x) in samples.iter().enumerate() {
                let Some(x) = x else { continue };
                let at = probe.point(x.t);
                let end = match slot {
                    0 => Some(0),
                    s if s == SAMPLES - 1 => Some(1),
                    _ => None,
                };
                measured[slot] = Some((x.d, at, end));
                if x.d.abs() > worst.0 {
                    worst = (x.d.abs(), x.t);
                }
            }
            // An interior maximum along the ruling: refined, unless the
            // parabola through it and its neighbouring samples says that
            // it rises less than the resolution above them.
            let t0 = worst.1;
            let rises = |peak: f64| peak > worst.0 + resolution;
            if t0 > 0.0 && t0 < 1.0 && interior_peak(&samples).is_none_or(rises) {
                let f = |t: f64| Some(probe.on_ruling(t).abs());
                // The search stops once its peak can raise nothing: the
                // layer's largest distances so far, the most outside and
                // inside both (the computed distance's sign can jump
                // where its size does not, so the peak's side is not
                // taken for known).
                let length = probe.point(0.0).distance(probe.point(1.0));
                let steer = found.capped(cap);
                let side = steer.sides.outside.min(steer.sides.inside);
                let judged_here = if r.by_cusp[li][k] {
                    steer.judged.value
                } else {
                    f64::INFINITY
                };
                let ceiling = trusurf_geometry::numeric::Ceiling {
                    lipschitz: length,
                    cutoff: steer
                        .best
                        .value
                        .min(steer.sides.on_rulings)
                        .min(side)
                        .min(judged_here),
                };
                let search = PeakSearch::Golden {
                    resolution,
                    ceiling: Some(ceiling),
                };
                if let Some((t, _)) = refine_max(&f, t0, RULING_BRACKET, search) {
                    // (Its side: the peak's sign, measured again.)
                    measured[SAMPLES] = Some((probe.on_ruling(t), probe.point(t), None));
                }
            }
            // Each distance on the ruling, confirmed where it decides:
            // largest first, so that where a confirmation lowers one (a
            // far local minimum of the distance), the next may decide in
            // its place. (On the stack; ties in the order measured.)
            measured.sort_by(|a, b| {
                let size = |m: &Option<(f64, DVec3, Option<usize>)>| {
                    m.map_or(f64::NEG_INFINITY, |m| m.0.abs())
                };
                size(b).total_cmp(&size(a))
            });
            for (d, x, end) in measured.into_iter().flatten() {
                let (c, confirmed) = decisive(&probe, k, d, x, (&found.best, &found.judged));
                if let Some(end) = end.filter(|_| confirmed && c.abs() < d.abs() - resolution) {
                    lowered_now.push((li, k, end));
                }
                count(
                    (c, confirmed),
                    (&probe, k, x),
                    (true, end),
                    (&mut found, &mut settled),
                );
            }
            if found.judged.value > limit {
                return (found, settled, false, Vec::new());
            }
            ends.push([samples[0], samples[RULING_SAMPLES.len() - 1]]);
            probes.push(probe);
        }
        // The strips along the layer's planes: searched point by point
        // beside a suspect end or where the gradients at its ends turn
        // apart, measured where the model of an edge cannot be made, else
        // modelled, highest first.
        let n = probes.len();
        let is_suspect = |k: usize, end: usize| {
            let e = (li, k, end);
            suspect.contains(&e) || lowered_now.contains(&e)
        };
        let turned = |a: Option<Sample>, b: Option<Sample>| match (a, b) {
            (Some(a), Some(b)) => match (a.gradient, b.gradient) {
                (Some(p), Some(q)) => p.dot(q) < STRIP_GRADIENT_COSINE,
                _ => false,
            },
            _ => false,
        };
        let mut peaks: Vec<(f64, f64, usize, f64, f64)> = Vec::new();
        for (k, probe) in probes.iter().enumerate() {
            for (end, t) in [(0, 0.0), (1, 1.0)] {
                let Some(x) = probe.strip_point(t) else {
                    continue;
                };
                let kn = (k + 1) % n;
                if is_suspect(k, end) || is_suspect(kn, end) || turned(ends[k][end], ends[kn][end])
                {
                    for (d, x) in strip_searched(probe, t, resolution) {
                        count(
                            (d, true),
                            (probe, k, x),
                            (false, None),
                            (&mut found, &mut settled),
                        );
                    }
                    if found.judged.value > limit {
                        return (found, settled, false, Vec::new());
                    }
                    continue;
                }
                let model = ends[k][end]
                    .zip(ends[kn][end])
                    .and_then(|(a, b)| probe.strip_model(&a, &b, t));
                match model {
                    Some((f0, g0, f1, g1)) => {
                        let steer = found.capped(cap);
                        let sides = &steer.sides;
                        let peak_up = hermite_peak(f0, g0, f1, g1).map(|p| (p, 1.0, sides.outside));
                        let peak_down =
                            hermite_peak(-f0, -g0, -f1, -g1).map(|p| (p, -1.0, sides.inside));
                        for ((v, s), sign, side) in peak_up.into_iter().chain(peak_down) {
                            // (A peak that would not be refined now never
                            // will be: what it is compared with only grows.)
                            let counts = r.by_cusp[li][k] && v > steer.judged.value + resolution;
                            if v > steer.best.value.min(side) + resolution || counts {
                                peaks.push((v, sign, k, t, s));
                            }
                        }
                    }
                    None => {
                        count(
                            decisive(probe, k, probe.distance(x), x, (&found.best, &found.judged)),
                            (probe, k, x),
                            (false, None),
                            (&mut found, &mut settled),
                        );
                    }
                }
            }
        }
        for (bound, sign, k, t, s) in largest_first(peaks, |p| p.0) {
            // (Once nothing can be raised, nothing can by a later one.)
            let steer = found.capped(cap);
            let least = steer
                .best
                .value
                .min(steer.judged.value)
                .min(steer.sides.outside)
                .min(steer.sides.inside);
            if bound <= least + resolution {
                break;
            }
            let side = if sign > 0.0 {
                steer.sides.outside
            } else {
                steer.sides.inside
            };
            let counts = r.by_cusp[li][k] && bound > steer.judged.value + resolution;
            if bound <= steer.best.value + resolution && bound <= side + resolution && !counts {
                continue;
            }
            let probe = &probes[k];
            let f = |s: f64| probe.strip_at(t, s).map(|x| sign * probe.distance(x));
            let search = PeakSearch::Golden {
                resolution,
                ceiling: None,
            };
            if let Some((s, v)) = refine_max(&f, s, PEAK_BRACKET, search) {
                let x = probe.strip_at(t, s).unwrap_or_else(|| probe.point(t));
                count(
                    decisive(probe, k, sign * v, x, (&found.best, &found.judged)),
                    (probe, k, x),
                    (false, None),
                    (&mut found, &mut settled),
                );
            }
            if found.judged.value > limit {
                return (found, settled, false, Vec::new());
            }
        }
    }
    // The distances kept unconfirmed, largest first: each bounds its own
    // confirmed value, so once one cannot raise what is settled by more
    // than the resolution, no later one can. (Without that slack, where
    // the distances are all but equal round the loop, as on a surface of
    // revolution, each confirmation a rounding lower than the value found
    // would call for the next.)
    // Each of the largest distances is done once a distance that could
    // raise it cannot by more than the resolution, or none is left that
    // could (a layer all outside has none inside): the rest are not taken.
    let relevant = |u: &Unconfirmed| {
        [
            true,
            r.by_cusp[u.li][u.k],
            u.on_ruling,
            u.d > 0.0,
            u.d < 0.0,
        ]
    };
    let mut left = [0usize; 5];
    for u in &unconfirmed {
        for (n, is) in left.iter_mut().zip(relevant(u)) {
            *n += usize::from(is);
        }
    }
    let mut done = left.map(|n| n == 0);
    for u in largest_first(unconfirmed, |u| u.d.abs()) {
        if done.iter().all(|&d| d) {
            break;
        }
        let is = relevant(&u);
        let values = settled.values();
        let mut raises = false;
        for q in 0..5 {
            if is[q] && !done[q] {
                if u.d.abs() <= values[q] + resolution {
                    done[q] = true;
                } else {
                    raises = true;
                }
                left[q] -= 1;
                done[q] |= left[q] == 0;
            }
        }
        if !raises {
            continue;
        }
        let by_cusp = is[1];
        let c = match RulingProbe::new(sectioner, r, u.li, u.k, strips) {
            Some(mut probe) => {
                probe.end_bounds = u.end_bounds;
                probe.confirmed(u.x, u.d)
            }
            None => u.d,
        };
        if let Some(end) = u.end.filter(|_| c.abs() < u.d.abs() - resolution) {
            lowered_at_end.push((u.li, u.k, end));
        }
        let at = RulingAt {
            contour_loop: u.li,
            point: u.k,
            xyz: u.x.to_array(),
        };
        settled.take(c, at, by_cusp, u.on_ruling);
    }
    (found, settled, true, lowered_at_end)
}

/// Points along a strip's end searched for the largest distance without a
/// model: [`STRIP_SCAN`] points, each distance confirmed by a search of
/// the whole model, and the largest refined between its neighbours.
/// Signed distances, and where.
fn strip_searched(
    probe: &RulingProbe<'_>,
    t: f64,
    resolution: f64,
) -> impl Iterator<Item = (f64, DVec3)> {
    let at = |s: f64| {
        probe
            .strip_at(t, s)
            .map(|x| (probe.confirmed(x, probe.distance(x)), x))
    };
    let step = 1.0 / (STRIP_SCAN + 1) as f64;
    let scanned: Vec<(f64, f64, DVec3)> = (1..=STRIP_SCAN)
        .filter_map(|i| {
            let s = i as f64 * step;
            at(s).map(|(d, x)| (s, d, x))
        })
        .collect();
    let peak = scanned
        .iter()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .and_then(|&(s0, _, _)| {
            let f = |s: f64| at(s).map(|(d, _)| d.abs());
            let search = PeakSearch::Golden {
                resolution,
                ceiling: None,
            };
            refine_max(&f, s0, step, search).and_then(|(s, _)| at(s))
        });
    scanned.into_iter().map(|(_, d, x)| (d, x)).chain(peak)
}

/// A layer's largest distances from the surface: over its whole boundary
/// (`best`), over what is judged by its cusp (`judged`), and on its
/// rulings, outside and inside (`sides`).
#[derive(Clone, Copy)]
struct Largest {
    best: PlaneError,
    judged: PlaneError,
    sides: Sides,
}

impl Default for Largest {
    fn default() -> Self {
        Self {
            best: PlaneError::NONE,
            judged: PlaneError::NONE,
            sides: Sides::default(),
        }
    }
}

impl Largest {
    const UNBOUNDED: Self = Self {
        best: PlaneError::UNBOUNDED,
        judged: PlaneError::UNBOUNDED,
        sides: Sides::UNBOUNDED,
    };

    /// Counts the signed distance `d` at `at` (judged by the cusp there
    /// or not; on a ruling, or on a strip).
    fn take(&mut self, d: f64, at: RulingAt, by_cusp: bool, on_ruling: bool) {
        self.best.consider(d.abs(), at);
        if by_cusp {
            self.judged.consider(d.abs(), at);
        }
        self.sides.take(d, on_ruling);
    }

    /// The largest over everything, judged by the cusp, on the rulings,
    /// outside and inside.
    fn values(&self) -> [f64; 5] {
        [
            self.best.value,
            self.judged.value,
            self.sides.on_rulings,
            self.sides.outside,
            self.sides.inside,
        ]
    }

    /// Each of them no more than `cap`'s.
    fn capped(&self, cap: &Self) -> Self {
        let least = |a: PlaneError, b: &PlaneError| if b.value < a.value { *b } else { a };
        Self {
            best: least(self.best, &cap.best),
            judged: least(self.judged, &cap.judged),
            sides: Sides {
                outside: self.sides.outside.min(cap.sides.outside),
                inside: self.sides.inside.min(cap.sides.inside),
                on_rulings: self.sides.on_rulings.min(cap.sides.on_rulings),
            },
        }
    }

    /// Whether any of `settled`'s is below this one's by more than
    /// `resolution`.
    fn lowered_by(&self, settled: &Self, resolution: f64) -> bool {
        self.values()
            .iter()
            .zip(settled.values())
            .any(|(&f, s)| f > s + resolution)
    }

    fn into_parts(self) -> (PlaneError, PlaneError, Sides) {
        (self.best, self.judged, self.sides)
    }
}

/// The most material outside and inside a layer (the largest signed
/// distances from the surface either way, mm) and the largest distance
/// on its rulings alone.
#[derive(Clone, Copy, Debug, Default)]
struct Sides {
    outside: f64,
    inside: f64,
    on_rulings: f64,
}

impl Sides {
    const UNBOUNDED: Self = Self {
        outside: f64::INFINITY,
        inside: f64::INFINITY,
        on_rulings: f64::INFINITY,
    };

    /// Counts the signed distance `d` (on a ruling, or on a strip).
    fn take(&mut self, d: f64, on_ruling: bool) {
        self.outside = self.outside.max(d);
        self.inside = self.inside.max(-d);
        if on_ruling {
            self.on_rulings = self.on_rulings.max(d.abs());
        }
    }
}

/// A distance from the surface not yet confirmed (in a full measure, any;
/// in the lower bound, one over the confirmation threshold), kept to be
/// confirmed at the end of [`cusp`] if it can still raise what is settled
/// ([`Largest`]): where (by ruling `k` of loop `li`, at `x`), the bounds of
/// its ruling's ends, and whether it is on the ruling (else on its strip).
struct Unconfirmed {
    d: f64,
    li: usize,
    k: usize,
    x: DVec3,
    end_bounds: [f64; 2],
    on_ruling: bool,
    /// Which end of its ruling it is (0 at the bottom, 1 at the top),
    /// where it is one.
    end: Option<usize>,
}

/// The exact errors of a layer whose rulings are `r`; `bottom` and `top`
/// are the exact CAD sections at its two planes. Once the error of the
/// layer's measure is found over `limit` the search stops: the values are
/// then lower bounds (enough to reject the layer; `f64::INFINITY` for the
/// full measurement). A distance from the surface over `confirm_above`
/// that would raise the cusp height or the layer's measure is confirmed
/// by a search of every face at once (the tolerance: the values that
/// decide); a full measure confirms the others it reports at its end
/// ([`cusp`]).
pub fn exact_error(
    sectioner: &Sectioner<'_>,
    r: &LayerRulings,
    bottom: &PlaneSection,
    top: &PlaneSection,
    limit: f64,
    confirm_above: f64,
    scope: Scope,
) -> ExactError {
    exact_error_with(sectioner, r, bottom, || top, limit, confirm_above, scope)
}

/// [`exact_error`] with the top plane's section made only when it is
/// needed (a layer rejected at its bottom plane never traces it, nor does
/// a lower bound rejected by its cusp height): the bottom plane is
/// measured first, then (for the whole layer) the top plane, then the
/// cusp height, and for the lower bound the top plane last.
pub fn exact_error_with<T: std::ops::Deref<Target = PlaneSection>>(
    sectioner: &Sectioner<'_>,
    r: &LayerRulings,
    bottom: &PlaneSection,
    top: impl FnOnce() -> T,
    limit: f64,
    confirm_above: f64,
    scope: Scope,
) -> ExactError {
    let mut ends: [Vec<Vec<f64>>; 2] = [Vec::new(), Vec::new()];
    let (b_all, b_judged, b_rulings) =
        inplane_at(sectioner, r, bottom, r.z_bottom, limit, scope, &mut ends[0]);
    let over = |e: &PlaneError| e.value > limit;
    let none = (PlaneError::NONE, PlaneError::NONE, 0.0);
    // The whole layer needs its top plane anyway: measured before the
    // cusp height, whose feet at the rulings' ends both planes bound.
    let mut top = Some(top);
    let mut at_top = None;
    if scope == Scope::Full && !over(&b_judged) {
        if let Some(plane) = top.take().map(|f| f()) {
            at_top = Some(inplane_at(
                sectioner,
                r,
                &plane,
                r.z_top,
                limit,
                scope,
                &mut ends[1],
            ));
        }
    }
    let top_over = at_top.as_ref().is_some_and(|t| over(&t.1));
    let (cusp, cusp_judged, sides) = if over(&b_judged) || top_over {
        (PlaneError::NONE, PlaneError::NONE, Sides::default())
    } else {
        cusp(sectioner, r, &ends, limit, confirm_above, scope)
    };
    let (t_all, t_judged, t_rulings) = match at_top {
        Some(t) => t,
        None if over(&b_judged) || over(&cusp_judged) => none,
        None => match top.take().map(|f| f()) {
            Some(plane) => inplane_at(sectioner, r, &plane, r.z_top, limit, scope, &mut ends[1]),
            None => none,
        },
    };
    let larger = |a: PlaneError, b: PlaneError| if b.value > a.value { b } else { a };
    let inplane = larger(b_all, t_all);
    let judged = larger(larger(b_judged, t_judged), cusp_judged);
    ExactError {
        judged: judged.value,
        judged_at: judged.at,
        inplane: inplane.value,
        inplane_at: inplane.at,
        cusp: cusp.value,
        cusp_at: cusp.at,
        inplane_rulings: b_rulings.max(t_rulings),
        cusp_rulings: sides.on_rulings,
        outside: sides.outside,
        inside: sides.inside,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each point of a CAD loop is owned by the ruling ends whose feet lie
    /// on its loop just before and just after it; a loop no foot lies on
    /// has no owners.
    #[test]
    fn each_cad_point_is_owned_by_the_feet_either_side_of_it() {
        // A CAD loop of 8 points (a square's corners and midpoints) and
        // one of 4; ruling ends of one boundary loop with feet on CAD
        // segments 1 and 5 of the first, none on the second.
        let square: Vec<DVec2> = [
            (0.0, 0.0),
            (1.0, 0.0),
            (2.0, 0.0),
            (2.0, 1.0),
            (2.0, 2.0),
            (1.0, 2.0),
            (0.0, 2.0),
            (0.0, 1.0),
        ]
        .map(|(x, y)| DVec2::new(x, y))
        .to_vec();
        let other: Vec<DVec2> = square.iter().take(4).map(|p| *p + 10.0).collect();
        let index = SegmentIndex::of_closed_loops(&[square.clone(), other.clone()]);
        let cad: Vec<&[DVec2]> = vec![&square, &other];
        let feet = vec![vec![1, usize::MAX, 5]];
        let owners = ruling_end_owners(&cad, &index, &feet);
        let (a, c) = (Some((0, 0)), Some((0, 2)));
        // Point j lies after segment j - 1 and before segment j.
        let expect = [
            (c, a),
            (c, a),
            (a, c),
            (a, c),
            (a, c),
            (a, c),
            (c, a),
            (c, a),
        ];
        assert_eq!(owners[0], expect);
        assert_eq!(owners[1], vec![(None, None); 4]);
    }

    /// A segment's distance from a point is that of its nearest point,
    /// sampled densely; a segment shrunk to a point is that point's.
    #[test]
    fn a_segment_s_distance_is_its_nearest_point_s() {
        let (a, b) = (DVec2::new(1.0, 1.0), DVec2::new(4.0, 5.0));
        let n = 20000;
        for i in 0..50 {
            let q = DVec2::new((i as f64 * 0.37).sin() * 6.0, (i as f64 * 0.71).cos() * 6.0);
            let nearest = (0..=n)
                .map(|k| (a.lerp(b, k as f64 / n as f64) - q).length())
                .fold(f64::INFINITY, f64::min);
            let d = segment_distance(q, a, b);
            // (The nearest sample is at most half a step from the nearest
            // point.)
            let step = (b - a).length() / n as f64;
            assert!(
                d <= nearest + 1e-12 && d >= nearest - 0.5 * step,
                "{q}: {d} {nearest}"
            );
        }
        assert_eq!(
            segment_distance(DVec2::new(2.0, 3.0), a, a),
            DVec2::new(1.0, 2.0).length()
        );
    }

    /// The Hermite cubic's interior peak is the largest of the cubic
    /// sampled densely wherever that rises above both ends, and `None`
    /// wherever it does not: over a spread of end values and slopes.
    #[test]
    fn a_hermite_edge_model_peaks_where_its_cubic_does() {
        let (mut peaks, mut none) = (0, 0);
        let values = [-1.0, -0.3, 0.0, 0.2, 1.0];
        let slopes = [-3.0, -1.0, -0.2, 0.0, 0.5, 2.0, 4.0];
        for f0 in values {
            for f1 in values {
                for g0 in slopes {
                    for g1 in slopes {
                        let c2 = 3.0 * (f1 - f0) - 2.0 * g0 - g1;
                        let c3 = 2.0 * (f0 - f1) + g0 + g1;
                        let h = |t: f64| f0 + t * (g0 + t * (c2 + t * c3));
                        let n = 20000;
                        let (tm, hm) = (1..n).map(|k| k as f64 / n as f64).map(|t| (t, h(t))).fold(
                            (0.0, f64::NEG_INFINITY),
                            |a, b| if b.1 > a.1 { b } else { a },
                        );
                        let interior = hm > f0.max(f1) + 1e-9 && tm > 1e-3 && tm < 1.0 - 1e-3;
                        match hermite_peak(f0, g0, f1, g1) {
                            Some((v, t)) => {
                                assert!(interior, "{f0} {g0} {f1} {g1}: peak {v} at {t}");
                                assert!((v - hm).abs() <= 1e-6 && (t - tm).abs() <= 1e-3);
                                peaks += 1;
                            }
                            None => {
                                assert!(!interior, "{f0} {g0} {f1} {g1}: missed {hm} at {tm}");
                                none += 1;
                            }
                        }
                    }
                }
            }
        }
        assert!(peaks > 100 && none > 100, "{peaks} peaks, {none} none");
    }

    /// The least over a polyline's segments is the least of all their
    /// searches where a skipped segment's chord is far enough that its
    /// piece of the curve (within the sag of the chord) holds nothing
    /// nearer; segments whose chords are near are searched.
    #[test]
    fn least_near_skips_only_segments_that_cannot_be_nearer() {
        let sag = 0.01;
        let mut skipped = 0;
        for case in 0..200u32 {
            // Chord distances and true least values (each within the sag
            // below its chord's distance, or above it).
            let wobble = |k: u32| ((case * 7 + k * 13) % 17) as f64 / 16.0;
            let chords = [1.0, 1.0 + 0.02 * wobble(1), 1.0 + 0.03 * wobble(2) - 0.005];
            let truth: Vec<f64> = (0..3)
                .map(|j| chords[j] - sag * wobble(3 + j as u32) + 0.01 * wobble(9))
                .collect();
            let mut searched = Vec::new();
            let least = least_near(
                &[0, 1, 2],
                |j| chords[j],
                sag,
                |j| {
                    searched.push(j);
                    truth[j]
                },
            );
            let all = truth.iter().copied().fold(f64::INFINITY, f64::min);
            assert_eq!(least, all, "case {case}: searched {searched:?}");
            skipped += 3 - searched.len();
        }
        assert!(skipped > 0, "nothing skipped");
        // A segment far beyond the nearest is not searched; one whose
        // chord is within the sag of the least found is.
        let mut searched = Vec::new();
        least_near(
            &[0, 1, 2],
            |j| [1.0, 1.5, 1.005][j],
            sag,
            |j| {
                searched.push(j);
                1.0
            },
        );
        assert_eq!(searched, vec![0, 2]);
        // Values that are not finite are none.
        let none = least_near(&[0, 1], |_| 0.0, sag, |j| [f64::NAN, 2.0][j]);
        assert_eq!(none, 2.0);
    }

    /// Taken whole, the items come as a stable sort by decreasing key
    /// gives them (ties in their own order, infinities included); taken
    /// in part, as its first ones.
    #[test]
    fn largest_first_is_a_stable_sort_taken_as_far_as_needed() {
        for n in [0usize, 1, 2, 7, 64, 301] {
            // Keys with many ties: (i * 37) mod 11, some infinite.
            let items: Vec<(f64, usize)> = (0..n)
                .map(|i| {
                    let k = ((i * 37) % 11) as f64;
                    (if k == 10.0 { f64::INFINITY } else { k }, i)
                })
                .collect();
            let mut sorted = items.clone();
            sorted.sort_by(|x, y| y.0.total_cmp(&x.0));
            let taken: Vec<(f64, usize)> = largest_first(items.clone(), |x| x.0).collect();
            assert_eq!(taken, sorted, "n = {n}");
            let first: Vec<(f64, usize)> = largest_first(items, |x| x.0).take(n / 3).collect();
            assert_eq!(first, sorted[..n / 3], "n = {n}");
        }
    }

    fn sample(t: f64, d: f64) -> Option<Sample> {
        Some(Sample {
            d,
            t,
            gradient: None,
        })
    }

    /// The modelled interior peak of a ruling is the vertex of the parabola
    /// through its largest quarter sample and that sample's neighbours
    /// (here a distance (t - 0.3)^2 peak, sampled at the ruling's
    /// samples, and its negative), or the largest sample where the three
    /// bend the other way.
    #[test]
    fn a_ruling_s_interior_peak_is_its_samples_parabola() {
        let f = |t: f64| 0.5 - (t - 0.3) * (t - 0.3);
        let on = |sign: f64| RULING_SAMPLES.map(|t| sample(t, sign * f(t)));
        for sign in [1.0, -1.0] {
            let peak = interior_peak(&on(sign)).unwrap();
            assert!((peak - 0.5).abs() < 1e-15, "{peak}");
        }
        // Largest at the last quarter, through 0.25, 0.75 and 1.
        let g = |t: f64| 0.5 - 0.5 * (t - 0.8) * (t - 0.8);
        let peak = interior_peak(&RULING_SAMPLES.map(|t| sample(t, g(t)))).unwrap();
        assert!((peak - 0.5).abs() < 1e-15, "{peak}");
        // Convex: no peak between, the largest sample.
        let h = |t: f64| 0.1 + (t - 0.5) * (t - 0.5);
        let peak = interior_peak(&RULING_SAMPLES.map(|t| sample(t, h(t)))).unwrap();
        assert_eq!(peak, h(0.0).max(h(0.25)));
        // A sample missing: no model.
        let mut missing = RULING_SAMPLES.map(|t| sample(t, f(t)));
        missing[0] = None;
        assert!(interior_peak(&missing).is_none());
    }
}
