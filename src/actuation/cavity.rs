//! A pressurized cavity: the volume enclosed by a triangulated surface in the mesh and its exact
//! first, second and third derivatives with respect to the node positions.
//!
//! A cavity actuator with pressure `u` adds `u g(q)` to the total potential with `g = −V(q)`,
//! where `V` is the volume enclosed by the deformed cavity surface; this module provides `V`
//! and its derivatives (the actuator's sign and its wiring into the model are the caller's).
//!
//! # Faces
//!
//! A face is a 3-node linear triangle `[n0, n1, n2]` or a 6-node quadratic triangle
//! `[n0, n1, n2, n3, n4, n5]`: corner nodes first, then the edge nodes in Gmsh order (`n3` on
//! edge (0,1), `n4` on edge (1,2), `n5` on edge (2,0)). On the reference triangle
//! `ξ, η ≥ 0, ξ + η ≤ 1` with `L0 = 1 − ξ − η`, `L1 = ξ`, `L2 = η`, the shape functions are
//! `N_a = L_a` (linear) and `N_a = L_a (2 L_a − 1)` for the corners, `4 L0 L1`, `4 L1 L2`,
//! `4 L2 L0` for the edge nodes (quadratic); a face's points are `x(ξ, η) = Σ_a N_a x_a`.
//!
//! # Volume and sign convention
//!
//! By the divergence theorem (`∇·x = 3`), the volume enclosed by a closed surface is
//!
//! `V = (1/3) ∮ x·n dA = Σ_faces V_f`,  `V_f = (1/3) ∫_ref x · (x_ξ × x_η) dξ dη`.
//!
//! `V` is **signed**: positive when every face is oriented counter-clockwise seen from outside
//! the enclosed region, i.e. when `x_ξ × x_η` (for a linear face `(x1 − x0) × (x2 − x0)`)
//! points out of the region; reversing every face negates `V`. For an open surface the sum is
//! still defined (the signed volume of the cone from the origin over the surface) but depends
//! on the origin; [`CavitySurface::open_edges`], [`CavitySurface::non_manifold_edges`] and
//! [`CavitySurface::mismatched_edges`] tell whether a surface is closed and consistently
//! oriented.
//!
//! # The trilinear form
//!
//! Inserting `x = Σ_a N_a x_a` gives `x · (x_ξ × x_η) = Σ_{a,b,c} N_a ∂_ξN_b ∂_ηN_c
//! det[x_a, x_b, x_c]`, so
//!
//! `V_f = Σ_{a,b,c} C_abc det[x_a, x_b, x_c]`,  `C_abc = (1/3) ∫_ref N_a ∂_ξN_b ∂_ηN_c dξ dη`,
//!
//! with constant coefficients per face type. Since `det` is alternating, only the alternating
//! part of `C` contributes, and collecting the six permutations of each index set gives
//!
//! `V_f = Σ_{a<b<c} w_abc det[x_a, x_b, x_c]`,  `w_abc = Σ_{π ∈ S3} sign(π) C_π(a,b,c)`,
//!
//! 1 term for a 3-node face (`w_012 = 1/6`, i.e. `V_f = det[x0, x1, x2]/6`) and 20 for a
//! 6-node face. The table of `w` is computed once per face type (on first use) and shared.
//!
//! # Quadrature
//!
//! `C` is computed by a triangle rule that integrates the integrand exactly. For a 6-node face
//! `N_a` has degree 2 and `∂N` degree 1, so `N_a ∂_ξN_b ∂_ηN_c` has degree 2 + 1 + 1 = 4:
//! Dunavant's 6-point rule of degree 4 (two orbits of three points, positive weights, points
//! inside the triangle; the fewest points for degree 4) is exact. For a 3-node face the
//! integrand has degree 1 + 0 + 0 = 1 and the one-point centroid rule (degree 1) is exact.
//! The tests check both rules on every monomial `ξ^i η^j` up to their degree against
//! `∫ ξ^i η^j = i! j! / (i + j + 2)!`.
//!
//! # Derivatives
//!
//! `V` is cubic in the node positions, and each term `w det[x_a, x_b, x_c]` is linear in each
//! of its three (distinct) nodes. With `∂det[a,b,c]/∂a = b × c`, `∂det/∂b = c × a`,
//! `∂det/∂c = a × b` and the skew matrix `[v]×` (`[v]× y = v × y`), per term:
//!
//! - gradient (quadratic in `x`): `∂/∂x_a = w x_b × x_c`, `∂/∂x_b = w x_c × x_a`,
//!   `∂/∂x_c = w x_a × x_b`;
//! - Hessian (linear in `x`): `H_ab = −w [x_c]×`, `H_bc = −w [x_a]×`, `H_ca = −w [x_b]×` and
//!   the transposes `H_ba = H_abᵀ = w [x_c]×` etc.; the diagonal blocks are zero (each term is
//!   linear in each node), so `∇²V` is symmetric;
//! - Hessian-vector product: `(∇²V · d)_a = w (d_b × x_c + x_b × d_c)` and cyclically (the
//!   derivative of the gradient along `d`);
//! - third derivative (constant): the derivative of `∇²V` along a direction field `d` is the
//!   Hessian formula with `x` replaced by `d`, e.g. `D_ab = −w [d_c]×`, independent of `x`.
//!
//! Because `V` is cubic, its Taylor expansion terminates:
//! `V(x + d) = V + ∇V·d + ½ dᵀ ∇²V d + ⅙ dᵀ D[d] d` exactly (checked in the tests).
//!
//! # Accuracy
//!
//! The volume and its derivatives are exact (up to round-off) for the interpolated surface;
//! the only approximation is the surface's geometry. On a unit sphere whose nodes lie on the
//! sphere, the relative volume error falls like `h²` with 3-node faces and like `h⁴` with
//! 6-node faces (9.1e-6 vs 8.6e-3 on the same 1280-triangle icosphere; see the tests).

use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// A point of a triangle quadrature rule on the reference triangle: `(ξ, η, weight)`, the
/// weights summing to the reference area 1/2.
type QuadPoint = (f64, f64, f64);

/// The one-point centroid rule, exact for polynomials of degree ≤ 1.
fn centroid_rule() -> Vec<QuadPoint> {
    vec![(1.0 / 3.0, 1.0 / 3.0, 0.5)]
}

/// Dunavant's 6-point rule, exact for polynomials of degree ≤ 4: the orbits of the barycentric
/// points `(a, a, 1 − 2a)` and `(b, b, 1 − 2b)` with weights `w_a`, `w_b` (normalized to sum
/// to 1 over the six points, times the area 1/2). The closed forms give the constants to full
/// double precision.
fn dunavant4_rule() -> Vec<QuadPoint> {
    let s10 = 10f64.sqrt();
    let r = (38.0 - 44.0 * (0.4f64).sqrt()).sqrt();
    let a = (8.0 - s10 + r) / 18.0;
    let b = (8.0 - s10 - r) / 18.0;
    let q = (213125.0 - 53320.0 * s10).sqrt();
    let wa = (620.0 + q) / 3720.0;
    let wb = (620.0 - q) / 3720.0;
    let mut rule = Vec::with_capacity(6);
    for (p, w) in [(a, wa), (b, wb)] {
        let c = 1.0 - 2.0 * p;
        for (xi, eta) in [(p, p), (p, c), (c, p)] {
            rule.push((xi, eta, 0.5 * w));
        }
    }
    rule
}

