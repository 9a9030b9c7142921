//! Workspace estimation: the ray sweep and driver (Algorithm 1) and boundary point sets.

pub mod boundary;
pub mod certificate;
pub mod driver;
pub mod rays;
pub mod run;
pub mod seeds;
