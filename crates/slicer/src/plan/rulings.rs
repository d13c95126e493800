//! The rulings a layer is cut along: through its contour at mid-height
//! along the cutting vectors, crease rulings as the chords of their edges,
//! and at a topology event's plane converging to its vertex.

use super::*;

impl Planner<'_, '_> {
    /// The rulings the cutter follows for the layer `[z0, z0 + t]`: the
    /// contour at mid-height traced to the chord tolerance (or the user's
    /// points), loop by loop (outer loops counter-clockwise, holes
    /// clockwise), spanning the layer's own planes.
    pub fn rulings(&self, z0: f64, t: f64) -> Result<LayerRulings, PlanError> {
        let refined = self.settings.points.is_none();
        let c = self.contour_near_ends(z0 + 0.5 * t, refined)?;
        Ok(self.rulings_of(z0, t, &c.points, &c.per_loop, (z0, z0 + t)))
    }

    /// The rulings through contour points `pts` (`per_loop` a loop) of the
    /// layer `[z0, z0 + t]`, reaching the planes `planes`.
    pub(super) fn rulings_of(
        &self,
        z0: f64,
        t: f64,
        pts: &[PointGeometry],
        per_loop: &[usize],
        planes: (f64, f64),
    ) -> LayerRulings {
        let mut loops = Vec::with_capacity(per_loop.len());
        let mut by_cusp = Vec::with_capacity(per_loop.len());
        let mut at = 0;
        let z_cut = z0 + 0.5 * t;
        // Square edges: vertical walls through the contour, judged by their
        // cusp height as the conventional rule judges them.
        let square = self.settings.edges == Edges::Square;
        // The junctions of the exact sections at both planes, where crease
        // rulings end (fetched once for all of them).
        let junctions = if !square && pts.iter().any(|p| p.crease) {
            [planes.0, planes.1].map(|z| {
                let plane = self.plane_section(z);
                plane
                    .section
                    .loops
                    .iter()
                    .flat_map(|l| &l.points)
                    .filter(|p| p.junction)
                    .copied()
                    .collect()
            })
        } else {
            [Vec::new(), Vec::new()]
        };
        for &n in per_loop {
            let l = &pts[at..at + n];
            by_cusp.push(
                l.iter()
                    .map(|p| square || self.judged_by_cusp(p, t))
                    .collect(),
            );
            let mut l = l.to_vec();
            if square {
                for g in &mut l {
                    g.cutting = glam::DVec3::Z;
                }
            }
            for g in l.iter_mut().filter(|g| g.crease && !square) {
                self.crease_chord(g, z_cut, planes, (z0, z0 + t), &junctions);
            }
            loops.push(l);
            at += n;
        }
        let mut r =
            LayerRulings::new(loops, by_cusp, z_cut, planes).with_face_sides(self.sides.clone());
        if !square {
            self.converge_at_vertices(&mut r, z0, t);
            if let Some(max) = self.settings.max_tilt {
                for g in r.loops.iter_mut().flatten() {
                    g.cutting = crate::measures::limited_cutting(g.cutting, max);
                }
            }
        }
        r
    }

