//! Gaps (eq. 4): consecutive boundary points farther apart than r, filled with points on the
//! segment between them; repeated gaps get copies of the gap they repeat.

use super::{BoundaryDriver, Phase};
use crate::error::{Error, Result};
use crate::nlp::solver::{RayResult, RaySolver};
use crate::workspace::boundary::{PointKind, PointLabel, PointStart};
use crate::workspace::seeds::SeedWork;
use nalgebra::Vector3;
use serde::Serialize;

/// A detected gap between consecutive boundary points `a` and `b` (indices into the points).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Gap {
    /// Row of the earlier point.
    pub a: usize,
    /// Row of the later point.
    pub b: usize,
    /// Their distance (m).
    pub length: f64,
    /// `Some(i)`: the same segment as the earlier gap `i`, its two ends within half the
    /// certificate tolerance of gap i's (in either order). Rays that end on a vertex of the
    /// workspace return the same point, so one jump is often met again by other great
    /// circles. Its points are copies of gap i's (same targets, same solutions), not solved
    /// again.
    pub repeat_of: Option<usize>,
    /// The repeated gap runs the other way (this gap's `a` is gap i's `b`).
    pub reversed: bool,
    /// With `repeat_of`: `Some(s)` when this gap is the mirror image of gap i under the
    /// model's symmetry `s` ([`BoundaryDriver::symmetries`]) rather than the same segment: its
    /// points are gap i's, mirrored.
    pub mirror: Option<usize>,
}

impl<'s, S: RaySolver> BoundaryDriver<'s, S> {
    pub(super) fn start_gaps(&mut self) {
        self.detect_gaps();
        self.phase = if self.gaps.is_empty() {
            self.after_gaps()
        } else {
            Phase::Gaps { gap: 0, sample: 0 }
        };
    }

    /// The phase after gap filling: the second neighbour pass, or done.
    pub(super) fn after_gaps(&self) -> Phase {
        if self.settings.neighbour_pass && !self.gaps.is_empty() {
            Phase::Pass { after_gaps: true }
        } else {
            Phase::Done
        }
    }

    /// Target of sample `sample` of gap `gap`: evenly spaced on the segment between the gap's
    /// two boundary points.
    /// A repeated gap's targets are those of the gap it repeats (mirrored, for a mirror
    /// image).
    pub fn gap_target(&self, gap: usize, sample: usize) -> Vector3<f64> {
        if let Some((i, k)) = self.repeated_sample(gap, sample) {
            let v = self.gap_target(i, k);
            return match self.gaps[gap].mirror {
                Some(s) => self.symmetries[s].point(&v),
                None => v,
            };
        }
        let g = self.gaps[gap];
        let (pa, pb) = (self.points[g.a].p, self.points[g.b].p);
        let f = (sample + 1) as f64 / (self.settings.gap_samples + 1) as f64;
        pa + (pb - pa) * f
    }

    /// For a repeated gap, the gap and sample it copies.
    pub(super) fn repeated_sample(&self, gap: usize, sample: usize) -> Option<(usize, usize)> {
        let g = self.gaps[gap];
        let n_s = self.settings.gap_samples;
        g.repeat_of
            .map(|i| (i, if g.reversed { n_s - 1 - sample } else { sample }))
    }

    /// Row of sample `sample` of gap `gap` (rays first, then each gap's samples in order).
    pub(super) fn gap_row(&self, gap: usize, sample: usize) -> usize {
        self.rays.len() + gap * self.settings.gap_samples + sample
    }

