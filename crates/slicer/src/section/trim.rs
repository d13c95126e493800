//! The real part of a trimmed face: clipping chains at the exact boundary
//! crossings, carrying chains over a sewing gap, and walking the exact
//! section curve between crossings no grid chain reached.

use glam::{DVec2, DVec3};
use trusurf_geometry::numeric::{extremes_between_samples, golden_section_min, golden_steps};
use trusurf_geometry::BoundaryCurve;

use super::chain::dist_point_segment;
use super::*;

/// Exact points where the face's boundary curves cross `z = h`.
pub(super) fn boundary_crossings(
    boundary: &[(BoundaryCurve<'_>, Vec<(f64, DVec3)>)],
    h: f64,
    z_eps: f64,
) -> Vec<DVec3> {
    let mut out = Vec::new();
    for (c, samples) in boundary {
        for w in samples.windows(2) {
            let ((ta, pa), (tb, pb)) = (w[0], w[1]);
            let (fa, fb) = (pa.z - h, pb.z - h);
            if (fa >= -z_eps) == (fb >= -z_eps) {
                continue;
            }
            // An end on the plane (within the height tolerance) is the
            // crossing; otherwise bisect with the same above/below rule.
            if fa.abs() <= z_eps {
                out.push(pa);
                continue;
            }
            if fb.abs() <= z_eps {
                out.push(pb);
                continue;
            }
            let (mut lo, mut hi, mut flo) = (ta, tb, fa);
            let mut p = pa;
            for _ in 0..100 {
                let t = 0.5 * (lo + hi);
                p = c.point(t);
                let f = p.z - h;
                if f.abs() <= z_eps * 1e-3 || (hi - lo).abs() < f64::EPSILON * (1.0 + ta.abs()) {
                    break;
                }
                if (f < 0.0) == (flo < 0.0) {
                    lo = t;
                    flo = f;
                } else {
                    hi = t;
                }
            }
            out.push(p);
        }
    }
    out
}

/// Golden-section steps putting a boundary curve's height extreme between
/// three samples on the curve ([`with_height_extremes`]).
pub(super) const HEIGHT_EXTREME_STEPS: usize = 24;

/// Samples `(t, xyz)` of a boundary curve with its local extremes of
/// height inserted, each found by golden-section search between the
/// samples either side of a sampled extreme: a plane just under a trimming
/// circle's top (the cap of a cylinder lying down) then meets a pair of
/// samples on either side of it, where between samples that all lie
/// below it the two crossings would hide.
pub(super) fn with_height_extremes(
    c: &BoundaryCurve<'_>,
    samples: Vec<(f64, DVec3)>,
) -> Vec<(f64, DVec3)> {
    let ts: Vec<f64> = samples.iter().map(|s| s.0).collect();
    let z: Vec<f64> = samples.iter().map(|s| s.1.z).collect();
    let mut out = samples;
    for t in extremes_between_samples(&ts, &z, |t| c.point(t).z, HEIGHT_EXTREME_STEPS) {
        out.push((t, c.point(t)));
    }
    // (In order along the curve.)
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out.dedup_by(|a, b| a.0 == b.0);
    out
}

/// Samples per polynomial piece of a boundary curve.
pub(super) const BOUNDARY_SAMPLES_PER_SPAN: usize = 16;
impl<'m> Sectioner<'m> {
    /// A chain that ends on the face's own edge short of the model-space
    /// edge it shares with its neighbour (a sewing gap, within the
    /// measured disagreement of the file's two trimming forms) is carried
    /// on to that edge's crossing, where the neighbour's chain ends too.
    pub(super) fn carry_over_sewing_gaps(
        &self,
        fi: usize,
        h: f64,
        ends: &[DVec3],
        used: &mut [bool],
        chains: &mut [Vec<SectionPoint>],
    ) {
        // A disagreement within the on-edge tolerance is no sewing gap (the
        // forms agree to rounding).
        let slack = TRIM_SNAP_FACTOR * self.grids[fi].trim_slack;
        if slack > self.on_boundary {
            for c in chains.iter_mut() {
                for at_end in [false, true] {
                    let p = if at_end { c[c.len() - 1] } else { c[0] };
                    if p.junction {
                        continue;
                    }
                    let nearest = ends
                        .iter()
                        .enumerate()
                        .filter(|&(k, _)| !used[k])
                        .map(|(k, e)| ((*e - p.xyz).length(), k))
                        .min_by(|a, b| a.0.total_cmp(&b.0));
                    // Where the shared edge meets the plane at a shallow
                    // angle, the in-plane distance to its crossing is the
                    // disagreement magnified (by 1 / the sine of that
                    // angle): an end is carried further only along the
                    // edge itself, within the slack of it all the way.
                    // (Halves first, then quarters, ...: a carry that
                    // leaves the edge is told at its first points.)
                    let along_edge = |d: f64, e: DVec3| {
                        let n = ((d / slack).ceil() as usize).clamp(1, TRIM_CARRY_CHECKS);
                        let levels = n.next_power_of_two();
                        let at = (1..levels.max(2)).map(|i| {
                            // i = 2^l + j: the j-th odd point of level l.
                            let l = usize::BITS - 1 - i.leading_zeros();
                            let j = i - (1 << l);
                            (2 * j + 1) as f64 / (2 << l) as f64
                        });
                        std::iter::once(0.0)
                            .chain(at)
                            .all(|t| self.near_boundary(fi, p.xyz.lerp(e, t), slack))
                    };
                    if let Some((_, k)) =
                        nearest.filter(|&(d, k)| d > 0.0 && (d <= slack || along_edge(d, ends[k])))
                    {
                        used[k] = true;
                        let q = SectionPoint {
                            xyz: DVec3::new(ends[k].x, ends[k].y, h),
                            junction: true,
                            ..p
                        };
                        if at_end {
                            c.push(q);
                        } else {
                            c.insert(0, q);
                        }
                    }
                }
            }
        }
    }
    /// Joins boundary crossings of face `fi` that no traced chain reached,
    /// two by two (nearest first), where the section between them runs on
    /// the real part of the face.
    pub(super) fn pair_loose_ends(
        &self,
        fi: usize,
        h: f64,
        ends: &[DVec3],
        used: &mut [bool],
        out: &mut Vec<Vec<SectionPoint>>,
        first: usize,
    ) {
        let face = &self.model.faces[fi];
        let s = &face.surface;
        let g = &self.grids[fi];
        let loose: Vec<usize> = (0..ends.len()).filter(|&k| !used[k]).collect();
        if loose.len() < 2 {
            return;
        }
        // Parameters of each loose end: Newton from the nearest grid vertex.
        let uv_of = |p: DVec3| {
            let (mut best, mut at) = (f64::INFINITY, (g.us[0], g.vs[0]));
            for (j, &v) in g.vs.iter().enumerate() {
                for (i, &u) in g.us.iter().enumerate() {
                    let d = (g.xyz[j * g.us.len() + i] - p).length_squared();
                    if d < best {
                        best = d;
                        at = (u, v);
                    }
                }
            }
            let pr = trusurf_geometry::project::refine(s, p, at.0, at.1, &Default::default());
            DVec2::new(pr.u, pr.v)
        };
        let uvs: Vec<DVec2> = loose.iter().map(|&k| uv_of(ends[k])).collect();
        let mut taken = vec![false; loose.len()];
        let point = |p: DVec3, uv: DVec2| SectionPoint {
            xyz: DVec3::new(p.x, p.y, h),
            face: fi,
            uv,
            junction: true,
            alt: None,
        };
        // First by walking: from each loose end along the exact section
        // curve into the face until it leaves the face again; the loose
        // end where it leaves is its partner (a hairpin or a piece far
        // smaller than a grid cell is followed, not guessed).
        for a in 0..loose.len() {
            if taken[a] {
                continue;
            }
            let others: Vec<usize> = (0..loose.len()).filter(|&b| b != a && !taken[b]).collect();
            let nearest = others
                .iter()
                .map(|&b| (ends[loose[b]] - ends[loose[a]]).length())
                .fold(f64::INFINITY, f64::min);
            if !nearest.is_finite() {
                break;
            }
            let Some((walked, exit)) = self.walk_on_face(fi, h, ends[loose[a]], uvs[a], nearest)
            else {
                continue;
            };
            let step = nearest / WALK_STEPS_PER_GAP;
            let partner = others
                .iter()
                .copied()
                .map(|b| ((ends[loose[b]] - exit).length(), b))
                .filter(|&(d, _)| d <= WALK_ARRIVAL_STEPS * step + self.options.join_tolerance)
                .min_by(|x, y| x.0.total_cmp(&y.0));
            // A walk along a piece the grid already traced repeats it.
            let traced = walked.get(walked.len() / 2).is_some_and(|&(m, _)| {
                out[first..].iter().any(|c| {
                    c.windows(2).any(|w| {
                        dist_point_segment(m, w[0].xyz, w[1].xyz)
                            <= step.max(self.options.join_tolerance)
                    })
                })
            });
            if traced {
                taken[a] = true;
                if let Some((_, b)) = partner {
                    taken[b] = true;
                }
                continue;
            }
            if let Some((_, b)) = partner {
                let mut piece = vec![point(ends[loose[a]], uvs[a])];
                piece.extend(walked.into_iter().map(|(p, uv)| SectionPoint {
                    junction: false,
                    ..point(p, uv)
                }));
                piece.push(point(ends[loose[b]], uvs[b]));
                out.push(piece);
                taken[a] = true;
                taken[b] = true;
            }
        }
        for a in 0..loose.len() {
            if taken[a] {
                continue;
            }
            let mut order: Vec<usize> = (0..loose.len()).filter(|&b| b != a && !taken[b]).collect();
            order.sort_by(|&x, &y| {
                (ends[loose[x]] - ends[loose[a]])
                    .length()
                    .total_cmp(&(ends[loose[y]] - ends[loose[a]]).length())
            });
            for b in order {
                let (pa, pb) = (ends[loose[a]], ends[loose[b]]);
                let m = 0.5 * (uvs[a] + uvs[b]);
                let Some((u, v, q)) = self.onto_plane(s, h, m.x, m.y) else {
                    continue;
                };
                let chord = (pb - pa).length();
                if chord > 0.0 && (q - 0.5 * (pa + pb)).length() < chord && face.contains_uv(u, v) {
                    out.push(vec![point(pa, uvs[a]), point(pb, uvs[b])]);
                    taken[a] = true;
                    taken[b] = true;
                    break;
                }
            }
        }
    }

    /// Walks the exact section curve `z = h` on face `fi` from a point on
    /// its boundary into the face, in steps of `scale / WALK_STEPS_PER_GAP`
    /// (each a tangent step followed by Newton's method back onto the
    /// plane), until the walk leaves the face. Returns the points inside
    /// and the first point outside (or on the boundary); `None` when the
    /// curve does not enter the face from there.
    #[allow(clippy::type_complexity)]
    pub(super) fn walk_on_face(
        &self,
        fi: usize,
        h: f64,
        start: DVec3,
        uv: DVec2,
        scale: f64,
    ) -> Option<(Vec<(DVec3, DVec2)>, DVec3)> {
        let face = &self.model.faces[fi];
        let s = &face.surface;
        let step = scale / WALK_STEPS_PER_GAP;
        if !(step > 0.0) {
            return None;
        }
        let tol = self.on_boundary;
        let inside =
            |u: f64, v: f64, p: DVec3| face.contains_uv(u, v) || self.near_boundary(fi, p, tol);
        let tangent = |u: f64, v: f64| {
            let d = s.derivs1(u, v);
            let n = d.su.cross(d.sv);
            let t = DVec3::new(-n.y, n.x, 0.0).try_normalize()?;
            let (du, dv) = d.tangent_to_param(t);
            (du.is_finite() && dv.is_finite()).then_some((t, DVec2::new(du, dv)))
        };
        let mut cur = (start, uv);
        // The direction that enters the face.
        let (t0, duv) = tangent(uv.x, uv.y)?;
        let mut dir = None;
        for sign in [1.0, -1.0] {
            let q = uv + sign * step * duv;
            if let Some((u, v, p)) = self.onto_plane(s, h, q.x, q.y) {
                if face.contains_uv(u, v) && (p - start).length() > 0.0 {
                    dir = Some(sign * t0);
                    break;
                }
            }
        }
        let mut dir = dir?;
        let mut walked = Vec::new();
        for _ in 0..WALK_MAX_STEPS {
            let (t, duv) = tangent(cur.1.x, cur.1.y)?;
            let sign = if t.dot(dir) < 0.0 { -1.0 } else { 1.0 };
            dir = sign * t;
            // Across a closed surface's seam the walk goes on from the
            // other end of the range (elsewhere it is held at the domain).
            let q = cur.1 + sign * step * duv;
            let q = DVec2::from(s.wrap_uv(q.x, q.y));
            let (u, v, p) = self.onto_plane(s, h, q.x, q.y)?;
            let moved = (p - cur.0).length();
            if moved > 2.0 * step {
                return None; // jumped to another branch
            }
            let p = DVec3::new(p.x, p.y, h);
            // A walk held back at the end of the surface's domain (the
            // parameters clamped) has left the face there.
            if !inside(u, v, p) || moved < WALK_STALL * step {
                return Some((walked, p));
            }
            walked.push((p, DVec2::new(u, v)));
            cur = (p, DVec2::new(u, v));
        }
        None
    }

    /// Keeps the parts of a chain on the real part of a trimmed face, with
    /// the ends moved onto the exact boundary crossings.
    pub(super) fn clip_to_face(
        &self,
        fi: usize,
        h: f64,
        pts: Vec<SectionPoint>,
        ends: &[DVec3],
        used: &mut [bool],
        out: &mut Vec<Vec<SectionPoint>>,
    ) {
        let face = &self.model.faces[fi];
        // A point on the boundary itself (a chain running along a trimming
        // edge) counts as inside.
        let tol = self.on_boundary;
        let inside: Vec<bool> = pts
            .iter()
            .map(|p| face.contains_uv(p.uv.x, p.uv.y) || self.near_boundary(fi, p.xyz, tol))
            .collect();
        // Two inside points whose straight way in parameter space crosses
        // the trimming boundary: the curve between them leaves the face
        // (a notch or a gap between two grid points).
        let leaves: Vec<bool> = pts
            .windows(2)
            .zip(inside.windows(2))
            .map(|(w, i)| i[0] && i[1] && face.boundary_cuts(w[0].uv, w[1].uv) >= 2)
            .collect();
        if inside.iter().all(|&b| b) && !leaves.contains(&true) {
            out.push(pts);
            return;
        }
        let reach = |a: &SectionPoint, b: &SectionPoint| {
            (b.xyz - a.xyz).length().max(self.options.join_tolerance)
        };
        // The exact boundary crossing where the curve from a to b crosses
        // the boundary: of those within reach of the segment a-b, the one
        // the way from a to b passes nearest (the least detour |a - e| +
        // |e - b| - |a - b|). A crossing nearest to the segment may lie
        // just beyond one of its ends: where a trimming edge runs near a
        // grid point, its crossing 0.036 mm past that point beat the one
        // the curve meets halfway along a 5 mm chord bowed by 0.05 mm, and
        // the face's piece shrank to a spur (occ22470 at z = 74.4).
        // (Of crossings as near the way, within the join tolerance, the one
        // nearest to the inside point `a`: where `a` itself lies on the
        // boundary, the piece shrinks to it and the exact walk follows the
        // curve through the face, as along a strip narrower than a grid
        // cell by the surface's own edge.)
        let nearest = |a: &SectionPoint, b: &SectionPoint| -> Option<usize> {
            let chord = (b.xyz - a.xyz).length();
            let near: Vec<(f64, usize)> = ends
                .iter()
                .enumerate()
                .filter(|&(_, &e)| dist_point_segment(e, a.xyz, b.xyz) <= reach(a, b))
                .map(|(k, &e)| ((e - a.xyz).length() + (b.xyz - e).length() - chord, k))
                .collect();
            let least = near.iter().map(|x| x.0).fold(f64::INFINITY, f64::min);
            let from_a = |k: usize| (ends[k] - a.xyz).length();
            near.into_iter()
                .filter(|x| x.0 <= least + self.options.join_tolerance)
                .min_by(|x, y| from_a(x.1).total_cmp(&from_a(y.1)))
                .map(|(_, k)| k)
        };
        // Where the curve leaves and comes back between two inside points:
        // the crossings near the segment first and last along it.
        let through = |a: &SectionPoint, b: &SectionPoint| -> Option<(usize, usize)> {
            let ab = b.xyz - a.xyz;
            let mut near: Vec<(f64, usize)> = ends
                .iter()
                .enumerate()
                .filter(|&(_, &e)| dist_point_segment(e, a.xyz, b.xyz) <= reach(a, b))
                .map(|(k, &e)| ((e - a.xyz).dot(ab), k))
                .collect();
            near.sort_by(|x, y| x.0.total_cmp(&y.0));
            (near.len() >= 2).then(|| (near[0].1, near[near.len() - 1].1))
        };
        // The crossing `k` as a point of the section, its parameters
        // projected from the inside point `from`.
        let crossing = |k: usize, from: &SectionPoint| -> (SectionPoint, usize) {
            let pr = trusurf_geometry::project::refine(
                &face.surface,
                ends[k],
                from.uv.x,
                from.uv.y,
                &Default::default(),
            );
            let mut e = ends[k];
            let mut uv = DVec2::new(pr.u, pr.v);
            // A free edge whose model-space curve is off the surface: the
            // face ends where its trimming polygon (the curve projected, as
            // the inside test sees it) meets the plane. (A shared edge
            // stays where the neighbour's section meets it too.)
            if pr.distance > self.on_boundary && !self.on_other_face_edge(fi, e) {
                if let Some((q, p)) = self.polygon_crossing(fi, h, e) {
                    (uv, e) = (q, p);
                }
            }
            (
                SectionPoint {
                    xyz: DVec3::new(e.x, e.y, h),
                    face: fi,
                    uv,
                    junction: true,
                    alt: None,
                },
                k,
            )
        };
        let snap = |a: &SectionPoint, b: &SectionPoint| nearest(a, b).map(|k| crossing(k, a));
        let mut cur: Vec<SectionPoint> = Vec::new();
        let mut snapped: Vec<usize> = Vec::new();
        // A piece that shrank to a point (a grid point on the boundary
        // whose next chord leaves the face) is no piece: its crossing stays
        // loose, for the exact walk to follow the curve through the face.
        let mut emit = |cur: Vec<SectionPoint>, snapped: &mut Vec<usize>, used: &mut [bool]| {
            let a = cur[0].xyz;
            let point = cur
                .iter()
                .all(|p| (p.xyz - a).length() <= self.options.join_tolerance);
            for k in snapped.drain(..) {
                used[k] |= !point;
            }
            if !point {
                out.push(cur);
            }
        };
        for k in 0..pts.len() {
            if inside[k] {
                if k > 0 && leaves[k - 1] && !cur.is_empty() {
                    if let Some((exit, entry)) = through(&pts[k - 1], &pts[k]) {
                        let (p, e) = crossing(exit, &pts[k - 1]);
                        cur.push(p);
                        snapped.push(e);
                        emit(std::mem::take(&mut cur), &mut snapped, used);
                        let (p, e) = crossing(entry, &pts[k]);
                        cur.push(p);
                        snapped.push(e);
                    }
                }
                if cur.is_empty() && k > 0 && !inside[k - 1] {
                    if let Some((p, e)) = snap(&pts[k], &pts[k - 1]) {
                        cur.push(p);
                        snapped.push(e);
                    }
                }
                cur.push(pts[k]);
            } else if !cur.is_empty() {
                if let Some((p, e)) = snap(&pts[k - 1], &pts[k]) {
                    cur.push(p);
                    snapped.push(e);
                }
                emit(std::mem::take(&mut cur), &mut snapped, used);
            } else if k > 0 && !inside[k - 1] && face.boundary_cuts(pts[k - 1].uv, pts[k].uv) == 2 {
                // Two outside points whose straight way crosses the
                // trimming boundary: the curve passes through a corner of
                // the face between them (a short chord across a cap near
                // its top).
                if let Some((entry, exit)) = through(&pts[k - 1], &pts[k]) {
                    let (p, e) = crossing(entry, &pts[k - 1]);
                    let (q, f) = crossing(exit, &pts[k]);
                    // The curve's middle (onto the plane from the
                    // crossings' mean parameters) is kept as the piece's
                    // inner point: a straight chord on a plane gets none
                    // from refining, and a piece of edge points alone reads
                    // as a touch along the edge. (It is not put to the
                    // inside test: so near the boundary the trimming
                    // polygon's chords decide wrongly; the single entry and
                    // exit of the polygon say the face is there.)
                    let m = 0.5 * (p.uv + q.uv);
                    let mid = self.onto_plane(&face.surface, h, m.x, m.y);
                    let fresh = e != f && (q.xyz - p.xyz).length() > self.options.join_tolerance;
                    if let (Some((u, v, x)), true) = (mid, fresh) {
                        let mid = SectionPoint {
                            xyz: DVec3::new(x.x, x.y, h),
                            face: fi,
                            uv: DVec2::new(u, v),
                            junction: false,
                            alt: None,
                        };
                        snapped.extend([e, f]);
                        emit(vec![p, mid, q], &mut snapped, used);
                    }
                }
            }
        }
        if !cur.is_empty() {
            emit(cur, &mut snapped, used);
        }
    }

    /// True when `p` lies within `limit` of the boundary curves of trimmed
    /// face `fi` (exact: a chord that may come that near is refined on its
    /// curve piece; a sample of the curve that near decides at once).
    pub(super) fn near_boundary(&self, fi: usize, p: DVec3, limit: f64) -> bool {
        use super::boxes::Offered;
        let g = &self.grids[fi];
        // (A box, with how far its curve may stray outside it, that cannot
        // come within the limit.)
        let far = |(b, most): &super::boxes::Bounded| {
            (b.min - p).max(p - b.max).max(DVec3::ZERO).length() - most > limit
        };
        for (((c, pts), boxes), sags) in g
            .boundary
            .iter()
            .zip(&g.boundary_boxes)
            .zip(&g.boundary_sag)
        {
            // Whether chunk `k`'s chords leave the curve's pieces along
            // them farther than the limit (false: one comes within it).
            let chunk_far = |k: usize| {
                for (w, &sag) in
                    super::boxes::chords_of(k, pts.len()).map(|s| (&pts[s..s + 2], &sags[s]))
                {
                    if (w[0].1 - p).length() <= limit || (w[1].1 - p).length() <= limit {
                        return false;
                    }
                    let d = dist_point_segment(p, w[0].1, w[1].1);
                    // The chord may be off the curve by its sagitta: refine only
                    // the candidates that can be near enough.
                    if d - sag > limit {
                        continue;
                    }
                    // The curve at the parameter of the chord's nearest
                    // point mostly settles it; else search the piece.
                    let s = trusurf_geometry::numeric::foot_on_segment(p, w[0].1, w[1].1);
                    if (c.point(w[0].0 + s * (w[1].0 - w[0].0)) - p).length() <= limit {
                        return false;
                    }
                    // Searched until the bracket is a small share of the
                    // limit long (the chord's parameter speed).
                    let steps = golden_steps(
                        (w[1].1 - w[0].1).length() / (NEAR_BOUNDARY_RESOLUTION * limit),
                        NEAR_BOUNDARY_STEPS,
                    );
                    let (t, _) =
                        golden_section_min(|t| (c.point(t) - p).length(), w[0].0, w[1].0, steps);
                    if (c.point(t) - p).length() <= limit {
                        return false;
                    }
                }
                true
            };
            let all_far = boxes.visit(|o| match o {
                Offered::Group(b) => !far(b),
                Offered::Chunk(k, b) => far(b) || chunk_far(k),
            });
            if !all_far {
                return true;
            }
        }
        false
    }

    /// True when `p` lies on an edge of a face other than `fi`, within the
    /// join tolerance: on a trimming curve of a trimmed face, on the
    /// domain's edge of an untrimmed one.
    pub(super) fn on_other_face_edge(&self, fi: usize, p: DVec3) -> bool {
        let tol = self.options.join_tolerance;
        (0..self.grids.len()).filter(|&fj| fj != fi).any(|fj| {
            let s = &self.model.faces[fj].surface;
            let b = s.control_bbox();
            if (b.min - p).max(p - b.max).max(DVec3::ZERO).length() > tol {
                return false;
            }
            let g = &self.grids[fj];
            if g.trimmed {
                return self.near_boundary(fj, p, tol);
            }
            let nearest = (0..g.xyz.len())
                .min_by(|&a, &b| (g.xyz[a] - p).length().total_cmp(&(g.xyz[b] - p).length()));
            let Some(k) = nearest else {
                return false;
            };
            let nu = g.us.len();
            let (u, v) = (g.us[k % nu], g.vs[k / nu]);
            let pr = trusurf_geometry::project::refine(s, p, u, v, &Default::default());
            let [(u0, u1), (v0, v1)] = s.domain();
            let (eu, ev) = (SAME_POINT * (u1 - u0), SAME_POINT * (v1 - v0));
            pr.distance <= tol
                && ((pr.u - u0).abs() <= eu
                    || (u1 - pr.u).abs() <= eu
                    || (pr.v - v0).abs() <= ev
                    || (v1 - pr.v).abs() <= ev)
        })
    }

    /// Where the trimming polygons of face `fi` that project its
    /// model-space curves (the inside test's boundary) meet `z = h`, the
    /// crossing nearest to `near`: parameters and point, bisected on the
    /// polygon edge.
    pub(super) fn polygon_crossing(
        &self,
        fi: usize,
        h: f64,
        near: DVec3,
    ) -> Option<(DVec2, DVec3)> {
        let f = &self.model.faces[fi];
        let s = &f.surface;
        let mut best: Option<(f64, DVec2, DVec3)> = None;
        // Only loops whose polygon is their model-space curves projected:
        // a polygon of parameter-space curves is the file's own other form.
        for l in f.outer.iter().chain(&f.holes) {
            if !l.uv.is_empty() {
                continue;
            }
            let poly = l.polygon();
            let n = poly.len();
            let z: Vec<f64> = poly.iter().map(|q| s.point(q.x, q.y).z).collect();
            for i in 0..n {
                let j = (i + 1) % n;
                if (z[i] > h) == (z[j] > h) {
                    continue;
                }
                let (mut lo, mut hi) = (poly[i], poly[j]);
                let below = z[i] <= h;
                for _ in 0..BISECTION_STEPS {
                    let m = 0.5 * (lo + hi);
                    if (s.point(m.x, m.y).z <= h) == below {
                        lo = m;
                    } else {
                        hi = m;
                    }
                }
                let q = 0.5 * (lo + hi);
                let p = s.point(q.x, q.y);
                let d = (p - near).length();
                if best.is_none_or(|b| d < b.0) {
                    best = Some((d, q, p));
                }
            }
        }
        best.map(|(_, q, p)| (q, p))
    }

    /// True when a section point lies on the edge of its face: on a
    /// trimming curve of a trimmed face, on the domain boundary otherwise.
    pub(super) fn on_face_edge(&self, p: &SectionPoint) -> bool {
        let g = &self.grids[p.face];
        if g.trimmed {
            return self.near_boundary(p.face, p.xyz, self.on_boundary);
        }
        let [(u0, u1), (v0, v1)] = self.model.faces[p.face].surface.domain();
        let (eu, ev) = (SAME_POINT * (u1 - u0), SAME_POINT * (v1 - v0));
        (p.uv.x - u0).abs() <= eu
            || (u1 - p.uv.x).abs() <= eu
            || (p.uv.y - v0).abs() <= ev
            || (v1 - p.uv.y).abs() <= ev
    }
}
