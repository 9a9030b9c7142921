//! Fingerprints of a run's inputs, so that a resume or a merge refuses a changed scenario.

use super::{RunOptions, SolverKind};
use crate::error::{Error, Result};
use crate::io::fnv::Fnv;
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
    run_fingerprints(scenario, settings, options).map(|(f, _)| f)
}

/// [`run_fingerprint`] and its parts ([`InputParts`]), which `resume.json` keeps so that a
/// refused resume can say what changed.
pub fn run_fingerprints(
    scenario: &Scenario,
    settings: &BoundarySettings,
    options: impl Into<RunOptions>,
) -> Result<(String, InputParts)> {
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
    inputs_fingerprints(scenario, &[settings.as_bytes(), solver.as_bytes()])
}

/// A fingerprint (16 hex digits, FNV-1a 64) of a scenario's text, its mesh file's bytes, the
/// tool version with its model revision ([`crate::version_key`]) and `extra` (the run's
/// settings): what `--resume` compares.
pub fn inputs_fingerprint(scenario: &Scenario, extra: &[&[u8]]) -> Result<String> {
    inputs_fingerprints(scenario, extra).map(|(f, _)| f)
}

/// [`inputs_fingerprint`] and its parts ([`InputParts`]).
pub fn inputs_fingerprints(scenario: &Scenario, extra: &[&[u8]]) -> Result<(String, InputParts)> {
    let mut all = Fnv::default();
    let text = scenario.source().as_bytes();
    all.add(text);
    let mesh = match &scenario.spec.mesh.file {
        Some(file) => {
            let path = scenario.base_dir().join(file);
            let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
            all.add(&bytes);
            Some(Fnv::of(&[&bytes]))
        }
        None => None,
    };
    for e in extra {
        all.add(e);
    }
    let version = crate::version_key();
    all.add(version.as_bytes());
    let parts = InputParts {
        scenario: Fnv::of(&[text]),
        mesh,
        settings: Fnv::of(extra),
        version,
    };
    Ok((all.hex(), parts))
}

/// The parts of a run's fingerprint, each hashed on its own (16 hex digits, FNV-1a 64) but
/// the tool version, kept as text: what `resume.json` records beside the fingerprint, so that
/// a refused resume names what changed ([`InputParts::changes`]).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct InputParts {
    /// The scenario file's text.
    pub scenario: String,
    /// The mesh file's bytes (None for a generated mesh).
    pub mesh: Option<String>,
    /// The run's resolved settings: `[rays]` and the solver of a boundary run, the inputs,
    /// Newton settings and block length of a forward run.
    pub settings: String,
    /// The softreach version that started the run, with its model revision
    /// ([`crate::version_key`]).
    pub version: String,
}

impl InputParts {
    /// What differs between the run that wrote `self` and a run with inputs `now`, in plain
    /// words (empty when nothing does).
    pub fn changes(&self, now: &InputParts) -> Vec<String> {
        let mut out = Vec::new();
        if self.scenario != now.scenario {
            out.push("its scenario file changed".to_string());
        }
        match (&self.mesh, &now.mesh) {
            (Some(a), Some(b)) if a != b => out.push("its mesh file changed".into()),
            (None, Some(_)) | (Some(_), None) => {
                out.push("its mesh is now read from another source".into())
            }
            _ => {}
        }
        if self.settings != now.settings {
            out.push(
                "its settings changed (the [rays] settings or the solver; for a forward run, \
                 its options)"
                    .into(),
            );
        }
        if self.version != now.version {
            out.push(format!(
                "it was started by softreach {} and this is {} (another version may solve the \
                 same inputs to other rows)",
                self.version, now.version
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run started before the model revision was recorded (its `resume.json` says `0.9.0`)
    /// is not resumed by a build whose numbers may differ, and the refusal says why.
    #[test]
    fn another_model_revision_is_another_version() {
        let parts = |version: &str| InputParts {
            scenario: "a".into(),
            mesh: None,
            settings: "s".into(),
            version: version.into(),
        };
        let now = parts(&crate::version_key());
        assert!(
            now.version
                .ends_with(&format!("model revision {}", crate::MODEL_REVISION))
        );
        let why = parts("0.9.0").changes(&now);
        assert_eq!(why.len(), 1, "{why:?}");
        assert!(why[0].contains("started by softreach 0.9.0 and this is 0.9.0, model revision"));
        assert!(now.changes(&now).is_empty());
    }
}
