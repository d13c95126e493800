//! Nearest-segment queries on polylines in a plane: the segments bucketed
//! on a uniform grid (each in the cells it passes through), searched ring
//! by ring outwards from the query until no nearer cell is left.

use glam::DVec2;

/// A segment of a polyline: its ends, its loop and the index of its first
/// end in that loop.
pub(crate) type Segment = (DVec2, DVec2, usize, usize);

/// Segments of polylines in the plane, bucketed on a uniform grid.
pub(crate) struct SegmentIndex {
    /// The segments, as given.
    pub(crate) segments: Vec<Segment>,
    origin: DVec2,
    cell: f64,
    dims: (usize, usize),
    /// Start of each cell's run in `members` (compressed rows).
    starts: Vec<u32>,
    /// The segments in each cell, each as a query measures it (kept in
    /// the cell's run itself: a query reads one run straight through).
    members: Vec<Member>,
}

impl SegmentIndex {
    /// The memory the index holds (bytes, about).
    pub(crate) fn heap_bytes(&self) -> usize {
        self.segments.len() * std::mem::size_of::<Segment>()
            + self.starts.len() * std::mem::size_of::<u32>()
            + self.members.len() * std::mem::size_of::<Member>()
    }
}

/// A segment in a cell: its first end, its vector and the reciprocal of
/// that vector's squared length (0 for a segment of no length; made once,
/// not divided by at every visit), and its index.
#[derive(Clone, Copy, Default)]
struct Member {
    a: DVec2,
    ab: DVec2,
    inverse_length_squared: f64,
    segment: u32,
}

/// Cell size of [`SegmentIndex`] as a multiple of the mean segment length:
/// a query near the polylines meets a few segments in its 3 x 3 cells.
pub const CELL_PER_SEGMENT: f64 = 1.0;
/// Cells per segment at most (the grid's memory): the cells grow where the
/// segments are few in a large box.
pub const CELLS_PER_SEGMENT: f64 = 4.0;
/// Share of a cell by which a segment's extent in a row is widened, so
/// rounding at a cell's border never leaves it out of a cell it touches.
pub const CELL_ROUNDING: f64 = 1e-6;
/// Cells per side at most.
pub const MAX_CELLS_PER_SIDE: usize = 4096;

impl SegmentIndex {
    /// The index of `segments`.
    pub(crate) fn new(segments: Vec<Segment>) -> Self {
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        let mut total = 0.0;
        for s in &segments {
            lo = lo.min(s.0).min(s.1);
            hi = hi.max(s.0).max(s.1);
            total += (s.1 - s.0).length();
        }
        if segments.is_empty() {
            (lo, hi) = (DVec2::ZERO, DVec2::ZERO);
        }
        let n = segments.len().max(1) as f64;
        let size = (hi - lo).max(DVec2::splat(f64::MIN_POSITIVE));
        let cell = (CELL_PER_SEGMENT * total / n)
            .max((size.x * size.y / (CELLS_PER_SEGMENT * n)).sqrt())
            .max(size.max_element() / MAX_CELLS_PER_SIDE as f64)
            .max(f64::MIN_POSITIVE);
        let dims = (
            ((size.x / cell).ceil() as usize).clamp(1, MAX_CELLS_PER_SIDE),
            ((size.y / cell).ceil() as usize).clamp(1, MAX_CELLS_PER_SIDE),
        );
        let mut index = Self {
            segments,
            origin: lo,
            cell,
            dims,
            starts: vec![0; dims.0 * dims.1 + 1],
            members: Vec::new(),
        };
        // The cells each segment passes (most lie in one), then sorted by
        // cell (counting sort) into compressed rows.
        let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(index.segments.len() * 2);
        let e = DVec2::splat(CELL_ROUNDING * cell);
        for (k, s) in index.segments.iter().enumerate() {
            // The cells of the segment's box (widened against rounding):
            // all of them where they are a block of 2 x 2 at most (a short
            // segment's few extra are cheaper than finding its own), else
            // those it passes.
            let (lo, hi) = (
                index.cell_of(s.0.min(s.1) - e),
                index.cell_of(s.0.max(s.1) + e),
            );
            if hi.0 - lo.0 <= 1 && hi.1 - lo.1 <= 1 {
                for j in lo.1..=hi.1 {
                    for i in lo.0..=hi.0 {
                        pairs.push(((j * dims.0 + i) as u32, k as u32));
                    }
                }
            } else {
                index.cells_of(s.0, s.1, |c| pairs.push((c as u32, k as u32)));
            }
        }
        let cells = dims.0 * dims.1;
        let mut count = vec![0u32; cells + 1];
        for &(c, _) in &pairs {
            count[c as usize + 1] += 1;
        }
        for c in 0..cells {
            count[c + 1] += count[c];
        }
        index.starts.copy_from_slice(&count);
        let mut members = vec![Member::default(); pairs.len()];
        for &(c, k) in &pairs {
            let at = &mut count[c as usize];
            let (a, b, _, _) = index.segments[k as usize];
            members[*at as usize] = Member::new(a, b, k);
            *at += 1;
        }
        index.members = members;
        index
    }

