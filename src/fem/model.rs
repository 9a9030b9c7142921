//! The finite-element model: mesh + material + supports + loads + actuators + effector, with
//! the free-dof map, the stiffness pattern and the scatter maps built once. It evaluates the
//! energy, the residual, the tangent and their derivatives; it knows nothing of how equilibria
//! are solved. The static model that solvers take, [`crate::statics::Model`], wraps it with its
//! factorization analysis and coarser levels.
//!
//! Unknowns: `q ∈ R^{n_free}`, the displacements (m) of the free dofs (node-major,
//! `3 node + component`, fixed nodes removed). Actuator inputs `u ∈ R^{n_u}` (a tendon's
//! tension in N; [`crate::actuation`]). Total potential energy
//! `Π(q; u) = Σ_e V_e W_e(F_e(q)) + Σ_k u_k g_k(q) − f_extᵀ q` (`W_e` the strain energy of
//! element `e`'s material, [`FeModel::element_material`]; `g_k` a tendon's length `L_k`, a
//! cavity's `−V_k`), whose gradient is the equilibrium residual
//! `r(q; u) = f_int(q) + Σ_k u_k ∇g_k(q) − f_ext` and whose Hessian is the tangent
//! `K(q; u) = ∂f_int/∂q + Σ_k u_k ∇²g_k(q)` (symmetric: every load here is conservative).

use super::assembly::{NONE, Pattern};
use super::element::{ElementBuffer, Elements, MAX_DOFS, PACKED_DOFS, packed};
use super::material::Material;
use crate::actuation::Actuator;
use crate::error::{Error, Result};
use crate::mesh::TetMesh;
use crate::mesh::locate::EmbeddedPoint;
use crate::mesh::shape::MAX_NODES;
use nalgebra::{Matrix3, Vector3};

/// What [`Model::try_new`]'s error for elements with a non-positive Jacobian begins with.
pub(crate) const DEGENERATE: &str =
    "degenerate element (its Jacobian is not positive at a quadrature point or a corner)";

/// A dead (constant) force applied at an embedded point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointLoad {
    /// Where it acts.
    pub at: EmbeddedPoint,
    /// Force (N).
    pub force: Vector3<f64>,
}

/// Material regions: the elements whose material is not the model's default one.
///
/// Each element has one material: the default ([`ModelParts::material`], a scenario's
/// `[material]`) or one of `regions` (a scenario's `[[material.region]]` tables). A model
/// without regions (`ElementMaterials::default()`) is homogeneous and stores nothing per
/// element.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ElementMaterials {
    /// The regions' materials.
    pub regions: Vec<Material>,
    /// Per element: 0 for the default material, `k ≥ 1` for `regions[k − 1]`. Empty when
    /// every element has the default material; otherwise one entry per element.
    pub of_element: Vec<u32>,
}

impl ElementMaterials {
    /// Elements of each material: index 0 the default one, `k` region `k` (`regions.len() + 1`
    /// entries), for a mesh of `n_elements`.
    pub fn counts(&self, n_elements: usize) -> Vec<usize> {
        let mut c = vec![0; self.regions.len() + 1];
        if self.of_element.is_empty() {
            c[0] = n_elements;
        } else {
            for &k in &self.of_element {
                c[k as usize] += 1;
            }
        }
        c
    }
}

/// Everything needed to build a [`FeModel`]; points are already located in the mesh.
#[derive(Debug, Clone)]
pub struct ModelParts {
    /// The mesh (m).
    pub mesh: TetMesh,
    /// The default material: every element's, except those `element_materials` gives another.
    pub material: Material,
    /// Material regions (`ElementMaterials::default()` for a homogeneous body).
    pub element_materials: ElementMaterials,
    /// Per node and component (x, y, z): true where that displacement component is held at
    /// zero (a clamp holds all three, a roller or symmetry support one).
    pub fixed: Vec<[bool; 3]>,
    /// Gravitational acceleration (m/s²).
    pub gravity: Vector3<f64>,
    /// Point loads.
    pub point_loads: Vec<PointLoad>,
    /// Actuators, in input order.
    pub actuators: Vec<Actuator>,
    /// The end-effector point.
    pub effector: EmbeddedPoint,
}

