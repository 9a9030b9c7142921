//! Linear tetrahedron (Tet4) kinematics.
//!
//! With rest positions `X_a` (a = 0..3) and shape-function gradients `∇N_a` (constant over the
//! element), the deformation gradient of the current positions `x_a` is
//! `F = Σ_a x_a ⊗ ∇N_a = I + Σ_a u_a ⊗ ∇N_a`. For a strain-energy density `W(F)` the element
//! energy is `V W(F)`, the nodal internal force `f_a = V P ∇N_a` (`P = ∂W/∂F`) and the stiffness
//! block `K_ab[i][j] = V Σ_kl A[(i,k),(j,l)] ∇N_a[k] ∇N_b[l]` (`A = ∂P/∂F`).

use nalgebra::{Matrix3, SMatrix, Vector3};

/// 12×12 element matrix, local dof order `3 a + i` (node a, component i).
pub type ElementMatrix = SMatrix<f64, 12, 12>;

/// Rest-state data of one Tet4 element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tet4 {
    /// Node indices into the mesh.
    pub nodes: [usize; 4],
    /// Rest volume (m³), positive.
    pub volume: f64,
    /// Shape-function gradients ∇N_a (1/m).
    pub grads: [Vector3<f64>; 4],
}

impl Tet4 {
    /// Precompute the element from its rest edge matrix `Dm = [X1-X0, X2-X0, X3-X0]`.
    /// Returns None if `Dm` is singular (a degenerate element; meshes are validated before).
    #[allow(non_snake_case)]
    pub fn try_new(nodes: [usize; 4], Dm: &Matrix3<f64>) -> Option<Self> {
        let det = Dm.determinant();
        if !(det > 0.0) {
            return None;
        }
        let inv = Dm.try_inverse()?;
        // Row r of Dm^{-1} is ∇N_{r+1}: N_{r+1}(X) = (Dm^{-1} (X - X0))_r.
        let g1 = inv.row(0).transpose();
        let g2 = inv.row(1).transpose();
        let g3 = inv.row(2).transpose();
        Some(Tet4 {
            nodes,
            volume: det / 6.0,
            grads: [-(g1 + g2 + g3), g1, g2, g3],
        })
    }

    /// Displacement gradient `H = ∂u/∂X = Σ_{a≥1} (u_a − u_0) ⊗ ∇N_a` (using `Σ_a ∇N_a = 0`)
    /// from the nodal displacements `u_a` (m). Differences of neighbouring displacements are
    /// small where the strain is small, so H stays accurate to round-off even under tiny loads;
    /// the materials take H directly (`Material::*_grad`) so that `F = I + H` never rounds it.
    #[allow(non_snake_case)]
    pub fn displacement_gradient(&self, u: &[Vector3<f64>; 4]) -> Matrix3<f64> {
        let mut H = Matrix3::zeros();
        for a in 1..4 {
            H += (u[a] - u[0]) * self.grads[a].transpose();
        }
        H
    }

    /// Deformation gradient `F = I + H` (see [`displacement_gradient`](Self::displacement_gradient)).
    pub fn deformation_gradient(&self, u: &[Vector3<f64>; 4]) -> Matrix3<f64> {
        self.displacement_gradient(u) + Matrix3::identity()
    }

    /// Nodal forces `f_a = V P ∇N_a`, as 12 values in local dof order, added into `out`.
    #[allow(non_snake_case)]
    pub fn accumulate_forces(&self, P: &Matrix3<f64>, out: &mut [f64; 12]) {
        for a in 0..4 {
            let f = P * self.grads[a] * self.volume;
            for i in 0..3 {
                out[3 * a + i] += f[i];
            }
        }
    }

    /// Element matrix `V Σ_kl T[(i,k),(j,l)] ∇N_a[k] ∇N_b[l]` for a 9×9 fourth-order tensor `T`
    /// (layout `3 i + k`). With `T = A` this is the stiffness; with `T = dA[H]` the
    /// directional derivative of the stiffness.
    #[allow(non_snake_case)]
    pub fn compute_matrix(&self, T: &SMatrix<f64, 9, 9>) -> ElementMatrix {
        let mut K = ElementMatrix::zeros();
        // Two stages (756 instead of 2592 multiply-adds):
        // W[(3i+k), (3b+j)] = Σ_l T[(3i+k), (3j+l)] g_b[l], then
        // K[(3a+i), (3b+j)] = V Σ_k g_a[k] W[(3i+k), (3b+j)].
        let mut W = [[0.0f64; 12]; 9];
        for (r, w) in W.iter_mut().enumerate() {
            for b in 0..4 {
                let gb = self.grads[b];
                for j in 0..3 {
                    let c = 3 * j;
                    w[3 * b + j] =
                        T[(r, c)] * gb[0] + T[(r, c + 1)] * gb[1] + T[(r, c + 2)] * gb[2];
                }
            }
        }
        for a in 0..4 {
            let ga = self.grads[a] * self.volume;
            for i in 0..3 {
                let (w0, w1, w2) = (&W[3 * i], &W[3 * i + 1], &W[3 * i + 2]);
                for col in 0..12 {
                    K[(3 * a + i, col)] = ga[0] * w0[col] + ga[1] * w1[col] + ga[2] * w2[col];
                }
            }
        }
        K
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Tet4 {
        let dm = Matrix3::new(0.01, 0.002, 0.0, 0.001, 0.012, 0.003, 0.0, 0.001, 0.009);
        Tet4::try_new([0, 1, 2, 3], &dm).unwrap()
    }

    #[test]
    fn gradients_sum_to_zero_and_reproduce_affine_fields() {
        let t = sample();
        let s: Vector3<f64> = t.grads.iter().sum();
        assert!(s.norm() < 1e-9);
        // An affine displacement u = G X gives F = I + G exactly.
        let g = Matrix3::new(0.1, -0.2, 0.05, 0.3, 0.0, 0.1, -0.1, 0.2, 0.15);
        let dm = Matrix3::new(0.01, 0.002, 0.0, 0.001, 0.012, 0.003, 0.0, 0.001, 0.009);
        let x = [
            Vector3::zeros(),
            dm.column(0).into_owned(),
            dm.column(1).into_owned(),
            dm.column(2).into_owned(),
        ];
        let u = x.map(|xa| g * xa);
        let f = t.deformation_gradient(&u);
        assert!((f - Matrix3::identity() - g).norm() < 1e-12);
    }

    #[test]
    fn volume_is_positive() {
        let dm = Matrix3::new(0.01, 0.002, 0.0, 0.001, 0.012, 0.003, 0.0, 0.001, 0.009);
        let t = sample();
        assert!(t.volume > 0.0);
        assert!((t.volume - dm.determinant() / 6.0).abs() < 1e-20);
    }
}
