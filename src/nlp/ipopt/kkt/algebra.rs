//! The safe half of the structured KKT solver: the elimination on K (see the module docs of
//! `kkt`), on the KKT matrix's triplets and values as slices. No raw pointers and no
//! process-wide state here; `hook.rs` hands it what MUMPS was given.

#![forbid(unsafe_code)]

use std::os::raw::c_int;

use nalgebra::{DMatrix, SymmetricEigen};

use crate::fem::assembly::Pattern;
use crate::statics::linear::SparseCholesky;

/// Where one triplet of the KKT matrix goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Slot {
    /// K, lower triangle (slot in `k_lower`).
    KLower(u32),
    /// K, upper triangle: compared with the lower slot for symmetry.
    KUpper(u32),
    /// G (i + k n).
    G(u32),
    /// H_qu (i + k n).
    Hqu(u32),
    /// H_uu (a + b n_u), mirrored.
    Huu(u32, u32),
    /// H_qq, lower triangle (slot in `hqq`).
    Hqq(u32),
    /// The diagonal of the λλ block (−δ_c).
    Dc,
}

/// Why a factorization is not done here.
#[derive(Debug)]
pub(super) enum Refusal {
    /// The reduced Hessian is singular: the KKT matrix is (MUMPS's INFO(1) = −10).
    Singular,
    /// Not ours to do; MUMPS does it.
    Decline(&'static str),
}

/// A symmetric sparse matrix, lower triangle in compressed columns.
struct LowerCsc {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
}

impl LowerCsc {
    /// From lower-triangle positions (i ≥ j), optionally with the whole diagonal.
    fn new(n: usize, mut entries: Vec<(usize, usize)>, with_diagonal: bool) -> LowerCsc {
        if with_diagonal {
            entries.extend((0..n).map(|j| (j, j)));
        }
        entries.sort_unstable_by_key(|&(i, j)| (j, i));
        entries.dedup();
        let mut col_ptr = vec![0; n + 1];
        for &(_, j) in &entries {
            col_ptr[j + 1] += 1;
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        let row_idx = entries.iter().map(|&(i, _)| i).collect::<Vec<_>>();
        LowerCsc {
            values: vec![0.0; row_idx.len()],
            col_ptr,
            row_idx,
        }
    }

    fn slot(&self, i: usize, j: usize) -> Option<usize> {
        let col = &self.row_idx[self.col_ptr[j]..self.col_ptr[j + 1]];
        col.binary_search(&i).ok().map(|k| self.col_ptr[j] + k)
    }

    /// y += A x (A symmetric).
    fn mul_add(&self, x: &[f64], y: &mut [f64]) {
        for j in 0..self.col_ptr.len() - 1 {
            let xj = x[j];
            let mut acc = 0.0;
            for s in self.col_ptr[j]..self.col_ptr[j + 1] {
                let i = self.row_idx[s];
                let v = self.values[s];
                y[i] += v * xj;
                if i != j {
                    acc += v * x[i];
                }
            }
            y[j] += acc;
        }
    }
}

/// The pattern-dependent part of the structured solver for one KKT pattern, and its numeric
/// workspace.
pub(super) struct Layout {
    n_u: usize,
    n: usize,
    /// The pattern (1-based, as given), to recognise it again.
    rows: Vec<c_int>,
    cols: Vec<c_int>,
    slots: Vec<Slot>,
    k: LowerCsc,
    /// The upper triangle of K's q block, in `k`'s slots (for the symmetry check).
    k_upper: Vec<f64>,
    chol: SparseCholesky,
    hqq: LowerCsc,
    g: Vec<f64>,
    hqu: Vec<f64>,
    huu: Vec<f64>,
    /// Z_q = −K⁻¹ G, (n, n_u) column-major.
    z: Vec<f64>,
    /// H_qq Z_q + H_qu, (n, n_u).
    hz: Vec<f64>,
    /// Graph of K for the row-scale recovery: neighbours of node a are
    /// `adj[adj_ptr[a]..adj_ptr[a + 1]]`, as (neighbour, slot in `k`).
    adj_ptr: Vec<usize>,
    adj: Vec<(usize, usize)>,
    /// The equality rows' scales d (J_q = D K) when `scaled_rows`.
    row_scale: Vec<f64>,
    scaled_rows: bool,
    /// The reduced Hessian R and R⁻¹ (n_u × n_u).
    r: DMatrix<f64>,
    r_inv: DMatrix<f64>,
    work: Vec<f64>,
    work2: Vec<f64>,
    /// The last [`factorize`](Layout::factorize) accepted an unpivoted LDLᵀ of K (K
    /// indefinite), whether or not it then finished: what the hook counts as `indefinite`.
    k_indefinite: bool,
}

impl Layout {
    /// The number of rows of the KKT matrix, 2 n + n_u.
    pub(super) fn dim(&self) -> usize {
        self.n_u + 2 * self.n
    }

