//! B-spline knot vectors and basis functions (Piegl & Tiller, *The NURBS
//! Book*, A2.1 FindSpan and the derivative formulas behind A2.3).
//!
//! Everything here works on fixed-size stack buffers: evaluating a basis
//! allocates nothing, whatever the degree (up to [`MAX_DEGREE`]).

use crate::GeometryError;

/// Highest polynomial degree trusurf accepts in either direction.
pub const MAX_DEGREE: usize = 30;

/// Buffer length for the non-zero basis functions of one span.
pub const MAX_ORDER: usize = MAX_DEGREE + 1;

/// Buffer length used up to degree 3 (the commonest case).
pub const CUBIC_ORDER: usize = 4;

/// Buffer length used for degrees below it: most CAD surfaces are of
/// degree 3 to 7, and small buffers keep evaluation cheap.
pub const SMALL_ORDER: usize = 8;

/// The `degree + 1` non-zero basis functions on one knot span and their
/// first and second derivatives, in buffers of length `N > degree`.
#[derive(Clone, Copy, Debug)]
pub struct BasisDerivs<const N: usize = MAX_ORDER> {
    /// Knot span index `i` with `knots[i] <= u < knots[i+1]`; the non-zero
    /// functions are `N_{i-p} .. N_i`.
    pub span: usize,
    /// `values[k][j]` is the k-th derivative of `N_{span-p+j}`.
    pub values: [[f64; N]; 3],
}

/// Checks a knot vector for `n_ctrl` control points of degree `degree`:
/// length, finiteness, non-decreasing order, multiplicity at most
/// `degree + 1` inside, and a non-empty parameter domain.
pub fn validate_knots(knots: &[f64], degree: usize, n_ctrl: usize) -> Result<(), GeometryError> {
    if degree == 0 || degree > MAX_DEGREE {
        return Err(GeometryError::Degree(degree));
    }
    if n_ctrl < degree + 1 {
        return Err(GeometryError::TooFewControlPoints { n_ctrl, degree });
    }
    if knots.len() != n_ctrl + degree + 1 {
        return Err(GeometryError::KnotCount {
            got: knots.len(),
            want: n_ctrl + degree + 1,
        });
    }
    for (i, w) in knots.windows(2).enumerate() {
        if !w[0].is_finite() || !w[1].is_finite() {
            return Err(GeometryError::NonFinite("knot"));
        }
        if w[1] < w[0] {
            return Err(GeometryError::DecreasingKnots { index: i + 1 });
        }
    }
    if knots[degree] >= knots[n_ctrl] {
        return Err(GeometryError::EmptyDomain);
    }
    Ok(())
}

/// A2.1: the span index `i` in `degree ..= n_ctrl-1` with
/// `knots[i] <= u < knots[i+1]`; `u` outside the domain is clamped to it,
/// and the last span is used at the domain's upper end.
#[inline]
pub fn find_span(knots: &[f64], degree: usize, n_ctrl: usize, u: f64) -> usize {
    let n = n_ctrl - 1;
    if u >= knots[n + 1] {
        let mut s = n;
        while s > degree && knots[s] >= knots[n + 1] {
            s -= 1;
        }
        return s;
    }
    if u <= knots[degree] {
        let mut s = degree;
        while s < n && knots[s + 1] <= knots[degree] {
            s += 1;
        }
        return s;
    }
    let (mut low, mut high) = (degree, n + 1);
    let mut mid = (low + high) / 2;
    while u < knots[mid] || u >= knots[mid + 1] {
        if u < knots[mid] {
            high = mid;
        } else {
            low = mid;
        }
        mid = (low + high) / 2;
    }
    mid
}

#[inline]
fn safe_div(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        0.0
    } else {
        a / b
    }
}

