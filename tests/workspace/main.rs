//! The ray problems and their solvers (the Ipopt bridge, the reduced and the full-space
//! solver) and the boundary runs built on them.
//!
//! The integration tests are three test programs (`tests/inputs`, `tests/mechanics`,
//! `tests/workspace`), each a module per topic with the helpers of `tests/common`, plus
//! `tests/kkt.rs` on its own (its hook state is process-wide): one link against Ipopt each
//! instead of one per topic. Tests marked `#[ignore = "long: ..."]` are the long tier
//! (`make test-long`).

#[path = "../common/mod.rs"]
#[allow(dead_code)]
mod common;

mod boundary_driver;
mod boundary_job;
mod certificate;
mod forward;
mod ipopt_bridge;
mod limit_point;
mod many_actuators;
mod mirror_copies;
mod ray_nlp;
mod reduced_solver;
mod resume;
mod self_contact;
mod shards;
mod sobol_seeds;
mod stop;
