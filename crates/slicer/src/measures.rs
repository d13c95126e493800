//! The paper's error predictions for a sloped layer edge (eqs 1-3), in the
//! numerically stable forms of DESIGN.md, and the square-edge cusp of
//! Dolenc & Makela for the baseline.
//!
//! Inputs at a contour point: the layer thickness `t`, the angle `alpha`
//! between the outward normal and the layer plane (`sin alpha = n_z`) and
//! the normal curvature `kappa` along the cutting vector. The local
//! surface is the circle of radius `R = 1/|kappa|` through the point.

/// `cos(alpha)` at or below which the surface counts as horizontal: the
/// ruling would be horizontal and the predictions are unbounded.
pub const HORIZONTAL_COS: f64 = 1e-9;

/// Half length of the ruling, `L = t / (2 cos alpha)` (infinite for a
/// horizontal surface).
#[inline]
pub fn half_ruling(t: f64, alpha: f64) -> f64 {
    let c = alpha.cos().abs();
    if c <= HORIZONTAL_COS {
        f64::INFINITY
    } else {
        t / (2.0 * c)
    }
}

/// Cusp height (eq 1): `delta = sqrt(L^2 + R^2) - R`, computed as
/// `L^2 / (sqrt(L^2 + R^2) + R)`; zero for zero curvature.
#[inline]
pub fn cusp_height(t: f64, alpha: f64, kappa: f64) -> f64 {
    let l = half_ruling(t, alpha);
    if kappa == 0.0 {
        return 0.0;
    }
    if !l.is_finite() {
        return f64::INFINITY;
    }
    let r = 1.0 / kappa.abs();
    let d = l.hypot(r);
    l * l / (d + r)
}

/// In-plane difference at the top and at the bottom of the layer (eqs 2
/// and 3): with `d = sqrt(L^2 + R^2)` and `phi = alpha +- atan(L / R)`,
/// `eps = L^2 / (|d cos phi| + sqrt((d cos phi)^2 - L^2))`, the nearest of
/// the two points where the layer plane meets the local circle. Infinite
/// where the plane misses the circle; zero for zero curvature.
#[inline]
pub fn in_plane_difference(t: f64, alpha: f64, kappa: f64) -> (f64, f64) {
    let l = half_ruling(t, alpha);
    if kappa == 0.0 {
        return (0.0, 0.0);
    }
    if !l.is_finite() {
        return (f64::INFINITY, f64::INFINITY);
    }
    let r = 1.0 / kappa.abs();
    let d = l.hypot(r);
    let spread = l.atan2(r);
    let one = |phi: f64| {
        let dc = d * phi.cos();
        let disc = dc * dc - l * l;
        if disc < 0.0 {
            f64::INFINITY
        } else {
            l * l / (dc.abs() + disc.sqrt())
        }
    };
    // Convex: the surface falls away above; concave: mirrored.
    if kappa > 0.0 {
        (one(alpha + spread), one(alpha - spread))
    } else {
        (one(alpha - spread), one(alpha + spread))
    }
}

/// Square-edged layer cusp (Dolenc & Makela): `t |n_z|`.
#[inline]
pub fn square_edge_cusp(t: f64, n_z: f64) -> f64 {
    t * n_z.abs()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_equator_cusp_is_closed_form() {
        let (t, r): (f64, f64) = (10.0, 50.0);
        let want = ((t / 2.0).powi(2) + r * r).sqrt() - r;
        assert!((cusp_height(t, 0.0, 1.0 / r) - want).abs() < 1e-14);
        // At the equator the in-plane difference is the sphere's radius
        // loss at the layer's top and bottom, close to the cusp.
        let (top, bottom) = in_plane_difference(t, 0.0, 1.0 / r);
        let radial = r - (r * r - (t / 2.0).powi(2)).sqrt();
        assert!(
            (top - radial).abs() < 1e-12 && (bottom - radial).abs() < 1e-12,
            "{top} {bottom}"
        );
    }

    #[test]
    fn flat_and_huge_radius_are_stable() {
        assert_eq!(cusp_height(70.0, 0.3, 0.0), 0.0);
        assert_eq!(in_plane_difference(70.0, 0.3, 0.0), (0.0, 0.0));
        // R = 1e12 mm: no cancellation.
        let c = cusp_height(1.0, 0.0, 1e-12);
        assert!((c - 0.125e-12).abs() < 1e-20, "{c}");
    }

    /// The in-plane formula against the exact intersection of the layer
    /// plane with the local circle, for convex and concave points.
    #[test]
    fn in_plane_matches_the_local_circle() {
        let cases: [(f64, f64, f64); 4] = [
            (0.3, 0.02, 4.0),
            (-0.5, 0.05, 2.0),
            (1.1, 0.01, 3.0),
            (0.7, -0.03, 2.0),
        ];
        for &(alpha, kappa, t) in &cases {
            let (s, c): (f64, f64) = (alpha.sin(), alpha.cos());
            // In the vertical plane of the normal: horizontal x outward,
            // z up. Point at the origin, normal (c, s), cutting vector (-s, c).
            let n = (c, s);
            let cut = (-s, c);
            let r = 1.0 / kappa.abs();
            let sign = if kappa > 0.0 { -1.0 } else { 1.0 };
            let centre = (sign * r * n.0, sign * r * n.1);
            let mut got = [0.0; 2];
            for (k, zp) in [t / 2.0, -t / 2.0].into_iter().enumerate() {
                let ruling_x = cut.0 * zp / cut.1;
                let dz = zp - centre.1;
                let half = (r * r - dz * dz).sqrt();
                let xs = [centre.0 - half, centre.0 + half];
                got[k] = xs
                    .iter()
                    .map(|x| (x - ruling_x).abs())
                    .fold(f64::INFINITY, f64::min);
            }
            let (top, bottom) = in_plane_difference(t, alpha, kappa);
            let (a, b) = (top, bottom);
            assert!(
                (a - got[0]).abs() < 1e-9 && (b - got[1]).abs() < 1e-9,
                "alpha {alpha} kappa {kappa}: {a} {b} vs {got:?}"
            );
        }
    }
}
