//! Points spaced along a loop, each on the exact section curve.

use glam::{DVec2, DVec3};
use trusurf_geometry::numeric::SAME_POINT;

use super::*;

impl<'m> Sectioner<'m> {
    /// The point of the exact section curve through `from` (on its face,
    /// from its parameters) nearest to the horizontal position `q`.
    pub fn nearest_on_section(&self, from: &SectionPoint, q: DVec2) -> SectionPoint {
        let h = from.xyz.z;
        let (uv, p) = self
            .foot_on_section(from.face, h, from.uv, q)
            .unwrap_or((from.uv, from.xyz));
        SectionPoint {
            xyz: DVec3::new(p.x, p.y, h),
            face: from.face,
            uv,
            junction: false,
            alt: None,
        }
    }

    /// The foot of `q` on the section curve of face `face` at height `h`,
    /// by Newton's method from the parameters `uv`, one surface evaluation
    /// a step: each step solves the plane's equation to first order and,
    /// along the curve's tangent that leaves it unchanged, moves to the
    /// foot of `q` on that tangent. `None` where the surface is horizontal
    /// (the plane cuts it nowhere near).
    fn foot_on_section(&self, face: usize, h: f64, uv: DVec2, q: DVec2) -> Option<(DVec2, DVec3)> {
        let s = &self.model.faces[face].surface;
        let [(u0, u1), (v0, v1)] = s.domain();
        let tolerance = FOOT_STEP * self.options.chord_tolerance;
        let (mut u, mut v) = (uv.x, uv.y);
        for _ in 0..NEWTON_ITERATIONS {
            let d = s.derivs1(u, v);
            let (gu, gv) = (d.su.z, d.sv.z);
            let g2 = gu * gu + gv * gv;
            if !(g2 > 0.0) {
                return None;
            }
            // Onto the plane, square to the level lines of the height.
            let off = (d.point.z - h) / g2;
            let on_plane = d.point - off * (gu * d.su + gv * d.sv);
            // The curve's tangent: the parameter direction (-gv, gu),
            // horizontal to first order.
            let tangent = (gu * d.sv - gv * d.su).truncate();
            let t2 = tangent.length_squared();
            let along = if t2 > 0.0 {
                (q - on_plane.truncate()).dot(tangent) / t2
            } else {
                0.0
            };
            let nu = (u - off * gu - along * gv).clamp(u0, u1);
            let nv = (v - off * gv + along * gu).clamp(v0, v1);
            let step = d.su * (nu - u) + d.sv * (nv - v);
            (u, v) = (nu, nv);
            if step.length() <= tolerance {
                let p = d.point + step;
                if (p.z - h).abs() <= self.z_eps {
                    return Some((DVec2::new(u, v), DVec3::new(p.x, p.y, h)));
                }
                // Held at the domain's edge off the plane.
                break;
            }
        }
        self.onto_plane(s, h, u, v)
            .map(|(u, v, p)| (DVec2::new(u, v), DVec3::new(p.x, p.y, h)))
    }

    /// The point of the exact section curve between two of its points
    /// `a` and `b` on the face the segment between them runs on (a
    /// junction's other face included), at the fraction `t` of the way in
    /// parameter space (Newton's method onto the plane from the parameters
    /// interpolated): the exact curve as a function of `t`. `None` across
    /// faces, or where Newton's method fails.
    pub fn point_between(
        &self,
        a: &SectionPoint,
        b: &SectionPoint,
        t: f64,
    ) -> Option<SectionPoint> {
        let f = segment_face(a, b)?;
        let (ua, ub) = a.params_with(b, f)?;
        let m = ua.lerp(ub, t);
        let s = &self.model.faces[f].surface;
        let starts = Some(&self.plane_starts[f].0);
        let (u, v, p) = self.onto_plane_from(s, a.xyz.z, (m.x, m.y), starts)?;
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
