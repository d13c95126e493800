//! A layer's exact error as it will be cut: the layer planes where it
//! is measured, the exact sections there (kept for the next candidates),
//! and the verification of a whole plan.

use super::*;

impl Planner<'_, '_> {
    /// How far inside a layer `t` thick, from its plane `z` where the part
    /// is horizontal (`inward` +1 for its bottom, -1 for its top), its
    /// exact section is taken: [`INSIDE_STEP`] of it, the limit of the
    /// section as the plane nears `z`; but where the plane there runs
    /// along a face's trimming edge ([`Sectioner::runs_along_trimmed_edge`]:
    /// a wall trimmed at a step's height, whose strip along the edge the
    /// inside test keeps a hair on the side where the part has no wall),
    /// [`INSIDE_BANDS`] times the band within which a trimming edge's side
    /// is uncertain, at most [`INSIDE_MAX_SHARE`] of the layer. (Deeper
    /// everywhere, the section a hair from a flat that a fillet meets
    /// tangentially would move as the square root of the hair.) And where
    /// the section a hair inside does not close (within the model's own
    /// accuracy of a horizontal face, whose edges meet its neighbours'
    /// with gaps wider than the join tolerance: the 0.1 mm `bearing.iges`,
    /// 1.3e-4 mm gaps against a join tolerance of 1.6e-5, is open up to
    /// 3e-4 mm above its base), the nearest depth, by
    /// [`INSIDE_DECADE`]s, at most [`INSIDE_MAX_SHARE`] of the layer,
    /// where it closes (none: the hair, and the layer's exact error is
    /// unbounded there). Likewise where the section a hair inside closes
    /// but has fewer or more loops than the part has between this plane
    /// and the next critical height (loops born along a horizontal edge
    /// are, a hair above it, thinner than the tracer resolves): the
    /// nearest depth by decades where it has them, else as before.
    pub fn inside_hair(&self, z: f64, inward: f64, t: f64) -> f64 {
        let key = [z, inward, t];
        if let Some(h) = self
            .hairs
            .lock()
            .ok()
            .and_then(|k| k.iter().find(|(at, _)| *at == key).map(|k| k.1))
        {
            return h;
        }
        let hair = INSIDE_STEP * t;
        let most = INSIDE_MAX_SHARE * t;
        let deep = (INSIDE_BANDS * self.sectioner.boundary_band()).min(most);
        // (The plane itself is looked at: the strip the inside test keeps
        // is as wide as the band where a point counts as on the edge,
        // which may be narrower than the polygons' tolerance.)
        let near = if hair < deep && self.sectioner.runs_along_trimmed_edge(z + inward * hair) {
            deep
        } else {
            hair
        };
        // The loops the part has just inside the layer (those of the gap
        // between critical heights that the plane bounds), where known.
        let generic = self
            .gap_loops
            .iter()
            .find(|g| {
                let bound = if inward > 0.0 { g.0 } else { g.1 };
                (bound - z).abs() <= BOUNDARY_MERGE
            })
            .and_then(|g| g.2);
        // Whether the section `d` inside closes, and whether it has those
        // loops (a loop born along a horizontal edge is thinner a hair
        // above it than the tracer resolves: the hammer's 4 m edge at
        // z = 22655.628, whose two new loops the tracer sees 2e-5 mm
        // above it, not 2e-6).
        let look = |d: f64| {
            let sec = self.sectioner.trace(z + inward * d, false);
            let closed = sec.open_pieces.is_empty();
            (
                closed,
                closed && generic.is_none_or(|n| n == sec.loops.len()),
            )
        };
        let (closed, whole) = look(near);
        let mut h = near;
        if !whole {
            // The nearest depth, by decades, where the section has the
            // part's loops; else where it closes; else the hair.
            let mut first_closed = closed.then_some(near);
            loop {
                h *= INSIDE_DECADE;
                if h > most {
                    h = first_closed.unwrap_or(near);
                    break;
                }
                let (closed, whole) = look(h);
                if whole {
                    break;
                }
                if closed && first_closed.is_none() {
                    first_closed = Some(h);
                }
            }
        }
        if let Ok(mut k) = self.hairs.lock() {
            k.push((key, h));
        }
        h
    }

