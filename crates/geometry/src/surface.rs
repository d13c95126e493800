//! Rational B-spline surfaces (IGES 128) and the exact NURBS forms of the
//! surfaces trusurf builds or converts (revolved, ruled, planar patches).

use glam::{DAffine3, DVec3, DVec4};

use crate::basis::{
    basis_derivs_upto, breakpoints, validate_knots, CUBIC_ORDER, MAX_ORDER, SMALL_ORDER,
};
use crate::bezier::{bernstein, BezierPieces};
use crate::curve::{clamp_domain, homogeneous, NurbsCurve};
use crate::differential::SurfaceDerivs;
use crate::GeometryError;

/// Largest gap, relative to the surface's size (its control net's box
/// diagonal), between two boundary iso-curves that still counts as a seam:
/// exporters write a full turn as 6.28318 (six digits, a gap of 5e-6 of
/// the radius), and such a surface of revolution is closed.
pub const SEAM_TOLERANCE: f64 = 1e-5;

/// A tensor-product NURBS surface. Control points are homogeneous
/// `(w x, w y, w z, w)`, stored with `u` running fastest (IGES order):
/// `control[j * n_u + i]` is `P_{i,j}`.
#[derive(Clone, Debug, PartialEq)]
pub struct NurbsSurface {
    degree_u: usize,
    degree_v: usize,
    n_u: usize,
    n_v: usize,
    knots_u: Vec<f64>,
    knots_v: Vec<f64>,
    control: Vec<DVec4>,
    rational: bool,
    domain: [(f64, f64); 2],
    periodic: [bool; 2],
    /// Whether it closes across `u` and across `v` (a seam), measured once
    /// ([`Self::closed_directions`]).
    closed: [bool; 2],
    /// Offset distance (mm) along the unit natural normal (IGES 140): the
    /// surface is `base + offset * n / |n|`, `n = s_u x s_v` of the NURBS
    /// net above; 0 for a plain NURBS surface.
    offset: f64,
    /// The net's polynomial pieces in Bezier form, made on the first
    /// evaluation.
    pieces: Derived<Option<BezierPieces>>,
    /// The box of the control points, made when first asked for (the
    /// exact error asks for every face's at many of its feet).
    net_box: Derived<crate::Aabb>,
}

/// Something derived from a surface's net (its Bezier pieces, its control
/// box), made once when first needed. A clone starts without it (a clone
/// may change its net) and it takes no part in comparisons.
struct Derived<T>(std::sync::OnceLock<T>);

impl<T> Default for Derived<T> {
    fn default() -> Self {
        Self(std::sync::OnceLock::new())
    }
}

impl<T> Clone for Derived<T> {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl<T> PartialEq for Derived<T> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl<T> std::fmt::Debug for Derived<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Derived")
    }
}

/// Relative step (of a parameter range) of the central differences that
/// give the tangential part of an offset surface's second derivatives.
pub const OFFSET_DIFFERENCE_STEP: f64 = 1e-5;

/// Everything needed to build a [`NurbsSurface`].
#[derive(Clone, Debug)]
pub struct SurfaceSpec {
    /// Degree in `u` and in `v`.
    pub degree: (usize, usize),
    /// Number of control points in `u` and in `v`.
    pub count: (usize, usize),
    /// Knot vectors in `u` and `v`.
    pub knots: (Vec<f64>, Vec<f64>),
    /// Control points, `u` fastest.
    pub points: Vec<DVec3>,
    /// Weights, same order (all > 0).
    pub weights: Vec<f64>,
    /// Parameter ranges in use (IGES U0, U1, V0, V1), defaulting to the
    /// knot domains.
    pub domain: Option<[(f64, f64); 2]>,
    /// The file's "periodic" flags (IGES PROP4, PROP5); informative only.
    pub periodic: [bool; 2],
}

