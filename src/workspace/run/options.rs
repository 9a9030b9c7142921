//! The options of a boundary run: which ray solver, how many threads, which KKT solver.

use crate::error::{Error, Result};
use crate::nlp::ipopt::kkt::KktSolver;
use crate::nlp::ray::FullSpaceSettings;
use serde::Serialize;

/// Which ray solver a boundary run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SolverKind {
    /// The paper's formulation: the full-space (u, q) program through Ipopt
    /// ([`FullSpaceRaySolver`](crate::nlp::ray::FullSpaceRaySolver)).
    Full,
    /// q eliminated by equilibrium, projected Newton in u ([`ReducedRaySolver`](crate::nlp::reduced::ReducedRaySolver)); the default
    /// (measured faster at equal robustness, see the README).
    #[default]
    Reduced,
}

impl SolverKind {
    /// `"full"` or `"reduced"`.
    pub fn as_str(self) -> &'static str {
        match self {
            SolverKind::Full => "full",
            SolverKind::Reduced => "reduced",
        }
    }

    /// The worker threads a run of this solver uses when the caller asks for `requested`
    /// (`None`: one per core). The full-space solver runs in one thread (Debian's Ipopt is not
    /// thread-safe); asking it for more, or anyone for 0, is an error whose message names the
    /// caller's option `option` (e.g. `"--threads"`).
    pub fn threads(self, requested: Option<usize>, option: &str) -> Result<usize> {
        match (self, requested) {
            (_, Some(0)) => Err(Error::InvalidArgument(format!(
                "{option} must be at least 1"
            ))),
            (SolverKind::Full, Some(n)) if n > 1 => Err(Error::InvalidArgument(format!(
                "{option} applies to the reduced solver only: Debian's Ipopt is not thread-safe, \
                 so the full-space solver runs in one thread"
            ))),
            (SolverKind::Full, _) => Ok(1),
            (SolverKind::Reduced, Some(n)) => Ok(n),
            (SolverKind::Reduced, None) => Ok(crate::cores()),
        }
    }

    pub(super) fn describe(self) -> &'static str {
        match self {
            SolverKind::Full => "full-space (u, q) Ipopt, exact Hessian",
            SolverKind::Reduced => {
                "reduced-space: Newton equilibria, projected Newton in u, exact reduced Hessian"
            }
        }
    }
}

impl std::str::FromStr for SolverKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "full" => Ok(SolverKind::Full),
            "reduced" => Ok(SolverKind::Reduced),
            _ => Err(Error::InvalidArgument(format!(
                "unknown ray solver {s:?}: use full or reduced"
            ))),
        }
    }
}

/// How a boundary run is executed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct RunOptions {
    /// Ray solver.
    pub solver: SolverKind,
    /// Worker threads for the reduced solver's sweep (the full-space solver always runs in
    /// one thread: Debian's Ipopt and MUMPS are not thread-safe). Default 1. The output does
    /// not depend on it: the reduced sweep seeds every great circle from the first ray
    /// ([`crate::workspace::driver::BlockSeeding::FirstRay`]), so circles are independent.
    pub threads: usize,
    /// Who factorizes the full-space solver's KKT systems ([`FullSpaceSettings::kkt`]);
    /// ignored by the reduced solver. Default [`KktSolver::Structured`].
    pub kkt: KktSolver,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            solver: SolverKind::default(),
            threads: 1,
            kkt: KktSolver::default(),
        }
    }
}

impl RunOptions {
    /// The solver's name and what it does, for summaries.
    pub(super) fn describe(&self) -> String {
        match self.solver {
            SolverKind::Full => format!(
                "{}, {} KKT solver",
                self.solver.describe(),
                self.kkt.as_str()
            ),
            SolverKind::Reduced => self.solver.describe().into(),
        }
    }

    pub(super) fn full_space_settings(&self) -> FullSpaceSettings {
        FullSpaceSettings {
            kkt: self.kkt,
            ..FullSpaceSettings::default()
        }
    }
}

impl From<SolverKind> for RunOptions {
    fn from(solver: SolverKind) -> Self {
        RunOptions {
            solver,
            ..RunOptions::default()
        }
    }
}
