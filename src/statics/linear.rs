//! Sparse symmetric factorization on faer: the fill-reducing ordering and symbolic analysis are
//! done once per pattern; each numeric factorization reuses the same buffers.
//!
//! The matrix is handed to faer already in the fill-reducing order: the permutation (AMD, or
//! nested dissection where that fills less: [`CholeskyAnalysis::for_groups`]) is computed
//! once, the permuted lower triangle's pattern is built once with a map from every slot of the
//! caller's pattern to its permuted slot, and each factorization gathers the values through
//! that map. faer would otherwise permute the whole matrix (sorting it column by column)
//! at every factorization; on the default trunk (12078 free DOFs) that was about a tenth of a
//! factorization's time.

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

/// Right-hand sides solved together by [`SparseCholesky::solve_columns`].
const BLOCK: usize = 8;

/// The ordering and symbolic analysis of one pattern, shared by every [`SparseCholesky`] made
/// from it ([`SparseCholesky::with_analysis`]; a model keeps one for its tangent,
/// [`Model::cholesky`](crate::statics::Model::cholesky)). On the default trunk it takes
/// about 60–90 ms, more than a numeric factorization, and a run makes a solver per thread and
/// per purpose.
pub struct CholeskyAnalysis {
    /// Symbolic factor of the permuted matrix (identity ordering: the permutation is ours).
    symbolic: SymbolicCholesky<usize>,
    /// The permuted lower triangle's pattern.
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// `slot_map[s]`: the permuted slot of slot `s` of the caller's pattern.
    slot_map: Vec<usize>,
    /// `perm[new] = old`: the fill-reducing order.
    perm: Vec<usize>,
    /// Where the order came from.
    ordering: Ordering,
}

/// The fill-reducing ordering of a [`CholeskyAnalysis`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ordering {
    /// faer's approximate minimum degree.
    Amd,
    /// METIS's nested dissection ([`crate::statics::ordering`]).
    NestedDissection,
    /// An order given by the caller ([`CholeskyAnalysis::with_permutation`]).
    Given,
}

impl Ordering {
    /// The ordering's name, as logs and reports print it.
    pub fn as_str(self) -> &'static str {
        match self {
            Ordering::Amd => "AMD",
            Ordering::NestedDissection => "nested dissection (METIS)",
            Ordering::Given => "given",
        }
    }
}

impl std::fmt::Debug for CholeskyAnalysis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CholeskyAnalysis")
            .field("n", &self.perm.len())
            .field("factor_nnz", &self.symbolic.len_val())
            .field("ordering", &self.ordering)
            .finish()
    }
}

/// Sparse Cholesky (LLᵀ) of a symmetric positive definite matrix with a fixed pattern.
pub struct SparseCholesky {
    /// Ordering and symbolic analysis (shared).
    analysis: std::sync::Arc<CholeskyAnalysis>,
    /// Values of the permuted lower triangle (gathered before each factorization).
    values: Vec<f64>,
    /// Work vector of the permuted right-hand side.
    work: Vec<f64>,
    l_values: Vec<f64>,
    /// The factor rounded to single precision, for [`SparseCholesky::approximate_solve`]
    /// (made when first asked for after a factorization).
    l_single: Vec<f32>,
    work_single: Vec<f32>,
    single: bool,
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
            .field("n", &self.analysis.perm.len())
            .field("factor_nnz", &self.l_values.len())
            .field("factorizations", &self.factorizations)
            .finish()
    }
}

/// faer's symbolic Cholesky analysis of `sym`, its error as ours.
fn analyse(
    sym: SymbolicSparseColMatRef<'_, usize>,
    side: Side,
    ordering: SymmetricOrdering<'_, usize>,
) -> Result<SymbolicCholesky<usize>> {
    factorize_symbolic_cholesky(sym, side, ordering, CholeskySymbolicParams::default())
        .map_err(|e| Error::LinearSolver(format!("symbolic analysis failed: {e:?}")))
}

