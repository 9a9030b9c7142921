//! `converge`: a mesh convergence study of a scenario (`softreach::convergence`).

use super::load;
use softreach::convergence::{self, Estimate, Event, Study, Verdict};
use softreach::error::Error;
use softreach::statics::Model;
use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;

/// Free DOFs above which the progress warns that a level will be slow: on the project's
/// 2-core machine the tendon trunk's level 2 (647 064 free DOFs) spent over 30 minutes in one
/// solve, its factorizations on one core.
const LARGE_LEVEL: f64 = 300_000.0;

/// Parse the `--u` lists (each comma separated).
fn parse_inputs(lists: &[String]) -> Result<Vec<Vec<f64>>, Error> {
    lists
        .iter()
        .enumerate()
        .map(|(i, s)| {
            if s.trim().is_empty() {
                return Ok(Vec::new());
            }
            s.split(',')
                .map(|v| {
                    v.trim().parse::<f64>().map_err(|_| {
                        Error::Usage(format!(
                            "--u number {}: `{}` in `{s}` is not a number (give the inputs \
                             comma separated, one per actuator)",
                            i + 1,
                            v.trim()
                        ))
                    })
                })
                .collect()
        })
        .collect()
}

fn vec_text(d: &nalgebra::Vector3<f64>) -> String {
    format!("({:.4}, {:.4}, {:.4}) mm", 1e3 * d.x, 1e3 * d.y, 1e3 * d.z)
}

fn input_text(model: &Model, u: &[f64]) -> String {
    if u.is_empty() {
        return "no actuators (the loads alone)".into();
    }
    model
        .actuators
        .iter()
        .zip(u)
        .map(|(a, v)| format!("{} {v} {}", a.name(), a.kind().unit()))
        .collect::<Vec<_>>()
        .join(", ")
}

pub(crate) fn cmd_converge(
    out: &mut String,
    path: &Path,
    u: &[String],
    levels: usize,
    tol: f64,
    json: bool,
) -> Result<ExitCode, Error> {
    if let Some(problem) = convergence::tolerance_problem(tol) {
        return Err(Error::Usage(format!("--tol {tol}: {problem}")));
    }
    let (sc, model, _) = load(path)?;
    let inputs = if u.is_empty() {
        convergence::default_inputs(&model)
    } else {
        parse_inputs(u)?
    };
    let mut sizes: Vec<usize> = Vec::new();
    let mut progress = |e: &Event| match *e {
        Event::Building { level, refine } => {
            eprintln!("converge: building level {level} ([mesh] refine = {refine})")
        }
        Event::Built {
            level,
            free_dofs,
            seconds,
        } => {
            eprintln!("converge: level {level}: {free_dofs} free DOFs, built in {seconds:.1} s");
            sizes.push(free_dofs);
            // The next level's size: this level's growth, or 8 times (the elements') after
            // level 0 (quadratic tets grow by about 7).
            let next = match sizes[..] {
                [.., before, last] => last as f64 * last as f64 / before.max(1) as f64,
                [last] => 8.0 * last as f64,
                [] => 0.0,
            };
            if level + 1 < levels && next > LARGE_LEVEL {
                let cheaper = if level >= 1 {
                    format!("`--levels {}` stops before it", level + 1)
                } else {
                    "a coarser base mesh is cheaper".to_string()
                };
                eprintln!(
                    "converge: level {} will have about {next:.0} free DOFs: its solves may take \
                     hours and tens of GB on a small machine; Ctrl-C keeps the finished levels \
                     ({cheaper})",
                    level + 1
                );
            }
        }
        Event::Solved {
            level,
            input,
            converged,
            seconds,
        } => eprintln!(
            "converge: level {level}, input {}: {} in {seconds:.1} s",
            input + 1,
            if converged {
                "solved"
            } else {
                "no equilibrium"
            }
        ),
    };
    let study = convergence::run(&sc, &inputs, levels, &mut progress).map_err(|e| match e {
        Error::InvalidArgument(m) => Error::Usage(m),
        e => e,
    })?;
    let verdict = study.verdict(tol);
    if json {
        wln!(
            out,
            "{}",
            serde_json::to_string_pretty(&study.json(Some(path), &model, tol)).expect("json")
        );
    } else {
        text(out, path, &model, &study, tol, &verdict);
    }
    if study.interrupted {
        eprintln!("converge: interrupted; the finished levels are reported above");
        return Err(Error::Interrupted);
    }
    Ok(match verdict {
        Verdict::Within { .. } => ExitCode::SUCCESS,
        _ => ExitCode::from(1),
    })
}

