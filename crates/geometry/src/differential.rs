//! Differential geometry at a surface point: normal, fundamental forms and
//! normal curvature (the paper's eqs 4-8).
//!
//! Sign convention (DESIGN.md, and the reference fixtures): curvatures are
//! taken with the *outward* normal and are positive where the surface bends
//! away from it (convex); a sphere of radius `R` has `+1/R`. That is
//! `kappa = -sf(c, c) / ff(c, c)`.

use glam::{DVec3, DVec4};

/// Point and partial derivatives up to second order.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurfaceDerivs {
    /// `s(u, v)`.
    pub point: DVec3,
    /// `s_u`.
    pub su: DVec3,
    /// `s_v`.
    pub sv: DVec3,
    /// `s_uu`.
    pub suu: DVec3,
    /// `s_uv`.
    pub suv: DVec3,
    /// `s_vv`.
    pub svv: DVec3,
}

/// First fundamental form (eq 5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FirstForm {
    /// `E = s_u . s_u`.
    pub e: f64,
    /// `F = s_u . s_v`.
    pub f: f64,
    /// `G = s_v . s_v`.
    pub g: f64,
}

/// Second fundamental form (eq 6), with the normal it was taken with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SecondForm {
    /// `L = n . s_uu`.
    pub l: f64,
    /// `M = n . s_uv`.
    pub m: f64,
    /// `N = n . s_vv`.
    pub n: f64,
}

/// Principal curvatures (`k1 >= k2`) and the direction of `k1`, in the
/// convex-positive convention.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrincipalCurvatures {
    /// Larger principal curvature.
    pub k1: f64,
    /// Smaller principal curvature.
    pub k2: f64,
    /// Unit tangent direction of `k1`.
    pub k1_dir: DVec3,
}

/// Relative size of `|s_u x s_v|` against `|s_u| |s_v|` below which the
/// parameterisation is taken as degenerate (a pole or a collapsed edge).
pub const DEGENERATE_NORMAL_RATIO: f64 = 1e-10;

impl SurfaceDerivs {
    /// Euclidean derivatives from the homogeneous ones
    /// `[A00, A10, A01, A20, A11, A02]` (Piegl & Tiller A4.4 for d = 2).
    #[inline]
    pub fn from_homogeneous(a: &[DVec4; 6]) -> Self {
        let w = a[0].w;
        let inv = 1.0 / w;
        let point = a[0].truncate() * inv;
        let su = (a[1].truncate() - a[1].w * point) * inv;
        let sv = (a[2].truncate() - a[2].w * point) * inv;
        let suu = (a[3].truncate() - 2.0 * a[1].w * su - a[3].w * point) * inv;
        let suv = (a[4].truncate() - a[1].w * sv - a[2].w * su - a[4].w * point) * inv;
        let svv = (a[5].truncate() - 2.0 * a[2].w * sv - a[5].w * point) * inv;
        Self {
            point,
            su,
            sv,
            suu,
            suv,
            svv,
        }
    }

    /// Unit natural normal `s_u x s_v / |s_u x s_v|`, or `None` where the
    /// parameterisation is degenerate.
    #[inline]
    pub fn natural_normal(&self) -> Option<DVec3> {
        let n = self.su.cross(self.sv);
        let len = n.length();
        let (lu, lv) = (self.su.length(), self.sv.length());
        let scale = lu * lv;
        // A partial derivative that has collapsed against the other (a
        // pole) leaves only rounding noise in the cross product.
        let collapsed = lu <= DEGENERATE_NORMAL_RATIO * lv || lv <= DEGENERATE_NORMAL_RATIO * lu;
        if !collapsed && len > DEGENERATE_NORMAL_RATIO * scale && len > 0.0 {
            Some(n / len)
        } else {
            None
        }
    }

    /// First fundamental form (eq 5).
    #[inline]
    pub fn first_form(&self) -> FirstForm {
        FirstForm {
            e: self.su.dot(self.su),
            f: self.su.dot(self.sv),
            g: self.sv.dot(self.sv),
        }
    }

    /// Second fundamental form (eq 6) with the unit normal `n`.
    #[inline]
    pub fn second_form(&self, n: DVec3) -> SecondForm {
        SecondForm {
            l: n.dot(self.suu),
            m: n.dot(self.suv),
            n: n.dot(self.svv),
        }
    }

    /// Parameter-space direction `(du, dv)` of the tangent vector `dir`
    /// (eq 8: `dir = s_u du + s_v dv`, solved in the least-squares sense
    /// through the first fundamental form).
    #[inline]
    pub fn tangent_to_param(&self, dir: DVec3) -> (f64, f64) {
        let ff = self.first_form();
        let (bu, bv) = (self.su.dot(dir), self.sv.dot(dir));
        let det = ff.e * ff.g - ff.f * ff.f;
        ((ff.g * bu - ff.f * bv) / det, (ff.e * bv - ff.f * bu) / det)
    }

