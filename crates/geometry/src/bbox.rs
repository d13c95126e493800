//! Tight axis-aligned bounding boxes of faces: the extremes of x, y and z
//! found on the surface itself (interior critical points by Newton's
//! method, boundary extremes by golden-section search), not on the control
//! hull.

use glam::{DVec2, DVec3};

use crate::face::{BoundaryCurve, Face};
use crate::numeric::{golden_section_max, SAME_POINT};
use crate::NurbsSurface;

/// Relative size of the coordinate's Hessian determinant (or diagonal)
/// below which the critical set is a ridge and Newton steps only across it.
const RIDGE_RATIO: f64 = 1e-12;
/// Samples per edge of a projected loop's polygon (its vertices and
/// midpoints; the polygon is already as fine as the loop's curvature needs).
const POLYGON_SAMPLES_PER_EDGE: usize = 2;
/// Relative gradient of a coordinate at which a point is critical.
const CRITICAL_GRADIENT: f64 = 1e-9;

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: DVec3,
    /// Largest corner.
    pub max: DVec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Aabb {
    /// The empty box (includes nothing).
    pub const EMPTY: Self = Self {
        min: DVec3::splat(f64::INFINITY),
        max: DVec3::splat(f64::NEG_INFINITY),
    };

    /// Grows the box to include `p`.
    #[inline]
    pub fn include(&mut self, p: DVec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// The union of two boxes.
    pub fn union(self, o: Self) -> Self {
        Self {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// True when nothing was included.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }

    /// Size along each axis.
    pub fn size(&self) -> DVec3 {
        self.max - self.min
    }
}

/// Settings of [`face_bbox`].
#[derive(Clone, Copy, Debug)]
pub struct BboxOptions {
    /// Surface samples per polynomial piece in each direction.
    pub samples_per_span: usize,
    /// Cap on surface samples per direction.
    pub max_samples: usize,
    /// Boundary-curve samples per polynomial piece.
    pub curve_samples_per_span: usize,
    /// Golden-section iterations on a bracketed boundary extreme (the
    /// default, 36, leaves 3e-8 of the bracket: at an extreme the value is
    /// off by the square of that, times the curvature).
    pub golden_iterations: usize,
    /// Newton iterations on an interior critical point.
    pub newton_iterations: usize,
}

impl Default for BboxOptions {
    fn default() -> Self {
        Self {
            samples_per_span: 8,
            max_samples: 160,
            curve_samples_per_span: 16,
            golden_iterations: 36,
            newton_iterations: 40,
        }
    }
}

/// Extremes of each coordinate along a boundary curve.
fn curve_extremes(c: &BoundaryCurve<'_>, opts: &BboxOptions, bb: &mut Aabb) {
    extremes_along(
        &c.breakpoints(),
        opts.curve_samples_per_span,
        |t| c.point(t),
        opts,
        bb,
    );
}

/// Extremes of each coordinate along the surface over a projected loop's
/// parameter-space polygon (its edges straight in `(u, v)`), where the
/// face's region ends.
fn polygon_extremes(s: &NurbsSurface, polygon: &[DVec2], opts: &BboxOptions, bb: &mut Aabb) {
    let n = polygon.len();
    if n < 2 {
        return;
    }
    let breaks: Vec<f64> = (0..=n).map(|i| i as f64).collect();
    let at = |t: f64| {
        let i = (t.floor() as usize).min(n - 1);
        let q = polygon[i].lerp(polygon[(i + 1) % n], t - i as f64);
        let (u, v) = s.wrap_uv(q.x, q.y);
        s.point(u, v)
    };
    extremes_along(&breaks, POLYGON_SAMPLES_PER_EDGE, at, opts, bb);
}

/// Extremes of each coordinate of `point` over the pieces between
/// `breaks`: `per_span` samples a piece, golden-section search where a
/// sample is a local extreme.
fn extremes_along(
    breaks: &[f64],
    per_span: usize,
    point: impl Fn(f64) -> DVec3,
    opts: &BboxOptions,
    bb: &mut Aabb,
) {
    let per = per_span.max(2);
    let mut ts = Vec::with_capacity(breaks.len().saturating_sub(1) * per + 1);
    for w in breaks.windows(2) {
        for k in 0..per {
            ts.push(w[0] + (w[1] - w[0]) * k as f64 / per as f64);
        }
    }
    ts.extend(breaks.last());
    let pts: Vec<DVec3> = ts.iter().map(|&t| point(t)).collect();
    for p in &pts {
        bb.include(*p);
    }
    for axis in 0..3 {
        for sign in [1.0, -1.0] {
            let val = |p: &DVec3| sign * p[axis];
            for i in 0..pts.len() {
                let here = val(&pts[i]);
                let left = if i > 0 {
                    val(&pts[i - 1])
                } else {
                    f64::NEG_INFINITY
                };
                let right = if i + 1 < pts.len() {
                    val(&pts[i + 1])
                } else {
                    f64::NEG_INFINITY
                };
                // Three equal samples: the coordinate is constant there
                // (an edge along an axis), no extreme to refine.
                let plateau = here == left && here == right;
                if here >= left && here >= right && !plateau {
                    let a = ts[i.saturating_sub(1)];
                    let b = ts[(i + 1).min(ts.len() - 1)];
                    if b > a {
                        let (t, _) = golden_section_max(
                            |t| sign * point(t)[axis],
                            a,
                            b,
                            opts.golden_iterations,
                        );
                        bb.include(point(t));
                    }
                }
            }
        }
    }
}

/// Tight bounding box of the real part of a face.
pub fn face_bbox(face: &Face, opts: &BboxOptions) -> Aabb {
    let mut bb = Aabb::EMPTY;
    let s = &face.surface;
    for c in face.region_boundary() {
        curve_extremes(&c, opts, &mut bb);
    }
    for l in face.outer.iter().chain(&face.holes) {
        if l.uv.is_empty() {
            polygon_extremes(s, l.polygon(), opts, &mut bb);
        }
    }
    let us = s.sample_params(0, opts.samples_per_span, opts.max_samples);
    let vs = s.sample_params(1, opts.samples_per_span, opts.max_samples);
    let (nu, nv) = (us.len(), vs.len());
    let mut pts = Vec::with_capacity(nu * nv);
    let mut inside = Vec::with_capacity(nu * nv);
    for &v in &vs {
        for &u in &us {
            let p = s.point(u, v);
            let ins = face.contains_uv(u, v);
            if ins {
                bb.include(p);
            }
            pts.push(p);
            inside.push(ins);
        }
    }
    // Interior critical points of each coordinate.
    for axis in 0..3 {
        for sign in [1.0, -1.0] {
            for j in 1..nv.saturating_sub(1) {
                for i in 1..nu.saturating_sub(1) {
                    let idx = j * nu + i;
                    if !inside[idx] {
                        continue;
                    }
                    let here = sign * pts[idx][axis];
                    let mut is_max = true;
                    'nb: for dj in [-1i64, 0, 1] {
                        for di in [-1i64, 0, 1] {
                            let k = ((j as i64 + dj) as usize) * nu + (i as i64 + di) as usize;
                            if k != idx && sign * pts[k][axis] > here {
                                is_max = false;
                                break 'nb;
                            }
                        }
                    }
                    if is_max {
                        if let Some(p) = newton_extreme(face, us[i], vs[j], axis, opts) {
                            bb.include(p);
                        }
                    }
                }
            }
        }
    }
    bb
}

/// Newton's method on the gradient of one coordinate, from `(u, v)`;
/// returns the critical point when it converges inside the face.
fn newton_extreme(
    face: &Face,
    mut u: f64,
    mut v: f64,
    axis: usize,
    opts: &BboxOptions,
) -> Option<DVec3> {
    let s = &face.surface;
    let [(u0, u1), (v0, v1)] = s.domain();
    for _ in 0..opts.newton_iterations {
        let d = s.derivs(u, v);
        let (gu, gv) = (d.su[axis], d.sv[axis]);
        let (huu, huv, hvv) = (d.suu[axis], d.suv[axis], d.svv[axis]);
        let det = huu * hvv - huv * huv;
        let scale = (huu.abs() + hvv.abs() + huv.abs()).max(1e-300);
        let (du, dv) = if det.abs() > RIDGE_RATIO * scale * scale {
            ((-gu * hvv + gv * huv) / det, (-gv * huu + gu * huv) / det)
        } else {
            // A ridge: move along the directions where the coordinate bends.
            (
                if huu.abs() > RIDGE_RATIO * scale {
                    -gu / huu
                } else {
                    0.0
                },
                if hvv.abs() > RIDGE_RATIO * scale {
                    -gv / hvv
                } else {
                    0.0
                },
            )
        };
        u += du;
        v += dv;
        if u < u0 || u > u1 || v < v0 || v > v1 {
            return None;
        }
        if (d.su * du + d.sv * dv).length() < SAME_POINT * (1.0 + d.point.length()) {
            break;
        }
    }
    let d = s.derivs(u, v);
    let g = (d.su[axis].powi(2) + d.sv[axis].powi(2)).sqrt();
    let scale = d.su.length() + d.sv.length();
    if g <= CRITICAL_GRADIENT * scale.max(f64::MIN_POSITIVE) && face.contains_uv(u, v) {
        Some(d.point)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{NurbsCurve, TrimLoop, TrimPreference};

    /// A closed polyline through `corners` (model or parameter space).
    fn polyline(corners: &[DVec3]) -> Vec<NurbsCurve> {
        (0..corners.len())
            .map(|i| NurbsCurve::line(corners[i], corners[(i + 1) % corners.len()]))
            .collect()
    }

    fn face(surface: NurbsSurface, uv: Vec<NurbsCurve>, model: Vec<NurbsCurve>) -> Face {
        let outer = TrimLoop::checked(&surface, uv, model, TrimPreference::Unspecified, 1e-3);
        Face {
            surface,
            outer: Some(outer),
            holes: Vec::new(),
            reversed: false,
            origin: Default::default(),
        }
    }

    /// A model-space loop 0.01 mm off a 45-degree plane: the face is the
    /// region on the plane its projection bounds, which reaches d / 2
    /// further in x than the loop itself.
    #[test]
    fn a_projected_loop_bounds_the_face_on_its_surface() {
        let plane = NurbsSurface::planar_patch(
            DVec3::ZERO,
            DVec3::new(100.0, 0.0, 100.0),
            DVec3::new(0.0, 100.0, 0.0),
        );
        let d = 0.01;
        let corners = [(20.0, 20.0), (80.0, 20.0), (80.0, 80.0), (20.0, 80.0)]
            .map(|(x, y)| DVec3::new(x, y, x + d));
        let b = face_bbox(
            &face(plane, Vec::new(), polyline(&corners)),
            &Default::default(),
        );
        assert!((b.max.x - (80.0 + 0.5 * d)).abs() < 1e-9, "{b:?}");
        // (The file's own edge still counts where it reaches further.)
        assert!((b.min.x - 20.0).abs() < 1e-9, "{b:?}");
        assert!((b.max.z - (80.0 + d)).abs() < 1e-9, "{b:?}");
    }

    /// Two forms of a loop that agree within the check's tolerance: the
    /// face is the parameter-space region; the model-space copy, 0.5 um
    /// wider, does not widen the box.
    #[test]
    fn agreeing_forms_bound_the_face_by_its_parameter_curves() {
        let plane = NurbsSurface::planar_patch(
            DVec3::new(0.0, 0.0, 5.0),
            DVec3::X * 100.0,
            DVec3::Y * 100.0,
        );
        let square = [(0.2, 0.2), (0.8, 0.2), (0.8, 0.8), (0.2, 0.8)];
        let uv = polyline(&square.map(|(u, v)| DVec3::new(u, v, 0.0)));
        let grow = 1.0 + 1e-8;
        let model =
            polyline(&square.map(|(u, v)| DVec3::new(u * 100.0 * grow, v * 100.0 * grow, 5.0)));
        let f = face(plane, uv, model);
        assert!(f.outer.as_ref().unwrap().check.unwrap().forms_agree());
        let b = face_bbox(&f, &Default::default());
        assert!(
            (b.max.x - 80.0).abs() < 1e-12 && (b.min.y - 20.0).abs() < 1e-12,
            "{b:?}"
        );
    }
}
