//! Finite-element mechanics on linear tetrahedra.

pub mod assembly;
pub mod coarse;
pub mod element;
pub mod hessian;
pub mod material;
pub mod model;
pub mod symmetry;
