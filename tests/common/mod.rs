//! Helpers shared by the test programs (`tests/inputs`, `tests/mechanics`, `tests/workspace`):
//! the arc scenario of the boundary tests, the mechanics tests' cantilever (`beam`), the
//! finite-difference helpers (`fd`), the scenario-text helpers (`scenario_text`), Gmsh files
//! with physical groups (`msh`) and the pressurized shells with their volume-controlled
//! equilibria (`shells`).

pub mod beam;
pub mod fd;
pub mod msh;
pub mod scenario_text;
pub mod shells;

/// A beam bent by one tendon along its top: its tip sweeps an arc, so consecutive boundary
/// points jump across the arc's chord and the gap filling has work to do.
pub const ARC: &str = r#"
[mesh]
generator = "beam"
size = [0.1, 0.01, 0.01]
cells = [10, 1, 1]
[material]
young = 1.0e6
poisson = 0.3
[effector]
point = [0.1, 0.005, 0.005]
[[tendon]]
points = [[0.0, 0.005, 0.009], [0.025, 0.005, 0.009], [0.05, 0.005, 0.009], [0.075, 0.005, 0.009], [0.1, 0.005, 0.009]]
max_tension = 6.0
[rays]
center = [0.05, 0.005, 0.03]
radius = 0.5
n_z = 16
n_x = 2
"#;
