//! Preparing a face: its sampling grid through the knots and the
//! critical points of its height (summits and hollows become grid
//! vertices), and the exact crossing of a plane with a grid edge.

use glam::{DVec2, DVec3, DVec4};
use trusurf_geometry::bezier::PieceNets;
use trusurf_geometry::numeric::{dist_point_segment, CONVERGED_STEP, POLE_NUDGE, VERTICAL_NORMAL};
use trusurf_geometry::{BoundaryCurve, Face, NurbsSurface, TrimSource};

use super::trim::{with_height_extremes, BOUNDARY_SAMPLES_PER_SPAN};
use super::*;

/// Rounds of splitting cells that are not certified (see
/// [`uncertified_cells`]).
pub const CERTIFY_ROUNDS: usize = 4;

/// True when the height over a cell, by its Bezier net `z[l][i]`
/// (projected, positive weights), is monotone across the cell in `u` or in
/// `v` (the columns', or rows', ranges separated) and along each of its
/// four edges, or when the whole net lies within `flat` of one height:
/// then every plane meets each edge at most once and crosses the cell in at
/// most one piece per iso-line, so the cell's corners tell every piece.
#[cfg(test)]
fn certified(net: &[DVec4], p: usize, q: usize, flat: f64) -> bool {
    split_needed(net, p, q, flat) == (false, false)
}

/// Which ways a cell must be split to be certified (see [`certified`]):
/// `(in u, in v)`. An edge along `u` that is not monotone needs a split in
/// `u`, one along `v` a split in `v`; a cell monotone neither way across
/// needs both.
fn split_needed(net: &[DVec4], p: usize, q: usize, flat: f64) -> (bool, bool) {
    let z = |i: usize, l: usize| {
        let c = net[l * (p + 1) + i];
        c.z / c.w
    };
    let range = |it: &mut dyn Iterator<Item = f64>| {
        it.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        })
    };
    let all = range(
        &mut (0..=q)
            .flat_map(|l| (0..=p).map(move |i| (i, l)))
            .map(|(i, l)| z(i, l)),
    );
    if all.1 - all.0 <= flat {
        return (false, false);
    }
    let col = |i: usize| range(&mut (0..=q).map(|l| z(i, l)));
    let row = |l: usize| range(&mut (0..=p).map(|i| z(i, l)));
    let separated = |r: &dyn Fn(usize) -> (f64, f64), n: usize| {
        (0..n).all(|k| r(k + 1).0 > r(k).1) || (0..n).all(|k| r(k + 1).1 < r(k).0)
    };
    let across = separated(&col, p) || separated(&row, q);
    let monotone = |seq: Vec<f64>| {
        seq.windows(2).all(|w| w[1] >= w[0]) || seq.windows(2).all(|w| w[1] <= w[0])
    };
    let u_edges = monotone((0..=p).map(|i| z(i, 0)).collect())
        && monotone((0..=p).map(|i| z(i, q)).collect());
    let v_edges = monotone((0..=q).map(|l| z(0, l)).collect())
        && monotone((0..=q).map(|l| z(p, l)).collect());
    if !across {
        return (true, true);
    }
    (!u_edges, !v_edges)
}

