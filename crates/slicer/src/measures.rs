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

/// Whether both in-plane differences of [`in_plane_difference`] are
/// finite (the layer's two planes meet the local circle), without
/// computing them: with `phi = alpha +- atan(L / R)`, `d cos phi` is
/// `R cos alpha -+ L sin alpha`, so both planes meet the circle where
/// `|R cos alpha| - L |sin alpha| >= L` (the smaller of the two against
/// `L`; it cannot be below `-L`, as `|sin alpha| <= 1`). (One `sin_cos` where the
/// differences take an `atan2` and three cosines: it decides, for every
/// ruling of every measured layer, whether the ruling is judged in plane.)
#[inline]
pub fn in_plane_difference_is_finite(t: f64, alpha: f64, kappa: f64) -> bool {
    if kappa == 0.0 {
        return true;
    }
    let (s, c) = alpha.sin_cos();
    if c.abs() <= HORIZONTAL_COS {
        return false;
    }
    let l = t / (2.0 * c.abs());
    let r = 1.0 / kappa.abs();
    (r * c).abs() - l * s.abs() >= l
}

/// The ruling's tilt from the layer axis where a machine reaches at most
/// `max_tilt` (radians): the surface's own, `|alpha|` (the cutting vector
/// is square to the normal in the normal's vertical plane), limited to
/// `max_tilt`, on the slope's side.
#[inline]
pub fn limited_tilt(alpha: f64, max_tilt: f64) -> f64 {
    alpha.clamp(-max_tilt, max_tilt)
}

/// The cutting vector `c` (unit, up) turned towards the layer axis in its
/// vertical plane where it leans further than `max_tilt` (radians) from it:
/// the direction a machine limited to `max_tilt` cuts the ruling along.
pub fn limited_cutting(c: glam::DVec3, max_tilt: f64) -> glam::DVec3 {
    let horizontal = c.truncate();
    if horizontal.length() <= c.z.abs() * max_tilt.tan() {
        return c;
    }
    match horizontal.try_normalize() {
        Some(h) => {
            let (s, co) = max_tilt.sin_cos();
            (h * s).extend(co)
        }
        None => c,
    }
}

