//! The static model against outside references: beam theory, the elasticae, the patch test,
//! the tendon arc, finite differences and symmetry.
//!
//! The integration tests are three test programs (`tests/inputs`, `tests/mechanics`,
//! `tests/workspace`), each a module per topic with the helpers of `tests/common`, plus
//! `tests/kkt.rs` on its own (its hook state is process-wide): one link against Ipopt each
//! instead of one per topic. Tests marked `#[ignore = "long: ..."]` are the long tier
//! (`make test-long`).

#[path = "../common/mod.rs"]
#[allow(dead_code)]
mod common;

mod cantilever_beam_theory;
mod cavity_model;
mod coarse_start;
mod convergence_study;
mod corrector;
mod fibres;
mod full_circle;
mod heavy_elastica;
mod inflated_sphere;
mod material_regions;
mod mattiasson_large_deflection;
mod mesh_refine;
mod mirror_symmetry;
mod model_derivatives;
mod orderings;
mod patch_test;
mod spread_guides;
mod tendon_arc;
mod thick_cylinder;
mod thick_sphere;
