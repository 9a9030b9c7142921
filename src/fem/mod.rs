//! Finite-element mechanics on tetrahedra: linear (4-node) and quadratic (10-node) elements
//! behind one element abstraction, hyperelastic materials, and the assembled finite-element model.

pub mod assembly;
pub mod element;
pub mod hessian;
pub mod inversion;
pub mod material;
pub mod model;
pub mod symmetry;
