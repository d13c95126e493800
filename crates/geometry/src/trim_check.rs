//! Which form of a trimming loop to trust.
//!
//! IGES gives a trimming curve in the surface's parameter space, in model
//! space, or both. Real exporters write pairs that disagree: a model-space
//! curve that is the parameter square copied into model space, parameter
//! curves in another range than the surface's, or two forms that differ by
//! more than the file's resolution. The check here measures how far apart
//! the two forms are (the two-sided distance between the surface mapped
//! along the parameter curves and the model-space curves) and chooses:
//!
//! - they agree (within the agreement tolerance): both are kept, unless the
//!   file prefers the parameter-space form (then only it is used);
//! - they disagree and the model-space curves lie on the surface: the
//!   model-space form is used (projected for the inside test; see
//!   [`crate::TrimLoop::checked`] for when the projection cannot be
//!   trusted);
//! - they disagree by a small part of the loop's size ([`TRIM_GROSS_RELATIVE`])
//!   and the model-space curves are off the surface: both are kept (the
//!   model-space curves are the edges the neighbouring faces share, off
//!   the surface by the exporter's sewing gap; the parameter-space curves
//!   decide what is inside);
//! - they disagree grossly and the model-space curves are off the surface
//!   (a parameter square copied into model space): the parameter-space form
//!   is used.

use glam::DVec3;

use crate::numeric::golden_section_min;
use crate::project::{closest_point_with, refine, ProjectOptions, SeedGrid};
use crate::{NurbsCurve, NurbsSurface};

/// Samples per polynomial piece when two forms of a loop are compared.
pub const TRIM_CHECK_SAMPLES_PER_SPAN: usize = 12;
/// Disagreement, as a fraction of the loop's size, beyond which model-space
/// curves off the surface are not the face's edges at all.
pub const TRIM_GROSS_RELATIVE: f64 = 1e-2;
/// Fraction of a parameter range by which a parameter curve may overshoot
/// the domain and still be in the surface's own range.
const DOMAIN_SLACK: f64 = 1e-6;
/// Golden-section steps refining one nearest distance.
const TRIM_CHECK_REFINE_STEPS: usize = 50;

/// The file's preference flag of a 142 curve on a surface (or a 141
/// boundary).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TrimPreference {
    /// Unspecified (0).
    #[default]
    Unspecified,
    /// The model-space curve is preferred (1).
    Model,
    /// The parameter-space curve is preferred (2).
    Parameter,
    /// Both are equally good (3).
    Equal,
}

impl TrimPreference {
    /// From the IGES flag value.
    pub fn from_flag(flag: i64) -> Self {
        match flag {
            1 => Self::Model,
            2 => Self::Parameter,
            3 => Self::Equal,
            _ => Self::Unspecified,
        }
    }
}

/// Which form of a loop a face uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrimSource {
    /// Both forms, which agree.
    Both,
    /// Only the parameter-space curves (given alone, or chosen).
    Parameter,
    /// Only the model-space curves (given alone, or chosen).
    Model,
}

impl TrimSource {
    /// A short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Both => "both",
            Self::Parameter => "parameter",
            Self::Model => "model",
        }
    }
}

/// The outcome of the check of one loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrimCheck {
    /// The form used.
    pub source: TrimSource,
    /// Two-sided distance (mm) between the two forms, when both were given.
    pub deviation: Option<f64>,
    /// Whether the model-space curves lie on the surface (within the
    /// tolerance), when it was tested (the forms disagreed).
    pub model_on_surface: Option<bool>,
    /// The file's preference.
    pub preference: TrimPreference,
    /// True when the parameter-space curves leave the surface's domain
    /// (written in another parameter range).
    pub uv_leaves_domain: bool,
}

impl TrimCheck {
    /// True when both forms were given and agree within the check's
    /// tolerance.
    pub fn forms_agree(&self) -> bool {
        self.deviation.is_some() && self.model_on_surface.is_none()
    }
}

/// Points `(t, xyz, curve index)` along curves.
fn samples(
    curves: &[NurbsCurve],
    map: &impl Fn(&NurbsCurve, f64) -> DVec3,
) -> Vec<(f64, DVec3, usize)> {
    let mut out = Vec::new();
    for (k, c) in curves.iter().enumerate() {
        for (t, _) in c.sample(TRIM_CHECK_SAMPLES_PER_SPAN) {
            out.push((t, map(c, t), k));
        }
    }
    out
}