/// The homogeneous point and derivatives `00, 10, 01, 20, 11, 02` of a
/// tensor-product patch from its basis values in `u` (`bu`: values,
/// first, second derivatives) and in `v` (`bv`, degree `q`) and its
/// homogeneous net, row `l` (along `u`) given by `row(l)`: the first
/// derivatives only when `FIRST`, the second only when `SECOND` (the
/// others zero; the sums they share are the same either way, in the same
/// order).
#[inline]
fn accumulate<'a, const NU: usize, const NV: usize, const FIRST: bool, const SECOND: bool>(
    row: impl Fn(usize) -> &'a [DVec4],
    q: usize,
    bu: &[[f64; NU]; 3],
    bv: &[[f64; NV]; 3],
) -> [DVec4; 6] {
    let mut a = [DVec4::ZERO; 6]; // 00, 10, 01, 20, 11, 02
    for l in 0..=q {
        let (mut t0, mut t1, mut t2) = (DVec4::ZERO, DVec4::ZERO, DVec4::ZERO);
        for (k, pw) in row(l).iter().enumerate() {
            t0 += bu[0][k] * *pw;
            if FIRST {
                t1 += bu[1][k] * *pw;
            }
            if SECOND {
                t2 += bu[2][k] * *pw;
            }
        }
        let (n0, n1, n2) = (bv[0][l], bv[1][l], bv[2][l]);
        a[0] += n0 * t0;
        if FIRST {
            a[1] += n0 * t1;
            a[2] += n1 * t0;
        }
        if SECOND {
            a[3] += n0 * t2;
            a[4] += n1 * t1;
            a[5] += n2 * t0;
        }
    }
    a
}

/// The point and derivatives of a patch (see [`accumulate`]); the second
/// derivatives only when `SECOND` (else zero).
#[inline]
fn combine<'a, const NU: usize, const NV: usize, const SECOND: bool>(
    row: impl Fn(usize) -> &'a [DVec4],
    q: usize,
    bu: &[[f64; NU]; 3],
    bv: &[[f64; NV]; 3],
) -> SurfaceDerivs {
    derivs_of_homogeneous::<SECOND>(&accumulate::<NU, NV, true, SECOND>(row, q, bu, bv))
}

/// [`SurfaceDerivs::from_homogeneous`], the second derivatives zero unless
/// `SECOND`.
#[inline]
fn derivs_of_homogeneous<const SECOND: bool>(a: &[DVec4; 6]) -> SurfaceDerivs {
    let mut d = SurfaceDerivs::from_homogeneous(a);
    if !SECOND {
        (d.suu, d.suv, d.svv) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
    }
    d
}

/// The homogeneous point and derivatives (see [`accumulate`]) from the
/// Bezier piece holding `(u, v)` of a surface of orders `LU`, `LV`
/// (degree plus one) known at compile time, so the loops over the piece's
/// net are unrolled.
#[inline]
fn bezier_of<const LU: usize, const LV: usize, const FIRST: bool, const SECOND: bool>(
    b: &BezierPieces,
    u: f64,
    v: f64,
) -> [DVec4; 6] {
    let (net, [(su, iu), (sv, iv)]) = b.locate(u, v);
    let net = &net[..LU * LV];
    let bu = bernstein::<LU, SECOND>(LU - 1, su, iu);
    let bv = bernstein::<LV, SECOND>(LV - 1, sv, iv);
    accumulate::<LU, LV, FIRST, SECOND>(|l| &net[l * LU..][..LU], LV - 1, &bu, &bv)
}

impl NurbsSurface {
    /// Validates and builds a surface.
    pub fn new(spec: SurfaceSpec) -> Result<Self, GeometryError> {
        let (pu, pv) = spec.degree;
        let (nu, nv) = spec.count;
        if spec.points.len() != nu.saturating_mul(nv) || spec.weights.len() != spec.points.len() {
            return Err(GeometryError::WeightCount);
        }
        validate_knots(&spec.knots.0, pu, nu)?;
        validate_knots(&spec.knots.1, pv, nv)?;
        let control = homogeneous(&spec.points, &spec.weights)?;
        let full_u = (spec.knots.0[pu], spec.knots.0[nu]);
        let full_v = (spec.knots.1[pv], spec.knots.1[nv]);
        let domain = [
            clamp_domain(spec.domain.map(|d| d[0]), full_u)?,
            clamp_domain(spec.domain.map(|d| d[1]), full_v)?,
        ];
        let rational = spec.weights.iter().any(|&w| w != spec.weights[0]);
        let mut s = Self {
            degree_u: pu,
            degree_v: pv,
            n_u: nu,
            n_v: nv,
            knots_u: spec.knots.0,
            knots_v: spec.knots.1,
            control,
            rational,
            domain,
            periodic: spec.periodic,
            closed: [false; 2],
            offset: 0.0,
            pieces: Derived::default(),
            net_box: Derived::default(),
        };
        s.closed = s.measure_closed();
        Ok(s)
    }

    /// The surface offset by `distance` (mm) along its unit natural normal
    /// (IGES 140), exactly: points and first derivatives from the base's
    /// first and second derivatives, the second fundamental form exactly
    /// from the same (`L_o = L - d |n_u|^2`, ...), and only the tangential
    /// part of the second derivatives by central differences of the exact
    /// first derivatives.
    pub fn offset_by(&self, distance: f64) -> Self {
        let mut s = self.clone();
        s.offset += distance;
        s
    }

