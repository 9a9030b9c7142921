//! Shape functions of the reference tetrahedron, linear (4 nodes) and quadratic (10 nodes).
//!
//! Reference coordinates `ξ = (ξ, η, ζ)` with corners `0, e_1, e_2, e_3`; barycentric coordinates
//! `L_0 = 1 − ξ − η − ζ`, `L_1 = ξ`, `L_2 = η`, `L_3 = ζ`.
//! - Linear: `N_a = L_a` (a = 0..3).
//! - Quadratic: corners `N_a = L_a (2 L_a − 1)`, mid-edge node `4 + k` of edge `(i, j) =
//!   EDGES[k]`: `N = 4 L_i L_j`.
//!
//! Both sets sum to 1 and interpolate their nodes; the node order is the mesh's
//! ([`super::EDGES`]).

use super::{EDGES, Order};
use nalgebra::Vector3;

/// Most nodes an element has (the quadratic tetrahedron).
pub const MAX_NODES: usize = 10;

/// `∂L_a/∂ξ` for the four barycentric coordinates.
const DL: [[f64; 3]; 4] = [
    [-1.0, -1.0, -1.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

/// Barycentric coordinates of the reference point `xi`.
pub fn barycentric(xi: &Vector3<f64>) -> [f64; 4] {
    [1.0 - xi.x - xi.y - xi.z, xi.x, xi.y, xi.z]
}

/// Shape-function values at barycentric coordinates `l` into `n[..order.nodes_per_element()]`.
pub fn values(order: Order, l: &[f64; 4], n: &mut [f64; MAX_NODES]) {
    match order {
        Order::Linear => n[..4].copy_from_slice(l),
        Order::Quadratic => {
            for a in 0..4 {
                n[a] = l[a] * (2.0 * l[a] - 1.0);
            }
            for (k, [i, j]) in EDGES.iter().enumerate() {
                n[4 + k] = 4.0 * l[*i] * l[*j];
            }
        }
    }
}

/// Reference gradients `∂N_a/∂ξ` at barycentric coordinates `l` into
/// `g[..order.nodes_per_element()]`.
pub fn gradients(order: Order, l: &[f64; 4], g: &mut [Vector3<f64>; MAX_NODES]) {
    let dl = DL.map(|d| Vector3::new(d[0], d[1], d[2]));
    match order {
        Order::Linear => g[..4].copy_from_slice(&dl),
        Order::Quadratic => {
            for a in 0..4 {
                g[a] = dl[a] * (4.0 * l[a] - 1.0);
            }
            for (k, [i, j]) in EDGES.iter().enumerate() {
                g[4 + k] = (dl[*i] * l[*j] + dl[*j] * l[*i]) * 4.0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Barycentric coordinates of the element's nodes (corners, then edge midpoints).
    fn node_coords(order: Order) -> Vec<[f64; 4]> {
        let mut v: Vec<[f64; 4]> = (0..4)
            .map(|a| {
                let mut l = [0.0; 4];
                l[a] = 1.0;
                l
            })
            .collect();
        if order == Order::Quadratic {
            for [i, j] in EDGES {
                let mut l = [0.0; 4];
                l[i] = 0.5;
                l[j] = 0.5;
                v.push(l);
            }
        }
        v
    }

    #[test]
    fn interpolate_nodes_and_sum_to_one() {
        for order in [Order::Linear, Order::Quadratic] {
            let nn = order.nodes_per_element();
            for (b, l) in node_coords(order).iter().enumerate() {
                let mut n = [0.0; MAX_NODES];
                values(order, l, &mut n);
                for (a, &na) in n[..nn].iter().enumerate() {
                    assert!(
                        (na - f64::from(a == b)).abs() < 1e-15,
                        "{order:?} N_{a}({b})"
                    );
                }
            }
            let l = [0.1, 0.2, 0.3, 0.4];
            let (mut n, mut g) = ([0.0; MAX_NODES], [Vector3::zeros(); MAX_NODES]);
            values(order, &l, &mut n);
            gradients(order, &l, &mut g);
            assert!((n[..nn].iter().sum::<f64>() - 1.0).abs() < 1e-15);
            assert!(g[..nn].iter().sum::<Vector3<f64>>().norm() < 1e-14);
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let xi = Vector3::new(0.21, 0.17, 0.33);
        let h = 1e-6;
        for order in [Order::Linear, Order::Quadratic] {
            let mut g = [Vector3::zeros(); MAX_NODES];
            gradients(order, &barycentric(&xi), &mut g);
            for d in 0..3 {
                let (mut np, mut nm) = ([0.0; MAX_NODES], [0.0; MAX_NODES]);
                let mut e = Vector3::zeros();
                e[d] = h;
                values(order, &barycentric(&(xi + e)), &mut np);
                values(order, &barycentric(&(xi - e)), &mut nm);
                for a in 0..order.nodes_per_element() {
                    let fd = (np[a] - nm[a]) / (2.0 * h);
                    assert!((fd - g[a][d]).abs() < 1e-8, "{order:?} a={a} d={d}");
                }
            }
        }
    }
}
