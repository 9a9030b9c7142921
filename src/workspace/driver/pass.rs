//! The neighbour pass and the certificate of a [`BoundaryDriver`]'s points: after the sweep and
//! after gap filling, every point whose target is closer to another point found (or a seed)
//! than to its own solution is solved again from that point, in rounds.

use super::{BoundaryDriver, Phase};
use crate::error::{Error, Result};
use crate::nlp::solver::{RayResult, RaySolver};
use crate::workspace::boundary::{PointLabel, PointStart};
use crate::workspace::certificate::{ClosestPointCheck, Promise, closest_point_check};
use crate::workspace::seeds::acceptable;
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::HashSet;
use std::time::Instant;

/// One round of the neighbour pass.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PassRound {
    /// `sweep` (before gap filling) or `gaps` (after it).
    pub after: &'static str,
    /// Round number within that pass (from 1).
    pub round: usize,
    /// Points solved again (their target was closer to another point than to their own).
    pub resolved: usize,
    /// Of those, points whose solution improved.
    pub improved: usize,
    /// Wall time (s).
    pub seconds: f64,
}

/// Rounds of one neighbour pass at most (each round re-solves every point a neighbour or a
/// seed beats; a point improves at most once per round).
pub const MAX_PASS_ROUNDS: usize = 10;

/// Where a neighbour-pass re-solve starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Source {
    /// Another row's solution.
    Row(usize),
    /// A seed.
    Seed(usize),
}

/// Solves a batch of (target, warm state) pairs, results in the same order: how the neighbour
/// pass hands its re-solves to worker threads.
pub type BatchSolve<'a, T> = dyn FnMut(&[(Vector3<f64>, T)]) -> Result<Vec<RayResult<T>>> + 'a;

