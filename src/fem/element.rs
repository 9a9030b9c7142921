//! Tetrahedral elements of either order behind one abstraction: node lists, quadrature
//! weights and shape-function gradients at quadrature points, precomputed at rest.
//!
//! With rest positions `X_a` and reference gradients `∂N_a/∂ξ` (see [`crate::mesh::shape`]),
//! each quadrature point `g` of element `e` has the Jacobian `J_g = Σ_a X_a ⊗ ∂N_a/∂ξ`, the
//! weight `w_g det J_g` (m³) and the physical gradients `∇N_a = J_g⁻ᵀ ∂N_a/∂ξ` (1/m). The
//! deformation gradient there is `F_g = I + Σ_a u_a ⊗ ∇N_a`; for a strain-energy density
//! `W(F)` the element energy is `Σ_g w_g det J_g W(F_g)`, the nodal internal force
//! `f_a = Σ_g w_g det J_g P_g ∇N_a` (`P = ∂W/∂F`) and the stiffness block
//! `K_ab[i][j] = Σ_g w_g det J_g Σ_kl A_g[(i,k),(j,l)] ∇N_a[k] ∇N_b[l]` (`A = ∂P/∂F`).
//!
//! Quadrature rules:
//! - linear tetrahedron (4 nodes): the centroid rule (1 point, weight 1/6). `∇N_a` is constant,
//!   so the stiffness integrand of a straight element is constant and the rule is exact.
//! - quadratic tetrahedron (10 nodes): the symmetric 4-point rule of degree 2 (Hammer, Marlowe
//!   and Stroud 1956; points at barycentric coordinates `(α, β, β, β)` and permutations,
//!   `α = (5 + 3√5)/20`, `β = (5 − √5)/20`, weights 1/24). On a straight-sided element `∇N_a`
//!   is linear, so the linear-elastic stiffness integrand `∇N_aᵀ C ∇N_b` is quadratic and this
//!   rule integrates it exactly; so is the consistent body load `∫ N_a ρ g dV` (N_a quadratic).
//!   It is the lowest-order exact rule: fewer points under-integrate (the 1-point rule leaves
//!   hourglass modes), more cost material evaluations without changing a linear answer.
//!
//! Element order is data here: assembly, loads, Hessians and reports loop over
//! [`Elements::get`]'s nodes and quadrature points and never ask which order they have.

use crate::mesh::shape::{self, MAX_NODES};
use crate::mesh::{Order, TetMesh};
use nalgebra::{Matrix3, SMatrix, Vector3};

/// Largest element matrix side (3 × 10 dofs).
pub const MAX_DOFS: usize = 3 * MAX_NODES;

/// A quadrature rule on the reference tetrahedron: barycentric points and weights (the weights
/// sum to the reference volume 1/6).
#[derive(Debug, Clone, Copy)]
pub struct Quadrature {
    /// Barycentric coordinates of the points.
    pub points: &'static [[f64; 4]],
    /// Weights.
    pub weights: &'static [f64],
}

const A4: f64 = 0.585_410_196_624_968_5; // (5 + 3√5) / 20
const B4: f64 = 0.138_196_601_125_010_5; // (5 − √5) / 20

/// The rule used for each order (see the module docs for why).
pub fn quadrature(order: Order) -> Quadrature {
    match order {
        Order::Linear => Quadrature {
            points: &[[0.25; 4]],
            weights: &[1.0 / 6.0],
        },
        Order::Quadratic => Quadrature {
            points: &[
                [A4, B4, B4, B4],
                [B4, A4, B4, B4],
                [B4, B4, A4, B4],
                [B4, B4, B4, A4],
            ],
            weights: &[1.0 / 24.0; 4],
        },
    }
}

/// The elements of a mesh, precomputed at rest (flat storage: no allocation per element).
#[derive(Debug, Clone, PartialEq)]
pub struct Elements {
    /// Element order.
    pub order: Order,
    /// Nodes per element (4 or 10).
    pub n_nodes: usize,
    /// Quadrature points per element.
    pub n_qp: usize,
    nodes: Vec<usize>,
    weights: Vec<f64>,
    grads: Vec<Vector3<f64>>,
    shape: Vec<[f64; MAX_NODES]>,
}

