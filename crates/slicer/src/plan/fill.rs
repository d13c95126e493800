//! Filling the gap between two layer boundaries with sheets: exactly where
//! a combination exists (the fewest layers for a short gap, the greedy
//! choice otherwise), a layer made to measure where none does.

use std::sync::atomic::{AtomicBool, Ordering};

use super::*;

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// Which gap lengths (in quanta) sums of sheet thicknesses reach exactly:
/// multiples of the sheets' greatest common divisor `g`; in units of `g`,
/// every length from Schur's bound `(a_min - 1)(a_max - 1)` on (the
/// Frobenius number is below it), and below it as a table of sums says.
struct FillTable {
    /// The greatest common divisor of the sheets (quanta).
    g: u64,
    /// Lengths (in units of `g`) from which on every one is reached.
    bound: u64,
    /// Below `bound` (and the longest gap asked for): reached or not.
    table: Vec<bool>,
}

impl FillTable {
    /// The table for sheets `stock` (quanta, none zero) and gaps up to
    /// `max` quanta.
    pub(super) fn new(stock: &[u64], max: u64) -> Self {
        let g = stock.iter().fold(0, |x, &y| gcd(x, y)).max(1);
        let units: Vec<u64> = stock.iter().map(|&t| t / g).filter(|&t| t > 0).collect();
        let (lo, hi) = units
            .iter()
            .fold((u64::MAX, 0), |(a, b), &t| (a.min(t), b.max(t)));
        let bound = if units.is_empty() {
            u64::MAX
        } else {
            (lo - 1).saturating_mul(hi - 1)
        };
        let n = bound.min(max / g) as usize + 1;
        let mut table = vec![false; n];
        table[0] = true;
        for i in 1..n {
            table[i] = units
                .iter()
                .any(|&t| t as usize <= i && table[i - t as usize]);
        }
        Self { g, bound, table }
    }

    /// Whether sheets sum to exactly `q` quanta.
    pub(super) fn reaches(&self, q: u64) -> bool {
        if !q.is_multiple_of(self.g) {
            return false;
        }
        let k = q / self.g;
        k >= self.bound || self.table.get(k as usize).copied().unwrap_or(false)
    }
}

/// Layers judged by the fill searches of one gap, by bottom (quanta from
/// the gap's start) and sheet.
pub(super) type JudgeMemo = std::collections::HashMap<(u64, usize), Judged>;

impl Planner<'_, '_> {
    /// The fewest layers, each within the tolerance, that fill `[a, b]`
    /// exactly (breadth-first over the lattice of sheet sums); `None` when
    /// the gap is too long for this search or no such fill exists.
    ///
    /// `memo` keeps the layers judged, by their bottom (in quanta from
    /// where the gap being filled starts, `a` being `from_q` of them up)
    /// and sheet, for the searches of one gap.
    pub(super) fn fill_gap_optimal(
        &self,
        (a, from_q): (f64, u64),
        gap_q: u64,
        quanta: &[u64],
        memo: &mut JudgeMemo,
    ) -> Result<Option<Vec<FillStep>>, PlanError> {
        let g = quanta.iter().fold(gap_q, |x, &y| gcd(x, y)).max(1);
        if !gap_q.is_multiple_of(g) || gap_q / g > DP_MAX_STATES {
            return Ok(None);
        }
        let n = (gap_q / g) as usize;
        // A layer that leaves a rest no sheets fill exactly is on no fill,
        // so it is not judged.
        let fillable = FillTable::new(quanta, gap_q);
        let mut prev: Vec<Option<(usize, usize, Judged)>> = vec![None; n + 1];
        let mut seen = vec![false; n + 1];
        seen[0] = true;
        let mut frontier = vec![0usize];
        while !frontier.is_empty() && !seen[n] {
            let mut next = Vec::new();
            for &st in &frontier {
                let z = a + (st as u64 * g) as f64 * FILL_QUANTUM;
                for (i, &q) in quanta.iter().enumerate() {
                    let to = st + (q / g) as usize;
                    if to > n || seen[to] || !fillable.reaches((n - to) as u64 * g) {
                        continue;
                    }
                    let j = self.judge_kept(z, (from_q + st as u64 * g, i), memo)?;
                    if j.error <= self.allowed(&j) {
                        seen[to] = true;
                        prev[to] = Some((st, i, j));
                        next.push(to);
                    }
                }
            }
            frontier = next;
        }
        if !seen[n] {
            return Ok(None);
        }
        let mut path = Vec::new();
        let mut at = n;
        while at > 0 {
            let Some((from, i, j)) = prev[at].take() else {
                return Ok(None);
            };
            path.push((i, at as u64 * g, j));
            at = from;
        }
        path.reverse();
        Ok(Some(path))
    }

