//! Mesh convergence studies: is a scenario's mesh fine enough for the tip positions it gives?
//!
//! A study solves the scenario at a few input vectors on its own mesh (level 0) and on the
//! same mesh refined uniformly once (level 1), twice (level 2), ...: each level adds one to
//! `[mesh] refine`, which splits every tetrahedron into 8 by its edge midpoints, so each level
//! halves the element size everywhere and the levels are one nested family, for any mesh
//! (generated, Gmsh or VTK) and either element order. Each solve is a Newton solve from rest,
//! as `softreach solve` does.
//!
//! The measure is the tip displacement `d = p_E(q) − p_E(0)` (a vector). With three levels or
//! more, the last three give Richardson's estimate ([`richardson`]): the changes
//! `e₁ = |d₁ − d₀|` and `e₂ = |d₂ − d₁|` of a family of refinement ratio 2 with error
//! `≈ C hᵖ` give the observed order `p = log₂(e₁ / e₂)` and the converged value
//! `d∞ = d₂ + (d₂ − d₁) / (2ᵖ − 1)`; each level's error is `|d − d∞| / |d∞|`. When the changes
//! do not shrink, or turn back (`(d₁ − d₀) · (d₂ − d₁) ≤ 0`), the levels are not in the
//! asymptotic range and no estimate is made. With two levels there is no order to fit, but
//! the change is a lower bound on the coarser level's error for any positive order
//! (`|d∞ − d₀| = e₁ 2ᵖ / (2ᵖ − 1) > e₁`): a change above the tolerance shows that the mesh
//! is not converged, one below it shows nothing.
//!
//! [`Study::verdict`] applies the rule the shipped robots are held to: the scenario's mesh is
//! converged when, at every input, its error against the estimate is at most the tolerance
//! (1 % by default).
//!
//! ```no_run
//! use softreach::convergence::{self, Verdict};
//! use softreach::scenario::Scenario;
//! # fn main() -> softreach::Result<()> {
//! let sc = Scenario::load(std::path::Path::new("scenarios/trunk-3-tendons.toml"))?;
//! let (model, _) = sc.build_model()?;
//! let inputs = convergence::default_inputs(&model);
//! let study = convergence::run(&sc, &inputs, 3, &mut |_| {})?;
//! match study.verdict(0.01) {
//!     Verdict::Within { error } => println!("converged: {:.2} % from the estimate", 100.0 * error),
//!     other => println!("{other:?}"),
//! }
//! # Ok(())
//! # }
//! ```

use crate::error::{Error, Result};
use crate::scenario::{MAX_GENERATED_TETS, MAX_REFINE, Scenario};
use crate::statics::{Model, Start, StaticSolver};
use nalgebra::Vector3;
use serde_json::{Value, json};
use std::time::Instant;

/// The default tolerance of [`Study::verdict`]: 1 %, the rule the shipped robots are held to.
pub const TOLERANCE: f64 = 0.01;

/// Below this observed order an estimate is rough: the levels are probably not yet in the
/// asymptotic range (quadratic elements converge at order 2 or more where the solution is
/// smooth, and at about 1 near a re-entrant edge), so the error may be under- or overstated.
/// Reports say so; the verdict still uses the estimate.
pub const LOW_ORDER: f64 = 1.0;

/// Why `tol` is not a tolerance for [`Study::verdict`], in words; None for a relative
/// tolerance strictly between 0 and 1 (NaN is not).
pub fn tolerance_problem(tol: f64) -> Option<&'static str> {
    (!(tol > 0.0 && tol < 1.0)).then_some("give a relative tolerance between 0 and 1 (0.01 is 1 %)")
}

/// Fewest levels of a study (the scenario's mesh and one refinement).
pub const MIN_LEVELS: usize = 2;

/// The inputs a study solves at when none are given: each actuator at its upper bound alone
/// (the others at their lower bounds), where the tip moves furthest and the mesh's error is
/// largest for that actuator. A scenario without actuators has one input, the empty one (its
/// loads alone).
pub fn default_inputs(model: &Model) -> Vec<Vec<f64>> {
    let lower: Vec<f64> = model.actuators.iter().map(|a| a.lower()).collect();
    if lower.is_empty() {
        return vec![Vec::new()];
    }
    (0..lower.len())
        .map(|k| {
            let mut u = lower.clone();
            u[k] = model.actuators[k].upper();
            u
        })
        .collect()
}