impl<S: RaySolver> BoundaryDriver<'_, S> {
    /// Whether row `j` holds a workspace point other rows may start from and are checked
    /// against (not failed, not excluded, not another shard's placeholder).
    fn is_found(&self, j: usize) -> bool {
        let p = &self.points[j];
        !matches!(p.label, PointLabel::Failed | PointLabel::Excluded)
            && p.status.is_some()
            && p.p.iter().all(|c| c.is_finite())
    }

    /// The rows the neighbour pass solves again now, each with its start: every row (failed
    /// ones too) whose target is closer, by more than the certificate tolerance, to another
    /// row's solution or to a seed than to its own solution; the start is the closest of
    /// those (rows before seeds, then the lower index, on ties).
    fn pass_candidates(&self) -> Vec<(usize, Source)> {
        let tol = self.settings.certificate_tol;
        let found: Vec<usize> = (0..self.points.len())
            .filter(|&j| self.is_found(j))
            .collect();
        let mut out = Vec::new();
        for (i, p) in self.points.iter().enumerate() {
            if p.status.is_none() {
                continue;
            }
            // A failed or excluded row has no workspace point of its own yet.
            let own = if matches!(p.label, PointLabel::Failed | PointLabel::Excluded) {
                f64::INFINITY
            } else {
                p.distance
            };
            let rows = found
                .iter()
                .filter(|&&j| j != i)
                .map(|&j| ((self.points[j].p - p.v).norm(), Source::Row(j)));
            let seeds = (self.seeds.points.iter().enumerate())
                .map(|(k, s)| ((s.p - p.v).norm(), Source::Seed(k)));
            let best = rows
                .chain(seeds)
                .fold(None, |b: Option<(f64, Source)>, c| match b {
                    Some(b) if b.0 <= c.0 => Some(b),
                    _ => Some(c),
                });
            if let Some((d, source)) = best
                && d < own - tol
            {
                out.push((i, source));
            }
        }
        out
    }

    /// The neighbour pass (phase [`Phase::Pass`]): in rounds, solve again every point whose
    /// target is closer to another point found or to a seed than to its own solution, from
    /// that point's state, and keep the result when it is closer. All re-solves of a round
    /// start from the solutions at the round's start (so `batch` may solve them in any order
    /// or in parallel: the result is the same); a start that did not help is not tried again
    /// unless that point changed. Ends after a round without improvement or
    /// [`MAX_PASS_ROUNDS`] rounds, then moves on (to the gaps, or to `Done`). `batch` solves
    /// a round's re-solves; None uses the driver's solver, one after the other.
    pub fn run_pass(&mut self, mut batch: Option<&mut BatchSolve<'_, S::State>>) -> Result<()> {
        let Phase::Pass { after_gaps } = self.phase else {
            return Ok(());
        };
        let after = if after_gaps { "gaps" } else { "sweep" };
        let t_pass = Instant::now();
        let mut tried: HashSet<(usize, Source, u64)> = HashSet::new();
        let key = |d: &Self, i: usize, source: Source| {
            let gen_of = match source {
                Source::Row(j) => d.points[j].distance.to_bits(),
                Source::Seed(_) => 0,
            };
            (i, source, gen_of)
        };
        for round in 1..=MAX_PASS_ROUNDS {
            let t0 = Instant::now();
            let candidates: Vec<(usize, Source)> = self
                .pass_candidates()
                .into_iter()
                .filter(|&(i, source)| !tried.contains(&key(self, i, source)))
                .collect();
            if candidates.is_empty() {
                break;
            }
            let mut jobs = Vec::with_capacity(candidates.len());
            let mut rows = Vec::with_capacity(candidates.len());
            for &(i, source) in &candidates {
                tried.insert(key(self, i, source));
                let state = match source {
                    Source::Row(j) => {
                        if self.states[j].is_none() {
                            let u = self.points[j].u.clone();
                            self.states[j] = self.solver.state_at(&u)?;
                        }
                        self.states[j].clone()
                    }
                    Source::Seed(k) => {
                        let s = &self.seeds.points[k];
                        self.solver.state_from_equilibrium(&s.point)
                    }
                };
                if let Some(state) = state {
                    jobs.push((self.points[i].v, state));
                    rows.push(i);
                }
            }
            let results = match batch.as_mut() {
                Some(solve) => solve(&jobs)?,
                // Each re-solve is a chain of its own (as in the threaded pass).
                None => jobs
                    .iter()
                    .map(|(v, st)| {
                        self.solver.begin_chain();
                        self.solver.solve_ray(*v, Some(st))
                    })
                    .collect::<Result<Vec<_>>>()?,
            };
            if results.len() > rows.len() {
                return Err(Error::Optimizer(format!(
                    "neighbour pass: {} results for {} re-solves",
                    results.len(),
                    rows.len()
                )));
            }
            // Fewer results: the batch was stopped (Ctrl-C); keep what was solved.
            let stopped = results.len() < rows.len();
            let mut improved = 0;
            for (i, res) in rows.iter().copied().zip(results) {
                let res = self.polished(res)?;
                self.counters.neighbour_resolves += 1;
                self.counters.ipopt_iterations += res.total_iterations;
                let p = &mut self.points[i];
                p.iterations += res.total_iterations;
                p.wall_seconds += res.wall_time.as_secs_f64();
                let own = if matches!(p.label, PointLabel::Failed | PointLabel::Excluded) {
                    f64::INFINITY
                } else {
                    p.distance
                };
                if acceptable(&res, self.settings.max_residual) && res.distance < own {
                    let labelled = self.label_and_contact(&res);
                    // A solution left out of the workspace improves nothing.
                    if labelled.0 != PointLabel::Excluded {
                        self.replace(i, res, labelled);
                        improved += 1;
                    }
                }
            }
            let r = PassRound {
                after,
                round,
                resolved: rows.len(),
                improved,
                seconds: t0.elapsed().as_secs_f64(),
            };
            log::info!(
                "neighbour pass after the {after}, round {round}: {} points solved again, {} improved, {:.2} s",
                r.resolved,
                r.improved,
                r.seconds
            );
            self.pass_rounds.push(r);
            if stopped {
                self.counters.neighbour_seconds += t_pass.elapsed().as_secs_f64();
                self.phase = Phase::Interrupted;
                return Ok(());
            }
            if improved == 0 {
                break;
            }
        }
        self.counters.neighbour_seconds += t_pass.elapsed().as_secs_f64();
        self.finish_pass();
        // The gaps start from rows that may have been put back by `restore`.
        self.rebuild_warm_states()?;
        Ok(())
    }

    /// Put a better solution of the neighbour pass into row `row`, with its label and
    /// self-contact flag ([`label_and_contact`](Self::label_and_contact)).
    fn replace(
        &mut self,
        row: usize,
        res: RayResult<S::State>,
        (label, self_contact): (PointLabel, bool),
    ) {
        *self.label_count(self.points[row].label) -= 1;
        *self.label_count(label) += 1;
        let p = &mut self.points[row];
        p.self_contact = self_contact;
        p.label = label;
        p.p = res.p_e;
        p.u = res.u;
        p.distance = res.distance;
        p.status = Some(res.status);
        p.residual = res.residual;
        p.start = PointStart::Neighbour;
        self.states[row] = res.state;
        self.counters.neighbour_wins += 1;
        self.updated.push(row);
        // A copy improved on its own is a copy no longer; the copies of this row follow it.
        self.copy_of[row] = None;
        self.refresh_copies(row);
    }

    /// The optimality certificate: every solved row (not failed) against every solution
    /// found and every seed, c_i = min_w ‖w − v_i‖ − d_i ≥ −tol ([`closest_point_check`]).
    pub fn certificate(&self) -> ClosestPointCheck {
        let found: Vec<usize> = (0..self.points.len())
            .filter(|&j| self.is_found(j))
            .collect();
        let promises: Vec<Promise> = found
            .iter()
            .map(|&i| Promise::of(&self.points[i]))
            .collect();
        let cloud: Vec<Vector3<f64>> = (found.iter().map(|&j| self.points[j].p))
            .chain(self.seeds.points.iter().map(|s| s.p))
            .collect();
        closest_point_check(&promises, &cloud, self.settings.certificate_tol)
    }
}