    /// The number of triplets of the pattern (values per factorization).
    pub(super) fn nz(&self) -> usize {
        self.rows.len()
    }

    /// Whether this is the layout for `n_u` tensions, `n` displacements and this pattern.
    pub(super) fn matches(&self, n_u: usize, n: usize, rows: &[c_int], cols: &[c_int]) -> bool {
        self.n_u == n_u && self.n == n && self.rows == rows && self.cols == cols
    }

    /// Whether the last [`factorize`](Layout::factorize) accepted an unpivoted LDLᵀ of an
    /// indefinite K (counted even when it then refused, e.g. a singular reduced Hessian).
    pub(super) fn k_was_indefinite(&self) -> bool {
        self.k_indefinite
    }

    /// Classifies every triplet; `Err` when the pattern is not the ray problem's.
    pub(super) fn new(
        n_u: usize,
        n: usize,
        rows: &[c_int],
        cols: &[c_int],
    ) -> Result<Layout, String> {
        let dim = n_u + 2 * n;
        let (q0, l0) = (n_u, n_u + n);
        #[derive(Clone, Copy)]
        enum Raw {
            K(usize, usize),
            G(usize),
            Hqu(usize),
            Huu(usize, usize),
            Hqq(usize, usize),
            Dc,
        }
        let mut raw = Vec::with_capacity(rows.len());
        let mut k_entries = Vec::new();
        let mut hqq_entries = Vec::new();
        for (t, (&r, &c)) in rows.iter().zip(cols).enumerate() {
            if r < 1 || c < 1 || r as usize > dim || c as usize > dim {
                return Err(format!(
                    "entry {t} at ({r}, {c}) is outside the {dim}-row matrix"
                ));
            }
            let (r, c) = (r as usize - 1, c as usize - 1);
            let (r, c) = if r >= c { (r, c) } else { (c, r) };
            raw.push(if c < q0 {
                if r < q0 {
                    Raw::Huu(r, c)
                } else if r < l0 {
                    Raw::Hqu(r - q0 + c * n)
                } else {
                    Raw::G(r - l0 + c * n)
                }
            } else if c < l0 {
                let j = c - q0;
                if r < l0 {
                    hqq_entries.push((r - q0, j));
                    Raw::Hqq(r - q0, j)
                } else {
                    let i = r - l0;
                    k_entries.push((i.max(j), i.min(j)));
                    Raw::K(i, j)
                }
            } else if r == c {
                Raw::Dc
            } else {
                return Err(format!(
                    "entry {t} couples two equality rows ({}, {})",
                    r - l0,
                    c - l0
                ));
            });
        }
        let k = LowerCsc::new(n, k_entries, true);
        let hqq = LowerCsc::new(n, hqq_entries, false);
        let slots = raw
            .into_iter()
            .map(|e| match e {
                Raw::K(i, j) if i >= j => Slot::KLower(k.slot(i, j).unwrap() as u32),
                Raw::K(i, j) => Slot::KUpper(k.slot(j, i).unwrap() as u32),
                Raw::G(s) => Slot::G(s as u32),
                Raw::Hqu(s) => Slot::Hqu(s as u32),
                Raw::Huu(a, b) => Slot::Huu((a + b * n_u) as u32, (b + a * n_u) as u32),
                Raw::Hqq(i, j) => Slot::Hqq(hqq.slot(i, j).unwrap() as u32),
                Raw::Dc => Slot::Dc,
            })
            .collect();
        let diag = (0..n).map(|j| k.slot(j, j).unwrap()).collect();
        let pattern = Pattern {
            n,
            col_ptr: k.col_ptr.clone(),
            row_idx: k.row_idx.clone(),
            diag,
        };
        let chol = SparseCholesky::new(&pattern).map_err(|e| e.to_string())?;
        let mut degree = vec![0usize; n + 1];
        for j in 0..n {
            for s in k.col_ptr[j]..k.col_ptr[j + 1] {
                let i = k.row_idx[s];
                if i != j {
                    degree[i + 1] += 1;
                    degree[j + 1] += 1;
                }
            }
        }
        for a in 0..n {
            degree[a + 1] += degree[a];
        }
        let adj_ptr = degree;
        let mut fill = adj_ptr.clone();
        let mut adj = vec![(0, 0); adj_ptr[n]];
        for j in 0..n {
            for s in k.col_ptr[j]..k.col_ptr[j + 1] {
                let i = k.row_idx[s];
                if i != j {
                    adj[fill[i]] = (j, s);
                    fill[i] += 1;
                    adj[fill[j]] = (i, s);
                    fill[j] += 1;
                }
            }
        }
        Ok(Layout {
            n_u,
            n,
            rows: rows.to_vec(),
            cols: cols.to_vec(),
            slots,
            k_upper: vec![0.0; k.values.len()],
            k,
            chol,
            hqq,
            g: vec![0.0; n * n_u],
            hqu: vec![0.0; n * n_u],
            huu: vec![0.0; n_u * n_u],
            z: vec![0.0; n * n_u],
            hz: vec![0.0; n * n_u],
            adj_ptr,
            adj,
            row_scale: vec![1.0; n],
            scaled_rows: false,
            r: DMatrix::zeros(n_u, n_u),
            r_inv: DMatrix::zeros(n_u, n_u),
            work: vec![0.0; n],
            work2: vec![0.0; n],
            k_indefinite: false,
        })
    }

