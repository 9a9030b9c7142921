//! Building a scenario: its mesh (generated or read, refined, at its element order) and the
//! static model on it (supports, loads, tendons, effector, the coarse start), and the
//! settings the solvers take from the file.

use super::{
    GroupSpec, GuidePatch, Key, MAX_GENERATED_TETS, MAX_REFINE, OutsideGuides, RouteSpec, Scenario,
    SelfContactMode, patch_offsets,
};
use crate::actuation::{Actuator, Cavity, Tendon, TendonPoint};
use crate::error::{Error, Result};
use crate::fem::material::Material;
use crate::fem::model::{ElementMaterials, ModelParts, PointLoad};
use crate::mesh::chambered::{ChamberedTrunkParams, chambered_trunk};
use crate::mesh::generate::{self, TrunkParams};
use crate::mesh::groups::{MeshGroups, PhysicalGroups};
use crate::mesh::locate::{PointLocator, SpreadPoint};
use crate::mesh::mirror::{self, MirrorPlane};
use crate::mesh::{MeshReport, Order, RawMesh, TetMesh, refine};
use crate::statics::Model;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

impl Scenario {
    /// Directory that relative paths in the scenario are resolved against.
    pub fn base_dir(&self) -> PathBuf {
        self.path
            .as_ref()
            .and_then(|p| p.parent())
            .map(Path::to_path_buf)
            .unwrap_or_default()
    }

    /// The trunk parameters when the mesh is the trunk generator.
    pub fn trunk_params(&self) -> Option<TrunkParams> {
        let m = &self.spec.mesh;
        (m.generator.as_deref() == Some("trunk")).then(|| {
            let d = TrunkParams::default();
            TrunkParams {
                length: m.length.unwrap_or(d.length),
                base_radius: m.base_radius.unwrap_or(d.base_radius),
                tip_radius: m.tip_radius.unwrap_or(d.tip_radius),
                layers: m.layers.unwrap_or(d.layers),
                rings: m.rings.unwrap_or(d.rings),
            }
        })
    }

    /// The three-chamber trunk's parameters when the mesh is the `"chambered-trunk"` generator.
    pub fn chambered_trunk_params(&self) -> Option<ChamberedTrunkParams> {
        let m = &self.spec.mesh;
        (m.generator.as_deref() == Some("chambered-trunk")).then(|| {
            let d = ChamberedTrunkParams::default();
            ChamberedTrunkParams {
                length: m.length.unwrap_or(d.length),
                base_radius: m.base_radius.unwrap_or(d.base_radius),
                tip_radius: m.tip_radius.unwrap_or(d.tip_radius),
                layers: m.layers.unwrap_or(d.layers),
                subdivisions: m.subdivisions.unwrap_or(d.subdivisions),
                chamber_cells: m.chamber_cells,
                wall_cells: m.wall_cells,
                chamber_inner: m.chamber_inner.unwrap_or(d.chamber_inner),
                chamber_outer: m.chamber_outer.unwrap_or(d.chamber_outer),
                chamber_start: m.chamber_start.unwrap_or(d.chamber_start),
                chamber_end: m.chamber_end.unwrap_or(d.chamber_end),
                grading: m.grading.unwrap_or(d.grading),
            }
        })
    }

    /// Build (or read) and validate the mesh.
    pub fn build_mesh(&self) -> Result<(TetMesh, MeshReport)> {
        self.build_mesh_with_groups()
            .map(|(mesh, report, _)| (mesh, report))
    }