/// One solve of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct Solve {
    /// The tip displacement `p_E(q) − p_E(0)` (m); None without an equilibrium.
    pub displacement: Option<Vector3<f64>>,
    /// Why there is no equilibrium (the solver's message).
    pub failure: Option<String>,
    /// Newton iterations.
    pub iterations: usize,
    /// Numeric factorizations of the tangent.
    pub factorizations: usize,
    /// Wall time of the solve (s).
    pub seconds: f64,
}

/// One mesh of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// `[mesh] refine` of this level (the scenario's own plus the level's index).
    pub refine: usize,
    /// Tetrahedra.
    pub tetrahedra: usize,
    /// Nodes.
    pub nodes: usize,
    /// Free degrees of freedom.
    pub free_dofs: usize,
    /// Wall time of building the model (s).
    pub build_seconds: f64,
    /// One per input, in order (fewer when the study was interrupted during this level).
    pub solves: Vec<Solve>,
}

/// What the levels say about one input's tip displacement.
#[derive(Debug, Clone, PartialEq)]
pub enum Estimate {
    /// Richardson's estimate from the last three levels.
    Extrapolated {
        /// Observed order `p = log₂(e₁ / e₂)`.
        order: f64,
        /// The converged displacement `d∞` (m).
        displacement: Vector3<f64>,
        /// Each level's relative error `|d − d∞| / |d∞|`, in level order.
        errors: Vec<f64>,
    },
    /// Two levels: the relative change `|d₁ − d₀| / |d₁|`, a lower bound on level 0's error.
    LowerBound {
        /// The relative change.
        change: f64,
    },
    /// No estimate, and why.
    None {
        /// The reason, in words.
        reason: String,
    },
}

/// Whether the scenario's own mesh (level 0) is converged.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Within the tolerance at every input: the largest error.
    Within {
        /// The largest relative error of level 0 over the inputs.
        error: f64,
    },
    /// Shown outside the tolerance at some input (by an estimate or by a lower bound).
    Outside {
        /// The largest relative error (or lower bound on it) over the inputs.
        error: f64,
        /// That input's index.
        input: usize,
    },
    /// Not shown either way: a lower bound below the tolerance, or no estimate somewhere.
    Unknown {
        /// Why, in words.
        reason: String,
    },
}

/// A finished (or interrupted) study.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// The input vectors, one per solve of each level.
    pub inputs: Vec<Vec<f64>>,
    /// The levels solved, coarsest first.
    pub levels: Vec<Level>,
    /// The levels asked for.
    pub levels_requested: usize,
    /// Whether a stop request ended the study early ([`crate::stop`]); the levels and solves
    /// kept are the finished ones.
    pub interrupted: bool,
}

/// Progress of a study, for a caller that shows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// Building level `level` (its `refine`).
    Building {
        /// Level index.
        level: usize,
        /// Its `[mesh] refine`.
        refine: usize,
    },
    /// Level `level` built.
    Built {
        /// Level index.
        level: usize,
        /// Free DOFs.
        free_dofs: usize,
        /// Build time (s).
        seconds: f64,
    },
    /// Input `input` of level `level` solved (or found without equilibrium).
    Solved {
        /// Level index.
        level: usize,
        /// Input index.
        input: usize,
        /// Whether it has an equilibrium.
        converged: bool,
        /// Solve time (s).
        seconds: f64,
    },
}