    /// The gaps whose points are solved (not copies of another gap's), in order.
    pub fn solved_gaps(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.gaps.len()).filter(|&g| self.gaps[g].repeat_of.is_none())
    }

    /// While the next gap repeats an earlier one, record copies of that gap's points.
    pub(super) fn copy_repeated_gaps(&mut self) {
        while let Phase::Gaps { gap, sample: 0 } = self.phase {
            if self.gaps[gap].repeat_of.is_none() {
                return;
            }
            let g = self.gaps[gap];
            let parent = self.points[g.b].parent;
            let (tz, tx) = (self.points[g.b].theta_z, self.points[g.b].theta_x);
            for k in 0..self.settings.gap_samples {
                let (i, j) = self.repeated_sample(gap, k).expect("a repeated gap");
                let src = self.gap_row(i, j);
                if let Some(s) = g.mirror {
                    let v = self.gap_target(gap, k);
                    let row = self.push_mirrored(src, s, v);
                    let p = &mut self.points[row];
                    (p.parent, p.theta_z, p.theta_x) = (parent, tz, tx);
                    self.counters.gap_copies += 1;
                    continue;
                }
                let row = self.points.len();
                let mut p = self.points[src].clone();
                p.index = row;
                p.parent = parent;
                p.theta_z = tz;
                p.theta_x = tx;
                p.iterations = 0;
                p.wall_seconds = 0.0;
                p.start = PointStart::Copy;
                *self.label_count(p.label) += 1;
                self.points.push(p);
                self.states.push(self.states[src].clone());
                self.copy_of.push(None);
                self.counters.gap_copies += 1;
            }
            self.phase = self.after_gap(gap);
        }
    }

    /// The phase after the last sample of gap `gap`.
    pub(super) fn after_gap(&self, gap: usize) -> Phase {
        if gap + 1 < self.gaps.len() {
            Phase::Gaps {
                gap: gap + 1,
                sample: 0,
            }
        } else {
            self.after_gaps()
        }
    }

    /// The warm state for a gap sample: the previous sample of the same gap if it did not
    /// fail, else the gap's first boundary point. (Gaps are independent of each other.)
    pub fn gap_warm(&self, gap: usize, sample: usize) -> Option<&S::State> {
        self.gap_warm_row(gap, sample)
            .and_then(|i| self.states[i].as_ref())
    }

    pub(super) fn gap_warm_row(&self, gap: usize, sample: usize) -> Option<usize> {
        let g = self.gaps[gap];
        let prev = (sample > 0).then(|| self.points.len() - 1);
        prev.filter(|&i| self.points[i].label != PointLabel::Failed)
            .or(Some(g.a))
    }

    /// Record the solve of sample `sample` of gap `gap`, which must be the next one
    /// (`Phase::Gaps { gap, sample }`). Returns the row.
    pub fn record_gap(
        &mut self,
        gap: usize,
        sample: usize,
        res: RayResult<S::State>,
    ) -> Result<usize> {
        self.record_gap_seeded(gap, sample, res, SeedWork::default())
    }

    /// [`record_gap`](Self::record_gap) of a solve done by [`solve_seeded`](crate::workspace::seeds::solve_seeded).
    pub fn record_gap_seeded(
        &mut self,
        gap: usize,
        sample: usize,
        res: RayResult<S::State>,
        work: SeedWork,
    ) -> Result<usize> {
        if self.phase != (Phase::Gaps { gap, sample }) {
            return Err(Error::internal(
                format!(
                    "record_gap({gap}, {sample}) out of order: the driver is at {:?}",
                    self.phase
                ),
                format!("the driver at {:?}", Phase::Gaps { gap, sample }),
            ));
        }
        let g = self.gaps[gap];
        let n_s = self.settings.gap_samples;
        let res = self.polished(res)?;
        let parent = self.points[g.b].parent;
        let (tz, tx) = (self.points[g.b].theta_z, self.points[g.b].theta_x);
        let row = self.record(res, PointKind::Gap, parent, tz, tx);
        self.note_seed_work(row, work);
        self.counters.gap_solves += 1;
        self.phase = if sample + 1 < n_s {
            Phase::Gaps {
                gap,
                sample: sample + 1,
            }
        } else {
            self.after_gap(gap)
        };
        self.copy_repeated_gaps();
        Ok(row)
    }

    pub(super) fn detect_gaps(&mut self) {
        let n = self.rays.len();
        let good: Vec<usize> = (0..n)
            .filter(|&i| self.points[i].label == PointLabel::Boundary)
            .collect();
        // Default r: three times the arc one ray step sweeps on a sphere the size of the
        // boundary found (its bounding-box diagonal): a gap is a jump of several ray steps.
        // (The median spacing would be useless here: rays that end on a vertex of the
        // workspace, where tensions sit at their bounds, all return the same point.)
        let r = self.settings.gap_threshold.unwrap_or_else(|| {
            let mut lo = Vector3::repeat(f64::INFINITY);
            let mut hi = Vector3::repeat(f64::NEG_INFINITY);
            for &i in &good {
                lo = lo.inf(&self.points[i].p);
                hi = hi.sup(&self.points[i].p);
            }
            let extent = if good.is_empty() {
                0.0
            } else {
                (hi - lo).norm()
            };
            3.0 * std::f64::consts::PI * extent / self.settings.n_z as f64
        });
        self.gap_threshold = Some(r);
        if self.settings.gap_samples == 0 {
            return;
        }
        // Ends closer than this are the same point: a copied gap point is then also within
        // the certificate tolerance of the answer for the gap's own target.
        let same = 0.5 * self.settings.certificate_tol;
        // An earlier gap's ends as they are (None) or mirrored by each symmetry.
        let maps: Vec<Option<usize>> = std::iter::once(None)
            .chain((0..self.symmetries.len()).map(Some))
            .collect();
        for w in good.windows(2) {
            let (pa, pb) = (self.points[w[0]].p, self.points[w[1]].p);
            let d = (pb - pa).norm();
            if d > r && r > 0.0 {
                // The same segment as an earlier solved gap, or its mirror image.
                let repeat = self.gaps.iter().enumerate().find_map(|(i, g)| {
                    if g.repeat_of.is_some() {
                        return None;
                    }
                    maps.iter().find_map(|&m| {
                        let map = |p: Vector3<f64>| match m {
                            Some(s) => self.symmetries[s].point(&p),
                            None => p,
                        };
                        let (qa, qb) = (map(self.points[g.a].p), map(self.points[g.b].p));
                        if (pa - qa).norm() <= same && (pb - qb).norm() <= same {
                            Some((i, false, m))
                        } else if (pa - qb).norm() <= same && (pb - qa).norm() <= same {
                            Some((i, true, m))
                        } else {
                            None
                        }
                    })
                });
                self.gaps.push(Gap {
                    a: w[0],
                    b: w[1],
                    length: d,
                    repeat_of: repeat.map(|r| r.0),
                    reversed: repeat.is_some_and(|r| r.1),
                    mirror: repeat.and_then(|r| r.2),
                });
            }
        }
        self.counters.gaps = self.gaps.len();
        if !self.gaps.is_empty() {
            log::info!(
                "{} gaps longer than r = {r:.3e} m: filling each with {} points",
                self.gaps.len(),
                self.settings.gap_samples
            );
        }
    }
}
