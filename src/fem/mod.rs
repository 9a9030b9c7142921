//! Finite-element mechanics on linear tetrahedra.

pub mod material;
pub mod assembly;
pub mod element;
pub mod model;