    /// Factorizes the matrix with values `a` (one per triplet); returns the number of negative
    /// eigenvalues of the whole KKT matrix.
    pub(super) fn factorize(&mut self, a: &[f64]) -> Result<usize, Refusal> {
        let (n, n_u) = (self.n, self.n_u);
        self.k_indefinite = false;
        self.k.values.fill(0.0);
        self.k_upper.fill(0.0);
        self.hqq.values.fill(0.0);
        self.g.fill(0.0);
        self.hqu.fill(0.0);
        self.huu.fill(0.0);
        let mut dc_max = 0.0f64;
        for (&slot, &v) in self.slots.iter().zip(a) {
            match slot {
                Slot::KLower(s) => self.k.values[s as usize] += v,
                Slot::KUpper(s) => self.k_upper[s as usize] += v,
                Slot::G(s) => self.g[s as usize] += v,
                Slot::Hqu(s) => self.hqu[s as usize] += v,
                Slot::Huu(s, t) => {
                    self.huu[s as usize] += v;
                    if s != t {
                        self.huu[t as usize] += v;
                    }
                }
                Slot::Hqq(s) => self.hqq.values[s as usize] += v,
                Slot::Dc => dc_max = dc_max.max(v.abs()),
            }
        }
        if !a.iter().all(|v| v.is_finite()) {
            return Err(Refusal::Decline("the matrix has non-finite entries"));
        }
        if dc_max != 0.0 {
            return Err(Refusal::Decline(
                "Ipopt regularized the equality block (δ_c ≠ 0)",
            ));
        }
        // The q block of J is K itself, unless Ipopt scaled the equality rows (its
        // gradient-based scaling does when a row's largest entry exceeds
        // `nlp_scaling_max_gradient`): then it is D K, D diagonal, and the rows' scales are
        // recovered from the ratios of mirrored entries.
        self.scaled_rows = false;
        if !self.k_is_symmetric() {
            if !self.recover_row_scaling() || !self.k_is_symmetric() {
                return Err(Refusal::Decline(
                    "the Jacobian's displacement block is not a row-scaled symmetric matrix",
                ));
            }
            self.scaled_rows = true;
        }
        if !self.chol.factorize(&self.k.values) {
            // An indefinite K (an iterate past a limit point): LDLᵀ without pivoting, kept
            // only if it solves a system with a known solution accurately.
            if !self.chol.factorize_ldlt(&self.k.values) || !self.ldlt_is_accurate() {
                return Err(Refusal::Decline(
                    "K is indefinite and its unpivoted LDLᵀ is inaccurate",
                ));
            }
            self.k_indefinite = true;
        }
        // Z_q = −K⁻¹ G and H_qq Z_q + H_qu.
        for k in 0..n_u {
            let zk = &mut self.z[k * n..(k + 1) * n];
            for (z, g) in zk.iter_mut().zip(&self.g[k * n..(k + 1) * n]) {
                *z = -g;
            }
            self.chol
                .solve_in_place(zk)
                .map_err(|_| Refusal::Decline("the K solve failed"))?;
            let hzk = &mut self.hz[k * n..(k + 1) * n];
            hzk.copy_from_slice(&self.hqu[k * n..(k + 1) * n]);
            self.hqq.mul_add(&self.z[k * n..(k + 1) * n], hzk);
        }
        let mut r = DMatrix::zeros(n_u, n_u);
        for a in 0..n_u {
            for b in 0..n_u {
                let za = &self.z[a * n..(a + 1) * n];
                let hza = &self.hqu[a * n..(a + 1) * n];
                let zb = &self.z[b * n..(b + 1) * n];
                let hzb = &self.hz[b * n..(b + 1) * n];
                r[(a, b)] = self.huu[a + b * n_u] + dot(hza, zb) + dot(za, hzb);
            }
        }
        let r = (&r + r.transpose()) * 0.5;
        if !r.iter().all(|v| v.is_finite()) {
            return Err(Refusal::Decline("the reduced Hessian is not finite"));
        }
        // Symmetric diagonal scaling before the eigenvalues: tensions at a bound carry barrier
        // terms Σ of 1e14 and more next to O(1) curvature of the free ones, and an unscaled
        // eigen-decomposition would lose the small eigenvalues to rounding. D R D is congruent
        // to R (same inertia) and R⁻¹ = D (D R D)⁻¹ D.
        let d = nalgebra::DVector::from_fn(n_u, |a, _| {
            let v = r[(a, a)].abs();
            if v > 0.0 { 1.0 / v.sqrt() } else { 1.0 }
        });
        let scaled = DMatrix::from_fn(n_u, n_u, |a, b| d[a] * r[(a, b)] * d[b]);
        let eig = SymmetricEigen::new(scaled);
        let scale = eig.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if n_u > 0 && eig.eigenvalues.iter().any(|&l| l.abs() <= 1e-14 * scale) {
            return Err(Refusal::Singular);
        }
        let negative = eig.eigenvalues.iter().filter(|&&l| l < 0.0).count();
        let inv = eig.eigenvalues.map(|l| 1.0 / l);
        let dm = DMatrix::from_diagonal(&d);
        self.r = r;
        self.r_inv = &dm
            * (&eig.eigenvectors * DMatrix::from_diagonal(&inv) * eig.eigenvectors.transpose())
            * &dm;
        Ok(n + negative)
    }

