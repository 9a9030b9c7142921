//! # softreach — reachable workspace of tendon-driven soft robots
//!
//! (crate docs are completed as the modules land)

// `!(x > 0.0)` is how this crate rejects NaN together with non-positive values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod actuation;
pub mod error;
pub mod fem;
pub mod io;
pub mod mesh;
pub mod nlp;
pub mod scenario;
pub mod statics;

pub use error::{Error, Result};