/// Run a study of `levels` levels (at least [`MIN_LEVELS`]) at `inputs` (each within the
/// actuators' bounds; [`default_inputs`] when the caller has none). `progress` is told of each
/// step. A solve without equilibrium is recorded, not an error. A stop request
/// ([`crate::stop`]) ends the study with the finished solves kept and
/// [`Study::interrupted`] set.
///
/// Errors: fewer than [`MIN_LEVELS`] levels, more than `[mesh] refine` allows
/// ([`MAX_REFINE`] in all, and the tetrahedra limit), an input of the wrong length or outside
/// its bounds, and any error building a level's model.
pub fn run(
    scenario: &Scenario,
    inputs: &[Vec<f64>],
    levels: usize,
    progress: &mut dyn FnMut(&Event),
) -> Result<Study> {
    if levels < MIN_LEVELS {
        return Err(Error::InvalidArgument(format!(
            "a convergence study needs at least {MIN_LEVELS} levels (the mesh and one \
             refinement), not {levels}"
        )));
    }
    let base = scenario.refine();
    let top = base + levels - 1;
    if top > MAX_REFINE {
        return Err(Error::InvalidArgument(format!(
            "{levels} levels on top of the scenario's `[mesh] refine = {base}` need refine = \
             {top}, more than the {MAX_REFINE} levels `[mesh] refine` allows; ask for at most \
             {} levels",
            (MAX_REFINE + 1).saturating_sub(base)
        )));
    }
    if inputs.is_empty() {
        return Err(Error::InvalidArgument(
            "a convergence study needs at least one input vector".into(),
        ));
    }
    let mut study = Study {
        inputs: inputs.to_vec(),
        levels: Vec::new(),
        levels_requested: levels,
        interrupted: false,
    };
    for level in 0..levels {
        let refine = base + level;
        progress(&Event::Building { level, refine });
        let t0 = Instant::now();
        let mut sc = scenario.clone();
        sc.spec.mesh.refine = Some(refine as i64);
        let model = match sc.build_model() {
            Ok((m, _)) => m,
            Err(Error::Interrupted) => {
                study.interrupted = true;
                return Ok(study);
            }
            Err(e) => return Err(level_error(level, refine, e)),
        };
        if level == 0 {
            check_inputs(&model, inputs)?;
            // Refuse now, not after solving the coarser levels.
            let finest = 8usize
                .checked_pow((levels - 1) as u32)
                .and_then(|f| f.checked_mul(model.mesh.n_tets()));
            if finest.is_none_or(|n| n > MAX_GENERATED_TETS) {
                return Err(Error::InvalidArgument(format!(
                    "{levels} levels: the finest would have {} tetrahedra (8^{} times the \
                     scenario's {}), more than the limit of {MAX_GENERATED_TETS}; ask for fewer \
                     levels or start from a coarser mesh",
                    finest.map_or("too many".to_string(), |n| n.to_string()),
                    levels - 1,
                    model.mesh.n_tets()
                )));
            }
        }
        let build_seconds = t0.elapsed().as_secs_f64();
        progress(&Event::Built {
            level,
            free_dofs: model.n_free,
            seconds: build_seconds,
        });
        study.levels.push(Level {
            refine,
            tetrahedra: model.mesh.n_tets(),
            nodes: model.mesh.nodes.len(),
            free_dofs: model.n_free,
            build_seconds,
            solves: Vec::new(),
        });
        let mut solver = StaticSolver::new(&model, sc.newton_settings())?;
        let rest = model.effector_rest();
        for (input, u) in inputs.iter().enumerate() {
            if crate::stop::requested() {
                study.interrupted = true;
                return Ok(study);
            }
            let t0 = Instant::now();
            let solve = match solver.solve(&model, u, Start::Rest) {
                Ok(eq) => Solve {
                    displacement: Some(model.effector_position(&eq.q) - rest),
                    failure: None,
                    iterations: eq.iterations,
                    factorizations: eq.factorizations,
                    seconds: t0.elapsed().as_secs_f64(),
                },
                Err(Error::Interrupted) => {
                    study.interrupted = true;
                    return Ok(study);
                }
                Err(Error::NotConverged {
                    message,
                    iterations,
                    ..
                }) => Solve {
                    displacement: None,
                    failure: Some(message),
                    iterations,
                    factorizations: 0,
                    seconds: t0.elapsed().as_secs_f64(),
                },
                // A tangent that cannot be factorized at all: no equilibrium on this mesh.
                Err(Error::LinearSolver(message)) => Solve {
                    displacement: None,
                    failure: Some(message),
                    iterations: 0,
                    factorizations: 0,
                    seconds: t0.elapsed().as_secs_f64(),
                },
                Err(e) => return Err(e),
            };
            progress(&Event::Solved {
                level,
                input,
                converged: solve.displacement.is_some(),
                seconds: solve.seconds,
            });
            study.levels[level].solves.push(solve);
        }
    }
    Ok(study)
}

