//! Material tolerance (DESIGN.md "Material tolerance", the paper's section
//! of that name): where each ruling sits across the surface, and rulings
//! that would cross.
//!
//! The paper's ruling touches the CAD surface at mid-height: a convex
//! surface keeps extra material at the layer's top and bottom, a concave
//! one lacks some. Placement moves each ruling horizontally along the
//! horizontal part of its outward normal:
//!
//! - [`Placement::Mid`]: no move;
//! - [`Placement::Outtol`] (APT OUTTOL): out until no point of the ruling
//!   or of its strips to the neighbours is inside the CAD surface (concave
//!   rulings move out by their in-plane difference, convex ones stay);
//! - [`Placement::Intol`] (APT INTOL): in until none is outside;
//! - [`Placement::Minerr`]: by half, so that the most material in excess
//!   equals the most missing.
//!
//! The move is measured, not predicted: the signed distances of the ruling
//! and of its two strips to the exact surface (closest-point projection,
//! the exact error's probe) are driven to the placement's target, a few
//! passes since neighbours share their strips. The local circle's
//! `in_plane_difference` is what that move comes to on a circle.

use serde::Serialize;

use crate::exact::{LayerRulings, Measured, RulingAt, RulingProbe, SAMPLES, STRIP_POINTS};
use crate::section::Sectioner;
use glam::DVec3;

/// Most passes of measuring and moving every ruling of a layer (each pass
/// moves by what is still needed, by the secant; neighbours share their
/// strips).
pub const PLACEMENT_PASSES: usize = 24;
/// A pass whose largest residual is below this fraction of the section's
/// chord tolerance ends the placement: it is as placed as it is measured.
pub const PLACEMENT_CONVERGED: f64 = 1e-4;
/// The secant's rate is trusted down to this fraction of the normal's
/// horizontal part for `minerr` (a ruling near a summit moves its
/// distances about half as fast as a plane would; below that, neighbours
/// sharing strips are pulling against each other and the step would run
/// away).
pub const SLOWEST_RATE: f64 = 0.25;
/// The same for `outtol` and `intol`, where going past the target is
/// safe (more material on the promised side): a ruling whose far end
/// barely reaches the surface (a dome's top layer, rulings almost flat)
/// settles only where its distance hardly moves.
pub const SLOWEST_RATE_ONE_SIDED: f64 = 0.01;
/// Neighbouring rulings closer than this fraction of the section's chord
/// tolerance at a plane meet there rather than cross.
pub const CROSSING_MIN_STEP: f64 = 1e-3;
/// Smallest horizontal part of a normal (`cos alpha`) along which a ruling
/// is moved: a ruling on a near-horizontal surface lies almost flat and
/// has no ends on the layer planes to move.
pub const MIN_SHIFT_COSINE: f64 = 1e-6;

/// Where rulings sit across the surface.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// Touching the surface at mid-height (the paper).
    #[default]
    Mid,
    /// The part always outside the CAD surface (APT OUTTOL).
    Outtol,
    /// The part always inside the CAD surface (APT INTOL).
    Intol,
    /// Half way: the largest excess equals the largest lack.
    Minerr,
}

impl Placement {
    /// The slowest rate of the secant trusted (a fraction of `cos alpha`).
    fn slowest_rate(self) -> f64 {
        match self {
            Self::Minerr => SLOWEST_RATE,
            _ => SLOWEST_RATE_ONE_SIDED,
        }
    }

    /// The move (mm along the measured direction, positive outwards) that
    /// brings a ruling whose signed distances to the surface span
    /// `lo..hi` to this placement's target.
    fn correction(self, lo: f64, hi: f64) -> f64 {
        match self {
            Self::Mid => 0.0,
            Self::Outtol => (-lo).max(0.0),
            Self::Intol => -hi.max(0.0),
            Self::Minerr => -0.5 * (lo + hi),
        }
    }
}

