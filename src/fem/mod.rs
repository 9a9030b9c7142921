//! Finite-element mechanics on linear tetrahedra.

pub mod material;
