//! Shards: a sweep split by great circles into independent jobs, merged afterwards.

use super::{BlockSeeding, BoundaryDriver};
use crate::error::{Error, Result};
use crate::nlp::solver::RaySolver;
use crate::workspace::boundary::BoundaryPoint;

impl<'s, S: RaySolver> BoundaryDriver<'s, S> {
    /// Solve only shard `index` of `count` of the sweep: the great circles `c` with
    /// `c % count == index` (and ray 0, which seeds every circle, in every shard; it is
    /// reported by shard 0 only). Implies [`BlockSeeding::FirstRay`]; no gap filling (that
    /// happens when the shards are merged). The other rays appear as placeholder rows with
    /// status [`SKIPPED`](crate::workspace::boundary::SKIPPED), which [`shard_points`](Self::shard_points) leaves out.
    pub fn with_shard(mut self, index: usize, count: usize) -> Result<Self> {
        if count == 0 || index >= count {
            return Err(Error::InvalidArgument(format!(
                "shard {index}/{count}: need 0 <= index < count"
            )));
        }
        self.seeding = BlockSeeding::FirstRay;
        self.shard = Some((index, count));
        Ok(self)
    }

    /// Whether this run solves sweep ray `i` (always true without a shard).
    pub fn owns(&self, i: usize) -> bool {
        match self.shard {
            None => true,
            Some((k, n)) => i == 0 || (i / self.settings.n_z) % n == k,
        }
    }

    /// The rows this shard reports: its own rays (ray 0 in shard 0 only).
    pub fn shard_points(&self) -> Vec<BoundaryPoint> {
        self.points
            .iter()
            .filter(|p| p.status.is_some())
            .filter(|p| match self.shard {
                Some((k, _)) => p.index != 0 || k == 0,
                None => true,
            })
            .cloned()
            .collect()
    }
}
