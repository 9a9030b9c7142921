//! The scenario file's tables as serde structs, one per table, each with
//! `deny_unknown_fields`, and the defaults of their keys.

use crate::fem::material::MaterialModel;
use nalgebra::Vector3;
use serde::Deserialize;
use std::path::PathBuf;

/// `[mesh]`: a built-in generator or a file.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// `"trunk"`, `"chambered-trunk"` or `"beam"`; omit when `file` is given.
    pub generator: Option<String>,
    /// Mesh file (`.msh` Gmsh 2.2/4.1, `.vtk` legacy), relative to the scenario file.
    pub file: Option<PathBuf>,
    /// Factor applied to the file's coordinates to get metres (SOFA meshes are in mm: 0.001).
    /// Default 1.
    pub scale: Option<f64>,
    /// trunk, chambered-trunk: length along +z (m). Default 0.195.
    pub length: Option<f64>,
    /// trunk, chambered-trunk: radius at z = 0 (m). Default 0.013.
    pub base_radius: Option<f64>,
    /// trunk, chambered-trunk: radius at z = length (m). Default 0.005.
    pub tip_radius: Option<f64>,
    /// trunk, chambered-trunk: element layers along z. Default 33 (trunk), 24 (chambered-trunk).
    pub layers: Option<usize>,
    /// trunk: node rings per cross-section. Default 2.
    pub rings: Option<usize>,
    /// chambered-trunk: in-plane subdivisions of the cross-section, 1..=4. Default 1.
    pub subdivisions: Option<usize>,
    /// chambered-trunk: cells across the chambers' radial span, 1..=8. Default `subdivisions`.
    pub chamber_cells: Option<usize>,
    /// chambered-trunk: cells across the outer wall, 1..=8. Default `subdivisions`.
    pub wall_cells: Option<usize>,
    /// chambered-trunk: the chambers' inner wall as a fraction of the local radius. Default 0.35.
    pub chamber_inner: Option<f64>,
    /// chambered-trunk: the chambers' outer wall as a fraction of the local radius. Default 0.75.
    pub chamber_outer: Option<f64>,
    /// chambered-trunk: height of the chambers' floor (m). Default 0.01.
    pub chamber_start: Option<f64>,
    /// chambered-trunk: height of the chambers' roof (m). Default 0.175.
    pub chamber_end: Option<f64>,
    /// chambered-trunk: how layers and rings are spread, `"chambers"` (default: clustered
    /// towards the chambers' floor, roof and walls) or `"radius"` (the earlier even layout).
    pub grading: Option<crate::mesh::chambered::Grading>,
    /// beam: box size `[Lx, Ly, Lz]` (m).
    pub size: Option<[f64; 3]>,
    /// beam: cells `[nx, ny, nz]` (each hex is split into tetrahedra).
    pub cells: Option<[usize; 3]>,
    /// Element order: 2 (default) for 10-node quadratic tetrahedra, 1 for 4-node linear ones.
    /// Generated meshes are built linear and elevated (the trunk's lateral mid-edge nodes go
    /// onto the true conical surface); a linear mesh file is elevated (mid-edge nodes at the
    /// edge midpoints); a quadratic file with `order = 1` keeps only its corners.
    pub order: Option<usize>,
    /// Levels of uniform refinement, 0..=3 (default 0): each level splits every tetrahedron into
    /// 8 by its edge midpoints (`crate::mesh::refine`), so the mesh has `8^refine` times the
    /// elements of the file or generator. Applied to the linear mesh before elevation to `order`
    /// 2; a generated trunk's new nodes on the lateral surface go onto the true cone, a file's
    /// stay at the edge midpoints. A quadratic file is refined with its own geometry (its
    /// mid-edge nodes become corners, curved edges stay curved) and then, with `order = 1`,
    /// keeps its corners. For a convergence study: the same scenario at `refine = 0, 1, 2`.
    pub refine: Option<i64>,
    /// Mesh files: `"x"`, `"y"` or `"z"`: the file is half of the robot, on one side of that
    /// coordinate plane through the origin; reflect it and join the halves on the plane
    /// ([`crate::mesh::mirror`]), so the mesh is exactly mirror-symmetric. Default: none.
    pub mirror: Option<String>,
}

