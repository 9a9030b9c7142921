//! Writers for results: VTK XML files for ParaView, atomic file replacement.

pub mod atomic;
pub mod plot;
pub mod progress;
pub mod vtu;
