//! Heights where the section's topology changes at a vertex or at the top
//! or bottom of an edge (the paper's open problem of vertices): a loop is
//! born there (the lowest corner of a pocket), dies, or two loops merge.
//! A layer across such a height has rulings from a contour that its own
//! bottom or top plane does not have; so these heights are layer
//! boundaries, like joins and the heights where the part is horizontal
//! (which the sectioner finds inside faces).
//!
//! Candidates are the heights of every face's boundary-curve ends and of
//! the interior extremes of z along its boundary curves; a candidate is an
//! event when the sections just below and just above it have different
//! numbers of closed loops.

use trusurf_geometry::glam::DVec3;
use trusurf_geometry::numeric::golden_section_max;

use crate::section::Sectioner;

/// Samples per boundary curve searched for interior extremes of z.
pub const EDGE_SAMPLES: usize = 16;
/// Golden-section steps refining an interior extreme of z on an edge.
pub const EXTREME_STEPS: usize = 60;

/// Candidate points: boundary-curve ends and interior z-extremes of the
/// boundary curves (the vertices and edge extremes where a loop can be
/// born, die or merge), unsorted, each with the face whose boundary it
/// is on.
pub fn candidate_points(sectioner: &Sectioner<'_>) -> Vec<(DVec3, usize)> {
    let mut ps = Vec::new();
    for (fi, f) in sectioner.model().faces.iter().enumerate() {
        for c in f.boundary() {
            let samples = c.sample(EDGE_SAMPLES);
            let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
                continue;
            };
            ps.push((first.1, fi));
            ps.push((last.1, fi));
            for w in samples.windows(3) {
                let (a, m, b) = (w[0].1.z, w[1].1.z, w[2].1.z);
                for sign in [1.0, -1.0] {
                    if sign * m > sign * a && sign * m > sign * b {
                        let (t, _) = golden_section_max(
                            |t| sign * c.point(t).z,
                            w[0].0,
                            w[2].0,
                            EXTREME_STEPS,
                        );
                        ps.push((c.point(t), fi));
                    }
                }
            }
        }
    }
    ps.retain(|p| p.0.is_finite());
    ps
}

/// Candidate heights: the heights of [`candidate_points`], sorted, within
/// `merge` of each other merged.
pub fn candidate_heights(sectioner: &Sectioner<'_>, merge: f64) -> Vec<f64> {
    heights_of(&candidate_points(sectioner), merge)
}

fn heights_of(points: &[(DVec3, usize)], merge: f64) -> Vec<f64> {
    let mut hs: Vec<f64> = points.iter().map(|p| p.0.z).collect();
    hs.sort_by(f64::total_cmp);
    hs.dedup_by(|a, b| (*a - *b).abs() <= merge);
    hs
}

/// What the events change: the number of closed loops; `None` where the
/// section leaves open pieces or has no loop (it cannot tell). (How many times the loops
/// pass from one face to another changes too where a face starts or ends
/// at a vertex, and such a layer's rulings run past their face's end; that
/// is not a boundary yet.)
fn signature(sec: &crate::section::Section) -> Option<usize> {
    // No loop at all inside the part's height is a part thinner there than
    // the section resolves, not a change of topology.
    (sec.open_pieces.is_empty() && !sec.loops.is_empty()).then_some(sec.loops.len())
}

/// Sections at the generic heights of a model: the middle of every gap
/// between neighbouring heights of the candidates (strictly inside the
/// part's height and more than `merge` from every height of `known`), of
/// `known` (its joins and the heights where it is horizontal) and of the
/// part's bottom and top. Between two such heights nothing changes (every
/// change of topology is at one of them), so each gap is sectioned once,
/// away from the vertices, and what the sections show there serves every
/// question asked of the part's generic shape (its topology events, the
/// sides of its faces).
#[derive(Clone, Debug)]
pub struct Survey<T> {
    /// The heights between the gaps, sorted, each with whether it is a
    /// candidate (else known, or the bottom or top).
    heights: Vec<(f64, bool)>,
    /// The candidate points (vertices, edge extremes), with their faces.
    points: Vec<(DVec3, usize)>,
    /// The merge distance of heights.
    merge: f64,
    /// Per gap (between `heights[i]` and `heights[i + 1]`): its number of
    /// closed loops ([`signature`]) and what `look` made of its section.
    gaps: Vec<(Option<usize>, T)>,
}

