//! Making two curves compatible (same degree, same knots) so a ruled
//! surface can join them: Bezier decomposition by knot insertion (Boehm),
//! degree elevation of Bezier pieces, and de Casteljau splitting.

use glam::DVec4;

use crate::{GeometryError, NurbsCurve};

/// One Bezier piece over `[t0, t1]` of the normalised parameter.
#[derive(Clone, Debug)]
struct Piece {
    t0: f64,
    t1: f64,
    ctrl: Vec<DVec4>,
}

/// Inserts knot `t` once (Boehm's algorithm, Piegl & Tiller A5.1 with r = 1).
fn insert_knot(p: usize, knots: &mut Vec<f64>, ctrl: &mut Vec<DVec4>, t: f64) {
    let n = ctrl.len();
    let k = crate::basis::find_span(knots, p, n, t);
    let mut new = Vec::with_capacity(n + 1);
    for i in 0..=n {
        if i + p <= k {
            new.push(ctrl[i]);
        } else if i > k {
            new.push(ctrl[i - 1]);
        } else {
            let a = (t - knots[i]) / (knots[i + p] - knots[i]);
            new.push((1.0 - a) * ctrl[i - 1] + a * ctrl[i]);
        }
    }
    knots.insert(k + 1, t);
    *ctrl = new;
}

/// Bezier pieces of the curve over its domain, parameter normalised to 0..1.
fn bezier_pieces(c: &NurbsCurve) -> Vec<Piece> {
    let p = c.degree();
    let mut knots = c.knots().to_vec();
    let mut ctrl = c.control().to_vec();
    let bps = c.breakpoints();
    for &b in &bps {
        let mult = knots.iter().filter(|&&k| k == b).count();
        for _ in mult..p {
            insert_knot(p, &mut knots, &mut ctrl, b);
        }
    }
    let (a, bend) = c.domain();
    let len = bend - a;
    let mut pieces = Vec::with_capacity(bps.len() - 1);
    for w in bps.windows(2) {
        // The first control point of the piece starting at w[0] sits at the
        // index of the last knot equal to w[0] minus p... find it by span.
        let span = crate::basis::find_span(&knots, p, ctrl.len(), 0.5 * (w[0] + w[1]));
        let first = span - p;
        pieces.push(Piece {
            t0: (w[0] - a) / len,
            t1: (w[1] - a) / len,
            ctrl: ctrl[first..=first + p].to_vec(),
        });
    }
    pieces
}

/// Raises a Bezier piece's degree by one (exact, homogeneous).
fn elevate(ctrl: &[DVec4]) -> Vec<DVec4> {
    let p = ctrl.len() - 1;
    let mut out = Vec::with_capacity(p + 2);
    out.push(ctrl[0]);
    for i in 1..=p {
        let a = i as f64 / (p + 1) as f64;
        out.push(a * ctrl[i - 1] + (1.0 - a) * ctrl[i]);
    }
    out.push(ctrl[p]);
    out
}

/// Splits a Bezier piece at local parameter `s` in (0, 1) (de Casteljau).
fn split(ctrl: &[DVec4], s: f64) -> (Vec<DVec4>, Vec<DVec4>) {
    let mut work = ctrl.to_vec();
    let n = work.len();
    let mut left = Vec::with_capacity(n);
    let mut right = Vec::with_capacity(n);
    left.push(work[0]);
    right.push(work[n - 1]);
    for r in 1..n {
        for i in 0..n - r {
            work[i] = (1.0 - s) * work[i] + s * work[i + 1];
        }
        left.push(work[0]);
        right.push(work[n - 1 - r]);
    }
    right.reverse();
    (left, right)
}

/// Splits pieces so that every value of `breaks` is a piece boundary.
fn refine(pieces: Vec<Piece>, breaks: &[f64]) -> Vec<Piece> {
    let mut out = Vec::new();
    for mut piece in pieces {
        for &b in breaks {
            let tol = crate::numeric::SAME_POINT;
            if b > piece.t0 + tol && b < piece.t1 - tol {
                let s = (b - piece.t0) / (piece.t1 - piece.t0);
                let (l, r) = split(&piece.ctrl, s);
                out.push(Piece {
                    t0: piece.t0,
                    t1: b,
                    ctrl: l,
                });
                piece = Piece {
                    t0: b,
                    t1: piece.t1,
                    ctrl: r,
                };
            }
        }
        out.push(piece);
    }
    out
}

