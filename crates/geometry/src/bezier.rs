//! Bezier pieces of a NURBS surface: the exact control net of the surface
//! over a parameter rectangle inside one polynomial piece (knot insertion
//! to full multiplicity, then de Casteljau subdivision), in homogeneous
//! coordinates. With positive weights the net bounds the surface (convex
//! hull) and its control polygons bound the number of sign changes of any
//! coordinate minus a level (variation diminishing), which is what a
//! certified section needs.

use glam::DVec4;

use crate::NurbsSurface;

/// Relative tolerance (of a knot span) within which a rectangle's side
/// counts as on the span's end.
const SPAN_EDGE: f64 = 1e-12;

/// Inserts knot `t` once into a B-spline of degree `p` (Boehm).
fn insert_knot(knots: &mut Vec<f64>, ctrl: &mut Vec<DVec4>, p: usize, t: f64) {
    let n = ctrl.len();
    // Span k: knots[k] <= t < knots[k + 1], within p..n.
    let mut k = p;
    while k + 1 < n && knots[k + 1] <= t {
        k += 1;
    }
    let mut out = Vec::with_capacity(n + 1);
    for i in 0..=n {
        let q = if i + p <= k {
            ctrl[i]
        } else if i > k {
            ctrl[i - 1]
        } else {
            let d = knots[i + p] - knots[i];
            let a = if d > 0.0 { (t - knots[i]) / d } else { 0.0 };
            ctrl[i - 1] * (1.0 - a) + ctrl[i] * a
        };
        out.push(q);
    }
    knots.insert(k + 1, t);
    *ctrl = out;
}

/// The Bezier control points of a B-spline (local knots `knots`, points
/// `ctrl`, degree `p`) over `[a, b]`, which lies inside one of its spans.
fn bezier_over(mut knots: Vec<f64>, mut ctrl: Vec<DVec4>, p: usize, a: f64, b: f64) -> Vec<DVec4> {
    // The span that holds [a, b]: full multiplicity at its ends.
    let mid = 0.5 * (a + b);
    let mut k = p;
    while k + 1 < ctrl.len() && knots[k + 1] <= mid {
        k += 1;
    }
    let (lo, hi) = (knots[k], knots[k + 1]);
    for t in [lo, hi] {
        let m = knots.iter().filter(|&&x| x == t).count();
        for _ in m..p {
            insert_knot(&mut knots, &mut ctrl, p, t);
        }
    }
    let mut k = p;
    while k + 1 < ctrl.len() && knots[k + 1] <= mid {
        k += 1;
    }
    let mut seg: Vec<DVec4> = ctrl[k - p..=k].to_vec();
    // de Casteljau: keep [a, b] of [lo, hi].
    let len = hi - lo;
    let (ta, tb) = ((a - lo) / len, (b - lo) / len);
    split_left(&mut seg, tb);
    if tb > 0.0 {
        split_right(&mut seg, ta / tb);
    }
    seg
}

/// The left part `[0, t]` of a Bezier segment, in place.
fn split_left(seg: &mut [DVec4], t: f64) {
    let n = seg.len();
    for r in 1..n {
        for i in (r..n).rev() {
            seg[i] = seg[i - 1] * (1.0 - t) + seg[i] * t;
        }
    }
}

/// The right part `[t, 1]` of a Bezier segment, in place.
fn split_right(seg: &mut [DVec4], t: f64) {
    let n = seg.len();
    for r in 1..n {
        for i in 0..n - r {
            seg[i] = seg[i] * (1.0 - t) + seg[i + 1] * t;
        }
    }
}

