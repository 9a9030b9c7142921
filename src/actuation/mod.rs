//! Actuation: what the inputs u drive. Actuator `k` adds `u_k g_k(q)` to the total potential,
//! so its generalized force on the body is `u_k ∇g_k(q)` and its stiffness `u_k ∇²g_k(q)`
//! (both symmetric and exact: every actuator here is conservative).
//!
//! Kinds ([`Actuator`]):
//! - a tendon (cable) routed through guide points embedded in the mesh ([`tendon`]):
//!   `g = L(q)`, its length; `u` is its tension (N).
//!
//! Everything above this module — assembly, the static solver, both ray solvers, the forward
//! method, symmetry detection, reports — uses actuators through [`Actuator`]'s methods only and
//! never asks which kind one is, so a new kind is a new variant here.
//!
//! The derivatives come in *groups*: sets of nodes whose second derivative of `g` is one dense
//! block (a tendon's segment). [`Actuator::groups`] lists them once, for the stiffness pattern
//! and scatter maps; the Hessian and its derivative are handed out group by group.

pub mod cavity;
pub mod tendon;

use nalgebra::{Matrix3, Vector3};
pub use tendon::{Tendon, TendonPoint};

/// The kinds of actuator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ActuatorKind {
    /// A tendon (cable): g = its length, u = its tension (N).
    Tendon,
}

impl ActuatorKind {
    /// Name in files and reports (`tendon`).
    pub fn as_str(self) -> &'static str {
        match self {
            ActuatorKind::Tendon => "tendon",
        }
    }

    /// Unit of the input u (`N`).
    pub fn unit(self) -> &'static str {
        match self {
            ActuatorKind::Tendon => "N",
        }
    }

    /// What the input u is (`tension`).
    pub fn input(self) -> &'static str {
        match self {
            ActuatorKind::Tendon => "tension",
        }
    }
}

/// One actuator with its input bounds.
#[derive(Debug, Clone, PartialEq)]
pub enum Actuator {
    /// A tendon.
    Tendon(Tendon),
}

impl From<Tendon> for Actuator {
    fn from(t: Tendon) -> Actuator {
        Actuator::Tendon(t)
    }
}

impl Actuator {
    /// Its kind.
    pub fn kind(&self) -> ActuatorKind {
        match self {
            Actuator::Tendon(_) => ActuatorKind::Tendon,
        }
    }

    /// Name for reports.
    pub fn name(&self) -> &str {
        match self {
            Actuator::Tendon(t) => &t.name,
        }
    }

    /// Lower bound of the input (the kind's [unit](ActuatorKind::unit)).
    pub fn lower(&self) -> f64 {
        match self {
            Actuator::Tendon(t) => t.min_tension,
        }
    }

    /// Upper bound of the input.
    pub fn upper(&self) -> f64 {
        match self {
            Actuator::Tendon(t) => t.max_tension,
        }
    }

    /// The tendon, if this is one.
    pub fn as_tendon(&self) -> Option<&Tendon> {
        match self {
            Actuator::Tendon(t) => Some(t),
        }
    }

    /// `g(x)` at node positions `x` (a tendon's length, m).
    pub fn value(&self, x: &[Vector3<f64>]) -> f64 {
        match self {
            Actuator::Tendon(t) => t.length(x),
        }
    }

    /// Calls `f(node, ∂g/∂x_node)` for every node contribution (a node may appear several
    /// times; the caller sums).
    pub fn for_each_gradient(&self, x: &[Vector3<f64>], f: impl FnMut(usize, Vector3<f64>)) {
        match self {
            Actuator::Tendon(t) => t.for_each_gradient(x, f),
        }
    }

    /// The node sets of the dense blocks of `∇²g` (sorted, deduplicated), in group order.
    pub fn groups(&self) -> Vec<Vec<usize>> {
        match self {
            Actuator::Tendon(t) => t.coupled_node_sets(),
        }
    }

    /// Calls `f(node_i, node_j, ∂²g_group/∂x_i∂x_j)` for every pair of node contributions of
    /// group `group` (both orders).
    pub fn for_each_group_hessian(
        &self,
        group: usize,
        x: &[Vector3<f64>],
        f: impl FnMut(usize, usize, Matrix3<f64>),
    ) {
        match self {
            Actuator::Tendon(t) => t.for_each_segment_hessian(group, x, f),
        }
    }

    /// Calls `f(node, (∇²g · dir)_node)` for every node contribution: the Hessian-vector
    /// product without forming the Hessian.
    pub fn for_each_hessian_vector(
        &self,
        x: &[Vector3<f64>],
        dir: &[Vector3<f64>],
        f: impl FnMut(usize, Vector3<f64>),
    ) {
        match self {
            Actuator::Tendon(t) => t.for_each_hessian_vector(x, dir, f),
        }
    }

    /// Calls `f(node_i, node_j, D)` with `D = d/dε ∂²g_group/∂x_i∂x_j (x + ε dir)` for every
    /// pair of node contributions of group `group` (both orders): the third derivative
    /// contracted with `dir`.
    pub fn for_each_group_hessian_derivative(
        &self,
        group: usize,
        x: &[Vector3<f64>],
        dir: &[Vector3<f64>],
        f: impl FnMut(usize, usize, Matrix3<f64>),
    ) {
        match self {
            Actuator::Tendon(t) => t.for_each_segment_hessian_derivative(group, x, dir, f),
        }
    }

    /// Nodes this actuator acts through (sorted, deduplicated), for sparsity patterns.
    pub fn nodes(&self) -> Vec<usize> {
        match self {
            Actuator::Tendon(t) => t.nodes(),
        }
    }

    /// Whether `other` is this actuator's image under the point map `map` (a mirror): same
    /// kind and bounds, and its geometry at rest (node positions `x`) is the image of this
    /// one's within `tol` (m). For a tendon: its polyline, point by point.
    pub fn is_image(
        &self,
        other: &Actuator,
        x: &[Vector3<f64>],
        map: impl Fn(&Vector3<f64>) -> Vector3<f64>,
        tol: f64,
    ) -> bool {
        if self.kind() != other.kind()
            || self.lower() != other.lower()
            || self.upper() != other.upper()
        {
            return false;
        }
        match (self, other) {
            (Actuator::Tendon(a), Actuator::Tendon(b)) => {
                a.points.len() == b.points.len()
                    && a.points
                        .iter()
                        .zip(&b.points)
                        .all(|(p, o)| (map(&p.position(x)) - o.position(x)).norm() <= tol)
            }
        }
    }
}
