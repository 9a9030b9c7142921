//! Scenario files (TOML): the robot, its material, supports, loads, tendons and effector.
//!
//! Every key, its unit and its default is documented on the struct fields below and in the
//! README. Unknown keys are errors; every error names the file, the line and column and the key.
//! SI units throughout (m, N, Pa, kg/m³, m/s²); angles in degrees where the key says `_deg`.

use crate::actuation::{Tendon, TendonPoint};
use crate::error::{Error, Location, Result};
use crate::fem::material::{Material, MaterialModel};
use crate::fem::model::{ModelParts, PointLoad};
use crate::mesh::generate::{self, TrunkParams};
use crate::mesh::locate::{PointLocator, SpreadPoint};
use crate::mesh::{MeshReport, Order, RawMesh, TetMesh, refine};
use crate::statics::Model;
use nalgebra::Vector3;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Most tetrahedra a `[mesh]` generator may produce (`18 rings² layers` for the trunk,
/// `6 nx ny nz` for the beam). Checked before anything is generated, so a typo such as
/// `layers = 44000` is an error naming the key instead of an allocation of gigabytes. A million
/// tetrahedra is far beyond what a static solve on one machine handles comfortably (the largest
/// benchmark mesh has 14 580).
pub const MAX_GENERATED_TETS: usize = 1_000_000;

/// Most radiating points of a sweep, `n_z × n_x` (the paper uses 864).
pub const MAX_RAYS: usize = 1_000_000;

/// Most seeds of a sweep, `seed_nd^n_u` (each keeps an equilibrium in memory).
pub const MAX_SEEDS: usize = 100_000;
/// Most gap-filling points per gap, `gap_samples`.
pub const MAX_GAP_SAMPLES: usize = 10_000;
/// Most levels of `[mesh] refine` (each multiplies the elements by 8).
pub const MAX_REFINE: usize = crate::mesh::refine::MAX_LEVELS;

/// `[mesh]`: a built-in generator or a file.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// `"trunk"` or `"beam"`; omit when `file` is given.
    pub generator: Option<String>,
    /// Mesh file (`.msh` Gmsh 2.2/4.1, `.vtk` legacy), relative to the scenario file.
    pub file: Option<PathBuf>,
    /// Factor applied to the file's coordinates to get metres (SOFA meshes are in mm: 0.001).
    /// Default 1.
    pub scale: Option<f64>,
    /// trunk: length along +z (m). Default 0.195.
    pub length: Option<f64>,
    /// trunk: radius at z = 0 (m). Default 0.013.
    pub base_radius: Option<f64>,
    /// trunk: radius at z = length (m). Default 0.005.
    pub tip_radius: Option<f64>,
    /// trunk: element layers along z. Default 33.
    pub layers: Option<usize>,
    /// trunk: node rings per cross-section. Default 2.
    pub rings: Option<usize>,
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
}

/// `[material]`.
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
}

fn default_model() -> MaterialModel {
    MaterialModel::NeoHookean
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

/// `[rays]`: the radiating points of the boundary sweep (Algorithm 1).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RaysSpec {
    /// Centre c of the sphere of radiating points (m). Default: the effector's equilibrium at
    /// the middle of the tension box, a point inside the workspace.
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
    /// `[effector]`.
    #[serde(default)]
    pub effector: EffectorSpec,
    /// `[[tendon]]`.
    #[serde(default)]
    pub tendon: Vec<TendonSpec>,
    /// `[solver]`.
    #[serde(default)]
    pub solver: SolverSpec,
    /// `[rays]`.
    #[serde(default)]
    pub rays: RaysSpec,
}

/// A loaded scenario: the parsed file plus its source for error locations.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Parsed content.
    pub spec: ScenarioFile,
    /// The file (None when parsed from a string).
    pub path: Option<PathBuf>,
    source: String,
}

/// One step of a key path (`tendon[1].route.z_end`).
#[derive(Debug, Clone, Copy)]
pub enum Key<'a> {
    /// Table key.
    Name(&'a str),
    /// Array index.
    Index(usize),
}

