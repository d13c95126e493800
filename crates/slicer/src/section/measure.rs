//! Refining a loop until every chord is within the chord tolerance, and
//! its length and area measured on the exact curve.

use glam::{DVec2, DVec3};
use trusurf_geometry::numeric::{DEGENERATE_NORMAL, SAME_POINT};
use trusurf_geometry::NurbsSurface;

use super::chain::dist_point_segment;
use super::*;

/// The face a segment between two section points runs on, when both ends
/// are known on one face.
pub(crate) fn segment_face(a: &SectionPoint, b: &SectionPoint) -> Option<usize> {
    let faces_a = [Some(a.face), a.alt.map(|x| x.0)];
    let faces_b = [Some(b.face), b.alt.map(|x| x.0)];
    // Prefer the face of the non-junction end.
    let order = if a.junction && !b.junction {
        [faces_b, faces_a]
    } else {
        [faces_a, faces_b]
    };
    for f in order[0].iter().flatten() {
        if order[1].iter().flatten().any(|g| g == f) {
            return Some(*f);
        }
    }
    None
}
/// Length and signed area (positive counter-clockwise) of a closed
/// polyline.
pub(super) fn polyline_measure(pts: &[SectionPoint]) -> (f64, f64) {
    let n = pts.len();
    (0..n).fold((0.0, 0.0), |(length, area), k| {
        let (a, b) = (pts[k].xyz.truncate(), pts[(k + 1) % n].xyz.truncate());
        (length + (b - a).length(), area + 0.5 * a.perp_dot(b))
    })
}

impl<'m> Sectioner<'m> {
    /// Refines a closed point list by chord tolerance and measures it (on
    /// the exact curve where `exact`, else as a polyline).
    pub(super) fn finish_loop(
        &self,
        pts: Vec<SectionPoint>,
        h: f64,
        refine: bool,
        exact: bool,
    ) -> Option<SectionLoop> {
        let merged = self.refined(pts, h, refine, true);
        if merged.len() < 3 {
            return None;
        }
        let (length, area) = if exact {
            self.measure(&merged, true)
        } else {
            polyline_measure(&merged)
        };
        if !(length > 0.0) {
            return None;
        }
        Some(SectionLoop {
            points: merged,
            outer: true,
            length,
            area,
        })
    }

    /// Merges coincident neighbours of a point list (closed: the last
    /// point joins the first) and, with `refine`, inserts points until
    /// every chord is within the chord tolerance of the curve.
    pub(super) fn refined(
        &self,
        pts: Vec<SectionPoint>,
        h: f64,
        refine: bool,
        closed: bool,
    ) -> Vec<SectionPoint> {
        // Merge coincident neighbours (junctions of two faces, seams),
        // keeping the other side's parameters.
        // Only the ends that chaining joined (flagged as junctions) are
        // merged across the join tolerance; other points only when they
        // coincide, so a loop smaller than the tolerance survives.
        let same = |a: &SectionPoint, b: &SectionPoint| {
            let d = (a.xyz - b.xyz).length();
            d <= SAME_POINT * (1.0 + a.xyz.length())
                || (a.junction && b.junction && d <= self.options.join_tolerance)
        };
        let mut merged: Vec<SectionPoint> = Vec::with_capacity(pts.len());
        for p in pts {
            if let Some(last) = merged.last_mut() {
                if same(last, &p) {
                    if last.face != p.face || (last.uv - p.uv).length() > 0.0 {
                        last.alt = Some((p.face, p.uv));
                    }
                    last.junction = last.face != p.face;
                    continue;
                }
            }
            merged.push(p);
        }
        if closed && merged.len() > 1 && same(&merged[0], &merged[merged.len() - 1]) {
            let last = merged.pop().unwrap_or(merged[0]);
            if last.face != merged[0].face || (last.uv - merged[0].uv).length() > 0.0 {
                merged[0].alt = Some((last.face, last.uv));
            }
            merged[0].junction = last.face != merged[0].face;
        }
        let n = merged.len();
        let segments = if closed { n } else { n.saturating_sub(1) };
        let mut refined = Vec::with_capacity(n * 2);
        for k in 0..n {
            let a = merged[k];
            refined.push(a);
            if k >= segments {
                continue;
            }
            let b = merged[(k + 1) % n];
            if let Some(f) = segment_face(&a, &b).filter(|_| refine) {
                let (ua, ub) = a.params_with(&b, f).unwrap_or((a.uv, b.uv));
                let a2 = SectionPoint {
                    face: f,
                    uv: ua,
                    ..a
                };
                let b2 = SectionPoint {
                    face: f,
                    uv: ub,
                    ..b
                };
                self.refine_chord(&a2, &b2, h, 0, &mut refined);
            }
        }
        refined
    }