    /// The offset distance (mm) along the natural normal; 0 unless an
    /// offset surface.
    pub fn offset_distance(&self) -> f64 {
        self.offset
    }

    /// Degrees `(p, q)` in `u` and `v`.
    pub fn degree(&self) -> (usize, usize) {
        (self.degree_u, self.degree_v)
    }
    /// Control net size `(n_u, n_v)`.
    pub fn control_count(&self) -> (usize, usize) {
        (self.n_u, self.n_v)
    }
    /// Knot vectors `(u, v)`.
    pub fn knots(&self) -> (&[f64], &[f64]) {
        (&self.knots_u, &self.knots_v)
    }
    /// Homogeneous control points, `u` fastest.
    pub fn control(&self) -> &[DVec4] {
        &self.control
    }
    /// True when the weights are not all equal.
    pub fn is_rational(&self) -> bool {
        self.rational
    }
    /// Parameter ranges `[(u0, u1), (v0, v1)]` in use.
    pub fn domain(&self) -> [(f64, f64); 2] {
        self.domain
    }
    /// The periodic flags as read.
    pub fn periodic(&self) -> [bool; 2] {
        self.periodic
    }

    /// Whether the surface closes on itself across `u` and across `v`
    /// (a seam: the two boundary iso-curves coincide, to
    /// [`SEAM_TOLERANCE`] relative to the surface's size).
    pub fn closed_directions(&self) -> [bool; 2] {
        self.closed
    }

    /// [`Self::closed_directions`], checked at a few points.
    fn measure_closed(&self) -> [bool; 2] {
        let [(u0, u1), (v0, v1)] = self.domain;
        let b = self.control_bbox();
        let tol = SEAM_TOLERANCE * (b.max - b.min).length();
        let probes = [0.0, 0.23, 0.5, 0.77, 1.0];
        let along_u = probes.iter().all(|&t| {
            let v = v0 + t * (v1 - v0);
            self.point(u0, v).distance(self.point(u1, v)) <= tol
        });
        let along_v = probes.iter().all(|&t| {
            let u = u0 + t * (u1 - u0);
            self.point(u, v0).distance(self.point(u, v1)) <= tol
        });
        [along_u, along_v]
    }

    /// Box of the control points (contains the surface: convex hull),
    /// grown by the offset distance for an offset surface.
    pub fn control_bbox(&self) -> crate::Aabb {
        let mut b = *self.net_box.0.get_or_init(|| {
            let mut b = crate::Aabb::EMPTY;
            for c in &self.control {
                b.include(c.truncate() / c.w);
            }
            b
        });
        if !b.is_empty() {
            b.min -= DVec3::splat(self.offset.abs());
            b.max += DVec3::splat(self.offset.abs());
        }
        b
    }

    /// `(u, v)` brought into the domain: a parameter of a closed direction
    /// is taken modulo its period (a trimming curve may run past the end of
    /// a periodic range), the others are clamped.
    pub fn wrap_uv(&self, u: f64, v: f64) -> (f64, f64) {
        let [(u0, u1), (v0, v1)] = self.domain;
        if (u0..=u1).contains(&u) && (v0..=v1).contains(&v) {
            return (u, v);
        }
        let closed = self.closed_directions();
        let wrap = |x: f64, (a, b): (f64, f64), closed: bool| {
            let period = b - a;
            if closed && period > 0.0 && (x < a || x > b) {
                (a + (x - a).rem_euclid(period)).clamp(a, b)
            } else {
                x.clamp(a, b)
            }
        };
        (
            wrap(u, self.domain[0], closed[0]),
            wrap(v, self.domain[1], closed[1]),
        )
    }

    /// The surface's point where the parameter-space curve `c` (its `x`
    /// and `y` are `u` and `v`) is at `t`, wrapped into the domain.
    #[inline]
    pub fn point_along(&self, c: &NurbsCurve, t: f64) -> DVec3 {
        let q = c.point(t);
        let (u, v) = self.wrap_uv(q.x, q.y);
        self.point(u, v)
    }

    /// Clamps `(u, v)` into the domain.
    #[inline]
    pub fn clamp_uv(&self, u: f64, v: f64) -> (f64, f64) {
        (
            u.clamp(self.domain[0].0, self.domain[0].1),
            v.clamp(self.domain[1].0, self.domain[1].1),
        )
    }