    /// At a plane of the layer `[z0, z0 + t]` through a topology event (a
    /// loop born or dying at a vertex or at an edge's lowest or highest
    /// point, two loops merging there: `crate::topology`), the rulings
    /// through the contour at mid-height cannot meet the section there: a
    /// loop that grows from a point like the square root of the height has,
    /// at mid-height, tangents that end far from the point at both planes.
    /// Each end there of a ruling judged in plane that is farther than the
    /// tolerance from the exact section (measured a hair inside the layer)
    /// is moved onto the event's vertex, or onto the section's nearest
    /// point where the vertex is farther ([`VERTEX_SNAP_RATIO`]), its other
    /// end kept: the rulings fan out of the vertex, or close the neck where
    /// loops merge. A moved ruling no longer touches the surface at
    /// mid-height and is judged by the cusp height. (Summits and saddles,
    /// horizontal points where loops are born or merge on a smooth surface,
    /// keep the paper's rulings.)
    pub(super) fn converge_at_vertices(&self, r: &mut LayerRulings, z0: f64, t: f64) {
        let at_vertex = |z: f64| {
            self.topology_events
                .iter()
                .any(|&e| (e - z).abs() <= BOUNDARY_MERGE)
        };
        if !at_vertex(z0) && !at_vertex(z0 + t) {
            return;
        }
        let mut moved: Vec<Vec<bool>> = r.loops.iter().map(|l| vec![false; l.len()]).collect();
        for (at_bottom, z) in [(true, z0), (false, z0 + t)] {
            if !at_vertex(z) {
                continue;
            }
            let zm = self.measured_plane(z, z0, t);
            let plane = self.plane_section(zm);
            for li in 0..r.loops.len() {
                for k in 0..r.loops[li].len() {
                    // A ruling judged by the cusp height is judged along
                    // its length already.
                    if !r.by_cusp[li][k]
                        && self.onto_plane_section(r, li, k, &plane, (z, zm), at_bottom)
                    {
                        moved[li][k] = true;
                    }
                }
            }
        }
        // A moved ruling no longer touches the surface at mid-height, where
        // the in-plane difference assumes it does: it is judged along its
        // length (the cusp height) instead.
        for (judged, moved) in r.by_cusp.iter_mut().zip(&moved) {
            for (j, &m) in judged.iter_mut().zip(moved) {
                *j |= m;
            }
        }
    }

    /// Moves the end of ruling `k` of loop `li` at the layer plane `z`
    /// (its bottom end if `at_bottom`), where it is farther than the
    /// tolerance from the exact section `plane` (taken at `zm`, `z` or a
    /// hair inside), onto the event's vertex or the section's nearest
    /// point at `z`, keeping its other end; true when it moved. (At `z`
    /// itself: the rulings that fan out of a vertex meet there, not a hair
    /// inside, where they would cross.)
    pub(super) fn onto_plane_section(
        &self,
        r: &mut LayerRulings,
        li: usize,
        k: usize,
        plane: &PlaneSection,
        (z, zm): (f64, f64),
        at_bottom: bool,
    ) -> bool {
        let far_plane = if at_bottom { r.z_top } else { r.z_bottom };
        let (Some(end), Some(other)) = (r.end_at(li, k, zm), r.end_at(li, k, far_plane)) else {
            return false;
        };
        let Some((d, s, u)) = plane.index.nearest(end.truncate()) else {
            return false;
        };
        if d <= self.settings.tolerance {
            return false;
        }
        let (a, b, _, _) = plane.index.segments[s];
        // The event's vertex (a loop's birth or death point, the point where
        // two loops merge) where it is about as near as the section: the
        // rulings that fan out of it meet there exactly (no crossing).
        let vertex = self
            .nearest_vertex((z, BOUNDARY_MERGE), z, end, None)
            .filter(|v| (*v - end).truncate().length() <= VERTEX_SNAP_RATIO * d);
        let onto = vertex.unwrap_or_else(|| a.lerp(b, u).extend(z));
        let up = if at_bottom {
            other - onto
        } else {
            onto - other
        };
        let Some(cutting) = up
            .try_normalize()
            .filter(|c| c.z > crate::exact::MIN_CUTTING_Z)
        else {
            return false;
        };
        let g = &mut r.loops[li][k];
        g.cutting = cutting;
        g.at.xyz = onto + cutting * ((r.z_cut - z) / cutting.z);
        true
    }