/// An error building a refined level names the level: the user's file has no such key.
fn level_error(level: usize, refine: usize, e: Error) -> Error {
    if level == 0 {
        return e;
    }
    Error::InvalidArgument(format!(
        "convergence study, level {level} (the scenario with `[mesh] refine = {refine}`): {e}"
    ))
}

fn check_inputs(model: &Model, inputs: &[Vec<f64>]) -> Result<()> {
    let n = model.n_actuators();
    for (i, u) in inputs.iter().enumerate() {
        if u.len() != n {
            return Err(Error::InvalidArgument(format!(
                "input {} has {} values but the scenario has {n} actuators ({})",
                i + 1,
                u.len(),
                crate::actuation::names(&model.actuators)
            )));
        }
        for (k, (a, &uk)) in model.actuators.iter().zip(u).enumerate() {
            if let Some(problem) = a.bounds_problem(uk) {
                return Err(Error::InvalidArgument(format!(
                    "input {}, value {}: {problem}",
                    i + 1,
                    k + 1
                )));
            }
        }
    }
    Ok(())
}

/// Richardson's estimate from the displacements of three levels of refinement ratio 2,
/// coarsest first (module docs). None (with the reason) when the changes do not shrink or
/// turn back, or when nothing moves.
pub fn richardson(d: [Vector3<f64>; 3]) -> std::result::Result<(f64, Vector3<f64>), String> {
    let (c1, c2) = (d[1] - d[0], d[2] - d[1]);
    let (e1, e2) = (c1.norm(), c2.norm());
    let scale = d[2].norm();
    if !(scale > 0.0) || !scale.is_finite() {
        return Err("the tip does not move".into());
    }
    // Changes at round-off: the levels agree; nothing to extrapolate.
    if e2 <= 1e-12 * scale && e1 <= 1e-12 * scale {
        return Ok((f64::INFINITY, d[2]));
    }
    if c1.dot(&c2) <= 0.0 {
        return Err(format!(
            "the changes turn back ({:.3e} m, then {:.3e} m the other way): the levels are not \
             in the asymptotic range",
            e1, e2
        ));
    }
    if !(e2 < e1) {
        return Err(format!(
            "the changes do not shrink ({:.3e} m, then {:.3e} m): the levels are not in the \
             asymptotic range",
            e1, e2
        ));
    }
    let p = (e1 / e2).log2();
    Ok((p, d[2] + c2 / (2f64.powf(p) - 1.0)))
}

impl Study {
    /// Input `input`'s displacement on each level that solved it, coarsest first (None where
    /// the level has no equilibrium). Levels a stop request came before are left out, so the
    /// list may be shorter than [`Study::levels`].
    pub fn displacements(&self, input: usize) -> Vec<Option<Vector3<f64>>> {
        self.levels
            .iter()
            .map_while(|l| l.solves.get(input))
            .map(|s| s.displacement)
            .collect()
    }

    /// What the finished levels say about input `input` (module docs).
    pub fn estimate(&self, input: usize) -> Estimate {
        let d = self.displacements(input);
        if d.len() < MIN_LEVELS {
            return Estimate::None {
                reason: "fewer than two levels were solved".into(),
            };
        }
        if let Some(l) = d.iter().position(Option::is_none) {
            return Estimate::None {
                reason: format!("no equilibrium on level {l}"),
            };
        }
        let d: Vec<Vector3<f64>> = d.into_iter().flatten().collect();
        if d.len() == 2 {
            let scale = d[1].norm();
            if !(scale > 0.0) {
                return Estimate::None {
                    reason: "the tip does not move".into(),
                };
            }
            return Estimate::LowerBound {
                change: (d[1] - d[0]).norm() / scale,
            };
        }
        let n = d.len();
        match richardson([d[n - 3], d[n - 2], d[n - 1]]) {
            Ok((order, limit)) => {
                let scale = limit.norm();
                Estimate::Extrapolated {
                    order,
                    displacement: limit,
                    errors: d.iter().map(|x| (x - limit).norm() / scale).collect(),
                }
            }
            Err(reason) => Estimate::None { reason },
        }
    }