    /// Point at `(u, v)`.
    #[inline]
    pub fn point(&self, u: f64, v: f64) -> DVec3 {
        // The commonest degrees without the derivatives (bit for bit the
        // derivatives' point, at about half the work).
        let alone = self.bezier_pieces().filter(|_| self.offset == 0.0);
        match alone.and_then(|b| self.fixed_degrees::<false, false>(b, u, v)) {
            Some(a) => a[0].truncate() * (1.0 / a[0].w),
            None => self.derivs1(u, v).point,
        }
    }

    /// [`bezier_of`] for the commonest degrees (1 to 3 in each direction),
    /// their loops fixed at compile time; `None` for the others.
    #[inline]
    fn fixed_degrees<const FIRST: bool, const SECOND: bool>(
        &self,
        b: &BezierPieces,
        u: f64,
        v: f64,
    ) -> Option<[DVec4; 6]> {
        Some(match (self.degree_u, self.degree_v) {
            (1, 1) => bezier_of::<2, 2, FIRST, SECOND>(b, u, v),
            (1, 2) => bezier_of::<2, 3, FIRST, SECOND>(b, u, v),
            (1, 3) => bezier_of::<2, 4, FIRST, SECOND>(b, u, v),
            (2, 1) => bezier_of::<3, 2, FIRST, SECOND>(b, u, v),
            (2, 2) => bezier_of::<3, 3, FIRST, SECOND>(b, u, v),
            (2, 3) => bezier_of::<3, 4, FIRST, SECOND>(b, u, v),
            (3, 1) => bezier_of::<4, 2, FIRST, SECOND>(b, u, v),
            (3, 2) => bezier_of::<4, 3, FIRST, SECOND>(b, u, v),
            (3, 3) => bezier_of::<4, 4, FIRST, SECOND>(b, u, v),
            _ => return None,
        })
    }

    /// Point and all partial derivatives up to second order at `(u, v)`,
    /// in one pass over the control net and exact for rational surfaces
    /// (Piegl & Tiller A3.6 on the homogeneous net, then A4.4). Allocates
    /// nothing.
    #[inline]
    pub fn derivs(&self, u: f64, v: f64) -> SurfaceDerivs {
        self.derivs_dispatch::<true>(u, v)
    }

    /// Point and first partial derivatives only (the second-derivative
    /// fields are zero): for Newton steps that need no curvature.
    #[inline]
    pub fn derivs1(&self, u: f64, v: f64) -> SurfaceDerivs {
        self.derivs_dispatch::<false>(u, v)
    }

    #[inline]
    fn derivs_dispatch<const SECOND: bool>(&self, u: f64, v: f64) -> SurfaceDerivs {
        if self.offset != 0.0 {
            return self.offset_derivs::<SECOND>(u, v);
        }
        self.base_derivs::<SECOND>(u, v)
    }

    /// Derivatives of the NURBS net itself (the base of an offset): from
    /// its Bezier pieces, or from the B-spline basis where the surface has
    /// too many pieces to keep them. (Always inlined: called, it returns
    /// its 144 bytes through memory, where a Newton step mostly reads a
    /// few of them; inlined, `trusurf slice revolved_3surf_b128.igs --tol
    /// 0.01 --inflection exact` takes 151 ms instead of 162 ms on one
    /// thread. The point alone, inlined so everywhere, was slower.)
    #[inline(always)]
    fn base_derivs<const SECOND: bool>(&self, u: f64, v: f64) -> SurfaceDerivs {
        let order = self.degree_u.max(self.degree_v) + 1;
        let pieces = self.bezier_pieces();
        // The commonest degrees with their loops fixed at compile time.
        if let Some(a) = pieces.and_then(|b| self.fixed_degrees::<true, SECOND>(b, u, v)) {
            return derivs_of_homogeneous::<SECOND>(&a);
        }
        match pieces {
            Some(b) if order <= CUBIC_ORDER => self.bezier_derivs::<CUBIC_ORDER, SECOND>(b, u, v),
            Some(b) if order <= SMALL_ORDER => self.bezier_derivs::<SMALL_ORDER, SECOND>(b, u, v),
            Some(b) => self.bezier_derivs::<MAX_ORDER, SECOND>(b, u, v),
            None => self.basis_derivs_any::<SECOND>(u, v),
        }
    }

    /// The net's Bezier pieces (made on the first call); `None` for a
    /// surface too large to keep them.
    #[inline]
    pub(crate) fn bezier_pieces(&self) -> Option<&BezierPieces> {
        self.pieces
            .0
            .get_or_init(|| BezierPieces::new(self))
            .as_ref()
    }

