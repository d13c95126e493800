//! What trusurf writes for people to look at: the plots of a plan (the
//! paper's figures 10 and 12: each layer's predicted and exact error
//! against height with the tolerance, and the layer thickness against
//! height), as SVG or PNG. The font is embedded (DejaVu Sans), so no
//! system fonts are needed.

pub mod plot;

pub use plot::{plot_plan, PlotError};
