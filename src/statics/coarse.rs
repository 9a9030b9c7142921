//! A coarser model of the same body and loads, and the map of its displacements onto a finer
//! model's nodes: the start of a cold static solve (nested iteration).
//!
//! Newton's method from rest spends most of its iterations finding the large rotation of a
//! slender body (the 3-tendon trunk at 100 N curls 84 mm sideways: 27 iterations on the default
//! quadratic mesh). Those iterations are as many on a coarse mesh of the same body, where they
//! cost a fraction. A cold solve therefore solves on the coarse model first (recursively, from
//! its own coarser model), carries the coarse displacement field over to the fine nodes with
//! the coarse elements' shape functions, and runs Newton on the fine model from there. The fine
//! equilibrium and its tolerance are the same as without the coarse start; only the iterations
//! that reach it differ.

use crate::error::{Error, Result};
use crate::fem::assembly::NONE;
use crate::fem::model::FeModel;
use crate::mesh::locate::PointLocator;
use nalgebra::Vector3;

/// The map of a coarser model's displacements onto a finer model's free dofs (the level that
/// holds both is [`crate::statics::model::Level`]).
#[derive(Debug, Clone)]
pub struct Prolongation {
    /// Per fine node, its range in `from` (coarse node, weight).
    starts: Vec<usize>,
    from: Vec<(u32, f64)>,
}

impl Prolongation {
    /// Map `coarse` onto `fine`: every fine node is located in the coarse mesh at rest (a node
    /// just outside it, on a curved surface the coarse elements approximate less closely, takes
    /// the nearest coarse element's shape functions continued outside). Errors when a free fine
    /// node is farther than about one element from the coarse mesh (the meshes are not of the
    /// same body).
    pub fn new(coarse: &FeModel, fine: &FeModel) -> Result<Prolongation> {
        let locator = PointLocator::new(&coarse.mesh);
        let mut starts = Vec::with_capacity(fine.mesh.n_nodes() + 1);
        let mut from = Vec::new();
        starts.push(0);
        for (node, x) in fine.mesh.nodes.iter().enumerate() {
            let free = (0..3).any(|i| fine.dof_map[3 * node + i] != NONE);
            if free {
                let p = locator.locate_or_extend(&coarse.mesh, x).ok_or_else(|| {
                    Error::InvalidArgument(format!(
                        "coarse model: fine node {node} at ({:.6}, {:.6}, {:.6}) m is not in or \
                         next to the coarse mesh",
                        x[0], x[1], x[2]
                    ))
                })?;
                from.extend(p.node_weights().map(|(n, w)| (n as u32, w)));
            }
            starts.push(from.len());
        }
        Ok(Prolongation { starts, from })
    }

    /// The fine displacements (free dofs of `fine`) interpolated from the coarse ones `qc`
    /// (free dofs of `coarse`), for the two models the map was made for.
    pub fn prolong(&self, coarse: &FeModel, fine: &FeModel, qc: &[f64]) -> Vec<f64> {
        let cm = coarse;
        let coarse_d = |n: usize| {
            Vector3::from_fn(|i, _| match cm.dof_map[3 * n + i] {
                NONE => 0.0,
                k => qc[k as usize],
            })
        };
        let mut q = vec![0.0; fine.n_free];
        for node in 0..self.starts.len() - 1 {
            let range = self.starts[node]..self.starts[node + 1];
            if range.is_empty() {
                continue;
            }
            let d: Vector3<f64> = self.from[range]
                .iter()
                .map(|&(n, w)| coarse_d(n as usize) * w)
                .sum();
            for i in 0..3 {
                let k = fine.dof_map[3 * node + i];
                if k != NONE {
                    q[k as usize] = d[i];
                }
            }
        }
        q
    }
}