    /// As [`build_mesh`](Self::build_mesh), with the physical groups of a Gmsh mesh file on
    /// the built mesh (None for a VTK file or a generator).
    pub fn build_mesh_with_groups(&self) -> Result<(TetMesh, MeshReport, Option<MeshGroups>)> {
        use Key::*;
        let m = &self.spec.mesh;
        if let Some(file) = &m.file {
            let path = self.base_dir().join(file);
            if !path.is_file() {
                return Err(self.error_at(
                    &[Name("mesh"), Name("file")],
                    format!(
                        "mesh file {} does not exist (paths are relative to the scenario file)",
                        path.display()
                    ),
                ));
            }
            let (raw, groups) = read_mesh_file_with_groups(&path)?;
            let (raw, groups) = match m.mirror.as_deref().and_then(MirrorPlane::parse) {
                Some(plane) => {
                    let (raw, groups, report) =
                        mirror::mirror_half(&raw, groups.as_ref(), plane, Some(&path))?;
                    log::info!(
                        "mirrored {} about {} = 0: {} nodes on the plane shared by the halves",
                        path.display(),
                        plane.name(),
                        report.shared_nodes
                    );
                    (raw, groups)
                }
                None => (raw, groups),
            };
            let node_index = groups.as_ref().map(|_| raw.node_index());
            let (mesh, report) = TetMesh::try_new(raw, m.scale.unwrap_or(1.0), Some(&path))?;
            let mut groups = groups
                .zip(node_index)
                .map(|(g, index)| MeshGroups::new(g, &index, &mesh));
            // A quadratic file is refined with its mid-edge nodes (they become corners), so
            // `order = 1` afterwards keeps the file's geometry at the new corners.
            let mesh = self.refined(mesh, Some(&path), |_, _, mid| mid, groups.as_mut())?;
            let mesh = match self.order() {
                Order::Linear => mesh.linear(),
                Order::Quadratic => mesh.elevate(|_, _, mid| mid),
            };
            return Ok((mesh, report, groups));
        }
        let raw: RawMesh = match m.generator.as_deref() {
            Some("trunk") => generate::trunk(&self.trunk_params().expect("trunk"))
                .map_err(|e| self.error_at(&[Name("mesh")], e))?,
            Some("chambered-trunk") => {
                chambered_trunk(&self.chambered_trunk_params().expect("chambered-trunk"))
                    .map_err(|e| self.error_at(&[Name("mesh")], e))?
            }
            Some("beam") => generate::beam(m.size.expect("validated"), m.cells.expect("validated"))
                .map_err(|e| self.error_at(&[Name("mesh")], e))?,
            _ => unreachable!("validated"),
        };
        let (mesh, report) = TetMesh::try_new(raw, 1.0, None)?;
        // New nodes (of refinement, then of elevation) on the trunk's lateral surface go onto
        // the true cone (on the chambered trunk, onto the circles of the chamber walls too);
        // every other one stays at its edge's midpoint.
        let trunk = self.trunk_params();
        let chambered = self.chambered_trunk_params();
        let place =
            |a: &Vector3<f64>, b: &Vector3<f64>, mid: Vector3<f64>| match (&trunk, &chambered) {
                (Some(p), _) => p.surface_place(a, b, mid),
                (_, Some(p)) => p.surface_place(a, b, mid),
                _ => mid,
            };
        let mesh = self.refined(mesh, None, place, None)?;
        let mesh = match self.order() {
            Order::Linear => mesh,
            Order::Quadratic => mesh.elevate(place),
        };
        Ok((mesh, report, None))
    }

    /// `mesh` after the `[mesh] refine` levels, new nodes of a linear mesh placed by `place`,
    /// and `groups` carried along. Errors at `mesh.refine` when the result would exceed
    /// [`MAX_GENERATED_TETS`]; refinement errors (a child of zero or negative volume) name the
    /// file and the level.
    fn refined(
        &self,
        mut mesh: TetMesh,
        file: Option<&Path>,
        place: impl Fn(&Vector3<f64>, &Vector3<f64>, Vector3<f64>) -> Vector3<f64>,
        mut groups: Option<&mut MeshGroups>,
    ) -> Result<TetMesh> {
        let levels = self.refine();
        if levels == 0 {
            return Ok(mesh);
        }
        let n = mesh.n_tets();
        if n.checked_mul(8usize.pow(levels as u32))
            .is_none_or(|v| v > MAX_GENERATED_TETS)
        {
            return Err(self.refine_too_large(n));
        }
        for level in 1..=levels {
            let fine = refine::refine_with(&mesh, &place).map_err(|e| match e {
                Error::Mesh {
                    message,
                    element_ids,
                    ..
                } => Error::Mesh {
                    file: file.map(Path::to_path_buf),
                    message: if level == 1 {
                        format!("[mesh] refine, level 1 of {levels}: {message}")
                    } else {
                        format!(
                            "[mesh] refine, level {level} of {levels} (element ids after level \
                             {}: element 8 e + k is child k of element e): {message}",
                            level - 1
                        )
                    },
                    element_ids,
                },
                other => other,
            })?;
            if let Some(g) = groups.as_deref_mut() {
                *g = g.refined(&mesh, &fine);
            }
            mesh = fine;
        }
        Ok(mesh)
    }

    /// The error for a mesh of `n` tetrahedra that `refine` would take past
    /// [`MAX_GENERATED_TETS`].
    pub(super) fn refine_too_large(&self, n: usize) -> Error {
        let levels = self.refine();
        let refined = n
            .checked_mul(8usize.pow(levels as u32))
            .map_or("too many".to_string(), |v| v.to_string());
        self.error_at(
            &[Key::Name("mesh"), Key::Name("refine")],
            format!(
                "{levels} levels of refinement would turn {n} tetrahedra into {refined}, more \
                 than the limit of {MAX_GENERATED_TETS}; use fewer levels"
            ),
        )
    }

