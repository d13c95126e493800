//! Closest-point projection onto a NURBS surface: a seed from a sample
//! grid over the knot spans, then Newton's method on
//! `f = (s - p) . s_u = 0`, `g = (s - p) . s_v = 0` (Piegl & Tiller 6.1),
//! kept inside the parameter domain.

use glam::DVec3;

use crate::{NurbsSurface, SurfaceDerivs};

/// Settings of the projection.
#[derive(Clone, Copy, Debug)]
pub struct ProjectOptions {
    /// Seed samples per polynomial piece in each direction.
    pub seeds_per_span: usize,
    /// Cap on seed samples per direction.
    pub max_seeds: usize,
    /// Newton iterations at most.
    pub max_iterations: usize,
    /// Stop when the parameter step moves the point less than this (mm).
    pub step_tolerance: f64,
    /// How many of the best seeds are refined.
    pub candidates: usize,
    /// On an open edge of the domain, with Newton's step pointing out of
    /// it, step along the edge (Newton's method in the other parameter
    /// alone) instead of holding the foot where the joint step was cut:
    /// the nearest point of the face, where the distance is measured. Off
    /// by default: trimming curves off their surface are projected to
    /// where the joint step holds them, which their polygons were made by.
    pub slide_on_edges: bool,
    /// Never end farther from the point than a step started: a Newton step
    /// that takes the point farther away is halved back towards its start
    /// (the nearest point, where a distance is measured). Off by default:
    /// trimming curves are projected as their polygons were made.
    pub descend: bool,
    /// Try the first step from the first derivatives alone (the
    /// Gauss-Newton step, which leaves out the distance times the
    /// curvature): where it is already below [`Self::step_tolerance`], it
    /// ends the search, and the second derivatives are never evaluated
    /// (it differs from Newton's step by about the distance over the
    /// radius of curvature times itself, far below the tolerance for a
    /// point nearer the surface than its centre of curvature). Elsewhere
    /// the step is taken again with them. Off by default.
    pub first_order_start: bool,
}

impl ProjectOptions {
    /// Whether a step of `step` (model space) from `point` is small
    /// enough to end the search: below [`Self::step_tolerance`], or below
    /// the rounding of the point's coordinates.
    fn settled(&self, step: DVec3, point: DVec3) -> bool {
        step.length() < self.step_tolerance.max(1e-15 * point.length())
    }
}

impl Default for ProjectOptions {
    fn default() -> Self {
        Self {
            seeds_per_span: 6,
            max_seeds: 96,
            max_iterations: 60,
            step_tolerance: 1e-13,
            candidates: 4,
            slide_on_edges: false,
            descend: false,
            first_order_start: false,
        }
    }
}

/// Fraction of the way to the middle of the domain that a Newton start on a
/// degenerate point (a pole) is moved.
pub const POLE_STEP_OFF: f64 = 1e-3;

/// Seed points closer than this (relative to the query's distance from the
/// origin, mm) count as one: the images of a pole or a collapsed edge.
pub const SEED_COINCIDENCE: f64 = 1e-9;

/// Relative growth of the distance over a Newton step (beyond the step
/// tolerance) above which the step went uphill (rounding aside: near the
/// foot the distance is stationary, and steps change it by far less).
pub const ASCENT_SLACK: f64 = 1e-12;

/// Times at most an uphill Newton step is halved back towards where it
/// started (2^-30 of the step: the start itself, to rounding).
pub const MAX_STEP_HALVINGS: usize = 30;

/// Result of a projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Parameters of the closest point.
    pub u: f64,
    /// Parameters of the closest point.
    pub v: f64,
    /// The closest point.
    pub point: DVec3,
    /// Its distance to the query point.
    pub distance: f64,
    /// Unit natural normal `s_u x s_v` where Newton's method last
    /// evaluated the surface (at the foot, to within its last step);
    /// `None` at a degenerate point (a pole).
    pub normal: Option<DVec3>,
}

