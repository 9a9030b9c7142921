//! Scenario files, meshes and other inputs, the command line and the output files
//! (surface, viewer).
//!
//! The integration tests are three test programs (`tests/inputs`, `tests/mechanics`,
//! `tests/workspace`), each a module per topic with the helpers of `tests/common`, plus
//! `tests/kkt.rs` on its own (its hook state is process-wide): one link against Ipopt each
//! instead of one per topic. Tests marked `#[ignore = "long: ..."]` are the long tier
//! (`make test-long`).

#[path = "../common/mod.rs"]
#[allow(dead_code)]
mod common;

mod bad_input;
mod cavity_scenario;
mod chambered_trunk;
mod cli_version;
mod converge_cli;
mod doc_links;
mod docs_reference;
mod fuzz_corpus;
mod imported_mesh;
mod layers;
mod limit_point;
mod mirrored_mesh;
mod multi_section;
mod physical_groups;
mod scenario_errors;
mod scenarios;
mod sequences;
mod surface;
mod viewer;
