//! A loaded scenario and its model: mesh facts, equilibria, boundary, forward and reach runs.

use crate::arrays::{rows, to_python, vec3s, vector};
use crate::boundary::NativeBoundary;
use crate::{interruptible, to_py, uninterrupted};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use softreach::forward::{ForwardSettings, TensionSet};
use softreach::io::progress::Progress;
use softreach::mesh::MeshReport;
use softreach::mesh::quality::{quality_stats, radius_ratio};
use softreach::scenario::Scenario;
use softreach::statics::Model;
use softreach::statics::{LOAD_LIMIT_TOL, StaticSolver};
use softreach::workspace::forward_job::ForwardJob;
use softreach::workspace::job::{BoundaryJob, set_ray_counts};
use softreach::workspace::run::{RunOptions, SolverKind};
use std::path::PathBuf;
use std::time::Instant;

/// A scenario file parsed and validated, with its model built.
#[pyclass(module = "softreach._native", frozen)]
pub(crate) struct NativeScenario {
    scenario: Scenario,
    model: Model,
    report: MeshReport,
}

impl NativeScenario {
    fn build(py: Python<'_>, scenario: Scenario) -> PyResult<Self> {
        let (model, report) = uninterrupted(py, |_| scenario.build_model())?;
        Ok(NativeScenario {
            scenario,
            model,
            report,
        })
    }

    /// Check `u` against the tendons: one value per tendon, each within its bounds.
    fn check_tensions(&self, u: &[f64]) -> PyResult<()> {
        let tendons = &self.model.actuators;
        if u.len() != tendons.len() {
            return Err(PyValueError::new_err(format!(
                "u has {} values but the scenario has {} tendons ({})",
                u.len(),
                tendons.len(),
                softreach::actuation::names(tendons)
            )));
        }
        for (k, (t, &uk)) in tendons.iter().zip(u).enumerate() {
            if let Some(problem) = t.bounds_problem(uk) {
                return Err(PyValueError::new_err(format!("u[{k}]: {problem}")));
            }
        }
        Ok(())
    }
}