/// A precomputed seed grid for repeated projections onto one surface.
#[derive(Clone, Debug)]
pub struct SeedGrid {
    us: Vec<f64>,
    vs: Vec<f64>,
    points: Vec<DVec3>,
    /// Boxes of the points in runs of [`SEED_RUN`] in storage order (along
    /// `u`, row by row), and of the runs' boxes in groups of
    /// [`SEED_RUN`]: a run or group no nearer than the `k`-th nearest
    /// point so far holds none nearer, so the scan skips it.
    runs: Vec<(DVec3, DVec3)>,
    groups: Vec<(DVec3, DVec3)>,
}

/// Seed points (and runs of them) per box of a [`SeedGrid`]'s scan.
pub const SEED_RUN: usize = 8;

/// The box of `items` (corners), empty for none.
fn box_of(items: impl Iterator<Item = (DVec3, DVec3)>) -> (DVec3, DVec3) {
    items.fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), (a, b)| (lo.min(a), hi.max(b)),
    )
}

/// Squared distance from `p` to the box `(lo, hi)`.
fn box_distance_squared(p: DVec3, (lo, hi): (DVec3, DVec3)) -> f64 {
    (lo - p).max(p - hi).max(DVec3::ZERO).length_squared()
}

impl SeedGrid {
    /// Samples the surface on the grid `options` asks for.
    pub fn new(s: &NurbsSurface, options: &ProjectOptions) -> Self {
        let us = s.sample_params(0, options.seeds_per_span, options.max_seeds);
        let vs = s.sample_params(1, options.seeds_per_span, options.max_seeds);
        let mut points = Vec::with_capacity(us.len() * vs.len());
        for &v in &vs {
            for &u in &us {
                points.push(s.point(u, v));
            }
        }
        let runs: Vec<(DVec3, DVec3)> = points
            .chunks(SEED_RUN)
            .map(|c| box_of(c.iter().map(|&q| (q, q))))
            .collect();
        let groups = runs
            .chunks(SEED_RUN)
            .map(|c| box_of(c.iter().copied()))
            .collect();
        Self {
            us,
            vs,
            points,
            runs,
            groups,
        }
    }

    /// The `k` grid parameters nearest to `p`, `(distance², u, v, index)`.
    /// (The points are taken in storage order, as a plain scan of them all
    /// would, skipping the runs that cannot hold one nearer than the
    /// `k`-th so far: the same candidates, in the same order.)
    fn nearest(&self, p: DVec3, k: usize, out: &mut Vec<(f64, f64, f64, usize)>) {
        self.nearest_in(p, k, &|_, _| true, out);
    }

    /// [`Self::nearest`] among the grid parameters `(u, v)` that `region`
    /// holds. (A run's box holds all its points, so one no nearer than
    /// the `k`-th holds none of the region's nearer either.)
    fn nearest_in(
        &self,
        p: DVec3,
        k: usize,
        region: &dyn Fn(f64, f64) -> bool,
        out: &mut Vec<(f64, f64, f64, usize)>,
    ) {
        out.clear();
        let same = SEED_COINCIDENCE * (1.0 + p.length());
        // (Nothing is skipped until `k` are found.)
        let beyond = |out: &Vec<(f64, f64, f64, usize)>, b: (DVec3, DVec3)| {
            out.len() >= k && box_distance_squared(p, b) >= out[out.len() - 1].0
        };
        for (g, &group) in self.groups.iter().enumerate() {
            if beyond(out, group) {
                continue;
            }
            let first_run = g * SEED_RUN;
            for (r, &run) in self.runs.iter().enumerate().skip(first_run).take(SEED_RUN) {
                if beyond(out, run) {
                    continue;
                }
                let start = r * SEED_RUN;
                for idx in start..(start + SEED_RUN).min(self.points.len()) {
                    self.offer(idx, p, (k, same), region, out);
                }
            }
        }
    }