/// `[material]`: the default material, and `[[material.region]]` entries that give regions
/// of the body another one.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// `"neo-hookean"` (default), `"stvk"` or `"linear"`.
    #[serde(default = "default_model")]
    pub model: MaterialModel,
    /// Young's modulus (Pa), > 0. Required.
    pub young: f64,
    /// Poisson ratio, 0 ≤ ν < 0.5. Required.
    pub poisson: f64,
    /// Density (kg/m³), ≥ 0. Default 0 (massless: gravity has no effect).
    #[serde(default)]
    pub density: f64,
    /// Reinforcing fibres that resist stretching only. Default none.
    pub fibres: Option<FibreSpec>,
    /// `[[material.region]]`: regions with another material. Each element takes the material
    /// of the last region that contains it, or this table's when none does.
    #[serde(default)]
    pub region: Vec<RegionSpec>,
}

fn default_model() -> MaterialModel {
    MaterialModel::NeoHookean
}

/// `[[material.region]]`: a region of the body and its material. The region is a box (the
/// elements whose centroid lies in it) or a Gmsh physical volume; each material key left out
/// takes `[material]`'s value.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// Name for reports. Default `r1`, `r2`, … in file order.
    pub name: Option<String>,
    /// Strain energy, as `[material] model`. Default `[material]`'s.
    pub model: Option<MaterialModel>,
    /// Young's modulus (Pa). Default `[material]`'s.
    pub young: Option<f64>,
    /// Poisson ratio. Default `[material]`'s.
    pub poisson: Option<f64>,
    /// Density (kg/m³). Default `[material]`'s.
    pub density: Option<f64>,
    /// Reinforcing fibres. Default `[material]`'s; `stiffness = 0` for none.
    pub fibres: Option<FibreSpec>,
    /// `[[xmin, ymin, zmin], [xmax, ymax, zmax]]` (m): the elements whose centroid (the mean of
    /// their corners) lies in the box (bounds inclusive, 1e-9 relative tolerance). Give this or
    /// `volume`.
    #[serde(rename = "box")]
    pub bbox: Option<[[f64; 3]; 2]>,
    /// A physical volume group of a Gmsh mesh file, by name or tag: its tetrahedra. Give this
    /// or `box`.
    pub volume: Option<GroupSpec>,
}

/// `fibres = { stiffness = k, hoop = [ax, ay, az] }` or `{ stiffness = k, direction = [dx, dy,
/// dz] }`: a family of fibres that resist stretching only (`W_f = k/8 ⟨|F a|² − 1⟩²` once
/// taut, taking up load smoothly over fibre strains from 0 to `transition`), either straight
/// along `direction` or wound as hoops about the line through `origin` along `hoop` (each
/// quadrature point's fibres run circumferentially there).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FibreSpec {
    /// The fibres' small-strain modulus along their direction (Pa), ≥ 0; 0 means no fibres.
    pub stiffness: f64,
    /// Straight fibres along this direction (non-zero). Give this or `hoop`.
    pub direction: Option<[f64; 3]>,
    /// Hoop fibres about this axis (non-zero). Give this or `direction`.
    pub hoop: Option<[f64; 3]>,
    /// A point on the hoops' axis (m). Default `[0, 0, 0]`; only with `hoop`.
    pub origin: Option<[f64; 3]>,
    /// The fibre strain over which the fibres take up load, ≥ 0 and < 1. Default
    /// [`crate::fem::material::FIBRE_TRANSITION`] (1e-3); 0 for fibres that engage sharply.
    pub transition: Option<f64>,
}

/// A Gmsh physical group, by its name (`"wall"`) or its tag (`7`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GroupSpec {
    /// By the name `$PhysicalNames` gives it.
    Name(String),
    /// By its tag.
    Tag(i64),
}

impl std::fmt::Display for GroupSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GroupSpec::Name(n) => write!(f, "\"{n}\""),
            GroupSpec::Tag(t) => write!(f, "tag {t}"),
        }
    }
}