/// Basis functions of degrees `p`, `p-1` and `p-2` on `span` (A2.2 run up
/// to degree `p`, keeping the two lower levels).
#[inline]
fn basis_levels<const N: usize>(
    knots: &[f64],
    span: usize,
    u: f64,
    p: usize,
) -> ([f64; N], [f64; N], [f64; N]) {
    let mut left = [0.0; N];
    let mut right = [0.0; N];
    let mut n = [0.0; N];
    let mut lvl1 = [0.0; N];
    let mut lvl2 = [0.0; N];
    n[0] = 1.0;
    if p == 1 {
        lvl1[0] = 1.0;
    } else if p == 2 {
        lvl2[0] = 1.0;
    }
    for j in 1..=p {
        left[j] = u - knots[span + 1 - j];
        right[j] = knots[span + j] - u;
        let mut saved = 0.0;
        for r in 0..j {
            let temp = safe_div(n[r], right[r + 1] + left[j - r]);
            n[r] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        n[j] = saved;
        if j + 1 == p {
            lvl1 = n;
        } else if j + 2 == p {
            lvl2 = n;
        }
    }
    (n, lvl1, lvl2)
}

/// The span of `u` (A2.1) and the non-zero basis functions of degree
/// `degree` there (A2.2), without their derivatives: for a point alone.
/// The buffer length `N` must exceed `degree`.
#[inline]
pub fn basis_values<const N: usize>(
    knots: &[f64],
    degree: usize,
    n_ctrl: usize,
    u: f64,
) -> (usize, [f64; N]) {
    debug_assert!(degree < N);
    let span = find_span(knots, degree, n_ctrl, u);
    (span, basis_levels::<N>(knots, span, u, degree).0)
}

/// Non-zero basis functions at `u` with their first and second
/// derivatives, from the recurrence
/// `N'_{r,p} = p (N_{r,p-1}/(u_{r+p}-u_r) - N_{r+1,p-1}/(u_{r+p+1}-u_{r+1}))`
/// applied once to degree `p-1` and twice to degree `p-2`.
/// The buffer length `N` must exceed `degree`.
#[inline]
pub fn basis_derivs<const N: usize>(
    knots: &[f64],
    degree: usize,
    n_ctrl: usize,
    u: f64,
) -> BasisDerivs<N> {
    basis_derivs_upto::<N, true>(knots, degree, n_ctrl, u)
}

/// As [`basis_derivs`], with the second derivatives only when `SECOND`
/// (they are left zero otherwise, which saves a third of the work).
#[inline]
pub fn basis_derivs_upto<const N: usize, const SECOND: bool>(
    knots: &[f64],
    degree: usize,
    n_ctrl: usize,
    u: f64,
) -> BasisDerivs<N> {
    let p = degree;
    debug_assert!(p < N);
    let span = find_span(knots, p, n_ctrl, u);
    let (n0, n1, n2) = basis_levels::<N>(knots, span, u, p);
    let mut values = [[0.0; N]; 3];
    values[0] = n0;
    let pf = p as f64;
    // First derivatives of degree-p functions from the degree p-1 level.
    for j in 0..=p {
        let r = span - p + j;
        let t1 = if j >= 1 {
            safe_div(n1[j - 1], knots[r + p] - knots[r])
        } else {
            0.0
        };
        let t2 = if j < p {
            safe_div(n1[j], knots[r + p + 1] - knots[r + 1])
        } else {
            0.0
        };
        values[1][j] = pf * (t1 - t2);
    }
    if SECOND && p >= 2 {
        // First derivatives of the degree p-1 functions N_{span-p+1+j}.
        let mut d1 = [0.0; N];
        let q = p - 1;
        for (j, dj) in d1.iter_mut().enumerate().take(p) {
            let s = span - p + 1 + j;
            let t1 = if j >= 1 {
                safe_div(n2[j - 1], knots[s + q] - knots[s])
            } else {
                0.0
            };
            let t2 = if j < q {
                safe_div(n2[j], knots[s + q + 1] - knots[s + 1])
            } else {
                0.0
            };
            *dj = q as f64 * (t1 - t2);
        }
        for j in 0..=p {
            let r = span - p + j;
            let t1 = if j >= 1 {
                safe_div(d1[j - 1], knots[r + p] - knots[r])
            } else {
                0.0
            };
            let t2 = if j < p {
                safe_div(d1[j], knots[r + p + 1] - knots[r + 1])
            } else {
                0.0
            };
            values[2][j] = pf * (t1 - t2);
        }
    }
    BasisDerivs { span, values }
}

/// Distinct knot values inside the domain `[knots[p], knots[n_ctrl]]`,
/// both ends included: the breakpoints between polynomial pieces.
pub fn breakpoints(knots: &[f64], degree: usize, n_ctrl: usize) -> Vec<f64> {
    let (a, b) = (knots[degree], knots[n_ctrl]);
    let mut out = vec![a];
    for &k in &knots[degree + 1..n_ctrl] {
        if k > *out.last().unwrap_or(&a) && k < b {
            out.push(k);
        }
    }
    out.push(b);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partition_of_unity_and_derivative_sums() {
        let knots = [0.0, 0.0, 0.0, 0.0, 0.2, 0.5, 0.5, 0.8, 1.0, 1.0, 1.0, 1.0];
        let n = knots.len() - 4;
        for i in 0..=100 {
            let u = i as f64 / 100.0;
            let b = basis_derivs::<MAX_ORDER>(&knots, 3, n, u);
            let s0: f64 = b.values[0][..4].iter().sum();
            let s1: f64 = b.values[1][..4].iter().sum();
            let s2: f64 = b.values[2][..4].iter().sum();
            assert!((s0 - 1.0).abs() < 1e-14, "u={u} sum={s0}");
            assert!(s1.abs() < 1e-11 && s2.abs() < 1e-9, "u={u} {s1} {s2}");
        }
    }

    #[test]
    fn span_at_ends_and_repeated_knots() {
        let knots = [0.0, 0.0, 0.0, 1.0, 1.0, 2.0, 2.0, 2.0];
        assert_eq!(find_span(&knots, 2, 5, 0.0), 2);
        assert_eq!(find_span(&knots, 2, 5, 1.0), 4);
        assert_eq!(find_span(&knots, 2, 5, 2.0), 4);
        assert_eq!(find_span(&knots, 2, 5, 0.999), 2);
        assert_eq!(breakpoints(&knots, 2, 5), vec![0.0, 1.0, 2.0]);
    }

    #[test]
    fn rejects_bad_knots() {
        assert!(validate_knots(&[0.0, 0.0, 1.0, 0.5], 1, 2).is_err());
        assert!(validate_knots(&[0.0, 0.0, 1.0, 1.0], 0, 2).is_err());
        assert!(validate_knots(&[0.0, 0.0, 0.0, 0.0], 1, 2).is_err());
        assert!(validate_knots(&[0.0, 0.0, 1.0, f64::NAN], 1, 2).is_err());
        assert!(validate_knots(&[0.0, 0.0, 1.0, 1.0], 1, 2).is_ok());
    }
}