    /// Whether the q block is symmetric to 1e-10 of its largest entry.
    fn k_is_symmetric(&self) -> bool {
        let k_max = self.k.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let tol = 1e-10 * k_max;
        (0..self.n).all(|j| {
            (self.k.col_ptr[j]..self.k.col_ptr[j + 1]).all(|s| {
                self.k.row_idx[s] == j || (self.k.values[s] - self.k_upper[s]).abs() <= tol
            })
        })
    }

    /// Row scales d with J_q = D K, K symmetric, up to one factor per connected block: from
    /// d_0 = 1 along the graph of K, d_i = d_j J_ij / J_ji over entries that are not
    /// negligible (≥ 1e-6 of their rows' largest). Then the q block, G and (in solves) the
    /// equality rows are divided by d and the multipliers recovered as dλ = D⁻¹ dλ'. False when
    /// some row is reached by no usable entry or a scale is not positive and finite.
    fn recover_row_scaling(&mut self) -> bool {
        let n = self.n;
        // Largest entry of each row of J_q: the lower slot (i, j) holds J_ij, the mirrored
        // J_ji is in `k_upper`.
        let mut row_max = vec![0.0f64; n];
        for j in 0..n {
            for s in self.k.col_ptr[j]..self.k.col_ptr[j + 1] {
                let i = self.k.row_idx[s];
                row_max[i] = row_max[i].max(self.k.values[s].abs());
                row_max[j] = row_max[j].max(self.k_upper[s].abs());
            }
        }
        let d = &mut self.row_scale;
        let mut seen = vec![false; n];
        let mut queue = std::collections::VecDeque::new();
        for start in 0..n {
            if seen[start] {
                continue;
            }
            seen[start] = true;
            d[start] = 1.0;
            queue.push_back(start);
            while let Some(a) = queue.pop_front() {
                for e in self.adj_ptr[a]..self.adj_ptr[a + 1] {
                    let (b, s) = self.adj[e];
                    if seen[b] {
                        continue;
                    }
                    // Slot s is (max(a,b), min(a,b)): values = J_{max,min}, upper = J_{min,max}.
                    let (j_ab, j_ba) = if a > b {
                        (self.k.values[s], self.k_upper[s])
                    } else {
                        (self.k_upper[s], self.k.values[s])
                    };
                    if j_ab.abs() < 1e-6 * row_max[a] || j_ba.abs() < 1e-6 * row_max[b] {
                        continue;
                    }
                    // J_ab = d_a K_ab, J_ba = d_b K_ab.
                    let db = d[a] * j_ba / j_ab;
                    if !(db.is_finite() && db > 0.0) {
                        return false;
                    }
                    d[b] = db;
                    seen[b] = true;
                    queue.push_back(b);
                }
            }
        }
        // Divide the q block's rows and G by d.
        for j in 0..n {
            for s in self.k.col_ptr[j]..self.k.col_ptr[j + 1] {
                let i = self.k.row_idx[s];
                self.k.values[s] /= d[i];
                self.k_upper[s] /= d[j];
            }
        }
        for k in 0..self.n_u {
            for (g, di) in self.g[k * n..(k + 1) * n].iter_mut().zip(d.iter()) {
                *g /= di;
            }
        }
        true
    }