    /// Levels of uniform refinement from `[mesh] refine` (default 0).
    pub fn refine(&self) -> usize {
        self.spec
            .mesh
            .refine
            .map_or(0, |r| r.clamp(0, MAX_REFINE as i64) as usize)
    }

    /// The element order from `[mesh] order` (default quadratic).
    pub fn order(&self) -> Order {
        self.spec
            .mesh
            .order
            .and_then(Order::from_degree)
            .unwrap_or(Order::Quadratic)
    }

    /// The default material, `[material]`'s.
    pub fn material(&self) -> Material {
        let m = &self.spec.material;
        let base =
            Material::try_new(m.model, m.young, m.poisson, m.density).expect("validated at parse");
        with_fibres(base, m.fibres.as_ref())
    }

    /// The `fibres` table that applies to material `k` (0 `[material]`, `i + 1` region `i`):
    /// the region's own, else `[material]`'s.
    fn fibre_spec(&self, k: usize) -> Option<&super::FibreSpec> {
        let m = &self.spec.material;
        match k {
            0 => m.fibres.as_ref(),
            _ => m.region[k - 1].fibres.as_ref().or(m.fibres.as_ref()),
        }
    }

    /// The material of `[[material.region]]` `i`: its keys, `[material]`'s where it leaves
    /// one out; the law's message when it refuses them.
    pub(super) fn region_material_checked(
        &self,
        i: usize,
    ) -> std::result::Result<Material, String> {
        let m = &self.spec.material;
        let r = &m.region[i];
        Material::try_new(
            r.model.unwrap_or(m.model),
            r.young.unwrap_or(m.young),
            r.poisson.unwrap_or(m.poisson),
            r.density.unwrap_or(m.density),
        )
        .map(|base| with_fibres(base, self.fibre_spec(i + 1)))
    }

    /// The materials of the `[[material.region]]` tables, in file order.
    pub fn region_materials(&self) -> Vec<Material> {
        (0..self.spec.material.region.len())
            .map(|i| self.region_material_checked(i).expect("validated at parse"))
            .collect()
    }

    /// The names of the `[[material.region]]` tables: `name`, or `r1`, `r2`, … in file order.
    pub fn region_names(&self) -> Vec<String> {
        self.spec
            .material
            .region
            .iter()
            .enumerate()
            .map(|(i, r)| r.name.clone().unwrap_or_else(|| format!("r{}", i + 1)))
            .collect()
    }

    /// Each element's material (see [`ElementMaterials`]): the last `[[material.region]]`
    /// that contains it, else `[material]`. A region is a box holding the element's centroid
    /// (the mean of its corners; bounds inclusive, `tol` m) or a Gmsh physical volume holding
    /// the element.
    ///
    /// Errors at the region's key: a region that contains no element, `volume` on a mesh
    /// without physical groups, a group the file does not have (listing those it has). A region
    /// whose every element a later region takes is logged as a warning when `warn`.
    fn element_materials(
        &self,
        mesh: &TetMesh,
        groups: Option<&MeshGroups>,
        tol: f64,
        warn: bool,
    ) -> Result<ElementMaterials> {
        let specs = &self.spec.material.region;
        let mut em = ElementMaterials::default();
        if !specs.is_empty() {
            em = ElementMaterials {
                regions: self.region_materials(),
                of_element: self.region_elements(mesh, groups, tol)?,
            };
            let names = self.region_names();
            for (i, &n) in em.counts(mesh.n_tets()).iter().enumerate().skip(1) {
                if n == 0 && warn {
                    log::warn!(
                        "material region {}: every element it contains is taken by a later \
                         region, so it has none",
                        names[i - 1]
                    );
                }
            }
        }
        Ok(em)
    }

