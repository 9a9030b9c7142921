//! The life of a boundary run, for the CLI and for library users alike: the ray overrides, the
//! fingerprint of its inputs, checkpoints of the finished rows every few seconds, the resume
//! state, progress reports, interruption by a flag, and the output files at the end.
//!
//! [`run::resume_boundary`](super::run::resume_boundary) solves; a [`BoundaryJob`] wraps it in
//! everything a long run needs around it:
//!
//! ```no_run
//! use softreach::scenario::Scenario;
//! use softreach::workspace::job::{BoundaryJob, set_ray_counts};
//! use softreach::workspace::run::{RunOptions, SolverKind};
//! use std::path::Path;
//! use std::sync::atomic::AtomicBool;
//!
//! let mut scenario = Scenario::load(Path::new("scenarios/trunk-small.toml"))?;
//! set_ray_counts(&mut scenario, Some(24), Some(4))?;
//! let (model, _) = scenario.build_model()?;
//! let options = RunOptions { solver: SolverKind::Reduced, threads: 2, ..RunOptions::default() };
//! let stop = AtomicBool::new(false); // set it (e.g. from a signal handler) to stop early
//! let outcome = BoundaryJob::new(&scenario, &model, options)
//!     .out_dir("out/trunk-small")                 // checkpoints, resume.json, the output files
//!     .run(&stop, |p| eprintln!("{}/{} solves", p.done, p.planned))?;
//! println!("{} points, interrupted: {}", outcome.run.points.len(), outcome.interrupted());
//! # Ok::<(), softreach::Error>(())
//! ```
//!
//! With an output folder, the folder holds `boundary.csv` (rewritten atomically at most every
//! [`BoundaryJob::checkpoint_every`], so even a killed run can resume), `resume.json`
//! ([`ResumeState`]: the inputs' fingerprint, the rows done, whether the run completed and the
//! command that continues it) and, at the end, every file of
//! [`write_boundary_outputs`]. `resume(true)` continues
//! the unfinished run in the folder: it is refused when the scenario, its mesh, the `[rays]`
//! settings or the solver changed, or when that run is complete. Without a folder the run
//! stays in memory and the surface is built from its points.

use super::boundary::{BoundaryPoint, CsvPoint, PointLabel, read_points, write_csv};
use super::output::write_boundary_outputs;
use super::run::{
    BoundaryRun, InputParts, RunOptions, boundary_settings, resume_tallied, run_fingerprints,
};
use super::surface::{Surface, SurfaceStats};
use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use crate::scenario::Scenario;
use crate::statics::Model;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// How often a run with an output folder writes its finished rows by default.
pub const CHECKPOINT_EVERY: Duration = Duration::from_secs(5);

/// Override the scenario's `[rays] n_z` (rays per great circle) and `n_x` (great circles);
/// `None` keeps the file's value. Errors when the result has `n_z < 2` or `n_x < 1`.
pub fn set_ray_counts(
    scenario: &mut Scenario,
    n_z: Option<usize>,
    n_x: Option<usize>,
) -> Result<()> {
    if let Some(n) = n_z {
        scenario.spec.rays.n_z = n;
    }
    if let Some(n) = n_x {
        scenario.spec.rays.n_x = n;
    }
    let rays = &scenario.spec.rays;
    if rays.n_z < 2 || rays.n_x < 1 {
        return Err(Error::InvalidArgument(format!(
            "n_z must be at least 2 and n_x at least 1 (got n_z = {}, n_x = {})",
            rays.n_z, rays.n_x
        )));
    }
    Ok(())
}

/// Rows as [`compare`](super::boundary::compare) takes them (what
/// [`read_csv`](super::boundary::read_csv) reads back from their `boundary.csv`), to compare a
/// run in memory with another run or a file.
pub fn csv_points(points: &[BoundaryPoint]) -> Vec<CsvPoint> {
    points
        .iter()
        .map(|p| CsvPoint {
            index: p.index,
            kind: p.kind.as_str().into(),
            label: p.label.as_str().into(),
            p: p.p,
            v: Some(p.v),
            parent: Some(p.parent),
            usable: !matches!(p.label, PointLabel::Failed | PointLabel::Excluded),
        })
        .collect()
}