/// Largest distance from the points `from` to the curves `to` (sampled as
/// `to_pts`), each nearest distance refined on the curve.
fn one_sided(
    from: &[(f64, DVec3, usize)],
    to: &[NurbsCurve],
    to_pts: &[(f64, DVec3, usize)],
    map: &impl Fn(&NurbsCurve, f64) -> DVec3,
) -> f64 {
    if to_pts.is_empty() {
        return f64::INFINITY;
    }
    // Each point's nearest sample (an upper bound of its distance), then
    // refinement on the curve from the farthest down: a point whose bound
    // is already below the largest refined distance cannot raise it.
    // The samples by x: a point's nearest one is searched outwards from
    // its own x until x alone is farther than the nearest found.
    let mut by_x: Vec<usize> = (0..to_pts.len()).collect();
    by_x.sort_by(|&a, &b| to_pts[a].1.x.total_cmp(&to_pts[b].1.x));
    let mut coarse: Vec<(f64, usize, DVec3)> = from
        .iter()
        .map(|&(_, p, _)| {
            let mut best = (f64::INFINITY, 0usize);
            let start = by_x.partition_point(|&i| to_pts[i].1.x < p.x);
            let mut look = |i: usize| {
                let q = to_pts[i].1;
                let dx = q.x - p.x;
                if dx * dx > best.0 {
                    return false;
                }
                // (Of equally near ones the first in order, as every pair
                // in order would find: at a join of two curves the end of
                // the first.)
                let d = (q - p).length_squared();
                if d < best.0 || (d == best.0 && i < best.1) {
                    best = (d, i);
                }
                true
            };
            for &i in &by_x[start..] {
                if !look(i) {
                    break;
                }
            }
            for &i in by_x[..start].iter().rev() {
                if !look(i) {
                    break;
                }
            }
            (best.0.sqrt(), best.1, p)
        })
        .collect();
    coarse.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut worst: f64 = 0.0;
    for (bound, i, p) in coarse {
        if bound <= worst {
            break;
        }
        let (t, _, k) = to_pts[i];
        let c = &to[k];
        let lo = to_pts
            .get(i.wrapping_sub(1))
            .filter(|x| x.2 == k)
            .map_or(t, |x| x.0);
        let hi = to_pts.get(i + 1).filter(|x| x.2 == k).map_or(t, |x| x.0);
        let d = if hi > lo {
            golden_section_min(
                |s| (map(c, s) - p).length(),
                lo,
                hi,
                TRIM_CHECK_REFINE_STEPS,
            )
            .1
        } else {
            bound
        };
        worst = worst.max(d.min(bound));
    }
    worst
}

