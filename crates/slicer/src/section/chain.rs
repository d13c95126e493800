//! Chaining pieces into loops across faces and seams, dropping loops met
//! twice, and telling outer loops from holes.

use glam::{DVec2, DVec3};

pub(super) use trusurf_geometry::numeric::dist_point_segment;

use super::*;

/// Joins open pieces end to end (nearest free ends first) into closed
/// loops; returns the loops (first point repeated at the end) and the ends
/// that stayed open.
#[allow(clippy::type_complexity)]
pub(super) fn chain_pieces(
    pieces: Vec<Vec<SectionPoint>>,
    tol: f64,
) -> (
    Vec<Vec<SectionPoint>>,
    Vec<(Vec<SectionPoint>, f64)>,
    Vec<OpenEnd>,
) {
    let mut joins = Vec::new();
    let mut closed = Vec::new();
    let mut open: Vec<Vec<SectionPoint>> = Vec::new();
    for p in pieces {
        if p.len() < 2 {
            continue;
        }
        let (a, b) = (p[0].xyz, p[p.len() - 1].xyz);
        if p.len() > 3 && (a - b).length() <= tol.min(SAME_PARAMETER * (1.0 + a.length())) {
            closed.push(p);
        } else {
            open.push(p);
        }
    }
    // Greedy: repeatedly take a piece and extend it at its end with the
    // piece whose start or end is nearest, until it closes.
    let mut open_ends = Vec::new();
    while let Some(mut cur) = open.pop() {
        // An open chain is extended at its end, then (turned round) at its
        // start, before it is left open.
        let mut turned = false;
        loop {
            let end = cur[cur.len() - 1].xyz;
            let start = cur[0].xyz;
            let close_gap = (end - start).length();
            let mut best: Option<(f64, usize, bool)> = None;
            for (k, q) in open.iter().enumerate() {
                let d0 = (q[0].xyz - end).length();
                let d1 = (q[q.len() - 1].xyz - end).length();
                if best.is_none_or(|b| d0 < b.0) {
                    best = Some((d0, k, false));
                }
                if best.is_none_or(|b| d1 < b.0) {
                    best = Some((d1, k, true));
                }
            }
            let next = best.filter(|b| b.0 <= tol && b.0 < close_gap.max(0.0) + tol);
            if close_gap <= tol && next.is_none_or(|b| close_gap <= b.0) {
                joins.push(OpenEnd {
                    at: end,
                    gap: close_gap,
                });
                let first = cur[0];
                if let Some(last) = cur.last_mut() {
                    last.junction |= first.face != last.face;
                }
                cur.push(first);
                closed.push(cur);
                break;
            }
            match next {
                Some((d, k, reversed)) => {
                    joins.push(OpenEnd { at: end, gap: d });
                    let mut q = open.swap_remove(k);
                    if reversed {
                        q.reverse();
                    }
                    if let Some(last) = cur.last_mut() {
                        last.junction = true;
                    }
                    q[0].junction = true;
                    cur.extend(q);
                }
                None if !turned => {
                    turned = true;
                    cur.reverse();
                }
                None => {
                    open_ends.push((cur, f64::INFINITY));
                    break;
                }
            }
        }
    }
    // Each open piece's gap: from either of its ends to the nearest other
    // free end (its own other end included).
    let ends: Vec<(usize, DVec3)> = open_ends
        .iter()
        .enumerate()
        .flat_map(|(k, (p, _))| [(k, p[0].xyz), (k, p[p.len() - 1].xyz)])
        .collect();
    for (k, (p, gap)) in open_ends.iter_mut().enumerate() {
        let (a, b) = (p[0].xyz, p[p.len() - 1].xyz);
        let mut g = (a - b).length();
        for &(j, q) in &ends {
            if j != k {
                g = g.min((q - a).length()).min((q - b).length());
            }
        }
        *gap = if g > 0.0 { g } else { f64::MIN_POSITIVE };
    }
    (closed, open_ends, joins)
}

/// Drops loops that repeat another (an unsewn model can give a loop at a
/// join twice).
pub(super) fn dedupe_loops(loops: &mut Vec<SectionLoop>, tol: f64) {
    let mut keep = vec![true; loops.len()];
    for i in 0..loops.len() {
        for j in 0..i {
            if !keep[j] || !keep[i] {
                continue;
            }
            let (a, b) = (&loops[i], &loops[j]);
            let rel = (a.length - b.length).abs() / a.length.max(b.length);
            let ra =
                (a.area.abs() - b.area.abs()).abs() / a.area.abs().max(b.area.abs()).max(1e-300);
            if rel < DUPLICATE_LOOP && ra < DUPLICATE_LOOP {
                let p = a.points[0].xyz;
                let near = b
                    .points
                    .iter()
                    .zip(b.points.iter().cycle().skip(1))
                    .any(|(x, y)| dist_point_segment(p, x.xyz, y.xyz) <= tol);
                if near {
                    keep[i] = false;
                }
            }
        }
    }
    let mut k = 0;
    loops.retain(|_| {
        k += 1;
        keep[k - 1]
    });
}

/// Point-in-polygon (even-odd) for a loop's xy polygon.
pub fn loop_contains(l: &SectionLoop, q: DVec2) -> bool {
    let n = l.points.len();
    let mut inside = false;
    for i in 0..n {
        let a = l.points[i].xyz.truncate();
        let b = l.points[(i + 1) % n].xyz.truncate();
        if (a.y > q.y) != (b.y > q.y) {
            let x = a.x + (q.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if x > q.x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Nesting depth decides outer loops and holes; outer loops are made
/// counter-clockwise and holes clockwise (area sign follows).
pub(super) fn classify(loops: &mut [SectionLoop]) {
    let depth: Vec<usize> = (0..loops.len())
        .map(|i| {
            let q = loops[i].points[0].xyz.truncate();
            (0..loops.len())
                .filter(|&j| j != i && loop_contains(&loops[j], q))
                .count()
        })
        .collect();
    for (l, d) in loops.iter_mut().zip(depth) {
        l.outer = d % 2 == 0;
        let ccw = l.area > 0.0;
        if ccw != l.outer {
            l.points.reverse();
            l.area = -l.area;
        }
    }
}