/// `resume.json`: what a later `--resume` (or `resume=True`) checks before continuing a run.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ResumeState {
    /// Fingerprint of the inputs ([`run_fingerprint`](super::run::run_fingerprint), or
    /// [`inputs_fingerprint`](super::run::inputs_fingerprint) for forward runs).
    pub fingerprint: String,
    /// The fingerprint's parts, so that a refused resume can say what changed (absent from
    /// files written by older versions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inputs: Option<InputParts>,
    /// Rows written so far.
    pub rows: usize,
    /// True once the run finished (nothing left to resume).
    pub complete: bool,
    /// The command that continues the run, for people reading the file.
    pub resume: String,
}

impl ResumeState {
    /// Write the state to `file` atomically.
    pub fn write(&self, file: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(|e| {
            Error::internal(
                format!("resume state: {e}"),
                "the resume state to serialize as JSON",
            )
        })?;
        write_atomic(file, |w| writeln!(w, "{text}"))
    }

    /// Check that `file` describes an unfinished run with this `fingerprint`, i.e. that the
    /// rows in its folder may be continued. The errors say what to do instead.
    pub fn check(file: &Path, fingerprint: &str) -> Result<ResumeState> {
        Self::check_inputs(file, fingerprint, None)
    }

    /// [`check`](Self::check) that, when the fingerprints differ and both runs recorded their
    /// parts ([`InputParts`]), names what changed: the scenario file, the mesh file, the run's
    /// settings or the softreach version.
    pub fn check_inputs(
        file: &Path,
        fingerprint: &str,
        inputs: Option<&InputParts>,
    ) -> Result<ResumeState> {
        let folder = file.parent().unwrap_or(Path::new("."));
        let text = std::fs::read_to_string(file).map_err(|e| {
            Error::InvalidArgument(format!(
                "cannot resume: {} is missing ({e}); was the run started in this folder?",
                file.display()
            ))
        })?;
        let state: ResumeState = serde_json::from_str(&text).map_err(|e| {
            Error::InvalidArgument(format!("cannot resume: {}: {e}", file.display()))
        })?;
        if state.complete {
            return Err(Error::InvalidArgument(format!(
                "nothing to resume: the run in {} is complete",
                folder.display()
            )));
        }
        if state.fingerprint != fingerprint {
            let changes = match (&state.inputs, inputs) {
                (Some(then), Some(now)) => then.changes(now),
                _ => Vec::new(),
            };
            let what = if changes.is_empty() {
                "its scenario, its mesh, its [rays] settings, its solver or the softreach \
                 version changed"
                    .to_string()
            } else {
                changes.join("; ")
            };
            return Err(Error::InvalidArgument(format!(
                "cannot resume the run in {}: {what}; start a new run in another folder \
                 (fingerprint {} in its resume.json, {fingerprint} now)",
                folder.display(),
                state.fingerprint
            )));
        }
        Ok(state)
    }
}

/// What the progress callback of [`BoundaryJob::run`] sees after every recorded solve.
#[derive(Debug, Clone, Copy)]
pub struct JobProgress<'a> {
    /// Rows recorded so far (rows put back from an earlier run included).
    pub done: usize,
    /// Rows planned: rays plus the gap points known so far (grows when gaps are found).
    pub planned: usize,
    /// Rows currently labelled failed.
    pub failed: usize,
    /// Solves done in this run: rows that were solved, not copied from a mirror image or a
    /// repeated gap, nor put back from an earlier run.
    pub solved: usize,
    /// Solves known to be left (the neighbour pass's re-solves are not known in advance).
    /// `solved` and `left` are what an estimate of the time left rests on: copies take no time.
    pub left: usize,
    /// The row just recorded (a new row, or one the neighbour pass improved).
    pub point: &'a BoundaryPoint,
}

/// A finished (or interrupted) [`BoundaryJob`].
#[derive(Debug, Clone)]
pub struct BoundaryOutcome {
    /// The points and the summary.
    pub run: BoundaryRun,
    /// The surface over the points, when they form a full sweep (not when interrupted).
    pub surface: Option<Surface>,
    /// The inputs' fingerprint ([`run_fingerprint`](super::run::run_fingerprint)).
    pub fingerprint: String,
    /// Rows put back from the earlier run when resuming (0 otherwise).
    pub resumed_rows: usize,
    /// The output folder, when there is one.
    pub out_dir: Option<PathBuf>,
}