    /// A layer plane of `[z0, z0 + t]` where the exact section is taken:
    /// the plane itself (at a summit's or hollow's plane, at the summit's
    /// own height, where the section holds the summit point), or a hair
    /// inside the layer where the part is horizontal there otherwise (a
    /// horizontal face or a saddle has no one curve of section at its own
    /// height: [`Self::inside_hair`]).
    pub fn measured_plane(&self, z: f64, z0: f64, t: f64) -> f64 {
        if let Some(plane) = self
            .summits
            .iter()
            .find(|p| (p.z - z).abs() <= BOUNDARY_MERGE)
        {
            return plane.z;
        }
        let flat = self
            .flat_heights
            .iter()
            .any(|&h| (h - z).abs() <= BOUNDARY_MERGE);
        if !flat {
            z
        } else {
            let inward = if z <= z0 + 0.5 * t { 1.0 } else { -1.0 };
            z + inward * self.inside_hair(z, inward, t)
        }
    }

    /// The exact errors of the layer `[z0, z0 + t]` whose contour at
    /// mid-height is `pts` (`per_loop` points per loop), and where
    /// neighbouring rulings crossed (merged, as `cut` merges them).
    pub(super) fn exact_of(
        &self,
        z0: f64,
        t: f64,
        pts: &[PointGeometry],
        per_loop: &[usize],
        limit: f64,
        scope: Scope,
    ) -> (ExactError, Vec<RulingAt>) {
        let (rulings, crossings) = self.measured_rulings_of(z0, t, pts, per_loop);
        let (zb, zt) = (rulings.z_bottom, rulings.z_top);
        let bottom = self.plane_section(zb);
        let e = exact_error_with(
            self.sectioner,
            &rulings,
            &bottom,
            || self.plane_section(zt),
            limit,
            limit.min(self.settings.tolerance),
            scope,
        );
        (e, crossings)
    }

    /// The exact section at a layer plane, kept for the next candidates
    /// ([`PLANE_SECTIONS_KEPT`], [`PLANE_SECTIONS_BYTES`]; the least
    /// recently used gives way first).
    pub(super) fn plane_section(&self, z: f64) -> std::sync::Arc<PlaneSection> {
        if let Some(s) = self.plane_sections.get(&z) {
            return s;
        }
        // At a summit's own height the section holds the summit point (a
        // loop shrunk to it), which no tracing finds: the plane is traced
        // a hair beyond the summit (where nothing of it is left) and the
        // point added.
        let section = match self.summits.iter().find(|p| p.z == z) {
            Some(plane) => {
                let mut section = self.sectioner.trace_beside(z, plane.side, true);
                section
                    .loops
                    .extend(plane.points.iter().map(|&p| SectionLoop {
                        points: vec![p],
                        outer: true,
                        length: 0.0,
                        area: 0.0,
                    }));
                section
            }
            None => self.sectioner.trace(z, true),
        };
        let s = std::sync::Arc::new(PlaneSection::new(section));
        self.plane_sections.put(z, s.clone(), s.heap_bytes());
        s
    }

    /// The exact errors of the layer `[z0, z0 + t]`, on the rulings the
    /// cutter follows (the contour at mid-height traced to the chord
    /// tolerance, or the user's points), and the plan's measure of them.
    pub fn exact_layer(&self, z0: f64, t: f64) -> Result<(ExactError, f64), PlanError> {
        let (e, _) = self.exact_layer_within(z0, t, f64::INFINITY)?;
        Ok((e, e.judged))
    }

    /// The rulings of the layer `[z0, z0 + t]` as [`Self::exact_layer`]
    /// measures them: on the planes it is measured at
    /// ([`Self::measured_plane`]), crossing neighbours merged.
    pub fn measured_rulings(&self, z0: f64, t: f64) -> Result<LayerRulings, PlanError> {
        let refined = self.settings.points.is_none();
        let c = self.contour_near_ends(z0 + 0.5 * t, refined)?;
        Ok(self.measured_rulings_of(z0, t, &c.points, &c.per_loop).0)
    }

