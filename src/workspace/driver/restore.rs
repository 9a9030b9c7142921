//! Resuming: rows of an interrupted run put back, checked against the sweep, and the warm
//! states the rest of the run needs rebuilt.

use super::{BlockSeeding, BoundaryDriver, Phase};
use crate::error::{Error, Result};
use crate::nlp::solver::{FailReason, Outcome, RayResult, RaySolver, RayStart};
use crate::workspace::boundary::{BoundaryPoint, PointKind, PointLabel, PointStart, SKIPPED};

impl<'s, S: RaySolver> BoundaryDriver<'s, S> {
    /// Put back a point of an earlier, interrupted run of the same sweep: it must be the next
    /// row (the rows of a run are always a prefix of the full run's rows). Its label, counters
    /// and the phase advance as if it had just been solved; its warm state is rebuilt later by
    /// [`rebuild_warm_states`](Self::rebuild_warm_states).
    pub fn restore(&mut self, p: &BoundaryPoint) -> Result<()> {
        let bad = |what: String| Err(Error::InvalidArgument(format!("cannot resume: {what}")));
        // A repeated gap's copies were recorded with the gap they repeat: check them.
        if p.kind == PointKind::Gap
            && let Some(q) = self.points.get(p.index)
            && q.kind == PointKind::Gap
            && matches!(q.start, PointStart::Copy | PointStart::Mirror)
        {
            if (q.v - p.v).norm() > self.settings.certificate_tol {
                return bad(format!("row {} targets another gap point", p.index));
            }
            return Ok(());
        }
        if p.index != self.points.len() {
            return bad(format!(
                "row {} is out of order (expected {})",
                p.index,
                self.points.len()
            ));
        }
        if p.kind == PointKind::Gap {
            // The rows were written after the first neighbour pass: do not run it again.
            self.finish_sweep();
            if self.phase == (Phase::Pass { after_gaps: false }) {
                self.finish_pass();
            }
        }
        if p.start == PointStart::Mirror {
            // A ray copied from its mirror image: copy it again from the row put back.
            let row = match self.phase {
                Phase::Sweep { next }
                    if p.kind == PointKind::Ray && self.ray_mirror(next).is_some() =>
                {
                    self.record_ray_copy(next)?
                }
                phase => {
                    return bad(format!(
                        "row {} is a mirror copy, which does not fit the run at {phase:?} (different settings?)",
                        p.index
                    ));
                }
            };
            let q = &self.points[row];
            if q.label != p.label || (q.p - p.p).norm() > self.settings.certificate_tol {
                return bad(format!(
                    "row {} is a mirror copy of row {} but differs from it",
                    p.index,
                    self.copy_of(row).map_or(0, |c| c.0)
                ));
            }
            return Ok(());
        }
        let Some(status) = p.status else {
            return bad(format!("row {} has status `{SKIPPED}`", p.index));
        };
        let start = match p.start {
            // Re-solves from a seed or a neighbour are warm starts.
            PointStart::Warm | PointStart::Seed | PointStart::Neighbour => RayStart::Warm,
            PointStart::Cold => RayStart::Cold,
            // The file does not say how the warm start ended.
            PointStart::ColdRetry => RayStart::ColdAfterWarmFailure {
                warm_outcome: Outcome::Failed(FailReason::SolverError),
                warm_iterations: 0,
            },
            s => return bad(format!("row {} has start `{s}`", p.index)),
        };
        let res = RayResult {
            target: p.v,
            p_e: p.p,
            u: p.u.clone(),
            q: Vec::new(),
            distance: p.distance,
            status,
            iterations: p.iterations,
            total_iterations: p.iterations,
            residual: p.residual,
            wall_time: std::time::Duration::from_secs_f64(p.wall_seconds.max(0.0)),
            start,
            state: None,
        };
        let row = match (self.phase, p.kind) {
            (Phase::Sweep { next }, PointKind::Ray) if next < self.rays.len() => {
                if (self.rays[next].v - p.v).norm() > 1e-12 * (1.0 + p.v.norm()) {
                    return bad(format!("row {} targets another radiating point", p.index));
                }
                self.record_ray(next, res)?
            }
            (Phase::Gaps { gap, sample }, PointKind::Gap) => {
                let v = self.gap_target(gap, sample);
                if (v - p.v).norm() > 1e-9 * (1.0 + p.v.norm()) {
                    return bad(format!("row {} targets another gap point", p.index));
                }
                self.record_gap(gap, sample, res)?
            }
            (phase, kind) => {
                return bad(format!(
                    "row {} ({}) does not fit the run at {phase:?}",
                    p.index,
                    kind.as_str()
                ));
            }
        };
        if self.points[row].label != p.label {
            return bad(format!(
                "row {} was labelled {} but is {} now (different settings?)",
                p.index,
                p.label.as_str(),
                self.points[row].label.as_str()
            ));
        }
        self.points[row].wall_seconds = p.wall_seconds;
        self.points[row].start = p.start;
        Ok(())
    }

    /// [`restore`](Self::restore) every row of an interrupted run, then
    /// [`rebuild_warm_states`](Self::rebuild_warm_states) for the rest of it.
    pub fn restore_all(&mut self, rows: &[BoundaryPoint]) -> Result<()> {
        for p in rows {
            self.restore(p)?;
        }
        self.restored_solves = self.counters.rays_done + self.counters.gap_solves;
        self.rebuild_warm_states()?;
        Ok(())
    }

    /// Rebuild (by an equilibrium solve at their tensions) the warm states that the rest of
    /// the run will start from, for rows put back by [`restore`](Self::restore). Returns how
    /// many were rebuilt.
    pub fn rebuild_warm_states(&mut self) -> Result<usize> {
        let mut need: Vec<usize> = Vec::new();
        match self.phase {
            Phase::Sweep { next } if next < self.rays.len() => {
                // Every non-failed row can have its state rebuilt.
                need.extend(
                    self.warm_row_where(next, |i| self.points[i].label != PointLabel::Failed),
                );
                if self.seeding == BlockSeeding::FirstRay && !self.points.is_empty() {
                    need.push(0);
                }
            }
            Phase::Sweep { .. } => {
                self.finish_sweep();
                return self.rebuild_warm_states();
            }
            Phase::Gaps { gap, sample } => {
                if sample > 0 {
                    need.push(self.points.len() - 1);
                }
                need.extend(self.gaps[gap..].iter().map(|g| g.a));
            }
            Phase::Pass { .. } | Phase::Done | Phase::Interrupted => {}
        }
        need.sort_unstable();
        need.dedup();
        let mut rebuilt = 0;
        for i in need {
            if self.states[i].is_none() && self.points[i].label != PointLabel::Failed {
                let u = self.points[i].u.clone();
                self.states[i] = self.solver.state_at(&u)?;
                rebuilt += 1;
            }
        }
        Ok(rebuilt)
    }
}