impl BoundaryOutcome {
    /// True when the stop flag ended the run before it finished.
    pub fn interrupted(&self) -> bool {
        self.run.summary.interrupted
    }

    /// The surface's numbers, when there is a surface.
    pub fn surface_stats(&self) -> Option<&SurfaceStats> {
        self.surface.as_ref().map(|s| &s.stats)
    }

    /// Solves the finished run would have: every ray plus the gap points found so far.
    pub fn planned(&self) -> usize {
        let s = &self.run.summary;
        s.rays.n_z * s.rays.n_x + s.counters.gaps * s.rays.gap_samples
    }
}

/// A boundary run with its checkpoints, resume state and output files; see the module docs.
#[derive(Debug, Clone)]
pub struct BoundaryJob<'a> {
    scenario: &'a Scenario,
    model: &'a Model,
    options: RunOptions,
    folder: FolderOptions,
}

impl<'a> BoundaryJob<'a> {
    /// A run of `scenario` (its `[rays]` as they are: see [`set_ray_counts`]) on `model`
    /// (built from it) with `options`, in memory, not resuming.
    pub fn new(scenario: &'a Scenario, model: &'a Model, options: RunOptions) -> Self {
        BoundaryJob {
            scenario,
            model,
            options,
            folder: FolderOptions::default(),
        }
    }

    folder_setters!("rows");

    /// Run: check the inputs (and the resume state), solve until done or until `stop` is set,
    /// calling `progress` after every recorded solve, then write the outputs. An interrupted
    /// run is not an error: its finished rows are in the outcome (and on disk, resumable).
    pub fn run(
        self,
        stop: &AtomicBool,
        mut progress: impl FnMut(&JobProgress<'_>),
    ) -> Result<BoundaryOutcome> {
        let (sc, model) = (self.scenario, self.model);
        if self.options.threads == 0 {
            return Err(Error::InvalidArgument("threads must be at least 1".into()));
        }
        let settings = boundary_settings(sc, model).map_err(|e| sc.locate(e))?;
        log::info!(
            "{} rays around ({:.4}, {:.4}, {:.4}) m at radius {:.4} m, {} free dofs",
            settings.n_z * settings.n_x,
            settings.center.x,
            settings.center.y,
            settings.center.z,
            settings.radius,
            model.n_free
        );
        let (fingerprint, inputs) = run_fingerprints(sc, &settings, self.options)?;
        let n_u = model.n_actuators();
        let files = self.folder.files(sc, "boundary", &fingerprint, &inputs)?;
        let previous = match &files {
            Some(f) if self.folder.resume => {
                f.check_resume()?;
                let rows = read_points(&f.dir.join("boundary.csv"), n_u)?;
                log::info!("resuming: {} rows already done", rows.len());
                rows
            }
            _ => Vec::new(),
        };
        if let Some(f) = &files {
            std::fs::create_dir_all(f.dir).map_err(|e| Error::io(f.dir, e))?;
        }
        let mut rows = previous.clone();
        let checkpoint = |f: &RunFiles<'_>, rows: &[BoundaryPoint]| -> Result<()> {
            write_csv(&f.dir.join("boundary.csv"), rows, n_u)?;
            f.save_state(rows.len(), false)
        };
        if let Some(f) = &files {
            checkpoint(f, &rows)?;
        }
        let mut failed = rows
            .iter()
            .filter(|p| p.label == PointLabel::Failed)
            .count();
        let mut last_save = Instant::now();
        let mut save_error = None;
        let run = resume_tallied(
            sc,
            model,
            settings,
            self.options,
            &previous,
            stop,
            |tally, p| {
                let is_failed = |p: &BoundaryPoint| usize::from(p.label == PointLabel::Failed);
                if p.index >= rows.len() {
                    rows.push(p.clone());
                } else {
                    // A row the neighbour pass improved.
                    failed -= is_failed(&rows[p.index]);
                    rows[p.index] = p.clone();
                }
                failed += is_failed(p);
                progress(&JobProgress {
                    done: tally.done,
                    planned: tally.planned,
                    failed,
                    solved: tally.solved,
                    left: tally.left,
                    point: p,
                });
                if let Some(f) = &files
                    && save_error.is_none()
                    && last_save.elapsed() >= self.folder.checkpoint_every
                {
                    last_save = Instant::now();
                    if let Err(e) = checkpoint(f, &rows) {
                        save_error = Some(e);
                    }
                }
            },
        )?;
        if let Some(e) = save_error {
            return Err(e);
        }
        let surface = match &files {
            Some(f) => {
                // The outputs first, then the state that says whether they are complete.
                write_boundary_outputs(f.dir, &run, n_u)?;
                f.save_state(run.points.len(), !run.summary.interrupted)?;
                Surface::build(&run.points).ok()
            }
            None => Surface::build(&run.points).ok(),
        };
        Ok(BoundaryOutcome {
            run,
            surface,
            fingerprint,
            resumed_rows: previous.len(),
            out_dir: self.folder.out_dir,
        })
    }
}

