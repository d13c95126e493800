//! Gaps between faces: how far each trimming edge is from the boundary of
//! the face next to it.
//!
//! Real exporters write faces that do not quite meet (a few micrometres on
//! a SolidWorks impeller, a few millimetres on a 38 m Euclid model), and a
//! file's stated resolution does not tell. Every boundary curve of every
//! face is sampled; each sample's distance to the nearest other boundary
//! curve (of any face, the same face's other curves included, so a seam
//! finds its twin) is found through a spatial hash of the boundary chords
//! and refined on the curve. An edge's gap is the largest over its samples;
//! an edge none of whose samples finds another boundary within the search
//! radius is a free edge (the border of an open sheet), not a gap.

use std::collections::HashMap;

use glam::DVec3;
use rayon::prelude::*;

use crate::face::BoundaryCurve;
use crate::numeric::{dist_point_segment, golden_section_min};
use crate::Model;

/// Samples per polynomial piece of a boundary curve.
pub const GAP_SAMPLES_PER_SPAN: usize = 8;
/// An edge fewer of whose samples than this share find another boundary
/// near is free (the border of an open sheet).
pub const FREE_EDGE_SHARE: f64 = 0.5;
/// Golden-section steps refining a nearest distance on a curve.
const GAP_REFINE_STEPS: usize = 40;
/// Relative length (of the model size) below which a boundary curve is a
/// point (a pole) and has no gap.
const DEGENERATE_EDGE: f64 = 1e-9;

/// The gap of one boundary curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeGap {
    /// Face index.
    pub face: usize,
    /// Index of the curve in [`crate::Face::boundary`].
    pub curve: usize,
    /// Largest distance (mm) of the curve from the nearest other boundary.
    pub gap: f64,
    /// Where that largest distance is.
    pub at: DVec3,
}

/// What was measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GapReport {
    /// Edges that have a neighbour within the search radius.
    pub edges: Vec<EdgeGap>,
    /// Edges with no neighbour within the search radius.
    pub free_edges: usize,
    /// The search radius used (mm).
    pub search_radius: f64,
}

impl GapReport {
    /// The widest gap, if any edge has a neighbour.
    pub fn largest(&self) -> Option<EdgeGap> {
        self.edges
            .iter()
            .copied()
            .max_by(|a, b| a.gap.total_cmp(&b.gap))
    }

    /// The gap at quantile `q` in `[0, 1]` over the edges (nearest rank).
    pub fn quantile(&self, q: f64) -> Option<f64> {
        let mut g: Vec<f64> = self.edges.iter().map(|e| e.gap).collect();
        if g.is_empty() {
            return None;
        }
        g.sort_by(f64::total_cmp);
        let k = ((q.clamp(0.0, 1.0) * g.len() as f64).ceil() as usize).clamp(1, g.len());
        Some(g[k - 1])
    }

    /// Edge counts by decade of gap: `(upper bound mm, count)`, from the
    /// decade of the smallest gap up to that of the largest.
    pub fn histogram(&self) -> Vec<(f64, usize)> {
        let decade = |g: f64| g.max(1e-15).log10().ceil() as i32;
        let (Some(lo), Some(hi)) = (
            self.edges.iter().map(|e| decade(e.gap)).min(),
            self.edges.iter().map(|e| decade(e.gap)).max(),
        ) else {
            return Vec::new();
        };
        (lo..=hi)
            .map(|d| {
                let n = self.edges.iter().filter(|e| decade(e.gap) == d).count();
                (10f64.powi(d), n)
            })
            .collect()
    }
}

struct Chord {
    face: usize,
    curve: usize,
    a: DVec3,
    b: DVec3,
    ta: f64,
    tb: f64,
}