/// Sections every gap of the part's critical heights (in parallel) and
/// keeps, per gap, the loop count and what `look` makes of the section
/// (the sections themselves are dropped).
pub fn survey<T, F>(sectioner: &Sectioner<'_>, known: &[f64], merge: f64, look: F) -> Survey<T>
where
    T: Send,
    F: Fn(&crate::section::Section) -> T + Sync,
{
    use rayon::prelude::*;
    let (zmin, zmax) = sectioner.z_range();
    let points = candidate_points(sectioner);
    let mut heights: Vec<(f64, bool)> = heights_of(&points, merge)
        .into_iter()
        .filter(|&h| h > zmin + merge && h < zmax - merge)
        .filter(|&h| known.iter().all(|k| (k - h).abs() > merge))
        .map(|h| (h, true))
        .collect();
    heights.extend(
        known
            .iter()
            .copied()
            .chain([zmin, zmax])
            .filter(|&k| k >= zmin && k <= zmax)
            .map(|k| (k, false)),
    );
    heights.sort_by(|a, b| a.0.total_cmp(&b.0));
    heights.dedup_by(|a, b| (a.0 - b.0).abs() <= merge);
    let gaps = heights
        .par_windows(2)
        .map(|w| {
            let sec = sectioner.trace(0.5 * (w[0].0 + w[1].0), false);
            (signature(&sec), look(&sec))
        })
        .collect();
    Survey {
        heights,
        points,
        merge,
        gaps,
    }
}

impl<T> Survey<T> {
    /// The candidate heights strictly inside the part's height, more than
    /// `merge` from the known ones: every vertex or edge extreme, event or
    /// not.
    pub fn candidates(&self) -> Vec<f64> {
        self.heights.iter().filter(|h| h.1).map(|h| h.0).collect()
    }

    /// The candidate heights where the section's number of loops changes:
    /// the gaps either side both close and differ.
    pub fn events(&self) -> Vec<f64> {
        let (h, g) = (&self.heights, &self.gaps);
        (1..h.len().saturating_sub(1))
            .filter(|&i| h[i].1)
            .filter(|&i| matches!((g[i - 1].0, g[i].0), (Some(a), Some(b)) if a != b))
            .map(|i| h[i].0)
            .collect()
    }

    /// The candidate points at the events' heights: the vertices and edge
    /// extremes where loops are born, die or merge, each with the face
    /// whose boundary it is on.
    pub fn event_points(&self) -> Vec<(DVec3, usize)> {
        let events = self.events();
        self.points
            .iter()
            .copied()
            .filter(|p| events.iter().any(|&e| (p.0.z - e).abs() <= self.merge))
            .collect()
    }

    /// Each gap's bottom and top heights and its number of closed loops
    /// (`None` where its section is open or has no loop), bottom to top.
    pub fn gap_loops(&self) -> Vec<(f64, f64, Option<usize>)> {
        self.heights
            .windows(2)
            .zip(&self.gaps)
            .map(|(w, g)| (w[0].0, w[1].0, g.0))
            .collect()
    }

    /// What `look` made of each gap's section, bottom to top.
    pub fn looks(&self) -> impl Iterator<Item = &T> {
        self.gaps.iter().map(|g| &g.1)
    }
}

/// The candidate heights strictly inside the part's height (more than
/// `merge` from every height of `known`) where the section's number of
/// loops changes ([`Survey::events`]).
pub fn topology_events(sectioner: &Sectioner<'_>, known: &[f64], merge: f64) -> Vec<f64> {
    survey(sectioner, known, merge, |_| ()).events()
}
