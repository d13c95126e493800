//! Preparing a face: its sampling grid through the knots and the
//! critical points of its height (summits and hollows become grid
//! vertices), and the exact crossing of a plane with a grid edge.

use glam::{DVec2, DVec3};
use trusurf_geometry::numeric::{CONVERGED_STEP, POLE_NUDGE, VERTICAL_NORMAL};
use trusurf_geometry::{Face, NurbsSurface, TrimSource};

use super::trim::BOUNDARY_SAMPLES_PER_SPAN;
use super::*;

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
