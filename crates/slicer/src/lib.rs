//! The TruSurf slicer: exact plane sections of a model, the geometry at
//! every contour point (outward normal, cutting vector, curvature), the
//! paper's error predictions (eqs 1-3) and the adaptive layer plan.

pub mod contour;
pub mod exact;
pub mod measures;
pub mod placement;
pub mod plan;
pub mod section;
mod segment_index;
pub mod stock;
pub mod topology;

pub use placement::Placement;
pub use plan::{
    ContourPoints, CutLayer, Edges, Inflection, Layer, LimitedBy, Measure, Plan, PlanError,
    PlanSettings, Planner,
};
pub use section::{
    HorizontalKind, HorizontalPoint, OpenEnd, OpenPiece, Section, SectionLoop, SectionOptions,
    SectionPoint, Sectioner,
};
pub use stock::{Sheet, StockError, ThicknessDb};
