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
    cut(&mut seg, (a - lo) / len, (b - lo) / len);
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
/// offset (its net is its base's). For many cells of one surface,
/// [`PieceNets`] extracts each piece once.
pub fn cell_net(s: &NurbsSurface, cu: (f64, f64), cv: (f64, f64)) -> Option<Vec<DVec4>> {
    let mut net = Vec::new();
    PieceNets::new(s).cell_net(cu, cv, &mut net).then_some(net)
}

/// The Bezier nets of a surface's polynomial pieces, each extracted once
/// (the surface's own [`BezierPieces`], else knot insertion to full
/// multiplicity here) and cut to any rectangle inside it by de Casteljau
/// subdivision, first along `u`, then along `v`.
#[derive(Debug)]
pub struct PieceNets<'s> {
    s: &'s NurbsSurface,
    /// The nets of the pieces met so far, by their knot spans.
    pieces: std::collections::HashMap<(usize, usize), Vec<DVec4>>,
    /// One column of a net, cut along `v`.
    column: Vec<DVec4>,
}

impl<'s> PieceNets<'s> {
    /// No piece extracted yet.
    pub fn new(s: &'s NurbsSurface) -> Self {
        Self {
            s,
            pieces: std::collections::HashMap::new(),
            column: Vec::new(),
        }
    }

    /// The exact net over `[ua, ub] x [va, vb]` into `net` (as
    /// [`cell_net`]); false (and `net` unspecified) when the rectangle
    /// crosses a knot or the surface is an offset.
    pub fn cell_net(
        &mut self,
        (ua, ub): (f64, f64),
        (va, vb): (f64, f64),
        net: &mut Vec<DVec4>,
    ) -> bool {
        let s = self.s;
        if s.offset_distance() != 0.0 || !(ub > ua) || !(vb > va) {
            return false;
        }
        let (p, q) = s.degree();
        let (nu, nv) = s.control_count();
        let (ku, kv) = s.knots();
        let (Some(su), Some(sv)) = (
            span_holding(ku, p, nu, ua, ub),
            span_holding(kv, q, nv, va, vb),
        ) else {
            return false;
        };
        net.clear();
        match s.bezier_pieces() {
            // (The piece holding the rectangle's middle is the span's.)
            Some(b) => net.extend_from_slice(b.locate(0.5 * (ua + ub), 0.5 * (va + vb)).0),
            None => net.extend_from_slice(
                self.pieces
                    .entry((su, sv))
                    .or_insert_with(|| piece_net(s, su, sv)),
            ),
        }
        let share = |knots: &[f64], k: usize, a: f64, b: f64| {
            let (lo, hi) = (knots[k], knots[k + 1]);
            let len = hi - lo;
            (((a - lo) / len).max(0.0), ((b - lo) / len).min(1.0))
        };
        let (ta, tb) = share(ku, su, ua, ub);
        for row in net.chunks_exact_mut(p + 1) {
            cut(row, ta, tb);
        }
        let (ta, tb) = share(kv, sv, va, vb);
        for i in 0..=p {
            self.column.clear();
            self.column.extend((0..=q).map(|l| net[l * (p + 1) + i]));
            cut(&mut self.column, ta, tb);
            for (l, &c) in self.column.iter().enumerate() {
                net[l * (p + 1) + i] = c;
            }
        }
        true
    }
}

/// Most control points ([`BezierPieces`] entries) a surface's Bezier form
/// may hold (2 MB: the largest surface of the real corpus holds 8832); a
/// larger surface is evaluated from its B-spline basis.
pub const MAX_BEZIER_ENTRIES: usize = 1 << 16;

/// Inner breakpoints a piece is looked up among one by one (branch-free)
/// rather than by bisection: up to this many, counting them all is the
/// cheaper.
pub const LINEAR_LOCATE: usize = 8;

