//! Actuation: what the inputs u drive. Actuator `k` adds `u_k g_k(q)` to the total potential,
//! so its generalized force on the body is `u_k ∇g_k(q)` and its stiffness `u_k ∇²g_k(q)`
//! (both symmetric and exact: every actuator here is conservative).
//!
//! Kinds ([`Actuator`]):
//! - a tendon (cable) routed through guide points embedded in the mesh ([`tendon`]):
//!   `g = L(q)`, its length; `u` is its tension (N);
//! - a pressurized cavity ([`cavity`]): `g = −V(q)`, minus the volume its wall encloses; `u`
//!   is its gauge pressure (Pa). The pressure is a follower load derived from this potential,
//!   so its stiffness `−u ∇²V` is symmetric and enters the tangent exactly.
//!
//! Everything above this module — assembly, the static solver, both ray solvers, the forward
//! method, symmetry detection, reports — uses actuators through [`Actuator`]'s methods only and
//! never asks which kind one is, so a new kind is a new variant here.
//!
//! The derivatives come in *groups*: sets of nodes whose second derivative of `g` is one dense
//! block (a tendon's segment, a cavity's face). [`Actuator::groups`] lists them once, for the stiffness pattern
//! and scatter maps; the Hessian and its derivative are handed out group by group.

pub mod cavity;
pub mod tendon;

pub use cavity::{Cavity, CavitySurface};
use nalgebra::{Matrix3, Vector3};
pub use tendon::{Tendon, TendonPoint};

/// The kinds of actuator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ActuatorKind {
    /// A tendon (cable): g = its length, u = its tension (N).
    Tendon,
    /// A pressurized cavity: g = −(its volume), u = its gauge pressure (Pa).
    Cavity,
}

impl ActuatorKind {
    /// Name in files and reports (`tendon`).
    pub fn as_str(self) -> &'static str {
        match self {
            ActuatorKind::Tendon => "tendon",
            ActuatorKind::Cavity => "cavity",
        }
    }

    /// Unit of the input u (`N`).
    pub fn unit(self) -> &'static str {
        match self {
            ActuatorKind::Tendon => "N",
            ActuatorKind::Cavity => "Pa",
        }
    }

    /// What the input u is (`tension`).
    pub fn input(self) -> &'static str {
        match self {
            ActuatorKind::Tendon => "tension",
            ActuatorKind::Cavity => "pressure",
        }
    }
}

