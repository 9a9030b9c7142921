//! Actuation: tendons (cables) routed through guide points embedded in the mesh.

pub mod tendon;

pub use tendon::{Tendon, TendonPoint};