/// Shape functions of an `n`-node triangle (3 or 6) at `(ξ, η)`: values, `∂/∂ξ`, `∂/∂η`.
fn shape(n: usize, xi: f64, eta: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let l = [1.0 - xi - eta, xi, eta];
    // ∂L/∂ξ and ∂L/∂η.
    let dl = [(-1.0, -1.0), (1.0, 0.0), (0.0, 1.0)];
    match n {
        3 => (
            l.to_vec(),
            dl.iter().map(|d| d.0).collect(),
            dl.iter().map(|d| d.1).collect(),
        ),
        6 => {
            let (mut v, mut dx, mut de) = (vec![0.0; 6], vec![0.0; 6], vec![0.0; 6]);
            for a in 0..3 {
                v[a] = l[a] * (2.0 * l[a] - 1.0);
                dx[a] = (4.0 * l[a] - 1.0) * dl[a].0;
                de[a] = (4.0 * l[a] - 1.0) * dl[a].1;
            }
            // Edge nodes 3, 4, 5 on edges (0,1), (1,2), (2,0).
            for (k, (i, j)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
                v[3 + k] = 4.0 * l[i] * l[j];
                dx[3 + k] = 4.0 * (dl[i].0 * l[j] + l[i] * dl[j].0);
                de[3 + k] = 4.0 * (dl[i].1 * l[j] + l[i] * dl[j].1);
            }
            (v, dx, de)
        }
        _ => unreachable!("faces have 3 or 6 nodes"),
    }
}

/// The quadrature rule used for `n`-node faces: exact for the degree of `N_a ∂_ξN_b ∂_ηN_c`.
fn face_rule(n: usize) -> Vec<QuadPoint> {
    if n == 3 {
        centroid_rule()
    } else {
        dunavant4_rule()
    }
}

/// `C_abc = (1/3) ∫_ref N_a ∂_ξN_b ∂_ηN_c dξ dη` for an `n`-node face (3 or 6), flattened as
/// `c[(a n + b) n + c]`.
fn volume_coefficients(n: usize) -> Vec<f64> {
    let mut coef = vec![0.0; n * n * n];
    for (xi, eta, w) in face_rule(n) {
        let (v, dx, de) = shape(n, xi, eta);
        for a in 0..n {
            for b in 0..n {
                for c in 0..n {
                    coef[(a * n + b) * n + c] += w * v[a] * dx[b] * de[c] / 3.0;
                }
            }
        }
    }
    coef
}

/// One term `w det[x_a, x_b, x_c]` (`a < b < c` local node indices) of a face's volume.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Term {
    a: usize,
    b: usize,
    c: usize,
    w: f64,
}

/// The terms of an `n`-node face: `w_abc = Σ_π sign(π) C_π(a,b,c)` over the permutations.
fn volume_terms(n: usize) -> Vec<Term> {
    let coef = volume_coefficients(n);
    let at = |a: usize, b: usize, c: usize| coef[(a * n + b) * n + c];
    let mut terms = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            for c in b + 1..n {
                let w = at(a, b, c) + at(b, c, a) + at(c, a, b)
                    - at(b, a, c)
                    - at(a, c, b)
                    - at(c, b, a);
                terms.push(Term { a, b, c, w });
            }
        }
    }
    terms
}

/// The shared term table for `n`-node faces (3 or 6), computed on first use.
fn terms_for(n: usize) -> &'static [Term] {
    static LINEAR: OnceLock<Vec<Term>> = OnceLock::new();
    static QUADRATIC: OnceLock<Vec<Term>> = OnceLock::new();
    match n {
        3 => LINEAR.get_or_init(|| volume_terms(3)),
        6 => QUADRATIC.get_or_init(|| volume_terms(6)),
        _ => unreachable!("faces have 3 or 6 nodes"),
    }
}

