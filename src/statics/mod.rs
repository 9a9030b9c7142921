//! Static equilibrium: Newton's method on the total potential energy, on faer's sparse
//! Cholesky.

pub mod anderson;
pub mod linear;
pub mod newton;

pub use newton::{Equilibrium, NewtonSettings, Start, StaticSolver, TangentMode};