/// Every polynomial piece of a surface in Bezier form, extracted once, so
/// evaluation costs a Bernstein basis (a few products) where the B-spline
/// basis (Cox-de Boor) costs a knot search and divisions in each
/// direction.
#[derive(Debug)]
pub(crate) struct BezierPieces {
    /// The pieces' breakpoints in `u` and in `v`: piece `k` spans
    /// `breaks[d][k] .. breaks[d][k + 1]`.
    breaks: [Vec<f64>; 2],
    /// The reciprocals of the pieces' lengths, in `u` and in `v`.
    inverse: [Vec<f64>; 2],
    /// The nets, `(p + 1) x (q + 1)` points each (`u` fastest), piece
    /// `(ku, kv)` at `kv * pieces_u + ku`.
    nets: Vec<DVec4>,
    /// Points in one net.
    size: usize,
}

impl BezierPieces {
    /// The pieces of `s`; `None` when they would hold more than
    /// [`MAX_BEZIER_ENTRIES`] points.
    pub(crate) fn new(s: &NurbsSurface) -> Option<Self> {
        let (p, q) = s.degree();
        let (nu, nv) = s.control_count();
        let (ku, kv) = s.knots();
        let spans = |k: &[f64], deg: usize, n: usize| -> Vec<usize> {
            (deg..n).filter(|&i| k[i] < k[i + 1]).collect()
        };
        let (su, sv) = (spans(ku, p, nu), spans(kv, q, nv));
        let size = (p + 1) * (q + 1);
        if su.is_empty() || sv.is_empty() || su.len() * sv.len() * size > MAX_BEZIER_ENTRIES {
            return None;
        }
        let breaks = |k: &[f64], spans: &[usize]| -> Vec<f64> {
            let last = spans[spans.len() - 1];
            spans.iter().map(|&i| k[i]).chain([k[last + 1]]).collect()
        };
        let mut nets = Vec::with_capacity(su.len() * sv.len() * size);
        for &j in &sv {
            for &i in &su {
                nets.extend(piece_net(s, i, j));
            }
        }
        let breaks = [breaks(ku, &su), breaks(kv, &sv)];
        let inverse = breaks
            .each_ref()
            .map(|b| b.windows(2).map(|w| 1.0 / (w[1] - w[0])).collect());
        Some(Self {
            breaks,
            inverse,
            nets,
            size,
        })
    }

    /// The piece that evaluates `(u, v)` (the one to the right of a
    /// breakpoint, the first or last one outside, as the B-spline span
    /// search): its net, and `u`, `v` as fractions of the piece with the
    /// reciprocals of the piece's lengths.
    #[inline]
    pub(crate) fn locate(&self, u: f64, v: f64) -> (&[DVec4], [(f64, f64); 2]) {
        let find = |b: &[f64], inv: &[f64], x: f64| {
            // The piece is the count of inner breakpoints at or below `x`
            // (the ends clamp): counted straight through where they are
            // few, else by bisection.
            let inner = &b[1..b.len() - 1];
            let k = if inner.len() <= LINEAR_LOCATE {
                inner.iter().map(|&t| usize::from(t <= x)).sum()
            } else {
                inner.partition_point(|&t| t <= x)
            };
            (k, ((x - b[k]) * inv[k], inv[k]))
        };
        let (iu, fu) = find(&self.breaks[0], &self.inverse[0], u);
        let (iv, fv) = find(&self.breaks[1], &self.inverse[1], v);
        let at = (iv * (self.breaks[0].len() - 1) + iu) * self.size;
        (&self.nets[at..at + self.size], [fu, fv])
    }
}