    /// Offers grid point `idx` to `out`, the `k` nearest to `p` so far
    /// (nearest first, `(distance², u, v, index)`): kept where it is
    /// nearer than the `k`-th, `region` holds its parameters and it
    /// coincides (within `same`) with none of them. (Grid points that
    /// coincide, a pole or a collapsed edge, give one candidate, so the
    /// others come from around them.)
    fn offer(
        &self,
        idx: usize,
        p: DVec3,
        (k, same): (usize, f64),
        region: &dyn Fn(f64, f64) -> bool,
        out: &mut Vec<(f64, f64, f64, usize)>,
    ) {
        let q = self.points[idx];
        let d = q.distance_squared(p);
        if out.len() < k || d < out[out.len() - 1].0 {
            let (i, j) = (idx % self.us.len(), idx / self.us.len());
            if !region(self.us[i], self.vs[j]) {
                return;
            }
            if out.iter().any(|e| self.points[e.3].distance(q) <= same) {
                return;
            }
            let pos = out.partition_point(|e| e.0 <= d);
            out.insert(pos, (d, self.us[i], self.vs[j], idx));
            out.truncate(k);
        }
    }
}

/// Newton refinement of a closest point from `(u, v)`. With
/// [`ProjectOptions::descend`], a step that takes the point farther from
/// `p` (Newton's method heads for any stationary point of the distance,
/// and on a strongly curved or degenerate parameterisation it overshoots)
/// is halved back towards its start until the distance no longer grows:
/// the foot is then a local minimum no farther than the start.
pub fn refine(
    s: &NurbsSurface,
    p: DVec3,
    mut u: f64,
    mut v: f64,
    options: &ProjectOptions,
) -> Projection {
    let [(u0, u1), (v0, v1)] = s.domain();
    let closed = s.closed_directions();
    // The point at (u, v) once converged: the last evaluation moved by
    // its (tiny) last step, to first order.
    let mut converged = None;
    let mut normal = None;
    let mut from: Option<StepFrom> = None;
    let mut first_order = options.first_order_start;
    for _ in 0..options.max_iterations {
        if first_order {
            first_order = false;
            let d = s.derivs1(u, v);
            if let Some((nu, nv, step)) = first_order_step(&d, p, (u, v), [(u0, u1), (v0, v1)]) {
                if options.settled(step, d.point) {
                    let point = d.point + step;
                    return Projection {
                        u: nu,
                        v: nv,
                        point,
                        distance: point.distance(p),
                        normal: d.natural_normal(),
                    };
                }
            }
            // (Not at the foot yet: the step again, from the curvature.)
            continue;
        }
        let d = s.derivs(u, v);
        let r = d.point - p;
        // (Only `descend` looks at the distance and the step it came by.)
        let dist = if options.descend { r.length() } else { 0.0 };
        if let Some(f) = from {
            let grew = dist > f.distance * (1.0 + ASCENT_SLACK) + options.step_tolerance;
            if grew && f.halved < MAX_STEP_HALVINGS {
                let step = (0.5 * f.step.0, 0.5 * f.step.1);
                u = wrap_or_clamp(f.start.0 + step.0, (u0, u1), closed[0]);
                v = wrap_or_clamp(f.start.1 + step.1, (v0, v1), closed[1]);
                from = Some(StepFrom {
                    step,
                    halved: f.halved + 1,
                    ..f
                });
                continue;
            }
        }
        normal = d.natural_normal();
        let f = r.dot(d.su);
        let g = r.dot(d.sv);
        let a11 = d.su.dot(d.su) + r.dot(d.suu);
        let a12 = d.su.dot(d.sv) + r.dot(d.suv);
        let a22 = d.sv.dot(d.sv) + r.dot(d.svv);
        let det = a11 * a22 - a12 * a12;
        let (mut du, mut dv) = if det.abs() > 1e-300 && det > 0.0 {
            ((-f * a22 + g * a12) / det, (-g * a11 + f * a12) / det)
        } else {
            // Not a descent Newton system: a gradient step scaled by |s_u|².
            let e = d.su.length_squared().max(1e-300);
            let gg = d.sv.length_squared().max(1e-300);
            (-f / e, -g / gg)
        };
        // On an open edge of the domain with the step pointing out of it,
        // where asked, the nearest point along that edge: Newton's method
        // in the other parameter alone (the joint step, cut at the edge,
        // holds the foot there at the wrong place along it).
        let pinned = |t: f64, dt: f64, (a, b): (f64, f64), closed: bool| {
            !closed && ((t >= b && dt > 0.0) || (t <= a && dt < 0.0))
        };
        match (
            options.slide_on_edges && pinned(u, du, (u0, u1), closed[0]),
            options.slide_on_edges && pinned(v, dv, (v0, v1), closed[1]),
        ) {
            (true, true) => (du, dv) = (0.0, 0.0),
            (false, true) => {
                let e = if a11 > 0.0 {
                    a11
                } else {
                    d.su.length_squared().max(1e-300)
                };
                (du, dv) = (-f / e, 0.0);
            }
            (true, false) => {
                let e = if a22 > 0.0 {
                    a22
                } else {
                    d.sv.length_squared().max(1e-300)
                };
                (du, dv) = (0.0, -g / e);
            }
            (false, false) => {}
        }
        // Keep the step inside the domain, going round a closed direction
        // (a seam) instead of stopping at it.
        from = options.descend.then_some(StepFrom {
            start: (u, v),
            distance: dist,
            step: (du, dv),
            halved: 0,
        });
        let nu = wrap_or_clamp(u + du, (u0, u1), closed[0]);
        let nv = wrap_or_clamp(v + dv, (v0, v1), closed[1]);
        du = nu - u;
        dv = nv - v;
        u = nu;
        v = nv;
        let step = d.su * du + d.sv * dv;
        if options.settled(step, d.point) {
            converged = Some(d.point + step);
            break;
        }
    }
    let point = converged.unwrap_or_else(|| s.point(u, v));
    Projection {
        u,
        v,
        point,
        distance: point.distance(p),
        normal,
    }
}

