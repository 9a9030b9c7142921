//! Finite-element mechanics on linear tetrahedra.

pub mod assembly;
pub mod element;
pub mod hessian;
pub mod material;
pub mod model;