    /// Newton's method from `(u, v)` onto `z = h` along the height gradient.
    pub(super) fn onto_plane(
        &self,
        s: &NurbsSurface,
        h: f64,
        u: f64,
        v: f64,
    ) -> Option<(f64, f64, DVec3)> {
        self.onto_plane_from(s, h, (u, v), None)
    }

    /// [`Self::onto_plane`]. Where Newton's method has stepped, the point
    /// is mostly on the plane already: its height alone is evaluated first
    /// (bit for bit the point of the derivatives, at half their work), and
    /// the derivatives only where it is not. With `starts`, the face's
    /// record of whether its last start lay on the plane (a parameter
    /// midpoint on a section along an isoparametric line, as on a surface
    /// of revolution), so is the start. (The results are the same either
    /// way; only the work differs.)
    pub(super) fn onto_plane_from(
        &self,
        s: &NurbsSurface,
        h: f64,
        (mut u, mut v): (f64, f64),
        starts: Option<&std::sync::atomic::AtomicBool>,
    ) -> Option<(f64, f64, DVec3)> {
        use std::sync::atomic::Ordering::Relaxed;
        let [(u0, u1), (v0, v1)] = s.domain();
        let on = |p: DVec3| (p.z - h).abs() <= self.z_eps * 1e-3;
        let record = |at_start: bool| {
            if let Some(r) = starts.filter(|r| r.load(Relaxed) != at_start) {
                r.store(at_start, Relaxed);
            }
        };
        for i in 0..NEWTON_ITERATIONS {
            if i > 0 || starts.is_some_and(|r| r.load(Relaxed)) {
                let p = s.point(u, v);
                if on(p) {
                    return Some((u, v, p));
                }
            }
            let d = s.derivs1(u, v);
            if i == 0 {
                record(on(d.point));
            }
            let f = d.point.z - h;
            if on(d.point) {
                return Some((u, v, d.point));
            }
            let (gu, gv) = (d.su.z, d.sv.z);
            let g2 = gu * gu + gv * gv;
            if g2 <= 0.0 {
                return None;
            }
            u = (u - f * gu / g2).clamp(u0, u1);
            v = (v - f * gv / g2).clamp(v0, v1);
        }
        let p = s.point(u, v);
        ((p.z - h).abs() <= self.z_eps).then_some((u, v, p))
    }

    /// Inserts points between `a` and `b` (same face) until every chord is
    /// within the chord tolerance of the curve.
    pub(super) fn refine_chord(
        &self,
        a: &SectionPoint,
        b: &SectionPoint,
        h: f64,
        depth: usize,
        out: &mut Vec<SectionPoint>,
    ) {
        if depth >= MAX_CHORD_DEPTH {
            return;
        }
        let s = &self.model.faces[a.face].surface;
        let starts = Some(&self.plane_starts[a.face].0);
        let m = 0.5 * (a.uv + b.uv);
        let Some((u, v, p)) = self.onto_plane_from(s, h, (m.x, m.y), starts) else {
            return;
        };
        let q = DVec3::new(p.x, p.y, a.xyz.z);
        let dev = dist_point_segment(q, a.xyz, b.xyz);
        // A midpoint that Newton's method carried away from the two ends in
        // parameter space (onto another branch) is not used. The test is in
        // parameter space: in model space the true midpoint of a hairpin
        // (a fin of the surface folding back) is far from its chord.
        // A chord across the seam of a closed surface has no meaningful
        // midpoint in parameter space: there the model-space test decides.
        let d = b.uv - a.uv;
        let half = self.grids[a.face].half_period;
        let across_seam = d.x.abs() > half[0] || d.y.abs() > half[1];
        let slid = if across_seam {
            (q - 0.5 * (a.xyz + b.xyz)).length() >= (b.xyz - a.xyz).length()
        } else {
            (DVec2::new(u, v) - m).length() > MIDPOINT_SLIDE * d.length()
        };
        let tol = self.options.chord_tolerance;
        if dev <= tol || slid {
            return;
        }
        let point = |(u, v, p): (f64, f64, DVec3)| SectionPoint {
            xyz: DVec3::new(p.x, p.y, a.xyz.z),
            face: a.face,
            uv: DVec2::new(u, v),
            junction: false,
            alt: None,
        };
        let mid = point((u, v, p));
        // A chord's deviation grows as its length squared: split into as
        // many equal parts (in parameter space) as bring each just under
        // the tolerance, rather than halving until a quarter of it is.
        let parts = ((dev / tol).sqrt().ceil() as usize).min(MAX_CHORD_SPLIT);
        if parts > 2 && !across_seam {
            // (On the stack: this runs for every chord refined.)
            let mut inner = [mid; MAX_CHORD_SPLIT];
            let all = (1..parts).all(|k| {
                let f = k as f64 / parts as f64;
                let at = a.uv.lerp(b.uv, f);
                let p = self
                    .onto_plane_from(s, h, (at.x, at.y), starts)
                    .filter(|&(u, v, _)| {
                        (DVec2::new(u, v) - at).length()
                            <= MIDPOINT_SLIDE * d.length() / parts as f64
                    })
                    .map(point);
                if let Some(p) = p {
                    inner[k - 1] = p;
                }
                p.is_some()
            });
            if all {
                let mut from = *a;
                for p in &inner[..parts - 1] {
                    self.refine_chord(&from, p, h, depth + 1, out);
                    out.push(*p);
                    from = *p;
                }
                self.refine_chord(&from, b, h, depth + 1, out);
                return;
            }
        }
        self.refine_chord(a, &mid, h, depth + 1, out);
        out.push(mid);
        self.refine_chord(&mid, b, h, depth + 1, out);
    }