    /// Per element, the index of the last `[[material.region]]` holding it plus one (0 for
    /// none). Errors at the region's key as [`Self::element_materials`] says.
    fn region_elements(
        &self,
        mesh: &TetMesh,
        groups: Option<&MeshGroups>,
        tol: f64,
    ) -> Result<Vec<u32>> {
        use Key::*;
        let specs = &self.spec.material.region;
        let names = self.region_names();
        let mut of_element = vec![0u32; mesh.n_tets()];
        for (i, r) in specs.iter().enumerate() {
            let name = &names[i];
            let held: Vec<usize> = match (&r.bbox, &r.volume) {
                (Some(b), _) => (0..mesh.n_tets())
                    .filter(|&e| {
                        let c: Vector3<f64> = mesh.tets[e]
                            .iter()
                            .map(|&n| mesh.nodes[n])
                            .sum::<Vector3<f64>>()
                            / 4.0;
                        (0..3).all(|k| c[k] >= b[0][k] - tol && c[k] <= b[1][k] + tol)
                    })
                    .collect(),
                (None, Some(g)) => {
                    let at = [Name("material"), Name("region"), Index(i), Name("volume")];
                    let groups = groups.ok_or_else(|| self.no_groups_error(&at, "volume"))?;
                    let tag = self.group_tag(groups, g, 3, &at, &format!("region {name}"))?;
                    (0..mesh.n_tets())
                        .filter(|&e| groups.element_in(e, tag))
                        .collect()
                }
                (None, None) => unreachable!("validated"),
            };
            if held.is_empty() {
                let (key, what) = match &r.bbox {
                    Some(_) => ("box", "no element's centroid lies in the box".to_string()),
                    None => (
                        "volume",
                        "the physical volume holds no tetrahedra of the mesh".to_string(),
                    ),
                };
                let (lo, hi) = mesh.bounding_box();
                return Err(self.error_at(
                    &[Name("material"), Name("region"), Index(i), Name(key)],
                    format!(
                        "region {name} contains no element: {what} (the mesh spans [{:.6}, \
                         {:.6}, {:.6}] to [{:.6}, {:.6}, {:.6}] m)",
                        lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
                    ),
                ));
            }
            for e in held {
                of_element[e] = i as u32 + 1;
            }
        }
        Ok(of_element)
    }

