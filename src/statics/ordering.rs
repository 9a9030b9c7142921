//! Nested dissection of the tangent's pattern by METIS (`METIS_NodeND`, Debian's
//! `libmetis-dev`, linked as `-lmetis`), beside faer's AMD.
//!
//! AMD, a minimum-degree ordering, is close to the best order for a slender body with a small
//! cross-section, such as the paper's trunk: its tangent is nearly banded. On a body with a
//! wider or holed cross-section it fills much more. The three-chamber trunk's shipped mesh,
//! in its earlier layout (74 889 free DOFs), gets 103.1 million factor values from AMD and
//! 58.3 million from nested dissection, and the factorization is 2.7 times as fast
//! (`cargo run --release --example factor_orderings -- scenarios/pneumatic-3-chambers.toml`).
//! [`CholeskyAnalysis::for_groups`](super::linear::CholeskyAnalysis::for_groups) computes both
//! and keeps the one with less fill ([`ND_GAIN`]).
//!
//! The graph given to METIS is that of the mesh's nodes, not of the dofs: the three dofs of a
//! node couple to the same dofs, so the compressed graph has the same separators at a ninth of
//! the edges. Each node's dofs stay together, in their own order. METIS's default options are
//! deterministic: the same pattern gives the same order on any machine and thread count.

use crate::fem::assembly::Pattern;

/// Nested dissection is kept only when its factor has at most this fraction of AMD's values.
/// At about equal fill AMD's order factorizes at least as fast (on the paper's trunk: 3.74 and
/// 3.77 million values, AMD the faster), and keeping AMD there keeps the tendon robots'
/// results exactly as they were.
pub const ND_GAIN: f64 = 0.9;

/// `METIS_NOPTIONS` of METIS 5.
const METIS_NOPTIONS: usize = 40;
/// `METIS_OK`.
const METIS_OK: i32 = 1;

#[link(name = "metis")]
unsafe extern "C" {
    /// METIS 5 (`idx_t` = 32-bit `int`, as Debian builds it: `IDXTYPEWIDTH 32` in
    /// `/usr/include/metis.h`).
    fn METIS_NodeND(
        nvtxs: *const i32,
        xadj: *const i32,
        adjncy: *const i32,
        vwgt: *const i32,
        options: *const i32,
        perm: *mut i32,
        iperm: *mut i32,
    ) -> i32;
    fn METIS_SetDefaultOptions(options: *mut i32) -> i32;
}

/// Nested-dissection order of the unknowns of `pattern` (`perm[new] = old`), computed on the
/// graph of the groups `group[i]` of unknowns (the node of each dof; ids need not be dense).
/// Unknowns of a group are consecutive, in increasing order. None when METIS fails or the
/// graph does not fit its 32-bit indices (then the caller keeps AMD).
pub fn nested_dissection(pattern: &Pattern, group: &[usize]) -> Option<Vec<usize>> {
    let n = pattern.n;
    if group.len() != n || n == 0 {
        return None;
    }
    // Dense group ids, in increasing order of the given ids.
    let mut ids: Vec<usize> = group.to_vec();
    ids.sort_unstable();
    ids.dedup();
    let dense = |g: usize| ids.binary_search(&g).expect("a listed group");
    let of: Vec<usize> = group.iter().map(|&g| dense(g)).collect();
    let m = ids.len();
    let mut adj: Vec<Vec<i32>> = vec![Vec::new(); m];
    for j in 0..n {
        for &i in &pattern.row_idx[pattern.col_ptr[j]..pattern.col_ptr[j + 1]] {
            let (a, b) = (of[i], of[j]);
            if a != b {
                adj[a].push(i32::try_from(b).ok()?);
                adj[b].push(i32::try_from(a).ok()?);
            }
        }
    }
    let mut xadj = Vec::with_capacity(m + 1);
    xadj.push(0i32);
    let mut adjncy: Vec<i32> = Vec::new();
    for a in adj.iter_mut() {
        a.sort_unstable();
        a.dedup();
        adjncy.extend_from_slice(a);
        xadj.push(i32::try_from(adjncy.len()).ok()?);
    }
    drop(adj);
    let nv = i32::try_from(m).ok()?;
    let mut options = [0i32; METIS_NOPTIONS];
    let mut perm = vec![0i32; m];
    let mut iperm = vec![0i32; m];
    // One call at a time: two threads may analyse the same model at once
    // (`Model::cholesky`), and METIS's thread safety depends on how GKlib was built.
    static METIS: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one = METIS.lock().unwrap_or_else(|e| e.into_inner());
    // SAFETY: the arrays have the lengths METIS_NodeND reads and writes (xadj m + 1, adjncy
    // xadj[m], perm and iperm m, options METIS_NOPTIONS); vwgt may be null.
    let rc = unsafe {
        METIS_SetDefaultOptions(options.as_mut_ptr());
        METIS_NodeND(
            &nv,
            xadj.as_ptr(),
            adjncy.as_ptr(),
            std::ptr::null(),
            options.as_ptr(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    if rc != METIS_OK {
        log::debug!("METIS_NodeND failed (status {rc}); keeping AMD");
        return None;
    }
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); m];
    for (i, &g) in of.iter().enumerate() {
        members[g].push(i);
    }
    let order: Vec<usize> = perm
        .iter()
        .flat_map(|&g| members[g as usize].iter().copied())
        .collect();
    (order.len() == n).then_some(order)
}