    /// Whether level 0 (the scenario's own mesh) is within `tol` (relative, e.g.
    /// [`TOLERANCE`]) of converged at every input (module docs).
    pub fn verdict(&self, tol: f64) -> Verdict {
        let mut worst: Option<(f64, usize)> = None;
        let mut unknown = Vec::new();
        for i in 0..self.inputs.len() {
            match self.estimate(i) {
                Estimate::Extrapolated { errors, .. } => {
                    if worst.is_none_or(|(w, _)| errors[0] > w) {
                        worst = Some((errors[0], i));
                    }
                }
                Estimate::LowerBound { change } => {
                    if change > tol {
                        if worst.is_none_or(|(w, _)| change > w) {
                            worst = Some((change, i));
                        }
                    } else {
                        unknown.push(format!(
                            "input {}: the change {:.3} % bounds the error from below only \
                             (three levels give an estimate)",
                            i + 1,
                            100.0 * change
                        ));
                    }
                }
                Estimate::None { reason } => unknown.push(format!("input {}: {reason}", i + 1)),
            }
        }
        match worst {
            Some((error, input)) if error > tol => Verdict::Outside { error, input },
            _ if !unknown.is_empty() => Verdict::Unknown {
                reason: unknown.join("; "),
            },
            Some((error, _)) => Verdict::Within { error },
            None => Verdict::Unknown {
                reason: "no input was solved".into(),
            },
        }
    }
}

fn estimate_json(e: &Estimate) -> Value {
    match e {
        Estimate::Extrapolated {
            order,
            displacement: d,
            errors,
        } => json!({
            "kind": "extrapolated",
            "order": if order.is_finite() { json!(order) } else { Value::Null },
            "displacement": [d.x, d.y, d.z],
            "errors": errors,
        }),
        Estimate::LowerBound { change } => json!({"kind": "lower_bound", "change": change}),
        Estimate::None { reason } => json!({"kind": "none", "reason": reason}),
    }
}

fn verdict_json(v: &Verdict) -> Value {
    match v {
        Verdict::Within { error } => json!({"kind": "within", "error": error}),
        Verdict::Outside { error, input } => {
            json!({"kind": "outside", "error": error, "input": input + 1})
        }
        Verdict::Unknown { reason } => json!({"kind": "unknown", "reason": reason}),
    }
}