    /// The index of the segments of closed polylines (each loop's last
    /// point joined to its first).
    pub(crate) fn of_closed_loops(loops: &[Vec<DVec2>]) -> Self {
        let mut segments = Vec::with_capacity(loops.iter().map(Vec::len).sum());
        for (li, l) in loops.iter().enumerate() {
            let n = l.len();
            segments.extend((0..n).map(|k| (l[k], l[(k + 1) % n], li, k)));
        }
        Self::new(segments)
    }

    /// Grid coordinates of `p`, clamped to the grid.
    fn cell_of(&self, p: DVec2) -> (usize, usize) {
        // (Clamped first, so the truncation, the floor of a value known to
        // fit, is a plain conversion.)
        let last = DVec2::new((self.dims.0 - 1) as f64, (self.dims.1 - 1) as f64);
        let q = ((p - self.origin) / self.cell).max(DVec2::ZERO).min(last);
        (q.x as u32 as usize, q.y as u32 as usize)
    }

    /// Calls `f` with every cell the segment `a-b` passes through (row by
    /// row: the x-range of the segment within each row's band, widened by
    /// [`CELL_ROUNDING`] of a cell against rounding).
    fn cells_of(&self, a: DVec2, b: DVec2, mut f: impl FnMut(usize)) {
        let (ca, cb) = (self.cell_of(a), self.cell_of(b));
        let (j0, j1) = (ca.1.min(cb.1), ca.1.max(cb.1));
        for j in j0..=j1 {
            let (y0, y1) = (
                self.origin.y + j as f64 * self.cell,
                self.origin.y + (j + 1) as f64 * self.cell,
            );
            // The part of the segment in this row's band.
            let d = b - a;
            let (mut t0, mut t1) = (0.0f64, 1.0f64);
            if d.y != 0.0 {
                let (s0, s1) = ((y0 - a.y) / d.y, (y1 - a.y) / d.y);
                t0 = t0.max(s0.min(s1));
                t1 = t1.min(s0.max(s1));
            }
            let (xa, xb) = (a.x + t0.min(t1) * d.x, a.x + t1.max(t0) * d.x);
            let e = CELL_ROUNDING * self.cell;
            let (i0, i1) = (
                self.cell_of(DVec2::new(xa.min(xb) - e, y0)).0,
                self.cell_of(DVec2::new(xa.max(xb) + e, y0)).0,
            );
            for i in i0..=i1 {
                f(j * self.dims.0 + i);
            }
        }
    }

    /// The nearest segment to `q`: (distance, segment index, parameter of
    /// the foot on it); `None` without segments.
    pub(crate) fn nearest(&self, q: DVec2) -> Option<(f64, usize, f64)> {
        if self.segments.is_empty() {
            return None;
        }
        let (ci, cj) = self.cell_of(q);
        // (Squared distances while searching; the first found of equals.)
        let mut best: Option<(f64, usize, f64)> = None;
        let scan = |c: usize, best: &mut Option<(f64, usize, f64)>| {
            let run = self.starts[c] as usize..self.starts[c + 1] as usize;
            let (mut d2_min, mut k_min, mut t_min) =
                best.unwrap_or((f64::INFINITY, usize::MAX, 0.0));
            for m in &self.members[run] {
                let (d2, t) = m.squared_from(q);
                if d2 < d2_min || k_min == usize::MAX {
                    (d2_min, k_min, t_min) = (d2, m.segment as usize, t);
                }
            }
            if k_min != usize::MAX {
                *best = Some((d2_min, k_min, t_min));
            }
        };
        // The query's own cell first: a point near the polylines mostly
        // finds its nearest segment there, nearer than the cell's sides.
        scan(cj * self.dims.0 + ci, &mut best);
        let (ci, cj) = (ci as i64, cj as i64);
        let max_ring = self.dims.0.max(self.dims.1) as i64;
        for ring in 1..=max_ring {
            if let Some(b) = best {
                // Every cell of this ring and beyond is at least this far.
                let r = self.ring_distance(q, (ci, cj), ring);
                if b.0 <= r * r {
                    break;
                }
            }
            for j in (cj - ring).max(0)..=(cj + ring).min(self.dims.1 as i64 - 1) {
                let edge_row = (j - cj).abs() == ring;
                let step = if edge_row { 1 } else { 2 * ring };
                let mut i = ci - ring;
                while i <= ci + ring {
                    if i >= 0 && i < self.dims.0 as i64 {
                        scan(j as usize * self.dims.0 + i as usize, &mut best);
                    }
                    i += step;
                }
            }
        }
        best.map(|(d2, k, t)| (d2.sqrt(), k, t))
    }