impl Scenario {
    /// Read and parse `path`.
    pub fn load(path: &Path) -> Result<Scenario> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let source = String::from_utf8(bytes).map_err(|e| {
            let at = e.utf8_error().valid_up_to();
            let valid = std::str::from_utf8(&e.as_bytes()[..at]).unwrap_or_default();
            let (line, col) = line_col(valid, at);
            Error::Scenario {
                location: Location::new(Some(path.to_path_buf()), Some(line), Some(col)),
                field: String::new(),
                message: format!(
                    "not UTF-8 text (invalid byte at offset {at}): save the file as UTF-8"
                ),
            }
        })?;
        Self::parse(&source, Some(path))
    }

    /// Parse TOML text; `path` is used for error messages and relative mesh paths.
    pub fn parse(source: &str, path: Option<&Path>) -> Result<Scenario> {
        let spec: ScenarioFile = toml::from_str(source).map_err(|e| {
            let (line, col) = e
                .span()
                .map(|s| line_col(source, s.start))
                .map_or((None, None), |(l, c)| (Some(l), Some(c)));
            // Without its input attached, toml's Display ends with "in `a.b`": the key path.
            let mut bare = e.clone();
            bare.set_input(None);
            let text = bare.to_string();
            let field = text
                .lines()
                .rev()
                .find_map(|l| l.strip_prefix("in `").and_then(|r| r.strip_suffix('`')))
                .unwrap_or_default()
                .to_string();
            let mut message = e.message().trim().to_string();
            // toml names neither the key nor the table of a duplicate; its span covers the key.
            let snippet = e
                .span()
                .and_then(|s| source.get(s))
                .map(str::trim)
                .filter(|t| !t.is_empty() && t.len() <= 80 && !t.contains('\n'));
            if let Some(k) = snippet.filter(|_| message.starts_with("duplicate")) {
                message = format!("{message} `{k}`: give each key (and table) once; remove one");
            }
            Error::Scenario {
                location: Location::new(path.map(Path::to_path_buf), line, col),
                field,
                message,
            }
        })?;
        let sc = Scenario {
            spec,
            path: path.map(Path::to_path_buf),
            source: source.to_string(),
        };
        sc.validate()?;
        Ok(sc)
    }

    /// The scenario's source text (for hashing and reports).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// An error at the key `path` (dotted name and its line/column in the file).
    pub fn error_at(&self, path: &[Key<'_>], message: impl Into<String>) -> Error {
        let (line, column) = self
            .locate_key(path)
            .map_or((None, None), |(l, c)| (Some(l), Some(c)));
        Error::Scenario {
            location: Location::new(self.path.clone(), line, column),
            field: key_name(path),
            message: message.into(),
        }
    }

    /// Place a scenario error raised without a location (by a later stage that only knows the
    /// dotted key, e.g. `rays.radius` from the sweep set-up) at that key in this file. Every
    /// other error is returned unchanged.
    pub fn locate(&self, e: Error) -> Error {
        match e {
            Error::Scenario {
                location,
                field,
                message,
            } if location.file.is_none() && location.line.is_none() => {
                let mut keys = Vec::new();
                for part in field.split('.') {
                    let mut it = part.split('[');
                    keys.push(Key::Name(it.next().unwrap_or_default()));
                    keys.extend(
                        it.filter_map(|i| i.strip_suffix(']')?.parse().ok())
                            .map(Key::Index),
                    );
                }
                let mut located = self.error_at(&keys, message);
                if let Error::Scenario { field: f, .. } = &mut located {
                    *f = field;
                }
                located
            }
            other => other,
        }
    }

    /// Tetrahedra the `[mesh]` generator would produce, after `refine` (None for a mesh file,
    /// `usize::MAX` when the count overflows). Known before anything is generated; see
    /// [`MAX_GENERATED_TETS`].
    pub fn generated_tets(&self) -> Option<usize> {
        let factor = 8usize.pow(self.refine() as u32);
        self.unrefined_generated_tets()
            .map(|n| n.saturating_mul(factor))
    }

    /// Levels of uniform refinement from `[mesh] refine` (default 0).
    pub fn refine(&self) -> usize {
        self.spec
            .mesh
            .refine
            .map_or(0, |r| r.clamp(0, MAX_REFINE as i64) as usize)
    }

    /// The error for a mesh of `n` tetrahedra that `refine` would take past
    /// [`MAX_GENERATED_TETS`].
    fn refine_too_large(&self, n: usize) -> Error {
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

    fn unrefined_generated_tets(&self) -> Option<usize> {
        let m = &self.spec.mesh;
        match m.generator.as_deref()? {
            "trunk" => {
                let p = self.trunk_params()?;
                Some(
                    18usize
                        .checked_mul(p.rings)
                        .and_then(|v| v.checked_mul(p.rings))
                        .and_then(|v| v.checked_mul(p.layers))
                        .unwrap_or(usize::MAX),
                )
            }
            "beam" => Some(m.cells.map_or(0, |c| {
                c.iter()
                    .try_fold(6usize, |acc, &n| acc.checked_mul(n))
                    .unwrap_or(usize::MAX)
            })),
            _ => None,
        }
    }

    fn locate_key(&self, path: &[Key<'_>]) -> Option<(usize, usize)> {
        use toml::de::{DeTable, DeValue};
        let doc = DeTable::parse(&self.source).ok()?;
        let mut best = None;
        let mut table = doc.get_ref();
        let mut value: Option<&toml::Spanned<DeValue<'_>>> = None;
        for k in path {
            match k {
                Key::Name(n) => {
                    let t = match value {
                        None => table,
                        Some(v) => match v.get_ref() {
                            DeValue::Table(t) => t,
                            _ => break,
                        },
                    };
                    let Some((key, v)) = t.get_key_value(*n) else {
                        break;
                    };
                    best = Some(key.span().start);
                    value = Some(v);
                    let _ = &mut table;
                }
                Key::Index(i) => {
                    let Some(v) = value else { break };
                    let DeValue::Array(a) = v.get_ref() else {
                        break;
                    };
                    let Some(item) = a.get(*i) else { break };
                    best = Some(item.span().start);
                    value = Some(item);
                }
            }
        }
        best.map(|b| line_col(&self.source, b))
    }

    fn validate(&self) -> Result<()> {
        use Key::*;
        let s = &self.spec;
        let m = &s.material;
        if let Err(msg) = Material::try_new(m.model, m.young, m.poisson, m.density) {
            // Point at the key the message is about.
            let field = ["young", "poisson", "density"]
                .into_iter()
                .find(|f| msg.contains(f))
                .unwrap_or("model");
            return Err(self.error_at(&[Name("material"), Name(field)], msg));
        }
        let mesh = &s.mesh;
        if let Some(o) = mesh.order.filter(|&o| Order::from_degree(o).is_none()) {
            return Err(self.error_at(
                &[Name("mesh"), Name("order")],
                format!(
                    "element order must be 1 (linear 4-node tetrahedra) or 2 (quadratic 10-node \
                     tetrahedra), got {o}"
                ),
            ));
        }
        if let Some(r) = mesh.refine.filter(|r| !(0..=MAX_REFINE as i64).contains(r)) {
            return Err(self.error_at(
                &[Name("mesh"), Name("refine")],
                format!(
                    "levels of refinement must be an integer 0..={MAX_REFINE} (each level \
                     multiplies the elements by 8), got {r}"
                ),
            ));
        }
        match (&mesh.generator, &mesh.file) {
            (Some(_), Some(_)) => {
                return Err(self.error_at(
                    &[Name("mesh"), Name("file")],
                    "give either `generator` or `file`, not both",
                ));
            }
            (None, None) => {
                return Err(self.error_at(
                    &[Name("mesh")],
                    "give `generator = \"trunk\"` or `\"beam\"`, or `file = \"...\"`",
                ));
            }
            (Some(g), None) => {
                let trunk_keys = [
                    ("length", mesh.length.is_some()),
                    ("base_radius", mesh.base_radius.is_some()),
                    ("tip_radius", mesh.tip_radius.is_some()),
                    ("layers", mesh.layers.is_some()),
                    ("rings", mesh.rings.is_some()),
                ];
                let beam_keys = [
                    ("size", mesh.size.is_some()),
                    ("cells", mesh.cells.is_some()),
                ];
                let (other, name) = match g.as_str() {
                    "trunk" => (&beam_keys[..], "beam"),
                    "beam" => (&trunk_keys[..], "trunk"),
                    _ => {
                        return Err(self.error_at(
                            &[Name("mesh"), Name("generator")],
                            format!("unknown generator `{g}`: use \"trunk\" or \"beam\""),
                        ));
                    }
                };
                if let Some((k, _)) = other.iter().find(|(_, set)| *set) {
                    return Err(self.error_at(
                        &[Name("mesh"), Name(k)],
                        format!("`{k}` belongs to generator \"{name}\", not \"{g}\""),
                    ));
                }
                if mesh.scale.is_some() {
                    return Err(self.error_at(
                        &[Name("mesh"), Name("scale")],
                        "`scale` applies to mesh files only",
                    ));
                }
                if g == "beam" && (mesh.size.is_none() || mesh.cells.is_none()) {
                    return Err(self.error_at(
                        &[Name("mesh")],
                        "generator \"beam\" needs `size = [Lx, Ly, Lz]` and `cells = [nx, ny, nz]`",
                    ));
                }
                let n = self.unrefined_generated_tets().unwrap_or_default();
                if n <= MAX_GENERATED_TETS
                    && self.generated_tets().unwrap_or_default() > MAX_GENERATED_TETS
                {
                    return Err(self.refine_too_large(n));
                }
                if n > MAX_GENERATED_TETS {
                    let (key, what) = if g == "beam" {
                        ("cells", "6 nx ny nz")
                    } else if mesh.layers.is_some() {
                        ("layers", "18 rings² layers")
                    } else {
                        ("rings", "18 rings² layers")
                    };
                    let shown = if n == usize::MAX {
                        "too many".to_string()
                    } else {
                        n.to_string()
                    };
                    return Err(self.error_at(
                        &[Name("mesh"), Name(key)],
                        format!(
                            "would generate {shown} tetrahedra ({what}), more than the limit of \
                             {MAX_GENERATED_TETS}; reduce `{key}`"
                        ),
                    ));
                }
            }
            (None, Some(_)) => {
                if let Some(scale) = mesh.scale.filter(|s| !(s.is_finite() && *s > 0.0)) {
                    return Err(self.error_at(
                        &[Name("mesh"), Name("scale")],
                        format!("must be a positive number, got {scale}"),
                    ));
                }
                for (k, set) in [
                    ("length", mesh.length.is_some()),
                    ("base_radius", mesh.base_radius.is_some()),
                    ("tip_radius", mesh.tip_radius.is_some()),
                    ("layers", mesh.layers.is_some()),
                    ("rings", mesh.rings.is_some()),
                    ("size", mesh.size.is_some()),
                    ("cells", mesh.cells.is_some()),
                ] {
                    if set {
                        return Err(self.error_at(
                            &[Name("mesh"), Name(k)],
                            format!(
                                "`{k}` is a generator parameter; it has no meaning with `file`"
                            ),
                        ));
                    }
                }
            }
        }
        if s.fixed.is_none() && mesh.file.is_some() {
            // Reported at `mesh.file`, the reason the table is required.
            let mut e = self.error_at(&[Name("mesh"), Name("file")], "missing table [fixed]: a mesh file has no default support; give `box = [[xmin, ymin, zmin], [xmax, ymax, zmax]]` around the nodes to fix");
            if let Error::Scenario { field, .. } = &mut e {
                *field = "fixed".into();
            }
            return Err(e);
        }
        if let Some(f) = &s.fixed {
            let [lo, hi] = f.bbox;
            if lo.iter().chain(&hi).any(|v| !v.is_finite()) || (0..3).any(|i| lo[i] > hi[i]) {
                return Err(self.error_at(
                    &[Name("fixed"), Name("box")],
                    "must be [[xmin, ymin, zmin], [xmax, ymax, zmax]] with finite min <= max",
                ));
            }
        }
        if s.loads.gravity.iter().any(|v| !v.is_finite()) {
            return Err(self.error_at(&[Name("loads"), Name("gravity")], "must be finite"));
        }
        for (i, p) in s.loads.point.iter().enumerate() {
            if p.at.iter().chain(&p.force).any(|v| !v.is_finite()) {
                return Err(self.error_at(
                    &[Name("loads"), Name("point"), Index(i)],
                    "`at` and `force` must be finite",
                ));
            }
        }
        if s.effector
            .point
            .is_some_and(|p| p.iter().any(|v| !v.is_finite()))
        {
            return Err(self.error_at(&[Name("effector"), Name("point")], "must be finite"));
        }
        if let Some(r) = s.solver.rtol.filter(|r| !(*r > 0.0 && *r < 1.0)) {
            return Err(self.error_at(
                &[Name("solver"), Name("rtol")],
                format!("must be in (0, 1), got {r}"),
            ));
        }
        if s.solver.max_iterations == Some(0) {
            return Err(self.error_at(
                &[Name("solver"), Name("max_iterations")],
                "must be at least 1",
            ));
        }
        let r = &s.rays;
        if r.center.is_some_and(|c| c.iter().any(|v| !v.is_finite())) {
            return Err(self.error_at(&[Name("rays"), Name("center")], "must be finite"));
        }
        for (k, v) in [
            ("radius", r.radius),
            ("gap_threshold", r.gap_threshold),
            ("interior_tol", r.interior_tol),
        ] {
            if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(self.error_at(
                    &[Name("rays"), Name(k)],
                    format!("must be a positive length in m, got {v}"),
                ));
            }
        }
        if let Some(v) = r.point_tol.filter(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(self.error_at(
                &[Name("rays"), Name("point_tol")],
                format!("must be a length >= 0 m (0 turns the test off), got {v}"),
            ));
        }
        if r.n_z < 2 {
            return Err(self.error_at(
                &[Name("rays"), Name("n_z")],
                format!("needs at least 2 rays per circle, got {}", r.n_z),
            ));
        }
        if r.n_x < 1 {
            return Err(self.error_at(&[Name("rays"), Name("n_x")], "needs at least 1 circle"));
        }
        if r.n_z.checked_mul(r.n_x).is_none_or(|n| n > MAX_RAYS) {
            return Err(self.error_at(
                &[Name("rays"), Name("n_z")],
                format!(
                    "n_z = {} and n_x = {} give more than {MAX_RAYS} rays; reduce them",
                    r.n_z, r.n_x
                ),
            ));
        }
        if r.gap_samples > MAX_GAP_SAMPLES {
            return Err(self.error_at(
                &[Name("rays"), Name("gap_samples")],
                format!(
                    "must be at most {MAX_GAP_SAMPLES} points per gap, got {}",
                    r.gap_samples
                ),
            ));
        }
        if let Some(n_d) = r.seed_nd {
            let points = n_d.checked_pow(s.tendon.len() as u32);
            if n_d == 1 || points.is_none_or(|n| n > MAX_SEEDS) {
                return Err(self.error_at(
                    &[Name("rays"), Name("seed_nd")],
                    format!(
                        "must be 0 (no seeds) or at least 2 (both tension bounds) with seed_nd^{} at most {MAX_SEEDS} seeds, got {n_d}",
                        s.tendon.len()
                    ),
                ));
            }
        }
        for (i, t) in s.tendon.iter().enumerate() {
            let at = |k: &'static str| [Name("tendon"), Index(i), Name(k)];
            if !(t.min_tension.is_finite() && t.min_tension >= 0.0) {
                return Err(self.error_at(
                    &at("min_tension"),
                    format!("must be a finite tension >= 0 N, got {}", t.min_tension),
                ));
            }
            if !(t.max_tension.is_finite() && t.max_tension >= t.min_tension) {
                return Err(self.error_at(
                    &at("max_tension"),
                    format!(
                        "must be finite and >= min_tension ({} N), got {}",
                        t.min_tension, t.max_tension
                    ),
                ));
            }
            match (&t.points, &t.route) {
                (Some(_), Some(_)) => {
                    return Err(
                        self.error_at(&at("route"), "give either `points` or `route`, not both")
                    );
                }
                (None, None) => {
                    return Err(self.error_at(
                        &[Name("tendon"), Index(i)],
                        "give `points = [[x, y, z], ...]` or `route = { ... }`",
                    ));
                }
                (Some(p), None) => {
                    if p.len() < 2 {
                        return Err(self.error_at(
                            &at("points"),
                            "needs an anchor and at least one guide point",
                        ));
                    }
                    if p.iter().flatten().any(|v| !v.is_finite()) {
                        return Err(self.error_at(&at("points"), "coordinates must be finite"));
                    }
                }
                (None, Some(r)) => {
                    let rk = |k: &'static str| [Name("tendon"), Index(i), Name("route"), Name(k)];
                    for (k, v) in [
                        ("angle_deg", r.angle_deg),
                        ("base_radius", r.base_radius),
                        ("tip_radius", r.tip_radius),
                        ("z_start", r.z_start),
                        ("z_end", r.z_end),
                    ] {
                        if !v.is_finite() {
                            return Err(self.error_at(&rk(k), "must be finite"));
                        }
                    }
                    if !(r.guide_radius.is_finite() && r.guide_radius >= 0.0) {
                        return Err(self.error_at(
                            &rk("guide_radius"),
                            format!("must be finite and >= 0, got {}", r.guide_radius),
                        ));
                    }
                    if r.base_radius < 0.0 || r.tip_radius < 0.0 {
                        return Err(self.error_at(&rk("base_radius"), "radii must be >= 0"));
                    }
                    if r.z_end <= r.z_start {
                        return Err(self.error_at(
                            &rk("z_end"),
                            format!("must be greater than z_start ({})", r.z_start),
                        ));
                    }
                    if r.guides == 0 || r.guides > 10_000 {
                        return Err(self.error_at(
                            &rk("guides"),
                            format!("must be between 1 and 10000, got {}", r.guides),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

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

    /// Build (or read) and validate the mesh.
    pub fn build_mesh(&self) -> Result<(TetMesh, MeshReport)> {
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
            let raw = read_mesh_file(&path)?;
            let (mesh, report) = TetMesh::try_new(raw, m.scale.unwrap_or(1.0), Some(&path))?;
            // A quadratic file is refined with its mid-edge nodes (they become corners), so
            // `order = 1` afterwards keeps the file's geometry at the new corners.
            let mesh = self.refined(mesh, Some(&path), |_, _, mid| mid)?;
            let mesh = match self.order() {
                Order::Linear => mesh.linear(),
                Order::Quadratic => mesh.elevate(|_, _, mid| mid),
            };
            return Ok((mesh, report));
        }
        let raw: RawMesh = match m.generator.as_deref() {
            Some("trunk") => generate::trunk(&self.trunk_params().expect("trunk"))
                .map_err(|e| self.error_at(&[Name("mesh")], e))?,
            Some("beam") => generate::beam(m.size.expect("validated"), m.cells.expect("validated"))
                .map_err(|e| self.error_at(&[Name("mesh")], e))?,
            _ => unreachable!("validated"),
        };
        let (mesh, report) = TetMesh::try_new(raw, 1.0, None)?;
        // New nodes (of refinement, then of elevation) on the trunk's lateral surface go onto
        // the true cone; every other one stays at its edge's midpoint.
        let trunk = self.trunk_params();
        let place = |a: &Vector3<f64>, b: &Vector3<f64>, mid: Vector3<f64>| match &trunk {
            Some(p) => p.surface_place(a, b, mid),
            None => mid,
        };
        let mesh = self.refined(mesh, None, place)?;
        let mesh = match self.order() {
            Order::Linear => mesh,
            Order::Quadratic => mesh.elevate(place),
        };
        Ok((mesh, report))
    }

    /// `mesh` after the `[mesh] refine` levels, new nodes of a linear mesh placed by `place`.
    /// Errors at `mesh.refine` when the result would exceed [`MAX_GENERATED_TETS`]; refinement
    /// errors (a child of zero or negative volume) name the file and the level.
    fn refined(
        &self,
        mut mesh: TetMesh,
        file: Option<&Path>,
        place: impl Fn(&Vector3<f64>, &Vector3<f64>, Vector3<f64>) -> Vector3<f64>,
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
            mesh = refine::refine_with(&mesh, &place).map_err(|e| match e {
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
        }
        Ok(mesh)
    }

    /// The element order from `[mesh] order` (default quadratic).
    pub fn order(&self) -> Order {
        self.spec
            .mesh
            .order
            .and_then(Order::from_degree)
            .unwrap_or(Order::Quadratic)
    }

    /// The material.
    pub fn material(&self) -> Material {
        let m = &self.spec.material;
        Material::try_new(m.model, m.young, m.poisson, m.density).expect("validated at parse")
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

    /// Build the static model (mesh, supports, loads, tendons, effector).
    pub fn build_model(&self) -> Result<(Model, MeshReport)> {
        use Key::*;
        let (mesh, report) = self.build_mesh()?;
        let (lo, hi) = mesh.bounding_box();
        let size = (hi - lo).norm();
        let tol = 1e-9 * size;
        let bbox = match &self.spec.fixed {
            Some(f) => f.bbox,
            None => match self.spec.mesh.generator.as_deref() {
                Some("beam") => [
                    [lo.x - tol, lo.y - tol, lo.z - tol],
                    [lo.x + tol, hi.y + tol, hi.z + tol],
                ],
                _ => [
                    [lo.x - tol, lo.y - tol, lo.z - tol],
                    [hi.x + tol, hi.y + tol, lo.z + tol],
                ],
            },
        };
        let fixed: Vec<bool> = mesh
            .nodes
            .iter()
            .map(|p| (0..3).all(|i| p[i] >= bbox[0][i] - tol && p[i] <= bbox[1][i] + tol))
            .collect();
        let n_fixed = fixed.iter().filter(|&&f| f).count();
        if n_fixed == 0 {
            return Err(self.error_at(&[Name("fixed"), Name("box")], format!(
                "no mesh node lies in the box; the mesh spans [{:.6}, {:.6}, {:.6}] to [{:.6}, {:.6}, {:.6}] m",
                lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
            )));
        }
        if n_fixed == mesh.n_nodes() {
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
        let mut tendons = Vec::new();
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
            tendons.push(Tendon {
                name: t.name.clone().unwrap_or_else(|| format!("t{}", i + 1)),
                points,
                min_tension: t.min_tension,
                max_tension: t.max_tension,
            });
        }
        let parts = ModelParts {
            mesh,
            material: self.material(),
            fixed,
            gravity: Vector3::from(self.spec.loads.gravity),
            point_loads,
            tendons,
            effector,
        };
        let mut model = Model::try_new(parts)?;
        if self.spec.solver.coarse_start != Some(false)
            && model.n_free >= COARSE_START_MIN_DOFS
            && let Some(coarse) = self.coarse_scenario()
        {
            // A coarse level is only a faster start: without one, solves start from rest.
            match coarse.build_model() {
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
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .as_deref()
    {
        Some("msh") => crate::mesh::gmsh::read_msh(&bytes, Some(path)),
        Some("vtk") => crate::mesh::vtk::read_vtk(&bytes, Some(path)),
        _ => Err(Error::mesh_parse(
            Some(path.to_path_buf()),
            None,
            "unknown mesh format: use a .msh (Gmsh 2.2 or 4.1) or .vtk (legacy) file",
        )),
    }
}

fn key_name(path: &[Key<'_>]) -> String {
    let mut s = String::new();
    for k in path {
        match k {
            Key::Name(n) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(n);
            }
            Key::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    if s.is_empty() {
        s.push_str("(top level)");
    }
    s
}

/// 1-based line and column of byte offset `pos`.
fn line_col(src: &str, pos: usize) -> (usize, usize) {
    let mut pos = pos.min(src.len());
    // A span from the TOML parser may in principle end inside a multi-byte character.
    while !src.is_char_boundary(pos) {
        pos -= 1;
    }
    let before = &src[..pos];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}