    /// Horizontal unit tangent of the section at a point, along `dir`.
    pub(super) fn tangent(&self, p: &SectionPoint, dir: DVec2) -> Option<DVec2> {
        let d = self.model.faces[p.face].surface.derivs1(p.uv.x, p.uv.y);
        let n = d.su.cross(d.sv);
        // At a pole (a cone's apex) the section has no one tangent.
        let scale = d.su.length_squared() + d.sv.length_squared();
        if n.length() <= DEGENERATE_NORMAL * scale {
            return None;
        }
        let t = DVec2::new(-n.y, n.x).try_normalize()?;
        Some(if t.dot(dir) < 0.0 { -t } else { t })
    }

    /// Arc-corrected length and signed area (positive counter-clockwise) of
    /// a closed point list, or the length of an open one.
    pub(super) fn measure(&self, pts: &[SectionPoint], closed: bool) -> (f64, f64) {
        let n = pts.len();
        let segments = if closed { n } else { n.saturating_sub(1) };
        let (mut length, mut area) = (0.0, 0.0);
        // Each point's tangent on its own face, evaluated once (its sign is
        // fixed per segment below).
        let own: Vec<Option<DVec2>> = pts.iter().map(|p| self.tangent(p, DVec2::X)).collect();
        let along = |t: Option<DVec2>, dir: DVec2| t.map(|t| if t.dot(dir) < 0.0 { -t } else { t });
        for k in 0..segments {
            let (a, b) = (&pts[k], &pts[(k + 1) % n]);
            let (pa, pb) = (a.xyz.truncate(), b.xyz.truncate());
            let c = pb - pa;
            let chord = c.length();
            area += 0.5 * pa.perp_dot(pb);
            if chord == 0.0 {
                continue;
            }
            // The face the segment runs on, and both ends' tangents there.
            let on = |p: &SectionPoint, own: Option<DVec2>, f: usize, near: DVec2| {
                if p.face == f && p.alt.is_none_or(|x| x.0 != f) {
                    along(own, c)
                } else {
                    let uv = p.uv_on(f, near).unwrap_or(p.uv);
                    self.tangent(&SectionPoint { face: f, uv, ..*p }, c)
                }
            };
            let Some(f) = segment_face(a, b) else {
                length += chord;
                continue;
            };
            let (ua, ub) = a.params_with(b, f).unwrap_or((a.uv, b.uv));
            let end_a = (pa, ua, on(a, own[k], f, b.uv));
            let end_b = (pb, ub, on(b, own[(k + 1) % n], f, a.uv));
            let (l, extra) = self.curve_piece(f, a.xyz.z, end_a, end_b, 0);
            length += l;
            area += extra;
        }
        (length, area)
    }

