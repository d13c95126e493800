//! Points spaced along a loop, each on the exact section curve.

use glam::{DVec2, DVec3};
use trusurf_geometry::numeric::{CONVERGED_STEP, SAME_POINT};

use super::*;

impl<'m> Sectioner<'m> {
    /// The point of the exact section curve through `from` (on its face)
    /// nearest to the horizontal position `q`: steps along the contour
    /// tangent, each followed by Newton's method back onto the plane.
    pub fn nearest_on_section(&self, from: &SectionPoint, q: DVec2) -> SectionPoint {
        let s = &self.model.faces[from.face].surface;
        let h = from.xyz.z;
        let (mut u, mut v) = (from.uv.x, from.uv.y);
        let mut p = from.xyz;
        for _ in 0..NEWTON_ITERATIONS {
            let d = s.derivs1(u, v);
            let n = d.su.cross(d.sv);
            let Some(t) = DVec2::new(-n.y, n.x).try_normalize() else {
                break;
            };
            let step = (q - p.truncate()).dot(t);
            let (du, dv) = d.tangent_to_param(t.extend(0.0));
            let Some((nu, nv, np)) = self.onto_plane(s, h, u + step * du, v + step * dv) else {
                break;
            };
            let moved = (np - p).length();
            (u, v, p) = (nu, nv, np);
            if moved <= CONVERGED_STEP * (1.0 + p.length()) {
                break;
            }
        }
        SectionPoint {
            xyz: DVec3::new(p.x, p.y, h),
            face: from.face,
            uv: DVec2::new(u, v),
            junction: false,
            alt: None,
        }
    }

    /// The point of the exact section curve between two of its points
    /// `a` and `b` on one face, at the fraction `t` of the way in
    /// parameter space (Newton's method onto the plane from the parameters
    /// interpolated): the exact curve as a function of `t`. `None` across
    /// faces, or where Newton's method fails.
    pub fn point_between(
        &self,
        a: &SectionPoint,
        b: &SectionPoint,
        t: f64,
    ) -> Option<SectionPoint> {
        let f = a.face;
        let ub = b.uv_on(f, a.uv)?;
        let m = a.uv.lerp(ub, t);
        let s = &self.model.faces[f].surface;
        let (u, v, p) = self.onto_plane(s, a.xyz.z, m.x, m.y)?;
        Some(SectionPoint {
            xyz: DVec3::new(p.x, p.y, a.xyz.z),
            face: f,
            uv: DVec2::new(u, v),
            junction: false,
            alt: None,
        })
    }

    /// The loop with points spaced along it: `count` per loop evenly by
    /// length, or one every `spacing` mm, each moved onto the exact section
    /// curve; junctions (where faces meet, so every crease) are kept.
    pub fn resample_loop(
        &self,
        l: &SectionLoop,
        count: Option<usize>,
        spacing: Option<f64>,
    ) -> SectionLoop {
        let n = l.points.len();
        let mut cum = Vec::with_capacity(n + 1);
        cum.push(0.0);
        for k in 0..n {
            cum.push(cum[k] + (l.points[(k + 1) % n].xyz - l.points[k].xyz).length());
        }
        let total = cum[n];
        let step = match (count, spacing) {
            (Some(c), _) if c > 0 => total / c as f64,
            (_, Some(s)) if s > 0.0 && s.is_finite() => s,
            _ => return l.clone(),
        };
        let mut points = Vec::new();
        let mut k = 0;
        let mut target = 0.0;
        while target < total - SAME_POINT * (1.0 + total) {
            // Keep the junctions passed on the way.
            while cum[k + 1] <= target {
                k += 1;
                if l.points[k % n].junction {
                    points.push(l.points[k % n]);
                }
            }
            let (a, b) = (l.points[k], l.points[(k + 1) % n]);
            let f = (target - cum[k]) / (cum[k + 1] - cum[k]).max(f64::MIN_POSITIVE);
            let q = a.xyz.truncate().lerp(b.xyz.truncate(), f);
            let p = if f <= SAME_POINT {
                a
            } else {
                let from = if a.junction {
                    SectionPoint {
                        face: b.face,
                        uv: b.uv,
                        ..a
                    }
                } else {
                    a
                };
                self.nearest_on_section(&from, q)
            };
            if points.last().is_none_or(|x: &SectionPoint| {
                (x.xyz - p.xyz).length() > SAME_POINT * (1.0 + total)
            }) {
                points.push(p);
            }
            target += step;
        }
        for j in (k + 1)..n {
            if l.points[j].junction {
                points.push(l.points[j]);
            }
        }
        SectionLoop {
            points,
            outer: l.outer,
            length: l.length,
            area: l.area,
        }
    }
}
