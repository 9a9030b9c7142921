//! Sparsity pattern of the global (free × free) stiffness and the scatter maps that put element
//! values into it. The pattern is built once per model; every evaluation writes values in place.
//!
//! Storage: compressed sparse columns of the **lower triangle** (row ≥ column), row indices
//! sorted within each column, as faer's sparse Cholesky expects with `Side::Lower`.

/// Sentinel in scatter maps and dof maps: "no slot" (a fixed dof or an upper-triangle entry).
pub const NONE: u32 = u32::MAX;

/// Lower-triangle CSC pattern of a symmetric `n × n` matrix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pattern {
    /// Dimension.
    pub n: usize,
    /// Column pointers, length n + 1.
    pub col_ptr: Vec<usize>,
    /// Row indices, sorted within columns.
    pub row_idx: Vec<usize>,
    /// Slot of the diagonal entry of each column.
    pub diag: Vec<usize>,
}

impl Pattern {
    /// Build from groups of dofs that are fully coupled (an element's 12 dofs, a tendon
    /// segment's dofs). Entries for dofs equal to [`NONE`] are skipped; the diagonal is always
    /// present.
    pub fn from_groups<'a>(n: usize, groups: impl Iterator<Item = &'a [u32]>) -> Pattern {
        let mut cols: Vec<Vec<usize>> = (0..n).map(|j| vec![j]).collect();
        for g in groups {
            for &a in g {
                if a == NONE {
                    continue;
                }
                for &b in g {
                    if b == NONE || b < a {
                        continue;
                    }
                    // Column a, row b ≥ a.
                    cols[a as usize].push(b as usize);
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        let mut diag = Vec::with_capacity(n);
        col_ptr.push(0);
        for (j, mut c) in cols.into_iter().enumerate() {
            c.sort_unstable();
            c.dedup();
            diag.push(row_idx.len() + c.iter().position(|&r| r == j).unwrap_or(0));
            row_idx.extend(c);
            col_ptr.push(row_idx.len());
        }
        Pattern {
            n,
            col_ptr,
            row_idx,
            diag,
        }
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Slot of entry (row, col) of the full symmetric matrix (mirrored into the lower triangle),
    /// or None when it is not in the pattern.
    pub fn slot(&self, row: usize, col: usize) -> Option<usize> {
        let (r, c) = if row >= col { (row, col) } else { (col, row) };
        let range = self.col_ptr[c]..self.col_ptr[c + 1];
        self.row_idx[range.clone()]
            .binary_search(&r)
            .ok()
            .map(|k| range.start + k)
    }

    /// Scatter map for a group of dofs: for each local pair (p, q) in row-major order the slot
    /// to add `M[p][q]` into, or NONE when the pair is fixed or in the upper triangle (its
    /// mirror (q, p) is added instead). Works with repeated dofs in the group.
    pub fn scatter_map(&self, group: &[u32]) -> Vec<u32> {
        let k = group.len();
        let mut map = vec![NONE; k * k];
        for p in 0..k {
            for q in 0..k {
                let (a, b) = (group[p], group[q]);
                if a == NONE || b == NONE || a < b {
                    continue;
                }
                // a ≥ b: row a, column b.
                map[p * k + q] =
                    self.slot(a as usize, b as usize)
                        .expect("pattern built from the same groups") as u32;
            }
        }
        map
    }

    /// Scatter map of a symmetric group matrix stored as its packed lower triangle (row `p`,
    /// columns `0..=p`, at `p (p + 1) / 2 + q`): the slot of each local pair, or NONE when
    /// either dof is fixed. A local pair whose global pair lies in the upper triangle goes to
    /// its mirror's slot, so each global pair receives each symmetric contribution once. The
    /// dofs of the group must be distinct (an element's).
    pub fn scatter_map_lower(&self, group: &[u32]) -> Vec<u32> {
        let k = group.len();
        let mut map = Vec::with_capacity(k * (k + 1) / 2);
        for p in 0..k {
            for q in 0..=p {
                let (a, b) = (group[p], group[q]);
                debug_assert!(p == q || a == NONE || a != b, "repeated dof in a group");
                map.push(if a == NONE || b == NONE {
                    NONE
                } else {
                    self.slot(a as usize, b as usize)
                        .expect("pattern built from the same groups") as u32
                });
            }
        }
        map
    }

    /// y += A x for the symmetric matrix whose lower triangle is `values`.
    pub fn sym_mul_add(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        for j in 0..self.n {
            let range = self.col_ptr[j]..self.col_ptr[j + 1];
            for (&i, &v) in self.row_idx[range.clone()].iter().zip(&values[range]) {
                y[i] += v * x[j];
                if i != j {
                    y[j] += v * x[i];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_and_scatter_reproduce_dense_sum() {
        let groups: Vec<Vec<u32>> = vec![vec![0, 2, NONE, 3], vec![3, 1, 1, 4], vec![4, 0]];
        let p = Pattern::from_groups(5, groups.iter().map(|g| g.as_slice()));
        let mut vals = vec![0.0; p.nnz()];
        let mut dense = [[0.0; 5]; 5];
        for (gi, g) in groups.iter().enumerate() {
            let k = g.len();
            let map = p.scatter_map(g);
            for a in 0..k {
                for b in 0..k {
                    // A symmetric local matrix.
                    let m = 1.0 + (gi * 7 + a * b + a + b) as f64;
                    if g[a] != NONE && g[b] != NONE {
                        dense[g[a] as usize][g[b] as usize] += m;
                    }
                    if map[a * k + b] != NONE {
                        vals[map[a * k + b] as usize] += m;
                    }
                }
            }
        }
        for (i, row) in dense.iter().enumerate() {
            for (j, &d) in row.iter().enumerate() {
                let v = p.slot(i, j).map_or(0.0, |s| vals[s]);
                assert_eq!(v, d, "({i},{j})");
            }
        }
        let x = [1.0, -2.0, 0.5, 3.0, 0.25];
        let mut y = [0.0; 5];
        p.sym_mul_add(&vals, &x, &mut y);
        for i in 0..5 {
            let e: f64 = (0..5).map(|j| dense[i][j] * x[j]).sum();
            assert!((y[i] - e).abs() < 1e-12);
        }
    }
}