/// Moves every ruling of `r` to `placement` (the distances measured
/// against the exact surface between `r`'s planes). Returns the largest
/// residual move of the last pass (mm): what the placement could not
/// settle.
pub fn place(sectioner: &Sectioner<'_>, r: &mut LayerRulings, placement: Placement) -> f64 {
    if placement == Placement::Mid {
        return 0.0;
    }
    let settled = PLACEMENT_CONVERGED * sectioner.options().chord_tolerance;
    // Per ruling: the last (shift, move still needed), for the secant.
    let mut last: Vec<Vec<Option<(f64, f64)>>> =
        r.loops.iter().map(|l| vec![None; l.len()]).collect();
    let mut residual = 0.0;
    // The passes measure the distances as found until they settle, then
    // with each range's extremes confirmed by a search of the whole model
    // until they settle again (most often at once: confirming is slow,
    // and only where a far local minimum of the distance passed for the
    // nearest point does it move a ruling).
    let mut confirm = false;
    for _ in 0..PLACEMENT_PASSES {
        // Each ruling's signed range, and its strip's to the next one.
        let ranges: Vec<Vec<Option<Range>>> = (0..r.loops.len())
            .map(|li| loop_ranges(sectioner, r, li, confirm))
            .collect();
        residual = 0.0f64;
        for (li, l) in ranges.iter().enumerate() {
            for (k, here) in l.iter().enumerate() {
                let Some(here) = here else { continue };
                let c = placement.correction(here.lo, here.hi);
                residual = residual.max(c.abs());
                if c == 0.0 {
                    continue;
                }
                // How far the distances move per mm of shift: the normal's
                // horizontal part to start with (exact for a plane), then
                // as measured (a curved surface, a ruling turning about
                // its contour point).
                let h = r.shift[li][k];
                let rate = match last[li][k] {
                    Some((h0, c0)) if h != h0 => (c0 - c) / (h - h0),
                    _ => here.cos,
                };
                let rate = if rate.is_finite() {
                    rate.clamp(placement.slowest_rate() * here.cos, 1.0)
                } else {
                    here.cos
                };
                last[li][k] = Some((h, c));
                r.shift[li][k] = h + c / rate;
            }
        }
        if residual <= settled {
            if confirm {
                break;
            }
            // (The secant starts again: the confirmed distances are not
            // the same function of the moves.)
            confirm = true;
            last.iter_mut().flatten().for_each(|l| *l = None);
        }
    }
    residual
}

/// The signed distances to the surface a ruling spans, with its strips to
/// both neighbours.
#[derive(Clone, Copy)]
struct Range {
    lo: f64,
    hi: f64,
    /// Cosine between the move's direction and the normal.
    cos: f64,
}

/// A ruling's probe and its measured distances: its own and its strip's
/// to the next ruling ([`RulingProbe::ruling_measured`],
/// [`RulingProbe::strip_measured`]).
struct RulingMeasure<'a> {
    probe: RulingProbe<'a>,
    ruling: [Option<Measured>; SAMPLES],
    strip: [Option<Measured>; STRIP_POINTS],
    cos: f64,
}

