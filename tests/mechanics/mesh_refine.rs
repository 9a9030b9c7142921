//! Uniform (red) refinement of tetrahedral meshes and `[mesh] refine = N` in scenarios.
//!
//! Reference: the construction itself (Bey 1995, Zhang 1995): each tetrahedron splits into 8
//! by its edge midpoints, so one level of a linear mesh with V nodes and E edges has V + E
//! nodes and 8 times the elements, each child 1/8 of its parent's volume, every interior face
//! shared by exactly two elements and every boundary face split into 4 of a quarter its area.
//! Meshes: the beam generator (cells 3 × 2 × 2, its interior nodes moved pseudo-randomly so no
//! two elements are alike), SOFA's trunk (`scenarios/meshes/trunk.vtk`, read from the
//! repository) and the generated trunk of `scenarios/trunk-small.toml`.
//! Mechanics: the P1 cantilever of `tests/mechanics/cantilever_beam_theory.rs` (L × h × h = 1 × 0.1 ×
//! 0.1 m, ν = 0, tip shear 1 N) on 10 × 1 × 1 cells refined 0, 1, 2 times against Timoshenko
//! beam theory. A refined mesh is not the generator's finer mesh (the octahedra are split
//! differently from the hexes), so its deflection is compared with the generator's at the same
//! element size only loosely.
//! Tolerances: counts exact; volumes and areas 1e-12 relative (round-off of sums of ~10⁴
//! terms); quality and mechanics bounds as measured, stated at each check.

use nalgebra::Vector3;
use softreach::fem::symmetry::symmetries;
use softreach::mesh::quality::{quality_stats, radius_ratio};
use softreach::mesh::refine::{refine, refine_levels};
use softreach::mesh::{EDGES, Order, TetMesh, generate};
use softreach::scenario::{Scenario, read_mesh_file};
use softreach::statics::{NewtonSettings, Start, StaticSolver};
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The beam generator's 3 × 2 × 2 mesh with its interior nodes moved by up to ±0.15 of a cell.
fn irregular_beam() -> TetMesh {
    let size = [0.3, 0.2, 0.2];
    let mut raw = generate::beam(size, [3, 2, 2]).unwrap();
    let mut s: u64 = 12345;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    for p in &mut raw.nodes {
        let interior = (0..3).all(|d| p[d] > 1e-12 && p[d] < size[d] - 1e-12);
        for c in p.iter_mut() {
            let r = next();
            if interior {
                *c += 0.15 * 0.1 * r;
            }
        }
    }
    TetMesh::try_new(raw, 1.0, None).unwrap().0
}

fn sofa_trunk() -> TetMesh {
    let raw = read_mesh_file(&repo().join("scenarios/meshes/trunk.vtk")).unwrap();
    TetMesh::try_new(raw, 0.001, None).unwrap().0
}

fn n_edges(m: &TetMesh) -> usize {
    let mut e = HashSet::new();
    for t in &m.tets {
        for [i, j] in EDGES {
            e.insert((t[i].min(t[j]), t[i].max(t[j])));
        }
    }
    e.len()
}

/// Faces (sorted corner triples) and how many elements share each.
fn faces(m: &TetMesh) -> HashMap<[usize; 3], usize> {
    let mut f = HashMap::new();
    for t in &m.tets {
        for skip in 0..4 {
            let mut k: Vec<usize> = (0..4).filter(|&i| i != skip).map(|i| t[i]).collect();
            k.sort_unstable();
            *f.entry([k[0], k[1], k[2]]).or_insert(0) += 1;
        }
    }
    f
}

fn boundary_area(m: &TetMesh, f: &HashMap<[usize; 3], usize>) -> f64 {
    f.iter()
        .filter(|(_, n)| **n == 1)
        .map(|(k, _)| {
            let [a, b, c] = k.map(|v| m.nodes[v]);
            0.5 * (b - a).cross(&(c - a)).norm()
        })
        .sum()
}