    /// [`Self::base_derivs`] from the B-spline basis, whatever the size.
    #[inline]
    fn basis_derivs_any<const SECOND: bool>(&self, u: f64, v: f64) -> SurfaceDerivs {
        let order = self.degree_u.max(self.degree_v) + 1;
        if order <= CUBIC_ORDER {
            self.derivs_in::<CUBIC_ORDER, SECOND>(u, v)
        } else if order <= SMALL_ORDER {
            self.derivs_in::<SMALL_ORDER, SECOND>(u, v)
        } else {
            self.derivs_in::<MAX_ORDER, SECOND>(u, v)
        }
    }

    /// Derivatives from the Bezier piece holding `(u, v)`.
    #[inline]
    fn bezier_derivs<const N: usize, const SECOND: bool>(
        &self,
        b: &BezierPieces,
        u: f64,
        v: f64,
    ) -> SurfaceDerivs {
        let (p, q) = (self.degree_u, self.degree_v);
        let (net, [(su, iu), (sv, iv)]) = b.locate(u, v);
        let bu = bernstein::<N, SECOND>(p, su, iu);
        let bv = bernstein::<N, SECOND>(q, sv, iv);
        combine::<N, N, SECOND>(|l| &net[l * (p + 1)..][..=p], q, &bu, &bv)
    }

    /// The unit natural normal of the base and its first derivatives at
    /// `(u, v)`, with the base's derivatives; `None` at a pole.
    fn base_normal(&self, u: f64, v: f64) -> Option<(SurfaceDerivs, DVec3, DVec3, DVec3)> {
        let b = self.base_derivs::<true>(u, v);
        let n = b.su.cross(b.sv);
        let len = n.length();
        if !(len > 0.0) {
            return None;
        }
        let unit = n / len;
        let nu = b.suu.cross(b.sv) + b.su.cross(b.suv);
        let nv = b.suv.cross(b.sv) + b.su.cross(b.svv);
        let du = (nu - unit * unit.dot(nu)) / len;
        let dv = (nv - unit * unit.dot(nv)) / len;
        Some((b, unit, du, dv))
    }

    fn offset_derivs<const SECOND: bool>(&self, u: f64, v: f64) -> SurfaceDerivs {
        let d = self.offset;
        let Some((b, n, nu, nv)) = self.base_normal(u, v) else {
            // A pole of the base: its offset point is not defined by the
            // normal there; the base point stands in.
            return self.base_derivs::<SECOND>(u, v);
        };
        let mut out = SurfaceDerivs {
            point: b.point + d * n,
            su: b.su + d * nu,
            sv: b.sv + d * nv,
            suu: DVec3::ZERO,
            suv: DVec3::ZERO,
            svv: DVec3::ZERO,
        };
        if SECOND {
            // Tangential parts of n_uu, n_uv, n_vv by central differences
            // of the exact n_u, n_v; normal parts exactly (n . n_uu =
            // -|n_u|^2, ...), so the second fundamental form is exact.
            let [(u0, u1), (v0, v1)] = self.domain;
            let (eu, ev) = (
                OFFSET_DIFFERENCE_STEP * (u1 - u0),
                OFFSET_DIFFERENCE_STEP * (v1 - v0),
            );
            let (ua, ub) = ((u - eu).max(u0), (u + eu).min(u1));
            let (va, vb) = ((v - ev).max(v0), (v + ev).min(v1));
            let at = |u: f64, v: f64| self.base_normal(u, v).map(|x| (x.2, x.3));
            let tangential = |x: DVec3| x - n * n.dot(x);
            if let (Some(a), Some(c), Some(e), Some(f)) =
                (at(ua, v), at(ub, v), at(u, va), at(u, vb))
            {
                let nuu = tangential((c.0 - a.0) / (ub - ua)) - n * nu.length_squared();
                let nvv = tangential((f.1 - e.1) / (vb - va)) - n * nv.length_squared();
                let nuv = tangential(0.5 * ((f.0 - e.0) / (vb - va) + (c.1 - a.1) / (ub - ua)))
                    - n * nu.dot(nv);
                out.suu = b.suu + d * nuu;
                out.suv = b.suv + d * nuv;
                out.svv = b.svv + d * nvv;
            } else {
                out.suu = b.suu;
                out.suv = b.suv;
                out.svv = b.svv;
            }
        }
        out
    }

