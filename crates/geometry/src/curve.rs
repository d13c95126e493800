//! Rational B-spline curves in 3-D (IGES 126, and the exact NURBS form of
//! lines and circular arcs). Parameter-space trimming curves are stored as
//! curves with `z = 0`.

use glam::{DAffine3, DVec3, DVec4};

use crate::basis::{
    basis_derivs_upto, basis_values, breakpoints, validate_knots, CUBIC_ORDER, MAX_ORDER,
    SMALL_ORDER,
};
use crate::GeometryError;

/// A NURBS curve with homogeneous control points `(w x, w y, w z, w)`.
#[derive(Clone, Debug, PartialEq)]
pub struct NurbsCurve {
    degree: usize,
    knots: Vec<f64>,
    control: Vec<DVec4>,
    rational: bool,
    domain: (f64, f64),
}

/// Point and first two derivatives of a curve at one parameter.
#[derive(Clone, Copy, Debug, Default)]
pub struct CurveDerivs {
    /// `C(t)`.
    pub point: DVec3,
    /// `C'(t)`.
    pub d1: DVec3,
    /// `C''(t)`.
    pub d2: DVec3,
}

/// Checks weights and points: finite, weights strictly positive.
pub(crate) fn homogeneous(points: &[DVec3], weights: &[f64]) -> Result<Vec<DVec4>, GeometryError> {
    points
        .iter()
        .zip(weights)
        .map(|(p, &w)| {
            if !p.is_finite() {
                return Err(GeometryError::NonFinite("control point"));
            }
            if !(w > 0.0 && w.is_finite()) {
                return Err(GeometryError::Weight(w));
            }
            Ok((*p * w).extend(w))
        })
        .collect()
}

impl NurbsCurve {
    /// A curve from Euclidean control points, weights (all > 0) and a knot
    /// vector; `domain` restricts the parameter range (IGES V0, V1) and
    /// defaults to the full knot domain.
    pub fn new(
        degree: usize,
        knots: Vec<f64>,
        points: &[DVec3],
        weights: &[f64],
        domain: Option<(f64, f64)>,
    ) -> Result<Self, GeometryError> {
        if points.len() != weights.len() {
            return Err(GeometryError::WeightCount);
        }
        validate_knots(&knots, degree, points.len())?;
        let control = homogeneous(points, weights)?;
        let full = (knots[degree], knots[points.len()]);
        let domain = clamp_domain(domain, full)?;
        let rational = weights.iter().any(|&w| w != weights[0]);
        Ok(Self {
            degree,
            knots,
            control,
            rational,
            domain,
        })
    }

    /// The straight segment from `a` to `b`, parameter 0..1.
    pub fn line(a: DVec3, b: DVec3) -> Self {
        Self {
            degree: 1,
            knots: vec![0.0, 0.0, 1.0, 1.0],
            control: vec![a.extend(1.0), b.extend(1.0)],
            rational: false,
            domain: (0.0, 1.0),
        }
    }

    /// An exact circular arc of `radius` about `center` in the plane spanned
    /// by the unit vectors `x_axis`, `y_axis`, from angle `a0` to `a1`
    /// (radians, `a1 > a0`, at most a full turn), parameterised by the angle
    /// itself at the ends and at every quarter-turn break (Piegl & Tiller
    /// A7.1).
    pub fn arc(
        center: DVec3,
        x_axis: DVec3,
        y_axis: DVec3,
        radius: f64,
        a0: f64,
        a1: f64,
    ) -> Result<Self, GeometryError> {
        let sweep = a1 - a0;
        if !(sweep > 0.0) || !sweep.is_finite() || !radius.is_finite() || !center.is_finite() {
            return Err(GeometryError::BadArc);
        }
        let sweep = sweep.min(std::f64::consts::TAU);
        let narcs = ((sweep / std::f64::consts::FRAC_PI_2) - 1e-9)
            .ceil()
            .max(1.0) as usize;
        let dtheta = sweep / narcs as f64;
        let w1 = (dtheta / 2.0).cos();
        let at = |a: f64| center + radius * (a.cos() * x_axis + a.sin() * y_axis);
        let mut control = Vec::with_capacity(2 * narcs + 1);
        let mut knots = vec![a0; 3];
        control.push(at(a0).extend(1.0));
        for i in 0..narcs {
            let ta = a0 + i as f64 * dtheta;
            let tb = ta + dtheta;
            let mid = center + (at(ta + dtheta / 2.0) - center) / w1;
            control.push((mid * w1).extend(w1));
            control.push(at(tb).extend(1.0));
            if i + 1 < narcs {
                knots.push(tb);
                knots.push(tb);
            }
        }
        knots.extend([a0 + sweep; 3]);
        Ok(Self {
            degree: 2,
            knots,
            control,
            rational: true,
            domain: (a0, a0 + sweep),
        })
    }