/// Compares the two forms of a loop on `surface` and chooses one (see the
/// module documentation). `tolerance` (mm) is the largest distance at which
/// they agree.
pub fn check_trim_loop(
    surface: &NurbsSurface,
    uv: &[NurbsCurve],
    model: &[NurbsCurve],
    preference: TrimPreference,
    tolerance: f64,
) -> TrimCheck {
    let only = |source| TrimCheck {
        source,
        deviation: None,
        model_on_surface: None,
        preference,
        uv_leaves_domain: false,
    };
    match (uv.is_empty(), model.is_empty()) {
        (true, true) | (false, true) => return only(TrimSource::Parameter),
        (true, false) => return only(TrimSource::Model),
        _ => {}
    }
    let on_surface = |c: &NurbsCurve, t: f64| surface.point_along(c, t);
    let in_model = |c: &NurbsCurve, t: f64| c.point(t);
    let a = samples(uv, &on_surface);
    let b = samples(model, &in_model);
    let deviation = one_sided(&a, model, &b, &in_model).max(one_sided(&b, uv, &a, &on_surface));
    if deviation <= tolerance {
        let source = if preference == TrimPreference::Parameter {
            TrimSource::Parameter
        } else {
            TrimSource::Both
        };
        return TrimCheck {
            source,
            deviation: Some(deviation),
            model_on_surface: None,
            preference,
            uv_leaves_domain: false,
        };
    }
    // Parameter curves that leave the domain (beyond a closed direction's
    // wrap) were written in another parameter range.
    let closed = surface.closed_directions();
    let [du, dv] = surface.domain();
    let outside = |x: f64, (a, b): (f64, f64), closed: bool| {
        !closed && (x < a - DOMAIN_SLACK * (b - a) || x > b + DOMAIN_SLACK * (b - a))
    };
    let uv_leaves_domain = uv.iter().any(|c| {
        c.sample(TRIM_CHECK_SAMPLES_PER_SPAN)
            .iter()
            .any(|(_, q)| outside(q.x, du, closed[0]) || outside(q.y, dv, closed[1]))
    });
    // Do the model-space curves lie on the surface? Each sample is
    // projected from the nearest parameter-curve point first (cheap), and
    // globally when that does not find the surface near.
    let model_on_surface = {
        let opts = ProjectOptions::default();
        let grid = SeedGrid::new(surface, &opts);
        b.iter().all(|&(_, p, _)| {
            let seed = a
                .iter()
                .min_by(|x, y| {
                    (x.1 - p)
                        .length_squared()
                        .total_cmp(&(y.1 - p).length_squared())
                })
                .map(|&(t, _, k)| uv[k].point(t));
            let local = seed.map(|q| {
                let (u, v) = surface.wrap_uv(q.x, q.y);
                refine(surface, p, u, v, &opts).distance
            });
            local.is_some_and(|d| d <= tolerance)
                || closest_point_with(surface, &grid, p, &opts).distance <= tolerance
        })
    };
    let mut size = crate::Aabb::EMPTY;
    for &(_, p, _) in &b {
        size.include(p);
    }
    let source = if model_on_surface {
        TrimSource::Model
    } else if deviation <= TRIM_GROSS_RELATIVE * size.size().length() {
        TrimSource::Both
    } else {
        TrimSource::Parameter
    };
    TrimCheck {
        source,
        deviation: Some(deviation),
        model_on_surface: Some(model_on_surface),
        uv_leaves_domain,
        preference,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 100 x 100 mm plane patch over (u, v) in [0, 1]^2, at z = 5.
    fn plane() -> NurbsSurface {
        NurbsSurface::planar_patch(
            DVec3::new(0.0, 0.0, 5.0),
            DVec3::X * 100.0,
            DVec3::Y * 100.0,
        )
    }

    fn square(lo: f64, hi: f64, z: f64, scale: f64) -> Vec<NurbsCurve> {
        let c = [(lo, lo), (hi, lo), (hi, hi), (lo, hi)];
        (0..4)
            .map(|i| {
                let (a, b) = (c[i], c[(i + 1) % 4]);
                NurbsCurve::line(
                    DVec3::new(a.0 * scale, a.1 * scale, z),
                    DVec3::new(b.0 * scale, b.1 * scale, z),
                )
            })
            .collect()
    }

    /// Checks a parameter-space square `(lo, hi, z, scale)` against a
    /// model-space one on the plane, at a 1e-6 mm agreement tolerance.
    fn check_squares(
        uv: (f64, f64, f64, f64),
        model: (f64, f64, f64, f64),
        preference: TrimPreference,
    ) -> TrimCheck {
        check_trim_loop(
            &plane(),
            &square(uv.0, uv.1, uv.2, uv.3),
            &square(model.0, model.1, model.2, model.3),
            preference,
            1e-6,
        )
    }

    #[test]
    fn agreeing_forms_are_both_kept() {
        let c = check_squares(
            (0.25, 0.75, 0.0, 1.0),
            (0.25, 0.75, 5.0, 100.0),
            TrimPreference::Unspecified,
        );
        assert_eq!(c.source, TrimSource::Both);
        assert!(c.deviation.unwrap() < 1e-9);
        let p = check_squares(
            (0.25, 0.75, 0.0, 1.0),
            (0.25, 0.75, 5.0, 100.0),
            TrimPreference::Parameter,
        );
        assert_eq!(p.source, TrimSource::Parameter);
    }

    #[test]
    fn a_parameter_square_copied_into_model_space_is_not_trusted() {
        // The model-space "curve" is the unit parameter square at z = 0:
        // off the surface and nothing like the real loop.
        let c = check_squares(
            (0.25, 0.75, 0.0, 1.0),
            (0.25, 0.75, 0.0, 1.0),
            TrimPreference::Model,
        );
        assert_eq!(c.source, TrimSource::Parameter);
        // The far corner (75, 75, 5) against the tiny square's (0.75, 0.75, 0).
        let far = (2.0 * 74.25_f64 * 74.25 + 25.0).sqrt();
        assert!(
            (c.deviation.unwrap() - far).abs() < 1e-6,
            "{:?}",
            c.deviation
        );
    }

    #[test]
    fn parameter_curves_in_another_range_give_way_to_the_model_curves() {
        // Parameter curves written in a [0, 100] range on a [0, 1] surface.
        let c = check_squares(
            (25.0, 75.0, 0.0, 1.0),
            (0.25, 0.75, 5.0, 100.0),
            TrimPreference::Unspecified,
        );
        assert_eq!(c.source, TrimSource::Model);
        assert_eq!(c.model_on_surface, Some(true));
    }

    #[test]
    fn a_small_sewing_gap_keeps_both() {
        // Model edges 0.01 mm above the surface (an exporter's sewing gap).
        let c = check_squares(
            (0.25, 0.75, 0.0, 1.0),
            (0.25, 0.75, 5.01, 100.0),
            TrimPreference::Unspecified,
        );
        assert_eq!(c.source, TrimSource::Both);
        assert!((c.deviation.unwrap() - 0.01).abs() < 1e-9);
    }

    #[test]
    fn a_loop_that_does_not_close_shows_its_gap() {
        let s = plane();
        let closed = crate::TrimLoop::new(&s, Vec::new(), square(0.25, 0.75, 5.0, 100.0));
        assert!(closed.largest_gap(&s).0 < 1e-12);
        let mut open = square(0.25, 0.75, 5.0, 100.0);
        // The last side stops 0.01 mm short of the first corner.
        open[3] = NurbsCurve::line(DVec3::new(25.0, 75.0, 5.0), DVec3::new(25.0, 25.01, 5.0));
        let l = crate::TrimLoop::new(&s, Vec::new(), open);
        let (gap, at) = l.largest_gap(&s);
        assert!((gap - 0.01).abs() < 1e-9, "{gap}");
        assert!(
            (at - DVec3::new(25.0, 25.01, 5.0)).length() < 1e-9
                || (at - DVec3::new(25.0, 25.0, 5.0)).length() < 1e-9
        );
    }
}