/// `det[a, b, c] = a · (b × c)`.
fn det(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> f64 {
    a.dot(&b.cross(c))
}

/// The local Hessian blocks `∂²V_f/∂x_i∂x_j` of a face whose nodes are at `y` (node positions
/// or, for the third derivative, a direction field; the Hessian is linear in them).
fn face_hessian_blocks(terms: &[Term], y: &[Vector3<f64>]) -> [[Matrix3<f64>; 6]; 6] {
    let mut h = [[Matrix3::zeros(); 6]; 6];
    for t in terms {
        let (a, b, c) = (t.a, t.b, t.c);
        for (i, j, k) in [(a, b, c), (b, c, a), (c, a, b)] {
            let m = y[k].cross_matrix() * t.w;
            h[i][j] -= m;
            h[j][i] += m;
        }
    }
    h
}

/// A closed (or open) triangulated surface bounding a cavity: faces of 3 or 6 global node ids
/// (both kinds may be mixed), oriented counter-clockwise seen from outside the cavity for a
/// positive [`volume`](Self::volume).
///
/// Every function taking node positions `x` panics if a face's node id is not below `x.len()`.
#[derive(Debug, Clone, PartialEq)]
pub struct CavitySurface {
    faces: Vec<Vec<usize>>,
}

/// How one face uses a corner edge (for the closedness checks).
#[derive(Debug, Clone, Copy, PartialEq)]
struct EdgeUse {
    /// The face runs from the smaller to the larger node id.
    forward: bool,
    /// The face's edge node on this edge (None for a 3-node face).
    mid: Option<usize>,
}

impl CavitySurface {
    /// A surface from its faces, each 3 (linear) or 6 (quadratic, corners first, then edge
    /// nodes in Gmsh order) global node ids. [`Error::InvalidArgument`] naming the face index
    /// if a face has another number of nodes or repeats a node.
    pub fn new(faces: Vec<Vec<usize>>) -> Result<Self> {
        for (i, f) in faces.iter().enumerate() {
            if f.len() != 3 && f.len() != 6 {
                return Err(Error::invalid(format!(
                    "cavity face {i} has {} nodes; a face has 3 (linear) or 6 (quadratic)",
                    f.len()
                )));
            }
            let mut sorted = f.clone();
            sorted.sort_unstable();
            if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
                return Err(Error::invalid(format!(
                    "cavity face {i} repeats node {} ({f:?})",
                    w[0]
                )));
            }
        }
        Ok(Self { faces })
    }

    /// The faces, as given to [`new`](Self::new).
    pub fn faces(&self) -> &[Vec<usize>] {
        &self.faces
    }

    /// The node ids of face `f` (3 or 6).
    pub fn face_nodes(&self, f: usize) -> &[usize] {
        &self.faces[f]
    }

    /// The nodes of all faces, sorted, without repetitions (for sparsity patterns).
    pub fn nodes(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self.faces.iter().flatten().copied().collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// Positions of face `f`'s nodes taken from `y` (node positions or a direction field).
    fn gather(&self, f: usize, y: &[Vector3<f64>]) -> ([Vector3<f64>; 6], &'static [Term]) {
        let nodes = &self.faces[f];
        let mut p = [Vector3::zeros(); 6];
        for (k, &n) in nodes.iter().enumerate() {
            p[k] = y[n];
        }
        (p, terms_for(nodes.len()))
    }

    /// The signed volume `V_f` contributed by face `f` at node positions `x` (m³).
    pub fn face_volume(&self, f: usize, x: &[Vector3<f64>]) -> f64 {
        let (p, terms) = self.gather(f, x);
        terms
            .iter()
            .map(|t| t.w * det(&p[t.a], &p[t.b], &p[t.c]))
            .sum()
    }

    /// The signed enclosed volume `V` (m³) at node positions `x`: positive for a closed
    /// surface whose faces are counter-clockwise seen from outside the cavity.
    pub fn volume(&self, x: &[Vector3<f64>]) -> f64 {
        (0..self.faces.len()).map(|f| self.face_volume(f, x)).sum()
    }

    /// Calls `f(node, ∂V/∂x_node)` for every face's node contribution (a node shared by
    /// several faces appears several times; the caller sums).
    pub fn for_each_gradient(&self, x: &[Vector3<f64>], mut f: impl FnMut(usize, Vector3<f64>)) {
        for face in 0..self.faces.len() {
            let (p, terms) = self.gather(face, x);
            let mut g = [Vector3::zeros(); 6];
            for t in terms {
                g[t.a] += p[t.b].cross(&p[t.c]) * t.w;
                g[t.b] += p[t.c].cross(&p[t.a]) * t.w;
                g[t.c] += p[t.a].cross(&p[t.b]) * t.w;
            }
            for (k, &n) in self.faces[face].iter().enumerate() {
                f(n, g[k]);
            }
        }
    }

    /// Calls `f(node_i, node_j, ∂²V_f/∂x_i∂x_j)` for every ordered pair of face `face`'s
    /// nodes, both orders and including `i = j` (whose block is zero: `V_f` is linear in each
    /// node), so the pairs cover the face's full sparsity pattern.
    pub fn for_each_face_hessian(
        &self,
        face: usize,
        x: &[Vector3<f64>],
        mut f: impl FnMut(usize, usize, Matrix3<f64>),
    ) {
        let (p, terms) = self.gather(face, x);
        let h = face_hessian_blocks(terms, &p);
        let nodes = &self.faces[face];
        for (i, &ni) in nodes.iter().enumerate() {
            for (j, &nj) in nodes.iter().enumerate() {
                f(ni, nj, h[i][j]);
            }
        }
    }

    /// [`for_each_face_hessian`](Self::for_each_face_hessian) over all faces: `∇²V`.
    pub fn for_each_hessian(
        &self,
        x: &[Vector3<f64>],
        mut f: impl FnMut(usize, usize, Matrix3<f64>),
    ) {
        for face in 0..self.faces.len() {
            self.for_each_face_hessian(face, x, &mut f);
        }
    }

    /// Calls `f(node, (∇²V · dir)_node)` for every face's node contribution (a node can
    /// appear several times); the Hessian-vector product without forming the Hessian. `dir`
    /// holds one vector per global node, like `x`.
    pub fn for_each_hessian_vector(
        &self,
        x: &[Vector3<f64>],
        dir: &[Vector3<f64>],
        mut f: impl FnMut(usize, Vector3<f64>),
    ) {
        for face in 0..self.faces.len() {
            let (p, terms) = self.gather(face, x);
            let (d, _) = self.gather(face, dir);
            let mut hv = [Vector3::zeros(); 6];
            for t in terms {
                let (a, b, c) = (t.a, t.b, t.c);
                hv[a] += (d[b].cross(&p[c]) + p[b].cross(&d[c])) * t.w;
                hv[b] += (d[c].cross(&p[a]) + p[c].cross(&d[a])) * t.w;
                hv[c] += (d[a].cross(&p[b]) + p[a].cross(&d[b])) * t.w;
            }
            for (k, &n) in self.faces[face].iter().enumerate() {
                f(n, hv[k]);
            }
        }
    }

    /// Calls `f(node_i, node_j, D)` with `D = d/dε ∂²V_f/∂x_i∂x_j (x + ε dir)` (the third
    /// derivative of face `face`'s volume contracted with `dir`) for every ordered pair of the
    /// face's nodes, both orders and including `i = j` (zero), like
    /// [`for_each_face_hessian`](Self::for_each_face_hessian). The third derivative is
    /// constant, so `D` does not depend on the node positions; `_x` is taken for symmetry with
    /// the other derivatives (and with [`Tendon`](crate::actuation::Tendon)'s) and not read.
    pub fn for_each_face_hessian_derivative(
        &self,
        face: usize,
        _x: &[Vector3<f64>],
        dir: &[Vector3<f64>],
        mut f: impl FnMut(usize, usize, Matrix3<f64>),
    ) {
        // ∇²V_f is linear in the node positions: its derivative along dir is ∇²V_f at dir.
        let (d, terms) = self.gather(face, dir);
        let h = face_hessian_blocks(terms, &d);
        let nodes = &self.faces[face];
        for (i, &ni) in nodes.iter().enumerate() {
            for (j, &nj) in nodes.iter().enumerate() {
                f(ni, nj, h[i][j]);
            }
        }
    }

    /// [`for_each_face_hessian_derivative`](Self::for_each_face_hessian_derivative) over all
    /// faces: the derivative of `∇²V` along `dir` (independent of `x`).
    pub fn for_each_hessian_derivative(
        &self,
        x: &[Vector3<f64>],
        dir: &[Vector3<f64>],
        mut f: impl FnMut(usize, usize, Matrix3<f64>),
    ) {
        for face in 0..self.faces.len() {
            self.for_each_face_hessian_derivative(face, x, dir, &mut f);
        }
    }

    /// Every corner edge (sorted node pair) with the faces' uses of it.
    fn edge_uses(&self) -> BTreeMap<[usize; 2], Vec<EdgeUse>> {
        let mut edges: BTreeMap<[usize; 2], Vec<EdgeUse>> = BTreeMap::new();
        for face in &self.faces {
            for k in 0..3 {
                let (i, j) = (face[k], face[(k + 1) % 3]);
                let mid = (face.len() == 6).then(|| face[3 + k]);
                edges
                    .entry([i.min(j), i.max(j)])
                    .or_default()
                    .push(EdgeUse {
                        forward: i < j,
                        mid,
                    });
            }
        }
        edges
    }

    /// Corner-node edges (sorted pairs, in increasing order) used by exactly one face: the
    /// rims of an open surface. Empty for a closed surface.
    pub fn open_edges(&self) -> Vec<[usize; 2]> {
        self.edge_uses()
            .into_iter()
            .filter(|(_, uses)| uses.len() == 1)
            .map(|(e, _)| e)
            .collect()
    }

    /// Corner-node edges (sorted pairs, in increasing order) used by more than two faces: the
    /// surface is not a manifold there.
    pub fn non_manifold_edges(&self) -> Vec<[usize; 2]> {
        self.edge_uses()
            .into_iter()
            .filter(|(_, uses)| uses.len() > 2)
            .map(|(e, _)| e)
            .collect()
    }

    /// Corner-node edges (sorted pairs, in increasing order) shared by exactly two faces that
    /// do not join properly: both faces run along the edge in the same direction (their
    /// orientations disagree, so the signed volume is not the enclosed one), or they carry
    /// different edge nodes (two 6-node faces with different edge nodes, or a 6-node and a
    /// 3-node face: the curved and the straight edge need not coincide, leaving a gap).
    pub fn mismatched_edges(&self) -> Vec<[usize; 2]> {
        self.edge_uses()
            .into_iter()
            .filter(|(_, uses)| {
                uses.len() == 2
                    && (uses[0].forward == uses[1].forward || uses[0].mid != uses[1].mid)
            })
            .map(|(e, _)| e)
            .collect()
    }

    /// True when the surface is closed, manifold and consistently oriented: no
    /// [`open_edges`](Self::open_edges), [`non_manifold_edges`](Self::non_manifold_edges) or
    /// [`mismatched_edges`](Self::mismatched_edges). Then [`volume`](Self::volume) is the
    /// enclosed volume (positive for outward-oriented faces) and does not depend on the origin.
    pub fn is_closed(&self) -> bool {
        self.edge_uses().values().all(|uses| {
            uses.len() == 2 && uses[0].forward != uses[1].forward && uses[0].mid == uses[1].mid
        })
    }
}

/// A pressurized cavity as an actuator: `g = −V(q)` (m³), so a gauge pressure `u` (Pa) adds
/// `−u V` to the total potential and pushes the wall outwards. The surface's faces point out of
/// the cavity (into the surrounding solid), so that `V > 0` at rest.
#[derive(Debug, Clone, PartialEq)]
pub struct Cavity {
    /// Name for reports.
    pub name: String,
    /// The cavity wall.
    pub surface: CavitySurface,
    /// Lower pressure bound (Pa).
    pub min_pressure: f64,
    /// Upper pressure bound (Pa), ≥ `min_pressure`.
    pub max_pressure: f64,
}

impl Cavity {
    /// A cavity on `faces` (3- or 6-node, node ids into `rest`), oriented so that its volume at
    /// rest is positive (every face reversed when it is not). The wall must be closed and
    /// consistently oriented, or each of its open edges must lie on fully fixed nodes
    /// (`fixed[node] == [true; 3]`) or in a plane through the origin across which its nodes are
    /// held (`x_i = 0` at rest and component `i` fixed: a symmetry support), so that the
    /// missing lid adds a constant to V (nothing, for a lid in a plane through the origin). The
    /// orientation of an open wall is taken with the volume measured from the centroid of its
    /// rim, or from the origin when every rim is held in such planes. Errors name the cavity
    /// and, for an open wall, its open edges.
    pub fn new(
        name: &str,
        faces: Vec<Vec<usize>>,
        (min_pressure, max_pressure): (f64, f64),
        rest: &[Vector3<f64>],
        fixed: &[[bool; 3]],
    ) -> Result<Cavity> {
        let bad = |what: String| Err(Error::InvalidArgument(format!("cavity {name}: {what}")));
        if faces.is_empty() {
            return bad("no faces".into());
        }
        if !(min_pressure.is_finite() && max_pressure.is_finite() && min_pressure <= max_pressure) {
            return bad(format!(
                "pressure range [{min_pressure}, {max_pressure}] Pa must be finite with min <= max"
            ));
        }
        let mut surface = match CavitySurface::new(faces) {
            Ok(s) => s,
            Err(e) => return bad(e.to_string()),
        };
        if let Some(&n) = surface
            .nodes()
            .iter()
            .find(|&&n| n >= rest.len() || n >= fixed.len())
        {
            return bad(format!("node {n} is not a node of the mesh"));
        }
        let list = |edges: &[[usize; 2]]| {
            let shown: Vec<String> = edges
                .iter()
                .take(8)
                .map(|e| format!("{}-{}", e[0], e[1]))
                .collect();
            let more = edges.len().saturating_sub(8);
            if more > 0 {
                format!("{} and {more} more", shown.join(", "))
            } else {
                shown.join(", ")
            }
        };
        let non_manifold = surface.non_manifold_edges();
        if !non_manifold.is_empty() {
            return bad(format!(
                "its wall has edges shared by more than two faces (nodes {})",
                list(&non_manifold)
            ));
        }
        let mismatched = surface.mismatched_edges();
        if !mismatched.is_empty() {
            return bad(format!(
                "its faces are not consistently oriented or do not match along edges (nodes {})",
                list(&mismatched)
            ));
        }
        let open = surface.open_edges();
        let size = rest.iter().fold(0.0f64, |m, p| m.max(p.amax()));
        let clamped = |n: usize| fixed[n] == [true; 3];
        let in_held_plane = |e: &[usize; 2]| {
            (0..3).any(|i| {
                e.iter()
                    .all(|&n| fixed[n][i] && rest[n][i].abs() <= 1e-9 * size.max(f64::MIN_POSITIVE))
            })
        };
        let loose: Vec<[usize; 2]> = open
            .iter()
            .copied()
            .filter(|e| !((clamped(e[0]) && clamped(e[1])) || in_held_plane(e)))
            .collect();
        if !loose.is_empty() {
            return bad(format!(
                "its wall is open, and the open edges (nodes {}) are neither on fixed nodes nor \
                 held in a plane through the origin: close the wall, or hold its rim",
                list(&loose)
            ));
        }
        // Measured from the rim's centroid (the origin for a closed wall, where V does not
        // depend on it), so that an open wall's lid adds little.
        let centre = if open.is_empty() || open.iter().all(in_held_plane) {
            Vector3::zeros()
        } else {
            let rim: Vec<usize> = open.iter().flatten().copied().collect();
            rim.iter().map(|&n| rest[n]).sum::<Vector3<f64>>() / rim.len() as f64
        };
        let shifted: Vec<Vector3<f64>> = rest.iter().map(|p| p - centre).collect();
        let v = surface.volume(&shifted);
        if !(v.abs() > 0.0) {
            return bad("its wall encloses no volume".into());
        }
        if v < 0.0 {
            let flipped = surface
                .faces()
                .iter()
                .map(|f| crate::mesh::faces::reversed(f))
                .collect();
            surface = CavitySurface::new(flipped)?;
        }
        Ok(Cavity {
            name: name.to_string(),
            surface,
            min_pressure,
            max_pressure,
        })
    }
}

#[cfg(test)]
mod tests {
    //! The tests print their numbers (`cargo test --release --lib actuation::cavity --
    //! --nocapture`). Measured:
    //!
    //! - quadrature: worst relative error on `ξ^i η^j`, `i + j ≤ 4`, 3.1e-16 (Dunavant), 0 for
    //!   `i + j ≤ 1` (centroid); at the next degree 1.3e-2 and 0.33 (not exact);
    //! - unit sphere, relative volume error, linear vs quadratic faces on the same corners:
    //!   level 0 (20 faces) 3.9e-1 vs 3.0e-2, level 1 (80) 1.3e-1 vs 2.2e-3, level 2 (320)
    //!   3.4e-2 vs 1.4e-4, level 3 (1280) 8.6e-3 vs 9.1e-6: order h² vs h⁴;
    //! - finite differences, worst error relative to the largest exact entry: step 1e-5
    //!   2.1e-11, step 0.25 1.3e-15 (exact up to round-off, see the test);
    //! - rigid motion of closed surfaces: V changed by 5.9e-15 relative, `|Σ ∇V_n|` 6.8e-16
    //!   and `|Σ x_n × ∇V_n|` 3.2e-16 with `|∇V| ≈ 0.7`, `|x| ≈ 1.5`.
    use super::*;
    use nalgebra::Rotation3;
    use std::collections::HashMap;

    // ---- Helpers -------------------------------------------------------------------------

    /// A deterministic pseudo-random vector with entries in [−1, 1] for index `k`.
    fn jitter(k: usize) -> Vector3<f64> {
        let f = k as f64 + 1.0;
        Vector3::new(
            (12.9898 * f).sin() * 0.5 + (4.1 * f * f).cos() * 0.5,
            (78.233 * f + 0.3).sin() * 0.5 + (2.7 * f).sin() * 0.5,
            (37.719 * f + 1.1).cos() * 0.5 + (0.9 * f * f).sin() * 0.5,
        )
    }

    fn factorial(n: usize) -> f64 {
        (1..=n).map(|k| k as f64).product()
    }

    /// Adds an edge node on every corner edge of the linear `faces` (shared between the two
    /// faces of an edge) at `place(x_i, x_j)`; returns the 6-node faces and the extended nodes.
    fn quadratic(
        faces: &[[usize; 3]],
        x: &[Vector3<f64>],
        place: impl Fn(&Vector3<f64>, &Vector3<f64>) -> Vector3<f64>,
    ) -> (Vec<Vec<usize>>, Vec<Vector3<f64>>) {
        let mut x = x.to_vec();
        let mut mids: HashMap<[usize; 2], usize> = HashMap::new();
        let mut out = Vec::new();
        for f in faces {
            let mut face = f.to_vec();
            for k in 0..3 {
                let (i, j) = (f[k], f[(k + 1) % 3]);
                let id = *mids.entry([i.min(j), i.max(j)]).or_insert_with(|| {
                    x.push(place(&x[i], &x[j]));
                    x.len() - 1
                });
                face.push(id);
            }
            out.push(face);
        }
        (out, x)
    }

    fn midpoint(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
        (a + b) / 2.0
    }

    /// The unit icosahedron refined `level` times (each triangle into four, new nodes
    /// projected onto the unit sphere), faces oriented outward.
    fn icosphere(level: usize) -> (Vec<[usize; 3]>, Vec<Vector3<f64>>) {
        let phi = (1.0 + 5f64.sqrt()) / 2.0;
        let mut x = Vec::new();
        for s1 in [-1.0, 1.0] {
            for s2 in [-1.0, 1.0] {
                x.push(Vector3::new(0.0, s1, s2 * phi));
                x.push(Vector3::new(s1, s2 * phi, 0.0));
                x.push(Vector3::new(s2 * phi, 0.0, s1));
            }
        }
        // The faces are the vertex triples at mutual distance 2 (the edge length).
        let mut faces = Vec::new();
        let near = |a: usize, b: usize| ((x[a] - x[b]).norm() - 2.0).abs() < 1e-9;
        for a in 0..12 {
            for b in a + 1..12 {
                for c in b + 1..12 {
                    if near(a, b) && near(b, c) && near(c, a) {
                        // Outward: det[x_a, x_b, x_c] > 0 for a triangle around the origin.
                        let out = det(&x[a], &x[b], &x[c]) > 0.0;
                        faces.push(if out { [a, b, c] } else { [a, c, b] });
                    }
                }
            }
        }
        assert_eq!(faces.len(), 20);
        let mut x: Vec<Vector3<f64>> = x.iter().map(|p| p.normalize()).collect();
        for _ in 0..level {
            let (quad, y) = quadratic(&faces, &x, |a, b| midpoint(a, b).normalize());
            x = y;
            faces = quad
                .iter()
                .flat_map(|f| {
                    let (a, b, c, ab, bc, ca) = (f[0], f[1], f[2], f[3], f[4], f[5]);
                    [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
                })
                .collect();
        }
        (faces, x)
    }

    /// The unit cube `[0,1]³` from 12 outward triangles (node `x + 2y + 4z`).
    fn cube() -> (Vec<Vec<usize>>, Vec<Vector3<f64>>) {
        let x = (0..8)
            .map(|i| Vector3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
            .collect();
        // Sides counter-clockwise seen from outside: −z, +z, −y, +y, −x, +x.
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let faces = quads
            .iter()
            .flat_map(|q| [vec![q[0], q[1], q[2]], vec![q[0], q[2], q[3]]])
            .collect();
        (faces, x)
    }

    /// The closed surface of a quadratic tetrahedron (4 faces, 10 nodes) with every node
    /// (edge nodes included) moved off its straight position by up to `amp`.
    fn distorted_tetrahedron(amp: f64) -> (CavitySurface, Vec<Vector3<f64>>) {
        let corners = vec![
            Vector3::new(0.2, -0.1, 0.3),
            Vector3::new(1.3, 0.1, 0.2),
            Vector3::new(0.1, 1.1, 0.4),
            Vector3::new(0.3, 0.2, 1.4),
        ];
        let lin = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let (faces, mut x) = quadratic(&lin, &corners, midpoint);
        for (k, p) in x.iter_mut().enumerate() {
            *p += jitter(k) * amp;
        }
        (CavitySurface::new(faces).unwrap(), x)
    }

    /// Single distorted faces (open surfaces), each on its own node numbering with unused
    /// nodes in between: two quadratic and one linear.
    fn distorted_faces() -> Vec<(CavitySurface, Vec<Vector3<f64>>)> {
        let mut out = Vec::new();
        for (case, n) in [(0usize, 6usize), (1, 6), (2, 3)] {
            let corners = [
                Vector3::new(0.0, 0.0, 0.0),
                Vector3::new(1.0, 0.1, 0.2),
                Vector3::new(0.2, 0.9, -0.1),
            ];
            let mut local: Vec<Vector3<f64>> = corners.to_vec();
            if n == 6 {
                for (i, j) in [(0, 1), (1, 2), (2, 0)] {
                    local.push(midpoint(&corners[i], &corners[j]));
                }
            }
            let offset = Vector3::new(0.4, -0.3, 0.7) * case as f64;
            // Global ids 2k + 1 (even ids unused), in a permuted order.
            let ids: Vec<usize> = (0..n).map(|k| 2 * ((k + case) % n) + 1).collect();
            let mut x = vec![Vector3::new(9.0, 9.0, 9.0); 2 * n + 1];
            for (k, p) in local.iter().enumerate() {
                x[ids[k]] = p + offset + jitter(10 * case + k) * 0.25;
            }
            out.push((CavitySurface::new(vec![ids]).unwrap(), x));
        }
        out
    }

    fn grad_flat(s: &CavitySurface, x: &[Vector3<f64>]) -> Vec<f64> {
        crate::actuation::testing::flat_gradient(x.len(), |f| s.for_each_gradient(x, f))
    }

    use crate::actuation::testing::dense;

    fn along(x: &[Vector3<f64>], dir: &[Vector3<f64>], eps: f64) -> Vec<Vector3<f64>> {
        x.iter().zip(dir).map(|(p, d)| p + d * eps).collect()
    }

    fn moved(x: &[Vector3<f64>], dof: usize, h: f64) -> Vec<Vector3<f64>> {
        let mut y = x.to_vec();
        y[dof / 3][dof % 3] += h;
        y
    }

    fn max_abs(v: &[f64]) -> f64 {
        v.iter().fold(0.0, |m, a| m.max(a.abs()))
    }

    /// Largest |a − b| relative to the largest |b|.
    fn rel_err(a: &[f64], b: &[f64]) -> f64 {
        let e = a
            .iter()
            .zip(b)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        e / max_abs(b)
    }

    /// A direction field on `n` nodes.
    fn direction(n: usize) -> Vec<Vector3<f64>> {
        (0..n).map(|k| jitter(1000 + k)).collect()
    }

    // ---- 1. Quadrature -------------------------------------------------------------------

    #[test]
    fn rules_integrate_monomials_exactly_up_to_their_degree() {
        for (name, rule, degree) in [
            ("centroid", centroid_rule(), 1),
            ("Dunavant 6-point", dunavant4_rule(), 4),
        ] {
            let quad = |i: i32, j: i32| -> f64 {
                rule.iter()
                    .map(|&(xi, eta, w)| w * xi.powi(i) * eta.powi(j))
                    .sum()
            };
            let exact = |i: usize, j: usize| factorial(i) * factorial(j) / factorial(i + j + 2);
            let mut worst: f64 = 0.0;
            for i in 0..=degree {
                for j in 0..=degree - i {
                    let (q, e) = (quad(i as i32, j as i32), exact(i, j));
                    let rel = (q - e).abs() / e;
                    worst = worst.max(rel);
                    assert!(rel < 1e-14, "{name}: ξ^{i} η^{j}: {q} vs {e} (rel {rel:e})");
                }
            }
            // The next degree is not integrated exactly: the check can tell the degrees apart.
            let d = degree + 1;
            let miss = (0..=d)
                .map(|i| (quad(i as i32, (d - i) as i32) - exact(i, d - i)).abs() / exact(i, d - i))
                .fold(0.0f64, f64::max);
            assert!(miss > 1e-6, "{name} exact at degree {d}? ({miss:e})");
            println!(
                "{name}: worst relative error up to degree {degree} {worst:.1e}; at degree {d} {miss:.1e}"
            );
            // Points inside the triangle, positive weights summing to the area.
            assert!(
                rule.iter()
                    .all(|&(a, b, w)| a > 0.0 && b > 0.0 && a + b < 1.0 && w > 0.0)
            );
            assert!((rule.iter().map(|p| p.2).sum::<f64>() - 0.5).abs() < 1e-15);
        }
    }

    #[test]
    fn shape_functions_are_a_partition_of_unity_and_interpolate() {
        let nodes = [
            (0.0, 0.0),
            (1.0, 0.0),
            (0.0, 1.0),
            (0.5, 0.0),
            (0.5, 0.5),
            (0.0, 0.5),
        ];
        for n in [3, 6] {
            for (k, &(xi, eta)) in nodes[..n].iter().enumerate() {
                let (v, _, _) = shape(n, xi, eta);
                for (a, va) in v.iter().enumerate() {
                    assert!((va - if a == k { 1.0 } else { 0.0 }).abs() < 1e-15);
                }
            }
            let (v, dx, de) = shape(n, 0.23, 0.41);
            assert!((v.iter().sum::<f64>() - 1.0).abs() < 1e-15);
            assert!(dx.iter().sum::<f64>().abs() < 1e-15 && de.iter().sum::<f64>().abs() < 1e-15);
            // Derivatives against central differences (quadratic: exact up to round-off).
            let h = 1e-3;
            let (vp, _, _) = shape(n, 0.23 + h, 0.41);
            let (vm, _, _) = shape(n, 0.23 - h, 0.41);
            let (wp, _, _) = shape(n, 0.23, 0.41 + h);
            let (wm, _, _) = shape(n, 0.23, 0.41 - h);
            for a in 0..n {
                assert!(((vp[a] - vm[a]) / (2.0 * h) - dx[a]).abs() < 1e-12);
                assert!(((wp[a] - wm[a]) / (2.0 * h) - de[a]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn linear_coefficients_give_det_over_six_and_straight_quadratic_faces_agree() {
        let t = terms_for(3);
        assert_eq!(t.len(), 1);
        assert_eq!((t[0].a, t[0].b, t[0].c), (0, 1, 2));
        assert!((t[0].w - 1.0 / 6.0).abs() < 1e-16, "w_012 = {}", t[0].w);
        assert_eq!(terms_for(6).len(), 20);
        // C itself: the general formula Σ C_abc det[...] (all 27 or 216 terms, before
        // collecting permutations) gives det/6 for a linear face.
        let x: Vec<Vector3<f64>> = (0..3)
            .map(|k| jitter(k) + Vector3::x() * k as f64)
            .collect();
        let c = volume_coefficients(3);
        let mut v = 0.0;
        for a in 0..3 {
            for b in 0..3 {
                for cc in 0..3 {
                    v += c[(a * 3 + b) * 3 + cc] * det(&x[a], &x[b], &x[cc]);
                }
            }
        }
        let d6 = det(&x[0], &x[1], &x[2]) / 6.0;
        assert!((v - d6).abs() < 1e-15 * d6.abs().max(1.0), "{v} vs {d6}");
        let lin = CavitySurface::new(vec![vec![0, 1, 2]]).unwrap();
        assert!((lin.volume(&x) - d6).abs() < 1e-15 * d6.abs().max(1.0));
        // A quadratic face with its edge nodes at the midpoints is the flat triangle.
        let (faces, y) = quadratic(&[[0, 1, 2]], &x, midpoint);
        let quad = CavitySurface::new(faces).unwrap();
        let vq = quad.volume(&y);
        assert!((vq - d6).abs() < 1e-14 * d6.abs().max(1.0), "{vq} vs {d6}");
        // The quadratic table's raw sum agrees with its collected terms on a curved face.
        let mut z = y.clone();
        for (k, p) in z.iter_mut().enumerate() {
            *p += jitter(50 + k) * 0.3;
        }
        let c6 = volume_coefficients(6);
        let mut raw = 0.0;
        for a in 0..6 {
            for b in 0..6 {
                for cc in 0..6 {
                    raw += c6[(a * 6 + b) * 6 + cc] * det(&z[a], &z[b], &z[cc]);
                }
            }
        }
        assert!((raw - quad.volume(&z)).abs() < 1e-14 * raw.abs().max(1.0));
    }

    #[test]
    fn quadratic_face_volume_matches_a_fine_direct_integration() {
        // V_f = (1/3) ∫ x · (x_ξ × x_η) by a fine midpoint sum over sub-triangles' centroids
        // (independent of C): converges to the table's value.
        let (faces, mut x) = quadratic(
            &[[0, 1, 2]],
            &[
                Vector3::new(0.1, 0.0, 0.3),
                Vector3::new(1.0, 0.2, 0.1),
                Vector3::new(0.0, 1.1, 0.5),
            ],
            midpoint,
        );
        for (k, p) in x.iter_mut().enumerate() {
            *p += jitter(70 + k) * 0.2;
        }
        let s = CavitySurface::new(faces.clone()).unwrap();
        let m = 200;
        let h = 1.0 / m as f64;
        let mut sum = 0.0;
        for i in 0..m {
            for j in 0..m - i {
                // Upward and (if present) downward sub-triangle centroids, area h²/2 each.
                let mut pts = vec![((i as f64 + 1.0 / 3.0) * h, (j as f64 + 1.0 / 3.0) * h)];
                if i + j + 1 < m {
                    pts.push(((i as f64 + 2.0 / 3.0) * h, (j as f64 + 2.0 / 3.0) * h));
                }
                for (xi, eta) in pts {
                    let (v, dx, de) = shape(6, xi, eta);
                    let f = &faces[0];
                    let p: Vector3<f64> = (0..6).map(|a| x[f[a]] * v[a]).sum();
                    let pxi: Vector3<f64> = (0..6).map(|a| x[f[a]] * dx[a]).sum();
                    let peta: Vector3<f64> = (0..6).map(|a| x[f[a]] * de[a]).sum();
                    sum += p.dot(&pxi.cross(&peta)) / 3.0 * h * h / 2.0;
                }
            }
        }
        let v = s.volume(&x);
        assert!((sum - v).abs() < 1e-5 * v.abs(), "direct {sum} table {v}");
    }

    // ---- 2. Cube ---------------------------------------------------------------------------

    #[test]
    fn unit_cube_volume_orientation_and_edges() {
        let (faces, x) = cube();
        let s = CavitySurface::new(faces.clone()).unwrap();
        assert!((s.volume(&x) - 1.0).abs() < 1e-14, "V = {}", s.volume(&x));
        assert!(s.is_closed());
        assert!(s.open_edges().is_empty() && s.non_manifold_edges().is_empty());
        assert!(s.mismatched_edges().is_empty());
        assert_eq!(s.nodes(), (0..8).collect::<Vec<_>>());
        // Every face's normal points out of the cube (the test's own orientation check).
        for f in &faces {
            let n = (x[f[1]] - x[f[0]]).cross(&(x[f[2]] - x[f[0]]));
            let c = (x[f[0]] + x[f[1]] + x[f[2]]) / 3.0 - Vector3::repeat(0.5);
            assert!(n.dot(&c) > 0.0);
        }
        // Reversed orientation.
        let rev: Vec<Vec<usize>> = faces.iter().map(|f| vec![f[0], f[2], f[1]]).collect();
        let r = CavitySurface::new(rev).unwrap();
        assert!((r.volume(&x) + 1.0).abs() < 1e-14, "V = {}", r.volume(&x));
        assert!(r.is_closed());
        // Translated far from the origin: still 1 (closed surface).
        let t: Vec<Vector3<f64>> = x
            .iter()
            .map(|p| p + Vector3::new(10.0, -3.0, 7.0))
            .collect();
        assert!((s.volume(&t) - 1.0).abs() < 1e-13, "V = {}", s.volume(&t));
        // Open box: the +z side (faces 2 and 3) removed; its rim is the 4 edges of that side.
        let open: Vec<Vec<usize>> = faces
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != 2 && *i != 3)
            .map(|(_, f)| f.clone())
            .collect();
        let o = CavitySurface::new(open).unwrap();
        assert_eq!(o.open_edges(), vec![[4, 5], [4, 6], [5, 7], [6, 7]]);
        assert!(o.non_manifold_edges().is_empty() && !o.is_closed());
        // One face flipped: its three edges are each run twice in the same direction.
        let mut flipped = faces.clone();
        flipped[0].swap(1, 2);
        let fl = CavitySurface::new(flipped).unwrap();
        assert!(fl.open_edges().is_empty() && !fl.is_closed());
        let mut e = vec![[0, 2], [2, 3], [0, 3]];
        e.sort();
        assert_eq!(fl.mismatched_edges(), e);
        // A fin on edge (0, 1) to a new node 8: the edge is used by three faces.
        let mut fin = faces.clone();
        fin.push(vec![0, 1, 8]);
        let n = CavitySurface::new(fin).unwrap();
        assert_eq!(n.non_manifold_edges(), vec![[0, 1]]);
        assert_eq!(n.open_edges(), vec![[0, 8], [1, 8]]);
        assert!(!n.is_closed());
    }

    #[test]
    fn quadratic_edges_with_different_edge_nodes_are_mismatched() {
        let (lin, x) = icosphere(0);
        let (mut faces, mut x) = quadratic(&lin, &x, |a, b| midpoint(a, b).normalize());
        let s = CavitySurface::new(faces.clone()).unwrap();
        assert!(s.is_closed());
        // Give face 0 its own edge node on its first edge: the surface has a crack there.
        x.push(x[faces[0][3]]);
        faces[0][3] = x.len() - 1;
        let cracked = CavitySurface::new(faces.clone()).unwrap();
        let (a, b) = (faces[0][0], faces[0][1]);
        assert_eq!(cracked.mismatched_edges(), vec![[a.min(b), a.max(b)]]);
        assert!(cracked.open_edges().is_empty() && !cracked.is_closed());
        // A linear face next to quadratic ones is mismatched too.
        let mut mixed = faces.clone();
        mixed[0].truncate(3);
        let m = CavitySurface::new(mixed).unwrap();
        assert_eq!(m.mismatched_edges().len(), 3);
    }

    // ---- 3. Sphere -------------------------------------------------------------------------

    #[test]
    fn sphere_volume_converges_and_quadratic_faces_are_much_closer() {
        let exact = 4.0 * std::f64::consts::PI / 3.0;
        let mut previous: Option<(f64, f64)> = None;
        let mut table = Vec::new();
        for level in 0..=3 {
            let (lin, corners) = icosphere(level);
            let (quad, x) = quadratic(&lin, &corners, |a, b| midpoint(a, b).normalize());
            // Every node, corners and edge nodes, on the unit sphere.
            assert!(x.iter().all(|p| (p.norm() - 1.0).abs() < 1e-15));
            let ls = CavitySurface::new(lin.iter().map(|f| f.to_vec()).collect()).unwrap();
            let qs = CavitySurface::new(quad).unwrap();
            assert!(ls.is_closed() && qs.is_closed());
            let el = (ls.volume(&corners) - exact).abs() / exact;
            let eq = (qs.volume(&x) - exact).abs() / exact;
            // The quadratic surface is far closer (already 13 times at level 0).
            assert!(
                eq < el / 10.0,
                "level {level} ({} faces): linear rel. error {el:.3e}, quadratic {eq:.3e}",
                lin.len()
            );
            if let Some((pl, pq)) = previous {
                assert!(
                    el < pl / 3.0 && eq < pq / 8.0,
                    "level {level}: linear {el:.3e} (before {pl:.3e}), quadratic {eq:.3e} \
                     (before {pq:.3e})"
                );
            }
            previous = Some((el, eq));
            table.push(format!(
                "level {level}: {:5} faces, linear {el:.3e}, quadratic {eq:.3e}",
                lin.len()
            ));
        }
        let (el, eq) = previous.unwrap();
        println!("sphere volume, relative errors:\n  {}", table.join("\n  "));
        assert!(
            eq < 1e-3,
            "finest quadratic rel. error {eq:.3e} (linear {el:.3e})"
        );
    }

    // ---- 4. Derivatives against finite differences -----------------------------------------

    /// Worst errors of the four checks on one surface, relative to the largest exact entry:
    /// (gradient, Hessian, Hessian-vector product, Hessian derivative).
    fn derivative_errors(s: &CavitySurface, x: &[Vector3<f64>], h: f64) -> [f64; 4] {
        let n = 3 * x.len();
        let dir = direction(x.len());
        // Gradient vs central differences of V along each coordinate.
        let g = grad_flat(s, x);
        let fd_g: Vec<f64> = (0..n)
            .map(|dof| (s.volume(&moved(x, dof, h)) - s.volume(&moved(x, dof, -h))) / (2.0 * h))
            .collect();
        // Hessian vs central differences of the gradient.
        let hess = dense(n, |f| s.for_each_hessian(x, f));
        let mut fd_h = vec![0.0; n * n];
        for dof in 0..n {
            let (gp, gm) = (
                grad_flat(s, &moved(x, dof, h)),
                grad_flat(s, &moved(x, dof, -h)),
            );
            for r in 0..n {
                fd_h[r * n + dof] = (gp[r] - gm[r]) / (2.0 * h);
            }
        }
        // Hessian-vector product vs the dense Hessian times dir and vs the gradient's central
        // difference along dir.
        let mut hv = vec![0.0; n];
        s.for_each_hessian_vector(x, &dir, |a, v| {
            for i in 0..3 {
                hv[3 * a + i] += v[i];
            }
        });
        let flat: Vec<f64> = dir.iter().flat_map(|d| [d.x, d.y, d.z]).collect();
        let hd: Vec<f64> = (0..n)
            .map(|r| (0..n).map(|c| hess[r * n + c] * flat[c]).sum())
            .collect();
        let (gp, gm) = (
            grad_flat(s, &along(x, &dir, h)),
            grad_flat(s, &along(x, &dir, -h)),
        );
        let fd_hv: Vec<f64> = (0..n).map(|r| (gp[r] - gm[r]) / (2.0 * h)).collect();
        // Hessian derivative vs central differences of the Hessian along dir.
        let d3 = dense(n, |f| s.for_each_hessian_derivative(x, &dir, f));
        let hp = dense(n, |f| s.for_each_hessian(&along(x, &dir, h), f));
        let hm = dense(n, |f| s.for_each_hessian(&along(x, &dir, -h), f));
        let fd_d3: Vec<f64> = (0..n * n).map(|r| (hp[r] - hm[r]) / (2.0 * h)).collect();
        // Not vacuous.
        assert!(max_abs(&g) > 1e-2 && max_abs(&hess) > 1e-2);
        assert!(max_abs(&hv) > 1e-2 && max_abs(&d3) > 1e-2);
        [
            rel_err(&fd_g, &g),
            rel_err(&fd_h, &hess),
            rel_err(&fd_hv, &hv).max(rel_err(&hd, &hv)),
            rel_err(&fd_d3, &d3),
        ]
    }

    #[test]
    fn derivatives_match_finite_differences() {
        // Conventional step 1e-5 (coordinates are O(1)) with the conventional tolerance 1e-6,
        // and a large step 0.25 with a tolerance near round-off. The large step is valid
        // because every central difference here is exact up to round-off: V is affine in each
        // single coordinate (each term is linear in each node), the gradient is quadratic and
        // the Hessian linear, and a central difference is exact for a quadratic.
        let mut cases = distorted_faces();
        cases.push(distorted_tetrahedron(0.15));
        let names = [
            "gradient",
            "Hessian",
            "Hessian-vector",
            "Hessian derivative",
        ];
        for (h, tol) in [(1e-5, 1e-6), (0.25, 1e-12)] {
            let mut worst = [0.0f64; 4];
            for (k, (s, x)) in cases.iter().enumerate() {
                let e = derivative_errors(s, x, h);
                for i in 0..4 {
                    assert!(
                        e[i] < tol,
                        "case {k}, step {h}: {} relative error {:.2e}",
                        names[i],
                        e[i]
                    );
                    worst[i] = worst[i].max(e[i]);
                }
            }
            println!(
                "step {h:e}: worst relative errors: gradient {:.1e}, Hessian {:.1e}, \
                 Hessian-vector {:.1e}, Hessian derivative {:.1e}",
                worst[0], worst[1], worst[2], worst[3]
            );
        }
    }

    #[test]
    fn taylor_expansion_of_the_cubic_terminates() {
        // V(x + d) = V + ∇V·d + ½ dᵀ∇²V d + ⅙ dᵀ D[d] d exactly, for a finite d.
        let mut cases = distorted_faces();
        cases.push(distorted_tetrahedron(0.15));
        for (k, (s, x)) in cases.iter().enumerate() {
            let n = 3 * x.len();
            let d: Vec<Vector3<f64>> = direction(x.len()).iter().map(|v| v * 0.3).collect();
            let flat: Vec<f64> = d.iter().flat_map(|v| [v.x, v.y, v.z]).collect();
            let quad = |m: &[f64]| -> f64 {
                (0..n)
                    .map(|r| flat[r] * (0..n).map(|c| m[r * n + c] * flat[c]).sum::<f64>())
                    .sum()
            };
            let g = grad_flat(s, x);
            let t1: f64 = g.iter().zip(&flat).map(|(a, b)| a * b).sum();
            let t2 = quad(&dense(n, |f| s.for_each_hessian(x, f))) / 2.0;
            let t3 = quad(&dense(n, |f| s.for_each_hessian_derivative(x, &d, f))) / 6.0;
            let lhs = s.volume(&along(x, &d, 1.0));
            let rhs = s.volume(x) + t1 + t2 + t3;
            let scale = lhs.abs().max(t1.abs()).max(t2.abs()).max(t3.abs());
            assert!(
                (lhs - rhs).abs() < 1e-13 * scale,
                "case {k}: {lhs} vs {rhs} (terms {t1} {t2} {t3})"
            );
            assert!(
                t3.abs() > 1e-3 * scale,
                "case {k}: third-order term {t3} too small"
            );
        }
    }

    #[test]
    fn hessian_derivative_does_not_depend_on_positions() {
        let (s, x) = distorted_tetrahedron(0.15);
        let dir = direction(x.len());
        let y: Vec<Vector3<f64>> = x
            .iter()
            .enumerate()
            .map(|(k, p)| p + jitter(500 + k))
            .collect();
        let n = 3 * x.len();
        let a = dense(n, |f| s.for_each_hessian_derivative(&x, &dir, f));
        let b = dense(n, |f| s.for_each_hessian_derivative(&y, &dir, f));
        assert_eq!(a, b);
        // The face-wise calls cover every ordered pair of a face's nodes once.
        let mut pairs = Vec::new();
        s.for_each_face_hessian(1, &x, |i, j, _| pairs.push((i, j)));
        assert_eq!(pairs.len(), 36);
        pairs.sort_unstable();
        pairs.dedup();
        assert_eq!(pairs.len(), 36);
    }

    // ---- 5. Rigid motions ------------------------------------------------------------------

    #[test]
    fn closed_surface_volume_and_gradient_respect_rigid_motions() {
        let (lin, corners) = icosphere(1);
        let (faces, mut x) = quadratic(&lin, &corners, |a, b| midpoint(a, b).normalize());
        for (k, p) in x.iter_mut().enumerate() {
            *p = *p * 0.8 + Vector3::new(0.5, -0.2, 0.3) + jitter(k) * 0.05;
        }
        let s = CavitySurface::new(faces).unwrap();
        let (tet, tx) = distorted_tetrahedron(0.15);
        for (name, s, x) in [("icosphere", &s, &x), ("tetrahedron", &tet, &tx)] {
            let v = s.volume(x);
            let rot = Rotation3::from_scaled_axis(Vector3::new(0.3, -1.1, 0.7));
            let shift = Vector3::new(2.0, -1.0, 3.0);
            let y: Vec<Vector3<f64>> = x.iter().map(|p| rot * p + shift).collect();
            let vy = s.volume(&y);
            assert!((vy - v).abs() < 1e-13 * v.abs(), "{name}: V {v} moved {vy}");
            let mut g = vec![Vector3::zeros(); x.len()];
            s.for_each_gradient(x, |n, d| g[n] += d);
            let gnorm = g.iter().map(|d| d.norm_squared()).sum::<f64>().sqrt();
            let xnorm = x.iter().map(|p| p.norm()).fold(0.0, f64::max);
            let sum: Vector3<f64> = g.iter().sum();
            let moment: Vector3<f64> = x.iter().zip(&g).map(|(p, d)| p.cross(d)).sum();
            // Σ ∇V_n · t = t · Σ ∇V_n and Σ ∇V_n · (ω × x_n) = ω · Σ x_n × ∇V_n.
            for t in [Vector3::x(), Vector3::y(), Vector3::z(), jitter(7)] {
                assert!(
                    t.dot(&sum).abs() < 1e-14 * gnorm * t.norm(),
                    "{name}: {sum:?}"
                );
                let rate: f64 = g.iter().zip(x).map(|(d, p)| d.dot(&t.cross(p))).sum();
                assert!(
                    rate.abs() < 1e-14 * gnorm * xnorm * t.norm(),
                    "{name}: rotation rate {rate:e}"
                );
            }
            assert!(moment.norm() < 1e-14 * gnorm * xnorm);
            // The Hessian maps a translation to zero: Σ_m ∇²V_nm t = 0.
            let n = 3 * x.len();
            let hess = dense(n, |f| s.for_each_hessian(x, f));
            let hmax = max_abs(&hess);
            for r in 0..n {
                for i in 0..3 {
                    let row: f64 = (0..x.len()).map(|m| hess[r * n + 3 * m + i]).sum();
                    assert!(row.abs() < 1e-14 * hmax * x.len() as f64, "{name}: {row:e}");
                }
            }
            println!(
                "{name}: V {v:.6}, after a rigid motion {:.1e} relative; |Σ ∇V_n| {:.1e}, \
                 |Σ x_n × ∇V_n| {:.1e} (|∇V| {gnorm:.2}, |x| {xnorm:.2})",
                (vy - v).abs() / v.abs(),
                sum.norm(),
                moment.norm()
            );
        }
        // An open surface (one face) has neither property: the check is not vacuous.
        let (face, fx) = &distorted_faces()[0];
        let mut g = Vector3::zeros();
        face.for_each_gradient(fx, |_, d| g += d);
        assert!(g.norm() > 1e-2, "open face Σ ∇V = {g:?}");
    }

    // ---- 6. Symmetry -----------------------------------------------------------------------

    #[test]
    fn hessian_and_its_derivative_are_symmetric() {
        let (s, x) = distorted_tetrahedron(0.15);
        let dir = direction(x.len());
        let n = 3 * x.len();
        for (name, m) in [
            ("Hessian", dense(n, |f| s.for_each_hessian(&x, f))),
            (
                "derivative",
                dense(n, |f| s.for_each_hessian_derivative(&x, &dir, f)),
            ),
        ] {
            let scale = max_abs(&m);
            assert!(scale > 1e-2);
            for r in 0..n {
                for c in 0..n {
                    assert!(
                        (m[r * n + c] - m[c * n + r]).abs() <= 1e-15 * scale,
                        "{name} ({r},{c}): {} vs {}",
                        m[r * n + c],
                        m[c * n + r]
                    );
                }
            }
        }
    }

    // ---- 7. Validation ---------------------------------------------------------------------

    #[test]
    fn new_rejects_bad_faces_naming_them() {
        let err = CavitySurface::new(vec![vec![0, 1, 2], vec![0, 1, 2, 3]]).unwrap_err();
        assert!(
            matches!(&err, Error::InvalidArgument(m) if m.contains("face 1") && m.contains("4 nodes")),
            "{err}"
        );
        let err = CavitySurface::new(vec![vec![0, 1, 2], vec![2, 3, 4], vec![5, 6, 7, 8, 6, 9]])
            .unwrap_err();
        assert!(
            matches!(&err, Error::InvalidArgument(m) if m.contains("face 2") && m.contains("node 6")),
            "{err}"
        );
        let err = CavitySurface::new(vec![vec![3, 3, 4]]).unwrap_err();
        assert!(
            matches!(&err, Error::InvalidArgument(m) if m.contains("face 0")),
            "{err}"
        );
        assert!(CavitySurface::new(vec![vec![0, 1, 2], (3..9).collect()]).is_ok());
        assert!(CavitySurface::new(Vec::new()).unwrap().volume(&[]) == 0.0);
    }
}