    /// Sheet `i` judged (screened) from `z`, `q` quanta up from where the
    /// gap being filled starts, or as `memo` keeps it from an earlier
    /// search of the gap.
    fn judge_kept(
        &self,
        z: f64,
        (q, i): (u64, usize),
        memo: &mut JudgeMemo,
    ) -> Result<Judged, PlanError> {
        if let Some(j) = memo.get(&(q, i)) {
            return Ok(j.clone());
        }
        let j = self.judge(z, self.settings.stock.sheets()[i].thickness, true)?;
        memo.insert((q, i), j.clone());
        Ok(j)
    }

    /// A fill, each layer within the tolerance, of the end of a gap that
    /// starts at `a` and is `end_q` quanta long, from the bottom of one of
    /// the last [`REFILL_LAYERS`] layers of `laid`: how many of `laid` to
    /// keep, and the steps (sheet, quanta from `a`, judgement); `None`
    /// where no such fill is found.
    pub(super) fn refill_tail(
        &self,
        laid: &[Layer],
        a: f64,
        end_q: u64,
        quanta: &[u64],
        depth: usize,
        memo: &mut JudgeMemo,
    ) -> Result<Option<(usize, Vec<FillStep>)>, PlanError> {
        for keep in (laid.len().saturating_sub(depth)..laid.len()).rev() {
            let from = laid[keep].z_bottom;
            let from_q = ((from - a) / FILL_QUANTUM).round() as u64;
            if from_q >= end_q {
                continue;
            }
            if let Some(path) =
                self.fill_gap_optimal((from, from_q), end_q - from_q, quanta, memo)?
            {
                let path = path
                    .into_iter()
                    .map(|(i, q, j)| (i, q + from_q, j))
                    .collect();
                return Ok(Some((keep, path)));
            }
        }
        Ok(None)
    }

    /// Replaces the layers of `out` from `keep` on by the stock layers of
    /// a refill (`refill_tail`) of the gap from `a`, `at` turning quanta
    /// into heights.
    fn lay_tail(
        &self,
        out: &mut Vec<Layer>,
        a: f64,
        (keep, tail): (usize, Vec<FillStep>),
        at: &dyn Fn(u64) -> f64,
    ) {
        out.truncate(keep);
        let mut zt = out.last().map_or(a, |l| l.z_top);
        for (i, q, j) in tail {
            let z1 = at(q);
            out.push(self.stock_layer(zt, z1, i, LimitedBy::Fill, &j));
            zt = z1;
        }
    }