/// The midlines (in `u` and in `v`) of the grid cells that are not
/// certified and can be split: cells that hold a horizontal point (a
/// summit, hollow or saddle, which no split certifies; summits are grid
/// vertices already), that cross a knot or whose net is smaller than
/// `min_size` are left as they are.
fn uncertified_cells(
    nets: &mut PieceNets<'_>,
    s: &NurbsSurface,
    us: &[f64],
    vs: &[f64],
    crit: &[(f64, f64, f64, bool)],
    min_size: f64,
) -> (Vec<f64>, Vec<f64>) {
    let (p, q) = s.degree();
    let flat = CERTIFY_FLAT * s.control_bbox().size().length();
    let (mut add_u, mut add_v) = (Vec::new(), Vec::new());
    let mut net = Vec::new();
    for j in 0..vs.len().saturating_sub(1) {
        for i in 0..us.len().saturating_sub(1) {
            let (cu, cv) = ((us[i], us[i + 1]), (vs[j], vs[j + 1]));
            let holds_critical = crit
                .iter()
                .any(|c| c.0 >= cu.0 && c.0 <= cu.1 && c.1 >= cv.0 && c.1 <= cv.1);
            if holds_critical {
                continue;
            }
            if !nets.cell_net(cu, cv, &mut net) {
                continue;
            }
            let (in_u, in_v) = split_needed(&net, p, q, flat);
            if !in_u && !in_v {
                continue;
            }
            let mut b = Aabb::EMPTY;
            for c in &net {
                b.include(c.truncate() / c.w);
            }
            if b.size().length() <= min_size {
                continue;
            }
            if in_u {
                add_u.push(0.5 * (cu.0 + cu.1));
            }
            if in_v {
                add_v.push(0.5 * (cv.0 + cv.1));
            }
        }
    }
    (add_u, add_v)
}

/// A cell whose net lies within this fraction of the surface's size of one
/// height is flat: certified (a plane at that height is the horizontal-face
/// case, handled apart).
pub const CERTIFY_FLAT: f64 = 1e-12;

pub(super) fn merge_sorted(mut v: Vec<f64>, extra: &[f64], min_gap: f64) -> Vec<f64> {
    v.extend_from_slice(extra);
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() <= min_gap);
    v
}

/// Largest `sin^2` of the slope at a grid vertex from which Newton's method
/// looks for a horizontal point nearby.
pub(super) const SLOPE_CANDIDATE: f64 = 0.05;

/// A vertex whose `sin^2` of slope is below this is horizontal itself (a
/// ridge or a flat region, where Newton's system is singular).
pub(super) const SLOPE_FLAT: f64 = 1e-24;

/// Whether the surface normal at `(u, v)` is vertical (at a degenerate
/// point, a pole, the normal just inside the domain is used: a zero height
/// gradient there can come from the collapsed parameterisation alone).
pub(super) fn normal_is_vertical(s: &NurbsSurface, u: f64, v: f64) -> bool {
    let [(u0, u1), (v0, v1)] = s.domain();
    let n = s.derivs(u, v).natural_normal().or_else(|| {
        let (um, vm) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
        s.derivs(u + POLE_NUDGE * (um - u), v + POLE_NUDGE * (vm - v))
            .natural_normal()
    });
    n.is_some_and(|n| n.z.abs() >= 1.0 - VERTICAL_NORMAL)
}

/// Squared length of a parameter derivative, against the other's, below
/// which the iso-line along it collapses to a point (a pole).
pub(super) const POLE_RATIO: f64 = 1e-12;

/// Largest `|det|` of the height's Hessian, against the square of its
/// largest diagonal entry, at which it is singular along one direction.
pub(super) const RIDGE_RATIO: f64 = 1e-9;

/// The parameter direction (0 for `u`, 1 for `v`) along which the height
/// is constant to second order at a point with derivatives `d`, where it
/// is so along an iso-parameter line (the ridge or valley of a surface of
/// revolution about a vertical axis runs along its circles): `None`
/// otherwise, and at a pole (where the iso-line collapses to a point and
/// the height is constant along it for that reason alone).
pub(super) fn ridge_direction(d: &trusurf_geometry::SurfaceDerivs) -> Option<usize> {
    let (a, b, c) = (d.suu.z, d.suv.z, d.svv.z);
    let big = a.abs().max(c.abs());
    if !(big > 0.0) || (a * c - b * b).abs() > RIDGE_RATIO * big * big {
        return None;
    }
    // Singular, with the null direction along u (a = b = 0) or along v.
    let k = if b.abs() > RIDGE_RATIO.sqrt() * big {
        return None;
    } else if c.abs() >= a.abs() {
        0
    } else {
        1
    };
    let (lu, lv) = (d.su.length_squared(), d.sv.length_squared());
    let (along, across) = if k == 0 { (lu, lv) } else { (lv, lu) };
    (along > POLE_RATIO * across).then_some(k)
}