impl<'de> Deserialize<'de> for GroupSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = GroupSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a physical group's name (a string) or tag (an integer)")
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<GroupSpec, E> {
                Ok(GroupSpec::Tag(v))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<GroupSpec, E> {
                i64::try_from(v)
                    .map(GroupSpec::Tag)
                    .map_err(|_| E::custom(format!("physical tag {v} is out of range")))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<GroupSpec, E> {
                Ok(GroupSpec::Name(v.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[[loads.point]]`: a dead force at an embedded point.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PointLoadSpec {
    /// Where (m); must lie in the mesh.
    pub at: [f64; 3],
    /// Force (N).
    pub force: [f64; 3],
}

/// `[loads]`.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LoadsSpec {
    /// Gravitational acceleration (m/s²). Default `[0, 0, 0]`.
    #[serde(default)]
    pub gravity: [f64; 3],
    /// Point loads. Default none.
    #[serde(default)]
    pub point: Vec<PointLoadSpec>,
}

/// `[fixed]`: nodes inside the box (bounds inclusive, with a 1e-9 relative tolerance) are fixed.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FixedSpec {
    /// `[[xmin, ymin, zmin], [xmax, ymax, zmax]]` (m).
    #[serde(rename = "box")]
    pub bbox: [[f64; 3]; 2],
}

/// A coordinate axis (`"x"`, `"y"`, `"z"`).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// x.
    X,
    /// y.
    Y,
    /// z.
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// `[[support]] plane`: the plane `axis = at`.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// The plane's normal axis.
    pub axis: Axis,
    /// Its position on that axis (m).
    pub at: f64,
}

/// `[[support]]`: hold chosen displacement components of the nodes in a box or on a plane
/// (roller and symmetry supports, as SOFA's `PartialFixedConstraint`).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SupportSpec {
    /// `[[xmin, ymin, zmin], [xmax, ymax, zmax]]` (m); give this or `plane`.
    #[serde(rename = "box")]
    pub bbox: Option<[[f64; 3]; 2]>,
    /// The nodes on a plane (within 1e-9 of the mesh size); give this or `box`.
    pub plane: Option<PlaneSpec>,
    /// The components held at zero displacement.
    pub components: Vec<Axis>,
}

/// `[effector]`.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EffectorSpec {
    /// The effector point (m), embedded in the mesh. Default: the tip centre, the centroid of
    /// the nodes on the mesh's top face (largest z).
    pub point: Option<[f64; 3]>,
}

/// A generated tendon route like SOFA Trunk's cables: guides on a straight line (in a plane
/// through the axis) whose distance to the z axis varies linearly.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RouteSpec {
    /// Angle of the tendon's plane around +z, from +x towards +y (degrees).
    pub angle_deg: f64,
    /// Distance from the axis at `z_start` (m).
    pub base_radius: f64,
    /// Distance from the axis at `z_end` (m).
    pub tip_radius: f64,
    /// z of the anchor (m). Default 0 (the base plane).
    #[serde(default)]
    pub z_start: f64,
    /// z of the last guide (m). Required; must be inside the mesh.
    pub z_end: f64,
    /// Number of guide points, evenly spaced in z over (z_start, z_end]. Default 20.
    #[serde(default = "default_guides")]
    pub guides: usize,
    /// Radius of each guide's contact patch (m), ≥ 0. Default 0: every guide is one material
    /// point, so the tendon's force on it is a point load. With `a > 0` a guide moves as the
    /// area-weighted mean of [`PATCH_SAMPLES`] material points filling a disc of radius `a`
    /// around it (see [`patch_offsets`]), so its force is spread over the disc; every patch
    /// point must lie in the mesh.
    #[serde(default)]
    pub guide_radius: f64,
    /// Orientation of the patch disc: `"tangent"` (default; the plane of the axis and the
    /// circumferential direction, normal to the radial direction, so the disc stays at about
    /// the tendon's distance from the axis) or `"section"` (the cross-section plane, normal to
    /// the axis; it reaches `a` closer to the surface).
    #[serde(default)]
    pub guide_patch: GuidePatch,
}

fn default_guides() -> usize {
    20
}

/// Plane of a guide's contact patch, [`RouteSpec::guide_patch`].
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum GuidePatch {
    /// Normal to the radial direction: spanned by the circumferential direction and +z.
    #[default]
    Tangent,
    /// Normal to the axis: spanned by the radial and circumferential directions.
    Section,
}

/// Rings of the patch disc's sampling (midpoint rule in the radius).
pub const PATCH_RINGS: usize = 4;
/// Material points per patch: ring `k` (1-based) has `8 k` points, 80 in all.
pub const PATCH_SAMPLES: usize = 4 * PATCH_RINGS * (PATCH_RINGS + 1);

/// Offsets (m) and weights of the sample points of a guide's patch disc of radius `a` in the
/// plane spanned by the unit vectors `e1`, `e2`: ring `k = 1..=PATCH_RINGS` at radius
/// `(k − ½) a / PATCH_RINGS` with `8 k` equally spaced points, each weighted by its share of
/// the ring's annulus area, `(2k − 1) / (PATCH_RINGS² · 8k)` (the weights sum to 1). The
/// weighted mean of the offsets is zero, so the guide's rest position is the disc centre.
pub fn patch_offsets(a: f64, e1: Vector3<f64>, e2: Vector3<f64>) -> Vec<(Vector3<f64>, f64)> {
    let nr = PATCH_RINGS as f64;
    let mut out = Vec::with_capacity(PATCH_SAMPLES);
    for k in 1..=PATCH_RINGS {
        let m = 8 * k;
        let rho = (k as f64 - 0.5) * a / nr;
        let c = (2.0 * k as f64 - 1.0) / (nr * nr * m as f64);
        // Stagger alternate rings by half a step.
        let phase = if k % 2 == 0 { 0.5 } else { 0.0 };
        for j in 0..m {
            let phi = std::f64::consts::TAU * (j as f64 + phase) / m as f64;
            let (s, co) = phi.sin_cos();
            out.push(((e1 * co + e2 * s) * rho, c));
        }
    }
    out
}

/// `[[cavity]]`: a pressurized cavity of the mesh.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CavitySpec {
    /// Name for reports. Default `c1`, `c2`, … in file order.
    pub name: Option<String>,
    /// A point inside the cavity (m): its wall is the closed inner boundary component of the
    /// volume mesh that encloses this point. Give this or `surface`.
    pub inside: Option<[f64; 3]>,
    /// A physical surface group of a Gmsh mesh file, by name or tag: its triangles, each a
    /// face of the volume mesh, are the wall. Give this or `inside`.
    pub surface: Option<GroupSpec>,
    /// Lower gauge pressure bound (Pa). Default 0.
    #[serde(default)]
    pub min_pressure: f64,
    /// Upper gauge pressure bound (Pa), ≥ `min_pressure`. Required.
    pub max_pressure: f64,
}

/// `[[tendon]]`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TendonSpec {
    /// Name for reports. Default `t1`, `t2`, … in file order.
    pub name: Option<String>,
    /// Explicit polyline (m): the first point is the anchor (fixed in space), the others are
    /// guides embedded in the mesh. At least 2 points.
    pub points: Option<Vec<[f64; 3]>>,
    /// Generated route (instead of `points`).
    pub route: Option<RouteSpec>,
    /// Lower tension bound (N), ≥ 0. Default 0.
    #[serde(default)]
    pub min_tension: f64,
    /// Upper tension bound (N), ≥ `min_tension`. Required.
    pub max_tension: f64,
    /// Guide points outside the mesh: `"error"` (default) refuses them; `"extend"` carries a
    /// guide that lies just outside (within about one element of the surface, as the cable
    /// points of SOFA's Trunk tutorial do where its disks taper) with the nearest element's
    /// shape functions continued outside it, as SOFA's barycentric mapping does. Each extended
    /// guide is logged (at info level) with the element that carries it.
    #[serde(default)]
    pub outside: OutsideGuides,
}

/// `[[tendon]] outside`: what to do with guide points outside the mesh.
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum OutsideGuides {
    /// Refuse them, naming the point.
    #[default]
    Error,
    /// Carry them with the nearest element's shape functions continued outside it.
    Extend,
}

/// `[solver]`: equilibrium solver settings (all optional).
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    /// Relative residual tolerance. Default 1e-9.
    pub rtol: Option<f64>,
    /// Newton iterations per load step. Default 30.
    pub max_iterations: Option<usize>,
    /// Cold static solves (from rest) start from the solution on a coarser model of the same
    /// body: for a generated mesh, the same generator's coarser mesh (half the layers and one
    /// ring for the trunk, half the cells for the beam, recursively while the mesh has at
    /// least 1500 free DOFs); for a quadratic model of a mesh file, the same file at order 1.
    /// Newton then finishes on this mesh: the same equilibrium in fewer fine iterations.
    /// Default true.
    pub coarse_start: Option<bool>,
    /// The Newton step's tangent: `"shifted"` (default: the exact tangent with a diagonal
    /// shift when indefinite), `"hybrid"` (the exact tangent where it is positive definite,
    /// the projected one where it is not) or `"projected"` (projected Newton, the exact
    /// tangent only after a full step). The
    /// first two keep every line-search trial inside the valid states. See
    /// [`crate::statics::TangentMode`].
    pub tangent: Option<crate::statics::TangentMode>,
    /// What a boundary run does with equilibria in which the body passes through itself
    /// (the model has no contact forces): `"flag"` (default) keeps them and marks them,
    /// `"exclude"` leaves them out of the workspace. See [`SelfContactMode`].
    pub self_contact: Option<SelfContactMode>,
}

/// `[solver] self_contact`: what becomes of an equilibrium whose deformed body passes through
/// itself, or whose tip has entered the body ([`crate::mesh::contact`]). The model has no
/// contact forces, so such an equilibrium is unphysical.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SelfContactMode {
    /// Keep it in the workspace and mark it (`self_contact` = 1 in `boundary.csv`).
    #[default]
    Flag,
    /// Leave it out of the workspace: a boundary row whose solution self-intersects is
    /// labelled `excluded` (kept for diagnosis, but neither a boundary point, nor a competitor
    /// in the certificate, nor a start for other rows, nor part of the surface); seeds that
    /// self-intersect are dropped, and the forward method marks such points `excluded`.
    Exclude,
}

/// `[rays] seeds`: how the seeds of a sweep are placed in the input box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SeedKind {
    /// A `seed_nd^n_u` grid, its vertices included ([`RaysSpec::seed_nd`]).
    #[default]
    Grid,
    /// The first `seed_count` points of the Owen-scrambled Sobol sequence of seed 0, plus the
    /// all-minimum corner and the n_u corners with one input at its maximum and the others at
    /// their minimum ([`RaysSpec::seed_count`]): a budget that grows linearly, not
    /// exponentially, with the number of actuators.
    Sobol,
}

/// `[rays]`: the radiating points of the boundary sweep (Algorithm 1).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RaysSpec {
    /// Centre c of the sphere of radiating points (m). Default: the effector's equilibrium at
    /// the middle of the tension box, a point inside the workspace (where there is none, as
    /// past a pressure maximum, at the highest inputs reached on the way there).
    pub center: Option<[f64; 3]>,
    /// Radius of the sphere (m); every radiating point must lie outside the reachable set.
    /// Default: twice the diagonal of the mesh's bounding box.
    pub radius: Option<f64>,
    /// Rays per great circle (θ_z steps over 2π). Default 72 (the paper).
    #[serde(default = "default_n_z")]
    pub n_z: usize,
    /// Great circles (θ_x steps over π). Default 12 (the paper).
    #[serde(default = "default_n_x")]
    pub n_x: usize,
    /// r: consecutive boundary points farther apart than this (m) trigger gap filling.
    /// Default: 3π d / n_z with d the bounding-box diagonal of the sweep's boundary points
    /// (three ray steps on a sphere the size of the workspace).
    pub gap_threshold: Option<f64>,
    /// n_s: gap-filling points placed between two distant boundary points. Default 5.
    #[serde(default = "default_gap_samples")]
    pub gap_samples: usize,
    /// A gap point closer than this to its target (m) lies inside the workspace and is labelled
    /// `interior`. Default: 1e-3 times the gap threshold.
    pub interior_tol: Option<f64>,
    /// Seeds: equilibria on an `seed_nd^n_u` grid over the tension box (its vertices
    /// included), solved before the sweep; a ray whose solution a seed beats is solved again
    /// from that seed. 0 turns seeding off. Default: the largest grid with at most one point
    /// per 100 rays, at least 2 (the vertices): about a tenth of the sweep's cost.
    pub seed_nd: Option<usize>,
    /// Where the seeds sit: `"grid"` (default, the `seed_nd` grid) or `"sobol"` (Sobol points
    /// and n_u + 1 corners, [`SeedKind::Sobol`]).
    pub seeds: Option<SeedKind>,
    /// With `seeds = "sobol"`: Sobol points among the seeds (besides the n_u + 1 corners).
    /// Default: the number of points of the default seed grid, at least 2 n_u + 1 and at most
    /// 256 ([`crate::workspace::seeds::default_seed_count`]).
    pub seed_count: Option<usize>,
    /// After the sweep and after gap filling, solve again every point whose target is closer
    /// to another point found (or a seed) than to its own solution, in rounds until none
    /// improves. Default true.
    #[serde(default = "default_neighbour_pass")]
    pub neighbour_pass: bool,
    /// The reduced solver ends a ray when its next Newton step would move the tip by at most
    /// this (m), besides its gradient test ([`ReducedSettings::xtol`](crate::nlp::reduced::ReducedSettings::xtol)).
    /// Default 1e-7; 0 leaves the gradient test alone.
    pub point_tol: Option<f64>,
    /// When the model is its own mirror image about x = 0 or y = 0 (the generated trunks are,
    /// about y = 0, with tendons swapped; see [`crate::fem::symmetry`]) and the sphere's centre
    /// lies on that plane, a ray whose target is the mirror image of an earlier ray's gets
    /// that ray's solution mirrored instead of a solve of its own (and so does a gap that
    /// mirrors an earlier gap). The neighbour pass and the certificate treat the copies as
    /// any other point. Default true; false solves every ray.
    #[serde(default = "default_mirror")]
    pub mirror: bool,
}

fn default_neighbour_pass() -> bool {
    true
}

fn default_mirror() -> bool {
    true
}

fn default_n_z() -> usize {
    72
}
fn default_n_x() -> usize {
    12
}
fn default_gap_samples() -> usize {
    5
}

impl Default for RaysSpec {
    fn default() -> Self {
        RaysSpec {
            center: None,
            radius: None,
            n_z: default_n_z(),
            n_x: default_n_x(),
            gap_threshold: None,
            gap_samples: default_gap_samples(),
            interior_tol: None,
            seed_nd: None,
            seeds: None,
            seed_count: None,
            neighbour_pass: default_neighbour_pass(),
            point_tol: None,
            mirror: default_mirror(),
        }
    }
}

/// The whole scenario file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Free text.
    pub description: Option<String>,
    /// `[mesh]`.
    pub mesh: MeshSpec,
    /// `[material]`.
    pub material: MaterialSpec,
    /// `[loads]`.
    #[serde(default)]
    pub loads: LoadsSpec,
    /// `[fixed]`; default for generators: the z = 0 face (trunk) or the x = 0 face (beam).
    pub fixed: Option<FixedSpec>,
    /// `[[support]]`: partial supports, beside `[fixed]`.
    #[serde(default)]
    pub support: Vec<SupportSpec>,
    /// `[effector]`.
    #[serde(default)]
    pub effector: EffectorSpec,
    /// `[[tendon]]`.
    #[serde(default)]
    pub tendon: Vec<TendonSpec>,
    /// `[[cavity]]`: actuators after the tendons, in file order.
    #[serde(default)]
    pub cavity: Vec<CavitySpec>,
    /// `[solver]`.
    #[serde(default)]
    pub solver: SolverSpec,
    /// `[rays]`.
    #[serde(default)]
    pub rays: RaysSpec,
}
