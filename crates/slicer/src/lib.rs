//! The TruSurf slicer: exact plane sections of a model, the geometry at
//! every contour point (outward normal, cutting vector, curvature), the
//! paper's error predictions (eqs 1-3) and the adaptive layer plan.

pub mod section;

pub use section::{Section, SectionLoop, SectionOptions, SectionPoint, Sectioner};
