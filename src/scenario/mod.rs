//! Scenario files (TOML): the robot, its material, supports, loads, tendons and effector.
//!
//! Every key, its unit and its default is documented on the struct fields below and in the
//! README. Unknown keys are errors; every error names the file, the line and column and the key.
//! SI units throughout (m, N, Pa, kg/m³, m/s²); angles in degrees where the key says `_deg`.

// The serde structs of the file's tables.
mod schema;
// The checks `Scenario::parse` runs.
mod validate;
// The mesh and the model built from a scenario.
mod build;

pub use build::{COARSE_START_MIN_DOFS, read_mesh_file, route_points, tip_centre};
pub use schema::{
    Axis, CavitySpec, EffectorSpec, FibreSpec, FixedSpec, GroupSpec, GuidePatch, LoadsSpec,
    MaterialSpec, MeshSpec, OutsideGuides, PATCH_RINGS, PATCH_SAMPLES, PlaneSpec, PointLoadSpec,
    RaysSpec, RegionSpec, RouteSpec, ScenarioFile, SeedKind, SelfContactMode, SolverSpec,
    SupportSpec, TendonSpec, patch_offsets,
};

use crate::error::{Error, Location, Result};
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
/// Most Sobol points among a sweep's seeds, `seed_count` (`[rays] seeds = "sobol"`): the
/// length of the Sobol sequence used (`forward::sequence::SOBOL_MAX_POINTS`, tested equal;
/// written out here because the scenario layer sits below `forward`).
pub const MAX_SEED_COUNT: usize = 1 << 16;
/// Most actuators of a sweep with Sobol seeds: the Sobol sequence's dimensions
/// (`forward::sequence::SOBOL_MAX_DIMENSIONS`, tested equal).
pub const MAX_SOBOL_ACTUATORS: usize = 256;
/// Most gap-filling points per gap, `gap_samples`.
pub const MAX_GAP_SAMPLES: usize = 10_000;
/// Most levels of `[mesh] refine` (each multiplies the elements by 8).
pub const MAX_REFINE: usize = crate::mesh::refine::MAX_LEVELS;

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