    /// Layers filling the gap `[a, b]` between two forced boundaries.
    pub(super) fn fill_gap(
        &self,
        a: f64,
        b: f64,
        top_of_part: bool,
        warnings: &mut Vec<String>,
    ) -> Result<Vec<Layer>, PlanError> {
        let sheets = self.settings.stock.sheets();
        let quanta: Vec<u64> = sheets
            .iter()
            .map(|s| (s.thickness / FILL_QUANTUM).round().max(1.0) as u64)
            .collect();
        let thickest = sheets.iter().map(|s| s.thickness).fold(0.0, f64::max);
        let gap_q = ((b - a) / FILL_QUANTUM).round() as u64;
        let at = |q: u64| {
            if q >= gap_q {
                b
            } else {
                a + q as f64 * FILL_QUANTUM
            }
        };
        let mut out = Vec::new();
        let fillable = FillTable::new(&quanta, gap_q);
        if !fillable.reaches(gap_q) {
            warnings.push(format!(
                "z {a:.4}..{b:.4} mm: no combination of sheets fills this {:.4} mm gap exactly",
                b - a
            ));
        }
        // At the part's top, where not even the thinnest sheet makes the
        // last layer within the tolerance (a summit, a flat top), those
        // layers are the thinnest sheet, from the top down, and the rest
        // is filled below them: left to the fill from below, the last
        // layer would be whatever sheet the rest leaves room for.
        let thinnest = (0..sheets.len()).min_by_key(|&i| quanta[i]);
        let mut top_layers = Vec::new();
        let mut end_q = gap_q;
        while let Some(i) = thinnest.filter(|_| top_of_part) {
            let q = quanta[i];
            if end_q <= q || !fillable.reaches(end_q - q) {
                break;
            }
            let (z0, z1) = (at(end_q - q), at(end_q));
            // (Judged whole at once: such a layer is mostly over, and is
            // then reported with all its values.)
            let j = self.judge(z0, z1 - z0, false)?;
            if j.error <= self.allowed(&j) {
                break;
            }
            top_layers.push(self.stock_layer(z0, z1, i, LimitedBy::ThinnestSheet, &j));
            end_q -= q;
        }
        let end_z = at(end_q);
        let mut memo = JudgeMemo::new();
        if let Some(path) = self.fill_gap_optimal((a, 0), end_q, &quanta, &mut memo)? {
            let mut z = a;
            for (i, q, j) in path {
                let z1 = at(q);
                out.push(self.stock_layer(z, z1, i, LimitedBy::Fill, &j));
                z = z1;
            }
            out.extend(top_layers.into_iter().rev());
            return Ok(out);
        }
        let mut z = a;
        let mut used_q: u64 = 0;
        while end_q > used_q {
            let rem_q = end_q - used_q;
            // Sheets that fit and, where the rest can be filled exactly,
            // leave a rest that can.
            let exact = fillable.reaches(rem_q);
            let fits: Vec<usize> = (0..sheets.len())
                .filter(|&i| quanta[i] <= rem_q && (!exact || fillable.reaches(rem_q - quanta[i])))
                .collect();
            if fits.is_empty() {
                // Less than the thinnest sheet is left: the last layer of
                // the gap is made to measure (or the whole gap, if it is
                // thinner than any sheet).
                let mut z0 = out.last().map_or(z, |l| l.z_bottom);
                let mut j = self.judge(z0, end_z - z0, false)?;
                // Over the tolerance, such a layer gives way to stock
                // sheets within it: the last layers laid and the rest
                // refilled, looking further back than where no sheet fits
                // (a 0.3 mm layer under a pole, 0.016 mm off at 0.01, where
                // nine 0.2 mm sheets after a 0.5 mm one are all within).
                if j.error > self.allowed(&j) {
                    if let Some(tail) =
                        self.refill_tail(&out, a, end_q, &quanta, CUSTOM_REFILL_LAYERS, &mut memo)?
                    {
                        self.lay_tail(&mut out, a, tail, &at);
                        break;
                    }
                    // Else the rest alone is made to measure, the last
                    // layer kept as laid, where the rest is within the
                    // tolerance (UKI60998's 0.2289 mm gap under the merge
                    // at z = -22.071: one layer read 0.159 mm at 0.1, a
                    // 0.2 mm sheet and the 0.0289 mm rest 0.053 and 0.029).
                    if z0 < z {
                        let rest = self.judge(z, end_z - z, false)?;
                        if rest.error <= self.allowed(&rest) {
                            (z0, j) = (z, rest);
                        }
                    }
                }
                if z0 < z {
                    out.pop();
                }
                let t = end_z - z0;
                let from = self.cut_from(t);
                // (Named by the error that judged it.)
                let by = self.settings.judging_error();
                warnings.push(format!(
                    "z {z0:.4}..{end_z:.4} mm: this layer needs a sheet made to {t:.4} mm{} ({by} error {})",
                    from.as_ref().map_or(String::new(), |f| format!(", cut from {f}")),
                    fmt_err(j.error)
                ));
                out.push(self.layer(z0, end_z, from, LimitedBy::Custom, &j));
                break;
            }
            let (chosen, rejected_fit) = self.thickest_within(z, used_q, &fits, &mut memo)?;
            let (i, j, lim) = match chosen {
                Some((i, j)) => {
                    let lim = if rejected_fit {
                        LimitedBy::Tolerance
                    } else if sheets[i].thickness >= thickest {
                        LimitedBy::ThickestSheet
                    } else if top_of_part {
                        LimitedBy::Top
                    } else {
                        LimitedBy::Join
                    };
                    (i, j, lim)
                }
                None => {
                    // The sheets laid so far may leave a rest no sheet
                    // makes within the tolerance where other sheets below
                    // would not (two thin sheets cannot make an odd rest):
                    // the last few layers and the rest are refilled by the
                    // fewest-layers search where it finds a fill.
                    if let Some(tail) =
                        self.refill_tail(&out, a, end_q, &quanta, REFILL_LAYERS, &mut memo)?
                    {
                        self.lay_tail(&mut out, a, tail, &at);
                        used_q = end_q;
                        continue;
                    }
                    // A thinner sheet than those that leave a fillable
                    // rest, within the tolerance, is taken before a layer
                    // over it (the rest then ends in a sheet made to
                    // measure).
                    let thinnest = (0..sheets.len()).rfind(|&i| quanta[i] <= rem_q);
                    if let Some(i) = thinnest.filter(|i| !fits.contains(i)) {
                        let j = self.judge(z, sheets[i].thickness, true)?;
                        if j.error <= self.allowed(&j) {
                            used_q += quanta[i];
                            let z1 = at(used_q);
                            out.push(self.stock_layer(z, z1, i, LimitedBy::Tolerance, &j));
                            z = z1;
                            continue;
                        }
                    }
                    let i = thinnest.unwrap_or(*fits.last().unwrap_or(&0));
                    let j = self.judge(z, sheets[i].thickness, false)?;
                    // Judged by its exact error, such a layer is split at a
                    // vertex inside it where the part below is nearer the
                    // tolerance (a sheet made to measure).
                    if let Some((q, js)) = self.split_at_vertex(z, a, sheets[i].thickness, &j)? {
                        used_q = q.clamp(used_q + 1, end_q);
                        let z1 = at(used_q);
                        let from = self.cut_from(z1 - z);
                        warnings.push(format!(
                            "z {z:.4}..{z1:.4} mm: split at a vertex inside the thinnest sheet: this layer needs a sheet made to {:.4} mm{} (exact error {})",
                            z1 - z,
                            from.as_ref().map_or(String::new(), |f| format!(", cut from {f}")),
                            fmt_err(js.error)
                        ));
                        out.push(self.layer(z, z1, from, LimitedBy::Custom, &js));
                        z = z1;
                        continue;
                    }
                    (i, j, LimitedBy::ThinnestSheet)
                }
            };
            // Heights come from whole quanta so the gap closes exactly at b.
            used_q += quanta[i];
            let z1 = at(used_q);
            out.push(self.stock_layer(z, z1, i, lim, &j));
            z = z1;
        }
        out.extend(top_layers.into_iter().rev());
        Ok(out)
    }

