//! Writers for results: VTK XML files for ParaView, STL and PLY surfaces, the HTML viewer,
//! plots, atomic file replacement.

pub mod atomic;
pub(crate) mod fnv;
pub mod plot;
pub mod progress;
pub mod surface;
pub mod viewer;
pub mod vtu;
