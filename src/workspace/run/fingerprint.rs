//! Fingerprints of a run's inputs, so that a resume or a merge refuses a changed scenario.

use super::{RunOptions, SolverKind};
use crate::error::{Error, Result};
use crate::scenario::Scenario;
use crate::workspace::driver::BoundarySettings;

/// A fingerprint (16 hex digits, FNV-1a 64) of everything that determines a boundary run's
/// rows: the scenario text, the mesh file's bytes, the resolved `[rays]` settings, the solver
/// and the tool version. `boundary --resume` refuses to continue a run whose fingerprint
/// differs.
pub fn run_fingerprint(
    scenario: &Scenario,
    settings: &BoundarySettings,
    options: impl Into<RunOptions>,
) -> Result<String> {
    let options = options.into();
    let settings = serde_json::to_string(settings).map_err(|e| {
        Error::internal(
            format!("the settings do not serialize: {e}"),
            "settings that serialize to JSON",
        )
    })?;
    let solver = match options.solver {
        SolverKind::Full => format!("full/{}", options.kkt.as_str()),
        SolverKind::Reduced => "reduced".into(),
    };
    inputs_fingerprint(scenario, &[settings.as_bytes(), solver.as_bytes()])
}

/// A fingerprint (16 hex digits, FNV-1a 64) of a scenario's text, its mesh file's bytes, the
/// tool version and `extra` (the run's settings): what `--resume` compares.
pub fn inputs_fingerprint(scenario: &Scenario, extra: &[&[u8]]) -> Result<String> {
    let mut h = Fnv::default();
    h.add(scenario.source().as_bytes());
    if let Some(file) = &scenario.spec.mesh.file {
        let path = scenario.base_dir().join(file);
        h.add(&std::fs::read(&path).map_err(|e| Error::io(&path, e))?);
    }
    for e in extra {
        h.add(e);
    }
    h.add(env!("CARGO_PKG_VERSION").as_bytes());
    Ok(format!("{:016x}", h.0))
}

struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    fn add(&mut self, bytes: &[u8]) {
        // Length first, so that concatenations of different parts cannot collide trivially.
        for b in (bytes.len() as u64).to_le_bytes().iter().chain(bytes) {
            self.0 ^= *b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}