    /// Joins curves end to end (each curve's end meeting the next one's
    /// start) into one exact curve over `0..n`.
    pub fn join(curves: &[NurbsCurve]) -> Result<Self, GeometryError> {
        if curves.len() == 1 {
            return Ok(curves[0].clone());
        }
        crate::compat::join(curves)
    }

    /// Polynomial degree.
    pub fn degree(&self) -> usize {
        self.degree
    }
    /// Knot vector.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }
    /// Homogeneous control points `(w x, w y, w z, w)`.
    pub fn control(&self) -> &[DVec4] {
        &self.control
    }
    /// True when the weights are not all equal.
    pub fn is_rational(&self) -> bool {
        self.rational
    }
    /// Parameter range in use.
    pub fn domain(&self) -> (f64, f64) {
        self.domain
    }

    /// Restricts the parameter range (must lie inside the knot domain).
    pub fn with_domain(mut self, t0: f64, t1: f64) -> Result<Self, GeometryError> {
        let full = (self.knots[self.degree], self.knots[self.control.len()]);
        self.domain = clamp_domain(Some((t0, t1)), full)?;
        Ok(self)
    }

    /// Point at `t` (the basis functions alone: no derivative is formed,
    /// and the point is the one [`Self::derivs`] gives, to the bit).
    #[inline]
    pub fn point(&self, t: f64) -> DVec3 {
        let order = self.degree + 1;
        if order <= CUBIC_ORDER {
            self.point_in::<CUBIC_ORDER>(t)
        } else if order <= SMALL_ORDER {
            self.point_in::<SMALL_ORDER>(t)
        } else {
            self.point_in::<MAX_ORDER>(t)
        }
    }

    #[inline]
    fn point_in<const N: usize>(&self, t: f64) -> DVec3 {
        let p = self.degree;
        let (span, n) = basis_values::<N>(&self.knots, p, self.control.len(), t);
        let first = span - p;
        let mut a = DVec4::ZERO;
        for (j, &nj) in n.iter().enumerate().take(p + 1) {
            a += nj * self.control[first + j];
        }
        a.truncate() / a.w
    }

    /// Point, first and second derivative at `t` (exact for rational
    /// curves: Piegl & Tiller A4.2), in basis buffers sized to the degree.
    #[inline]
    pub fn derivs(&self, t: f64) -> CurveDerivs {
        let order = self.degree + 1;
        if order <= CUBIC_ORDER {
            self.derivs_in::<CUBIC_ORDER>(t)
        } else if order <= SMALL_ORDER {
            self.derivs_in::<SMALL_ORDER>(t)
        } else {
            self.derivs_in::<MAX_ORDER>(t)
        }
    }

    #[inline]
    fn derivs_in<const N: usize>(&self, t: f64) -> CurveDerivs {
        let p = self.degree;
        let b = basis_derivs_upto::<N, true>(&self.knots, p, self.control.len(), t);
        let first = b.span - p;
        let (mut a0, mut a1, mut a2) = (DVec4::ZERO, DVec4::ZERO, DVec4::ZERO);
        for j in 0..=p {
            let pw = self.control[first + j];
            a0 += b.values[0][j] * pw;
            a1 += b.values[1][j] * pw;
            a2 += b.values[2][j] * pw;
        }
        let w = a0.w;
        let point = a0.truncate() / w;
        let d1 = (a1.truncate() - a1.w * point) / w;
        let d2 = (a2.truncate() - 2.0 * a1.w * d1 - a2.w * point) / w;
        CurveDerivs { point, d1, d2 }
    }

    /// Distinct knots inside the domain, both ends included.
    pub fn breakpoints(&self) -> Vec<f64> {
        let mut b = breakpoints(&self.knots, self.degree, self.control.len());
        b.retain(|&k| k > self.domain.0 && k < self.domain.1);
        b.insert(0, self.domain.0);
        b.push(self.domain.1);
        b
    }

    /// Applies an affine map to the control points (exact for NURBS).
    pub fn transformed(&self, m: &DAffine3) -> Self {
        let mut c = self.clone();
        for pw in &mut c.control {
            let w = pw.w;
            let p = m.transform_point3(pw.truncate() / w);
            *pw = (p * w).extend(w);
        }
        c
    }

    /// The same curve run backwards (parameter `t` becomes `a + b - t`
    /// over the knot range `[a, b]`).
    pub fn reversed(&self) -> Self {
        let (a, b) = (self.knots[0], *self.knots.last().unwrap_or(&0.0));
        let knots = self.knots.iter().rev().map(|k| a + b - k).collect();
        let control = self.control.iter().rev().copied().collect();
        Self {
            degree: self.degree,
            knots,
            control,
            rational: self.rational,
            domain: (a + b - self.domain.1, a + b - self.domain.0),
        }
    }