fn text(out: &mut String, path: &Path, model: &Model, s: &Study, tol: f64, verdict: &Verdict) {
    let refines: Vec<String> = s.levels.iter().map(|l| l.refine.to_string()).collect();
    wln!(
        out,
        "mesh convergence of {}: {} of {} levels ([mesh] refine = {}; each halves the element size)",
        path.display(),
        s.levels.len(),
        s.levels_requested,
        refines.join(", ")
    );
    wln!(out, "level  refine  tetrahedra   free DOFs   build");
    for (i, l) in s.levels.iter().enumerate() {
        wln!(
            out,
            "{i:>5}  {:>6}  {:>10}  {:>10}  {:>5.1} s",
            l.refine,
            l.tetrahedra,
            l.free_dofs,
            l.build_seconds
        );
    }
    for (i, u) in s.inputs.iter().enumerate() {
        wln!(out, "input {}: {}", i + 1, input_text(model, u));
        let est = s.estimate(i);
        let errors = match &est {
            Estimate::Extrapolated { errors, .. } => Some(errors),
            _ => None,
        };
        for (l, level) in s.levels.iter().enumerate() {
            let Some(x) = level.solves.get(i) else {
                continue;
            };
            match (&x.displacement, &x.failure) {
                (Some(d), _) => {
                    let err = errors
                        .map(|e| format!(", error {:.3} %", 100.0 * e[l]))
                        .unwrap_or_default();
                    wln!(
                        out,
                        "  level {l}: |d| = {:.4} mm, d = {}{err} ({:.1} s, {} factorizations)",
                        1e3 * d.norm(),
                        vec_text(d),
                        x.seconds,
                        x.factorizations
                    );
                }
                (None, f) => wln!(
                    out,
                    "  level {l}: no equilibrium ({})",
                    f.as_deref().unwrap_or("not converged")
                ),
            }
        }
        match est {
            Estimate::Extrapolated {
                order,
                displacement: d,
                ..
            } if order.is_finite() => {
                wln!(
                    out,
                    "  estimate: observed order {order:.2}, |d| -> {:.4} mm, d -> {}",
                    1e3 * d.norm(),
                    vec_text(&d)
                );
                if order < convergence::LOW_ORDER {
                    wln!(
                        out,
                        "  (a low order: the levels are probably not in the asymptotic range \
                         yet, so the estimate is rough; a finer base mesh gives a better one)"
                    );
                }
            }
            Estimate::Extrapolated { .. } => {
                wln!(out, "  estimate: the levels agree to round-off")
            }
            Estimate::LowerBound { change } => wln!(
                out,
                "  change from level 0 to 1: {:.3} % (level 0's error is at least this; three \
                 levels give an estimate)",
                100.0 * change
            ),
            Estimate::None { reason } => wln!(out, "  no estimate: {reason}"),
        }
    }
    let t = 100.0 * tol;
    match verdict {
        Verdict::Within { error } => wln!(
            out,
            "verdict: converged: the scenario's mesh (level 0) is within {t} % at every input \
             (largest error {:.3} %)",
            100.0 * error
        ),
        Verdict::Outside { error, input } => wln!(
            out,
            "verdict: NOT converged: the scenario's mesh (level 0) is {:.3} % from converged at \
             input {} (tolerance {t} %); refine it ([mesh] refine, or finer mesh counts)",
            100.0 * error,
            input + 1
        ),
        Verdict::Unknown { reason } => wln!(out, "verdict: not shown within {t} %: {reason}"),
    }
    if s.interrupted {
        wln!(
            out,
            "interrupted: only the finished levels and solves are above"
        );
    }
}
