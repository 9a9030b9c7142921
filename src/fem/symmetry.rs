//! Mirror symmetries of a model: the planes x = 0 and y = 0 (through the origin) about which
//! the mesh, its fixed nodes, loads, materials (each element's, when the body has material
//! regions) and actuators (up to a renumbering of the actuators) are their own mirror image.
//! The generated trunk is symmetric about y = 0 with tendons 2 and 3 swapped
//! (`mesh::generate`); a 4-tendon trunk about both planes.
//!
//! For such a model, an equilibrium `(q, u)` has a mirror image `(M q, Π u)` that is again an
//! equilibrium, and its effector sits at the mirrored point: the boundary driver copies the
//! solutions of mirror-image rays instead of solving them twice.
//!
//! A symmetry is only reported after a functional check on the assembled model: at a
//! pseudo-random displacement and tension vector, the residual, the tendon lengths and the
//! effector position of the mirrored state must equal the mirrored residual, the permuted
//! lengths and the mirrored position, to a relative 1e-9. Geometry alone (a symmetric mesh)
//! is not enough: an asymmetric element split or load shows up in that check.

use super::assembly::NONE;
use super::model::ModelScratch;
use crate::fem::model::FeModel;
use nalgebra::Vector3;
use std::collections::HashMap;

/// Relative tolerance (of the model's size) for nodes and guide points to be mirror images.
const GEOMETRY_TOL: f64 = 1e-9;
/// Relative tolerance of the functional check (residual, lengths, effector).
const FUNCTION_TOL: f64 = 1e-9;

/// A mirror symmetry of a model.
#[derive(Debug, Clone, PartialEq)]
pub struct Symmetry {
    /// The point map `p ↦ diag(signs) p`: −1 on each mirrored axis.
    pub signs: [f64; 3],
    /// Actuator `k` maps to actuator `actuators[k]`.
    pub actuators: Vec<usize>,
    /// Free dof `i` maps to free dof `dof_target[i]`, times `dof_sign[i]`.
    dof_target: Vec<u32>,
    dof_sign: Vec<f64>,
}

impl Symmetry {
    /// The mirror plane, e.g. `y = 0`.
    pub fn plane(&self) -> &'static str {
        match self.signs {
            [-1.0, _, _] => "x = 0",
            [_, -1.0, _] => "y = 0",
            _ => "z = 0",
        }
    }

    /// A one-line description, e.g. `mirror y = 0, actuators 2 <-> 3`.
    pub fn describe(&self) -> String {
        let swaps: Vec<String> = (0..self.actuators.len())
            .filter(|&k| self.actuators[k] > k)
            .map(|k| format!("{} <-> {}", k + 1, self.actuators[k] + 1))
            .collect();
        if swaps.is_empty() {
            format!("mirror {}", self.plane())
        } else {
            format!("mirror {}, actuators {}", self.plane(), swaps.join(", "))
        }
    }

    /// The mirror image of a point.
    pub fn point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        p.component_mul(&Vector3::from(self.signs))
    }

    /// The mirror image `M q` of free-dof displacements (or forces).
    pub fn q(&self, q: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; q.len()];
        for (i, &v) in q.iter().enumerate() {
            out[self.dof_target[i] as usize] = self.dof_sign[i] * v;
        }
        out
    }

    /// The tensions `Π u`: tendon `k`'s tension moves to tendon `tendons[k]`.
    pub fn u(&self, u: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; u.len()];
        for (k, &v) in u.iter().enumerate() {
            out[self.actuators[k]] = v;
        }
        out
    }
}

/// The mirror symmetries of `model` about x = 0 and about y = 0 (0, 1 or 2 of them). Each
/// passed the functional check of the module docs. (With both, their composition, a half-turn
/// about z, is a symmetry too; it is not listed: a ray that only it maps onto another is solved.)
pub fn symmetries(model: &FeModel) -> Vec<Symmetry> {
    (0..2).filter_map(|axis| mirror(model, axis)).collect()
}