    #[inline]
    fn derivs_in<const N: usize, const SECOND: bool>(&self, u: f64, v: f64) -> SurfaceDerivs {
        let (p, q) = (self.degree_u, self.degree_v);
        let bu = basis_derivs_upto::<N, SECOND>(&self.knots_u, p, self.n_u, u);
        let bv = basis_derivs_upto::<N, SECOND>(&self.knots_v, q, self.n_v, v);
        let (u0, v0) = (bu.span - p, bv.span - q);
        combine::<N, N, SECOND>(
            |l| &self.control[(v0 + l) * self.n_u + u0..][..=p],
            q,
            &bu.values,
            &bv.values,
        )
    }

    /// Distinct knots of `u` (dir 0) or `v` (dir 1) inside the domain, ends
    /// included.
    pub fn breakpoints(&self, dir: usize) -> Vec<f64> {
        let (knots, p, n) = if dir == 0 {
            (&self.knots_u, self.degree_u, self.n_u)
        } else {
            (&self.knots_v, self.degree_v, self.n_v)
        };
        let (a, b) = self.domain[dir];
        let mut out: Vec<f64> = breakpoints(knots, p, n)
            .into_iter()
            .filter(|&k| k > a && k < b)
            .collect();
        out.insert(0, a);
        out.push(b);
        out
    }

    /// Parameter values in direction `dir`: every polynomial piece split
    /// into `per_span` equal steps, ends included, at most `max` values
    /// (pieces are merged evenly past that).
    pub fn sample_params(&self, dir: usize, per_span: usize, max: usize) -> Vec<f64> {
        let bps = self.breakpoints(dir);
        let pieces = bps.len() - 1;
        let per = per_span.max(1);
        if pieces * per < max.max(2) {
            let mut out = Vec::with_capacity(pieces * per + 1);
            for w in bps.windows(2) {
                for k in 0..per {
                    out.push(w[0] + (w[1] - w[0]) * k as f64 / per as f64);
                }
            }
            out.push(bps[pieces]);
            out
        } else {
            let (a, b) = self.domain[dir];
            let n = max.max(2) - 1;
            (0..=n).map(|k| a + (b - a) * k as f64 / n as f64).collect()
        }
    }

    /// Applies an affine map to the control points (exact for NURBS).
    pub fn transformed(&self, m: &DAffine3) -> Self {
        let mut s = self.clone();
        for pw in &mut s.control {
            let w = pw.w;
            let p = m.transform_point3(pw.truncate() / w);
            *pw = (p * w).extend(w);
        }
        // An offset scales with a uniform scale and turns round with a
        // reflection (the mapped natural normal is the other way).
        let det = m.matrix3.determinant();
        s.offset = self.offset * det.signum() * det.abs().cbrt();
        s
    }

    /// The same surface with the `u` direction reversed (flips the natural
    /// normal `s_u x s_v`).
    pub fn reversed_u(&self) -> Self {
        let (a, b) = (self.knots_u[0], *self.knots_u.last().unwrap_or(&0.0));
        let mut s = self.clone();
        s.knots_u = self.knots_u.iter().rev().map(|k| a + b - k).collect();
        for j in 0..self.n_v {
            s.control[j * self.n_u..(j + 1) * self.n_u].reverse();
        }
        s.domain[0] = (a + b - self.domain[0].1, a + b - self.domain[0].0);
        // Reversing u turns the natural normal round.
        s.offset = -self.offset;
        s
    }

    /// The same surface with `u` and `v` exchanged (flips the natural
    /// normal).
    pub fn swapped_uv(&self) -> Self {
        let mut control = Vec::with_capacity(self.control.len());
        for i in 0..self.n_u {
            for j in 0..self.n_v {
                control.push(self.control[j * self.n_u + i]);
            }
        }
        Self {
            degree_u: self.degree_v,
            degree_v: self.degree_u,
            n_u: self.n_v,
            n_v: self.n_u,
            knots_u: self.knots_v.clone(),
            knots_v: self.knots_u.clone(),
            control,
            rational: self.rational,
            domain: [self.domain[1], self.domain[0]],
            periodic: [self.periodic[1], self.periodic[0]],
            closed: [self.closed[1], self.closed[0]],
            // Swapping u and v turns the natural normal round.
            offset: -self.offset,
            pieces: Derived::default(),
            net_box: Derived::default(),
        }
    }