/// The exact homogeneous Bezier net of `s` over `[ua, ub] x [va, vb]`,
/// `(p + 1) x (q + 1)` points with `u` fastest; `None` when the rectangle
/// crosses a knot (it is not one polynomial piece) or the surface is an
/// offset (its net is its base's).
pub fn cell_net(
    s: &NurbsSurface,
    (ua, ub): (f64, f64),
    (va, vb): (f64, f64),
) -> Option<Vec<DVec4>> {
    if s.offset_distance() != 0.0 || !(ub > ua) || !(vb > va) {
        return None;
    }
    let (p, q) = s.degree();
    let (nu, nv) = s.control_count();
    let (ku, kv) = s.knots();
    let span = |knots: &[f64], deg: usize, n: usize, a: f64, b: f64| {
        let mid = 0.5 * (a + b);
        let mut k = deg;
        while k + 1 < n && knots[k + 1] <= mid {
            k += 1;
        }
        let (lo, hi) = (knots[k], knots[k + 1]);
        let e = SPAN_EDGE * (hi - lo);
        (a >= lo - e && b <= hi + e).then_some(k)
    };
    let su = span(ku, p, nu, ua, ub)?;
    let sv = span(kv, q, nv, va, vb)?;
    let (ua, ub) = (ua.max(ku[su]), ub.min(ku[su + 1]));
    let (va, vb) = (va.max(kv[sv]), vb.min(kv[sv + 1]));
    let ctrl = s.control();
    // Each row that bears on the v-span, to Bezier form in u.
    let rows: Vec<Vec<DVec4>> = (sv - q..=sv)
        .map(|j| {
            let local: Vec<DVec4> = (su - p..=su).map(|i| ctrl[j * nu + i]).collect();
            let knots = ku[su - p..=su + p + 1].to_vec();
            bezier_over(knots, local, p, ua, ub)
        })
        .collect();
    // Then each column to Bezier form in v.
    let mut net = vec![DVec4::ZERO; (p + 1) * (q + 1)];
    for i in 0..=p {
        let col: Vec<DVec4> = rows.iter().map(|r| r[i]).collect();
        let knots = kv[sv - q..=sv + q + 1].to_vec();
        for (l, c) in bezier_over(knots, col, q, va, vb).into_iter().enumerate() {
            net[l * (p + 1) + i] = c;
        }
    }
    Some(net)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SurfaceSpec;
    use glam::DVec3;

    /// The net's Bezier patch evaluated at the cell's corners and middle
    /// equals the surface there.
    #[test]
    fn the_cell_net_is_the_surface() {
        // Bicubic, 6 x 5 net, uneven knots, rational.
        let (nu, nv) = (6, 5);
        let mut points = Vec::new();
        let mut weights = Vec::new();
        for j in 0..nv {
            for i in 0..nu {
                let (x, y) = (i as f64 * 10.0, j as f64 * 8.0);
                points.push(DVec3::new(x, y, (0.3 * x).sin() * 5.0 + 0.01 * x * y));
                weights.push(1.0 + 0.1 * ((i + 2 * j) % 3) as f64);
            }
        }
        let s = NurbsSurface::new(SurfaceSpec {
            degree: (3, 2),
            count: (nu, nv),
            knots: (
                vec![0.0, 0.0, 0.0, 0.0, 0.3, 0.5, 1.0, 1.0, 1.0, 1.0],
                vec![0.0, 0.0, 0.0, 0.4, 0.7, 1.0, 1.0, 1.0],
            ),
            points,
            weights,
            domain: None,
            periodic: [false, false],
        })
        .unwrap();
        let (p, q) = s.degree();
        let bern = |n: usize, k: usize, t: f64| {
            let c = (0..k).fold(1.0, |a, i| a * (n - i) as f64 / (i + 1) as f64);
            c * t.powi(k as i32) * (1.0 - t).powi((n - k) as i32)
        };
        for (cu, cv) in [
            ((0.31, 0.45), (0.41, 0.69)),
            ((0.0, 0.2), (0.0, 0.4)),
            ((0.6, 1.0), (0.75, 0.9)),
        ] {
            let net = cell_net(&s, cu, cv).unwrap();
            for (a, b) in [(0.0, 0.0), (1.0, 1.0), (0.5, 0.25), (0.2, 0.9)] {
                let mut h = DVec4::ZERO;
                for l in 0..=q {
                    for i in 0..=p {
                        h += net[l * (p + 1) + i] * bern(p, i, a) * bern(q, l, b);
                    }
                }
                let got = h.truncate() / h.w;
                let want = s.point(cu.0 + a * (cu.1 - cu.0), cv.0 + b * (cv.1 - cv.0));
                assert!((got - want).length() < 1e-9, "{got} vs {want}");
            }
        }
        // A rectangle across a knot is not one piece.
        assert!(cell_net(&s, (0.2, 0.4), (0.0, 0.1)).is_none());
    }
}