/// The mirror about the plane `x_axis = 0`, if the model has it.
fn mirror(model: &FeModel, axis: usize) -> Option<Symmetry> {
    let mut signs = [1.0; 3];
    signs[axis] = -1.0;
    let flip = |p: &Vector3<f64>| p.component_mul(&Vector3::from(signs));
    let tol = GEOMETRY_TOL * model.size();
    let nodes = &model.mesh.nodes;
    let grid = PointGrid::new(nodes, 1e3 * tol);
    let node_map: Vec<usize> = nodes
        .iter()
        .map(|p| grid.find(&flip(p), tol))
        .collect::<Option<_>>()?;
    // Elements map onto elements (as sorted node sets: corners and mid-edge nodes).
    let mesh = &model.mesh;
    let node_set = |e: usize, map: &dyn Fn(usize) -> usize| -> Vec<usize> {
        let corners = mesh.tets[e].iter();
        let mut v: Vec<usize> = corners
            .chain(mesh.edge_nodes.get(e).into_iter().flatten())
            .map(|&n| map(n))
            .collect();
        v.sort_unstable();
        v
    };
    let elements: HashMap<Vec<usize>, usize> = (0..mesh.tets.len())
        .map(|e| (node_set(e, &|n| n), e))
        .collect();
    // ... each onto one of the same material (material regions must be mirror images too, and
    // fibres' directions too, up to sign).
    if !(0..mesh.tets.len()).all(|e| {
        elements
            .get(&node_set(e, &|n| node_map[n]))
            .is_some_and(|&m| {
                model
                    .element_material(m)
                    .same_as(&model.element_material(e).mirrored(signs))
            })
    }) {
        return None;
    }
    // Free dofs: node n's component i goes to node m(n)'s component i, negated on the axis.
    let mut dof_target = vec![0u32; model.n_free];
    let mut dof_sign = vec![0.0; model.n_free];
    for (n, &m) in node_map.iter().enumerate() {
        for (i, &sign) in signs.iter().enumerate() {
            let (a, b) = (model.dof_map[3 * n + i], model.dof_map[3 * m + i]);
            if (a == NONE) != (b == NONE) {
                return None; // fixed on one side only
            }
            if a != NONE {
                dof_target[a as usize] = b;
                dof_sign[a as usize] = sign;
            }
        }
    }
    // Actuators: each onto one of the same kind and bounds whose rest geometry is its mirror
    // image.
    let acts = &model.actuators;
    let actuators = (0..acts.len())
        .map(|k| (0..acts.len()).find(|&j| acts[k].is_image(&acts[j], nodes, flip, tol)))
        .collect::<Option<Vec<usize>>>()?;
    let sym = Symmetry {
        signs,
        actuators,
        dof_target,
        dof_sign,
    };
    check(model, &sym).then_some(sym)
}

/// The functional check of the module docs.
fn check(model: &FeModel, sym: &Symmetry) -> bool {
    let n = model.n_free;
    // Deterministic pseudo-random values in [-1, 1].
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    let amp = 1e-4 * model.size();
    let q: Vec<f64> = (0..n).map(|_| amp * next()).collect();
    let u: Vec<f64> = model
        .actuators
        .iter()
        .map(|t| {
            let f = 0.5 * (1.0 + next());
            t.lower() + f * (t.upper() - t.lower())
        })
        .collect();
    let (mq, mu) = (sym.q(&q), sym.u(&u));
    let mut s = ModelScratch::default();
    let mut r = vec![0.0; n];
    let mut rm = vec![0.0; n];
    let (Ok(scale), Ok(_)) = (
        model.assemble_into(&q, &u, 1.0, &mut r, None, &mut s),
        model.assemble_into(&mq, &mu, 1.0, &mut rm, None, &mut s),
    ) else {
        return false;
    };
    let expected = sym.q(&r);
    let off = rm
        .iter()
        .zip(&expected)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    if !(off <= FUNCTION_TOL * scale) {
        return false;
    }
    let (l, lm) = (
        model.actuator_values(&q, &mut s),
        model.actuator_values(&mq, &mut s),
    );
    let size = model.size();
    if !(0..l.len()).all(|k| (lm[sym.actuators[k]] - l[k]).abs() <= FUNCTION_TOL * size) {
        return false;
    }
    let p = model.effector_position(&q);
    (model.effector_position(&mq) - sym.point(&p)).norm() <= FUNCTION_TOL * size
}