    /// Surface of revolution: `profile` swept about the axis through
    /// `axis_point` along unit `axis_dir`, from angle `a0` to `a1` (right
    /// hand about the axis). `u` runs around the axis (the exact rational
    /// circle of A7.1, parameter = angle at the quarter breaks), `v` along
    /// the profile (Piegl & Tiller A8.1). With the profile running bottom
    /// to top on the outside of a solid about +z, `s_u x s_v` points out.
    pub fn revolve(
        profile: &NurbsCurve,
        axis_point: DVec3,
        axis_dir: DVec3,
        a0: f64,
        a1: f64,
    ) -> Result<Self, GeometryError> {
        let axis_dir = axis_dir.try_normalize().ok_or(GeometryError::BadArc)?;
        let unit = NurbsCurve::arc(DVec3::ZERO, DVec3::X, DVec3::Y, 1.0, a0, a1)?;
        let nu = unit.control().len();
        let nv = profile.control().len();
        let mut points = Vec::with_capacity(nu * nv);
        let mut weights = Vec::with_capacity(nu * nv);
        for pw in profile.control() {
            let wp = pw.w;
            let p = pw.truncate() / wp;
            let rel = p - axis_point;
            let h = rel.dot(axis_dir);
            let o = axis_point + h * axis_dir;
            let x = p - o;
            let r = x.length();
            let xa = if r > 0.0 {
                x / r
            } else {
                axis_dir.any_orthonormal_vector()
            };
            let ya = axis_dir.cross(xa);
            for cw in unit.control() {
                let wc = cw.w;
                let c = cw.truncate() / wc;
                points.push(o + r * (c.x * xa + c.y * ya));
                weights.push(wc * wp);
            }
        }
        let (kv_a, kv_b) = profile.domain();
        Self::new(SurfaceSpec {
            degree: (2, profile.degree()),
            count: (nu, nv),
            knots: (unit.knots().to_vec(), profile.knots().to_vec()),
            points,
            weights,
            domain: Some([unit.domain(), (kv_a, kv_b)]),
            periodic: [false, false],
        })
    }

    /// Ruled surface between two curves (IGES 118 form 1 style: both
    /// parameterised over their own domains), `u` along the curves, `v`
    /// from `c0` (v = 0) to `c1` (v = 1). The curves are made compatible by
    /// degree elevation and knot refinement.
    pub fn ruled(c0: &NurbsCurve, c1: &NurbsCurve) -> Result<Self, GeometryError> {
        let (a, b) = crate::compat::make_compatible(c0, c1)?;
        let n = a.control().len();
        let mut points = Vec::with_capacity(2 * n);
        let mut weights = Vec::with_capacity(2 * n);
        for c in [&a, &b] {
            for pw in c.control() {
                points.push(pw.truncate() / pw.w);
                weights.push(pw.w);
            }
        }
        Self::new(SurfaceSpec {
            degree: (a.degree(), 1),
            count: (n, 2),
            knots: (a.knots().to_vec(), vec![0.0, 0.0, 1.0, 1.0]),
            points,
            weights,
            domain: Some([a.domain(), (0.0, 1.0)]),
            periodic: [false, false],
        })
    }