    /// The error for `key` (a physical group) on a mesh without physical groups.
    fn no_groups_error(&self, at: &[Key<'_>], key: &str) -> Error {
        let what = match &self.spec.mesh.file {
            Some(_) => "the mesh file is not a Gmsh .msh file",
            None => "the mesh is generated",
        };
        let instead = if key == "volume" {
            "use `box` instead"
        } else {
            "use `inside = [x, y, z]` (a point in the hollow) instead"
        };
        self.error_at(
            at,
            format!(
                "`{key}` names a physical group of a Gmsh mesh file, but {what}, which has \
                 none: {instead}"
            ),
        )
    }

    /// The tag of the group `g` of dimension `dim` (2 surface, 3 volume), or the error at `at`
    /// listing the groups of that dimension the file has. `who` names the asker.
    fn group_tag(
        &self,
        groups: &MeshGroups,
        g: &GroupSpec,
        dim: u8,
        at: &[Key<'_>],
        who: &str,
    ) -> Result<i32> {
        let kind = if dim == 3 { "volume" } else { "surface" };
        let known = |t: i32| {
            groups.file.name_of(dim, t).is_some()
                || groups.file.element_counts(dim).contains_key(&t)
        };
        let tag = match g {
            GroupSpec::Name(n) => groups.file.tag_of(dim, n),
            GroupSpec::Tag(t) => i32::try_from(*t).ok().filter(|&t| known(t)),
        };
        tag.ok_or_else(|| {
            self.error_at(
                at,
                format!(
                    "{who}: the mesh file has no physical {kind} {g}; its physical {kind}s: {}",
                    groups.file.describe(dim)
                ),
            )
        })
    }

    /// `[solver] self_contact` (default [`SelfContactMode::Flag`]).
    pub fn self_contact_mode(&self) -> SelfContactMode {
        self.spec.solver.self_contact.unwrap_or_default()
    }

    /// Newton settings from `[solver]`.
    pub fn newton_settings(&self) -> crate::statics::NewtonSettings {
        let mut s = crate::statics::NewtonSettings::default();
        if let Some(r) = self.spec.solver.rtol {
            s.rtol = r;
        }
        if let Some(m) = self.spec.solver.max_iterations {
            s.max_iterations = m;
        }
        if let Some(t) = self.spec.solver.tangent {
            s.tangent = t;
        }
        s
    }

    /// Build the static model (mesh, materials, supports, loads, tendons, cavities, effector).
    pub fn build_model(&self) -> Result<(Model, MeshReport)> {
        self.build_model_at(true)
    }

    /// A generated mesh's invalid elements, placed at `[mesh] generator` with the parameters
    /// that make cells too thin for their curved edges; a mesh file's, and every other error,
    /// unchanged (they name the file and the elements already).
    fn generated_mesh_error(&self, e: Error) -> Error {
        let (
            Some(generator),
            Error::Mesh {
                message,
                element_ids,
                ..
            },
        ) = (self.spec.mesh.generator.as_deref(), &e)
        else {
            return e;
        };
        if !message.starts_with(crate::fem::model::DEGENERATE) {
            return e;
        }
        let advice = match generator {
            "chambered-trunk" => {
                let radius =
                    self.spec.mesh.grading == Some(crate::mesh::chambered::Grading::Radius);
                format!(
                    "at these counts the cells are too thin for their curved edges: lower \
                     `chamber_cells` or `wall_cells`, or raise `subdivisions` (more sectors, \
                     flatter arcs){}",
                    if radius {
                        ""
                    } else {
                        ", or try `grading = \"radius\"`"
                    }
                )
            }
            "trunk" => "change the generator's `rings` or `layers`".to_string(),
            _ => "change the generator's cell counts".to_string(),
        };
        self.error_at(
            &[Key::Name("mesh"), Key::Name("generator")],
            format!(
                "the generated mesh has {} degenerate elements (their Jacobian is not positive \
                 at a quadrature point or a corner){}; {advice}",
                element_ids.len(),
                crate::error::ids_suffix(element_ids)
            ),
        )
    }

    /// [`build_model`](Self::build_model); `top` is false for the coarser levels it builds
    /// for the coarse start, which do not repeat its warnings.
    fn build_model_at(&self, top: bool) -> Result<(Model, MeshReport)> {
        use Key::*;
        let (mesh, report, groups) = self.build_mesh_with_groups()?;
        let (lo, hi) = mesh.bounding_box();
        let size = (hi - lo).norm();
        let tol = 1e-9 * size;
        let element_materials = self.element_materials(&mesh, groups.as_ref(), tol, top)?;
        // The clamp: `[fixed]`, else a generator's base face; none for a mesh file held by
        // `[[support]]` alone.
        let bbox = match &self.spec.fixed {
            Some(f) => Some(f.bbox),
            None => match self.spec.mesh.generator.as_deref() {
                Some("beam") => Some([
                    [lo.x - tol, lo.y - tol, lo.z - tol],
                    [lo.x + tol, hi.y + tol, hi.z + tol],
                ]),
                Some(_) => Some([
                    [lo.x - tol, lo.y - tol, lo.z - tol],
                    [hi.x + tol, hi.y + tol, lo.z + tol],
                ]),
                None => None,
            },
        };
        let in_box = |p: &Vector3<f64>, b: &[[f64; 3]; 2]| {
            (0..3).all(|i| p[i] >= b[0][i] - tol && p[i] <= b[1][i] + tol)
        };
        let mut fixed: Vec<[bool; 3]> = mesh
            .nodes
            .iter()
            .map(|p| [bbox.as_ref().is_some_and(|b| in_box(p, b)); 3])
            .collect();
        let n_fixed = fixed.iter().filter(|f| f[0]).count();
        for (i, sup) in self.spec.support.iter().enumerate() {
            let mut held = 0;
            for (node, p) in mesh.nodes.iter().enumerate() {
                let on = match (&sup.bbox, &sup.plane) {
                    (Some(b), _) => in_box(p, b),
                    (None, Some(pl)) => (p[pl.axis.index()] - pl.at).abs() <= tol,
                    (None, None) => false,
                };
                if on {
                    held += 1;
                    for c in &sup.components {
                        fixed[node][c.index()] = true;
                    }
                }
            }
            if held == 0 {
                let key = if sup.bbox.is_some() { "box" } else { "plane" };
                return Err(self.error_at(&[Name("support"), Index(i), Name(key)], format!(
                    "no mesh node lies there; the mesh spans [{:.6}, {:.6}, {:.6}] to [{:.6}, {:.6}, {:.6}] m",
                    lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
                )));
            }
        }
        if n_fixed == 0 && bbox.is_some() {
            return Err(self.error_at(&[Name("fixed"), Name("box")], format!(
                "no mesh node lies in the box; the mesh spans [{:.6}, {:.6}, {:.6}] to [{:.6}, {:.6}, {:.6}] m",
                lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
            )));
        }
        if n_fixed == mesh.n_nodes() || fixed.iter().all(|f| *f == [true; 3]) {
            return Err(self.error_at(
                &[Name("fixed"), Name("box")],
                "every node lies in the box: nothing could move; shrink it to the base",
            ));
        }
        let locator = PointLocator::new(&mesh);
        let locate = |p: [f64; 3], key: &[Key<'_>], what: &str| {
            let v = Vector3::new(p[0], p[1], p[2]);
            locator.locate(&mesh, &v).map_err(|_| {
                self.error_at(key, format!(
                    "{what} ({:.6}, {:.6}, {:.6}) m is outside the mesh (which spans [{:.6}, {:.6}, {:.6}] to [{:.6}, {:.6}, {:.6}] m)",
                    p[0], p[1], p[2], lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
                ))
            })
        };
        let mut point_loads = Vec::new();
        for (i, pl) in self.spec.loads.point.iter().enumerate() {
            let at = locate(
                pl.at,
                &[Name("loads"), Name("point"), Index(i), Name("at")],
                "point load",
            )?;
            point_loads.push(PointLoad {
                at,
                force: Vector3::from(pl.force),
            });
        }
        let effector_point = match self.spec.effector.point {
            Some(p) => p,
            None => tip_centre(&mesh),
        };
        let effector = locate(
            effector_point,
            &[Name("effector"), Name("point")],
            "effector",
        )?;
        let mut actuators = Vec::new();
        for (i, t) in self.spec.tendon.iter().enumerate() {
            let pts: Vec<[f64; 3]> = match (&t.points, &t.route) {
                (Some(p), _) => p.clone(),
                (None, Some(r)) => route_points(r),
                _ => unreachable!("validated"),
            };
            let key: Vec<Key<'_>> = if t.points.is_some() {
                vec![Name("tendon"), Index(i), Name("points")]
            } else {
                vec![Name("tendon"), Index(i), Name("route")]
            };
            let mut points = vec![TendonPoint::Anchor(Vector3::from(pts[0]))];
            let patch = t.route.as_ref().filter(|r| r.guide_radius > 0.0).map(|r| {
                let (s, c) = r.angle_deg.to_radians().sin_cos();
                let radial = Vector3::new(c, s, 0.0);
                let circumferential = Vector3::new(-s, c, 0.0);
                let (e1, e2) = match r.guide_patch {
                    GuidePatch::Tangent => (circumferential, Vector3::z()),
                    GuidePatch::Section => (radial, circumferential),
                };
                patch_offsets(r.guide_radius, e1, e2)
            });
            for (g, p) in pts.iter().enumerate().skip(1) {
                let e = match locate(*p, &key, &format!("guide point {g}")) {
                    Ok(e) => e,
                    Err(err) if t.outside == OutsideGuides::Extend => {
                        let v = Vector3::from(*p);
                        let Some(e) = locator.locate_or_extend(&mesh, &v) else {
                            return Err(err);
                        };
                        log::info!(
                            "tendon {}: guide point {g} ({:.6}, {:.6}, {:.6}) m lies outside \
                             the mesh; carried by element {} extended",
                            i + 1,
                            p[0],
                            p[1],
                            p[2],
                            e.tet
                        );
                        e
                    }
                    Err(err) => return Err(err),
                };
                let Some(offsets) = &patch else {
                    points.push(TendonPoint::Guide(e));
                    continue;
                };
                let centre = Vector3::from(*p);
                let mut at = Vec::with_capacity(offsets.len());
                let mut c = Vec::with_capacity(offsets.len());
                for (d, w) in offsets {
                    let q = centre + d;
                    let patch_key = [
                        Name("tendon"),
                        Index(i),
                        Name("route"),
                        Name("guide_radius"),
                    ];
                    at.push(locate(
                        [q.x, q.y, q.z],
                        &patch_key,
                        &format!("patch point of guide {g}"),
                    )?);
                    c.push(*w);
                }
                points.push(TendonPoint::Spread(SpreadPoint::new(&at, &c)));
            }
            let rest: Vec<Vector3<f64>> = points.iter().map(|p| p.position(&mesh.nodes)).collect();
            let total: f64 = rest.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
            if let Some(s) = rest.windows(2).position(|w| {
                (w[1] - w[0]).norm()
                    <= crate::actuation::tendon::MIN_SEGMENT_FRACTION * total.max(size)
            }) {
                return Err(self.error_at(
                    &key,
                    format!(
                        "points {s} and {} coincide: a tendon segment needs a length",
                        s + 1
                    ),
                ));
            }
            actuators.push(Actuator::from(Tendon {
                name: t.name.clone().unwrap_or_else(|| format!("t{}", i + 1)),
                points,
                min_tension: t.min_tension,
                max_tension: t.max_tension,
            }));
        }
        // Cavities after the tendons: the closed inner wall around a point, or a surface group.
        for (i, c) in self.spec.cavity.iter().enumerate() {
            let name = c.name.clone().unwrap_or_else(|| format!("c{}", i + 1));
            let wall = match (&c.inside, &c.surface) {
                (Some(p), _) => self.cavity_wall_around(&mesh, &locator, &name, i, p)?,
                (None, Some(g)) => self.cavity_wall_of(&mesh, groups.as_ref(), &name, i, g)?,
                (None, None) => unreachable!("validated"),
            };
            let cavity = Cavity::new(
                &name,
                wall,
                (c.min_pressure, c.max_pressure),
                &mesh.nodes,
                &fixed,
            )
            .map_err(|e| self.error_at(&[Name("cavity"), Index(i)], e.to_string()))?;
            actuators.push(Actuator::from(cavity));
        }
        let parts = ModelParts {
            mesh,
            material: self.material(),
            element_materials,
            fixed,
            gravity: Vector3::from(self.spec.loads.gravity),
            point_loads,
            actuators,
            effector,
        };
        let mut model = Model::try_new(parts).map_err(|e| self.generated_mesh_error(e))?;
        if self.spec.solver.coarse_start != Some(false)
            && model.n_free >= COARSE_START_MIN_DOFS
            && let Some(coarse) = self.coarse_scenario()
        {
            // A coarse level is only a faster start: without one, solves start from rest.
            match coarse.build_model_at(false) {
                Ok((c, _)) => {
                    if let Err(e) = model.set_coarse(c) {
                        log::debug!("no coarse start: {e}");
                    }
                }
                Err(e) => log::debug!("no coarse start: the coarse scenario failed ({e})"),
            }
        }
        Ok((model, report))
    }

    /// The wall of cavity `i` (named `name`) given by `inside = p`: the closed inner boundary
    /// component of the mesh around the point.
    fn cavity_wall_around(
        &self,
        mesh: &TetMesh,
        locator: &PointLocator,
        name: &str,
        i: usize,
        p: &[f64; 3],
    ) -> Result<Vec<Vec<usize>>> {
        use Key::*;
        let at = [Name("cavity"), Index(i), Name("inside")];
        let p = Vector3::from(*p);
        if locator.locate(mesh, &p).is_ok() {
            return Err(self.error_at(
                &at,
                format!(
                    "cavity {name}: the point ({:.6}, {:.6}, {:.6}) m lies in the solid, not in \
                     a cavity: give a point inside the hollow",
                    p.x, p.y, p.z
                ),
            ));
        }
        match crate::mesh::faces::enclosing_component(mesh, &p) {
            Some(w) => Ok(w),
            None => {
                let components = crate::mesh::faces::boundary_component_count(mesh);
                Err(self.error_at(
                    &at,
                    format!(
                        "cavity {name}: no closed wall of the mesh encloses the point ({:.6}, \
                         {:.6}, {:.6}) m (the mesh's boundary has {components} closed part{}): \
                         the point lies outside the body",
                        p.x,
                        p.y,
                        p.z,
                        if components == 1 { "" } else { "s" }
                    ),
                ))
            }
        }
    }

    /// The wall of cavity `i` (named `name`) given by `surface = g`: the faces of the mesh
    /// that the group's triangles are (refined with the mesh, at the mesh's order).
    fn cavity_wall_of(
        &self,
        mesh: &TetMesh,
        groups: Option<&MeshGroups>,
        name: &str,
        i: usize,
        g: &GroupSpec,
    ) -> Result<Vec<Vec<usize>>> {
        use Key::*;
        let at = [Name("cavity"), Index(i), Name("surface")];
        let groups = groups.ok_or_else(|| self.no_groups_error(&at, "surface"))?;
        let who = format!("cavity {name}");
        let tag = self.group_tag(groups, g, 2, &at, &who)?;
        let label = match groups.file.name_of(2, tag) {
            Some(n) => format!("physical surface \"{n}\" (tag {tag})"),
            None => format!("physical surface tag {tag}"),
        };
        match groups.surface(tag) {
            Ok(Some(faces)) => Ok(MeshGroups::face_nodes(mesh, faces)),
            Ok(None) => Err(self.error_at(
                &at,
                format!(
                    "{who}: the {label} has no triangles in the file (3-node type 2 or 6-node \
                     type 9); its physical surfaces: {}",
                    groups.file.describe(2)
                ),
            )),
            Err(m) => Err(self.error_at(
                &at,
                format!(
                    "{who}: the {label} is not a surface of the volume mesh: {}",
                    m.describe()
                ),
            )),
        }
    }

    /// The same scenario on the next coarser mesh: with `[mesh] refine = N > 0` the same
    /// scenario at `refine = N − 1` (its nodes are a subset of this mesh's); otherwise the
    /// trunk with half the layers (rounded up, at least 3) and one ring, the beam with half the
    /// cells along each axis (rounded up). None for an unrefined mesh file or when the mesh
    /// cannot get coarser.
    pub fn coarse_scenario(&self) -> Option<Scenario> {
        let mut c = self.clone();
        let m = &mut c.spec.mesh;
        if let Some(levels) = m.refine.filter(|&r| r > 0) {
            m.refine = Some(levels - 1);
            return Some(c);
        }
        match m.generator.as_deref() {
            Some("trunk") => {
                let p = self.trunk_params()?;
                let layers = p.layers.div_ceil(2).max(3);
                if layers == p.layers && p.rings == 1 {
                    return None;
                }
                m.layers = Some(layers);
                m.rings = Some(1);
            }
            Some("chambered-trunk") => {
                let p = self.chambered_trunk_params()?;
                let layers = p.layers.div_ceil(2).max(3);
                if layers == p.layers {
                    return None;
                }
                m.layers = Some(layers);
            }
            Some("beam") => {
                let cells = m.cells?;
                let half = cells.map(|n| n.div_ceil(2).max(1));
                if half == cells {
                    return None;
                }
                m.cells = Some(half);
            }
            None if m.file.is_some() && self.order() == Order::Quadratic => {
                // The file's own mesh at order 1: its displacements are P2 fields too (exactly
                // where the quadratic elements are straight-sided), so Newton on the quadratic
                // model starts where the linear one ended.
                m.order = Some(1);
            }
            _ => return None,
        }
        Some(c)
    }
}

/// Meshes with fewer free DOFs get no coarse level (their cold solves are cheap already).
pub const COARSE_START_MIN_DOFS: usize = 1500;

/// `base` with the fibres of `spec` (none for `stiffness = 0`): straight, or hoops.
fn with_fibres(base: Material, spec: Option<&super::FibreSpec>) -> Material {
    match spec {
        Some(f) if f.stiffness > 0.0 => match (f.direction, f.hoop) {
            (Some(d), _) => base.with_fibre(f.stiffness, Vector3::from(d)),
            (None, Some(h)) => base.with_hoop_fibre(
                f.stiffness,
                Vector3::from(h),
                Vector3::from(f.origin.unwrap_or([0.0; 3])),
            ),
            (None, None) => unreachable!("validated"),
        }
        .and_then(|m| match f.transition {
            Some(t) => m.with_fibre_transition(t),
            None => Ok(m),
        })
        .expect("validated at parse"),
        _ => base,
    }
}

/// Guide and anchor positions of a generated route: anchor at `z_start`, guides at
/// `z_start + i (z_end − z_start) / guides`, i = 1..=guides, radius linear in z.
pub fn route_points(r: &RouteSpec) -> Vec<[f64; 3]> {
    let (s, c) = r.angle_deg.to_radians().sin_cos();
    (0..=r.guides)
        .map(|i| {
            let f = i as f64 / r.guides as f64;
            let z = r.z_start + f * (r.z_end - r.z_start);
            let rad = r.base_radius + f * (r.tip_radius - r.base_radius);
            [rad * c, rad * s, z]
        })
        .collect()
}

/// Centroid of the nodes on the top face (z within 1e-6 of the size below the maximum).
pub fn tip_centre(mesh: &TetMesh) -> [f64; 3] {
    let (lo, hi) = mesh.bounding_box();
    let tol = 1e-6 * (hi - lo).norm();
    let top: Vec<&Vector3<f64>> = mesh.nodes.iter().filter(|p| p.z >= hi.z - tol).collect();
    let c: Vector3<f64> = top.iter().copied().sum::<Vector3<f64>>() / top.len() as f64;
    [c.x, c.y, c.z]
}

/// Read a mesh file by extension: `.msh` (Gmsh) or `.vtk` (legacy VTK).
pub fn read_mesh_file(path: &Path) -> Result<RawMesh> {
    read_mesh_file_with_groups(path).map(|(mesh, _)| mesh)
}

/// As [`read_mesh_file`], with a Gmsh file's physical groups (None for a VTK file).
pub fn read_mesh_file_with_groups(path: &Path) -> Result<(RawMesh, Option<PhysicalGroups>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .as_deref()
    {
        Some("msh") => crate::mesh::gmsh::read_msh_with_groups(&bytes, Some(path))
            .map(|(mesh, groups)| (mesh, Some(groups))),
        Some("vtk") => crate::mesh::vtk::read_vtk(&bytes, Some(path)).map(|mesh| (mesh, None)),
        _ => Err(Error::mesh_parse(
            Some(path.to_path_buf()),
            None,
            "unknown mesh format: use a .msh (Gmsh 2.2 or 4.1) or .vtk (legacy) file",
        )),
    }
}
