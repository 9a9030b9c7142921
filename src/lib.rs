//! # softreach — reachable workspace of tendon-driven soft robots
//!
//! (crate docs are completed as the modules land)

pub mod actuation;
pub mod error;
pub mod fem;
pub mod io;
pub mod mesh;
pub mod nlp;
pub mod scenario;
pub mod statics;

pub use error::{Error, Result};