/// One element: its nodes and, per quadrature point, the weight and the gradients.
#[derive(Debug, Clone, Copy)]
pub struct Element<'a> {
    /// Node indices into the mesh (4 or 10).
    pub nodes: &'a [usize],
    /// Quadrature weights times det J (m³), one per point; they sum to the element volume.
    pub weights: &'a [f64],
    grads: &'a [Vector3<f64>],
    shape: &'a [[f64; MAX_NODES]],
}

impl Elements {
    /// Precompute every element of `mesh`. Errors with the ids of the elements whose Jacobian
    /// is not positive at a quadrature point or (quadratic) at a corner: degenerate, inverted
    /// or too strongly curved elements.
    pub fn try_new(mesh: &TetMesh) -> Result<Elements, Vec<usize>> {
        let order = mesh.order();
        let rule = quadrature(order);
        let nn = order.nodes_per_element();
        let nq = rule.points.len();
        let ne = mesh.n_tets();
        let mut out = Elements {
            order,
            n_nodes: nn,
            n_qp: nq,
            nodes: Vec::with_capacity(ne * nn),
            weights: Vec::with_capacity(ne * nq),
            grads: Vec::with_capacity(ne * nq * nn),
            shape: Vec::with_capacity(nq),
        };
        // Reference values and gradients at the points, and gradients at the corners for the
        // validity check of curved elements.
        let mut ref_grads = Vec::with_capacity(nq);
        for l in rule.points {
            let (mut n, mut g) = ([0.0; MAX_NODES], [Vector3::zeros(); MAX_NODES]);
            shape::values(order, l, &mut n);
            shape::gradients(order, l, &mut g);
            out.shape.push(n);
            ref_grads.push(g);
        }
        let corner_grads: Vec<[Vector3<f64>; MAX_NODES]> = (0..4)
            .map(|c| {
                let mut l = [0.0; 4];
                l[c] = 1.0;
                let mut g = [Vector3::zeros(); MAX_NODES];
                shape::gradients(order, &l, &mut g);
                g
            })
            .collect();
        let mut bad = Vec::new();
        for e in 0..ne {
            let start = out.nodes.len();
            out.nodes.extend(mesh.element_nodes(e));
            let x: Vec<Vector3<f64>> = out.nodes[start..].iter().map(|&n| mesh.nodes[n]).collect();
            let jac = |g: &[Vector3<f64>; MAX_NODES]| -> Matrix3<f64> {
                (0..nn).map(|a| x[a] * g[a].transpose()).sum()
            };
            // det J must stay positive at the corners too (a quadratic element's Jacobian varies).
            let scale = (x[1] - x[0]).norm().powi(3);
            let mut ok = order == Order::Linear
                || corner_grads
                    .iter()
                    .all(|g| jac(g).determinant() > 1e-10 * scale);
            for (g, &w) in ref_grads.iter().zip(rule.weights) {
                let j = jac(g);
                let det = j.determinant();
                let inv_t = j.try_inverse().map(|m| m.transpose());
                match inv_t {
                    Some(inv_t) if det > 0.0 && ok => {
                        out.weights.push(w * det);
                        out.grads.extend((0..nn).map(|a| inv_t * g[a]));
                    }
                    _ => {
                        ok = false;
                        out.weights.push(0.0);
                        out.grads.extend((0..nn).map(|_| Vector3::zeros()));
                    }
                }
            }
            if !ok {
                bad.push(e);
            }
        }
        if bad.is_empty() { Ok(out) } else { Err(bad) }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.weights.len() / self.n_qp
    }

    /// True when there are no elements.
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// Element `e`.
    pub fn get(&self, e: usize) -> Element<'_> {
        let (nn, nq) = (self.n_nodes, self.n_qp);
        Element {
            nodes: &self.nodes[e * nn..(e + 1) * nn],
            weights: &self.weights[e * nq..(e + 1) * nq],
            grads: &self.grads[e * nq * nn..(e + 1) * nq * nn],
            shape: &self.shape,
        }
    }

    /// All elements in order.
    pub fn iter(&self) -> impl Iterator<Item = Element<'_>> {
        (0..self.len()).map(|e| self.get(e))
    }
}

/// Element matrix storage: `(3 n) × (3 n)` row-major, local dof order `3 a + i`.
pub type ElementBuffer = [f64; PACKED_DOFS];

/// Values in the packed lower triangle of an `n × n` symmetric matrix.
pub const fn packed(n: usize) -> usize {
    n * (n + 1) / 2
}

/// Values in the packed lower triangle of the largest element matrix.
pub const PACKED_DOFS: usize = packed(MAX_DOFS);

