//! # softreach — reachable workspace of tendon-driven soft robots
//!
//! (crate docs are completed as the modules land)

pub mod error;
pub mod fem;
pub mod io;
pub mod mesh;

pub use error::{Error, Result};