/// The assembled finite-element model.
#[derive(Debug, Clone)]
pub struct FeModel {
    /// The mesh at rest (m).
    pub mesh: TetMesh,
    /// The default material: every element's except those of `element_materials`' regions.
    /// Code that evaluates an element takes [`FeModel::element_material`].
    pub material: Material,
    /// Material regions (empty for a homogeneous body).
    pub element_materials: ElementMaterials,
    /// Precomputed elements (linear or quadratic, per the mesh).
    pub elements: Elements,
    /// Per quadrature point (element-major, `n_qp` per element): the direction of hoop fibres
    /// there ([`FeModel::point_material`]). Empty when no material has hoops.
    pub point_fibres: Vec<Vector3<f64>>,
    /// Free dof index of global dof `3 node + i`, or [`NONE`] when fixed.
    pub dof_map: Vec<u32>,
    /// Number of free dofs.
    pub n_free: usize,
    /// External dead load on the free dofs (N), gravity plus point loads.
    pub f_ext: Vec<f64>,
    /// Actuators, in input order (`u_k` drives `actuators[k]`).
    pub actuators: Vec<Actuator>,
    /// The end-effector point.
    pub effector: EmbeddedPoint,
    /// Point loads (kept for reports).
    pub point_loads: Vec<PointLoad>,
    /// Gravity (m/s²).
    pub gravity: Vector3<f64>,
    /// Pattern of the tangent (free × free, lower triangle).
    pub pattern: Pattern,
    /// Free dofs of each element, `3 n_nodes` per element (flat), [`NONE`] when fixed.
    pub(crate) elem_dofs: Vec<u32>,
    pub(crate) elem_scatter: Vec<u32>,
    /// Per actuator, per group ([`Actuator::groups`]): its nodes, sorted.
    pub(crate) actuator_groups: Vec<Vec<Vec<usize>>>,
    /// Per actuator, per group: the tangent slot of each local entry (row-major, 3 per node).
    pub(crate) actuator_scatter: Vec<Vec<Vec<u32>>>,
}

/// What an assembly found besides the values it wrote.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Assembled {
    /// Force scale of the relative residual (N), as [`FeModel::assemble_into`] returns it.
    pub scale: f64,
    /// Quadrature points whose material tangent was projected (0 when the projected tangent
    /// equals the exact one).
    pub projected_points: usize,
}

/// Scratch buffers for evaluations (node positions), owned by the caller so hot loops do not
/// allocate.
#[derive(Debug, Clone, Default)]
pub struct ModelScratch {
    /// Current node positions (m).
    pub x: Vec<Vector3<f64>>,
    /// Current node displacements (m), taken from q directly (not `x − X`, which would lose
    /// digits when displacements are small).
    pub d: Vec<Vector3<f64>>,
    /// Free-dof scratch vector (kept zeroed between uses).
    pub g: Vec<f64>,
    /// Node displacements of a step direction ([`FeModel::max_step_before_inversion`]).
    pub dd: Vec<Vector3<f64>>,
}

impl FeModel {
    /// A fingerprint of the model's mechanics, 16 hex digits (FNV-1a 64): the mesh at rest
    /// (nodes, corners, mid-edge nodes), every element's material, the supports (which dofs are
    /// free), the dead load, gravity, the actuators (kind, name, bounds, guide points or cavity
    /// faces) and the end effector. Two models with one fingerprint solve to the same
    /// equilibria; `summary.json` records it (`mesh.model`), so a check of one run's results
    /// against another's can tell when they come from different robots, materials included.
    /// It is computed from the built model, not the scenario's text: reformatting a file does
    /// not change it.
    pub fn fingerprint(&self) -> String {
        let mut h = crate::io::fnv::Fnv::default();
        let m = &self.mesh;
        h.add_f64s(m.nodes.iter().flat_map(|x| [x.x, x.y, x.z]));
        h.add_usizes(m.tets.iter().flatten().copied());
        h.add_usizes(m.edge_nodes.iter().flatten().copied());
        h.add(format!("{:?}", self.material).as_bytes());
        h.add(format!("{:?}", self.element_materials.regions).as_bytes());
        h.add_usizes(
            self.element_materials
                .of_element
                .iter()
                .map(|&k| k as usize),
        );
        h.add_usizes(self.dof_map.iter().map(|&d| d as usize));
        h.add_f64s(self.f_ext.iter().copied());
        h.add_f64s([self.gravity.x, self.gravity.y, self.gravity.z]);
        for a in &self.actuators {
            h.add(format!("{a:?}").as_bytes());
        }
        h.add(format!("{:?}", self.effector).as_bytes());
        h.hex()
    }