    /// Normal curvature in the tangent direction `dir` (eqs 4, 7 and 8),
    /// with the outward unit normal `outward`: positive where convex.
    #[inline]
    pub fn normal_curvature(&self, outward: DVec3, dir: DVec3) -> f64 {
        let (du, dv) = self.tangent_to_param(dir);
        let ff = self.first_form();
        let sf = self.second_form(outward);
        let num = sf.l * du * du + 2.0 * sf.m * du * dv + sf.n * dv * dv;
        let den = ff.e * du * du + 2.0 * ff.f * du * dv + ff.g * dv * dv;
        -num / den
    }

    /// Mean and Gaussian curvature `(H, K)` in the convex-positive
    /// convention for the outward unit normal `outward`.
    #[inline]
    pub fn mean_gaussian(&self, outward: DVec3) -> (f64, f64) {
        let ff = self.first_form();
        let sf = self.second_form(outward);
        let det = ff.e * ff.g - ff.f * ff.f;
        let k = (sf.l * sf.n - sf.m * sf.m) / det;
        let h = -(ff.e * sf.n - 2.0 * ff.f * sf.m + ff.g * sf.l) / (2.0 * det);
        (h, k)
    }

    /// The second fundamental form as a bilinear form on tangent vectors,
    /// `II(a, b)`, taken with the unit normal `n`.
    #[inline]
    pub fn second_form_on(&self, n: DVec3, a: DVec3, b: DVec3) -> f64 {
        let (au, av) = self.tangent_to_param(a);
        let (bu, bv) = self.tangent_to_param(b);
        let sf = self.second_form(n);
        sf.l * au * bu + sf.m * (au * bv + av * bu) + sf.n * av * bv
    }

    /// Principal curvatures and the direction of the larger one, from the
    /// symmetric shape operator in an orthonormal tangent frame (stable at
    /// umbilics such as every point of a sphere).
    pub fn principal(&self, outward: DVec3) -> PrincipalCurvatures {
        let e1 = self
            .su
            .try_normalize()
            .unwrap_or_else(|| outward.any_orthonormal_vector());
        let e2 = outward.cross(e1).normalize_or_zero();
        let a = -self.second_form_on(outward, e1, e1);
        let b = -self.second_form_on(outward, e1, e2);
        let c = -self.second_form_on(outward, e2, e2);
        let mean = 0.5 * (a + c);
        let half = 0.5 * (a - c);
        let r = half.hypot(b);
        let (k1, k2) = (mean + r, mean - r);
        // Eigenvector of [[a, b], [b, c]] for k1.
        let theta = 0.5 * b.atan2(half);
        let k1_dir = (theta.cos() * e1 + theta.sin() * e2).normalize_or_zero();
        PrincipalCurvatures { k1, k2, k1_dir }
    }
}

/// The cutting vector of DESIGN.md at a point with outward unit normal `n`:
/// the unit surface tangent in the vertical plane through `n`, pointing up
/// (`normalize(z - (z.n) n)`); `None` where `n` is vertical.
#[inline]
pub fn steepest_ascent(n: DVec3) -> Option<DVec3> {
    (DVec3::Z - n.z * n).try_normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{NurbsCurve, NurbsSurface};
    use std::f64::consts::{PI, TAU};

    fn sphere(r: f64) -> NurbsSurface {
        let arc = NurbsCurve::arc(DVec3::ZERO, DVec3::X, DVec3::Z, r, -PI / 2.0, PI / 2.0).unwrap();
        NurbsSurface::revolve(&arc, DVec3::ZERO, DVec3::Z, 0.0, TAU).unwrap()
    }

    #[test]
    fn sphere_curvatures_are_one_over_r() {
        let s = sphere(50.0);
        for &(u, v) in &[(0.3, -1.0), (2.0, 0.2), (4.5, 1.3), (6.0, -0.1)] {
            let d = s.derivs(u, v);
            let n = d.natural_normal().unwrap();
            assert!(
                (n - d.point / 50.0).length() < 1e-12,
                "natural normal points out"
            );
            let c = steepest_ascent(n).unwrap();
            assert!((d.normal_curvature(n, c) - 0.02).abs() < 1e-14);
            let p = d.principal(n);
            assert!((p.k1 - 0.02).abs() < 1e-14 && (p.k2 - 0.02).abs() < 1e-14);
        }
    }

    #[test]
    fn cylinder_principal_curvatures() {
        let line = NurbsCurve::line(DVec3::new(40.0, 0.0, 0.0), DVec3::new(40.0, 0.0, 100.0));
        let s = NurbsSurface::revolve(&line, DVec3::ZERO, DVec3::Z, 0.0, TAU).unwrap();
        let d = s.derivs(1.0, 0.5);
        let n = d.natural_normal().unwrap();
        let p = d.principal(n);
        assert!((p.k1 - 1.0 / 40.0).abs() < 1e-14 && p.k2.abs() < 1e-14);
        assert!(p.k1_dir.z.abs() < 1e-12, "k1 is around the axis");
        let c = steepest_ascent(n).unwrap();
        assert!(
            d.normal_curvature(n, c).abs() < 1e-14,
            "zero along the ruling"
        );
    }
}