/// The Bernstein polynomials of degree `p < N` at `s`, with their first and
/// second derivatives multiplied by `scale` and `scale^2` (the chain rule
/// to the surface's own parameter); the second only when `SECOND`.
#[inline]
pub(crate) fn bernstein<const N: usize, const SECOND: bool>(
    p: usize,
    s: f64,
    scale: f64,
) -> [[f64; N]; 3] {
    let t = 1.0 - s;
    let mut out = [[0.0; N]; 3];
    // The commonest degrees in closed form.
    let mut set = |k: usize, v: &[f64]| {
        for (i, &x) in v.iter().enumerate() {
            out[k][i] = x;
        }
    };
    match p {
        1 => {
            set(0, &[t, s]);
            set(1, &[-scale, scale]);
            return out;
        }
        2 => {
            let d1 = 2.0 * scale;
            set(0, &[t * t, 2.0 * s * t, s * s]);
            set(1, &[-d1 * t, d1 * (t - s), d1 * s]);
            if SECOND {
                let d2 = 2.0 * scale * scale;
                set(2, &[d2, -2.0 * d2, d2]);
            }
            return out;
        }
        3 => {
            let (s2, t2, st) = (s * s, t * t, s * t);
            let d1 = 3.0 * scale;
            set(0, &[t2 * t, 3.0 * st * t, 3.0 * st * s, s2 * s]);
            set(
                1,
                &[
                    -d1 * t2,
                    d1 * (t2 - 2.0 * st),
                    d1 * (2.0 * st - s2),
                    d1 * s2,
                ],
            );
            if SECOND {
                let d2 = 6.0 * scale * scale;
                set(2, &[d2 * t, d2 * (s - 2.0 * t), d2 * (t - 2.0 * s), d2 * s]);
            }
            return out;
        }
        _ => {}
    }
    // Raised degree by degree: b_i^k = (1 - s) b_i^{k-1} + s b_{i-1}^{k-1},
    // keeping degrees p - 1 and p - 2 for the derivatives.
    let (mut b, mut lower, mut lowest) = ([0.0; N], [0.0; N], [0.0; N]);
    b[0] = 1.0;
    for k in 1..=p {
        if k == p {
            lower = b;
        } else if k + 1 == p {
            lowest = b;
        }
        let mut prev = 0.0;
        for x in b.iter_mut().take(k + 1) {
            let cur = *x;
            *x = t * cur + s * prev;
            prev = cur;
        }
    }
    out[0] = b;
    let at = |l: &[f64; N], i: usize, back: usize| if i >= back { l[i - back] } else { 0.0 };
    let d1 = p as f64 * scale;
    for i in 0..=p {
        out[1][i] = d1 * (at(&lower, i, 1) - lower[i]);
    }
    if SECOND && p >= 2 {
        let d2 = (p * (p - 1)) as f64 * scale * scale;
        for i in 0..=p {
            out[2][i] = d2 * (at(&lowest, i, 2) - 2.0 * at(&lowest, i, 1) + lowest[i]);
        }
    }
    out
}

/// The knot span (index `k`: `knots[k] <= t < knots[k + 1]`) that holds
/// `[a, b]`, within [`SPAN_EDGE`] of its ends; `None` when it crosses a
/// knot.
fn span_holding(knots: &[f64], deg: usize, n: usize, a: f64, b: f64) -> Option<usize> {
    let mid = 0.5 * (a + b);
    let mut k = deg;
    while k + 1 < n && knots[k + 1] <= mid {
        k += 1;
    }
    let (lo, hi) = (knots[k], knots[k + 1]);
    let e = SPAN_EDGE * (hi - lo);
    (a >= lo - e && b <= hi + e).then_some(k)
}

/// The Bezier net of the polynomial piece of spans `su` x `sv`.
fn piece_net(s: &NurbsSurface, su: usize, sv: usize) -> Vec<DVec4> {
    let (p, q) = s.degree();
    let (nu, _) = s.control_count();
    let (ku, kv) = s.knots();
    let ctrl = s.control();
    // Each row that bears on the v-span, to Bezier form in u.
    let rows: Vec<Vec<DVec4>> = (sv - q..=sv)
        .map(|j| {
            let local: Vec<DVec4> = (su - p..=su).map(|i| ctrl[j * nu + i]).collect();
            let knots = ku[su - p..=su + p + 1].to_vec();
            bezier_over(knots, local, p, ku[su], ku[su + 1])
        })
        .collect();
    // Then each column to Bezier form in v.
    let mut net = vec![DVec4::ZERO; (p + 1) * (q + 1)];
    for i in 0..=p {
        let col: Vec<DVec4> = rows.iter().map(|r| r[i]).collect();
        let knots = kv[sv - q..=sv + q + 1].to_vec();
        for (l, c) in bezier_over(knots, col, q, kv[sv], kv[sv + 1])
            .into_iter()
            .enumerate()
        {
            net[l * (p + 1) + i] = c;
        }
    }
    net
}