/// The first-order (Gauss and Newton) step of [`refine`] from `(u, v)`
/// towards the foot of `p`: the new parameters and the step in model
/// space; `None` where it is not a plain step inside the domain (a
/// degenerate system, or a step that leaves the domain, which the full
/// step handles).
fn first_order_step(
    d: &SurfaceDerivs,
    p: DVec3,
    (u, v): (f64, f64),
    [(u0, u1), (v0, v1)]: [(f64, f64); 2],
) -> Option<(f64, f64, DVec3)> {
    let r = d.point - p;
    let (f, g) = (r.dot(d.su), r.dot(d.sv));
    let (a11, a12, a22) = (d.su.dot(d.su), d.su.dot(d.sv), d.sv.dot(d.sv));
    let det = a11 * a22 - a12 * a12;
    if !(det > 1e-300) {
        return None;
    }
    let (du, dv) = ((-f * a22 + g * a12) / det, (-g * a11 + f * a12) / det);
    let (nu, nv) = (u + du, v + dv);
    ((u0..=u1).contains(&nu) && (v0..=v1).contains(&nv)).then(|| (nu, nv, d.su * du + d.sv * dv))
}

/// A Newton step of [`refine`]: where it started, that point's distance,
/// the step as asked (before wrapping round a seam) and how often it was
/// halved.
#[derive(Clone, Copy)]
struct StepFrom {
    start: (f64, f64),
    distance: f64,
    step: (f64, f64),
    halved: usize,
}

/// `t` clamped into `range`, or carried round when the surface is closed
/// across that range.
fn wrap_or_clamp(t: f64, range: (f64, f64), closed: bool) -> f64 {
    let (a, b) = range;
    if t >= a && t <= b {
        return t;
    }
    if closed {
        let len = b - a;
        let w = (t - a).rem_euclid(len) + a;
        w.clamp(a, b)
    } else {
        t.clamp(a, b)
    }
}

/// Closest point of the surface to `p`, using a prepared seed grid.
pub fn closest_point_with(
    s: &NurbsSurface,
    grid: &SeedGrid,
    p: DVec3,
    options: &ProjectOptions,
) -> Projection {
    let mut seeds = Vec::with_capacity(options.candidates);
    grid.nearest(p, options.candidates.max(1), &mut seeds);
    let mut best: Option<Projection> = None;
    for &(_, u, v, _) in &seeds {
        let pr = refine(s, p, u, v, options);
        if best.is_none_or(|b| pr.distance < b.distance) {
            best = Some(pr);
        }
    }
    best.unwrap_or_else(|| refine(s, p, s.domain()[0].0, s.domain()[1].0, options))
}