    /// Points along the curve, `per_span` per polynomial piece, ends
    /// included.
    pub fn sample(&self, per_span: usize) -> Vec<(f64, DVec3)> {
        let bps = self.breakpoints();
        let mut out = Vec::with_capacity((bps.len() - 1) * per_span + 1);
        for w in bps.windows(2) {
            for k in 0..per_span {
                let t = w[0] + (w[1] - w[0]) * k as f64 / per_span as f64;
                out.push((t, self.point(t)));
            }
        }
        let t = self.domain.1;
        out.push((t, self.point(t)));
        out
    }
}

/// Intersects a requested parameter range with the full knot domain.
pub(crate) fn clamp_domain(
    domain: Option<(f64, f64)>,
    full: (f64, f64),
) -> Result<(f64, f64), GeometryError> {
    let Some((a, b)) = domain else {
        return Ok(full);
    };
    if !a.is_finite() || !b.is_finite() {
        return Err(GeometryError::NonFinite("parameter range"));
    }
    let span = full.1 - full.0;
    let tol = 1e-9 * span.max(1.0);
    let (a, b) = (a.max(full.0), b.min(full.1));
    if b - a <= tol * 1e-3 {
        // A degenerate or inverted range: fall back to the knot domain.
        return Ok(full);
    }
    Ok((a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arc_is_on_circle_and_angle_parameterised_at_breaks() {
        let c =
            NurbsCurve::arc(DVec3::new(1.0, 2.0, 3.0), DVec3::X, DVec3::Y, 5.0, 0.3, 4.0).unwrap();
        for i in 0..=50 {
            let t = 0.3 + 3.7 * i as f64 / 50.0;
            let p = c.point(t);
            assert!(((p - DVec3::new(1.0, 2.0, 3.0)).length() - 5.0).abs() < 1e-12);
        }
        let end = c.point(4.0);
        assert!(
            (end - DVec3::new(1.0 + 5.0 * 4f64.cos(), 2.0 + 5.0 * 4f64.sin(), 3.0)).length()
                < 1e-12
        );
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let pts = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 2.0, 0.5),
            DVec3::new(3.0, -1.0, 1.0),
            DVec3::new(4.0, 1.0, 0.0),
            DVec3::new(6.0, 0.0, 2.0),
        ];
        let c = NurbsCurve::new(
            3,
            vec![0., 0., 0., 0., 0.4, 1., 1., 1., 1.],
            &pts,
            &[1., 0.7, 1.3, 0.9, 1.],
            None,
        )
        .unwrap();
        let h = 1e-5;
        for t in [0.1, 0.35, 0.5, 0.9] {
            let d = c.derivs(t);
            let fd1 = (c.point(t + h) - c.point(t - h)) / (2.0 * h);
            let fd2 = (c.derivs(t + h).d1 - c.derivs(t - h).d1) / (2.0 * h);
            assert!((d.d1 - fd1).length() < 1e-6 * d.d1.length().max(1.0));
            assert!((d.d2 - fd2).length() < 1e-5 * d.d2.length().max(1.0));
        }
    }

    /// The point alone (its basis functions without their derivatives) is
    /// the point of the full evaluation to the bit, for every degree from
    /// a line's to beyond the small buffers, rational, with repeated inner
    /// knots, at the domain's ends and outside it.
    #[test]
    fn the_point_alone_is_the_evaluations_point() {
        for degree in 1..=11 {
            let n = degree + 4;
            let mut knots = vec![0.0; degree + 1];
            let inner = n - degree - 1;
            // (The middle inner knot repeated once: a lower continuity.)
            knots.extend((1..=inner).map(|k| ((k.min(inner - 1) as f64) / inner as f64).powf(1.2)));
            knots.extend(vec![1.0; degree + 1]);
            let pts: Vec<DVec3> = (0..n)
                .map(|i| DVec3::new(i as f64, (i as f64 * 1.7).sin() * 3.0, (i * i) as f64 * 0.1))
                .collect();
            let weights: Vec<f64> = (0..n).map(|i| 1.0 + 0.3 * ((i % 3) as f64)).collect();
            let c = NurbsCurve::new(degree, knots, &pts, &weights, None).unwrap();
            for i in -3..=203 {
                let t = i as f64 / 200.0;
                let (p, d) = (c.point(t), c.derivs(t).point);
                assert!(
                    p.to_array() == d.to_array(),
                    "degree {degree}, t = {t}: {p} against {d}"
                );
            }
        }
    }
}
