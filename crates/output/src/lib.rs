//! What trusurf writes for people and for machines: the plots of a plan
//! (the paper's figures 10 and 12: each layer's predicted and exact error
//! against height with the tolerance, and the layer thickness against
//! height), as SVG or PNG with an embedded font (DejaVu Sans, so no system
//! fonts are needed); the layered part as built, as STL; NC programs for
//! XYUV (hot-wire, wire-EDM) and 5-axis CL machines from TOML machine
//! profiles; a cutting drawing per layer; and a self-contained HTML
//! report. Every file is written atomically.

pub mod drawing;
pub mod emit;
pub mod files;
pub mod machine;
pub mod nc;
pub mod plot;
pub mod report;
pub mod stl;

pub use emit::{emit, EmitError, EmitInput, Emitted};
pub use machine::{MachineError, MachineKind, MachineProfile};
pub use plot::{plot_plan, plot_svg, PlotError};
pub use stl::{layered_part, LayerSolid, Mesh};