    /// The first of the sheets `fits` (thickest first) that makes the
    /// layer from `z` (`q` quanta up the gap) within the tolerance, with
    /// whether any before it was rejected. Once [`SPECULATE_AFTER`] are
    /// rejected, the sheets are judged two at a time: the second on another worker
    /// thread while the first is, where one is idle (the plan's last
    /// gaps, a part whose every candidate is measured whole: the hammer's
    /// top), and after it on this one only where the first is rejected;
    /// so the answer is that of judging them in turn. (Kept in `memo` for
    /// a refill of the gap's end, which judges the same layers again.)
    fn thickest_within(
        &self,
        z: f64,
        q: u64,
        fits: &[usize],
        memo: &mut JudgeMemo,
    ) -> Result<(Option<(usize, Judged)>, bool), PlanError> {
        let sheets = self.settings.stock.sheets();
        let within = |j: &Judged| j.error <= self.allowed(j);
        let mut rejected = false;
        let mut rejections = 0;
        // Once the exact lower bound has passed a sheet that the measure of
        // the layer then rejects, the thinner sheets are measured without
        // it: their errors lie where it missed that one's (the hammer's
        // faces that meet with gaps, where it passed 29 thousand of the
        // 43 thousand sheets it measured, 27 thousand of them over).
        let mut bound = true;
        for pair in fits.chunks(2) {
            let (first, second) = (pair[0], pair.get(1).copied());
            let kept_first = memo.get(&(q, first)).cloned();
            if let Some(a) = kept_first.as_ref().filter(|a| within(a)) {
                return Ok((Some((first, a.clone())), rejected));
            }
            let kept_second = second.and_then(|i| memo.get(&(q, i)).cloned());
            let passed = AtomicBool::new(false);
            let judge = |i: usize| self.judge_bounded(z, sheets[i].thickness, true, bound);
            let judge_first = || {
                let a = kept_first.map_or_else(|| judge(first), Ok);
                if a.as_ref().is_ok_and(within) {
                    passed.store(true, Ordering::Relaxed);
                }
                a
            };
            let judge_second = || match (second, kept_second) {
                (None, _) => None,
                (Some(_), Some(b)) => Some(Ok(b)),
                (Some(_), None) if passed.load(Ordering::Relaxed) => None,
                (Some(i), None) => Some(judge(i)),
            };
            // (Only once two sheets of this layer are rejected: where the
            // first is within, a second judged beside it is work lost,
            // and the pair waits for it.)
            let (a, b) = if rejections >= SPECULATE_AFTER {
                rayon::join(judge_first, judge_second)
            } else {
                let a = judge_first();
                (a, judge_second())
            };
            let a = a?;
            memo.insert((q, first), a.clone());
            if within(&a) {
                return Ok((Some((first, a)), rejected));
            }
            rejected = true;
            rejections += 1;
            bound &= !a.bound_missed;
            if let (Some(i), Some(b)) = (second, b) {
                rejections += 1;
                let b = b?;
                bound &= !b.bound_missed;
                memo.insert((q, i), b.clone());
                if within(&b) {
                    return Ok((Some((i, b)), rejected));
                }
            }
        }
        Ok((None, rejected))
    }