/// The actuators' names, comma separated (`"t1, t2, c1"`), for messages about input vectors.
pub fn names(actuators: &[Actuator]) -> String {
    actuators
        .iter()
        .map(Actuator::name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// One actuator with its input bounds.
#[derive(Debug, Clone, PartialEq)]
pub enum Actuator {
    /// A tendon.
    Tendon(Tendon),
    /// A pressurized cavity.
    Cavity(Cavity),
}

impl From<Cavity> for Actuator {
    fn from(c: Cavity) -> Actuator {
        Actuator::Cavity(c)
    }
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
            Actuator::Cavity(_) => ActuatorKind::Cavity,
        }
    }

    /// Name for reports.
    pub fn name(&self) -> &str {
        match self {
            Actuator::Tendon(t) => &t.name,
            Actuator::Cavity(c) => &c.name,
        }
    }

    /// Lower bound of the input (the kind's [unit](ActuatorKind::unit)).
    pub fn lower(&self) -> f64 {
        match self {
            Actuator::Tendon(t) => t.min_tension,
            Actuator::Cavity(c) => c.min_pressure,
        }
    }

    /// Upper bound of the input.
    pub fn upper(&self) -> f64 {
        match self {
            Actuator::Tendon(t) => t.max_tension,
            Actuator::Cavity(c) => c.max_pressure,
        }
    }

    /// Why `u` is not an input of this actuator, in words (`"tendon t1 is 500 N, outside its
    /// bounds [0, 100] N"`); None when it lies within the bounds (NaN does not).
    pub fn bounds_problem(&self, u: f64) -> Option<String> {
        if u >= self.lower() && u <= self.upper() {
            return None;
        }
        let unit = self.kind().unit();
        Some(format!(
            "{} {} is {u} {unit}, outside its bounds [{}, {}] {unit}",
            self.kind().as_str(),
            self.name(),
            self.lower(),
            self.upper()
        ))
    }

    /// The tendon, if this is one.
    pub fn as_tendon(&self) -> Option<&Tendon> {
        match self {
            Actuator::Tendon(t) => Some(t),
            Actuator::Cavity(_) => None,
        }
    }

    /// The cavity, if this is one.
    pub fn as_cavity(&self) -> Option<&Cavity> {
        match self {
            Actuator::Cavity(c) => Some(c),
            Actuator::Tendon(_) => None,
        }
    }

    /// `g(x)` at node positions `x` (a tendon's length in m, minus a cavity's volume in m³).
    pub fn value(&self, x: &[Vector3<f64>]) -> f64 {
        match self {
            Actuator::Tendon(t) => t.length(x),
            Actuator::Cavity(c) => -c.surface.volume(x),
        }
    }

    /// Calls `f(node, ∂g/∂x_node)` for every node contribution (a node may appear several
    /// times; the caller sums).
    pub fn for_each_gradient(&self, x: &[Vector3<f64>], mut f: impl FnMut(usize, Vector3<f64>)) {
        match self {
            Actuator::Tendon(t) => t.for_each_gradient(x, f),
            Actuator::Cavity(c) => c.surface.for_each_gradient(x, |n, g| f(n, -g)),
        }
    }

    /// The node sets of the dense blocks of `∇²g` (sorted, deduplicated), in group order.
    pub fn groups(&self) -> Vec<Vec<usize>> {
        match self {
            Actuator::Tendon(t) => t.coupled_node_sets(),
            Actuator::Cavity(c) => c
                .surface
                .faces()
                .iter()
                .map(|f| {
                    let mut v = f.clone();
                    v.sort_unstable();
                    v.dedup();
                    v
                })
                .collect(),
        }
    }

    /// Calls `f(node_i, node_j, ∂²g_group/∂x_i∂x_j)` for every pair of node contributions of
    /// group `group` (both orders).
    pub fn for_each_group_hessian(
        &self,
        group: usize,
        x: &[Vector3<f64>],
        mut f: impl FnMut(usize, usize, Matrix3<f64>),
    ) {
        match self {
            Actuator::Tendon(t) => t.for_each_segment_hessian(group, x, f),
            Actuator::Cavity(c) => c
                .surface
                .for_each_face_hessian(group, x, |a, b, h| f(a, b, -h)),
        }
    }

    /// Calls `f(node, (∇²g · dir)_node)` for every node contribution: the Hessian-vector
    /// product without forming the Hessian.
    pub fn for_each_hessian_vector(
        &self,
        x: &[Vector3<f64>],
        dir: &[Vector3<f64>],
        mut f: impl FnMut(usize, Vector3<f64>),
    ) {
        match self {
            Actuator::Tendon(t) => t.for_each_hessian_vector(x, dir, f),
            Actuator::Cavity(c) => c.surface.for_each_hessian_vector(x, dir, |n, v| f(n, -v)),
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
        mut f: impl FnMut(usize, usize, Matrix3<f64>),
    ) {
        match self {
            Actuator::Tendon(t) => t.for_each_segment_hessian_derivative(group, x, dir, f),
            Actuator::Cavity(c) => {
                c.surface
                    .for_each_face_hessian_derivative(group, x, dir, |a, b, h| f(a, b, -h))
            }
        }
    }

    /// Nodes this actuator acts through (sorted, deduplicated), for sparsity patterns.
    pub fn nodes(&self) -> Vec<usize> {
        match self {
            Actuator::Tendon(t) => t.nodes(),
            Actuator::Cavity(c) => c.surface.nodes(),
        }
    }

    /// Whether `other` is this actuator's image under the point map `map` (a mirror): same
    /// kind and bounds, and its geometry at rest (node positions `x`) is the image of this
    /// one's within `tol` (m). For a tendon: its polyline, point by point; for a cavity: the
    /// centroids of its faces, as a set.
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
            (Actuator::Cavity(a), Actuator::Cavity(b)) => {
                let centroids = |c: &Cavity| -> Vec<Vector3<f64>> {
                    c.surface
                        .faces()
                        .iter()
                        .map(|f| f.iter().map(|&n| x[n]).sum::<Vector3<f64>>() / f.len() as f64)
                        .collect()
                };
                let (mine, theirs) = (centroids(a), centroids(b));
                mine.len() == theirs.len()
                    && mine
                        .iter()
                        .all(|p| theirs.iter().any(|o| (map(p) - o).norm() <= tol))
            }
            _ => false,
        }
    }
}

/// Dense forms of node-by-node derivatives, for the kinds' derivative tests.
#[cfg(test)]
pub(crate) mod testing {
    use nalgebra::{Matrix3, Vector3};

    /// A gradient handed out node by node (`each(f)` calls `f(node, ∂/∂x_node)`, a node
    /// possibly several times) as a flat vector over `n_nodes` nodes.
    pub(crate) fn flat_gradient(
        n_nodes: usize,
        each: impl FnOnce(&mut dyn FnMut(usize, Vector3<f64>)),
    ) -> Vec<f64> {
        let mut g = vec![0.0; 3 * n_nodes];
        each(&mut |n, v| {
            for i in 0..3 {
                g[3 * n + i] += v[i];
            }
        });
        g
    }

    /// A dense `n × n` matrix (`n` = 3 × node count) assembled from node-pair blocks.
    pub(crate) fn dense(
        n: usize,
        each: impl FnOnce(&mut dyn FnMut(usize, usize, Matrix3<f64>)),
    ) -> Vec<f64> {
        let mut h = vec![0.0; n * n];
        each(&mut |a, b, m| {
            for i in 0..3 {
                for j in 0..3 {
                    h[(3 * a + i) * n + 3 * b + j] += m[(i, j)];
                }
            }
        });
        h
    }
}