/// Every check of one level of refinement of the linear mesh `m`.
fn check_one_level(name: &str, m: &TetMesh) {
    let r = refine(m).unwrap();
    assert_eq!(r.order(), Order::Linear);
    assert_eq!(r.n_tets(), 8 * m.n_tets(), "{name}: 8 children per element");
    let (v, e) = (m.n_nodes(), n_edges(m));
    assert_eq!(r.n_nodes(), v + e, "{name}: one new node per edge");
    // The old nodes keep their indices and positions.
    assert_eq!(r.nodes[..v], m.nodes[..]);
    for p in 0..m.n_tets() {
        let parent = m.tet_volume(p);
        let children: Vec<f64> = (8 * p..8 * p + 8).map(|c| r.tet_volume(c)).collect();
        assert!(
            children.iter().all(|&c| c > 0.0),
            "{name}: element {p} has a child of volume <= 0: {children:?}"
        );
        let sum: f64 = children.iter().sum();
        assert!(
            (sum - parent).abs() <= 1e-12 * parent,
            "{name}: element {p}: children {sum:e} m³, parent {parent:e} m³"
        );
        for c in &children {
            assert!(
                (c - parent / 8.0).abs() <= 1e-12 * parent,
                "{name}: 1/8 each"
            );
        }
    }
    assert!((r.volume() - m.volume()).abs() <= 1e-12 * m.volume());
    // Conforming: no face is shared by more than two elements, and the boundary faces are
    // exactly the old ones split in 4 (a hanging node would leave extra boundary faces
    // inside).
    let (fm, fr) = (faces(m), faces(&r));
    assert!(
        fr.values().all(|&n| n == 1 || n == 2),
        "{name}: non-manifold face"
    );
    let boundary = |f: &HashMap<[usize; 3], usize>| f.values().filter(|&&n| n == 1).count();
    assert_eq!(boundary(&fr), 4 * boundary(&fm), "{name}: boundary faces");
    let interior = |f: &HashMap<[usize; 3], usize>| f.values().filter(|&&n| n == 2).count();
    // Each parent: 4 × 4 corner-tet faces on its own faces, 8 inner faces; the 4 faces of
    // each old interior face are shared.
    assert_eq!(interior(&fr), 4 * interior(&fm) + 8 * m.n_tets(), "{name}");
    let (am, ar) = (boundary_area(m, &fm), boundary_area(&r, &fr));
    assert!(
        (ar - am).abs() <= 1e-12 * am,
        "{name}: boundary area {ar:e} vs {am:e} m²"
    );
    println!(
        "{name}: {} -> {} tets, {} -> {} nodes ({} edges), volume {:e} m³, boundary {:e} m²",
        m.n_tets(),
        r.n_tets(),
        v,
        r.n_nodes(),
        e,
        r.volume(),
        ar
    );
}

#[test]
fn one_level_splits_every_element_in_eight_conformingly() {
    check_one_level("irregular beam", &irregular_beam());
    check_one_level("SOFA trunk", &sofa_trunk());
}

/// Quality: the shortest-diagonal split keeps the radius ratio of every child within a fixed
/// factor of its parent's, and repeated refinement stops degrading after the first level
/// (Zhang 1995: the descendants of a tetrahedron fall into finitely many shapes). The corner
/// children are similar to their parent; only the octahedron's four are new shapes, and for a
/// sliver (SOFA's mesh has parents with ratio 0.014 to 0.04) they are flatter than the parent:
/// no choice of diagonal does better there (on SOFA's trunk the best of the three diagonals
/// per element gives the same worst child, 0.0030).
/// Measured, worst child / parent: irregular beam 0.824; SOFA trunk 0.124 over all elements,
/// 0.492 over parents with ratio >= 0.2. Mesh minimum by level: beam 0.652, 0.553, 0.553,
/// 0.553; SOFA trunk 0.0145, 0.0030, 0.0030.
/// Bounds: child / parent >= 0.1 (all) and >= 0.4 (parents >= 0.2); level 1 minimum >= 0.15 of
/// level 0's; every later level's minimum >= 0.9 of level 1's.
#[test]
fn children_quality_is_bounded_by_the_parents() {
    for (name, m, levels) in [
        ("irregular beam", irregular_beam(), 3),
        ("SOFA trunk", sofa_trunk(), 2),
    ] {
        let r = refine(&m).unwrap();
        let (mut worst, mut worst_good) = (f64::INFINITY, f64::INFINITY);
        for p in 0..m.n_tets() {
            let q = radius_ratio(&m.nodes, &m.tets[p]);
            let qc = (8 * p..8 * p + 8)
                .map(|c| radius_ratio(&r.nodes, &r.tets[c]))
                .fold(f64::INFINITY, f64::min);
            worst = worst.min(qc / q);
            if q >= 0.2 {
                worst_good = worst_good.min(qc / q);
            }
        }
        println!(
            "{name}: worst child/parent radius ratio {worst:.3}, over parents >= 0.2 {worst_good:.3}"
        );
        assert!(worst >= 0.1, "{name}: child/parent quality {worst:.3}");
        assert!(
            worst_good >= 0.4,
            "{name}: child/parent quality {worst_good:.3}"
        );
        let mut mins = vec![quality_stats(&m).min];
        let mut mesh = m.clone();
        for _ in 1..=levels {
            mesh = refine(&mesh).unwrap();
            mins.push(quality_stats(&mesh).min);
        }
        println!("{name}: smallest radius ratio by level {mins:.4?}");
        assert!(mins[1] >= 0.15 * mins[0], "{name}: {mins:?}");
        for l in 2..=levels {
            assert!(mins[l] >= 0.9 * mins[1], "{name}: {mins:?}");
        }
    }
}