/// Points hashed on a grid of cells, for lookups within a tolerance below the cell size.
struct PointGrid<'a> {
    points: &'a [Vector3<f64>],
    cell: f64,
    cells: HashMap<[i64; 3], Vec<usize>>,
}

impl<'a> PointGrid<'a> {
    fn new(points: &'a [Vector3<f64>], cell: f64) -> Self {
        let mut cells: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
        for (i, p) in points.iter().enumerate() {
            cells.entry(Self::key(p, cell)).or_default().push(i);
        }
        PointGrid {
            points,
            cell,
            cells,
        }
    }

    fn key(p: &Vector3<f64>, cell: f64) -> [i64; 3] {
        [0, 1, 2].map(|a| (p[a] / cell).floor() as i64)
    }

    /// The point within `tol` of `p` (the nearest, if several).
    fn find(&self, p: &Vector3<f64>, tol: f64) -> Option<usize> {
        let k = Self::key(p, self.cell);
        let mut best: Option<(f64, usize)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(list) = self.cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else {
                        continue;
                    };
                    for &i in list {
                        let d = (self.points[i] - p).norm();
                        if d <= tol && best.is_none_or(|(bd, _)| d < bd) {
                            best = Some((d, i));
                        }
                    }
                }
            }
        }
        best.map(|(_, i)| i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;
    use std::path::Path;

    fn model(file: &str) -> FeModel {
        let sc = Scenario::load(Path::new(file)).unwrap();
        sc.build_model().unwrap().0.fe().clone()
    }

    #[test]
    fn the_three_tendon_trunk_mirrors_about_y_with_tendons_2_and_3_swapped() {
        let m = model("scenarios/trunk-small.toml");
        let s = symmetries(&m);
        assert_eq!(
            s.len(),
            1,
            "{:?}",
            s.iter().map(|s| s.describe()).collect::<Vec<_>>()
        );
        assert_eq!(s[0].signs, [1.0, -1.0, 1.0]);
        assert_eq!(s[0].actuators, vec![0, 2, 1]);
        assert_eq!(s[0].describe(), "mirror y = 0, actuators 2 <-> 3");
        // An involution: mirrored twice is the identity.
        let q: Vec<f64> = (0..m.n_free).map(|i| (i as f64).sin()).collect();
        assert_eq!(s[0].q(&s[0].q(&q)), q);
    }

    #[test]
    fn the_four_tendon_trunk_mirrors_about_y_with_tendons_2_and_4_swapped() {
        // Its mesh is symmetric about y = 0 only (the disk is triangulated on the upper half
        // and mirrored), so the x = 0 mirror (tendons 1 and 3) is not there.
        let m = model("scenarios/trunk-4-tendons.toml");
        let s = symmetries(&m);
        for s in &s {
            eprintln!("{}", s.describe());
        }
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].actuators, vec![0, 3, 2, 1]);
    }

    #[test]
    fn an_off_plane_load_or_tendon_breaks_the_symmetry() {
        let mut m = model("scenarios/trunk-small.toml");
        // A sideways dead load on one free dof: the mesh is still symmetric, the model is not.
        let i = m.f_ext.len() / 2;
        m.f_ext[i] += 1.0;
        assert!(symmetries(&m).is_empty());
        let mut m = model("scenarios/trunk-small.toml");
        let crate::actuation::Actuator::Tendon(t) = &mut m.actuators[1] else {
            panic!("trunk-small's actuators are tendons")
        };
        t.max_tension *= 2.0;
        assert!(symmetries(&m).is_empty());
    }
}