/// In-plane difference at the top and at the bottom of the layer, and the
/// cusp height, of a ruling tilted `beta` from the layer axis (on the
/// slope's side, as [`limited_tilt`] gives it) through a contour point of
/// slope `alpha` and normal curvature `kappa`: eqs 1-3's local circle
/// against a ruling that is no tangent of it where `beta != alpha` (a
/// machine that cannot tilt its wire or tool as far as the surface
/// slopes). The layer plane `z = +-t/2` meets the circle nearest the
/// ruling's end there (infinite where it misses the circle); the cusp is
/// the largest distance from the ruling, within the layer, to the circle.
/// With `beta == alpha` these are eqs 1-3 (to rounding).
pub fn tilted_ruling_errors(t: f64, alpha: f64, kappa: f64, beta: f64) -> (f64, f64, f64) {
    // In the normal's vertical plane: x outward, z up, the point at the
    // origin, the normal (cos alpha, sin alpha), the ruling x = -tan(beta) z.
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    if cb.abs() <= HORIZONTAL_COS {
        return (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    }
    let tb = sb / cb;
    let h = 0.5 * t;
    if kappa == 0.0 {
        // The surface is the line x = -tan(alpha) z.
        if ca.abs() <= HORIZONTAL_COS {
            return (f64::INFINITY, f64::INFINITY, f64::INFINITY);
        }
        let apart = h * (sa / ca - tb).abs();
        return (apart, apart, h * (sa * cb - ca * sb).abs() / cb);
    }
    let r = 1.0 / kappa.abs();
    // The circle's centre: inside (against the normal) where convex.
    let side = if kappa > 0.0 { -r } else { r };
    let (cx, cz) = (side * ca, side * sa);
    // Nearest point of the circle at height z to the ruling's end there:
    // x = cx -+ sqrt(cx^2 + q), q = z (2 cz - z) (R^2 = cx^2 + cz^2), the
    // root nearer the origin without cancellation.
    let inplane = |z: f64| {
        let q = z * (2.0 * cz - z);
        let disc = cx * cx + q;
        if disc < 0.0 {
            return f64::INFINITY;
        }
        let root = disc.sqrt();
        let near = if cx == 0.0 {
            root
        } else {
            -cx.signum() * q / (cx.abs() + root)
        };
        let far = 2.0 * cx - near;
        let x = -tb * z;
        (near - x).abs().min((far - x).abs())
    };
    // Distance from the ruling's point at height z to the circle:
    // (|p|^2 - 2 p.c) / (|p - c| + R), without cancellation.
    let off = |z: f64| {
        let (px, pz) = (-tb * z, z);
        let num = px * px + pz * pz - 2.0 * (px * cx + pz * cz);
        let d = ((px - cx).powi(2) + (pz - cz).powi(2)).sqrt();
        (num / (d + r)).abs()
    };
    // The largest at an end, or where the ruling passes nearest the
    // centre (inside the layer).
    let nearest = cb * cb * (cz - tb * cx);
    let mut cusp = off(h).max(off(-h));
    if nearest.abs() < h {
        cusp = cusp.max(off(nearest));
    }
    (inplane(h), inplane(-h), cusp)
}

/// Square-edged layer cusp (Dolenc & Makela): `t |n_z|`.
#[inline]
pub fn square_edge_cusp(t: f64, n_z: f64) -> f64 {
    t * n_z.abs()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The finiteness test agrees with the in-plane differences themselves
    /// over slopes from -90 to 90 degrees, convex and concave curvatures
    /// whose circles the planes meet or miss, and thicknesses up to past
    /// the circle's diameter (away from the tangent planes themselves,
    /// where either may round either way), and some of each kind occur.
    #[test]
    fn the_in_plane_finiteness_test_agrees_with_the_differences() {
        let (mut finite, mut infinite) = (0, 0);
        for i in 0..=180 {
            let alpha = (i as f64 - 90.0).to_radians();
            for kappa in [-2.0, -0.5, -0.01, 0.0, 0.01, 0.3, 1.0, 4.0] {
                for t in [0.05, 0.2, 0.5, 1.0, 2.0, 5.0] {
                    let (a, b) = in_plane_difference(t, alpha, kappa);
                    let expected = a.is_finite() && b.is_finite();
                    // (The margin from tangency, as the test computes it.)
                    let (s, c) = (alpha.sin(), alpha.cos().abs());
                    if kappa != 0.0 && c > HORIZONTAL_COS {
                        let (l, r) = (t / (2.0 * c), 1.0 / kappa.abs());
                        if ((r * c).abs() - l * s.abs() - l).abs() <= 1e-9 * (r + l) {
                            continue;
                        }
                    }
                    assert_eq!(
                        in_plane_difference_is_finite(t, alpha, kappa),
                        expected,
                        "t {t} alpha {alpha} kappa {kappa}: {a} {b}"
                    );
                    if expected {
                        finite += 1;
                    } else {
                        infinite += 1;
                    }
                }
            }
        }
        assert!(
            finite > 1000 && infinite > 100,
            "{finite} finite, {infinite} not"
        );
    }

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

    /// A ruling tilted as the surface slopes is eqs 1-3's tangent; one
    /// tilted less, against the local circle and line measured directly
    /// (points along the ruling, the circle's nearest point to each).
    #[test]
    fn a_ruling_tilted_less_than_the_surface_is_measured_against_its_circle() {
        let cases: [(f64, f64, f64); 6] = [
            (0.3, 0.02, 4.0),
            (-0.5, 0.05, 2.0),
            (1.1, 0.01, 3.0),
            (0.7, -0.03, 2.0),
            (1.45, 0.02, 0.2),
            (1.2, 0.0, 1.0),
        ];
        for &(alpha, kappa, t) in &cases {
            let (a, b, c) = tilted_ruling_errors(t, alpha, kappa, alpha);
            if kappa != 0.0 {
                let (ta, tb) = in_plane_difference(t, alpha, kappa);
                let tc = cusp_height(t, alpha, kappa);
                let near = |x: f64, y: f64| (x - y).abs() <= 1e-9 * (1.0 + y);
                assert!(near(a, ta) && near(b, tb) && near(c, tc), "{alpha} {kappa}");
            }
            for max in [0.2f64, 0.6] {
                let beta = limited_tilt(alpha, max);
                let (top, bottom, cusp) = tilted_ruling_errors(t, alpha, kappa, beta);
                // Brute force: the profile sampled densely, the ruling's
                // points at many heights.
                let (s, co) = alpha.sin_cos();
                let profile: Vec<(f64, f64)> = (-40000..=40000)
                    .map(|i| {
                        // Arc length along the profile from the point.
                        let u = i as f64 * 1e-4 * t;
                        if kappa == 0.0 {
                            (-s * u, co * u)
                        } else {
                            let th = u * kappa;
                            // The circle through the origin with tangent
                            // (-s, co), bending by kappa (convex: towards
                            // the inside, -normal).
                            let (st, ct) = th.sin_cos();
                            let (tx, tz) = (-s, co);
                            let (nx, nz) = (co, s);
                            let r = 1.0 / kappa;
                            (
                                r * st * tx - r * (1.0 - ct) * nx,
                                r * st * tz - r * (1.0 - ct) * nz,
                            )
                        }
                    })
                    .collect();
                let ruling = |z: f64| (-beta.tan() * z, z);
                let at_height = |z: f64| {
                    let x = ruling(z).0;
                    profile
                        .windows(2)
                        .filter(|w| (w[0].1 - z) * (w[1].1 - z) <= 0.0 && w[0].1 != w[1].1)
                        .map(|w| {
                            let f = (z - w[0].1) / (w[1].1 - w[0].1);
                            (w[0].0 + f * (w[1].0 - w[0].0) - x).abs()
                        })
                        .fold(f64::INFINITY, f64::min)
                };
                let cusp_seen = (-50..=50)
                    .map(|i| {
                        let p = ruling(i as f64 / 100.0 * t);
                        profile
                            .iter()
                            .map(|q| ((q.0 - p.0).powi(2) + (q.1 - p.1).powi(2)).sqrt())
                            .fold(f64::INFINITY, f64::min)
                    })
                    .fold(0.0, f64::max);
                let close = |x: f64, y: f64| (x - y).abs() <= 1e-5 * (1.0 + y) + 1e-6;
                assert!(
                    close(top, at_height(t / 2.0)) && close(bottom, at_height(-t / 2.0)),
                    "alpha {alpha} kappa {kappa} max {max}: {top} {bottom} vs {} {}",
                    at_height(t / 2.0),
                    at_height(-t / 2.0)
                );
                assert!(
                    close(cusp, cusp_seen),
                    "alpha {alpha} kappa {kappa} max {max}: cusp {cusp} vs {cusp_seen}"
                );
            }
        }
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