/// The [`Range`] of each ruling of loop `li` (`None` for one that cannot
/// move): its own samples, and its strips to both neighbours along the
/// layer's planes. With `confirm`, each range's two extremes are
/// confirmed ([`RulingProbe::confirm`]: a far local minimum of the
/// distance would move the ruling by what is no error); an extreme that
/// its confirmation brings nearer the surface gives way to the next.
fn loop_ranges(
    sectioner: &Sectioner<'_>,
    r: &LayerRulings,
    li: usize,
    confirm: bool,
) -> Vec<Option<Range>> {
    let n = r.loops[li].len();
    let mut measures: Vec<Option<RulingMeasure<'_>>> = (0..n)
        .map(|k| {
            let g = &r.loops[li][k];
            let cos = LayerRulings::shift_direction(g).dot(g.normal);
            if !(cos > MIN_SHIFT_COSINE) {
                return None;
            }
            let probe = RulingProbe::new(sectioner, r, li, k, true)?;
            let ruling = probe.ruling_measured();
            ruling.iter().any(Option::is_some).then(|| RulingMeasure {
                strip: probe.strip_measured(),
                ruling,
                probe,
                cos,
            })
        })
        .collect();
    // What bounds ruling `k`: its own distances, its strip's and the
    // previous ruling's strip's, as (owner, on its strip).
    let around = |k: usize| {
        let prev = (n > 1).then(|| ((k + n - 1) % n, true));
        [Some((k, false)), Some((k, true)), prev]
            .into_iter()
            .flatten()
    };
    // The most outside (`sign` 1) or inside (-1) of them, as (owner, on
    // its strip, slot).
    let extreme = |measures: &[Option<RulingMeasure<'_>>], k: usize, sign: f64| {
        let mut most: Option<(f64, (usize, bool, usize))> = None;
        for (owner, on_strip) in around(k) {
            let Some(m) = &measures[owner] else { continue };
            let values: &[Option<Measured>] = if on_strip { &m.strip } else { &m.ruling };
            for (slot, v) in values.iter().enumerate() {
                if let Some(v) = v {
                    if most.is_none_or(|(best, _)| sign * v.d > best) {
                        most = Some((sign * v.d, (owner, on_strip, slot)));
                    }
                }
            }
        }
        most.map(|(_, at)| at)
    };
    let mut ranges = vec![None; n];
    // (A confirmation for one ruling can change a neighbour's range: the
    // sweep repeats until none is needed.)
    let mut sweep = true;
    while sweep {
        sweep = false;
        for k in 0..n {
            let Some(cos) = measures[k].as_ref().map(|m| m.cos) else {
                continue;
            };
            // (`None` only where nothing is measured, which a ruling
            // kept is not.)
            let mut side = |sign: f64| loop {
                let (owner, on_strip, slot) = extreme(&measures, k, sign)?;
                let m = measures[owner].as_mut()?;
                let values: &mut [Option<Measured>] = if on_strip {
                    &mut m.strip
                } else {
                    &mut m.ruling
                };
                let v = values[slot].as_mut()?;
                if !confirm || v.confirmed {
                    return Some(v.d);
                }
                m.probe.confirm(v);
                sweep = true;
            };
            ranges[k] = side(1.0)
                .zip(side(-1.0))
                .map(|(hi, lo)| Range { lo, hi, cos });
        }
        sweep &= confirm;
    }
    ranges
}

/// Finds neighbouring rulings of `r` that cross between the layer's
/// planes (the horizontal step from one to the next turns round between
/// the bottom and the top: the ruled strip would fold over and the cutter
/// run backwards), and resolves each by merging the two: the one that is no
/// vertex of the section (crease, junction) is dropped, else the later, and
/// the test repeats with the new neighbours. Returns where each was.
/// Steps shorter than `min_step` (mm) at either plane are no crossing: the
/// rulings meet there (a cone's apex).
pub fn resolve_crossings(r: &mut LayerRulings, min_step: f64) -> Vec<RulingAt> {
    let mut found = Vec::new();
    for li in 0..r.loops.len() {
        let n = r.loops[li].len();
        if n == 0 {
            continue;
        }
        // The loop's rulings as a ring of their indices, unlinked as they
        // are merged away and dropped together at the end (dropping each
        // at once moved every later one: 1.4% of the instructions of
        // `bearing.iges`'s guaranteed plan). The walk is as along the
        // shrinking list: `k` goes forward, and back by one after a
        // ruling is dropped for the one after it.
        let mut ring = Ring::new(n);
        let mut left = n;
        let mut k = 0;
        // (The next ruling's ends, kept for the step after where nothing
        // was removed.)
        let mut next: Option<(usize, Option<(DVec3, DVec3)>)> = None;
        while left > 3 {
            let kn = ring.after(k);
            // (The last ruling's step forward ends the walk: the ring's
            // order is the indices'.)
            let forward = (kn > k).then_some(kn);
            let here = match next.take() {
                Some((at, ends)) if at == k => ends,
                _ => r.ends(li, k),
            };
            let there = r.ends(li, kn);
            next = Some((kn, there));
            let (Some((b0, t0)), Some((b1, t1))) = (here, there) else {
                match forward {
                    Some(f) => k = f,
                    None => break,
                }
                continue;
            };
            let (db, dt) = ((b1 - b0).truncate(), (t1 - t0).truncate());
            if db.length() <= min_step || dt.length() <= min_step || !(db.dot(dt) < 0.0) {
                match forward {
                    Some(f) => k = f,
                    None => break,
                }
                continue;
            }
            // Where the two cross (nearest): the middle of the four ends;
            // `point` is the later one's place in the loop as it is now.
            let place = ring.place(kn);
            found.push(RulingAt {
                contour_loop: li,
                point: place,
                xyz: (0.25 * (b0 + b1 + t0 + t1)).to_array(),
            });
            // A crease or a junction is a vertex of the section: it stays,
            // and its neighbour goes (then the one before is tested
            // against it); else the later of the two goes.
            let vertex = |g: &crate::contour::PointGeometry| g.crease || g.at.junction;
            let drop_first = vertex(&r.loops[li][kn]) && !vertex(&r.loops[li][k]);
            next = None;
            if drop_first {
                // (The first ruling dropped: the walk goes on from the
                // new first.)
                let back = if ring.before(k) < k {
                    ring.before(k)
                } else {
                    kn
                };
                ring.drop(k);
                k = back;
            } else {
                ring.drop(kn);
            }
            left -= 1;
        }
        ring.keep(&mut r.loops[li]);
        ring.keep(&mut r.by_cusp[li]);
        ring.keep(&mut r.shift[li]);
    }
    found
}