    /// The thinnest sheet a layer `t` thick can be cut from.
    pub(super) fn cut_from(&self, t: f64) -> Option<String> {
        self.settings
            .stock
            .sheets()
            .iter()
            .rev()
            .find(|s| s.thickness >= t)
            .map(|s| s.name.clone())
    }

    /// For a layer from `z` (in a gap from `a`) that not even the
    /// thinnest sheet, `t`, makes within the tolerance by its exact error
    /// (`j`): the lowest vertex height strictly inside it
    /// ([`Self::inner_vertices`]) as a count of fill quanta from `a`, with
    /// the layer up to it judged, where that layer's error is below `j`'s.
    pub(super) fn split_at_vertex(
        &self,
        z: f64,
        a: f64,
        t: f64,
        j: &Judged,
    ) -> Result<Option<(u64, Judged)>, PlanError> {
        if self.settings.inflection != Inflection::Exact || j.error <= self.allowed(j) {
            return Ok(None);
        }
        let floor = crate::stock::MIN_SHEET.max(FILL_QUANTUM);
        let Some(h) = self
            .inner_vertices
            .iter()
            .copied()
            .filter(|&h| h - z >= floor && z + t - h >= floor)
            .min_by(f64::total_cmp)
        else {
            return Ok(None);
        };
        let q = ((h - a) / FILL_QUANTUM).round() as u64;
        let z1 = a + q as f64 * FILL_QUANTUM;
        let js = self.judge(z, z1 - z, false)?;
        Ok((js.error < j.error).then_some((q, js)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sums of sheets by brute force: every length up to `max`.
    pub(super) fn reached(stock: &[u64], max: u64) -> Vec<bool> {
        let mut ok = vec![false; max as usize + 1];
        ok[0] = true;
        for i in 1..ok.len() {
            ok[i] = stock.iter().any(|&t| t as usize <= i && ok[i - t as usize]);
        }
        ok
    }

    /// The table with Schur's bound reaches exactly the lengths the sums
    /// of sheets reach, past the bound too (sheets with a common divisor,
    /// one sheet, coprime sheets, the default stock in micrometres).
    #[test]
    pub(super) fn the_fill_table_reaches_what_sums_of_sheets_reach() {
        for stock in [
            vec![200, 500, 1000, 2000, 5000, 10000],
            vec![7, 11],
            vec![6, 10, 15],
            vec![4],
            vec![1, 9],
            vec![12, 18, 30],
        ] {
            let max = 4 * stock.iter().max().unwrap() * stock.iter().min().unwrap() + 37;
            let want = reached(&stock, max);
            let table = FillTable::new(&stock, max);
            for (q, &w) in want.iter().enumerate() {
                assert_eq!(table.reaches(q as u64), w, "{stock:?}: {q}");
            }
            // A table for a short gap answers the same.
            let short = FillTable::new(&stock, max / 3);
            for (q, &w) in want.iter().enumerate().take(max as usize / 3 + 1) {
                assert_eq!(short.reaches(q as u64), w, "{stock:?}: {q} (short)");
            }
        }
    }
}
