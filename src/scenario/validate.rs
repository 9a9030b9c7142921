//! The checks of a parsed scenario file, run by [`Scenario::parse`] before anything is built:
//! every value finite and in range, no key that contradicts another, a generated mesh within
//! [`MAX_GENERATED_TETS`]. The first failing check is the error, at the key it is about.

use super::{
    Key, MAX_GAP_SAMPLES, MAX_GENERATED_TETS, MAX_RAYS, MAX_REFINE, MAX_SEED_COUNT, MAX_SEEDS,
    Scenario,
};
use crate::error::{Error, Result};
use crate::fem::material::Material;
use crate::mesh::Order;

impl Scenario {
    /// Tetrahedra the `[mesh]` generator would produce, after `refine` (None for a mesh file,
    /// `usize::MAX` when the count overflows). Known before anything is generated; see
    /// [`MAX_GENERATED_TETS`].
    pub fn generated_tets(&self) -> Option<usize> {
        let factor = 8usize.pow(self.refine() as u32);
        self.unrefined_generated_tets()
            .map(|n| n.saturating_mul(factor))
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
            "chambered-trunk" => {
                let p = self.chambered_trunk_params()?;
                p.validate().ok()?;
                Some(p.n_tets())
            }
            "beam" => Some(m.cells.map_or(0, |c| {
                c.iter()
                    .try_fold(6usize, |acc, &n| acc.checked_mul(n))
                    .unwrap_or(usize::MAX)
            })),
            _ => None,
        }
    }

    /// Check the parsed file, table by table in this order: `[material]` (with its regions),
    /// `[mesh]`, `[fixed]`, `[loads]`, `[effector]`, `[solver]`, `[rays]`, `[[tendon]]`,
    /// `[[cavity]]`. Returns the first error.
    pub(super) fn validate(&self) -> Result<()> {
        self.validate_material()?;
        self.validate_mesh()?;
        self.validate_fixed()?;
        self.validate_loads()?;
        self.validate_effector()?;
        self.validate_solver()?;
        self.validate_rays()?;
        self.validate_tendons()?;
        self.validate_cavities()
    }

    /// `[[cavity]]`: either a finite point or a surface group, and finite pressure bounds with
    /// min <= max.
    fn validate_cavities(&self) -> Result<()> {
        use Key::*;
        for (i, c) in self.spec.cavity.iter().enumerate() {
            let at = |k: &'static str| [Name("cavity"), Index(i), Name(k)];
            match (&c.inside, &c.surface) {
                (Some(_), Some(_)) => {
                    return Err(self.error_at(
                        &at("surface"),
                        "give either `inside` or `surface`, not both",
                    ));
                }
                (None, None) => {
                    return Err(self.error_at(
                        &[Name("cavity"), Index(i)],
                        "give `inside = [x, y, z]` (a point in the hollow) or `surface = \"name\"` \
                         (a physical surface of a Gmsh mesh file, by name or tag)",
                    ));
                }
                (Some(p), None) => {
                    if p.iter().any(|v| !v.is_finite()) {
                        return Err(
                            self.error_at(&at("inside"), "must be three finite coordinates (m)")
                        );
                    }
                }
                (None, Some(g)) => self.validate_group(g, &at("surface"))?,
            }
            if !c.min_pressure.is_finite() {
                return Err(self.error_at(
                    &at("min_pressure"),
                    format!("must be a finite pressure (Pa), got {}", c.min_pressure),
                ));
            }
            if !(c.max_pressure.is_finite() && c.max_pressure >= c.min_pressure) {
                return Err(self.error_at(
                    &at("max_pressure"),
                    format!(
                        "must be finite and >= min_pressure ({} Pa), got {}",
                        c.min_pressure, c.max_pressure
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `[material]`: the material law accepts the constants; each `[[material.region]]` has
    /// exactly one of `box` and `volume`, a valid one, and at least one material key, and its
    /// material (the keys it leaves out taken from `[material]`) is accepted too.
    fn validate_material(&self) -> Result<()> {
        use Key::*;
        let s = &self.spec;
        let m = &s.material;
        // Point at the key a material's message is about.
        let field_of = |msg: &str| {
            ["young", "poisson", "density"]
                .into_iter()
                .find(|f| msg.contains(f))
                .unwrap_or("model")
        };
        if let Err(msg) = Material::try_new(m.model, m.young, m.poisson, m.density) {
            return Err(self.error_at(&[Name("material"), Name(field_of(&msg))], msg));
        }
        if let Some(f) = &m.fibres {
            self.validate_fibres(f, &[Name("material"), Name("fibres")])?;
        }
        for (i, r) in m.region.iter().enumerate() {
            let at = |k: &'static str| [Name("material"), Name("region"), Index(i), Name(k)];
            let whole = [Name("material"), Name("region"), Index(i)];
            if r.model.is_none()
                && r.young.is_none()
                && r.poisson.is_none()
                && r.density.is_none()
                && r.fibres.is_none()
            {
                return Err(self.error_at(
                    &whole,
                    "gives no material: set at least one of `model`, `young`, `poisson`, \
                     `density`, `fibres` (the others are [material]'s)",
                ));
            }
            if let Some(f) = &r.fibres {
                self.validate_fibres(f, &at("fibres"))?;
            }
            // A key the region leaves out comes from [material], which passed above, so the
            // key the message names is the region's own.
            if let Err(msg) = self.region_material_checked(i) {
                return Err(self.error_at(&at(field_of(&msg)), msg));
            }
            match (&r.bbox, &r.volume) {
                (Some(_), Some(_)) => {
                    return Err(
                        self.error_at(&at("volume"), "give either `box` or `volume`, not both")
                    );
                }
                (None, None) => {
                    return Err(self.error_at(
                        &whole,
                        "give `box = [[xmin, ymin, zmin], [xmax, ymax, zmax]]` or `volume = \
                         \"name\"` (a physical volume of a Gmsh mesh file, by name or tag)",
                    ));
                }
                (Some([lo, hi]), None) => {
                    if lo.iter().chain(hi).any(|v| !v.is_finite()) || (0..3).any(|k| lo[k] > hi[k])
                    {
                        return Err(self.error_at(
                            &at("box"),
                            "must be [[xmin, ymin, zmin], [xmax, ymax, zmax]] with finite min <= max",
                        ));
                    }
                }
                (None, Some(g)) => self.validate_group(g, &at("volume"))?,
            }
        }
        Ok(())
    }

    /// A `fibres` table: `stiffness` finite and >= 0, exactly one of `direction` and `hoop`,
    /// non-zero and finite, `origin` finite and only with `hoop`.
    fn validate_fibres(&self, f: &super::FibreSpec, at: &[Key<'_>]) -> Result<()> {
        let key = |k: &'static str| {
            let mut v = at.to_vec();
            v.push(Key::Name(k));
            v
        };
        if !(f.stiffness.is_finite() && f.stiffness >= 0.0) {
            return Err(self.error_at(
                &key("stiffness"),
                format!(
                    "must be finite and >= 0 (Pa; 0 for no fibres), got {}",
                    f.stiffness
                ),
            ));
        }
        if let Some(t) = f.transition
            && !(t.is_finite() && (0.0..1.0).contains(&t))
        {
            return Err(self.error_at(
                &key("transition"),
                format!(
                    "must be a fibre strain >= 0 and < 1 (0 for fibres that engage sharply), \
                     got {t}"
                ),
            ));
        }
        let nonzero = |v: &[f64; 3]| v.iter().all(|x| x.is_finite()) && v.iter().any(|&x| x != 0.0);
        match (&f.direction, &f.hoop) {
            (Some(_), Some(_)) => {
                return Err(
                    self.error_at(&key("hoop"), "give either `direction` or `hoop`, not both")
                );
            }
            (None, None) => {
                return Err(self.error_at(
                    at,
                    "give `direction = [dx, dy, dz]` (straight fibres) or `hoop = [ax, ay, az]` \
                     (hoops about an axis through `origin`)",
                ));
            }
            (Some(d), None) => {
                if !nonzero(d) {
                    return Err(
                        self.error_at(&key("direction"), "must be a finite non-zero vector")
                    );
                }
                if f.origin.is_some() {
                    return Err(self.error_at(
                        &key("origin"),
                        "`origin` places the axis of `hoop` fibres; straight fibres have none",
                    ));
                }
            }
            (None, Some(h)) => {
                if !nonzero(h) {
                    return Err(self.error_at(&key("hoop"), "must be a finite non-zero vector"));
                }
                if f.origin.is_some_and(|o| o.iter().any(|x| !x.is_finite())) {
                    return Err(self.error_at(&key("origin"), "must be finite"));
                }
            }
        }
        Ok(())
    }

    /// A physical group reference: a non-empty name or a tag from 1 to 2³¹ − 1.
    fn validate_group(&self, g: &super::GroupSpec, at: &[Key<'_>]) -> Result<()> {
        match g {
            super::GroupSpec::Name(n) if n.trim().is_empty() => Err(self.error_at(
                at,
                "the group name is empty: give the physical group's name or its tag",
            )),
            super::GroupSpec::Tag(t) if !(1..=i64::from(i32::MAX)).contains(t) => Err(self
                .error_at(
                    at,
                    format!("a physical tag is a positive integer (Gmsh's int), got {t}"),
                )),
            _ => Ok(()),
        }
    }

    /// `[mesh]`: order, refine, a generator or a file and only their keys, the size limit.
    fn validate_mesh(&self) -> Result<()> {
        use Key::*;
        let s = &self.spec;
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
                let shape_keys = [
                    ("length", mesh.length.is_some()),
                    ("base_radius", mesh.base_radius.is_some()),
                    ("tip_radius", mesh.tip_radius.is_some()),
                    ("layers", mesh.layers.is_some()),
                ];
                let rings = [("rings", mesh.rings.is_some())];
                let chamber_keys = [
                    ("subdivisions", mesh.subdivisions.is_some()),
                    ("chamber_cells", mesh.chamber_cells.is_some()),
                    ("wall_cells", mesh.wall_cells.is_some()),
                    ("chamber_inner", mesh.chamber_inner.is_some()),
                    ("chamber_outer", mesh.chamber_outer.is_some()),
                    ("chamber_start", mesh.chamber_start.is_some()),
                    ("chamber_end", mesh.chamber_end.is_some()),
                    ("grading", mesh.grading.is_some()),
                ];
                let beam_keys = [
                    ("size", mesh.size.is_some()),
                    ("cells", mesh.cells.is_some()),
                ];
                // Keys of the other generators, with the generator they belong to.
                let other: Vec<(&str, bool, &str)> = match g.as_str() {
                    "trunk" => beam_keys
                        .iter()
                        .map(|&(k, s)| (k, s, "beam"))
                        .chain(chamber_keys.iter().map(|&(k, s)| (k, s, "chambered-trunk")))
                        .collect(),
                    "chambered-trunk" => beam_keys
                        .iter()
                        .map(|&(k, s)| (k, s, "beam"))
                        .chain(rings.iter().map(|&(k, s)| (k, s, "trunk")))
                        .collect(),
                    "beam" => shape_keys
                        .iter()
                        .chain(&rings)
                        .map(|&(k, s)| (k, s, "trunk"))
                        .chain(chamber_keys.iter().map(|&(k, s)| (k, s, "chambered-trunk")))
                        .collect(),
                    _ => {
                        return Err(self.error_at(
                            &[Name("mesh"), Name("generator")],
                            format!(
                                "unknown generator `{g}`: use \"trunk\", \"chambered-trunk\" \
                                 or \"beam\""
                            ),
                        ));
                    }
                };
                if let Some((k, _, name)) = other.iter().find(|(_, set, _)| *set) {
                    return Err(self.error_at(
                        &[Name("mesh"), Name(k)],
                        format!("`{k}` belongs to generator \"{name}\", not \"{g}\""),
                    ));
                }
                if g == "chambered-trunk" {
                    let p = self.chambered_trunk_params().expect("chambered-trunk");
                    if let Err(e) = p.validate() {
                        // The message starts with the parameter it is about.
                        let key = [
                            "subdivisions",
                            "chamber_cells",
                            "wall_cells",
                            "chamber_inner",
                            "chamber_outer",
                            "chamber_start",
                            "chamber_end",
                            "layers",
                            "length",
                            "base_radius",
                            "tip_radius",
                        ]
                        .into_iter()
                        .find(|k| e.starts_with(k))
                        .unwrap_or("generator");
                        return Err(self.error_at(&[Name("mesh"), Name(key)], e));
                    }
                }
                if mesh.scale.is_some() {
                    return Err(self.error_at(
                        &[Name("mesh"), Name("scale")],
                        "`scale` applies to mesh files only",
                    ));
                }
                if mesh.mirror.is_some() {
                    return Err(self.error_at(
                        &[Name("mesh"), Name("mirror")],
                        "`mirror` applies to mesh files only (the generated meshes are whole)",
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
                    } else if g == "chambered-trunk" {
                        ("layers", "180 s² per solid layer, 144 s² per chambered one")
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
                if let Some(m) = mesh
                    .mirror
                    .as_deref()
                    .filter(|m| crate::mesh::mirror::MirrorPlane::parse(m).is_none())
                {
                    return Err(self.error_at(
                        &[Name("mesh"), Name("mirror")],
                        format!(
                            "unknown mirror plane `{m}`: use \"x\", \"y\" or \"z\" (the \
                             coordinate plane through the origin to reflect the half about)"
                        ),
                    ));
                }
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
                    ("subdivisions", mesh.subdivisions.is_some()),
                    ("chamber_cells", mesh.chamber_cells.is_some()),
                    ("wall_cells", mesh.wall_cells.is_some()),
                    ("chamber_inner", mesh.chamber_inner.is_some()),
                    ("chamber_outer", mesh.chamber_outer.is_some()),
                    ("chamber_start", mesh.chamber_start.is_some()),
                    ("chamber_end", mesh.chamber_end.is_some()),
                    ("grading", mesh.grading.is_some()),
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
        Ok(())
    }

    /// `[fixed]`: required with a mesh file; a finite box with min <= max.
    fn validate_fixed(&self) -> Result<()> {
        use Key::*;
        let s = &self.spec;
        let mesh = &s.mesh;
        for (i, sup) in s.support.iter().enumerate() {
            let at = |k: &'static str| [Name("support"), Index(i), Name(k)];
            match (&sup.bbox, &sup.plane) {
                (Some(_), Some(_)) => {
                    return Err(
                        self.error_at(&at("plane"), "give either `box` or `plane`, not both")
                    );
                }
                (None, None) => {
                    return Err(self.error_at(
                        &[Name("support"), Index(i)],
                        "give `box = [[xmin, ymin, zmin], [xmax, ymax, zmax]]` or `plane = { axis = \"x\", at = 0.0 }`",
                    ));
                }
                (Some([lo, hi]), None) => {
                    if lo.iter().chain(hi).any(|v| !v.is_finite()) || (0..3).any(|k| lo[k] > hi[k])
                    {
                        return Err(self.error_at(
                            &at("box"),
                            "must be [[xmin, ymin, zmin], [xmax, ymax, zmax]] with finite min <= max",
                        ));
                    }
                }
                (None, Some(p)) => {
                    if !p.at.is_finite() {
                        return Err(
                            self.error_at(&at("plane"), "`at` must be a finite position (m)")
                        );
                    }
                }
            }
            if sup.components.is_empty() {
                return Err(self.error_at(
                    &at("components"),
                    "name at least one of \"x\", \"y\", \"z\"",
                ));
            }
        }
        if s.fixed.is_none() && mesh.file.is_some() && s.support.is_empty() {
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
        Ok(())
    }

    /// `[loads]`: finite gravity and point loads.
    fn validate_loads(&self) -> Result<()> {
        use Key::*;
        let s = &self.spec;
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
        Ok(())
    }

    /// `[effector]`: a finite point.
    fn validate_effector(&self) -> Result<()> {
        use Key::*;
        let s = &self.spec;
        if s.effector
            .point
            .is_some_and(|p| p.iter().any(|v| !v.is_finite()))
        {
            return Err(self.error_at(&[Name("effector"), Name("point")], "must be finite"));
        }
        Ok(())
    }

    /// `[solver]`: rtol in (0, 1), at least one iteration.
    fn validate_solver(&self) -> Result<()> {
        use Key::*;
        let s = &self.spec;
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
        Ok(())
    }

    /// `[rays]`: finite positive lengths, ray and seed counts within their limits.
    fn validate_rays(&self) -> Result<()> {
        use Key::*;
        let s = &self.spec;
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
        let sobol = r.seeds == Some(super::SeedKind::Sobol);
        if let Some(c) = r.seed_count {
            if !sobol {
                return Err(self.error_at(
                    &[Name("rays"), Name("seed_count")],
                    "is the number of Sobol seeds: it needs seeds = \"sobol\" (the seed grid of seeds = \"grid\" is set by seed_nd)",
                ));
            }
            if c == 0 || c > MAX_SEED_COUNT {
                return Err(self.error_at(
                    &[Name("rays"), Name("seed_count")],
                    format!(
                        "must be between 1 and {MAX_SEED_COUNT} Sobol points, got {c} (no seeds at all: seeds = \"grid\" with seed_nd = 0)"
                    ),
                ));
            }
        }
        if sobol {
            if r.seed_nd.is_some() {
                return Err(self.error_at(
                    &[Name("rays"), Name("seed_nd")],
                    "sets the seed grid of seeds = \"grid\"; with seeds = \"sobol\" give seed_count instead",
                ));
            }
            let n_u = s.tendon.len() + s.cavity.len();
            let most = super::MAX_SOBOL_ACTUATORS;
            if n_u > most {
                return Err(self.error_at(
                    &[Name("rays"), Name("seeds")],
                    format!(
                        "the Sobol sequence has at most {most} dimensions and the scenario has {n_u} actuators: use seeds = \"grid\""
                    ),
                ));
            }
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
        Ok(())
    }

    /// `[[tendon]]`: tension bounds, and either valid `points` or a valid `route`.
    fn validate_tendons(&self) -> Result<()> {
        use Key::*;
        let s = &self.spec;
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
}