/// Points where the surface is horizontal (`z_u = z_v = 0`: maxima, minima,
/// saddles, and flat ridges or regions), as `(u, v, z)`: Newton's method
/// on the height gradient from the grid vertices where the slope is
/// locally least, kept inside the domain. The flag is true for a strict
/// summit or hollow (the height's Hessian is definite).
pub(super) fn horizontal_points(
    s: &NurbsSurface,
    us: &[f64],
    vs: &[f64],
) -> Vec<(f64, f64, f64, bool)> {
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
            let definite = curves_one_way(&d);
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

/// Root of `z(t) - h` on an iso-parameter segment `[a, b]` whose end
/// heights straddle `h` (regula falsi safeguarded Newton).
#[allow(clippy::too_many_arguments)]
pub(super) fn root_on_iso(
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
impl<'m> Sectioner<'m> {
    pub(super) fn grid(f: &'m Face, o: &SectionOptions) -> FaceGrid<'m> {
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
        let du = SAME_PARAMETER * (s.domain()[0].1 - s.domain()[0].0);
        let dv = SAME_PARAMETER * (s.domain()[1].1 - s.domain()[1].0);
        if !summits.is_empty() {
            let cu: Vec<f64> = summits.iter().map(|c| c.0).collect();
            let cv: Vec<f64> = summits.iter().map(|c| c.1).collect();
            us = merge_sorted(us, &cu, du);
            vs = merge_sorted(vs, &cv, dv);
        }
        // A ridge or valley along an iso-parameter line (a torus's top
        // circle) becomes a grid line too: a plane just below it cuts two
        // curves close on either side, which no grid line near it would
        // see.
        let (mut ridge_u, mut ridge_v) = (Vec::new(), Vec::new());
        for c in crit.iter().filter(|c| !c.3) {
            match ridge_direction(&s.derivs(c.0, c.1)) {
                Some(0) => ridge_v.push(c.1),
                Some(_) => ridge_u.push(c.0),
                None => {}
            }
        }
        us = merge_sorted(us, &ridge_u, du);
        vs = merge_sorted(vs, &ridge_v, dv);
        // Certification: cells are split until, by their exact Bezier nets,
        // the height is monotone across each one and along each of its
        // edges, so that marching their corners cannot miss a piece of any
        // section (a small loop or a fold inside the cell).
        let mut nets = PieceNets::new(s);
        for _ in 0..CERTIFY_ROUNDS {
            let (add_u, add_v) =
                uncertified_cells(&mut nets, s, &us, &vs, &crit, o.chord_tolerance);
            if (add_u.is_empty() && add_v.is_empty())
                || us.len() + add_u.len() > o.grid_max + 1
                || vs.len() + add_v.len() > o.grid_max + 1
            {
                break;
            }
            us = merge_sorted(us, &add_u, du);
            vs = merge_sorted(vs, &add_v, dv);
        }
        let xyz = eval(&us, &vs);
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
                    let pts = with_height_extremes(&c, c.sample(BOUNDARY_SAMPLES_PER_SPAN));
                    (c, pts)
                })
                .collect()
        } else {
            Vec::new()
        };
        let boundary_sag: Vec<Vec<f64>> = boundary
            .iter()
            .map(|(c, pts): &(BoundaryCurve<'m>, Vec<(f64, DVec3)>)| {
                pts.windows(2)
                    .map(|w| chord_sagitta(c, w[0], w[1]))
                    .collect()
            })
            .collect();
        let boundary_boxes = boundary
            .iter()
            .zip(&boundary_sag)
            .map(|((_, pts), sag)| super::boxes::ChunkBoxes::of_chords(pts, sag))
            .collect();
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
            boundary_boxes,
            boundary_sag,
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
    pub(super) fn edge_crossing(&self, fi: usize, h: f64, e: usize) -> SectionPoint {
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
}

/// How far the boundary curve `c` may stray from its chord between the
/// samples `a` and `b`: [`SAGITTA_SAFETY`] times its largest distance
/// from the chord at the quarter points of the parameter interval (a
/// sample chord spans a small part of one polynomial piece, where the
/// curve is close to a parabola: its largest distance is at the middle).
pub(super) fn chord_sagitta(c: &BoundaryCurve<'_>, a: (f64, DVec3), b: (f64, DVec3)) -> f64 {
    let most = [0.25, 0.5, 0.75]
        .iter()
        .map(|&s| dist_point_segment(c.point(a.0 + s * (b.0 - a.0)), a.1, b.1))
        .fold(0.0, f64::max);
    SAGITTA_SAFETY * most
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_boundary_chord_sagitta_bounds_the_arc() {
        // Chords of a circle of radius 10 sampled as the grid samples its
        // boundaries: the bound is at least the exact sagitta r (1 - cos
        // (a / 2)) of each chord, and zero on a straight line.
        let r = 10.0;
        let c = trusurf_geometry::NurbsCurve::arc(DVec3::ZERO, DVec3::X, DVec3::Y, r, 0.0, 3.0)
            .unwrap();
        let b = BoundaryCurve::Model(c);
        let pts = b.sample(BOUNDARY_SAMPLES_PER_SPAN);
        for w in pts.windows(2) {
            let angle = w[0].1.angle_between(w[1].1);
            let exact = r * (1.0 - (0.5 * angle).cos());
            let bound = chord_sagitta(&b, w[0], w[1]);
            assert!(bound >= exact && bound <= 3.0 * exact, "{bound} {exact}");
        }
        let line =
            BoundaryCurve::Model(trusurf_geometry::NurbsCurve::line(DVec3::ZERO, DVec3::ONE));
        let pts = line.sample(BOUNDARY_SAMPLES_PER_SPAN);
        assert!(chord_sagitta(&line, pts[0], pts[1]) < 1e-15);
    }

    /// A bilinear-by-quadratic net with heights `z[l][i]` and unit weights.
    fn net(z: [[f64; 2]; 3]) -> Vec<DVec4> {
        let mut out = Vec::new();
        for (l, row) in z.iter().enumerate() {
            for (i, &h) in row.iter().enumerate() {
                out.push(DVec4::new(i as f64, l as f64, h, 1.0));
            }
        }
        out
    }

    #[test]
    fn certification_tells_monotone_cells_from_folds() {
        // Rising in u across every row, edges monotone: certified.
        assert!(certified(
            &net([[0.0, 1.0], [0.1, 1.1], [0.2, 1.3]]),
            1,
            2,
            1e-12
        ));
        // The same, but one edge up and down (a plane at 0.15 meets it
        // twice): not certified.
        assert!(!certified(
            &net([[0.0, 1.0], [0.2, 1.3], [0.1, 1.1]]),
            1,
            2,
            1e-12
        ));
        // A valley along v inside the cell (edges not monotone in v) but
        // the columns separated in u: still not certified (a plane can
        // cross an edge twice).
        assert!(!certified(
            &net([[0.0, 1.0], [-0.3, 0.6], [0.0, 1.0]]),
            1,
            2,
            1e-12
        ));
        // Columns overlapping and rows overlapping: not certified.
        assert!(!certified(
            &net([[0.0, 0.5], [0.6, 0.1], [0.0, 0.4]]),
            1,
            2,
            1e-12
        ));
        // Flat: certified.
        assert!(certified(
            &net([[2.0, 2.0], [2.0, 2.0], [2.0, 2.0]]),
            1,
            2,
            1e-12
        ));
        // Rising in v through every column and monotone edges: certified.
        assert!(certified(
            &net([[0.0, 0.1], [1.0, 1.05], [2.0, 2.2]]),
            1,
            2,
            1e-12
        ));
    }
}