    /// A crease's ruling as the chord of its edge between the layer's
    /// planes `(zb, zt)`: from the edge's point in the exact section at
    /// the bottom plane (the junction of the same two faces there) to its
    /// point at the top, instead of the edge's tangent at mid-height. On a
    /// curved edge (a plane cutting an oblique cylinder) the tangent
    /// leaves the edge by its curvature at both planes; the chord meets the
    /// section's own vertices there. At a topology event's plane whose
    /// section has no such junction (the edge's lowest or highest point is
    /// there), the edge's end is the event's vertex. Left as it is where
    /// either plane has neither within reach (the edge ends inside the
    /// layer).
    pub(super) fn crease_chord(
        &self,
        g: &mut PointGeometry,
        z_cut: f64,
        (zb, zt): (f64, f64),
        layer: (f64, f64),
        junctions: &[Vec<SectionPoint>; 2],
    ) {
        let Some((other, _)) = g.at.alt.filter(|a| a.0 != g.at.face) else {
            return;
        };
        let end_on = |z: f64| -> Option<trusurf_geometry::glam::DVec3> {
            if !(g.cutting.z > 0.0) {
                return None;
            }
            let tangent_end = g.at.xyz + g.cutting * ((z - z_cut) / g.cutting.z);
            let reach = CHORD_REACH * (tangent_end - g.at.xyz).length();
            junctions[usize::from(z != zb)]
                .iter()
                .filter(|p| p.joins(g.at.face, other))
                .map(|p| p.xyz)
                .filter(|e| (*e - tangent_end).length() <= reach)
                .min_by(|a, b| {
                    (*a - tangent_end)
                        .length()
                        .total_cmp(&(*b - tangent_end).length())
                })
        };
        // Where the edge ends at a vertex of a topology event at that plane
        // (the section there has no junction of the two faces), the edge's
        // end is that vertex (on either face's boundary, the nearest).
        // (On the layer's own plane, where the rulings fanning out of the
        // vertex meet too, not a hair inside.)
        let vertex_on = |z: f64| {
            let near_plane = BOUNDARY_MERGE + INSIDE_STEP * (zt - zb);
            let own = if (z - layer.0).abs() <= (z - layer.1).abs() {
                layer.0
            } else {
                layer.1
            };
            self.nearest_vertex((z, near_plane), own, g.at.xyz, Some((g.at.face, other)))
        };
        let (Some(eb), Some(et)) = (
            end_on(zb).or_else(|| vertex_on(zb)),
            end_on(zt).or_else(|| vertex_on(zt)),
        ) else {
            return;
        };
        let Some(cutting) = (et - eb).try_normalize().filter(|c| c.z > 0.0) else {
            return;
        };
        g.cutting = cutting;
        g.at.xyz = eb + (et - eb) * ((z_cut - eb.z) / (et.z - eb.z));
    }

    /// Whether the plan's measure judges contour point `p` of a layer of
    /// thickness `t` by the cusp height (else by the in-plane difference):
    /// as its prediction does.
    pub(super) fn judged_by_cusp(&self, p: &PointGeometry, t: f64) -> bool {
        match self.settings.measure {
            Measure::Cusp => true,
            Measure::Inplane => false,
            Measure::Auto { max_alpha } => {
                if p.alpha.abs() > max_alpha {
                    return true;
                }
                let k = p.kappa.unwrap_or(0.0);
                let k = if k.abs() <= KAPPA_ZERO { 0.0 } else { k };
                let finite = match self.settings.max_tilt {
                    Some(m) if p.alpha.abs() > m => {
                        self.predicted_inplane(t, p.alpha, k).is_finite()
                    }
                    _ => crate::measures::in_plane_difference_is_finite(t, p.alpha, k),
                };
                !finite
            }
        }
    }

    /// The topology events' vertex nearest `to` among those within
    /// `slack` of height `z` (on the boundary of either face of `faces`,
    /// where given), moved onto the plane `on`.
    pub(super) fn nearest_vertex(
        &self,
        (z, slack): (f64, f64),
        on: f64,
        to: trusurf_geometry::glam::DVec3,
        faces: Option<(usize, usize)>,
    ) -> Option<trusurf_geometry::glam::DVec3> {
        self.vertex_points
            .iter()
            .filter(|(v, f)| {
                (v.z - z).abs() <= slack && faces.is_none_or(|(a, b)| *f == a || *f == b)
            })
            .map(|(v, _)| v.truncate().extend(on))
            .min_by(|x, y| (*x - to).length().total_cmp(&(*y - to).length()))
    }
}