    /// The rulings through `pts` (`per_loop` a loop) of the layer
    /// `[z0, z0 + t]` as they are measured, and where they crossed.
    fn measured_rulings_of(
        &self,
        z0: f64,
        t: f64,
        pts: &[PointGeometry],
        per_loop: &[usize],
    ) -> (LayerRulings, Vec<RulingAt>) {
        let (zb, zt) = (
            self.measured_plane(z0, z0, t),
            self.measured_plane(z0 + t, z0, t),
        );
        // Judged as it will be cut: crossing neighbours merged between the
        // layer's own planes (as `cut` merges them), measured at (zb, zt).
        let mut rulings = self.rulings_of(z0, t, pts, per_loop, (zb, zt));
        (rulings.z_bottom, rulings.z_top) = (z0, z0 + t);
        let crossings = resolve_crossings(
            &mut rulings,
            CROSSING_MIN_STEP * self.sectioner.options().chord_tolerance,
        );
        (rulings.z_bottom, rulings.z_top) = (zb, zt);
        (rulings, crossings)
    }

    /// [`Self::exact_layer`], stopping once the error is over `limit`;
    /// with where the rulings crossed.
    pub(super) fn exact_layer_within(
        &self,
        z0: f64,
        t: f64,
        limit: f64,
    ) -> Result<(ExactError, Vec<RulingAt>), PlanError> {
        let refined = self.settings.points.is_none();
        let c = self.contour_near_ends(z0 + 0.5 * t, refined)?;
        Ok(self.exact_of(z0, t, &c.points, &c.per_loop, limit, Scope::Full))
    }

    /// Measures the exact error of every layer of `plan` as the paper
    /// places its rulings (touching at mid-height; in parallel) and fills
    /// its `actual_*` fields and the summary's.
    pub fn verify(&self, plan: &mut Plan) -> Result<(), PlanError> {
        let cut = self.cut(plan, Placement::Mid)?;
        self.verify_cut(plan, &cut);
        Ok(())
    }

    /// Every layer of `plan` as it will be cut (in parallel): its rulings
    /// moved to `placement` (measured between the planes the exact error
    /// is measured at), on the layer's own planes, crossing neighbours
    /// merged (and listed in the plan's layers).
    pub fn cut(&self, plan: &mut Plan, placement: Placement) -> Result<Vec<CutLayer>, PlanError> {
        use rayon::prelude::*;
        let cut: Vec<CutLayer> = plan
            .layers
            .par_iter()
            .map(|l| {
                let (z0, t) = (l.z_bottom, l.z_top - l.z_bottom);
                let c = self.contour_near_ends(z0 + 0.5 * t, self.settings.points.is_none())?;
                let measured = (
                    self.measured_plane(z0, z0, t),
                    self.measured_plane(z0 + t, z0, t),
                );
                let mut rulings = self.rulings_of(z0, t, &c.points, &c.per_loop, measured);
                let residual = place(self.sectioner, &mut rulings, placement);
                (rulings.z_bottom, rulings.z_top) = (l.z_bottom, l.z_top);
                let crossings = resolve_crossings(
                    &mut rulings,
                    CROSSING_MIN_STEP * self.sectioner.options().chord_tolerance,
                );
                Ok(CutLayer {
                    rulings,
                    measured,
                    crossings,
                    placement_residual: residual,
                })
            })
            .collect::<Result<_, PlanError>>()?;
        for (l, c) in plan.layers.iter_mut().zip(&cut) {
            l.crossings = c.crossings.clone();
        }
        Ok(cut)
    }

    /// Measures the exact error of every layer of `plan` on its rulings as
    /// cut (`cut`, from [`Self::cut`]; in parallel) and fills its
    /// `actual_*` fields and the summary's.
    pub fn verify_cut(&self, plan: &mut Plan, cut: &[CutLayer]) {
        use rayon::prelude::*;
        let results: Vec<ExactError> = cut
            .par_iter()
            .map(|c| {
                let mut r = c.rulings.clone();
                (r.z_bottom, r.z_top) = c.measured;
                let (bottom, top) = (self.plane_section(r.z_bottom), self.plane_section(r.z_top));
                exact_error(
                    self.sectioner,
                    &r,
                    &bottom,
                    &top,
                    f64::INFINITY,
                    self.settings.tolerance,
                    Scope::Full,
                )
            })
            .collect();
        for (l, e) in plan.layers.iter_mut().zip(results) {
            fill_actual(l, &e, e.judged, e.judged_at);
        }
        sum_up_actual(plan, self.settings.tolerance);
    }
}

