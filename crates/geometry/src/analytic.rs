//! Unbounded analytic surfaces (planes, cylinders, cones, spheres, tori:
//! IGES 108 and 190-198) and their exact NURBS patches covering a given
//! boundary. The patch's natural normal `s_u x s_v` is the surface's own
//! (away from the axis or centre, along the plane normal), `u` runs around
//! the axis and `v` along the profile.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use glam::DVec3;

use crate::{GeometryError, NurbsCurve, NurbsSurface};

/// An analytic surface with no parameter bounds of its own.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnalyticSurface {
    /// Plane through `origin` with unit `normal`.
    Plane {
        /// A point on the plane.
        origin: DVec3,
        /// Unit normal.
        normal: DVec3,
    },
    /// Right circular cylinder.
    Cylinder {
        /// Frame: a point on the axis, the unit axis and the unit reference
        /// direction (angle 0).
        frame: Frame,
        /// Radius.
        radius: f64,
    },
    /// Right circular cone: radius `radius + h tan(half_angle)` at height
    /// `h` along the axis.
    Cone {
        /// Frame at the reference circle.
        frame: Frame,
        /// Radius at the frame's origin.
        radius: f64,
        /// Half angle (radians).
        half_angle: f64,
    },
    /// Sphere.
    Sphere {
        /// Frame at the centre.
        frame: Frame,
        /// Radius.
        radius: f64,
    },
    /// Torus.
    Torus {
        /// Frame at the centre.
        frame: Frame,
        /// Distance from the axis to the centre of the tube.
        major: f64,
        /// Radius of the tube.
        minor: f64,
    },
}

/// A local frame: origin, unit axis `z`, unit reference direction `x`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Origin.
    pub origin: DVec3,
    /// Unit axis.
    pub axis: DVec3,
    /// Unit reference direction, perpendicular to the axis.
    pub xref: DVec3,
}

impl Frame {
    /// A frame from an axis and an optional reference direction (any
    /// perpendicular one when absent or parallel to the axis).
    pub fn new(origin: DVec3, axis: DVec3, xref: Option<DVec3>) -> Result<Self, GeometryError> {
        let axis = axis.try_normalize().ok_or(GeometryError::BadArc)?;
        let x = xref
            .and_then(|x| (x - x.dot(axis) * axis).try_normalize())
            .unwrap_or_else(|| axis.any_orthonormal_vector());
        Ok(Self {
            origin,
            axis,
            xref: x,
        })
    }

    /// Height along the axis, distance from it and angle about it.
    fn cylindrical(&self, p: DVec3) -> (f64, f64, f64) {
        let r = p - self.origin;
        let h = r.dot(self.axis);
        let radial = r - h * self.axis;
        let y = self.axis.cross(self.xref);
        (
            h,
            radial.length(),
            radial.dot(y).atan2(radial.dot(self.xref)),
        )
    }

    /// A point given in local `(x, y, z)` coordinates.
    fn local(&self, x: f64, y: f64, z: f64) -> DVec3 {
        self.origin + x * self.xref + y * self.axis.cross(self.xref) + z * self.axis
    }
}

/// Smallest angular interval `[a0, a1]` (a1 - a0 <= 2 pi) containing all
/// the angles: the complement of the largest gap between them, or the full
/// turn when no gap is wider than `full_turn_gap`.
pub fn angular_cover(angles: &[f64], full_turn_gap: f64) -> (f64, f64) {
    let mut a: Vec<f64> = angles.iter().map(|x| x.rem_euclid(TAU)).collect();
    a.sort_by(f64::total_cmp);
    if a.len() < 2 {
        return (0.0, TAU);
    }
    let mut best = (a[0] + TAU - a[a.len() - 1], a[0]); // wrap-around gap, starting the cover at a[0]
    for w in a.windows(2) {
        let gap = w[1] - w[0];
        if gap > best.0 {
            best = (gap, w[1]);
        }
    }
    if best.0 <= full_turn_gap {
        return (0.0, TAU);
    }
    let start = best.1;
    (start, start + TAU - best.0)
}

/// Angular gap below which a boundary is taken to go all the way round.
pub const FULL_TURN_GAP: f64 = PI / 8.0;

/// Relative margin added to the axial extent of a patch sized from a
/// boundary, so the boundary lies strictly inside it.
pub const PATCH_MARGIN: f64 = 1e-3;

impl Frame {
    /// The frame under a rigid motion.
    pub fn transformed(&self, m: &glam::DAffine3) -> Self {
        Self {
            origin: m.transform_point3(self.origin),
            axis: m.transform_vector3(self.axis).normalize_or_zero(),
            xref: m.transform_vector3(self.xref).normalize_or_zero(),
        }
    }
}

impl AnalyticSurface {
    /// The surface under a rigid motion (radii are kept).
    pub fn transformed(&self, m: &glam::DAffine3) -> Self {
        match *self {
            Self::Plane { origin, normal } => Self::Plane {
                origin: m.transform_point3(origin),
                normal: m.transform_vector3(normal).normalize_or_zero(),
            },
            Self::Cylinder { frame, radius } => Self::Cylinder {
                frame: frame.transformed(m),
                radius,
            },
            Self::Cone {
                frame,
                radius,
                half_angle,
            } => Self::Cone {
                frame: frame.transformed(m),
                radius,
                half_angle,
            },
            Self::Sphere { frame, radius } => Self::Sphere {
                frame: frame.transformed(m),
                radius,
            },
            Self::Torus {
                frame,
                major,
                minor,
            } => Self::Torus {
                frame: frame.transformed(m),
                major,
                minor,
            },
        }
    }