    /// Whether the last factorization of K solves K x = K x* for x*_i = 1 + (i mod 7) / 7 to a
    /// relative error of 1e-9.
    fn ldlt_is_accurate(&mut self) -> bool {
        let n = self.n;
        let want: Vec<f64> = (0..n).map(|i| 1.0 + (i % 7) as f64 / 7.0).collect();
        self.work.fill(0.0);
        self.k.mul_add(&want, &mut self.work);
        if self.chol.solve_in_place(&mut self.work).is_err() {
            return false;
        }
        let err = self
            .work
            .iter()
            .zip(&want)
            .map(|(x, w)| (x - w) * (x - w))
            .sum::<f64>()
            .sqrt();
        let scale = want.iter().map(|w| w * w).sum::<f64>().sqrt();
        err <= 1e-9 * scale
    }

    /// Solves with the last factorization, in place: `b = (r_u, r_q, r_λ)` in, `(du, dq, dλ)`
    /// out.
    pub(super) fn solve(&mut self, b: &mut [f64]) {
        let (n, n_u) = (self.n, self.n_u);
        let (ru, rest) = b.split_at_mut(n_u);
        let (rq, rl) = rest.split_at_mut(n);
        if self.scaled_rows {
            // The rows D (G du + K dq) = r_λ.
            for (r, d) in rl.iter_mut().zip(&self.row_scale) {
                *r /= d;
            }
        }
        // dq₀ = K⁻¹ r_λ (in `work`), t = H_qq dq₀ (in `work2`).
        self.work.copy_from_slice(rl);
        self.chol
            .solve_in_place(&mut self.work)
            .expect("factorized before solving");
        self.work2.fill(0.0);
        self.hqq.mul_add(&self.work, &mut self.work2);
        let mut rhs = nalgebra::DVector::zeros(n_u);
        for a in 0..n_u {
            let za = &self.z[a * n..(a + 1) * n];
            let ha = &self.hqu[a * n..(a + 1) * n];
            rhs[a] = ru[a] + dot(za, rq) - dot(ha, &self.work) - dot(za, &self.work2);
        }
        // Two steps of refinement: with barrier terms of 1e14 on some tensions, R⁻¹ from the
        // scaled eigen-decomposition is accurate only relative to the largest component, and
        // the rows of R with huge diagonals need their small components to full precision.
        let mut du = &self.r_inv * &rhs;
        for _ in 0..2 {
            let s = &rhs - &self.r * &du;
            du += &self.r_inv * s;
        }
        // dq = dq₀ + Z_q du (into `work`), then s = r_q − H_qu du − H_qq dq (into r_λ's place).
        for a in 0..n_u {
            let za = &self.z[a * n..(a + 1) * n];
            for (w, z) in self.work.iter_mut().zip(za) {
                *w += z * du[a];
            }
        }
        self.work2.fill(0.0);
        self.hqq.mul_add(&self.work, &mut self.work2);
        for i in 0..n {
            let mut s = rq[i] - self.work2[i];
            for a in 0..n_u {
                s -= self.hqu[i + a * n] * du[a];
            }
            rl[i] = s;
        }
        self.chol
            .solve_in_place(rl)
            .expect("factorized before solving");
        if self.scaled_rows {
            // That was dλ' = D dλ.
            for (r, d) in rl.iter_mut().zip(&self.row_scale) {
                *r /= d;
            }
        }
        rq.copy_from_slice(&self.work);
        for a in 0..n_u {
            ru[a] = du[a];
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small random KKT system in the ray problem's pattern, as Ipopt hands it to MUMPS:
    /// 1-based triplets, mixed triangles, duplicated diagonal entries (Σ + δ_w added apart),
    /// the full J block. Returns (rows, cols, values, dense matrix).
    fn kkt(
        n_u: usize,
        n: usize,
        seed: u64,
        indefinite: bool,
    ) -> (Vec<c_int>, Vec<c_int>, Vec<f64>, DMatrix<f64>) {
        let mut s = seed;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let dim = n_u + 2 * n;
        // K: a banded SPD matrix; H_qq: banded symmetric (indefinite); G, H_qu dense.
        let mut k = DMatrix::<f64>::zeros(n, n);
        let mut hqq = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            for j in 0..=i {
                if i - j <= 2 {
                    let v = rnd();
                    k[(i, j)] = v;
                    k[(j, i)] = v;
                    let w = rnd();
                    hqq[(i, j)] = w;
                    hqq[(j, i)] = w;
                }
            }
            // Every third diagonal entry negative: an indefinite K.
            k[(i, i)] += if indefinite && i % 3 == 1 { -4.0 } else { 4.0 };
        }
        let mut m = DMatrix::<f64>::zeros(dim, dim);
        let (mut rows, mut cols, mut vals) = (vec![], vec![], vec![]);
        let mut push = |i: usize, j: usize, v: f64, m: &mut DMatrix<f64>| {
            rows.push(i as c_int + 1);
            cols.push(j as c_int + 1);
            vals.push(v);
            m[(i, j)] += v;
            if i != j {
                m[(j, i)] += v;
            }
        };
        for a in 0..n_u {
            push(a, a, 0.5 + rnd().abs(), &mut m); // Σ_u
            for b in 0..a {
                push(a, b, 0.1 * rnd(), &mut m);
            }
            for i in 0..n {
                push(n_u + i, a, rnd(), &mut m); // H_qu
                push(n_u + n + i, a, rnd(), &mut m); // G
            }
        }
        for i in 0..n {
            for j in 0..=i {
                if hqq[(i, j)] != 0.0 {
                    push(n_u + i, n_u + j, hqq[(i, j)], &mut m);
                }
            }
            push(n_u + i, n_u + i, 1e-3, &mut m); // δ_w, separately
            push(n_u + n + i, n_u + n + i, 0.0, &mut m); // −δ_c
        }
        for i in 0..n {
            for j in 0..n {
                if k[(i, j)] != 0.0 {
                    // Ipopt's J block: row λ_i, column q_j (upper entries given transposed).
                    if i >= j {
                        push(n_u + n + i, n_u + j, k[(i, j)], &mut m);
                    } else {
                        push(n_u + j, n_u + n + i, k[(i, j)], &mut m);
                    }
                }
            }
        }
        (rows, cols, vals, m)
    }

    #[test]
    fn structured_solve_matches_dense_lu_and_inertia() {
        let cases = [(1, 5, 1), (2, 9, 2), (3, 12, 3), (4, 20, 4)];
        for ((n_u, n, seed), indefinite) in cases.into_iter().flat_map(|c| [(c, false), (c, true)])
        {
            let (rows, cols, vals, m) = kkt(n_u, n, seed, indefinite);
            let mut layout = Layout::new(n_u, n, &rows, &cols).unwrap();
            let negative = layout.factorize(&vals).unwrap();
            let eig = SymmetricEigen::new(m.clone()).eigenvalues;
            let dense_negative = eig.iter().filter(|&&l| l < 0.0).count();
            assert_eq!(
                negative, dense_negative,
                "inertia, n_u {n_u} n {n} {indefinite}"
            );
            let dim = n_u + 2 * n;
            let b = nalgebra::DVector::from_fn(dim, |i, _| ((i * 7 % 11) as f64) - 5.0);
            let x = m.clone().lu().solve(&b).unwrap();
            let mut y = b.as_slice().to_vec();
            layout.solve(&mut y);
            let err = (nalgebra::DVector::from_vec(y) - &x).norm() / x.norm();
            assert!(
                err < 1e-10,
                "relative error {err:e}, n_u {n_u} n {n} {indefinite}"
            );
        }
    }

    /// Ipopt's gradient-based scaling divides some equality rows: the q block of J becomes
    /// D K. The solver recovers D and solves exactly.
    #[test]
    fn row_scaled_equalities_are_solved_exactly() {
        for (n_u, n, seed, indefinite) in [(2, 9, 5, false), (3, 14, 6, true)] {
            let (rows, cols, mut vals, m) = kkt(n_u, n, seed, indefinite);
            let dim = n_u + 2 * n;
            // Rows λ_i scaled by d_i in (0.01, 1] (a few left at 1, as Ipopt does).
            let scale: Vec<f64> = (0..dim)
                .map(|i| match i.checked_sub(n_u + n) {
                    Some(l) if l % 3 != 0 => 0.01 + 0.99 * ((l * 37 % 17) as f64 / 17.0),
                    _ => 1.0,
                })
                .collect();
            for t in 0..rows.len() {
                vals[t] *= scale[rows[t] as usize - 1] * scale[cols[t] as usize - 1];
            }
            let m = DMatrix::from_fn(dim, dim, |i, j| scale[i] * m[(i, j)] * scale[j]);
            let mut layout = Layout::new(n_u, n, &rows, &cols).unwrap();
            let negative = layout
                .factorize(&vals)
                .expect("a row-scaled symmetric block");
            assert!(layout.scaled_rows);
            let dense_negative = SymmetricEigen::new(m.clone())
                .eigenvalues
                .iter()
                .filter(|&&l| l < 0.0)
                .count();
            assert_eq!(negative, dense_negative);
            let b = nalgebra::DVector::from_fn(dim, |i, _| ((i * 3 % 7) as f64) - 3.0);
            let x = m.clone().lu().solve(&b).unwrap();
            let mut y = b.as_slice().to_vec();
            layout.solve(&mut y);
            let err = (nalgebra::DVector::from_vec(y) - &x).norm() / x.norm();
            assert!(err < 1e-10, "relative error {err:e}");
        }
    }

    /// Tensions at their bounds carry barrier terms ~1e14 beside O(1) entries: not singular,
    /// and solved accurately.
    #[test]
    fn huge_barrier_terms_on_some_tensions_are_not_singular() {
        let (n_u, n) = (3, 12);
        let (rows, cols, mut vals, mut m) = kkt(n_u, n, 11, false);
        for a in 0..n_u - 1 {
            let t = (0..rows.len())
                .find(|&t| rows[t] == cols[t] && rows[t] as usize == a + 1)
                .unwrap();
            vals[t] += 1e14 * (a + 1) as f64;
            m[(a, a)] += 1e14 * (a + 1) as f64;
        }
        let mut layout = Layout::new(n_u, n, &rows, &cols).unwrap();
        let negative = layout.factorize(&vals).expect("not singular");
        // Inertia from the congruent, well-scaled matrix D M D.
        let dim = n_u + 2 * n;
        let d = nalgebra::DVector::from_fn(dim, |i, _| 1.0 / m[(i, i)].abs().max(1.0).sqrt());
        let scaled = DMatrix::from_fn(dim, dim, |i, j| d[i] * m[(i, j)] * d[j]);
        let dense_negative = SymmetricEigen::new(scaled)
            .eigenvalues
            .iter()
            .filter(|&&l| l < 0.0)
            .count();
        assert_eq!(negative, dense_negative);
        let b = nalgebra::DVector::from_fn(dim, |i, _| ((i * 5 % 13) as f64) - 6.0);
        let mut y = b.as_slice().to_vec();
        layout.solve(&mut y);
        let x = nalgebra::DVector::from_vec(y);
        let res = (&m * &x - &b).norm() / b.norm();
        // Dense LU with partial pivoting on the same matrix, for scale.
        let lu = m.clone().lu().solve(&b).unwrap();
        let res_lu = (&m * &lu - &b).norm() / b.norm();
        println!("relative residual {res:e} (dense LU {res_lu:e})");

        assert!(
            res < 1e-8 && res <= 100.0 * res_lu.max(1e-12),
            "relative residual {res:e}"
        );
    }

    #[test]
    fn declines_what_it_cannot_do() {
        let (n_u, n) = (2, 6);
        let (rows, cols, mut vals, _) = kkt(n_u, n, 7, false);
        let mut layout = Layout::new(n_u, n, &rows, &cols).unwrap();
        // δ_c ≠ 0.
        let dc = (0..rows.len())
            .find(|&t| rows[t] == cols[t] && rows[t] as usize > n_u + n)
            .unwrap();
        vals[dc] = -1e-8;
        assert!(matches!(layout.factorize(&vals), Err(Refusal::Decline(_))));
        vals[dc] = 0.0;
        // An unsymmetric q block (row scaling).
        let up = (0..rows.len())
            .find(|&t| cols[t] as usize > n_u + n && (rows[t] as usize) <= n_u + n)
            .unwrap();
        let saved = vals[up];
        vals[up] *= 1.5;
        assert!(matches!(layout.factorize(&vals), Err(Refusal::Decline(_))));
        vals[up] = saved;
        assert!(layout.factorize(&vals).is_ok());
        // A matrix coupling two equality rows is not the ray problem's.
        let mut rows2 = rows.clone();
        let mut cols2 = cols.clone();
        rows2.push((n_u + n + 2) as c_int);
        cols2.push((n_u + n + 1) as c_int);
        assert!(Layout::new(n_u, n, &rows2, &cols2).is_err());
        // Out of range.
        rows2.pop();
        cols2.pop();
        rows2.push((n_u + 2 * n + 1) as c_int);
        cols2.push(1);
        assert!(Layout::new(n_u, n, &rows2, &cols2).is_err());
    }
}
