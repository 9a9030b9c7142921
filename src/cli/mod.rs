//! The commands of the `softreach` binary, one file per group: each `cmd_*` takes the parsed
//! arguments, calls the library, appends its report to the output buffer and returns the exit
//! code. Argument parsing, logging set-up and error-to-exit-code mapping stay in `main.rs`.

pub(crate) mod boundary;
pub(crate) mod checks;
pub(crate) mod converge;
pub(crate) mod forward;
pub(crate) mod inspect;

use softreach::error::Error;
use softreach::scenario::Scenario;
use softreach::statics::Model;
use std::path::Path;

/// Load a scenario and build its model.
pub(crate) fn load(path: &Path) -> Result<(Scenario, Model, softreach::mesh::MeshReport), Error> {
    let sc = Scenario::load(path)?;
    let (model, report) = sc.build_model()?;
    Ok((sc, model, report))
}

/// `word` as one word of a POSIX shell command line: as it is when it holds only characters
/// no shell treats specially, else in single quotes (a `'` inside written `'\''`). For the
/// resume commands the CLI prints and stores, which a user pastes.
pub(crate) fn shell_word(word: &str) -> String {
    let plain = !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-./,:=+@%".contains(c));
    if plain {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}
