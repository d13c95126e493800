//! Boxes round a trimming curve's chords, in two levels, so a query near
//! one part of a long curve skips the rest of it a group at a time.

use glam::DVec3;
use trusurf_geometry::Aabb;

use super::BOUNDARY_CHUNK;

/// Chunks of a boundary curve's chords per group box.
pub const CHUNKS_PER_GROUP: usize = 8;

/// A box and the largest sagitta of the chords it holds (how far the
/// curve may stray outside it).
pub(super) type Bounded = (Aabb, f64);

/// A boundary curve's chord boxes: one per chunk of [`BOUNDARY_CHUNK`]
/// chords, and one per group of
/// [`CHUNKS_PER_GROUP`] chunks holding theirs (with the largest of their
/// sagittas).
#[derive(Clone, Debug, Default)]
pub(super) struct ChunkBoxes {
    chunks: Vec<Bounded>,
    groups: Vec<Bounded>,
}

/// A box that [`ChunkBoxes::visit`] offers: a group's (answer whether to
/// look at its chunks) or a chunk's (answer whether to go on).
pub(super) enum Offered<'a> {
    /// A group's box, holding the boxes of the chunks it stands for.
    Group(&'a Bounded),
    /// Chunk `k`'s box.
    Chunk(usize, &'a Bounded),
}

/// The chords of chunk `k` of a curve sampled at `points` points: chord
/// `i` runs from sample `i` to sample `i + 1`.
pub(super) fn chords_of(k: usize, points: usize) -> std::ops::Range<usize> {
    let first = k * BOUNDARY_CHUNK;
    first..(first + BOUNDARY_CHUNK).min(points.saturating_sub(1))
}

impl ChunkBoxes {
    /// The boxes of a curve's chords between its samples `(t, point)`,
    /// each chord `i` with its sagitta `sags[i]`, [`BOUNDARY_CHUNK`] to a
    /// chunk.
    pub(super) fn of_chords(samples: &[(f64, DVec3)], sags: &[f64]) -> Self {
        let chunks = (0..samples.len().saturating_sub(1).div_ceil(BOUNDARY_CHUNK))
            .map(|k| {
                let mut b = Aabb::EMPTY;
                let mut most: f64 = 0.0;
                for i in chords_of(k, samples.len()) {
                    b.include(samples[i].1);
                    b.include(samples[i + 1].1);
                    most = most.max(sags[i]);
                }
                (b, most)
            })
            .collect();
        Self::new(chunks)
    }

    /// The boxes of `chunks`, grouped.
    fn new(chunks: Vec<Bounded>) -> Self {
        let groups = chunks
            .chunks(CHUNKS_PER_GROUP)
            .map(|g| {
                g.iter()
                    .fold((Aabb::EMPTY, 0.0f64), |(mut b, most), (c, sag)| {
                        b.include(c.min);
                        b.include(c.max);
                        (b, most.max(*sag))
                    })
            })
            .collect();
        Self { chunks, groups }
    }

    /// Offers `f` each group's box and, where it answers `true`, the boxes
    /// of the group's chunks, in order, until it answers `false` to one of
    /// those; returns whether it never did. A test that rejects a group's
    /// box (at the time it is offered) must reject each of its chunks'
    /// boxes then and later: true of a distance bound from a box and its
    /// sagitta compared with a limit that only falls, since a group's box
    /// holds its chunks' and its sagitta is their largest.
    pub(super) fn visit(&self, mut f: impl FnMut(Offered<'_>) -> bool) -> bool {
        for (g, group) in self.groups.iter().enumerate() {
            if !f(Offered::Group(group)) {
                continue;
            }
            let first = g * CHUNKS_PER_GROUP;
            let last = (first + CHUNKS_PER_GROUP).min(self.chunks.len());
            for k in first..last {
                if !f(Offered::Chunk(k, &self.chunks[k])) {
                    return false;
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The chunks a visit looks at are exactly those whose boxes pass the
    /// test, whichever groups they fall in: the groups only skip chunks
    /// that would fail it (here, a box's distance from a point less its
    /// sagitta against a limit), and a chunk that stops the visit stops it.
    #[test]
    fn a_visit_skips_only_chunks_that_fail_the_test() {
        // 21 chunks along a line, each a unit box with its own sagitta.
        let chunks: Vec<Bounded> = (0..21)
            .map(|k| {
                let x = k as f64;
                let mut b = Aabb::EMPTY;
                b.include(DVec3::new(x, 0.0, 0.0));
                b.include(DVec3::new(x + 1.0, 1.0, 0.0));
                (b, 0.1 * (k % 4) as f64)
            })
            .collect();
        let boxes = ChunkBoxes::new(chunks.clone());
        let outside = |b: &Aabb, p: DVec3| (b.min - p).max(p - b.max).max(DVec3::ZERO).length();
        for (p, limit) in [
            (DVec3::new(3.5, 0.5, 0.0), 0.0),
            (DVec3::new(12.2, 3.0, 0.0), 2.5),
            (DVec3::new(-5.0, 0.0, 0.0), 30.0),
            (DVec3::new(40.0, 0.0, 0.0), 1.0),
        ] {
            let near = |(b, sag): &Bounded| outside(b, p) - sag <= limit;
            let mut seen = Vec::new();
            assert!(boxes.visit(|o| match o {
                Offered::Group(g) => near(g),
                Offered::Chunk(k, c) => {
                    if near(c) {
                        seen.push(k);
                    }
                    true
                }
            }));
            let expect: Vec<usize> = (0..chunks.len()).filter(|&k| near(&chunks[k])).collect();
            assert_eq!(seen, expect, "{p} within {limit}");
        }
        // Stopped at the first chunk near the point.
        let mut first = None;
        let stopped = !boxes.visit(|o| match o {
            Offered::Group(_) => true,
            Offered::Chunk(k, _) => {
                first = Some(k);
                k < 9
            }
        });
        assert!(stopped);
        assert_eq!(first, Some(9));
    }
}