    /// A bilinear planar patch with corners `p00 + s e_u + t e_v`,
    /// `s, t` in 0..1.
    pub fn planar_patch(origin: DVec3, e_u: DVec3, e_v: DVec3) -> Self {
        let pts = [origin, origin + e_u, origin + e_v, origin + e_u + e_v];
        Self {
            degree_u: 1,
            degree_v: 1,
            n_u: 2,
            n_v: 2,
            knots_u: vec![0.0, 0.0, 1.0, 1.0],
            knots_v: vec![0.0, 0.0, 1.0, 1.0],
            control: pts.iter().map(|p| p.extend(1.0)).collect(),
            rational: false,
            domain: [(0.0, 1.0), (0.0, 1.0)],
            periodic: [false, false],
            closed: [false, false],
            offset: 0.0,
            pieces: Derived::default(),
            net_box: Derived::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    /// The control box, kept once asked for, is each surface's own: a
    /// copy moved or offset after the original's box was kept has the box
    /// of its own control points (grown by its offset), not the original's.
    #[test]
    fn a_kept_control_box_is_not_carried_to_a_changed_copy() {
        let own = |s: &NurbsSurface| {
            let mut b = crate::Aabb::EMPTY;
            for c in s.control() {
                b.include(c.truncate() / c.w);
            }
            let grow = DVec3::splat(s.offset_distance().abs());
            (b.min - grow, b.max + grow)
        };
        let s = wavy(3, 2);
        let first = s.control_bbox();
        assert_eq!((first.min, first.max), own(&s));
        // (Asked again: the kept box.)
        assert_eq!(s.control_bbox().min, first.min);
        let m = DAffine3::from_scale_rotation_translation(
            DVec3::splat(2.0),
            glam::DQuat::from_rotation_z(0.3),
            DVec3::new(5.0, -3.0, 7.0),
        );
        for copy in [s.transformed(&m), s.offset_by(1.5), s.clone()] {
            let b = copy.control_bbox();
            assert_eq!((b.min, b.max), own(&copy));
        }
        assert_ne!(s.transformed(&m).control_bbox().min, first.min);
    }

    #[test]
    fn revolved_line_is_a_cylinder_with_outward_normal() {
        let line = NurbsCurve::line(DVec3::new(40.0, 0.0, 0.0), DVec3::new(40.0, 0.0, 100.0));
        let s = NurbsSurface::revolve(&line, DVec3::ZERO, DVec3::Z, 0.0, TAU).unwrap();
        for i in 0..=20 {
            for j in 0..=4 {
                let (u, v) = (TAU * i as f64 / 20.0, j as f64 / 4.0);
                let d = s.derivs(u, v);
                let r = (d.point.x.hypot(d.point.y) - 40.0).abs();
                assert!(r < 1e-12, "off the cylinder by {r}");
                let n = d.su.cross(d.sv).normalize();
                let radial = DVec3::new(d.point.x, d.point.y, 0.0).normalize();
                assert!((n - radial).length() < 1e-12);
            }
        }
    }

    /// A wavy rational surface of degrees `(p, q)` with an interior knot
    /// of every multiplicity from 1 to the degree (a crease where it is
    /// the degree).
    fn wavy(p: usize, q: usize) -> NurbsSurface {
        let knots = |d: usize| -> Vec<f64> {
            let mut k = vec![0.0; d + 1];
            for (m, x) in (1..=d).zip([0.2, 0.45, 0.6, 0.8, 0.9, 0.95, 0.97]) {
                k.extend(std::iter::repeat_n(x, m));
            }
            k.extend(std::iter::repeat_n(1.0, d + 1));
            k
        };
        let (ku, kv) = (knots(p), knots(q));
        let (nu, nv) = (ku.len() - p - 1, kv.len() - q - 1);
        let mut points = Vec::new();
        let mut weights = Vec::new();
        for j in 0..nv {
            for i in 0..nu {
                let (x, y) = (i as f64, j as f64);
                points.push(DVec3::new(
                    x,
                    y,
                    (1.3 * x).sin() * (0.7 * y).cos() + 0.1 * x * y,
                ));
                weights.push(1.0 + 0.3 * ((i * 7 + j * 3) % 5) as f64);
            }
        }
        NurbsSurface::new(SurfaceSpec {
            degree: (p, q),
            count: (nu, nv),
            knots: (ku, kv),
            points,
            weights,
            domain: None,
            periodic: [false; 2],
        })
        .unwrap()
    }

    /// Evaluation from the Bezier pieces agrees with the B-spline basis
    /// (Cox-de Boor) for degrees 1 to 7, rational, at and between
    /// repeated knots and outside the domain (both extend the end pieces).
    #[test]
    fn bezier_pieces_evaluate_as_the_b_spline_basis() {
        for (p, q) in [(1, 1), (2, 3), (3, 3), (3, 5), (4, 2), (7, 6)] {
            let s = wavy(p, q);
            assert!(s.bezier_pieces().is_some());
            let mut ts: Vec<f64> = (0..=40).map(|k| -0.05 + 1.1 * k as f64 / 40.0).collect();
            ts.extend([0.2, 0.45, 0.6, 0.8, 0.9, 0.0, 1.0]);
            for &u in &ts {
                for &v in &ts {
                    let a = s.base_derivs::<true>(u, v);
                    let b = s.basis_derivs_any::<true>(u, v);
                    let scale = 1.0 + b.suu.length() + b.svv.length();
                    for (x, y) in [
                        (a.point, b.point),
                        (a.su, b.su),
                        (a.sv, b.sv),
                        (a.suu, b.suu),
                        (a.suv, b.suv),
                        (a.svv, b.svv),
                    ] {
                        assert!(
                            (x - y).length() <= 1e-11 * scale,
                            "degree ({p}, {q}) at ({u}, {v}): {x} against {y}"
                        );
                    }
                    let c = s.base_derivs::<false>(u, v);
                    assert_eq!((c.point, c.su, c.sv), (a.point, a.su, a.sv));
                    // The point alone is the derivatives' point, bit for
                    // bit (Newton's steps onto a plane check it first).
                    assert_eq!(s.point(u, v), c.point, "degree ({p}, {q}) at ({u}, {v})");
                }
            }
        }
    }
}