impl<'a> Element<'a> {
    /// Rest volume (m³).
    pub fn volume(&self) -> f64 {
        self.weights.iter().sum()
    }

    /// Number of dofs (3 per node).
    pub fn n_dofs(&self) -> usize {
        3 * self.nodes.len()
    }

    /// Gradients `∇N_a` (1/m) at quadrature point `g`.
    pub fn grads(&self, g: usize) -> &'a [Vector3<f64>] {
        let nn = self.nodes.len();
        &self.grads[g * nn..(g + 1) * nn]
    }

    /// Shape-function values `N_a` at quadrature point `g`.
    pub fn shape(&self, g: usize) -> &'a [f64] {
        &self.shape[g][..self.nodes.len()]
    }

    /// `Σ_g w_g det J_g N_a(ξ_g)` for every node `a` (m³): the consistent load of a unit body
    /// force density. For a linear element `V/4` each; for a straight quadratic one `−V/20` at
    /// the corners and `V/5` at the mid-edge nodes.
    pub fn load_weights(&self, out: &mut [f64]) {
        out[..self.nodes.len()].iter_mut().for_each(|v| *v = 0.0);
        for (g, &w) in self.weights.iter().enumerate() {
            for (o, n) in out.iter_mut().zip(self.shape(g)) {
                *o += w * n;
            }
        }
    }

    /// Gradient `H = ∂u/∂X = Σ_{a≥1} (u_a − u_0) ⊗ ∇N_a` at quadrature point `g` of the node
    /// field `u` (indexed by mesh node), using `Σ_a ∇N_a = 0`. Differences of neighbouring
    /// displacements are small where the strain is small, so H stays accurate to round-off
    /// even under tiny loads; the materials take H directly (`Material::*_grad`) so that
    /// `F = I + H` never rounds it.
    #[allow(non_snake_case)]
    pub fn displacement_gradient(&self, g: usize, u: &[Vector3<f64>]) -> Matrix3<f64> {
        let grads = self.grads(g);
        let u0 = u[self.nodes[0]];
        let mut H = Matrix3::zeros();
        for a in 1..self.nodes.len() {
            H += (u[self.nodes[a]] - u0) * grads[a].transpose();
        }
        H
    }

    /// Deformation gradient `F = I + H` at quadrature point `g`.
    pub fn deformation_gradient(&self, g: usize, u: &[Vector3<f64>]) -> Matrix3<f64> {
        self.displacement_gradient(g, u) + Matrix3::identity()
    }

    /// Adds the nodal forces `w_g P ∇N_a` of quadrature point `g` into `out` (local dof order).
    #[allow(non_snake_case)]
    pub fn accumulate_forces(&self, g: usize, P: &Matrix3<f64>, out: &mut [f64]) {
        let w = self.weights[g];
        for (a, grad) in self.grads(g).iter().enumerate() {
            let f = P * grad * w;
            for i in 0..3 {
                out[3 * a + i] += f[i];
            }
        }
    }

    /// Adds `w_g Σ_kl T[(i,k),(j,l)] ∇N_a[k] ∇N_b[l]` for a 9×9 fourth-order tensor `T`
    /// (layout `3 i + k`) with major symmetry (`T[(r, c)] = T[(c, r)]`, as every tangent of a
    /// hyperelastic material and its directional derivative have) into `out`, the packed lower
    /// triangle of the symmetric `n_dofs × n_dofs` matrix (row `p = 3 a + i`, columns
    /// `0..=p`, at `p (p + 1) / 2 + q`). With `T = A` this is the stiffness of point `g`; with
    /// `T = dA[H]` the directional derivative of the stiffness. Only the lower triangle is
    /// computed: the upper one is its mirror.
    #[allow(non_snake_case)]
    pub fn accumulate_matrix(&self, g: usize, T: &SMatrix<f64, 9, 9>, out: &mut [f64]) {
        let grads = self.grads(g);
        let w = self.weights[g];
        // Two stages: W[(3i+k), (3b+j)] = Σ_l T[(3i+k), (3j+l)] g_b[l], then
        // K[(3a+i), (3b+j)] += w Σ_k g_a[k] W[(3i+k), (3b+j)] for 3b+j ≤ 3a+i.
        let mut W = [[0.0f64; MAX_DOFS]; 9];
        for (r, wr) in W.iter_mut().enumerate() {
            for (b, gb) in grads.iter().enumerate() {
                for j in 0..3 {
                    let c = 3 * j;
                    wr[3 * b + j] =
                        T[(r, c)] * gb[0] + T[(r, c + 1)] * gb[1] + T[(r, c + 2)] * gb[2];
                }
            }
        }
        for (a, grad) in grads.iter().enumerate() {
            let ga = grad * w;
            for i in 0..3 {
                let p = 3 * a + i;
                let (w0, w1, w2) = (&W[3 * i], &W[3 * i + 1], &W[3 * i + 2]);
                let start = packed(p);
                let row = &mut out[start..start + p + 1];
                for (col, o) in row.iter_mut().enumerate() {
                    *o += ga[0] * w0[col] + ga[1] * w1[col] + ga[2] * w2[col];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::RawMesh;

    fn one_tet(order: Order) -> TetMesh {
        let raw = RawMesh {
            nodes: vec![
                [0.0, 0.0, 0.0],
                [0.01, 0.001, 0.0],
                [0.002, 0.012, 0.001],
                [0.0, 0.003, 0.009],
            ],
            tets: vec![[0, 1, 2, 3]],
            ..Default::default()
        };
        let m = TetMesh::try_new(raw, 1.0, None).unwrap().0;
        match order {
            Order::Linear => m,
            Order::Quadratic => m.elevate(|_, _, p| p),
        }
    }

    #[test]
    fn rules_integrate_polynomials_exactly() {
        // ∫ L_0^a L_1^b L_2^c L_3^d dV = a! b! c! d! 3! V / (a+b+c+d+3)!, V = 1/6.
        let exact = |p: [u32; 4]| {
            let f = |n: u32| (1..=n).product::<u32>() as f64;
            f(p[0]) * f(p[1]) * f(p[2]) * f(p[3]) / f(p.iter().sum::<u32>() + 3)
        };
        for (order, degree) in [(Order::Linear, 1), (Order::Quadratic, 2)] {
            let q = quadrature(order);
            for p in [
                [0, 0, 0, 0],
                [1, 0, 0, 0],
                [0, 2, 0, 0],
                [1, 1, 0, 0],
                [0, 0, 1, 1],
            ] {
                if p.iter().sum::<u32>() > degree {
                    continue;
                }
                let v: f64 = q
                    .points
                    .iter()
                    .zip(q.weights)
                    .map(|(l, w)| w * (0..4).map(|i| l[i].powi(p[i] as i32)).product::<f64>())
                    .sum();
                assert!((v - exact(p)).abs() < 1e-15, "{order:?} {p:?}: {v}");
            }
        }
    }

    #[test]
    fn gradients_reproduce_affine_fields_and_volume() {
        let g = Matrix3::new(0.1, -0.2, 0.05, 0.3, 0.0, 0.1, -0.1, 0.2, 0.15);
        for order in [Order::Linear, Order::Quadratic] {
            let m = one_tet(order);
            let els = Elements::try_new(&m).unwrap();
            let el = els.get(0);
            assert!((el.volume() - m.tet_volume(0)).abs() < 1e-20);
            let u: Vec<Vector3<f64>> = m.nodes.iter().map(|x| g * x).collect();
            for q in 0..els.n_qp {
                assert!(el.grads(q).iter().sum::<Vector3<f64>>().norm() < 1e-9);
                let f = el.deformation_gradient(q, &u);
                assert!((f - Matrix3::identity() - g).norm() < 1e-12);
            }
            let mut w = [0.0; MAX_NODES];
            el.load_weights(&mut w);
            let v = el.volume();
            let expect: Vec<f64> = match order {
                Order::Linear => vec![v / 4.0; 4],
                Order::Quadratic => [vec![-v / 20.0; 4], vec![v / 5.0; 6]].concat(),
            };
            for (a, e) in expect.iter().enumerate() {
                assert!((w[a] - e).abs() < 1e-12 * v, "{order:?} node {a}");
            }
        }
    }

    #[test]
    fn rejects_an_over_curved_element() {
        let m = one_tet(Order::Linear);
        // Push the mid-edge node of edge (0, 1) past corner 1: the Jacobian changes sign.
        let (x0, x1) = (m.nodes[0], m.nodes[1]);
        let bad = m.elevate(|a, b, p| if (*a, *b) == (x0, x1) { x1 * 1.2 } else { p });
        assert_eq!(Elements::try_new(&bad).unwrap_err(), vec![0]);
    }
}
