//! Static equilibrium: the static model ([`Model`]: a finite-element model with its shared
//! factorization analysis and coarser levels) and Newton's method on the total potential
//! energy, on faer's sparse Cholesky.

pub mod anderson;
pub mod coarse;
pub mod corrector;
pub mod linear;
pub mod model;
pub mod newton;
#[allow(unsafe_code)] // FFI: METIS_NodeND.
pub mod ordering;

pub use model::Model;
pub use newton::{
    Equilibrium, LOAD_LIMIT_TOL, LoadLimit, NewtonSettings, Start, StaticSolver, TangentMode,
    Unsolved,
};