const SOFA_TRUNK: &str = "scenarios/sofa-trunk-soft.toml";

/// The SOFA trunk scenario with `line` added to `[mesh]`, parsed where the original lives (so
/// its mesh file resolves).
fn sofa_scenario(lines: &str) -> Scenario {
    let path = repo().join(SOFA_TRUNK);
    let text = std::fs::read_to_string(&path).unwrap();
    let text = text.replacen("[mesh]\n", &format!("[mesh]\n{lines}\n"), 1);
    Scenario::parse(&text, Some(&path)).unwrap()
}

#[test]
fn scenario_refine_applies_to_files_at_both_orders() {
    let coarse = sofa_trunk();
    let (e, v) = (n_edges(&coarse), coarse.n_nodes());
    for order in [1, 2] {
        let sc = sofa_scenario(&format!("refine = 1\norder = {order}"));
        assert_eq!(sc.refine(), 1);
        let (m, _) = sc.build_mesh().unwrap();
        assert_eq!(m.n_tets(), 8 * coarse.n_tets());
        assert!((m.volume() - coarse.volume()).abs() <= 1e-12 * coarse.volume());
        let corners = v + e;
        match order {
            1 => assert_eq!(m.n_nodes(), corners),
            _ => assert_eq!(m.n_nodes(), corners + n_edges(&m.linear())),
        }
        // The coarse start of the refined scenario is the unrefined one.
        let c = sc.coarse_scenario().expect("refine 1 has a coarser level");
        assert_eq!(c.refine(), 0);
        assert_eq!(c.build_mesh().unwrap().0.n_tets(), coarse.n_tets());
        // Fixed box, tendons and effector are in coordinates: the model builds.
        let (model, _) = sc.build_model().unwrap();
        assert_eq!(model.n_actuators(), 4);
    }
    // A quadratic mesh refines isoparametrically: its mid-edge nodes become corners, so order
    // 1 after refining a quadratic mesh has the same corners as the refined linear one.
    let q = coarse.elevate(|_, _, p| p);
    let rq = refine(&q).unwrap();
    assert_eq!(rq.linear().n_nodes(), v + e);
    assert!((rq.volume() - coarse.volume()).abs() <= 1e-12 * coarse.volume());
}