/// Measures the gaps of `model`'s faces, looking up to `search_radius` mm
/// from each edge for a neighbour.
pub fn measure_gaps(model: &Model, search_radius: f64) -> GapReport {
    let curves: Vec<Vec<BoundaryCurve<'_>>> = model.faces.iter().map(|f| f.boundary()).collect();
    let samples: Vec<Vec<Vec<(f64, DVec3)>>> = curves
        .par_iter()
        .map(|cs| cs.iter().map(|c| c.sample(GAP_SAMPLES_PER_SPAN)).collect())
        .collect();
    let mut size = crate::Aabb::EMPTY;
    for p in samples.iter().flatten().flatten() {
        size.include(p.1);
    }
    if size.is_empty() || !(search_radius > 0.0) {
        return GapReport::default();
    }
    let degenerate = DEGENERATE_EDGE * size.size().length().max(f64::MIN_POSITIVE);
    let mut chords = Vec::new();
    for (fi, cs) in samples.iter().enumerate() {
        for (ci, pts) in cs.iter().enumerate() {
            for w in pts.windows(2) {
                chords.push(Chord {
                    face: fi,
                    curve: ci,
                    a: w[0].1,
                    b: w[1].1,
                    ta: w[0].0,
                    tb: w[1].0,
                });
            }
        }
    }
    // Spatial hash: each chord in every cell its box (grown by the search
    // radius) touches; cells no smaller than the typical chord.
    let mut lens: Vec<f64> = chords.iter().map(|c| (c.b - c.a).length()).collect();
    lens.sort_by(f64::total_cmp);
    let typical = lens.get(lens.len() / 2).copied().unwrap_or(1.0);
    let cell = typical.max(search_radius).max(f64::MIN_POSITIVE);
    let key = |p: DVec3| {
        let q = ((p - size.min) / cell).floor();
        (q.x as i64, q.y as i64, q.z as i64)
    };
    let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    for (k, c) in chords.iter().enumerate() {
        // A long chord goes in piece by piece (pieces no longer than a
        // cell), so its cells follow the chord, not its whole box.
        let pieces = ((c.b - c.a).length() / cell).ceil().max(1.0) as usize;
        for i in 0..pieces {
            let a = c.a.lerp(c.b, i as f64 / pieces as f64);
            let b = c.a.lerp(c.b, (i + 1) as f64 / pieces as f64);
            let lo = key(a.min(b) - DVec3::splat(search_radius));
            let hi = key(a.max(b) + DVec3::splat(search_radius));
            for x in lo.0..=hi.0 {
                for y in lo.1..=hi.1 {
                    for z in lo.2..=hi.2 {
                        let v = grid.entry((x, y, z)).or_default();
                        if v.last() != Some(&(k as u32)) {
                            v.push(k as u32);
                        }
                    }
                }
            }
        }
    }
    let per_curve: Vec<(usize, usize, Option<EdgeGap>)> = samples
        .par_iter()
        .enumerate()
        .flat_map_iter(|(fi, cs)| {
            let curves = &curves;
            let chords = &chords;
            let grid = &grid;
            cs.iter().enumerate().map(move |(ci, pts)| {
                let length: f64 = pts.windows(2).map(|w| (w[1].1 - w[0].1).length()).sum();
                if length <= degenerate {
                    return (fi, ci, None);
                }
                let mut worst: Option<(f64, DVec3)> = None;
                let mut met = 0;
                for &(_, p) in pts {
                    let mut best = (f64::INFINITY, usize::MAX);
                    for &k in grid.get(&key(p)).map_or(&[][..], |v| &v[..]) {
                        let c = &chords[k as usize];
                        if c.face == fi && c.curve == ci {
                            continue;
                        }
                        let d = dist_point_segment(p, c.a, c.b);
                        if d < best.0 {
                            best = (d, k as usize);
                        }
                    }
                    if best.0 > search_radius {
                        continue;
                    }
                    let c = &chords[best.1];
                    let curve = &curves[c.face][c.curve];
                    let (_, d) = golden_section_min(
                        |t| (curve.point(t) - p).length(),
                        c.ta,
                        c.tb,
                        GAP_REFINE_STEPS,
                    );
                    let d = d.min(best.0);
                    met += 1;
                    if worst.is_none_or(|w| d > w.0) {
                        worst = Some((d, p));
                    }
                }
                // An edge that meets others only near its ends (at its
                // vertices) is free.
                if (met as f64) < FREE_EDGE_SHARE * pts.len() as f64 {
                    worst = None;
                }
                (
                    fi,
                    ci,
                    worst.map(|(gap, at)| EdgeGap {
                        face: fi,
                        curve: ci,
                        gap,
                        at,
                    }),
                )
            })
        })
        .collect();
    let mut report = GapReport {
        search_radius,
        ..Default::default()
    };
    for (fi, ci, g) in per_curve {
        match g {
            Some(g) => report.edges.push(g),
            None => {
                let pts = &samples[fi][ci];
                let length: f64 = pts.windows(2).map(|w| (w[1].1 - w[0].1).length()).sum();
                if length > degenerate {
                    report.free_edges += 1;
                }
            }
        }
    }
    report
}
