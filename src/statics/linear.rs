//! Sparse symmetric factorization on faer: the fill-reducing ordering and symbolic analysis are
//! done once per pattern; each numeric factorization reuses the same buffers.

use crate::error::{Error, Result};
use crate::fem::assembly::Pattern;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, LltRef, SymbolicCholesky, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// Sparse Cholesky (LLᵀ) of a symmetric positive definite matrix with a fixed pattern.
pub struct SparseCholesky {
    symbolic: SymbolicCholesky<usize>,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    l_values: Vec<f64>,
    mem: MemBuffer,
    factorized: bool,
    /// The factor is LDLᵀ ([`SparseCholesky::factorize_ldlt`]), not LLᵀ.
    ldlt: bool,
    /// Numeric factorizations performed (successful or not).
    pub factorizations: usize,
}

impl std::fmt::Debug for SparseCholesky {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseCholesky")
            .field("n", &(self.col_ptr.len() - 1))
            .field("factor_nnz", &self.l_values.len())
            .field("factorizations", &self.factorizations)
            .finish()
    }
}

impl SparseCholesky {
    /// Symbolic analysis (AMD ordering) of `pattern`.
    pub fn new(pattern: &Pattern) -> Result<Self> {
        let n = pattern.n;
        let sym =
            SymbolicSparseColMatRef::new_checked(n, n, &pattern.col_ptr, None, &pattern.row_idx);
        let symbolic = factorize_symbolic_cholesky(
            sym,
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| Error::LinearSolver(format!("symbolic analysis failed: {e:?}")))?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let mem = MemBuffer::try_new(req).map_err(|_| {
            Error::LinearSolver("out of memory for the factorization workspace".into())
        })?;
        let l_values = vec![0.0; symbolic.len_val()];
        Ok(SparseCholesky {
            symbolic,
            col_ptr: pattern.col_ptr.clone(),
            row_idx: pattern.row_idx.clone(),
            l_values,
            mem,
            factorized: false,
            ldlt: false,
            factorizations: 0,
        })
    }

    /// Number of stored values of the factor L.
    pub fn factor_nnz(&self) -> usize {
        self.l_values.len()
    }

    /// Numeric factorization of the matrix whose lower triangle is `values` (in the pattern's
    /// order). Returns `false` when the matrix is not numerically positive definite.
    pub fn factorize(&mut self, values: &[f64]) -> bool {
        self.numeric(values, false)
    }

    /// Numeric LDLᵀ factorization without pivoting (same ordering and pattern) of a symmetric
    /// matrix that may be indefinite. Returns `false` at a zero pivot. Without pivoting an
    /// indefinite matrix can give an inaccurate factor: callers check their solves.
    pub fn factorize_ldlt(&mut self, values: &[f64]) -> bool {
        self.numeric(values, true)
    }

    fn numeric(&mut self, values: &[f64], ldlt: bool) -> bool {
        let n = self.col_ptr.len() - 1;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let a = SparseColMatRef::new(sym, values);
        self.factorizations += 1;
        let stack = MemStack::new(&mut self.mem);
        let ok = if ldlt {
            self.symbolic
                .factorize_numeric_ldlt(
                    &mut self.l_values,
                    a,
                    Side::Lower,
                    LdltRegularization::default(),
                    Par::Seq,
                    stack,
                    Default::default(),
                )
                .is_ok()
                && self.l_values.iter().all(|v| v.is_finite())
        } else {
            self.symbolic
                .factorize_numeric_llt(
                    &mut self.l_values,
                    a,
                    Side::Lower,
                    LltRegularization::default(),
                    Par::Seq,
                    stack,
                    Default::default(),
                )
                .is_ok()
        };
        self.factorized = ok;
        self.ldlt = ldlt;
        ok
    }

    /// Solve A x = b in place (`rhs` holds b on entry, x on exit). Requires a successful
    /// [`factorize`](Self::factorize).
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<()> {
        if !self.factorized {
            return Err(Error::LinearSolver(
                "solve requested without a valid factorization".into(),
            ));
        }
        let n = rhs.len();
        let rhs_mat = MatMut::from_column_major_slice_mut(rhs, n, 1);
        let stack = MemStack::new(&mut self.mem);
        if self.ldlt {
            LdltRef::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(
                Conj::No,
                rhs_mat,
                Par::Seq,
                stack,
            );
        } else {
            LltRef::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(
                Conj::No,
                rhs_mat,
                Par::Seq,
                stack,
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_spd_and_detects_indefinite() {
        // 1D Laplacian-like tridiagonal matrix.
        let n = 6;
        let groups: Vec<Vec<u32>> = (0..n - 1).map(|i| vec![i as u32, i as u32 + 1]).collect();
        let p = Pattern::from_groups(n, groups.iter().map(|g| g.as_slice()));
        let mut vals = vec![0.0; p.nnz()];
        for i in 0..n {
            vals[p.slot(i, i).unwrap()] = 2.0;
            if i + 1 < n {
                vals[p.slot(i + 1, i).unwrap()] = -1.0;
            }
        }
        let mut chol = SparseCholesky::new(&p).unwrap();
        assert!(chol.factorize(&vals));
        let x_true: Vec<f64> = (0..n).map(|i| (i as f64).sin() + 1.0).collect();
        let mut b = vec![0.0; n];
        p.sym_mul_add(&vals, &x_true, &mut b);
        chol.solve_in_place(&mut b).unwrap();
        for i in 0..n {
            assert!((b[i] - x_true[i]).abs() < 1e-12);
        }
        vals[p.slot(2, 2).unwrap()] = -3.0;
        assert!(!chol.factorize(&vals));
        assert!(chol.solve_in_place(&mut b).is_err());
    }
}