/// A loop of `n` rulings as a ring of their indices, from which merged
/// rulings are unlinked; its links are made at the first drop (most loops
/// have no crossing).
struct Ring {
    n: usize,
    /// Whether each ruling is still there, and each one's neighbours
    /// before and after it.
    links: Option<(Vec<bool>, Vec<usize>, Vec<usize>)>,
}

impl Ring {
    fn new(n: usize) -> Self {
        Self { n, links: None }
    }

    /// The ruling after `i`.
    fn after(&self, i: usize) -> usize {
        self.links.as_ref().map_or((i + 1) % self.n, |l| l.2[i])
    }

    /// The ruling before `i`.
    fn before(&self, i: usize) -> usize {
        self.links
            .as_ref()
            .map_or((i + self.n - 1) % self.n, |l| l.1[i])
    }

    /// Ruling `i`'s place in the loop as it is now.
    fn place(&self, i: usize) -> usize {
        self.links
            .as_ref()
            .map_or(i, |l| l.0[..i].iter().filter(|&&a| a).count())
    }

    /// Takes ruling `i` out.
    fn drop(&mut self, i: usize) {
        let n = self.n;
        let (alive, before, after) = self.links.get_or_insert_with(|| {
            (
                vec![true; n],
                (0..n).map(|i| (i + n - 1) % n).collect(),
                (0..n).map(|i| (i + 1) % n).collect(),
            )
        });
        alive[i] = false;
        let (b, a) = (before[i], after[i]);
        after[b] = a;
        before[a] = b;
    }

    /// Keeps the items of `v` (one a ruling) whose rulings are still
    /// there, in order.
    fn keep<T>(&self, v: &mut Vec<T>) {
        if let Some((alive, _, _)) = &self.links {
            let mut i = 0;
            v.retain(|_| {
                i += 1;
                alive[i - 1]
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corrections_reach_their_targets() {
        // A concave ruling (inside by up to 0.3) and a convex one.
        let (concave, convex) = ((-0.3, 0.0), (0.0, 0.2));
        let c = |p: Placement, (lo, hi): (f64, f64)| p.correction(lo, hi);
        assert_eq!(c(Placement::Outtol, concave), 0.3);
        assert_eq!(c(Placement::Outtol, convex), 0.0);
        assert_eq!(c(Placement::Intol, convex), -0.2);
        assert_eq!(c(Placement::Intol, concave), 0.0);
        assert_eq!(c(Placement::Minerr, concave), 0.15);
        assert_eq!(c(Placement::Minerr, convex), -0.1);
        assert_eq!(c(Placement::Mid, convex), 0.0);
    }
}