fn trunk_small(lines: &str) -> Scenario {
    let path = repo().join("scenarios/trunk-small.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let text = text.replacen("[mesh]\n", &format!("[mesh]\n{lines}\n"), 1);
    Scenario::parse(&text, Some(&path)).unwrap()
}

/// The generated trunk refines too: its new lateral nodes lie on the true cone (not on the
/// chords of the 6-gon), the mesh stays exactly mirror-symmetric about y = 0 (the model's
/// symmetry check finds the same mirror), and the quadratic mesh's mid-edge nodes of lateral
/// edges lie on the cone as well.
#[test]
fn generated_trunk_refines_onto_its_cone_and_stays_symmetric() {
    let base = trunk_small("order = 1");
    let p = base.trunk_params().unwrap();
    let (m0, _) = base.build_mesh().unwrap();
    for order in [1, 2] {
        let sc = trunk_small(&format!("order = {order}\nrefine = 1"));
        let (m, _) = sc.build_mesh().unwrap();
        assert_eq!(m.n_tets(), 8 * m0.n_tets());
        let on_cone = |x: &Vector3<f64>| {
            let r = p.radius_at(x.z);
            ((x.x.hypot(x.y)) - r).abs() <= 1e-12
        };
        let outer = m.nodes.iter().filter(|x| on_cone(x)).count();
        let outer0 = m0.nodes.iter().filter(|x| on_cone(x)).count();
        // Each of the 6 boundary chords per section and each lateral edge gets a node on the
        // cone: more than three times the coarse mesh's surface nodes.
        assert!(
            outer > 3 * outer0,
            "{outer} nodes on the cone, coarse {outer0}"
        );
        for e in 0..m.n_tets() {
            assert!(m.tet_volume(e) > 0.0);
        }
        let (model, _) = sc.build_model().unwrap();
        let (model0, _) = trunk_small(&format!("order = {order}"))
            .build_model()
            .unwrap();
        let planes = |m| {
            symmetries(m)
                .iter()
                .map(|s| s.describe())
                .collect::<Vec<_>>()
        };
        assert_eq!(planes(&model), planes(&model0));
        assert!(!planes(&model).is_empty());
        println!(
            "order {order}: {} nodes, symmetries {:?}",
            m.n_nodes(),
            planes(&model)
        );
    }
}

const L: f64 = 1.0;
const H: f64 = 0.1;
const E: f64 = 1.0e6;
const P: f64 = 1.0;

/// The P1 cantilever on `cells` refined `refine` times: the work-conjugate tip deflection (m)
/// under a total tip shear P on the coarse face's four corners (P/4 each).
fn cantilever(cells: [usize; 3], refine: usize) -> (f64, usize) {
    let [nx, ny, nz] = cells;
    let mut s = format!(
        r#"
[mesh]
generator = "beam"
order = 1
refine = {refine}
size = [{L}, {H}, {H}]
cells = [{nx}, {ny}, {nz}]

[material]
model = "linear"
young = {E}
poisson = 0.0

[fixed]
box = [[0.0, 0.0, 0.0], [0.0, {H}, {H}]]

[effector]
point = [{L}, {c}, {c}]

[solver]
coarse_start = false
"#,
        c = H / 2.0
    );
    for (y, z) in [(0.0, 0.0), (H, 0.0), (0.0, H), (H, H)] {
        s.push_str(&format!(
            "[[loads.point]]\nat = [{L}, {y}, {z}]\nforce = [0.0, 0.0, {:e}]\n",
            -P / 4.0
        ));
    }
    let (model, _) = Scenario::parse(&s, None).unwrap().build_model().unwrap();
    let mut solver = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let eq = solver.solve(&model, &[], Start::Rest).unwrap();
    assert!(eq.converged);
    let work: f64 = model.f_ext.iter().zip(&eq.q).map(|(f, q)| f * q).sum();
    (work / P, model.n_free)
}

/// Linear tetrahedra lock in bending, so the tip deflection of the 10 × 1 × 1 cantilever is a
/// quarter of beam theory's and must grow towards it with every level of refinement: the
/// error falls strictly, stays positive (a locking mesh is stiff), and falls by at least a
/// third per level. The generator's own meshes at the same element size (20 × 2 × 2 and
/// 40 × 4 × 4) give ratios 0.5496 and 0.8243 (`tests/mechanics/cantilever_beam_theory.rs`, loaded as a
/// uniform traction rather than at four corners); the refined meshes must be within 0.01 of
/// them. Measured: 0.2438, 0.5498, 0.8250 (errors 0.756, 0.450, 0.175; factors 0.60, 0.39).
#[test]
fn refined_p1_cantilever_converges_to_beam_theory() {
    let g = E / 2.0;
    let kappa = 10.0 / 12.0;
    let bending = P * L.powi(3) / (3.0 * E * H.powi(4) / 12.0);
    let theory = bending + P * L / (kappa * g * H * H);
    let mut errors = Vec::new();
    for (refine, generator) in [(0, 0.2438), (1, 0.5496), (2, 0.8243)] {
        let (delta, n_free) = cantilever([10, 1, 1], refine);
        let ratio = delta / theory;
        println!(
            "refine {refine}: {n_free} free dofs, δ/δ_T = {ratio:.4} (generator at this size {generator})"
        );
        assert!(ratio > 0.0 && ratio < 1.0, "refine {refine}: ratio {ratio}");
        assert!(
            (ratio - generator).abs() < 0.01,
            "refine {refine}: ratio {ratio:.4}, generator's mesh of this size {generator}"
        );
        errors.push(1.0 - ratio);
    }
    println!("errors {errors:.4?}");
    for w in errors.windows(2) {
        assert!(w[1] < w[0] * (2.0 / 3.0), "errors {errors:?}");
    }
}

/// Levels compose: two levels are one level of one level.
#[test]
fn two_levels_are_refine_of_refine() {
    let m = irregular_beam();
    let twice = refine(&refine(&m).unwrap()).unwrap();
    assert_eq!(refine_levels(&m, 2, |_, _, p| p).unwrap(), twice);
    assert_eq!(twice.n_tets(), 64 * m.n_tets());
}
