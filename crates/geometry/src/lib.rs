//! Exact NURBS geometry for trusurf: B-spline basis, curves and surfaces
//! (rational, degrees 1 to [`basis::MAX_DEGREE`]), differential geometry in
//! the conventions of `DESIGN.md`, closest-point projection, tight bounding
//! boxes, trimmed faces and the model they make up. No IO happens here.
//!
//! ```
//! use trusurf_geometry::glam::DVec3;
//! use trusurf_geometry::{steepest_ascent, NurbsCurve, NurbsSurface};
//!
//! // A sphere of radius 50 as an exact rational surface of revolution.
//! let arc = NurbsCurve::arc(DVec3::ZERO, DVec3::X, DVec3::Z, 50.0, -1.5, 1.5).unwrap();
//! let sphere = NurbsSurface::revolve(&arc, DVec3::ZERO, DVec3::Z, 0.0, 6.0).unwrap();
//! let d = sphere.derivs(1.0, 0.3);
//! let n = d.natural_normal().unwrap(); // outward for this parameterisation
//! let c = steepest_ascent(n).unwrap(); // the cutting vector
//! assert!((d.normal_curvature(n, c) - 1.0 / 50.0).abs() < 1e-12); // convex: +1/R
//! ```

pub mod analytic;
pub mod basis;
pub mod bbox;
pub mod bezier;
mod compat;
pub mod curve;
pub mod differential;
pub mod face;
pub mod gaps;
pub mod model;
pub mod numeric;
pub mod project;
pub mod sample;
pub mod surface;
pub mod trim_check;

pub use analytic::{AnalyticSurface, Frame};
pub use bbox::{face_bbox, Aabb, BboxOptions};
pub use curve::{CurveDerivs, NurbsCurve};
pub use differential::{
    steepest_ascent, FirstForm, PrincipalCurvatures, SecondForm, SurfaceDerivs,
};
pub use face::{BoundaryCurve, Face, FaceOrigin, TrimLoop};
pub use gaps::{measure_gaps, EdgeGap, GapReport};
pub use model::{BuildOrientation, Model, ModelInfo};
pub use project::{closest_point, ProjectOptions, Projection, SeedGrid};
pub use surface::{NurbsSurface, SurfaceSpec};
pub use trim_check::{check_trim_loop, TrimCheck, TrimPreference, TrimSource};

pub use glam;

/// What can be wrong with geometry handed to this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// Degree outside `1..=MAX_DEGREE`.
    #[error("degree {0} is outside 1..={max}", max = basis::MAX_DEGREE)]
    Degree(usize),
    /// Fewer control points than the order.
    #[error("{n_ctrl} control points are too few for degree {degree}")]
    TooFewControlPoints {
        /// Control points given.
        n_ctrl: usize,
        /// Degree.
        degree: usize,
    },
    /// Knot vector of the wrong length.
    #[error("{got} knots given, {want} needed")]
    KnotCount {
        /// Knots given.
        got: usize,
        /// Knots needed.
        want: usize,
    },
    /// A NaN or infinite value.
    #[error("non-finite {0}")]
    NonFinite(&'static str),
    /// Knots must not decrease.
    #[error("knot {index} is smaller than the knot before it")]
    DecreasingKnots {
        /// Index of the offending knot.
        index: usize,
    },
    /// The knot domain has zero length.
    #[error("the parameter domain is empty")]
    EmptyDomain,
    /// Point and weight counts disagree.
    #[error("the numbers of control points and weights disagree")]
    WeightCount,
    /// A weight that is not strictly positive.
    #[error("weight {0} is not positive")]
    Weight(f64),
    /// An arc or axis that cannot be built.
    #[error("degenerate arc or axis")]
    BadArc,
}