    /// An exact NURBS patch of this surface covering the points of
    /// `boundary` (sampled curves of the face's trimming loops).
    pub fn patch_covering(&self, boundary: &[DVec3]) -> Result<NurbsSurface, GeometryError> {
        if boundary.is_empty() {
            return Err(GeometryError::EmptyDomain);
        }
        let pad = |lo: f64, hi: f64| {
            let m = PATCH_MARGIN * (hi - lo).abs().max(1e-9);
            (lo - m, hi + m)
        };
        match *self {
            Self::Plane { origin, normal } => {
                let e1 = normal.any_orthonormal_vector();
                let e2 = normal.cross(e1);
                let (mut lo, mut hi) =
                    (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
                for q in boundary {
                    let r = *q - origin;
                    let l = DVec3::new(r.dot(e1), r.dot(e2), 0.0);
                    lo = lo.min(l);
                    hi = hi.max(l);
                }
                let (x0, x1) = pad(lo.x, hi.x);
                let (y0, y1) = pad(lo.y, hi.y);
                Ok(NurbsSurface::planar_patch(
                    origin + x0 * e1 + y0 * e2,
                    (x1 - x0) * e1,
                    (y1 - y0) * e2,
                ))
            }
            Self::Cylinder { frame, radius } | Self::Cone { frame, radius, .. } => {
                let tan = match *self {
                    Self::Cone { half_angle, .. } => half_angle.tan(),
                    _ => 0.0,
                };
                let cyl: Vec<_> = boundary.iter().map(|p| frame.cylindrical(*p)).collect();
                let (h0, h1) = cyl
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| {
                        (a.min(c.0), b.max(c.0))
                    });
                let (h0, h1) = pad(h0, h1);
                let angles: Vec<f64> = cyl.iter().map(|c| c.2).collect();
                let (a0, a1) = angular_cover(&angles, FULL_TURN_GAP);
                let profile = NurbsCurve::line(
                    frame.local(radius + h0 * tan, 0.0, h0),
                    frame.local(radius + h1 * tan, 0.0, h1),
                );
                NurbsSurface::revolve(&profile, frame.origin, frame.axis, a0, a1)
            }
            Self::Sphere { frame, radius } => {
                let angles: Vec<f64> = boundary.iter().map(|p| frame.cylindrical(*p).2).collect();
                let (a0, a1) = angular_cover(&angles, FULL_TURN_GAP);
                let profile = NurbsCurve::arc(
                    frame.origin,
                    frame.xref,
                    frame.axis,
                    radius,
                    -FRAC_PI_2,
                    FRAC_PI_2,
                )?;
                NurbsSurface::revolve(&profile, frame.origin, frame.axis, a0, a1)
            }
            Self::Torus {
                frame,
                major,
                minor,
            } => {
                let angles: Vec<f64> = boundary.iter().map(|p| frame.cylindrical(*p).2).collect();
                let (a0, a1) = angular_cover(&angles, FULL_TURN_GAP);
                let tube: Vec<f64> = boundary
                    .iter()
                    .map(|p| {
                        let (h, r, _) = frame.cylindrical(*p);
                        h.atan2(r - major)
                    })
                    .collect();
                let (b0, b1) = angular_cover(&tube, FULL_TURN_GAP);
                let profile = NurbsCurve::arc(
                    frame.local(major, 0.0, 0.0),
                    frame.xref,
                    frame.axis,
                    minor,
                    b0,
                    b1,
                )?;
                NurbsSurface::revolve(&profile, frame.origin, frame.axis, a0, a1)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angular_cover_finds_the_gap() {
        let (a, b) = angular_cover(&[0.1, 0.5, 1.0], FULL_TURN_GAP);
        assert!((a - 0.1).abs() < 1e-12 && (b - 1.0).abs() < 1e-12);
        let (a, b) = angular_cover(&[-0.3, 0.3], FULL_TURN_GAP);
        assert!(
            (a - (TAU - 0.3)).abs() < 1e-12 && (b - (TAU + 0.3)).abs() < 1e-12,
            "{a} {b}"
        );
        let all: Vec<f64> = (0..32).map(|k| k as f64 * TAU / 32.0).collect();
        assert_eq!(angular_cover(&all, FULL_TURN_GAP), (0.0, TAU));
    }

    #[test]
    fn quarter_cylinder_patch_covers_its_boundary() {
        let frame = Frame::new(DVec3::new(1.0, 2.0, 3.0), DVec3::Z, Some(DVec3::X)).unwrap();
        let cyl = AnalyticSurface::Cylinder {
            frame,
            radius: 10.0,
        };
        let pts: Vec<DVec3> = (0..=8)
            .flat_map(|k| {
                let a = FRAC_PI_2 * k as f64 / 8.0;
                let p = DVec3::new(1.0 + 10.0 * a.cos(), 2.0 + 10.0 * a.sin(), 3.0);
                [p, p + DVec3::Z * 5.0]
            })
            .collect();
        let s = cyl.patch_covering(&pts).unwrap();
        let [(u0, u1), (v0, v1)] = s.domain();
        assert!((u1 - u0 - FRAC_PI_2).abs() < 1e-12, "{u0} {u1}");
        for (u, v) in [(u0, v0), (u1, v1), (0.5 * (u0 + u1), 0.5 * (v0 + v1))] {
            let d = s.derivs(u, v);
            let radial = d.point - DVec3::new(1.0, 2.0, d.point.z);
            assert!((radial.length() - 10.0).abs() < 1e-12);
            assert!(
                (d.natural_normal().unwrap() - radial / 10.0).length() < 1e-12,
                "outward"
            );
        }
    }
}