/// The part `[ta, tb]` of a Bezier segment over `[0, 1]`, in place.
fn cut(seg: &mut [DVec4], ta: f64, tb: f64) {
    if tb < 1.0 {
        split_left(seg, tb);
    }
    if ta > 0.0 && tb > 0.0 {
        split_right(seg, ta / tb);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SurfaceSpec;
    use glam::DVec3;

    /// The piece `locate` picks, counted straight through (few pieces) or
    /// by bisection (many), is the B-spline span search's: the last piece
    /// starting at or below the parameter, the first or last one outside
    /// the domain; its fraction lies in [0, 1] inside.
    #[test]
    fn the_piece_located_is_the_span_searched() {
        for pieces in [1usize, 3, LINEAR_LOCATE, LINEAR_LOCATE + 1, 40] {
            let (p, q) = (2, 1);
            let (nu, nv) = (pieces + p, 2);
            let mut ku = vec![0.0; p + 1];
            // Uneven inner knots.
            ku.extend((1..pieces).map(|k| (k as f64 / pieces as f64).powf(1.3)));
            ku.extend(vec![1.0; p + 1]);
            let points = (0..nu * nv)
                .map(|i| DVec3::new((i % nu) as f64, (i / nu) as f64, 0.0))
                .collect();
            let s = NurbsSurface::new(SurfaceSpec {
                degree: (p, q),
                count: (nu, nv),
                knots: (ku.clone(), vec![0.0, 0.0, 1.0, 1.0]),
                points,
                weights: vec![1.0; nu * nv],
                domain: None,
                periodic: [false, false],
            })
            .unwrap();
            let b = BezierPieces::new(&s).unwrap();
            let breaks = &ku[p..ku.len() - p];
            // (Each breakpoint itself too: it starts the piece to its right.)
            let grid = (-3..=(8 * pieces as i64 + 3)).map(|i| i as f64 / (8 * pieces) as f64);
            for u in grid.chain(breaks.iter().copied()) {
                let (net, [(fu, _), _]) = b.locate(u, 0.5);
                let k = breaks
                    .partition_point(|&t| t <= u)
                    .saturating_sub(1)
                    .min(pieces - 1);
                let expect = &b.nets[k * b.size..][..b.size];
                assert_eq!(net.as_ptr(), expect.as_ptr(), "{pieces} pieces, u = {u}");
                if (0.0..=1.0).contains(&u) {
                    assert!(
                        (-1e-12..=1.0 + 1e-12).contains(&fu),
                        "{pieces}: {u} -> {fu}"
                    );
                }
            }
        }
    }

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
        // One PieceNets for every cell (pieces extracted once, met again
        // and in another order), besides a fresh extraction per cell.
        let mut nets = PieceNets::new(&s);
        let mut shared = Vec::new();
        for (cu, cv) in [
            ((0.31, 0.45), (0.41, 0.69)),
            ((0.0, 0.2), (0.0, 0.4)),
            ((0.6, 1.0), (0.75, 0.9)),
            ((0.35, 0.5), (0.4, 0.55)),
            ((0.05, 0.3), (0.1, 0.4)),
            ((0.3, 0.5), (0.7, 1.0)),
        ] {
            let net = cell_net(&s, cu, cv).unwrap();
            assert!(nets.cell_net(cu, cv, &mut shared));
            for (a, b) in net.iter().zip(&shared) {
                assert!((*a - *b).length() < 1e-12, "{a} vs {b}");
            }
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
        assert!(!nets.cell_net((0.1, 0.2), (0.3, 0.5), &mut shared));
    }
}