/// Reassembles Bezier pieces into one NURBS curve (knots of multiplicity
/// `p` at every interior break; C0 in general, exact).
fn assemble(pieces: &[Piece]) -> Result<NurbsCurve, GeometryError> {
    let p = pieces[0].ctrl.len() - 1;
    let mut knots = vec![0.0; p + 1];
    let mut ctrl: Vec<DVec4> = pieces[0].ctrl.clone();
    for piece in &pieces[1..] {
        knots.extend(std::iter::repeat_n(piece.t0, p));
        ctrl.extend_from_slice(&piece.ctrl[1..]);
    }
    knots.extend(std::iter::repeat_n(1.0, p + 1));
    let pts: Vec<_> = ctrl.iter().map(|c| c.truncate() / c.w).collect();
    let w: Vec<_> = ctrl.iter().map(|c| c.w).collect();
    NurbsCurve::new(p, knots, &pts, &w, None)
}

/// Two curves over the common parameter range 0..1 with the same degree
/// and knot vector, each tracing exactly the same points as its input.
pub fn make_compatible(
    a: &NurbsCurve,
    b: &NurbsCurve,
) -> Result<(NurbsCurve, NurbsCurve), GeometryError> {
    let mut pa = bezier_pieces(a);
    let mut pb = bezier_pieces(b);
    let p = a.degree().max(b.degree());
    for pieces in [&mut pa, &mut pb] {
        for piece in pieces.iter_mut() {
            while piece.ctrl.len() - 1 < p {
                piece.ctrl = elevate(&piece.ctrl);
            }
        }
    }
    let mut breaks: Vec<f64> = pa.iter().chain(&pb).map(|x| x.t0).collect();
    breaks.sort_by(f64::total_cmp);
    breaks.dedup_by(|x, y| (*x - *y).abs() < crate::numeric::SAME_POINT);
    let pa = refine(pa, &breaks);
    let pb = refine(pb, &breaks);
    Ok((assemble(&pa)?, assemble(&pb)?))
}

/// Joins curves end to end into one curve over `0..n` (curve `k` over
/// `k..k+1`), elevating all to the highest degree. Exact; C0 at the joins.
pub fn join(curves: &[NurbsCurve]) -> Result<NurbsCurve, GeometryError> {
    let p = curves
        .iter()
        .map(NurbsCurve::degree)
        .max()
        .ok_or(GeometryError::EmptyDomain)?;
    let n = curves.len() as f64;
    let mut all = Vec::new();
    for (k, c) in curves.iter().enumerate() {
        for mut piece in bezier_pieces(c) {
            while piece.ctrl.len() - 1 < p {
                piece.ctrl = elevate(&piece.ctrl);
            }
            piece.t0 = (k as f64 + piece.t0) / n;
            piece.t1 = (k as f64 + piece.t1) / n;
            all.push(piece);
        }
    }
    let c = assemble(&all)?;
    let knots: Vec<f64> = c.knots().iter().map(|k| k * n).collect();
    let pts: Vec<_> = c.control().iter().map(|q| q.truncate() / q.w).collect();
    let w: Vec<_> = c.control().iter().map(|q| q.w).collect();
    NurbsCurve::new(p, knots, &pts, &w, None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn compatible_curves_trace_the_same_points() {
        let a = NurbsCurve::arc(DVec3::ZERO, DVec3::X, DVec3::Y, 10.0, 0.0, 4.0).unwrap();
        let pts = [
            DVec3::ZERO,
            DVec3::new(1.0, 3.0, 1.0),
            DVec3::new(4.0, 0.0, 2.0),
            DVec3::new(5.0, 5.0, 0.0),
        ];
        let b = NurbsCurve::new(
            3,
            vec![0., 0., 0., 0., 1., 1., 1., 1.],
            &pts,
            &[1.0; 4],
            None,
        )
        .unwrap();
        let (ca, cb) = make_compatible(&a, &b).unwrap();
        assert_eq!(ca.knots(), cb.knots());
        assert_eq!(ca.degree(), 3);
        for i in 0..=40 {
            let s = i as f64 / 40.0;
            let ta = 0.0 + 4.0 * s;
            // The arc keeps its parameterisation up to the linear map.
            assert!((ca.point(s) - a.point(ta)).length() < 1e-10);
            assert!((cb.point(s) - b.point(s)).length() < 1e-10);
        }
    }
}
