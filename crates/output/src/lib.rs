//! What trusurf writes for people and for other programs: the plots of a
//! plan (the paper's figures 10 and 12: each layer's predicted and exact
//! error against height with the tolerance, and the layer thickness
//! against height), as SVG or PNG with an embedded font (DejaVu Sans, so
//! no system fonts are needed); the layered part as built, as STL.

pub mod plot;
pub mod stl;

pub use plot::{plot_plan, PlotError};
pub use stl::{layered_part, LayerSolid, Mesh};