#[pymethods]
impl NativeScenario {
    /// Read, validate and build the scenario file at `path`.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let scenario = uninterrupted(py, |_| Scenario::load(&path))?;
        Self::build(py, scenario)
    }

    /// Parse TOML `text`; relative mesh paths are resolved against `base_dir` (default: the
    /// current directory), and messages name `name` as the file.
    #[staticmethod]
    #[pyo3(signature = (text, base_dir=None, name="<string>"))]
    fn from_toml(
        py: Python<'_>,
        text: &str,
        base_dir: Option<PathBuf>,
        name: &str,
    ) -> PyResult<Self> {
        let path = base_dir.unwrap_or_default().join(name);
        let scenario = Scenario::parse(text, Some(&path)).map_err(to_py)?;
        Self::build(py, scenario)
    }

    /// The file, when loaded from one.
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.scenario.path.clone()
    }

    /// The TOML source.
    #[getter]
    fn source(&self) -> &str {
        self.scenario.source()
    }

    /// Tendons as (name, min_tension, max_tension) in N.
    #[getter]
    fn tendons(&self) -> Vec<(String, f64, f64)> {
        self.model
            .actuators
            .iter()
            .filter_map(|a| a.as_tendon())
            .map(|t| (t.name.clone(), t.min_tension, t.max_tension))
            .collect()
    }

    /// Every actuator in the order of u as (kind, name, min, max, unit).
    #[getter]
    fn actuators(&self) -> Vec<(String, String, f64, f64, String)> {
        self.model
            .actuators
            .iter()
            .map(|a| {
                (
                    a.kind().as_str().to_string(),
                    a.name().to_string(),
                    a.lower(),
                    a.upper(),
                    a.kind().unit().to_string(),
                )
            })
            .collect()
    }

    /// Mesh facts as a dict of numbers and numpy arrays.
    fn mesh<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let model = &self.model;
        let mesh = &model.mesh;
        let d = PyDict::new(py);
        d.set_item("nodes", vec3s(py, &mesh.nodes))?;
        let order = mesh.order();
        let tets: Vec<i64> = (0..mesh.n_tets())
            .flat_map(|e| mesh.element_nodes(e).map(|n| n as i64))
            .collect();
        d.set_item("tets", rows(py, tets, order.nodes_per_element()))?;
        d.set_item("order", order.degree())?;
        d.set_item("free_dofs", model.n_free)?;
        let fixed: Vec<bool> = (0..mesh.n_nodes())
            .map(|n| model.dof_map[3 * n] == softreach::fem::assembly::NONE)
            .collect();
        d.set_item("fixed", vector(py, fixed))?;
        let rr: Vec<f64> = mesh
            .tets
            .iter()
            .map(|t| radius_ratio(&mesh.nodes, t))
            .collect();
        d.set_item("radius_ratio", vector(py, rr))?;
        d.set_item("quality", to_python(py, &quality_stats(mesh))?)?;
        let volume: f64 = model.elements.iter().map(|el| el.volume()).sum();
        d.set_item("volume", volume)?;
        let (lo, hi) = mesh.bounding_box();
        d.set_item("bounding_box", vec3s(py, &[lo, hi]))?;
        let pe = model.effector_rest();
        d.set_item("effector", vector(py, vec![pe.x, pe.y, pe.z]))?;
        d.set_item("reoriented", self.report.reoriented.clone())?;
        d.set_item("dropped_nodes", self.report.dropped_nodes)?;
        d.set_item("skipped_cells", self.report.skipped_cells)?;
        d.set_item("stiffness_nnz", model.pattern.nnz())?;
        Ok(d)
    }

    /// The static equilibrium at tensions `u` (N), from rest; where there is none, the error
    /// says how far the path from u = 0 went (`StaticSolver::solve_or_limit`, as the command
    /// line's `solve`).
    fn solve<'py>(&self, py: Python<'py>, u: Vec<f64>) -> PyResult<Bound<'py, PyDict>> {
        self.check_tensions(&u)?;
        let model = &self.model;
        let newton = self.scenario.newton_settings();
        let (eq, wall) = uninterrupted(py, |_| {
            let mut solver = StaticSolver::new(model, newton)?;
            let t0 = Instant::now();
            let eq = solver
                .solve_or_limit(model, &u, LOAD_LIMIT_TOL)
                .map_err(|e| e.error)?;
            Ok((eq, t0.elapsed().as_secs_f64()))
        })?;
        let p = model.effector_position(&eq.q);
        let rest = model.effector_rest();
        let d = PyDict::new(py);
        d.set_item("u", vector(py, eq.u.clone()))?;
        d.set_item("effector", vector(py, vec![p.x, p.y, p.z]))?;
        let dp = p - rest;
        d.set_item("effector_displacement", vector(py, vec![dp.x, dp.y, dp.z]))?;
        d.set_item("displacement", vec3s(py, &model.displacements(&eq.q)))?;
        d.set_item("positions", vec3s(py, &model.positions(&eq.q)))?;
        d.set_item("q", vector(py, eq.q.clone()))?;
        d.set_item("converged", eq.converged)?;
        d.set_item("iterations", eq.iterations)?;
        d.set_item("residual", eq.residual)?;
        d.set_item("load_steps", eq.load_steps)?;
        d.set_item("factorizations", eq.factorizations)?;
        d.set_item("wall_seconds", wall)?;
        let lengths = model.actuator_values(&eq.q, &mut Default::default());
        d.set_item("tendon_lengths", vector(py, lengths))?;
        Ok(d)
    }

    /// The boundary sweep (the paper's Algorithm 1); see `softreach.Scenario.boundary`.
    #[pyo3(signature = (n_z=None, n_x=None, solver="reduced", kkt="structured", threads=None,
        out_dir=None, resume=false, progress=false, callback=None, mirror=true))]
    #[allow(clippy::too_many_arguments)]
    fn boundary(
        &self,
        py: Python<'_>,
        n_z: Option<usize>,
        n_x: Option<usize>,
        solver: &str,
        kkt: &str,
        threads: Option<usize>,
        out_dir: Option<PathBuf>,
        resume: bool,
        progress: bool,
        callback: Option<Py<PyAny>>,
        mirror: bool,
    ) -> PyResult<(NativeBoundary, bool)> {
        let kind: SolverKind = solver.parse().map_err(to_py)?;
        let threads = kind.threads(threads, "threads").map_err(to_py)?;
        let options = RunOptions {
            solver: kind,
            threads,
            kkt: kkt.parse().map_err(to_py)?,
        };
        let mut sc = self.scenario.clone();
        set_ray_counts(&mut sc, n_z, n_x).map_err(to_py)?;
        sc.spec.rays.mirror &= mirror;
        let model = &self.model;
        // An exception raised by the callback stops the run; it is raised afterwards.
        let callback_error: std::sync::Mutex<Option<PyErr>> = std::sync::Mutex::new(None);
        let (outcome, signal) = interruptible(py, |stop| {
            let mut bar = show(progress).then(|| Progress::with_terminal("boundary", true));
            let mut last_call: Option<Instant> = None;
            let mut call = |done: usize, planned: usize, failed: usize, force: bool| {
                let Some(cb) = &callback else { return };
                if !force && last_call.is_some_and(|t| t.elapsed() < CALLBACK_EVERY) {
                    return;
                }
                last_call = Some(Instant::now());
                if let Err(e) = Python::attach(|py| cb.call1(py, (done, planned, failed))) {
                    stop.store(true, std::sync::atomic::Ordering::SeqCst);
                    if let Ok(mut slot) = callback_error.lock() {
                        slot.get_or_insert(e);
                    }
                }
            };
            let mut job = BoundaryJob::new(&sc, model, options).resume(resume);
            if let Some(dir) = &out_dir {
                let mut args = Vec::new();
                if let Some(n) = n_z {
                    args.push(format!("n_z={n}"));
                }
                if let Some(n) = n_x {
                    args.push(format!("n_x={n}"));
                }
                if options.solver != Default::default() {
                    args.push(format!("solver={}", py_str(options.solver.as_str())));
                }
                if options.kkt != Default::default() {
                    args.push(format!("kkt={}", py_str(options.kkt.as_str())));
                }
                if !mirror {
                    args.push("mirror=False".into());
                }
                job = job
                    .out_dir(dir)
                    .resume_command(resume_call("boundary", args, dir));
            }
            let mut last = (0, 0, 0);
            let outcome = job.run(stop, |p| {
                if let Some(b) = bar.as_mut() {
                    b.update_solves(p.done, p.planned, p.failed, p.solved, p.left)
                }
                last = (p.done, p.planned, p.failed);
                call(p.done, p.planned, p.failed, false);
            })?;
            if let Some(b) = bar.as_mut() {
                b.finish();
            }
            // The last report always reaches the callback (unless it already failed).
            if callback_error.lock().is_ok_and(|e| e.is_none()) && last.0 > 0 {
                call(last.0, last.1, last.2, true);
            }
            Ok(outcome)
        })?;
        if let Some(e) = callback_error.into_inner().ok().flatten() {
            return Err(e);
        }
        let n_u = model.n_actuators();
        let interrupted = outcome.interrupted();
        let native = NativeBoundary::from_outcome(outcome, n_u)?;
        match signal {
            // The finished rows are saved (and resumable with `out_dir`); the caller raises
            // KeyboardInterrupt after keeping them.
            Some(sig) => {
                sig.value(py).setattr("partial", Py::new(py, native)?)?;
                Err(sig)
            }
            None => Ok((native, interrupted)),
        }
    }

    /// The forward method: equilibria of an input grid (`nd`) or of `samples` input vectors,
    /// uniform random (`sequence="random"`), or the first points of a scrambled Sobol or
    /// Halton sequence (`"sobol"`, `"halton"`) of `seed`.
    #[pyo3(signature = (nd=None, samples=None, seed=1, threads=None, progress=false, sequence=None,
        out_dir=None, resume=false, far_step=None))]
    #[allow(clippy::too_many_arguments)]
    fn forward<'py>(
        &self,
        py: Python<'py>,
        nd: Option<usize>,
        samples: Option<usize>,
        seed: u64,
        threads: Option<usize>,
        progress: bool,
        sequence: Option<&str>,
        out_dir: Option<PathBuf>,
        resume: bool,
        far_step: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let sequence_name = sequence;
        let sequence = match sequence {
            None => None,
            Some(name) => Some(
                name.parse::<softreach::forward::sequence::Sequence>()
                    .map_err(|e| {
                        PyValueError::new_err(e.to_string().replace("--sequence", "sequence"))
                    })?,
            ),
        };
        let tensions = match (nd, samples) {
            (Some(_), Some(_)) => {
                return Err(PyValueError::new_err("give nd or samples, not both"));
            }
            (_, Some(count)) => TensionSet::samples(sequence.unwrap_or_default(), count, seed),
            (Some(_), None) if sequence.is_some() => {
                return Err(PyValueError::new_err(
                    "sequence applies to samples, not to the nd grid",
                ));
            }
            (Some(n_d), None) => TensionSet::Grid { n_d },
            (None, None) => {
                return Err(PyValueError::new_err(
                    "give nd (grid values per tendon) or samples (random tension vectors)",
                ));
            }
        };
        if threads == Some(0) {
            return Err(PyValueError::new_err("threads must be at least 1"));
        }
        let mut settings = ForwardSettings::for_scenario(tensions, &self.scenario);
        settings.threads = threads;
        if let Some(f) = far_step {
            settings.chord.far_step = f;
        }
        settings.validate().map_err(|e| {
            // The library names the CLI's flags; in Python they are arguments.
            let msg = e
                .to_string()
                .replace("--nd", "nd")
                .replace("--samples", "samples")
                .replace("--far-step", "far_step");
            PyValueError::new_err(msg)
        })?;
        let (sc, model) = (&self.scenario, &self.model);
        let (run, signal) = interruptible(py, |stop| {
            let mut bar = show(progress).then(|| Progress::with_terminal("forward", true));
            let mut job = ForwardJob::new(sc, model, settings.clone()).resume(resume);
            if let Some(dir) = &out_dir {
                let mut args = Vec::new();
                if let Some(n) = nd {
                    args.push(format!("nd={n}"));
                }
                if let Some(n) = samples {
                    args.push(format!("samples={n}"));
                    if let Some(name) = sequence_name {
                        args.push(format!("sequence={}", py_str(name)));
                    }
                    args.push(format!("seed={seed}"));
                }
                if let Some(f) = far_step {
                    args.push(format!("far_step={f:?}"));
                }
                job = job
                    .out_dir(dir)
                    .resume_command(resume_call("forward", args, dir));
            }
            let run = job.run(stop, |done, total| {
                if let Some(b) = bar.as_mut() {
                    b.update(done, total, 0);
                }
            })?;
            if let Some(b) = bar.as_mut() {
                b.finish();
            }
            Ok(run)
        })?;
        let d = forward_dict(py, &run, model.n_actuators())?;
        match signal {
            // The finished points are kept: the caller raises KeyboardInterrupt with them.
            Some(sig) => {
                sig.value(py).setattr("partial", d)?;
                Err(sig)
            }
            None => Ok(d),
        }
    }

    /// A mesh convergence study (`softreach::convergence`, as `softreach converge --json`):
    /// `u` the input vectors (default: each actuator at its upper bound alone), `levels`
    /// meshes, the verdict at `tol`. On Ctrl-C, KeyboardInterrupt carries the finished
    /// levels as `partial`.
    #[pyo3(signature = (u=None, levels=3, tol=softreach::convergence::TOLERANCE))]
    fn converge<'py>(
        &self,
        py: Python<'py>,
        u: Option<Vec<Vec<f64>>>,
        levels: usize,
        tol: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some(problem) = softreach::convergence::tolerance_problem(tol) {
            return Err(PyValueError::new_err(format!("tol {tol}: {problem}")));
        }
        let inputs = u.unwrap_or_else(|| softreach::convergence::default_inputs(&self.model));
        let scenario = &self.scenario;
        let (study, signal) = interruptible(py, |_| {
            softreach::convergence::run(scenario, &inputs, levels, &mut |_| {})
        })?;
        let d = to_python(py, &study.json(scenario.path.as_deref(), &self.model, tol))?;
        match signal {
            Some(sig) => {
                sig.value(py).setattr("partial", d)?;
                Err(sig)
            }
            None => Ok(d),
        }
    }

    /// Can the tip reach `target` (m)? The closest reachable point found, its distance and
    /// tensions.
    #[pyo3(signature = (target, tol=1e-4))]
    fn reach<'py>(
        &self,
        py: Python<'py>,
        target: Vec<f64>,
        tol: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        if target.len() != 3 || target.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(
                "target needs three finite numbers x, y, z (m)",
            ));
        }
        if !(tol > 0.0 && tol.is_finite()) {
            return Err(PyValueError::new_err("tol must be a positive length in m"));
        }
        let v = nalgebra::Vector3::new(target[0], target[1], target[2]);
        let (model, newton) = (&self.model, self.scenario.newton_settings());
        let scenario = &self.scenario;
        let answer = uninterrupted(py, |_| {
            let settings = softreach::workspace::run::boundary_settings(scenario, model)?;
            softreach::workspace::run::reach_with(model, v, tol, newton, &settings)
        })?;
        to_python(py, &answer)
    }
}