    /// Length of the section curve between two of its points on face `f`
    /// (position, parameters, tangent), and the signed area between the
    /// curve and their chord: the arc through the end tangents where they
    /// turn gently, else the curve split at its exact midpoint (Newton onto
    /// the plane from the parameter midpoint) and measured piece by piece.
    #[allow(clippy::type_complexity)]
    pub(super) fn curve_piece(
        &self,
        f: usize,
        h: f64,
        a: (DVec2, DVec2, Option<DVec2>),
        b: (DVec2, DVec2, Option<DVec2>),
        depth: usize,
    ) -> (f64, f64) {
        let c = b.0 - a.0;
        let chord = c.length();
        if chord == 0.0 {
            return (0.0, 0.0);
        }
        let along = |t: Option<DVec2>| t.map(|t| if t.dot(c) < 0.0 { -t } else { t });
        let phi = match (along(a.2), along(b.2)) {
            (Some(ta), Some(tb)) => {
                let cu = c / chord;
                let th0 = cu.perp_dot(ta).atan2(cu.dot(ta));
                let th1 = cu.perp_dot(tb).atan2(cu.dot(tb));
                // Turning angle, left positive (a circular arc has
                // th0 = -th1).
                th1 - th0
            }
            _ => 0.0,
        };
        if phi.abs() < SAME_POINT {
            return (chord, 0.0);
        }
        if phi.abs() <= ARC_TRUST_ANGLE {
            let half = 0.5 * phi;
            let r = chord / (2.0 * half.sin());
            return (chord * half / half.sin(), 0.5 * r * r * (phi - phi.sin()));
        }
        // A sharp turn within one chord (a hairpin's tip, tighter than the
        // chord tolerance): split it on the exact curve.
        let s = &self.model.faces[f].surface;
        let m = 0.5 * (a.1 + b.1);
        let split = (depth < MAX_CHORD_DEPTH)
            .then(|| self.onto_plane(s, h, m.x, m.y))
            .flatten()
            .filter(|&(u, v, _)| {
                (DVec2::new(u, v) - m).length() <= MIDPOINT_SLIDE * (b.1 - a.1).length()
            });
        let Some((u, v, p)) = split else {
            return (chord, 0.0);
        };
        let q = p.truncate();
        let uv = DVec2::new(u, v);
        let mid = SectionPoint {
            xyz: p,
            face: f,
            uv,
            junction: false,
            alt: None,
        };
        let tm = self.tangent(&mid, c);
        let (l0, a0) = self.curve_piece(f, h, a, (q, uv, tm), depth + 1);
        let (l1, a1) = self.curve_piece(f, h, (q, uv, tm), b, depth + 1);
        // The two halves' areas against their own chords, plus the triangle
        // between the halves' chords and the whole chord.
        (
            l0 + l1,
            a0 + a1 + 0.5 * (a.0.perp_dot(q) + q.perp_dot(b.0) - a.0.perp_dot(b.0)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicBool;
    use trusurf_geometry::{Face, FaceOrigin, Model, NurbsCurve};

    /// Newton's method onto a plane ends where it ends whether the start's
    /// height is looked at first or not (the record only saves work): on a
    /// surface of revolution of a wavy profile, where parameter midpoints
    /// lie on the plane, and on the same surface tilted, where they do not.
    #[test]
    fn the_start_record_changes_no_result() {
        let profile = NurbsCurve::new(
            3,
            vec![0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.0],
            &[
                DVec3::new(20.0, 0.0, 0.0),
                DVec3::new(35.0, 0.0, 20.0),
                DVec3::new(10.0, 0.0, 40.0),
                DVec3::new(30.0, 0.0, 60.0),
                DVec3::new(15.0, 0.0, 80.0),
            ],
            &[1.0; 5],
            None,
        )
        .unwrap();
        let turned =
            NurbsSurface::revolve(&profile, DVec3::ZERO, DVec3::Z, 0.0, std::f64::consts::TAU)
                .unwrap();
        let tilt = glam::DAffine3::from_rotation_x(0.3);
        for s in [turned.clone(), turned.transformed(&tilt)] {
            let m = Model {
                faces: vec![Face::untrimmed(s.clone(), FaceOrigin::default())],
                info: Default::default(),
            };
            let sectioner = Sectioner::new(&m, SectionOptions::for_model(&m).0);
            let [(u0, u1), (v0, v1)] = s.domain();
            for i in 0..=12 {
                for j in 0..=12 {
                    let (u, v) = (
                        u0 + (u1 - u0) * i as f64 / 12.0,
                        v0 + (v1 - v0) * j as f64 / 12.0,
                    );
                    let h = s.point(u, v).z + 0.3;
                    let plain = sectioner.onto_plane(&s, h, u, v);
                    for on in [false, true] {
                        let record = AtomicBool::new(on);
                        let got = sectioner.onto_plane_from(&s, h, (u, v), Some(&record));
                        assert_eq!(got, plain, "({u}, {v}) at {h}, record {on}");
                        // (A start on the plane, and the record of it.)
                        let at = sectioner.onto_plane_from(&s, h - 0.3, (u, v), Some(&record));
                        assert_eq!(at.map(|x| x.2), Some(s.point(u, v)));
                    }
                }
            }
        }
    }
}