impl CholeskyAnalysis {
    /// AMD ordering and symbolic analysis of `pattern`.
    pub fn new(pattern: &Pattern) -> Result<Self> {
        let n = pattern.n;
        let sym =
            SymbolicSparseColMatRef::new_checked(n, n, &pattern.col_ptr, None, &pattern.row_idx);
        let amd = analyse(sym, Side::Lower, SymmetricOrdering::Amd)?;
        let (perm, inv): (Vec<usize>, Vec<usize>) = match amd.perm() {
            Some(p) => {
                let (fwd, inv) = p.arrays();
                (fwd.to_vec(), inv.to_vec())
            }
            None => ((0..n).collect(), (0..n).collect()),
        };
        drop(amd);
        Self::build(pattern, perm, inv, Ordering::Amd)
    }

    /// The analysis of `pattern` with the better of two orderings: AMD, and nested
    /// dissection on the graph of the groups `group[i]` of unknowns (the mesh node of each
    /// dof; [`crate::statics::ordering`]). Nested dissection is kept when its factor has at
    /// most [`ND_GAIN`](crate::statics::ordering::ND_GAIN) of AMD's values.
    pub fn for_groups(pattern: &Pattern, group: &[usize]) -> Result<Self> {
        let amd = Self::new(pattern)?;
        let Some(perm) = crate::statics::ordering::nested_dissection(pattern, group) else {
            return Ok(amd);
        };
        let mut nd = Self::with_permutation(pattern, perm)?;
        nd.ordering = Ordering::NestedDissection;
        let (a, b) = (amd.factor_nnz(), nd.factor_nnz());
        let keep_nd = (b as f64) <= crate::statics::ordering::ND_GAIN * a as f64;
        log::debug!(
            "factor of {} unknowns: {} values with AMD, {} with nested dissection; {}",
            pattern.n,
            a,
            b,
            if keep_nd {
                "nested dissection kept"
            } else {
                "AMD kept"
            }
        );
        Ok(if keep_nd { nd } else { amd })
    }

    /// Symbolic analysis of `pattern` in the order `perm` (`perm[new] = old`, a permutation
    /// of `0..pattern.n`).
    pub fn with_permutation(pattern: &Pattern, perm: Vec<usize>) -> Result<Self> {
        let n = pattern.n;
        let mut inv = vec![usize::MAX; n];
        if perm.len() != n {
            return Err(Error::InvalidArgument(format!(
                "an ordering of {} unknowns for a matrix of {n}",
                perm.len()
            )));
        }
        for (new, &old) in perm.iter().enumerate() {
            if old >= n || inv[old] != usize::MAX {
                return Err(Error::InvalidArgument(format!(
                    "the ordering is not a permutation (unknown {old} at {new})"
                )));
            }
            inv[old] = new;
        }
        Self::build(pattern, perm, inv, Ordering::Given)
    }

    fn build(
        pattern: &Pattern,
        perm: Vec<usize>,
        inv: Vec<usize>,
        ordering: Ordering,
    ) -> Result<Self> {
        let n = pattern.n;
        // The permuted lower triangle: entry (i, j), i >= j, of the caller's matrix is entry
        // (max, min) of (inv[i], inv[j]) of the permuted one.
        let nnz = pattern.row_idx.len();
        let mut entries: Vec<(usize, usize, usize)> = Vec::with_capacity(nnz);
        for j in 0..n {
            for s in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
                let (a, b) = (inv[pattern.row_idx[s]], inv[j]);
                entries.push((a.min(b), a.max(b), s));
            }
        }
        entries.sort_unstable();
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(nnz);
        let mut slot_map = vec![0usize; nnz];
        for (k, &(c, r, s)) in entries.iter().enumerate() {
            col_ptr[c + 1] += 1;
            row_idx.push(r);
            slot_map[s] = k;
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        // faer's symbolic analysis without an ordering reads the upper triangle whatever side
        // it is told (its numeric factorization then takes the lower one): give it the
        // transpose.
        let mut upper: Vec<(usize, usize)> = entries.iter().map(|&(c, r, _)| (r, c)).collect();
        upper.sort_unstable();
        let mut up_ptr = vec![0usize; n + 1];
        for &(c, _) in &upper {
            up_ptr[c + 1] += 1;
        }
        for c in 0..n {
            up_ptr[c + 1] += up_ptr[c];
        }
        let up_idx: Vec<usize> = upper.iter().map(|&(_, r)| r).collect();
        drop(upper);
        let psym = SymbolicSparseColMatRef::new_checked(n, n, &up_ptr, None, &up_idx);
        let symbolic = analyse(psym, Side::Upper, SymmetricOrdering::Identity)?;
        Ok(CholeskyAnalysis {
            symbolic,
            col_ptr,
            row_idx,
            slot_map,
            perm,
            ordering,
        })
    }