/// The builder methods that set a job's [`FolderOptions`] (its `folder` field), the same on
/// every job; `$what` names what its checkpoints hold.
macro_rules! folder_setters {
    ($what:literal) => {
        /// Keep checkpoints, `resume.json` and the output files in `dir` (created if needed).
        pub fn out_dir(mut self, dir: impl Into<std::path::PathBuf>) -> Self {
            self.folder.out_dir = Some(dir.into());
            self
        }

        /// Continue the unfinished run in the output folder instead of starting a new one.
        pub fn resume(mut self, resume: bool) -> Self {
            self.folder.resume = resume;
            self
        }

        #[doc = concat!("Write the finished ", $what, " at most this often (default ")]
        /// [`CHECKPOINT_EVERY`](crate::workspace::job::CHECKPOINT_EVERY)).
        pub fn checkpoint_every(mut self, every: std::time::Duration) -> Self {
            self.folder.checkpoint_every = every;
            self
        }

        /// The command `resume.json` names for continuing the run (default: the CLI's).
        pub fn resume_command(mut self, command: impl Into<String>) -> Self {
            self.folder.resume_command = Some(command.into());
            self
        }
    };
}
pub(crate) use folder_setters;

/// Where and how a run keeps its files: the part of [`BoundaryJob`] and
/// [`ForwardJob`](super::forward_job::ForwardJob) that their builders set alike.
#[derive(Debug, Clone)]
pub(crate) struct FolderOptions {
    /// The output folder; None keeps the run in memory.
    pub(crate) out_dir: Option<PathBuf>,
    /// Continue the unfinished run in the folder.
    pub(crate) resume: bool,
    /// How often the finished rows are written.
    pub(crate) checkpoint_every: Duration,
    /// The command `resume.json` names; None: the CLI's.
    pub(crate) resume_command: Option<String>,
}

impl Default for FolderOptions {
    fn default() -> Self {
        FolderOptions {
            out_dir: None,
            resume: false,
            checkpoint_every: CHECKPOINT_EVERY,
            resume_command: None,
        }
    }
}

impl FolderOptions {
    /// The files of a run of `scenario` by the CLI command `command` (`boundary`, `forward`)
    /// with these inputs: None without a folder, an error when resuming without one.
    pub(crate) fn files<'p>(
        &'p self,
        scenario: &Scenario,
        command: &str,
        fingerprint: &'p str,
        inputs: &'p InputParts,
    ) -> Result<Option<RunFiles<'p>>> {
        let Some(dir) = self.out_dir.as_deref() else {
            if self.resume {
                return Err(Error::InvalidArgument(
                    "resume needs the output folder of the run to continue".into(),
                ));
            }
            return Ok(None);
        };
        let command = self.resume_command.clone().unwrap_or_else(|| {
            let scenario = scenario
                .path
                .as_deref()
                .map_or("SCENARIO".into(), |p| p.display().to_string());
            format!(
                "softreach {command} {scenario} -o {} --resume (with the same options)",
                dir.display()
            )
        });
        Ok(Some(RunFiles {
            dir,
            fingerprint,
            inputs,
            command,
        }))
    }
}

/// The files of a run with an output folder: its resume state, checked and written.
pub(crate) struct RunFiles<'p> {
    /// The folder.
    pub(crate) dir: &'p Path,
    fingerprint: &'p str,
    inputs: &'p InputParts,
    command: String,
}