    /// Build the model: dof map, loads, pattern and scatter maps.
    ///
    /// Errors when no component is held (the problem would have rigid-body modes) or every one
    /// is, and when `element_materials` does not fit the mesh (a per-element list of another
    /// length, or an index past its regions).
    pub fn try_new(parts: ModelParts) -> Result<FeModel> {
        let mesh = parts.mesh;
        let nn = mesh.n_nodes();
        let em = &parts.element_materials;
        if !em.of_element.is_empty() && em.of_element.len() != mesh.n_tets() {
            return Err(Error::InvalidArgument(format!(
                "element materials: expected {} entries (one per element) or none, got {}",
                mesh.n_tets(),
                em.of_element.len()
            )));
        }
        if let Some(e) = em
            .of_element
            .iter()
            .position(|&k| k as usize > em.regions.len())
        {
            return Err(Error::InvalidArgument(format!(
                "element materials: element {e} takes material {} but there are only {} regions",
                em.of_element[e],
                em.regions.len()
            )));
        }
        if parts.fixed.len() != nn {
            return Err(Error::InvalidArgument(format!(
                "fixed flags: expected {nn} entries, got {}",
                parts.fixed.len()
            )));
        }
        let n_fixed = parts.fixed.iter().flatten().filter(|&&f| f).count();
        if n_fixed == 0 {
            return Err(Error::InvalidArgument(
                "no node is fixed: enlarge [fixed] box so it contains the robot's base nodes"
                    .into(),
            ));
        }
        if n_fixed == 3 * nn {
            return Err(Error::InvalidArgument(
                "every node is fixed: shrink [fixed] box to the robot's base only".into(),
            ));
        }
        let mut dof_map = vec![NONE; 3 * nn];
        let mut n_free = 0usize;
        for node in 0..nn {
            for i in 0..3 {
                if !parts.fixed[node][i] {
                    dof_map[3 * node + i] = n_free as u32;
                    n_free += 1;
                }
            }
        }
        let elements = Elements::try_new(&mesh).map_err(|bad| {
            Error::mesh(
                None,
                format!(
                    "{DEGENERATE}: remesh, or move its mid-edge nodes back towards the edge \
                     midpoints"
                ),
                bad,
            )
        })?;
        let point_fibres =
            hoop_fibre_directions(&mesh, &elements, &parts.material, &parts.element_materials)?;
        // External loads: gravity as the consistent load ∫ N_a ρ_e g dV (ρ_e the element's
        // density), point loads spread by the shape functions at their rest position.
        let mut f_ext = vec![0.0; n_free];
        let mut lw = [0.0; MAX_NODES];
        for (e, el) in elements.iter().enumerate() {
            let rho = material_of(&parts.material, &parts.element_materials, e).density;
            el.load_weights(&mut lw);
            for (a, &node) in el.nodes.iter().enumerate() {
                add_node(&dof_map, &mut f_ext, node, &(parts.gravity * (rho * lw[a])));
            }
        }
        for pl in &parts.point_loads {
            for (node, w) in pl.at.node_weights() {
                add_node(&dof_map, &mut f_ext, node, &(pl.force * w));
            }
        }
        // Pattern: elements and actuator groups.
        let elem_dofs: Vec<u32> = elements
            .iter()
            .flat_map(|el| {
                el.nodes
                    .iter()
                    .flat_map(|&n| (0..3).map(move |i| 3 * n + i))
            })
            .map(|g| dof_map[g])
            .collect();
        let nd = 3 * elements.n_nodes;
        let actuator_groups: Vec<Vec<Vec<usize>>> =
            parts.actuators.iter().map(|a| a.groups()).collect();
        let group_dofs: Vec<Vec<Vec<u32>>> = actuator_groups
            .iter()
            .map(|segs| {
                segs.iter()
                    .map(|nodes| {
                        nodes
                            .iter()
                            .flat_map(|&n| (0..3).map(move |i| (n, i)))
                            .map(|(n, i)| dof_map[3 * n + i])
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let groups = elem_dofs
            .chunks(nd)
            .chain(group_dofs.iter().flatten().map(|g| g.as_slice()));
        let pattern = Pattern::from_groups(n_free, groups);
        let mut elem_scatter = Vec::with_capacity(elements.len() * packed(nd));
        for d in elem_dofs.chunks(nd) {
            elem_scatter.extend(pattern.scatter_map_lower(d));
        }
        let actuator_scatter = group_dofs
            .iter()
            .map(|segs| segs.iter().map(|g| pattern.scatter_map(g)).collect())
            .collect();
        Ok(FeModel {
            mesh,
            material: parts.material,
            element_materials: parts.element_materials,
            elements,
            point_fibres,
            dof_map,
            n_free,
            f_ext,
            actuators: parts.actuators,
            effector: parts.effector,
            point_loads: parts.point_loads,
            gravity: parts.gravity,
            pattern,
            elem_dofs,
            elem_scatter,
            actuator_groups,
            actuator_scatter,
        })
    }

    /// The material of element `e`: its region's, or the default one. Hoop fibres take
    /// their direction per quadrature point: evaluate [`FeModel::point_material`].
    #[inline]
    pub fn element_material(&self, e: usize) -> &Material {
        material_of(&self.material, &self.element_materials, e)
    }

    /// The material at quadrature point `g` of element `e`: [`FeModel::element_material`]
    /// with hoop fibres turned to their direction at that point.
    #[inline]
    pub fn point_material(&self, e: usize, g: usize) -> Material {
        let m = *self.element_material(e);
        match self.point_fibres.get(e * self.elements.n_qp + g) {
            Some(&a) if m.has_hoops() => m.with_fibre_direction(a),
            _ => m,
        }
    }

    /// Whether every element has the default material.
    pub fn is_homogeneous(&self) -> bool {
        self.element_materials.of_element.is_empty()
    }

    /// Number of actuators (n_u).
    pub fn n_actuators(&self) -> usize {
        self.actuators.len()
    }

    /// Number of actuators (n_u); the name from when every actuator was a tendon.
    #[deprecated(since = "0.10.0", note = "use n_actuators")]
    pub fn n_tendons(&self) -> usize {
        self.n_actuators()
    }

    /// Node positions `x = X + u(q)` into `x` (resized to the node count).
    pub fn positions_into(&self, q: &[f64], x: &mut Vec<Vector3<f64>>) {
        x.clear();
        x.extend_from_slice(&self.mesh.nodes);
        for (node, p) in x.iter_mut().enumerate() {
            for i in 0..3 {
                let d = self.dof_map[3 * node + i];
                if d != NONE {
                    p[i] += q[d as usize];
                }
            }
        }
    }

    /// Node displacements `u(q)` into `d` (fixed nodes zero).
    pub fn displacements_into(&self, q: &[f64], d: &mut Vec<Vector3<f64>>) {
        d.clear();
        d.resize(self.mesh.n_nodes(), Vector3::zeros());
        for (node, p) in d.iter_mut().enumerate() {
            for i in 0..3 {
                let k = self.dof_map[3 * node + i];
                if k != NONE {
                    p[i] = q[k as usize];
                }
            }
        }
    }

    /// Fill the scratch's displacements and positions at `q`.
    pub fn update(&self, q: &[f64], s: &mut ModelScratch) {
        self.displacements_into(q, &mut s.d);
        self.positions_into(q, &mut s.x);
    }

    /// Node positions at `q` (allocates; for output).
    pub fn positions(&self, q: &[f64]) -> Vec<Vector3<f64>> {
        let mut x = Vec::new();
        self.positions_into(q, &mut x);
        x
    }

    /// Nodal displacements (m) at `q`, one vector per node (fixed nodes zero).
    pub fn displacements(&self, q: &[f64]) -> Vec<Vector3<f64>> {
        let mut d = Vec::new();
        self.displacements_into(q, &mut d);
        d
    }

    /// Dofs per element (12 or 30).
    pub(crate) fn element_dofs(&self) -> usize {
        3 * self.elements.n_nodes
    }

    /// Free dofs of element `e` ([`NONE`] when fixed), local order `3 a + i`.
    pub(crate) fn elem_dofs(&self, e: usize) -> &[u32] {
        let nd = self.element_dofs();
        &self.elem_dofs[e * nd..(e + 1) * nd]
    }

    /// Scatter map of element `e`: slot of local entry `(p, q)`, `q ≤ p`, at
    /// `p (p + 1) / 2 + q` (the packed lower triangle).
    pub(crate) fn elem_scatter(&self, e: usize) -> &[u32] {
        let m = packed(self.element_dofs());
        &self.elem_scatter[e * m..(e + 1) * m]
    }

    /// Adds the symmetric element matrix of element `e`, its packed lower triangle `ke` (as
    /// [`Element::accumulate_matrix`] writes it), into `kv` (lower triangle values in
    /// [`FeModel::pattern`] order).
    ///
    /// [`Element::accumulate_matrix`]: super::element::Element::accumulate_matrix
    pub(crate) fn scatter_element_matrix(&self, e: usize, ke: &[f64], kv: &mut [f64]) {
        for (&slot, &v) in self.elem_scatter(e).iter().zip(ke) {
            if slot != NONE {
                kv[slot as usize] += v;
            }
        }
    }

    /// Total potential energy Π(q; u) (J), or None when an element is inverted (det F ≤ 0).
    #[allow(non_snake_case)]
    /// `ext_scale` multiplies the dead loads (1 for the full load; load stepping uses less).
    pub fn energy(
        &self,
        q: &[f64],
        u: &[f64],
        ext_scale: f64,
        s: &mut ModelScratch,
    ) -> Option<f64> {
        self.update(q, s);
        let mut w = 0.0;
        for (e, el) in self.elements.iter().enumerate() {
            for (g, &wg) in el.weights.iter().enumerate() {
                let H = el.displacement_gradient(g, &s.d);
                w += wg * self.point_material(e, g).energy_density_grad(&H)?;
            }
        }
        for (k, a) in self.actuators.iter().enumerate() {
            w += u[k] * a.value(&s.x);
        }
        let work: f64 = ext_scale * self.f_ext.iter().zip(q).map(|(f, qi)| f * qi).sum::<f64>();
        let total = w - work;
        total.is_finite().then_some(total)
    }

    /// Elements with det F ≤ 0 at `q` (for error reports).
    #[allow(non_snake_case)]
    pub fn inverted_elements(&self, q: &[f64], s: &mut ModelScratch) -> Vec<usize> {
        self.update(q, s);
        (0..self.elements.len())
            .filter(|&e| {
                let el = self.elements.get(e);
                (0..self.elements.n_qp)
                    .any(|g| !(el.deformation_gradient(g, &s.d).determinant() > 0.0))
            })
            .collect()
    }

    /// Residual `r = f_int + Σ u_k ∇g_k − f_ext` into `r` and, when given, the tangent values
    /// (lower triangle, in `self.pattern` order) into `k_values`. Also returns the force scale
    /// `‖f_int‖ + ‖f_ext‖ + Σ max(|u_k|, 10⁻³ |ū_k|) ‖∇g_k‖` (ū_k the upper input bound) used
    /// for relative residuals: the floor keeps them meaningful at zero tension. `ext_scale`
    /// multiplies the dead loads.
    ///
    /// Errors with [`Error::InvalidState`] naming the inverted elements.
    pub fn assemble_into(
        &self,
        q: &[f64],
        u: &[f64],
        ext_scale: f64,
        r: &mut [f64],
        k_values: Option<&mut [f64]>,
        s: &mut ModelScratch,
    ) -> Result<f64> {
        self.assemble_general(q, u, ext_scale, r, k_values, None, s)
            .map(|a| a.scale)
    }

    /// As [`FeModel::assemble_into`], and the *projected* tangent into `k_projected`: every
    /// quadrature point's material tangent replaced by its nearest positive semidefinite
    /// matrix ([`crate::fem::material::project_psd`]), the actuators' terms exact. With
    /// `u ≥ 0` the projected tangent is positive semidefinite at every state, so a Newton
    /// step on it is a descent direction of the energy. `k_exact`, when given, receives the
    /// exact tangent in the same pass (the two differ only at the projected points).
    #[allow(clippy::too_many_arguments)]
    pub fn assemble_projected_into(
        &self,
        q: &[f64],
        u: &[f64],
        ext_scale: f64,
        r: &mut [f64],
        k_exact: Option<&mut [f64]>,
        k_projected: &mut [f64],
        s: &mut ModelScratch,
    ) -> Result<Assembled> {
        self.assemble_general(q, u, ext_scale, r, k_exact, Some(k_projected), s)
    }

    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn assemble_general(
        &self,
        q: &[f64],
        u: &[f64],
        ext_scale: f64,
        r: &mut [f64],
        mut k_values: Option<&mut [f64]>,
        mut k_proj: Option<&mut [f64]>,
        s: &mut ModelScratch,
    ) -> Result<Assembled> {
        self.update(q, s);
        r.iter_mut().for_each(|v| *v = 0.0);
        for k in [k_values.as_deref_mut(), k_proj.as_deref_mut()]
            .into_iter()
            .flatten()
        {
            k.iter_mut().for_each(|v| *v = 0.0);
        }
        let tangent = k_values.is_some() || k_proj.is_some();
        let mut bad = Vec::new();
        let mut projected_points = 0;
        let nd = self.element_dofs();
        let mut fe = [0.0; MAX_DOFS];
        let mut ke: ElementBuffer = [0.0; PACKED_DOFS];
        let mut kp: ElementBuffer = [0.0; PACKED_DOFS];
        'elements: for (e, el) in self.elements.iter().enumerate() {
            let fe = &mut fe[..nd];
            fe.iter_mut().for_each(|v| *v = 0.0);
            let ke = &mut ke[..packed(nd)];
            if tangent {
                ke.iter_mut().for_each(|v| *v = 0.0);
            }
            // The projected element matrix is the exact one plus Σ (A_proj − A) terms of its
            // projected points; it is formed only for elements that have such points.
            let mut element_projected = false;
            for g in 0..el.weights.len() {
                let material = self.point_material(e, g);
                let H = el.displacement_gradient(g, &s.d);
                if tangent {
                    let Some((_, P, A)) = material.evaluate_grad(&H) else {
                        bad.push(e);
                        continue 'elements;
                    };
                    el.accumulate_forces(g, &P, fe);
                    let proj = if k_proj.is_some() {
                        super::material::project_psd(&A)
                    } else {
                        None
                    };
                    match proj {
                        Some(Ap) if k_values.is_some() => {
                            if !element_projected {
                                kp[..packed(nd)].iter_mut().for_each(|v| *v = 0.0);
                                element_projected = true;
                            }
                            projected_points += 1;
                            el.accumulate_matrix(g, &A, ke);
                            el.accumulate_matrix(g, &(Ap - A), &mut kp[..packed(nd)]);
                        }
                        Some(Ap) => {
                            projected_points += 1;
                            el.accumulate_matrix(g, &Ap, ke);
                        }
                        None => el.accumulate_matrix(g, &A, ke),
                    }
                } else {
                    let Some(P) = material.first_piola_grad(&H) else {
                        bad.push(e);
                        continue 'elements;
                    };
                    el.accumulate_forces(g, &P, fe);
                }
            }
            match (k_values.as_deref_mut(), k_proj.as_deref_mut()) {
                (Some(kv), Some(kpv)) => {
                    self.scatter_element_matrix(e, ke, kv);
                    self.scatter_element_matrix(e, ke, kpv);
                    if element_projected {
                        self.scatter_element_matrix(e, &kp[..packed(nd)], kpv);
                    }
                }
                (Some(kv), None) | (None, Some(kv)) => self.scatter_element_matrix(e, ke, kv),
                (None, None) => {}
            }
            for (&d, &f) in self.elem_dofs(e).iter().zip(fe.iter()) {
                if d != NONE {
                    r[d as usize] += f;
                }
            }
        }
        if !bad.is_empty() {
            return Err(Error::InvalidState {
                message: "inverted element (det F <= 0)".into(),
                element_ids: bad,
            });
        }
        let fint_norm = norm(r);
        let mut actuator_scale = 0.0;
        for (k, a) in self.actuators.iter().enumerate() {
            let uk = u[k];
            a.for_each_gradient(&s.x, |node, g| {
                add_node(&self.dof_map, r, node, &(g * uk));
            });
            // Force reference of this actuator: its actual force, but at least 1e-3 of the force
            // at its upper bound, so that residuals stay meaningful at (near) zero input.
            let u_ref = uk.abs().max(1e-3 * a.upper().abs());
            if u_ref > 0.0 {
                actuator_scale += u_ref * self.actuator_gradient_norm(k, &s.x, &mut s.g);
            }
            if uk != 0.0 {
                for kv in [k_values.as_deref_mut(), k_proj.as_deref_mut()]
                    .into_iter()
                    .flatten()
                {
                    self.accumulate_actuator_hessian(k, &s.x, uk, kv);
                }
            }
        }
        for (ri, fi) in r.iter_mut().zip(&self.f_ext) {
            *ri -= ext_scale * fi;
        }
        Ok(Assembled {
            scale: fint_norm + ext_scale.abs() * norm(&self.f_ext) + actuator_scale,
            projected_points,
        })
    }

    /// ‖∇g_k‖ over the free dofs, using `g` (resized to n_free, left zeroed) as scratch.
    fn actuator_gradient_norm(&self, k: usize, x: &[Vector3<f64>], g: &mut Vec<f64>) -> f64 {
        g.resize(self.n_free, 0.0);
        self.actuators[k].for_each_gradient(x, |node, v| add_node(&self.dof_map, g, node, &v));
        let mut n2 = 0.0;
        self.actuators[k].for_each_gradient(x, |node, _| {
            for i in 0..3 {
                let d = self.dof_map[3 * node + i];
                if d != NONE {
                    n2 += g[d as usize] * g[d as usize];
                    g[d as usize] = 0.0;
                }
            }
        });
        n2.sqrt()
    }

    /// Adds `scale · ∇²g_k` into the tangent values.
    pub fn accumulate_actuator_hessian(
        &self,
        k: usize,
        x: &[Vector3<f64>],
        scale: f64,
        kv: &mut [f64],
    ) {
        let a = &self.actuators[k];
        for (group, local) in self.actuator_groups[k].iter().enumerate() {
            // Local node order of the group: sorted, deduplicated (`Actuator::groups`).
            let map = &self.actuator_scatter[k][group];
            let m = local.len() * 3;
            a.for_each_group_hessian(group, x, |na, nb, h: Matrix3<f64>| {
                let (Ok(la), Ok(lb)) = (local.binary_search(&na), local.binary_search(&nb)) else {
                    return;
                };
                for i in 0..3 {
                    for j in 0..3 {
                        let slot = map[(3 * la + i) * m + 3 * lb + j];
                        if slot != NONE {
                            kv[slot as usize] += scale * h[(i, j)];
                        }
                    }
                }
            });
        }
    }

    /// Gradient `∇g_k` of actuator `k` with respect to q (n_free,) into `g`.
    pub fn actuator_gradient_into(&self, k: usize, q: &[f64], g: &mut [f64], s: &mut ModelScratch) {
        self.positions_into(q, &mut s.x);
        g.iter_mut().for_each(|v| *v = 0.0);
        self.actuators[k].for_each_gradient(&s.x, |node, v| add_node(&self.dof_map, g, node, &v));
    }

    /// The name from when every actuator was a tendon.
    #[deprecated(since = "0.10.0", note = "use actuator_gradient_into")]
    pub fn tendon_gradient_into(&self, k: usize, q: &[f64], g: &mut [f64], s: &mut ModelScratch) {
        self.actuator_gradient_into(k, q, g, s)
    }

    /// Every actuator's `g_k` at `q` (a tendon's length in m).
    pub fn actuator_values(&self, q: &[f64], s: &mut ModelScratch) -> Vec<f64> {
        self.positions_into(q, &mut s.x);
        self.actuators.iter().map(|a| a.value(&s.x)).collect()
    }

    /// Tendon lengths (m) at `q`: the name from when every actuator was a tendon.
    #[deprecated(since = "0.10.0", note = "use actuator_values")]
    pub fn tendon_lengths(&self, q: &[f64], s: &mut ModelScratch) -> Vec<f64> {
        self.actuator_values(q, s)
    }

    /// Effector position p_E(q) (m).
    pub fn effector_position(&self, q: &[f64]) -> Vector3<f64> {
        let mut p = self.effector.position(&self.mesh.nodes);
        for (node, w) in self.effector.node_weights() {
            for i in 0..3 {
                let d = self.dof_map[3 * node + i];
                if d != NONE {
                    p[i] += w * q[d as usize];
                }
            }
        }
        p
    }

    /// The tangent's values (the lower triangle, in the slots of [`FeModel::pattern`]) at rest:
    /// q = 0, every input 0, the dead load applied.
    pub fn tangent_at_rest(&self) -> Result<Vec<f64>> {
        let mut k = vec![0.0; self.pattern.nnz()];
        let mut r = vec![0.0; self.n_free];
        self.assemble_into(
            &vec![0.0; self.n_free],
            &vec![0.0; self.n_actuators()],
            1.0,
            &mut r,
            Some(&mut k),
            &mut ModelScratch::default(),
        )?;
        Ok(k)
    }

    /// The mesh node of each free dof, (n_free,) (the inverse of [`FeModel::dof_map`]).
    pub fn dof_nodes(&self) -> Vec<usize> {
        let mut node = vec![0usize; self.n_free];
        for (slot, &d) in self.dof_map.iter().enumerate() {
            if d != NONE {
                node[d as usize] = slot / 3;
            }
        }
        node
    }

    /// Effector rest position p_E^(0) (m).
    pub fn effector_rest(&self) -> Vector3<f64> {
        self.effector.position(&self.mesh.nodes)
    }

    /// Whether the body at displacements `q` passes through itself or its effector has
    /// entered it ([`crate::mesh::contact`]). `surface` is this model's
    /// [`BoundarySurface::new(&model.mesh)`](crate::mesh::contact::BoundarySurface::new),
    /// built once and reused.
    pub fn self_contact(
        &self,
        surface: &crate::mesh::contact::BoundarySurface,
        q: &[f64],
    ) -> crate::mesh::contact::SelfContact {
        let x = self.positions(q);
        surface.check(&x, Some((self.effector_position(q), self.effector.tet)))
    }

    /// The selection matrix C of p_E = p_E^(0) + C q as triplets (component, free dof, weight).
    pub fn effector_selection(&self) -> Vec<(usize, usize, f64)> {
        let mut out = Vec::new();
        for (node, w) in self.effector.node_weights() {
            for i in 0..3 {
                let d = self.dof_map[3 * node + i];
                if d != NONE && w != 0.0 {
                    out.push((i, d as usize, w));
                }
            }
        }
        out
    }

    /// Characteristic length: the diagonal of the mesh bounding box (m).
    pub fn size(&self) -> f64 {
        let (lo, hi) = self.mesh.bounding_box();
        (hi - lo).norm()
    }
}

/// Element `e`'s material: `regions`' when it assigns one, else `default`.
#[inline]
fn material_of<'a>(default: &'a Material, regions: &'a ElementMaterials, e: usize) -> &'a Material {
    match regions.of_element.get(e) {
        Some(&k) if k > 0 => &regions.regions[k as usize - 1],
        _ => default,
    }
}

/// Per quadrature point (element-major), the direction of hoop fibres there, when some
/// material has hoops (each point's from its element's material; other points get `x`);
/// empty otherwise. Errors naming the elements with a quadrature point on a hoop axis.
fn hoop_fibre_directions(
    mesh: &TetMesh,
    elements: &Elements,
    default: &Material,
    regions: &ElementMaterials,
) -> Result<Vec<Vector3<f64>>> {
    if !default.has_hoops() && !regions.regions.iter().any(Material::has_hoops) {
        return Ok(Vec::new());
    }
    let (lo, hi) = mesh.bounding_box();
    let tol = 1e-9 * (hi - lo).norm();
    let mut out = Vec::with_capacity(elements.len() * elements.n_qp);
    let mut bad = Vec::new();
    for (e, el) in elements.iter().enumerate() {
        let m = material_of(default, regions, e);
        for g in 0..el.weights.len() {
            let x: Vector3<f64> = el
                .nodes
                .iter()
                .zip(el.shape(g))
                .map(|(&n, &w)| mesh.nodes[n] * w)
                .sum();
            match m.fibre.and_then(|f| f.hoop) {
                Some(h) => match h.direction_at(&x, tol) {
                    Some(a) => out.push(a),
                    None => {
                        bad.push(e);
                        out.push(Vector3::x());
                    }
                },
                None => out.push(m.fibre.map_or(Vector3::x(), |f| f.direction)),
            }
        }
    }
    bad.dedup();
    if bad.is_empty() {
        Ok(out)
    } else {
        Err(Error::mesh(
            None,
            "a quadrature point lies on the axis of hoop fibres, where their direction is \
             undefined: move the axis (`hoop`, `origin`) off the elements' interiors",
            bad,
        ))
    }
}

fn add_node(dof_map: &[u32], v: &mut [f64], node: usize, f: &Vector3<f64>) {
    for i in 0..3 {
        let d = dof_map[3 * node + i];
        if d != NONE {
            v[d as usize] += f[i];
        }
    }
}

/// Euclidean norm.
pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Von Mises equivalent of the Cauchy stress `σ = P Fᵀ / J` per element (Pa), the
/// volume-weighted mean over its quadrature points; 0 for an invalid element.
#[allow(non_snake_case)]
pub fn von_mises_per_element(model: &FeModel, q: &[f64]) -> Vec<f64> {
    let d = model.displacements(q);
    model
        .elements
        .iter()
        .enumerate()
        .map(|(e, el)| {
            let mut sum = 0.0;
            for (g, &w) in el.weights.iter().enumerate() {
                let material = model.point_material(e, g);
                let F = el.deformation_gradient(g, &d);
                let J = F.determinant();
                match material.first_piola(&F) {
                    Some(P) if J > 0.0 => {
                        let s = P * F.transpose() / J;
                        let dev = s - Matrix3::identity() * (s.trace() / 3.0);
                        sum += w * (1.5 * dev.norm_squared()).sqrt();
                    }
                    _ => return 0.0,
                }
            }
            sum / el.volume()
        })
        .collect()
}