    /// Distance from `q` to the nearest point outside the square of
    /// `ring` - 1 rings of cells around `q`'s cell: a lower bound of the
    /// distance to anything in ring `ring` or beyond.
    fn ring_distance(&self, q: DVec2, (ci, cj): (i64, i64), ring: i64) -> f64 {
        if ring == 0 {
            return 0.0;
        }
        let r = (ring - 1) as f64;
        let lo = self.origin + self.cell * (DVec2::new(ci as f64, cj as f64) - r);
        let hi = self.origin + self.cell * (DVec2::new(ci as f64, cj as f64) + r + 1.0);
        let inside = (q - lo).min(hi - q).min_element();
        // Off the grid (its cell clamped), from the cell's box instead.
        let own_lo = self.origin + self.cell * DVec2::new(ci as f64, cj as f64);
        let outside = q - q.clamp(own_lo, own_lo + DVec2::splat(self.cell));
        let off = if outside == DVec2::ZERO {
            0.0
        } else {
            outside.length()
        };
        inside.max(r * self.cell - off).max(0.0)
    }
}

/// Squared distance from `q` to the segment `a-b` and the parameter of
/// its foot (0 for a segment of no length).
#[cfg(test)]
fn point_segment_squared(q: DVec2, a: DVec2, b: DVec2) -> (f64, f64) {
    Member::new(a, b, 0).squared_from(q)
}

impl Member {
    /// The segment `a-b`, index `segment`.
    fn new(a: DVec2, b: DVec2, segment: u32) -> Self {
        let l2 = (b - a).length_squared();
        Self {
            a,
            ab: b - a,
            inverse_length_squared: if l2 > 0.0 { 1.0 / l2 } else { 0.0 },
            segment,
        }
    }

    /// Squared distance from `q` to the segment and the parameter of its
    /// foot (0 for a segment of no length).
    #[inline]
    fn squared_from(&self, q: DVec2) -> (f64, f64) {
        let Self {
            a,
            ab,
            inverse_length_squared: inv,
            ..
        } = *self;
        let t = ((q - a).dot(ab) * inv).clamp(0.0, 1.0);
        ((a + t * ab - q).length_squared(), t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tiny deterministic generator (no dependency for a test).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    fn brute(segments: &[Segment], q: DVec2) -> f64 {
        segments
            .iter()
            .map(|&(a, b, _, _)| point_segment_squared(q, a, b).0.sqrt())
            .fold(f64::INFINITY, f64::min)
    }

    /// Polylines of every shape (a fine circle, long diagonals, a point of
    /// zero length): the index finds the nearest segment a brute-force
    /// scan finds, from queries near and far, inside and outside the grid.
    #[test]
    fn nearest_matches_brute_force() {
        let mut segments: Vec<Segment> = Vec::new();
        let n = 500;
        for k in 0..n {
            let (a0, a1) = (
                k as f64 / n as f64 * std::f64::consts::TAU,
                (k + 1) as f64 / n as f64 * std::f64::consts::TAU,
            );
            segments.push((
                50.0 * DVec2::new(a0.cos(), a0.sin()),
                50.0 * DVec2::new(a1.cos(), a1.sin()),
                0,
                k,
            ));
        }
        segments.push((DVec2::new(-80.0, -70.0), DVec2::new(90.0, 60.0), 1, 0));
        segments.push((DVec2::new(90.0, 60.0), DVec2::new(-80.0, 61.0), 1, 1));
        segments.push((DVec2::new(3.0, 4.0), DVec2::new(3.0, 4.0), 2, 0));
        let index = SegmentIndex::new(segments.clone());
        let mut seed = 7u64;
        for _ in 0..4000 {
            let r = 120.0 * lcg(&mut seed) + if lcg(&mut seed) < 0.5 { 0.0 } else { 200.0 };
            let a = std::f64::consts::TAU * lcg(&mut seed);
            let q = r * DVec2::new(a.cos(), a.sin()) + DVec2::new(lcg(&mut seed), 0.0);
            let (d, k, t) = index.nearest(q).unwrap();
            let (sa, sb, _, _) = segments[k];
            assert!(
                (d - brute(&segments, q)).abs() <= 1e-12 * (1.0 + d),
                "{q}: {d}"
            );
            assert!(((sa.lerp(sb, t) - q).length() - d).abs() <= 1e-12 * (1.0 + d));
        }
        assert!(SegmentIndex::new(Vec::new()).nearest(DVec2::ZERO).is_none());
    }
}