    /// The fill-reducing ordering in use.
    pub fn ordering(&self) -> Ordering {
        self.ordering
    }

    /// Dimension of the matrix.
    pub fn dim(&self) -> usize {
        self.perm.len()
    }

    /// Number of stored values of the factor L.
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }
}

impl SparseCholesky {
    /// Symbolic analysis (AMD ordering) of `pattern`, for this factorization alone.
    pub fn new(pattern: &Pattern) -> Result<Self> {
        Self::with_analysis(std::sync::Arc::new(CholeskyAnalysis::new(pattern)?))
    }

    /// A factorization workspace on an existing analysis (no symbolic work).
    pub fn with_analysis(analysis: std::sync::Arc<CholeskyAnalysis>) -> Result<Self> {
        let symbolic = &analysis.symbolic;
        let n = analysis.perm.len();
        let nnz = analysis.slot_map.len();
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(BLOCK, Par::Seq),
            symbolic.solve_in_place_scratch::<f32>(1, Par::Seq),
        ]);
        let mem = MemBuffer::try_new(req).map_err(|_| {
            Error::LinearSolver("out of memory for the factorization workspace".into())
        })?;
        let l_values = vec![0.0; symbolic.len_val()];
        Ok(SparseCholesky {
            analysis,
            values: vec![0.0; nnz],
            work: vec![0.0; n * BLOCK],
            l_values,
            l_single: Vec::new(),
            work_single: vec![0.0; n],
            single: false,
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

    /// The ordering and symbolic analysis this workspace factorizes with (to make more
    /// workspaces on it with [`SparseCholesky::with_analysis`]).
    pub fn analysis(&self) -> &std::sync::Arc<CholeskyAnalysis> {
        &self.analysis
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
        assert_eq!(
            values.len(),
            self.analysis.slot_map.len(),
            "values do not match the analysed pattern"
        );
        for (&v, &k) in values.iter().zip(&self.analysis.slot_map) {
            self.values[k] = v;
        }
        let n = self.analysis.perm.len();
        let sym = SymbolicSparseColMatRef::new_checked(
            n,
            n,
            &self.analysis.col_ptr,
            None,
            &self.analysis.row_idx,
        );
        let a = SparseColMatRef::new(sym, &self.values);
        self.factorizations += 1;
        let stack = MemStack::new(&mut self.mem);
        let ok = if ldlt {
            self.analysis
                .symbolic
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
            self.analysis
                .symbolic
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
        self.single = false;
        ok
    }

    /// Solve A x ≈ b in place with the factor rounded to single precision: about half the
    /// memory traffic of [`solve_in_place`](Self::solve_in_place), which a back-solve is bound
    /// by, at a relative error of about 1e-7 times the condition number. For preconditioning
    /// (chord iterations, whose residual is evaluated exactly), never for a derivative.
    pub fn approximate_solve(&mut self, rhs: &mut [f64]) -> Result<()> {
        if !self.factorized {
            return Err(Error::LinearSolver(
                "solve requested without a valid factorization".into(),
            ));
        }
        let n = self.analysis.perm.len();
        if rhs.len() != n {
            return Err(Error::LinearSolver(format!(
                "right-hand side of length {} for a matrix of dimension {n}",
                rhs.len()
            )));
        }
        if !self.single {
            self.l_single.clear();
            self.l_single
                .extend(self.l_values.iter().map(|&v| v as f32));
            self.single = true;
        }
        for (w, &old) in self.work_single.iter_mut().zip(&self.analysis.perm) {
            *w = rhs[old] as f32;
        }
        let rhs_mat = MatMut::from_column_major_slice_mut(&mut self.work_single, n, 1);
        let stack = MemStack::new(&mut self.mem);
        solve_factor(
            &self.analysis.symbolic,
            &self.l_single,
            self.ldlt,
            rhs_mat,
            stack,
        );
        for (&w, &old) in self.work_single.iter().zip(&self.analysis.perm) {
            rhs[old] = w as f64;
        }
        Ok(())
    }

    /// Solve A x = b in place (`rhs` holds b on entry, x on exit). Requires a successful
    /// [`factorize`](Self::factorize).
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<()> {
        self.solve_columns(&mut [rhs])
    }

    /// Solve A X = B for several right-hand sides at once, each column in place: the factor
    /// is read once per block of up to 8 columns instead of once per column (a back-solve is
    /// bound by reading the factor: on the default trunk four columns take about the time of
    /// two single solves).
    pub fn solve_columns(&mut self, columns: &mut [&mut [f64]]) -> Result<()> {
        if !self.factorized {
            return Err(Error::LinearSolver(
                "solve requested without a valid factorization".into(),
            ));
        }
        let n = self.analysis.perm.len();
        if let Some(c) = columns.iter().find(|c| c.len() != n) {
            return Err(Error::LinearSolver(format!(
                "right-hand side of length {} for a matrix of dimension {n}",
                c.len()
            )));
        }
        for block in columns.chunks_mut(BLOCK) {
            let k = block.len();
            for (j, col) in block.iter().enumerate() {
                let w = &mut self.work[j * n..(j + 1) * n];
                for (wi, &old) in w.iter_mut().zip(&self.analysis.perm) {
                    *wi = col[old];
                }
            }
            let rhs_mat = MatMut::from_column_major_slice_mut(&mut self.work[..n * k], n, k);
            let stack = MemStack::new(&mut self.mem);
            solve_factor(
                &self.analysis.symbolic,
                &self.l_values,
                self.ldlt,
                rhs_mat,
                stack,
            );
            for (j, col) in block.iter_mut().enumerate() {
                let w = &self.work[j * n..(j + 1) * n];
                for (&wi, &old) in w.iter().zip(&self.analysis.perm) {
                    col[old] = wi;
                }
            }
        }
        Ok(())
    }
}

/// Solve with the numeric factor `values` (LDLᵀ or LLᵀ) of `symbolic`, in place, in the
/// factor's precision.
fn solve_factor<T: faer::traits::ComplexField>(
    symbolic: &SymbolicCholesky<usize>,
    values: &[T],
    ldlt: bool,
    rhs: MatMut<'_, T>,
    stack: &mut MemStack,
) {
    if ldlt {
        LdltRef::new(symbolic, values).solve_in_place_with_conj(Conj::No, rhs, Par::Seq, stack);
    } else {
        LltRef::new(symbolic, values).solve_in_place_with_conj(Conj::No, rhs, Par::Seq, stack);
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

    /// A 2D grid Laplacian plus a shift: AMD reorders it, so the solve goes through the
    /// permutation both ways (LLᵀ and LDLᵀ).
    #[test]
    fn solves_a_reordered_grid_matrix() {
        let m = 12;
        let n = m * m;
        let id = |i: usize, j: usize| (i * m + j) as u32;
        let mut groups: Vec<Vec<u32>> = Vec::new();
        for i in 0..m {
            for j in 0..m {
                if i + 1 < m {
                    groups.push(vec![id(i, j), id(i + 1, j)]);
                }
                if j + 1 < m {
                    groups.push(vec![id(i, j), id(i, j + 1)]);
                }
            }
        }
        let p = Pattern::from_groups(n, groups.iter().map(|g| g.as_slice()));
        let mut vals = vec![0.0; p.nnz()];
        for g in &groups {
            let (a, b) = (g[0] as usize, g[1] as usize);
            let w = 1.0 + 0.1 * ((a * 7 + b * 3) % 5) as f64;
            vals[p.slot(a.max(b), a.min(b)).unwrap()] -= w;
            vals[p.diag[a]] += w;
            vals[p.diag[b]] += w;
        }
        for d in &p.diag {
            vals[*d] += 0.01;
        }
        let x_true: Vec<f64> = (0..n).map(|i| (0.3 * i as f64).cos()).collect();
        let mut b = vec![0.0; n];
        p.sym_mul_add(&vals, &x_true, &mut b);
        let mut chol = SparseCholesky::new(&p).unwrap();
        assert!(
            chol.analysis.perm.iter().enumerate().any(|(i, &o)| i != o),
            "the test wants a non-trivial ordering"
        );
        for ldlt in [false, true] {
            let ok = if ldlt {
                chol.factorize_ldlt(&vals)
            } else {
                chol.factorize(&vals)
            };
            assert!(ok);
            let mut x = b.clone();
            chol.solve_in_place(&mut x).unwrap();
            let err = x
                .iter()
                .zip(&x_true)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-9, "ldlt {ldlt}: error {err:e}");
            // Several right-hand sides at once (more than one block): each column as if
            // solved alone.
            let xs: Vec<Vec<f64>> = (0..BLOCK + 3)
                .map(|j| (0..n).map(|i| (0.1 * (i * (j + 1)) as f64).sin()).collect())
                .collect();
            let mut cols: Vec<Vec<f64>> = xs
                .iter()
                .map(|x| {
                    let mut b = vec![0.0; n];
                    p.sym_mul_add(&vals, x, &mut b);
                    b
                })
                .collect();
            let mut refs: Vec<&mut [f64]> = cols.iter_mut().map(|c| &mut c[..]).collect();
            chol.solve_columns(&mut refs).unwrap();
            for (j, (c, x)) in cols.iter().zip(&xs).enumerate() {
                let err = c
                    .iter()
                    .zip(x)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(err < 1e-9, "ldlt {ldlt}, column {j}: error {err:e}");
            }
        }
        assert!(chol.solve_in_place(&mut [0.0; 3]).is_err());
        assert!(chol.solve_columns(&mut [&mut [0.0; 3][..]]).is_err());
    }

    /// Every workspace from `Model::cholesky` shares the model's one analysis, keeps its own
    /// numeric factor, and solves exactly as a workspace with an analysis of its own.
    #[test]
    fn a_models_workspaces_share_one_analysis() {
        use std::sync::Arc;
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/beam-small.toml");
        let (model, _) = crate::scenario::Scenario::load(&path)
            .unwrap()
            .build_model()
            .unwrap();
        let mut a = model.cholesky().unwrap();
        let mut b = model.cholesky().unwrap();
        let mut own = SparseCholesky::new(&model.pattern).unwrap();
        assert!(Arc::ptr_eq(a.analysis(), b.analysis()));
        assert!(!Arc::ptr_eq(a.analysis(), own.analysis()));
        let n = model.n_free;
        let k = model.tangent_at_rest().unwrap();
        assert!(a.factorize(&k) && own.factorize(&k));
        // The factor is not shared: b has none yet.
        assert!(b.solve_in_place(&mut vec![1.0; n]).is_err());
        let rhs: Vec<f64> = (0..n).map(|i| (0.37 * i as f64).cos()).collect();
        let (mut xa, mut xo) = (rhs.clone(), rhs.clone());
        a.solve_in_place(&mut xa).unwrap();
        own.solve_in_place(&mut xo).unwrap();
        assert_eq!(xa, xo);
        let mut check = vec![0.0; n];
        model.pattern.sym_mul_add(&k, &xa, &mut check);
        let err = check
            .iter()
            .zip(&rhs)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        let scale = rhs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(err <= 1e-8 * scale, "residual {err:e}");
    }
}