impl Study {
    /// The study as `softreach converge --json` prints it (docs/cli.md): the levels, each
    /// input's solves and estimate, and the verdict at `tol`; `model` (the scenario's, for
    /// its actuators' names, kinds and units) and `scenario` (its file) label it. Inputs in
    /// `verdict.input` are numbered from 1.
    pub fn json(&self, scenario: Option<&std::path::Path>, model: &Model, tol: f64) -> Value {
        json!({
            "scenario": scenario,
            "tolerance": tol,
            "levels_requested": self.levels_requested,
            "interrupted": self.interrupted,
            "actuators": model.actuators.iter().map(|a| json!({
                "name": a.name(), "kind": a.kind().as_str(), "unit": a.kind().unit(),
            })).collect::<Vec<_>>(),
            "levels": self.levels.iter().map(|l| json!({
                "refine": l.refine, "tetrahedra": l.tetrahedra, "nodes": l.nodes,
                "free_dofs": l.free_dofs, "build_seconds": l.build_seconds,
            })).collect::<Vec<_>>(),
            "inputs": self.inputs.iter().enumerate().map(|(i, u)| json!({
                "u": u,
                "solves": self.levels.iter().filter_map(|l| l.solves.get(i)).map(|x| json!({
                    "displacement": x.displacement.map(|d| vec![d.x, d.y, d.z]),
                    "failure": x.failure,
                    "iterations": x.iterations,
                    "factorizations": x.factorizations,
                    "seconds": x.seconds,
                })).collect::<Vec<_>>(),
                "estimate": estimate_json(&self.estimate(i)),
            })).collect::<Vec<_>>(),
            "verdict": verdict_json(&self.verdict(tol)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64) -> Vector3<f64> {
        Vector3::new(x, 0.5 * x, 0.0)
    }

    /// A sequence `d(h) = d∞ + C hᵖ` gives back its order and limit.
    #[test]
    fn richardson_recovers_a_power_law() {
        for p in [1.0, 2.0, 3.3] {
            let d = |h: f64| v(2.0 - 0.7 * h.powf(p));
            let (order, limit) = richardson([d(1.0), d(0.5), d(0.25)]).unwrap();
            assert!((order - p).abs() < 1e-9, "{order} {p}");
            assert!((limit - v(2.0)).norm() < 1e-12, "{limit}");
        }
    }

    #[test]
    fn richardson_refuses_changes_that_grow_or_turn_back() {
        assert!(
            richardson([v(1.0), v(1.1), v(1.3)])
                .unwrap_err()
                .contains("do not shrink")
        );
        assert!(
            richardson([v(1.0), v(1.1), v(1.05)])
                .unwrap_err()
                .contains("turn back")
        );
        assert!(
            richardson([v(0.0), v(0.0), v(0.0)])
                .unwrap_err()
                .contains("does not move")
        );
        let (p, l) = richardson([v(1.0), v(1.0), v(1.0)]).unwrap();
        assert!(p.is_infinite() && l == v(1.0));
    }

    fn study(ds: &[&[Option<f64>]]) -> Study {
        let levels = ds[0].len();
        Study {
            inputs: vec![vec![]; ds.len()],
            levels: (0..levels)
                .map(|l| Level {
                    refine: l,
                    tetrahedra: 0,
                    nodes: 0,
                    free_dofs: 0,
                    build_seconds: 0.0,
                    solves: ds
                        .iter()
                        .map(|d| Solve {
                            displacement: d[l].map(v),
                            failure: None,
                            iterations: 0,
                            factorizations: 0,
                            seconds: 0.0,
                        })
                        .collect(),
                })
                .collect(),
            levels_requested: levels,
            interrupted: false,
        }
    }

    #[test]
    fn verdicts() {
        // Order 2 towards 1.0: level 0 is 4 % off, level 1 1 %, level 2 0.25 %.
        let s = study(&[&[Some(0.96), Some(0.99), Some(0.9975)]]);
        match s.estimate(0) {
            Estimate::Extrapolated { order, errors, .. } => {
                assert!((order - 2.0).abs() < 1e-9);
                assert!((errors[0] - 0.04).abs() < 1e-9 && (errors[2] - 0.0025).abs() < 1e-9);
            }
            e => panic!("{e:?}"),
        }
        assert!(matches!(s.verdict(0.01), Verdict::Outside { input: 0, .. }));
        assert!(
            matches!(s.verdict(0.05), Verdict::Within { error } if (error - 0.04).abs() < 1e-9)
        );
        // Two levels: a change of 3 % shows level 0 outside 1 %; one of 0.5 % shows nothing.
        let s = study(&[&[Some(0.97), Some(1.0)]]);
        assert!(matches!(s.verdict(0.01), Verdict::Outside { .. }));
        assert!(matches!(s.verdict(0.05), Verdict::Unknown { .. }));
        // An unsolved level leaves the input without an estimate.
        let s = study(&[
            &[Some(0.999), Some(0.99975), Some(0.9999375)],
            &[Some(0.5), None, Some(0.6)],
        ]);
        assert!(
            matches!(&s.verdict(0.01), Verdict::Unknown { reason } if reason.contains("input 2: no equilibrium on level 1"))
        );
        // An interrupted study: the last level solved the first input only; the second
        // input's estimate comes from the levels that solved it.
        let mut s = study(&[
            &[Some(0.96), Some(0.99), Some(0.9975)],
            &[Some(0.97), Some(1.0), Some(1.0)],
        ]);
        s.levels[2].solves.truncate(1);
        s.interrupted = true;
        assert_eq!(s.displacements(1).len(), 2);
        assert!(
            matches!(s.estimate(1), Estimate::LowerBound { change } if (change - 0.03).abs() < 1e-12)
        );
        assert!(matches!(s.estimate(0), Estimate::Extrapolated { .. }));
        // But an input shown outside wins over one without an estimate.
        let s = study(&[
            &[Some(0.9), Some(0.975), Some(0.99375)],
            &[Some(0.5), None, Some(0.6)],
        ]);
        assert!(matches!(s.verdict(0.01), Verdict::Outside { input: 0, .. }));
    }
}
