//! Workspace estimation: the ray sweep and driver (Algorithm 1), boundary point sets, and the
//! boundary as a closed surface with its volume; the lives of boundary and forward runs with
//! their folders ([`job`], [`forward_job`]).

pub mod boundary;
pub mod certificate;
pub mod driver;
pub mod forward_job;
pub mod job;
pub mod output;
pub mod rays;
pub mod run;
pub mod seeds;
pub mod surface;
