//! The life of a forward run with an output folder, for the CLI and for library users alike:
//! the fingerprint of its inputs, checkpoints of the finished points every few seconds, the
//! resume state, progress, interruption by a flag, and the output files at the end.
//!
//! [`resume_forward_each`] solves; a [`ForwardJob`] wraps it in what a long run needs, as
//! [`BoundaryJob`](super::job::BoundaryJob) does for a boundary run:
//!
//! ```no_run
//! use softreach::workspace::forward_job::ForwardJob;
//! use softreach::forward::{ForwardSettings, TensionSet};
//! use softreach::scenario::Scenario;
//! use std::path::Path;
//! use std::sync::atomic::AtomicBool;
//!
//! let scenario = Scenario::load(Path::new("scenarios/trunk-small.toml"))?;
//! let (model, _) = scenario.build_model()?;
//! let settings = ForwardSettings::for_scenario(TensionSet::Grid { n_d: 5 }, &scenario);
//! let stop = AtomicBool::new(false); // set it (e.g. from a signal handler) to stop early
//! let run = ForwardJob::new(&scenario, &model, settings)
//!     .out_dir("out/trunk-small-cloud") // checkpoints, resume.json, the output files
//!     .run(&stop, |done, total| eprintln!("{done}/{total} points"))?;
//! println!("{} points, interrupted: {}", run.points.len(), run.summary.interrupted);
//! # Ok::<(), softreach::Error>(())
//! ```
//!
//! The folder holds `forward.csv`, rewritten atomically with every point finished so far at
//! most every [`ForwardJob::checkpoint_every`] (so a killed run keeps all but its last few
//! seconds of work), `resume.json` ([`ResumeState`]) and, at the end, every file of
//! [`write_forward_outputs`]. `resume(true)` continues the unfinished run in the folder: its
//! finished points are kept and only the others are solved (see
//! [`resume_forward`](crate::forward::resume_forward) on how the rows of a resumed run
//! compare with an uninterrupted one's). It is refused when the scenario, its mesh, the input
//! set, the solver settings or the softreach version changed, or when that run is complete.

#[cfg(doc)]
use super::job::{CHECKPOINT_EVERY, ResumeState};
use super::job::{FolderOptions, folder_setters};
use super::run::{InputParts, inputs_fingerprints};
use crate::error::{Error, Result};
use crate::forward::{
    ForwardPoint, ForwardRun, ForwardSettings, read_forward_csv, resume_forward_each,
    write_forward_csv, write_forward_outputs,
};
use crate::scenario::Scenario;
use crate::statics::Model;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// The fingerprint of a forward run's inputs and its parts: the scenario, its mesh file, the
/// input set, the Newton settings and the block length (the thread count does not change the
/// rows, so it is left out).
pub fn forward_fingerprints(
    scenario: &Scenario,
    settings: &ForwardSettings,
) -> Result<(String, InputParts)> {
    let key = format!(
        "{:?} {:?} {}",
        settings.tensions, settings.newton, settings.block_len
    );
    inputs_fingerprints(scenario, &[key.as_bytes()])
}

/// A forward run with its checkpoints, resume state and output files; see the module docs.
pub struct ForwardJob<'a> {
    scenario: &'a Scenario,
    model: &'a Model,
    settings: ForwardSettings,
    folder: FolderOptions,
}

impl<'a> ForwardJob<'a> {
    /// A run of `settings` on `model`, built from `scenario`; in memory until
    /// [`out_dir`](Self::out_dir) is given.
    pub fn new(scenario: &'a Scenario, model: &'a Model, settings: ForwardSettings) -> Self {
        ForwardJob {
            scenario,
            model,
            settings,
            folder: FolderOptions::default(),
        }
    }

    folder_setters!("points");

    /// Run until every point is solved or `stop` is set; `progress(done, total)` after every
    /// solved point. With an output folder, the finished points are in its `forward.csv`
    /// whatever happens: at the end with every output file, before then as a checkpoint.
    pub fn run(
        self,
        stop: &AtomicBool,
        mut progress: impl FnMut(usize, usize),
    ) -> Result<ForwardRun> {
        let (sc, model) = (self.scenario, self.model);
        self.settings.validate()?;
        let (fingerprint, inputs) = forward_fingerprints(sc, &self.settings)?;
        let Some(files) = self.folder.files(sc, "forward", &fingerprint, &inputs)? else {
            return resume_forward_each(
                Some(sc),
                model,
                &self.settings,
                &[],
                stop,
                &mut |_, d, t| progress(d, t),
            );
        };
        let dir = files.dir;
        let csv = dir.join("forward.csv");
        let previous = if self.folder.resume {
            files.check_resume()?;
            let rows = read_forward_csv(&csv)?;
            log::info!("resuming: {} points already done", rows.len());
            rows
        } else {
            Vec::new()
        };
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let n_u = model.n_actuators();
        let mut rows: Vec<ForwardPoint> = previous.clone();
        let checkpoint = |rows: &mut Vec<ForwardPoint>| -> Result<()> {
            rows.sort_unstable_by_key(|p| p.index);
            write_forward_csv(&csv, rows, n_u)?;
            files.save_state(rows.len(), false)
        };
        // The folder says from the start that its run is unfinished.
        checkpoint(&mut rows)?;
        let mut last_save = Instant::now();
        let mut save_error = None;
        let run = resume_forward_each(
            Some(sc),
            model,
            &self.settings,
            &previous,
            stop,
            &mut |p, done, total| {
                rows.push(p.clone());
                progress(done, total);
                if save_error.is_none() && last_save.elapsed() >= self.folder.checkpoint_every {
                    last_save = Instant::now();
                    if let Err(e) = checkpoint(&mut rows) {
                        save_error = Some(e);
                    }
                }
            },
        )?;
        if let Some(e) = save_error {
            return Err(e);
        }
        // The outputs first, then the state that says whether they are complete.
        write_forward_outputs(dir, &run)?;
        files.save_state(run.points.len(), !run.summary.interrupted)?;
        Ok(run)
    }
}