/// The summary's exact-error totals from the layers' exact errors.
pub(super) fn sum_up_actual(plan: &mut Plan, tol: f64) {
    plan.summary.max_actual_error = plan
        .layers
        .iter()
        .map(|l| l.actual_error)
        .try_fold(0.0f64, |m, e| e.map(|e| m.max(e)));
    plan.summary.layers_over_tolerance_actual = Some(
        plan.layers
            .iter()
            .filter(|l| l.actual_error.is_none_or(|e| e > tol))
            .count(),
    );
}

/// Puts the exact errors `e` into layer `l`; `actual` is the plan's
/// measure's, largest at `at`.
pub(super) fn fill_actual(l: &mut Layer, e: &ExactError, actual: f64, at: Option<RulingAt>) {
    let finite = |x: f64| x.is_finite().then_some(x);
    l.actual_error = finite(actual);
    l.actual_inplane = finite(e.inplane);
    l.actual_cusp = finite(e.cusp);
    l.worst_at = at;
    l.actual_outside = finite(e.outside);
    l.actual_inside = finite(e.inside);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{SectionOptions, ThicknessDb};

    /// Runs `check` on a planner by the exact error at `tol` over the
    /// fixture `name` (`test` says it is skipped without the fixtures).
    fn with_exact_planner(test: &str, name: &str, tol: f64, check: impl FnOnce(&Planner<'_, '_>)) {
        let Some(dir) = trusurf_testkit::fixtures_or_skip(test) else {
            return;
        };
        let m = trusurf_iges::read_file(&dir.join(name)).unwrap();
        let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
        let mut settings = PlanSettings::new(tol, ThicknessDb::default_db());
        settings.inflection = Inflection::Exact;
        check(&Planner::new(&s, settings).unwrap());
    }

    /// The lower bound that rejects candidates cheaply (the rulings
    /// through the grid's crossings, measured against the surface before
    /// their top plane is traced) rejects no layer whose whole exact error
    /// is within the tolerance: on the twisted loft's upper part, every
    /// candidate sheet from 0.2 to 2 mm. (The 1 mm layer at z = 148.201 is
    /// 0.074 mm off; its lower bound read 3.59 mm at a ruling's top end,
    /// a far local minimum of the distance, until values that decide were
    /// confirmed by a search of every face.)
    #[test]
    fn the_lower_bound_rejects_no_layer_within_the_tolerance() {
        let tol = 0.1;
        with_exact_planner(
            "the_lower_bound_rejects_no_layer_within_the_tolerance",
            "twisted_loft_b128.igs",
            tol,
            |p| {
                let (mut compared, mut within) = (0, 0);
                for k in 0..=20 {
                    let z0 = 145.001 + 0.4 * k as f64;
                    for t in [0.2, 0.5, 1.0, 2.0] {
                        let Ok(c) = p.contour(z0 + 0.5 * t) else {
                            continue;
                        };
                        let (lower, _) =
                            p.exact_of(z0, t, &c.points, &c.per_loop, tol, Scope::Rulings);
                        let (whole, _) = p.exact_layer(z0, t).unwrap();
                        if whole.judged <= tol {
                            assert!(
                        lower.judged <= tol,
                        "[{z0}, {}]: lower bound {} at {:?} over the tolerance, the layer {}",
                        z0 + t,
                        lower.judged,
                        lower.judged_at,
                        whole.judged
                    );
                            within += 1;
                        }
                        compared += 1;
                    }
                }
                assert!(
                    compared >= 60 && within >= 20,
                    "{compared} candidates compared, {within} within the tolerance"
                );
            },
        );
    }

    /// A layer measured until it is known to be over a limit is over it
    /// exactly when the layer measured whole is, and within it, it reads
    /// what the whole measure reads (the measure stops once a loop's
    /// ruling ends, a plane or the cusp height is over the limit).
    #[test]
    fn a_layer_measured_to_a_limit_is_over_it_as_the_whole_layer_is() {
        let tol = 0.05;
        with_exact_planner(
            "a_layer_measured_to_a_limit_is_over_it_as_the_whole_layer_is",
            "wavy_vase_b128.igs",
            tol,
            |p| {
                let mut over = 0;
                for (z0, t) in [(10.0, 2.0), (47.0, 3.0), (90.0, 1.0), (133.0, 5.0)] {
                    let (whole, _) = p.exact_layer_within(z0, t, f64::INFINITY).unwrap();
                    for share in [0.3, 0.9, 0.999, 1.001, 1.5] {
                        let limit = share * whole.judged;
                        let (e, _) = p.exact_layer_within(z0, t, limit).unwrap();
                        assert_eq!(
                            e.judged > limit,
                            whole.judged > limit,
                            "[{z0}, +{t}] at {limit}"
                        );
                        if e.judged <= limit {
                            assert_eq!(
                                (e.judged, e.inplane, e.cusp, e.outside, e.inside),
                                (
                                    whole.judged,
                                    whole.inplane,
                                    whole.cusp,
                                    whole.outside,
                                    whole.inside
                                ),
                                "[{z0}, +{t}] at {limit}"
                            );
                        } else {
                            over += 1;
                        }
                    }
                }
                assert_eq!(over, 12, "layers over their limit");
            },
        );
    }

    /// Square edges judged by the exact error keep the conventional rule's
    /// prediction beside it (the error that decides is the exact one).
    #[test]
    fn square_edges_by_the_exact_error_keep_their_prediction() {
        let Some(dir) = trusurf_testkit::fixtures_or_skip(
            "square_edges_by_the_exact_error_keep_their_prediction",
        ) else {
            return;
        };
        let m = trusurf_iges::read_file(&dir.join("revolved_3surf_b128.igs")).unwrap();
        let s = Sectioner::new(&m, SectionOptions::for_model(&m).0);
        let planner = |inflection| {
            let mut settings = PlanSettings::new(0.1, ThicknessDb::default_db());
            settings.edges = Edges::Square;
            settings.inflection = inflection;
            Planner::new(&s, settings).unwrap()
        };
        let (exact, predicted) = (planner(Inflection::Exact), planner(Inflection::None));
        for (z0, t) in [(20.0, 0.5), (60.0, 1.0), (120.0, 2.0), (150.0, 0.2)] {
            // (Measured whole: screened, either stops at its first point
            // over the tolerance, by its own factor.)
            let e = exact.judge(z0, t, false).unwrap();
            let p = predicted.judge(z0, t, false).unwrap();
            assert_eq!(e.predicted, p.predicted, "[{z0}, +{t}]");
            assert_eq!(e.exact.as_ref().map(|x| x.judged), Some(e.error));
            assert_ne!(
                e.predicted, e.error,
                "[{z0}, +{t}]: the exact error is another"
            );
        }
    }

    /// A candidate measured without the exact lower bound first is judged
    /// as with it (and as measured whole): within the tolerance or not.
    /// The bound is said to have missed exactly where it passed a layer
    /// the measure then rejects: on the hammer where its faces meet with
    /// gaps wider than the tolerance (z = 23725.165: the 2, 1.5 and 1 mm
    /// sheets, over by their top plane's in-plane difference between the
    /// rulings through the grid's crossings).
    #[test]
    fn candidates_are_judged_alike_with_or_without_the_lower_bound() {
        let tol = 0.1;
        with_exact_planner(
            "candidates_are_judged_alike_with_or_without_the_lower_bound",
            "real/occt/hammer.iges",
            tol,
            |p| {
                let mut missed = 0;
                for z0 in [23725.165, 23725.365] {
                    for t in [4.0, 3.0, 2.0, 1.5, 1.0, 0.5, 0.2] {
                        let bounded = p.judge_bounded(z0, t, true, true).unwrap();
                        let unbounded = p.judge_bounded(z0, t, true, false).unwrap();
                        let whole = p.judge(z0, t, false).unwrap();
                        let over = whole.error > tol;
                        assert_eq!(bounded.error > tol, over, "[{z0}, +{t}]: with the bound");
                        assert_eq!(unbounded.error > tol, over, "[{z0}, +{t}]: without it");
                        assert!(!unbounded.bound_missed && !whole.bound_missed);
                        let c = p.contour(z0 + 0.5 * t).unwrap();
                        let (lower, _) =
                            p.exact_of(z0, t, &c.points, &c.per_loop, tol, Scope::Rulings);
                        assert!(
                            lower.judged <= whole.error + 1e-9,
                            "[{z0}, +{t}]: lower bound"
                        );
                        assert_eq!(
                            bounded.bound_missed,
                            over && lower.judged <= tol,
                            "[{z0}, +{t}]: lower bound {}, whole {}",
                            lower.judged,
                            whole.error
                        );
                        missed += usize::from(bounded.bound_missed);
                    }
                }
                assert!(missed >= 3, "the bound missed {missed} candidates");
            },
        );
    }
}