/// The call that resumes a run in `dir`: `scenario.METHOD(ARGS, out_dir='DIR', resume=True)`,
/// with the arguments that decide its rows (`threads` and `progress` do not; the caller's
/// scenario object is `scenario`), stored in `resume.json` and printed on an interrupt.
fn resume_call(method: &str, mut args: Vec<String>, dir: &std::path::Path) -> String {
    args.push(format!("out_dir={}", py_str(&dir.display().to_string())));
    args.push("resume=True".into());
    format!("scenario.{method}({})", args.join(", "))
}

/// A Python string literal of `s` (single-quoted, as Python's `repr` writes it for text
/// without quotes), so that a stored call can be pasted or `eval`ed.
fn py_str(s: &str) -> String {
    let mut out = String::from("'");
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '\'' => out.push_str("\\'"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 || c as u32 == 0x7f => {
                out.push_str(&format!("\\x{:02x}", c as u32))
            }
            c => out.push(c),
        }
    }
    out.push('\'');
    out
}

/// The progress callback is called at most this often (and once more at the end).
const CALLBACK_EVERY: std::time::Duration = std::time::Duration::from_millis(100);

/// Progress is drawn only when asked for and stderr is a terminal: scripts, notebooks' logs
/// and test runs stay quiet.
fn show(progress: bool) -> bool {
    use std::io::IsTerminal;
    progress && std::io::stderr().is_terminal()
}

/// A forward run's rows as the dict `softreach.ForwardCloud` wraps.
fn forward_dict<'py>(
    py: Python<'py>,
    run: &softreach::forward::ForwardRun,
    n_u: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let pts = &run.points;
    d.set_item(
        "index",
        vector(py, pts.iter().map(|p| p.index as i64).collect()),
    )?;
    d.set_item(
        "tensions",
        rows(py, pts.iter().flat_map(|p| p.u.clone()).collect(), n_u),
    )?;
    d.set_item(
        "points",
        vec3s(py, &pts.iter().map(|p| p.p).collect::<Vec<_>>()),
    )?;
    d.set_item(
        "converged",
        vector(py, pts.iter().map(|p| p.converged).collect()),
    )?;
    d.set_item(
        "iterations",
        vector(py, pts.iter().map(|p| p.iterations as i64).collect()),
    )?;
    d.set_item(
        "residual",
        vector(py, pts.iter().map(|p| p.residual).collect()),
    )?;
    d.set_item(
        "excluded",
        vector(py, pts.iter().map(|p| p.excluded).collect()),
    )?;
    d.set_item("summary", to_python(py, &run.summary)?)?;
    Ok(d)
}