/// Closest point to `p` of the part of the surface that `region` holds
/// (a trimmed face's region, by its parameters): refined from the grid
/// seeds inside it, kept where the foot stays inside; `None` where none
/// does. (The nearest point of a trimmed region is such a foot or on its
/// boundary, which this leaves to the caller: where the whole surface's
/// nearest point lies outside the region, another local minimum inside
/// can be nearer than the boundary.)
pub fn closest_point_within(
    s: &NurbsSurface,
    grid: &SeedGrid,
    p: DVec3,
    options: &ProjectOptions,
    region: &dyn Fn(f64, f64) -> bool,
) -> Option<Projection> {
    let mut seeds = Vec::with_capacity(options.candidates);
    grid.nearest_in(p, options.candidates.max(1), region, &mut seeds);
    seeds
        .iter()
        .map(|&(_, u, v, _)| refine(s, p, u, v, options))
        .filter(|pr| region(pr.u, pr.v))
        .min_by(|a, b| a.distance.total_cmp(&b.distance))
}

/// Closest point of the surface to `p`.
pub fn closest_point(s: &NurbsSurface, p: DVec3, options: &ProjectOptions) -> Projection {
    let grid = SeedGrid::new(s, options);
    closest_point_with(s, &grid, p, options)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::NurbsCurve;
    use std::f64::consts::{PI, TAU};

    /// The plane patch `(u, v + u^2 / 2, 0)` over `[0, 1]^2` and the point
    /// `(1.5, 0.9, 1)`: its nearest point is `(1, 0.9, 0)` on the edge
    /// `u = 1` (at `v = 0.4`). Newton's joint step, cut at the edge, holds
    /// the foot at the wrong `v` (it walks to the corner); sliding along
    /// the edge finds it.
    #[test]
    fn descending_steps_never_end_farther_than_they_start() {
        // A fan: the row v = 0 collapsed on the apex (a ruled cap's split
        // point), the row v = 1 a wavy quintic in x. Near the apex the
        // parameter u barely moves the point, and Newton's steps in it
        // overshoot across the domain.
        let zs = [0.0, 1.0, -1.0, 1.0, -1.0, 0.0];
        let points: Vec<DVec3> = (0..2)
            .flat_map(|j| {
                zs.iter()
                    .enumerate()
                    .map(move |(i, &z)| DVec3::new(i as f64 / 5.0, 1.0, 0.3 * z) * j as f64)
            })
            .collect();
        let s = NurbsSurface::new(crate::SurfaceSpec {
            degree: (5, 1),
            count: (6, 2),
            knots: (
                vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
                vec![0.0, 0.0, 1.0, 1.0],
            ),
            weights: vec![1.0; points.len()],
            points,
            domain: None,
            periodic: [false, false],
        })
        .unwrap();
        let descend = ProjectOptions {
            descend: true,
            ..Default::default()
        };
        let mut uphill = 0;
        for i in 0..=20 {
            for j in 1..=10 {
                for k in 0..=10 {
                    let (u0, v0) = (i as f64 / 20.0, j as f64 / 50.0);
                    let p = DVec3::new(-0.5 + 0.2 * k as f64, 0.3, 0.4);
                    let start = s.point(u0, v0).distance(p);
                    let pr = refine(&s, p, u0, v0, &descend);
                    assert!(pr.distance <= start + 1e-12, "{u0} {v0}, {p}: {pr:?}");
                    let plain = refine(&s, p, u0, v0, &ProjectOptions::default());
                    if plain.distance > start + 1e-9 {
                        uphill += 1;
                    }
                }
            }
        }
        // (Without, Newton's method does end farther than it starts.)
        assert!(uphill > 0, "{uphill}");
    }

    /// A quarter cylinder of radius 10 (a rational quadratic arc swept
    /// along z): from a start near the foot, the first-order start ends
    /// where Newton's method does, to 1e-12 mm, for points outside and
    /// inside up to nine tenths of the way to the axis (where the
    /// distance times the curvature, which that step leaves out, is
    /// 0.9); and from a start far from it, where it falls back to the
    /// full steps, too. The distance is the radial one.
    #[test]
    fn a_first_order_start_ends_where_newton_s_method_does() {
        let (r, h) = (std::f64::consts::FRAC_1_SQRT_2, 10.0);
        let arc = [
            DVec3::new(10.0, 0.0, 0.0),
            DVec3::new(10.0, 10.0, 0.0),
            DVec3::new(0.0, 10.0, 0.0),
        ];
        let points: Vec<DVec3> = (0..2)
            .flat_map(|j| arc.map(|p| p + DVec3::new(0.0, 0.0, h * j as f64)))
            .collect();
        let s = NurbsSurface::new(crate::SurfaceSpec {
            degree: (2, 1),
            count: (3, 2),
            knots: (vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0], vec![0.0, 0.0, 1.0, 1.0]),
            weights: vec![1.0, r, 1.0, 1.0, r, 1.0],
            points,
            domain: None,
            periodic: [false, false],
        })
        .unwrap();
        let plain = ProjectOptions {
            step_tolerance: 1e-8,
            slide_on_edges: true,
            descend: true,
            ..Default::default()
        };
        let first = ProjectOptions {
            first_order_start: true,
            ..plain
        };
        for i in 1..20 {
            for radius in [1.0, 5.0, 9.0, 9.99, 10.001, 10.5, 20.0] {
                let (u, v) = (i as f64 / 20.0, 0.3);
                let foot = s.point(u, v);
                let p = DVec3::new(foot.x * radius / 10.0, foot.y * radius / 10.0, foot.z);
                let exact = (radius - 10.0f64).abs();
                for (du, dv) in [(0.0, 0.0), (1e-7, -1e-7), (1e-4, 2e-4), (0.2, -0.2)] {
                    let (u0, v0) = ((u + du).clamp(0.0, 1.0), v + dv);
                    let a = refine(&s, p, u0, v0, &plain);
                    let b = refine(&s, p, u0, v0, &first);
                    assert!(
                        (a.distance - b.distance).abs() <= 1e-12,
                        "{p} from {u0} {v0}: {a:?} {b:?}"
                    );
                    assert!(
                        (b.distance - exact).abs() <= 1e-9,
                        "{p} from {u0} {v0}: {b:?}, {exact}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_foot_on_the_domain_edge_slides_along_it() {
        let (xs, ys) = ([0.0, 0.5, 1.0], [0.0, 0.0, 0.5]);
        let points: Vec<DVec3> = (0..2)
            .flat_map(|j| (0..3).map(move |i| DVec3::new(xs[i], ys[i] + j as f64, 0.0)))
            .collect();
        let s = NurbsSurface::new(crate::SurfaceSpec {
            degree: (2, 1),
            count: (3, 2),
            knots: (vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0], vec![0.0, 0.0, 1.0, 1.0]),
            weights: vec![1.0; points.len()],
            points,
            domain: None,
            periodic: [false, false],
        })
        .unwrap();
        let p = DVec3::new(1.5, 0.9, 1.0);
        let want = DVec3::new(1.0, 0.9, 0.0);
        let slide = ProjectOptions {
            slide_on_edges: true,
            ..Default::default()
        };
        let pr = refine(&s, p, 0.5, 0.5, &slide);
        assert!((pr.point - want).length() < 1e-9, "{:?}", pr.point);
        assert!((pr.v - 0.4).abs() < 1e-9 && pr.u == 1.0);
        // Held where the joint step was cut, it is off.
        let held = refine(&s, p, 0.5, 0.5, &ProjectOptions::default());
        assert!(held.distance > pr.distance + 1e-3, "{:?}", held.point);
    }

    /// The seed grid's scan that skips far runs of points picks the same
    /// candidates, in the same order, as a plain scan of every point: on
    /// a sphere (its poles' coincident points among them), from points
    /// near and far, inside and out.
    #[test]
    fn the_seed_scan_skipping_far_runs_is_the_plain_scan() {
        let arc =
            NurbsCurve::arc(DVec3::ZERO, DVec3::X, DVec3::Z, 50.0, -PI / 2.0, PI / 2.0).unwrap();
        let s = NurbsSurface::revolve(&arc, DVec3::ZERO, DVec3::Z, 0.0, TAU).unwrap();
        let grid = SeedGrid::new(&s, &ProjectOptions::default());
        assert!(
            grid.points.len() > 4 * SEED_RUN * SEED_RUN,
            "{}",
            grid.points.len()
        );
        // The plain scan, as the grid's was before it skipped runs: every
        // point offered in storage order.
        let plain = |p: DVec3, k: usize| {
            let mut out: Vec<(f64, f64, f64, usize)> = Vec::new();
            let same = SEED_COINCIDENCE * (1.0 + p.length());
            for idx in 0..grid.points.len() {
                grid.offer(idx, p, (k, same), &|_, _| true, &mut out);
            }
            out
        };
        let mut out = Vec::new();
        for n in 0..400 {
            let (a, b) = (0.37 * n as f64, 0.11 * n as f64);
            let r = [0.0, 1.0, 30.0, 49.9, 50.0, 50.2, 80.0, 500.0][n % 8];
            let p = r * DVec3::new(b.cos() * a.cos(), b.cos() * a.sin(), b.sin());
            for k in [1, 4, 9] {
                grid.nearest(p, k, &mut out);
                assert_eq!(out, plain(p, k), "p {p}, k {k}");
            }
        }
    }

    /// An elliptic cylinder (semi-axes 100 and 50 mm) and a point 5 mm off
    /// its axis towards the minor axis's end at y = 50: the distance has
    /// local minima at both ends of the minor axis (45 and 55 mm away).
    /// Within the half y < 0, which the surface's nearest point is not in,
    /// the nearest is the other minimum, inside that half, not its
    /// boundary (the major axis's ends, 100 mm away).
    #[test]
    fn the_nearest_point_within_a_region_is_its_own_local_minimum() {
        let line = NurbsCurve::line(DVec3::new(50.0, 0.0, -10.0), DVec3::new(50.0, 0.0, 10.0));
        let s = NurbsSurface::revolve(&line, DVec3::ZERO, DVec3::Z, 0.0, TAU)
            .unwrap()
            .transformed(&glam::DAffine3::from_scale(DVec3::new(2.0, 1.0, 1.0)));
        let options = ProjectOptions::default();
        let grid = SeedGrid::new(&s, &options);
        let p = DVec3::new(0.0, 5.0, 0.0);
        let whole = closest_point_with(&s, &grid, p, &options);
        assert!(
            (whole.point - DVec3::new(0.0, 50.0, 0.0)).length() < 1e-6,
            "{:?}",
            whole.point
        );
        let below = |u: f64, v: f64| s.point(u, v).y < 0.0;
        let within = closest_point_within(&s, &grid, p, &options, &below).unwrap();
        assert!(
            (within.point - DVec3::new(0.0, -50.0, 0.0)).length() < 1e-6
                && (within.distance - 55.0).abs() < 1e-9,
            "{:?} at {}",
            within.point,
            within.distance
        );
        // A region whose nearest point is on its boundary has no foot
        // inside it: the whole surface's foot lies beyond.
        let beside = |u: f64, v: f64| {
            let q = s.point(u, v);
            q.x > 60.0 && q.y > 0.0
        };
        assert!(closest_point_within(&s, &grid, p, &options, &beside).is_none());
    }

    #[test]
    fn projects_onto_sphere_radially() {
        let arc =
            NurbsCurve::arc(DVec3::ZERO, DVec3::X, DVec3::Z, 50.0, -PI / 2.0, PI / 2.0).unwrap();
        let s = NurbsSurface::revolve(&arc, DVec3::ZERO, DVec3::Z, 0.0, TAU).unwrap();
        let opts = ProjectOptions::default();
        for q in [
            DVec3::new(10.0, 20.0, 30.0),
            DVec3::new(-70.0, 3.0, -20.0),
            DVec3::new(0.1, -80.0, 1.0),
        ] {
            let pr = closest_point(&s, q, &opts);
            let want = q.normalize() * 50.0;
            assert!(
                (pr.point - want).length() < 1e-9,
                "{:?} vs {want}",
                pr.point
            );
            assert!((pr.distance - (q.length() - 50.0).abs()).abs() < 1e-9);
        }
    }
}
