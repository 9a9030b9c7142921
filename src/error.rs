//! One error type for the whole crate, carrying enough context (file, line, column, field,
//! element ids, solver status) for a user to fix the input without reading the code.

use std::fmt;
use std::path::PathBuf;

/// Where in an input file something went wrong.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Location {
    /// The file, when the input came from one.
    pub file: Option<PathBuf>,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// 1-based column, when known.
    pub column: Option<usize>,
}

impl Location {
    /// A location in `file` at an optional line and column.
    pub fn new(file: Option<PathBuf>, line: Option<usize>, column: Option<usize>) -> Self {
        Self { file, line, column }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.file {
            Some(p) => write!(f, "{}", p.display())?,
            None => write!(f, "<input>")?,
        }
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.column {
                write!(f, ":{c}")?;
            }
        }
        Ok(())
    }
}

/// Every failure softreach reports.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },

    /// The scenario file is malformed or a value in it is out of range.
    #[error("{location}: {}{message}", field_prefix(field))]
    Scenario {
        /// File, line and column of the offending value.
        location: Location,
        /// Dotted path of the key, e.g. `material.poisson`.
        field: String,
        /// What is wrong and how to fix it.
        message: String,
    },

    /// A mesh file could not be parsed.
    #[error("{location}: {message}")]
    MeshParse {
        /// File and line (text formats) of the problem.
        location: Location,
        /// What is wrong.
        message: String,
    },

    /// The mesh is geometrically or topologically invalid.
    #[error(
        "invalid mesh{}: {message}{}",
        source_suffix(file),
        ids_suffix(element_ids)
    )]
    Mesh {
        /// The mesh file, when imported.
        file: Option<PathBuf>,
        /// What is wrong.
        message: String,
        /// Offending element ids (0-based, in the order the tetrahedra were read).
        element_ids: Vec<usize>,
    },

    /// A configuration of the model is invalid (e.g. an inverted element, det F <= 0).
    #[error("invalid state: {message}{}", ids_suffix(element_ids))]
    InvalidState {
        /// What is wrong.
        message: String,
        /// Offending element ids.
        element_ids: Vec<usize>,
    },

    /// The equilibrium solver did not converge.
    #[error(
        "equilibrium not found: {message} (after {iterations} Newton iterations, residual {residual:.3e})"
    )]
    NotConverged {
        /// Why it stopped.
        message: String,
        /// Newton iterations spent.
        iterations: usize,
        /// Last relative residual.
        residual: f64,
    },

    /// A sparse factorization failed for a reason other than indefiniteness.
    #[error("linear solver: {0}")]
    LinearSolver(String),

    /// The nonlinear-programming solver failed.
    #[error("optimizer: {0}")]
    Optimizer(String),

    /// Bad command-line input: a flag's value or a combination of flags, raised by the CLI
    /// (`src/main.rs`, `src/cli/`) only. The library reports a caller's bad value as
    /// [`Error::InvalidArgument`].
    #[error("{0}")]
    Usage(String),

    /// A caller gave a library function a bad value: out of range (`threads = 0`, a shard
    /// index not below the count), inconsistent (vectors of mismatched lengths), or a bad value
    /// in a file the caller asked to read or resume when no more specific variant fits.
    #[error("{0}")]
    InvalidArgument(String),

    /// A broken invariant inside softreach: a bug, not a bad input (e.g. the library's own
    /// calls made out of order). Please report it.
    #[error("internal error: {what} (expected {expected}); please report this")]
    Internal {
        /// What happened.
        what: String,
        /// What should have held instead.
        expected: String,
    },

    /// The caller asked the computation to stop (Ctrl-C, `KeyboardInterrupt`, a job's stop
    /// flag; see [`crate::stop`]) before it finished.
    #[error("stopped on request")]
    Interrupted,
}

fn field_prefix(field: &str) -> String {
    if field.is_empty() {
        String::new()
    } else {
        format!("{field}: ")
    }
}

fn source_suffix(file: &Option<PathBuf>) -> String {
    match file {
        Some(p) => format!(" ({})", p.display()),
        None => String::new(),
    }
}

/// ` [element ids: 1, 2, ... and N more]` (the first ten), or nothing for no ids.
pub(crate) fn ids_suffix(ids: &[usize]) -> String {
    if ids.is_empty() {
        return String::new();
    }
    const SHOW: usize = 10;
    let shown: Vec<String> = ids.iter().take(SHOW).map(|i| i.to_string()).collect();
    let more = if ids.len() > SHOW {
        format!(" and {} more", ids.len() - SHOW)
    } else {
        String::new()
    };
    format!(" [element ids: {}{}]", shown.join(", "), more)
}

impl Error {
    /// A caller's bad value ([`Error::InvalidArgument`]), its message shown as is.
    pub fn invalid(message: impl Into<String>) -> Self {
        Error::InvalidArgument(message.into())
    }

    /// A broken invariant ([`Error::Internal`]): `what` happened where `expected` should have
    /// held.
    pub fn internal(what: impl Into<String>, expected: impl Into<String>) -> Self {
        Error::Internal {
            what: what.into(),
            expected: expected.into(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// A mesh parse error at an optional line of `file`.
    pub fn mesh_parse(
        file: Option<PathBuf>,
        line: Option<usize>,
        message: impl Into<String>,
    ) -> Self {
        Error::MeshParse {
            location: Location::new(file, line, None),
            message: message.into(),
        }
    }

    /// A mesh validation error naming the offending elements.
    pub fn mesh(
        file: Option<PathBuf>,
        message: impl Into<String>,
        element_ids: Vec<usize>,
    ) -> Self {
        Error::Mesh {
            file,
            message: message.into(),
            element_ids,
        }
    }
}

/// Crate-wide result alias.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_argument_shows_its_message_as_is() {
        let e = Error::invalid("threads must be at least 1");
        assert!(matches!(&e, Error::InvalidArgument(m) if m == "threads must be at least 1"));
        assert_eq!(e.to_string(), "threads must be at least 1");
        // The same text a usage error shows, so CLI messages do not change.
        assert_eq!(
            e.to_string(),
            Error::Usage("threads must be at least 1".into()).to_string()
        );
    }

    #[test]
    fn internal_says_what_was_expected_and_asks_for_a_report() {
        let e = Error::internal(
            "record_ray(5) out of order: the driver is at Gaps { gap: 0, sample: 1 }",
            "Sweep { next: 5 }",
        );
        assert!(matches!(&e, Error::Internal { what, expected }
            if what.starts_with("record_ray(5)") && expected == "Sweep { next: 5 }"));
        assert_eq!(
            e.to_string(),
            "internal error: record_ray(5) out of order: the driver is at Gaps { gap: 0, \
             sample: 1 } (expected Sweep { next: 5 }); please report this"
        );
    }
}
