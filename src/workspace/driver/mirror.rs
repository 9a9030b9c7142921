//! Mirror copies: rays (and through them gaps) whose targets are mirror images of earlier ones
//! under a symmetry of the model get the earlier solution mirrored instead of a solve.

use super::{BoundaryDriver, Phase};
use crate::error::{Error, Result};
use crate::fem::symmetry::Symmetry;
use crate::nlp::solver::RaySolver;
use crate::workspace::boundary::{BoundaryPoint, PointKind, PointStart};
use nalgebra::Vector3;

impl<'s, S: RaySolver> BoundaryDriver<'s, S> {
    /// Copy mirror-image solutions: with `symmetries` of the model
    /// ([`crate::fem::symmetry::symmetries`]), a ray whose target is, to 1e-9 of the radius,
    /// the mirror image of an earlier ray's target gets that ray's solution mirrored instead
    /// of a solve (a failed one is copied as failed, for the neighbour pass to retry), and a gap whose ends are the mirror images of
    /// an earlier gap's gets that gap's points mirrored. Does nothing when
    /// `settings.mirror` is false, for a shard, or when the sphere's centre is off the
    /// planes (no target is then another's image). Call before the first solve.
    pub fn with_symmetries(mut self, symmetries: Vec<Symmetry>) -> Self {
        if !self.settings.mirror || self.shard.is_some() || !self.points.is_empty() {
            return self;
        }
        let tol = 1e-9 * self.settings.radius;
        let n = self.rays.len();
        let mut mirror = vec![None; n];
        for (i, ray) in self.rays.iter().enumerate() {
            for (k, sym) in symmetries.iter().enumerate() {
                let image = sym.point(&ray.v);
                // The rays are few (at most MAX_RAYS): a linear search is fine.
                if let Some(j) = (0..i).find(|&j| (self.rays[j].v - image).norm() <= tol)
                    && mirror[i].is_none_or(|(j0, _)| j < j0)
                {
                    mirror[i] = Some((j, k));
                }
            }
        }
        // A copy's source must be solved, not a copy itself (possible only with two
        // symmetries, whose composition is not used): such a ray is solved.
        for i in 0..n {
            if mirror[i].is_some_and(|(j, _)| mirror[j].is_some()) {
                mirror[i] = None;
            }
        }
        let copies = mirror.iter().filter(|m| m.is_some()).count();
        if copies > 0 {
            for s in &symmetries {
                log::info!("model symmetry: {}", s.describe());
            }
            log::info!(
                "{copies} of {n} rays are mirror images of earlier rays: their solutions are copied"
            );
        }
        self.ray_mirror = mirror;
        self.symmetries = symmetries;
        self
    }

    /// The model's symmetries in use ([`with_symmetries`](Self::with_symmetries)).
    pub fn symmetries(&self) -> &[Symmetry] {
        &self.symmetries
    }

    /// For sweep ray `i` whose solution is copied: the ray it mirrors and the symmetry.
    pub fn ray_mirror(&self, i: usize) -> Option<(usize, usize)> {
        self.ray_mirror.get(i).copied().flatten()
    }

    /// For row `row`, while it is a mirrored copy: the row it copies and the symmetry.
    pub fn copy_of(&self, row: usize) -> Option<(usize, usize)> {
        self.copy_of.get(row).copied().flatten()
    }

    /// Record sweep ray `next` (the next one) as the mirror image of the ray it mirrors
    /// ([`ray_mirror`](Self::ray_mirror)), which is recorded: its tip, tensions and warm state
    /// mirrored, its own target and distance, start `mirror`, no iterations. Returns the row.
    pub fn record_ray_copy(&mut self, next: usize) -> Result<usize> {
        let Some((src, k)) = self.ray_mirror(next) else {
            return Err(Error::internal(
                format!("record_ray_copy({next}): ray {next} is not a mirror image"),
                "a ray whose mirror image was solved before it",
            ));
        };
        if self.phase != (Phase::Sweep { next }) {
            return Err(Error::internal(
                format!(
                    "record_ray_copy({next}) out of order: the driver is at {:?}",
                    self.phase
                ),
                format!("the driver at {:?}", Phase::Sweep { next }),
            ));
        }
        let ray = self.rays[next];
        let row = self.push_mirrored(src, k, ray.v);
        let p = &mut self.points[row];
        (p.kind, p.parent, p.theta_z, p.theta_x) = (PointKind::Ray, next, ray.theta_z, ray.theta_x);
        self.counters.ray_copies += 1;
        self.phase = Phase::Sweep { next: next + 1 };
        Ok(row)
    }

    /// Push a new row, the mirror image under symmetry `k` of row `src`, for target `v`
    /// (kind, parent and angles as `src`'s until the caller sets them).
    pub(super) fn push_mirrored(&mut self, src: usize, k: usize, v: Vector3<f64>) -> usize {
        let row = self.points.len();
        let mut p = self.points[src].clone();
        p.index = row;
        p.v = v;
        p.iterations = 0;
        p.wall_seconds = 0.0;
        p.start = PointStart::Mirror;
        let state = self.mirror_into(src, k, &mut p);
        *self.label_count(p.label) += 1;
        self.points.push(p);
        self.states.push(state);
        self.copy_of.push(Some((src, k)));
        row
    }

    /// Make `p` (a row for its own target `p.v`) the mirror image under symmetry `k` of row
    /// `src`: its label, tip, tensions, distance, status and residual. Returns the mirrored
    /// warm state.
    pub(super) fn mirror_into(
        &self,
        src: usize,
        k: usize,
        p: &mut BoundaryPoint,
    ) -> Option<S::State> {
        let (sym, q) = (&self.symmetries[k], &self.points[src]);
        p.label = q.label;
        p.p = sym.point(&q.p);
        p.u = sym.u(&q.u);
        p.distance = (p.p - p.v).norm();
        p.status = q.status;
        p.residual = q.residual;
        // The mirror image of a body that passes through itself passes through itself.
        p.self_contact = q.self_contact;
        self.states[src]
            .as_ref()
            .and_then(|st| self.solver.mirror_state(st, sym))
    }

    /// After row `src` changed (the neighbour pass), make its mirrored copies its mirror
    /// image again.
    pub(super) fn refresh_copies(&mut self, src: usize) {
        for row in 0..self.points.len() {
            let Some((s, k)) = self.copy_of(row).filter(|&(s, _)| s == src) else {
                continue;
            };
            let mut p = self.points[row].clone();
            let state = self.mirror_into(s, k, &mut p);
            *self.label_count(self.points[row].label) -= 1;
            *self.label_count(p.label) += 1;
            self.points[row] = p;
            self.states[row] = state;
            self.updated.push(row);
        }
    }
}