impl RunFiles<'_> {
    fn state_file(&self) -> PathBuf {
        self.dir.join("resume.json")
    }

    /// Check that the folder holds an unfinished run of these inputs
    /// ([`ResumeState::check_inputs`]).
    pub(crate) fn check_resume(&self) -> Result<ResumeState> {
        ResumeState::check_inputs(&self.state_file(), self.fingerprint, Some(self.inputs))
    }

    /// Write `resume.json`: `rows` done, `complete` or not.
    pub(crate) fn save_state(&self, rows: usize, complete: bool) -> Result<()> {
        ResumeState {
            fingerprint: self.fingerprint.to_string(),
            inputs: Some(self.inputs.clone()),
            rows,
            complete,
            resume: self.command.clone(),
        }
        .write(&self.state_file())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_counts_are_checked() {
        let mut sc = Scenario::parse(
            include_str!("../../scenarios/trunk-small.toml"),
            Some(Path::new("scenarios/trunk-small.toml")),
        )
        .unwrap();
        set_ray_counts(&mut sc, Some(8), None).unwrap();
        assert_eq!((sc.spec.rays.n_z, sc.spec.rays.n_x), (8, 12));
        let e = set_ray_counts(&mut sc, Some(1), Some(2)).unwrap_err();
        assert!(e.to_string().contains("n_z must be at least 2"), "{e}");
        let e = set_ray_counts(&mut sc, Some(4), Some(0)).unwrap_err();
        assert!(e.to_string().contains("got n_z = 4, n_x = 0"), "{e}");
    }

    #[test]
    fn resume_state_round_trips_and_refuses() {
        let dir = std::env::temp_dir().join(format!("softreach-job-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("resume.json");
        let e = ResumeState::check(&file, "abc").unwrap_err();
        assert!(e.to_string().contains("is missing"), "{e}");
        let mut st = ResumeState {
            fingerprint: "abc".into(),
            inputs: None,
            rows: 7,
            complete: false,
            resume: "softreach boundary x -o y --resume".into(),
        };
        st.write(&file).unwrap();
        assert_eq!(ResumeState::check(&file, "abc").unwrap(), st);
        let e = ResumeState::check(&file, "abd").unwrap_err();
        assert!(e.to_string().contains("changed"), "{e}");
        st.complete = true;
        st.write(&file).unwrap();
        let e = ResumeState::check(&file, "abc").unwrap_err();
        assert!(e.to_string().contains("nothing to resume"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_refused_resume_names_what_changed() {
        let dir = std::env::temp_dir().join(format!("softreach-job-parts-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("resume.json");
        let then = InputParts {
            scenario: "1".into(),
            mesh: None,
            settings: "2".into(),
            version: "0.8.0".into(),
        };
        ResumeState {
            fingerprint: "abc".into(),
            inputs: Some(then.clone()),
            rows: 3,
            complete: false,
            resume: "softreach boundary x -o y --resume".into(),
        }
        .write(&file)
        .unwrap();
        // Only the version differs: the message says so, with both versions.
        let now = InputParts {
            version: "0.9.0".into(),
            ..then.clone()
        };
        let e = ResumeState::check_inputs(&file, "abd", Some(&now))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("started by softreach 0.8.0 and this is 0.9.0"),
            "{e}"
        );
        assert!(
            !e.contains("scenario file") && !e.contains("settings"),
            "{e}"
        );
        // The scenario and the settings: both named, the version not.
        let now = InputParts {
            scenario: "9".into(),
            settings: "8".into(),
            ..then.clone()
        };
        let e = ResumeState::check_inputs(&file, "abd", Some(&now))
            .unwrap_err()
            .to_string();
        assert!(e.contains("its scenario file changed"), "{e}");
        assert!(e.contains("its settings changed"), "{e}");
        assert!(!e.contains("softreach 0.8.0"), "{e}");
        // A file without parts (an older version's): the general message.
        let old = r#"{"fingerprint": "abc", "rows": 3, "complete": false, "resume": "x"}"#;
        std::fs::write(&file, old).unwrap();
        let e = ResumeState::check_inputs(&file, "abd", Some(&now))
            .unwrap_err()
            .to_string();
        assert!(e.contains("the softreach version changed"), "{e}");
        assert_eq!(
            ResumeState::check_inputs(&file, "abc", Some(&now))
                .unwrap()
                .rows,
            3
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
